// The SDK camera models (dvio/camera_model.hpp): projection against OpenCV's independent
// implementations (cv::projectPoints for radial-tangential, cv::fisheye::projectPoints for Kalibr's
// equidistant), undistortion round trips over every pixel of the image to 1e-9 px, the Jacobians
// against central differences to 1e-6 relative, the fold radius, and the name mappings.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <random>
#include <vector>

#include "dvio/camera_model.hpp"

namespace {

using dvio::CameraModel;
using dvio::DistortionModel;
using Eigen::Matrix2d;
using Eigen::Vector2d;

CameraModel radtanCamera() {
  CameraModel c;  // 808 x 620, the simulator's camera, with a barrel lens
  c.model = DistortionModel::Radtan;
  c.fx = 402.5;
  c.fy = 398.0;
  c.cx = 401.3;
  c.cy = 312.7;
  c.dist = {-0.21, 0.04, 8e-4, -5e-4};
  return c;
}

/// A dome-port fisheye of the kind Kalibr calibrates as `equidistant` (coefficients of the order of
/// TUM-VI's), 808 x 620 at f = 400: about 146 degrees across the diagonal (the corners 73 degrees
/// off the axis; normalized coordinates end at 90).
CameraModel equidistantCamera() {
  CameraModel c;
  c.model = DistortionModel::Equidistant;
  c.fx = 400.0;
  c.fy = 401.5;
  c.cx = 403.2;
  c.cy = 309.1;
  c.dist = {0.0035, 0.0007, -0.0021, 0.0002};
  return c;
}

std::vector<CameraModel> cameras() { return {radtanCamera(), equidistantCamera()}; }

TEST(CameraModel, ProjectionMatchesOpenCv) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (const CameraModel& c : cameras()) {
    std::vector<cv::Point3d> pts;
    for (int i = 0; i < 200; ++i) pts.emplace_back(U(rng), U(rng), 1.0 + 0.2 * U(rng) + 0.3);
    const cv::Matx33d K(c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0);
    const cv::Vec4d D(c.dist[0], c.dist[1], c.dist[2], c.dist[3]);
    std::vector<cv::Point2d> ref;
    if (c.model == DistortionModel::Radtan)
      cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D, ref);
    else
      cv::fisheye::projectPoints(pts, ref, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D);
    for (size_t i = 0; i < pts.size(); ++i) {
      const Vector2d px = c.project(Vector2d(pts[i].x / pts[i].z, pts[i].y / pts[i].z));
      EXPECT_NEAR(px.x(), ref[i].x, 1e-9) << toString(c.model) << " point " << i;
      EXPECT_NEAR(px.y(), ref[i].y, 1e-9) << toString(c.model) << " point " << i;
    }
  }
}

TEST(CameraModel, EquidistantWithoutCoefficientsIsTheEquidistantProjection) {
  // θ_d = θ: the pixel radius is f·θ, the angle off the axis (the formula of ../shared/spec/NOTES.md with k = 0).
  CameraModel c = equidistantCamera();
  c.dist = {0.0, 0.0, 0.0, 0.0};
  c.fy = c.fx;
  for (double deg : {1.0, 20.0, 45.0, 70.0, 85.0}) {
    const double th = deg * M_PI / 180.0;
    const Vector2d n = std::tan(th) * Vector2d(0.6, 0.8);
    const Vector2d px = c.project(n);
    EXPECT_NEAR((px - Vector2d(c.cx, c.cy)).norm(), c.fx * th, 1e-9) << deg;
  }
}

TEST(CameraModel, UndistortRoundTripOverEveryPixel) {
  for (const CameraModel& c : cameras()) {
    const double r_fold = c.foldRadius();
    double worst = 0.0;
    long failed = 0;
    for (int v = 0; v < c.height; ++v) {
      for (int u = 0; u < c.width; ++u) {
        const Vector2d px(u, v);
        Vector2d n;
        if (!c.undistort(px, n, r_fold)) {
          ++failed;
          continue;
        }
        worst = std::max(worst, (c.project(n) - px).norm());
      }
    }
    EXPECT_EQ(failed, 0) << toString(c.model) << ": pixels without a ray";
    EXPECT_LT(worst, 1e-9) << toString(c.model);
    std::printf("%s: worst pixel round trip over %d x %d pixels: %.3g px\n", toString(c.model), c.width, c.height,
                worst);
    // The sub-pixel corners too (what KLT reports).
    for (const Vector2d& px : {Vector2d(-0.49, -0.49), Vector2d(c.width - 0.51, c.height - 0.51)})
      EXPECT_LT((c.project(c.undistort(px)) - px).norm(), 1e-9) << toString(c.model);
  }
}

TEST(CameraModel, ProjectThenUndistortReturnsTheNormalizedPoint) {
  std::mt19937_64 rng(11);
  for (const CameraModel& c : cameras()) {
    std::uniform_real_distribution<double> U(0.0, 1.0);
    int checked = 0;
    for (int i = 0; i < 2000; ++i) {
      // A random pixel's ray, moved a little, so the point is anywhere in the field of view.
      const Vector2d n0 = c.undistort(Vector2d(U(rng) * (c.width - 1), U(rng) * (c.height - 1)));
      const Vector2d n = n0 * (0.97 + 0.03 * U(rng));
      const Vector2d px = c.project(n);
      Vector2d back;
      ASSERT_TRUE(c.undistort(px, back, c.foldRadius())) << toString(c.model);
      EXPECT_LT((back - n).norm(), 1e-11 * std::max(1.0, n.norm())) << toString(c.model);
      ++checked;
    }
    EXPECT_EQ(checked, 2000);
  }
}

/// ∂pixel/∂n by central differences.
Matrix2d numericJacobian(const CameraModel& c, const Vector2d& n) {
  Matrix2d J;
  const double h = 1e-6 * std::max(1.0, n.norm());
  for (int k = 0; k < 2; ++k) {
    Vector2d d = Vector2d::Zero();
    d(k) = h;
    J.col(k) = (c.project(n + d) - c.project(n - d)) / (2.0 * h);
  }
  return J;
}

TEST(CameraModel, PixelJacobianMatchesNumericDifferences) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (const CameraModel& c : cameras()) {
    double worst = 0.0;
    for (int i = 0; i < 3000; ++i) {
      const Vector2d n = c.undistort(Vector2d(U(rng) * (c.width - 1), U(rng) * (c.height - 1)));
      Matrix2d J;
      const Vector2d px = c.project(n, J);
      EXPECT_LT((px - c.project(n)).norm(), 1e-12);
      const Matrix2d Jn = numericJacobian(c, n);
      worst = std::max(worst, (J - Jn).norm() / Jn.norm());
      EXPECT_LT((c.projectionJacobian(n) - J).norm(), 1e-12 * J.norm());
    }
    EXPECT_LT(worst, 1e-6) << toString(c.model);
    std::printf("%s: worst relative pixel-Jacobian error vs central differences: %.3g\n", toString(c.model), worst);
    // At and near the principal point (the equidistant model's r -> 0 branch).
    for (const Vector2d& n : {Vector2d(0.0, 0.0), Vector2d(3e-9, -2e-9), Vector2d(1e-5, 2e-5)}) {
      const Matrix2d J = c.projectionJacobian(n);
      const Matrix2d Jn = numericJacobian(c, n);
      EXPECT_LT((J - Jn).norm() / Jn.norm(), 1e-6) << toString(c.model) << " at " << n.transpose();
    }
  }
}

TEST(CameraModel, NoDistortionIsThePinhole) {
  for (DistortionModel m : {DistortionModel::Radtan, DistortionModel::Equidistant}) {
    CameraModel c;
    c.model = m;
    const Vector2d n(0.01, -0.02);  // the equidistant model is the pinhole only to first order
    const Matrix2d J = c.projectionJacobian(Vector2d::Zero());
    EXPECT_NEAR(J(0, 0), c.fx, 1e-12);
    EXPECT_NEAR(J(1, 1), c.fy, 1e-12);
    EXPECT_NEAR(J(0, 1), 0.0, 1e-12);
    const Vector2d px = c.project(n);
    const double tol = m == DistortionModel::Radtan ? 1e-12 : 0.1;
    EXPECT_NEAR(px.x(), c.fx * n.x() + c.cx, tol);
    EXPECT_NEAR(px.y(), c.fy * n.y() + c.cy, tol);
  }
}

TEST(CameraModel, FoldRadiusIsWhereTheRadialMapStopsIncreasing) {
  // Radtan: r (1 + k1 r² + k2 r⁴) folds where 1 + 3 k1 r² + 5 k2 r⁴ = 0;
  // with k2 = 0 it folds at r² = -1 / (3 k1).
  CameraModel c = radtanCamera();
  c.dist = {-0.2, 0.0, 0.0, 0.0};
  EXPECT_NEAR(c.foldRadius(), std::sqrt(1.0 / 0.6), 1e-12);
  c.dist = {0.1, 0.01, 0.0, 0.0};
  EXPECT_TRUE(std::isinf(c.foldRadius()));
  // Equidistant: θ_d' = 1 + 3 k1 θ² = 0 at θ² = -1 / (3 k1), radius tan θ.
  CameraModel e = equidistantCamera();
  e.dist = {-0.5, 0.0, 0.0, 0.0};
  EXPECT_NEAR(e.foldRadius(), std::tan(std::sqrt(1.0 / 1.5)), 1e-9);
  e.dist = {0.0, 0.0, 0.0, 0.0};
  EXPECT_TRUE(std::isinf(e.foldRadius()));
  // A pixel beyond the fold has no ray.
  const double thd_max = std::sqrt(1.0 / 1.5) * (1.0 - 0.5 / 1.5);
  e.dist = {-0.5, 0.0, 0.0, 0.0};
  Vector2d n;
  EXPECT_FALSE(e.undistort(Vector2d(e.cx + e.fx * thd_max * 1.01, e.cy), n, e.foldRadius()));
  EXPECT_TRUE(e.undistort(Vector2d(e.cx + e.fx * thd_max * 0.99, e.cy), n, e.foldRadius()));
}

TEST(CameraModel, ScaledKeepsTheDistortionOnTheNormalizedPlane) {
  for (const CameraModel& c : cameras()) {
    const CameraModel h = c.scaled(0.5);
    EXPECT_EQ(h.model, c.model);
    const Vector2d n(0.3, -0.2);
    // Pixel centres: (u + 0.5) * s - 0.5.
    const Vector2d expected = (c.project(n) + Vector2d(0.5, 0.5)) * 0.5 - Vector2d(0.5, 0.5);
    EXPECT_LT((h.project(n) - expected).norm(), 1e-12);
  }
}

TEST(CameraModel, Names) {
  EXPECT_EQ(dvio::cameraModelFromName("pinhole-radtan"), DistortionModel::Radtan);
  EXPECT_EQ(dvio::cameraModelFromName("pinhole-equidistant"), DistortionModel::Equidistant);
  EXPECT_FALSE(dvio::cameraModelFromName("equidistant"));
  EXPECT_FALSE(dvio::cameraModelFromName("pinhole"));
  EXPECT_STREQ(toString(DistortionModel::Equidistant), "pinhole-equidistant");
  EXPECT_EQ(dvio::cameraModelFromName(toString(DistortionModel::Radtan)), DistortionModel::Radtan);
  // Kalibr's distortion_model names (camchain.yaml, EuRoC sensor.yaml).
  EXPECT_EQ(dvio::cameraModelFromKalibr("radial-tangential"), DistortionModel::Radtan);
  EXPECT_EQ(dvio::cameraModelFromKalibr("radtan"), DistortionModel::Radtan);
  EXPECT_EQ(dvio::cameraModelFromKalibr("equidistant"), DistortionModel::Equidistant);
  EXPECT_FALSE(dvio::cameraModelFromKalibr("fov"));
  EXPECT_FALSE(dvio::cameraModelFromKalibr("none"));
  EXPECT_FALSE(dvio::cameraModelFromKalibr("Equidistant"));
}

}  // namespace
