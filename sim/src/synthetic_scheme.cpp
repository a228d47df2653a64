// The `synthetic:` dataset scheme and the scenario search path (synthetic_scheme.hpp).
#include "dvio/sim/synthetic_scheme.hpp"

#include <cstdlib>
#include <filesystem>
#include <map>
#include <utility>

#include "dvio/runtime/dataset_io.hpp"
#include "dvio/sim/simulator.hpp"

namespace dvio::sim {

namespace fs = std::filesystem;

std::vector<std::string> scenarioSearchPath() {
  std::vector<std::string> dirs;
  if (const char* env = std::getenv("DVIO_SCENARIO_PATH")) {
    const std::string s = env;
    std::size_t a = 0;
    while (a <= s.size()) {
      const std::size_t b = s.find(':', a);
      const std::string d = s.substr(a, b == std::string::npos ? std::string::npos : b - a);
      if (!d.empty()) dirs.push_back(d);
      if (b == std::string::npos) break;
      a = b + 1;
    }
  }
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec)
    dirs.push_back((exe.parent_path() / ".." / "share" / "dvio" / "configs" / "scenarios").lexically_normal().string());
#ifdef DVIO_SOURCE_DIR
  dirs.push_back((fs::path(DVIO_SOURCE_DIR) / "configs" / "scenarios").string());
#endif
  return dirs;
}

void registerSyntheticScheme(std::vector<std::string> scenario_dirs) {
  registerDatasetScheme("synthetic", [dirs = std::move(scenario_dirs)](const std::string& what,
                                                                      const std::map<std::string, std::string>& query) {
    return syntheticDataset(what, query, dirs);
  });
}

}  // namespace dvio::sim
