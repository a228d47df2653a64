// Eq. 5 (dvl_velocity_model.hpp): value against an independent kinematic computation, and every
// Jacobian block against central differences at random states (relative error < 1e-6).
#include <gtest/gtest.h>

#include <functional>
#include <random>

#include "analytic_motion.hpp"
#include "dvl_velocity_model.hpp"

namespace {

using dvio::Mat3;
using dvio::Quat;
using dvio::Vec3;
using dvio::dvl::DvlModelInput;
using dvio::dvl::evaluateDvl;

constexpr double kStep = 1e-6;
constexpr double kTol = 1e-6;

double relErr(const Eigen::MatrixXd& num, const Eigen::MatrixXd& ana) {
  return (num - ana).norm() / std::max(ana.norm(), 1e-12);
}

DvlModelInput randomInput(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto v3 = [&](double s) { return Vec3(s * u(rng), s * u(rng), s * u(rng)); };
  auto rot = [&]() { return Quat(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix(); };
  DvlModelInput in;
  in.R_ItoG = rot();
  in.v_G = v3(1.0);
  in.w_m = v3(0.5);
  in.bg = v3(0.01);
  in.R_DtoI = rot();
  in.p_ID = v3(0.5);
  in.scale = 1.0 + 0.1 * u(rng);
  in.a_m = v3(10.0);
  in.ba = v3(0.05);
  in.alpha = v3(0.3);
  return in;
}

/// Central difference of h over a 3-dof perturbation applied by `perturb(in, delta)`.
Mat3 numeric3(const DvlModelInput& base, const std::function<void(DvlModelInput&, const Vec3&)>& perturb) {
  Mat3 J;
  for (int i = 0; i < 3; ++i) {
    DvlModelInput a = base, b = base;
    Vec3 d = Vec3::Zero();
    d(i) = kStep;
    perturb(a, d);
    perturb(b, -d);
    J.col(i) = (evaluateDvl(a).h - evaluateDvl(b).h) / (2.0 * kStep);
  }
  return J;
}

TEST(DvlVelocityModel, JacobiansMatchCentralDifferencesAtRandomStates) {
  std::mt19937 rng(42);
  for (int trial = 0; trial < 50; ++trial) {
    const DvlModelInput in = randomInput(rng);
    const auto out = evaluateDvl(in);
    // imu.q with the right error R = R̂ Exp(δθ)
    EXPECT_LT(relErr(numeric3(in, [](DvlModelInput& x, const Vec3& d) { x.R_ItoG = x.R_ItoG * dvio::expSO3(d); }),
                     out.H_theta),
              kTol)
        << "theta, trial " << trial;
    EXPECT_LT(relErr(numeric3(in, [](DvlModelInput& x, const Vec3& d) { x.v_G += d; }), out.H_v), kTol);
    EXPECT_LT(relErr(numeric3(in, [](DvlModelInput& x, const Vec3& d) { x.bg += d; }), out.H_bg), kTol);
    EXPECT_LT(relErr(numeric3(in, [](DvlModelInput& x, const Vec3& d) { x.R_DtoI = x.R_DtoI * dvio::expSO3(d); }),
                     out.H_R_DtoI),
              kTol);
    EXPECT_LT(relErr(numeric3(in, [](DvlModelInput& x, const Vec3& d) { x.p_ID += d; }), out.H_p_ID), kTol);
    DvlModelInput a = in, b = in;
    a.scale += kStep;
    b.scale -= kStep;
    EXPECT_LT(relErr((evaluateDvl(a).h - evaluateDvl(b).h) / (2 * kStep), out.H_scale), kTol);
  }
}

/// The time-offset Jacobian is dh/dt along a trajectory: compare with a central difference in time
/// of h evaluated on a known motion (rates, accelerations and ω̇ from the closed form).
TEST(DvlVelocityModel, TimeOffsetJacobianIsTheTimeDerivativeAlongTheTrajectory) {
  dvio::test::AnalyticMotion m;
  m.R0 = dvio::rotationFromRpy(0.1, -0.2, 0.7);
  m.yaw = {0.5, 0.4, 0.1};
  m.pitch = {0.2, 0.9, 0.3};
  m.roll = {0.3, 1.3, -0.5};
  m.vel = Vec3(0.4, -0.1, 0.05);
  m.px = {0.5, 0.3, 0.0};
  m.py = {0.8, 0.5, 1.0};
  m.pz = {0.2, 0.7, 0.4};
  m.bg = Vec3(0.01, -0.02, 0.005);
  m.ba = Vec3(0.05, 0.02, -0.03);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 60.0);
  auto inputAt = [&](double t) {
    const auto s = m.at(t);
    const auto imu = m.imu(t);
    DvlModelInput in;
    in.R_ItoG = s.R;
    in.v_G = s.v;
    in.w_m = imu.w;
    in.bg = m.bg;
    in.R_DtoI = dvio::rotationFromRpy(3.0, 0.05, 0.4);
    in.p_ID = Vec3(0.3, -0.1, 0.25);
    in.scale = 1.03;
    in.a_m = imu.a;
    in.ba = m.ba;
    in.alpha = s.alpha;
    in.gravity = m.gravity;
    return in;
  };
  for (int trial = 0; trial < 30; ++trial) {
    const double t = u(rng), dt = 1e-5;
    const Vec3 num = (evaluateDvl(inputAt(t + dt)).h - evaluateDvl(inputAt(t - dt)).h) / (2 * dt);
    const Vec3 ana = evaluateDvl(inputAt(t)).H_td;
    EXPECT_LT(relErr(num, ana), kTol) << "t = " << t << " num " << num.transpose() << " ana " << ana.transpose();
  }
  // Neglecting ω̇ must show up (the check above is not blind to the lever-arm term).
  DvlModelInput in = inputAt(10.0);
  const Vec3 full = evaluateDvl(in).H_td;
  in.alpha.setZero();
  EXPECT_GT((evaluateDvl(in).H_td - full).norm(), 1e-3);
}

/// Eq. 5 against kinematics: the velocity of the DVL's origin (differentiated position of
/// p_I + R p_ID) expressed in the DVL frame, times the scale.
TEST(DvlVelocityModel, ValueIsTheDvlOriginVelocityInTheDvlFrame) {
  dvio::test::AnalyticMotion m;
  m.R0 = dvio::rotationFromRpy(0.2, 0.1, -1.0);
  m.yaw = {0.6, 0.5, 0.0};
  m.pitch = {0.3, 0.8, 0.2};
  m.roll = {0.2, 1.1, 0.7};
  m.vel = Vec3(0.3, 0.2, -0.1);
  m.px = {0.4, 0.6, 0.0};
  m.bg = Vec3(0.003, 0.001, -0.002);
  const Mat3 R_DtoI = dvio::rotationFromRpy(3.1, 0.02, -0.3);
  const Vec3 p_ID(0.4, 0.1, -0.2);
  for (double t : {1.0, 3.7, 12.2}) {
    const double dt = 1e-5;
    auto pD = [&](double tt) {
      const auto s = m.at(tt);
      return Vec3(s.p + s.R * p_ID);
    };
    const Vec3 vD_G = (pD(t + dt) - pD(t - dt)) / (2 * dt);
    const auto s = m.at(t);
    const Vec3 expected = 0.97 * R_DtoI.transpose() * s.R.transpose() * vD_G;
    DvlModelInput in;
    in.R_ItoG = s.R;
    in.v_G = s.v;
    in.w_m = m.imu(t).w;
    in.bg = m.bg;
    in.R_DtoI = R_DtoI;
    in.p_ID = p_ID;
    in.scale = 0.97;
    EXPECT_LT((evaluateDvl(in).h - expected).norm(), 1e-8) << "t = " << t;
  }
}

TEST(DvlVelocityModel, InvalidSamplesAreRecognized) {
  using dvio::dvl::dvlSampleUsable;
  EXPECT_TRUE(dvlSampleUsable(Vec3(0.4, -0.1, 0.0), true, 5.0));
  EXPECT_FALSE(dvlSampleUsable(Vec3(0.4, -0.1, 0.0), false, 5.0));
  EXPECT_FALSE(dvlSampleUsable(Vec3(std::nan(""), 0.0, 0.0), true, 5.0));
  EXPECT_FALSE(dvlSampleUsable(Vec3(0.0, std::numeric_limits<double>::infinity(), 0.0), true, 5.0));
  EXPECT_FALSE(dvlSampleUsable(Vec3(-32.768, -32.768, -32.768), true, 5.0));  // Nortek-style sentinel
}

}  // namespace

// First-estimate Jacobians (filter.fej): evaluated at one consistent linearization point, the DVL
// Jacobian annihilates the unobservable directions there — a rotation of the global frame about
// gravity, N = [Rᵀ e_z; −⌊v⌋ e_z] on (δθ, δv) — so the update adds no information on global yaw.
TEST(DvlVelocityModel, JacobianAnnihilatesTheGlobalYawDirection) {
  std::mt19937 rng(11);
  for (int k = 0; k < 20; ++k) {
    const DvlModelInput in = randomInput(rng);
    const auto out = evaluateDvl(in);
    const Vec3 ez = Vec3::UnitZ();
    const Vec3 HN = out.H_theta * (in.R_ItoG.transpose() * ez) + out.H_v * (-dvio::skew(in.v_G) * ez);
    EXPECT_LT(HN.norm(), 1e-12 * std::max(1.0, out.H_theta.norm()));
    // ... and not at a mixed point (attitude and velocity from different estimates).
    DvlModelInput mixed = in;
    mixed.v_G += Vec3(0.1, -0.2, 0.05);
    const auto m = evaluateDvl(mixed);
    EXPECT_GT((m.H_theta * (in.R_ItoG.transpose() * ez) + m.H_v * (-dvio::skew(in.v_G) * ez)).norm(), 1e-3);
  }
}
