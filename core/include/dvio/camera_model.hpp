// Pinhole camera with radial-tangential (plumb-bob) distortion, as in OpenCV and Kalibr.
// Normalized coordinates are x/z, y/z of a point in the camera frame (paper Eq. 7).
#pragma once

#include <Eigen/Core>
#include <array>

namespace dvio {

struct PinholeRadtan {
  int width = 808, height = 620;
  double fx = 400.0, fy = 400.0, cx = 404.0, cy = 310.0;
  std::array<double, 4> dist{0.0, 0.0, 0.0, 0.0};  ///< k1, k2, p1, p2

  /// Normalized undistorted -> distorted normalized.
  Eigen::Vector2d distortNormalized(const Eigen::Vector2d& n) const {
    const double x = n.x(), y = n.y(), r2 = x * x + y * y;
    const double k1 = dist[0], k2 = dist[1], p1 = dist[2], p2 = dist[3];
    const double radial = 1.0 + k1 * r2 + k2 * r2 * r2;
    return {x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y};
  }

  /// Normalized undistorted -> pixel.
  Eigen::Vector2d project(const Eigen::Vector2d& n) const {
    const Eigen::Vector2d d = distortNormalized(n);
    return {fx * d.x() + cx, fy * d.y() + cy};
  }

  /// Pixel -> normalized undistorted (fixed-point iteration; converges for moderate distortion).
  Eigen::Vector2d undistort(const Eigen::Vector2d& px) const {
    const Eigen::Vector2d d((px.x() - cx) / fx, (px.y() - cy) / fy);
    Eigen::Vector2d n = d;
    for (int i = 0; i < 20; ++i) {
      const Eigen::Vector2d err = distortNormalized(n) - d;
      n -= err;
      if (err.squaredNorm() < 1e-24) break;
    }
    return n;
  }

  /// Intrinsics of the same camera after resizing the image by `s` (e.g. 0.5).
  PinholeRadtan scaled(double s) const {
    PinholeRadtan c = *this;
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
