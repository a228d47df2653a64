// Saved evaluations (issue 15): what saveEvaluation writes reads back to the same figures and the
// same tables; the new alignments (origin, scale) and warnings (static, few poses, gaps).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "dvio/error.hpp"
#include "dvio/eval/evaluate.hpp"
#include "dvio/eval/results_io.hpp"
#include "dvio/eval/rpe.hpp"
#include "eval_test_util.hpp"

namespace dvio::eval {
namespace {

namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("dvio_results_io_" + std::to_string(::getpid())) / name;
  fs::remove_all(p);
  return p;
}

TEST(ResultsIo, RoundTripGivesTheSameTables) {
  const auto gt = test::makeTrajectory(150.0, 10.0);
  auto est = gt;
  for (auto& p : est) p.p.y() += 3e-5 * p.t * p.t;
  std::vector<PoseCovariance> cov;
  for (const auto& p : est) cov.push_back({p.t, 0.04 * Mat3::Identity(), 1e-4 * Mat3::Identity()});
  EvalOptions o;
  o.gt_name = "gt.tum";
  o.est_name = "est.tum";
  SavedEvaluation e;
  e.label = "filter A";
  e.ate = evaluate(gt, est, o, &cov);
  e.rpe = computeRpe(e.ate, {});
  const fs::path dir = scratch("one");
  saveEvaluation(dir.string(), e);
  for (const char* f : {"summary.json", "poses.csv", "rpe.csv"}) EXPECT_TRUE(fs::exists(dir / f)) << f;

  const SavedEvaluation back = loadEvaluation(dir.string());
  EXPECT_EQ(back.label, "filter A");
  EXPECT_EQ(formatTable(back.ate), formatTable(e.ate));
  EXPECT_EQ(toJson(back.ate), toJson(e.ate));
  ASSERT_TRUE(back.rpe);
  EXPECT_EQ(formatRpeTable({*back.rpe}, {"x"}), formatRpeTable({*e.rpe}, {"x"}));
  EXPECT_EQ(rpeToJson(*back.rpe), rpeToJson(*e.rpe));
  ASSERT_EQ(back.ate.poses.size(), e.ate.poses.size());
  for (std::size_t i = 0; i < e.ate.poses.size(); i += 97) {
    EXPECT_EQ(back.ate.poses[i].t, e.ate.poses[i].t);
    EXPECT_EQ(back.ate.poses[i].e_p, e.ate.poses[i].e_p);
    EXPECT_EQ(back.ate.poses[i].distance, e.ate.poses[i].distance);
    EXPECT_EQ(back.ate.poses[i].nees_p, e.ate.poses[i].nees_p);
    EXPECT_EQ(back.ate.poses[i].in_window, e.ate.poses[i].in_window);
  }
  EXPECT_EQ(back.rpe->pairs.size(), e.rpe->pairs.size());
  EXPECT_EQ(evaluationFolders(dir.string()), std::vector<std::string>{dir.string()});
  EXPECT_EQ(evaluationFolders(dir.parent_path().string()), std::vector<std::string>{dir.string()});
}

TEST(ResultsIo, TheAssociationRuleRoundTrips) {
  // A 1 Hz reference against a 10 Hz estimate, the gap limit given: the saved result says which
  // rule scored it, and how many pairs were interpolated, as the fresh one does.
  std::vector<StampedPose> gt;
  for (int k = 0; k < 120; ++k) gt.push_back(test::truePose(0.37 + 1.0025 * k));
  const auto est = test::makeTrajectory(125.0, 10.0);
  EvalOptions o;
  o.association.max_interpolation_gap = 2.5;
  SavedEvaluation e;
  e.label = "sparse";
  e.ate = evaluate(gt, est, o);
  ASSERT_EQ(e.ate.association.mode, AssociationMode::kInterpolateEstimate);
  ASSERT_EQ(e.ate.n_interpolated, 120u);
  const fs::path dir = scratch("sparse");
  saveEvaluation(dir.string(), e);
  const SavedEvaluation back = loadEvaluation(dir.string());
  EXPECT_EQ(back.ate.association.mode, AssociationMode::kInterpolateEstimate);
  EXPECT_EQ(back.ate.options.association.max_interpolation_gap, 2.5);
  EXPECT_EQ(back.ate.n_gt_in_span, e.ate.n_gt_in_span);
  EXPECT_EQ(back.ate.est_last, e.ate.est_last);
  EXPECT_EQ(formatTable(back.ate), formatTable(e.ate));
  EXPECT_EQ(toJson(back.ate), toJson(e.ate));
}

TEST(ResultsIo, DamagedFilesAreNamed) {
  const auto gt = test::makeTrajectory(20.0, 10.0);
  SavedEvaluation e;
  e.label = "a";
  e.ate = evaluate(gt, gt, {});
  const fs::path dir = scratch("damaged");
  saveEvaluation(dir.string(), e);
  {
    std::ofstream f(dir / "poses.csv", std::ios::app);
    f << "1,2,3\n";
  }
  try {
    loadEvaluation(dir.string());
    FAIL() << "a short row was accepted";
  } catch (const InputError& err) {
    EXPECT_NE(std::string(err.what()).find((dir / "poses.csv").string() + ":"), std::string::npos) << err.what();
  }
  std::ofstream(dir / "summary.json") << "{\"label\": \"a\"}";
  try {
    loadEvaluation(dir.string());
    FAIL() << "a summary without 'ate' was accepted";
  } catch (const InputError& err) {
    EXPECT_NE(std::string(err.what()).find("key 'ate' is missing"), std::string::npos) << err.what();
  }
  EXPECT_THROW(evaluationFolders((dir / "nope").string()), InputError);
}

TEST(Alignment, OriginPutsTheFirstPoseOnTheGroundTruth) {
  const auto gt = test::makeTrajectory(60.0, 10.0);
  const Mat3 R = Eigen::AngleAxisd(0.4, Vec3(0.2, -0.3, 1.0).normalized()).toRotationMatrix();
  const auto est = test::transformed(gt, R, Vec3(4, -2, 1));
  EvalOptions o;
  o.align = AlignMode::kOrigin;
  const EvalResult r = evaluate(gt, est, o);
  EXPECT_EQ(r.align_used, AlignMode::kOrigin);
  EXPECT_EQ(r.n_align, 1u);
  EXPECT_LT(r.rmse_3d, 1e-9);
  EXPECT_LT(r.rmse_rot_deg, 1e-6);
  EXPECT_NE(formatTable(r).find("alignment: origin (first pose onto the first ground-truth pose)"),
            std::string::npos);
}

TEST(Alignment, ScaleOnlyRecoversAMonocularScaleEvenOnAStraightLine) {
  std::vector<StampedPose> gt, est;
  for (int i = 0; i < 200; ++i) {
    StampedPose p;
    p.t = i * 0.1;
    p.p = Vec3(0.3 * p.t, 0.1 * p.t, -2.0);  // straight: se3/sim3 would refuse it
    gt.push_back(p);
    p.p *= 1.0 / 2.5;  // the estimate's frame shares the origin; its scale is off by 2.5
    est.push_back(p);
  }
  EvalOptions o;
  o.align = AlignMode::kScale;
  o.align_window = 0.0;
  const EvalResult r = evaluate(gt, est, o);
  EXPECT_NEAR(r.alignment.s, 2.5, 1e-9);
  EXPECT_TRUE(r.alignment.R.isIdentity(1e-12));
  EXPECT_LT(r.rmse_3d, 1e-9);
  EXPECT_NE(formatTable(r).find("scale over the whole run (200 poses): scale 2.50000"), std::string::npos);
}

TEST(Warnings, StaticTrajectoryHasNoDriftAndNoFittedRotation) {
  std::vector<StampedPose> gt;
  for (int i = 0; i < 100; ++i) {
    StampedPose p;
    p.t = i * 0.05;
    p.p = Vec3(0.88 + 2e-4 * std::sin(3.0 * i), 2.18 + 2e-4 * std::cos(2.0 * i), 0.95);
    gt.push_back(p);
  }
  auto est = gt;
  for (auto& p : est) p.p.x() += 0.01 * p.t;  // 5 cm walk over 5 s
  const EvalResult r = evaluate(gt, est, {});  // the default se3
  EXPECT_TRUE(r.is_static);
  EXPECT_TRUE(std::isnan(r.drift_percent));
  EXPECT_EQ(r.align_used, AlignMode::kOrigin);
  ASSERT_EQ(r.warnings.size(), 2u);
  EXPECT_NE(r.warnings[0].find("static or nearly static"), std::string::npos);
  EXPECT_NE(r.warnings[1].find("no se3 rotation is fitted"), std::string::npos);
  const std::string table = formatTable(r);
  EXPECT_NE(table.find("final drift (of "), std::string::npos);
  EXPECT_NE(table.find("n/a %"), std::string::npos) << table;
  EXPECT_NE(toJson(r).find("\"drift_percent\": null"), std::string::npos);

  // posyaw falls back to the first pose's yaw and position only: a roll error of the estimate
  // (observable for a VIO) stays in the orientation error instead of being aligned away.
  auto tilted = est;
  for (auto& p : tilted) p.q = Quat(rotationFromRpy(0.02, 0.0, 0.3));
  for (auto& p : gt) p.q = Quat(rotationFromRpy(0.0, 0.0, 0.1));
  EvalOptions py;
  py.align = AlignMode::kPosYaw;
  const EvalResult y = evaluate(gt, tilted, py);
  EXPECT_EQ(y.align_used, AlignMode::kOrigin);
  EXPECT_NEAR(y.alignment.yaw(), -0.2, 1e-3);
  EXPECT_NEAR(y.alignment.R(2, 2), 1.0, 1e-12);
  EXPECT_NEAR(y.rmse_rot_deg, 0.02 * 180.0 / 3.14159265358979323846, 1e-2);
  EXPECT_NE(formatTable(y).find("origin (yaw and position of the first pose onto the first ground-truth pose's, "
                                "instead of posyaw)"),
            std::string::npos)
      << formatTable(y);
  // A full origin alignment (se3's fallback) takes the roll away.
  EXPECT_LT(evaluate(gt, tilted, {}).rmse_rot_deg, 1e-6);
}

TEST(Warnings, FewPosesAndGaps) {
  const auto gt = test::makeTrajectory(200.0, 20.0);
  std::vector<StampedPose> est;
  for (const auto& p : gt)
    if (std::fmod(p.t, 2.0) < 1e-9 && (p.t < 100.0 || p.t > 130.0)) est.push_back(p);  // 0.5 Hz, 30 s hole
  EvalOptions o;
  o.align = AlignMode::kPosYaw;  // (an se3 fit on these 4 m would add the straight-line warning)
  o.align_window = 10.0;         // 6 poses
  const EvalResult r = evaluate(gt, est, o);
  ASSERT_EQ(r.warnings.size(), 2u);
  EXPECT_NE(r.warnings[0].find("only 6 poses lie in the alignment window"), std::string::npos) << r.warnings[0];
  EXPECT_NE(r.warnings[1].find("1 gap(s) longer than 2.5 times the median step of 2.000 s (the longest 34.00 s, "
                               "from t = 98.00 s)"),
            std::string::npos)
      << r.warnings[1];
}

TEST(Defaults, RunAndEvalShareOneAlignment) {
  EXPECT_EQ(EvalOptions{}.align, kDefaultAlign);
  EXPECT_EQ(EvalOptions{}.align_window, kDefaultAlignWindow);
  EXPECT_STREQ(alignModeName(kDefaultAlign), "se3");
}

}  // namespace
}  // namespace dvio::eval
