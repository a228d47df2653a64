// The DVL-aided feature enhancer (paper §IV): a buffer of DVL point clouds and the per-feature
// procedure — anchor frame, the m clouds nearest in time, Algorithm 1 for each in that order, and
// the depth scaling z_a / z_b with the first cloud that bounds the feature.  Header-only and free of
// the plugin machinery so that tests drive it directly; the plugin (dvl_enhancer.cpp) feeds it the
// kernel's clones, extrinsics and beam ranges.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "dvio/roles.hpp"
#include "dvio/state.hpp"
#include "enhancer_geometry.hpp"

namespace dvio::enhancer {

struct EnhancerOptions {
  int clouds = 4;                 ///< m: clouds nearest in time to the anchor that are tried
  double buffer_seconds = 10.0;   ///< clouds older than this (behind the newest) are dropped
  MatchOptions match;
};

/// Outcome for one feature (the first cloud that bounds it wins; otherwise the most telling reason).
enum class FeatureVerdict {
  Enhanced,
  NoAnchor,          ///< no observation at a clone of the window, or the feature is behind the anchor
  NoClouds,          ///< the buffer is empty
  OutsideCloneSpan,  ///< every candidate cloud lies outside the clone window's time span
  Hole,              ///< the candidate clouds in the span were all rejected by σ_z
  NotBounded,        ///< no candidate cloud bounds the feature
};

inline const char* toString(FeatureVerdict v) {
  switch (v) {
    case FeatureVerdict::Enhanced: return "enhanced";
    case FeatureVerdict::NoAnchor: return "no_anchor";
    case FeatureVerdict::NoClouds: return "no_clouds";
    case FeatureVerdict::OutsideCloneSpan: return "outside_clone_span";
    case FeatureVerdict::Hole: return "hole";
    case FeatureVerdict::NotBounded: return "not_bounded";
  }
  return "?";
}

struct FeatureResult {
  FeatureVerdict verdict = FeatureVerdict::NoAnchor;
  double anchor_time = std::numeric_limits<double>::quiet_NaN();
  Vec2 uv = Vec2::Constant(std::numeric_limits<double>::quiet_NaN());  ///< normalized coordinate in the anchor
  double z_b = std::numeric_limits<double>::quiet_NaN();  ///< depth before (triangulated), anchor camera
  double z_a = std::numeric_limits<double>::quiet_NaN();  ///< depth from the DVL cloud (Enhanced only)
  double cloud_time = std::numeric_limits<double>::quiet_NaN();
};

struct EnhancerStatistics {
  long clouds_received = 0, clouds_incomplete = 0;
  long features = 0, enhanced = 0;
  long no_anchor = 0, no_clouds = 0, outside_span = 0, hole = 0, not_bounded = 0;
  long cloud_trials = 0, cloud_holes = 0;  ///< per (feature, cloud) trial
  double sum_abs_depth_change = 0.0;       ///< Σ |z_a − z_b| over enhanced features (m)
};

/// Extrinsics the enhancer needs, refreshed by the plugin from meta.yaml or the estimated
/// calibration variables before every feature.
struct EnhancerExtrinsics {
  Transform imu_T_dvl;  ///< ^I_D R, ^I p_D
  Transform imu_T_cam;  ///< ^I_C R, ^I p_C
};

class FeatureEnhancer {
 public:
  explicit FeatureEnhancer(const EnhancerOptions& o = {}) { setOptions(o); }
  void setOptions(const EnhancerOptions& o) {
    opt_ = o;
    candidates_.reserve(static_cast<size_t>(std::max(o.clouds, 1)));
  }
  const EnhancerOptions& options() const { return opt_; }

  /// Adds a cloud (time-ordered arrival: the kernel delivers measurements in time order) and drops
  /// the ones older than buffer_seconds behind it.
  void addCloud(const DvlCloud& c) {
    ++stats_.clouds_received;
    if (!buffer_.empty() && c.t < buffer_.back().t) {
      // Out of order (should not happen): keep the buffer sorted.
      buffer_.insert(std::upper_bound(buffer_.begin(), buffer_.end(), c,
                                      [](const DvlCloud& a, const DvlCloud& b) { return a.t < b.t; }),
                     c);
    } else {
      buffer_.push_back(c);
    }
    const double keep_from = buffer_.back().t - opt_.buffer_seconds;
    while (!buffer_.empty() && buffer_.front().t < keep_from) buffer_.pop_front();
  }
  void countIncompleteCloud() {
    ++stats_.clouds_received;
    ++stats_.clouds_incomplete;
  }
  const std::deque<DvlCloud>& buffer() const { return buffer_; }

  /// Anchor frame (§IV.A): among the feature's observations at clones of the window, the one whose
  /// normalized coordinate is nearest the optical axis (smallest |(u, v)|).  Returns its time, or NaN.
  static double anchorTime(const FeatureEstimate& f, const std::map<double, PoseVarConstPtr>& clones) {
    double best_t = std::numeric_limits<double>::quiet_NaN(), best = std::numeric_limits<double>::infinity();
    for (const auto& [t, uv] : f.observations) {
      if (!clones.count(t)) continue;
      const double r2 = uv.squaredNorm();
      if (r2 < best) {
        best = r2;
        best_t = t;
      }
    }
    return best_t;
  }

  /// Indices into the buffer of the m clouds nearest in time to t, nearest first.
  const std::vector<size_t>& nearestClouds(double t) {
    candidates_.clear();
    const size_t m = static_cast<size_t>(std::max(opt_.clouds, 0));
    if (buffer_.empty() || m == 0) return candidates_;
    // Two-pointer walk outwards from t over the time-sorted buffer.
    size_t hi = static_cast<size_t>(std::lower_bound(buffer_.begin(), buffer_.end(), t,
                                                     [](const DvlCloud& c, double x) { return c.t < x; }) -
                                    buffer_.begin());
    size_t lo = hi;  // buffer_[lo - 1] is the next candidate below
    while (candidates_.size() < m && (lo > 0 || hi < buffer_.size())) {
      const double dl = lo > 0 ? t - buffer_[lo - 1].t : std::numeric_limits<double>::infinity();
      const double dh = hi < buffer_.size() ? buffer_[hi].t - t : std::numeric_limits<double>::infinity();
      if (dh <= dl) {
        candidates_.push_back(hi++);
      } else {
        candidates_.push_back(--lo);
      }
    }
    return candidates_;
  }

  /// The whole §IV procedure for one triangulated feature; on success f.p_G is moved along the
  /// anchor bearing to the DVL depth.  Marks f.refined / f.refined_by only when it changed p_G.
  FeatureResult refine(FeatureEstimate& f, const State& s, const EnhancerExtrinsics& ext, const std::string& who) {
    ++stats_.features;
    FeatureResult res = enhance(f, s.clones(), ext);
    switch (res.verdict) {
      case FeatureVerdict::Enhanced:
        ++stats_.enhanced;
        stats_.sum_abs_depth_change += std::abs(res.z_a - res.z_b);
        f.refined = true;
        f.refined_by = who;
        break;
      case FeatureVerdict::NoAnchor: ++stats_.no_anchor; break;
      case FeatureVerdict::NoClouds: ++stats_.no_clouds; break;
      case FeatureVerdict::OutsideCloneSpan: ++stats_.outside_span; break;
      case FeatureVerdict::Hole: ++stats_.hole; break;
      case FeatureVerdict::NotBounded: ++stats_.not_bounded; break;
    }
    return res;
  }

  const EnhancerStatistics& statistics() const { return stats_; }

 private:
  FeatureResult enhance(FeatureEstimate& f, const std::map<double, PoseVarConstPtr>& clones, const EnhancerExtrinsics& ext) {
    FeatureResult res;
    const double ta = anchorTime(f, clones);
    if (!std::isfinite(ta)) return res;
    const PoseVarConstPtr& anchor = clones.at(ta);
    res.anchor_time = ta;
    res.uv = f.observations.at(ta);
    // Anchor camera pose in G: R_CtoG = R_ItoG ^I_C R, ^G p_C = ^G p_I + R_ItoG ^I p_C.
    Transform G_T_cam;
    G_T_cam.R = anchor->R_ItoG() * ext.imu_T_cam.R;
    G_T_cam.p = anchor->p() + anchor->R_ItoG() * ext.imu_T_cam.p;
    res.z_b = G_T_cam.applyInverse(f.p_G).z();
    if (!(res.z_b > 0.0) || !std::isfinite(res.z_b)) return res;  // NoAnchor: not in front of it

    const std::vector<size_t>& cand = nearestClouds(ta);
    if (cand.empty()) {
      res.verdict = FeatureVerdict::NoClouds;
      return res;
    }
    bool any_in_span = false, any_not_hole = false;
    for (size_t idx : cand) {
      const DvlCloud& c = buffer_[idx];
      const std::optional<Pose> pose = poseAtTime(clones, c.t);  // Algorithm 1 step 1 (Eq. 9)
      if (!pose) continue;
      any_in_span = true;
      ++stats_.cloud_trials;
      const CloudMatch m = matchCloud(c, *pose, ext.imu_T_dvl, G_T_cam, res.uv, opt_.match);
      if (m.verdict == CloudVerdict::Hole) {
        ++stats_.cloud_holes;
        continue;
      }
      any_not_hole = true;
      if (m.verdict != CloudVerdict::Bounds || !(m.z_a > 0.0) || !std::isfinite(m.z_a)) continue;
      // The first cloud that bounds the feature wins (§IV.A); scale along the anchor bearing (§IV.B).
      res.z_a = m.z_a;
      res.cloud_time = c.t;
      f.p_G = scaleToDepth(f.p_G, G_T_cam, m.z_a);
      res.verdict = FeatureVerdict::Enhanced;
      return res;
    }
    res.verdict = !any_in_span ? FeatureVerdict::OutsideCloneSpan
                               : (!any_not_hole ? FeatureVerdict::Hole : FeatureVerdict::NotBounded);
    return res;
  }

  EnhancerOptions opt_;
  std::deque<DvlCloud> buffer_;
  std::vector<size_t> candidates_;
  EnhancerStatistics stats_;
};

}  // namespace dvio::enhancer
