// Zero-velocity update (ZUPT) models, header-only so that tests/plugins_zero_velocity checks the
// very code the plugin runs.  Facts after OpenVINS's zero-velocity updater (Geneva et al., ICRA
// 2020, ov_msckf UpdaterZeroVelocity): detect standstill from the IMU and, with a camera, from
// feature disparity; while still, update with "the velocity is zero" and with the IMU readings a
// still vehicle must produce, each through the chi-square gate.  The code and the IMU test here
// are this project's own (dvio/standstill.hpp for the detector).
//
// Error state (docs/conventions.md): R_ItoG = R̂ Exp(δθ), v = v̂ + δv, b = b̂ + δb.
//
//  * velocity form:   z = ^G v = 0 + n_v,  n_v ~ N(0, σ_v² I)
//                     r = −v̂,  H_v = I₃.
//    σ_v is how still "still" is: the velocity jitter of a standing platform (vibration, a floor
//    or mooring that flexes), white from one trigger to the next.  Applied by the ordinary EKF
//    update (no state clamping, unlike OpenVINS's optional "explicitly enforce zero motion"), so
//    P_v settles where the IMU's process noise balances the updates and the unobservable
//    directions (position, yaw) keep growing: tests/plugins_zero_velocity checks the NEES.
//
//  * IMU-measurement form: over the IMU samples since the last update (disjoint intervals, so the
//    updates are independent), a still vehicle's mean readings are
//        ω̄ = b_g + n_ω                       (Earth rate, 7.3e-5 rad/s, neglected)
//        ā = b_a + g R_ItoGᵀ e_z + n_a       (specific force against gravity −g e_z in G)
//    With Rᵀ e_z = Exp(−δθ) R̂ᵀ e_z ≈ R̂ᵀ e_z + ⌊R̂ᵀ e_z⌋ δθ:
//        H = [ 0              I₃ (b_g)   0        ]   (gyro rows)
//            [ g ⌊R̂ᵀ e_z⌋ (θ)  0         I₃ (b_a)  ]   (accel rows)
//    and the noise of a mean over T seconds of N samples is the white density over T plus the
//    measured vibration over N (the standstill test's prediction): σ² = σ_d²/T + σ_vib²/N.
//    OpenVINS writes the same residual per IMU sample with inflated noise; a mean over the interval
//    is equivalent for white noise and lets vibration enter as the variance it has.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <vector>

#include "dvio/math.hpp"

namespace dvio::zupt {

/// Residual and Jacobian of the velocity form at velocity estimate v̂ (G frame).
struct VelocityUpdate {
  Vec3 r = Vec3::Zero();
  Mat3 H_v = Mat3::Identity();
};
inline VelocityUpdate velocityUpdate(const Vec3& v_hat) {
  VelocityUpdate u;
  u.r = -v_hat;
  return u;
}

/// The IMU-measurement form: r = z − h(x̂) with z = (ω̄, ā); columns θ, b_g, b_a.
struct ImuUpdate {
  Eigen::Matrix<double, 6, 1> r = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 3> H_theta = Eigen::Matrix<double, 6, 3>::Zero();
  Eigen::Matrix<double, 6, 3> H_bg = Eigen::Matrix<double, 6, 3>::Zero();
  Eigen::Matrix<double, 6, 3> H_ba = Eigen::Matrix<double, 6, 3>::Zero();
};

/// h(x) of the IMU-measurement form: the mean readings a still IMU produces.
inline Eigen::Matrix<double, 6, 1> stillImuReadings(const Mat3& R_ItoG, const Vec3& bg, const Vec3& ba, double g) {
  Eigen::Matrix<double, 6, 1> h;
  h.head<3>() = bg;
  h.tail<3>() = ba + g * R_ItoG.transpose() * Vec3::UnitZ();
  return h;
}

inline ImuUpdate imuUpdate(const Vec3& mean_w, const Vec3& mean_a, const Mat3& R_hat, const Vec3& bg_hat,
                           const Vec3& ba_hat, double g) {
  ImuUpdate u;
  u.r.head<3>() = mean_w;
  u.r.tail<3>() = mean_a;
  u.r -= stillImuReadings(R_hat, bg_hat, ba_hat, g);
  u.H_bg.topRows<3>() = Mat3::Identity();
  u.H_theta.bottomRows<3>() = g * skew(R_hat.transpose() * Vec3::UnitZ());
  u.H_ba.bottomRows<3>() = Mat3::Identity();
  return u;
}

/// One feature seen in two consecutive frames, normalized undistorted coordinates.
struct Correspondence {
  Eigen::Vector2d x1, x2;
};

/// Disparity statistics of a set of correspondences after removing the rotation between the
/// frames (R_C1toC2 from the gyro): the translation-induced motion, which is what "still" means.
/// The infinite-depth homography predicts x2 = π(R_C1toC2 [x1; 1]).
struct DisparityStats {
  int count = 0;
  double mean_sq_px = 0.0;  ///< mean of |x2 − x̂2|² in pixels² (f = the mean focal length)
  double median_px = 0.0;
};

inline DisparityStats rotationCompensatedDisparity(const std::vector<Correspondence>& c, const Mat3& R_C1toC2,
                                                   double focal_px, std::vector<double>& scratch) {
  DisparityStats d;
  scratch.clear();
  for (const auto& m : c) {
    const Vec3 p = R_C1toC2 * Vec3(m.x1.x(), m.x1.y(), 1.0);
    if (!(p.z() > 1e-6)) continue;
    const Eigen::Vector2d pred(p.x() / p.z(), p.y() / p.z());
    const double e = (m.x2 - pred).norm() * focal_px;
    scratch.push_back(e);
    d.mean_sq_px += e * e;
  }
  d.count = static_cast<int>(scratch.size());
  if (d.count == 0) return d;
  d.mean_sq_px /= d.count;
  auto mid = scratch.begin() + static_cast<long>(scratch.size() / 2);
  std::nth_element(scratch.begin(), mid, scratch.end());
  d.median_px = *mid;
  return d;
}

/// Rotation-compensated disparity test.  Still camera: every track's displacement is pixel noise
/// of both frames, each of its two components N(0, 2σ_px²), so Σ|e|²/(2σ_px²) ~ χ²(2N) and the
/// mean |e|² stays below 4σ_px² χ²_q(2N)/(2N).  `allowance_px` is motion too small to matter (added
/// in quadrature).  `chi2_over_dof` = χ²_q(2N)/(2N).
inline double disparityBound(double pixel_sigma, double allowance_px, double chi2_over_dof) {
  return 4.0 * pixel_sigma * pixel_sigma * chi2_over_dof + allowance_px * allowance_px;
}

}  // namespace dvio::zupt
