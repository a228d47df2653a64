#include "dvio/runtime/imu_guard.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>

#include "dvio/error.hpp"
#include "dvio/gap_detector.hpp"
#include "dvio/runtime/time_sanity.hpp"

namespace dvio {

namespace {
/// At most this many rejected samples are named one by one; the rest are counted.
constexpr long kNamedRejections = 10;
/// The IMU's gap rule: ten periods, without the 1 s floor of the slower streams.
constexpr GapRule kRule{10.0, 0.0};

const char* implausible(const ImuSample& s, const ImuLimits& l) {
  if (!s.w.allFinite() || !s.a.allFinite() || !std::isfinite(s.t)) return "a non-finite value";
  if (s.w.cwiseAbs().maxCoeff() > l.gyro_range) return "an angular rate beyond the gyro's range";
  if (s.a.cwiseAbs().maxCoeff() > l.accel_range) return "a specific force beyond the accelerometer's range";
  return nullptr;
}
}  // namespace

namespace {

class GuardedImuReader final : public ImuReader {
 public:
  GuardedImuReader(ImuReaderPtr inner, const ImuLimits& limits, bool stop_on_gap, std::string file, Logger& log,
                   ImuGuardStats* stats)
      : inner_(std::move(inner)), limits_(limits), stop_(stop_on_gap), file_(std::move(file)), log_(log), st_(stats) {}
  ~GuardedImuReader() override { summarize(); }

  bool next(ImuSample& s) override {
    if (!primed_) prime();
    if (head_ < ahead_.size()) {
      s = ahead_[head_].s;
      origin_ = ahead_[head_].o;
      ++head_;
      if (head_ == ahead_.size()) {
        ahead_.clear();
        ahead_.shrink_to_fit();
        head_ = 0;
      }
    } else if (readPlausible(s)) {
      origin_ = inner_->origin();
    } else {
      summarize();
      return false;
    }
    checkGap(s);
    return true;
  }
  Origin origin() const override { return origin_; }

 private:
  struct Ahead {
    ImuSample s;
    Origin o;
  };
  /// Next plausible sample of the inner reader; the implausible ones are named and counted.
  bool readPlausible(ImuSample& s) {
    while (inner_->next(s)) {
      ++row_;
      const char* why = implausible(s, limits_);
      if (!why) return true;
      ++st_->rejected;
      if (st_->rejected <= kNamedRejections)
        log_.log(LogLevel::Warn, "imu",
                 fmt::format("{}, data row {}: sample at t = {:.6f} s rejected: {} (range {:g} rad/s, {:g} m/s^2 per "
                             "axis; config imu.gyro_range, imu.accel_range)",
                             file_, row_, s.t, why, limits_.gyro_range, limits_.accel_range));
    }
    return false;
  }
  /// The nominal period from the first steps (the one gap rule, GapRule: 10 periods, without the
  /// 1 s floor of the slower streams).
  void prime() {
    primed_ = true;
    ahead_.reserve(kAhead);
    ImuSample s;
    while (ahead_.size() < kAhead && readPlausible(s)) ahead_.push_back({s, inner_->origin()});
    if (ahead_.size() < 3) return;  // too short to judge gaps
    const std::vector<double> dts = GapRule::firstSteps(ahead_, ahead_.size(), [](const auto& a) { return a.s.t; });
    threshold_ = kRule.thresholdOfSteps(dts);
  }
  void checkGap(const ImuSample& s) {
    const double dt = s.t - last_t_;
    last_t_ = s.t;
    if (!GapRule::isGap(dt, threshold_)) return;
    ++st_->gaps;
    st_->longest_gap = std::max(st_->longest_gap, dt);
    const double period = threshold_ / kRule.periods;
    const std::string msg = fmt::format("{}: the IMU is silent from t = {:.6f} s to t = {:.6f} s ({:.3f} s, {:.0f} "
                                        "periods of {:.4g} s)",
                                        file_, s.t - dt, s.t, dt, dt / period, period);
    if (stop_) throw InputError(msg + "; the run stops (filter.imu_gap: stop).");
    log_.log(LogLevel::Warn, "imu", msg + "; the filter propagates across it on the IMU's noise model");
  }
  void summarize() {
    if (summarized_ || st_->rejected <= kNamedRejections) return;
    summarized_ = true;
    log_.log(LogLevel::Warn, "imu", fmt::format("{}: {} implausible samples rejected in all", file_, st_->rejected));
  }

  static constexpr size_t kAhead = 51;
  ImuReaderPtr inner_;
  ImuLimits limits_;
  bool stop_;
  std::string file_;
  Logger& log_;
  ImuGuardStats* st_;
  std::vector<Ahead> ahead_;
  size_t head_ = 0;
  bool primed_ = false, summarized_ = false;
  long row_ = 0;
  double threshold_ = 0.0;
  double last_t_ = std::numeric_limits<double>::quiet_NaN();
  Origin origin_;
};

}  // namespace

ImuReaderPtr guardedImuReader(ImuReaderPtr inner, const ImuLimits& limits, bool stop_on_gap, std::string file,
                              Logger& log, ImuGuardStats* stats) {
  return std::make_unique<GuardedImuReader>(std::move(inner), limits, stop_on_gap, std::move(file), log, stats);
}

}  // namespace dvio
