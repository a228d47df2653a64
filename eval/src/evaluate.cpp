#include "dvio/eval/evaluate.hpp"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <iterator>
#include <string>

#include "dvio/error.hpp"

namespace dvio::eval {

namespace {
/// Stamps above this (2001-09-09) are read as seconds since 1970, below as seconds from a start.
constexpr double kEpochStampSeconds = 1e9;
}  // namespace
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

std::string spanOf(const std::vector<StampedPose>& v) {
  return fmt::format("{:.3f} to {:.3f} s", v.front().t, v.back().t);
}

// Yaw + translation that puts the first estimated pose on the first ground-truth pose: the
// filter's initial frame expressed in the ground truth's (see NeesFrame::kInitialPose).
Similarity initialFrame(const PosePair& first) {
  Similarity f;
  const double dyaw = yawOf(first.gt.q.toRotationMatrix() * first.est.q.toRotationMatrix().transpose());
  f.R = Eigen::AngleAxisd(dyaw, Vec3::UnitZ()).toRotationMatrix();
  f.t = first.gt.p - f.R * first.est.p;
  return f;
}

// Mean NEES over the poses that have a covariance row at the estimate's time (Bar-Shalom, Li &
// Kirubarajan 2001; the consistency figure OpenVINS reports): position e_pᵀ P_pos⁻¹ e_p with the
// covariance carried through the frame change (s² R P Rᵀ); orientation θᵀ P_rot⁻¹ θ with
// θ = Log(R̂ᵀ R), the IMU-frame error of R = R̂ Exp(θ) (docs/conventions.md), which a global
// rotation of the estimate leaves unchanged.
NeesResult computeNees(const std::vector<PosePair>& pairs, const Similarity& frame,
                       const std::vector<PoseCovariance>& cov_in, const EvalOptions& o, std::vector<PoseError>& poses) {
  std::vector<PoseCovariance> cov = cov_in;
  std::sort(cov.begin(), cov.end(), [](const PoseCovariance& a, const PoseCovariance& b) { return a.t < b.t; });
  const Mat3& R = frame.R;
  const double s2 = frame.s * frame.s;
  double sum_p = 0.0, sum_r = 0.0;
  std::size_t n = 0;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const PosePair& pair = pairs[k];
    auto it = std::lower_bound(cov.begin(), cov.end(), pair.t, [](const PoseCovariance& c, double t) { return c.t < t; });
    const PoseCovariance* c = nullptr;
    double best = o.covariance_max_dt + 1e-12;
    if (it != cov.end() && std::abs(it->t - pair.t) <= best) {
      c = &*it;
      best = std::abs(it->t - pair.t);
    }
    if (it != cov.begin() && std::abs(std::prev(it)->t - pair.t) <= best) c = &*std::prev(it);
    if (!c) continue;

    const Mat3 P_pos = s2 * R * c->P_pos * R.transpose();
    const Eigen::LLT<Mat3> llt_p(P_pos);
    if (!P_pos.allFinite() || llt_p.info() != Eigen::Success)
      throw InputError(
          fmt::format("{}: the position covariance at t = {:.6f} s is not positive definite.", o.cov_name, c->t));
    const Eigen::LLT<Mat3> llt_r(c->P_rot);
    if (!c->P_rot.allFinite() || llt_r.info() != Eigen::Success)
      throw InputError(
          fmt::format("{}: the orientation covariance at t = {:.6f} s is not positive definite.", o.cov_name, c->t));
    const Vec3 e_p = frame.apply(pair.est.p) - pair.gt.p;
    poses[k].nees_p = e_p.dot(llt_p.solve(e_p));
    sum_p += poses[k].nees_p;
    const Vec3 theta = logQuat(frame.apply(pair.est.q).conjugate() * pair.gt.q);
    poses[k].nees_r = theta.dot(llt_r.solve(theta));
    sum_r += poses[k].nees_r;
    ++n;
  }
  if (n == 0)
    throw InputError(fmt::format("{}: no covariance row has the timestamp (within {} s) of an associated pose of {}.",
                                 o.cov_name, o.covariance_max_dt, o.est_name));
  NeesResult out;
  out.frame = o.nees_frame;
  out.poses = n;
  out.position = sum_p / static_cast<double>(n);
  out.orientation = sum_r / static_cast<double>(n);
  return out;
}

}  // namespace

NeesFrame parseNeesFrame(const std::string& name) {
  if (name == "initial") return NeesFrame::kInitialPose;
  if (name == "alignment") return NeesFrame::kAlignment;
  throw UsageError(fmt::format("unknown NEES frame '{}'; use initial or alignment.", name));
}

const char* neesFrameName(NeesFrame frame) {
  return frame == NeesFrame::kInitialPose ? "initial" : "alignment";
}

EvalResult evaluate(const std::vector<StampedPose>& gt, const std::vector<StampedPose>& est, const EvalOptions& options,
                    const std::vector<PoseCovariance>* cov) {
  if (!(options.align_window >= 0.0))
    throw UsageError(
        fmt::format("the alignment window must be 0 (whole run) or positive, not {} s.", options.align_window));
  if (gt.empty()) throw InputError(options.gt_name + ": the ground-truth trajectory has no poses.");
  if (est.empty()) throw InputError(options.est_name + ": the estimated trajectory has no poses.");

  EvalResult r;
  r.options = options;
  r.align_used = options.align;
  r.n_gt = gt.size();
  r.n_est = est.size();
  const std::vector<PosePair> pairs = associate(gt, est, options.association);
  if (pairs.empty()) {
    // One file in seconds since 1970 and the other in seconds from a start: two clocks, which no
    // tolerance bridges (an estimate written before outputs carried the recording's clock).
    const bool epoch_est = !est.empty() && est.front().t > kEpochStampSeconds;
    const bool epoch_gt = !gt.empty() && gt.front().t > kEpochStampSeconds;
    const std::string clocks =
        epoch_est == epoch_gt
            ? std::string()
            : fmt::format("; the {} is in seconds since 1970 and the {} is not: they are in two clocks",
                          epoch_est ? "estimate" : "ground truth", epoch_est ? "ground truth" : "estimate");
    throw InputError(
        fmt::format("{}: no pose lies within {} s of a ground-truth pose of {} (estimate {}, ground truth {}{}).",
                    options.est_name, options.association.max_dt, options.gt_name, spanOf(est), spanOf(gt), clocks));
  }
  r.n_pairs = pairs.size();
  r.t_first = pairs.front().t;
  r.t_last = pairs.back().t;
  for (const PosePair& p : pairs) r.extent = std::max(r.extent, (p.gt.p - pairs.front().gt.p).norm());
  r.is_static = r.extent < options.min_travel;

  // Alignment fitted over the first `align_window` seconds only, then applied to the whole run
  // (paper Sec. V-B: 90 s, about 10 m, at the beginning).
  std::vector<Vec3> win_est, win_gt;
  double win_extent = 0.0;
  for (const PosePair& p : pairs) {
    if (options.align_window > 0.0 && p.t - r.t_first > options.align_window + 1e-9) break;
    win_est.push_back(p.est.p);
    win_gt.push_back(p.gt.p);
    win_extent = std::max(win_extent, (p.gt.p - pairs.front().gt.p).norm());
  }
  const bool fits_rotation = options.align == AlignMode::kSe3 || options.align == AlignMode::kSim3 ||
                             options.align == AlignMode::kPosYaw;
  const int need = minimumAlignmentPoses(options.align);
  if (static_cast<int>(win_est.size()) < need)
    throw InputError(fmt::format(
        "{}: only {} associated pose(s) lie in the alignment window (the first {} s), but {} alignment needs at "
        "least {}.",
        options.est_name, win_est.size(), options.align_window, alignModeName(options.align), need));
  const bool static_window = fits_rotation && win_extent < options.min_travel;
  if (!static_window && (options.align == AlignMode::kSe3 || options.align == AlignMode::kSim3)) {
    // The paper's window is the start of a straight transect: nearly collinear points leave the
    // rotation about the path to the noise (Umeyama's rank condition barely holds).
    Vec3 mu = Vec3::Zero();
    for (const Vec3& p : win_gt) mu += p;
    mu /= static_cast<double>(win_gt.size());
    Mat3 scatter = Mat3::Zero();
    for (const Vec3& p : win_gt) scatter.noalias() += (p - mu) * (p - mu).transpose();
    const Vec3 lambda = Eigen::SelfAdjointEigenSolver<Mat3>(scatter).eigenvalues();  // ascending
    if (lambda(1) < kStraightWindowRatio * lambda(2))
      r.warnings.push_back(fmt::format(
          "the ground truth in the alignment window is nearly a straight line (second/first principal variance "
          "{:.1e}), so the {} rotation about it is poorly determined; posyaw or a longer window is safer.",
          lambda(2) > 0.0 ? lambda(1) / lambda(2) : 0.0, alignModeName(options.align)));
  }
  if (r.is_static)
    r.warnings.push_back(fmt::format(
        "the ground truth is static or nearly static (it moves at most {:.3f} m from its first pose, below {:g} m), "
        "so no drift percentage is given.",
        r.extent, options.min_travel));
  if (static_window) {
    // A rotation fitted to positions that do not move is fitted to noise: take the first pose's
    // orientation instead (evo's --align_origin).
    r.align_used = AlignMode::kOrigin;
    r.warnings.push_back(fmt::format(
        "the ground truth in the alignment window moves at most {:.3f} m (below {:g} m), so no {} rotation is "
        "fitted to it: the estimate is aligned by its first pose (origin) instead.",
        win_extent, options.min_travel, alignModeName(options.align)));
  }
  r.n_align = r.align_used == AlignMode::kNone ? 0 : r.align_used == AlignMode::kOrigin ? 1 : win_est.size();
  if (r.align_used != AlignMode::kNone && r.align_used != AlignMode::kOrigin &&
      win_est.size() < options.few_alignment_poses)
    r.warnings.push_back(fmt::format(
        "only {} poses lie in the alignment window (the first {:g} s), so the {} fit rests on few points; a longer "
        "--align-window is safer.",
        win_est.size(), options.align_window, alignModeName(r.align_used)));
  try {
    if (r.align_used != AlignMode::kOrigin)
      r.alignment = align(r.align_used, win_est, win_gt);
    else if (options.align == AlignMode::kPosYaw)  // keep posyaw's promise: no roll or pitch moved
      r.alignment = initialFrame(pairs.front());
    else
      r.alignment = alignOrigin(pairs.front().est.p, pairs.front().est.q, pairs.front().gt.p, pairs.front().gt.q);
  } catch (const InputError& e) {
    throw InputError(options.est_name + ": " + e.what());
  }

  // Gaps in the association: steps much longer than the typical one (the estimate stopped, or
  // no ground truth lay near it), over which no error is measured.
  if (pairs.size() >= 3) {
    std::vector<double> steps(pairs.size() - 1);
    for (std::size_t i = 1; i < pairs.size(); ++i) steps[i - 1] = pairs[i].t - pairs[i - 1].t;
    std::vector<double> sorted = steps;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double median = sorted[sorted.size() / 2];
    const double limit = options.gap_factor * median;
    std::size_t n_gaps = 0, worst = 0;
    for (std::size_t i = 0; i < steps.size(); ++i)
      if (steps[i] > limit) {
        if (n_gaps == 0 || steps[i] > steps[worst]) worst = i;
        ++n_gaps;
      }
    if (n_gaps > 0)
      r.warnings.push_back(fmt::format(
          "the association has {} gap(s) longer than {:g} times the median step of {:.3f} s (the longest {:.2f} s, "
          "from t = {:.2f} s), over which no error is measured.",
          n_gaps, options.gap_factor, median, steps[worst], pairs[worst].t));
  }

  // Errors of the aligned estimate.
  r.poses.resize(pairs.size());
  double sx = 0.0, sy = 0.0, sz = 0.0, s3 = 0.0, sum3 = 0.0, srot = 0.0;
  const std::size_t n_in_window = r.align_used == AlignMode::kNone ? 0 : r.n_align;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const PosePair& p = pairs[i];
    PoseError& e = r.poses[i];
    e.t = p.t;
    e.p_gt = p.gt.p;
    e.q_gt = p.gt.q;
    e.p_est = r.alignment.apply(p.est.p);
    e.q_est = r.alignment.apply(p.est.q);
    e.e_p = e.p_est - e.p_gt;
    e.e_rot = Eigen::AngleAxisd(e.q_gt.conjugate() * e.q_est).angle();  // in [0, π]
    e.in_window = i < n_in_window;
    sx += e.e_p.x() * e.e_p.x();
    sy += e.e_p.y() * e.e_p.y();
    sz += e.e_p.z() * e.e_p.z();
    const double n3 = e.e_p.norm();
    s3 += n3 * n3;
    sum3 += n3;
    srot += e.e_rot * e.e_rot;
    if (n3 > r.max_3d) {
      r.max_3d = n3;
      r.t_max_3d = e.t;
    }
    r.max_rot_deg = std::max(r.max_rot_deg, e.e_rot * kRadToDeg);
    if (i > 0) r.path_length += (p.gt.p - pairs[i - 1].gt.p).norm();
    e.distance = r.path_length;
  }
  const double n = static_cast<double>(pairs.size());
  r.rmse_x = std::sqrt(sx / n);
  r.rmse_y = std::sqrt(sy / n);
  r.rmse_z = std::sqrt(sz / n);
  r.xy_paper = 0.5 * (r.rmse_x + r.rmse_y);  // paper Table II: (0.39 + 1.82) / 2 = 1.11
  r.rmse_planar = std::sqrt((sx + sy) / n);
  r.rmse_3d = std::sqrt(s3 / n);
  r.mean_3d = sum3 / n;
  r.rmse_rot_deg = std::sqrt(srot / n) * kRadToDeg;
  r.final_error_3d = r.poses.back().e_p.norm();
  r.final_error_xy = r.poses.back().errorXY();
  if (r.path_length > 0.0 && !r.is_static) r.drift_percent = 100.0 * r.final_error_3d / r.path_length;

  if (cov) {
    const Similarity frame =
        options.nees_frame == NeesFrame::kInitialPose ? initialFrame(pairs.front()) : r.alignment;
    r.nees = computeNees(pairs, frame, *cov, options, r.poses);
    r.has_nees = true;
  }
  return r;
}

std::string formatNumber(double v, int decimals) {
  if (!std::isfinite(v)) return "n/a";
  return fmt::format("{:.{}f}", v, decimals);
}

std::string jsonNumber(double v, int digits) {
  if (!std::isfinite(v)) return "null";
  if (digits <= 0) return fmt::format("{}", v);  // shortest round trip
  return fmt::format("{:.{}g}", v, digits);
}

std::string jsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20)
          out += fmt::format("\\u{:04x}", static_cast<unsigned>(c));
        else
          out += c;
    }
  }
  return out + "\"";
}

std::string describeAlignment(const EvalResult& r) {
  const EvalOptions& o = r.options;
  const AlignMode m = r.align_used;
  if (m == AlignMode::kNone) return "none (estimate used as it is)";
  const std::string window =
      o.align_window > 0.0 ? fmt::format("the first {:g} s", o.align_window) : std::string("the whole run");
  const Similarity& T = r.alignment;
  if (m == AlignMode::kScale)
    return fmt::format("scale over {} ({} poses): scale {:.5f} (no rotation or translation)", window, r.n_align, T.s);
  const bool yaw_only = m == AlignMode::kPosYaw || (m == AlignMode::kOrigin && o.align == AlignMode::kPosYaw);
  std::string what =
      m == AlignMode::kOrigin
          ? fmt::format("origin ({}{}): yaw {:.2f} deg",
                        yaw_only ? "yaw and position of the first pose onto the first ground-truth pose's"
                                 : "first pose onto the first ground-truth pose",
                        o.align == AlignMode::kOrigin ? "" : fmt::format(", instead of {}", alignModeName(o.align)),
                        T.yaw() * kRadToDeg)
          : fmt::format("{} over {} ({} poses): yaw {:.2f} deg", alignModeName(m), window, r.n_align,
                        T.yaw() * kRadToDeg);
  if (!yaw_only)
    what += fmt::format(", rotation {:.2f} deg", Eigen::AngleAxisd(T.R).angle() * kRadToDeg);
  what += fmt::format(", translation ({:.3f}, {:.3f}, {:.3f}) m", T.t.x(), T.t.y(), T.t.z());
  if (m == AlignMode::kSim3) what += fmt::format(", scale {:.5f}", T.s);
  return what;
}

namespace {

struct Row {
  std::string label, value, unit;
};

// The table's rows.  `per_estimate_labels`: the single-estimate table puts the time of the
// maximum and the distance travelled into the labels; the multi-column one gives them rows.
std::vector<Row> tableRows(const EvalResult& r, bool per_estimate_labels, bool nees_rows) {
  const auto num = formatNumber;
  std::vector<Row> rows = {
      {"RMSE X", num(r.rmse_x, 3), "m"},
      {"RMSE Y", num(r.rmse_y, 3), "m"},
      {"XY, paper: (RMSE X + RMSE Y) / 2", num(r.xy_paper, 3), "m"},
      {"RMSE planar: sqrt(mean(dx^2 + dy^2))", num(r.rmse_planar, 3), "m"},
      {"RMSE Z", num(r.rmse_z, 3), "m"},
      {"RMSE 3D", num(r.rmse_3d, 3), "m"},
      {"mean 3D error", num(r.mean_3d, 3), "m"},
  };
  if (per_estimate_labels) {
    rows.push_back({fmt::format("max 3D error (at t = {:.1f} s)", r.t_max_3d), num(r.max_3d, 3), "m"});
  } else {
    rows.push_back({"max 3D error", num(r.max_3d, 3), "m"});
    rows.push_back({"time of the max 3D error", num(r.t_max_3d, 1), "s"});
  }
  rows.push_back({"RMSE orientation", num(r.rmse_rot_deg, 3), "deg"});
  rows.push_back({"max orientation error", num(r.max_rot_deg, 3), "deg"});
  rows.push_back({"final 3D error", num(r.final_error_3d, 3), "m"});
  if (per_estimate_labels) {
    rows.push_back({fmt::format("final drift (of {:.1f} m travelled)", r.path_length), num(r.drift_percent, 3), "%"});
  } else {
    rows.push_back({"distance travelled", num(r.path_length, 1), "m"});
    rows.push_back({"final drift", num(r.drift_percent, 3), "%"});
  }
  if (nees_rows) {
    const double p = r.has_nees ? r.nees.position : std::numeric_limits<double>::quiet_NaN();
    const double o = r.has_nees ? r.nees.orientation : std::numeric_limits<double>::quiet_NaN();
    if (per_estimate_labels) {
      rows.push_back({fmt::format("NEES position ({} poses, {} frame, 3 if consistent)", r.nees.poses,
                                  neesFrameName(r.nees.frame)),
                      num(p, 3), ""});
      rows.push_back({fmt::format("NEES orientation ({} poses, {} frame, 3 if consistent)", r.nees.poses,
                                  neesFrameName(r.nees.frame)),
                      num(o, 3), ""});
    } else {
      rows.push_back({"NEES poses", r.has_nees ? std::to_string(r.nees.poses) : "n/a", ""});
      rows.push_back({fmt::format("NEES position ({} frame, 3 if consistent)", neesFrameName(r.options.nees_frame)),
                      num(p, 3), ""});
      rows.push_back({fmt::format("NEES orientation ({} frame, 3 if consistent)", neesFrameName(r.options.nees_frame)),
                      num(o, 3), ""});
    }
  }
  return rows;
}

std::string posesLine(const EvalResult& r) {
  const EvalOptions& o = r.options;
  return fmt::format("{} associated of {} estimated and {} ground truth ({}, |dt| <= {:g} s), {:.1f} to {:.1f} s",
                     r.n_pairs, r.n_est, r.n_gt, o.association.interpolate ? "interpolated" : "nearest",
                     o.association.max_dt, r.t_first, r.t_last);
}

}  // namespace

std::string formatTable(const EvalResult& r) {
  const EvalOptions& o = r.options;
  const std::vector<Row> rows = tableRows(r, true, r.has_nees);
  std::size_t wl = 0, wv = 0;
  for (const Row& row : rows) {
    wl = std::max(wl, row.label.size());
    wv = std::max(wv, row.value.size());
  }
  std::string out = fmt::format("ATE of {} against {}\n", o.est_name, o.gt_name);
  out += "  poses:     " + posesLine(r) + "\n";
  out += "  alignment: " + describeAlignment(r) + "\n";
  for (const std::string& w : r.warnings) out += "  warning:   " + w + "\n";
  out += "  " + std::string(wl + wv + 6, '-') + "\n";
  for (const Row& row : rows) out += fmt::format("  {:<{}}  {:>{}} {}\n", row.label, wl, row.value, wv, row.unit);
  return out;
}

std::string formatTable(const std::vector<EvalResult>& results, const std::vector<std::string>& labels) {
  if (results.size() != labels.size() || results.empty())
    throw std::invalid_argument("formatTable: one label per result, at least one result.");
  if (results.size() == 1) return formatTable(results.front());
  bool nees = false;
  for (const auto& r : results) nees = nees || r.has_nees;
  std::vector<std::vector<Row>> cols;
  for (const auto& r : results) cols.push_back(tableRows(r, false, nees));
  std::size_t wl = 6;  // "metric"
  for (const Row& row : cols.front()) wl = std::max(wl, row.label.size());
  std::vector<std::size_t> wv(results.size());
  for (std::size_t k = 0; k < results.size(); ++k) {
    wv[k] = labels[k].size();
    for (const Row& row : cols[k]) wv[k] = std::max(wv[k], row.value.size());
  }
  std::string out =
      fmt::format("ATE of {} estimates against {}\n", results.size(), results.front().options.gt_name);
  for (std::size_t k = 0; k < results.size(); ++k) {
    const EvalResult& r = results[k];
    out += fmt::format("  {} = {}\n", labels[k], r.options.est_name);
    out += "    poses:     " + posesLine(r) + "\n";
    out += "    alignment: " + describeAlignment(r) + "\n";
    for (const std::string& w : r.warnings) out += "    warning:   " + w + "\n";
  }
  std::size_t width = wl + 2;
  for (std::size_t w : wv) width += w + 2;
  width += 4;
  std::string head = fmt::format("  {:<{}}", "metric", wl);
  for (std::size_t k = 0; k < results.size(); ++k) head += fmt::format("  {:>{}}", labels[k], wv[k]);
  out += head + "\n  " + std::string(width, '-') + "\n";
  for (std::size_t i = 0; i < cols.front().size(); ++i) {
    std::string line = fmt::format("  {:<{}}", cols.front()[i].label, wl);
    for (std::size_t k = 0; k < results.size(); ++k) line += fmt::format("  {:>{}}", cols[k][i].value, wv[k]);
    out += line + " " + cols.front()[i].unit + "\n";
  }
  return out;
}

std::string toJson(const EvalResult& r, int digits) {
  const EvalOptions& o = r.options;
  const Similarity& T = r.alignment;
  auto jn = [digits](double v) { return jsonNumber(v, digits); };
  std::string s = "{\n";
  auto kv = [&s](const std::string& key, const std::string& value, bool last = false) {
    s += "  " + jsonString(key) + ": " + value + (last ? "\n" : ",\n");
  };
  kv("gt", jsonString(o.gt_name));
  kv("est", jsonString(o.est_name));
  kv("align", jsonString(alignModeName(o.align)));
  kv("align_window_s", jn(o.align_window));
  kv("max_dt_s", jn(o.association.max_dt));
  kv("interpolate", o.association.interpolate ? "true" : "false");
  kv("poses", fmt::format("{{\"gt\": {}, \"est\": {}, \"associated\": {}, \"alignment\": {}}}", r.n_gt, r.n_est,
                          r.n_pairs, r.n_align));
  // Stamps in full: 9 significant digits of a 1.4e9 s epoch stamp would say nothing below 10 s.
  kv("t_first_s", jsonNumber(r.t_first, 0));
  kv("t_last_s", jsonNumber(r.t_last, 0));
  std::string rot = "[";
  for (int i = 0; i < 3; ++i)
    rot += fmt::format("{}[{}, {}, {}]", i ? ", " : "", jn(T.R(i, 0)), jn(T.R(i, 1)), jn(T.R(i, 2)));
  rot += "]";
  kv("alignment",
     fmt::format("{{\"rotation\": {}, \"translation_m\": [{}, {}, {}], \"scale\": {}, \"yaw_deg\": {}}}", rot,
                 jn(T.t.x()), jn(T.t.y()), jn(T.t.z()), jn(T.s), jn(T.yaw() * kRadToDeg)));
  kv("rmse_x_m", jn(r.rmse_x));
  kv("rmse_y_m", jn(r.rmse_y));
  kv("xy_paper_m", jn(r.xy_paper));
  kv("rmse_planar_m", jn(r.rmse_planar));
  kv("rmse_z_m", jn(r.rmse_z));
  kv("rmse_3d_m", jn(r.rmse_3d));
  kv("mean_3d_m", jn(r.mean_3d));
  kv("max_3d_m", jn(r.max_3d));
  kv("t_max_3d_s", jn(r.t_max_3d));
  kv("rmse_orientation_deg", jn(r.rmse_rot_deg));
  kv("max_orientation_deg", jn(r.max_rot_deg));
  kv("final_error_3d_m", jn(r.final_error_3d));
  kv("final_error_xy_m", jn(r.final_error_xy));
  kv("path_length_m", jn(r.path_length));
  kv("drift_percent", jn(r.drift_percent));
  kv("warning", r.warnings.empty() ? std::string("null") : jsonString(r.warnings.front()));
  kv("nees",
     r.has_nees ? fmt::format("{{\"frame\": \"{}\", \"poses\": {}, \"position\": {}, \"orientation\": {}}}",
                              neesFrameName(r.nees.frame), r.nees.poses, jn(r.nees.position), jn(r.nees.orientation))
                : std::string("null"));
  // Added with issue 15 (after the keys above, which keep their order and meaning).
  kv("align_used", jsonString(alignModeName(r.align_used)));
  kv("extent_m", jn(r.extent));
  kv("min_travel_m", jn(o.min_travel));
  kv("static", r.is_static ? "true" : "false");
  std::string w = "[";
  for (std::size_t i = 0; i < r.warnings.size(); ++i) w += (i ? ", " : "") + jsonString(r.warnings[i]);
  kv("warnings", w + "]", true);
  s += "}\n";
  return s;
}

}  // namespace dvio::eval
