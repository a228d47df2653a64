// SDK test tools: a Kernel for driving one plugin in a test without a dataset or a run.  It *is*
// the production filter core (core/src/filter_core.cpp: the same EKF update, chi-square gate,
// first estimates, cloning and marginalization as `dvio run`), with a known IMU state instead of an
// initializer, so a plugin test exercises what a run does: when the production gate would reject a
// measurement, the test sees the rejection.  Link the test with dvio::core.
//
//   dvio::testing::LoadedPlugin dvl = dvio::testing::loadPlugin(dir + "/dvio_dvl_velocity.so");
//   dvio::testing::TestKernel k;
//   k.setImuState(0.0, q, p, v, bg, ba);
//   k.configure(*dvl.plugin, "dvl_velocity", {{"sigma", std::vector<double>{0.02, 0.02, 0.02}}});  // + bind()
//   k.deliver(*dvl.plugin, measurement);            // propagates to processingTime(m), then onMeasurement
//   EXPECT_TRUE(k.lastResult().accepted);
#pragma once

#include <boost/dll/shared_library.hpp>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dvio/kernel.hpp"
#include "dvio/params.hpp"
#include "dvio/error.hpp"
#include "dvio/plugin.hpp"
#include "dvio/testing/numeric_jacobian.hpp"
#include "dvio/visibility.hpp"

namespace dvio::testing {

/// A plugin instance with its library; the library is declared first so that it outlives the object.
struct LoadedPlugin {
  boost::dll::shared_library lib;
  std::unique_ptr<Plugin> plugin;
};

/// Loads a plugin library as the host does: the ABI stamp first (a mismatch throws), then the factory.
DVIO_VISIBLE LoadedPlugin loadPlugin(const std::string& path);

/// The parameters of `plugin` as instance `instance`: its declared defaults, then `overrides` as if
/// given in the config (an undeclared key is an error).  The key prefix is the estimator's:
/// "plugins.<instance>", or "init" for the initializer's section.
inline Params makeParams(const Plugin& plugin, const std::string& instance,
                         const std::map<std::string, ParamValue>& overrides = {}) {
  ParamSchema schema;
  plugin.declare(schema);
  Params params(instance, instance == "init" ? std::string("init") : "plugins." + instance);
  for (const auto& s : schema.specs())
    if (s.default_value) params.set(s.name, *s.default_value, false);
  for (const auto& [k, v] : overrides) {
    if (!schema.find(k)) throw Error("test sets the undeclared parameter '" + k + "' of " + instance);
    params.set(k, v, true);
  }
  return params;
}

/// A log that keeps every line (level Debug), for tests of a plugin's messages.
class DVIO_VISIBLE CapturingLogger final : public Logger {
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

/// What the last Kernel::update call received and returned.
struct RecordedUpdate {
  std::string who;
  std::vector<VariableConstPtr> variables;
  Eigen::MatrixXd H, R;
  Eigen::VectorXd r;
  UpdateResult result;
};

class DVIO_VISIBLE TestKernel final : public Kernel {
 public:
  struct Options {
    ImuNoise noise;                  ///< IMU noise densities for propagation (default: meta's defaults)
    double gravity = 9.80733;
    double chi2_percentile = 0.95;   ///< filter.chi2_percentile
    double chi2_multiplier = 1.0;    ///< filter.chi2_multiplier
    bool fej = true;                 ///< filter.fej
  };
  TestKernel();
  explicit TestKernel(const Options& options);
  ~TestKernel() override;
  TestKernel(const TestKernel&) = delete;
  TestKernel& operator=(const TestKernel&) = delete;

  // ---- Kernel
  const State& state() const override;
  const DatasetMeta& meta() const override { return meta_; }
  const InitialState* initialState() const override { return init_ ? &*init_ : nullptr; }
  double gravity() const override;
  Logger& logger() override { return logger_; }
  ImuReading imuAt(double t) const override;
  void subscribe(Plugin& who, const std::string& type) override;
  void registerReader(const MeasurementReader& reader) override { readers.push_back(reader); }
  void registerVariable(const VariablePtr& v, const Eigen::MatrixXd& P0) override;
  void registerCalibration(const Plugin& who, const CalibrationKey& key, const VariablePtr& v,
                           const Eigen::MatrixXd& P0) override;
  std::shared_ptr<const CalibrationSlot> bindCalibrationSlot(const Plugin& who, const CalibrationKey& key,
                                                            const CalibrationUse& use) override;
  UpdateResult update(const Linearization& lin, const UpdateOptions& options) override;
  PoseVarConstPtr offerFrame(const FrameSummary& frame, int max_clones) override;
  int shrinkWindow(const std::function<void(const MarginalizationPlan&, const PoseVar&)>& update) override;
  PoseVarConstPtr cloneCurrent() override;
  void marginalize(const VariableConstPtr& v) override;
  ClonePolicy* clonePolicy() override { return clone_policy_; }
  const std::vector<FeatureRefiner*>& featureRefiners() const override { return refiners_; }
  void report(const std::string& who, const std::string& key, double value) override {
    reports[who + "." + key] = value;
  }
  void setupNote(const Plugin& who, const std::string& line) override;
  void summaryWarning(const Plugin& who, const std::string& message) override;
  void resetPrior(const VariableConstPtr& v, const Eigen::VectorXd& value, const Eigen::MatrixXd& P0) override;

  // ---- driving a plugin
  /// declare() → Params (declared defaults, then `overrides` as if given in the config) → configure()
  /// → bind(): the life cycle of one plugin.
  void configure(Plugin& plugin, const std::string& instance,
                 const std::map<std::string, ParamValue>& overrides = {});
  /// configure() without bind(), for several plugins: configure each, then bind() each, as a run does.
  void configureOnly(Plugin& plugin, const std::string& instance,
                     const std::map<std::string, ParamValue>& overrides = {});
  void bind(Plugin& plugin) { plugin.bind(*this); }
  /// The variable estimating `key` (nullptr: none) and its owner, for a test's checks.
  VariableConstPtr calibration(const CalibrationKey& key) const;
  std::string calibrationOwner(const CalibrationKey& key) const;
  /// Propagates to plugin.processingTime(m) when that is ahead of the state, then onMeasurement.
  void deliver(Plugin& plugin, const Measurement& m);

  // ---- the state
  /// The IMU state at time t with covariance sigma² I (uncorrelated with the rest).
  void setImuState(double t, const Quat& q, const Vec3& p, const Vec3& v, const Vec3& bg, const Vec3& ba,
                   double sigma = 1e-6);
  /// IMU samples for propagation and imuAt (time-sorted; kept by the kernel).
  void setImu(std::vector<ImuSample> samples);
  /// imuAt from a function (an analytic motion) instead of samples; propagation still needs samples.
  void setImuFunction(std::function<ImuReading(double)> f) { imu_fn_ = std::move(f); }
  /// Propagates the state to t with the IMU samples (production propagator).
  void propagateTo(double t);
  /// The production state, writable (tests that place clones or move the estimate) with the
  /// kernel's passkey for its mutators, kernelAccessForTests().
  State& mutableState();
  /// Sets the value (and first estimate) of a state variable, in valueVector()'s form.
  void setValue(const VariableConstPtr& v, const Eigen::VectorXd& value);
  DatasetMeta& mutableMeta() { return meta_; }
  void setInitialState(const InitialState& s) { init_ = s; }
  void setClonePolicy(ClonePolicy* p) { clone_policy_ = p; }
  void addRefiner(FeatureRefiner* r) { refiners_.push_back(r); }

  /// Record-only: update() records the linearization and returns "not accepted" without changing
  /// the state (checkPluginJacobian evaluates a plugin's residual at perturbed states this way).
  void setRecordOnly(bool on) { record_only_ = on; }

  // ---- what the plugin did
  const RecordedUpdate& lastUpdate() const { return last_; }
  int updates = 0;
  std::vector<std::string> subscriptions, registered;
  std::vector<MeasurementReader> readers;
  std::map<std::string, double> reports;
  std::vector<std::string> setup_notes, summary_warnings;  ///< "<instance>: ..." as the plugin said them
  /// Called with each variable marginalized (before it leaves the state).
  std::function<void(const VariableConstPtr&)> on_marginalize;
  CapturingLogger logger_;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  DatasetMeta meta_;
  std::optional<InitialState> init_;
  ClonePolicy* clone_policy_ = nullptr;
  std::vector<FeatureRefiner*> refiners_;
  RecordedUpdate last_;
  std::function<ImuReading(double)> imu_fn_;
  bool record_only_ = false;
};

/// The Jacobian a plugin hands the kernel for measurement `m` at the kernel's current state,
/// against central differences of its residual (h = z − r) with each bound variable perturbed
/// through its own boxplus.  The plugin's onMeasurement is called at the unchanged state time, in
/// record-only mode (the state is not updated), 2n + 1 times.
inline JacobianComparison checkPluginJacobian(TestKernel& k, Plugin& plugin, const Measurement& m, double h = 1e-6) {
  k.setRecordOnly(true);
  const int before = k.updates;
  plugin.onMeasurement(m, k);
  if (k.updates == before) {
    k.setRecordOnly(false);
    throw Error("checkPluginJacobian: the plugin made no update for this measurement");
  }
  Linearization lin(static_cast<int>(k.lastUpdate().r.size()));
  for (size_t i = 0, c = 0; i < k.lastUpdate().variables.size(); ++i) {
    const VariableConstPtr& v = k.lastUpdate().variables[i];
    lin.add(v, k.lastUpdate().H.middleCols(static_cast<Eigen::Index>(c), v->size()));
    c += static_cast<size_t>(v->size());
  }
  const JacobianComparison out = compareJacobian(
      lin,
      [&]() -> Eigen::VectorXd {
        plugin.onMeasurement(m, k);
        return -k.lastUpdate().r;  // h = z − r: ∂h/∂x = −∂r/∂x
      },
      h);
  k.setRecordOnly(false);
  return out;
}

}  // namespace dvio::testing
