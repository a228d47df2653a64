// Shared by the SDK end-to-end tests: the work folder layout and running a command with its output.
#pragma once

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace sdk_test {

namespace fs = std::filesystem;

/// Folder layout under tests/sdk/work (in the build tree, rebuilt by test_sdk_setup).
struct Work {
  fs::path root = DVIO_SDK_WORK_DIR;
  fs::path prefix = root / "prefix";                    ///< `cmake --install` of this build
  fs::path template_build = root / "heading-build";      ///< the template, built against `prefix`
  fs::path consumer_prefix = root / "consumer-prefix";  ///< `cmake --install` of the template
  fs::path merged_prefix = root / "merged-prefix";      ///< dvio and the template installed together
  fs::path dataset = root / "dataset";                  ///< `dvio sim` output plus heading.csv
  fs::path logs = root / "logs";
  fs::path dvio() const { return prefix / "bin" / "dvio"; }
  fs::path pluginDir() const { return prefix / DVIO_INSTALL_LIBDIR / "dvio" / "plugins"; }
};

inline std::string readText(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

inline std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

struct Result {
  int status = -1;     ///< exit status (-1: did not exit normally)
  std::string out;     ///< stdout
  std::string err;     ///< stderr
  std::string command;
  std::string describe() const { return "$ " + command + "\n[exit " + std::to_string(status) + "]\n" + out + err; }
};

/// Runs `args` (quoted) through the shell with `env` assignments (e.g. "DVIO_PLUGIN_PATH=/x") and
/// DVIO_PLUGIN_PATH removed unless given there; stdout and stderr go to logs/<log>.out / .err.
inline Result run(const std::vector<std::string>& args, const std::string& log, const std::vector<std::string>& env = {}) {
  const Work w;
  fs::create_directories(w.logs);
  std::string cmd = "env -u DVIO_PLUGIN_PATH";
  for (const auto& e : env) cmd += " " + quote(e);
  std::string shown;
  for (const auto& a : args) shown += (shown.empty() ? "" : " ") + quote(a);
  cmd += " " + shown;
  const fs::path out = w.logs / (log + ".out"), err = w.logs / (log + ".err");
  const int rc = std::system((cmd + " >" + quote(out.string()) + " 2>" + quote(err.string())).c_str());
  Result r;
  r.status = rc != -1 && WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  r.out = readText(out);
  r.err = readText(err);
  r.command = shown;
  return r;
}

}  // namespace sdk_test
