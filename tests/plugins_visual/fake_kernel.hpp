// A small kernel for testing the visual plugin without the real one: it holds a dvio::State,
// does textbook EKF updates (Joseph form), stochastic cloning and marginalization, and lets the
// test set the IMU state directly in place of IMU propagation.
#pragma once

#include <Eigen/Cholesky>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "dvio/kernel.hpp"
#include "dvio/plugin.hpp"

namespace dvio::visual::testing {

class CaptureLogger final : public Logger {
 public:
  void log(LogLevel, const std::string& who, const std::string& msg) override { lines.push_back(who + ": " + msg); }
  LogLevel level() const override { return LogLevel::Debug; }
  std::vector<std::string> lines;
};

class FakeKernel final : public Kernel {
 public:
  FakeKernel() = default;

  // ---- test controls
  State& mutableState() { return state_; }
  DatasetMeta& mutableMeta() { return meta_; }
  void setClonePolicy(ClonePolicy* p) { policy_ = p; }
  void addRefiner(FeatureRefiner* r) { refiners_.push_back(r); }
  /// Called with each clone just before it is marginalized.
  std::function<void(const PoseVar&, const Eigen::Matrix<double, 6, 6>&)> on_marginalize;
  std::map<std::string, double> reports;
  std::vector<std::string> subscriptions;
  int updates = 0, update_rows = 0;

  /// Sets the IMU state (a stand-in for propagation): pose, velocity, and an IMU covariance block
  /// uncorrelated with the clones.
  void setImu(double t, const Quat& q, const Vec3& p, const Vec3& v, const Eigen::Matrix<double, 15, 15>& P) {
    state_.time = t;
    state_.imu.q->setQuat(q);
    state_.imu.p->setValue(p);
    state_.imu.v->setValue(v);
    Eigen::MatrixXd& C = state_.mutableCovariance();
    C.topRows(15).setZero();
    C.leftCols(15).setZero();
    C.topLeftCorner(15, 15) = P;
  }

  /// Stand-in for IMU propagation over one step: the estimate moves by the true increment (ΔR in
  /// the body frame, Δp in G) and picks up the noise (w_θ, w_p); the covariance follows the
  /// error dynamics δθ' = ΔRᵀ δθ + w_θ, δp' = δp + w_p.
  void propagate(double t, const Mat3& dR, const Vec3& dp, const Vec3& w_theta, const Vec3& w_p,
                 double q_theta, double q_p, const Vec3& v) {
    state_.time = t;
    state_.imu.q->setQuat(Quat(state_.imu.q->R() * dR * expSO3(-w_theta)));
    state_.imu.p->setValue(state_.imu.p->value() + dp - w_p);
    state_.imu.v->setValue(v);
    Eigen::MatrixXd& P = state_.mutableCovariance();
    const Mat3 Phi = dR.transpose();
    P.topRows(3) = (Phi * P.topRows(3)).eval();
    P.leftCols(3) = (P.leftCols(3) * Phi.transpose()).eval();
    P.block<3, 3>(0, 0) += Mat3::Identity() * q_theta;
    P.block<3, 3>(3, 3) += Mat3::Identity() * q_p;
  }

  // ---- Kernel
  const State& state() const override { return state_; }
  const DatasetMeta& meta() const override { return meta_; }
  const InitialState* initialState() const override { return nullptr; }
  double gravity() const override { return 9.80733; }
  Logger& logger() override { return log_; }
  ImuReading imuAt(double t) const override {
    ImuReading r;
    r.t = t;
    return r;
  }
  void subscribe(Plugin&, const std::string& type) override { subscriptions.push_back(type); }
  void registerReader(const MeasurementReader&) override {}
  void registerVariable(const VariablePtr& v, const Eigen::MatrixXd& P0) override {
    Eigen::MatrixXd cs = Eigen::MatrixXd::Zero(state_.dim() + v->size(), v->size());
    cs.bottomRows(v->size()) = P0;
    state_.addVariable(v, cs);
    state_.insertCalibration(v);
  }
  UpdateResult update(const std::vector<VariablePtr>& vars, const Eigen::MatrixXd& H, const Eigen::VectorXd& r,
                      const Eigen::MatrixXd& R, const UpdateOptions&) override {
    const int n = state_.dim();
    Eigen::MatrixXd Hf = Eigen::MatrixXd::Zero(H.rows(), n);
    int c = 0;
    for (const auto& v : vars) {
      Hf.middleCols(v->index(), v->size()) += H.middleCols(c, v->size());
      c += v->size();
    }
    const Eigen::MatrixXd& P = state_.covariance();
    const Eigen::MatrixXd PHt = P * Hf.transpose();
    const Eigen::MatrixXd S = Hf * PHt + R;
    const Eigen::MatrixXd K = S.ldlt().solve(PHt.transpose()).transpose();
    const Eigen::VectorXd dx = K * r;
    const Eigen::MatrixXd IKH = Eigen::MatrixXd::Identity(n, n) - K * Hf;
    Eigen::MatrixXd Pn = IKH * P * IKH.transpose() + K * R * K.transpose();
    Pn = 0.5 * (Pn + Pn.transpose());
    state_.mutableCovariance() = Pn;
    state_.boxplus(dx);
    for (const auto& var : state_.variables()) var->resetFirstEstimate();  // no FEJ here
    ++updates;
    update_rows += static_cast<int>(H.rows());
    UpdateResult res;
    res.accepted = true;
    res.chi2 = r.dot(S.ldlt().solve(r));
    return res;
  }
  PoseVarPtr cloneCurrent() override {
    auto c = std::make_shared<PoseVar>("clone", state_.time, state_.imu.q->quat(), state_.imu.p->value());
    const int n = state_.dim();
    Eigen::MatrixXd cs(n + 6, 6);
    cs.topRows(n) = state_.covariance().leftCols(6);  // IMU θ, p are the first six
    cs.bottomRows(6) = state_.covariance().topLeftCorner(6, 6);
    state_.addVariable(c, cs);
    state_.insertClone(c);
    return c;
  }
  void marginalize(const VariablePtr& v) override {
    if (auto pose = std::dynamic_pointer_cast<PoseVar>(v); pose && on_marginalize)
      on_marginalize(*pose, state_.covariance().block(v->index(), v->index(), 6, 6));
    state_.removeVariable(v);
  }
  ClonePolicy* clonePolicy() override { return policy_; }
  const std::vector<FeatureRefiner*>& featureRefiners() const override { return refiners_; }
  void report(const std::string& who, const std::string& key, double value) override {
    reports[who + "." + key] = value;
  }

 private:
  State state_;
  DatasetMeta meta_;
  CaptureLogger log_;
  ClonePolicy* policy_ = nullptr;
  std::vector<FeatureRefiner*> refiners_;
};

/// Parameters of `plugin` at their declared defaults, with `overrides`.
inline Params defaultParams(const Plugin& plugin, const std::string& instance,
                            const std::map<std::string, ParamValue>& overrides = {}) {
  ParamSchema schema;
  plugin.declare(schema);
  Params p(instance, "plugins." + instance);  // the estimator's key prefix
  for (const auto& s : schema.specs()) {
    auto it = overrides.find(s.name);
    if (it != overrides.end())
      p.set(s.name, it->second, true);
    else if (s.default_value)
      p.set(s.name, *s.default_value, false);
  }
  return p;
}

}  // namespace dvio::visual::testing
