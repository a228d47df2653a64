// Issue 25 item 5: the kernel previews an update without applying it (Kernel::previewUpdate), by
// the update's own arithmetic (dvio/kalman_step.hpp), and the update factors S once.
#include <gtest/gtest.h>

#include <boost/math/distributions/chi_squared.hpp>
#include <cmath>

#include "dvio/error.hpp"
#include "dvio/kalman_step.hpp"
#include "dvio/testing/test_kernel.hpp"

using namespace dvio;

namespace {

/// A kernel whose state is the IMU (σ = 1e-3) and a 3-vector x with prior P0 (uncorrelated).
struct Tiny {
  dvio::testing::TestKernel k;
  std::shared_ptr<const Vec3Var> x;
  explicit Tiny(const Eigen::Matrix3d& P0, const Vec3& x0 = Vec3(1.0, -2.0, 0.5)) {
    k.setImuState(0.0, Quat::Identity(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), 1e-3);
    auto v = std::make_shared<Vec3Var>("test.x", x0);
    k.registerVariable(v, P0);
    x = v;
  }
};

Linearization measurement(const std::shared_ptr<const Vec3Var>& x, const Eigen::MatrixXd& H, const Eigen::VectorXd& r,
                          const Eigen::MatrixXd& R) {
  Linearization lin(static_cast<int>(r.size()));
  lin.add(x, H);
  lin.residual() = r;
  lin.noise() = R;
  return lin;
}

UpdateOptions ungated() {
  UpdateOptions o;
  o.gate = false;
  o.who = "test";
  return o;
}

}  // namespace

TEST(PreviewUpdate, EqualsTheHandComputedKalmanStep) {
  // P = diag(1, 2, 3), z = x₀ + x₂ + noise (R = 1), r = 5: S = 1 + 3 + 1 = 5, K = P Hᵀ / S =
  // [1, 0, 3]ᵀ / 5, δx = K r = [1, 0, 3]ᵀ, chi² = r² / S = 5, P⁺ = P − K S Kᵀ.
  Tiny t(Eigen::Vector3d(1.0, 2.0, 3.0).asDiagonal());
  Eigen::MatrixXd H(1, 3);
  H << 1.0, 0.0, 1.0;
  const Linearization lin = measurement(t.x, H, Eigen::VectorXd::Constant(1, 5.0), Eigen::MatrixXd::Identity(1, 1));
  UpdatePreview p;
  t.k.previewUpdate(lin, p, /*covariance=*/true);
  ASSERT_TRUE(p.ok());
  EXPECT_NEAR(p.chi2(), 5.0, 1e-12);
  EXPECT_NEAR(p.of(*t.x)(0), 1.0, 1e-12);
  EXPECT_NEAR(p.of(*t.x)(1), 0.0, 1e-12);
  EXPECT_NEAR(p.of(*t.x)(2), 3.0, 1e-12);
  // The IMU is uncorrelated with x: the update does not move it.
  EXPECT_NEAR(p.dx().head(15).norm(), 0.0, 1e-15);
  Eigen::Matrix3d Ppost;
  Ppost << 0.8, 0.0, -0.6,  //
      0.0, 2.0, 0.0,        //
      -0.6, 0.0, 1.2;
  const int i = t.x->index();
  EXPECT_LT((p.covariance().block<3, 3>(i, i) - Ppost).cwiseAbs().maxCoeff(), 1e-12);
  // The whitened innovation: S = L Lᵀ, w = L⁻¹ r, ‖w‖² = chi².
  ASSERT_TRUE(p.step().cholesky());
  EXPECT_NEAR(p.step().whitened()(0), 5.0 / std::sqrt(5.0), 1e-12);
}

TEST(PreviewUpdate, EqualsTheClosedFormPosteriorOfACorrelatedTwoRowUpdate) {
  // Information form as the independent answer: P⁺ = (P⁻¹ + Hᵀ R⁻¹ H)⁻¹, δx = P⁺ Hᵀ R⁻¹ r.
  Eigen::Matrix3d P0;
  P0 << 0.5, 0.1, 0.0, 0.1, 0.3, 0.05, 0.0, 0.05, 0.2;
  Tiny t(P0);
  Eigen::MatrixXd H(2, 3);
  H << 1.0, 2.0, 0.0,  //
      0.0, -1.0, 3.0;
  Eigen::MatrixXd R(2, 2);
  R << 0.04, 0.01, 0.01, 0.09;
  Eigen::VectorXd r(2);
  r << 0.3, -0.2;
  UpdatePreview p;
  t.k.previewUpdate(measurement(t.x, H, r, R), p, true);
  ASSERT_TRUE(p.ok());
  const Eigen::Matrix3d Pi = P0.inverse() + H.transpose() * R.inverse() * H;
  const Eigen::Matrix3d Ppost = Pi.inverse();
  const Eigen::Vector3d dx = Ppost * H.transpose() * R.inverse() * r;
  EXPECT_LT((p.of(*t.x) - dx).cwiseAbs().maxCoeff(), 1e-12);
  const int i = t.x->index();
  EXPECT_LT((p.covariance().block<3, 3>(i, i) - Ppost).cwiseAbs().maxCoeff(), 1e-12);
  const Eigen::Matrix2d S = H * P0 * H.transpose() + R;
  EXPECT_NEAR(p.chi2(), r.dot(S.inverse() * r), 1e-12);
}

TEST(PreviewUpdate, LeavesStateAndCovarianceUntouched) {
  Eigen::Matrix3d P0;
  P0 << 0.5, 0.1, 0.0, 0.1, 0.3, 0.05, 0.0, 0.05, 0.2;
  Tiny t(P0);
  Eigen::MatrixXd H(1, 3);
  H << 1.0, -1.0, 2.0;
  const Linearization lin = measurement(t.x, H, Eigen::VectorXd::Constant(1, 0.7), Eigen::MatrixXd::Identity(1, 1));
  const Eigen::MatrixXd P_before = t.k.state().covariance();
  const Vec3 x_before = t.x->value();
  const Vec3 v_before = t.k.state().imu.v->value();
  UpdatePreview p;
  t.k.previewUpdate(lin, p, true);
  t.k.previewUpdate(lin, p, false);
  EXPECT_EQ(t.k.state().covariance(), P_before);
  EXPECT_EQ(t.x->value(), x_before);
  EXPECT_EQ(t.k.state().imu.v->value(), v_before);
  EXPECT_EQ(t.k.updates, 0);
  EXPECT_EQ(p.covariance().size(), 0);  // not asked for the second time
}

TEST(PreviewUpdate, ThenApplyGivesTheStateOfApplyAlone) {
  Eigen::Matrix3d P0;
  P0 << 0.5, 0.1, 0.0, 0.1, 0.3, 0.05, 0.0, 0.05, 0.2;
  Tiny a(P0), b(P0);
  Eigen::MatrixXd H(2, 3);
  H << 1.0, 2.0, 0.0,  //
      0.0, -1.0, 3.0;
  Eigen::VectorXd r(2);
  r << 0.3, -0.2;
  const Eigen::MatrixXd R = Eigen::MatrixXd::Identity(2, 2) * 0.05;
  UpdatePreview p;
  a.k.previewUpdate(measurement(a.x, H, r, R), p, true);
  const Vec3 x0 = a.x->value();
  ASSERT_TRUE(a.k.update(measurement(a.x, H, r, R), ungated()).accepted);
  ASSERT_TRUE(b.k.update(measurement(b.x, H, r, R), ungated()).accepted);
  // Preview, then apply: the same state as applying alone, and the one the preview announced.
  EXPECT_EQ(a.x->value(), b.x->value());
  EXPECT_EQ(a.k.state().covariance(), b.k.state().covariance());
  EXPECT_LT((a.x->value() - (x0 + p.of(*a.x))).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((a.k.state().covariance() - p.covariance()).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_NEAR(a.k.lastUpdate().result.chi2, p.chi2(), 1e-15);
}

TEST(PreviewUpdate, StacksTheCorrectionInTheLinearizationsColumnOrder) {
  Tiny t(Eigen::Matrix3d::Identity() * 0.1);
  Linearization lin(3);
  lin.add(t.x, Eigen::Matrix3d::Identity());
  lin.add(t.k.state().imu.v, Eigen::Matrix3d::Identity() * 2.0);
  lin.residual() = Eigen::Vector3d(0.1, 0.2, 0.3);
  lin.noise() = Eigen::Matrix3d::Identity() * 0.01;
  UpdatePreview p;
  t.k.previewUpdate(lin, p);
  Eigen::VectorXd stacked;
  p.on(lin.variables(), stacked);
  ASSERT_EQ(stacked.size(), 6);
  EXPECT_EQ(stacked.head<3>(), p.of(*t.x));
  EXPECT_EQ(stacked.tail<3>(), p.of(*t.k.state().imu.v));
}

TEST(PreviewUpdate, RefusesAVariableNotInTheState) {
  Tiny t(Eigen::Matrix3d::Identity());
  const auto stranger = std::make_shared<const Vec3Var>("not.registered");
  Linearization lin(3);
  lin.add(stranger, Eigen::Matrix3d::Identity());
  lin.noise() = Eigen::Matrix3d::Identity();
  UpdatePreview p;
  EXPECT_THROW(t.k.previewUpdate(lin, p), Error);
}

// ---- One factorization of S per update (core/src/filter_core.cpp, dvio/kalman_step.hpp)

TEST(OneFactorization, GateDecidesAsTheChiSquareQuantileJustBelowAndAboveIt) {
  // S = P₀₀ + R = 2; the gate (0.95, multiplier 1) admits r² / 2 <= χ²₁(0.95).
  const double q = boost::math::quantile(boost::math::chi_squared(1.0), 0.95);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(1, 3);
  H(0, 0) = 1.0;
  for (const double f : {1.0 - 1e-9, 1.0 + 1e-9}) {
    Tiny t(Eigen::Matrix3d::Identity());
    const double r = std::sqrt(2.0 * q * f);
    UpdateOptions o;
    o.who = "gate";
    const UpdateResult res =
        t.k.update(measurement(t.x, H, Eigen::VectorXd::Constant(1, r), Eigen::MatrixXd::Identity(1, 1)), o);
    EXPECT_NEAR(res.chi2, q * f, 1e-12 * q);
    EXPECT_NEAR(res.threshold, q, 1e-12);
    EXPECT_EQ(res.accepted, f < 1.0) << "chi2 / threshold " << f;
  }
}

TEST(OneFactorization, ChiSquareEqualsTheInverseOfSOnACorrelatedUpdate) {
  Eigen::Matrix3d P0;
  P0 << 0.5, 0.1, 0.0, 0.1, 0.3, 0.05, 0.0, 0.05, 0.2;
  Tiny t(P0);
  Eigen::MatrixXd H(3, 3);
  H << 1.0, 2.0, 0.0, 0.0, -1.0, 3.0, 1.0, 1.0, 1.0;
  Eigen::MatrixXd R(3, 3);
  R << 0.04, 0.01, 0.0, 0.01, 0.09, 0.0, 0.0, 0.0, 0.02;
  const Eigen::Vector3d r(0.3, -0.2, 0.1);
  const UpdateResult res = t.k.update(measurement(t.x, H, r, R), ungated());
  const Eigen::Matrix3d S = H * P0 * H.transpose() + R;
  EXPECT_NEAR(res.chi2, r.dot(S.inverse() * r), 1e-12);
}

TEST(OneFactorization, AnIndefiniteInnovationCovarianceIsAnErrorAsBefore) {
  Tiny t(Eigen::Matrix3d::Identity());
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(1, 3);
  H(0, 0) = 1.0;
  // S = 1 − 3 < 0: the update throws, the preview says not ok.
  const Linearization lin = measurement(t.x, H, Eigen::VectorXd::Constant(1, 0.1), Eigen::MatrixXd::Constant(1, 1, -3.0));
  UpdatePreview p;
  t.k.previewUpdate(lin, p);
  EXPECT_FALSE(p.ok());
  try {
    t.k.update(lin, ungated());
    FAIL() << "no error";
  } catch (const RunError& e) {
    EXPECT_NE(std::string(e.what()).find("innovation covariance is not positive definite"), std::string::npos) << e.what();
  }
}

TEST(OneFactorization, KalmanStepFallsBackToLdltOnlyWhenCholeskyFails) {
  // A positive semi-definite S (a zero row: H and R of that row zero) fails Cholesky; the pivoted
  // LDLᵀ admits it, as the update did before (an LDLᵀ with a non-negative diagonal).
  Tiny t(Eigen::Matrix3d::Identity());
  const Eigen::MatrixXd& P = t.k.state().covariance();
  const std::vector<VariableConstPtr> vars{t.x};
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(2, 3);
  H(0, 0) = 1.0;
  Eigen::MatrixXd R = Eigen::MatrixXd::Zero(2, 2);
  R(0, 0) = 1.0;
  const Eigen::Vector2d r(1.0, 0.0);
  KalmanStep ks;
  ASSERT_TRUE(ks.compute(P, vars, H, r, R));
  EXPECT_FALSE(ks.cholesky());
  EXPECT_EQ(ks.whitened().size(), 0);
  EXPECT_NEAR(ks.chi2(), 0.5, 1e-12);
  // A regular S takes Cholesky, and its whitened innovation carries the chi-square.
  R(1, 1) = 4.0;
  ASSERT_TRUE(ks.compute(P, vars, H, Eigen::Vector2d(1.0, 2.0), R));
  EXPECT_TRUE(ks.cholesky());
  EXPECT_NEAR(ks.whitened().squaredNorm(), ks.chi2(), 1e-12);
  EXPECT_NEAR(ks.chi2(), 0.5 + 1.0, 1e-12);
}
