// The CI regression matrix.  CasesMatchTheBaseline runs every scenario of baseline.yaml (a few
// minutes of the synthetic under-ice scenario in features mode for all configs/caseNN.yaml, a short
// render-mode run of one visual case) through `dvio matrix --baseline`, which fails when a case that
// used to succeed fails or when its XY RMSE exceeds the baseline by more than the tolerance (25 %).
// With DVIO_UPDATE_BASELINE=1 it records the current results instead
// (scripts/regenerate-baseline.sh).
//
// TheComparisonCatchesRegressions shows, with temporary baselines, that the check fails when the
// baseline is tightened below the current result and when a case that used to succeed fails.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <regex>
#include <sstream>

#include "cli_test_fixture.hpp"

namespace fs = std::filesystem;

namespace {

const std::string kBaseline = DVIO_SOURCE_DIR "/tests/regression/baseline.yaml";

using dvio::test::slurp;
using Result = dvio::test::CliResult;

class Regression : public dvio::test::CliTest {
 protected:
  Result dvio(const std::string& args) const { return run(args); }
};

/// configs/caseNN.yaml by name ("case06" -> path), sorted.
std::vector<std::pair<std::string, std::string>> projectCases() {
  std::vector<std::pair<std::string, std::string>> out;
  const fs::path dir = fs::path(DVIO_SOURCE_DIR) / "configs";
  if (fs::is_directory(dir))
    for (const auto& e : fs::directory_iterator(dir)) {
      const std::string f = e.path().filename().string();
      if (std::regex_match(f, std::regex(R"(case\d\d\.yaml)")))
        out.emplace_back(e.path().stem().string(), e.path().string());
    }
  std::sort(out.begin(), out.end());
  return out;
}

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.9g", v);
  return buf;
}

}  // namespace

TEST_F(Regression, CasesMatchTheBaseline) {
  const bool update = std::getenv("DVIO_UPDATE_BASELINE") && std::string(std::getenv("DVIO_UPDATE_BASELINE")) == "1";
  const YAML::Node b = YAML::LoadFile(kBaseline);
  ASSERT_TRUE(b["scenarios"] && b["scenarios"].IsMap()) << kBaseline << " has no scenarios";
  const auto cases = projectCases();
  int ran = 0;
  std::string skipped;
  for (const auto& kv : b["scenarios"]) {
    const std::string name = kv.first.as<std::string>();
    const YAML::Node sc = kv.second;
    // `cases: all` is every configs/caseNN.yaml, so a new case joins the matrix by existing.
    std::vector<std::string> configs;
    if (sc["cases"].IsScalar() && sc["cases"].as<std::string>() == "all") {
      for (const auto& [n, p] : cases) configs.push_back(p);
    } else {
      for (const auto& c : sc["cases"]) {
        const std::string n = c.as<std::string>();
        auto it = std::find_if(cases.begin(), cases.end(), [&](const auto& x) { return x.first == n; });
        if (it != cases.end())
          configs.push_back(it->second);
        else
          skipped += " " + name + "/" + n;
      }
    }
    if (configs.empty()) continue;
    std::string args = "matrix";
    for (const auto& c : configs) args += " " + c;
    args += " --seeds " + sc["seeds"].as<std::string>();
    if (sc["duration"] && sc["duration"].as<double>() > 0) args += " --duration " + sc["duration"].as<std::string>();
    if (sc["camera"]) args += " --camera " + sc["camera"].as<std::string>();
    if (sc["timeout"]) args += " --timeout " + sc["timeout"].as<std::string>();
    args += " --jobs 2 --quiet --out " + path(name) + " --baseline-scenario " + name;
    args += (update ? " --write-baseline " : " --baseline ") + kBaseline;
    const Result r = dvio(args);
    std::cout << "scenario '" << name << "' (" << configs.size() << " cases):\n" << r.out;
    EXPECT_EQ(r.code, 0) << r.out << r.err << "\n" << slurp(path(name) + "/table.md");
    ++ran;
  }
  if (!skipped.empty()) std::cout << "cases named in the baseline but not in configs/:" << skipped << "\n";
  if (ran == 0) GTEST_SKIP() << "no configs/caseNN.yaml exists yet: nothing to compare with the baseline";
}

TEST_F(Regression, TheComparisonCatchesRegressions) {
  const std::string dr =
      write("dr.yaml", "init: { type: dvl_imu_init }\nplugins: { dvl_velocity: {}, pressure: {} }\n");
  const std::string scenario = " --seeds 1 --duration 20 --camera features --quiet --out " + path("m");
  const std::string bl = path("baseline.yaml");
  Result r = dvio("matrix " + dr + scenario + " --write-baseline " + bl + " --baseline-scenario quick");
  ASSERT_EQ(r.code, 0) << r.err;
  // Against its own results the check passes.
  r = dvio("matrix " + dr + scenario + " --baseline " + bl);
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("baseline 'quick': no regression."), std::string::npos) << r.out;

  const YAML::Node b = YAML::LoadFile(bl);
  const double xy = b["scenarios"]["quick"]["expect"]["dr"]["xy_rmse"].as<double>();
  ASSERT_GT(xy, 0.0);
  auto baselineWith = [&](const std::string& expect) {
    return write("b2.yaml",
                 "tolerance: 0.25\nscenarios:\n  quick:\n    seeds: \"1\"\n    duration: 20\n"
                 "    camera: features\n    cases: [dr, broken]\n    expect:\n" +
                     expect);
  };
  // Tightened so that the current result is 30 % above it: a regression naming the case.
  r = dvio("matrix " + dr + scenario + " --baseline " +
           baselineWith("      dr: { status: ok, xy_rmse: " + num(xy / 1.30) + " }\n"));
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("REGRESSION (quick): dr: XY RMSE"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("(more than the 25 % allowed)"), std::string::npos) << r.out;
  // 20 % above it is within the tolerance.
  r = dvio("matrix " + dr + scenario + " --baseline " +
           baselineWith("      dr: { status: ok, xy_rmse: " + num(xy / 1.20) + " }\n"));
  EXPECT_EQ(r.code, 0) << r.out << r.err;

  // A case that used to succeed and now fails (its config broke) is a regression.
  const std::string broken =
      write("broken.yaml", "init: { type: dvl_imu_init }\nplugins: { dvl_velocity: { sigmaa: 1 } }\n");
  r = dvio(
      "matrix " + dr + " " + broken + scenario + " --baseline " +
      baselineWith("      dr: { status: ok, xy_rmse: " + num(xy) + " }\n      broken: { status: ok, xy_rmse: 1.0 }\n"));
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("REGRESSION (quick): broken used to succeed (XY RMSE 1.000 m) and now fails"), std::string::npos)
      << r.out;
  // ... but not when the baseline already has it failing.
  r = dvio("matrix " + dr + " " + broken + scenario + " --baseline " +
           baselineWith("      dr: { status: ok, xy_rmse: " + num(xy) + " }\n      broken: { status: failed }\n"));
  EXPECT_EQ(r.code, 0) << r.out << r.err;

  // A baseline recorded on other data is refused rather than compared.
  r = dvio("matrix " + dr + " --seeds 1 --duration 25 --camera features --quiet --out " + path("m") + " --baseline " +
           bl);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("recorded on other data (duration 25 s here, 20 s there)"), std::string::npos) << r.err;
}
