// An analytic test motion: a helix with sinusoidal roll/pitch/yaw, and its exact IMU readings.
#pragma once

#include <cmath>
#include <vector>

#include "dvio/math.hpp"
#include "dvio/measurement.hpp"

namespace dvio::test {

struct HelixMotion {
  double radius = 5.0, omega = 0.2, climb = 0.1;
  double a_roll = 0.2, f_roll = 0.3, a_pitch = 0.15, f_pitch = 0.2, a_yaw = 0.3, f_yaw = 0.1;
  double g = 9.80733;

  Vec3 p(double t) const { return {radius * std::cos(omega * t), radius * std::sin(omega * t), climb * t}; }
  Vec3 v(double t) const {
    return {-radius * omega * std::sin(omega * t), radius * omega * std::cos(omega * t), climb};
  }
  Vec3 a(double t) const {
    return {-radius * omega * omega * std::cos(omega * t), -radius * omega * omega * std::sin(omega * t), 0.0};
  }
  // Euler angles and their rates.
  void rpy(double t, Vec3& e, Vec3& de) const {
    e = {a_roll * std::sin(f_roll * t), a_pitch * std::sin(f_pitch * t), omega * t + a_yaw * std::sin(f_yaw * t)};
    de = {a_roll * f_roll * std::cos(f_roll * t), a_pitch * f_pitch * std::cos(f_pitch * t),
          omega + a_yaw * f_yaw * std::cos(f_yaw * t)};
  }
  Mat3 R(double t) const {
    Vec3 e, de;
    rpy(t, e, de);
    return rotationFromRpy(e.x(), e.y(), e.z());
  }
  /// Body angular velocity ω = vee(Rᵀ Ṙ), Ṙ by the product rule on Rz Ry Rx.
  Vec3 w(double t) const {
    Vec3 e, de;
    rpy(t, e, de);
    const Mat3 Rx = Eigen::AngleAxisd(e.x(), Vec3::UnitX()).toRotationMatrix();
    const Mat3 Ry = Eigen::AngleAxisd(e.y(), Vec3::UnitY()).toRotationMatrix();
    const Mat3 Rz = Eigen::AngleAxisd(e.z(), Vec3::UnitZ()).toRotationMatrix();
    const Mat3 dR = Rz * skew(Vec3::UnitZ()) * de.z() * Ry * Rx + Rz * Ry * skew(Vec3::UnitY()) * de.y() * Rx +
                    Rz * Ry * Rx * skew(Vec3::UnitX()) * de.x();
    const Mat3 W = (Rz * Ry * Rx).transpose() * dR;
    return {W(2, 1), W(0, 2), W(1, 0)};
  }
  ImuSample imu(double t) const {
    ImuSample s;
    s.t = t;
    s.w = w(t);
    s.a = R(t).transpose() * (a(t) - Vec3(0, 0, -g));
    return s;
  }
  std::vector<ImuSample> samples(double t0, double t1, double rate) const {
    std::vector<ImuSample> out;
    const int n = static_cast<int>(std::round((t1 - t0) * rate));
    for (int i = 0; i <= n; ++i) out.push_back(imu(t0 + i / rate));
    return out;
  }
};

}  // namespace dvio::test
