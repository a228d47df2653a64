// The SDK's test tools (dvio/testing/): the numeric Jacobian perturbs through each variable's own
// boxplus and restores it, the comparison catches a sign error in one block, and the test kernel is
// the production filter core (its gate rejects what a run rejects; its update is the Kalman update).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "dvio/math.hpp"
#include "dvio/testing/numeric_jacobian.hpp"
#include "dvio/testing/test_kernel.hpp"

using namespace dvio;

namespace {

struct Rig {
  std::shared_ptr<RotationVar> R = std::make_shared<RotationVar>("R", Quat(expSO3(Vec3(0.3, -0.7, 1.1))));
  std::shared_ptr<Vec3Var> p = std::make_shared<Vec3Var>("p", Vec3(1.0, -2.0, 0.5));
  Vec3 a = Vec3(0.4, 0.9, -1.3);
  // h = Rᵀ (a − p): a point seen from a pose.
  Eigen::VectorXd h() const { return R->R().transpose() * (a - p->value()); }
  // Analytic: (R Exp(δθ))ᵀ x ≈ Rᵀ x + ⌊Rᵀ x⌋ δθ, and ∂/∂p = −Rᵀ.
  Mat3 H_R() const { return skew(R->R().transpose() * (a - p->value())); }
  Mat3 H_p() const { return -R->R().transpose(); }
};

}  // namespace

TEST(SdkTestingTools, NumericJacobianPerturbsThroughEachVariablesBoxplusAndRestoresIt) {
  Rig rig;
  const Quat q0 = rig.R->quat();
  const Vec3 p0 = rig.p->value();
  const Eigen::MatrixXd N = dvio::testing::numericJacobian([&] { return rig.h(); }, {rig.R, rig.p});
  ASSERT_EQ(N.rows(), 3);
  ASSERT_EQ(N.cols(), 6);
  EXPECT_LT((N.leftCols(3) - rig.H_R()).norm(), 1e-8 * rig.H_R().norm());
  EXPECT_LT((N.rightCols(3) - rig.H_p()).norm(), 1e-8);
  EXPECT_LT(q0.angularDistance(rig.R->quat()), 1e-14);
  EXPECT_LT((p0 - rig.p->value()).norm(), 1e-15);
}

TEST(SdkTestingTools, TheComparisonCatchesASignErrorInOneBlock) {
  Rig rig;
  Linearization good(3), bad(3);
  good.add(rig.R, rig.H_R());
  good.add(rig.p, rig.H_p());
  bad.add(rig.R, rig.H_R());
  bad.add(rig.p, -rig.H_p());  // the planted sign error
  const auto ok = dvio::testing::compareJacobian(good, [&] { return rig.h(); });
  EXPECT_LT(ok.max_relative_error, 1e-7) << ok.report;
  const auto ko = dvio::testing::compareJacobian(bad, [&] { return rig.h(); });
  EXPECT_NEAR(ko.max_relative_error, 2.0, 1e-6) << ko.report;
  EXPECT_EQ(ko.worst, "p");
}

TEST(SdkTestingTools, LinearizationBindsEachBlockToItsVariableAndChecksItsSize) {
  Rig rig;
  Linearization lin(3);
  lin.add(rig.p, Mat3::Identity());
  lin.add(rig.R, 2.0 * Mat3::Identity());
  lin.add(rig.p, Mat3::Identity());  // a second block for p adds to the first
  ASSERT_EQ(lin.variables().size(), 2u);
  EXPECT_EQ(lin.column(rig.p), 0);
  EXPECT_EQ(lin.column(rig.R), 3);
  EXPECT_EQ(lin.H().cols(), 6);
  EXPECT_DOUBLE_EQ(lin.H()(0, 0), 2.0);
  EXPECT_DOUBLE_EQ(lin.H()(0, 3), 2.0);
  try {
    lin.add(rig.R, Eigen::Matrix<double, 3, 2>::Zero());
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("the block of 'R' is 3x2 but the measurement has 3 rows and the variable 3"),
              std::string::npos)
        << e.what();
  }
}

TEST(SdkTestingTools, TheTestKernelIsTheProductionUpdateAndGate) {
  dvio::testing::TestKernel k;
  const double s0 = 0.1, sr = 0.05;
  k.setImuState(1.0, Quat::Identity(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), s0);
  // A velocity measurement 0.1 m/s off in x: the Kalman update x += P/(P+R) r, P → P R/(P+R).
  Linearization lin(1);
  lin.add(k.state().imu.v, Eigen::RowVector3d(1.0, 0.0, 0.0));
  lin.residual()(0) = 0.1;
  lin.noise()(0, 0) = sr * sr;
  const UpdateResult ok = k.update(lin, {});
  EXPECT_TRUE(ok.accepted);
  const double P = s0 * s0, R = sr * sr;
  EXPECT_NEAR(k.state().imu.v->value().x(), P / (P + R) * 0.1, 1e-12);
  EXPECT_NEAR(k.state().covariance()(6, 6), P * R / (P + R), 1e-12);
  // Ten sigmas off: the production gate (chi2 quantile 0.95) rejects it, as a run would.
  lin.residual()(0) = 10.0 * std::sqrt(P * R / (P + R) + R);
  const UpdateResult no = k.update(lin, {});
  EXPECT_FALSE(no.accepted);
  EXPECT_NEAR(no.threshold, 3.841458820694124, 1e-9);
  EXPECT_EQ(k.lastUpdate().variables.front(), k.state().imu.v);
}
