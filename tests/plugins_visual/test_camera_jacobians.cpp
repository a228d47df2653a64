// Eq. 7-8 Jacobians against central differences, for the dvio error convention R = R̂ Exp(δθ).
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "visual_msckf/camera_measurement.hpp"

using namespace dvio;
using namespace dvio::visual;

namespace {

struct Geometry {
  ClonePose clone;
  CameraExtrinsic ext;
  Vec3 p_G;
};

Geometry randomSetup(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Geometry s;
  s.clone.R_ItoG = expSO3(Vec3(n(rng), n(rng), n(rng)));
  s.clone.p_IinG = Vec3(n(rng), n(rng), n(rng));
  s.ext.R_CtoI = expSO3(0.3 * Vec3(n(rng), n(rng), n(rng)));
  s.ext.p_CinI = 0.1 * Vec3(n(rng), n(rng), n(rng));
  // A point 1-3 m in front of the camera, off axis.
  const CameraPose c = cameraPose(s.clone, s.ext);
  std::uniform_real_distribution<double> u(-0.5, 0.5), d(1.0, 3.0);
  const double z = d(rng);
  s.p_G = c.R_CtoG * Vec3(u(rng) * z, u(rng) * z, z) + c.p_CinG;
  return s;
}

Vec2 project(const ClonePose& c, const CameraExtrinsic& e, const Vec3& p) {
  const Vec3 pc = pointInCamera(c, e, p);
  return pc.head<2>() / pc.z();
}

/// Central differences of a measurement function h(clone, ext, p_G) with respect to the clone error
/// [δθ, δp], the feature position and the extrinsic error [δφ, δp_CinI] (R = R̂ Exp(δθ)).
template <class H>
void numericJacobians(const H& h_of, const Geometry& s, Mat26& num_clone, Mat23& num_f, Mat26& num_ext) {
  const double h = 1e-6;
  for (int i = 0; i < 3; ++i) {
    const Vec3 e = Vec3::Unit(i) * h;
    ClonePose a = s.clone, b = s.clone;
    a.R_ItoG = s.clone.R_ItoG * expSO3(e);
    b.R_ItoG = s.clone.R_ItoG * expSO3(-e);
    num_clone.col(i) = (h_of(a, s.ext, s.p_G) - h_of(b, s.ext, s.p_G)) / (2 * h);
    a = s.clone;
    b = s.clone;
    a.p_IinG += e;
    b.p_IinG -= e;
    num_clone.col(3 + i) = (h_of(a, s.ext, s.p_G) - h_of(b, s.ext, s.p_G)) / (2 * h);
    num_f.col(i) = (h_of(s.clone, s.ext, s.p_G + e) - h_of(s.clone, s.ext, s.p_G - e)) / (2 * h);
    CameraExtrinsic ea = s.ext, eb = s.ext;
    ea.R_CtoI = s.ext.R_CtoI * expSO3(e);
    eb.R_CtoI = s.ext.R_CtoI * expSO3(-e);
    num_ext.col(i) = (h_of(s.clone, ea, s.p_G) - h_of(s.clone, eb, s.p_G)) / (2 * h);
    ea = s.ext;
    eb = s.ext;
    ea.p_CinI += e;
    eb.p_CinI -= e;
    num_ext.col(3 + i) = (h_of(s.clone, ea, s.p_G) - h_of(s.clone, eb, s.p_G)) / (2 * h);
  }
}

}  // namespace

TEST(CameraJacobians, MatchCentralDifferences) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    const Geometry s = randomSetup(rng);
    ProjectionJacobians J;
    ASSERT_TRUE(projectWithJacobians(s.clone, s.ext, s.p_G, J));
    EXPECT_NEAR((J.z - project(s.clone, s.ext, s.p_G)).norm(), 0.0, 1e-14);

    Mat26 num_clone, num_ext;
    Mat23 num_f;
    numericJacobians(project, s, num_clone, num_f, num_ext);
    const double scale = 1.0 + J.H_clone.cwiseAbs().maxCoeff();
    EXPECT_LT((num_clone - J.H_clone).cwiseAbs().maxCoeff(), 1e-7 * scale) << "trial " << trial;
    EXPECT_LT((num_f - J.H_feature).cwiseAbs().maxCoeff(), 1e-7 * scale) << "trial " << trial;
    EXPECT_LT((num_ext - J.H_extrinsic).cwiseAbs().maxCoeff(), 1e-7 * scale) << "trial " << trial;
  }
}

TEST(CameraJacobians, FeatureJacobianIsMinusPositionJacobian) {
  // Moving the clone by δp is the same as moving the feature by -δp (Eq. 8 depends on p_f - p_I).
  std::mt19937 rng(11);
  const Geometry s = randomSetup(rng);
  ProjectionJacobians J;
  ASSERT_TRUE(projectWithJacobians(s.clone, s.ext, s.p_G, J));
  EXPECT_LT((J.H_feature + J.H_clone.rightCols<3>()).norm(), 1e-12);
}

TEST(CameraJacobians, PointBehindCameraIsRejected) {
  ClonePose c;
  CameraExtrinsic e;
  ProjectionJacobians J;
  EXPECT_FALSE(projectWithJacobians(c, e, Vec3(0.1, 0.2, -1.0), J));
  EXPECT_FALSE(projectWithJacobians(c, e, Vec3(0.1, 0.2, 0.0), J));
  EXPECT_TRUE(projectWithJacobians(c, e, Vec3(0.1, 0.2, 1.0), J));
  EXPECT_NEAR(J.z.x(), 0.1, 1e-15);
  EXPECT_NEAR(J.z.y(), 0.2, 1e-15);
}

TEST(CameraJacobians, ExtrinsicConventionMatchesImuTCam) {
  // imu_T_cam holds R_CtoI and the camera origin in I: a point at the camera origin plus 2 m along
  // the camera's optical axis projects to the principal point.
  ClonePose c;
  c.R_ItoG = rotationFromRpy(0.1, -0.2, 0.7);
  c.p_IinG = Vec3(1, 2, 3);
  CameraExtrinsic e;
  e.R_CtoI = rotationFromRpy(0.0, 0.0, 1.5707963267948966);
  e.p_CinI = Vec3(0.2, -0.1, 0.05);
  const Vec3 p_G = c.p_IinG + c.R_ItoG * (e.p_CinI + e.R_CtoI * Vec3(0, 0, 2.0));
  const Vec3 pc = pointInCamera(c, e, p_G);
  EXPECT_NEAR((pc - Vec3(0, 0, 2.0)).norm(), 0.0, 1e-12);
}

namespace {

/// The lens models the plugin supports (camera.model), with distortion strong enough to matter.
std::vector<CameraModel> lensModels() {
  CameraModel radtan;
  radtan.dist = {-0.21, 0.04, 8e-4, -5e-4};
  CameraModel fisheye;
  fisheye.model = DistortionModel::Equidistant;
  fisheye.fx = fisheye.fy = 400.0;
  fisheye.dist = {0.0035, 0.0007, -0.0021, 0.0002};
  return {radtan, fisheye};
}

}  // namespace

TEST(CameraJacobians, PixelJacobiansMatchCentralDifferencesForEachLensModel) {
  // The measurement through the lens, h(π(^C p_f)), against central differences of the pixel, to
  // 1e-6 relative (issue 13's criterion for the camera models).
  for (const CameraModel& cam : lensModels()) {
    std::mt19937 rng(5);
    const auto pixel = [&cam](const ClonePose& c, const CameraExtrinsic& e, const Vec3& p) {
      return cam.project(project(c, e, p));
    };
    for (int trial = 0; trial < 50; ++trial) {
      const Geometry s = randomSetup(rng);
      ProjectionJacobians J;
      ASSERT_TRUE(projectPixelWithJacobians(s.clone, s.ext, cam, s.p_G, J, cam.foldRadius()));
      EXPECT_LT((J.z - pixel(s.clone, s.ext, s.p_G)).norm(), 1e-10);
      Mat26 num_clone, num_ext;
      Mat23 num_f;
      numericJacobians(pixel, s, num_clone, num_f, num_ext);
      EXPECT_LT((num_clone - J.H_clone).norm(), 1e-6 * J.H_clone.norm()) << toString(cam.model) << " " << trial;
      EXPECT_LT((num_f - J.H_feature).norm(), 1e-6 * J.H_feature.norm()) << toString(cam.model) << " " << trial;
      EXPECT_LT((num_ext - J.H_extrinsic).norm(), 1e-6 * J.H_extrinsic.norm()) << toString(cam.model) << " " << trial;
    }
  }
}

TEST(CameraJacobians, PixelProjectionRejectsPointsBeyondTheFold) {
  CameraModel cam;
  cam.dist = {-0.2, 0.0, 0.0, 0.0};  // folds at |n| = sqrt(1 / 0.6) = 1.29
  ClonePose c;
  CameraExtrinsic e;
  ProjectionJacobians J;
  EXPECT_TRUE(projectPixelWithJacobians(c, e, cam, Vec3(1.2, 0.0, 1.0), J, cam.foldRadius()));
  EXPECT_FALSE(projectPixelWithJacobians(c, e, cam, Vec3(1.4, 0.0, 1.0), J, cam.foldRadius()));
  EXPECT_FALSE(projectPixelWithJacobians(c, e, cam, Vec3(0.1, 0.0, -1.0), J, cam.foldRadius()));
}

// First-estimate Jacobians (filter.fej): with clone and feature at one linearization point the
// projection Jacobians annihilate the unobservable directions of [clone; feature]: global yaw
// [Rᵀ e_z; −⌊p⌋ e_z; −⌊p_f⌋ e_z] and the translations [0; I; I].  The nullspace projection of H_f
// then leaves an H_x with H_x N_x = 0 (OpenVINS's FEJ; Li & Mourikis 2013).
TEST(CameraJacobians, AnnihilateGlobalYawAndTranslationAtOneLinearizationPoint) {
  std::mt19937 rng(13);
  const Vec3 ez = Vec3::UnitZ();
  for (int k = 0; k < 20; ++k) {
    const Geometry s = randomSetup(rng);
    ProjectionJacobians J;
    ASSERT_TRUE(projectWithJacobians(s.clone, s.ext, s.p_G, J));
    Eigen::Matrix<double, 6, 1> n_clone;
    n_clone << s.clone.R_ItoG.transpose() * ez, -skew(s.clone.p_IinG) * ez;
    const Vec2 yaw = J.H_clone * n_clone + J.H_feature * (-skew(s.p_G) * ez);
    EXPECT_LT(yaw.norm(), 1e-10 * J.H_clone.norm());
    const Mat23 trans = J.H_clone.rightCols<3>() + J.H_feature;
    EXPECT_LT(trans.norm(), 1e-12 * J.H_clone.norm());
  }
}
