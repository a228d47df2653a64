// Filter state (paper Eq. 1-3): the IMU state, the clone window and plugin-registered variables,
// with one error-state covariance.  Plugins read it; only the kernel changes its structure
// (Kernel::cloneCurrent, Kernel::marginalize, Kernel::registerVariable) or its values (updates).
#pragma once

#include <Eigen/Core>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "dvio/variable.hpp"

namespace dvio {

/// IMU state x_IMU = [q_ItoG, ^G p_I, ^G v_I, b_g, b_a] (Eq. 2); error order θ, p, v, bg, ba.
struct ImuState {
  std::shared_ptr<RotationVar> q = std::make_shared<RotationVar>("imu.q");
  std::shared_ptr<Vec3Var> p = std::make_shared<Vec3Var>("imu.p");
  std::shared_ptr<Vec3Var> v = std::make_shared<Vec3Var>("imu.v");
  std::shared_ptr<Vec3Var> bg = std::make_shared<Vec3Var>("imu.bg");
  std::shared_ptr<Vec3Var> ba = std::make_shared<Vec3Var>("imu.ba");

  Mat3 R_ItoG() const { return q->R(); }
};

class State {
 public:
  static constexpr int kImuDim = 15;

  State() {
    order_ = {imu.q, imu.p, imu.v, imu.bg, imu.ba};
    reindex();
    P_ = Eigen::MatrixXd::Zero(kImuDim, kImuDim);
  }

  double time = 0.0;  ///< time the mean and covariance refer to (IMU clock)
  ImuState imu;

  const Eigen::MatrixXd& covariance() const { return P_; }
  Eigen::MatrixXd& mutableCovariance() { return P_; }  // kernel use
  int dim() const { return static_cast<int>(P_.rows()); }

  /// Clones keyed by their timestamp, oldest first.
  const std::map<double, PoseVarPtr>& clones() const { return clones_; }
  PoseVarPtr clone(double t) const {
    auto it = clones_.find(t);
    return it == clones_.end() ? nullptr : it->second;
  }

  /// Variables registered by plugins (calibration: extrinsics, scale, time offset, ...).
  const std::map<std::string, VariablePtr>& calibration() const { return calib_; }
  VariablePtr calibrationVar(const std::string& name) const {
    auto it = calib_.find(name);
    return it == calib_.end() ? nullptr : it->second;
  }

  /// All variables in covariance order.
  const std::vector<VariablePtr>& variables() const { return order_; }

  /// Joint covariance of `vars`, in the given order.
  Eigen::MatrixXd marginalCovariance(const std::vector<VariablePtr>& vars) const {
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

  // ---- structural changes: kernel only ----
  void addVariable(const VariablePtr& v, const Eigen::MatrixXd& cross_and_self) {
    // cross_and_self: (dim+size) x size block [P_old,new; P_new,new] for the new variable.
    const int n = dim(), m = v->size();
    Eigen::MatrixXd P(n + m, n + m);
    P.topLeftCorner(n, n) = P_;
    P.topRightCorner(n, m) = cross_and_self.topRows(n);
    P.bottomLeftCorner(m, n) = cross_and_self.topRows(n).transpose();
    P.bottomRightCorner(m, m) = cross_and_self.bottomRows(m);
    P_.swap(P);
    order_.push_back(v);
    v->setIndex(n);
  }
  void insertClone(const PoseVarPtr& c) { clones_[c->time()] = c; }
  void insertCalibration(const VariablePtr& v) { calib_[v->name()] = v; }

  void removeVariable(const VariablePtr& v) {
    const int i = v->index(), m = v->size(), n = dim();
    if (i < 0) return;
    Eigen::MatrixXd P(n - m, n - m);
    const int tail = n - i - m;
    P.topLeftCorner(i, i) = P_.topLeftCorner(i, i);
    P.topRightCorner(i, tail) = P_.topRightCorner(i, tail);
    P.bottomLeftCorner(tail, i) = P_.bottomLeftCorner(tail, i);
    P.bottomRightCorner(tail, tail) = P_.bottomRightCorner(tail, tail);
    P_.swap(P);
    for (auto it = order_.begin(); it != order_.end(); ++it)
      if (*it == v) {
        order_.erase(it);
        break;
      }
    v->setIndex(-1);
    for (auto it = clones_.begin(); it != clones_.end(); ++it)
      if (it->second == v) {
        clones_.erase(it);
        break;
      }
    for (auto it = calib_.begin(); it != calib_.end(); ++it)
      if (it->second == v) {
        calib_.erase(it);
        break;
      }
    reindex();
  }

  /// x ← x ⊞ dx over every variable.
  void boxplus(const Eigen::VectorXd& dx) {
    for (const auto& v : order_) v->boxplus(dx.segment(v->index(), v->size()));
  }

 private:
  void reindex() {
    int i = 0;
    for (const auto& v : order_) {
      v->setIndex(i);
      i += v->size();
    }
  }

  Eigen::MatrixXd P_;
  std::vector<VariablePtr> order_;
  std::map<double, PoseVarPtr> clones_;
  std::map<std::string, VariablePtr> calib_;
};

}  // namespace dvio
