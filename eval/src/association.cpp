#include "dvio/eval/association.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace dvio::eval {
namespace {

void requireIncreasing(const std::vector<StampedPose>& v, const char* what) {
  for (std::size_t i = 1; i < v.size(); ++i)
    if (!(v[i].t > v[i - 1].t))
      throw std::invalid_argument(std::string("associate: the ") + what + " timestamps must increase (index " +
                                  std::to_string(i) + ").");
}

}  // namespace

StampedPose interpolatePose(const StampedPose& a, const StampedPose& b, double t) {
  StampedPose out;
  out.t = t;
  const double span = b.t - a.t;
  const double u = span > 0.0 ? std::clamp((t - a.t) / span, 0.0, 1.0) : 0.0;
  out.p = (1.0 - u) * a.p + u * b.p;
  out.q = a.q.slerp(u, b.q).normalized();  // Eigen's slerp takes the shorter arc
  return out;
}

std::vector<PosePair> associate(const std::vector<StampedPose>& gt, const std::vector<StampedPose>& est,
                                const AssociationOptions& options) {
  requireIncreasing(gt, "ground-truth");
  requireIncreasing(est, "estimate");
  std::vector<PosePair> pairs;
  if (gt.empty() || est.empty()) return pairs;
  pairs.reserve(est.size());
  // Index of the ground-truth sample used by the last nearest-neighbour pair, to keep each
  // ground-truth sample for one estimate only (evo: unique matches).
  std::size_t last_gt = gt.size();
  std::size_t j = 0;  // first gt sample with t >= est time (monotone since est is sorted)
  for (std::size_t i = 0; i < est.size(); ++i) {
    const double t = est[i].t;
    while (j < gt.size() && gt[j].t < t) ++j;
    if (options.interpolate && j < gt.size() && j > 0 && gt[j].t > t &&
        gt[j].t - gt[j - 1].t <= options.max_interpolation_gap) {
      pairs.push_back({t, interpolatePose(gt[j - 1], gt[j], t), est[i], i});
      last_gt = gt.size();
      continue;
    }
    // Nearest of the two neighbours gt[j-1] (before t) and gt[j] (at or after t).
    std::size_t k = gt.size();
    double best = std::numeric_limits<double>::infinity();
    if (j < gt.size() && gt[j].t - t < best) {
      best = gt[j].t - t;
      k = j;
    }
    if (j > 0 && t - gt[j - 1].t < best) {
      best = t - gt[j - 1].t;
      k = j - 1;
    }
    // 1e-9 s slack: stamps printed with 6 decimals must not miss the tolerance by rounding.
    if (k == gt.size() || best > options.max_dt + 1e-9) continue;
    const double dt = best;
    if (k == last_gt && !pairs.empty()) {
      // Same ground-truth sample as the previous estimate: keep the closer of the two.
      if (dt < std::abs(pairs.back().gt.t - pairs.back().t)) pairs.back() = {t, gt[k], est[i], i};
      continue;
    }
    pairs.push_back({t, gt[k], est[i], i});
    last_gt = k;
  }
  return pairs;
}

}  // namespace dvio::eval
