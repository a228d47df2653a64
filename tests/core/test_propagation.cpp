// IMU propagation (paper §III.B): mean accuracy on an analytic trajectory, Φ against numerical
// differentiation of the propagated mean, covariance symmetric positive definite.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <random>

#include "analytic_motion.hpp"
#include "dvio/runtime/propagator.hpp"

using namespace dvio;

namespace {

void setState(State& s, const test::HelixMotion& m, double t) {
  s.time = t;
  s.imu.q->setQuat(Quat(m.R(t)));
  s.imu.p->setValue(m.p(t));
  s.imu.v->setValue(m.v(t));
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
  s.mutableCovariance() = 1e-6 * Eigen::MatrixXd::Identity(15, 15);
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
