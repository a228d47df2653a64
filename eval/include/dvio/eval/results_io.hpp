// Evaluation results on disk (issue 15, like evo's --save_results and evo_res): one folder per
// estimate with
//   summary.json  the ATE (and RPE) figures as `dvio eval --json` prints them, each number in the
//                 shortest form that reads back exactly, plus the label;
//   poses.csv     per associated pose: time, distance travelled, ground truth, aligned estimate,
//                 error vector and norms, orientation error, in the alignment window, NEES;
//   rpe.csv       per RPE pair (with --rpe): indices, times, distance, length, errors.
// `dvio eval --compare DIR...` and the matrix read them back and print the same tables and plots a
// fresh evaluation gives, without the trajectories.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "dvio/eval/evaluate.hpp"
#include "dvio/eval/rpe.hpp"

namespace dvio::eval {

struct SavedEvaluation {
  std::string label;
  EvalResult ate;
  std::optional<RpeResult> rpe;
};

/// Writes summary.json, poses.csv (and rpe.csv) into `dir`, creating it.  Throws dvio::InputError
/// naming the file when a write fails.
void saveEvaluation(const std::string& dir, const SavedEvaluation& e);

/// Reads a folder written by saveEvaluation.  Throws dvio::InputError naming the file (and line)
/// at fault.
SavedEvaluation loadEvaluation(const std::string& dir);

/// The evaluation folders under `dir`: `dir` itself when it holds summary.json, else its
/// sub-folders that do (sorted by name; what `--save DIR` writes for several estimates).  Throws
/// dvio::InputError when there is none.
std::vector<std::string> evaluationFolders(const std::string& dir);

}  // namespace dvio::eval
