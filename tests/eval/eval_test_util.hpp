// Trajectories and transforms for the evaluation tests, written independently of dvio_eval.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <vector>

#include "dvio/math.hpp"
#include "dvio/measurement.hpp"

namespace dvio::eval::test {

/// A smooth 3D survey-like path: forward at 0.4 m/s, weaving ±3 m sideways, rising and sinking,
/// heading along the velocity with small roll/pitch motion.  Neither collinear nor planar.
inline StampedPose truePose(double t) {
  StampedPose s;
  s.t = t;
  s.p = Vec3(0.4 * t, 3.0 * std::sin(0.05 * t), -4.0 + 1.5 * (1.0 - std::cos(0.03 * t)));
  const double vx = 0.4, vy = 0.15 * std::cos(0.05 * t);
  s.q = Quat(rotationFromRpy(0.05 * std::sin(0.3 * t), 0.03 * std::cos(0.2 * t), std::atan2(vy, vx)));
  return s;
}

inline std::vector<StampedPose> makeTrajectory(double duration, double rate, double t0 = 0.0) {
  std::vector<StampedPose> out;
  const int n = static_cast<int>(std::round(duration * rate)) + 1;
  out.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) out.push_back(truePose(t0 + i / rate));
  return out;
}

/// x -> s R x + t for positions, R_ItoG -> R R_ItoG for orientations.
inline std::vector<StampedPose> transformed(const std::vector<StampedPose>& in, const Mat3& R, const Vec3& t,
                                            double s = 1.0) {
  std::vector<StampedPose> out = in;
  const Quat qR(R);
  for (auto& p : out) {
    p.p = s * R * p.p + t;
    p.q = (qR * p.q).normalized();
  }
  return out;
}

inline Mat3 randomRotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized().toRotationMatrix();
}

inline Vec3 randomVector(std::mt19937& rng, double sigma) {
  std::normal_distribution<double> n(0.0, sigma);
  return Vec3(n(rng), n(rng), n(rng));
}

/// A random symmetric positive-definite matrix with eigenvalues in [lo, hi].
inline Mat3 randomSpd(std::mt19937& rng, double lo, double hi) {
  std::uniform_real_distribution<double> u(lo, hi);
  const Mat3 Q = randomRotation(rng);
  return Q * Vec3(u(rng), u(rng), u(rng)).asDiagonal() * Q.transpose();
}

inline double rotationAngle(const Mat3& R) { return Eigen::AngleAxisd(R).angle(); }

}  // namespace dvio::eval::test
