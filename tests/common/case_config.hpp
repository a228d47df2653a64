// A shipped case config (configs/<name>.yaml) loaded as a run would, with `--set` overrides and no
// output files (tests read the summary), and a log history joined for failure messages.
#pragma once

#include <string>
#include <vector>

#include "dvio/runtime/config.hpp"

namespace dvio::test {

inline RunConfig caseConfig(const std::string& name, std::vector<std::string> sets = {}) {
  sets.push_back("output.trajectory=~");
  sets.push_back("output.covariance=~");
  return loadRunConfig(std::string(DVIO_SOURCE_DIR) + "/configs/" + name + ".yaml", sets);
}

inline std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + "\n";
  return s;
}

}  // namespace dvio::test
