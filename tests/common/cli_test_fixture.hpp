// Shared by the tests that run the built `dvio` binary as a user would (tests/cli, tests/matrix,
// tests/regression): a per-test scratch folder and a runner that captures exit code, stdout and
// stderr.  Header-only; each test target defines DVIO_TEST_BUILD_DIR (tests/CMakeLists.txt).
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace dvio::test {

namespace fs = std::filesystem;

/// The binary under test.
inline const std::string kDvio = DVIO_TEST_BUILD_DIR "/bin/dvio";

/// What a command left behind: its exit code (128 + signal when killed) and its output.
struct CliResult {
  int code = -1;
  std::string out, err;
};

inline std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

/// A fixture with a scratch folder per test (removed afterwards) and `run("ARGS")` for `dvio ARGS`.
class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("dvio_" + std::string(info->test_suite_name()) + "_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  /// Writes `text` to `name` inside the scratch folder (creating sub-folders); returns its path.
  std::string write(const std::string& name, const std::string& text) const {
    const fs::path p = dir_ / name;
    fs::create_directories(p.parent_path());
    std::ofstream(p) << text;
    return p.string();
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  /// Runs `ENV dvio ARGS` through the shell (stdin from /dev/null).
  CliResult run(const std::string& args, const std::string& env = "") const {
    const std::string out = path("stdout.txt"), err = path("stderr.txt");
    const std::string cmd = env + " " + kDvio + " " + args + " >" + out + " 2>" + err + " </dev/null";
    const int st = std::system(cmd.c_str());
    CliResult r;
    r.code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    r.out = slurp(out);
    r.err = slurp(err);
    return r;
  }

  fs::path dir_;
};

}  // namespace dvio::test
