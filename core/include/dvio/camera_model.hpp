// Camera models of the SDK: a pinhole camera with one of two lens distortion models, as Kalibr and
// OpenCV calibrate them.  Normalized coordinates are x/z, y/z of a point in the camera frame (paper
// Eq. 7); the models map them to pixels and back, and give the Jacobian of the pixel with respect to
// the normalized point, which the visual update chains onto ∂π/∂^C p_f to use pixel residuals.
//
//  - pinhole-radtan (Kalibr `radial-tangential`, OpenCV's plumb bob), dist = [k1, k2, p1, p2]:
//      r² = x² + y²,  x_d = x (1 + k1 r² + k2 r⁴) + 2 p1 x y + p2 (r² + 2 x²),
//                     y_d = y (1 + k1 r² + k2 r⁴) + p1 (r² + 2 y²) + 2 p2 x y
//  - pinhole-equidistant (Kalibr `equidistant`, OpenCV fisheye), dist = [k1, k2, k3, k4]:
//      r = |(x, y)|,  θ = atan r,  θ_d = θ (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸),  (x_d, y_d) = (θ_d / r) (x, y)
//  and then u = fx x_d + cx, v = fy y_d + cy.
//
// The type is a plain value (no allocation, no virtual call) so that it can sit in DatasetMeta and
// be evaluated per feature or per pixel.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <string_view>

namespace dvio {

enum class DistortionModel {
  Radtan,       ///< "pinhole-radtan": [k1, k2, p1, p2]
  Equidistant,  ///< "pinhole-equidistant": [k1, k2, k3, k4]
};

/// The `camera.model` name of a model ("pinhole-radtan", "pinhole-equidistant").
inline const char* toString(DistortionModel m) {
  return m == DistortionModel::Equidistant ? "pinhole-equidistant" : "pinhole-radtan";
}

/// The accepted `camera.model` names, for error messages.
inline const char* cameraModelNames() { return "pinhole-radtan, pinhole-equidistant"; }

/// Parses a `camera.model` value; empty when the name is not a model.
inline std::optional<DistortionModel> cameraModelFromName(std::string_view name) {
  if (name == "pinhole-radtan") return DistortionModel::Radtan;
  if (name == "pinhole-equidistant") return DistortionModel::Equidistant;
  return std::nullopt;
}

/// Maps Kalibr's `distortion_model` (camchain / EuRoC `sensor.yaml`, camera_model `pinhole`) to a
/// model: `radial-tangential` or `radtan`, and `equidistant`.  Empty for any other name (Kalibr's
/// `fov` and `none` are not supported).
inline std::optional<DistortionModel> cameraModelFromKalibr(std::string_view distortion_model) {
  if (distortion_model == "radial-tangential" || distortion_model == "radtan") return DistortionModel::Radtan;
  if (distortion_model == "equidistant") return DistortionModel::Equidistant;
  return std::nullopt;
}

/// Meaning of the four coefficients of a model, for messages and written files.
inline const char* distortionCoefficientNames(DistortionModel m) {
  return m == DistortionModel::Equidistant ? "k1, k2, k3, k4" : "k1, k2, p1, p2";
}

struct CameraModel {
  DistortionModel model = DistortionModel::Radtan;
  int width = 808, height = 620;
  double fx = 400.0, fy = 400.0, cx = 404.0, cy = 310.0;
  std::array<double, 4> dist{0.0, 0.0, 0.0, 0.0};  ///< radtan: k1, k2, p1, p2; equidistant: k1..k4

  /// Normalized undistorted -> distorted normalized, with its 2x2 Jacobian when J is given.
  Eigen::Vector2d distortNormalized(const Eigen::Vector2d& n, Eigen::Matrix2d* J = nullptr) const {
    const double x = n.x(), y = n.y(), r2 = x * x + y * y;
    if (model == DistortionModel::Radtan) {
      const double k1 = dist[0], k2 = dist[1], p1 = dist[2], p2 = dist[3];
      const double radial = 1.0 + k1 * r2 + k2 * r2 * r2;
      if (J) {
        const double dr = 2.0 * (k1 + 2.0 * k2 * r2);  // ∂radial/∂x = x dr
        const double off = x * y * dr + 2.0 * p1 * x + 2.0 * p2 * y;
        *J << radial + x * x * dr + 2.0 * p1 * y + 6.0 * p2 * x, off,  //
            off, radial + y * y * dr + 6.0 * p1 * y + 2.0 * p2 * x;
      }
      return {x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
              y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y};
    }
    // Equidistant: d = s(r) n with s = θ_d / r.  Below r = 1e-8, s = 1 + O(r²) to double precision.
    const double r = std::sqrt(r2);
    if (r < 1e-8) {
      if (J) J->setIdentity();
      return n;
    }
    const double th = std::atan(r), t2 = th * th;
    const double poly = 1.0 + t2 * (dist[0] + t2 * (dist[1] + t2 * (dist[2] + t2 * dist[3])));
    const double thd = th * poly, s = thd / r;
    if (J) {
      // ∂d/∂n = s I + (ds/dr) n nᵀ / r,  ds/dr = (θ_d'(θ) / (1 + r²) - s) / r.
      const double dthd = 1.0 + t2 * (3.0 * dist[0] + t2 * (5.0 * dist[1] + t2 * (7.0 * dist[2] + t2 * 9.0 * dist[3])));
      const double ds_dr = (dthd / (1.0 + r2) - s) / r;
      *J = s * Eigen::Matrix2d::Identity() + (ds_dr / r) * n * n.transpose();
    }
    return s * n;
  }

  /// Normalized undistorted -> pixel.
  Eigen::Vector2d project(const Eigen::Vector2d& n) const {
    const Eigen::Vector2d d = distortNormalized(n);
    return {fx * d.x() + cx, fy * d.y() + cy};
  }

  /// Normalized undistorted -> pixel, with J = ∂pixel/∂n (2x2): what turns the normalized-plane
  /// measurement Jacobian ∂π/∂^C p_f (Eq. 7) into the Jacobian of a pixel residual.
  Eigen::Vector2d project(const Eigen::Vector2d& n, Eigen::Matrix2d& J) const {
    const Eigen::Vector2d d = distortNormalized(n, &J);
    J.row(0) *= fx;
    J.row(1) *= fy;
    return {fx * d.x() + cx, fy * d.y() + cy};
  }

  /// ∂pixel/∂n at the normalized point n.
  Eigen::Matrix2d projectionJacobian(const Eigen::Vector2d& n) const {
    Eigen::Matrix2d J;
    project(n, J);
    return J;
  }

  /// Largest normalized radius |n| up to which the distortion is invertible (the radial map keeps
  /// increasing); beyond it the image folds back, so a point there has no unique pixel.  Infinite
  /// when the distortion never folds (radtan with k1, k2 >= 0); for the equidistant model at most
  /// tan of the angle where θ_d stops increasing, θ < π/2.
  double foldRadius() const {
    constexpr double kInf = std::numeric_limits<double>::infinity();
    if (model == DistortionModel::Radtan) {
      // d/dr [r (1 + k1 r² + k2 r⁴)] = 1 + 3 k1 r² + 5 k2 r⁴: the smallest positive root, if any.
      const double a = 5.0 * dist[1], b = 3.0 * dist[0];  // a u² + b u + 1 = 0, u = r²
      double u = kInf;
      if (a == 0.0) {
        if (b < 0.0) u = -1.0 / b;
      } else {
        const double disc = b * b - 4.0 * a;
        if (disc >= 0.0) {
          const double sq = std::sqrt(disc);
          for (double root : {(-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a)})
            if (root > 0.0 && root < u) u = root;
        }
      }
      return std::sqrt(u);
    }
    // θ_d'(θ) = 1 + 3 k1 θ² + 5 k2 θ⁴ + 7 k3 θ⁶ + 9 k4 θ⁸: the first zero in (0, π/2), by scanning
    // and bisection (once per camera, not per point).
    const auto dthd = [this](double th) {
      const double t2 = th * th;
      return 1.0 + t2 * (3.0 * dist[0] + t2 * (5.0 * dist[1] + t2 * (7.0 * dist[2] + t2 * 9.0 * dist[3])));
    };
    constexpr double kHalfPi = 1.5707963267948966;
    constexpr int kSteps = 4096;
    for (int i = 1; i <= kSteps; ++i) {
      double hi = kHalfPi * i / kSteps;
      if (dthd(hi) > 0.0) continue;
      double lo = kHalfPi * (i - 1) / kSteps;
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        (dthd(mid) > 0.0 ? lo : hi) = mid;
      }
      return std::tan(lo);
    }
    return kInf;  // θ → π/2 is r → ∞
  }

  /// Pixel -> normalized undistorted.  False (n = the last iterate) when the iteration does not
  /// converge or the point lies beyond `r_fold` (pass foldRadius(), computed once, to reject pixels
  /// outside the invertible region), and for a fisheye pixel 90 degrees or more off the axis (no
  /// normalized point: it looks sideways or back).  Converged to |distort(n) - d| < 1e-14 (normalized), i.e. far
  /// below 1e-9 px for any focal length.
  bool undistort(const Eigen::Vector2d& px, Eigen::Vector2d& n,
                 double r_fold = std::numeric_limits<double>::infinity()) const {
    const Eigen::Vector2d d((px.x() - cx) / fx, (px.y() - cy) / fy);
    constexpr double kTol2 = 1e-28;
    if (model == DistortionModel::Equidistant) {
      // Radial only: solve θ_d(θ) = |d| for θ by Newton, then r = tan θ along d's direction.
      const double rd = d.norm();
      if (rd < 1e-14) {
        n = d;
        return true;
      }
      double th = std::min(rd, 1.5);
      bool ok = false;
      for (int it = 0; it < 50; ++it) {
        const double t2 = th * th;
        const double f = th * (1.0 + t2 * (dist[0] + t2 * (dist[1] + t2 * (dist[2] + t2 * dist[3])))) - rd;
        const double df =
            1.0 + t2 * (3.0 * dist[0] + t2 * (5.0 * dist[1] + t2 * (7.0 * dist[2] + t2 * 9.0 * dist[3])));
        if (!(df > 0.0)) break;
        const double step = f / df;
        th = std::clamp(th - step, 0.0, 1.5707963267948966);
        if (std::abs(step) < 1e-15 * std::max(1.0, th)) {
          ok = true;
          break;
        }
      }
      n = d * (std::tan(th) / rd);
      ok = ok && th < 1.5707963267948966 && std::isfinite(n.x()) && std::isfinite(n.y());
      return ok && n.norm() < r_fold && (distortNormalized(n) - d).squaredNorm() < 1e-24;
    }
    // Radial-tangential: a few fixed-point steps from d, then Newton with the analytic Jacobian.
    n = d;
    for (int i = 0; i < 4; ++i) n -= distortNormalized(n) - d;
    if (!n.allFinite()) n = d;
    for (int it = 0; it < 40; ++it) {
      Eigen::Matrix2d J;
      const Eigen::Vector2d e = distortNormalized(n, &J) - d;
      if (e.squaredNorm() < kTol2) return n.norm() < r_fold;
      const double det = J.determinant();
      if (!(det > 1e-9)) return false;
      n -= J.inverse() * e;
      if (!n.allFinite()) return false;
    }
    return false;
  }

  /// Pixel -> normalized undistorted (the iterate even when it did not converge, which does not
  /// happen inside the image of a sane calibration).
  Eigen::Vector2d undistort(const Eigen::Vector2d& px) const {
    Eigen::Vector2d n;
    undistort(px, n);
    return n;
  }

  /// Intrinsics of the same camera after resizing the image by `s` (e.g. 0.5).  The distortion
  /// acts on normalized coordinates and does not change.
  CameraModel scaled(double s) const {
    CameraModel c = *this;
    c.width = static_cast<int>(width * s + 0.5);
    c.height = static_cast<int>(height * s + 0.5);
    c.fx *= s;
    c.fy *= s;
    // Pixel centres: a pixel-centre convention keeps (cx + 0.5) * s - 0.5.
    c.cx = (cx + 0.5) * s - 0.5;
    c.cy = (cy + 0.5) * s - 0.5;
    return c;
  }

  bool inImage(const Eigen::Vector2d& px, double border = 0.0) const {
    return px.x() >= border && px.y() >= border && px.x() <= width - 1 - border &&
           px.y() <= height - 1 - border;
  }
};

}  // namespace dvio
