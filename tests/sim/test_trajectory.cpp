// Trajectories: the derivatives the IMU is built from equal central differences of pose(t); the
// curves are C2 across maneuver joins; the icewater plan hits the paper's figures (§V).
#include <gtest/gtest.h>

#include <cmath>

#include "dvio/sim/scenario.hpp"
#include "dvio/sim/simulator.hpp"
#include "dvio/sim/spline.hpp"
#include "dvio/sim/trajectory.hpp"
#include "sim_test_util.hpp"

namespace dvio::sim {
namespace {

/// Body rate from poses only: Log(R(t-h)^T R(t+h)) / 2h (second-order accurate).
Vec3 numericRate(const Trajectory& tr, double t, double h) {
  const Mat3 Ra = tr.pose(t - h).q.toRotationMatrix(), Rb = tr.pose(t + h).q.toRotationMatrix();
  return logSO3(Ra.transpose() * Rb) / (2.0 * h);
}

/// Checks v, a and ω of `tr` at t against central differences of pose(t).
/// h2: step of the second difference (smaller where the acceleration has kinks, e.g. B-spline knots).
void expectDerivativesMatch(const Trajectory& tr, double t, double tol_v, double tol_a, double tol_w,
                            double h2 = 1e-3) {
  const double h1 = 1e-4;
  const KinematicState s = tr.state(t);
  const Vec3 p_m = tr.pose(t - h1).p, p_p = tr.pose(t + h1).p;
  const Vec3 v_num = (p_p - p_m) / (2.0 * h1);
  const Vec3 a_num = (tr.pose(t + h2).p - 2.0 * tr.pose(t).p + tr.pose(t - h2).p) / (h2 * h2);
  EXPECT_LT((s.v - v_num).norm(), tol_v) << "t = " << t;
  EXPECT_LT((s.a - a_num).norm(), tol_a) << "t = " << t;
  EXPECT_LT((s.w - numericRate(tr, t, h1)).norm(), tol_w) << "t = " << t;
  // The pose accessors agree with state().
  EXPECT_LT((tr.velocity(t) - s.v).norm(), 1e-15);
  EXPECT_LT((tr.angularVelocity(t) - s.w).norm(), 1e-15);
}

PlannedTrajectory icewaterTrajectory() { return PlannedTrajectory(loadScenario(simtest::scenarioFile()).trajectory); }

TEST(PiecewisePolynomial, RampAndMinJerkMatchClosedForms) {
  PiecewisePolynomial f;
  f.appendMinJerk(4.0, 2.0);        // 0 -> 2 in 4 s
  f.appendRateRamp(5.0, 0.0, 0.4);  // rate 0 -> 0.4: covers 1 m
  f.appendConstantRate(10.0, 0.4);
  // Min-jerk midpoint: value delta/2, peak rate 1.875 delta / T.
  EXPECT_NEAR(f.eval(2.0).f, 1.0, 1e-12);
  EXPECT_NEAR(f.eval(2.0).d1, 1.875 * 2.0 / 4.0, 1e-12);
  EXPECT_NEAR(f.eval(4.0).f, 2.0, 1e-12);
  // The ramp covers (r0 + r1) T / 2 and ends at the cruise rate with zero acceleration.
  EXPECT_NEAR(f.eval(9.0).f, 3.0, 1e-12);
  EXPECT_NEAR(f.eval(9.0 - 1e-9).d1, 0.4, 1e-9);
  EXPECT_NEAR(f.eval(9.0 - 1e-9).d2, 0.0, 1e-8);
  EXPECT_NEAR(f.eval(19.0).f, 3.0 + 4.0, 1e-12);
  // Outside: held at the end values.
  EXPECT_NEAR(f.eval(-1.0).f, 0.0, 1e-15);
  EXPECT_NEAR(f.eval(100.0).f, 7.0, 1e-12);
}

TEST(PlannedTrajectory, DerivativesEqualCentralDifferences) {
  const PlannedTrajectory tr = icewaterTrajectory();
  ASSERT_GT(tr.endTime(), 600.0);
  for (double t = 0.37; t < tr.endTime() - 0.01; t += 3.7) expectDerivativesMatch(tr, t, 1e-7, 1e-5, 1e-7);
}

TEST(PlannedTrajectory, IsC2AcrossManeuverJoins) {
  const PlannedTrajectory tr = icewaterTrajectory();
  ASSERT_GT(tr.segments().size(), 10u);
  for (const auto& seg : tr.segments()) {
    const double t = seg.t0;
    if (t <= 0.0) continue;
    const KinematicState a = tr.state(t - 1e-9), b = tr.state(t + 1e-9);
    EXPECT_LT((a.p - b.p).norm(), 1e-8) << "join at " << t;
    EXPECT_LT((a.v - b.v).norm(), 1e-7) << "join at " << t;
    EXPECT_LT((a.a - b.a).norm(), 1e-6) << "join at " << t;
    EXPECT_LT((a.w - b.w).norm(), 1e-7) << "join at " << t;
  }
}

TEST(PlannedTrajectory, StartsAtRestAtTheOriginWithZeroYaw) {
  const PlannedTrajectory tr = icewaterTrajectory();
  const KinematicState s = tr.state(0.0);
  EXPECT_LT(s.p.norm(), 1e-12);
  EXPECT_LT(s.v.norm(), 1e-12);
  EXPECT_LT(s.a.norm(), 1e-12);
  EXPECT_LT(s.w.norm(), 1e-12);
  EXPECT_LT(s.q.angularDistance(Quat::Identity()), 1e-12);
}

// The scenario's rest_at_start: exactly at rest for the static initialization's window (the IMU
// reads the bias alone), then the small motions fade in (C2 at the start of the fade-in).
TEST(PlannedTrajectory, HoldsExactlyStillForRestAtStartThenFadesTheMotionsIn) {
  PlanParams p = loadScenario(simtest::scenarioFile()).trajectory;
  ASSERT_EQ(p.rest_at_start, 5.0) << "configs/scenarios/icewater.yaml";
  const PlannedTrajectory tr(p);
  for (double t = 0.0; t < p.rest_at_start; t += 0.01) {
    const KinematicState s = tr.state(t);
    ASSERT_EQ(s.w.norm(), 0.0) << "t = " << t;
    ASSERT_EQ(s.a.norm(), 0.0) << "t = " << t;
    ASSERT_EQ(s.p.norm(), 0.0) << "t = " << t;
  }
  const KinematicState a = tr.state(p.rest_at_start - 1e-9), b = tr.state(p.rest_at_start + 1e-9);
  EXPECT_LT((a.w - b.w).norm(), 1e-9);
  EXPECT_LT((a.a - b.a).norm(), 1e-9);
  EXPECT_GT(tr.state(p.rest_at_start + 3.0).w.norm(), 1e-4) << "the motions have started";
  expectDerivativesMatch(tr, p.rest_at_start + 0.5, 1e-7, 1e-5, 1e-7);
  // Without the rest the fade-in starts at 0: at 2 s the vehicle already turns at ~1e-3 rad/s.
  p.rest_at_start = 0.0;
  EXPECT_GT(PlannedTrajectory(p).state(2.0).w.norm(), 5e-4);
}

TEST(PlannedTrajectory, IcewaterHitsThePapersFigures) {
  const ScenarioParams sc = loadScenario(simtest::scenarioFile());
  const PlannedTrajectory tr(sc.trajectory);
  const double T = tr.endTime();
  // ~20 min and ~200 m in all (paper §V).
  EXPECT_GT(T, 18.0 * 60.0);
  EXPECT_LT(T, 22.0 * 60.0);
  const double L = pathLength(tr, 0.0, T);
  EXPECT_GT(L, 185.0);
  EXPECT_LT(L, 215.0);

  // Transects of ~40 m each way along x at ~0.4 m/s; depth: starts at z = 0 (4 m), rises ~2 m.
  double xmin = 1e9, xmax = -1e9, vmax = 0.0, roll_max = 0.0, pitch_max = 0.0, ymax = 0.0;
  for (double t = 0.0; t <= T; t += 0.5) {
    const KinematicState s = tr.state(t);
    xmin = std::min(xmin, s.p.x());
    xmax = std::max(xmax, s.p.x());
    ymax = std::max(ymax, std::abs(s.p.y()));
    vmax = std::max(vmax, s.v.head<2>().norm());
    const Mat3 R = s.q.toRotationMatrix();
    roll_max = std::max(roll_max, std::abs(std::atan2(R(2, 1), R(2, 2))));
    pitch_max = std::max(pitch_max, std::abs(std::asin(-R(2, 0))));
  }
  EXPECT_NEAR(xmin, 0.0, 0.05);
  EXPECT_NEAR(xmax, 40.0, 0.05);
  EXPECT_GT(vmax, 0.38);
  EXPECT_LT(vmax, 0.45);
  EXPECT_GT(ymax, 0.05);  // slight sway
  EXPECT_LT(ymax, 0.5);
  const double deg = 3.14159265358979323846 / 180.0;
  EXPECT_GT(roll_max, 1.0 * deg);  // small roll/pitch: a few degrees
  EXPECT_LT(roll_max, 5.0 * deg);
  EXPECT_GT(pitch_max, 1.0 * deg);
  EXPECT_LT(pitch_max, 5.0 * deg);
  EXPECT_NEAR(tr.state(60.0).p.z(), 2.0, 0.05);

  // A 2-3 min hover near the deployment hole after the second transect, short hovers elsewhere.
  int transects = 0, long_hover_after = -1, short_hovers = 0;
  for (const auto& seg : tr.segments()) {
    if (seg.kind == Maneuver::Kind::Transect) ++transects;
    if (seg.kind != Maneuver::Kind::Hover) continue;
    const double d = seg.t1 - seg.t0;
    if (d >= 120.0 && d <= 180.0) {
      long_hover_after = transects;
      const Vec3 c = tr.state(0.5 * (seg.t0 + seg.t1)).p;
      EXPECT_LT(c.head<2>().norm(), 1.0) << "the long hover is near the deployment hole";
      // Hovering: the vehicle only drifts with the sway.
      EXPECT_LT((tr.state(seg.t1).p - tr.state(seg.t0).p).head<1>().norm(), 1e-9);
    } else if (d >= 10.0 && d < 120.0) {
      ++short_hovers;
    }
  }
  EXPECT_EQ(long_hover_after, 2);
  EXPECT_GE(short_hovers, 3);
  EXPECT_GE(transects, 5);
}

TEST(PoseFileTrajectory, FitsPosesStartsAtOriginAndHasExactDerivatives) {
  // A smooth analytic path (helix with rolling and yawing attitude), sampled at a jittered 20 Hz
  // as a pose file would be, starting away from the origin with yaw 0.7 rad.
  auto truth = [](double t) {
    StampedPose p;
    p.t = 1000.0 + t;
    p.p = Vec3(5.0 + 2.0 * std::cos(0.2 * t), -3.0 + 2.0 * std::sin(0.2 * t), 1.2 + 0.1 * std::sin(0.5 * t));
    p.q = Quat(rotationFromRpy(0.05 * std::sin(0.7 * t), 0.03 * std::cos(0.4 * t), 0.7 + 0.2 * t));
    return p;
  };
  std::vector<StampedPose> poses;
  for (int k = 0; k <= 1200; ++k) poses.push_back(truth(0.05 * k + 0.004 * std::sin(1.3 * k)));
  const PoseFileTrajectory tr(poses, 0.1, "helix.tum");
  EXPECT_NEAR(tr.timeShift(), poses.front().t, 1e-12);
  EXPECT_NEAR(tr.endTime(), 60.0, 0.1);

  // Starts at the origin of G with yaw 0.
  const KinematicState s0 = tr.state(0.0);
  EXPECT_LT(s0.p.norm(), 1e-12);
  EXPECT_NEAR(yawOf(s0.q.toRotationMatrix()), 0.0, 1e-12);

  // The spline is the input moved by one rigid motion: compare shapes through relative poses,
  // which a rigid motion does not change (B-spline smoothing error ~ h^2 |p''| / 6 << 1 cm).
  const StampedPose a0 = truth(poses.front().t - 1000.0);
  for (double t = 5.0; t < 55.0; t += 2.5) {
    const StampedPose at = truth(poses.front().t - 1000.0 + t);
    const Mat3 Rrel_true = a0.q.toRotationMatrix().transpose() * at.q.toRotationMatrix();
    const Vec3 prel_true = a0.q.toRotationMatrix().transpose() * (at.p - a0.p);
    const KinematicState st = tr.state(t);
    const Mat3 Rrel = s0.q.toRotationMatrix().transpose() * st.q.toRotationMatrix();
    const Vec3 prel = s0.q.toRotationMatrix().transpose() * (st.p - s0.p);
    EXPECT_LT((prel - prel_true).norm(), 0.01) << "t = " << t;
    EXPECT_LT(logSO3(Rrel_true.transpose() * Rrel).norm(), 0.005) << "t = " << t;
  }
  // Exact derivatives, including across knots.
  for (double t = 0.013; t < tr.endTime() - 0.01; t += 0.731) expectDerivativesMatch(tr, t, 1e-7, 1e-4, 1e-7);
  for (double t = 1.0; t < 10.0; t += 1.0) {  // knots: C2 in position, C1 in body rate
    const KinematicState a = tr.state(t - 1e-9), b = tr.state(t + 1e-9);
    EXPECT_LT((a.a - b.a).norm(), 1e-6);
    EXPECT_LT((a.w - b.w).norm(), 1e-6);
  }
}

TEST(PoseFileTrajectory, RealTumFile) {
  const std::string f = "/work/shared/data/trajectories/tum_corridor1_512_16_okvis.txt";
  if (!std::filesystem::exists(f)) GTEST_SKIP() << "pose file not available: " << f;
  ScenarioParams sc = loadScenario(simtest::scenarioFile(), {"pose_file.path=" + f, "camera.mode=none"});
  const Simulator sim(sc);
  const Trajectory& tr = sim.trajectory();
  EXPECT_GT(tr.endTime(), 250.0);
  // Ice ~1.5 m above the path's mean height; the water surface the draft above that.
  const auto* pf = dynamic_cast<const PoseFileTrajectory*>(&tr);
  ASSERT_NE(pf, nullptr);
  EXPECT_NEAR(sim.iceParams().mean_z, pf->meanZ() + 1.5, 1e-12);
  EXPECT_NEAR(sim.environment().depth_at_start, pf->meanZ() + 1.5 + sc.ice.draft, 1e-12);
  // Walking data: the cubic B-spline's acceleration is piecewise linear with large jerk jumps at the
  // knots, so the second difference needs a short step (its error ~ h |Δjerk|).
  for (double t = 0.5; t < tr.endTime() - 1.0; t += 17.3) expectDerivativesMatch(tr, t, 1e-6, 2e-3, 1e-6, 1e-4);
}

TEST(PoseFileTrajectory, TooShortFileIsAnInputError) {
  std::vector<StampedPose> poses(2);
  poses[1].t = 0.05;
  simtest::expectInputError([&] { PoseFileTrajectory tr(poses, 0.1, "short.tum"); }, {"short.tum"});
}

}  // namespace
}  // namespace dvio::sim
