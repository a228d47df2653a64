// EKF update service, chi-square gate, clone augmentation and marginalization.
#include <gtest/gtest.h>

#include <boost/math/distributions/chi_squared.hpp>
#include <random>

#include "dvio/error.hpp"
#include "dvio/runtime/filter_core.hpp"

using namespace dvio;

namespace {
FilterCore makeFilter(double pct = 0.95) {
  FilterOptions o;
  o.chi2_percentile = pct;
  o.max_velocity = 1e9;
  o.max_position_sigma = 1e9;
  FilterCore f(ImuNoise{}, 9.80733, o);
  Eigen::Matrix<double, 15, 15> P = Eigen::Matrix<double, 15, 15>::Identity() * 0.01;
  f.initialize(0.0, Quat::Identity(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), P);
  return f;
}
}  // namespace

TEST(EkfUpdate, LinearGaussianEqualsClosedFormPosterior) {
  FilterCore f = makeFilter();
  // A 3-vector calibration variable with a correlated prior, observed together with imu.p.
  auto x = std::make_shared<Vec3Var>("test.x", Vec3(1.0, -2.0, 0.5));
  Eigen::Matrix3d P0;
  P0 << 0.5, 0.1, 0.0, 0.1, 0.3, 0.05, 0.0, 0.05, 0.2;
  f.registerVariable(x, P0);
  f.state().imu.p->setValue(dvio::kernelAccessForTests(), Vec3(0.2, 0.1, -0.3));

  // Prior over [x; p] (6): x has P0, p has 0.01 I, uncorrelated.
  Eigen::Matrix<double, 6, 6> Pp = Eigen::Matrix<double, 6, 6>::Zero();
  Pp.topLeftCorner<3, 3>() = P0;
  Pp.bottomRightCorner<3, 3>() = 0.01 * Eigen::Matrix3d::Identity();
  Eigen::Matrix<double, 6, 1> mu;
  mu << 1.0, -2.0, 0.5, 0.2, 0.1, -0.3;

  Eigen::MatrixXd H(4, 6);
  H << 1, 0, 0, 1, 0, 0,  //
      0, 2, 0, 0, -1, 0,  //
      0, 0, 1, 0, 0, 3,   //
      1, 1, 1, 0, 0, 0;
  Eigen::VectorXd z(4);
  z << 1.3, -4.0, -0.2, -0.4;
  Eigen::MatrixXd R = Eigen::MatrixXd::Identity(4, 4) * 0.04;
  R(0, 1) = R(1, 0) = 0.01;
  const Eigen::VectorXd r = z - H * mu;

  UpdateOptions o;
  o.gate = false;
  o.who = "linear";
  const UpdateResult res = f.update({x, f.state().imu.p}, H, r, R, o);
  ASSERT_TRUE(res.accepted);

  // Closed form (information filter): P⁺ = (P⁻¹ + Hᵀ R⁻¹ H)⁻¹, μ⁺ = P⁺ (P⁻¹ μ + Hᵀ R⁻¹ z).
  const Eigen::MatrixXd Pi = Pp.inverse() + H.transpose() * R.inverse() * H;
  const Eigen::MatrixXd Ppost = Pi.inverse();
  const Eigen::VectorXd mpost = Ppost * (Pp.inverse() * mu + H.transpose() * R.inverse() * z);

  EXPECT_LT((x->value() - mpost.head<3>()).norm(), 1e-12);
  EXPECT_LT((f.state().imu.p->value() - mpost.tail<3>()).norm(), 1e-12);
  const Eigen::MatrixXd post = f.state().marginalCovariance({x, f.state().imu.p});
  EXPECT_LT((post - Ppost).cwiseAbs().maxCoeff(), 1e-12);
  const Eigen::MatrixXd& P = f.state().covariance();
  EXPECT_EQ((P - P.transpose()).cwiseAbs().maxCoeff(), 0.0);
  // χ² = rᵀ S⁻¹ r with S = H P Hᵀ + R.
  const Eigen::MatrixXd S = H * Pp * H.transpose() + R;
  EXPECT_NEAR(res.chi2, r.dot(S.inverse() * r), 1e-10);
}

TEST(EkfUpdate, ChiSquareGateAcceptsAtConfiguredRateAndRejectsOutliers) {
  const double pct = 0.95;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n01(0.0, 1.0);
  // S = H P Hᵀ + R for H = I on imu.v (P_v = 0.01 I) and R = 0.02 I: S = 0.03 I.
  const int draws = 10000;
  int accepted = 0;
  Eigen::MatrixXd H = Eigen::MatrixXd::Identity(3, 3);
  Eigen::MatrixXd R = 0.02 * Eigen::MatrixXd::Identity(3, 3);
  for (int i = 0; i < draws; ++i) {
    FilterCore f = makeFilter(pct);
    Eigen::VectorXd r(3);
    for (int k = 0; k < 3; ++k) r[k] = std::sqrt(0.03) * n01(rng);
    if (f.update({f.state().imu.v}, H, r, R, {}).accepted) ++accepted;
  }
  const double rate = static_cast<double>(accepted) / draws;
  EXPECT_NEAR(rate, pct, 0.02);
  FilterCore f = makeFilter(pct);
  Eigen::VectorXd out(3);
  out << 10.0 * std::sqrt(0.03), 0.0, 0.0;  // 10 sigma
  const UpdateResult res = f.update({f.state().imu.v}, H, out, R, {});
  EXPECT_FALSE(res.accepted);
  EXPECT_NEAR(res.threshold, boost::math::quantile(boost::math::chi_squared(3), pct), 1e-9);
  EXPECT_EQ(f.state().imu.v->value(), Vec3::Zero());  // rejected: state untouched
  EXPECT_EQ(f.updateStats().at("update").rejected, 1);
}

TEST(EkfUpdate, MultiplierWidensTheGate) {
  FilterCore f = makeFilter(0.95);
  Eigen::VectorXd r(1);
  r << 0.3;  // chi2 = 0.09 / 0.02 = 4.5 > 3.84
  UpdateOptions o;
  EXPECT_FALSE(f.update({f.state().imu.v}, Eigen::MatrixXd::Identity(1, 3), r, 0.01 * Eigen::MatrixXd::Identity(1, 1), o).accepted);
  o.chi2_multiplier = 2.0;
  EXPECT_TRUE(f.update({f.state().imu.v}, Eigen::MatrixXd::Identity(1, 3), r, 0.01 * Eigen::MatrixXd::Identity(1, 1), o).accepted);
}

TEST(EkfUpdate, RejectsMismatchedSizesAndNonFiniteInput) {
  FilterCore f = makeFilter();
  Eigen::VectorXd r(2);
  r << 0.1, 0.2;
  EXPECT_THROW(f.update({f.state().imu.v}, Eigen::MatrixXd::Identity(2, 2), r, Eigen::MatrixXd::Identity(2, 2), {}),
               Error);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(2, 3);
  H(0, 0) = std::nan("");
  EXPECT_THROW(f.update({f.state().imu.v}, H, r, Eigen::MatrixXd::Identity(2, 2), {}), RunError);
}

TEST(Clones, AugmentationCopiesThePoseBlockAndMarginalizationKeepsTheRest) {
  FilterCore f = makeFilter();
  // Make the covariance dense so copies are checkable.
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::MatrixXd A(15, 15);
  for (int i = 0; i < 15; ++i)
    for (int j = 0; j < 15; ++j) A(i, j) = n(rng);
  Eigen::MatrixXd M = A * A.transpose() * 0.01 + Eigen::MatrixXd::Identity(15, 15) * 0.1;
  f.state().mutableCovariance(dvio::kernelAccessForTests()) = 0.5 * (M + M.transpose());
  f.state().imu.p->setValue(dvio::kernelAccessForTests(), Vec3(1, 2, 3));
  auto c1 = f.cloneCurrent();
  ASSERT_EQ(f.state().dim(), 21);
  EXPECT_EQ(c1->p(), Vec3(1, 2, 3));
  const Eigen::MatrixXd& P = f.state().covariance();
  EXPECT_EQ((P.block(15, 15, 6, 6) - P.block(0, 0, 6, 6)).norm(), 0.0);
  EXPECT_EQ((P.block(15, 0, 6, 15) - P.block(0, 0, 6, 15)).norm(), 0.0);
  f.state().time = 1.0;
  auto c2 = f.cloneCurrent();
  f.state().time = 2.0;
  auto c3 = f.cloneCurrent();
  ASSERT_EQ(f.state().clones().size(), 3u);
  // Make the clone blocks distinct by an update touching c2.
  Eigen::VectorXd r(3);
  r << 0.01, -0.02, 0.03;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(3, 12);
  H.block<3, 3>(0, 3) = Eigen::Matrix3d::Identity();
  H.block<3, 3>(0, 9) = -Eigen::Matrix3d::Identity();
  UpdateOptions o;
  o.gate = false;
  f.update({c2, c3}, H, r, 0.001 * Eigen::MatrixXd::Identity(3, 3), o);

  const Eigen::MatrixXd before = f.state().marginalCovariance(
      {f.state().imu.q, f.state().imu.p, f.state().imu.v, f.state().imu.bg, f.state().imu.ba, c1, c3});
  f.marginalize(c2);
  EXPECT_EQ(f.state().clones().size(), 2u);
  EXPECT_EQ(f.state().dim(), 27);
  EXPECT_FALSE(c2->inState());
  const Eigen::MatrixXd after = f.state().marginalCovariance(
      {f.state().imu.q, f.state().imu.p, f.state().imu.v, f.state().imu.bg, f.state().imu.ba, c1, c3});
  EXPECT_EQ((after - before).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((after - f.state().covariance()).cwiseAbs().maxCoeff(), 0.0);  // order preserved
  EXPECT_THROW(f.marginalize(f.state().imu.v), Error);
}

TEST(Health, NonFiniteStateAndDivergenceAreRunErrorsWithTime) {
  FilterOptions o;
  o.max_velocity = 2.0;
  FilterCore f(ImuNoise{}, 9.8, o);
  f.initialize(12.5, Quat::Identity(), Vec3::Zero(), Vec3(3, 0, 0), Vec3::Zero(), Vec3::Zero(),
               Eigen::Matrix<double, 15, 15>::Identity());
  try {
    f.checkHealth("test");
    FAIL() << "expected a RunError";
  } catch (const RunError& e) {
    EXPECT_DOUBLE_EQ(e.time, 12.5);
    EXPECT_NE(std::string(e.what()).find("max_velocity"), std::string::npos);
  }
  f.state().imu.v->setValue(dvio::kernelAccessForTests(), Vec3(std::nan(""), 0, 0));
  EXPECT_THROW(f.checkHealth("test"), RunError);
}

TEST(Health, TheOneDivergenceGuardBoundsTheLargestPositionSigmaPerAxis) {
  FilterOptions o;
  o.max_position_sigma = 100.0;
  FilterCore f(ImuNoise{}, 9.8, o);
  Eigen::Matrix<double, 15, 15> P = Eigen::Matrix<double, 15, 15>::Identity();
  // 90 m on two axes: sqrt of the trace would be 127 m, but no axis exceeds 100 m.
  P(3, 3) = P(4, 4) = 90.0 * 90.0;
  f.initialize(3.0, Quat::Identity(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), P);
  EXPECT_NO_THROW(f.checkHealth("test"));
  f.state().mutableCovariance(dvio::kernelAccessForTests())(5, 5) = 101.0 * 101.0;
  try {
    f.checkHealth("the visual update");
    FAIL() << "expected a RunError";
  } catch (const RunError& e) {
    EXPECT_NE(std::string(e.what()).find("position sigma 101.0 m (largest axis) exceeds filter.max_position_sigma 100.0 m "
                                         "after the visual update"),
              std::string::npos)
        << e.what();
  }
}

// ---- gate recovery (FilterOptions::recovery_time, docs/reliability.md)

namespace {
/// A filter whose position is confidently wrong: sigma 1 cm, the truth 1 m away along x.
FilterCore confidentlyWrongFilter(double recovery_time) {
  FilterOptions o;
  o.max_velocity = 1e9;
  o.max_position_sigma = 1e9;
  o.recovery_time = recovery_time;
  FilterCore f(ImuNoise{}, 9.80733, o);
  Eigen::Matrix<double, 15, 15> P = Eigen::Matrix<double, 15, 15>::Identity() * 1e-4;
  P(3, 4) = P(4, 3) = 0.5e-4;  // a correlation the inflation must keep
  f.initialize(0.0, Quat::Identity(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), P);
  return f;
}
}  // namespace

TEST(GateRecovery, ALongRunOfRejectionsInflatesWhatTheSensorObservesByCongruence) {
  FilterCore f = confidentlyWrongFilter(5.0);
  const Eigen::MatrixXd P0 = f.state().covariance();
  Eigen::MatrixXd H = Eigen::MatrixXd::Identity(3, 3);
  Eigen::MatrixXd R = Eigen::MatrixXd::Identity(3, 3) * 1e-4;
  UpdateOptions o;
  o.who = "position fix";
  std::vector<FilterCore::Recovery> events;
  f.setRecoveryListener([&](const FilterCore::Recovery& e) { events.push_back(e); });
  // One rejected fix a second: a run of 5 s needs 6 of them (t = 0..5).
  UpdateResult res;
  int k = 0;
  for (; k <= 5; ++k) {
    f.state().time = k;
    const Eigen::VectorXd r = Vec3(1.0, 0.0, 0.0) - f.state().imu.p->value();
    res = f.update({f.state().imu.p}, H, r, R, o);
    if (res.accepted) break;
    EXPECT_EQ(f.state().covariance(), P0) << "a rejection must not change the state (k = " << k << ")";
  }
  ASSERT_TRUE(res.accepted) << "no recovery after 5 s of rejections";
  EXPECT_EQ(k, 5);
  ASSERT_EQ(events.size(), 1u);
  const auto& e = events[0];
  EXPECT_FALSE(e.failed);
  EXPECT_EQ(e.rejected_updates, 6);
  // The factor: the smallest power of two with r^T (R + k H P H^T)^-1 r <= gate / 2 (analytic here:
  // the x axis decouples, chi2 = 1 / (1e-4 + k 1e-4) plus nothing on y and z).
  const double gate = boost::math::quantile(boost::math::chi_squared(3.0), 0.95);
  double k_expected = 2.0;
  while (1.0 / (1e-4 * (1.0 + k_expected)) > 0.5 * gate) k_expected *= 2.0;
  EXPECT_DOUBLE_EQ(e.factor, k_expected);
  EXPECT_EQ(f.updateStats().at("position fix").recoveries, 1);
  // The update moved the position most of the way to the fix.
  EXPECT_GT(f.state().imu.p->value().x(), 0.9);
}

TEST(GateRecovery, TheInflationIsACongruenceThatKeepsCorrelations) {
  // P <- D P D with D = sqrt(k) on the observed block: checked on the prior the update starts from.
  FilterCore f = confidentlyWrongFilter(2.0);
  const Eigen::MatrixXd P0 = f.state().covariance();
  const int ip = f.state().imu.p->index(), iv = f.state().imu.v->index();
  double factor = 0.0;
  Eigen::MatrixXd before_update;
  f.setRecoveryListener([&](const FilterCore::Recovery& e) {
    factor = e.factor;
    before_update = f.state().covariance();
  });
  UpdateOptions o;
  o.who = "fix";
  for (int k = 0; k <= 3 && factor == 0.0; ++k) {
    f.state().time = k;
    f.update({f.state().imu.p}, Eigen::MatrixXd::Identity(3, 3), Vec3(1.0, 0.0, 0.0), Eigen::MatrixXd::Identity(3, 3) * 1e-4,
             o);
  }
  ASSERT_GT(factor, 0.0);
  EXPECT_NEAR(before_update(ip, ip), factor * P0(ip, ip), 1e-15);
  EXPECT_NEAR(before_update(ip, ip + 1), factor * P0(ip, ip + 1), 1e-15);  // within the block: k
  EXPECT_NEAR(before_update(ip, iv), std::sqrt(factor) * P0(ip, iv), 1e-15);  // across: sqrt(k)
  EXPECT_NEAR(before_update(iv, iv), P0(iv, iv), 1e-15);                      // elsewhere: unchanged
}

TEST(GateRecovery, OffWhenRecoveryTimeIsZeroAndNotForOutliersAmongAcceptances) {
  FilterCore off = confidentlyWrongFilter(0.0);
  UpdateOptions o;
  o.who = "fix";
  for (int k = 0; k <= 30; ++k) {
    off.state().time = k;
    EXPECT_FALSE(off.update({off.state().imu.p}, Eigen::MatrixXd::Identity(3, 3), Vec3(1.0, 0.0, 0.0),
                            Eigen::MatrixXd::Identity(3, 3) * 1e-4, o)
                     .accepted);
  }
  EXPECT_EQ(off.updateStats().at("fix").recoveries, 0);
  // An accepted update between rejections ends the run: outliers every other second never recover.
  FilterCore f = confidentlyWrongFilter(3.0);
  for (int k = 0; k <= 20; ++k) {
    f.state().time = k;
    const Vec3 r = k % 2 == 0 ? Vec3(1.0, 0.0, 0.0) : Vec3(0.001, 0.0, 0.0);
    f.update({f.state().imu.p}, Eigen::MatrixXd::Identity(3, 3), r, Eigen::MatrixXd::Identity(3, 3) * 1e-4, o);
  }
  EXPECT_EQ(f.updateStats().at("fix").recoveries, 0);
  EXPECT_EQ(f.updateStats().at("fix").rejected, 11);
}
