// The association rules of association.hpp, one pose at a time (StreamingAssociator); associate()
// feeds it from vectors, so `dvio eval` and `dvio run` pair the same poses.
#include "dvio/eval/association.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <optional>
#include <stdexcept>

#include "dvio/error.hpp"

namespace dvio::eval {
namespace {

constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();
/// Stamps printed with 6 decimals must not miss a tolerance by rounding.
constexpr double kSlack = 1e-9;
/// Estimates held before the rule is chosen when the reference has not shown kRateProbeSteps
/// steps by then (it starts late, or is very sparse): the reference is then read ahead instead.
constexpr std::size_t kMaxProbe = 20000;

void requireIncreasing(const std::vector<StampedPose>& v, const char* what) {
  for (std::size_t i = 1; i < v.size(); ++i)
    if (!(v[i].t > v[i - 1].t))
      throw std::invalid_argument(std::string("associate: the ") + what + " timestamps must increase (index " +
                                  std::to_string(i) + ").");
}

/// The lower median (rank (n-1)/2), NaN for no value.
double medianOf(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>((v.size() - 1) / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace

const char* associationModeName(AssociationMode mode) {
  switch (mode) {
    case AssociationMode::kNearest:
      return "nearest";
    case AssociationMode::kInterpolateReference:
      return "reference interpolated";
    case AssociationMode::kInterpolateEstimate:
      return "estimate interpolated";
  }
  return "?";
}

double parseInterpolationGap(const std::string& text, const std::string& option) {
  if (text == "auto") return kAutoInterpolationGap;
  double v = 0.0;
  std::size_t used = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || !std::isfinite(v) || v < 0.0)
    throw UsageError(fmt::format("{} '{}': give 'auto' ({:g} reference periods) or a number of seconds >= 0 (0: "
                                 "never interpolate).",
                                 option, text, kAutoGapPeriods));
  return v;
}

std::string interpolationGapText(double gap) { return gap < 0.0 ? std::string("auto") : fmt::format("{:g}", gap); }

AssociationInfo chooseAssociation(const AssociationOptions& o, double reference_period, double estimate_period) {
  AssociationInfo info;
  info.reference_period = reference_period;
  info.estimate_period = estimate_period;
  double gap = o.max_interpolation_gap;
  if (gap < 0.0) gap = std::isfinite(reference_period) ? kAutoGapPeriods * reference_period : 0.0;
  if (gap > 0.0 && std::isfinite(reference_period) && std::isfinite(estimate_period) &&
      reference_period > kSparserReference * estimate_period) {
    info.mode = AssociationMode::kInterpolateEstimate;
    info.interpolation_gap = gap;
  } else if (o.interpolate && gap > 0.0) {
    info.mode = AssociationMode::kInterpolateReference;
    info.interpolation_gap = gap;
  }
  return info;
}

StampedPose interpolatePose(const StampedPose& a, const StampedPose& b, double t) {
  StampedPose out;
  out.t = t;
  const double span = b.t - a.t;
  const double u = span > 0.0 ? std::clamp((t - a.t) / span, 0.0, 1.0) : 0.0;
  out.p = (1.0 - u) * a.p + u * b.p;
  out.q = a.q.slerp(u, b.q).normalized();  // Eigen's slerp takes the shorter arc
  return out;
}

struct StreamingAssociator::Impl {
  AssociationOptions o;
  std::function<bool(StampedPose&)> next_gt;
  std::exception_ptr gt_fault;
  // ---- the reference: a window around the current estimate (absolute indices)
  std::deque<std::pair<std::size_t, StampedPose>> gt;
  std::size_t gt_read = 0;
  bool gt_done = false;
  double gt_first = 0.0, gt_last = 0.0;
  std::vector<double> gt_steps;  ///< its first kRateProbeSteps steps
  // ---- the estimates
  std::size_t n_est = 0;
  double est_first = 0.0, est_last = 0.0;
  std::vector<double> est_steps;
  // ---- the rule, and the estimates held until it is chosen
  bool decided = false;
  AssociationInfo info;
  std::vector<StampedPose> probe;
  // ---- the spans (what could be scored)
  std::size_t gt_in_span = 0, est_in_span = 0;
  std::deque<double> gt_ahead;  ///< reference stamps read beyond the latest estimate
  bool finishing = false, finished = false;
  // ---- nearest / reference interpolated: the last pair, which the next estimate may replace
  std::optional<PosePair> pending;
  std::size_t last_gt = kNone;
  // ---- estimate interpolated: the previous estimate
  std::optional<std::pair<std::size_t, StampedPose>> prev_est;

  bool pullGt() {
    StampedPose s;
    bool got = false;
    if (!gt_done) {
      try {
        got = next_gt(s);
      } catch (...) {
        gt_fault = std::current_exception();  // a bad reference file: its own error, reported first
      }
    }
    if (!got) {
      gt_done = true;
      return false;
    }
    if (gt_read > 0 && !(s.t > gt_last))
      throw std::invalid_argument("associate: the ground-truth timestamps must increase (index " +
                                  std::to_string(gt_read) + ").");
    if (gt_read == 0) gt_first = s.t;
    if (gt_read > 0 && gt_steps.size() < kRateProbeSteps) gt_steps.push_back(s.t - gt_last);
    gt_last = s.t;
    // In the estimate's span? Beyond its latest stamp it may still come inside as estimates
    // arrive, until finish() makes the last stamp final.
    if (n_est > 0 && s.t >= est_first) {
      if (s.t <= est_last)
        ++gt_in_span;
      else if (!finishing)
        gt_ahead.push_back(s.t);
    }
    ++gt_read;
    // Once finishing, only the samples near the last estimate matter (the edge pairs).
    if (!finishing || s.t <= est_last + o.max_dt + kSlack) gt.emplace_back(gt_read - 1, s);
    return true;
  }

  void decide() {
    decided = true;
    info = chooseAssociation(o, medianOf(gt_steps), medianOf(est_steps));
  }

  void dispatch(const StampedPose& e, std::size_t index, std::vector<PosePair>& out) {
    if (info.mode == AssociationMode::kInterpolateEstimate)
      interpolateEstimate(e, index, out);
    else
      nearest(e, index, out);
  }

  void emitPending(std::vector<PosePair>& out) {
    if (pending) out.push_back(*pending);
    pending.reset();
  }

  // The nearest sample within max_dt (ties to the later one), each sample for one estimate only
  // (the closer); with interpolation, the reference between two samples that bracket t.
  void nearest(const StampedPose& e, std::size_t index, std::vector<PosePair>& out) {
    const double t = e.t;
    // j: the first sample at or after t (or the end), j - 1 the one before; older ones are no more needed.
    std::size_t at = 0;
    while (at < gt.size() && gt[at].second.t < t) ++at;
    while (at > 1) {
      gt.pop_front();
      --at;
    }
    const bool has_j = at < gt.size(), has_prev = at > 0;
    if (info.mode == AssociationMode::kInterpolateReference && has_j && has_prev && gt[at].second.t > t &&
        gt[at].second.t - gt[at - 1].second.t <= info.interpolation_gap + kSlack) {
      emitPending(out);
      pending = PosePair{t, interpolatePose(gt[at - 1].second, gt[at].second, t), e, index, true};
      last_gt = kNone;
      return;
    }
    std::size_t k = kNone;
    double best = std::numeric_limits<double>::infinity();
    const StampedPose* g = nullptr;
    if (has_j && gt[at].second.t - t < best) {
      best = gt[at].second.t - t;
      k = gt[at].first;
      g = &gt[at].second;
    }
    if (has_prev && t - gt[at - 1].second.t < best) {
      best = t - gt[at - 1].second.t;
      k = gt[at - 1].first;
      g = &gt[at - 1].second;
    }
    if (k == kNone || best > o.max_dt + kSlack) return;
    if (k == last_gt && pending) {
      if (best < std::abs(pending->gt.t - pending->t)) pending = PosePair{t, *g, e, index, false};
      return;
    }
    emitPending(out);
    pending = PosePair{t, *g, e, index, false};
    last_gt = k;
  }

  // Every reference sample up to this estimate: interpolated between the previous estimate and
  // this one when they are at most the gap limit apart, else paired with the nearer of the two if
  // it is within max_dt.  Samples before the first estimate pair with it within max_dt.
  void interpolateEstimate(const StampedPose& e, std::size_t index, std::vector<PosePair>& out) {
    while (!gt.empty() && gt.front().second.t <= e.t) {
      const StampedPose g = gt.front().second;
      gt.pop_front();
      if (!prev_est) {
        if (e.t - g.t <= o.max_dt + kSlack) out.push_back({g.t, g, e, index, false});
        continue;
      }
      const StampedPose& a = prev_est->second;
      const bool a_nearer = g.t - a.t <= e.t - g.t;
      const std::size_t near_index = a_nearer ? prev_est->first : index;
      if (e.t - a.t <= info.interpolation_gap + kSlack) {
        out.push_back({g.t, g, interpolatePose(a, e, g.t), near_index, true});
        continue;
      }
      const StampedPose& n = a_nearer ? a : e;
      if (std::abs(g.t - n.t) <= o.max_dt + kSlack) out.push_back({g.t, g, n, near_index, false});
    }
    prev_est = std::make_pair(index, e);
  }

  // The samples after the last estimate: paired with it within max_dt.
  void finishInterpolateEstimate(std::vector<PosePair>& out) {
    if (!prev_est) return;
    const StampedPose& a = prev_est->second;
    while (!gt.empty()) {
      const StampedPose g = gt.front().second;
      gt.pop_front();
      if (g.t - a.t <= o.max_dt + kSlack) out.push_back({g.t, g, a, prev_est->first, false});
    }
  }

  // Drops reference samples the held estimates can no longer use (the window would otherwise
  // keep a long reference that starts well before the estimate).
  void trimBeforeProbe() {
    if (probe.empty()) return;
    const double keep_from = probe.front().t - o.max_dt - kSlack;
    while (gt.size() >= 2 && gt[1].second.t < keep_from) gt.pop_front();
  }

  void replayProbe(std::vector<PosePair>& out) {
    const std::size_t first = n_est - probe.size();
    for (std::size_t k = 0; k < probe.size(); ++k) dispatch(probe[k], first + k, out);
    probe.clear();
    probe.shrink_to_fit();
  }
};

StreamingAssociator::StreamingAssociator(const AssociationOptions& options, std::function<bool(StampedPose&)> next_gt)
    : impl_(std::make_unique<Impl>()) {
  impl_->o = options;
  impl_->next_gt = std::move(next_gt);
}

StreamingAssociator::~StreamingAssociator() = default;

void StreamingAssociator::add(const StampedPose& e, std::vector<PosePair>& out) {
  Impl& I = *impl_;
  if (I.finishing) throw std::logic_error("StreamingAssociator::add after finish");
  if (I.n_est > 0 && !(e.t > I.est_last))
    throw std::invalid_argument("associate: the estimate timestamps must increase (index " + std::to_string(I.n_est) +
                                ").");
  if (I.n_est == 0)
    I.est_first = e.t;
  else if (I.est_steps.size() < kRateProbeSteps)
    I.est_steps.push_back(e.t - I.est_last);
  I.est_last = e.t;
  ++I.n_est;
  while (!I.gt_ahead.empty() && I.gt_ahead.front() <= I.est_last) {
    ++I.gt_in_span;
    I.gt_ahead.pop_front();
  }
  // The reference as far as this estimate, and one sample beyond it.
  while ((I.gt.empty() || I.gt.back().second.t <= e.t) && I.pullGt()) {
  }
  if (I.gt_read > 0 && e.t >= I.gt_first && !(I.gt_done && e.t > I.gt_last)) ++I.est_in_span;
  const std::size_t index = I.n_est - 1;
  if (I.decided) {
    I.dispatch(e, index, out);
    return;
  }
  I.probe.push_back(e);
  I.trimBeforeProbe();
  const bool gt_known = I.gt_steps.size() >= kRateProbeSteps || I.gt_done;
  if (!gt_known && I.probe.size() >= kMaxProbe) {
    // The reference starts late or is very sparse: read a few of its samples ahead (bounded).
    while (I.gt_steps.size() < kRateProbeSteps && I.pullGt()) {
    }
  }
  if ((gt_known && I.est_steps.size() >= kRateProbeSteps) || I.probe.size() >= kMaxProbe) {
    I.decide();
    I.replayProbe(out);
  }
}

void StreamingAssociator::finish(std::vector<PosePair>& out) {
  Impl& I = *impl_;
  if (I.finished) return;
  I.finishing = true;
  I.gt_ahead.clear();  // est_last is final: what was read beyond it lies outside the span
  if (!I.decided) {
    // Fewer estimates than the probe: the reference's first steps are read to know its rate.
    while (I.gt_steps.size() < kRateProbeSteps && I.pullGt()) {
    }
    I.decide();
    I.replayProbe(out);
  }
  // The rest of the reference is read (counted; only samples near the last estimate are kept).
  while (I.pullGt()) {
    if (I.info.mode != AssociationMode::kInterpolateEstimate)
      while (I.gt.size() > 2) I.gt.pop_front();
  }
  if (I.info.mode == AssociationMode::kInterpolateEstimate)
    I.finishInterpolateEstimate(out);
  else
    I.emitPending(out);
  I.finished = true;
}

std::size_t StreamingAssociator::oldestPendingEstimate() const {
  const Impl& I = *impl_;
  if (!I.probe.empty()) return I.n_est - I.probe.size();
  if (I.pending) return I.pending->est_index;
  if (I.prev_est) return I.prev_est->first;
  return I.n_est;
}

const AssociationInfo& StreamingAssociator::info() const { return impl_->info; }
std::size_t StreamingAssociator::referenceCount() const { return impl_->gt_read; }
std::size_t StreamingAssociator::estimateCount() const { return impl_->n_est; }
double StreamingAssociator::referenceFirst() const { return impl_->gt_first; }
double StreamingAssociator::referenceLast() const { return impl_->gt_last; }
double StreamingAssociator::estimateFirst() const { return impl_->est_first; }
double StreamingAssociator::estimateLast() const { return impl_->est_last; }
std::size_t StreamingAssociator::referenceInEstimateSpan() const { return impl_->gt_in_span; }
std::size_t StreamingAssociator::estimateInReferenceSpan() const { return impl_->est_in_span; }
std::exception_ptr StreamingAssociator::referenceFault() const { return impl_->gt_fault; }

std::vector<PosePair> associate(const std::vector<StampedPose>& gt, const std::vector<StampedPose>& est,
                                const AssociationOptions& options, AssociationInfo* info) {
  requireIncreasing(gt, "ground-truth");
  requireIncreasing(est, "estimate");
  std::vector<PosePair> pairs;
  if (gt.empty() || est.empty()) return pairs;
  pairs.reserve(std::max(gt.size(), est.size()));
  std::size_t next = 0;
  StreamingAssociator a(options, [&](StampedPose& p) {
    if (next >= gt.size()) return false;
    p = gt[next++];
    return true;
  });
  for (const StampedPose& e : est) a.add(e, pairs);
  a.finish(pairs);
  if (info) *info = a.info();
  return pairs;
}

}  // namespace dvio::eval
