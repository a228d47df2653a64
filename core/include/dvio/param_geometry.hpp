// Geometry parameters shared by plugins: an optional rotation given as a quaternion [x, y, z, w]
// and an optional 3-vector (a lever arm), each falling back to a value from meta.yaml when the
// list is empty.  Declare them as empty lists and read them with
//
//     s.add("R_DtoI", std::vector<double>{}, "", "DVL-to-IMU rotation x,y,z,w; empty: meta.yaml");
//     s.add("p_ID", std::vector<double>{}, "m", "DVL origin in the IMU frame; empty: meta.yaml");
//     ...
//     const Quat q = dvio::quaternionParam(p, "R_DtoI", meta.imu_T_dvl.q);
//     const Vec3 t = dvio::vec3Param(p, "p_ID", meta.imu_T_dvl.p, "m");
//
// A wrong length or a bad value throws Params::invalid, naming the file, line and key:
//     configs/case06.yaml:7: key 'plugins.dvl_velocity.R_DtoI' needs 4 numbers (quaternion x, y, z, w) or an
//     empty list, but has 3.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "dvio/math.hpp"
#include "dvio/params.hpp"

namespace dvio {

namespace param_geometry_detail {
inline void requireFinite(const Params& p, const std::string& name, const std::vector<double>& v) {
  for (double x : v)
    if (!std::isfinite(x)) throw p.invalid(name, "must hold finite numbers only (found " + Params::show(x) + ")");
}
}  // namespace param_geometry_detail

/// A rotation given as a quaternion [x, y, z, w] (Eigen's order is w, x, y, z; the list's is the
/// Hamilton x, y, z, w of the config files).  Empty list: `fallback`.  Otherwise exactly 4 finite
/// numbers of non-zero norm, returned normalized.
inline Quat quaternionParam(const Params& p, const std::string& name, const Quat& fallback) {
  const auto v = p.get<std::vector<double>>(name);
  if (v.empty()) return fallback;
  if (v.size() != 4)
    throw p.invalid(name, "needs 4 numbers (quaternion x, y, z, w) or an empty list, but has " +
                              std::to_string(v.size()));
  param_geometry_detail::requireFinite(p, name, v);
  Quat q(v[3], v[0], v[1], v[2]);
  const double n = q.norm();
  if (!(n > 1e-6) || !std::isfinite(n)) throw p.invalid(name, "is a quaternion of zero norm (it cannot be normalized)");
  q.normalize();
  return q;
}

/// A 3-vector [x, y, z] (in `unit`, for the message).  Empty list: `fallback`.  Otherwise exactly 3
/// finite numbers.
inline Vec3 vec3Param(const Params& p, const std::string& name, const Vec3& fallback, const std::string& unit = "") {
  const auto v = p.get<std::vector<double>>(name);
  if (v.empty()) return fallback;
  if (v.size() != 3)
    throw p.invalid(name, "needs 3 numbers (x, y, z" + (unit.empty() ? std::string() : " in " + unit) +
                              ") or an empty list, but has " + std::to_string(v.size()));
  param_geometry_detail::requireFinite(p, name, v);
  return {v[0], v[1], v[2]};
}

}  // namespace dvio
