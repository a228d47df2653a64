// Absolute trajectory error (ATE) of an estimate against ground truth, as the paper reports it
// (Sec. V-B, Table II): poses associated by time, aligned over the first `align_window` seconds
// (90 s in the paper) and the alignment applied to the whole run.  Used by `dvio eval`, by
// `dvio run` (table at the end of a run) and by `dvio matrix` (Table II across cases).
#pragma once

#include <cstddef>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "dvio/eval/alignment.hpp"
#include "dvio/eval/association.hpp"
#include "dvio/measurement.hpp"
#include "dvio/runtime/trajectory_io.hpp"

namespace dvio::eval {

/// Frame in which the NEES compares the estimate with ground truth.
enum class NeesFrame {
  /// The filter's own frame: the estimate is moved by the yaw + translation that puts its first
  /// associated pose on the ground truth's, nothing else.  The filter defines its global frame at
  /// initialization (origin and yaw set, not estimated), so this is where its covariance applies.
  kInitialPose,
  /// The ATE alignment.  A fit over the errors absorbs part of them (an se3 fit over the first
  /// 90 s also tilts the run by its roll/pitch error), so the NEES it gives is not the filter's.
  kAlignment,
};

/// "initial" / "alignment" -> frame; anything else throws dvio::UsageError.
NeesFrame parseNeesFrame(const std::string& name);
const char* neesFrameName(NeesFrame frame);

struct EvalOptions {
  AlignMode align = kDefaultAlign;
  NeesFrame nees_frame = NeesFrame::kInitialPose;
  /// Alignment fitted on the pairs with t - t_first <= align_window (s); 0 = the whole run.
  double align_window = kDefaultAlignWindow;
  /// Below this distance (m) of the farthest ground-truth position from the first, a trajectory
  /// (or the alignment window) counts as static or nearly static: no drift percentage, no KITTI
  /// segments, and no rotation fitted to positions (the window then falls back to `origin`).  The
  /// largest distance from the start, unlike the path length, does not grow with the ground
  /// truth's own jitter (a motion-capture system at 200 Hz adds metres of "path" standing still).
  double min_travel = 1.0;
  /// Fewer poses than this in the alignment window give a warning (the fit rests on few points).
  std::size_t few_alignment_poses = 10;
  /// A step between consecutive associated poses longer than this many times their median step
  /// is a gap in the association (at least two poses missing there): reported, and no RPE pair or
  /// KITTI segment spans one.  Below 2, a regular rate beating against the other's (a pose paired
  /// every other time) would count.
  double gap_factor = 2.5;
  AssociationOptions association;
  /// Largest |t_cov - t_est| for a covariance row to belong to an estimated pose (s).  The run
  /// writes both files at the same instants, so this only absorbs the printed precision.
  double covariance_max_dt = 1e-4;
  /// Names used in error messages and in the table (the file paths, for `dvio eval`).
  std::string gt_name = "ground truth";
  std::string est_name = "estimate";
  std::string cov_name = "covariance";
};

/// Error of one associated pose after alignment.
struct PoseError {
  double t = 0.0;
  Vec3 p_gt = Vec3::Zero();
  Vec3 p_est = Vec3::Zero();  ///< aligned estimate
  Quat q_gt = Quat::Identity();
  Quat q_est = Quat::Identity();  ///< aligned estimate
  Vec3 e_p = Vec3::Zero();        ///< p_est - p_gt (global frame, m)
  double e_rot = 0.0;             ///< angle of R_gtᵀ R_est (rad)
  bool in_window = false;         ///< used to fit the alignment
  double distance = 0.0;          ///< ground-truth distance travelled since the first associated pose (m)
  double nees_p = std::numeric_limits<double>::quiet_NaN();  ///< NEES of this pose (when a covariance row matched)
  double nees_r = std::numeric_limits<double>::quiet_NaN();
  double errorXY() const { return e_p.head<2>().norm(); }
};

/// Normalized estimation error squared, mean over the poses that have a covariance row.  For a
/// consistent filter the expectation equals the degrees of freedom (3 each).
struct NeesResult {
  NeesFrame frame = NeesFrame::kInitialPose;
  std::size_t poses = 0;
  double position = std::numeric_limits<double>::quiet_NaN();
  double orientation = std::numeric_limits<double>::quiet_NaN();
};

struct EvalResult {
  EvalOptions options;
  std::size_t n_gt = 0, n_est = 0;
  std::size_t n_pairs = 0;  ///< associated poses (all metrics are over these)
  std::size_t n_align = 0;  ///< pairs inside the alignment window
  double t_first = 0.0, t_last = 0.0;
  /// The association's rule (nearest, reference or estimate interpolated) and the periods it was
  /// chosen from; how many pairs hold an interpolated pose.
  AssociationInfo association;
  std::size_t n_interpolated = 0;
  /// What could be scored: the reference's poses within the estimate's span and the estimate's
  /// within the reference's; and both spans (s).
  std::size_t n_gt_in_span = 0, n_est_in_span = 0;
  double gt_first = std::numeric_limits<double>::quiet_NaN(), gt_last = gt_first, est_first = gt_first,
         est_last = gt_first;
  /// The alignment actually applied: options.align, or kOrigin when the window is static.
  AlignMode align_used = kDefaultAlign;
  Similarity alignment;
  std::vector<PoseError> poses;

  double rmse_x = 0.0, rmse_y = 0.0, rmse_z = 0.0;
  double xy_paper = 0.0;     ///< the paper's "RMSE(X-Y)": (rmse_x + rmse_y) / 2
  double rmse_planar = 0.0;  ///< sqrt(mean(dx² + dy²))
  double rmse_3d = 0.0, mean_3d = 0.0;
  double max_3d = 0.0, t_max_3d = 0.0;
  double rmse_rot_deg = 0.0, max_rot_deg = 0.0;
  double final_error_3d = 0.0, final_error_xy = 0.0;
  double path_length = 0.0;  ///< ground-truth distance travelled over the associated poses (m)
  double extent = 0.0;       ///< farthest ground-truth position from the first associated one (m)
  bool is_static = false;    ///< extent < options.min_travel
  /// final_error_3d / path_length; NaN when the trajectory is static.
  double drift_percent = std::numeric_limits<double>::quiet_NaN();

  bool has_nees = false;
  NeesResult nees;

  /// Non-fatal caveats about the figures (an se3/sim3 fit on a nearly straight window, a static
  /// trajectory, few poses in the alignment window, gaps in the association, a reference that
  /// starts late or ends early, fewer than half the poses that could be scored), in that order;
  /// the table and the JSON carry them.
  std::vector<std::string> warnings;
};

/// Indices k of the associated poses after which the association has a gap: the step from
/// poses[k] to poses[k + 1] is longer than gap_factor times the median step (EvalOptions).  Empty
/// for fewer than 3 poses.
std::vector<std::size_t> associationGaps(const std::vector<PoseError>& poses, double gap_factor);

/// A reference that starts or ends this far (s) beyond the estimate's span, or beyond
/// kAutoGapPeriods of its own periods when those are longer, is reported.
inline constexpr double kCoverageSlack = 1.0;

/// Below this ratio of the second to the largest principal variance of the window's ground-truth
/// positions, an se3/sim3 fit is flagged: the rotation about the path is then set by noise.
inline constexpr double kStraightWindowRatio = 1e-3;

/// Associates, aligns and measures.  `cov` (optional) holds the estimate's marginal pose
/// covariances for NEES.  Throws dvio::InputError naming the trajectory at fault when nothing
/// overlaps in time, when the alignment window holds too few poses, or when a covariance is bad.
EvalResult evaluate(const std::vector<StampedPose>& gt, const std::vector<StampedPose>& est,
                    const EvalOptions& options = {}, const std::vector<PoseCovariance>* cov = nullptr);

/// The same evaluation as the poses stream in, with memory flat in the run's length (issue 24):
/// `dvio run` feeds each pose as it is written, and the ground truth is pulled from `next_gt` as
/// far as the poses need it.  Only the alignment window is held (the fit needs all of its pairs;
/// the first `align_window` seconds), then every pair is measured and accumulated as it is
/// associated; the association's gap check keeps the distinct step lengths with their counts
/// (a handful for the run's fixed-rate pose clock) for its exact median.  `evaluate` is this class
/// fed from vectors, so both give the same figures bit for bit.  With align_window 0 (the whole
/// run) the window is the run, and the memory is the run's.
class StreamingEvaluator {
 public:
  /// `next_gt` gives the ground truth in increasing time, false at its end.  `keep_poses` fills
  /// EvalResult::poses (plots, saved results); `with_covariance`: the poses come with their
  /// covariances and the NEES is computed.
  StreamingEvaluator(const EvalOptions& options, std::function<bool(StampedPose&)> next_gt, bool keep_poses,
                     bool with_covariance);
  ~StreamingEvaluator();
  StreamingEvaluator(const StreamingEvaluator&) = delete;
  StreamingEvaluator& operator=(const StreamingEvaluator&) = delete;
  /// The next estimated pose (increasing time) and its covariance (null: none at its time).
  /// Never throws: what is wrong (bad ground truth, stamps not increasing) is thrown by finish().
  void add(const StampedPose& est, const PoseCovariance* cov = nullptr);
  /// Reads the rest of the ground truth (it is counted); done by finish() too.  Throws what the
  /// ground truth's reader threw (a bad line of its file).
  void drainGroundtruth();
  std::size_t groundtruthCount() const;  ///< samples read so far
  std::size_t estimateCount() const;
  /// The result, exactly as evaluate() on the whole trajectories; its errors are evaluate()'s.
  EvalResult finish();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Human-readable table: one labelled metric per line with its unit, columns aligned.
std::string formatTable(const EvalResult& r);
/// Several estimates against the same ground truth: one column per estimate, headed by `labels`
/// (same length as `results`), the per-estimate association and alignment listed above.
std::string formatTable(const std::vector<EvalResult>& results, const std::vector<std::string>& labels);
/// The same figures as a JSON object (NaN -> null); keys carry the unit (e.g. "rmse_x_m").
/// `digits` significant digits (9 on screen); 0 = the shortest text that reads back exactly (saved results).
std::string toJson(const EvalResult& r, int digits = 9);
/// "se3 over the first 90 s (900 poses): yaw ..., translation (...) m": the alignment used and
/// its parameters, as the table prints it.
std::string describeAlignment(const EvalResult& r);
/// "nearest, |dt| <= 0.02 s", or which trajectory was interpolated at whose stamps, across which
/// gaps, and how many pairs: the association used, as the table's poses line prints it.
std::string describeAssociation(const EvalResult& r);

/// Helpers shared by the eval tables and JSON writers (rpe.cpp, results_io.cpp).
std::string formatNumber(double v, int decimals);  ///< fixed decimals, "n/a" when not finite
std::string jsonNumber(double v, int digits = 9);  ///< %.{digits}g (0: shortest exact), "null" when not finite
std::string jsonString(const std::string& s);

}  // namespace dvio::eval
