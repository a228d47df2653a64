// The run's pose output: the poses (and their covariance) the estimator records, kept in the
// summary and/or streamed to a sink, and the clock of output.rate that paces them when no camera
// frames do.
#pragma once

#include <functional>
#include <limits>
#include <vector>

#include "dvio/state.hpp"
#include "dvio/runtime/trajectory_io.hpp"

namespace dvio {

/// The pose clock of output.rate: next = t0 + steps·dt, so that it advances even where t0 + dt
/// rounds to t0 (an epoch of 3e13 s in ns-derived seconds).
struct PoseClock {
  double t0 = 0.0, dt = 0.1, next = 0.0;
  long steps = 0;
  void start(double t, double rate) {
    t0 = next = t;
    dt = 1.0 / rate;
    steps = 0;
  }
  void advance() { next = t0 + static_cast<double>(++steps) * dt; }
  /// Advances past `t` (the clock resumes after the state's time: the filter never goes back).
  void skipTo(double t) {
    while (next <= t) advance();
  }
};

class PoseRecorder {
 public:
  using Sink = std::function<void(const StampedPose&, const PoseCovariance&)>;
  void setSink(Sink sink) { sink_ = std::move(sink); }
  /// Whether every pose is kept (false: a sink streams them out and memory stays flat).
  void setKeep(bool keep) { keep_ = keep; }
  /// A new run: no pose recorded yet.
  void restart() { last_t_ = -std::numeric_limits<double>::infinity(); }
  /// Records the state's pose.  Within 1 us of the last pose is the same pose: TUM files carry
  /// microseconds, and readers (dvio eval, evo) require increasing stamps.  `count` counts the
  /// poses recorded, kept or not.  False when skipped.
  bool record(const State& s, long& count, std::vector<StampedPose>& poses, std::vector<PoseCovariance>& covariances);

 private:
  Sink sink_;
  bool keep_ = true;
  double last_t_ = -std::numeric_limits<double>::infinity();
};

}  // namespace dvio
