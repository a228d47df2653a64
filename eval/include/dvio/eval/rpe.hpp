// Relative pose error (RPE), as evo's `evo_rpe` defines it, and the KITTI odometry benchmark's
// segment drift (Geiger, Lenz & Urtasun 2012, devkit `evaluate_odometry`).
//
// For a pair of associated poses (i, j) with ground truth Q and (aligned) estimate P, both as
// SE(3) poses of the IMU in the global frame, the relative error is
//   E_ij = (Q_i⁻¹ Q_j)⁻¹ (P_i⁻¹ P_j),
// its translation part |t(E_ij)| (m) and its rotation angle ∠R(E_ij) (deg).  Both are invariant to
// any rigid transform of the estimate, so RPE measures local drift whatever the alignment (only a
// scale correction changes it).  Pairs are chosen by a delta in frames, seconds or metres of
// ground-truth path: consecutive non-overlapping pairs by default, every pose as a start with
// `all_pairs` (evo's `--delta`, `--delta_unit`, `--all_pairs`, `--delta_tol`).
//
// The KITTI table: for every associated pose as a start and every segment length L, the pose
// where the ground truth has travelled L further; the errors of the pair divided by L, averaged per
// L: translation in %, rotation in deg/100 m.
#pragma once

#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "dvio/eval/evaluate.hpp"

namespace dvio::eval {

enum class DeltaUnit { kFrames, kSeconds, kMetres };
/// "f" / "s" / "m" -> unit; anything else throws dvio::UsageError.
DeltaUnit parseDeltaUnit(const std::string& name);
const char* deltaUnitName(DeltaUnit unit);

struct RpeOptions {
  double delta = 1.0;  ///< evo's default: 1 frame
  DeltaUnit unit = DeltaUnit::kFrames;
  bool all_pairs = false;
  /// With all_pairs in s or m: a pair is kept when its span is within delta_tol * delta of delta
  /// (evo's relative --delta_tol, default 0.1).
  double delta_tol = 0.1;
  /// KITTI segment lengths (m); empty = chosen from the run's length (kittiSegmentLengths).
  std::vector<double> segments;
};

/// Summary statistics as evo prints them (std is the population standard deviation).
struct Stats {
  std::size_t n = 0;
  double rmse = std::numeric_limits<double>::quiet_NaN(), mean = rmse, median = rmse, std = rmse, min = rmse,
         max = rmse;
};
Stats statsOf(std::vector<double> v);

struct RpePair {
  std::size_t i = 0, j = 0;      ///< indices into EvalResult::poses
  double t_i = 0.0, t_j = 0.0;   ///< timestamps (s)
  double distance_i = 0.0;       ///< ground-truth distance travelled at the start (m)
  double length = 0.0;           ///< ground-truth path from i to j (m)
  double e_trans = 0.0;          ///< |t(E_ij)| (m)
  double e_rot_deg = 0.0;        ///< ∠R(E_ij) (deg)
};

/// One KITTI segment length.
struct RpeSegment {
  double length = 0.0;   ///< L (m)
  std::size_t n = 0;     ///< segments of that length in the run
  double trans_percent = std::numeric_limits<double>::quiet_NaN();      ///< mean |t(E)| / L * 100
  double rot_deg_per_100m = std::numeric_limits<double>::quiet_NaN();   ///< mean ∠R(E) / L * 100
};

struct RpeResult {
  RpeOptions options;
  std::vector<RpePair> pairs;
  Stats trans;  ///< of e_trans (m)
  Stats rot;    ///< of e_rot_deg (deg)
  std::vector<RpeSegment> segments;
  /// KITTI's overall figures: the mean over every segment of every length.
  double kitti_trans_percent = std::numeric_limits<double>::quiet_NaN();
  double kitti_rot_deg_per_100m = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::string> warnings;
};

/// Index pairs (i, j), i < j, of the poses by the delta (on the ground truth's times and path).
std::vector<std::pair<std::size_t, std::size_t>> rpePairIndices(const std::vector<PoseError>& poses,
                                                                const RpeOptions& options);
/// The same within each stretch between the gaps (associationGaps: the step after poses[k] for
/// each k listed, increasing), so that no pair spans a gap.
std::vector<std::pair<std::size_t, std::size_t>> rpePairIndices(const std::vector<PoseError>& poses,
                                                                const RpeOptions& options,
                                                                const std::vector<std::size_t>& gaps);

/// 1, 2 or 5 x 10^k, the largest step with 16 steps within the run: the lengths step, 2 step, ...,
/// 8 step, each at most half the run, so that every length has many start poses (10, 20, ... 80 m
/// on a 200 m run; KITTI's 100 ... 800 m on its kilometre-long sequences).  Empty below 1e-9 m.
std::vector<double> kittiSegmentLengths(double path_length);

/// RPE and KITTI segments over the aligned, associated poses of an ATE evaluation; no pair and no
/// segment spans a gap in the association (associationGaps).  A static run
/// (EvalResult::is_static) gets no segment table and a warning.  Throws dvio::UsageError on a
/// non-positive delta (or a non-integer one in frames).
RpeResult computeRpe(const EvalResult& ate, const RpeOptions& options = {});

/// Table of the RPE statistics and the segment drift; several estimates get a column each.
std::string formatRpeTable(const std::vector<RpeResult>& results, const std::vector<std::string>& labels);
/// The RPE figures as a JSON object (used in --json output and the saved summary).
std::string rpeToJson(const RpeResult& r, int digits = 9, const std::string& indent = "  ");

}  // namespace dvio::eval
