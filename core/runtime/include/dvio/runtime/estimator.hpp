// The kernel: it implements the dvio::Kernel services plugins call, and runs a case from a run
// config on a source.  Its jobs, one file each in core/src:
//   estimator.cpp       opening a source, binding the plugins' subscriptions, the Kernel services
//   plugin_host.cpp     loading the plugins, their life cycle, the one exception boundary
//   stream_merger.cpp   the one merge of the streams (one time rule, initialization and loop)
//   estimator_imu.cpp   the run's IMU noise, bias and range figures and where each came from
//   initialization.cpp  the initializer's phase, up to the initial state
//   run_loop.cpp        the event loop: propagation, dispatch, dropouts, the pose output
//   logger.cpp          the stderr logger
#pragma once

#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "dvio/gap_detector.hpp"
#include "dvio/kernel.hpp"
#include "dvio/plugin.hpp"
#include "dvio/runtime/config.hpp"
#include "dvio/runtime/filter_core.hpp"
#include "dvio/runtime/imu_guard.hpp"
#include "dvio/runtime/plugin_host.hpp"
#include "dvio/runtime/pose_output.hpp"
#include "dvio/runtime/source.hpp"
#include "dvio/runtime/stream_merger.hpp"
#include "dvio/runtime/trajectory_io.hpp"

namespace dvio {

/// Logger to stderr: "[   12.34 s] instance: message".
class StderrLogger final : public Logger {
 public:
  explicit StderrLogger(LogLevel level = LogLevel::Info) : level_(level) {}
  void log(LogLevel level, const std::string& who, const std::string& msg) override;
  LogLevel level() const override { return level_; }
  void setLevel(LogLevel l) { level_ = l; }
  void setClock(const double* t) { clock_ = t; }
  /// Messages logged so far (for tests and the run summary).
  const std::vector<std::string>& history() const { return history_; }

 private:
  LogLevel level_;
  const double* clock_ = nullptr;
  std::vector<std::string> history_;
};

LogLevel parseLogLevel(const std::string& s);

struct StreamStats {
  long received = 0, processed = 0, dropped_late = 0, before_init = 0, gaps = 0;
};

struct RunSummary {
  bool ok = true;
  double fail_time = 0.0;
  std::string failure;  ///< reason when !ok
  std::string init_method;
  double init_time = 0.0, end_time = 0.0;
  double wall_seconds = 0.0;
  /// Every pose and its covariance, unless the estimator was told not to keep them
  /// (setKeepTrajectory(false): a pose sink streams them out and memory stays flat).
  std::vector<StampedPose> trajectory;
  std::vector<PoseCovariance> covariances;
  long poses = 0;  ///< poses recorded (kept or not)
  std::map<std::string, double> report;        ///< "<who>.<key>" -> value
  std::map<std::string, StreamStats> streams;  ///< "<instance>/<type>"
  std::map<std::string, UpdateStats> updates;
  /// How the run was set up: each IMU noise figure and where it came from, the initializer's streams.
  std::vector<std::string> setup;
  /// Findings that make the run "ok, with warnings" besides the update statistics: plugins'
  /// Kernel::summaryWarning, the kernel's gate recoveries and measured IMU noise.
  std::vector<std::string> warnings;
};

class Estimator final : public Kernel {
 public:
  /// Loads and validates every plugin named in `cfg` (InputError on any problem).
  Estimator(const RunConfig& cfg, Logger& log);
  ~Estimator() override;

  /// Opens cfg.dataset (or `uri_or_dir` when not empty) as a streaming source (openSource, with
  /// the config's `topics:` section) and configures the plugins.
  void open(const std::string& uri_or_dir = "");
  /// Uses an in-memory dataset instead (tests).
  void open(Dataset ds);
  /// Uses an opened source, streamed (the pre-run checks use what it knows without reading through).
  void open(SourcePtr source);

  /// Runs to the end of the data.  A RunError (divergence, non-finite state) ends the run with
  /// summary.ok = false; what was estimated until then is kept.
  RunSummary run(const std::function<void(double fraction)>& progress = {});
  /// Called with every pose as it is recorded (streamed output, docs/reliability.md); an
  /// InputError it throws (a failed write) ends the run with that error.
  void setPoseSink(PoseRecorder::Sink sink) { poses_.setSink(std::move(sink)); }
  /// Whether RunSummary keeps every pose (default true; a run that streams its poses to files and
  /// evaluates nothing sets false, so its memory does not grow with the run, docs/performance.md).
  void setKeepTrajectory(bool keep) { poses_.setKeep(keep); }

  /// The source being read (after open()).
  const Source& source() const { return *source_; }
  FilterCore& filter() { return *filter_; }
  const std::vector<std::shared_ptr<Plugin>>& plugins() const { return host_.plugins(); }

  // ---- Kernel
  const State& state() const override { return filter_->state(); }
  const DatasetMeta& meta() const override { return meta_; }
  const InitialState* initialState() const override { return initialized_ ? &init_state_ : nullptr; }
  double gravity() const override { return gravity_; }
  Logger& logger() override { return log_; }
  ImuReading imuAt(double t) const override;
  void subscribe(Plugin& who, const std::string& type) override;
  void registerReader(const MeasurementReader& reader) override;
  void registerVariable(const VariablePtr& v, const Eigen::MatrixXd& P0) override;
  void registerCalibration(const Plugin& who, const CalibrationKey& key, const VariablePtr& v,
                           const Eigen::MatrixXd& P0) override;
  std::shared_ptr<const CalibrationSlot> bindCalibrationSlot(const Plugin& who, const CalibrationKey& key,
                                                            const CalibrationUse& use) override;
  UpdateResult update(const Linearization& lin, const UpdateOptions& options) override;
  PoseVarConstPtr offerFrame(const FrameSummary& frame, int max_clones) override {
    return filter_->offerFrame(host_.clonePolicy(), frame, max_clones);
  }
  int shrinkWindow(const std::function<void(const MarginalizationPlan&, const PoseVar&)>& update) override {
    return filter_->shrinkWindow(host_.clonePolicy(), update);
  }
  PoseVarConstPtr cloneCurrent() override { return filter_->cloneCurrent(); }
  void marginalize(const VariableConstPtr& v) override { filter_->marginalize(v); }
  ClonePolicy* clonePolicy() override { return host_.clonePolicy(); }
  const std::vector<FeatureRefiner*>& featureRefiners() const override { return host_.featureRefiners(); }
  void report(const std::string& who, const std::string& key, double value) override;
  void setupNote(const Plugin& who, const std::string& line) override;
  void summaryWarning(const Plugin& who, const std::string& message) override;
  void resetPrior(const VariableConstPtr& v, const Eigen::VectorXd& value, const Eigen::MatrixXd& P0) override;

 private:
  // ---- opening (estimator.cpp)
  void openDataset(Dataset ds);              ///< open(Dataset)'s body
  void openSourceChecked(SourcePtr source);  ///< the pre-run checks, then openChecked
  void openChecked(SourcePtr source);
  /// configure(), then bind(), of every plugin; then the plugin-defined streams they need.
  void configurePlugins();
  void bindSubscriptions();
  void refuseInapplicableCase() const;  // NotApplicableError: a sensor plugin with none of its streams
  StreamReaderPtr openSubscribedStream(const std::string& type);
  /// The gate recovery's log line and summary count (FilterCore::Recovery).
  void onRecovery(const FilterCore::Recovery& ev);

  // ---- the run's IMU figures (estimator_imu.cpp)
  ImuLimits resolveImuLimits(std::vector<std::string>& lines);  ///< config imu.*_range, else meta.yaml limits:, else default
  ImuNoise resolveImuNoise();
  /// imu.gyro_bias / imu.accel_bias: the config's, else meta.yaml's noise.gyro_bias / accel_bias.
  void resolveImuBias();
  /// The initializer's measured IMU scatter against the configured densities (imu.noise_from_data).
  void adoptMeasuredImuNoise(const InitialState& st);
  /// filter.fej, on the filter core and in the setup report.
  void resolveFirstEstimates();

  // ---- the initialization (initialization.cpp)
  bool caseUses(const std::string& type) const;
  std::string initializerStreams(const RunSummary& sum) const;
  bool initialize(RunSummary& sum);

  // ---- the event loop of run(), one job each (run_loop.cpp)
  void record(RunSummary& sum) { poses_.record(filter_->state(), sum.poses, sum.trajectory, sum.covariances); }
  /// Measurements due before the initial state are counted and dropped.
  void dropBeforeStart(double t0, RunSummary& sum);
  /// Propagates to and records the clock's poses up to the next measurement.
  void writeClockPosesUntil(PoseClock& clock, const Subscription* next, double next_t, RunSummary& sum);
  /// One measurement to its plugin: dropout watch, late drop, propagation, update, health check.
  /// False when it was dropped.
  bool deliver(Subscription& sub, const MeasurementPtr& m, double t, RunSummary& sum);
  /// The merge loop from the initial state to the end of the IMU.
  void loop(RunSummary& sum, const std::function<void(double)>& progress, double t_begin, double t_end);
  void fail(RunSummary& sum, double t, const std::string& reason);

  RunConfig cfg_;
  Logger& log_;
  // Declaration order matters: the host (the plugin libraries) outlives the source and the
  // streams (plugin-defined measurements have their code in the plugin libraries).
  PluginHost host_;
  SourcePtr source_;
  DatasetMeta meta_;  ///< the source's, with the run's IMU noise figures (resolveImuNoise)
  std::unique_ptr<ImuBuffer> imu_;
  std::vector<MeasurementReader> readers_;
  std::unique_ptr<FilterCore> filter_;
  StreamMerger merger_;
  std::vector<std::pair<Plugin*, std::string>> pending_subs_;
  std::map<std::string, double> report_;
  PoseRecorder poses_;
  ImuGuardStats imu_guard_;
  std::vector<std::string> setup_;
  std::vector<std::string> warnings_;  ///< RunSummary::warnings
  std::set<std::string> recovery_failed_said_;
  InitialState init_state_;
  bool initialized_ = false;
  bool configuring_ = false;
  bool binding_ = false;  ///< inside Plugin::bind (Kernel::bindCalibrationSlot is allowed there only)
  double gravity_ = 9.80733;
};

}  // namespace dvio
