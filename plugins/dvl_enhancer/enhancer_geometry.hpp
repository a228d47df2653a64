// Geometry of the DVL-aided feature enhancement (paper §IV, Algorithm 1, Eq. 9-10), header-only so
// that tests/plugins_enhancer compiles exactly the code the plugin runs.  Everything here is a pure
// function of its arguments: no state, no allocation (fixed-size Eigen types, std::array).
//
//  - Eq. 9: IMU pose at a DVL time, interpolated between the two bracketing clones;
//  - Algorithm 1 step 2: a cloud's 4 hit points in G and the σ_z outlier test (ice holes);
//  - Algorithm 1 step 3: projection to the anchor camera's normalized plane and point-in-polygon;
//  - Eq. 10: the bilinear mapping of the unit square onto the projected quadrilateral, its inverse,
//    and the interpolation of the depth at the feature's normalized coordinate.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <optional>

#include "dvio/math.hpp"
#include "dvio/variable.hpp"

namespace dvio::enhancer {

using Vec2 = Eigen::Vector2d;

// ------------------------------------------------------------------ poses (Eq. 9)

/// An IMU pose in G: R_ItoG and ^G p_I.
struct Pose {
  Mat3 R_ItoG = Mat3::Identity();
  Vec3 p = Vec3::Zero();
};

/// Eq. 9 with λ given: the paper writes ^I_G R = exp(λ log(^Ib_G R ^Ia_G Rᵀ)) ^Ia_G R for the
/// global-to-IMU rotation; transposed, in the stored R_ItoG, this is R_a Exp(λ Log(R_aᵀ R_b)) (the same
/// geodesic); the position is interpolated linearly (Eq. 9c).
inline Pose interpolatePose(const Pose& a, const Pose& b, double lambda) {
  Pose out;
  out.R_ItoG = a.R_ItoG * expSO3(lambda * logSO3(a.R_ItoG.transpose() * b.R_ItoG));
  out.p = (1.0 - lambda) * a.p + lambda * b.p;
  return out;
}

/// Eq. 9a: λ = (t − t_a) / (t_b − t_a).
inline double interpolationLambda(double t, double t_a, double t_b) { return (t - t_a) / (t_b - t_a); }

/// The IMU pose at time t from the clone window (Algorithm 1 step 1): between the two clones that
/// bracket t; nothing when t is outside the window's time span (the cloud is skipped).
inline std::optional<Pose> poseAtTime(const std::map<double, PoseVarConstPtr>& clones, double t) {
  if (clones.empty() || !(t >= clones.begin()->first) || !(t <= clones.rbegin()->first)) return std::nullopt;
  auto hi = clones.lower_bound(t);  // first clone at or after t
  if (hi->first == t) return Pose{hi->second->R_ItoG(), hi->second->p()};
  auto lo = std::prev(hi);
  const Pose a{lo->second->R_ItoG(), lo->second->p()};
  const Pose b{hi->second->R_ItoG(), hi->second->p()};
  return interpolatePose(a, b, interpolationLambda(t, lo->first, hi->first));
}

// ------------------------------------------------------------------ DVL clouds (Algorithm 1 step 2)

/// One DVL ping as a point cloud: the 4 beam hit points range_i · dir_i in the DVL frame, at the
/// IMU-clock time of validity (t_IMU = t_DVL + t_d, docs/conventions.md).
struct DvlCloud {
  double t = 0.0;
  std::array<Vec3, 4> p_D{};
};

/// A cloud from 4 ranges; nothing when a beam has no return (NaN) or a non-positive range: the
/// enhancement needs the quadrilateral of all 4 beams.
inline std::optional<DvlCloud> cloudFromRanges(double t, const std::array<double, 4>& range,
                                               const std::array<Vec3, 4>& beam_dirs) {
  DvlCloud c;
  c.t = t;
  for (size_t i = 0; i < 4; ++i) {
    if (!std::isfinite(range[i]) || !(range[i] > 0.0)) return std::nullopt;
    c.p_D[i] = range[i] * beam_dirs[i].normalized();
  }
  return c;
}

/// Rigid transform of a child frame in a parent frame: x_parent = R x_child + p.
struct Transform {
  Mat3 R = Mat3::Identity();
  Vec3 p = Vec3::Zero();
  Vec3 apply(const Vec3& x) const { return R * x + p; }
  Vec3 applyInverse(const Vec3& x) const { return R.transpose() * (x - p); }
};

/// Standard deviation (population, 1/N) of the 4 global z values: the spread a hole produces when
/// some beams go up through it to the water surface while the others hit the underside (§IV.A).
inline double zStandardDeviation(const std::array<Vec3, 4>& p_G) {
  double mean = 0.0;
  for (const auto& p : p_G) mean += p.z();
  mean /= 4.0;
  double var = 0.0;
  for (const auto& p : p_G) var += (p.z() - mean) * (p.z() - mean);
  return std::sqrt(var / 4.0);
}

// ------------------------------------------------------------------ polygon (Algorithm 1 step 3)

/// Distance from q to the segment [a, b].
inline double distanceToSegment(const Vec2& q, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double L2 = ab.squaredNorm();
  const double s = L2 > 0.0 ? std::clamp((q - a).dot(ab) / L2, 0.0, 1.0) : 0.0;
  return (a + s * ab - q).norm();
}

/// Point-in-polygon for a simple polygon given in boundary order (either orientation).  A point on
/// an edge or a vertex (within `tol`) counts as inside, so a feature on the boundary of the cloud's
/// quadrilateral is not lost to round-off; elsewhere the even-odd crossing rule with half-open edge
/// intervals, which counts a vertex lying on the test ray exactly once.
template <size_t N>
bool pointInPolygon(const std::array<Vec2, N>& poly, const Vec2& q, double tol = 1e-12) {
  for (size_t i = 0; i < N; ++i)
    if (distanceToSegment(q, poly[i], poly[(i + 1) % N]) <= tol) return true;
  bool inside = false;
  for (size_t i = 0, j = N - 1; i < N; j = i++) {
    const Vec2& a = poly[i];
    const Vec2& b = poly[j];
    if ((a.y() > q.y()) != (b.y() > q.y())) {
      const double x_cross = a.x() + (q.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      if (q.x() < x_cross) inside = !inside;
    }
  }
  return inside;
}

/// Order of 4 points around their centroid (by angle): the projected beams form a quadrilateral
/// whatever order the DVL numbers its beams in (Janus beams are often numbered in opposite pairs).
inline std::array<int, 4> boundaryOrder(const std::array<Vec2, 4>& pts) {
  Vec2 c = Vec2::Zero();
  for (const auto& p : pts) c += p;
  c /= 4.0;
  std::array<double, 4> ang{};
  for (size_t i = 0; i < 4; ++i) ang[i] = std::atan2(pts[i].y() - c.y(), pts[i].x() - c.x());
  std::array<int, 4> idx{0, 1, 2, 3};
  std::sort(idx.begin(), idx.end(), [&](int a, int b) { return ang[static_cast<size_t>(a)] < ang[static_cast<size_t>(b)]; });
  return idx;
}

// ------------------------------------------------------------------ bilinear mapping (Eq. 10)

/// Eq. 10: u(ξ, η) = α0 + α1 ξ + α2 η + α3 ξη, v(ξ, η) = β0 + β1 ξ + β2 η + β3 ξη, mapping the unit
/// square onto the quadrilateral q0 q1 q2 q3 (boundary order) with q0 ↔ (0,0), q1 ↔ (1,0),
/// q2 ↔ (1,1), q3 ↔ (0,1) (the isoparametric map of a 4-node element, Hughes 2000).
struct BilinearMap {
  Eigen::Vector4d alpha = Eigen::Vector4d::Zero();
  Eigen::Vector4d beta = Eigen::Vector4d::Zero();

  static BilinearMap fromQuad(const std::array<Vec2, 4>& q) {
    // Substituting the 4 vertices solves the coefficients in closed form.
    BilinearMap m;
    m.alpha << q[0].x(), q[1].x() - q[0].x(), q[3].x() - q[0].x(), q[0].x() - q[1].x() + q[2].x() - q[3].x();
    m.beta << q[0].y(), q[1].y() - q[0].y(), q[3].y() - q[0].y(), q[0].y() - q[1].y() + q[2].y() - q[3].y();
    return m;
  }

  Vec2 forward(double xi, double eta) const {
    return {alpha(0) + alpha(1) * xi + alpha(2) * eta + alpha(3) * xi * eta,
            beta(0) + beta(1) * xi + beta(2) * eta + beta(3) * xi * eta};
  }

  /// ∂(u, v)/∂(ξ, η).
  Eigen::Matrix2d jacobian(double xi, double eta) const {
    Eigen::Matrix2d J;
    J << alpha(1) + alpha(3) * eta, alpha(2) + alpha(3) * xi,  //
        beta(1) + beta(3) * eta, beta(2) + beta(3) * xi;
    return J;
  }

  /// The (ξ, η) in the unit square (within `tol`) that maps to uv.  Eliminating ξ from Eq. 10 gives
  /// the quadratic A η² + B η + C = 0 with
  ///   A = α3 β2 − α2 β3,  B = α1 β2 − α2 β1 + β3 du − α3 dv,  C = β1 du − α1 dv
  /// (du = u − α0, dv = v − β0).  For a parallelogram α3 = β3 = 0, so A = 0 and the equation is
  /// linear (also for a trapezoid whose parallel sides make A vanish); otherwise both roots are
  /// taken in the cancellation-free form q/A, C/q with q = −(B + sign(B) √(B² − 4AC))/2.  ξ follows
  /// from whichever row of Eq. 10 has the larger ξ-coefficient (the ∂/∂ξ edge direction, non-zero on
  /// a non-degenerate quadrilateral).  Each candidate gets two Newton steps on the full 2x2 system
  /// (round-off only), and the unique one inside the unit square is returned, clamped to it.
  std::optional<Vec2> inverse(const Vec2& uv, double tol = 1e-9) const {
    const double du = uv.x() - alpha(0), dv = uv.y() - beta(0);
    const double A = alpha(3) * beta(2) - alpha(2) * beta(3);
    const double B = alpha(1) * beta(2) - alpha(2) * beta(1) + beta(3) * du - alpha(3) * dv;
    const double C = beta(1) * du - alpha(1) * dv;
    // Scale of the coefficients, for a relative degeneracy test.
    const double scale = std::max({std::abs(alpha(1) * beta(2)), std::abs(alpha(2) * beta(1)), std::abs(B),
                                   std::numeric_limits<double>::min()});
    std::array<double, 2> etas{};
    int n = 0;
    if (std::abs(A) <= 1e-12 * scale) {
      if (std::abs(B) <= 1e-14 * scale) return std::nullopt;  // collapsed quadrilateral
      etas[n++] = -C / B;
    } else {
      const double disc = B * B - 4.0 * A * C;
      if (disc < 0.0) {
        // Round-off can push a double root (uv on the fold) just below zero.
        if (disc < -1e-12 * B * B) return std::nullopt;
        etas[n++] = -B / (2.0 * A);
      } else {
        const double q = -0.5 * (B + std::copysign(std::sqrt(disc), B));
        etas[n++] = q / A;
        if (q != 0.0) etas[n++] = C / q;
      }
    }
    std::optional<Vec2> found;
    for (int i = 0; i < n; ++i) {
      const double eta = etas[static_cast<size_t>(i)];
      if (!std::isfinite(eta)) continue;
      const double cu = alpha(1) + alpha(3) * eta, cv = beta(1) + beta(3) * eta;
      double xi;
      if (std::abs(cu) >= std::abs(cv)) {
        if (cu == 0.0) continue;
        xi = (du - alpha(2) * eta) / cu;
      } else {
        xi = (dv - beta(2) * eta) / cv;
      }
      Vec2 s(xi, eta);
      for (int it = 0; it < 2; ++it) {
        const Eigen::Matrix2d J = jacobian(s.x(), s.y());
        const double det = J.determinant();
        if (!(std::abs(det) > 0.0)) break;
        s -= J.inverse() * (forward(s.x(), s.y()) - uv);
      }
      if (!s.allFinite()) continue;
      if (s.x() < -tol || s.x() > 1.0 + tol || s.y() < -tol || s.y() > 1.0 + tol) continue;
      const Vec2 clamped(std::clamp(s.x(), 0.0, 1.0), std::clamp(s.y(), 0.0, 1.0));
      // Two roots inside the square only happen for a folded (non-simple) quadrilateral, or as
      // the same root twice; keep the first, which is the stable one.
      if (!found) found = clamped;
    }
    return found;
  }
};

/// Bilinear interpolation on the unit square of the vertex values f0..f3 (q0..q3 order).
inline double bilinearInterpolate(const std::array<double, 4>& f, double xi, double eta) {
  return (1.0 - xi) * (1.0 - eta) * f[0] + xi * (1.0 - eta) * f[1] + xi * eta * f[2] + (1.0 - xi) * eta * f[3];
}

// ------------------------------------------------------------------ one cloud against one feature

/// What interpolates over the quadrilateral.  The paper (§IV.B) interpolates the depth z.  Over a
/// planar patch 1/z is an affine function of the normalized coordinates (n·P = d with
/// P = z (u, v, 1) gives 1/z = n·(u, v, 1)/d), and the isoparametric bilinear map reproduces affine
/// functions exactly, so interpolating 1/z recovers a tilted plane's depth exactly; interpolating z
/// is exact only for a fronto-parallel plane (the two agree to second order in the tilt).
enum class DepthInterpolation { InverseDepth, Depth };

enum class CloudVerdict {
  Bounds,            ///< the cloud bounds the feature: z_a is valid
  OutsideCloneSpan,  ///< no clones bracket the cloud's time (Algorithm 1 step 1)
  Hole,              ///< σ of the global z values above σ_z (step 2)
  BehindCamera,      ///< a hit point is not in front of the anchor camera
  NotBounded,        ///< the feature is outside the projected quadrilateral (step 3)
  Degenerate,        ///< the projected quadrilateral is collapsed (no unique inverse)
};

struct CloudMatch {
  CloudVerdict verdict = CloudVerdict::NotBounded;
  double z_a = std::numeric_limits<double>::quiet_NaN();  ///< interpolated depth in the anchor camera
  double sigma_z = std::numeric_limits<double>::quiet_NaN();
  Vec2 xi_eta = Vec2::Constant(std::numeric_limits<double>::quiet_NaN());
};

struct MatchOptions {
  double sigma_z = 0.2;          ///< m, the outlier threshold of Algorithm 1 step 2
  double polygon_tol = 1e-12;    ///< normalized units: on-boundary tolerance of the polygon test
  double square_tol = 1e-6;      ///< tolerance on the unit square for the inverse bilinear map
  DepthInterpolation interpolation = DepthInterpolation::InverseDepth;
};

/// Algorithm 1 steps 2-3 and Eq. 10 for one cloud whose IMU pose at the cloud's time is known:
/// `imu_T_dvl` (^I_D R, ^I p_D), `G_T_anchor_cam` (camera pose of the anchor in G), `uv` the
/// feature's normalized coordinate in the anchor frame.
inline CloudMatch matchCloud(const DvlCloud& cloud, const Pose& imu_at_cloud, const Transform& imu_T_dvl,
                             const Transform& G_T_anchor_cam, const Vec2& uv, const MatchOptions& opt) {
  CloudMatch out;
  // Step 2: to G through the DVL extrinsic and the interpolated IMU pose.
  std::array<Vec3, 4> p_G{};
  for (size_t i = 0; i < 4; ++i) p_G[i] = imu_at_cloud.R_ItoG * imu_T_dvl.apply(cloud.p_D[i]) + imu_at_cloud.p;
  out.sigma_z = zStandardDeviation(p_G);
  if (out.sigma_z > opt.sigma_z) {
    out.verdict = CloudVerdict::Hole;
    return out;
  }
  // Step 3: to the anchor camera and its normalized plane.
  std::array<Vec2, 4> n{};
  std::array<double, 4> z{};
  for (size_t i = 0; i < 4; ++i) {
    const Vec3 p_C = G_T_anchor_cam.applyInverse(p_G[i]);
    if (!(p_C.z() > 1e-6)) {
      out.verdict = CloudVerdict::BehindCamera;
      return out;
    }
    n[i] = p_C.head<2>() / p_C.z();
    z[i] = p_C.z();
  }
  const std::array<int, 4> order = boundaryOrder(n);
  std::array<Vec2, 4> quad{};
  std::array<double, 4> zq{};
  for (size_t i = 0; i < 4; ++i) {
    quad[i] = n[static_cast<size_t>(order[i])];
    zq[i] = z[static_cast<size_t>(order[i])];
  }
  if (!pointInPolygon(quad, uv, opt.polygon_tol)) {
    out.verdict = CloudVerdict::NotBounded;
    return out;
  }
  // Eq. 10: into the unit square, then bilinear interpolation of the vertex depths.
  const BilinearMap map = BilinearMap::fromQuad(quad);
  const std::optional<Vec2> s = map.inverse(uv, opt.square_tol);
  if (!s) {
    out.verdict = CloudVerdict::Degenerate;
    return out;
  }
  out.xi_eta = *s;
  if (opt.interpolation == DepthInterpolation::InverseDepth) {
    const std::array<double, 4> inv{1.0 / zq[0], 1.0 / zq[1], 1.0 / zq[2], 1.0 / zq[3]};
    out.z_a = 1.0 / bilinearInterpolate(inv, s->x(), s->y());
  } else {
    out.z_a = bilinearInterpolate(zq, s->x(), s->y());
  }
  out.verdict = CloudVerdict::Bounds;
  return out;
}

/// The feature moved along its anchor bearing to depth z_a: ^C p' = ^C p · z_a / z_b (§IV.B).
inline Vec3 scaleToDepth(const Vec3& p_G, const Transform& G_T_anchor_cam, double z_a) {
  const Vec3 p_C = G_T_anchor_cam.applyInverse(p_G);
  return G_T_anchor_cam.apply(p_C * (z_a / p_C.z()));
}

}  // namespace dvio::enhancer
