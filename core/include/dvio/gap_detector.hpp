// The one gap detector of dvio: when a stream goes silent and when it comes back.  The kernel
// watches every subscribed stream with it (samples arriving), and a plugin whose samples can
// arrive without being usable watches its usable ones with it (dvl_velocity: flagged or sentinel
// samples during a loss of bottom lock).
//
//   GapDetector g(1.0);                       // silent after 1 s without a sample
//   if (auto gap = g.sample(t)) log("back at " + t + " after " + gap->length + " s");
//   if (g.silentSince(t)) log("went silent at " + g.last());   // once per silence
//
// GapRule is the one rule for what a gap is, used wherever dvio judges one (the kernel's dropout
// watch, the IMU guard, propagation across IMU gaps, `dvio info`): a stream's period is the median
// of its steps, and a step longer than `periods` periods (ten), and than `floor` seconds, is a gap.
#pragma once

#include <algorithm>
#include <cstddef>
#include <limits>
#include <optional>
#include <vector>

namespace dvio {

struct GapRule {
  double periods = 10.0;  ///< a gap is longer than this many periods ...
  double floor = 0.0;     ///< ... and than this many seconds (the slower streams: 1 s)

  /// The period of a stream: the median of its steps (the upper one of an even count), 0 without.
  static double period(std::vector<double> steps) {
    if (steps.empty()) return 0.0;
    const auto mid = steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2);
    std::nth_element(steps.begin(), mid, steps.end());
    return *mid;
  }
  /// The steps between the first `max_steps` + 1 stamps (a period needs only the start of a stream).
  template <class Stamps, class Time>
  static std::vector<double> firstSteps(const Stamps& stamps, std::size_t max_steps, Time time) {
    std::vector<double> dts;
    for (std::size_t i = 1; i < stamps.size() && dts.size() < max_steps; ++i)
      dts.push_back(time(stamps[i]) - time(stamps[i - 1]));
    return dts;
  }
  /// The gap threshold of a stream of this period (s).
  double threshold(double period) const { return std::max(floor, periods * period); }
  /// The gap threshold of a stream with these steps: `floor` without steps.
  double thresholdOfSteps(std::vector<double> steps) const {
    return steps.empty() ? floor : threshold(period(std::move(steps)));
  }
  /// Whether `step` (s) is a gap under `threshold` (a threshold of 0 or less judges nothing).
  static bool isGap(double step, double threshold) { return threshold > 0.0 && step > threshold; }
};

class GapDetector {
 public:
  struct Gap {
    double from = 0.0;    ///< the last sample before the gap
    double to = 0.0;      ///< the sample that ended it
    double length = 0.0;  ///< to − from
  };

  explicit GapDetector(double threshold = std::numeric_limits<double>::infinity()) : threshold_(threshold) {}
  void setThreshold(double threshold) { threshold_ = threshold; }
  double threshold() const { return threshold_; }

  /// A sample at t.  Returns the gap it ends: the previous sample lies more than threshold()
  /// before t, or silentSince() had reported the silence.
  std::optional<Gap> sample(double t) {
    std::optional<Gap> g;
    if (have_last_ && (silent_ || t - last_ > threshold_)) {
      g = Gap{last_, t, t - last_};
      ++gaps_;
      longest_ = std::max(longest_, g->length);
    }
    have_last_ = true;
    silent_ = false;
    last_ = t;
    return g;
  }

  /// True once per silence: at time t (no usable sample) the last sample lies more than
  /// threshold() behind.
  bool silentSince(double t) {
    if (silent_ || !have_last_ || !(t - last_ > threshold_)) return false;
    silent_ = true;
    return true;
  }

  bool silent() const { return silent_; }
  bool started() const { return have_last_; }
  double last() const { return last_; }      ///< time of the last sample
  long gaps() const { return gaps_; }         ///< gaps that ended
  double longest() const { return longest_; }  ///< the longest gap that ended (s)

 private:
  double threshold_;
  bool have_last_ = false, silent_ = false;
  double last_ = 0.0, longest_ = 0.0;
  long gaps_ = 0;
};

}  // namespace dvio
