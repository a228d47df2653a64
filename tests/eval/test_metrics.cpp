// evaluate(): ATE metrics on trajectories whose errors are known in closed form.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <regex>
#include <sstream>

#include "dvio/error.hpp"
#include "dvio/eval/evaluate.hpp"
#include "eval_test_util.hpp"

namespace dvio::eval {
namespace {

using test::makeTrajectory;
using test::transformed;

EvalOptions opts(AlignMode mode, double window = 90.0) {
  EvalOptions o;
  o.align = mode;
  o.align_window = window;
  o.gt_name = "gt.tum";
  o.est_name = "est.tum";
  return o;
}

void expectAllZero(const EvalResult& r, double tol) {
  EXPECT_NEAR(r.rmse_x, 0.0, tol);
  EXPECT_NEAR(r.rmse_y, 0.0, tol);
  EXPECT_NEAR(r.rmse_z, 0.0, tol);
  EXPECT_NEAR(r.xy_paper, 0.0, tol);
  EXPECT_NEAR(r.rmse_planar, 0.0, tol);
  EXPECT_NEAR(r.rmse_3d, 0.0, tol);
  EXPECT_NEAR(r.max_3d, 0.0, tol);
  EXPECT_NEAR(r.rmse_rot_deg, 0.0, 1e3 * tol);
  EXPECT_NEAR(r.final_error_3d, 0.0, tol);
  EXPECT_NEAR(r.drift_percent, 0.0, tol);
}

TEST(Evaluate, IdenticalTrajectoriesGiveZeroForEveryAlignment) {
  const auto gt = makeTrajectory(200.0, 10.0);
  for (AlignMode m : {AlignMode::kNone, AlignMode::kSe3, AlignMode::kSim3, AlignMode::kPosYaw}) {
    const EvalResult r = evaluate(gt, gt, opts(m));
    EXPECT_EQ(r.n_pairs, gt.size());
    expectAllZero(r, 1e-9);
    if (m == AlignMode::kSim3) {
      EXPECT_NEAR(r.alignment.s, 1.0, 1e-12);
    }
  }
}

TEST(Evaluate, KnownRigidTransformIsRemovedBySe3AndMeasuredWithNone) {
  const auto gt = makeTrajectory(300.0, 10.0);
  const Mat3 R =
      (Eigen::AngleAxisd(0.7, Vec3::UnitZ()) * Eigen::AngleAxisd(0.2, Vec3(1, 1, 0).normalized())).toRotationMatrix();
  const Vec3 t(5.0, -3.0, 1.0);
  const auto est = transformed(gt, R, t);

  const EvalResult se3 = evaluate(gt, est, opts(AlignMode::kSe3));
  expectAllZero(se3, 1e-8);
  EXPECT_LT((se3.alignment.R - R.transpose()).norm(), 1e-10);  // the inverse of the applied transform

  const EvalResult none = evaluate(gt, est, opts(AlignMode::kNone));
  double sx = 0, sy = 0, s3 = 0, mx = 0;
  for (const auto& p : gt) {
    const Vec3 e = R * p.p + t - p.p;
    sx += e.x() * e.x();
    sy += e.y() * e.y();
    s3 += e.squaredNorm();
    mx = std::max(mx, e.norm());
  }
  const double n = static_cast<double>(gt.size());
  EXPECT_NEAR(none.rmse_x, std::sqrt(sx / n), 1e-9);
  EXPECT_NEAR(none.rmse_y, std::sqrt(sy / n), 1e-9);
  EXPECT_NEAR(none.rmse_3d, std::sqrt(s3 / n), 1e-9);
  EXPECT_NEAR(none.max_3d, mx, 1e-9);
  // Every orientation is off by R_gtᵀ R R_gt, whose angle is R's angle.
  EXPECT_NEAR(none.rmse_rot_deg, test::rotationAngle(R) * 180.0 / M_PI, 1e-7);
  EXPECT_NEAR(none.max_rot_deg, test::rotationAngle(R) * 180.0 / M_PI, 1e-7);
}

TEST(Evaluate, Sim3RecoversAKnownScale) {
  const auto gt = makeTrajectory(200.0, 10.0);
  const Mat3 R = Eigen::AngleAxisd(-1.1, Vec3(0.1, 0.2, 1.0).normalized()).toRotationMatrix();
  const double s = 0.8;
  const auto est = transformed(gt, R, Vec3(2, 2, -1), s);
  const EvalResult sim3 = evaluate(gt, est, opts(AlignMode::kSim3));
  EXPECT_NEAR(sim3.alignment.s, 1.0 / s, 1e-10);
  expectAllZero(sim3, 1e-8);
  // Without the scale the error stays: a 20% scale error over tens of metres.
  EXPECT_GT(evaluate(gt, est, opts(AlignMode::kSe3)).rmse_3d, 1.0);
}

TEST(Evaluate, PaperXYIsTheMeanOfTheAxisRmses) {
  // Hand example: four poses with dx = 1, -1, 1, -1 and dy = 2, 2, -2, -2 (no alignment).
  // RMSE X = 1, RMSE Y = 2, paper XY = 1.5, planar = sqrt(mean(1 + 4)) = sqrt(5).
  std::vector<StampedPose> gt, est;
  const double dx[] = {1, -1, 1, -1}, dy[] = {2, 2, -2, -2};
  for (int i = 0; i < 4; ++i) {
    StampedPose p;
    p.t = i;
    p.p = Vec3(10.0 * i, 0, 0);
    gt.push_back(p);
    p.p += Vec3(dx[i], dy[i], 0);
    est.push_back(p);
  }
  const EvalResult r = evaluate(gt, est, opts(AlignMode::kNone));
  EXPECT_NEAR(r.rmse_x, 1.0, 1e-12);
  EXPECT_NEAR(r.rmse_y, 2.0, 1e-12);
  EXPECT_NEAR(r.xy_paper, 1.5, 1e-12);
  EXPECT_NEAR(r.rmse_planar, std::sqrt(5.0), 1e-12);
  EXPECT_NEAR(r.rmse_3d, std::sqrt(5.0), 1e-12);
  EXPECT_NEAR(r.path_length, 30.0, 1e-12);
  EXPECT_NEAR(r.final_error_3d, std::sqrt(5.0), 1e-12);
  EXPECT_NEAR(r.drift_percent, 100.0 * std::sqrt(5.0) / 30.0, 1e-10);

  // The paper's case 1 (Table II): constant offsets 0.39 m and 1.82 m give XY (0.39 + 1.82) / 2.
  for (std::size_t i = 0; i < est.size(); ++i) est[i].p = gt[i].p + Vec3(0.39, -1.82, 0.0);
  const EvalResult c1 = evaluate(gt, est, opts(AlignMode::kNone));
  EXPECT_NEAR(c1.xy_paper, 1.105, 1e-12);
  EXPECT_NEAR(c1.rmse_planar, std::hypot(0.39, 1.82), 1e-12);
}

TEST(Evaluate, StreamingReadsTheGroundTruthOnlyAsFarAsThePosesAndMeasuresAsItGoes) {
  // Issue 24: dvio run evaluates as it writes.  Ground truth at 100 Hz, estimates at 20 Hz with a
  // 1.5 m offset after t = 120 s (rigidly moved, se3 over the first 90 s), and no estimate from
  // 200 to 230 s (a gap in the association).
  const auto gt = makeTrajectory(600.0, 100.0);
  const Mat3 R = Eigen::AngleAxisd(-0.7, Vec3::UnitZ()).toRotationMatrix();
  std::vector<StampedPose> est;
  for (std::size_t i = 0; i < gt.size(); i += 5) {  // every 5th sample, stamped 3 ms late
    StampedPose e = gt[i];
    e.t += 0.003;
    if (e.t > 200.0 && e.t < 230.0) continue;
    if (e.t > 120.0) e.p += Vec3(0.0, 0.0, 1.5);
    est.push_back(e);
  }
  est = transformed(est, R, Vec3(-4, 2, 1));
  std::size_t pulled = 0;
  StreamingEvaluator ev(
      opts(AlignMode::kSe3),
      [&](StampedPose& p) {
        if (pulled >= gt.size()) return false;
        p = gt[pulled++];
        return true;
      },
      false, false);
  for (const StampedPose& e : est) {
    ev.add(e);
    // Read up to the first sample after the pose, never further (100 Hz: t·100 + 1, rounded).
    ASSERT_LE(pulled, static_cast<std::size_t>(std::floor(e.t * 100.0)) + 2) << "t = " << e.t;
    ASSERT_GE(pulled, static_cast<std::size_t>(std::floor(e.t * 100.0)) + 1) << "t = " << e.t;
  }
  const EvalResult r = ev.finish();
  EXPECT_EQ(r.n_gt, gt.size());
  EXPECT_EQ(r.n_est, est.size());
  EXPECT_EQ(r.n_pairs, est.size());  // every estimate is 3 ms from a ground-truth sample
  EXPECT_TRUE(r.poses.empty());      // nothing per pose is kept
  // Independent expectations: exact before 120 s, 1.5 m after, over the associated poses.
  std::size_t after = 0;
  for (const StampedPose& e : est) after += e.t > 120.0;
  const double rmse = 1.5 * std::sqrt(static_cast<double>(after) / static_cast<double>(est.size()));
  EXPECT_NEAR(r.rmse_3d, rmse, 1e-9);
  EXPECT_NEAR(r.rmse_z, rmse, 1e-9);
  EXPECT_NEAR(r.max_3d, 1.5, 1e-9);
  EXPECT_NEAR(r.final_error_3d, 1.5, 1e-9);
  EXPECT_NEAR(r.t_first, 0.003, 1e-12);
  EXPECT_EQ(r.n_align, 1801u);  // 0.003 .. 90.003 s at 20 Hz
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("1 gap(s)"), std::string::npos) << r.warnings[0];
  EXPECT_NE(r.warnings[0].find("median step of 0.050 s"), std::string::npos) << r.warnings[0];
  EXPECT_NE(r.warnings[0].find("from t = 199.95 s"), std::string::npos) << r.warnings[0];
  // evaluate() on the whole vectors gives the same figures, bit for bit.
  const EvalResult w = evaluate(gt, est, opts(AlignMode::kSe3));
  EXPECT_EQ(w.rmse_3d, r.rmse_3d);
  EXPECT_EQ(w.rmse_x, r.rmse_x);
  EXPECT_EQ(w.max_rot_deg, r.max_rot_deg);
  EXPECT_EQ(w.path_length, r.path_length);
  EXPECT_EQ(w.poses.size(), est.size());
}

TEST(Evaluate, AReferenceThatEndsEarlyOrStartsLateIsAWarningNamingTheSpan) {
  const auto est = makeTrajectory(1000.0, 10.0);  // 0 ... 1000 s
  std::vector<StampedPose> cut, late;
  for (const auto& p : makeTrajectory(1000.0, 100.0)) {
    if (p.t <= 900.0 + 1e-9) cut.push_back(p);
    if (p.t >= 50.0 - 1e-9) late.push_back(p);
  }
  const EvalResult r = evaluate(cut, est, opts(AlignMode::kSe3));
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_EQ(r.warnings[0],
            "the ground truth ends 100.0 s before the estimate (at t = 900.00 s, the estimate at t = 1000.00 s), so "
            "the estimate from 900.00 to 1000.00 s is not scored.");
  EXPECT_NE(toJson(r).find("ends 100.0 s before"), std::string::npos);
  const EvalResult l = evaluate(late, est, opts(AlignMode::kSe3));
  ASSERT_EQ(l.warnings.size(), 1u);
  EXPECT_EQ(l.warnings[0],
            "the ground truth starts 50.0 s after the estimate (at t = 50.00 s, the estimate at t = 0.00 s), so the "
            "estimate from 0.00 to 50.00 s is not scored.");
  // A reference covering the estimate, or ending within a second of it, gives none.
  EXPECT_TRUE(evaluate(makeTrajectory(1000.0, 100.0), est, opts(AlignMode::kSe3)).warnings.empty());
  std::vector<StampedPose> almost;
  for (const auto& p : makeTrajectory(1000.0, 100.0))
    if (p.t <= 999.5) almost.push_back(p);
  EXPECT_TRUE(evaluate(almost, est, opts(AlignMode::kSe3)).warnings.empty());
}

TEST(Evaluate, FewerThanHalfOfTheReferenceScoredIsAWarning) {
  // A 1 Hz reference against a 10 Hz estimate, the nearest rule alone (no interpolation): a
  // reference pose gets a partner only when an estimate lies within 0.02 s of it.
  std::vector<StampedPose> gt;
  for (int k = 0; k < 300; ++k) gt.push_back(test::truePose(0.37 + 1.0025 * k));
  const auto est = makeTrajectory(300.0, 10.0);
  EvalOptions o = opts(AlignMode::kSe3);
  o.association.max_interpolation_gap = 0.0;
  const EvalResult r = evaluate(gt, est, o);
  ASSERT_LT(2 * r.n_pairs, r.n_gt_in_span);
  EXPECT_EQ(r.n_gt_in_span, 299u);  // the last, 0.37 + 1.0025 * 299 = 300.12 s, is after the estimate's end
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings.back().find(fmt::format("only {} of the {} ground-truth poses within the estimate's span",
                                               r.n_pairs, r.n_gt_in_span)),
            std::string::npos)
      << r.warnings.back();
  // By default the estimate is interpolated there: every one is scored, no warning.
  const EvalResult d = evaluate(gt, est, opts(AlignMode::kSe3));
  EXPECT_EQ(d.n_pairs, d.n_gt_in_span);
  EXPECT_TRUE(d.warnings.empty()) << d.warnings.front();
}

TEST(Evaluate, AlignmentIsFittedOnTheWindowAndAppliedToTheWholeRun) {
  // The estimate equals gt (rigidly moved) for the first 90 s, then a constant 2 m offset in y
  // appears.  Fitted on the window, the alignment is exact there and leaves the offset after it.
  const auto gt = makeTrajectory(300.0, 10.0);
  const Mat3 R = Eigen::AngleAxisd(0.4, Vec3::UnitZ()).toRotationMatrix();
  auto est = gt;
  for (auto& p : est)
    if (p.t > 120.0) p.p += Vec3(0, 2.0, 0);
  est = transformed(est, R, Vec3(1, 2, 3));
  for (AlignMode m : {AlignMode::kSe3, AlignMode::kPosYaw}) {
    const EvalResult r = evaluate(gt, est, opts(m, 90.0));
    EXPECT_EQ(r.n_align, 901u);  // t = 0.0 ... 90.0 s at 10 Hz
    for (const PoseError& e : r.poses) {
      EXPECT_EQ(e.in_window, e.t <= 90.0 + 1e-9);
      EXPECT_NEAR(e.e_p.norm(), e.t > 120.0 ? 2.0 : 0.0, 1e-8) << "t = " << e.t;
      EXPECT_NEAR(e.e_rot, 0.0, 1e-8);
    }
    // A whole-run fit spreads the offset over all poses instead.
    const EvalResult all = evaluate(gt, est, opts(m, 0.0));
    EXPECT_EQ(all.n_align, gt.size());
    EXPECT_GT(all.poses.front().e_p.norm(), 0.1);
  }
}

TEST(Evaluate, PosYawLeavesRollAndPitchErrorsVisible) {
  // An estimate tilted by 3° (a gravity-direction error) and turned by 40° in yaw: se3 removes
  // both, posyaw removes only the yaw, so the 3° tilt stays in the orientation error and in z.
  const auto gt = makeTrajectory(300.0, 10.0);
  const double roll = 3.0 * M_PI / 180.0;
  const Mat3 R = (Eigen::AngleAxisd(0.7, Vec3::UnitZ()) * Eigen::AngleAxisd(roll, Vec3::UnitX())).toRotationMatrix();
  const auto est = transformed(gt, R, Vec3(0.5, -1.0, 2.0));
  const EvalResult se3 = evaluate(gt, est, opts(AlignMode::kSe3, 0.0));
  expectAllZero(se3, 1e-8);
  const EvalResult py = evaluate(gt, est, opts(AlignMode::kPosYaw, 0.0));
  // The residual rotation Rz(δ) Rx(3°) has an angle of at least 3°, and exactly 3° when the yaw is
  // recovered (δ = 0); a small δ is allowed since the yaw is fitted to tilted positions.
  EXPECT_GE(py.rmse_rot_deg, 3.0 - 1e-9);
  EXPECT_LT(py.rmse_rot_deg, 3.2);
  EXPECT_NEAR(std::remainder(py.alignment.yaw() + 0.7, 2 * M_PI), 0.0, 0.05);
  // The tilt about x lifts or sinks points that lie off the x axis: y spans ±3 m, so z errors
  // of several cm remain.
  EXPECT_GT(py.rmse_z, 0.05);
}

TEST(Evaluate, FinalDriftIsAPercentageOfTheDistanceTravelled) {
  // 100 m straight line, the estimate drifting linearly sideways to 1 m at the end: 1%.
  std::vector<StampedPose> gt, est;
  for (int i = 0; i <= 1000; ++i) {
    StampedPose p;
    p.t = 0.1 * i;
    p.p = Vec3(0.1 * i, 0, 0);
    gt.push_back(p);
    p.p.y() = 0.001 * i;
    est.push_back(p);
  }
  const EvalResult r = evaluate(gt, est, opts(AlignMode::kNone));
  EXPECT_NEAR(r.path_length, 100.0, 1e-9);
  EXPECT_NEAR(r.final_error_3d, 1.0, 1e-12);
  EXPECT_NEAR(r.final_error_xy, 1.0, 1e-12);
  EXPECT_NEAR(r.drift_percent, 1.0, 1e-10);
  EXPECT_NEAR(r.max_3d, 1.0, 1e-12);
  EXPECT_NEAR(r.t_max_3d, 100.0, 1e-9);
  // mean of the ramp 0.001 i, i = 0..1000, is 0.5; its RMS sqrt(Σ i² / 1001) * 0.001.
  EXPECT_NEAR(r.mean_3d, 0.5, 1e-12);
  EXPECT_NEAR(r.rmse_y, 0.001 * std::sqrt(1000.0 * 1001.0 * 2001.0 / 6.0 / 1001.0), 1e-12);
  EXPECT_NEAR(r.rmse_x, 0.0, 1e-15);
}

TEST(Evaluate, ErrorsNameTheFileAtFault) {
  const auto gt = makeTrajectory(100.0, 10.0);
  const auto late = makeTrajectory(10.0, 10.0, 500.0);
  try {
    evaluate(gt, late, opts(AlignMode::kSe3));
    FAIL();
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("est.tum: ", 0), 0u) << m;
    EXPECT_NE(m.find("gt.tum"), std::string::npos) << m;
  }
  // Only two poses fall in a 0.15 s window at 10 Hz: se3 needs 3.
  try {
    evaluate(gt, gt, opts(AlignMode::kSe3, 0.15));
    FAIL();
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("est.tum: ", 0), 0u) << m;
    EXPECT_NE(m.find("alignment window"), std::string::npos) << m;
  }
  EXPECT_NO_THROW(evaluate(gt, gt, opts(AlignMode::kPosYaw, 0.15)));
  // Straight-line alignment window: se3 is undetermined, the message says so with the file.
  std::vector<StampedPose> line;
  for (int i = 0; i < 50; ++i) {
    StampedPose p;
    p.t = i;
    p.p = Vec3(i, 0, 0);
    line.push_back(p);
  }
  try {
    evaluate(line, line, opts(AlignMode::kSe3));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("est.tum: "), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("collinear"), std::string::npos);
  }
  EXPECT_THROW(evaluate({}, gt, opts(AlignMode::kNone)), InputError);
  EXPECT_THROW(evaluate(gt, {}, opts(AlignMode::kNone)), InputError);
  EXPECT_THROW(evaluate(gt, gt, opts(AlignMode::kNone, -1.0)), UsageError);
}

TEST(Evaluate, WarnsWhenSe3IsFittedOnANearlyStraightWindow) {
  // 36 m straight ahead with a 1 cm wiggle: the rotation about the path is set by noise.
  std::vector<StampedPose> gt;
  for (int i = 0; i <= 900; ++i) {
    StampedPose p;
    p.t = 0.1 * i;
    p.p = Vec3(0.04 * i, 0.01 * std::sin(0.01 * i), 0.0);
    gt.push_back(p);
  }
  for (AlignMode m : {AlignMode::kSe3, AlignMode::kSim3}) {
    const EvalResult r = evaluate(gt, gt, opts(m));
    ASSERT_EQ(r.warnings.size(), 1u);
    EXPECT_NE(r.warnings.front().find("nearly a straight line"), std::string::npos) << r.warnings.front();
    EXPECT_NE(formatTable(r).find("warning:"), std::string::npos);
    EXPECT_NE(toJson(r).find("\"warning\": \"the ground truth"), std::string::npos);
  }
  EXPECT_TRUE(evaluate(gt, gt, opts(AlignMode::kPosYaw)).warnings.empty());
  // The weaving test path (±3 m over 36 m) is well conditioned.
  const auto weave = makeTrajectory(200.0, 10.0);
  const EvalResult ok = evaluate(weave, weave, opts(AlignMode::kSe3));
  EXPECT_TRUE(ok.warnings.empty()) << ok.warnings.front();
  EXPECT_NE(toJson(ok).find("\"warning\": null"), std::string::npos);
}

double jsonNumber(const std::string& json, const std::string& key) {
  const std::regex re("\"" + key + "\": (-?[0-9.eE+-]+)");
  std::smatch m;
  if (!std::regex_search(json, m, re)) return std::nan("");
  return std::stod(m[1]);
}

TEST(Evaluate, TableAndJsonCarryTheLabelledFigures) {
  std::vector<StampedPose> gt, est;
  for (int i = 0; i < 4; ++i) {
    StampedPose p;
    p.t = i;
    p.p = Vec3(10.0 * i, 0, 0);
    gt.push_back(p);
    p.p += Vec3(0.39, 1.82, 0);
    est.push_back(p);
  }
  const EvalResult r = evaluate(gt, est, opts(AlignMode::kNone));
  const std::string table = formatTable(r);
  EXPECT_NE(table.find("RMSE X"), std::string::npos);
  EXPECT_NE(table.find("XY, paper: (RMSE X + RMSE Y) / 2"), std::string::npos);
  EXPECT_NE(table.find("RMSE planar: sqrt(mean(dx^2 + dy^2))"), std::string::npos);
  EXPECT_NE(table.find("RMSE orientation"), std::string::npos);
  EXPECT_NE(table.find("final drift"), std::string::npos);
  EXPECT_NE(table.find("1.105 m"), std::string::npos) << table;  // paper XY (rounded to mm)
  EXPECT_NE(table.find("1.861 m"), std::string::npos) << table;  // hypot(0.39, 1.82)
  EXPECT_EQ(table.find("NEES"), std::string::npos);              // no covariance given
  // Values line up in one column.
  std::vector<std::size_t> cols;
  std::istringstream lines(table);
  bool body = false;  // metric rows follow the dashed rule
  for (std::string line; std::getline(lines, line);) {
    if (line.find("----") != std::string::npos)
      body = true;
    else if (body && (line.back() == 'm' || line.back() == 'g' || line.back() == '%'))
      cols.push_back(line.rfind(' '));
  }
  ASSERT_GE(cols.size(), 10u);
  for (std::size_t c : cols) EXPECT_EQ(c, cols.front()) << table;

  const std::string json = toJson(r);
  EXPECT_NEAR(jsonNumber(json, "xy_paper_m"), 1.105, 1e-9);
  EXPECT_NEAR(jsonNumber(json, "rmse_x_m"), 0.39, 1e-9);
  EXPECT_NEAR(jsonNumber(json, "rmse_y_m"), 1.82, 1e-9);
  EXPECT_NEAR(jsonNumber(json, "rmse_planar_m"), std::hypot(0.39, 1.82), 1e-8);
  EXPECT_NEAR(jsonNumber(json, "path_length_m"), 30.0, 1e-9);
  EXPECT_NE(json.find("\"align\": \"none\""), std::string::npos);
  EXPECT_NE(json.find("\"nees\": null"), std::string::npos);
  EXPECT_EQ(std::count(json.begin(), json.end(), '{'), std::count(json.begin(), json.end(), '}'));
}

TEST(Evaluate, JsonRendersNonFiniteFiguresAsNull) {
  // A hover (no distance travelled) has no drift percentage.
  std::vector<StampedPose> gt(5);
  for (int i = 0; i < 5; ++i) gt[static_cast<std::size_t>(i)].t = i;
  const EvalResult r = evaluate(gt, gt, opts(AlignMode::kNone));
  EXPECT_TRUE(std::isnan(r.drift_percent));
  EXPECT_NE(toJson(r).find("\"drift_percent\": null"), std::string::npos);
  EXPECT_NE(formatTable(r).find("n/a"), std::string::npos);
}

}  // namespace
}  // namespace dvio::eval
