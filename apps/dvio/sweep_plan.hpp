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

#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dvio/params.hpp"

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

/// The declaration of parameter `param` of plugin `type`; nullopt when unknown (the plugin cannot
/// be loaded or has no such parameter: the plugins' own check reports that before any run).
using ParamLookup = std::function<std::optional<ParamSpec>(const std::string& type, const std::string& param)>;
/// Looks the declarations up in the plugins themselves (PluginLoader over `plugin_path` and the
/// default folders), each plugin loaded once.
ParamLookup pluginParamLookup(const std::vector<std::string>& plugin_path);

/// A scalar number given for a list parameter (a per-axis sigma) becomes that list with the
/// number in every place: `list_size` copies, else as many as the default has, else one (the
/// plugins read a one-element list as "every axis").  Keys `plugins.INSTANCE.PARAM` and
/// `init.PARAM`; true when `root` was changed.
bool broadcastScalar(ConfigNode& root, const std::string& key, const ParamLookup& lookup);

/// How a grid value prints in the tables: a list whose entries are all equal as that entry
/// (`[0.05,0.05,0.05]` -> `0.05`), other lists as `[0.1, 0.2, 0.3]`, `~` as `(removed)`, a
/// scalar as it is.
std::string paramDisplay(const std::string& yaml_value);

struct SweepDefinition {
  std::string base;  ///< base config path
  std::vector<GridAxis> grid;
  std::vector<std::string> sets;  ///< fixed --set overrides (applied before the grid values)
  std::vector<std::pair<std::string, std::string>> datasets;  ///< (seed or "", dataset spec)
  std::string align = "se3";
  double align_window = 90.0;
  AssociationCli association;  ///< as `dvio eval` (passed to every run)
  double timeout = 0.0;        ///< per run, s (0 = none)
  std::string log_level;       ///< --log-level of the runs ("": they run --quiet); not part of a run's key
  /// For broadcasting scalars to list parameters; empty: the plugins' own declarations.
  ParamLookup param_lookup;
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

/// The plan of a rerun with the runs an earlier sweep in the same folder finished kept (merged by
/// parameter point): the current plan's runs first (task ids 0..n-1, as its Slurm array uses
/// them), then every finished earlier run that is neither the same run (same key) nor the same
/// parameter point (same values, seed and dataset: the current run supersedes it).  Grid keys only
/// one of the two sweeps varies are columns of both; a run that did not vary one shows "" there.
/// `finished(run)` says whether an earlier run has finished.
SweepPlan mergeWithEarlier(const SweepPlan& current, const SweepPlan& earlier,
                           const std::function<bool(const SweepRun&)>& finished);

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
/// "ok", "ok, with warnings", "failed", "n/a" or "missing".
std::string sweepStatus(const SweepResult& r);
std::string formatResultsCsv(const SweepPlan& plan, const std::vector<SweepResult>& results);
/// Mean ± std over the seeds of each parameter set (Markdown): the runs by status (ok, ok with
/// warnings, failed, n/a), then RMSE X / Y / X-Y / planar / 3D, final drift and NEES over the runs
/// that finished (with warnings or not).
std::string formatSweepSummary(const SweepPlan& plan, const std::vector<SweepResult>& results);

}  // namespace dvio::app
