// DVL velocity measurement model (paper §III.C, Eq. 5) and its Jacobians, header-only so that the
// unit tests check the very code the plugin runs (tests/plugins_dvl).
//
// Written for dvio's conventions (docs/conventions.md): the state holds the Hamilton R_ItoG with the
// error R = R̂ Exp(δθ) (the paper's JPL left error of Eq. 4, expressed on the right of R_ItoG), and
// every rotation variable of the state uses the same right error.  In this notation Eq. 5 reads
//
//   z = s · R_DtoIᵀ (R_ItoGᵀ ^G v_I + ⌊ω⌋ ^I p_D),   ω = ω_m − b_g,
//
// ^I_D R = R_DtoI and ^I p_D = p_ID being the DVL extrinsics (DatasetMeta::imu_T_dvl), s the DVL
// scale factor (1 for an ideal unit).  The DVL stamp is its time of validity; t_IMU = t_DVL + t_d.
#pragma once

#include <Eigen/Core>

#include "dvio/math.hpp"

namespace dvio::dvl {

/// Everything h_D depends on at the (IMU-clock) processing time t̂ = t_DVL + t̂_d.
struct DvlModelInput {
  Mat3 R_ItoG = Mat3::Identity();  ///< ^{I_k}_G Rᵀ in the paper's notation
  Vec3 v_G = Vec3::Zero();         ///< ^G v_I
  Vec3 w_m = Vec3::Zero();         ///< raw gyro reading at t̂
  Vec3 bg = Vec3::Zero();          ///< gyro bias
  Mat3 R_DtoI = Mat3::Identity();  ///< ^I_D R
  Vec3 p_ID = Vec3::Zero();        ///< ^I p_D (DVL origin in the IMU frame)
  double scale = 1.0;              ///< s
  // Only needed for the time-offset Jacobian (∂h/∂t_d = dh/dt along the trajectory):
  Vec3 a_m = Vec3::Zero();    ///< raw accelerometer reading at t̂
  Vec3 ba = Vec3::Zero();     ///< accelerometer bias
  Vec3 alpha = Vec3::Zero();  ///< angular acceleration ω̇ in the IMU frame (0: neglected)
  double gravity = 9.80733;   ///< |g|; g = −|g| e_z in G
};

/// h_D and its Jacobians with respect to each error-state block it depends on.
struct DvlModelOutput {
  Vec3 h = Vec3::Zero();     ///< predicted DVL velocity in the DVL frame
  Vec3 v_DinI = Vec3::Zero();  ///< velocity of the DVL origin, IMU frame: R_ItoGᵀ v_G + ω × p_ID
  Mat3 H_theta = Mat3::Zero();   ///< ∂h/∂δθ (imu.q)
  Mat3 H_v = Mat3::Zero();       ///< ∂h/∂δv (imu.v)
  Mat3 H_bg = Mat3::Zero();      ///< ∂h/∂δb_g (imu.bg), through the lever arm
  Mat3 H_R_DtoI = Mat3::Zero();  ///< ∂h/∂δφ, R_DtoI = R̂_DtoI Exp(δφ)
  Mat3 H_p_ID = Mat3::Zero();    ///< ∂h/∂δp_ID
  Vec3 H_scale = Vec3::Zero();   ///< ∂h/∂s
  Vec3 H_td = Vec3::Zero();      ///< ∂h/∂t_d = dh/dt at t̂
};

/// Evaluates Eq. 5 and its Jacobians.  Derivations (x ↦ first order in the error):
///  - R_ItoGᵀ = Exp(−δθ) R̂ᵀ ≈ (I − ⌊δθ⌋) R̂ᵀ, so R_ItoGᵀ v = R̂ᵀv + ⌊R̂ᵀv⌋ δθ;
///  - ⌊ω_m − b_g⌋ p = −⌊p⌋ (ω_m − b_g), so ∂/∂b_g = ⌊p⌋;
///  - R_DtoIᵀ x ≈ R̂_DtoIᵀ x + ⌊R̂_DtoIᵀ x⌋ δφ, the same step as for δθ;
///  - with t_IMU = t_DVL + t_d, the true validity time is t̂ + δt_d, so ∂h/∂t_d = dh/dt.  From
///    Ṙ_ItoG = R_ItoG ⌊ω⌋ and ^G a = R_ItoG (a_m − b_a) + g (docs/conventions.md, IMU model):
///    d/dt (R_ItoGᵀ v_G) = R_ItoGᵀ a_G − ω × (R_ItoGᵀ v_G), d/dt (ω × p_ID) = α × p_ID.
inline DvlModelOutput evaluateDvl(const DvlModelInput& in) {
  DvlModelOutput out;
  const Vec3 w = in.w_m - in.bg;
  const Vec3 v_I = in.R_ItoG.transpose() * in.v_G;  // IMU velocity in the IMU frame
  out.v_DinI = v_I + w.cross(in.p_ID);
  const Mat3 RdT = in.R_DtoI.transpose();
  const Vec3 h_unscaled = RdT * out.v_DinI;
  out.h = in.scale * h_unscaled;

  out.H_theta = in.scale * RdT * skew(v_I);
  out.H_v = in.scale * RdT * in.R_ItoG.transpose();
  out.H_bg = in.scale * RdT * skew(in.p_ID);
  out.H_R_DtoI = in.scale * skew(h_unscaled);
  out.H_p_ID = in.scale * RdT * skew(w);
  out.H_scale = h_unscaled;

  const Vec3 g_G(0.0, 0.0, -in.gravity);
  const Vec3 a_G = in.R_ItoG * (in.a_m - in.ba) + g_G;
  const Vec3 dv_I = in.R_ItoG.transpose() * a_G - w.cross(v_I);
  out.H_td = in.scale * RdT * (dv_I + in.alpha.cross(in.p_ID));
  return out;
}

/// A DVL sample is usable when flagged valid, finite and inside the physical range.  Units report
/// a lost bottom/ice lock with the valid flag or a sentinel (e.g. −32.768 m/s): |v_i| > max_speed.
inline bool dvlSampleUsable(const Vec3& v, bool valid, double max_speed) {
  return valid && v.allFinite() && v.cwiseAbs().maxCoeff() <= max_speed;
}

}  // namespace dvio::dvl
