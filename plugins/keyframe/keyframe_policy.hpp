// Keyframe selection and marginalization (paper §III.F, Fig. 3) as a clone policy, header-only so
// that tests/plugins_keyframe compiles exactly the code the plugin runs.
//
// A frame becomes a keyframe clone when (i) at least `min_features` features are tracked in it,
// (ii) the filter's current position has moved at least `min_translation` from the last keyframe
// clone (the DVL-IMU estimate: a hovering vehicle adds no clones and so no degenerate short
// baselines), and (iii) at least `min_lost_ratio` of the features are gone (the scene changed).
// The ratio is computed in floating point: the published implementation divided integers, which
// made it 0 or 1.  The first frame (an empty window) always becomes a keyframe.
//
// What (iii) compares with is `lost_reference`.  The paper's text says "the previous frame"; at
// 15 Hz and 0.4 m/s a frame loses ~1-3 % of its features to the edge of a 1-2 m footprint, so a
// frame-to-frame 10 % loss (LostReference::Frame) only happens on tracking failures and almost no
// keyframe is ever made.  LostReference::Keyframe (the default) takes the fraction lost since the
// last keyframe, as in the keyframe-based SLAM the paper follows (ORB-SLAM's "tracks fewer than 90 %
// of the reference keyframe's points": the published "scene ratio 0.9").  From the frame-to-frame
// counts a FrameSummary carries, it is the survival product 1 − Π_i (1 − lost_i / previous_i) over
// the frames since the last keyframe: exact when every feature is equally likely to be lost, and
// counting features born after the keyframe like the keyframe's own.
//
// When the window holds more than `max_keyframes` clones, the oldest leaves it; its features are
// updated with their measurements at the oldest and the second-latest keyframes only (the two
// poses of Fig. 3), and the second-latest stays in the window so that features first seen there
// keep their measurement for a later, fuller update.
#pragma once

#include <algorithm>
#include <cmath>
#include <iterator>

#include "dvio/roles.hpp"
#include "dvio/state.hpp"

namespace dvio::keyframe {

enum class TranslationMode { Horizontal, ThreeD };
enum class LostReference { Keyframe, Frame };

struct KeyframeOptions {
  int min_features = 50;        ///< tracked features a keyframe needs
  double min_translation = 0.1; ///< m since the last keyframe
  TranslationMode translation_mode = TranslationMode::Horizontal;
  double min_lost_ratio = 0.1;  ///< fraction of the features no longer tracked
  LostReference lost_reference = LostReference::Keyframe;
  int max_keyframes = 15;       ///< window size (the published setting: 15)
};

struct KeyframeStatistics {
  long frames = 0, keyframes = 0, marginalizations = 0;
  // A rejected frame can fail several criteria; each failure is counted.
  long too_few_features = 0, too_little_translation = 0, too_little_scene_change = 0;
};

/// Lost fraction of the previous frame's features, in floating point.  With no features in the
/// previous frame everything in this one is new: the scene changed completely (1).
inline double lostRatio(const FrameSummary& f) {
  if (f.previous <= 0) return 1.0;
  return static_cast<double>(f.lost) / static_cast<double>(f.previous);
}

/// Translation between two positions in G: horizontal (x, y) or 3D.
inline double translation(const Vec3& a, const Vec3& b, TranslationMode mode) {
  const Vec3 d = a - b;
  return mode == TranslationMode::Horizontal ? d.head<2>().norm() : d.norm();
}

class KeyframePolicy final : public ClonePolicy {
 public:
  explicit KeyframePolicy(const KeyframeOptions& o = {}) : opt_(o) {}
  void setOptions(const KeyframeOptions& o) { opt_ = o; }
  const KeyframeOptions& options() const { return opt_; }

  bool acceptFrame(const FrameSummary& f, const State& s) override {
    ++stats_.frames;
    survival_ *= 1.0 - std::min(1.0, lostRatio(f));
    if (s.clones().empty()) return accept();  // the first frame: nothing to compare with
    bool ok = true;
    if (f.tracked < opt_.min_features) {
      ++stats_.too_few_features;
      ok = false;
    }
    // The last keyframe is the newest clone (this policy makes every clone); its position is the
    // filter's current estimate of it, compared with the current IMU position.
    const Vec3& last = s.clones().rbegin()->second->p();
    if (translation(s.imu.p->value(), last, opt_.translation_mode) < opt_.min_translation) {
      ++stats_.too_little_translation;
      ok = false;
    }
    if (lostFraction(f) < opt_.min_lost_ratio) {
      ++stats_.too_little_scene_change;
      ok = false;
    }
    return ok ? accept() : false;
  }

  bool needsMarginalization(const State& s) const override {
    return static_cast<int>(s.clones().size()) > opt_.max_keyframes;
  }

  /// Fig. 3: remove the oldest; update its features with the oldest and second-latest keyframes.
  MarginalizationPlan planMarginalization(const State& s) override {
    MarginalizationPlan plan;
    const auto& c = s.clones();
    if (c.empty()) return plan;
    ++stats_.marginalizations;
    plan.remove_time = c.begin()->first;
    plan.measurement_times.push_back(c.begin()->first);
    if (c.size() >= 3) plan.measurement_times.push_back(std::prev(c.end(), 2)->first);
    return plan;
  }

  const KeyframeStatistics& statistics() const { return stats_; }

  /// The fraction criterion (iii) compares with min_lost_ratio for frame f (after acceptFrame has
  /// seen f): this frame's loss, or the loss accumulated since the last keyframe.
  double lostFraction(const FrameSummary& f) const {
    return opt_.lost_reference == LostReference::Frame ? lostRatio(f) : 1.0 - survival_;
  }

 private:
  bool accept() {
    ++stats_.keyframes;
    survival_ = 1.0;
    return true;
  }

  KeyframeOptions opt_;
  KeyframeStatistics stats_;
  double survival_ = 1.0;  ///< Π (1 − lost/previous) since the last keyframe
};

}  // namespace dvio::keyframe
