// `dvio sweep`: the plan (cartesian product of the --grid axes times the seeds), the per-run folders
// keyed by a hash of the run's full configuration and dataset (so a rerun skips what finished and a
// changed base config never reuses a stale result), the manifest and sbatch array script of
// `--emit slurm`, and the collection of the per-run results into results.csv.
//
// Folder layout (DIR = --out):
//   manifest.tsv            task, key, seed, dataset, one column per grid key
//   runs/<key>/config.yaml  the merged configuration of the run (base + --set + grid values)
//   runs/<key>/traj.tum, run.json, stdout.log, stderr.log   what `dvio run` wrote
//   runs/<key>/status       written last, atomically: the run is finished when it exists
//   results.csv, summary.md (collect), sweep.sbatch + slurm/ (--emit slurm)
#pragma once

#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "dvio/runtime/config.hpp"
#include "matrix_common.hpp"

namespace dvio::app {

/// One --grid option: key=v1,v2,...  Values are YAML (lists and maps may hold commas: the split is at
/// top-level commas only), `~` removes the key (e.g. plugins.keyframe=~,{} toggles a plugin).
struct GridAxis {
  std::string key;
  std::vector<std::string> values;
};
GridAxis parseGridAxis(const std::string& arg);
/// Splits at commas outside [], {} and quotes.
std::vector<std::string> splitTopLevel(const std::string& s);

using ParamSet = std::vector<std::pair<std::string, std::string>>;  ///< key -> value, grid order
/// Cartesian product, the first axis varying slowest; one empty set when there is no axis.
std::vector<ParamSet> cartesianProduct(const std::vector<GridAxis>& axes);

struct SweepDefinition {
  std::string base;  ///< base config path
  std::vector<GridAxis> grid;
  std::vector<std::string> sets;  ///< fixed --set overrides (applied before the grid values)
  std::vector<std::pair<std::string, std::string>> datasets;  ///< (seed or "", dataset spec)
  std::string align = "se3";
  double align_window = 90.0;
  double timeout = 0.0;  ///< per run, s (0 = none)
};

struct SweepRun {
  std::size_t task = 0;  ///< 0-based; the Slurm array task id
  std::string key;       ///< 16 hex digits: FNV-1a of config + dataset + evaluation options
  ParamSet params;
  std::string seed;  ///< "" when the datasets came from --data
  std::string dataset;
  std::string config_yaml;  ///< merged configuration (empty when read back from a manifest)
};

struct SweepPlan {
  std::vector<std::string> param_names;
  std::vector<SweepRun> runs;
  /// The interpreted configuration of each parameter set (for validating the plugins before any run
  /// starts); empty when read back from a manifest.
  std::vector<RunConfig> points;
};

/// Builds the plan: loads the base config once per parameter set, applies --set then the grid values
/// (InputError / UsageError as `dvio run --set` would give them), makes plugin_path absolute and
/// writes the run's dataset into the config, so each config.yaml runs alone.
SweepPlan planSweep(const SweepDefinition& def);

/// manifest.tsv
std::string formatManifest(const SweepPlan& plan);
SweepPlan readManifest(const std::string& path);

/// The status file a finished run leaves (also written by the sbatch script).
struct RunStatus {
  bool present = false;
  int exit_code = -1;
  int signal = 0;
  bool timed_out = false;
  double timeout_s = 0.0;
  double process_seconds = std::numeric_limits<double>::quiet_NaN();
};
std::string formatStatus(const ChildOutcome& o, double timeout_s);
RunStatus readStatus(const std::string& path);

/// The sbatch array script for the tasks in `tasks` (all of them when empty).
struct SlurmOptions {
  std::string dvio;                 ///< absolute path of the dvio binary (DVIO in the environment overrides)
  std::vector<std::string> sbatch;  ///< extra "#SBATCH" options, e.g. --partition=short
  std::string job_name = "dvio-sweep";
};
std::string formatSlurmScript(const SweepPlan& plan, const std::string& dir, const SweepDefinition& def,
                              const SlurmOptions& opt, const std::vector<std::size_t>& tasks);
/// 0,1,2,5,7,8 -> "0-2,5,7-8"
std::string arrayRanges(const std::vector<std::size_t>& tasks);

/// One row of results.csv.
struct SweepResult {
  const SweepRun* run = nullptr;
  bool finished = false;
  RunVerdict verdict;
  RunRecord record;
  RunStatus status;
};
SweepResult collectRun(const std::string& dir, const SweepRun& run);
std::string formatResultsCsv(const SweepPlan& plan, const std::vector<SweepResult>& results);
/// Mean ± std over the seeds of each parameter set (Markdown).
std::string formatSweepSummary(const SweepPlan& plan, const std::vector<SweepResult>& results);

}  // namespace dvio::app
