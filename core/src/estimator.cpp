#include "dvio/runtime/estimator.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <optional>

#include "dvio/error.hpp"
#include "dvio/runtime/dataset_io.hpp"
#include "dvio/runtime/time_sanity.hpp"

namespace fs = std::filesystem;

namespace dvio {

// ------------------------------------------------------------------ construction
Estimator::Estimator(const RunConfig& cfg, Logger& log) : cfg_(cfg), log_(log), host_(cfg_) {}

Estimator::~Estimator() {
  // The logger outlives the estimator: it must not read the filter's clock after this.
  if (auto* sl = dynamic_cast<StderrLogger*>(&log_)) sl->setClock(nullptr);
  // Measurements and plugin objects die before the host unloads the libraries (member order).
  merger_.clear();
  imu_.reset();
  source_.reset();
}

namespace {
/// IMU history the kernel keeps behind the state (s): Kernel::imuAt and the initializer's windows
/// look back at most this far; what is older is released, so memory does not grow with the run.
constexpr double kImuHistory = 60.0;
}  // namespace

void Estimator::open(const std::string& uri_or_dir) {
  behindPluginBoundary([&] {
    const std::string src = uri_or_dir.empty() ? cfg_.dataset : uri_or_dir;
    SourceOptions so;
    so.topics = cfg_.topics.isNull() ? nullptr : &cfg_.topics;
    openSourceChecked(openSource(src, so));
  });
}

void Estimator::open(Dataset ds) {
  behindPluginBoundary([&] { openDataset(std::move(ds)); });
}

void Estimator::openDataset(Dataset ds) {
  if (ds.imu.size() < 2) throw InputError(fmt::format("{}: the dataset has no IMU samples (imu.csv).", ds.source));
  openSourceChecked(memorySource(std::make_shared<const Dataset>(std::move(ds))));
}

void Estimator::open(SourcePtr source) {
  behindPluginBoundary([&] { openSourceChecked(std::move(source)); });
}

void Estimator::openSourceChecked(SourcePtr source) {
  // Before the run (docs/reliability.md): one clock for every stream, from the spans the source
  // knows without reading through; the IMU's plausibility and gaps are judged as it streams
  // (guardedImuReader), so memory stays flat in the run's length.
  checkSourceTimes(*source);
  openChecked(std::move(source));
}

void Estimator::openChecked(SourcePtr source) {
  merger_.clear();
  imu_.reset();
  source_ = std::move(source);
  meta_ = source_->meta();
  imu_guard_ = ImuGuardStats{};
  setup_.clear();
  std::vector<std::string> range_lines;
  const ImuLimits limits = resolveImuLimits(range_lines);
  const std::optional<StreamInfo> imu_info = source_->info(kImuStream);
  const std::string imu_name = imu_info ? streamName(*source_, *imu_info) : std::string("the IMU stream");
  imu_ = std::make_unique<ImuBuffer>(
      guardedImuReader(source_->openImu(), limits, cfg_.filter.stop_on_imu_gap, imu_name, log_, &imu_guard_),
      kImuHistory);
  ImuSample probe;
  if (!imu_->get(1, probe))
    throw InputError(fmt::format("{}: no plausible IMU samples ({}).", source_->uri(), imu_name));
  warnings_.clear();
  recovery_failed_said_.clear();
  const ImuNoise noise = resolveImuNoise();
  resolveImuBias();
  setup_.insert(setup_.end(), range_lines.begin(), range_lines.end());
  gravity_ = cfg_.filter.gravity > 0 ? cfg_.filter.gravity : source_->meta().gravity;
  filter_ = std::make_unique<FilterCore>(noise, gravity_, cfg_.filter);
  filter_->setRecoveryListener([this](const FilterCore::Recovery& ev) { onRecovery(ev); });
  filter_->setImu(imu_.get());
  if (auto* sl = dynamic_cast<StderrLogger*>(&log_)) sl->setClock(&filter_->state().time);
  configurePlugins();
  bindSubscriptions();
  resolveFirstEstimates();
}

void Estimator::configurePlugins() {
  configuring_ = true;
  host_.configure(*this);
  configuring_ = false;
  // The second phase of the life cycle: every plugin has registered what it owns, so each can now
  // resolve what it uses from the others, once (a missing or mistyped calibration fails here).
  binding_ = true;
  host_.bind(*this);
  binding_ = false;
  // Plugin-defined streams are opened per subscription (bindSubscriptions), now that their
  // readers are known; a required one that no source provides is an error here.
  for (const auto& r : readers_) {
    if (!r.required || source_->has(r.type)) continue;
    if (source_->directory().empty())
      throw InputError(fmt::format("{}: an in-process dataset has no '{}' stream (file {}) that a plugin needs.",
                                   source_->uri(), r.type, r.file));
    const fs::path p = fs::path(source_->directory()) / r.file;
    if (!fs::exists(p)) throw InputError(fmt::format("{}: file not found (needed for measurement type '{}').", p.string(), r.type));
  }
}

StreamReaderPtr Estimator::openSubscribedStream(const std::string& type) {
  if (StreamReaderPtr r = source_->openStream(type)) return r;
  for (const auto& rd : readers_)
    if (rd.type == type) return openPluginStream(*source_, rd);
  return nullptr;
}

void Estimator::bindSubscriptions() {
  merger_.clear();
  for (const auto& [plugin, type] : pending_subs_) {
    if (plugin == host_.initPlugin() && !caseUses(type)) continue;  // initializerStreams() says so
    merger_.open(*plugin, type, openSubscribedStream(type));
  }
  refuseInapplicableCase();
  for (const auto& s : merger_.subscriptions()) {
    if (!s.ahead.empty()) continue;
    // A warning only when nothing at all reaches the plugin: a plugin that takes either of two
    // inputs (the visual MSCKF: images or simulated tracks) subscribes to both.
    const bool any = merger_.anyFor(*s.plugin);
    log_.log(any ? LogLevel::Info : LogLevel::Warn, s.plugin->instanceName(),
             any ? fmt::format("the dataset has no '{}' measurements", s.type)
                 : fmt::format("the dataset has no '{}' measurements; this plugin will receive nothing", s.type));
  }
}

namespace {
/// What a user calls the recording: the folder's or file's name ("seg2"), else the URI.
std::string recordingName(const Source& src) {
  std::string u = src.directory().empty() ? src.uri() : src.directory();
  while (u.size() > 1 && u.back() == '/') u.pop_back();
  if (u.rfind("synthetic:", 0) == 0) return u;
  const std::string name = fs::path(u).filename().string();
  return name.empty() ? u : name;
}
}  // namespace

void Estimator::refuseInapplicableCase() const {
  // A case knows what it needs (issue 26): a sensor plugin whose every subscribed stream is absent
  // from the recording would sit idle, and the run would be an IMU-only run under the case's name
  // (a visual case on a survey with no camera "diverged", or wrote two poses and said ok).  That
  // is not a finding about the case, so it is not run; `missing_streams: idle` runs it anyway.
  if (cfg_.idle_without_streams) return;
  std::vector<const Plugin*> seen;
  for (const auto& s : merger_.subscriptions()) {
    if (s.plugin == host_.initPlugin()) continue;
    if (std::find(seen.begin(), seen.end(), s.plugin) != seen.end()) continue;
    seen.push_back(s.plugin);
    std::vector<std::string> types;
    bool any = false;
    for (const auto& o : merger_.subscriptions())
      if (o.plugin == s.plugin) {
        types.push_back(o.type);
        any = any || !o.ahead.empty();
      }
    if (any) continue;
    const std::string rec = recordingName(*source_);
    std::string wanted;
    for (size_t i = 0; i < types.size(); ++i)
      wanted += (i == 0 ? "'" : i + 1 == types.size() ? "' or '" : "', '") + types[i];
    wanted += "'";
    const std::string label = cfg_.file.empty() ? std::string("the case") : cfg_.file;
    throw NotApplicableError(
        fmt::format("{}: the case does not apply to {}: plugin '{}' needs a {} stream and the recording has none "
                    "(missing_streams: idle runs it with the plugin idle).",
                    label, source_->uri(), s.plugin->instanceName(), wanted),
        fmt::format("no {} in {}", types.front(), rec));
  }
}

// ------------------------------------------------------------------ Kernel services
ImuReading Estimator::imuAt(double t) const {
  size_t c = 0;
  imu_->fill(t);
  const ImuSample s = ImuPropagator::interpolate(imu_->samples(), t, c);
  return ImuReading{t, s.w, s.a};
}

void Estimator::subscribe(Plugin& who, const std::string& type) {
  if (!configuring_) throw Error(fmt::format("{}: subscribe() is only allowed in configure()", who.instanceName()));
  pending_subs_.emplace_back(&who, type);
}

void Estimator::registerReader(const MeasurementReader& reader) {
  // A reader streams (open) or reads the whole file (read); openPluginStream prefers open.
  if (!reader.open && !reader.read)
    throw Error(fmt::format("reader for '{}' has neither an open nor a read function", reader.type));
  for (const auto& r : readers_)
    if (r.type == reader.type) return;  // two instances of one plugin share the reader
  readers_.push_back(reader);
}

void Estimator::registerVariable(const VariablePtr& v, const Eigen::MatrixXd& P0) { filter_->registerVariable(v, P0); }

void Estimator::registerCalibration(const Plugin& who, const CalibrationKey& key, const VariablePtr& v,
                                    const Eigen::MatrixXd& P0) {
  filter_->registerCalibration(who.instanceName(), key, v, P0);
}

UpdateResult Estimator::update(const Linearization& lin, const UpdateOptions& options) {
  return filter_->update(lin, options);
}

void Estimator::report(const std::string& who, const std::string& key, double value) {
  report_[who + "." + key] = value;
}

void Estimator::setupNote(const Plugin& who, const std::string& line) {
  setup_.push_back(fmt::format("{}: {}", who.instanceName(), line));
}

void Estimator::summaryWarning(const Plugin& who, const std::string& message) {
  warnings_.push_back(fmt::format("{}: {}", who.instanceName(), message));
}

void Estimator::resetPrior(const VariableConstPtr& v, const Eigen::VectorXd& value, const Eigen::MatrixXd& P0) {
  filter_->resetPrior(v, value, P0);
}

std::shared_ptr<const CalibrationSlot> Estimator::bindCalibrationSlot(const Plugin& who, const CalibrationKey& key,
                                                                     const CalibrationUse& use) {
  // Bound once, at start: a look-up from onMeasurement would be the polling bind() replaces.
  if (!binding_)
    throw Error(fmt::format("{}: bindCalibration() is only allowed in bind() (the {})", who.instanceName(),
                            key.describe()));
  return filter_->bindCalibration(who.instanceName(), key, use);
}

void Estimator::onRecovery(const FilterCore::Recovery& ev) {
  if (ev.failed) {
    // Said once per sensor: it repeats at every rejection until the sensor passes again.
    if (recovery_failed_said_.insert(ev.who).second)
      log_.log(LogLevel::Warn, "kernel",
               fmt::format("{}: rejected by the gate for {:.1f} s ({} updates in a row), and no inflation of what it "
                           "observes ({}) up to x{:g} admits its residual (chi2 {:.1f}, gate {:.1f}); the state is "
                           "left as it is",
                           ev.who, ev.rejected_for, ev.rejected_updates, ev.variables, 1e8, ev.chi2, ev.threshold));
    return;
  }
  log_.log(LogLevel::Warn, "kernel",
           fmt::format("gate recovery at t = {:.2f} s: {} was rejected for {:.1f} s ({} updates in a row, chi2 {:.1f} "
                       "against a gate of {:.1f}) while its data stayed plausible, so the state is taken to be wrong: "
                       "the covariance of {} is multiplied by {:g} (chi2 now {:.2f}) and the update applied "
                       "(filter.recovery_time {:g} s, docs/reliability.md)",
                       ev.t, ev.who, ev.rejected_for, ev.rejected_updates, ev.chi2, ev.threshold, ev.variables,
                       ev.factor, ev.chi2_after, cfg_.filter.recovery_time));
}

// ------------------------------------------------------------------ the run
}  // namespace dvio
