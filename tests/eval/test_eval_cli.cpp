// `dvio eval` end to end: runs the built binary on TUM files written here and checks the exit
// codes (0 ok, 1 rejected input, 2 usage), the one-sentence errors, --json and --plot.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "dvio/eval/evaluate.hpp"
#include "dvio/eval/plot.hpp"
#include "dvio/runtime/trajectory_io.hpp"
#include "cli_test_fixture.hpp"
#include "eval_test_util.hpp"

namespace dvio::eval {
namespace {

namespace fs = std::filesystem;

using CliRun = dvio::test::CliResult;

class EvalCli : public dvio::test::CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    gt_ = test::makeTrajectory(200.0, 20.0);
    // Estimate: the ground truth at 10 Hz, turned 29° in yaw, shifted, drifting sideways by
    // 2e-5 t² (0.8 m at 200 s; quadratic, so no rigid transform fitted early can absorb it).
    std::vector<StampedPose> est;
    for (std::size_t i = 0; i < gt_.size(); i += 2) est.push_back(gt_[i]);
    for (auto& p : est) p.p.y() += 2e-5 * p.t * p.t;
    est_ = test::transformed(est, Eigen::AngleAxisd(0.5, Vec3::UnitZ()).toRotationMatrix(), Vec3(3, 4, 0));
    writeTum(path("gt.tum"), gt_);
    writeTum(path("est.tum"), est_);
  }

  std::vector<StampedPose> gt_, est_;
};

double jsonNumber(const std::string& json, const std::string& key) {
  std::smatch m;
  if (!std::regex_search(json, m, std::regex("\"" + key + "\": (-?[0-9.eE+-]+)"))) return std::nan("");
  return std::stod(m[1]);
}

TEST_F(EvalCli, PrintsTheTableAndMatchesTheLibrary) {
  const CliRun r = run("eval --gt " + path("gt.tum") + " --est " + path("est.tum") + " --align posyaw");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  EXPECT_NE(r.out.find("RMSE X"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("XY, paper"), std::string::npos) << r.out;
  // Same figures as the library on the files as written (6-decimal TUM).
  EvalOptions o;
  o.align = AlignMode::kPosYaw;
  o.gt_name = path("gt.tum");
  o.est_name = path("est.tum");
  const EvalResult lib = evaluate(readTum(path("gt.tum")), readTum(path("est.tum")), o);
  EXPECT_EQ(r.out, formatTable(lib));
}

TEST_F(EvalCli, DefaultAlignmentIsTheOneOfDvioRunAndIsPrinted) {
  const CliRun r = run("eval --gt " + path("gt.tum") + " --est " + path("est.tum"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find(std::string("alignment: ") + alignModeName(kDefaultAlign) + " over the first 90 s"),
            std::string::npos)
      << r.out;
  // `dvio run` offers the same default (its ATE table prints the same alignment line).
  for (const char* cmd : {"run", "eval", "matrix", "sweep"}) {
    const CliRun help = run(std::string(cmd) + " --help");
    EXPECT_NE(help.out.find(std::string("--align TEXT:{se3,sim3,posyaw,origin,scale,none}=") +
                            alignModeName(kDefaultAlign)),
              std::string::npos)
        << cmd << ":\n" << help.out;
  }
}

// The value column(s) of the row whose label starts with `label` in a printed table.
std::vector<std::string> rowValues(const std::string& table, const std::string& label) {
  std::istringstream in(table);
  std::string line;
  while (std::getline(in, line)) {
    const auto k = line.find(label);
    if (k != 2) continue;
    std::istringstream cells(line.substr(k + label.size()));
    std::vector<std::string> out;
    std::string c;
    while (cells >> c) out.push_back(c);
    if (!out.empty()) out.pop_back();  // the unit
    return out;
  }
  return {};
}

// The tokens after the first one of the line whose first token is `first`.
std::vector<std::string> tokensAfter(const std::string& table, const std::string& first) {
  std::istringstream in(table);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream cells(line);
    std::string c;
    if (!(cells >> c) || c != first) continue;
    std::vector<std::string> out;
    while (cells >> c) out.push_back(c);
    return out;
  }
  return {};
}

TEST_F(EvalCli, SeveralEstimatesGiveAColumnEachIdenticalToOneByOne) {
  // A second estimate: the ground truth with a constant 1 cm/s velocity bias.
  std::vector<StampedPose> b = gt_;
  for (auto& p : b) p.p += Vec3(0.01, 0.0, 0.0) * p.t;
  writeTum(path("b.tum"), b);
  const std::string common = "eval --gt " + path("gt.tum") + " --rpe --delta 5 --delta_unit m";
  const CliRun both = run(common + " --est " + path("est.tum") + " " + path("b.tum") + " --label A B");
  ASSERT_EQ(both.code, 0) << both.err;
  EXPECT_NE(both.out.find("ATE of 2 estimates against"), std::string::npos) << both.out;
  EXPECT_NE(both.out.find("RPE of 2 estimates"), std::string::npos) << both.out;
  const CliRun a = run(common + " --est " + path("est.tum"));
  const CliRun bb = run(common + " --est " + path("b.tum"));
  ASSERT_EQ(a.code, 0) << a.err;
  ASSERT_EQ(bb.code, 0) << bb.err;
  for (const char* row : {"RMSE X", "RMSE Y", "XY, paper: (RMSE X + RMSE Y) / 2", "RMSE 3D", "RMSE orientation",
                          "final 3D error", "translation RMSE", "rotation max"}) {
    const auto cols = rowValues(both.out, row);
    const auto one = rowValues(a.out, row), two = rowValues(bb.out, row);
    ASSERT_EQ(cols.size(), 2u) << row << "\n" << both.out;
    ASSERT_EQ(one.size(), 1u) << row << "\n" << a.out;
    ASSERT_EQ(two.size(), 1u) << row;
    EXPECT_EQ(cols[0], one[0]) << row;
    EXPECT_EQ(cols[1], two[0]) << row;
  }
  // The segment table's rows ("10", ..., "all"): segments, translation %, rotation for each.
  for (const char* length : {"5", "40", "all"}) {
    const auto cols = tokensAfter(both.out, length), one = tokensAfter(a.out, length),
               two = tokensAfter(bb.out, length);
    ASSERT_EQ(cols.size(), 6u) << length << "\n" << both.out;
    ASSERT_EQ(one.size(), 3u) << length << "\n" << a.out;
    EXPECT_EQ(std::vector<std::string>(cols.begin(), cols.begin() + 3), one) << length;
    EXPECT_EQ(std::vector<std::string>(cols.begin() + 3, cols.end()), two) << length;
  }
  // JSON: a list whose entries are the single evaluations' objects with a label.
  const CliRun j = run(common + " --est " + path("est.tum") + " " + path("b.tum") + " --label A B --json -");
  const CliRun ja = run(common + " --est " + path("est.tum") + " --json -");
  ASSERT_EQ(j.code, 0) << j.err;
  std::string expected = ja.out;
  expected.insert(4, "\"label\": \"A\",\n  ");
  EXPECT_EQ(j.out.substr(2, expected.size()), expected);
  // Labels must match the estimates; a missing --gt is a usage error.
  EXPECT_EQ(run(common + " --est " + path("est.tum") + " " + path("b.tum") + " --label A").code, 2);
  EXPECT_EQ(run("eval --est " + path("est.tum")).code, 2);
}

TEST_F(EvalCli, SaveThenCompareGivesTheFreshFigures) {
  std::vector<StampedPose> b = gt_;
  for (auto& p : b) p.p += Vec3(0.0, 0.004, 0.0) * p.t;
  writeTum(path("b.tum"), b);
  std::vector<PoseCovariance> cov;
  for (const auto& p : est_) cov.push_back({p.t, 0.25 * Mat3::Identity(), 1e-3 * Mat3::Identity()});
  writeCovarianceCsv(path("est.cov.csv"), cov);
  std::vector<PoseCovariance> cov_b;
  for (const auto& p : b) cov_b.push_back({p.t, 0.25 * Mat3::Identity(), 1e-3 * Mat3::Identity()});
  writeCovarianceCsv(path("b.cov.csv"), cov_b);
  const std::string args = "eval --gt " + path("gt.tum") + " --est " + path("est.tum") + " " + path("b.tum") +
                           " --cov " + path("est.cov.csv") + " " + path("b.cov.csv") + " --rpe --all_pairs";
  const CliRun fresh = run(args + " --plot " + path("fresh.png"));
  ASSERT_EQ(fresh.code, 0) << fresh.err;
  const CliRun saved = run(args + " --save " + path("res"));
  ASSERT_EQ(saved.code, 0) << saved.err;
  for (const char* f : {"est/summary.json", "est/poses.csv", "est/rpe.csv", "b/summary.json"})
    EXPECT_TRUE(fs::exists(path("res/") + f)) << f;
  const CliRun cmp = run("eval --compare " + path("res/est") + " " + path("res/b") + " --plot " + path("cmp.png"));
  ASSERT_EQ(cmp.code, 0) << cmp.err;
  auto strip_plots = [](std::string s, const std::string& stem) {
    for (const char* suffix : {".png", "_distance.png", "_axes.png", "_rpe.png"}) {
      const std::string line = "  plot: " + stem + suffix + "\n";
      const auto k = s.find(line);
      if (k != std::string::npos) s.erase(k, line.size());
    }
    return s;
  };
  EXPECT_EQ(strip_plots(cmp.out, path("cmp")), strip_plots(fresh.out, path("fresh")));
  // The whole folder works too (its sub-folders in name order: b, est).
  const CliRun all = run("eval --compare " + path("res") + " --json -");
  ASSERT_EQ(all.code, 0) << all.err;
  EXPECT_NE(all.out.find("\"label\": \"b\""), std::string::npos);
  // The same plots, pixel for pixel.
  for (const char* suffix : {".png", "_distance.png", "_axes.png", "_rpe.png"}) {
    const cv::Mat x = cv::imread(path("fresh") + suffix), y = cv::imread(path("cmp") + suffix);
    ASSERT_FALSE(x.empty()) << suffix;
    ASSERT_EQ(x.size(), y.size()) << suffix;
    EXPECT_EQ(cv::norm(x, y, cv::NORM_INF), 0.0) << suffix;
  }
  // Per-pose CSV: a row per associated pose with the NEES.
  const std::string csv = dvio::test::slurp(path("res/est/poses.csv"));
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 2002);
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "t,distance_m,gt_x,gt_y,gt_z,gt_qx,gt_qy,gt_qz,gt_qw,est_x,est_y,est_z,est_qx,est_qy,est_qz,est_qw,e_x_m,"
            "e_y_m,e_z_m,e_3d_m,e_xy_m,e_rot_deg,in_window,nees_position,nees_orientation");
  EXPECT_EQ(run("eval --compare " + path("nothing")).code, 1);
}

TEST_F(EvalCli, StaticTrajectoryWarnsAndGivesNoDrift) {
  // Standing still with 0.2 mm of motion-capture jitter (the EuRoC fixture's first seconds).
  std::vector<StampedPose> still, est;
  for (int i = 0; i < 100; ++i) {
    StampedPose p;
    p.t = 100.0 + 0.05 * i;
    p.p = Vec3(0.88 + 2e-4 * std::sin(3.0 * i), 2.18 + 2e-4 * std::cos(2.0 * i), 0.95);
    still.push_back(p);
    p.p.x() += 0.003 * i;
    est.push_back(p);
  }
  writeTum(path("still.tum"), still);
  writeTum(path("still_est.tum"), est);
  const CliRun r = run("eval --gt " + path("still.tum") + " --est " + path("still_est.tum") + " --rpe");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("warning:   the ground truth is static or nearly static"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("no drift percentage"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("alignment: origin (first pose onto the first ground-truth pose, instead of se3)"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(rowValues(r.out, "final drift (of 0.0 m travelled)"), std::vector<std::string>{"n/a"}) << r.out;
  EXPECT_NE(r.out.find("no segment drift per metre"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("segment drift (KITTI"), std::string::npos) << r.out;
  const CliRun j = run("eval --gt " + path("still.tum") + " --est " + path("still_est.tum") + " --json -");
  EXPECT_EQ(j.code, 0);
  EXPECT_NE(j.out.find("\"drift_percent\": null"), std::string::npos) << j.out;
  EXPECT_NE(j.out.find("\"static\": true"), std::string::npos) << j.out;
}

TEST_F(EvalCli, NanInATumLineNamesTheField) {
  {
    std::ofstream f(path("nan.tum"));
    f << "# t x y z qx qy qz qw\n0 0 0 0 0 0 0 1\n0.1 nan 0 0 0 0 0 1\n";
  }
  const CliRun r = run("eval --gt " + path("gt.tum") + " --est " + path("nan.tum"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find(path("nan.tum") + ":3: field 2 ('x') of 't x y z qx qy qz qw' is 'nan', not a finite number."),
            std::string::npos)
      << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  {
    std::ofstream f(path("word.tum"));
    f << "0 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 zero 1\n";
  }
  const CliRun w = run("eval --gt " + path("gt.tum") + " --est " + path("word.tum"));
  EXPECT_EQ(w.code, 1);
  EXPECT_NE(w.err.find(path("word.tum") + ":2: field 7 ('qz') of 't x y z qx qy qz qw' is not a number: 'zero'."),
            std::string::npos)
      << w.err;
}

TEST_F(EvalCli, JsonOnStdoutAndAPlot) {
  const CliRun r = run("eval --gt " + path("gt.tum") + " --est " + path("est.tum") +
                       " --align se3 --align-window 60 --json - --plot " + path("fig.png"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.front(), '{');
  EXPECT_NE(r.out.find("\"align\": \"se3\""), std::string::npos);
  EXPECT_NEAR(jsonNumber(r.out, "align_window_s"), 60.0, 0.0);
  // 2001 estimated poses at 10 Hz, all associated; 601 in the first 60 s.
  EXPECT_NE(r.out.find("\"associated\": 2001"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"alignment\": 601"), std::string::npos) << r.out;
  // A rigid fit over the first 60 s cannot follow the quadratic drift: by 200 s the best linear
  // approximation of 2e-5 t² on [0, 60] s is off by 2e-5 (200² - 60·200 + 600) ≈ 0.57 m.
  EXPECT_GT(jsonNumber(r.out, "final_error_3d_m"), 0.3);
  const cv::Mat fig = cv::imread(path("fig.png"));
  EXPECT_EQ(fig.cols, 1000);
  EXPECT_GE(fig.rows, kTopViewMinHeight + kErrorPanelHeight);
  EXPECT_LE(fig.rows, kTopViewMaxHeight + kErrorPanelHeight);
}

TEST_F(EvalCli, NeesWithACovarianceFile) {
  std::vector<PoseCovariance> cov;
  for (const auto& p : est_) cov.push_back({p.t, Mat3::Identity(), Mat3::Identity()});
  writeCovarianceCsv(path("est.cov.csv"), cov);
  const CliRun r = run("eval --gt " + path("gt.tum") + " --est " + path("est.tum") + " --cov " + path("est.cov.csv"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("NEES position (2001 poses, initial frame"), std::string::npos) << r.out;
  const CliRun a = run("eval --gt " + path("gt.tum") + " --est " + path("est.tum") + " --cov " + path("est.cov.csv") +
                       " --nees-frame alignment --json -");
  ASSERT_EQ(a.code, 0) << a.err;
  EXPECT_NE(a.out.find("\"frame\": \"alignment\""), std::string::npos) << a.out;
  EXPECT_EQ(run("eval --gt " + path("gt.tum") + " --est " + path("est.tum") + " --nees-frame aligned").code, 2);
}

TEST_F(EvalCli, AssociationOptions) {
  // The true poses at stamps 25 ms after the 20 Hz ground-truth samples (midway between them):
  // beyond the default 20 ms tolerance.
  std::vector<StampedPose> shifted;
  for (const auto& p : gt_) shifted.push_back(test::truePose(p.t + 0.025));
  writeTum(path("shifted.tum"), shifted);
  const std::string files = "eval --align none --gt " + path("gt.tum") + " --est " + path("shifted.tum");
  CliRun r = run(files);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no pose lies within 0.02 s"), std::string::npos) << r.err;
  r = run(files + " --t-max-diff 0.03 --json -");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NEAR(jsonNumber(r.out, "max_dt_s"), 0.03, 1e-12);
  // The nearest sample is 25 ms (1 cm at 0.4 m/s) away; interpolated at the estimate's stamps the
  // ground truth matches it up to the path's gentle bending between 50 ms samples.
  EXPECT_GT(jsonNumber(r.out, "rmse_3d_m"), 5e-3);
  r = run(files + " --interpolate --json -");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_LT(jsonNumber(r.out, "rmse_3d_m"), 1e-4);
  EXPECT_NE(r.out.find("\"interpolate\": true"), std::string::npos);
}

TEST_F(EvalCli, ASparseReferenceIsScoredAtItsStampsAndAShortOneIsAWarning) {
  // A 1 Hz reference that ends at 900 s, a 10 Hz estimate of the same motion to 1000 s.
  std::vector<StampedPose> ref;
  for (int k = 0; k <= 900; ++k) ref.push_back(test::truePose(1.0 * k));
  writeTum(path("ref.tum"), ref);
  writeTum(path("est10.tum"), test::makeTrajectory(1000.0, 10.0));
  const std::string files = "eval --align none --gt " + path("ref.tum") + " --est " + path("est10.tum");
  CliRun r = run(files + " --json -");
  ASSERT_EQ(r.code, 0) << r.err;
  // Every reference pose is scored (all lie inside the estimate's span), at its own stamp.
  EXPECT_EQ(jsonNumber(r.out, "associated"), 901.0) << r.out;
  EXPECT_EQ(jsonNumber(r.out, "gt_in_estimate_span"), 901.0) << r.out;
  EXPECT_NE(r.out.find("\"mode\": \"estimate interpolated\""), std::string::npos) << r.out;
  EXPECT_NEAR(jsonNumber(r.out, "interpolation_gap_s"), 3.0, 1e-9);  // 3 reference periods
  EXPECT_LT(jsonNumber(r.out, "rmse_3d_m"), 1e-9);  // the estimate has a pose at every reference stamp
  const std::string warning =
      "the ground truth ends 100.0 s before the estimate (at t = 900.00 s, the estimate at t = 1000.00 s), so the "
      "estimate from 900.00 to 1000.00 s is not scored.";
  EXPECT_NE(r.out.find(warning), std::string::npos) << r.out;
  r = run(files);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("901 associated of 10001 estimated and 901 ground truth (estimate interpolated at the ground "
                       "truth's stamps"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("  warning:   " + warning), std::string::npos) << r.out;
  // The gap limit is an option (both spellings); 0 leaves the nearest rule alone.
  r = run(files + " --max_interpolation_gap 0 --json -");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("\"mode\": \"nearest\""), std::string::npos) << r.out;
  r = run(files + " --max-interpolation-gap 5 --json -");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NEAR(jsonNumber(r.out, "interpolation_gap_s"), 5.0, 1e-12);
  r = run(files + " --max-interpolation-gap soon");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--max-interpolation-gap 'soon'"), std::string::npos) << r.err;
}

TEST_F(EvalCli, BadInputExitsOneWithASentenceNamingTheFile) {
  // Missing file.
  CliRun r = run("eval --gt " + path("nope.tum") + " --est " + path("est.tum"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find(path("nope.tum")), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_TRUE(r.out.empty());
  // No overlapping timestamps.
  writeTum(path("late.tum"), test::makeTrajectory(10.0, 10.0, 1000.0));
  r = run("eval --gt " + path("gt.tum") + " --est " + path("late.tum"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find(path("late.tum") + ": no pose lies within"), std::string::npos) << r.err;
  // Too few poses in the alignment window.
  r = run("eval --gt " + path("gt.tum") + " --est " + path("est.tum") + " --align sim3 --align-window 0.1");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find(path("est.tum") + ": only 2 associated pose(s) lie in the alignment window"), std::string::npos)
      << r.err;
  // A malformed TUM line: the reader's message with file and line.
  {
    std::ofstream f(path("bad.tum"));
    f << "# t x y z qx qy qz qw\n0 0 0 0 0 0 0 1\n0.1 0 0\n";
  }
  r = run("eval --gt " + path("gt.tum") + " --est " + path("bad.tum"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find(path("bad.tum") + ":3:"), std::string::npos) << r.err;
}

TEST_F(EvalCli, UsageErrorsExitTwo) {
  EXPECT_EQ(run("eval --est " + path("est.tum")).code, 2);  // --gt missing
  EXPECT_EQ(run("eval --gt " + path("gt.tum") + " --est " + path("est.tum") + " --align affine").code, 2);
  EXPECT_EQ(run("eval --gt " + path("gt.tum") + " --est " + path("est.tum") + " --align-window -5").code, 2);
  const CliRun help = run("eval --help");
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("--align-window"), std::string::npos);
}

}  // namespace
}  // namespace dvio::eval
