// NEES: errors drawn from the stated covariance must give a mean NEES of 3 (Monte Carlo), an
// understated covariance a larger one; the orientation error lives in the IMU frame.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include "dvio/error.hpp"
#include "dvio/eval/evaluate.hpp"
#include "eval_test_util.hpp"

namespace dvio::eval {
namespace {

struct NeesCase {
  std::vector<StampedPose> gt, est;
  std::vector<PoseCovariance> cov;
};

// est = gt perturbed by e_p ~ N(0, P_pos) and, in the IMU frame, R_gt = R_est Exp(θ) with
// θ ~ N(0, P_rot): R_est = R_gt Exp(-θ).  The covariance file states P_pos * cov_factor.
NeesCase drawCase(std::mt19937& rng, std::size_t n, double cov_factor) {
  NeesCase c;
  c.gt = test::makeTrajectory(static_cast<double>(n - 1) * 0.1, 10.0);
  std::normal_distribution<double> z(0.0, 1.0);
  for (const StampedPose& g : c.gt) {
    const Mat3 P_pos = test::randomSpd(rng, 0.01, 0.5);
    const Mat3 P_rot = test::randomSpd(rng, 1e-5, 1e-3);
    const Mat3 Lp = P_pos.llt().matrixL(), Lr = P_rot.llt().matrixL();
    const Vec3 e = Lp * Vec3(z(rng), z(rng), z(rng));
    const Vec3 th = Lr * Vec3(z(rng), z(rng), z(rng));
    StampedPose s = g;
    s.p = g.p + e;
    s.q = Quat(g.q.toRotationMatrix() * expSO3(-th));
    c.est.push_back(s);
    c.cov.push_back({g.t, cov_factor * P_pos, cov_factor * P_rot});
  }
  return c;
}

// No alignment and the NEES in that same (raw) frame: the estimate is compared as it stands.
EvalOptions noAlign() {
  EvalOptions o;
  o.align = AlignMode::kNone;
  o.nees_frame = NeesFrame::kAlignment;
  o.cov_name = "run.cov.csv";
  return o;
}

TEST(Nees, MonteCarloSamplesFromTheStatedCovarianceGiveThree) {
  // 4000 poses: the mean of χ²(3) samples has SD sqrt(6 / 4000) = 0.039; ±0.16 is 4 SD.
  std::mt19937 rng(21);
  const NeesCase c = drawCase(rng, 4000, 1.0);
  const EvalResult r = evaluate(c.gt, c.est, noAlign(), &c.cov);
  ASSERT_TRUE(r.has_nees);
  EXPECT_EQ(r.nees.poses, 4000u);
  EXPECT_NEAR(r.nees.position, 3.0, 0.16);
  EXPECT_NEAR(r.nees.orientation, 3.0, 0.16);
  EXPECT_NE(formatTable(r).find("NEES position"), std::string::npos);
}

TEST(Nees, AnOverconfidentCovarianceIsExposed) {
  // The file states a quarter of the true covariance: NEES ≈ 12.
  std::mt19937 rng(22);
  const NeesCase c = drawCase(rng, 4000, 0.25);
  const EvalResult r = evaluate(c.gt, c.est, noAlign(), &c.cov);
  EXPECT_NEAR(r.nees.position, 12.0, 0.64);
  EXPECT_NEAR(r.nees.orientation, 12.0, 0.64);
}

TEST(Nees, PositionCovarianceFollowsTheAlignment) {
  // The estimate lives in a frame rotated by R (its covariance rotated with it, R P Rᵀ).  The se3
  // alignment rotates it back; unless the covariance is rotated too, an anisotropic P gives a
  // NEES far from 3.
  std::mt19937 rng(23);
  NeesCase c = drawCase(rng, 4000, 1.0);
  const Mat3 R = Eigen::AngleAxisd(1.2, Vec3(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  // Strongly anisotropic, fixed covariance so a missing rotation would show.
  const Mat3 P = Vec3(0.4, 0.01, 0.05).asDiagonal();
  const Mat3 L = P.llt().matrixL();
  std::normal_distribution<double> z(0.0, 1.0);
  for (std::size_t i = 0; i < c.gt.size(); ++i) {
    c.est[i].p = c.gt[i].p + L * Vec3(z(rng), z(rng), z(rng));
    c.cov[i].P_pos = P;
  }
  c.est = test::transformed(c.est, R, Vec3(10, -20, 3));
  for (auto& k : c.cov) k.P_pos = R * k.P_pos * R.transpose();
  EvalOptions o = noAlign();
  o.align = AlignMode::kSe3;
  o.align_window = 0.0;
  o.nees_frame = NeesFrame::kAlignment;
  const EvalResult r = evaluate(c.gt, c.est, o, &c.cov);
  EXPECT_LT((r.alignment.R - R.transpose()).norm(), 0.01);
  EXPECT_NEAR(r.nees.position, 3.0, 0.16);
  // The IMU-frame orientation error does not change under a global rotation of the estimate.
  EXPECT_NEAR(r.nees.orientation, 3.0, 0.16);
}

// The filter's frame differs from the ground truth's by the initial yaw and position only; the
// first pose is exact (the filter sets it at initialization).
NeesCase inFilterFrame(std::mt19937& rng, const Mat3& R, const Vec3& t) {
  NeesCase c = drawCase(rng, 4000, 1.0);
  c.est[0].p = c.gt[0].p;
  c.est[0].q = c.gt[0].q;
  c.est = test::transformed(c.est, R, t);
  for (auto& k : c.cov) k.P_pos = R * k.P_pos * R.transpose();
  return c;
}

TEST(Nees, InitialFrameRemovesTheStartingYawAndPositionOnly) {
  std::mt19937 rng(24);
  const Mat3 yaw = Eigen::AngleAxisd(-2.1, Vec3::UnitZ()).toRotationMatrix();
  const NeesCase c = inFilterFrame(rng, yaw, Vec3(4, -7, 1.5));
  EvalOptions o = noAlign();  // the ATE alignment plays no part in the initial frame
  o.nees_frame = NeesFrame::kInitialPose;
  const EvalResult r = evaluate(c.gt, c.est, o, &c.cov);
  EXPECT_EQ(r.nees.frame, NeesFrame::kInitialPose);
  EXPECT_NEAR(r.nees.position, 3.0, 0.16);
  EXPECT_NEAR(r.nees.orientation, 3.0, 0.16);
  EXPECT_NE(formatTable(r).find("initial frame"), std::string::npos);
  EXPECT_NE(toJson(r).find("\"frame\": \"initial\""), std::string::npos);

  // A tilt is an error the filter must own (roll and pitch are observable): the initial frame
  // does not take it away, the position NEES explodes (0.05 rad of pitch over a 160 m track).
  std::mt19937 rng2(24);
  const Mat3 tilt = Eigen::AngleAxisd(0.05, Vec3::UnitY()).toRotationMatrix();
  const NeesCase d = inFilterFrame(rng2, tilt, Vec3::Zero());
  EXPECT_GT(evaluate(d.gt, d.est, o, &d.cov).nees.position, 30.0);
}

TEST(Nees, FrameNamesParse) {
  EXPECT_EQ(parseNeesFrame("initial"), NeesFrame::kInitialPose);
  EXPECT_EQ(parseNeesFrame("alignment"), NeesFrame::kAlignment);
  EXPECT_THROW(parseNeesFrame("aligned"), UsageError);
}

TEST(Nees, OrientationErrorIsExpressedInTheImuFrame) {
  // One pose headed 90° left; the estimate is off by 0.01 rad about the IMU x axis (R = R̂ Exp(θ),
  // θ = (0.01, 0, 0)).  With P_rot = diag(1e-4, 1, 1) the NEES is (0.01)² / 1e-4 = 1.  Expressed
  // in the global frame the same error would lie along y and give 1e-4 instead.
  StampedPose g;
  g.t = 0.0;
  g.q = Quat(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()));
  StampedPose e = g;
  e.q = Quat(g.q.toRotationMatrix() * expSO3(Vec3(-0.01, 0, 0)));
  e.p = Vec3(0.1, 0.0, 0.0);
  const std::vector<PoseCovariance> cov = {{0.0, Vec3(0.01, 1.0, 1.0).asDiagonal(), Vec3(1e-4, 1.0, 1.0).asDiagonal()}};
  const EvalResult r = evaluate({g}, {e}, noAlign(), &cov);
  EXPECT_NEAR(r.nees.orientation, 1.0, 1e-9);
  EXPECT_NEAR(r.nees.position, 1.0, 1e-12);  // (0.1)² / 0.01
}

TEST(Nees, CovarianceRowsAreMatchedByTimestamp) {
  std::mt19937 rng(24);
  NeesCase c = drawCase(rng, 100, 1.0);
  // Keep every other row, at stamps printed with 6 decimals: 50 poses get a NEES.
  std::vector<PoseCovariance> half;
  for (std::size_t i = 0; i < c.cov.size(); i += 2) {
    half.push_back(c.cov[i]);
    half.back().t = std::round(half.back().t * 1e6) / 1e6 + 4e-7;
  }
  const EvalResult r = evaluate(c.gt, c.est, noAlign(), &half);
  EXPECT_EQ(r.nees.poses, 50u);
}

TEST(Nees, BadCovarianceFilesAreRejectedByName) {
  std::mt19937 rng(25);
  NeesCase c = drawCase(rng, 10, 1.0);
  auto shifted = c.cov;
  for (auto& k : shifted) k.t += 1000.0;
  try {
    evaluate(c.gt, c.est, noAlign(), &shifted);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("run.cov.csv: ", 0), 0u) << e.what();
  }
  auto singular = c.cov;
  singular[3].P_pos = Mat3::Zero();
  try {
    evaluate(c.gt, c.est, noAlign(), &singular);
    FAIL();
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("run.cov.csv: ", 0), 0u) << m;
    EXPECT_NE(m.find("not positive definite"), std::string::npos) << m;
    EXPECT_NE(m.find("t = 0.300000"), std::string::npos) << m;
  }
  auto bad_rot = c.cov;
  bad_rot[2].P_rot(0, 0) = -1.0;
  EXPECT_THROW(evaluate(c.gt, c.est, noAlign(), &bad_rot), InputError);
}

}  // namespace
}  // namespace dvio::eval
