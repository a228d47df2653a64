#include "dvio/eval/evaluate.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <string>

#include "dvio/error.hpp"

namespace dvio::eval {

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

// The covariance row of the estimate at time t: the nearest within covariance_max_dt (a tie to
// the earlier row); null when none is that close.
const PoseCovariance* covarianceAt(const std::vector<PoseCovariance>& sorted, double t, const EvalOptions& o) {
  auto it = std::lower_bound(sorted.begin(), sorted.end(), t, [](const PoseCovariance& c, double x) { return c.t < x; });
  const PoseCovariance* c = nullptr;
  double best = o.covariance_max_dt + 1e-12;
  if (it != sorted.end() && std::abs(it->t - t) <= best) {
    c = &*it;
    best = std::abs(it->t - t);
  }
  if (it != sorted.begin() && std::abs(std::prev(it)->t - t) <= best) c = &*std::prev(it);
  return c;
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
  // The streaming evaluation fed from the vectors: one implementation for dvio eval and dvio run.
  std::size_t next = 0;
  StreamingEvaluator ev(
      options,
      [&](StampedPose& p) {
        if (next >= gt.size()) return false;
        p = gt[next++];
        return true;
      },
      true, cov != nullptr);
  std::vector<PoseCovariance> sorted;
  if (cov) {
    sorted = *cov;
    std::sort(sorted.begin(), sorted.end(), [](const PoseCovariance& a, const PoseCovariance& b) { return a.t < b.t; });
  }
  for (const StampedPose& p : est) ev.add(p, cov ? covarianceAt(sorted, p.t, options) : nullptr);
  return ev.finish();
}

std::vector<std::size_t> associationGaps(const std::vector<PoseError>& poses, double gap_factor) {
  std::vector<std::size_t> out;
  if (poses.size() < 3) return out;
  // The median as the evaluation takes it: the step of rank (n-1)/2 among the n - 1 steps.
  std::vector<double> steps;
  steps.reserve(poses.size() - 1);
  for (std::size_t k = 0; k + 1 < poses.size(); ++k) steps.push_back(poses[k + 1].t - poses[k].t);
  std::vector<double> sorted = steps;
  const auto mid = sorted.begin() + static_cast<std::ptrdiff_t>((poses.size() - 1) / 2);
  std::nth_element(sorted.begin(), mid, sorted.end());
  const double limit = gap_factor * *mid;
  for (std::size_t k = 0; k < steps.size(); ++k)
    if (steps[k] > limit) out.push_back(k);
  return out;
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

}  // namespace

std::string describeAssociation(const EvalResult& r) {
  const EvalOptions& o = r.options;
  const AssociationInfo& a = r.association;
  // How many pairs hold an interpolated pose, and that the rest fell back to the nearest rule.
  const std::size_t nearest = r.n_pairs - std::min(r.n_pairs, r.n_interpolated);
  const std::string split =
      nearest == 0 ? fmt::format("all {} interpolated", r.n_pairs)
                   : fmt::format("{} interpolated, {} nearest with |dt| <= {:g} s", r.n_interpolated, nearest,
                                 o.association.max_dt);
  switch (a.mode) {
    case AssociationMode::kInterpolateEstimate:
      return fmt::format(
          "estimate interpolated at the ground truth's stamps, which are sparser (median step {:.3f} s, the "
          "estimate's {:.3f} s), across estimate gaps up to {:.3f} s: {}",
          a.reference_period, a.estimate_period, a.interpolation_gap, split);
    case AssociationMode::kInterpolateReference:
      return fmt::format("ground truth interpolated at the estimate's stamps across its gaps up to {:.3f} s: {}",
                         a.interpolation_gap, split);
    case AssociationMode::kNearest:
      break;
  }
  return fmt::format("nearest, |dt| <= {:g} s", o.association.max_dt);
}

namespace {

std::string posesLine(const EvalResult& r) {
  return fmt::format("{} associated of {} estimated and {} ground truth ({}), {:.1f} to {:.1f} s", r.n_pairs, r.n_est,
                     r.n_gt, describeAssociation(r), r.t_first, r.t_last);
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
  // Added with issue 26: the association's rule and what could be scored.
  kv("max_interpolation_gap", o.association.max_interpolation_gap < 0.0 ? std::string("\"auto\"")
                                                                         : jn(o.association.max_interpolation_gap));
  kv("association",
     fmt::format("{{\"mode\": {}, \"reference_period_s\": {}, \"estimate_period_s\": {}, "
                 "\"interpolation_gap_s\": {}, \"interpolated\": {}}}",
                 jsonString(associationModeName(r.association.mode)), jn(r.association.reference_period),
                 jn(r.association.estimate_period), jn(r.association.interpolation_gap), r.n_interpolated));
  kv("coverage", fmt::format("{{\"gt_in_estimate_span\": {}, \"estimate_in_gt_span\": {}, \"gt_span_s\": [{}, {}], "
                             "\"estimate_span_s\": [{}, {}]}}",
                             r.n_gt_in_span, r.n_est_in_span, jsonNumber(r.gt_first, 0), jsonNumber(r.gt_last, 0),
                             jsonNumber(r.est_first, 0), jsonNumber(r.est_last, 0)));
  kv("gap_factor", jn(o.gap_factor));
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
