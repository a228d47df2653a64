// Pressure (depth) measurement model (paper §III.D, Eq. 6) and its Jacobians, header-only so that
// the unit tests check the code the plugin runs (tests/plugins_pressure).
//
// Eq. 6 expresses the pressure change since the start, ^P p_in − ^P p_k, as a height change of the
// sensor in the global frame (z up, docs/conventions.md: z = −(depth − depth at start)).  The
// paper rotates that difference through ^D_P R, ^I_D R and ^{I_k}_G R; here the same idea is
// written with the sensor's lever arm, which is where those rotations physically act: the sensor
// sits at
//
//   ^G p_P = ^G p_I + R_ItoG (^I p_D + R_DtoI ^D p_P),
//
// so the measured height change z = −(d_k − d_ref), d = P / (ρ g), is predicted by
//
//   h = e_zᵀ ^G p_P − z_P,ref,
//
// z_P,ref being the sensor height when the reference pressure was taken.  Its Jacobians with the
// right errors of docs/conventions.md (R = R̂ Exp(δθ) for R_ItoG and R_DtoI):
//   ∂h/∂δp_I = e_zᵀ,   ∂h/∂δθ = −e_zᵀ R_ItoG ⌊l⌋ with l = p_ID + R_DtoI p_DP,
//   ∂h/∂δφ_DtoI = −e_zᵀ R_ItoG R_DtoI ⌊p_DP⌋,   ∂h/∂δp_ID = e_zᵀ R_ItoG.
#pragma once

#include <Eigen/Core>

#include "dvio/math.hpp"

namespace dvio::pressure {

struct PressureModelInput {
  Mat3 R_ItoG = Mat3::Identity();
  Vec3 p_I = Vec3::Zero();          ///< ^G p_I
  Mat3 R_DtoI = Mat3::Identity();   ///< ^I_D R
  Vec3 p_ID = Vec3::Zero();         ///< ^I p_D
  Vec3 p_DP = Vec3::Zero();         ///< ^D p_P (pressure port in the DVL frame)
  double z_ref = 0.0;               ///< height of the sensor at the reference pressure
};

struct PressureModelOutput {
  double h = 0.0;
  Eigen::RowVector3d H_theta = Eigen::RowVector3d::Zero();
  Eigen::RowVector3d H_p = Eigen::RowVector3d::Zero();
  Eigen::RowVector3d H_R_DtoI = Eigen::RowVector3d::Zero();
  Eigen::RowVector3d H_p_ID = Eigen::RowVector3d::Zero();
};

/// Height of the pressure sensor in G (the lever arm of Eq. 6).
inline double sensorHeight(const Mat3& R_ItoG, const Vec3& p_I, const Mat3& R_DtoI, const Vec3& p_ID,
                           const Vec3& p_DP) {
  return p_I.z() + R_ItoG.row(2).dot(p_ID + R_DtoI * p_DP);
}

inline PressureModelOutput evaluatePressure(const PressureModelInput& in) {
  PressureModelOutput out;
  const Vec3 l = in.p_ID + in.R_DtoI * in.p_DP;  // sensor position in the IMU frame
  out.h = in.p_I.z() + in.R_ItoG.row(2).dot(l) - in.z_ref;
  const Eigen::RowVector3d ezR = in.R_ItoG.row(2);  // e_zᵀ R_ItoG
  out.H_p = Eigen::RowVector3d(0.0, 0.0, 1.0);
  out.H_theta = -ezR * skew(l);
  out.H_R_DtoI = -ezR * in.R_DtoI * skew(in.p_DP);
  out.H_p_ID = ezR;
  return out;
}

/// Measured height change of the sensor from absolute pressures (Pa): −(d − d_ref), d = P / (ρ g).
/// The atmosphere cancels in the difference with the reference pressure.
inline double heightFromPressure(double pascal, double reference_pa, double density, double gravity) {
  return -(pascal - reference_pa) / (density * gravity);
}

}  // namespace dvio::pressure
