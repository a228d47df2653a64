// The catalogue of docs/reliability.md, checked: each row's bad input is produced here, `dvio` is
// run on it, and the exit code and message must be the catalogue's.  The catalogue is read from
// the document, so the two cannot drift apart; a row without a test here fails the suite.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <functional>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <vector>

#include "cli_test_fixture.hpp"

namespace fs = std::filesystem;

namespace {
using Result = dvio::test::CliResult;
using dvio::test::slurp;

struct Entry {
  std::vector<std::string> patterns;  ///< the message's `code` spans; "<...>" matches any text
  int exit = -1;
};

const std::string kCatalogue = DVIO_SOURCE_DIR "/docs/reliability.md";

std::map<std::string, Entry> readCatalogue() {
  std::map<std::string, Entry> out;
  std::ifstream in(kCatalogue);
  std::string line;
  bool in_table = false;
  while (std::getline(in, line)) {
    if (line.rfind("## ", 0) == 0) in_table = line == "## Catalogue";
    if (!in_table || line.rfind("| ", 0) != 0 || line.rfind("| id ", 0) == 0) continue;
    std::vector<std::string> cols;
    std::stringstream ss(line.substr(1));
    for (std::string c; std::getline(ss, c, '|');) cols.push_back(c);
    if (cols.size() < 4) continue;
    auto trim = [](std::string s) {
      s.erase(0, s.find_first_not_of(' '));
      s.erase(s.find_last_not_of(' ') + 1);
      return s;
    };
    Entry e;
    const std::string msg = cols[2];
    for (size_t a = msg.find('`'); a != std::string::npos; a = msg.find('`', a + 1)) {
      const size_t b = msg.find('`', a + 1);
      if (b == std::string::npos) break;
      e.patterns.push_back(msg.substr(a + 1, b - a - 1));
      a = b;
    }
    e.exit = std::stoi(trim(cols[3]));
    out[trim(cols[0])] = e;
  }
  return out;
}

std::regex toRegex(const std::string& pattern) {
  std::string re;
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (pattern.compare(i, 5, "<...>") == 0) {
      re += "[^\\n]*?";
      i += 4;
      continue;
    }
    const char c = pattern[i];
    if (std::string("\\^$.|?*+()[]{}").find(c) != std::string::npos) re.push_back('\\');
    re.push_back(c);
  }
  return std::regex(re);
}

class Robust : public dvio::test::CliTest {
 protected:
  /// Checks `r` against catalogue row `id`: its exit code, and each of its message spans in the
  /// output (stderr, then stdout).
  void expectCatalogued(const std::string& id, const Result& r) {
    static const auto cat = readCatalogue();
    auto it = cat.find(id);
    ASSERT_NE(it, cat.end()) << "no row '" << id << "' in " << kCatalogue;
    EXPECT_EQ(r.code, it->second.exit) << id << "\nstderr: " << r.err << "\nstdout: " << r.out;
    const std::string all = r.err + "\n" + r.out;
    for (const auto& p : it->second.patterns)
      EXPECT_TRUE(std::regex_search(all, toRegex(p))) << id << ": expected `" << p << "` in\n" << all;
  }
  /// A 20 s IMU + DVL + pressure case on the built-in simulator (no dataset folder needed).
  std::string caseFile(const std::string& extra = "", const std::string& name = "case.yaml") {
    return write(name, "init: { type: dvl_imu_init }\nplugins: { dvl_velocity: {}, pressure: {} }\n" + extra);
  }
  static constexpr const char* kData = " --data 'synthetic:icewater?seed=1&duration=20&camera=features' ";
  /// A simulated dataset folder (IMU, DVL, pressure; no camera).
  std::string simulate(const std::string& name, int seconds) {
    const std::string ds = path(name);
    const Result r = run("sim --duration " + std::to_string(seconds) + " --camera none --quiet --out " + ds);
    EXPECT_EQ(r.code, 0) << r.err;
    return ds;
  }
  static std::string num(double v) {
    char b[64];
    std::snprintf(b, sizeof b, "%.6f", v);
    return b;
  }
  /// The "RMSE 3D" figure of a run's ATE table (m); NaN when absent.
  static double rmse3d(const std::string& out) {
    const size_t at = out.find("RMSE 3D");
    if (at == std::string::npos) return std::nan("");
    const size_t m = out.find(" m\n", at);
    const size_t sp = out.rfind(' ', m - 1);
    return std::stod(out.substr(sp + 1, m - sp - 1));
  }
  /// Rewrites one CSV file of a dataset: `f(fields)` edits each data row.
  static void editRows(const std::string& file, const std::function<void(std::vector<std::string>&)>& f) {
    std::ifstream in(file);
    std::string line, out;
    bool header = true;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#' || header) {
        if (!line.empty() && line[0] != '#') header = false;
        out += line + "\n";
        continue;
      }
      std::vector<std::string> v;
      std::stringstream ss(line);
      for (std::string c; std::getline(ss, c, ',');) v.push_back(c);
      f(v);
      for (size_t i = 0; i < v.size(); ++i) out += (i ? "," : "") + v[i];
      out += "\n";
    }
    in.close();
    std::ofstream(file) << out;
  }
};
}  // namespace

TEST_F(Robust, EveryCatalogueRowHasATest) {
  const auto cat = readCatalogue();
  ASSERT_GE(cat.size(), 20u) << kCatalogue;
  const std::string self = slurp(DVIO_SOURCE_DIR "/tests/robustness/test_robustness_cli.cpp");
  for (const auto& [id, e] : cat) {
    EXPECT_NE(self.find("\"" + id + "\""), std::string::npos) << "catalogue row '" << id << "' has no test";
    EXPECT_TRUE(e.exit == 0 || e.exit == 1 || e.exit == 2) << id;
  }
}

TEST_F(Robust, UnwritableOutputsExit1WithThePathAndTheReason) {
  const std::string c = caseFile();
  expectCatalogued("out-dev-full", run("run " + c + kData + "--out /dev/full"));
  expectCatalogued("cov-dev-full", run("run " + c + kData + "--out " + path("est.tum") + " --cov /dev/full"));
  // Before the run starts: nothing of the run is printed.
  const Result r = run("run " + c + kData + "--out " + path("no/such/folder/est.tum"));
  expectCatalogued("out-unwritable", r);
  EXPECT_EQ(r.out, "") << "the run started although its output cannot be written";
}

TEST_F(Robust, AFailedWriteLeavesAPartialFileNeverATruncatedOne) {
  const std::string c = caseFile();
  const std::string est = path("est.tum");
  const Result r = run("run " + c + kData + "--out " + est + " --cov /dev/full");
  expectCatalogued("partial-left", r);
  EXPECT_FALSE(fs::exists(est)) << "a truncated trajectory under the final name";
  ASSERT_TRUE(fs::exists(est + ".partial"));
  // What it holds is well formed: the header and whole lines.
  const std::string text = slurp(est + ".partial");
  EXPECT_EQ(text.rfind("# t x y z qx qy qz qw\n", 0), 0u);
  EXPECT_EQ(text.back(), '\n');

  // A successful run leaves the final files and no partial ones.
  const Result ok = run("run " + c + kData + "--quiet --no-eval --out " + est + " --cov " + path("est.cov.csv"));
  ASSERT_EQ(ok.code, 0) << ok.err;
  EXPECT_TRUE(fs::exists(est));
  EXPECT_FALSE(fs::exists(est + ".partial"));
  EXPECT_FALSE(fs::exists(path("est.cov.csv.partial")));
  // One pose per line and one covariance row per pose.
  const std::string tum = slurp(est), cov = slurp(path("est.cov.csv"));
  EXPECT_EQ(std::count(tum.begin(), tum.end(), '\n'), std::count(cov.begin(), cov.end(), '\n'));
  EXPECT_GT(std::count(tum.begin(), tum.end(), '\n'), 100);
}

TEST_F(Robust, OutOfRangeValuesAreErrorsNotHangs) {
  const std::string c = caseFile();
  expectCatalogued("output-rate-huge", run("run " + caseFile("output: { rate: 1e308 }\n", "rate.yaml") + kData));
  expectCatalogued("set-output-rate-huge", run("run " + c + kData + "--set output.rate=1e308"));
  expectCatalogued("gravity-negative", run("run " + c + kData + "--set filter.gravity=-1"));
  const std::string vis = write("vis.yaml", "init: { type: dvl_imu_init }\nplugins: { dvl_velocity: {}, visual_msckf: {} }\n");
  expectCatalogued("min-distance-huge", run("run " + vis + kData + "--set plugins.visual_msckf.min_distance_px=1e9"));
  const Result prior = run("run " + c + kData + "--out " + path("p.tum") + " --cov " + path("p.cov.csv") +
                           " --set init.sigma_v=1e308");
  expectCatalogued("prior-huge", prior);
  EXPECT_FALSE(fs::exists(path("p.cov.csv")));
  EXPECT_FALSE(fs::exists(path("p.cov.csv.partial")));
}

TEST_F(Robust, SetErrorsAreUsageErrors) {
  const std::string c = caseFile();
  expectCatalogued("set-syntax", run("run " + c + kData + "--set nonsense"));
  expectCatalogued("set-unknown-key", run("run " + c + kData + "--set filter.gravty=9.8"));
  expectCatalogued("set-bad-yaml", run("run " + c + kData + "--set 'plugins.dvl_velocity.sigma=[1,'"));
  expectCatalogued("set-wrong-type", run("run " + c + kData + "--set output.rate=fast"));
}

TEST_F(Robust, ConfigErrorsNameTheFileAndLine) {
  expectCatalogued("unknown-plugin", run("run " + write("u.yaml", "init: { type: dvl_imu_init }\nplugins:\n  sonar_xyz: {}\n") + kData));
  expectCatalogued("include-device", run("run " + write("d.yaml", "include: /dev/zero\n") + kData));
  expectCatalogued("config-bom", run("run " + write("bom.yaml", "\xEF\xBB\xBFinit: { type: dvl_imu_init }\noutput: { rate: 1e308 }\n") + kData));
}

TEST_F(Robust, CsvFilesHaveExactlyTheirColumns) {
  const std::string c = caseFile();
  const std::string ds = simulate("ds", 8);
  const std::string imu = slurp(ds + "/imu.csv");
  const size_t eol = imu.find('\n');
  const std::string header = imu.substr(0, eol), rows = imu.substr(eol + 1);

  std::ofstream(ds + "/imu.csv") << header << ",temp" << "\n" << rows;
  expectCatalogued("csv-extra-column", run("run " + c + " --data " + ds));

  std::ofstream(ds + "/imu.csv") << header << "\n" << rows << rows.substr(0, rows.find('\n')) << ",1\n";
  expectCatalogued("csv-extra-field", run("run " + c + " --data " + ds));

  std::ofstream(ds + "/imu.csv") << "\x01" << header << "\n" << rows;
  expectCatalogued("csv-control-char", run("run " + c + " --data " + ds));

  std::ofstream(ds + "/imu.csv") << "\xEF\xBB\xBF" << header << "\n" << rows;
  expectCatalogued("csv-bom", run("run " + c + " --no-eval --data " + ds + " --out " + path("bom.tum")));
}

TEST_F(Robust, AnInconsistentDvlEndsOkWithWarningsNamingIt) {
  const std::string c = caseFile();
  const std::string clean = simulate("clean", 90);
  const Result base = run("run " + c + " --no-eval --data " + clean + " --out " + path("clean.tum"));
  ASSERT_EQ(base.code, 0) << base.err;
  EXPECT_NE(base.out.find("status        : ok\n"), std::string::npos) << "the clean run has warnings:\n" << base.out;

  const std::string flip = simulate("flip", 90);
  editRows(flip + "/dvl.csv", [](std::vector<std::string>& v) {
    if (v[1].empty() || v[1] == "nan") return;
    v[1] = v[1][0] == '-' ? v[1].substr(1) : "-" + v[1];
  });
  expectCatalogued("dvl-sign-flip", run("run " + c + " --no-eval --data " + flip + " --out " + path("flip.tum")));
  expectCatalogued("dvl-sign-flip-strict",
                   run("run " + c + " --no-eval --strict --data " + flip + " --out " + path("flip.tum")));

  const std::string shift = simulate("shift", 90);
  editRows(shift + "/dvl.csv", [](std::vector<std::string>& v) { v[0] = std::to_string(std::stod(v[0]) + 2.0); });
  expectCatalogued("dvl-time-shift", run("run " + c + " --no-eval --data " + shift + " --out " + path("shift.tum")));
}

TEST_F(Robust, ARunWritesNothingIntoTheWorkingDirectory) {
  // The config asks for a trajectory and a covariance under relative names; --out points elsewhere.
  const std::string c = caseFile("output: { trajectory: case.tum, covariance: case.cov.csv }\n", "outputs.yaml");
  fs::create_directories(dir_ / "cwd");
  fs::create_directories(dir_ / "out");
  const Result r = run("run " + c + kData + "--quiet --no-eval --out " + path("out/est.tum"),
                       "cd " + path("cwd") + " &&");
  expectCatalogued("cwd-clean", r);
  EXPECT_TRUE(fs::is_empty(dir_ / "cwd")) << "the run wrote into its working directory";
  EXPECT_TRUE(fs::exists(dir_ / "out" / "est.tum"));
  EXPECT_TRUE(fs::exists(dir_ / "out" / "est.cov.csv"));
}

TEST_F(Robust, ImplausibleImuDataIsCaughtWhereItEnters) {
  const std::string c = caseFile();
  const std::string clean = simulate("clean", 60);
  const Result base = run("run " + c + " --data " + clean + " --out " + path("clean.tum"));
  ASSERT_EQ(base.code, 0) << base.err;

  // One row with a gyro of 1e6 rad/s: rejected and named; the estimate as good as without it.
  const std::string spike = simulate("spike", 60);
  int row = 0;
  editRows(spike + "/imu.csv", [&](std::vector<std::string>& v) {
    if (++row == 3000) v[1] = "1e6";
  });
  const Result sp = run("run " + c + " --data " + spike + " --out " + path("spike.tum"));
  expectCatalogued("imu-spike", sp);
  const double rmse0 = rmse3d(base.out), rmse1 = rmse3d(sp.out);
  ASSERT_TRUE(rmse0 > 0 && rmse1 > 0) << base.out << sp.out;
  EXPECT_LT(std::abs(rmse1 - rmse0), 0.1 * rmse0) << "clean " << rmse0 << " m, with the spike " << rmse1 << " m";

  // 10 s of IMU rows removed (30 .. 40 s of the 60 s survey): reported with the file and span,
  // and bridged on the gap model (ImuGapModel): the DVL and pressure updates during and after
  // the gap are weighed against the covariance the gap implies, so the run ends as well as the
  // clean one, and its covariance after the gap is not over-confident.
  const std::string gap = simulate("gap", 60);
  {
    std::ifstream in(gap + "/imu.csv");
    std::string line, out;
    while (std::getline(in, line)) {
      const double t = std::isdigit(static_cast<unsigned char>(line[0])) ? std::stod(line) : -1.0;
      if (!(t > 30.0 && t < 40.0)) out += line + "\n";
    }
    in.close();
    std::ofstream(gap + "/imu.csv") << out;
  }
  const Result g = run("run " + c + " --data " + gap + " --out " + path("gap.tum") + " --cov " + path("gap.cov.csv"));
  expectCatalogued("imu-gap", g);
  const double rmse2 = rmse3d(g.out);
  ASSERT_TRUE(rmse2 > 0) << g.out;
  EXPECT_LT(std::abs(rmse2 - rmse0), 0.1 * rmse0) << "clean " << rmse0 << " m, with the 10 s gap " << rmse2 << " m";
  // The NEES of every pose from the gap's end to the end of the run (per-pose figures of
  // `dvio eval --save`, the filter's own frame): a consistent filter gives a mean of 3 per pose
  // for position and for orientation; over-confidence after the gap would give tens or hundreds
  // (the former one-step propagation: 870 and 517 before it diverged).  The bound is the
  // chi-square 95 % point of 3 degrees of freedom, 7.81, for the mean.
  const Result ev = run("eval --gt " + gap + "/groundtruth.tum --est " + path("gap.tum") + " --cov " +
                        path("gap.cov.csv") + " --save " + path("gap_eval"));
  ASSERT_EQ(ev.code, 0) << ev.err;
  {
    std::ifstream in(path("gap_eval/poses.csv"));
    std::string line;
    ASSERT_TRUE(std::getline(in, line));
    std::vector<std::string> cols;
    {
      std::stringstream ss(line);
      for (std::string f; std::getline(ss, f, ',');) cols.push_back(f);
    }
    const auto col = [&](const std::string& name) {
      return static_cast<size_t>(std::find(cols.begin(), cols.end(), name) - cols.begin());
    };
    const size_t it = col("t"), ip = col("nees_position"), io = col("nees_orientation");
    ASSERT_LT(std::max(ip, io), cols.size()) << line;
    double sp = 0.0, so = 0.0;
    int n = 0;
    while (std::getline(in, line)) {
      std::vector<std::string> f;
      std::stringstream ss(line);
      for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
      if (f.size() != cols.size() || std::stod(f[it]) < 40.0) continue;
      sp += std::stod(f[ip]);
      so += std::stod(f[io]);
      ++n;
    }
    ASSERT_GT(n, 150) << "poses after the gap";
    EXPECT_LT(sp / n, 7.81) << "mean position NEES after the gap over " << n << " poses";
    EXPECT_LT(so / n, 7.81) << "mean orientation NEES after the gap over " << n << " poses";
  }
  expectCatalogued("imu-gap-stop",
                   run("run " + c + " --no-eval --data " + gap + " --out " + path("gap_stop.tum") +
                       " --set filter.imu_gap=stop"));
  EXPECT_FALSE(fs::exists(path("gap_stop.tum"))) << "a stopped run leaves no trajectory under the final name";
}

TEST_F(Robust, StreamsOnAnotherClockAreErrorsBeforeTheRun) {
  const std::string c = caseFile();
  const std::string ns = simulate("ns", 10);
  editRows(ns + "/dvl.csv", [](std::vector<std::string>& v) { v[0] = num(std::stod(v[0]) * 1e9); });
  expectCatalogued("time-units", run("run " + c + " --data " + ns));

  const std::string late = simulate("late", 10);
  editRows(late + "/pressure.csv", [](std::vector<std::string>& v) { v[0] = num(std::stod(v[0]) + 1000.0); });
  expectCatalogued("no-overlap", run("run " + c + " --data " + late));

  const std::string big = simulate("big", 10);
  for (const char* f : {"imu.csv", "dvl.csv", "dvl_beams.csv", "pressure.csv"})
    editRows(big + "/" + f, [](std::vector<std::string>& v) { v[0] = num(std::stod(v[0]) + 3e13); });
  expectCatalogued("stamps-huge", run("run " + c + " --data " + big + " --set output.rate=1000"));
}
