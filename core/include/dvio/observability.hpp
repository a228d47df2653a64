// The unobservable directions of the filter and the observability-constrained Jacobian.
//
// Without a sensor of absolute heading or position, a rotation of the whole world about gravity
// (global yaw) and a translation of the whole world change no measurement: these four directions
// of the error state must stay unobservable, or the filter gains information it does not have
// (the EKF inconsistency of VINS; Huang, Mourikis & Roumeliotis 2010).  With `filter.fej: true`
// the kernel's transition Φ maps them exactly from one first estimate to the next
// (core/src/propagator.cpp), so every update must annihilate them at the first estimates.
//
// A plugin does that in one of two ways (docs/plugin-guide.md, "First estimates"):
//  - it evaluates its Jacobians at the first estimates (fejR(), fej(), ...): the DVL and pressure
//    models, whose Jacobians do not depend on how well the first estimates agree with each other;
//  - or it evaluates them at the current estimate and projects them with constrainToUnobservable():
//    the smallest change of H (Frobenius norm) that annihilates the directions at the first
//    estimates (the observability-constrained EKF, Hesch, Kottas, Bowman & Roumeliotis 2014).
//    The camera does this: the first estimates of two clones one frame apart differ from their
//    current relative pose by up to half the baseline in slow VIO, and Jacobians there lose the
//    parallax the update is made of.
#pragma once

#include <Eigen/Core>
#include <Eigen/QR>
#include <vector>

#include "dvio/linearization.hpp"
#include "dvio/math.hpp"
#include "dvio/state.hpp"

namespace dvio {

/// The unobservable directions for the variables `vars`, in their column order (Σ size x 4):
/// column 0 global yaw about e_z (gravity is −g e_z in G), columns 1-3 the translations along
/// x, y, z, at the first estimates.  With the errors R = R̂ Exp(δθ) and p = p̂ + δp, a rotation by
/// α about e_z moves the IMU by [Rᵀ e_z; −⌊p⌋ e_z; −⌊v⌋ e_z; 0; 0] α and a clone by
/// [Rᵀ e_z; −⌊p⌋ e_z] α; a translation t moves every position by t.  Every other variable
/// (biases, extrinsics, time offsets, the plugins' calibration) is fixed to a body and has zero rows.
inline Eigen::MatrixXd unobservableDirections(const State& s, const std::vector<VariableConstPtr>& vars) {
  int cols = 0;
  for (const VariableConstPtr& v : vars) cols += v->size();
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(cols, 4);
  const Vec3 ez = Vec3::UnitZ();
  int c = 0;
  for (const VariableConstPtr& v : vars) {
    if (v == s.imu.q) {
      N.block<3, 1>(c, 0) = s.imu.q->fejR().transpose() * ez;
    } else if (v == s.imu.p) {
      N.block<3, 1>(c, 0) = -skew(s.imu.p->fej()) * ez;
      N.block<3, 3>(c, 1).setIdentity();
    } else if (v == s.imu.v) {
      N.block<3, 1>(c, 0) = -skew(s.imu.v->fej()) * ez;
    } else {
      for (const auto& [t, clone] : s.clones()) {
        if (clone != v) continue;
        N.block<3, 1>(c, 0) = clone->fejR_ItoG().transpose() * ez;
        N.block<3, 1>(c + 3, 0) = -skew(clone->fejP()) * ez;
        N.block<3, 3>(c + 3, 1).setIdentity();
        break;
      }
    }
    c += v->size();
  }
  return N;
}

/// H ← H (I − Q Qᵀ) with Q an orthonormal basis of the columns of N: the closest H (Frobenius norm)
/// with H N = 0 (OC-EKF).  The residual is unchanged.  Does nothing when N is zero.
inline void constrainToUnobservable(Eigen::Ref<Eigen::MatrixXd> H, const Eigen::Ref<const Eigen::MatrixXd>& N) {
  if (H.cols() != N.rows()) throw Error("constrainToUnobservable: H and N disagree in their columns");
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(N);
  const Eigen::Index rank = qr.rank();
  if (rank == 0) return;
  const Eigen::MatrixXd Q = Eigen::MatrixXd(qr.householderQ()).leftCols(rank);
  H.noalias() -= (H * Q) * Q.transpose();
}

/// The same for a bound linearization, at the first estimates of its variables in `s`.
inline void constrainToUnobservable(Linearization& lin, const State& s) {
  constrainToUnobservable(lin.mutableH(), unobservableDirections(s, lin.variables()));
}

}  // namespace dvio
