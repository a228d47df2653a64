// The one gap detector of dvio: when a stream goes silent and when it comes back.  The kernel
// watches every subscribed stream with it (samples arriving), and a plugin whose samples can
// arrive without being usable watches its usable ones with it (dvl_velocity: flagged or sentinel
// samples during a loss of bottom lock).
//
//   GapDetector g(1.0);                       // silent after 1 s without a sample
//   if (auto gap = g.sample(t)) log("back at " + t + " after " + gap->length + " s");
//   if (g.silentSince(t)) log("went silent at " + g.last());   // once per silence
#pragma once

#include <algorithm>
#include <limits>
#include <optional>

namespace dvio {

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
