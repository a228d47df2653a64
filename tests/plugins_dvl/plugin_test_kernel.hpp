// Test scaffolding shared by tests/plugins_dvl, plugins_pressure and plugins_init: loads a built
// plugin library the way the host does (Boost.DLL alias + ABI stamp) and runs it against a small
// in-test implementation of the dvio::Kernel interface.  The test kernel does a real EKF update
// (Joseph form, optional chi-square gate) on its own State, so a plugin's calibration path can be
// exercised with a known vehicle trajectory before, and independently of, the real kernel.
#pragma once

#include <string>
#include <vector>

#include <boost/dll/shared_library.hpp>
#include <Eigen/Dense>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>

#include "dvio/kernel.hpp"
#include "dvio/plugin.hpp"

namespace dvio::test {

/// A plugin instance with its library; the library is declared first so it outlives the object.
struct LoadedPlugin {
  boost::dll::shared_library lib;
  std::unique_ptr<Plugin> plugin;
};

inline LoadedPlugin loadPlugin(const std::string& name) {
  LoadedPlugin lp;
  const std::string path = std::string(DVIO_BUILD_PLUGIN_DIR) + "/dvio_" + name + ".so";
  lp.lib.load(path);
  if (!lp.lib.has("dvio_plugin_abi") || !lp.lib.has("dvio_plugin_create"))
    throw std::runtime_error(path + ": not a dvio plugin");
  if (lp.lib.get_alias<int()>("dvio_plugin_abi")() != DVIO_SDK_ABI_MAJOR) throw std::runtime_error("ABI mismatch");
  lp.plugin.reset(lp.lib.get_alias<Plugin*()>("dvio_plugin_create")());
  return lp;
}

/// Declared defaults, then the overrides (marked as given by the user).  The key prefix is the
/// estimator's: "plugins.<instance>", or "init" for the initializer's section.
inline Params makeParams(const Plugin& p, const std::string& instance, const std::map<std::string, ParamValue>& over) {
  ParamSchema schema;
  p.declare(schema);
  Params params(instance, instance == "init" ? std::string("init") : "plugins." + instance);
  for (const auto& s : schema.specs())
    if (s.default_value) params.set(s.name, *s.default_value, false);
  for (const auto& [k, v] : over) {
    if (!schema.find(k)) throw std::runtime_error("test sets undeclared parameter " + k);
    params.set(k, v, true);
  }
  return params;
}

class CapturingLogger final : public Logger {
 public:
  void log(LogLevel level, const std::string& who, const std::string& msg) override {
    lines.push_back({level, who + ": " + msg});
  }
  LogLevel level() const override { return LogLevel::Debug; }
  bool contains(const std::string& s) const {
    for (const auto& l : lines)
      if (l.second.find(s) != std::string::npos) return true;
    return false;
  }
  std::vector<std::pair<LogLevel, std::string>> lines;
};

class TestKernel final : public Kernel {
 public:
  TestKernel() { state_.mutableCovariance() = Eigen::MatrixXd::Identity(15, 15) * 1e-12; }

  // ---- read access
  const State& state() const override { return state_; }
  const DatasetMeta& meta() const override { return meta_; }
  const InitialState* initialState() const override { return init_ ? &*init_ : nullptr; }
  double gravity() const override { return meta_.gravity; }
  Logger& logger() override { return logger_; }
  ImuReading imuAt(double t) const override {
    if (!imu_fn) return ImuReading{t, Vec3::Zero(), Vec3::Zero()};
    return imu_fn(t);
  }

  // ---- configuration services
  void subscribe(Plugin&, const std::string& type) override { subscriptions.push_back(type); }
  void registerReader(const MeasurementReader& r) override { readers.push_back(r); }

  // ---- state services
  void registerVariable(const VariablePtr& v, const Eigen::MatrixXd& P0) override {
    Eigen::MatrixXd cross = Eigen::MatrixXd::Zero(state_.dim() + v->size(), v->size());
    cross.bottomRows(v->size()) = P0;
    state_.addVariable(v, cross);
    state_.insertCalibration(v);
    registered.push_back(v->name());
  }
  UpdateResult update(const std::vector<VariablePtr>& vars, const Eigen::MatrixXd& H, const Eigen::VectorXd& r,
                      const Eigen::MatrixXd& R, const UpdateOptions& options) override {
    last_vars = vars;
    last_H = H;
    last_r = r;
    last_R = R;
    ++updates;
    const int n = state_.dim();
    Eigen::MatrixXd Hf = Eigen::MatrixXd::Zero(H.rows(), n);
    int c = 0;
    for (const auto& v : vars) {
      if (v->index() < 0) throw std::runtime_error("update with a variable not in the state: " + v->name());
      Hf.middleCols(v->index(), v->size()) = H.middleCols(c, v->size());
      c += v->size();
    }
    if (c != H.cols()) throw std::runtime_error("H has the wrong number of columns");
    Eigen::MatrixXd& P = state_.mutableCovariance();
    const Eigen::MatrixXd S = Hf * P * Hf.transpose() + R;
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(S);
    UpdateResult res;
    res.chi2 = r.dot(ldlt.solve(r));
    res.threshold = gate_threshold_per_dof * static_cast<double>(r.size());
    if (options.gate && gate && res.chi2 > res.threshold) return res;
    const Eigen::MatrixXd K = P * Hf.transpose() * ldlt.solve(Eigen::MatrixXd::Identity(r.size(), r.size()));
    state_.boxplus(K * r);
    for (const auto& var : state_.variables()) var->resetFirstEstimate();  // no FEJ here
    const Eigen::MatrixXd IKH = Eigen::MatrixXd::Identity(n, n) - K * Hf;
    P = IKH * P * IKH.transpose() + K * R * K.transpose();
    res.accepted = true;
    return res;
  }
  PoseVarPtr cloneCurrent() override { return nullptr; }
  void marginalize(const VariablePtr& v) override { state_.removeVariable(v); }
  ClonePolicy* clonePolicy() override { return nullptr; }
  const std::vector<FeatureRefiner*>& featureRefiners() const override { return refiners_; }
  void report(const std::string& who, const std::string& key, double value) override {
    reports[who + "." + key] = value;
  }

  // ---- test controls
  State& mutableState() { return state_; }
  DatasetMeta& mutableMeta() { return meta_; }
  void setInitialState(const InitialState& s) { init_ = s; }
  /// Holds the IMU part of the state at a known value with a tiny covariance, uncorrelated with the
  /// rest (the vehicle trajectory is known; only calibration variables are being estimated).
  void setImuState(double t, const Quat& q, const Vec3& p, const Vec3& v, const Vec3& bg, const Vec3& ba,
                   double sigma = 1e-6) {
    state_.time = t;
    state_.imu.q->setQuat(q);
    state_.imu.p->setValue(p);
    state_.imu.v->setValue(v);
    state_.imu.bg->setValue(bg);
    state_.imu.ba->setValue(ba);
    Eigen::MatrixXd& P = state_.mutableCovariance();
    P.topRows(15).setZero();
    P.leftCols(15).setZero();
    P.topLeftCorner(15, 15) = Eigen::MatrixXd::Identity(15, 15) * sigma * sigma;
  }

  std::function<ImuReading(double)> imu_fn;
  std::vector<std::string> subscriptions, registered;
  std::vector<MeasurementReader> readers;
  std::map<std::string, double> reports;
  std::vector<VariablePtr> last_vars;
  Eigen::MatrixXd last_H, last_R;
  Eigen::VectorXd last_r;
  int updates = 0;
  bool gate = false;
  double gate_threshold_per_dof = 9.0;
  CapturingLogger logger_;

 private:
  State state_;
  DatasetMeta meta_;
  std::optional<InitialState> init_;
  std::vector<FeatureRefiner*> refiners_;
};

}  // namespace dvio::test
