#include "visual_msckf/feature_database.hpp"

#include <algorithm>

namespace dvio::visual {

void FeatureDatabase::observe(long id, double t, const Eigen::Vector2d& uv, bool store) {
  FeatureTrack& f = tracks_[id];
  f.id = id;
  f.last_seen = t;
  ++f.frames_tracked;
  if (store) f.observations[t] = uv;
}

const FeatureTrack* FeatureDatabase::find(long id) const {
  auto it = tracks_.find(id);
  return it == tracks_.end() ? nullptr : &it->second;
}

std::vector<long> FeatureDatabase::lostBefore(double t) const {
  std::vector<long> ids;
  for (const auto& [id, f] : tracks_)
    if (f.last_seen < t) ids.push_back(id);
  std::sort(ids.begin(), ids.end());  // deterministic order (unordered_map iteration is not)
  return ids;
}

std::vector<long> FeatureDatabase::seenAt(double t) const {
  std::vector<long> ids;
  for (const auto& [id, f] : tracks_)
    if (f.observations.count(t)) ids.push_back(id);
  std::sort(ids.begin(), ids.end());
  return ids;
}

int FeatureDatabase::erase(long id) {
  auto it = tracks_.find(id);
  if (it == tracks_.end()) return 0;
  const int n = it->second.frames_tracked;
  tracks_.erase(it);
  return n;
}

void FeatureDatabase::clearObservations(long id) {
  auto it = tracks_.find(id);
  if (it != tracks_.end()) it->second.observations.clear();
}

void FeatureDatabase::removeCloneTime(double t) {
  for (auto& [id, f] : tracks_) f.observations.erase(t);
}

void FeatureDatabase::retainCloneTimes(const std::vector<double>& valid_times) {
  for (auto& [id, f] : tracks_) {
    for (auto it = f.observations.begin(); it != f.observations.end();) {
      if (std::find(valid_times.begin(), valid_times.end(), it->first) == valid_times.end())
        it = f.observations.erase(it);
      else
        ++it;
    }
  }
}

}  // namespace dvio::visual
