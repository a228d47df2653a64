// Filter state (paper Eq. 1-3): the IMU state, the clone window and plugin-registered variables,
// with one error-state covariance.  Plugins read it; only the kernel changes its structure
// (Kernel::cloneCurrent, Kernel::marginalize, Kernel::registerVariable) or its values (updates).
// Const-correct (SDK ABI 5): through a `const State&` (Kernel::state()) every variable is a
// pointer to const, and the structural changes and the writable covariance take the kernel's
// passkey (KernelAccess, variable.hpp).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "dvio/variable.hpp"

namespace dvio {

/// IMU state x_IMU = [q_ItoG, ^G p_I, ^G v_I, b_g, b_a] (Eq. 2); error order θ, p, v, bg, ba.
/// Read-only through a `const State&` (KernelOwned): `s.imu.q->R()` reads, `s.imu.q->setQuat(...)`
/// does not compile.
struct ImuState {
  KernelOwned<RotationVar> q{std::make_shared<RotationVar>("imu.q")};
  KernelOwned<Vec3Var> p{std::make_shared<Vec3Var>("imu.p")};
  KernelOwned<Vec3Var> v{std::make_shared<Vec3Var>("imu.v")};
  KernelOwned<Vec3Var> bg{std::make_shared<Vec3Var>("imu.bg")};
  KernelOwned<Vec3Var> ba{std::make_shared<Vec3Var>("imu.ba")};

  Mat3 R_ItoG() const { return q->R(); }
};

class State {
 public:
  static constexpr int kImuDim = 15;

  State() {
    const KernelAccess key;
    for (const VariablePtr& v : {VariablePtr(imu.q.mutablePtr(key)), VariablePtr(imu.p.mutablePtr(key)),
                                 VariablePtr(imu.v.mutablePtr(key)), VariablePtr(imu.bg.mutablePtr(key)),
                                 VariablePtr(imu.ba.mutablePtr(key))}) {
      order_.push_back(v);
      order_view_.push_back(v);
    }
    reindex();
    P_ = Eigen::MatrixXd::Zero(kImuDim, kImuDim);
  }

  double time = 0.0;  ///< time the mean and covariance refer to (IMU clock)
  ImuState imu;

  const Eigen::MatrixXd& covariance() const { return P_; }
  Eigen::MatrixXd& mutableCovariance(const KernelAccess&) { return P_; }
  int dim() const { return static_cast<int>(P_.rows()); }

  /// Clones keyed by their timestamp, oldest first.
  const std::map<double, PoseVarConstPtr>& clones() const { return clone_view_; }
  PoseVarConstPtr clone(double t) const {
    auto it = clone_view_.find(t);
    return it == clone_view_.end() ? nullptr : it->second;
  }

  /// Variables registered by plugins (calibration: extrinsics, scale, time offset, ...).
  const std::map<std::string, VariableConstPtr>& calibration() const { return calib_view_; }
  VariableConstPtr calibrationVar(const std::string& name) const {
    auto it = calib_view_.find(name);
    return it == calib_view_.end() ? nullptr : it->second;
  }

  /// All variables in covariance order.
  const std::vector<VariableConstPtr>& variables() const { return order_view_; }

  /// Joint covariance of `vars`, in the given order.
  Eigen::MatrixXd marginalCovariance(const std::vector<VariableConstPtr>& vars) const {
    int n = 0;
    for (const auto& v : vars) n += v->size();
    Eigen::MatrixXd S(n, n);
    int r = 0;
    for (const auto& a : vars) {
      int c = 0;
      for (const auto& b : vars) {
        S.block(r, c, a->size(), b->size()) = P_.block(a->index(), b->index(), a->size(), b->size());
        c += b->size();
      }
      r += a->size();
    }
    return S;
  }

  // ---- the kernel's side (KernelAccess): writable variables and structural changes
  /// The state's own (writable) handle of `v`, nullptr when `v` is not in the state.
  VariablePtr mutableVariable(const KernelAccess&, const Variable& v) const {
    for (const auto& w : order_)
      if (w.get() == &v) return w;
    return nullptr;
  }
  const std::vector<VariablePtr>& mutableVariables(const KernelAccess&) const { return order_; }
  const std::map<double, PoseVarPtr>& mutableClones(const KernelAccess&) const { return clones_; }

  void addVariable(const KernelAccess& key, const VariablePtr& v, const Eigen::MatrixXd& cross_and_self) {
    // cross_and_self: (dim+size) x size block [P_old,new; P_new,new] for the new variable.
    const int n = dim(), m = v->size();
    Eigen::MatrixXd P(n + m, n + m);
    P.topLeftCorner(n, n) = P_;
    P.topRightCorner(n, m) = cross_and_self.topRows(n);
    P.bottomLeftCorner(m, n) = cross_and_self.topRows(n).transpose();
    P.bottomRightCorner(m, m) = cross_and_self.bottomRows(m);
    P_.swap(P);
    order_.push_back(v);
    order_view_.push_back(v);
    v->setIndex(key, n);
  }
  void insertClone(const KernelAccess&, const PoseVarPtr& c) {
    clones_[c->time()] = c;
    clone_view_[c->time()] = c;
  }
  void insertCalibration(const KernelAccess&, const VariablePtr& v) {
    calib_[v->name()] = v;
    calib_view_[v->name()] = v;
  }

  /// Removes `v` (found by identity) and its covariance rows and columns.
  void removeVariable(const KernelAccess& key, const Variable& var) {
    const VariablePtr v = mutableVariable(key, var);
    if (!v) return;
    const int i = v->index(), m = v->size(), n = dim();
    if (i < 0) return;
    Eigen::MatrixXd P(n - m, n - m);
    const int tail = n - i - m;
    P.topLeftCorner(i, i) = P_.topLeftCorner(i, i);
    P.topRightCorner(i, tail) = P_.topRightCorner(i, tail);
    P.bottomLeftCorner(tail, i) = P_.bottomLeftCorner(tail, i);
    P.bottomRightCorner(tail, tail) = P_.bottomRightCorner(tail, tail);
    P_.swap(P);
    const auto pos = std::find(order_.begin(), order_.end(), v) - order_.begin();
    order_.erase(order_.begin() + pos);
    order_view_.erase(order_view_.begin() + pos);
    v->setIndex(key, -1);
    for (auto it = clones_.begin(); it != clones_.end(); ++it)
      if (it->second == v) {
        clone_view_.erase(it->first);
        clones_.erase(it);
        break;
      }
    for (auto it = calib_.begin(); it != calib_.end(); ++it)
      if (it->second == v) {
        calib_view_.erase(it->first);
        calib_.erase(it);
        break;
      }
    reindex();
  }

  /// x ← x ⊞ dx over every variable.
  void boxplus(const KernelAccess& key, const Eigen::VectorXd& dx) {
    for (const auto& v : order_) v->boxplus(key, dx.segment(v->index(), v->size()));
  }

 private:
  void reindex() {
    const KernelAccess key;
    int i = 0;
    for (const auto& v : order_) {
      v->setIndex(key, i);
      i += v->size();
    }
  }

  Eigen::MatrixXd P_;
  // The kernel's writable handles, and the read-only views a const State hands out (the same
  // variables, the same order).
  std::vector<VariablePtr> order_;
  std::vector<VariableConstPtr> order_view_;
  std::map<double, PoseVarPtr> clones_;
  std::map<double, PoseVarConstPtr> clone_view_;
  std::map<std::string, VariablePtr> calib_;
  std::map<std::string, VariableConstPtr> calib_view_;
};

}  // namespace dvio
