// What `dvio matrix` writes: the paper's Table II (RMSE X, Y, X-Y per case, here with the mean and
// spread over seeds, plus the planar RMSE), one CSV row per case x dataset, the top view of every
// case with the ground truth (Fig. 6a) and the XY error over time (Fig. 6b).  The ATE figures are
// dvio::eval::evaluate's, the same numbers `dvio eval` prints for the same files.
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dvio/eval/evaluate.hpp"
#include "dvio/measurement.hpp"
#include "dvio/eval/rpe.hpp"
#include "matrix_baseline.hpp"
#include "matrix_common.hpp"

namespace dvio::app {

/// One case on one dataset.
struct MatrixCell {
  std::string case_name, config;
  std::string dataset_label, dataset;  ///< label ("seed 3") and what was passed to --data
  std::string trajectory;              ///< the TUM file the run wrote
  std::string groundtruth;             ///< the TUM file it was evaluated against ("" none)
  RunVerdict verdict;
  double run_seconds = std::numeric_limits<double>::quiet_NaN();  ///< the estimator's wall time
  std::optional<eval::EvalResult> ate;  ///< when the run succeeded and the dataset has ground truth
  std::optional<eval::RpeResult> rpe;   ///< with the ATE: RPE (1 frame) and the KITTI segment drift
  std::string eval_note;                ///< why there is no ATE although the run succeeded
  /// A failed run's trajectory up to its failure, evaluated for the figures only (the tables say
  /// "failed"): where it went wrong is what the figures show.
  std::optional<eval::EvalResult> partial;
};

struct MatrixInfo {
  std::vector<std::string> cases;     ///< column order
  std::vector<std::string> datasets;  ///< labels, row order within a case
  std::string datasets_line;          ///< one sentence describing the datasets
  std::string alignment_line;         ///< one sentence describing the alignment
};

/// Per-case aggregate over the datasets (mean of the successful runs).
std::vector<CaseResult> caseResults(const MatrixInfo& info, const std::vector<MatrixCell>& cells);

/// table.md: Table II (metrics as rows, cases as columns, "mean ± std" over the datasets) followed
/// by one row per run, a failed run saying "failed at t = ... s: reason".
std::string formatMatrixMarkdown(const MatrixInfo& info, const std::vector<MatrixCell>& cells);
/// The Table II part alone, as printed on stdout.
std::string formatTableII(const MatrixInfo& info, const std::vector<MatrixCell>& cells);
/// Beside Table II: the KITTI segment drift (translation %, rotation deg/100 m) and the 1-frame
/// RPE per case, "mean ± std" over the datasets, in the same columns.
std::string formatRpeTableII(const MatrixInfo& info, const std::vector<MatrixCell>& cells);
/// table.csv: header + one row per case x dataset with every metric.
std::string formatMatrixCsv(const std::vector<MatrixCell>& cells);
/// Column names of table.csv, in order.
const std::vector<std::string>& matrixCsvColumns();

/// One drawn series of a matrix figure, with the data it is drawn from (written beside the PNG as
/// CSV, so what a figure shows can be read back).
struct FigureSeries {
  enum class Kind { kGroundTruth, kOk, kFailed };
  std::string label;  ///< legend text: "ground truth", "case06", "case01: failed at t = 35.20 s"
  Kind kind = Kind::kOk;
  std::vector<double> x, y;     ///< top view: east, north (m); errors: time (s), XY error (m)
  bool failure_marker = false;  ///< a cross at the last point: where the run stopped
};
const char* figureSeriesKindName(FigureSeries::Kind kind);  ///< "ground truth", "ok", "failed"

struct MatrixFigure {
  bool top_view = false;
  std::string title, xlabel, ylabel;
  std::vector<FigureSeries> series;  ///< in drawing order; the ground truth first in a top view
  double shade0 = 0.0, shade1 = 0.0;  ///< errors: the alignment window (shaded when shade1 > shade0)
  /// The area shown: the ground truth's and the successful runs' (top view), their error range
  /// (errors), so that a diverged run, kilometres off, does not shrink the others to a dot; it is
  /// cut at the frame, its failure marker kept on the edge.  NaN: the data's own range.
  double x0 = std::numeric_limits<double>::quiet_NaN(), x1 = x0, y0 = x0, y1 = x0;
};

/// Fig. 6a on `dataset_label`: its ground truth (`groundtruth`, drawn whenever it has poses, even
/// when no case ran), every successful case's aligned estimate, and every failed run's up to its
/// failure with a marker there and its failure time in the legend.
MatrixFigure matrixTopView(const MatrixInfo& info, const std::vector<MatrixCell>& cells,
                           const std::string& dataset_label, const std::vector<StampedPose>& groundtruth);
/// Fig. 6b: the XY error over time of the same runs, the time counted from `t0` (the ground
/// truth's first stamp), the alignment window shaded.
MatrixFigure matrixErrorFigure(const MatrixInfo& info, const std::vector<MatrixCell>& cells,
                               const std::string& dataset_label, double t0);
cv::Mat drawMatrixFigure(const MatrixFigure& figure);
/// The figure's data: series,label,kind,x,y,failure (1 on a failure marker's point).
std::string formatFigureCsv(const MatrixFigure& figure);
/// At most this many points per series are drawn and written (the first and the last kept).
inline constexpr std::size_t kFigurePointsPerSeries = 5000;

}  // namespace dvio::app
