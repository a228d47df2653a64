// Eq. 6 with the lever arm (pressure_model.hpp): value against a chain of rigid transforms, the
// hydrostatic conversion by a round trip, and every Jacobian block against central differences at
// random states (relative error < 1e-6).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <functional>
#include <random>

#include "pressure_model.hpp"

namespace {

using dvio::Mat3;
using dvio::Quat;
using dvio::Vec3;
using dvio::pressure::evaluatePressure;
using dvio::pressure::PressureModelInput;

constexpr double kStep = 1e-6;
constexpr double kTol = 1e-6;

PressureModelInput randomInput(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto v3 = [&](double s) { return Vec3(s * u(rng), s * u(rng), s * u(rng)); };
  auto rot = [&]() { return Quat(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix(); };
  PressureModelInput in;
  in.R_ItoG = rot();
  in.p_I = v3(20.0);
  in.R_DtoI = rot();
  in.p_ID = v3(0.5);
  in.p_DP = v3(0.3);
  in.z_ref = u(rng);
  return in;
}

Eigen::RowVector3d numeric3(const PressureModelInput& base,
                            const std::function<void(PressureModelInput&, const Vec3&)>& perturb) {
  Eigen::RowVector3d J;
  for (int i = 0; i < 3; ++i) {
    PressureModelInput a = base, b = base;
    Vec3 d = Vec3::Zero();
    d(i) = kStep;
    perturb(a, d);
    perturb(b, -d);
    J(i) = (evaluatePressure(a).h - evaluatePressure(b).h) / (2.0 * kStep);
  }
  return J;
}

double relErr(const Eigen::RowVector3d& num, const Eigen::RowVector3d& ana) {
  return (num - ana).norm() / std::max(ana.norm(), 1e-12);
}

TEST(PressureModel, JacobiansMatchCentralDifferencesAtRandomStates) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 50; ++trial) {
    const PressureModelInput in = randomInput(rng);
    const auto out = evaluatePressure(in);
    EXPECT_LT(relErr(numeric3(in, [](PressureModelInput& x, const Vec3& d) { x.R_ItoG = x.R_ItoG * dvio::expSO3(d); }),
                     out.H_theta),
              kTol)
        << "trial " << trial;
    EXPECT_LT(relErr(numeric3(in, [](PressureModelInput& x, const Vec3& d) { x.p_I += d; }), out.H_p), kTol);
    EXPECT_LT(relErr(numeric3(in, [](PressureModelInput& x, const Vec3& d) { x.R_DtoI = x.R_DtoI * dvio::expSO3(d); }),
                     out.H_R_DtoI),
              kTol);
    EXPECT_LT(relErr(numeric3(in, [](PressureModelInput& x, const Vec3& d) { x.p_ID += d; }), out.H_p_ID), kTol);
  }
}

TEST(PressureModel, ValueIsTheSensorHeightFromTheTransformChain) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 10; ++trial) {
    const PressureModelInput in = randomInput(rng);
    Eigen::Isometry3d T_GI = Eigen::Isometry3d::Identity(), T_ID = T_GI, T_DP = T_GI;
    T_GI.linear() = in.R_ItoG;
    T_GI.translation() = in.p_I;
    T_ID.linear() = in.R_DtoI;
    T_ID.translation() = in.p_ID;
    T_DP.linear() = dvio::expSO3(Vec3(0.3, -1.0, 2.0));  // the port's own orientation is irrelevant
    T_DP.translation() = in.p_DP;
    const double z = (T_GI * T_ID * T_DP).translation().z();
    EXPECT_NEAR(evaluatePressure(in).h, z - in.z_ref, 1e-12);
  }
}

TEST(PressureModel, HydrostaticConversionRoundTrip) {
  const double rho = 1027.0, g = 9.80733, atm = 101325.0;
  const double d_ref = 4.0;
  const double p_ref = atm + rho * g * d_ref;
  for (double d : {0.5, 3.9, 4.0, 7.25}) {
    const double p = atm + rho * g * d;
    // Deeper is lower: z = −(d − d_ref).
    EXPECT_NEAR(dvio::pressure::heightFromPressure(p, p_ref, rho, g), -(d - d_ref), 1e-12);
  }
  // One metre of fresh water is about 9.8 kPa.
  EXPECT_NEAR(dvio::pressure::heightFromPressure(p_ref + 9807.33, p_ref, 1000.0, g), -1.0, 1e-6);
}

}  // namespace

// First-estimate Jacobians (filter.fej): at one linearization point the depth Jacobian annihilates
// the unobservable directions, global yaw N = [Rᵀ e_z; −⌊p⌋ e_z] on (δθ, δp) and the horizontal
// translations [0; e_x], [0; e_y], whatever the lever arms.
TEST(PressureModel, JacobianAnnihilatesGlobalYawAndHorizontalTranslation) {
  std::mt19937 rng(12);
  for (int k = 0; k < 20; ++k) {
    const PressureModelInput in = randomInput(rng);
    const auto out = evaluatePressure(in);
    const Vec3 ez = Vec3::UnitZ();
    const double yaw = out.H_theta.dot(in.R_ItoG.transpose() * ez) + out.H_p.dot(-dvio::skew(in.p_I) * ez);
    EXPECT_LT(std::abs(yaw), 1e-12 * std::max(1.0, out.H_theta.norm() + out.H_p.norm()));
    EXPECT_EQ(out.H_p(0), 0.0);
    EXPECT_EQ(out.H_p(1), 0.0);
    EXPECT_GT(std::abs(out.H_p(2)), 0.5) << "depth is observed";
  }
}
