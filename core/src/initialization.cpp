// The initialization phase: the initializer plugin gets the IMU and its streams until it gives
// an initial state, which the filter starts from.
#include <fmt/format.h>

#include <optional>

#include "dvio/error.hpp"
#include "dvio/runtime/estimator.hpp"

namespace dvio {

bool Estimator::caseUses(const std::string& type) const {
  // The initializer takes only the streams of the sensors the case includes (those a sensor
  // plugin subscribes to), so that an IMU + camera case stays one even on a dataset with a DVL.
  for (const auto& [plugin, t] : pending_subs_)
    if (plugin != host_.initPlugin() && t == type) return true;
  return false;
}

std::string Estimator::initializerStreams(const RunSummary& sum) const {
  std::string used = "imu", ignored;
  for (const auto& [plugin, type] : pending_subs_) {
    if (plugin != host_.initPlugin()) continue;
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

bool Estimator::initialize(RunSummary& sum) {
  if (!host_.initPlugin())
    throw InputError(fmt::format("{}: no initializer configured (add 'init: {{ type: dvl_imu_init }}').", cfg_.file));
  Plugin* const plugin = host_.initPlugin();
  Initializer* init = plugin->asInitializer();
  // The initializer's streams merged with the IMU under the one time rule (stream_merger.hpp):
  // a measurement comes after the IMU samples up to its due time, with the state's clock there.
  size_t i = 0;
  ImuSample sample;
  std::optional<InitialState> st;
  while (!st) {
    double due = 0.0;
    Subscription* next = merger_.next(due, plugin);
    const bool imu_left = imu_->get(i, sample);
    if (!imu_left && !next) break;
    if (imu_left && (!next || sample.t <= due)) {
      init->addImu(sample);
      filter_->state().time = sample.t;
      imu_->release(sample.t);
      ++i;
    } else {
      const MeasurementPtr m = next->pop();
      filter_->state().time = due;
      plugin->onMeasurement(*m, *this);
      ++sum.streams[next->key()].processed;
    }
    st = init->tryInitialize();
  }
  setup_.push_back(initializerStreams(sum));
  sum.setup = setup_;
  if (!st) {
    plugin->finish(*this);  // its reason, and what to set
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

}  // namespace dvio
