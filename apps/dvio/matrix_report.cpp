#include "matrix_report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "dvio/eval/plot.hpp"

namespace dvio::app {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::vector<const MatrixCell*> cellsOf(const std::vector<MatrixCell>& cells, const std::string& case_name) {
  std::vector<const MatrixCell*> out;
  for (const auto& c : cells)
    if (c.case_name == case_name) out.push_back(&c);
  return out;
}

/// The four Table II metrics of one successful, evaluated run.
struct Metric {
  const char* label;
  double (*get)(const eval::EvalResult&);
};
const Metric kMetrics[] = {
    {"RMSE(X)", [](const eval::EvalResult& r) { return r.rmse_x; }},
    {"RMSE(Y)", [](const eval::EvalResult& r) { return r.rmse_y; }},
    {"RMSE(X-Y) = (RMSE(X) + RMSE(Y)) / 2, the paper's", [](const eval::EvalResult& r) { return r.xy_paper; }},
    {"RMSE planar = sqrt(mean(dx² + dy²))", [](const eval::EvalResult& r) { return r.rmse_planar; }},
};

MeanStd metricOf(const std::vector<const MatrixCell*>& cs, double (*get)(const eval::EvalResult&)) {
  std::vector<double> v;
  for (const auto* c : cs)
    if (c->verdict.ok && c->ate) v.push_back(get(*c->ate));
  return meanStd(v);
}

std::string num(double v, int decimals = 3) { return std::isfinite(v) ? fmt::format("{:.{}f}", v, decimals) : "–"; }

std::size_t countNotApplicable(const std::vector<const MatrixCell*>& cs) {
  std::size_t n = 0;
  for (const auto* c : cs) n += c->verdict.not_applicable ? 1 : 0;
  return n;
}

/// "n/a (no camera in seg2)" when the case applies to none of the datasets (the distinct reasons
/// joined), "" otherwise.
std::string notApplicableCell(const std::vector<const MatrixCell*>& cs) {
  if (cs.empty() || countNotApplicable(cs) != cs.size()) return "";
  // "no camera in seg1", "no camera in seg2" -> "no camera in seg1, seg2": one clause per missing
  // stream, the recordings listed after it (a reason of another form is kept whole).
  std::vector<std::pair<std::string, std::vector<std::string>>> reasons;
  for (const auto* c : cs) {
    const std::string& r = c->verdict.reason;
    const std::size_t in = r.rfind(" in ");
    const std::string what = in == std::string::npos ? r : r.substr(0, in);
    const std::string where = in == std::string::npos ? std::string() : r.substr(in + 4);
    auto it = std::find_if(reasons.begin(), reasons.end(), [&](const auto& x) { return x.first == what; });
    if (it == reasons.end()) it = reasons.insert(reasons.end(), {what, {}});
    if (!where.empty() && std::find(it->second.begin(), it->second.end(), where) == it->second.end())
      it->second.push_back(where);
  }
  std::string s;
  for (const auto& [what, where] : reasons) {
    std::string list;
    for (const auto& w : where) list += (list.empty() ? "" : ", ") + w;
    s += (s.empty() ? "" : "; ") + what + (list.empty() ? "" : " in " + list);
  }
  return "n/a (" + s + ")";
}

/// A Table II cell with no figure: n/a when the case applies to none of the datasets, "not
/// evaluated" when none of its runs failed but none could be scored (no ground truth), else
/// `otherwise` ("failed").
std::string emptyCell(const std::vector<const MatrixCell*>& cs, const char* otherwise) {
  const std::string na = notApplicableCell(cs);
  if (!na.empty()) return na;
  bool any_failed = false, any_ok = false;
  for (const auto* c : cs) {
    any_failed = any_failed || c->verdict.failed();
    any_ok = any_ok || c->verdict.ok;
  }
  return any_ok && !any_failed ? std::string("not evaluated") : std::string(otherwise);
}

/// "2/2", "1/2, 1 n/a" (n/a runs are neither ok nor failed), "n/a".
std::string runsOkCell(const std::vector<const MatrixCell*>& cs) {
  const std::size_t na = countNotApplicable(cs);
  if (!cs.empty() && na == cs.size()) return "n/a";
  std::size_t ok = 0;
  for (const auto* c : cs) ok += c->verdict.ok ? 1 : 0;
  return fmt::format("{}/{}", ok, cs.size() - na) + (na > 0 ? fmt::format(", {} n/a", na) : std::string());
}

/// The header and rule of a Markdown table with a column per case: "| TITLE | case06 | ... |".
std::string caseColumnsHeader(const std::string& title, const std::vector<std::string>& cases) {
  std::string s = "| " + title + " |";
  std::string rule = "|---|";
  for (const auto& c : cases) {
    s += " " + mdCell(c) + " |";
    rule += "---:|";
  }
  return s + "\n" + rule + "\n";
}

}  // namespace

std::vector<CaseResult> caseResults(const MatrixInfo& info, const std::vector<MatrixCell>& cells) {
  std::vector<CaseResult> out;
  for (const auto& name : info.cases) {
    const auto cs = cellsOf(cells, name);
    CaseResult r;
    r.name = name;
    r.runs = cs.size();
    for (const auto* c : cs) {
      if (c->verdict.ok) {
        ++r.ok;
      } else if (c->verdict.not_applicable) {
        if (r.not_applicable++ == 0) r.not_applicable_reason = c->dataset_label + ": " + c->verdict.reason;
      } else {
        if (r.first_failure.empty()) r.first_failure = c->dataset_label + ": " + c->verdict.message;
        if (std::isfinite(c->verdict.fail_time) && !(r.first_fail_time <= c->verdict.fail_time))
          r.first_fail_time = c->verdict.fail_time;
      }
    }
    r.xy_paper = metricOf(cs, kMetrics[2].get).mean;
    r.rmse_planar = metricOf(cs, kMetrics[3].get).mean;
    out.push_back(r);
  }
  return out;
}

std::string formatTableII(const MatrixInfo& info, const std::vector<MatrixCell>& cells) {
  std::string s = caseColumnsHeader("ATE (m)", info.cases);
  std::vector<std::vector<const MatrixCell*>> per_case;
  for (const auto& c : info.cases) per_case.push_back(cellsOf(cells, c));
  for (const auto& m : kMetrics) {
    s += fmt::format("| {} |", m.label);
    for (const auto& cs : per_case) {
      const MeanStd v = metricOf(cs, m.get);
      s += " " + mdCell(v.n > 0 ? formatMeanStd(v) : emptyCell(cs, "failed")) + " |";
    }
    s += "\n";
  }
  s += "| runs ok |";
  for (const auto& cs : per_case) s += " " + runsOkCell(cs) + " |";
  s += "\n";
  return s;
}

std::string formatRpeTableII(const MatrixInfo& info, const std::vector<MatrixCell>& cells) {
  struct RpeMetric {
    const char* label;
    double (*get)(const eval::RpeResult&);
  };
  static const RpeMetric metrics[] = {
      {"translational drift (%), KITTI segments", [](const eval::RpeResult& r) { return r.kitti_trans_percent; }},
      {"rotational drift (deg/100 m), KITTI segments",
       [](const eval::RpeResult& r) { return r.kitti_rot_deg_per_100m; }},
      {"RPE translation RMSE, 1 frame (m)", [](const eval::RpeResult& r) { return r.trans.rmse; }},
      {"RPE rotation RMSE, 1 frame (deg)", [](const eval::RpeResult& r) { return r.rot.rmse; }},
  };
  std::string s = caseColumnsHeader("RPE", info.cases);
  for (const auto& m : metrics) {
    s += fmt::format("| {} |", m.label);
    for (const auto& name : info.cases) {
      std::vector<double> v;
      const auto cs = cellsOf(cells, name);
      for (const auto* c : cs)
        if (c->verdict.ok && c->rpe && std::isfinite(m.get(*c->rpe))) v.push_back(m.get(*c->rpe));
      const MeanStd ms = meanStd(v);
      s += " " + (ms.n > 0 ? formatMeanStd(ms) : notApplicableCell(cs).empty() ? std::string("–") : "n/a") + " |";
    }
    s += "\n";
  }
  return s;
}

std::string formatMatrixMarkdown(const MatrixInfo& info, const std::vector<MatrixCell>& cells) {
  std::string s = "# Case matrix: ATE RMSE per case (the paper's Table II)\n\n";
  s += info.datasets_line + "\n" + info.alignment_line + "\n";
  s += "Each cell is the mean ± sample standard deviation over the datasets on which the case ran; "
       "\"failed\" when it ran on none; \"n/a (why)\" when it applies to none of them (the recording lacks a "
       "stream the case needs). A run that does not apply is neither ok nor failed: \"runs ok\" counts the runs "
       "that succeeded of those that apply.\n\n";
  s += formatTableII(info, cells);
  s += "\n## Relative pose error\n\n";
  s += "Beside Table II: the drift per distance over ground-truth segments of 8 lengths chosen to fit the run "
       "(KITTI's measure) and the RPE between consecutive poses; `dvio eval --rpe` on one run gives the segment "
       "table (docs/eval.md). Each run's per-pose errors and figures are kept in runs/CASE/DATASET/eval/ for "
       "`dvio eval --compare`.\n\n";
  s += formatRpeTableII(info, cells);
  s += "\n## Runs\n\n";
  s += "| case | dataset | status | RMSE(X) | RMSE(Y) | RMSE(X-Y) | RMSE planar | run time (s) |\n";
  s += "|---|---|---|---:|---:|---:|---:|---:|\n";
  for (const auto& name : info.cases)
    for (const auto* c : cellsOf(cells, name)) {
      std::string status = c->verdict.message;
      if (c->verdict.ok && !c->ate) status += " (not evaluated: " + c->eval_note + ")";
      const bool e = c->verdict.ok && c->ate;
      s += fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} |\n", mdCell(c->case_name), mdCell(c->dataset_label),
                       mdCell(status), e ? num(c->ate->rmse_x) : "", e ? num(c->ate->rmse_y) : "",
                       e ? num(c->ate->xy_paper) : "", e ? num(c->ate->rmse_planar) : "", num(c->run_seconds, 2));
    }
  return s;
}

const std::vector<std::string>& matrixCsvColumns() {
  static const std::vector<std::string> cols = {"case",          "config",
                                                "dataset",       "data",
                                                "status",        "message",
                                                "fail_time_s",   "rmse_x_m",
                                                "rmse_y_m",      "xy_paper_m",
                                                "rmse_planar_m", "rmse_z_m",
                                                "rmse_3d_m",     "rmse_orientation_deg",
                                                "max_3d_m",      "final_error_xy_m",
                                                "path_length_m", "drift_percent",
                                                "poses",         "run_seconds",
                                                "trajectory",    "groundtruth",
                                                "kitti_translation_percent", "kitti_rotation_deg_per_100m"};
  return cols;
}

std::string formatMatrixCsv(const std::vector<MatrixCell>& cells) {
  std::string s;
  const auto& cols = matrixCsvColumns();
  for (std::size_t i = 0; i < cols.size(); ++i) s += (i ? "," : "") + cols[i];
  s += "\n";
  for (const auto& c : cells) {
    const eval::EvalResult* a = c.verdict.ok && c.ate ? &*c.ate : nullptr;
    auto m = [a](double eval::EvalResult::*f) { return csvNumber(a ? a->*f : kNaN); };
    std::string message = c.verdict.message;
    if (c.verdict.ok && !a) message += " (not evaluated: " + c.eval_note + ")";
    const std::vector<std::string> row = {c.case_name,
                                          c.config,
                                          c.dataset_label,
                                          c.dataset,
                                          c.verdict.ok ? "ok" : c.verdict.not_applicable ? "n/a" : "failed",
                                          message,
                                          csvNumber(c.verdict.fail_time),
                                          m(&eval::EvalResult::rmse_x),
                                          m(&eval::EvalResult::rmse_y),
                                          m(&eval::EvalResult::xy_paper),
                                          m(&eval::EvalResult::rmse_planar),
                                          m(&eval::EvalResult::rmse_z),
                                          m(&eval::EvalResult::rmse_3d),
                                          m(&eval::EvalResult::rmse_rot_deg),
                                          m(&eval::EvalResult::max_3d),
                                          m(&eval::EvalResult::final_error_xy),
                                          m(&eval::EvalResult::path_length),
                                          m(&eval::EvalResult::drift_percent),
                                          a ? std::to_string(a->n_pairs) : "",
                                          csvNumber(c.run_seconds),
                                          c.trajectory,
                                          c.groundtruth,
                                          csvNumber(a && c.rpe ? c.rpe->kitti_trans_percent : kNaN),
                                          csvNumber(a && c.rpe ? c.rpe->kitti_rot_deg_per_100m : kNaN)};
    for (std::size_t i = 0; i < row.size(); ++i) s += (i ? "," : "") + csvField(row[i]);
    s += "\n";
  }
  return s;
}

namespace {
std::string alignmentTitle(const eval::EvalOptions& o) {
  if (o.align == eval::AlignMode::kNone) return "not aligned";
  return fmt::format("aligned with {} over {}", eval::alignModeName(o.align),
                     o.align_window > 0.0 ? fmt::format("the first {:g} s", o.align_window) : "the whole run");
}

/// The runs on a dataset that can be drawn, in case order: a successful one with its ATE, a
/// failed one with the evaluation of its trajectory up to the failure.
struct Drawn {
  const MatrixCell* cell;
  const eval::EvalResult* r;
  bool failed;
};
std::vector<Drawn> drawnOn(const MatrixInfo& info, const std::vector<MatrixCell>& cells,
                           const std::string& dataset_label) {
  std::vector<Drawn> out;
  for (const auto& name : info.cases)
    for (const auto* c : cellsOf(cells, name)) {
      if (c->dataset_label != dataset_label) continue;
      if (c->verdict.ok && c->ate) out.push_back({c, &*c->ate, false});
      if (c->verdict.failed() && c->partial && !c->partial->poses.empty()) out.push_back({c, &*c->partial, true});
    }
  return out;
}

/// "case01: failed at t = 35.20 s" (the time the table gives), else the failure's reason.
std::string failedLabel(const MatrixCell& c) {
  if (std::isfinite(c.verdict.fail_time)) return fmt::format("{}: failed at t = {:.2f} s", c.case_name, c.verdict.fail_time);
  std::string why = c.verdict.reason;
  if (why.size() > 40) why = why.substr(0, 37) + "...";
  return fmt::format("{}: failed ({})", c.case_name, why);
}

/// Every k-th point so that at most kFigurePointsPerSeries remain, the last one always kept.
template <typename Get>
void decimated(std::size_t n, Get&& get) {
  if (n == 0) return;
  const std::size_t step = std::max<std::size_t>(1, (n + kFigurePointsPerSeries - 2) / (kFigurePointsPerSeries - 1));
  for (std::size_t i = 0; i < n; i += step) get(i);
  if ((n - 1) % step != 0) get(n - 1);
}

/// The q-quantile (0..1) of the finite values.
double quantileOf(std::vector<double> v, double q) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}
}  // namespace

const char* figureSeriesKindName(FigureSeries::Kind kind) {
  switch (kind) {
    case FigureSeries::Kind::kGroundTruth:
      return "ground truth";
    case FigureSeries::Kind::kOk:
      return "ok";
    case FigureSeries::Kind::kFailed:
      return "failed";
  }
  return "?";
}

MatrixFigure matrixTopView(const MatrixInfo& info, const std::vector<MatrixCell>& cells,
                           const std::string& dataset_label, const std::vector<StampedPose>& groundtruth) {
  MatrixFigure f;
  f.top_view = true;
  f.xlabel = "x [m]";
  f.ylabel = "y [m]";
  const auto drawn = drawnOn(info, cells, dataset_label);
  // The ground truth whenever there is one: where the runs should have gone, even when none ran.
  FigureSeries gt{"ground truth", FigureSeries::Kind::kGroundTruth, {}, {}, false};
  decimated(groundtruth.size(), [&](std::size_t i) {
    gt.x.push_back(groundtruth[i].p.x());
    gt.y.push_back(groundtruth[i].p.y());
  });
  if (!gt.x.empty()) f.series.push_back(std::move(gt));
  for (const Drawn& d : drawn) {
    FigureSeries s{d.failed ? failedLabel(*d.cell) : d.cell->case_name,
                   d.failed ? FigureSeries::Kind::kFailed : FigureSeries::Kind::kOk,
                   {},
                   {},
                   d.failed};
    const auto& P = d.r->poses;
    decimated(P.size(), [&](std::size_t i) {
      s.x.push_back(P[i].p_est.x());
      s.y.push_back(P[i].p_est.y());
    });
    f.series.push_back(std::move(s));
  }
  // The area: the ground truth and the successful runs, widened by the failed ones only as far as
  // half the span beyond it.
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  auto grow = [&](double x, double y) {
    x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
  };
  for (const auto& s : f.series)
    if (s.kind != FigureSeries::Kind::kFailed)
      for (std::size_t i = 0; i < s.x.size(); ++i) grow(s.x[i], s.y[i]);
  if (std::isfinite(x0)) {
    const double span = std::max({x1 - x0, y1 - y0, 1.0});
    const double lx0 = x0 - 0.5 * span, lx1 = x1 + 0.5 * span, ly0 = y0 - 0.5 * span, ly1 = y1 + 0.5 * span;
    for (const auto& s : f.series)
      if (s.kind == FigureSeries::Kind::kFailed)
        for (std::size_t i = 0; i < s.x.size(); ++i)
          grow(std::clamp(s.x[i], lx0, lx1), std::clamp(s.y[i], ly0, ly1));
  } else {
    // Only failed runs (and no ground truth): their bulk, not a divergence's tail.
    std::vector<double> xs, ys;
    for (const auto& s : f.series) {
      xs.insert(xs.end(), s.x.begin(), s.x.end());
      ys.insert(ys.end(), s.y.begin(), s.y.end());
    }
    if (!xs.empty()) x0 = quantileOf(xs, 0.02), x1 = quantileOf(xs, 0.98), y0 = quantileOf(ys, 0.02), y1 = quantileOf(ys, 0.98);
  }
  if (std::isfinite(x0)) f.x0 = x0, f.x1 = x1, f.y0 = y0, f.y1 = y1;
  std::string how;
  for (const Drawn& d : drawn)
    if (!d.failed) {
      how = alignmentTitle(d.r->options);
      break;
    }
  if (how.empty() && !drawn.empty()) how = alignmentTitle(drawn.front().r->options);
  std::size_t n_failed = 0;
  for (const Drawn& d : drawn) n_failed += d.failed ? 1 : 0;
  f.title = drawn.empty() ? fmt::format("Top view (x-y) on {}: ground truth only, no case ran to compare", dataset_label)
            : n_failed == drawn.size()
                ? fmt::format("Top view (x-y) on {}: every run failed, drawn up to its failure ({})", dataset_label, how)
                : fmt::format("Top view (x-y) on {}, estimates {}", dataset_label, how);
  return f;
}

MatrixFigure matrixErrorFigure(const MatrixInfo& info, const std::vector<MatrixCell>& cells,
                               const std::string& dataset_label, double t0) {
  MatrixFigure f;
  f.xlabel = std::abs(t0) > 0.0 ? fmt::format("time since the ground truth's first pose (t = {:.2f} s) [s]", t0)
                                : std::string("time since the ground truth's first pose [s]");
  f.ylabel = "XY error (m)";
  f.title = fmt::format("XY error over time on {} (ATE, per case)", dataset_label);
  const auto drawn = drawnOn(info, cells, dataset_label);
  double w0 = std::numeric_limits<double>::infinity(), w1 = -w0;
  double ok_max = 0.0, failed_bulk = 0.0;
  bool shade = false;
  for (const Drawn& d : drawn) {
    FigureSeries s{d.failed ? failedLabel(*d.cell) : d.cell->case_name,
                   d.failed ? FigureSeries::Kind::kFailed : FigureSeries::Kind::kOk,
                   {},
                   {},
                   d.failed};
    const auto& P = d.r->poses;
    std::vector<double> errors;
    errors.reserve(P.size());
    for (const auto& e : P) {
      errors.push_back(e.errorXY());
      // The window of the first successful run (they share the ground truth and its start).
      if (!d.failed && !shade && e.in_window) {
        w0 = std::min(w0, e.t - t0);
        w1 = std::max(w1, e.t - t0);
      }
    }
    if (!d.failed && std::isfinite(w1)) shade = d.r->options.align != eval::AlignMode::kNone;
    decimated(P.size(), [&](std::size_t i) {
      s.x.push_back(P[i].t - t0);
      s.y.push_back(errors[i]);
    });
    if (d.failed) {
      // All of it, unless its last errors run off (a divergence): then up to twice its bulk.
      double most = 0.0;
      for (double e : errors) most = std::max(most, e);
      failed_bulk = std::max(failed_bulk, std::min(most, 2.0 * quantileOf(errors, 0.9)));
    } else
      for (double e : errors) ok_max = std::max(ok_max, e);
    f.series.push_back(std::move(s));
  }
  if (shade && w1 > w0) f.shade0 = w0, f.shade1 = w1;
  // The value axis: up to the successful runs' largest error and the failed runs' (a divergence's
  // last, huge errors are cut at the top, the failure marker on the edge).
  const double top = std::max(ok_max, failed_bulk);
  if (top > 0.0) f.y1 = top;
  return f;
}

cv::Mat drawMatrixFigure(const MatrixFigure& f) {
  std::size_t k = 0;
  auto colour = [&k](const FigureSeries& s) {
    return s.kind == FigureSeries::Kind::kGroundTruth ? eval::kGtColor : eval::seriesColor(k++);
  };
  if (f.top_view) {
    std::vector<eval::PlotTrack> tracks;
    for (const auto& s : f.series) {
      eval::PlotTrack t{s.label, {}, colour(s), s.kind == FigureSeries::Kind::kGroundTruth ? 3 : 2, s.failure_marker};
      for (std::size_t i = 0; i < s.x.size(); ++i) t.p.emplace_back(s.x[i], s.y[i], 0.0);
      tracks.push_back(std::move(t));
    }
    // Equal axis scales: the height follows the data's aspect ratio within readable limits.
    const int width = 1200;
    int height = 700;
    const bool ranged = std::isfinite(f.x0) && f.x1 >= f.x0;
    if (ranged && f.x1 > f.x0) {
      const double span = std::max({f.x1 - f.x0, f.y1 - f.y0, 1e-3});
      const double aspect = (f.y1 - f.y0 + 0.12 * span) / (f.x1 - f.x0 + 0.12 * span);
      height = std::clamp(static_cast<int>(std::lround((width - 150) * aspect)) + 120, 420, 900);
    }
    const eval::PlotRange range{f.x0, f.x1, f.y0, f.y1};
    return eval::drawTopView(tracks, f.title, {width, height}, ranged ? &range : nullptr);
  }
  std::vector<eval::PlotCurve> curves;
  for (const auto& s : f.series) curves.push_back({s.label, s.x, s.y, colour(s), s.failure_marker});
  return eval::drawTimeSeries(curves, f.title, f.ylabel, {1200, 520}, f.shade0, f.shade1,
                              f.shade1 > f.shade0 ? "alignment" : "", f.xlabel, f.y1);
}

std::string formatFigureCsv(const MatrixFigure& f) {
  std::string s = f.top_view ? "series,label,kind,x_m,y_m,failure\n" : "series,label,kind,t_s,xy_error_m,failure\n";
  for (std::size_t k = 0; k < f.series.size(); ++k) {
    const FigureSeries& r = f.series[k];
    for (std::size_t i = 0; i < r.x.size(); ++i)
      s += fmt::format("{},{},{},{},{},{}\n", k, csvField(r.label), figureSeriesKindName(r.kind), csvNumber(r.x[i]),
                       csvNumber(r.y[i]), r.failure_marker && i + 1 == r.x.size() ? 1 : 0);
  }
  return s;
}

}  // namespace dvio::app
