#include "visual_msckf/camera_measurement.hpp"

namespace dvio::visual {

CameraPose cameraPose(const ClonePose& clone, const CameraExtrinsic& ext) {
  CameraPose c;
  c.R_CtoG = clone.R_ItoG * ext.R_CtoI;
  c.p_CinG = clone.p_IinG + clone.R_ItoG * ext.p_CinI;
  return c;
}

Vec3 pointInCamera(const ClonePose& clone, const CameraExtrinsic& ext, const Vec3& p_G) {
  return ext.R_CtoI.transpose() * (clone.R_ItoG.transpose() * (p_G - clone.p_IinG) - ext.p_CinI);
}

bool projectWithJacobians(const ClonePose& clone, const CameraExtrinsic& ext, const Vec3& p_G,
                          ProjectionJacobians& out, double min_depth) {
  // Feature in the clone's IMU frame, then in the camera frame (Eq. 8).
  const Vec3 p_I = clone.R_ItoG.transpose() * (p_G - clone.p_IinG);
  const Mat3 R_ItoC = ext.R_CtoI.transpose();
  out.p_C = R_ItoC * (p_I - ext.p_CinI);
  if (!(out.p_C.z() > min_depth)) return false;
  out.z = out.p_C.head<2>() / out.p_C.z();

  const Mat23 dz_dpc = projectionJacobian(out.p_C);
  // R_ItoGᵀ = Exp(-δθ) R̂ᵀ ≈ (I - ⌊δθ⌋) R̂ᵀ, so ∂p_I/∂δθ = ⌊p_I⌋ and ∂p_I/∂δp = -R̂ᵀ.
  const Mat3 R_GtoC = R_ItoC * clone.R_ItoG.transpose();
  out.H_clone.leftCols<3>() = dz_dpc * R_ItoC * skew(p_I);
  out.H_clone.rightCols<3>() = -dz_dpc * R_GtoC;
  out.H_feature = dz_dpc * R_GtoC;
  // Likewise R_CtoIᵀ ≈ (I - ⌊δφ⌋) R̂_CtoIᵀ gives ∂p_C/∂δφ = ⌊p_C⌋, and ∂p_C/∂p_CinI = -R̂_CtoIᵀ.
  out.H_extrinsic.leftCols<3>() = dz_dpc * skew(out.p_C);
  out.H_extrinsic.rightCols<3>() = -dz_dpc * R_ItoC;
  return true;
}

bool projectPixelWithJacobians(const ClonePose& clone, const CameraExtrinsic& ext, const CameraModel& camera,
                               const Vec3& p_G, ProjectionJacobians& out, double r_fold, double min_depth) {
  if (!projectWithJacobians(clone, ext, p_G, out, min_depth)) return false;
  if (!(out.z.norm() < r_fold)) return false;
  // Chain rule: ∂px/∂x = ∂px/∂n · ∂n/∂x, with n = π(^C p_f) (Eq. 7).
  Eigen::Matrix2d J;
  out.z = camera.project(out.z, J);
  out.H_clone = J * out.H_clone;
  out.H_feature = J * out.H_feature;
  out.H_extrinsic = J * out.H_extrinsic;
  return true;
}

}  // namespace dvio::visual
