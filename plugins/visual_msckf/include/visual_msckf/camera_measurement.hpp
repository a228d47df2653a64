// Camera measurement model of the visual MSCKF update (paper §III.E, Eq. 7-8) and its Jacobians.
//
//   ^C p_f = ^C_I R  ^I_G R (^G p_f - ^G p_I) + ^C p_I                      (Eq. 8)
//   z      = π(^C p_f) = [x/z, y/z]                                        (Eq. 7)
//
// dvio stores the camera extrinsic as imu_T_cam (R_CtoI = ^I_C R, p_CinI = ^I p_C; conventions.md),
// so Eq. 8 reads ^C p_f = R_CtoIᵀ (R_ItoGᵀ (p_f - p_I) - p_CinI).  Every Jacobian below is for the
// dvio error convention R = R̂ Exp(δθ) (right error, body frame) on both the clone orientation R_ItoG
// and the extrinsic rotation R_CtoI, and additive errors on positions.
//
// With a lens model (dvio/camera_model.hpp) the measurement is the pixel, z_px = h(π(^C p_f)), and
// its Jacobians are ∂h/∂n (CameraModel::project) times the normalized-plane ones: the pixel noise is
// then the same everywhere in the image, which it is not on the normalized plane of a fisheye.
#pragma once

#include <Eigen/Core>

#include "dvio/camera_model.hpp"
#include "dvio/math.hpp"

namespace dvio::visual {

using Vec2 = Eigen::Vector2d;
using Mat23 = Eigen::Matrix<double, 2, 3>;
using Mat26 = Eigen::Matrix<double, 2, 6>;

/// A cloned IMU pose in G (paper Eq. 3).
struct ClonePose {
  Mat3 R_ItoG = Mat3::Identity();
  Vec3 p_IinG = Vec3::Zero();
};

/// Camera-IMU extrinsic: the camera frame in the IMU frame (imu_T_cam).
struct CameraExtrinsic {
  Mat3 R_CtoI = Mat3::Identity();
  Vec3 p_CinI = Vec3::Zero();
};

/// Camera pose in G for a clone (used by triangulation): R_CtoG = R_ItoG R_CtoI, p_C = p_I + R_ItoG p_CinI.
struct CameraPose {
  Mat3 R_CtoG = Mat3::Identity();
  Vec3 p_CinG = Vec3::Zero();
};

CameraPose cameraPose(const ClonePose& clone, const CameraExtrinsic& ext);

/// Eq. 8: the feature in the camera frame of a clone.
Vec3 pointInCamera(const ClonePose& clone, const CameraExtrinsic& ext, const Vec3& p_G);

/// Result of Eq. 7-8 with the Jacobians of z (normalized coordinates) with respect to
///  - the clone error [δθ, δp] (2x6),
///  - the feature position ^G p_f (2x3),
///  - the extrinsic error [δφ, δp_CinI] with R_CtoI = R̂_CtoI Exp(δφ) (2x6).
struct ProjectionJacobians {
  Vec2 z = Vec2::Zero();
  Vec3 p_C = Vec3::Zero();
  Mat26 H_clone = Mat26::Zero();
  Mat23 H_feature = Mat23::Zero();
  Mat26 H_extrinsic = Mat26::Zero();
};

/// Fills `out`; false when the point is not in front of the camera (depth <= min_depth), in which
/// case the perspective projection has no useful linearization.
bool projectWithJacobians(const ClonePose& clone, const CameraExtrinsic& ext, const Vec3& p_G,
                          ProjectionJacobians& out, double min_depth = 1e-6);

/// The same through the lens model: on return `out.z` is the pixel camera.project(π(^C p_f)) and
/// every Jacobian is of that pixel.  False also when π(^C p_f) lies beyond `r_fold` (pass
/// camera.foldRadius(), computed once), where the lens model has no unique inverse.
bool projectPixelWithJacobians(const ClonePose& clone, const CameraExtrinsic& ext, const CameraModel& camera,
                               const Vec3& p_G, ProjectionJacobians& out, double r_fold, double min_depth = 1e-6);

/// Jacobian of the perspective projection π at a camera-frame point (Eq. 7).
inline Mat23 projectionJacobian(const Vec3& p_C) {
  const double iz = 1.0 / p_C.z();
  Mat23 J;
  J << iz, 0.0, -p_C.x() * iz * iz,  //
      0.0, iz, -p_C.y() * iz * iz;
  return J;
}

}  // namespace dvio::visual
