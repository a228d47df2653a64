// Feature database of the visual MSCKF: for each feature id the observations recorded at clone times
// (normalized undistorted coordinates, and pixels for drawing).  Both inputs feed it: the image front
// end (its own ids) and simulated tracks from features.csv (the simulator's ids).
#pragma once

#include <Eigen/Core>
#include <map>
#include <unordered_map>
#include <vector>

namespace dvio::visual {

struct FeatureTrack {
  long id = 0;
  /// clone time -> normalized undistorted (u, v)
  std::map<double, Eigen::Vector2d> observations;
  /// last time the front end saw it (any frame, clone or not)
  double last_seen = 0.0;
  /// frames in which the front end tracked it, since it was first detected
  int frames_tracked = 0;
};

class FeatureDatabase {
 public:
  /// Records that `id` was tracked in a frame at `t`; with `store` (the frame became a clone at
  /// time t) the observation is kept for the update.
  void observe(long id, double t, const Eigen::Vector2d& uv, bool store);

  const FeatureTrack* find(long id) const;
  size_t size() const { return tracks_.size(); }
  const std::unordered_map<long, FeatureTrack>& tracks() const { return tracks_; }

  /// Ids of the features not seen in the frame at `t` (their track ended), with stored observations.
  std::vector<long> lostBefore(double t) const;
  /// Ids with a stored observation at clone time `t`.
  std::vector<long> seenAt(double t) const;

  /// Removes a feature and returns its track length (frames tracked).
  int erase(long id);
  /// Drops every stored observation of `id` (it stays alive for future frames).
  void clearObservations(long id);
  /// Drops the observation at clone time `t` from every feature.
  void removeCloneTime(double t);
  /// Drops every stored observation whose time is not in `valid_times` (clones that left the window).
  void retainCloneTimes(const std::vector<double>& valid_times);

 private:
  std::unordered_map<long, FeatureTrack> tracks_;
};

}  // namespace dvio::visual
