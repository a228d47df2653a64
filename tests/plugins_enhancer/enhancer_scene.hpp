// A synthetic scene for the enhancer tests: a vehicle moving with constant body rates between two
// clones under a planar (optionally tilted) ice underside, an upward DVL with 4 Janus beams and an
// upward camera.  Beam ranges and feature positions are computed analytically (ray-plane
// intersections), independently of the code under test.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <map>
#include <memory>

#include "dvio/math.hpp"
#include "dvio/roles.hpp"
#include "dvio/state.hpp"
#include "dvio/variable.hpp"

namespace dvio::test {

/// The plane z = z0 + gx x + gy y in G.
struct IcePlane {
  double z0 = 1.5, gx = 0.0, gy = 0.0;
  Vec3 normal() const { return Vec3(-gx, -gy, 1.0); }
  /// Range along unit `dir` from `o` to the plane.
  double rayRange(const Vec3& o, const Vec3& dir) const {
    const Vec3 n = normal();
    return (z0 - (o.z() - gx * o.x() - gy * o.y())) / n.dot(dir);
  }
};

inline std::array<Vec3, 4> janusBeams(double angle_deg, double azimuth_deg) {
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  std::array<Vec3, 4> d{};
  for (size_t i = 0; i < 4; ++i) {
    const double b = (azimuth_deg + 90.0 * static_cast<double>(i)) * kDeg;
    d[i] = Vec3(std::sin(angle_deg * kDeg) * std::cos(b), std::sin(angle_deg * kDeg) * std::sin(b),
                std::cos(angle_deg * kDeg));
  }
  return d;
}

struct Scene {
  IcePlane ice;
  // Vehicle motion between t_a and t_b: R(t) = R_a Exp(s w), p(t) = p_a + s (p_b − p_a), s = (t − t_a)/(t_b − t_a)
  double t_a = 100.0, t_b = 101.0;
  Mat3 R_a = Mat3::Identity();
  Vec3 w = Vec3(0.01, -0.02, 0.15);  ///< rotation vector from a to b (IMU frame of a)
  Vec3 p_a = Vec3::Zero(), p_b = Vec3(0.3, 0.02, 0.01);
  // Extrinsics (child in parent).
  Mat3 R_DtoI = Eigen::AngleAxisd(0.02, Vec3::UnitX()).toRotationMatrix();
  Vec3 p_ID = Vec3(0.2, 0.0, 0.1);
  Mat3 R_CtoI = Eigen::AngleAxisd(1.5707963267948966, Vec3::UnitZ()).toRotationMatrix();
  Vec3 p_CinI = Vec3(0.3, 0.05, 0.15);
  std::array<Vec3, 4> beams = janusBeams(25.0, 45.0);

  Mat3 R(double t) const {
    const double s = (t - t_a) / (t_b - t_a);
    return R_a * Eigen::AngleAxisd(s * w.norm(), w.normalized()).toRotationMatrix();
  }
  Vec3 p(double t) const { return p_a + (t - t_a) / (t_b - t_a) * (p_b - p_a); }

  /// Beam ranges of a ping at time t (true, no noise).
  std::array<double, 4> ranges(double t) const {
    const Vec3 o = R(t) * p_ID + p(t);
    std::array<double, 4> r{};
    for (size_t i = 0; i < 4; ++i) r[i] = ice.rayRange(o, R(t) * R_DtoI * beams[i]);
    return r;
  }

  /// Camera pose in G at time t.
  Mat3 R_CtoG(double t) const { return R(t) * R_CtoI; }
  Vec3 cameraCentre(double t) const { return p(t) + R(t) * p_CinI; }

  /// The point on the ice seen at normalized (u, v) from the camera at time t.
  Vec3 pointAt(double t, const Eigen::Vector2d& uv) const {
    const Vec3 dir = R_CtoG(t) * Vec3(uv.x(), uv.y(), 1.0);
    const Vec3 o = cameraCentre(t);
    return o + ice.rayRange(o, dir.normalized()) * dir.normalized();
  }
  /// Normalized coordinate and depth of a G point in the camera at time t.
  Eigen::Vector2d project(double t, const Vec3& p_G) const {
    const Vec3 c = R_CtoG(t).transpose() * (p_G - cameraCentre(t));
    return c.head<2>() / c.z();
  }
  double depth(double t, const Vec3& p_G) const { return (R_CtoG(t).transpose() * (p_G - cameraCentre(t))).z(); }

  /// A state whose clone window holds the poses at the given times (exact, from the motion).
  void fillClones(State& s, std::initializer_list<double> times) const {
    for (double t : times) {
      auto c = std::make_shared<PoseVar>("clone", t, Quat(R(t)), p(t));
      s.addVariable(dvio::kernelAccessForTests(), c, Eigen::MatrixXd::Zero(s.dim() + 6, 6));
      s.insertClone(dvio::kernelAccessForTests(), c);
    }
  }
};

}  // namespace dvio::test
