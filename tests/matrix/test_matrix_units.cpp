// Unit tests of the pieces behind `dvio matrix` and `dvio sweep` (apps/dvio/matrix_*, sweep_*):
// seed lists, the grid and its cartesian product, CSV quoting, mean/std, the run verdict, the
// child-process pool (exit codes, signals, timeouts, the job bound), the baseline rules, the sweep
// plan's keys and the manifest.  Expectations are worked out by hand or by an independent route.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include <opencv2/imgproc.hpp>

#include "dvio/error.hpp"
#include "dvio/eval/plot.hpp"
#include "dvio/runtime/config.hpp"
#include "matrix_baseline.hpp"
#include "matrix_common.hpp"
#include "matrix_report.hpp"
#include "sweep_plan.hpp"

#include "cli_test_fixture.hpp"

namespace dvio::app {
namespace {

namespace fs = std::filesystem;

class TempDir : public dvio::test::CliTest {};

// ------------------------------------------------------------------ seeds, grid
TEST(Seeds, RangesListsAndErrors) {
  EXPECT_EQ(parseSeeds("1-5"), (std::vector<long>{1, 2, 3, 4, 5}));
  EXPECT_EQ(parseSeeds("3"), (std::vector<long>{3}));
  EXPECT_EQ(parseSeeds("1,3,7"), (std::vector<long>{1, 3, 7}));
  EXPECT_EQ(parseSeeds("2-4,9"), (std::vector<long>{2, 3, 4, 9}));
  EXPECT_THROW(parseSeeds("5-1"), UsageError);
  EXPECT_THROW(parseSeeds("1,x"), UsageError);
  EXPECT_THROW(parseSeeds(""), UsageError);
  EXPECT_THROW(parseSeeds("1,2,1"), UsageError);
  try {
    parseSeeds("1-q");
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("--seeds '1-q'"), std::string::npos) << e.what();
  }
}

TEST(Grid, SplitsAtTopLevelCommasOnly) {
  EXPECT_EQ(splitTopLevel("0.01,0.09"), (std::vector<std::string>{"0.01", "0.09"}));
  EXPECT_EQ(splitTopLevel("[0.1,0.1,0.1],[0.2,0.2,0.2]"), (std::vector<std::string>{"[0.1,0.1,0.1]", "[0.2,0.2,0.2]"}));
  EXPECT_EQ(splitTopLevel("~,{}"), (std::vector<std::string>{"~", "{}"}));
  EXPECT_EQ(splitTopLevel("{a: 1, b: [2,3]},'x,y'"), (std::vector<std::string>{"{a: 1, b: [2,3]}", "'x,y'"}));

  const GridAxis a = parseGridAxis("plugins.keyframe=~, {}");
  EXPECT_EQ(a.key, "plugins.keyframe");
  EXPECT_EQ(a.values, (std::vector<std::string>{"~", "{}"}));
  EXPECT_THROW(parseGridAxis("novalue"), UsageError);
  EXPECT_THROW(parseGridAxis("=1,2"), UsageError);
  EXPECT_THROW(parseGridAxis("k=1,,2"), UsageError);
  EXPECT_THROW(parseGridAxis("k=1,1"), UsageError);
}

TEST(Grid, CartesianProductFirstAxisSlowest) {
  const auto p = cartesianProduct({{"a", {"1", "2"}}, {"b", {"x", "y", "z"}}});
  ASSERT_EQ(p.size(), 6u);
  EXPECT_EQ(p[0], (ParamSet{{"a", "1"}, {"b", "x"}}));
  EXPECT_EQ(p[2], (ParamSet{{"a", "1"}, {"b", "z"}}));
  EXPECT_EQ(p[3], (ParamSet{{"a", "2"}, {"b", "x"}}));
  std::set<ParamSet> distinct(p.begin(), p.end());
  EXPECT_EQ(distinct.size(), 6u);
  EXPECT_EQ(cartesianProduct({}).size(), 1u);  // no axis: the base config once
}

TEST(Slurm, ArrayRanges) {
  EXPECT_EQ(arrayRanges({0, 1, 2, 5, 7, 8}), "0-2,5,7-8");
  EXPECT_EQ(arrayRanges({4}), "4");
  EXPECT_EQ(arrayRanges({}), "");
}

// ------------------------------------------------------------------ formatting
TEST(Format, CsvFieldsRoundTrip) {
  const std::vector<std::string> fields = {"plain", "a,b", "say \"hi\"", "", "failed at t = 1.00 s: x, y"};
  std::string line;
  for (std::size_t i = 0; i < fields.size(); ++i) line += (i ? "," : "") + csvField(fields[i]);
  EXPECT_EQ(splitCsvLine(line), fields);
  EXPECT_EQ(csvField("a,b"), "\"a,b\"");
  EXPECT_EQ(csvNumber(std::nan("")), "");
  EXPECT_EQ(std::stod(csvNumber(0.1234567891234)), std::stod("0.123456789"));
}

TEST(Format, MeanAndSampleStd) {
  // 1, 2, 3, 4: mean 2.5, sample variance ((1.5² + 0.5²) * 2) / 3 = 5/3.
  const MeanStd m = meanStd({1.0, 2.0, std::nan(""), 3.0, 4.0});
  EXPECT_EQ(m.n, 4u);
  EXPECT_DOUBLE_EQ(m.mean, 2.5);
  EXPECT_DOUBLE_EQ(m.std, std::sqrt(5.0 / 3.0));
  EXPECT_EQ(formatMeanStd(m), "2.500 ± 1.291");
  EXPECT_EQ(formatMeanStd(meanStd({0.25})), "0.250");
  EXPECT_EQ(formatMeanStd(meanStd({})), "–");
  EXPECT_EQ(mdCell("a|b\nc"), "a\\|b c");
}

TEST(Format, Fnv1aKnownVectors) {
  // Published FNV-1a 64-bit test vectors.
  EXPECT_EQ(fnv1a64(""), 0xcbf29ce484222325ull);
  EXPECT_EQ(fnv1a64("a"), 0xaf63dc4c8601ec8cull);
  EXPECT_EQ(fnv1a64("foobar"), 0x85944171f73967e8ull);
}

TEST(Format, ShellQuoteSurvivesBash) {
  const std::string s = "it's a $HOME `x` \"y\"";
  const std::string cmd = "printf '%s' " + shellQuote(s);
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  char buf[256] = {};
  const std::size_t n = std::fread(buf, 1, sizeof(buf) - 1, p);
  ::pclose(p);
  EXPECT_EQ(std::string(buf, n), s);
}

// ------------------------------------------------------------------ run verdicts
TEST_F(TempDir, RunJsonAndVerdicts) {
  const std::string ok = write("ok.json", R"({
  "config": "c.yaml", "ok": true, "fail_time": 0, "failure": "", "wall_seconds": 1.5, "end_time": 60,
  "report": {}, "ate": { "rmse_x_m": 0.3, "rmse_y_m": 0.1, "xy_paper_m": 0.2, "rmse_planar_m": 0.316, "rmse_3d_m": null }
})");
  const RunRecord r = readRunJson(ok);
  ASSERT_TRUE(r.present);
  EXPECT_TRUE(r.ok);
  EXPECT_TRUE(r.has_ate);
  EXPECT_DOUBLE_EQ(r.rmse_x, 0.3);
  EXPECT_DOUBLE_EQ(r.xy_paper, 0.2);
  EXPECT_TRUE(std::isnan(r.rmse_3d));
  EXPECT_DOUBLE_EQ(r.wall_seconds, 1.5);
  EXPECT_EQ(judgeRun(0, 0, false, 0, r, "").message, "ok");
  // A run that ended 'ok, with warnings' (docs/reliability.md) is ok, and its report row says why.
  const std::string warned = write("warned.json", R"({"ok": true, "status": "ok, with warnings",
  "warnings": ["dvl_velocity: 31 % of its 353 updates were rejected", "pressure: mean NIS 4.0"], "ate": null})");
  const RunVerdict w = judgeRun(0, 0, false, 0, readRunJson(warned), "");
  EXPECT_TRUE(w.ok);
  EXPECT_EQ(w.message,
            "ok, with warnings: dvl_velocity: 31 % of its 353 updates were rejected; pressure: mean NIS 4.0");

  const std::string bad =
      write("bad.json", R"({"ok": false, "fail_time": 35.25, "failure": "diverged: speed 6 m/s", "ate": null})");
  const RunVerdict v =
      judgeRun(1, 0, false, 0, readRunJson(bad), "dvio: c.yaml: run failed at t = 35.25 s: diverged\n");
  EXPECT_FALSE(v.ok);
  EXPECT_DOUBLE_EQ(v.fail_time, 35.25);
  EXPECT_EQ(v.message, "failed at t = 35.25 s: diverged: speed 6 m/s");

  // Rejected before the run: the message is stderr's last "dvio: " sentence.
  const RunVerdict rej = judgeRun(1, 0, false, 0, readRunJson((dir_ / "none.json").string()),
                                  "warning: something\ndvio: c.yaml:4: unknown key 'x'.\n");
  EXPECT_EQ(rej.message, "failed: c.yaml:4: unknown key 'x'.");
  EXPECT_TRUE(std::isnan(rej.fail_time));

  EXPECT_NE(judgeRun(-1, 11, false, 0, RunRecord{}, "").message.find("crashed (signal 11"), std::string::npos);
  EXPECT_EQ(judgeRun(-1, 9, true, 30, RunRecord{}, "").message, "failed: timed out after 30 s (killed)");
  // Exit 0 without a summary is not a success.
  EXPECT_FALSE(judgeRun(0, 0, false, 0, RunRecord{}, "").ok);
  // A truncated JSON file reads as absent.
  EXPECT_FALSE(readRunJson(write("cut.json", "{\"ok\": true, \"ate\": {")).present);
}

// ------------------------------------------------------------------ child processes
TEST_F(TempDir, ChildrenExitCodesSignalsAndTimeouts) {
  auto sh = [&](const std::string& script, double timeout = 0.0) {
    ChildSpec s;
    s.argv = {"/bin/sh", "-c", script};
    s.cwd = dir_.string();
    s.stdout_path = (dir_ / ("out" + std::to_string(std::hash<std::string>{}(script)))).string();
    s.timeout_s = timeout;
    return s;
  };
  const std::vector<ChildSpec> specs = {sh("exit 0"),          sh("exit 3"),
                                        sh("kill -SEGV $$"),   sh("sleep 20", 0.3),
                                        sh("pwd > where.txt"), ChildSpec{{"/nonexistent/prog"}, "", "", "", 0.0}};
  std::vector<ChildOutcome> out(specs.size());
  std::vector<int> seen(specs.size(), 0);
  runChildren(specs, 3, [&](std::size_t i, const ChildOutcome& o) {
    out[i] = o;
    ++seen[i];
  });
  for (int s : seen) EXPECT_EQ(s, 1);
  EXPECT_TRUE(out[0].ok());
  EXPECT_EQ(out[1].exit_code, 3);
  EXPECT_EQ(out[2].signal, SIGSEGV);
  EXPECT_TRUE(out[3].timed_out);
  EXPECT_LT(out[3].wall_s, 10.0);  // killed, not waited for
  EXPECT_EQ(out[5].exit_code, 127);
  std::ifstream where(dir_ / "where.txt");
  std::string cwd;
  std::getline(where, cwd);
  EXPECT_EQ(fs::canonical(cwd), fs::canonical(dir_));
}

TEST_F(TempDir, ChildPoolNeverExceedsItsJobBound) {
  // Each child appends "+" when it starts and "-" when it ends to one log (O_APPEND writes of one
  // byte are atomic); replaying the log gives the largest number alive at once.
  const std::string log = (dir_ / "log").string();
  std::vector<ChildSpec> specs;
  for (int i = 0; i < 6; ++i)
    specs.push_back({{"/bin/sh", "-c", "printf + >> " + log + "; sleep 0.6; printf - >> " + log}, "", "", "", 0.0});
  runChildren(specs, 2, {});
  std::ifstream f(log);
  std::string s((std::istreambuf_iterator<char>(f)), {});
  ASSERT_EQ(s.size(), 12u) << s;
  int alive = 0, most = 0;
  for (char c : s) {
    alive += c == '+' ? 1 : -1;
    most = std::max(most, alive);
  }
  EXPECT_EQ(most, 2) << s;  // bounded by --jobs, and the pool does run two at once
}

// ------------------------------------------------------------------ baseline rules
TEST(Baseline, RegressionRules) {
  BaselineScenario sc;
  sc.name = "features";
  sc.expect = {{"case01", true, 0.20, 0.30},
               {"case02", true, 0.40, 0.5},
               {"case07", false, std::nan(""), std::nan("")},
               {"case09", true, 1.0, 1.0}};
  auto res = [](const std::string& n, std::size_t ok, double xy) {
    CaseResult r;
    r.name = n;
    r.runs = 1;
    r.ok = ok;
    r.xy_paper = xy;
    if (!ok) r.first_failure = "seed 1: failed at t = 3.00 s: diverged";
    return r;
  };
  // Within 25 %: 0.249 < 0.25 and 0.499 < 0.5.
  BaselineCheck c = compareWithBaseline(
      {res("case01", 1, 0.249), res("case02", 1, 0.499), res("case07", 0, std::nan("")), res("case09", 1, 1.0)}, sc,
      0.25);
  EXPECT_TRUE(c.passed()) << c.report("features");

  // +26 % fails and names the case; a case that used to succeed and fails is a regression too.
  c = compareWithBaseline(
      {res("case01", 1, 0.252), res("case02", 1, 0.4), res("case07", 0, std::nan("")), res("case09", 0, std::nan(""))},
      sc, 0.25);
  ASSERT_EQ(c.regressions.size(), 2u) << c.report("features");
  EXPECT_NE(c.regressions[0].find("case01: XY RMSE 0.252 m exceeds the baseline 0.200 m"), std::string::npos);
  EXPECT_NE(c.regressions[1].find("case09 used to succeed"), std::string::npos);
  EXPECT_NE(c.regressions[1].find("diverged"), std::string::npos);

  // Not regressions: a new case, a case that now succeeds, a large improvement, a case not run.
  c = compareWithBaseline({res("case01", 1, 0.1), res("case07", 1, 2.0), res("case11", 1, 0.3)}, sc, 0.25);
  EXPECT_TRUE(c.passed());
  EXPECT_EQ(c.notes.size(), 5u) << c.report("features");  // better, now succeeds, new, 2 not run
}

TEST_F(TempDir, BaselineFileRoundTripAndErrors) {
  Baseline b;
  b.tolerance = 0.3;
  BaselineScenario s;
  s.name = "render";
  s.seeds = "1-2";
  s.duration = 40;
  s.camera = "render";
  s.all_cases = false;
  s.cases = {"case01"};
  s.timeout = 120;
  s.expect = {{"case01", true, 0.123456, 0.2}, {"case07", false, std::nan(""), std::nan("")}};
  b.scenarios = {s};
  const std::string p = write("b.yaml", formatBaseline(b));
  const Baseline r = readBaseline(p);
  EXPECT_DOUBLE_EQ(r.tolerance, 0.3);
  ASSERT_NE(r.find("render"), nullptr);
  const BaselineScenario& t = *r.find("render");
  EXPECT_EQ(t.seeds, "1-2");
  EXPECT_DOUBLE_EQ(t.duration, 40);
  EXPECT_EQ(t.camera, "render");
  EXPECT_FALSE(t.all_cases);
  EXPECT_EQ(t.cases, (std::vector<std::string>{"case01"}));
  EXPECT_DOUBLE_EQ(t.timeout, 120);
  ASSERT_EQ(t.expect.size(), 2u);
  EXPECT_TRUE(t.expect[0].ok);
  EXPECT_DOUBLE_EQ(t.expect[0].xy_rmse, 0.123456);
  EXPECT_FALSE(t.expect[1].ok);

  auto err = [&](const std::string& text) {
    try {
      readBaseline(write("e.yaml", text));
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(err("scenarios:\n  f:\n    expect:\n      case01: { status: ok }\n").find("e.yaml:4"), std::string::npos);
  EXPECT_NE(err("scenarios:\n  f:\n    expect:\n      case01: { status: good, xy_rmse: 1 }\n").find("status"),
            std::string::npos);
  EXPECT_NE(err("tolerance: 0.25\nscenarios:\n  f:\n    durration: 3\n").find("did you mean 'duration'"),
            std::string::npos);
  EXPECT_THROW(readBaseline((dir_ / "missing.yaml").string()), InputError);
}

// ------------------------------------------------------------------ sweep plan
TEST_F(TempDir, SweepPlanKeysConfigsAndManifest) {
  fs::create_directories(dir_ / "myplugins");
  const std::string base = write("base.yaml",
                                 "plugin_path: [myplugins]\ninit: { type: dvl_imu_init }\n"
                                 "plugins: { dvl_velocity: { sigma: [0.05, 0.05, 0.05] }, pressure: {} }\n");
  SweepDefinition def;
  def.base = base;
  def.grid = {parseGridAxis("plugins.dvl_velocity.sigma.0=0.05,0.1"), parseGridAxis("plugins.pressure=~,{}")};
  def.datasets = {{"1", "synthetic:icewater?seed=1"}, {"2", "synthetic:icewater?seed=2"}};
  const SweepPlan p = planSweep(def);
  ASSERT_EQ(p.runs.size(), 8u);
  ASSERT_EQ(p.points.size(), 4u);
  EXPECT_EQ(p.param_names, (std::vector<std::string>{"plugins.dvl_velocity.sigma.0", "plugins.pressure"}));
  std::set<std::string> keys;
  for (const auto& r : p.runs) keys.insert(r.key);
  EXPECT_EQ(keys.size(), 8u);

  // Task 0: sigma.0 = 0.05, pressure removed, seed 1.  Task 3: sigma.0 = 0.05, pressure {}, seed 2.
  EXPECT_EQ(p.runs[0].seed, "1");
  EXPECT_EQ(p.points[0].plugins.size(), 1u);  // `~` dropped the pressure instance
  EXPECT_EQ(p.points[1].plugins.size(), 2u);
  EXPECT_EQ(p.runs[3].params, (ParamSet{{"plugins.dvl_velocity.sigma.0", "0.05"}, {"plugins.pressure", "{}"}}));
  // Each run's config stands alone: its dataset is in it, plugin_path is absolute, and read back
  // it gives the overridden values.
  const std::string cfg = write("run3.yaml", p.runs[5].config_yaml);
  const RunConfig rc = loadRunConfig(cfg, {});
  EXPECT_EQ(rc.dataset, "synthetic:icewater?seed=2");
  ASSERT_EQ(rc.plugin_path.size(), 1u);
  EXPECT_EQ(fs::path(rc.plugin_path[0]), (dir_ / "myplugins").lexically_normal());
  ASSERT_EQ(rc.plugins.size(), 1u);
  EXPECT_EQ(asDoubleList(*rc.plugins[0].section.find("sigma"), "sigma"), (std::vector<double>{0.1, 0.05, 0.05}));

  // Keys are stable, and change when anything the result depends on changes.
  EXPECT_EQ(planSweep(def).runs[5].key, p.runs[5].key);
  SweepDefinition other = def;
  other.align_window = 60;
  EXPECT_NE(planSweep(other).runs[5].key, p.runs[5].key);
  // The key follows the effective configuration, not the file's text: a pressure section that the
  // grid replaces (~ or {}) everywhere changes no run, a changed DVL sigma changes every run.
  write("base.yaml",
        "plugin_path: [myplugins]\ninit: { type: dvl_imu_init }\n"
        "plugins: { dvl_velocity: { sigma: [0.05, 0.05, 0.05] }, pressure: { sigma: 9 } }\n");
  const SweepPlan same = planSweep(def);
  for (std::size_t i = 0; i < p.runs.size(); ++i) EXPECT_EQ(same.runs[i].key, p.runs[i].key) << i;
  write("base.yaml",
        "plugin_path: [myplugins]\ninit: { type: dvl_imu_init }\n"
        "plugins: { dvl_velocity: { sigma: [0.05, 0.07, 0.05] }, pressure: {} }\n");
  const SweepPlan changed = planSweep(def);
  for (std::size_t i = 0; i < p.runs.size(); ++i) EXPECT_NE(changed.runs[i].key, p.runs[i].key) << i;

  // Manifest round trip; a damaged manifest names file and line.
  const std::string m = write("manifest.tsv", formatManifest(p));
  const SweepPlan back = readManifest(m);
  ASSERT_EQ(back.runs.size(), p.runs.size());
  for (std::size_t i = 0; i < p.runs.size(); ++i) {
    EXPECT_EQ(back.runs[i].key, p.runs[i].key);
    EXPECT_EQ(back.runs[i].seed, p.runs[i].seed);
    EXPECT_EQ(back.runs[i].dataset, p.runs[i].dataset);
    EXPECT_EQ(back.runs[i].params, p.runs[i].params);
  }
  std::string text = formatManifest(p);
  text.replace(text.find("\n3\t"), 3, "\nx\t");
  try {
    readManifest(write("bad.tsv", text));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.tsv:6: field 'task'"), std::string::npos) << e.what();
  }

  // Two spellings of one value are one run: refused rather than run twice.
  SweepDefinition dup = def;
  dup.grid = {parseGridAxis("plugins.dvl_velocity.sigma=[0.1,0.1,0.1],[0.1, 0.1, 0.1]")};
  EXPECT_THROW(planSweep(dup), UsageError);
}

TEST_F(TempDir, StatusFileRoundTrip) {
  ChildOutcome o;
  o.exit_code = 1;
  o.wall_s = 2.5;
  const std::string p = write("status", formatStatus(o, 30));
  const RunStatus s = readStatus(p);
  EXPECT_TRUE(s.present);
  EXPECT_EQ(s.exit_code, 1);
  EXPECT_EQ(s.signal, 0);
  EXPECT_FALSE(s.timed_out);
  EXPECT_DOUBLE_EQ(s.timeout_s, 30);
  EXPECT_DOUBLE_EQ(s.process_seconds, 2.5);
  EXPECT_FALSE(readStatus((dir_ / "nothing").string()).present);
}

// ------------------------------------------------------------------ the report
namespace {
MatrixCell cell(const std::string& c, const std::string& d, double x, double y) {
  MatrixCell m;
  m.case_name = c;
  m.dataset_label = d;
  m.verdict.ok = true;
  m.verdict.message = "ok";
  eval::EvalResult r;
  r.rmse_x = x;
  r.rmse_y = y;
  r.xy_paper = 0.5 * (x + y);
  r.rmse_planar = std::sqrt(x * x + y * y);
  r.n_pairs = 100;
  m.ate = r;
  return m;
}
}  // namespace

TEST(Report, TableTwoIsMeanAndSpreadPerCaseAndFailuresAreRows) {
  MatrixInfo info;
  info.cases = {"case01", "case07"};
  info.datasets = {"seed 1", "seed 2"};
  info.datasets_line = "Datasets: two seeds.";
  info.alignment_line = "Aligned.";
  std::vector<MatrixCell> cells = {cell("case01", "seed 1", 0.3, 0.1), cell("case01", "seed 2", 0.5, 0.3)};
  MatrixCell f;
  f.case_name = "case07";
  f.dataset_label = "seed 1";
  f.verdict = judgeRun(1, 0, false, 0, RunRecord{}, "dvio: c.yaml: diverged, badly | really\n");
  cells.push_back(f);
  MatrixCell f2 = f;
  f2.dataset_label = "seed 2";
  cells.push_back(f2);

  // case01: X 0.3, 0.5 -> 0.400 ± 0.141 (sample std |a-b|/sqrt 2); Y 0.1, 0.3 -> 0.200 ± 0.141;
  // X-Y 0.2, 0.4 -> 0.300 ± 0.141.
  const std::string t = formatTableII(info, cells);
  EXPECT_NE(t.find("| RMSE(X) | 0.400 ± 0.141 | failed |"), std::string::npos) << t;
  EXPECT_NE(t.find("| RMSE(Y) | 0.200 ± 0.141 | failed |"), std::string::npos) << t;
  EXPECT_NE(t.find("the paper's | 0.300 ± 0.141 | failed |"), std::string::npos) << t;
  EXPECT_NE(t.find("| runs ok | 2/2 | 0/2 |"), std::string::npos) << t;
  const std::string md = formatMatrixMarkdown(info, cells);
  EXPECT_NE(md.find("| case07 | seed 2 | failed: c.yaml: diverged, badly \\| really |"), std::string::npos) << md;

  const auto results = caseResults(info, cells);
  ASSERT_EQ(results.size(), 2u);
  EXPECT_TRUE(results[0].succeeded());
  EXPECT_DOUBLE_EQ(results[0].xy_paper, 0.3);
  EXPECT_FALSE(results[1].succeeded());
  EXPECT_EQ(results[1].first_failure, "seed 1: failed: c.yaml: diverged, badly | really");

  // CSV: header + one row per cell; the message with a comma stays one field.
  std::stringstream csv(formatMatrixCsv(cells));
  std::string line;
  std::vector<std::vector<std::string>> rows;
  while (std::getline(csv, line)) rows.push_back(splitCsvLine(line));
  ASSERT_EQ(rows.size(), 5u);
  EXPECT_EQ(rows[0], matrixCsvColumns());
  for (const auto& r : rows) EXPECT_EQ(r.size(), matrixCsvColumns().size());
  EXPECT_EQ(rows[3][4], "failed");
  EXPECT_EQ(rows[3][5], "failed: c.yaml: diverged, badly | really");
  EXPECT_DOUBLE_EQ(std::stod(rows[2][9]), 0.4);  // xy_paper_m of case01 seed 2
  EXPECT_EQ(rows[3][9], "");
}


// ------------------------------------------------------------------ not applicable (issue 26 item 1's interface)
TEST_F(TempDir, ExitThreeIsNotApplicableNeitherOkNorFailed) {
  // `dvio run` exits 3 when the case needs a stream the recording lacks; its JSON names the reason.
  const std::string na = write("na.json", R"({"config": "case01.yaml", "ok": false, "not_applicable": "no camera in seg2",
  "fail_time": null, "failure": "", "ate": null})");
  const RunRecord rec = readRunJson(na);
  ASSERT_TRUE(rec.present);
  EXPECT_EQ(rec.not_applicable, "no camera in seg2");
  const RunVerdict v = judgeRun(3, 0, false, 0, rec, "dvio: case01.yaml: the visual_msckf plugin needs a camera.\n");
  EXPECT_TRUE(v.not_applicable);
  EXPECT_FALSE(v.ok);
  EXPECT_FALSE(v.failed());
  EXPECT_EQ(v.message, "n/a (no camera in seg2)");
  EXPECT_EQ(v.status(), "n/a");
  // Without a JSON the sentence on stderr is the reason (its full stop dropped).
  const RunVerdict s = judgeRun(3, 0, false, 0, RunRecord{},
                                "warning: x\ndvio: case01.yaml: the visual_msckf plugin needs a camera stream, which "
                                "seg2 does not have.\n");
  EXPECT_TRUE(s.not_applicable);
  EXPECT_EQ(s.message, "n/a (case01.yaml: the visual_msckf plugin needs a camera stream, which seg2 does not have)");
  // A run killed by its time limit or a signal failed, whatever it would have exited with.
  EXPECT_TRUE(judgeRun(3, 0, true, 5, rec, "").failed());
  EXPECT_TRUE(judgeRun(-1, 11, false, 0, rec, "").failed());
  // Exit 1 with the same JSON is a failure, not n/a.
  EXPECT_TRUE(judgeRun(1, 0, false, 0, rec, "dvio: failed\n").failed());
  // The status words of the tables.
  RunVerdict ok = judgeRun(0, 0, false, 0, readRunJson(write("ok.json", R"({"ok": true, "warnings": []})")), "");
  EXPECT_EQ(ok.status(), "ok");
  ok = judgeRun(0, 0, false, 0, readRunJson(write("w.json", R"({"ok": true, "warnings": ["pressure: NIS"]})")), "");
  EXPECT_EQ(ok.status(), "ok, with warnings");
  EXPECT_TRUE(ok.ok);
}

namespace {
MatrixCell notApplicable(const std::string& c, const std::string& d, const std::string& why) {
  MatrixCell m;
  m.case_name = c;
  m.dataset_label = d;
  RunRecord rec;
  rec.present = true;
  rec.not_applicable = why;
  m.verdict = judgeRun(3, 0, false, 0, rec, "");
  return m;
}
}  // namespace

TEST(Report, NotApplicableCellsAreCountedApartFromFailures) {
  MatrixInfo info;
  info.cases = {"case06", "case01", "case03"};
  info.datasets = {"seg1", "seg2"};
  std::vector<MatrixCell> cells = {cell("case06", "seg1", 0.3, 0.1),
                                   cell("case06", "seg2", 0.5, 0.3),
                                   notApplicable("case01", "seg1", "no camera in seg1"),
                                   notApplicable("case01", "seg2", "no camera in seg2"),
                                   cell("case03", "seg1", 0.2, 0.2),
                                   notApplicable("case03", "seg2", "no camera in seg2")};
  const std::string t = formatTableII(info, cells);
  EXPECT_NE(t.find("| RMSE(X) | 0.400 ± 0.141 | n/a (no camera in seg1, seg2) | 0.200 |"),
            std::string::npos)
      << t;
  // runs ok: the runs that succeeded of those that apply; n/a runs are neither.
  EXPECT_NE(t.find("| runs ok | 2/2 | n/a | 1/1, 1 n/a |"), std::string::npos) << t;
  const std::string md = formatMatrixMarkdown(info, cells);
  EXPECT_NE(md.find("| case01 | seg2 | n/a (no camera in seg2) |"), std::string::npos) << md;

  std::stringstream csv(formatMatrixCsv(cells));
  std::string line;
  std::vector<std::vector<std::string>> rows;
  while (std::getline(csv, line)) rows.push_back(splitCsvLine(line));
  ASSERT_EQ(rows.size(), 7u);
  EXPECT_EQ(rows[4][4], "n/a");
  EXPECT_EQ(rows[4][5], "n/a (no camera in seg2)");
  EXPECT_EQ(rows[4][9], "");  // no figures

  const auto results = caseResults(info, cells);
  ASSERT_EQ(results.size(), 3u);
  EXPECT_TRUE(results[0].succeeded());
  EXPECT_TRUE(results[1].allNotApplicable());
  EXPECT_FALSE(results[1].succeeded());
  EXPECT_EQ(results[1].not_applicable, 2u);
  EXPECT_EQ(results[1].first_failure, "");
  EXPECT_TRUE(results[2].succeeded());  // it ran where it applies
  EXPECT_EQ(results[2].applicable(), 1u);

  // In a baseline: n/a is a status of its own; a case that used to succeed and no longer
  // applies regresses, one that stays n/a passes.
  const auto entries = baselineEntries(results);
  ASSERT_EQ(entries.size(), 3u);
  EXPECT_TRUE(entries[1].not_applicable);
  EXPECT_FALSE(entries[1].ok);
  BaselineScenario sc;
  sc.name = "real";
  sc.expect = entries;
  EXPECT_TRUE(compareWithBaseline(results, sc, 0.25).passed());
  sc.expect[1] = {"case01", true, 0.3, 0.4};
  const BaselineCheck c = compareWithBaseline(results, sc, 0.25);
  ASSERT_EQ(c.regressions.size(), 1u);
  EXPECT_NE(c.regressions[0].find("case01 used to succeed (XY RMSE 0.300 m) and now does not apply: seg1: no camera"),
            std::string::npos)
      << c.regressions[0];
}

TEST_F(TempDir, BaselineReadsAndWritesNotApplicable) {
  Baseline b;
  BaselineScenario s;
  s.name = "real";
  s.expect = {{"case01", false, std::nan(""), std::nan(""), true}, {"case06", true, 1.2, 1.9}};
  b.scenarios = {s};
  const std::string text = formatBaseline(b);
  EXPECT_NE(text.find("case01: { status: n/a }"), std::string::npos) << text;
  const Baseline r = readBaseline(write("b.yaml", text));
  ASSERT_NE(r.find("real"), nullptr);
  EXPECT_TRUE(r.find("real")->expect[0].not_applicable);
  EXPECT_FALSE(r.find("real")->expect[1].not_applicable);
}

// ------------------------------------------------------------------ the matrix figures (issue 26 item 3)
namespace {
/// A run's evaluation whose aligned estimate is `est` (x, y) on a ground truth along y = 0.
eval::EvalResult drawnRun(const std::vector<Vec3>& est, double t0) {
  eval::EvalResult r;
  for (std::size_t i = 0; i < est.size(); ++i) {
    eval::PoseError e;
    e.t = t0 + static_cast<double>(i);
    e.p_gt = Vec3(static_cast<double>(i), 0.0, 0.0);
    e.p_est = est[i];
    e.e_p = e.p_est - e.p_gt;
    e.in_window = i < 5;
    r.poses.push_back(e);
  }
  r.n_pairs = est.size();
  return r;
}

MatrixCell failedCell(const std::string& c, const std::string& d, double fail_time, const std::vector<Vec3>& est) {
  MatrixCell m;
  m.case_name = c;
  m.dataset_label = d;
  RunRecord rec;
  rec.present = true;
  rec.failure = "diverged: speed 482.80 m/s";
  rec.fail_time = fail_time;
  m.verdict = judgeRun(1, 0, false, 0, rec, "");
  m.partial = drawnRun(est, 1000.0);
  return m;
}
}  // namespace

TEST(Figures, EveryRunFailedStillDrawsTheGroundTruthAndEachRunUpToItsFailure) {
  MatrixInfo info;
  info.cases = {"case06", "case01"};
  std::vector<StampedPose> gt;
  for (int i = 0; i <= 100; ++i) {
    StampedPose p;
    p.t = 1000.0 + i;
    p.p = Vec3(i, 0.0, 0.0);
    gt.push_back(p);
  }
  // case06 follows the ground truth for 30 s; case01 drifts 1 m/s sideways, then diverges to
  // kilometres in its last poses.
  std::vector<Vec3> a, b;
  for (int i = 0; i <= 30; ++i) a.emplace_back(i, 0.5, 0.0);
  for (int i = 0; i <= 40; ++i) b.emplace_back(i, i < 38 ? 1.0 * i : 1e4 * i, 0.0);
  const std::vector<MatrixCell> cells = {failedCell("case06", "seg1", 1030.0, a), failedCell("case01", "seg1", 1040.0, b),
                                         cell("case06", "seg2", 0.1, 0.1)};
  const MatrixFigure top = matrixTopView(info, cells, "seg1", gt);
  ASSERT_EQ(top.series.size(), 3u);
  EXPECT_EQ(top.series[0].kind, FigureSeries::Kind::kGroundTruth);
  EXPECT_EQ(top.series[0].x.size(), gt.size());
  EXPECT_DOUBLE_EQ(top.series[0].x.back(), 100.0);
  EXPECT_EQ(top.series[1].label, "case06: failed at t = 1030.00 s");
  EXPECT_EQ(top.series[1].kind, FigureSeries::Kind::kFailed);
  EXPECT_TRUE(top.series[1].failure_marker);
  EXPECT_EQ(top.series[1].x.size(), a.size());  // up to the failure, every pose
  EXPECT_DOUBLE_EQ(top.series[1].x.back(), 30.0);
  EXPECT_EQ(top.series[2].label, "case01: failed at t = 1040.00 s");
  EXPECT_DOUBLE_EQ(top.series[2].y.back(), 4e5);
  EXPECT_NE(top.title.find("every run failed"), std::string::npos) << top.title;
  // The area is the ground truth's, widened by the failed runs only as far as half its span: the
  // divergence does not shrink the rest to a dot.
  EXPECT_DOUBLE_EQ(top.x0, 0.0);
  EXPECT_DOUBLE_EQ(top.x1, 100.0);
  EXPECT_DOUBLE_EQ(top.y1, 50.0);
  // The CSV carries the same points; the failure marker is the last point of each failed run.
  std::stringstream csv(formatFigureCsv(top));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "series,label,kind,x_m,y_m,failure");
  std::size_t rows = 0, markers = 0;
  std::vector<std::string> last;
  while (std::getline(csv, line)) {
    const auto f = splitCsvLine(line);
    ++rows;
    if (f[5] == "1") {
      ++markers;
      last = f;
    }
  }
  EXPECT_EQ(rows, gt.size() + a.size() + b.size());
  EXPECT_EQ(markers, 2u);
  EXPECT_EQ(last[1], "case01: failed at t = 1040.00 s");
  EXPECT_EQ(std::stod(last[4]), 4e5);

  // Drawn: the ground truth's colour is there in quantity, and so are both runs' (the legend's
  // samples alone are far fewer pixels).
  const cv::Mat img = drawMatrixFigure(top);
  auto count = [&img](const cv::Scalar& c) {
    cv::Mat mask;
    cv::inRange(img, c - cv::Scalar(12, 12, 12), c + cv::Scalar(12, 12, 12), mask);
    return cv::countNonZero(mask);
  };
  EXPECT_GT(count(eval::kGtColor), 2000);
  EXPECT_GT(count(eval::seriesColor(0)), 600);
  EXPECT_GT(count(eval::seriesColor(1)), 600);

  // The errors figure: time from the ground truth's first pose (1000 s), the failed runs up to
  // their failure, the value axis not stretched to the divergence.
  const MatrixFigure err = matrixErrorFigure(info, cells, "seg1", 1000.0);
  ASSERT_EQ(err.series.size(), 2u);
  EXPECT_DOUBLE_EQ(err.series[0].x.front(), 0.0);
  EXPECT_DOUBLE_EQ(err.series[0].x.back(), 30.0);
  EXPECT_TRUE(err.series[1].failure_marker);
  EXPECT_NE(err.xlabel.find("time since the ground truth's first pose (t = 1000.00 s)"), std::string::npos);
  EXPECT_LT(err.y1, 100.0);
  EXPECT_FALSE(drawMatrixFigure(err).empty());

  // No run at all on a dataset: the ground truth alone, and the title says so.
  const MatrixFigure none = matrixTopView(info, {}, "seg3", gt);
  ASSERT_EQ(none.series.size(), 1u);
  EXPECT_NE(none.title.find("ground truth only"), std::string::npos) << none.title;
}

// ------------------------------------------------------------------ sweep tables (issue 26 item 5)
TEST(SweepTables, ParametersPrintAsValues) {
  EXPECT_EQ(paramDisplay("[0.05,0.05,0.05]"), "0.05");
  EXPECT_EQ(paramDisplay("[0.05, 0.05, 0.05]"), "0.05");
  EXPECT_EQ(paramDisplay("[0.1,0.2,0.3]"), "[0.1, 0.2, 0.3]");
  EXPECT_EQ(paramDisplay("0.5"), "0.5");
  EXPECT_EQ(paramDisplay("~"), "(removed)");
  EXPECT_EQ(paramDisplay("{}"), "{}");
}

TEST_F(TempDir, AScalarForAListParameterIsBroadcast) {
  const std::string base = write("base.yaml",
                                 "init: { type: dvl_imu_init }\n"
                                 "plugins: { dvl_velocity: { sigma: [0.05, 0.05, 0.05] }, kf: { type: keyframe } }\n");
  // A lookup standing in for the plugins' declarations: dvl_velocity.sigma any length (empty
  // default), keyframe.axes exactly 3, init.prior 2 by its default.
  const ParamLookup lookup = [](const std::string& type, const std::string& param) -> std::optional<ParamSpec> {
    if (type == "dvl_velocity" && param == "sigma")
      return ParamSchema::spec("sigma", ParamType::DoubleList, ParamValue(std::vector<double>{}), "m/s", "");
    if (type == "keyframe" && param == "axes") {
      ParamSpec s = ParamSchema::spec("axes", ParamType::DoubleList, ParamValue(std::vector<double>{}), "", "");
      s.list_size = 3;
      return s;
    }
    if (type == "dvl_imu_init" && param == "prior")
      return ParamSchema::spec("prior", ParamType::DoubleList, ParamValue(std::vector<double>{1, 2}), "", "");
    if (type == "dvl_velocity" && param == "scale") return ParamSchema::spec("scale", ParamType::Double, 1.0, "", "");
    return std::nullopt;
  };
  ConfigNode root = loadConfigFile(base);
  applyOverride(root, "plugins.dvl_velocity.sigma=0.2");
  applyOverride(root, "plugins.kf.axes=0.5");
  applyOverride(root, "init.prior=7");
  applyOverride(root, "plugins.dvl_velocity.scale=1.1");
  EXPECT_TRUE(broadcastScalar(root, "plugins.dvl_velocity.sigma", lookup));
  EXPECT_TRUE(broadcastScalar(root, "plugins.kf.axes", lookup));  // an instance of type keyframe
  EXPECT_TRUE(broadcastScalar(root, "init.prior", lookup));
  EXPECT_FALSE(broadcastScalar(root, "plugins.dvl_velocity.scale", lookup));  // a number stays one
  EXPECT_FALSE(broadcastScalar(root, "plugins.dvl_velocity.sigma", lookup));  // already a list
  EXPECT_FALSE(broadcastScalar(root, "plugins.nothing.sigma", lookup));
  const ConfigNode& p = *root.find("plugins");
  EXPECT_EQ(asDoubleList(*p.find("dvl_velocity")->find("sigma"), "sigma"), (std::vector<double>{0.2}));
  EXPECT_EQ(asDoubleList(*p.find("kf")->find("axes"), "axes"), (std::vector<double>{0.5, 0.5, 0.5}));
  EXPECT_EQ(asDoubleList(*root.find("init")->find("prior"), "prior"), (std::vector<double>{7, 7}));
  EXPECT_EQ(asDouble(*p.find("dvl_velocity")->find("scale"), "scale"), 1.1);

  // In a sweep: the grid's scalar is broadcast in the run's config (which then runs alone), and
  // `0.2` and `[0.2]` are one run.
  SweepDefinition def;
  def.base = base;
  def.grid = {parseGridAxis("plugins.dvl_velocity.sigma=0.05,0.2")};
  def.datasets = {{"1", "synthetic:icewater?seed=1"}};
  def.param_lookup = lookup;
  const SweepPlan plan = planSweep(def);
  ASSERT_EQ(plan.runs.size(), 2u);
  ASSERT_EQ(plan.points[1].plugins.size(), 2u);
  EXPECT_EQ(asDoubleList(*plan.points[1].plugins[0].section.find("sigma"), "sigma"), (std::vector<double>{0.2}));
  SweepDefinition listed = def;
  listed.grid = {parseGridAxis("plugins.dvl_velocity.sigma=[0.05],[0.2]")};
  EXPECT_EQ(planSweep(listed).runs[1].key, plan.runs[1].key);
}

TEST(SweepTables, SummaryCountsWarningsApartAndHasTheNewColumns) {
  SweepPlan plan;
  plan.param_names = {"plugins.dvl_velocity.sigma"};
  for (std::size_t k = 0; k < 4; ++k) {
    SweepRun r;
    r.task = k;
    r.key = fmt::format("{:016x}", k);
    r.params = {{"plugins.dvl_velocity.sigma", k < 2 ? "[0.05,0.05,0.05]" : "0.2"}};
    r.seed = std::to_string(1 + k % 2);
    plan.runs.push_back(r);
  }
  std::vector<SweepResult> res(4);
  for (std::size_t k = 0; k < 4; ++k) {
    res[k].run = &plan.runs[k];
    res[k].finished = true;
    res[k].record.present = true;
    res[k].record.ok = true;
    res[k].record.has_ate = true;
    res[k].record.rmse_x = res[k].record.rmse_y = 1.0;
    res[k].record.xy_paper = 1.0;
    res[k].record.rmse_planar = std::sqrt(2.0);
    res[k].record.rmse_3d = k == 0 ? 2.0 : 4.0;
    res[k].record.drift_percent = k == 0 ? 0.5 : 1.5;
    res[k].record.nees_position = 3.0;
    res[k].record.nees_orientation = 2.0;
    res[k].record.wall_seconds = 1.0;
  }
  res[1].record.warnings = {"pressure: mean NIS 4.0 per degree of freedom"};
  for (auto& r : res) r.verdict = judgeRun(0, 0, false, 0, r.record, "");
  res[3].record.not_applicable = "no camera in seed 2";
  res[3].verdict = judgeRun(3, 0, false, 0, res[3].record, "");
  EXPECT_EQ(sweepStatus(res[0]), "ok");
  EXPECT_EQ(sweepStatus(res[1]), "ok, with warnings");
  EXPECT_EQ(sweepStatus(res[3]), "n/a");
  const std::string s = formatSweepSummary(plan, res);
  EXPECT_NE(s.find("| ok | ok, with warnings | failed | n/a | RMSE(X) (m) | RMSE(Y) (m) | RMSE(X-Y) (m) | RMSE planar "
                   "(m) | RMSE 3D (m) | final drift (%) | NEES position | NEES orientation | run time (s) |"),
            std::string::npos)
      << s;
  // sigma 0.05 (shown as the value, not the list): 1 ok, 1 with warnings, both in the figures:
  // 3D RMSE 2 and 4 -> 3.000 ± 1.414, drift 0.5 and 1.5 -> 1.000 ± 0.707.
  EXPECT_NE(s.find("| 0.05 | 1 | 1 | 0 | 0 | 1.000 ± 0.000 | 1.000 ± 0.000 | 1.000 ± 0.000 | 1.414 ± 0.000 | 3.000 ± "
                   "1.414 | 1.000 ± 0.707 | 3.00 ± 0.00 | 2.00 ± 0.00 | 1.00 ± 0.00 |"),
            std::string::npos)
      << s;
  EXPECT_NE(s.find("| 0.2 | 1 | 0 | 0 | 1 | 1.000 | 1.000 | 1.000 | 1.414 | 4.000 | 1.500 | 3.00 | 2.00 | 1.00 |"),
            std::string::npos)
      << s;
  const std::string csv = formatResultsCsv(plan, res);
  EXPECT_NE(csv.find(",rmse_3d_m,drift_percent,nees_position,nees_orientation,"), std::string::npos) << csv;
  EXPECT_NE(csv.find("0000000000000001,0.05,2,,\"ok, with warnings\","), std::string::npos) << csv;
  EXPECT_NE(csv.find("0000000000000003,0.2,2,,n/a,n/a (no camera in seed 2),"), std::string::npos) << csv;
}

TEST(SweepTables, ARerunKeepsTheEarlierGridsFinishedRuns) {
  auto run = [](std::size_t task, const std::string& key, const std::string& sigma, const std::string& seed) {
    SweepRun r;
    r.task = task;
    r.key = key;
    r.params = {{"sigma", sigma}};
    r.seed = seed;
    r.dataset = "synthetic:icewater?seed=" + seed;
    return r;
  };
  SweepPlan earlier;
  earlier.param_names = {"sigma"};
  earlier.runs = {run(0, "a000000000000000", "0.05", "1"), run(1, "b000000000000000", "0.2", "1"),
                  run(2, "c000000000000000", "0.5", "1"), run(3, "d000000000000000", "1", "1")};
  SweepPlan current;
  current.param_names = {"sigma", "plugins.pressure"};
  current.runs = {run(0, "a000000000000000", "0.05", "1"), run(1, "e000000000000000", "0.2", "1")};
  for (auto& r : current.runs) r.params.emplace_back("plugins.pressure", "{}");
  current.runs[1].params = {{"sigma", "0.2"}, {"plugins.pressure", ""}};  // the same point as b, a new key
  // c finished; d did not.
  const SweepPlan m = mergeWithEarlier(current, earlier, [](const SweepRun& r) { return r.key[0] != 'd'; });
  EXPECT_EQ(m.param_names, (std::vector<std::string>{"sigma", "plugins.pressure"}));
  ASSERT_EQ(m.runs.size(), 3u);  // a (this sweep's), e (supersedes b), c (kept); d never finished
  EXPECT_EQ(m.runs[0].key, "a000000000000000");
  EXPECT_EQ(m.runs[1].key, "e000000000000000");
  EXPECT_EQ(m.runs[2].key, "c000000000000000");
  EXPECT_EQ(m.runs[2].task, 2u);
  EXPECT_EQ(m.runs[2].params, (ParamSet{{"sigma", "0.5"}, {"plugins.pressure", ""}}));
  // The manifest holds them all, so --collect tabulates them all.
  const SweepPlan back = [&] {
    const fs::path p = fs::temp_directory_path() / ("dvio_merge_" + std::to_string(::getpid()) + ".tsv");
    std::ofstream(p) << formatManifest(m);
    SweepPlan b = readManifest(p.string());
    fs::remove(p);
    return b;
  }();
  ASSERT_EQ(back.runs.size(), 3u);
  EXPECT_EQ(back.runs[2].params, m.runs[2].params);
}

}  // namespace
}  // namespace dvio::app
