// Association of estimated and ground-truth poses by timestamp, as evo does (`--t_max_diff`):
// every estimated pose is paired with the ground-truth pose nearest in time, if it lies within a
// tolerance; a ground-truth pose serves at most one estimate (the nearest).  Optionally the ground
// truth is interpolated at the estimate's time instead (linear in position, slerp in orientation).
#pragma once

#include <cstddef>
#include <vector>

#include "dvio/measurement.hpp"

namespace dvio::eval {

struct AssociationOptions {
  /// Largest |t_est - t_gt| accepted for a nearest-neighbour pair (s).  evo's default is 0.01 s;
  /// 0.02 s keeps a 15 Hz camera-rate estimate paired with a 100 Hz (or slower) ground truth.
  double max_dt = 0.02;
  /// Interpolate the ground truth at the estimate's time when two ground-truth samples bracket it.
  bool interpolate = false;
  /// Longest ground-truth gap (s) across which interpolation is trusted; wider gaps fall back to
  /// the nearest-neighbour rule.
  double max_interpolation_gap = 1.0;
};

/// One associated pair.  `t` is the estimate's timestamp; `gt` is the ground-truth sample (or the
/// interpolated ground truth) paired with it.
struct PosePair {
  double t = 0.0;
  StampedPose gt;
  StampedPose est;
  std::size_t est_index = 0;  ///< index of the estimate in its trajectory
};

/// Pairs `est` with `gt`.  Both must have strictly increasing timestamps (std::invalid_argument
/// otherwise; readTum guarantees it).  The result is in increasing time.
std::vector<PosePair> associate(const std::vector<StampedPose>& gt, const std::vector<StampedPose>& est,
                                const AssociationOptions& options = {});

/// Ground truth at time t by linear/slerp interpolation between samples i and i+1 (t within them).
StampedPose interpolatePose(const StampedPose& a, const StampedPose& b, double t);

}  // namespace dvio::eval
