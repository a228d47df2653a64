// RPE and KITTI segment drift against closed-form expectations (issue 15).
//
// The trajectories are built so that the relative error of every pair is known exactly:
//  - a constant velocity bias b (global frame) on a straight path at speed v with a weaving
//    orientation gives E_ij = (Q_i⁻¹Q_j)⁻¹(P_i⁻¹P_j) with translation R_jᵀ b Δt, whose norm is
//    |b| Δt whatever the orientations, and no rotation: |b| / v per metre;
//  - a constant yaw-rate bias w (global frame, R̂ = Rz(w t) R) gives a rotation error
//    R_jᵀ Rz(w Δt) R_j, an angle of |w| Δt: |w| / v rad per metre.
#include <gtest/gtest.h>

#include <cmath>

#include "dvio/error.hpp"
#include "dvio/eval/evaluate.hpp"
#include "dvio/eval/rpe.hpp"
#include "eval_test_util.hpp"

namespace dvio::eval {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRate = 10.0;   // Hz
constexpr double kSpeed = 0.5;   // m/s
constexpr double kDuration = 200.0;

StampedPose straightPose(double t) {
  StampedPose s;
  s.t = t;
  s.p = Vec3(kSpeed * t, 0.0, -5.0);
  s.q = Quat(rotationFromRpy(0.04 * std::sin(0.2 * t), 0.03 * std::cos(0.1 * t), 0.3 * std::sin(0.05 * t)));
  return s;
}

std::vector<StampedPose> straightPath() {
  std::vector<StampedPose> out;
  for (int i = 0; i <= static_cast<int>(kDuration * kRate); ++i) out.push_back(straightPose(i / kRate));
  return out;
}

EvalResult unaligned(const std::vector<StampedPose>& gt, const std::vector<StampedPose>& est) {
  EvalOptions o;
  o.align = AlignMode::kNone;
  return evaluate(gt, est, o);
}

class RpeBias : public ::testing::Test {
 protected:
  void SetUp() override {
    gt_ = straightPath();
    vel_ = gt_;
    for (auto& p : vel_) p.p += bias_ * p.t;
    yaw_ = gt_;
    for (auto& p : yaw_) p.q = (Quat(Eigen::AngleAxisd(w_ * p.t, Vec3::UnitZ())) * p.q).normalized();
  }
  const Vec3 bias_{0.01, -0.02, 0.005};  // m/s
  const double w_ = 0.002;               // rad/s
  std::vector<StampedPose> gt_, vel_, yaw_;
};

TEST_F(RpeBias, VelocityBiasInFrames) {
  const EvalResult ate = unaligned(gt_, vel_);
  const std::size_t n = gt_.size();
  for (bool all : {false, true}) {
    RpeOptions o;
    o.delta = 7;
    o.all_pairs = all;
    const RpeResult r = computeRpe(ate, o);
    // Consecutive: (0,7), (7,14), ...; all pairs: (i, i+7) for every i.
    EXPECT_EQ(r.pairs.size(), all ? n - 7 : (n - 1) / 7) << all;
    const double expected = bias_.norm() * 7 / kRate;
    EXPECT_NEAR(r.trans.rmse, expected, 1e-9);
    EXPECT_NEAR(r.trans.min, expected, 1e-9);
    EXPECT_NEAR(r.trans.max, expected, 1e-9);
    EXPECT_NEAR(r.trans.std, 0.0, 1e-9);
    EXPECT_NEAR(r.rot.max, 0.0, 1e-6);
    for (const auto& p : r.pairs) EXPECT_EQ(p.j - p.i, 7u);
  }
}

TEST_F(RpeBias, VelocityBiasInSecondsAndMetres) {
  const EvalResult ate = unaligned(gt_, vel_);
  for (bool all : {false, true}) {
    RpeOptions s;
    s.delta = 2.5;
    s.unit = DeltaUnit::kSeconds;
    s.all_pairs = all;
    s.delta_tol = 0.0;  // only exact spans (the default 10 % adds shorter pairs at the end)
    const RpeResult rs = computeRpe(ate, s);
    EXPECT_EQ(rs.pairs.size(), all ? gt_.size() - 25 : static_cast<std::size_t>(kDuration / 2.5)) << all;
    EXPECT_NEAR(rs.trans.mean, bias_.norm() * 2.5, 1e-9);
    EXPECT_NEAR(rs.trans.max - rs.trans.min, 0.0, 1e-9);

    RpeOptions m;
    m.delta = 4.0;  // m of ground-truth path: 8 s at 0.5 m/s
    m.unit = DeltaUnit::kMetres;
    m.all_pairs = all;
    m.delta_tol = 0.0;
    const RpeResult rm = computeRpe(ate, m);
    EXPECT_EQ(rm.pairs.size(), all ? gt_.size() - 80 : static_cast<std::size_t>(kDuration / 8.0)) << all;
    EXPECT_NEAR(rm.trans.median, bias_.norm() * 8.0, 1e-9);
    for (const auto& p : rm.pairs) EXPECT_NEAR(p.length, 4.0, 1e-9);
  }
}

TEST_F(RpeBias, AllPairsToleranceAddsTheNearlyLongEnoughPairs) {
  // evo's --delta_tol (relative, 0.1): at the end of the run the pose closest to t + 2.5 s is the
  // last one, kept while its span is within 0.25 s of 2.5 s (2.4 and 2.3 s: two more pairs).
  RpeOptions s;
  s.delta = 2.5;
  s.unit = DeltaUnit::kSeconds;
  s.all_pairs = true;
  const RpeResult r = computeRpe(unaligned(gt_, vel_), s);
  EXPECT_EQ(r.pairs.size(), gt_.size() - 25 + 2);
  EXPECT_NEAR(r.trans.min, bias_.norm() * 2.3, 1e-9);
}

TEST_F(RpeBias, VelocityBiasGivesTheKittiDriftPerMetre) {
  const EvalResult ate = unaligned(gt_, vel_);
  const RpeResult r = computeRpe(ate);
  // 100 m of path: 16 steps of 5 m fit (100 / 16 = 6.25), so 5, 10, ... 40 m.
  ASSERT_EQ(r.segments.size(), 8u);
  for (std::size_t k = 0; k < 8; ++k) {
    const RpeSegment& s = r.segments[k];
    EXPECT_DOUBLE_EQ(s.length, 5.0 * (k + 1));
    // Every pose that has the segment's length still ahead of it starts one.
    EXPECT_EQ(s.n, gt_.size() - static_cast<std::size_t>(std::lround(s.length / kSpeed * kRate)));
    EXPECT_NEAR(s.trans_percent, 100.0 * bias_.norm() / kSpeed, 1e-7);
    EXPECT_NEAR(s.rot_deg_per_100m, 0.0, 1e-5);
  }
  EXPECT_NEAR(r.kitti_trans_percent, 100.0 * bias_.norm() / kSpeed, 1e-7);
}

TEST_F(RpeBias, YawRateBiasGivesTheRotationalDrift) {
  const EvalResult ate = unaligned(gt_, yaw_);
  for (DeltaUnit u : {DeltaUnit::kFrames, DeltaUnit::kSeconds, DeltaUnit::kMetres})
    for (bool all : {false, true}) {
      RpeOptions o;
      o.unit = u;
      o.all_pairs = all;
      o.delta_tol = 0.0;
      o.delta = u == DeltaUnit::kFrames ? 30 : u == DeltaUnit::kSeconds ? 3.0 : 1.5;  // all 3 s
      const RpeResult r = computeRpe(ate, o);
      ASSERT_GT(r.pairs.size(), 10u);
      const double expected_deg = w_ * 3.0 * 180.0 / kPi;
      EXPECT_NEAR(r.rot.mean, expected_deg, 1e-7) << deltaUnitName(u) << all;
      EXPECT_NEAR(r.rot.max - r.rot.min, 0.0, 1e-7);
    }
  const RpeResult r = computeRpe(ate, {});
  for (const RpeSegment& s : r.segments) EXPECT_NEAR(s.rot_deg_per_100m, 100.0 * w_ / kSpeed * 180.0 / kPi, 1e-6);
}

TEST_F(RpeBias, ARigidAlignmentDoesNotChangeTheRpe) {
  // On the weaving 3D path (se3-alignable), the estimate turned and shifted: the same RPE as
  // unaligned, since E_ij does not see a global rigid transform.
  const auto gt = test::makeTrajectory(200.0, 10.0);
  auto est = gt;
  for (auto& p : est) p.p += bias_ * p.t;
  const auto moved = test::transformed(est, Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix(),
                                       Vec3(5, -3, 2));
  EvalOptions o;
  o.align = AlignMode::kSe3;
  const RpeResult a = computeRpe(evaluate(gt, moved, o), {});
  o.align = AlignMode::kNone;
  const RpeResult b = computeRpe(evaluate(gt, est, o), {});
  EXPECT_NEAR(a.trans.rmse, b.trans.rmse, 1e-9);
  EXPECT_NEAR(a.kitti_trans_percent, b.kitti_trans_percent, 1e-6);
}

TEST(RpeStats, MatchesHandComputedFigures) {
  const Stats s = statsOf({1.0, 2.0, 4.0, 5.0});
  EXPECT_EQ(s.n, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 3.0);
  EXPECT_DOUBLE_EQ(s.median, 3.0);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt((1.0 + 4.0 + 16.0 + 25.0) / 4.0));
  EXPECT_DOUBLE_EQ(s.std, std::sqrt((4.0 + 1.0 + 1.0 + 4.0) / 4.0));  // population std, as evo's
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 5.0);
  EXPECT_TRUE(std::isnan(statsOf({}).rmse));
}

TEST(RpeSegments, LengthsFitTheRun) {
  EXPECT_EQ(kittiSegmentLengths(200.0), (std::vector<double>{10, 20, 30, 40, 50, 60, 70, 80}));
  EXPECT_EQ(kittiSegmentLengths(4000.0), (std::vector<double>{200, 400, 600, 800, 1000, 1200, 1400, 1600}));
  EXPECT_EQ(kittiSegmentLengths(60.0).front(), 2.0);
  EXPECT_TRUE(kittiSegmentLengths(0.0).empty());
}

TEST(RpeOptionsCheck, BadDeltasAreUsageErrors) {
  const auto gt = straightPath();
  const EvalResult ate = unaligned(gt, gt);
  RpeOptions o;
  o.delta = 0.0;
  EXPECT_THROW(computeRpe(ate, o), UsageError);
  o.delta = 1.5;  // frames must be whole
  EXPECT_THROW(computeRpe(ate, o), UsageError);
  o.delta = 1e6;  // longer than the run: no pairs, a warning
  const RpeResult r = computeRpe(ate, o);
  EXPECT_TRUE(r.pairs.empty());
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings.front().find("no pair"), std::string::npos);
}

TEST_F(RpeBias, NoPairOrSegmentSpansAGapInTheAssociation) {
  // No estimate from 100.0 to 130.0 s: the poses before (t = 0 ... 99.9 s, 1000 of them) and after
  // (130.0 ... 200.0 s, 701) are two stretches.  A 1-frame pair across the hole would measure
  // 30 s of bias (|b| 30.1 s = 0.7 m) as one frame.
  std::vector<StampedPose> est;
  for (const auto& p : vel_)
    if (p.t < 100.0 - 1e-9 || p.t > 130.0 - 1e-9) est.push_back(p);
  const EvalResult ate = unaligned(gt_, est);
  ASSERT_EQ(ate.n_pairs, 1701u);
  EXPECT_EQ(associationGaps(ate.poses, ate.options.gap_factor), std::vector<std::size_t>{999});
  const RpeResult r = computeRpe(ate, {});
  EXPECT_EQ(r.pairs.size(), 999u + 700u);
  for (const RpePair& p : r.pairs) EXPECT_NEAR(p.t_j - p.t_i, 0.1, 1e-9) << p.t_i;
  EXPECT_NEAR(r.trans.max, bias_.norm() * 0.1, 1e-9);
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings.back().find("1 gap(s)"), std::string::npos) << r.warnings.back();
  // KITTI: a start has a segment of length L when its stretch holds a pose L further; poses are
  // 0.05 m apart, so a stretch of m poses gives m - L / 0.05 segments (none when it is shorter).
  ASSERT_FALSE(r.segments.empty());
  for (const RpeSegment& seg : r.segments) {
    const auto steps = static_cast<std::size_t>(std::lround(seg.length / (kSpeed / kRate)));
    auto starts = [steps](std::size_t m) { return m > steps ? m - steps : std::size_t{0}; };
    EXPECT_EQ(seg.n, starts(1000) + starts(701)) << seg.length;
    EXPECT_NEAR(seg.trans_percent, 100.0 * bias_.norm() / kSpeed, 1e-6) << seg.length;
  }
  // Without the hole every start but the last L / 0.05 has its segment.
  const RpeResult full = computeRpe(unaligned(gt_, vel_), {});
  for (const RpeSegment& seg : full.segments)
    EXPECT_EQ(seg.n, 2001u - static_cast<std::size_t>(std::lround(seg.length / (kSpeed / kRate)))) << seg.length;
}

TEST(RpeStatic, NoSegmentDriftOnAStaticTrajectory) {
  std::vector<StampedPose> gt;
  for (int i = 0; i < 100; ++i) {
    StampedPose p;
    p.t = i * 0.05;
    p.p = Vec3(1.0 + 1e-3 * std::sin(i), 2.0, 0.5);
    gt.push_back(p);
  }
  const EvalResult ate = unaligned(gt, gt);
  ASSERT_TRUE(ate.is_static);
  const RpeResult r = computeRpe(ate, {});
  EXPECT_TRUE(r.segments.empty());
  EXPECT_TRUE(std::isnan(r.kitti_trans_percent));
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings.back().find("no segment drift"), std::string::npos);
}

}  // namespace
}  // namespace dvio::eval
