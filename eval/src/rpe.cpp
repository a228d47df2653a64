#include "dvio/eval/rpe.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "dvio/error.hpp"

namespace dvio::eval {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

// E_ij = (Q_i⁻¹ Q_j)⁻¹ (P_i⁻¹ P_j): translation norm (m) and rotation angle (deg).
std::pair<double, double> relativeError(const PoseError& a, const PoseError& b) {
  const Quat dq_gt = a.q_gt.conjugate() * b.q_gt;
  const Vec3 dp_gt = a.q_gt.conjugate() * (b.p_gt - a.p_gt);
  const Quat dq_est = a.q_est.conjugate() * b.q_est;
  const Vec3 dp_est = a.q_est.conjugate() * (b.p_est - a.p_est);
  const Vec3 t_e = dq_gt.conjugate() * (dp_est - dp_gt);
  const double angle = Eigen::AngleAxisd((dq_gt.conjugate() * dq_est).normalized()).angle();
  return {t_e.norm(), angle * kRadToDeg};
}

// What a pose is measured at on the delta's axis: its index, time or distance travelled.
double axisOf(const PoseError& p, std::size_t i, DeltaUnit u) {
  switch (u) {
    case DeltaUnit::kFrames:
      return static_cast<double>(i);
    case DeltaUnit::kSeconds:
      return p.t;
    case DeltaUnit::kMetres:
      return p.distance;
  }
  return 0.0;
}

std::string deltaText(const RpeOptions& o) {
  switch (o.unit) {
    case DeltaUnit::kFrames:
      return fmt::format("{:g} frame(s)", o.delta);
    case DeltaUnit::kSeconds:
      return fmt::format("{:g} s", o.delta);
    case DeltaUnit::kMetres:
      return fmt::format("{:g} m of ground-truth path", o.delta);
  }
  return "";
}

}  // namespace

DeltaUnit parseDeltaUnit(const std::string& name) {
  if (name == "f") return DeltaUnit::kFrames;
  if (name == "s") return DeltaUnit::kSeconds;
  if (name == "m") return DeltaUnit::kMetres;
  throw UsageError("unknown delta unit '" + name + "' (expected f, s or m).");
}

const char* deltaUnitName(DeltaUnit unit) {
  switch (unit) {
    case DeltaUnit::kFrames:
      return "f";
    case DeltaUnit::kSeconds:
      return "s";
    case DeltaUnit::kMetres:
      return "m";
  }
  return "?";
}

Stats statsOf(std::vector<double> v) {
  Stats s;
  s.n = v.size();
  if (v.empty()) return s;
  double sum = 0.0, sum2 = 0.0;
  for (double x : v) {
    sum += x;
    sum2 += x * x;
  }
  const double n = static_cast<double>(v.size());
  s.mean = sum / n;
  s.rmse = std::sqrt(sum2 / n);
  double var = 0.0;
  for (double x : v) var += (x - s.mean) * (x - s.mean);
  s.std = std::sqrt(var / n);  // population, as numpy's (evo's) np.std
  std::sort(v.begin(), v.end());
  s.min = v.front();
  s.max = v.back();
  const std::size_t m = v.size() / 2;
  s.median = v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
  return s;
}

namespace {

void checkRpeOptions(const RpeOptions& o) {
  if (!(o.delta > 0.0) || !std::isfinite(o.delta))
    throw UsageError(fmt::format("--delta must be positive, not {}.", o.delta));
  if (o.unit == DeltaUnit::kFrames && o.delta != std::floor(o.delta))
    throw UsageError(fmt::format("--delta {} in frames must be a whole number.", o.delta));
  if (o.all_pairs && !(o.delta_tol >= 0.0))
    throw UsageError(fmt::format("--delta_tol must be 0 or positive, not {}.", o.delta_tol));
}

// The pairs among poses[begin, end) (indices into `poses`).
void pairsIn(const std::vector<PoseError>& poses, std::size_t begin, std::size_t end, const RpeOptions& o,
             std::vector<std::pair<std::size_t, std::size_t>>& out);

}  // namespace

std::vector<std::pair<std::size_t, std::size_t>> rpePairIndices(const std::vector<PoseError>& poses,
                                                                const RpeOptions& o) {
  checkRpeOptions(o);
  std::vector<std::pair<std::size_t, std::size_t>> out;
  pairsIn(poses, 0, poses.size(), o, out);
  return out;
}

std::vector<std::pair<std::size_t, std::size_t>> rpePairIndices(const std::vector<PoseError>& poses,
                                                                const RpeOptions& o,
                                                                const std::vector<std::size_t>& gaps) {
  checkRpeOptions(o);
  std::vector<std::pair<std::size_t, std::size_t>> out;
  // Each stretch between two gaps is paired on its own: a pair never reaches across one.
  std::size_t begin = 0;
  for (std::size_t k : gaps) {
    pairsIn(poses, begin, k + 1, o, out);
    begin = k + 1;
  }
  pairsIn(poses, begin, poses.size(), o, out);
  return out;
}

namespace {

void pairsIn(const std::vector<PoseError>& poses, std::size_t begin, std::size_t end, const RpeOptions& o,
             std::vector<std::pair<std::size_t, std::size_t>>& out) {
  const std::size_t n = end;
  if (end < begin + 2) return;
  if (o.unit == DeltaUnit::kFrames) {
    const auto d = static_cast<std::size_t>(o.delta);
    if (o.all_pairs) {
      for (std::size_t i = begin; i + d < n; ++i) out.emplace_back(i, i + d);
    } else {
      for (std::size_t i = begin; i + d < n; i += d) out.emplace_back(i, i + d);
    }
    return;
  }
  // Seconds or metres: the axis is non-decreasing along the poses.  A span counts as reaching the
  // delta within 1 ppm (timestamps and path sums carry rounding).
  const double reach = o.delta * (1.0 - 1e-6);
  if (o.all_pairs) {
    // evo: for each start, the later pose whose span is closest to delta, kept within the tolerance.
    const double tol = o.delta_tol * o.delta;
    for (std::size_t i = begin; i + 1 < n; ++i) {
      const double target = axisOf(poses[i], i, o.unit) + o.delta;
      std::size_t lo = i + 1, hi = n;  // first k > i with axis >= target
      while (lo < hi) {
        const std::size_t mid = (lo + hi) / 2;
        if (axisOf(poses[mid], mid, o.unit) < target)
          lo = mid + 1;
        else
          hi = mid;
      }
      std::size_t best = n;
      double best_err = 0.0;
      for (std::size_t k : {lo - 1, lo}) {
        if (k <= i || k >= n) continue;
        const double err = std::abs(axisOf(poses[k], k, o.unit) - target);
        if (best == n || err < best_err) {
          best = k;
          best_err = err;
        }
      }
      if (best < n && best_err <= tol + 1e-6 * o.delta) out.emplace_back(i, best);
    }
    return;
  }
  // evo: consecutive pairs of the poses at which the span since the previous one reaches delta.
  std::size_t last = begin;
  for (std::size_t i = begin + 1; i < n; ++i)
    if (axisOf(poses[i], i, o.unit) - axisOf(poses[last], last, o.unit) >= reach) {
      out.emplace_back(last, i);
      last = i;
    }
}

}  // namespace

std::vector<double> kittiSegmentLengths(double path_length) {
  std::vector<double> out;
  if (!(path_length > 1e-9)) return out;
  const double raw = path_length / 16.0;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double f : {2.0, 5.0, 10.0})
    if (f * mag <= raw * (1.0 + 1e-12)) step = f * mag;
  for (int k = 1; k <= 8; ++k) out.push_back(k * step);
  return out;
}

RpeResult computeRpe(const EvalResult& ate, const RpeOptions& options) {
  RpeResult r;
  r.options = options;
  const std::vector<PoseError>& P = ate.poses;
  // Neither a pair nor a segment reaches across a gap in the association (issue 26): over a gap
  // the "1 frame" of a pair would be seconds or minutes of unmeasured motion.
  const std::vector<std::size_t> gaps = associationGaps(P, ate.options.gap_factor);
  // stretch_end[i]: one past the last pose of the gap-free stretch that holds pose i.
  std::vector<std::size_t> stretch_end(P.size(), P.size());
  {
    std::size_t begin = 0;
    for (std::size_t k : gaps) {
      for (std::size_t i = begin; i <= k; ++i) stretch_end[i] = k + 1;
      begin = k + 1;
    }
  }
  std::vector<double> et, er;
  for (const auto& [i, j] : rpePairIndices(P, options, gaps)) {
    RpePair p;
    p.i = i;
    p.j = j;
    p.t_i = P[i].t;
    p.t_j = P[j].t;
    p.distance_i = P[i].distance;
    p.length = P[j].distance - P[i].distance;
    std::tie(p.e_trans, p.e_rot_deg) = relativeError(P[i], P[j]);
    et.push_back(p.e_trans);
    er.push_back(p.e_rot_deg);
    r.pairs.push_back(p);
  }
  r.trans = statsOf(et);
  r.rot = statsOf(er);
  if (r.pairs.empty())
    r.warnings.push_back(fmt::format("no pair of associated poses is {} apart, so there is no RPE.", deltaText(options)));
  if (!gaps.empty())
    r.warnings.push_back(fmt::format(
        "the association has {} gap(s) (steps longer than {:g} times the median step): no pair or segment spans one.",
        gaps.size(), ate.options.gap_factor));

  if (ate.is_static) {
    r.warnings.push_back(fmt::format(
        "the ground truth moves at most {:.3f} m from its start (below {:g} m), so there is no segment drift "
        "per metre.",
        ate.extent, ate.options.min_travel));
    return r;
  }
  const std::vector<double> lengths =
      options.segments.empty() ? kittiSegmentLengths(ate.path_length) : options.segments;
  double sum_t = 0.0, sum_r = 0.0;
  std::size_t n_all = 0;
  for (double L : lengths) {
    if (!(L > 0.0)) throw UsageError(fmt::format("a segment length must be positive, not {} m.", L));
    RpeSegment seg;
    seg.length = L;
    double st = 0.0, sr = 0.0;
    std::size_t j = 0;
    for (std::size_t i = 0; i < P.size(); ++i) {
      // KITTI's lastFrameFromSegmentLength: the first pose at least L further along the path,
      // within the stretch (between gaps) that holds pose i.
      const std::size_t end = stretch_end[i];
      j = std::max(j, i + 1);
      while (j < end && P[j].distance - P[i].distance < L * (1.0 - 1e-9)) ++j;
      if (j >= end) {
        if (end == P.size()) break;
        j = end;  // the next stretch starts its own search
        continue;
      }
      const auto [t, a] = relativeError(P[i], P[j]);
      st += t / L;
      sr += a / L;
      ++seg.n;
    }
    if (seg.n > 0) {
      seg.trans_percent = 100.0 * st / static_cast<double>(seg.n);
      seg.rot_deg_per_100m = 100.0 * sr / static_cast<double>(seg.n);
      sum_t += st;
      sum_r += sr;
      n_all += seg.n;
    }
    r.segments.push_back(seg);
  }
  if (n_all > 0) {
    r.kitti_trans_percent = 100.0 * sum_t / static_cast<double>(n_all);
    r.kitti_rot_deg_per_100m = 100.0 * sum_r / static_cast<double>(n_all);
  }
  return r;
}

std::string formatRpeTable(const std::vector<RpeResult>& results, const std::vector<std::string>& labels) {
  if (results.size() != labels.size() || results.empty())
    throw std::invalid_argument("formatRpeTable: one label per result, at least one result.");
  const RpeOptions& o = results.front().options;
  const auto num = formatNumber;
  struct Row {
    std::string label;
    std::vector<std::string> values;
    std::string unit;
  };
  std::vector<Row> rows;
  auto stat_rows = [&](const char* what, const char* unit, Stats RpeResult::*field, int decimals) {
    const std::pair<const char*, double Stats::*> names[] = {{"RMSE", &Stats::rmse},     {"mean", &Stats::mean},
                                                             {"median", &Stats::median}, {"std", &Stats::std},
                                                             {"min", &Stats::min},       {"max", &Stats::max}};
    for (const auto& [name, f] : names) {
      Row row{fmt::format("{} {}", what, name), {}, unit};
      for (const auto& r : results) row.values.push_back(num(r.*field.*f, decimals));
      rows.push_back(row);
    }
  };
  {
    Row row{"pairs", {}, ""};
    for (const auto& r : results) row.values.push_back(std::to_string(r.pairs.size()));
    rows.push_back(row);
  }
  stat_rows("translation", "m", &RpeResult::trans, 4);
  stat_rows("rotation", "deg", &RpeResult::rot, 4);
  // KITTI segments: the union of the lengths (each estimate's own run length picks them).
  std::set<double> lengths;
  for (const auto& r : results)
    for (const auto& seg : r.segments) lengths.insert(seg.length);
  auto seg_of = [](const RpeResult& r, double L) -> const RpeSegment* {
    for (const auto& seg : r.segments)
      if (seg.length == L) return &seg;
    return nullptr;
  };

  std::size_t wl = 6;
  for (const Row& row : rows) wl = std::max(wl, row.label.size());
  const bool multi = results.size() > 1;
  std::vector<std::size_t> wv(results.size(), 0);
  for (std::size_t k = 0; k < results.size(); ++k) {
    if (multi) wv[k] = labels[k].size();
    for (const Row& row : rows) wv[k] = std::max(wv[k], row.values[k].size());
  }
  std::size_t width = wl + 12;
  for (std::size_t w : wv) width += w + 2;
  std::string out = multi ? fmt::format("RPE of {} estimates", results.size())
                          : fmt::format("RPE of {}", labels.front());
  out += fmt::format(": pairs {} apart, {}\n", deltaText(o),
                     o.all_pairs ? "every pose a start (all pairs)" : "consecutive, not overlapping");
  for (std::size_t k = 0; k < results.size(); ++k)
    for (const std::string& w : results[k].warnings)
      out += multi ? fmt::format("  warning ({}): {}\n", labels[k], w) : "  warning:   " + w + "\n";
  if (multi) {
    std::string head = fmt::format("  {:<{}}", "metric", wl);
    for (std::size_t k = 0; k < results.size(); ++k) head += fmt::format("  {:>{}}", labels[k], wv[k]);
    out += head + "\n";
  }
  out += "  " + std::string(width, '-') + "\n";
  for (const Row& row : rows) {
    std::string line = fmt::format("  {:<{}}", row.label, wl);
    for (std::size_t k = 0; k < results.size(); ++k) line += fmt::format("  {:>{}}", row.values[k], wv[k]);
    out += line + " " + row.unit + "\n";
  }
  if (lengths.empty()) return out;

  // Segment drift: a row per length, per estimate the segments, translation % and rotation.
  out += "\nSegment drift (KITTI): every associated pose starts a segment of each length; error / length, averaged"
         "\n";
  std::vector<std::vector<std::string>> table;  // rows of cells
  std::vector<std::string> head{"length [m]"};
  for (std::size_t k = 0; k < results.size(); ++k) {
    if (multi) {
      head.push_back(labels[k] + " n");
      head.push_back(labels[k] + " [%]");
      head.push_back(labels[k] + " [deg/100m]");
    } else {
      head.push_back("segments");
      head.push_back("translation [%]");
      head.push_back("rotation [deg/100 m]");
    }
  }
  table.push_back(head);
  for (double L : lengths) {
    std::vector<std::string> row{fmt::format("{:g}", L)};
    for (const auto& r : results) {
      const RpeSegment* seg = seg_of(r, L);
      row.push_back(seg ? std::to_string(seg->n) : "n/a");
      row.push_back(seg ? num(seg->trans_percent, 3) : "n/a");
      row.push_back(seg ? num(seg->rot_deg_per_100m, 3) : "n/a");
    }
    table.push_back(row);
  }
  std::vector<std::string> all{"all"};
  for (const auto& r : results) {
    std::size_t n = 0;
    for (const auto& seg : r.segments) n += seg.n;
    all.push_back(std::to_string(n));
    all.push_back(num(r.kitti_trans_percent, 3));
    all.push_back(num(r.kitti_rot_deg_per_100m, 3));
  }
  table.push_back(all);
  std::vector<std::size_t> cw(head.size(), 0);
  for (const auto& row : table)
    for (std::size_t c = 0; c < row.size(); ++c) cw[c] = std::max(cw[c], row[c].size());
  for (const auto& row : table) {
    std::string line = " ";
    for (std::size_t c = 0; c < row.size(); ++c) line += fmt::format(" {:>{}}", row[c], cw[c]);
    out += line + "\n";
  }
  return out;
}

std::string rpeToJson(const RpeResult& r, int digits, const std::string& indent) {
  auto jn = [digits](double v) { return jsonNumber(v, digits); };
  auto stats = [&](const Stats& s) {
    return fmt::format(
        "{{\"n\": {}, \"rmse\": {}, \"mean\": {}, \"median\": {}, \"std\": {}, \"min\": {}, \"max\": {}}}", s.n,
        jn(s.rmse), jn(s.mean), jn(s.median), jn(s.std), jn(s.min), jn(s.max));
  };
  const std::string in = indent + "  ";
  std::string s = "{\n";
  s += in + fmt::format("\"delta\": {},\n", jn(r.options.delta));
  s += in + fmt::format("\"delta_unit\": \"{}\",\n", deltaUnitName(r.options.unit));
  s += in + fmt::format("\"all_pairs\": {},\n", r.options.all_pairs ? "true" : "false");
  s += in + fmt::format("\"delta_tol\": {},\n", jn(r.options.delta_tol));
  s += in + fmt::format("\"pairs\": {},\n", r.pairs.size());
  s += in + "\"translation_m\": " + stats(r.trans) + ",\n";
  s += in + "\"rotation_deg\": " + stats(r.rot) + ",\n";
  s += in + "\"segments\": [";
  for (std::size_t k = 0; k < r.segments.size(); ++k) {
    const RpeSegment& g = r.segments[k];
    s += fmt::format("{}{{\"length_m\": {}, \"n\": {}, \"translation_percent\": {}, \"rotation_deg_per_100m\": {}}}",
                     k ? ", " : "", jn(g.length), g.n, jn(g.trans_percent), jn(g.rot_deg_per_100m));
  }
  s += "],\n";
  s += in + fmt::format("\"kitti_translation_percent\": {},\n", jn(r.kitti_trans_percent));
  s += in + fmt::format("\"kitti_rotation_deg_per_100m\": {},\n", jn(r.kitti_rot_deg_per_100m));
  s += in + "\"warnings\": [";
  for (std::size_t k = 0; k < r.warnings.size(); ++k) s += (k ? ", " : "") + jsonString(r.warnings[k]);
  s += "]\n" + indent + "}";
  return s;
}

}  // namespace dvio::eval
