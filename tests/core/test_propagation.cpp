// IMU propagation (paper §III.B): mean accuracy on an analytic trajectory, Φ against numerical
// differentiation of the propagated mean, covariance symmetric positive definite.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <random>

#include "analytic_motion.hpp"
#include "dvio/runtime/filter_core.hpp"
#include "dvio/runtime/propagator.hpp"

using namespace dvio;

namespace {

void setState(State& s, const test::HelixMotion& m, double t) {
  s.time = t;
  s.imu.q->setQuat(dvio::kernelAccessForTests(), Quat(m.R(t)));
  s.imu.p->setValue(dvio::kernelAccessForTests(), m.p(t));
  s.imu.v->setValue(dvio::kernelAccessForTests(), m.v(t));
}

// x ⊞ δ over (θ, p, v, bg, ba) and the inverse.
ImuNavState plus(const ImuNavState& x, const Eigen::Matrix<double, 15, 1>& d) {
  ImuNavState y = x;
  y.q = boxplusQuat(x.q, d.segment<3>(0));
  y.p += d.segment<3>(3);
  y.v += d.segment<3>(6);
  y.bg += d.segment<3>(9);
  y.ba += d.segment<3>(12);
  return y;
}
Eigen::Matrix<double, 15, 1> minus(const ImuNavState& y, const ImuNavState& x) {
  Eigen::Matrix<double, 15, 1> d;
  d.segment<3>(0) = logQuat(x.q.conjugate() * y.q);
  d.segment<3>(3) = y.p - x.p;
  d.segment<3>(6) = y.v - x.v;
  d.segment<3>(9) = y.bg - x.bg;
  d.segment<3>(12) = y.ba - x.ba;
  return d;
}

}  // namespace

TEST(Propagation, NoiseFreeHelixStaysOnTrajectoryFor60s) {
  test::HelixMotion m;
  const auto imu = m.samples(0.0, 61.0, 100.0);
  State s;
  setState(s, m, 0.0);
  ImuPropagator prop(ImuNoise{}, m.g);
  size_t cursor = 0;
  // Propagate in uneven chunks, ending between samples, as measurements arrive.
  double t = 0.0;
  while (t < 60.0) {
    t = std::min(60.0, t + 0.137);
    prop.propagate(s, imu, t, cursor);
  }
  EXPECT_DOUBLE_EQ(s.time, 60.0);
  const double pos_err = (s.imu.p->value() - m.p(60.0)).norm();
  const double ang_err = logSO3(m.R(60.0).transpose() * s.imu.q->R()).norm() * 180.0 / M_PI;
  EXPECT_LT(pos_err, 0.01) << "position error after 60 s";
  EXPECT_LT(ang_err, 0.05) << "orientation error (deg) after 60 s";
  EXPECT_LT((s.imu.v->value() - m.v(60.0)).norm(), 0.005);
}

TEST(Propagation, TransitionMatrixMatchesNumericalDifferentiation) {
  test::HelixMotion m;
  const auto imu = m.samples(0.0, 2.0, 100.0);
  ImuPropagator prop(ImuNoise{}, m.g);
  ImuNavState x0;
  x0.q = Quat(m.R(0.3));
  x0.p = m.p(0.3);
  x0.v = m.v(0.3);
  x0.bg = Vec3(0.01, -0.02, 0.005);
  x0.ba = Vec3(0.05, 0.02, -0.03);
  // Ten steps of 10 ms: Φ_total = Π Φ_k against central differences of the mean.
  auto run = [&](const ImuNavState& x, Mat15* PhiTot) {
    ImuNavState y = x;
    if (PhiTot) PhiTot->setIdentity();
    for (int k = 0; k < 10; ++k) {
      const auto& a = imu[30 + k];
      const auto& b = imu[31 + k];
      Mat15 Phi;
      y = prop.step(y, a.w, a.a, b.w, b.a, b.t - a.t, PhiTot ? &Phi : nullptr, nullptr);
      if (PhiTot) *PhiTot = Phi * *PhiTot;
    }
    return y;
  };
  Mat15 Phi;
  const ImuNavState y0 = run(x0, &Phi);
  Mat15 Num;
  const double eps = 1e-6;
  for (int j = 0; j < 15; ++j) {
    Eigen::Matrix<double, 15, 1> d = Eigen::Matrix<double, 15, 1>::Zero();
    d[j] = eps;
    const auto yp = run(plus(x0, d), nullptr);
    const auto ym = run(plus(x0, -d), nullptr);
    Num.col(j) = (minus(yp, y0) - minus(ym, y0)) / (2 * eps);
  }
  // Φ holds ω and a at their mid-step values: agreement to O(dt²) of the entries.
  const double err = (Phi - Num).cwiseAbs().maxCoeff();
  EXPECT_LT(err, 2e-5) << "max |Φ - numeric|\nPhi=\n" << Phi << "\nNum=\n" << Num;
  // And Φ is far from the identity where it should be (the test can fail).
  EXPECT_GT((Num.block<3, 3>(6, 0)).norm(), 0.05);
}

TEST(Propagation, CovarianceStaysSymmetricPositiveDefiniteOver1e5Steps) {
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<ImuSample> imu;
  for (int i = 0; i <= 100000; ++i) {
    ImuSample s;
    s.t = i * 0.01;
    s.w = Vec3(0.1 * std::sin(0.01 * i), 0.05, -0.2 * std::cos(0.003 * i)) + 0.01 * Vec3(n(rng), n(rng), n(rng));
    s.a = Vec3(0.2, -0.1, 9.80733) + 0.05 * Vec3(n(rng), n(rng), n(rng));
    imu.push_back(s);
  }
  State s;
  s.mutableCovariance(dvio::kernelAccessForTests()) = 1e-6 * Eigen::MatrixXd::Identity(15, 15);
  ImuPropagator prop(ImuNoise{}, 9.80733);
  size_t cursor = 0;
  for (int i = 1; i <= 100000; ++i) {
    prop.propagate(s, imu, i * 0.01, cursor);  // one step each
    if (i % 20000 == 0) {
      const Eigen::MatrixXd& P = s.covariance();
      ASSERT_LT((P - P.transpose()).cwiseAbs().maxCoeff(), 1e-12 * P.cwiseAbs().maxCoeff()) << "step " << i;
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(P);
      ASSERT_GT(es.eigenvalues().minCoeff(), 0.0) << "step " << i;
    }
  }
  EXPECT_DOUBLE_EQ(s.time, 1000.0);
}

TEST(Propagation, InterpolatesToTimesBetweenSamples) {
  std::vector<ImuSample> imu(3);
  for (int i = 0; i < 3; ++i) {
    imu[i].t = i;
    imu[i].w = Vec3(i, 2 * i, 3 * i);
    imu[i].a = Vec3(-i, 0, 1);
  }
  size_t c = 0;
  const ImuSample s = ImuPropagator::interpolate(imu, 1.25, c);
  EXPECT_NEAR(s.w.x(), 1.25, 1e-15);
  EXPECT_NEAR(s.w.z(), 3.75, 1e-15);
  EXPECT_NEAR(s.a.x(), -1.25, 1e-15);
  size_t c2 = 0;
  EXPECT_NEAR(ImuPropagator::interpolate(imu, 0.5, c2).w.y(), 1.0, 1e-15);
}

// ------------------------------------------------------------------ IMU gaps (docs/reliability.md)
namespace {

/// A level vehicle at rest turning about the vertical at `yaw_rate`, sampled at 100 Hz over
/// [0, 20] s with the samples strictly inside (5, 15) s removed: a 10 s gap.
std::vector<ImuSample> restingWithGap(double g, double yaw_rate) {
  std::vector<ImuSample> imu;
  for (int i = 0; i <= 2000; ++i) {
    const double t = i * 0.01;
    if (t > 5.0 + 1e-9 && t < 15.0 - 1e-9) continue;
    imu.push_back({t, Vec3(0.0, 0.0, yaw_rate), Vec3(0.0, 0.0, g)});
  }
  return imu;
}

ImuGapModel gapModel(double period) {
  ImuGapModel m;
  m.nominal_period = period;
  return m;
}

}  // namespace

TEST(PropagationGap, CovarianceAcrossAGapIsTheGapModelsRandomWalk) {
  // At rest with the body z axis up the error dynamics decouple (R = I, a = (0, 0, g)):
  //   δθ̇ = -n_g,  δv̇x = g δθy - n_ax,  δv̇y = -g δθx - n_ay,  δv̇z = -n_az,
  // so from P = 0 over T with white noise of densities q_g, q_a:
  //   Var θ = q_g² T,  Var vz = q_a² T,  Var vx = Var vy = q_a² T + g² q_g² T³/3.
  const double g = 9.80733, T = 10.0;
  const auto imu = restingWithGap(g, 0.0);
  ImuNoise noise;
  noise.gyro_noise = 1e-4;
  noise.accel_noise = 1e-3;
  noise.gyro_walk = 1e-12;
  noise.accel_walk = 1e-12;
  ImuPropagator prop(noise, g);
  prop.setGapModel(gapModel(0.01));
  const ImuNoise q = prop.gapNoise(T);  // T > 2 τ: the full densities
  EXPECT_DOUBLE_EQ(q.gyro_noise, std::hypot(1e-4, prop.gapModel().gyro_density));
  EXPECT_DOUBLE_EQ(q.accel_noise, std::hypot(1e-3, prop.gapModel().accel_density));
  State s;
  s.time = 5.0;
  s.mutableCovariance(dvio::kernelAccessForTests()).setZero();
  size_t cursor = 0;
  // Across the gap in uneven pieces, as the measurements that arrive during it drive it.
  double gap_time = 0.0;
  for (double t = 5.0; t < 15.0;) {
    t = std::min(15.0, t + 0.237);
    gap_time += prop.propagate(s, imu, t, cursor);
  }
  EXPECT_NEAR(gap_time, T, 1e-9);
  const Eigen::MatrixXd& P = s.covariance();
  const double qg2 = q.gyro_noise * q.gyro_noise, qa2 = q.accel_noise * q.accel_noise;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(P(i, i) / (qg2 * T), 1.0, 1e-3) << "attitude " << i;
  const double vh = qa2 * T + g * g * qg2 * T * T * T / 3.0;
  EXPECT_NEAR(P(6, 6) / vh, 1.0, 5e-3);
  EXPECT_NEAR(P(7, 7) / vh, 1.0, 5e-3);
  EXPECT_NEAR(P(8, 8) / (qa2 * T), 1.0, 1e-3);
  // With the default densities a 10 s gap is a few degrees of attitude and metres per second
  // of velocity: enough that updates after it are weighed, not gated out.
  EXPECT_GT(std::sqrt(P(0, 0)) * 180.0 / M_PI, 5.0);
  EXPECT_GT(std::sqrt(P(6, 6)), 1.0);
  // The mean is that of the readings (at rest: it stays at rest).
  EXPECT_LT(s.imu.v->value().norm(), 1e-9);
  EXPECT_LT(s.imu.p->value().norm(), 1e-9);
}

TEST(PropagationGap, AShortGapCostsTheHeldDeviationNotTheLongGapRandomWalk) {
  // A 0.2 s dropout (20 periods, a gap): the density is scaled by sqrt(T / 2τ), so the attitude
  // sigma is σ_g T with σ_g = d_g / √(2τ) (0.03 rad/s for the defaults), not d_g √T.
  const double g = 9.80733, T = 0.2;
  std::vector<ImuSample> imu;
  for (int i = 0; i <= 200; ++i) {
    const double t = i * 0.01;
    if (t > 1.0 + 1e-9 && t < 1.0 + T - 1e-9) continue;
    imu.push_back({t, Vec3::Zero(), Vec3(0.0, 0.0, g)});
  }
  ImuNoise noise;
  noise.gyro_noise = 1e-6;
  noise.gyro_walk = 1e-12;
  ImuPropagator prop(noise, g);
  prop.setGapModel(gapModel(0.01));
  const ImuGapModel& m = prop.gapModel();
  State s;
  s.time = imu[100].t;  // the sample that opens the gap
  s.mutableCovariance(dvio::kernelAccessForTests()).setZero();
  size_t cursor = 0;
  EXPECT_NEAR(prop.propagate(s, imu, imu[101].t, cursor), T, 1e-9);
  const double sigma_rate = m.gyro_density / std::sqrt(2.0 * m.correlation_time);
  EXPECT_NEAR(std::sqrt(s.covariance()(0, 0)) / (sigma_rate * T), 1.0, 1e-3);
  EXPECT_LT(std::sqrt(s.covariance()(0, 0)), 0.5 * m.gyro_density * std::sqrt(T));
  // At and beyond 2τ the full density.
  EXPECT_DOUBLE_EQ(prop.gapNoise(2.0 * m.correlation_time).gyro_noise, std::hypot(1e-6, m.gyro_density));
  EXPECT_DOUBLE_EQ(prop.gapNoise(100.0).accel_noise, std::hypot(noise.accel_noise, m.accel_density));
}

TEST(PropagationGap, WithoutANominalPeriodAGapHasOnlyTheImuNoise) {
  // The former behaviour (and the model's off switch): Var θ = n_g² T, thousands of times less.
  const double g = 9.80733, T = 10.0;
  const auto imu = restingWithGap(g, 0.0);
  ImuNoise noise;
  noise.gyro_noise = 1e-4;
  noise.gyro_walk = 1e-12;  // no bias-walk share in the attitude
  ImuPropagator prop(noise, g);
  State s;
  s.time = 5.0;
  s.mutableCovariance(dvio::kernelAccessForTests()).setZero();
  size_t cursor = 0;
  EXPECT_EQ(prop.propagate(s, imu, 15.0, cursor), 0.0);
  EXPECT_NEAR(s.covariance()(0, 0) / (1e-8 * T), 1.0, 1e-3);
}

TEST(PropagationGap, AShortStepIsNoGapAndTheMeanAcrossAGapFollowsTheReadings) {
  const double g = 9.80733;
  // Samples 0.05 s apart (5 nominal periods) are not a gap: the same covariance as without a model.
  std::vector<ImuSample> sparse;
  for (int i = 0; i <= 40; ++i) sparse.push_back({i * 0.05, Vec3(0.01, -0.02, 0.03), Vec3(0.1, 0.0, g)});
  ImuPropagator with(ImuNoise{}, g), without(ImuNoise{}, g);
  with.setGapModel(gapModel(0.01));
  State a, b;
  size_t ca = 0, cb = 0;
  EXPECT_EQ(with.propagate(a, sparse, 2.0, ca), 0.0);
  without.propagate(b, sparse, 2.0, cb);
  EXPECT_EQ(a.covariance(), b.covariance());
  EXPECT_EQ(a.imu.p->value(), b.imu.p->value());

  // A constant yaw rate across the gap: the heading after it is exactly Exp(ω T) (the readings
  // that bound the gap agree), in sub-steps of the nominal period.
  const double rate = 0.1;
  const auto imu = restingWithGap(g, rate);
  ImuPropagator prop(ImuNoise{}, g);
  prop.setGapModel(gapModel(0.01));
  State s;
  size_t cursor = 0;
  prop.propagate(s, imu, 20.0, cursor);
  const double yaw = logQuat(s.imu.q->quat()).z();
  EXPECT_NEAR(yaw, rate * 20.0, 1e-9);
  EXPECT_LT(s.imu.v->value().norm(), 1e-9);
}

TEST(PropagationGap, FilterTakesTheNominalPeriodFromTheImuAndCountsGapTime) {
  const double g = 9.80733;
  const auto imu = restingWithGap(g, 0.0);
  FilterOptions opt;
  FilterCore f(ImuNoise{}, g, opt);
  f.setImu(&imu);
  f.initialize(1.0, Quat::Identity(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(),
               1e-6 * Mat15::Identity());
  for (double t = 1.0; t < 20.0;) {
    t = std::min(20.0, t + 0.25);
    f.propagateTo(t);
    f.checkHealth("propagation");
  }
  EXPECT_NEAR(f.imuGapModel().nominal_period, 0.01, 1e-12);
  EXPECT_NEAR(f.imuGapTime(), 10.0, 1e-9);
  // Attitude sigma after the gap: the model's random walk, about d_g √T.
  const double d = f.imuGapModel().gyro_density;
  EXPECT_NEAR(std::sqrt(f.state().covariance()(0, 0)), d * std::sqrt(10.0), 0.01 * d * std::sqrt(10.0));
}

// ------------------------------------------------------------------ first-estimate Jacobians
namespace {

// The unobservable directions of the IMU error state [δθ (body), δp, δv, δbg, δba] at (R, p, v):
// a rotation of the global frame about gravity (yaw) and its three translations.
Eigen::Matrix<double, 15, 4> unobservable(const Mat3& R, const Vec3& p, const Vec3& v) {
  const Vec3 ez = Vec3::UnitZ();
  Eigen::Matrix<double, 15, 4> N = Eigen::Matrix<double, 15, 4>::Zero();
  N.block<3, 1>(0, 0) = R.transpose() * ez;
  N.block<3, 1>(3, 0) = -skew(p) * ez;
  N.block<3, 1>(6, 0) = -skew(v) * ez;
  N.block<3, 3>(3, 1) = Mat3::Identity();
  return N;
}

// A state on the helix whose current estimate was moved by an update away from the first
// estimate (the propagated estimate before the update).
void setUpdatedState(State& s, const test::HelixMotion& m, double t) {
  setState(s, m, t);  // value and first estimate
  // The update moves the value only (boxplus), as FilterCore::update does.
  s.imu.q->boxplus(dvio::kernelAccessForTests(), Vec3(0.01, -0.02, 0.015));
  s.imu.p->boxplus(dvio::kernelAccessForTests(), Vec3(0.10, -0.05, 0.02));
  s.imu.v->boxplus(dvio::kernelAccessForTests(), Vec3(0.02, 0.01, -0.03));
}

}  // namespace

TEST(PropagationFej, TransitionMapsTheUnobservableDirectionsAtTheFirstEstimateOntoThoseAtTheEnd) {
  test::HelixMotion m;
  const auto imu = m.samples(0.0, 2.0, 100.0);
  for (const bool fej : {true, false}) {
    State s;
    setUpdatedState(s, m, 0.3);
    const Eigen::Matrix<double, 15, 4> N0 = unobservable(s.imu.q->fejR(), s.imu.p->fej(), s.imu.v->fej());
    ImuPropagator prop(ImuNoise{}, m.g);
    prop.setFirstEstimateJacobians(fej);
    size_t cursor = 0;
    Mat15 Phi;
    prop.propagate(s, imu, 0.8, cursor, &Phi);
    const Eigen::Matrix<double, 15, 4> N1 = unobservable(s.imu.q->R(), s.imu.p->value(), s.imu.v->value());
    const double err = (Phi * N0 - N1).cwiseAbs().maxCoeff();
    if (fej) {
      EXPECT_LT(err, 1e-9) << "Φ N(x0_fej) - N(x1)";
    } else {
      // The IMU-reading transition at the updated estimate does not: the filter would gain
      // information along the yaw it cannot observe.
      EXPECT_GT(err, 1e-3) << "the test can fail";
    }
  }
}

TEST(PropagationFej, TransitionsOfConsecutiveIntervalsChainWithoutAnUpdate) {
  // Φ(t2, t1) Φ(t1, t0) = Φ(t2, t0) when nothing moved the estimate at t1 (the first estimate at t1
  // is the propagated one), as for the true system, and Φ agrees with the IMU-reading form to
  // first order.
  test::HelixMotion m;
  const auto imu = m.samples(0.0, 2.0, 100.0);
  ImuPropagator prop(ImuNoise{}, m.g);
  prop.setFirstEstimateJacobians(true);
  State a, b;
  setState(a, m, 0.3);
  setState(b, m, 0.3);
  size_t ca = 0, cb = 0;
  Mat15 P01, P12, P02;
  prop.propagate(a, imu, 0.55, ca, &P01);
  EXPECT_EQ(a.imu.p->fej(), a.imu.p->value()) << "propagation sets the first estimate";
  prop.propagate(a, imu, 0.8, ca, &P12);
  prop.propagate(b, imu, 0.8, cb, &P02);
  // The columns of θ, p, v (those of the unobservable directions) chain exactly; the bias
  // columns keep the IMU-reading form, which chains to first order.
  EXPECT_LT((P12 * P01 - P02).leftCols<9>().cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((P12 * P01 - P02).cwiseAbs().maxCoeff(), 1e-5);

  State c;
  setState(c, m, 0.3);
  ImuPropagator reading(ImuNoise{}, m.g);
  size_t cc = 0;
  Mat15 Pr;
  reading.propagate(c, imu, 0.8, cc, &Pr);
  EXPECT_LT((Pr - P02).cwiseAbs().maxCoeff(), 1e-4) << "FEJ Φ\n" << P02 << "\nreading Φ\n" << Pr;
}

TEST(PropagationFej, FilterKeepsTheImuFirstEstimateAcrossUpdatesAndClonesIt) {
  const double g = 9.80733;
  std::vector<ImuSample> imu;
  for (int i = 0; i <= 300; ++i) imu.push_back({i * 0.01, Vec3(0.0, 0.0, 0.1), Vec3(0.2, 0.0, g)});
  for (const bool fej : {true, false}) {
    FilterOptions opt;
    opt.fej = fej;
    FilterCore f(ImuNoise{}, g, opt);
    f.setImu(&imu);
    f.initialize(0.0, Quat::Identity(), Vec3::Zero(), Vec3(0.5, 0.0, 0.0), Vec3::Zero(), Vec3::Zero(),
                 1e-2 * Mat15::Identity());
    f.propagateTo(1.0);
    const State& s = f.state();
    const Vec3 v_prop = s.imu.v->value();
    EXPECT_EQ(s.imu.v->fej(), v_prop) << "after propagation the first estimate is the propagated one";
    // A velocity measurement 0.3 m/s off along x, and a bias measurement.
    UpdateOptions uo;
    uo.gate = false;
    Eigen::VectorXd r(3);
    r << 0.3, 0.0, 0.0;
    f.update({s.imu.v, s.imu.bg}, Eigen::MatrixXd::Identity(3, 6), r, 1e-4 * Eigen::MatrixXd::Identity(3, 3), uo);
    EXPECT_GT((s.imu.v->value() - v_prop).norm(), 0.2);
    if (fej)
      EXPECT_EQ(s.imu.v->fej(), v_prop) << "FEJ keeps the propagated velocity";
    else
      EXPECT_EQ(s.imu.v->fej(), s.imu.v->value()) << "without FEJ it follows the update";
    EXPECT_EQ(s.imu.bg->fej(), s.imu.bg->value()) << "biases always follow the current value";
    const PoseVarConstPtr c = f.cloneCurrent();
    EXPECT_EQ(c->fejP(), s.imu.p->fej());
    EXPECT_EQ(c->keepsFirstEstimate(), fej);
    // The next propagation restarts the first estimate at the propagated value.
    f.propagateTo(1.5);
    EXPECT_EQ(s.imu.v->fej(), s.imu.v->value());
  }
}
