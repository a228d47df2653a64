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

}  // namespace

std::vector<CaseResult> caseResults(const MatrixInfo& info, const std::vector<MatrixCell>& cells) {
  std::vector<CaseResult> out;
  for (const auto& name : info.cases) {
    const auto cs = cellsOf(cells, name);
    CaseResult r;
    r.name = name;
    r.runs = cs.size();
    for (const auto* c : cs) {
      if (c->verdict.ok)
        ++r.ok;
      else if (r.first_failure.empty())
        r.first_failure = c->dataset_label + ": " + c->verdict.message;
    }
    r.xy_paper = metricOf(cs, kMetrics[2].get).mean;
    r.rmse_planar = metricOf(cs, kMetrics[3].get).mean;
    out.push_back(r);
  }
  return out;
}

std::string formatTableII(const MatrixInfo& info, const std::vector<MatrixCell>& cells) {
  std::string s = "| ATE (m) |";
  std::string rule = "|---|";
  for (const auto& c : info.cases) {
    s += " " + mdCell(c) + " |";
    rule += "---:|";
  }
  s += "\n" + rule + "\n";
  std::vector<std::vector<const MatrixCell*>> per_case;
  for (const auto& c : info.cases) per_case.push_back(cellsOf(cells, c));
  for (const auto& m : kMetrics) {
    s += fmt::format("| {} |", m.label);
    for (const auto& cs : per_case) {
      const MeanStd v = metricOf(cs, m.get);
      s += " " + (v.n > 0 ? formatMeanStd(v) : std::string("failed")) + " |";
    }
    s += "\n";
  }
  s += "| runs ok |";
  for (const auto& cs : per_case) {
    std::size_t ok = 0;
    for (const auto* c : cs) ok += c->verdict.ok ? 1 : 0;
    s += fmt::format(" {}/{} |", ok, cs.size());
  }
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
  std::string s = "| RPE |";
  std::string rule = "|---|";
  for (const auto& c : info.cases) {
    s += " " + mdCell(c) + " |";
    rule += "---:|";
  }
  s += "\n" + rule + "\n";
  for (const auto& m : metrics) {
    s += fmt::format("| {} |", m.label);
    for (const auto& name : info.cases) {
      std::vector<double> v;
      for (const auto* c : cellsOf(cells, name))
        if (c->verdict.ok && c->rpe && std::isfinite(m.get(*c->rpe))) v.push_back(m.get(*c->rpe));
      const MeanStd ms = meanStd(v);
      s += " " + (ms.n > 0 ? formatMeanStd(ms) : std::string("–")) + " |";
    }
    s += "\n";
  }
  return s;
}

std::string formatMatrixMarkdown(const MatrixInfo& info, const std::vector<MatrixCell>& cells) {
  std::string s = "# Case matrix: ATE RMSE per case (the paper's Table II)\n\n";
  s += info.datasets_line + "\n" + info.alignment_line + "\n";
  s += "Each cell is the mean ± sample standard deviation over the datasets on which the case ran; "
       "\"failed\" when it ran on none.\n\n";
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
                                          c.verdict.ok ? "ok" : "failed",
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

std::vector<const MatrixCell*> evaluatedOn(const MatrixInfo& info, const std::vector<MatrixCell>& cells,
                                           const std::string& dataset_label) {
  std::vector<const MatrixCell*> out;
  for (const auto& name : info.cases)
    for (const auto* c : cellsOf(cells, name))
      if (c->dataset_label == dataset_label && c->verdict.ok && c->ate) out.push_back(c);
  return out;
}
}  // namespace

cv::Mat drawMatrixTrajectories(const MatrixInfo& info, const std::vector<MatrixCell>& cells,
                               const std::string& dataset_label) {
  const auto cs = evaluatedOn(info, cells, dataset_label);
  std::vector<eval::PlotTrack> tracks;
  // Ground truth over the longest evaluated run (every run's ground truth is the same file).
  const MatrixCell* longest = nullptr;
  for (const auto* c : cs)
    if (!longest || c->ate->poses.size() > longest->ate->poses.size()) longest = c;
  eval::PlotTrack gt{"ground truth", {}, eval::kGtColor, 3};
  if (longest)
    for (const auto& e : longest->ate->poses) gt.p.push_back(e.p_gt);
  tracks.push_back(gt);
  std::size_t k = 0;
  for (const auto* c : cs) {
    eval::PlotTrack t{c->case_name, {}, eval::seriesColor(k++), 2};
    t.p.reserve(c->ate->poses.size());
    for (const auto& e : c->ate->poses) t.p.push_back(e.p_est);
    tracks.push_back(std::move(t));
  }
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
  for (const auto& tr : tracks)
    for (const Vec3& p : tr.p) {
      xmin = std::min(xmin, p.x());
      xmax = std::max(xmax, p.x());
      ymin = std::min(ymin, p.y());
      ymax = std::max(ymax, p.y());
    }
  // Equal axis scales: the height follows the data's aspect ratio within readable limits.
  const int width = 1200;
  int height = 700;
  if (xmax > xmin) {
    const double span = std::max({xmax - xmin, ymax - ymin, 1e-3});
    const double aspect = (ymax - ymin + 0.12 * span) / (xmax - xmin + 0.12 * span);
    height = std::clamp(static_cast<int>(std::lround((width - 150) * aspect)) + 120, 420, 900);
  }
  const std::string how = cs.empty() ? std::string("no case ran") : alignmentTitle(cs.front()->ate->options);
  return eval::drawTopView(tracks, fmt::format("Top view (x-y) on {}, estimates {}", dataset_label, how),
                           {width, height});
}

cv::Mat drawMatrixErrors(const MatrixInfo& info, const std::vector<MatrixCell>& cells,
                         const std::string& dataset_label) {
  const auto cs = evaluatedOn(info, cells, dataset_label);
  std::vector<eval::PlotCurve> curves;
  std::size_t k = 0;
  double t0 = 0.0, t1 = 0.0;
  for (const auto* c : cs) {
    eval::PlotCurve cv{c->case_name, {}, {}, eval::seriesColor(k++)};
    cv.t.reserve(c->ate->poses.size());
    cv.y.reserve(c->ate->poses.size());
    for (const auto& e : c->ate->poses) {
      cv.t.push_back(e.t);
      cv.y.push_back(e.errorXY());
      if (e.in_window) t1 = std::max(t1, e.t);
    }
    if (k == 1) t0 = c->ate->t_first;
    t0 = std::min(t0, c->ate->t_first);
    curves.push_back(std::move(cv));
  }
  const bool shade = !cs.empty() && cs.front()->ate->options.align != eval::AlignMode::kNone && t1 > t0;
  return eval::drawTimeSeries(curves, fmt::format("XY error over time on {} (ATE, per case)", dataset_label),
                              "XY error (m)", {1200, 520}, shade ? t0 : 0.0, shade ? t1 : 0.0,
                              shade ? "alignment" : "");
}

}  // namespace dvio::app
