// The CI regression matrix.  CasesMatchTheBaseline runs every simulated scenario of baseline.yaml (a few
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
  /// One baseline scenario through `dvio matrix` (`data` holds its data options: --seeds ... or
  /// --data ...): compared with the baseline, or recorded into it with `update`.
  void checkScenario(const std::string& name, const YAML::Node& sc, const std::vector<std::string>& configs,
                     const std::string& data, bool update) const {
    std::string args = "matrix";
    for (const auto& c : configs) args += " " + c;
    args += data;
    if (sc["timeout"]) args += " --timeout " + sc["timeout"].as<std::string>();
    args += " --jobs 2 --quiet --out " + path(name) + " --baseline-scenario " + name;
    args += (update ? " --write-baseline " : " --baseline ") + kBaseline;
    const Result r = dvio(args);
    std::cout << "scenario '" << name << "' (" << configs.size() << " cases):\n" << r.out;
    EXPECT_EQ(r.code, 0) << r.out << r.err << "\n" << slurp(path(name) + "/table.md");
  }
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

/// The configs a baseline scenario names: `cases: all` is every configs/caseNN.yaml, so a new case
/// joins the matrix by existing; a named case missing from configs/ is listed in `skipped`.
std::vector<std::string> scenarioConfigs(const YAML::Node& sc, const std::vector<std::pair<std::string, std::string>>& cases,
                                         const std::string& name, std::string& skipped) {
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
  return configs;
}

/// A `data:` entry of the baseline (relative to its folder; a scheme such as euroc: kept) as a path.
std::string recordingPath(const std::string& entry) {
  const size_t colon = entry.find(':');
  const bool scheme = colon != std::string::npos && colon > 1 && entry.find('/') > colon;
  const fs::path p = scheme ? entry.substr(colon + 1) : entry;
  return (scheme ? entry.substr(0, colon + 1) : std::string()) +
         (p.is_absolute() ? p : fs::path(kBaseline).parent_path() / p).lexically_normal().string();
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
    if (sc["data"]) continue;  // a recorded scenario: RealRecordingsMatchTheBaseline
    const std::vector<std::string> configs = scenarioConfigs(sc, cases, name, skipped);
    if (configs.empty()) continue;
    std::string data = " --seeds " + sc["seeds"].as<std::string>();
    if (sc["duration"] && sc["duration"].as<double>() > 0) data += " --duration " + sc["duration"].as<std::string>();
    if (sc["camera"]) data += " --camera " + sc["camera"].as<std::string>();
    checkScenario(name, sc, configs, data, update);
    ++ran;
  }
  if (!skipped.empty()) std::cout << "cases named in the baseline but not in configs/:" << skipped << "\n";
  if (ran == 0) GTEST_SKIP() << "no configs/caseNN.yaml exists yet: nothing to compare with the baseline";
}

// The real recordings of ../shared/data (issue 26): every case on each A-KIT Snapir segment (a real
// AUV: FOG IMU, 1 Hz DVL, depth; case 6 applies, the visual cases do not) and on the EuRoC fixture
// (camera + vibrating MEMS IMU for 4.7 s, then IMU only: the visual cases apply and fail when the
// images end; their failure time is what is compared), with a tolerance of their own.  Skipped,
// not failed, where ../shared is absent.
TEST_F(Regression, RealRecordingsMatchTheBaseline) {
  const bool update = std::getenv("DVIO_UPDATE_BASELINE") && std::string(std::getenv("DVIO_UPDATE_BASELINE")) == "1";
  const YAML::Node b = YAML::LoadFile(kBaseline);
  const auto cases = projectCases();
  int ran = 0;
  std::string skipped, absent;
  for (const auto& kv : b["scenarios"]) {
    const std::string name = kv.first.as<std::string>();
    const YAML::Node sc = kv.second;
    if (!sc["data"]) continue;
    std::string data_args;
    bool present = true;
    for (const auto& d : sc["data"]) {
      const std::string p = recordingPath(d.as<std::string>());
      const size_t colon = p.find(':');
      const std::string file = colon != std::string::npos && colon > 1 && p.find('/') > colon ? p.substr(colon + 1) : p;
      if (!fs::exists(file)) {
        present = false;
        absent += " " + file;
      }
      data_args += " --data " + p;
    }
    if (!present) continue;
    const std::vector<std::string> configs = scenarioConfigs(sc, cases, name, skipped);
    if (configs.empty()) continue;
    checkScenario(name, sc, configs, data_args, update);
    ++ran;
  }
  if (!skipped.empty()) std::cout << "cases named in the baseline but not in configs/:" << skipped << "\n";
  if (ran == 0 && absent.empty()) GTEST_SKIP() << kBaseline << " has no scenario with data:";
  if (ran == 0) GTEST_SKIP() << "the real recordings are absent:" << absent << " (../shared/data beside the checkout)";
}

TEST_F(Regression, TheRealDataComparisonCatchesRegressions) {
  // As TheComparisonCatchesRegressions, on a real recording: case 6 on A-KIT seg3 against a
  // baseline tightened below its result (with the real scenarios' own 10 % tolerance), and the
  // EuRoC VIO case against a baseline in which it used to last longer before failing.
  const std::string seg3 = DVIO_SOURCE_DIR "/../shared/data/akit-snapir/seg3";
  const std::string euroc = DVIO_SOURCE_DIR "/../shared/data/euroc-v1-01-micro";
  if (!fs::exists(seg3) || !fs::exists(euroc)) GTEST_SKIP() << "the real recordings are absent (" << seg3 << ")";
  const std::string c6 = DVIO_SOURCE_DIR "/configs/case06.yaml", c8 = DVIO_SOURCE_DIR "/configs/case08.yaml";
  const std::string bl = path("b.yaml");
  Result r = dvio("matrix " + c6 + " " + c8 + " --data " + seg3 + " --quiet --out " + path("m") +
                  " --write-baseline " + bl + " --baseline-scenario seg3");
  ASSERT_EQ(r.code, 0) << r.err;
  const YAML::Node w = YAML::LoadFile(bl);
  // Written relative to the baseline's folder, so that it means the same in every checkout.
  const std::string entry = w["scenarios"]["seg3"]["data"][0].as<std::string>();
  EXPECT_EQ(fs::weakly_canonical(fs::path(bl).parent_path() / entry), fs::weakly_canonical(seg3)) << entry;
  EXPECT_EQ(w["scenarios"]["seg3"]["expect"]["case08"]["status"].as<std::string>(), "n/a");
  const double xy = w["scenarios"]["seg3"]["expect"]["case06"]["xy_rmse"].as<double>();
  ASSERT_GT(xy, 0.0);
  auto tightened = [&](double factor) {
    return write("t.yaml", "tolerance: 0.25\nscenarios:\n  seg3:\n    data: [" + seg3 +
                               "]\n    tolerance: 0.1\n    cases: [case06, case08]\n    expect:\n"
                               "      case06: { status: ok, xy_rmse: " + num(xy / factor) +
                               " }\n      case08: { status: n/a }\n");
  };
  r = dvio("matrix " + c6 + " " + c8 + " --data " + seg3 + " --quiet --out " + path("m") + " --baseline " +
           tightened(1.15));
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("REGRESSION (seg3): case06: XY RMSE"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("(more than the 10 % allowed)"), std::string::npos) << r.out;
  r = dvio("matrix " + c6 + " " + c8 + " --data " + seg3 + " --quiet --out " + path("m") + " --baseline " +
           tightened(1.05));
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  // Another recording than the baseline's is refused rather than compared.
  r = dvio("matrix " + c6 + " --data " + euroc + " --quiet --out " + path("m") + " --baseline " + tightened(1.0));
  EXPECT_EQ(r.code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find("was recorded on other data (--data " + euroc), std::string::npos) << r.err;

  // The EuRoC VIO case fails when the images end; failing 30 % sooner than its baseline is a regression.
  r = dvio("matrix " + c8 + " --data " + euroc + " --quiet --out " + path("e") + " --write-baseline " + bl +
           " --baseline-scenario euroc");
  ASSERT_EQ(r.code, 0) << r.err;
  const YAML::Node e = YAML::LoadFile(bl)["scenarios"]["euroc"]["expect"]["case08"];
  ASSERT_EQ(e["status"].as<std::string>(), "failed");
  const double ft = e["fail_time"].as<double>();
  EXPECT_GT(ft, 4.7);  // after the last image at least
  const std::string longer = write("l.yaml", "scenarios:\n  euroc:\n    data: [" + euroc +
                                                 "]\n    tolerance: 0.1\n    cases: [case08]\n    expect:\n"
                                                 "      case08: { status: failed, fail_time: " + num(ft * 1.3) + " }\n");
  r = dvio("matrix " + c8 + " --data " + euroc + " --quiet --out " + path("e") + " --baseline " + longer);
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("REGRESSION (euroc): case08 fails at t = "), std::string::npos) << r.out;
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
