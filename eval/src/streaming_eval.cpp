// The ATE as the poses stream in (StreamingEvaluator, evaluate.hpp): the association of
// association.cpp (StreamingAssociator, one pose at a time), the alignment fitted once its window
// has closed, the errors and the NEES accumulated pair by pair.
// evaluate() feeds it from vectors, so there is one implementation of the figures.
#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <deque>
#include <exception>
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>

#include "dvio/error.hpp"
#include "dvio/eval/evaluate.hpp"

namespace dvio::eval {

namespace {
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

// Yaw + translation that puts the first estimated pose on the first ground-truth pose: the
// filter's initial frame expressed in the ground truth's (see NeesFrame::kInitialPose).
Similarity initialFrame(const PosePair& first) {
  Similarity f;
  const double dyaw = yawOf(first.gt.q.toRotationMatrix() * first.est.q.toRotationMatrix().transpose());
  f.R = Eigen::AngleAxisd(dyaw, Vec3::UnitZ()).toRotationMatrix();
  f.t = first.gt.p - f.R * first.est.p;
  return f;
}

/// A pair with the covariance of its estimate (when the run gave one).
struct Pair {
  PosePair p;
  std::optional<PoseCovariance> cov;
};
}  // namespace

struct StreamingEvaluator::Impl {
  EvalOptions o;
  bool keep_poses = false, with_cov = false;
  std::exception_ptr fault;  ///< the first error of add(), thrown by finish()
  // ---- the association (association.cpp), and the covariances of the estimates it may still pair
  std::unique_ptr<StreamingAssociator> assoc;
  std::deque<std::pair<std::size_t, std::optional<PoseCovariance>>> covs;
  std::vector<PosePair> out;  ///< pairs handed over by the associator, reused
  bool drained = false;
  // ---- pairs
  std::size_t n_pairs = 0, n_interpolated = 0;
  std::optional<PosePair> first;
  double t_last = 0.0, extent = 0.0;
  std::map<double, std::size_t> steps;  ///< step between consecutive pairs -> count
  double prev_t = 0.0, worst_step = -1.0, worst_t = 0.0;
  // ---- the alignment window, then the measured pairs
  std::vector<Pair> window;
  bool window_closed = false;
  std::exception_ptr window_fault;
  AlignMode align_used = AlignMode::kNone;
  Similarity alignment, nees_frame;
  std::size_t n_align = 0, n_window = 0;
  std::vector<std::string> warn_straight, warn_static_window, warn_few;
  std::size_t measured = 0;
  double sx = 0, sy = 0, sz = 0, s3 = 0, sum3 = 0, srot = 0, max_3d = 0, t_max_3d = 0, max_rot_deg = 0;
  double path_length = 0;
  Vec3 prev_gt_p = Vec3::Zero();
  PoseError last_error;
  std::vector<PoseError> poses;
  double sum_p = 0, sum_r = 0;
  std::size_t n_nees = 0;
  std::exception_ptr nees_fault;

  /// The pairs the associator gave: each with the covariance of its estimate, then finalized.
  void takePairs() {
    for (PosePair& p : out) {
      while (!covs.empty() && covs.front().first < p.est_index) covs.pop_front();
      std::optional<PoseCovariance> c;
      if (!covs.empty() && covs.front().first == p.est_index) c = covs.front().second;
      finalize(Pair{std::move(p), std::move(c)});
    }
    out.clear();
    // Covariances no pair to come can use (the estimates before the oldest still pending).
    const std::size_t oldest = assoc->oldestPendingEstimate();
    while (!covs.empty() && covs.front().first < oldest) covs.pop_front();
  }
  void finalize(Pair&& pr);
  void closeWindow();
  void measure(const Pair& pr);
  EvalResult result();
};

// A pair that no later estimate can replace: counted, its step kept, then held in the alignment
// window or measured.
void StreamingEvaluator::Impl::finalize(Pair&& pr) {
  const PosePair& p = pr.p;
  if (!first) first = p;
  n_interpolated += p.interpolated ? 1 : 0;
  if (n_pairs > 0) {
    const double step = p.t - prev_t;
    ++steps[step];
    if (step > worst_step) {  // the first of the longest steps, as evaluate() reports it
      worst_step = step;
      worst_t = prev_t;
    }
  }
  prev_t = t_last = p.t;
  extent = std::max(extent, (p.gt.p - first->gt.p).norm());
  ++n_pairs;
  if (!window_closed && o.align_window > 0.0 && p.t - first->t > o.align_window + 1e-9) closeWindow();
  if (window_closed)
    measure(pr);
  else
    window.push_back(std::move(pr));
}

// The alignment over the window's pairs (evaluate.hpp: fitted on the first align_window seconds,
// applied to the whole run), its warnings, then the window's pairs measured.
void StreamingEvaluator::Impl::closeWindow() {
  window_closed = true;
  std::vector<Vec3> win_est, win_gt;
  double win_extent = 0.0;
  for (const Pair& w : window) {
    win_est.push_back(w.p.est.p);
    win_gt.push_back(w.p.gt.p);
    win_extent = std::max(win_extent, (w.p.gt.p - first->gt.p).norm());
  }
  align_used = o.align;
  const bool fits_rotation = o.align == AlignMode::kSe3 || o.align == AlignMode::kSim3 || o.align == AlignMode::kPosYaw;
  const int need = minimumAlignmentPoses(o.align);
  if (static_cast<int>(win_est.size()) < need) {
    window_fault = std::make_exception_ptr(InputError(fmt::format(
        "{}: only {} associated pose(s) lie in the alignment window (the first {} s), but {} alignment needs at "
        "least {}.",
        o.est_name, win_est.size(), o.align_window, alignModeName(o.align), need)));
    return;
  }
  const bool static_window = fits_rotation && win_extent < o.min_travel;
  if (!static_window && (o.align == AlignMode::kSe3 || o.align == AlignMode::kSim3)) {
    // The paper's window is the start of a straight transect: nearly collinear points leave the
    // rotation about the path to the noise (Umeyama's rank condition barely holds).
    Vec3 mu = Vec3::Zero();
    for (const Vec3& p : win_gt) mu += p;
    mu /= static_cast<double>(win_gt.size());
    Mat3 scatter = Mat3::Zero();
    for (const Vec3& p : win_gt) scatter.noalias() += (p - mu) * (p - mu).transpose();
    const Vec3 lambda = Eigen::SelfAdjointEigenSolver<Mat3>(scatter).eigenvalues();  // ascending
    if (lambda(1) < kStraightWindowRatio * lambda(2))
      warn_straight.push_back(fmt::format(
          "the ground truth in the alignment window is nearly a straight line (second/first principal variance "
          "{:.1e}), so the {} rotation about it is poorly determined; posyaw or a longer window is safer.",
          lambda(2) > 0.0 ? lambda(1) / lambda(2) : 0.0, alignModeName(o.align)));
  }
  if (static_window) {
    // A rotation fitted to positions that do not move is fitted to noise: take the first pose's
    // orientation instead (evo's --align_origin).
    align_used = AlignMode::kOrigin;
    warn_static_window.push_back(fmt::format(
        "the ground truth in the alignment window moves at most {:.3f} m (below {:g} m), so no {} rotation is "
        "fitted to it: the estimate is aligned by its first pose (origin) instead.",
        win_extent, o.min_travel, alignModeName(o.align)));
  }
  n_align = align_used == AlignMode::kNone ? 0 : align_used == AlignMode::kOrigin ? 1 : win_est.size();
  if (align_used != AlignMode::kNone && align_used != AlignMode::kOrigin && win_est.size() < o.few_alignment_poses)
    warn_few.push_back(fmt::format(
        "only {} poses lie in the alignment window (the first {:g} s), so the {} fit rests on few points; a longer "
        "--align-window is safer.",
        win_est.size(), o.align_window, alignModeName(align_used)));
  try {
    if (align_used != AlignMode::kOrigin)
      alignment = align(align_used, win_est, win_gt);
    else if (o.align == AlignMode::kPosYaw)  // keep posyaw's promise: no roll or pitch moved
      alignment = initialFrame(*first);
    else
      alignment = alignOrigin(first->est.p, first->est.q, first->gt.p, first->gt.q);
  } catch (const InputError& e) {
    window_fault = std::make_exception_ptr(InputError(o.est_name + ": " + e.what()));
    return;
  }
  nees_frame = o.nees_frame == NeesFrame::kInitialPose ? initialFrame(*first) : alignment;
  n_window = align_used == AlignMode::kNone ? 0 : n_align;
  for (const Pair& w : window) measure(w);
  window.clear();
  window.shrink_to_fit();
}

// One pair's errors after the alignment, and its NEES (Bar-Shalom, Li & Kirubarajan 2001; the
// consistency figure OpenVINS reports): position e_pᵀ P_pos⁻¹ e_p with the covariance carried
// through the frame change (s² R P Rᵀ); orientation θᵀ P_rot⁻¹ θ with θ = Log(R̂ᵀ R), the
// IMU-frame error of R = R̂ Exp(θ) (docs/conventions.md), which a global rotation leaves unchanged.
void StreamingEvaluator::Impl::measure(const Pair& pr) {
  if (window_fault) return;
  const PosePair& p = pr.p;
  PoseError e;
  e.t = p.t;
  e.p_gt = p.gt.p;
  e.q_gt = p.gt.q;
  e.p_est = alignment.apply(p.est.p);
  e.q_est = alignment.apply(p.est.q);
  e.e_p = e.p_est - e.p_gt;
  e.e_rot = Eigen::AngleAxisd(e.q_gt.conjugate() * e.q_est).angle();  // in [0, π]
  e.in_window = measured < n_window;
  sx += e.e_p.x() * e.e_p.x();
  sy += e.e_p.y() * e.e_p.y();
  sz += e.e_p.z() * e.e_p.z();
  const double n3 = e.e_p.norm();
  s3 += n3 * n3;
  sum3 += n3;
  srot += e.e_rot * e.e_rot;
  if (n3 > max_3d) {
    max_3d = n3;
    t_max_3d = e.t;
  }
  max_rot_deg = std::max(max_rot_deg, e.e_rot * kRadToDeg);
  if (measured > 0) path_length += (p.gt.p - prev_gt_p).norm();
  prev_gt_p = p.gt.p;
  e.distance = path_length;
  ++measured;
  if (with_cov && pr.cov && !nees_fault) {
    const PoseCovariance& c = *pr.cov;
    const Mat3& R = nees_frame.R;
    const Mat3 P_pos = nees_frame.s * nees_frame.s * R * c.P_pos * R.transpose();
    const Eigen::LLT<Mat3> llt_p(P_pos);
    const Eigen::LLT<Mat3> llt_r(c.P_rot);
    if (!P_pos.allFinite() || llt_p.info() != Eigen::Success) {
      nees_fault = std::make_exception_ptr(InputError(
          fmt::format("{}: the position covariance at t = {:.6f} s is not positive definite.", o.cov_name, c.t)));
    } else if (!c.P_rot.allFinite() || llt_r.info() != Eigen::Success) {
      nees_fault = std::make_exception_ptr(InputError(
          fmt::format("{}: the orientation covariance at t = {:.6f} s is not positive definite.", o.cov_name, c.t)));
    } else {
      const Vec3 e_p = nees_frame.apply(p.est.p) - p.gt.p;
      e.nees_p = e_p.dot(llt_p.solve(e_p));
      sum_p += e.nees_p;
      const Vec3 theta = logQuat(nees_frame.apply(p.est.q).conjugate() * p.gt.q);
      e.nees_r = theta.dot(llt_r.solve(theta));
      sum_r += e.nees_r;
      ++n_nees;
    }
  }
  last_error = e;
  if (keep_poses) poses.push_back(e);
}

EvalResult StreamingEvaluator::Impl::result() {
  EvalResult r;
  r.options = o;
  r.n_gt = assoc->referenceCount();
  r.n_est = assoc->estimateCount();
  r.n_pairs = n_pairs;
  r.association = assoc->info();
  r.n_interpolated = n_interpolated;
  r.n_gt_in_span = assoc->referenceInEstimateSpan();
  r.n_est_in_span = assoc->estimateInReferenceSpan();
  r.gt_first = assoc->referenceFirst();
  r.gt_last = assoc->referenceLast();
  r.est_first = assoc->estimateFirst();
  r.est_last = assoc->estimateLast();
  r.t_first = first->t;
  r.t_last = t_last;
  r.extent = extent;
  r.is_static = extent < o.min_travel;
  r.align_used = align_used;
  r.alignment = alignment;
  r.n_align = n_align;
  r.warnings = warn_straight;
  if (r.is_static)
    r.warnings.push_back(fmt::format(
        "the ground truth is static or nearly static (it moves at most {:.3f} m from its first pose, below {:g} m), "
        "so no drift percentage is given.",
        extent, o.min_travel));
  for (const auto* w : {&warn_static_window, &warn_few}) r.warnings.insert(r.warnings.end(), w->begin(), w->end());
  // Gaps in the association: steps much longer than the typical one (the estimate stopped, or
  // no ground truth lay near it), over which no error is measured.  The median is the step of
  // rank (n-1)/2 among the n - 1 steps, as std::nth_element picks it.
  if (n_pairs >= 3) {
    const std::size_t rank = (n_pairs - 1) / 2;
    std::size_t seen = 0;
    double median = 0.0;
    for (const auto& [step, count] : steps) {
      seen += count;
      if (seen > rank) {
        median = step;
        break;
      }
    }
    const double limit = o.gap_factor * median;
    std::size_t n_gaps = 0;
    for (auto it = steps.upper_bound(limit); it != steps.end(); ++it) n_gaps += it->second;
    if (n_gaps > 0)
      r.warnings.push_back(fmt::format(
          "the association has {} gap(s) longer than {:g} times the median step of {:.3f} s (the longest {:.2f} s, "
          "from t = {:.2f} s), over which no error is measured and no RPE pair or segment reaches.",
          n_gaps, o.gap_factor, median, worst_step, worst_t));
  }
  // Coverage: a reference that starts after the estimate or ends before it leaves that part of
  // the run unscored; so does an association that pairs fewer than half of what it could.
  const double slack = std::max(kCoverageSlack, std::isfinite(r.association.reference_period)
                                                    ? kAutoGapPeriods * r.association.reference_period
                                                    : 0.0);
  if (r.gt_first > r.est_first + slack)
    r.warnings.push_back(fmt::format(
        "the ground truth starts {:.1f} s after the estimate (at t = {:.2f} s, the estimate at t = {:.2f} s), so the "
        "estimate from {:.2f} to {:.2f} s is not scored.",
        r.gt_first - r.est_first, r.gt_first, r.est_first, r.est_first, r.gt_first));
  if (r.gt_last < r.est_last - slack)
    r.warnings.push_back(fmt::format(
        "the ground truth ends {:.1f} s before the estimate (at t = {:.2f} s, the estimate at t = {:.2f} s), so the "
        "estimate from {:.2f} to {:.2f} s is not scored.",
        r.est_last - r.gt_last, r.gt_last, r.est_last, r.gt_last, r.est_last));
  {
    const bool by_reference = r.n_gt_in_span <= r.n_est_in_span;
    const std::size_t could = by_reference ? r.n_gt_in_span : r.n_est_in_span;
    if (2 * n_pairs < could)
      r.warnings.push_back(fmt::format(
          "only {} of the {} {} poses within the {}'s span ({:.2f} to {:.2f} s) are scored, fewer than half ({}); a "
          "wider --t-max-diff or --max-interpolation-gap scores more.",
          n_pairs, could, by_reference ? "ground-truth" : "estimated", by_reference ? "estimate" : "ground truth",
          by_reference ? r.est_first : r.gt_first, by_reference ? r.est_last : r.gt_last,
          associationModeName(r.association.mode)));
  }
  const double n = static_cast<double>(n_pairs);
  r.rmse_x = std::sqrt(sx / n);
  r.rmse_y = std::sqrt(sy / n);
  r.rmse_z = std::sqrt(sz / n);
  r.xy_paper = 0.5 * (r.rmse_x + r.rmse_y);  // paper Table II: (0.39 + 1.82) / 2 = 1.11
  r.rmse_planar = std::sqrt((sx + sy) / n);
  r.rmse_3d = std::sqrt(s3 / n);
  r.mean_3d = sum3 / n;
  r.max_3d = max_3d;
  r.t_max_3d = t_max_3d;
  r.rmse_rot_deg = std::sqrt(srot / n) * kRadToDeg;
  r.max_rot_deg = max_rot_deg;
  r.final_error_3d = last_error.e_p.norm();
  r.final_error_xy = last_error.errorXY();
  r.path_length = path_length;
  if (r.path_length > 0.0 && !r.is_static) r.drift_percent = 100.0 * r.final_error_3d / r.path_length;
  r.poses = std::move(poses);
  if (with_cov) {
    if (n_nees == 0)
      throw InputError(fmt::format("{}: no covariance row has the timestamp (within {} s) of an associated pose of {}.",
                                   o.cov_name, o.covariance_max_dt, o.est_name));
    r.has_nees = true;
    r.nees.frame = o.nees_frame;
    r.nees.poses = n_nees;
    r.nees.position = sum_p / static_cast<double>(n_nees);
    r.nees.orientation = sum_r / static_cast<double>(n_nees);
  }
  return r;
}

StreamingEvaluator::StreamingEvaluator(const EvalOptions& options, std::function<bool(StampedPose&)> next_gt,
                                       bool keep_poses, bool with_covariance)
    : impl_(std::make_unique<Impl>()) {
  if (!(options.align_window >= 0.0))
    throw UsageError(
        fmt::format("the alignment window must be 0 (whole run) or positive, not {} s.", options.align_window));
  impl_->o = options;
  impl_->assoc = std::make_unique<StreamingAssociator>(options.association, std::move(next_gt));
  impl_->keep_poses = keep_poses;
  impl_->with_cov = with_covariance;
}

StreamingEvaluator::~StreamingEvaluator() = default;

void StreamingEvaluator::add(const StampedPose& est, const PoseCovariance* cov) {
  Impl& I = *impl_;
  if (I.fault || I.drained) return;
  try {
    const std::size_t index = I.assoc->estimateCount();
    // Only the covariances a pair may still take are held (Impl::takePairs).
    if (I.with_cov && cov)
      I.covs.emplace_back(index, *cov);
    else
      I.covs.emplace_back(index, std::nullopt);
    I.assoc->add(est, I.out);
    I.takePairs();
  } catch (...) {
    I.fault = std::current_exception();
  }
}

void StreamingEvaluator::drainGroundtruth() {
  Impl& I = *impl_;
  if (!I.drained && !I.fault) {
    I.drained = true;
    try {
      // The last pairs, and the rest of the ground truth counted (and checked for increasing
      // stamps, as evaluate() checks the whole trajectory); only the last samples are kept.
      I.assoc->finish(I.out);
      I.takePairs();
    } catch (...) {
      I.fault = std::current_exception();
    }
  }
  if (const std::exception_ptr f = I.assoc->referenceFault()) std::rethrow_exception(f);
}

std::size_t StreamingEvaluator::groundtruthCount() const { return impl_->assoc->referenceCount(); }
std::size_t StreamingEvaluator::estimateCount() const { return impl_->assoc->estimateCount(); }

EvalResult StreamingEvaluator::finish() {
  Impl& I = *impl_;
  drainGroundtruth();
  const StreamingAssociator& A = *I.assoc;
  if (A.referenceCount() == 0) throw InputError(I.o.gt_name + ": the ground-truth trajectory has no poses.");
  if (A.estimateCount() == 0) throw InputError(I.o.est_name + ": the estimated trajectory has no poses.");
  if (I.fault) std::rethrow_exception(I.fault);
  if (I.n_pairs == 0) {
    // One file in seconds since 1970 and the other in seconds from a start: two clocks, which no
    // tolerance bridges (an estimate written before outputs carried the recording's clock).
    constexpr double kEpochStampSeconds = 1e9;  // 2001-09-09: above, a stamp is seconds since 1970
    const bool epoch_est = A.estimateFirst() > kEpochStampSeconds, epoch_gt = A.referenceFirst() > kEpochStampSeconds;
    const std::string clocks =
        epoch_est == epoch_gt
            ? std::string()
            : fmt::format("; the {} is in seconds since 1970 and the {} is not: they are in two clocks",
                          epoch_est ? "estimate" : "ground truth", epoch_est ? "ground truth" : "estimate");
    throw InputError(fmt::format(
        "{}: no pose lies within {} s of a ground-truth pose of {} (estimate {:.3f} to {:.3f} s, ground truth {:.3f} "
        "to {:.3f} s{}).",
        I.o.est_name, I.o.association.max_dt, I.o.gt_name, A.estimateFirst(), A.estimateLast(), A.referenceFirst(),
        A.referenceLast(), clocks));
  }
  if (!I.window_closed) I.closeWindow();
  if (I.window_fault) std::rethrow_exception(I.window_fault);
  if (I.nees_fault) std::rethrow_exception(I.nees_fault);
  return I.result();
}

}  // namespace dvio::eval
