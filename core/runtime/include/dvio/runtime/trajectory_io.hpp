// TUM trajectory files (`t x y z qx qy qz qw`, Hamilton, IMU pose in G) and the per-pose
// covariance file used for NEES.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "dvio/measurement.hpp"

namespace dvio {

/// Reads a TUM file; '#' lines are comments.  Errors name the file and line.
std::vector<StampedPose> readTum(const std::string& path);
void writeTum(const std::string& path, const std::vector<StampedPose>& poses);

/// Marginal pose covariance at one output time: position block (G frame, m^2) and orientation
/// block (error θ of R = R̂ Exp(θ), IMU frame, rad^2).
struct PoseCovariance {
  double t = 0.0;
  Eigen::Matrix3d P_pos = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d P_rot = Eigen::Matrix3d::Zero();
};

/// CSV: t,pxx,pxy,pxz,pyy,pyz,pzz,rxx,rxy,rxz,ryy,ryz,rzz (upper triangles).
std::vector<PoseCovariance> readCovarianceCsv(const std::string& path);
void writeCovarianceCsv(const std::string& path, const std::vector<PoseCovariance>& covs);

}  // namespace dvio
