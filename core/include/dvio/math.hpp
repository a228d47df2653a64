// Small SO(3) toolbox used across the kernel and plugins.
//
// Orientation convention (see docs/conventions.md): the state stores the Hamilton quaternion
// q_ItoG (IMU-to-global, what a TUM line holds).  The paper (Eq. 4, OpenVINS/JPL notation) perturbs
// the JPL q_GtoI on the left: q = [dθ/2; 1] ⊗ q̂.  For JPL, R(δq ⊗ q̂) = (I - ⌊dθ⌋) R̂_GtoI, hence
// R_ItoG = R̂_ItoG Exp(dθ): the same error, expressed on the right of the Hamilton R_ItoG, in the
// IMU frame.  Every Jacobian in dvio is written for this error.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace dvio {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

inline Mat3 skew(const Vec3& w) {
  Mat3 S;
  S << 0.0, -w.z(), w.y(),  //
      w.z(), 0.0, -w.x(),   //
      -w.y(), w.x(), 0.0;
  return S;
}

/// SO(3) exponential (Rodrigues), exact also for tiny angles.
inline Mat3 expSO3(const Vec3& w) {
  const double th2 = w.squaredNorm();
  const Mat3 W = skew(w);
  if (th2 < 1e-16) return Mat3::Identity() + W + 0.5 * W * W;
  const double th = std::sqrt(th2);
  return Mat3::Identity() + (std::sin(th) / th) * W + ((1.0 - std::cos(th)) / th2) * W * W;
}

/// Quaternion exponential: rotation by angle |w| about w/|w|.
inline Quat expQuat(const Vec3& w) {
  const double th = w.norm();
  if (th < 1e-12) {
    Quat q(1.0, 0.5 * w.x(), 0.5 * w.y(), 0.5 * w.z());
    return q.normalized();
  }
  const Vec3 ax = w / th;
  const double s = std::sin(0.5 * th);
  return Quat(std::cos(0.5 * th), s * ax.x(), s * ax.y(), s * ax.z());
}

/// SO(3) logarithm, robust near 0 and pi.
inline Vec3 logSO3(const Mat3& R) {
  Eigen::AngleAxisd aa(R);
  Vec3 w = aa.angle() * aa.axis();
  if (!w.allFinite()) return Vec3::Zero();
  return w;
}

inline Vec3 logQuat(const Quat& q) { return logSO3(q.toRotationMatrix()); }

/// Right Jacobian of SO(3): Exp(w + dw) ≈ Exp(w) Exp(Jr(w) dw).
inline Mat3 rightJacobianSO3(const Vec3& w) {
  const double th2 = w.squaredNorm();
  const Mat3 W = skew(w);
  if (th2 < 1e-12) return Mat3::Identity() - 0.5 * W + W * W / 6.0;
  const double th = std::sqrt(th2);
  return Mat3::Identity() - ((1.0 - std::cos(th)) / th2) * W + ((th - std::sin(th)) / (th2 * th)) * W * W;
}

/// Apply the paper's left quaternion error (Eq. 4) in Hamilton form: R = R̂ Exp(dθ).
inline Quat boxplusQuat(const Quat& q_ItoG, const Vec3& dtheta) {
  return (q_ItoG * expQuat(dtheta)).normalized();
}

/// Rotation from a roll/pitch/yaw triple (z-y-x, R = Rz(yaw) Ry(pitch) Rx(roll)).
inline Mat3 rotationFromRpy(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch, Vec3::UnitY()) *
          Eigen::AngleAxisd(roll, Vec3::UnitX()))
      .toRotationMatrix();
}

/// Yaw of R_ItoG (heading of the body x axis in the global frame).
inline double yawOf(const Mat3& R_ItoG) { return std::atan2(R_ItoG(1, 0), R_ItoG(0, 0)); }

}  // namespace dvio
