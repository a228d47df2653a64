// Association of estimated and ground-truth (reference) poses by timestamp.
//
// Three rules, chosen from the two trajectories' rates (issue 26 item 4):
//  - nearest (evo's `--t_max_diff`): every estimated pose is paired with the reference pose nearest
//    in time, if it lies within a tolerance; a reference pose serves at most one estimate (the
//    nearest);
//  - reference interpolated (`--interpolate`): the reference is interpolated at the estimate's time
//    (linear in position, slerp in orientation) where two reference samples bracket it within the
//    interpolation gap limit, else the nearest rule;
//  - estimate interpolated: when the reference is sparser than the estimate (a 1 Hz post-processed
//    INS solution against a 10 Hz filter output), the estimate is interpolated at the reference's
//    stamps where two estimated poses bracket one within the gap limit, else the nearest rule, so
//    every reference pose inside the estimate's span is scored.  A nearest pair of a sparse
//    reference would leave most of it unscored (151 of 379 poses at 0.02 s on the A-KIT seg1).
// The rule is chosen once the median periods of the first kRateProbeSteps steps of both are known;
// the estimates before that are held (a few seconds of poses).
#pragma once

#include <cstddef>
#include <exception>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "dvio/measurement.hpp"

namespace dvio::eval {

enum class AssociationMode {
  kNearest,               ///< each estimate with the nearest reference pose within max_dt
  kInterpolateReference,  ///< the reference interpolated at the estimate's stamps
  kInterpolateEstimate,   ///< the estimate interpolated at the reference's stamps (the reference is sparser)
};
/// "nearest", "reference interpolated", "estimate interpolated".
const char* associationModeName(AssociationMode mode);

/// max_interpolation_gap: this value means "kAutoGapPeriods times the reference's median period".
inline constexpr double kAutoInterpolationGap = -1.0;
inline constexpr double kAutoGapPeriods = 3.0;
/// The reference counts as sparser than the estimate when its median period is more than this
/// many times the estimate's: equal rates (with jitter) keep the nearest rule, as evo pairs them.
inline constexpr double kSparserReference = 1.2;
/// Steps of each trajectory whose median decides the rule.
inline constexpr std::size_t kRateProbeSteps = 20;

struct AssociationOptions {
  /// Largest |t_est - t_gt| accepted for a nearest-neighbour pair (s).  evo's default is 0.01 s;
  /// 0.02 s keeps a 15 Hz camera-rate estimate paired with a 100 Hz (or slower) ground truth.
  double max_dt = 0.02;
  /// Interpolate the reference at the estimate's time when two reference samples bracket it (when
  /// the reference is sparser than the estimate, the estimate is interpolated instead, always).
  bool interpolate = false;
  /// Longest span (s) between the two samples an interpolation uses: two reference samples
  /// (reference interpolated) or two estimated poses (estimate interpolated); wider spans fall back
  /// to the nearest rule.  kAutoInterpolationGap (the default): kAutoGapPeriods times the
  /// reference's median period; 0: never interpolate (evo's nearest rule alone).
  double max_interpolation_gap = kAutoInterpolationGap;
};

/// "auto" -> kAutoInterpolationGap, "0" -> 0, a number of seconds >= 0; anything else throws
/// dvio::UsageError naming `option`.
double parseInterpolationGap(const std::string& text, const std::string& option = "--max-interpolation-gap");
/// "auto" or the seconds, as parseInterpolationGap reads them.
std::string interpolationGapText(double gap);

/// What the association did (once it has chosen).
struct AssociationInfo {
  AssociationMode mode = AssociationMode::kNearest;
  double reference_period = std::numeric_limits<double>::quiet_NaN();  ///< median of its first steps (s)
  double estimate_period = std::numeric_limits<double>::quiet_NaN();
  double interpolation_gap = 0.0;  ///< the limit applied (s); 0 when nothing is interpolated
};

/// The rule for two trajectories of these median periods (NaN: unknown, e.g. one pose).
AssociationInfo chooseAssociation(const AssociationOptions& options, double reference_period, double estimate_period);

/// One associated pair.  `t` is the time the pair is measured at: the estimate's stamp (nearest,
/// reference interpolated) or the reference's (estimate interpolated); `gt` and `est` are the
/// samples (or the interpolated poses) paired there.
struct PosePair {
  double t = 0.0;
  StampedPose gt;
  StampedPose est;
  /// Index of the estimated pose in its trajectory; for an interpolated estimate the nearer of the
  /// two it was interpolated from (whose covariance the NEES uses).
  std::size_t est_index = 0;
  bool interpolated = false;  ///< gt or est is an interpolation, not a sample
};

/// The association as the estimates stream in (dvio run): the reference is pulled from `next_gt`
/// only as far as the estimates have come.  Pairs come out in increasing time, each once no later
/// estimate can change it.
class StreamingAssociator {
 public:
  StreamingAssociator(const AssociationOptions& options, std::function<bool(StampedPose&)> next_gt);
  ~StreamingAssociator();
  StreamingAssociator(const StreamingAssociator&) = delete;
  StreamingAssociator& operator=(const StreamingAssociator&) = delete;

  /// The next estimate; its stamp must exceed the previous one's (std::invalid_argument otherwise,
  /// as are reference stamps that do not increase).  Appends the pairs now final to `out`.
  void add(const StampedPose& est, std::vector<PosePair>& out);
  /// No more estimates: appends the remaining pairs and reads (counts) the rest of the reference.
  /// Calling it again does nothing.
  void finish(std::vector<PosePair>& out);

  /// The smallest estimate index a pair still to come may carry (pairs come in increasing index).
  std::size_t oldestPendingEstimate() const;
  const AssociationInfo& info() const;  ///< final after finish()
  std::size_t referenceCount() const;   ///< reference samples read so far
  std::size_t estimateCount() const;
  double referenceFirst() const, referenceLast() const, estimateFirst() const, estimateLast() const;
  /// After finish(): reference samples within [first, last] estimate stamp, and estimates within
  /// [first, last] reference stamp: the poses that could be scored.
  std::size_t referenceInEstimateSpan() const;
  std::size_t estimateInReferenceSpan() const;
  /// What `next_gt` threw (a bad line of the reference's file), if anything; the reference then
  /// counts as ended there.
  std::exception_ptr referenceFault() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Pairs `est` with `gt` by the rules above.  Both must have strictly increasing timestamps
/// (std::invalid_argument otherwise; readTum guarantees it).  The result is in increasing time;
/// `info` (optional) receives the rule used.
std::vector<PosePair> associate(const std::vector<StampedPose>& gt, const std::vector<StampedPose>& est,
                                const AssociationOptions& options = {}, AssociationInfo* info = nullptr);

/// Pose at time t by linear/slerp interpolation between samples a and b (t within them).
StampedPose interpolatePose(const StampedPose& a, const StampedPose& b, double t);

}  // namespace dvio::eval
