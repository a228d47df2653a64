// The visual plugin's tests run against the production filter core (dvio::testing::TestKernel)
// with the IMU replaced by a linear stand-in: the test sets the IMU state, or moves it by the true
// increment plus a random-walk error with the matching covariance, so that the visual update alone
// decides what happens to the errors.  The update, cloning and marginalization are production.
#pragma once

#include <Eigen/Core>
#include <map>
#include <string>

#include "dvio/math.hpp"
#include "plugin_test_util.hpp"

namespace dvio::visual::testing {

using dvio::test::TestKernel;

/// Sets the IMU pose, velocity and an IMU covariance block uncorrelated with the clones.
inline void setImu(TestKernel& k, double t, const Quat& q, const Vec3& p, const Vec3& v,
                   const Eigen::Matrix<double, 15, 15>& P) {
  State& s = k.mutableState();
  s.time = t;
  s.imu.q->setQuat(dvio::kernelAccessForTests(), q);  // value and first estimate, as after a propagation
  s.imu.p->setValue(dvio::kernelAccessForTests(), p);
  s.imu.v->setValue(dvio::kernelAccessForTests(), v);
  Eigen::MatrixXd& C = s.mutableCovariance(dvio::kernelAccessForTests());
  C.topRows(15).setZero();
  C.leftCols(15).setZero();
  C.topLeftCorner(15, 15) = P;
}

/// One stand-in propagation step: the estimate moves by the true increment (ΔR in the body frame,
/// Δp in G) and picks up the noise (w_θ, w_p); the covariance follows δθ' = ΔRᵀ δθ + w_θ,
/// δp' = δp + w_p.
inline void propagate(TestKernel& k, double t, const Mat3& dR, const Vec3& dp, const Vec3& w_theta, const Vec3& w_p,
                      double q_theta, double q_p, const Vec3& v) {
  State& s = k.mutableState();
  s.time = t;
  s.imu.q->setQuat(dvio::kernelAccessForTests(), Quat(s.imu.q->R() * dR * expSO3(-w_theta)));
  s.imu.p->setValue(dvio::kernelAccessForTests(), s.imu.p->value() + dp - w_p);
  s.imu.v->setValue(dvio::kernelAccessForTests(), v);
  Eigen::MatrixXd& P = s.mutableCovariance(dvio::kernelAccessForTests());
  const Mat3 Phi = dR.transpose();
  P.topRows(3) = (Phi * P.topRows(3)).eval();
  P.leftCols(3) = (P.leftCols(3) * Phi.transpose()).eval();
  P.block<3, 3>(0, 0) += Mat3::Identity() * q_theta;
  P.block<3, 3>(3, 3) += Mat3::Identity() * q_p;
}

/// Parameters of `plugin` at their declared defaults, with `overrides`.
inline Params defaultParams(const Plugin& plugin, const std::string& instance,
                            const std::map<std::string, ParamValue>& overrides = {}) {
  return dvio::test::makeParams(plugin, instance, overrides);
}

}  // namespace dvio::visual::testing
