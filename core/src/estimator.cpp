#include "dvio/runtime/estimator.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <new>
#include <optional>
#include <set>

#include "dvio/error.hpp"
#include "dvio/runtime/dataset_io.hpp"
#include "dvio/runtime/time_sanity.hpp"

namespace fs = std::filesystem;

namespace dvio {

namespace {
/// An exception thrown inside a plugin has its vtable and destructor in the plugin's library.  If
/// it escapes the estimator, the libraries are unloaded while the stack unwinds, and the caller's
/// handler ends in a call into unmapped code.  So every entry point that runs plugin code re-throws
/// a copy made here, while the libraries are still loaded.
[[noreturn]] void rethrowFromHost() {
  try {
    throw;
  } catch (const RunError& e) {
    throw RunError(e.time, std::string(e.reason));
  } catch (const UsageError& e) {
    throw UsageError(std::string(e.what()));
  } catch (const NotApplicableError& e) {
    throw NotApplicableError(std::string(e.what()), std::string(e.reason));
  } catch (const InputError& e) {
    throw InputError(std::string(e.what()));
  } catch (const Error& e) {
    throw Error(std::string(e.what()));
  } catch (const std::bad_alloc&) {
    throw std::bad_alloc();
  } catch (const std::exception& e) {
    throw Error(std::string(e.what()));
  }
}
}  // namespace

// ------------------------------------------------------------------ logging
LogLevel parseLogLevel(const std::string& s) {
  if (s == "debug") return LogLevel::Debug;
  if (s == "info") return LogLevel::Info;
  if (s == "warn" || s == "warning") return LogLevel::Warn;
  if (s == "error") return LogLevel::Error;
  if (s == "off" || s == "quiet") return LogLevel::Off;
  throw UsageError(fmt::format("--log-level '{}' is not one of debug, info, warn, error, off.", s));
}

void StderrLogger::log(LogLevel level, const std::string& who, const std::string& msg) {
  static const char* names[] = {"debug", "info", "warn", "error", "off"};
  std::string line = clock_ ? fmt::format("[{:9.2f} s] {}: {}", *clock_, who, msg) : fmt::format("{}: {}", who, msg);
  history_.push_back(fmt::format("{} {}", names[static_cast<int>(level)], line));
  if (level < level_) return;
  std::fprintf(stderr, "%s%s\n", level >= LogLevel::Warn ? (level == LogLevel::Warn ? "warning: " : "error: ") : "",
               line.c_str());
}

// ------------------------------------------------------------------ construction
Estimator::Estimator(const RunConfig& cfg, Logger& log) : cfg_(cfg), log_(log), loader_(cfg.plugin_path) {
  try {
    construct();
  } catch (...) {
    rethrowFromHost();
  }
}

void Estimator::construct() {
  std::set<std::string> names;
  // A plugin that cannot be loaded is named where the config asks for it.
  auto create = [&](const std::string& type, const ConfigNode& where) {
    try {
      return loader_.create(type);
    } catch (const InputError& e) {
      throw InputError(fmt::format("{}: {}", where.where(), e.what()));
    }
  };
  for (const auto& pc : cfg_.plugins) {
    auto p = create(pc.type, pc.section);
    p->setInstanceName(pc.instance);
    ParamSchema schema;
    p->declare(schema);
    ConfigNode section = pc.section;
    for (const auto& [key, value] : cfg_.broadcast_params)
      if (schema.find(key) && !section.find(key)) {
        ConfigNode v = parseConfigText(value, "command line (" + key + ")");
        section.set(key, v);
      }
    params_.push_back(validateParams(schema, &section, "plugins." + pc.instance, pc.instance, cfg_.root));
    plugins_.push_back(p);
    if (ClonePolicy* cp = p->asClonePolicy()) {
      if (clone_policy_)
        throw InputError(fmt::format("{}: two clone policies are configured ('{}' and an earlier one); keep one.",
                                     pc.section.where(), pc.instance));
      clone_policy_ = cp;
    }
    if (FeatureRefiner* fr = p->asFeatureRefiner()) refiners_.push_back(fr);
    if (p->asInitializer())
      throw InputError(fmt::format("{}: '{}' is an initializer; configure it under 'init:' instead of 'plugins:'.",
                                   pc.section.where(), pc.instance));
  }
  if (!cfg_.init.type.empty()) {
    init_plugin_ = create(cfg_.init.type, cfg_.init.section);
    init_plugin_->setInstanceName("init");
    if (!init_plugin_->asInitializer())
      throw InputError(fmt::format("{}: init.type '{}' is not an initializer plugin.", cfg_.init.section.where(),
                                   cfg_.init.type));
    ParamSchema schema;
    init_plugin_->declare(schema);
    init_params_ = validateParams(schema, &cfg_.init.section, "init", "init", cfg_.root);
  }
}

Estimator::~Estimator() {
  // The logger outlives the estimator: it must not read the filter's clock after this.
  if (auto* sl = dynamic_cast<StderrLogger*>(&log_)) sl->setClock(nullptr);
  // Measurements and plugin objects die before the loader unloads the libraries (member order).
  subs_.clear();
  imu_.reset();
  source_.reset();
}

namespace {
/// IMU history the kernel keeps behind the state (s): Kernel::imuAt and the initializer's windows
/// look back at most this far; what is older is released, so memory does not grow with the run.
constexpr double kImuHistory = 60.0;
}  // namespace

void Estimator::open(const std::string& uri_or_dir) {
  try {
    const std::string src = uri_or_dir.empty() ? cfg_.dataset : uri_or_dir;
    SourceOptions so;
    so.topics = cfg_.topics.isNull() ? nullptr : &cfg_.topics;
    open(openSource(src, so));
  } catch (...) {
    rethrowFromHost();
  }
}

void Estimator::open(Dataset ds) {
  try {
    openDataset(std::move(ds));
  } catch (...) {
    rethrowFromHost();
  }
}

void Estimator::openDataset(Dataset ds) {
  if (ds.imu.size() < 2) throw InputError(fmt::format("{}: the dataset has no IMU samples (imu.csv).", ds.source));
  openSourceChecked(memorySource(std::make_shared<const Dataset>(std::move(ds))));
}

void Estimator::open(SourcePtr source) {
  try {
    openSourceChecked(std::move(source));
  } catch (...) {
    rethrowFromHost();
  }
}

void Estimator::openSourceChecked(SourcePtr source) {
  // Before the run (docs/reliability.md): one clock for every stream, from the spans the source
  // knows without reading through; the IMU's plausibility and gaps are judged as it streams
  // (guardedImuReader), so memory stays flat in the run's length.
  checkSourceTimes(*source);
  openChecked(std::move(source));
}

void Estimator::openChecked(SourcePtr source) {
  subs_.clear();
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
  // Rebuilt here, while the plugin libraries are loaded: an exception thrown by a plugin's
  // configure() or reader has its destructor in that library, which is unloaded (with this
  // estimator) before the caller's handler ends.
  try {
    configurePlugins();
  } catch (const UsageError& e) {
    // A plugin's check of a value given by --set: a usage error (exit 2), whatever checked it.
    throw UsageError(std::string(e.what()));
  } catch (const InputError& e) {
    throw InputError(std::string(e.what()));
  } catch (const RunError& e) {
    throw RunError(e.time, std::string(e.reason));
  } catch (const Error& e) {
    throw Error(std::string(e.what()));
  } catch (const std::exception& e) {
    throw Error(fmt::format("a plugin failed while being configured: {}", e.what()));
  }
  bindSubscriptions();
  resolveFirstEstimates();
}

ImuNoise Estimator::resolveImuNoise() {
  // The config's `imu:` where it sets a figure, else the dataset's (meta.yaml `noise:`; a source
  // that records no keys, like the simulator, gives all of them), else the built-in default.
  ImuNoise noise = meta_.imu_noise;
  const auto& given = meta_.given;
  struct Figure {
    const char* key;
    double ImuNoise::*value;
    const char* unit;
  };
  for (const Figure& f : {Figure{"gyro_noise", &ImuNoise::gyro_noise, "rad/s/sqrt(Hz)"},
                          Figure{"accel_noise", &ImuNoise::accel_noise, "m/s^2/sqrt(Hz)"},
                          Figure{"gyro_walk", &ImuNoise::gyro_walk, "rad/s^2/sqrt(Hz)"},
                          Figure{"accel_walk", &ImuNoise::accel_walk, "m/s^3/sqrt(Hz)"}}) {
    std::string from;
    if (const auto c = cfg_.imu_given.find(f.key); c != cfg_.imu_given.end()) {
      noise.*f.value = cfg_.imu.*f.value;
      from = "config " + c->second;
    } else if (const auto g = given.find(std::string("noise.") + f.key); g != given.end()) {
      from = "dataset " + g->second;
    } else if (given.empty()) {
      from = "dataset " + source_->uri();
    } else {
      from = fmt::format("built-in default: the dataset does not give noise.{}", f.key);
      log_.log(LogLevel::Warn, "kernel", fmt::format("imu.{}: {}; set it in meta.yaml or the config's imu:", f.key, from));
    }
    if (!(noise.*f.value > 0.0))
      log_.log(LogLevel::Warn, "kernel",
               fmt::format("imu.{} is 0 ({}): the filter takes the IMU for perfect; set the config's imu.{}", f.key,
                           from, f.key));
    setup_.push_back(fmt::format("imu.{} = {:g} {} ({})", f.key, noise.*f.value, f.unit, from));
  }
  // Plugins read the run's figures from meta().imu_noise (the initializer's static test scales with them).
  meta_.imu_noise = noise;
  return noise;
}

void Estimator::resolveImuBias() {
  // The turn-on bias is what the initializer's bias prior and initial covariance need (a FOG's
  // 1e-7 rad/s is not a MEMS unit's 1e-2): the config's figure, else the dataset's, else the
  // initializer's own default (its sigma_bg / sigma_ba), which it says.
  struct Figure {
    const char* key;
    double cfg;
    double DatasetMeta::*value;
    const char* unit;
  };
  for (const Figure& f : {Figure{"gyro_bias", cfg_.imu_gyro_bias, &DatasetMeta::imu_gyro_bias, "rad/s"},
                          Figure{"accel_bias", cfg_.imu_accel_bias, &DatasetMeta::imu_accel_bias, "m/s^2"}}) {
    if (const auto c = cfg_.imu_given.find(f.key); c != cfg_.imu_given.end()) {
      meta_.*f.value = f.cfg;
      setup_.push_back(fmt::format("imu.{} = {:g} {} turn-on bias (config {})", f.key, f.cfg, f.unit, c->second));
    } else if (meta_.*f.value > 0.0) {
      const auto g = meta_.given.find(std::string("noise.") + f.key);
      setup_.push_back(fmt::format("imu.{} = {:g} {} turn-on bias (dataset {})", f.key, meta_.*f.value, f.unit,
                                   g != meta_.given.end() ? g->second : source_->uri()));
    }
  }
}

void Estimator::adoptMeasuredImuNoise(const InitialState& st) {
  // The scatter the initializer measured over its window (first differences: the white noise of
  // the readings, vibration included) against the densities the run was given.  A vibrating rig
  // (rotors, thrusters) shows many times its data sheet's figure; a filter that keeps the data
  // sheet's then trusts every IMU step too much and rejects the sensors that disagree with it.
  const auto g = st.references.find("imu_gyro_density_measured");
  const auto a = st.references.find("imu_accel_density_measured");
  const auto w = st.references.find("imu_scatter_window_s");
  if (g == st.references.end() || a == st.references.end()) return;
  constexpr double kSeveral = 3.0;  // "several times": well beyond the estimate's own scatter
  ImuNoise noise = filter_->propagator().noise();
  bool changed = false;
  struct Figure {
    const char* key;
    double ImuNoise::*value;
    double measured;
    const char* unit;
  };
  for (const Figure& f : {Figure{"gyro_noise", &ImuNoise::gyro_noise, g->second, "rad/s/sqrt(Hz)"},
                          Figure{"accel_noise", &ImuNoise::accel_noise, a->second, "m/s^2/sqrt(Hz)"}}) {
    const double configured = noise.*f.value;
    const bool large = f.measured > kSeveral * configured;
    const bool use = large && cfg_.imu_noise_from_data;
    setup_.push_back(fmt::format("imu.{}: configured {:g}, measured {:g} {} over the initializer's {:.1f} s window "
                                 "({:.1f}x); {} used{}",
                                 f.key, configured, f.measured, f.unit, w != st.references.end() ? w->second : 0.0,
                                 configured > 0 ? f.measured / configured : 0.0, use ? "measured" : "configured",
                                 large && !use ? " (imu.noise_from_data: false)" : ""));
    if (!large) continue;
    const std::string msg =
        fmt::format("imu.{}: the IMU scatters {:.1f}x more than its configured density ({:g} measured, {:g} "
                    "configured {}): vibration or a data-sheet figure; {}",
                    f.key, f.measured / configured, f.measured, configured, f.unit,
                    use ? "the measured figure is used (imu.noise_from_data: false keeps the configured one)"
                        : "the configured figure is kept (imu.noise_from_data: false)");
    log_.log(LogLevel::Warn, "kernel", msg);
    warnings_.push_back("kernel: " + msg);
    if (use) {
      noise.*f.value = f.measured;
      changed = true;
    }
  }
  if (changed) {
    filter_->setImuNoise(noise);
    meta_.imu_noise = noise;
  }
}

ImuLimits Estimator::resolveImuLimits(std::vector<std::string>& lines) {
  // The config's imu.gyro_range / imu.accel_range where set, else the dataset's meta.yaml limits:,
  // else the built-in full scale of a typical MEMS unit (docs/reliability.md).
  ImuLimits lim = cfg_.imu_limits;
  struct Range {
    const char* key;
    double ImuLimits::*value;
    double meta;
    const char* unit;
  };
  for (const Range& r : {Range{"gyro_range", &ImuLimits::gyro_range, meta_.imu_gyro_range, "rad/s"},
                         Range{"accel_range", &ImuLimits::accel_range, meta_.imu_accel_range, "m/s^2"}}) {
    std::string from;
    if (const auto c = cfg_.imu_given.find(r.key); c != cfg_.imu_given.end()) {
      from = "config " + c->second;
    } else if (r.meta > 0.0) {
      lim.*r.value = r.meta;
      const auto g = meta_.given.find(std::string("limits.") + r.key);
      from = "dataset " + (g != meta_.given.end() ? g->second : source_->uri());
    } else {
      from = "built-in default, a typical MEMS unit's full scale";
    }
    lines.push_back(fmt::format("imu.{} = {:g} {} per axis ({})", r.key, lim.*r.value, r.unit, from));
  }
  return lim;
}

void Estimator::configurePlugins() {
  configuring_ = true;
  if (init_plugin_) init_plugin_->configure(init_params_, *this);
  for (size_t i = 0; i < plugins_.size(); ++i) plugins_[i]->configure(params_[i], *this);
  configuring_ = false;
  // The second phase of the life cycle: every plugin has registered what it owns, so each can now
  // resolve what it uses from the others, once (a missing or mistyped calibration fails here).
  binding_ = true;
  if (init_plugin_) init_plugin_->bind(*this);
  for (auto& p : plugins_) p->bind(*this);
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
  subs_.clear();
  for (const auto& [plugin, type] : pending_subs_) {
    if (plugin == init_plugin_.get() && !caseUses(type)) continue;  // initializerStreams() says so
    Subscription s;
    s.plugin = plugin;
    s.type = type;
    s.reader = openSubscribedStream(type);
    // Bounded look-ahead: the first 50 measurements, for the gap threshold below.
    while (s.ahead.size() < 50 && s.pull()) {
    }
    subs_.push_back(std::move(s));
  }
  refuseInapplicableCase();
  for (auto& s : subs_) {
    if (s.ahead.empty()) {
      // A warning only when nothing at all reaches the plugin: a plugin that takes either of two
      // inputs (the visual MSCKF: images or simulated tracks) subscribes to both.
      bool any = false;
      for (const auto& o : subs_)
        if (o.plugin == s.plugin && !o.ahead.empty()) any = true;
      log_.log(any ? LogLevel::Info : LogLevel::Warn, s.plugin->instanceName(),
               any ? fmt::format("the dataset has no '{}' measurements", s.type)
                   : fmt::format("the dataset has no '{}' measurements; this plugin will receive nothing", s.type));
    }
    // A silence longer than 10 nominal periods (at least 1 s) is reported as a dropout.
    if (s.ahead.size() > 2) {
      std::vector<double> dts;
      for (size_t i = 1; i < s.ahead.size(); ++i) dts.push_back(s.ahead[i].first->t - s.ahead[i - 1].first->t);
      s.gaps.setThreshold(silenceThreshold(dts));
    }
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
  for (const auto& s : subs_) {
    if (s.plugin == init_plugin_.get()) continue;
    if (std::find(seen.begin(), seen.end(), s.plugin) != seen.end()) continue;
    seen.push_back(s.plugin);
    std::vector<std::string> types;
    bool any = false;
    for (const auto& o : subs_)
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

bool Estimator::caseUses(const std::string& type) const {
  // The initializer takes only the streams of the sensors the case includes (those a sensor
  // plugin subscribes to), so that an IMU + camera case stays one even on a dataset with a DVL.
  for (const auto& [plugin, t] : pending_subs_)
    if (plugin != init_plugin_.get() && t == type) return true;
  return false;
}

std::string Estimator::initializerStreams(const RunSummary& sum) const {
  std::string used = "imu", ignored;
  for (const auto& [plugin, type] : pending_subs_) {
    if (plugin != init_plugin_.get()) continue;
    if (!caseUses(type)) {
      ignored += (ignored.empty() ? "" : ", ") + type;
      continue;
    }
    const auto it = sum.streams.find(plugin->instanceName() + "/" + type);
    used += fmt::format(", {} ({} used)", type, it == sum.streams.end() ? 0L : it->second.processed);
  }
  return "initializer streams: " + used +
         (ignored.empty() ? "" : "; ignored: " + ignored + " (no sensor plugin of this case uses them)");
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

void Estimator::resolveFirstEstimates() {
  filter_->setFirstEstimateJacobians(cfg_.filter.fej);
  setup_.push_back(cfg_.filter.fej ? "filter.fej = true (first-estimate Jacobians)"
                                   : "filter.fej = false (Jacobians at the current estimate)");
}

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
bool Estimator::initialize(RunSummary& sum) {
  if (!init_plugin_)
    throw InputError(fmt::format("{}: no initializer configured (add 'init: {{ type: dvl_imu_init }}').", cfg_.file));
  Initializer* init = init_plugin_->asInitializer();
  std::vector<Subscription*> isubs;
  for (auto& s : subs_)
    if (s.plugin == init_plugin_.get()) isubs.push_back(&s);
  size_t i = 0;
  ImuSample sample;
  std::optional<InitialState> st;
  while (!st) {
    Subscription* next = nullptr;
    double next_t = 0.0;
    for (auto* s : isubs) {
      const MeasurementPtr* h = s->head();
      if (h && (!next || (*h)->t < next_t)) {
        next = s;
        next_t = (*h)->t;
      }
    }
    const bool imu_left = imu_->get(i, sample);
    if (!imu_left && !next) break;
    if (imu_left && (!next || sample.t <= next_t)) {
      init->addImu(sample);
      filter_->state().time = sample.t;
      imu_->release(sample.t);
      ++i;
    } else {
      const MeasurementPtr m = next->pop();
      filter_->state().time = m->t;
      init_plugin_->onMeasurement(*m, *this);
      ++sum.streams[next->plugin->instanceName() + "/" + next->type].processed;
    }
    st = init->tryInitialize();
  }
  setup_.push_back(initializerStreams(sum));
  sum.setup = setup_;
  if (!st) {
    init_plugin_->finish(*this);  // its reason, and what to set
    sum.ok = false;
    sum.fail_time = imu_->lastTime();
    sum.failure = "the initializer never produced an initial state (data too short or never static/moving enough)";
    return false;
  }
  init_state_ = *st;
  initialized_ = true;
  filter_->initialize(st->t, st->q_ItoG, st->p, st->v, st->bg, st->ba, st->P);
  adoptMeasuredImuNoise(*st);
  sum.setup = setup_;
  sum.init_method = st->method;
  sum.init_time = st->t;
  log_.log(LogLevel::Info, "init", fmt::format("initialized at t = {:.2f} s by the {} method", st->t, st->method));
  return true;
}

void Estimator::record(RunSummary& sum) {
  const State& s = filter_->state();
  // Within 1 us of the last pose is the same pose: TUM files carry microseconds, and readers
  // (dvio eval, evo) require increasing stamps.
  if (s.time <= last_pose_t_ + 1e-6) return;
  last_pose_t_ = s.time;
  ++sum.poses;
  StampedPose p;
  p.t = s.time;
  p.p = s.imu.p->value();
  p.q = s.imu.q->quat();
  if (keep_trajectory_) sum.trajectory.push_back(p);
  PoseCovariance c;
  c.t = s.time;
  c.P_rot = s.covariance().block<3, 3>(0, 0);
  c.P_pos = s.covariance().block<3, 3>(3, 3);
  if (keep_trajectory_) sum.covariances.push_back(c);
  if (pose_sink_) pose_sink_(p, c);
}

// ---- the event loop, one job per function

void Estimator::dropBeforeStart(double t0, RunSummary& sum) {
  for (auto& s : subs_) {
    if (s.plugin == init_plugin_.get()) {
      s.finish();  // the initializer is done
      continue;
    }
    while (const MeasurementPtr* h = s.head()) {
      if (s.plugin->processingTime(**h) >= t0) break;
      s.pop();
      ++sum.streams[s.plugin->instanceName() + "/" + s.type].before_init;
    }
  }
}

Estimator::Subscription* Estimator::nextInTime(double& t) {
  // The merge of all streams: the head with the earliest processing time.
  Subscription* next = nullptr;
  for (auto& s : subs_) {
    const MeasurementPtr* h = s.head();
    if (!h) continue;
    const double pt = s.plugin->processingTime(**h);
    if (!next || pt < t) {
      next = &s;
      t = pt;
    }
  }
  return next;
}

void Estimator::writeClockPosesUntil(PoseClock& clock, const Subscription* next, double next_t, RunSummary& sum) {
  // "t <= the last IMU stamp" is imu_->covers(t): the IMU is read ahead only as far as needed.
  while ((!next || clock.next <= next_t) && imu_->covers(clock.next)) {
    filter_->propagateTo(clock.next);
    filter_->checkHealth("propagation");
    record(sum);
    clock.next = clock.t0 + static_cast<double>(++clock.steps) * clock.dt;
  }
}

bool Estimator::deliver(Subscription& sub, const MeasurementPtr& m, double t, RunSummary& sum) {
  auto& st = sum.streams[sub.plugin->instanceName() + "/" + sub.type];
  ++st.received;
  // Dropout report: a stream silent for longer than its gap threshold (GapDetector).
  if (const auto gap = sub.gaps.sample(m->t)) {
    ++st.gaps;
    log_.log(LogLevel::Warn, sub.plugin->instanceName(),
             fmt::format("'{}' went silent at t = {:.2f} s and came back at t = {:.2f} s ({:.1f} s gap)", sub.type,
                         gap->from, gap->to, gap->length));
  }
  if (t < filter_->state().time - 1e-9) {
    ++st.dropped_late;
    if (!sub.warned_late) {
      sub.warned_late = true;
      log_.log(LogLevel::Warn, sub.plugin->instanceName(),
               fmt::format("dropped a '{}' measurement {:.3f} s older than the state (further drops are counted)",
                           sub.type, filter_->state().time - t));
    }
    return false;
  }
  filter_->propagateTo(t);
  sub.plugin->onMeasurement(*m, *this);
  ++st.processed;
  filter_->checkHealth(fmt::format("'{}' from {}", sub.type, sub.plugin->instanceName()));
  return true;
}

void Estimator::finishPlugins(bool after_failure) {
  for (auto& p : plugins_) {
    if (!after_failure) {
      p->finish(*this);
      continue;
    }
    // The statistics up to the failure (how many features were used before a VIO diverged ...)
    // are what a user needs to understand it.  A plugin that cannot report now is skipped.
    try {
      p->finish(*this);
    } catch (const std::exception& e) {
      log_.log(LogLevel::Debug, p->instanceName(), fmt::format("no statistics after the failure: {}", e.what()));
    }
  }
}

void Estimator::fail(RunSummary& sum, double t, const std::string& reason) {
  sum.ok = false;
  sum.fail_time = t;
  sum.failure = reason;
  log_.log(LogLevel::Error, "kernel", fmt::format("run failed at t = {:.2f} s: {}", sum.fail_time, sum.failure));
}

void Estimator::loop(RunSummary& sum, const std::function<void(double)>& progress, double t_begin, double t_end) {
  const double t0 = filter_->state().time;
  // Poses are written at each camera frame when a plugin consumes frames, else at output.rate.
  // The frame clock never holds the output hostage (issue 26): while no frame has come for longer
  // than the frame stream's dropout threshold (GapDetector: 10 frame periods, at least 1 s), the
  // poses are written at output.rate, until frames come back.
  bool frame_output = false;
  double frame_gap = std::numeric_limits<double>::infinity();
  for (const auto& s : subs_) {
    if (s.plugin == init_plugin_.get() || (s.type != mtype::kCamera && s.type != mtype::kFeatures)) continue;
    frame_output = true;
    if (!s.ahead.empty()) frame_gap = std::min(frame_gap, s.gaps.threshold());
  }
  if (!std::isfinite(frame_gap)) frame_gap = std::max(1.0, 2.0 / cfg_.output.rate);  // no frame at all
  PoseClock clock;
  clock.t0 = clock.next = t0;
  clock.dt = 1.0 / cfg_.output.rate;
  double next_progress = 0.0;
  double last_frame_t = t0;
  bool frames_silent = false;
  int silences = 0;

  dropBeforeStart(t0, sum);
  record(sum);
  while (true) {
    double next_t = 0.0;
    Subscription* next = nextInTime(next_t);
    if (frame_output) {
      const double silence_t = last_frame_t + frame_gap;
      const bool silent = next ? next_t > silence_t : imu_->covers(silence_t);
      if (silent && !frames_silent) {
        frames_silent = true;
        const std::string msg = fmt::format(
            "no camera frame since t = {:.2f} s: poses are written at output.rate ({:g} Hz) until frames come back",
            last_frame_t, cfg_.output.rate);
        log_.log(LogLevel::Warn, "kernel", msg);
        if (++silences == 1) warnings_.push_back("kernel: " + msg);  // the summary names the first
      }
      if (frames_silent) {
        // The clock resumes after the state's time: the filter never propagates backwards.
        const double from = std::max(filter_->state().time, last_frame_t);
        while (clock.next <= from) clock.next = clock.t0 + static_cast<double>(++clock.steps) * clock.dt;
        writeClockPosesUntil(clock, next, next_t, sum);
      }
    } else {
      writeClockPosesUntil(clock, next, next_t, sum);
    }
    if (!next || !imu_->covers(next_t)) break;
    const MeasurementPtr m = next->pop();
    if (!deliver(*next, m, next_t, sum)) continue;
    // One pose per frame: a frame reaching two subscribers is recorded once (record() keeps one
    // pose per state time).
    if (frame_output && (m->type == mtype::kCamera || m->type == mtype::kFeatures)) {
      if (frames_silent) {
        log_.log(LogLevel::Info, "kernel",
                 fmt::format("camera frames are back at t = {:.2f} s: poses at each frame again", next_t));
        frames_silent = false;
      }
      last_frame_t = next_t;
      record(sum);
    }
    if (progress && t_end > t_begin) {
      const double f = (filter_->state().time - t_begin) / (t_end - t_begin);
      if (f >= next_progress) {
        progress(f);
        next_progress = f + 0.01;
      }
    }
  }
  // The tail after the last measurement (short: the output loop above walks the IMU otherwise).
  imu_->fillToEnd();
  filter_->propagateTo(imu_->lastTime());
  filter_->checkHealth("propagation");
  record(sum);
}

RunSummary Estimator::run(const std::function<void(double)>& progress) {
  if (!source_) open();
  const auto wall0 = std::chrono::steady_clock::now();
  RunSummary sum;
  last_pose_t_ = -std::numeric_limits<double>::infinity();
  // The IMU's span, for the progress fraction only: the loop itself ends where the IMU ends.
  const std::optional<StreamInfo> imu_info = source_->info(kImuStream);
  ImuSample first;
  imu_->get(0, first);
  const double t_begin = first.t;
  const double t_end = imu_info && std::isfinite(imu_info->last) ? imu_info->last : t_begin;
  try {
    if (!initialize(sum)) {
      sum.end_time = filter_->state().time;
      return sum;
    }
    loop(sum, progress, t_begin, t_end);
    finishPlugins(false);
  } catch (const RunError& e) {
    // Rebuilt here: the exception object may live in a plugin library.
    fail(sum, e.time, std::string(e.reason));
  } catch (const InputError& e) {
    throw InputError(std::string(e.what()));
  } catch (const std::exception& e) {
    fail(sum, filter_->state().time, fmt::format("a plugin threw: {}", e.what()));
  }
  if (!sum.ok) finishPlugins(true);
  sum.end_time = filter_->state().time;
  sum.report = report_;
  sum.setup = setup_;
  sum.warnings = warnings_;
  sum.report["imu.rejected"] = static_cast<double>(imu_guard_.rejected);
  sum.report["imu.gaps"] = static_cast<double>(imu_guard_.gaps);
  sum.updates = filter_->updateStats();
  sum.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (progress) progress(1.0);
  return sum;
}

}  // namespace dvio
