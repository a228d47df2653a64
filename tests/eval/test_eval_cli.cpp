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
#include <regex>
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
  o.gt_name = path("gt.tum");
  o.est_name = path("est.tum");
  const EvalResult lib = evaluate(readTum(path("gt.tum")), readTum(path("est.tum")), o);
  EXPECT_EQ(r.out, formatTable(lib));
}

TEST_F(EvalCli, JsonOnStdoutAndAPlot) {
  const CliRun r = run("eval --gt " + path("gt.tum") + " --est " + path("est.tum") +
                       " --align se3 --align-window 60 --json --plot " + path("fig.png"));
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
                       " --nees-frame alignment --json");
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
  r = run(files + " --t-max-diff 0.03 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NEAR(jsonNumber(r.out, "max_dt_s"), 0.03, 1e-12);
  // The nearest sample is 25 ms (1 cm at 0.4 m/s) away; interpolated at the estimate's stamps the
  // ground truth matches it up to the path's gentle bending between 50 ms samples.
  EXPECT_GT(jsonNumber(r.out, "rmse_3d_m"), 5e-3);
  r = run(files + " --interpolate --json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_LT(jsonNumber(r.out, "rmse_3d_m"), 1e-4);
  EXPECT_NE(r.out.find("\"interpolate\": true"), std::string::npos);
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
