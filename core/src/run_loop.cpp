// The event loop of a run: from the initial state to the end of the IMU, the streams merged by
// StreamMerger, the state propagated to each measurement's due time and the measurement handed
// to its plugin; dropouts and late measurements reported; poses written at each camera frame or
// at output.rate.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>

#include "dvio/error.hpp"
#include "dvio/runtime/estimator.hpp"

namespace dvio {

void Estimator::dropBeforeStart(double t0, RunSummary& sum) {
  for (auto& s : merger_.subscriptions()) {
    if (s.plugin == host_.initPlugin()) {
      s.finish();  // the initializer is done
      continue;
    }
    while (s.head() && s.headDue() < t0) {
      s.pop();
      ++sum.streams[s.key()].before_init;
    }
  }
}

void Estimator::writeClockPosesUntil(PoseClock& clock, const Subscription* next, double next_t, RunSummary& sum) {
  // "t <= the last IMU stamp" is imu_->covers(t): the IMU is read ahead only as far as needed.
  while ((!next || clock.next <= next_t) && imu_->covers(clock.next)) {
    filter_->propagateTo(clock.next);
    filter_->checkHealth("propagation");
    record(sum);
    clock.advance();
  }
}

bool Estimator::deliver(Subscription& sub, const MeasurementPtr& m, double t, RunSummary& sum) {
  auto& st = sum.streams[sub.key()];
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

void Estimator::fail(RunSummary& sum, double t, const std::string& reason) {
  sum.ok = false;
  sum.fail_time = t;
  sum.failure = reason;
  log_.log(LogLevel::Error, "kernel", fmt::format("run failed at t = {:.2f} s: {}", sum.fail_time, sum.failure));
}

namespace {
bool isFrame(const std::string& type) { return type == mtype::kCamera || type == mtype::kFeatures; }

/// Poses are written at each camera frame when a plugin consumes frames, else at output.rate.
/// The frame clock never holds the output hostage (issue 26): while no frame has come for longer
/// than the frame stream's dropout threshold (GapDetector: 10 frame periods, at least 1 s), the
/// poses are written at output.rate, until frames come back.
struct FramePacing {
  bool frame_output = false;  ///< a plugin consumes frames: one pose per frame
  double gap = std::numeric_limits<double>::infinity();
  double last_frame_t = 0.0;
  bool silent = false;
  int silences = 0;
};
}  // namespace

void Estimator::loop(RunSummary& sum, const std::function<void(double)>& progress, double t_begin, double t_end) {
  const double t0 = filter_->state().time;
  FramePacing frames;
  for (const auto& s : merger_.subscriptions()) {
    if (s.plugin == host_.initPlugin() || !isFrame(s.type)) continue;
    frames.frame_output = true;
    if (!s.ahead.empty()) frames.gap = std::min(frames.gap, s.gaps.threshold());
  }
  if (!std::isfinite(frames.gap)) frames.gap = std::max(1.0, 2.0 / cfg_.output.rate);  // no frame at all
  frames.last_frame_t = t0;
  PoseClock clock;
  clock.start(t0, cfg_.output.rate);
  double next_progress = 0.0;

  dropBeforeStart(t0, sum);
  record(sum);
  while (true) {
    double next_t = 0.0;
    Subscription* next = merger_.next(next_t);
    if (frames.frame_output) {
      const double silence_t = frames.last_frame_t + frames.gap;
      const bool silent = next ? next_t > silence_t : imu_->covers(silence_t);
      if (silent && !frames.silent) {
        frames.silent = true;
        const std::string msg = fmt::format(
            "no camera frame since t = {:.2f} s: poses are written at output.rate ({:g} Hz) until frames come back",
            frames.last_frame_t, cfg_.output.rate);
        log_.log(LogLevel::Warn, "kernel", msg);
        if (++frames.silences == 1) warnings_.push_back("kernel: " + msg);  // the summary names the first
      }
      if (frames.silent) {
        clock.skipTo(std::max(filter_->state().time, frames.last_frame_t));
        writeClockPosesUntil(clock, next, next_t, sum);
      }
    } else {
      writeClockPosesUntil(clock, next, next_t, sum);
    }
    if (!next || !imu_->covers(next_t)) break;
    const MeasurementPtr m = next->pop();
    if (!deliver(*next, m, next_t, sum)) continue;
    // One pose per frame: a frame reaching two subscribers is recorded once (PoseRecorder keeps
    // one pose per state time).
    if (frames.frame_output && isFrame(m->type)) {
      if (frames.silent) {
        log_.log(LogLevel::Info, "kernel",
                 fmt::format("camera frames are back at t = {:.2f} s: poses at each frame again", next_t));
        frames.silent = false;
      }
      frames.last_frame_t = next_t;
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
  poses_.restart();
  // The IMU's span, for the progress fraction only: the loop itself ends where the IMU ends.
  const std::optional<StreamInfo> imu_info = source_->info(kImuStream);
  ImuSample first;
  imu_->get(0, first);
  const double t_begin = first.t;
  const double t_end = imu_info && std::isfinite(imu_info->last) ? imu_info->last : t_begin;
  bool initializer_gave_up = false;
  try {
    behindPluginBoundary([&] {
      if (!initialize(sum)) {
        initializer_gave_up = true;
        return;
      }
      loop(sum, progress, t_begin, t_end);
      host_.finish(*this, false);
    });
  } catch (const RunError& e) {
    fail(sum, e.time, std::string(e.reason));
  } catch (const InputError&) {
    throw;  // a host copy (the plugin boundary), so it may leave
  } catch (const std::exception& e) {
    fail(sum, filter_->state().time, fmt::format("a plugin threw: {}", e.what()));
  }
  sum.end_time = filter_->state().time;
  if (initializer_gave_up) return sum;  // it said why (Plugin::finish)
  if (!sum.ok) host_.finish(*this, true);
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
