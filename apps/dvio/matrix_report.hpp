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

/// Fig. 6a: the ground truth of `dataset_label` and every case's aligned estimate on it.
cv::Mat drawMatrixTrajectories(const MatrixInfo& info, const std::vector<MatrixCell>& cells,
                               const std::string& dataset_label);
/// Fig. 6b: XY error over time of every case on `dataset_label`, the alignment window shaded.
cv::Mat drawMatrixErrors(const MatrixInfo& info, const std::vector<MatrixCell>& cells,
                         const std::string& dataset_label);

}  // namespace dvio::app
