// Pieces `dvio matrix` and `dvio sweep` share: a bounded pool of child processes (every run of a
// case is its own `dvio run` process, so a crash or divergence of one never takes down the
// others), the reading of a run's JSON summary, the one-line verdict of a run ("ok" or
// "failed at t = ... s: reason"), seed lists, and small formatting helpers.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "association_options.hpp"
#include "dvio/eval/alignment.hpp"

namespace CLI {
class App;
}

namespace dvio::app {

// ------------------------------------------------------------------ shared options
/// What `dvio matrix` and `dvio sweep` both take: the data (folders/URIs or seeds of the synthetic
/// scenario), how many runs at a time, and how each run's ATE is scored.
struct BatchOptions {
  std::vector<std::string> data;
  std::string seeds, camera, scenario = "icewater";
  double duration = 0.0, timeout = 0.0;
  int jobs = 0;
  std::string align = eval::alignModeName(eval::kDefaultAlign);  // as `dvio run` and `dvio eval`
  double align_window = eval::kDefaultAlignWindow;
  AssociationCli association;  // --t-max-diff, --interpolate, --max-interpolation-gap, as `dvio eval`
};

/// Declares --data, --seeds, --duration, --camera, --scenario, --jobs, --timeout, --align,
/// --align-window and the association options on `sub` (the --seeds help differs between the two
/// commands).
void addBatchOptions(CLI::App* sub, BatchOptions& o, const std::string& seeds_help);

/// Jobs to run at once: --jobs, else the number of cores.
int batchJobs(const BatchOptions& o);

/// Arguments of one `dvio run` child after the program name: the config, the dataset, the files it
/// writes in its working directory (traj.tum, run.json), the scoring options and `log_level` ("":
/// --quiet).
std::vector<std::string> runArguments(const std::string& config, const std::string& dataset, const std::string& align,
                                      double align_window, const AssociationCli& association = {},
                                      const std::string& log_level = "");

/// `dvio run`'s exit status for a case that does not apply to the recording (a plugin needs a
/// stream the recording lacks): the run is "not applicable", neither ok nor failed.
inline constexpr int kExitNotApplicable = 3;

// ------------------------------------------------------------------ child processes
struct ChildSpec {
  std::vector<std::string> argv;         ///< argv[0] is the program (an absolute path)
  std::string cwd;                       ///< working directory of the child ("" = the parent's)
  std::string stdout_path, stderr_path;  ///< files that receive the child's output (truncated)
  double timeout_s = 0.0;                ///< wall-clock limit; 0 = none
};

struct ChildOutcome {
  int exit_code = -1;  ///< exit status when the child exited normally, else -1
  int signal = 0;      ///< signal that ended the child (0 = none)
  bool timed_out = false;
  bool spawn_failed = false;
  std::string spawn_error;
  double wall_s = 0.0;
  bool ok() const { return !spawn_failed && !timed_out && signal == 0 && exit_code == 0; }
};

/// The running executable (/proc/self/exe), so that children are the same `dvio` binary.
std::string selfExecutable();

/// Runs every spec with at most `jobs` children at a time.  `on_done(i, outcome)` is called in the
/// parent as child i ends; `on_tick(done, running)` about every 50 ms (both may be empty).  A child
/// that outlives its timeout is killed (SIGKILL).  Children die with the parent (PR_SET_PDEATHSIG),
/// so an interrupted matrix or sweep leaves no orphan writing into its folder.
void runChildren(const std::vector<ChildSpec>& specs, int jobs,
                 const std::function<void(std::size_t, const ChildOutcome&)>& on_done,
                 const std::function<void(std::size_t, std::size_t)>& on_tick = {});

/// A progress line on stderr ("\r  matrix: 3/20 runs done, 1 failed, 2 running, 0:42"), shown only
/// when `enabled` (stdout is a terminal and not --quiet).
class ProgressLine {
 public:
  ProgressLine(bool enabled, std::string what, std::size_t total);
  void update(std::size_t done, std::size_t failed, std::size_t running);
  void finish();

 private:
  bool enabled_;
  std::string what_;
  std::size_t total_;
  double start_;
  bool drawn_ = false;
  std::array<std::size_t, 3> last_{~std::size_t{0}, 0, 0};
  double last_draw_ = 0.0;
};


// ------------------------------------------------------------------ datasets
/// "1-5", "1,3,7", "2-4,9" -> seeds in the given order; UsageError naming the option otherwise.
std::vector<long> parseSeeds(const std::string& text, const std::string& option = "--seeds");

/// synthetic:SCENARIO?seed=N[&duration=S][&camera=MODE] (duration <= 0 and an empty camera are left
/// to the scenario's defaults).
/// A --data argument of matrix or sweep: an existing folder or file (a bag, a log) made absolute,
/// for runs that execute in their own folders, or a URI with a scheme (dvio::uriScheme, the one
/// rule); anything else is an InputError naming it ("no such file or directory").
std::string resolveDataArgument(const std::string& d);

std::string syntheticUri(const std::string& scenario, long seed, double duration, const std::string& camera);

// ------------------------------------------------------------------ the run summary (`dvio run --json`)
struct RunRecord {
  bool present = false;  ///< the JSON file exists and parses
  bool ok = false;
  double fail_time = std::numeric_limits<double>::quiet_NaN();
  std::string failure;
  std::string not_applicable;  ///< why the case does not apply to the recording ("no camera in seg2"), if so
  double wall_seconds = std::numeric_limits<double>::quiet_NaN();
  double end_time = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::string> warnings;  ///< the run's health warnings ("ok, with warnings")
  bool has_ate = false;  ///< the "ate" block is present (the dataset had ground truth)
  double rmse_x = std::numeric_limits<double>::quiet_NaN(), rmse_y = rmse_x, xy_paper = rmse_x, rmse_planar = rmse_x,
         rmse_3d = rmse_x;
  double drift_percent = rmse_x;  ///< final 3D error / distance travelled (%)
  double nees_position = rmse_x, nees_orientation = rmse_x;
};
/// Reads the JSON that `dvio run --json` writes; a missing or unreadable file gives present = false.
RunRecord readRunJson(const std::string& path);

/// The verdict on one run, from what the process did and what it wrote.
struct RunVerdict {
  bool ok = false;
  /// The case does not apply to the recording (`dvio run` exit status 3): neither ok nor failed.
  bool not_applicable = false;
  double fail_time = std::numeric_limits<double>::quiet_NaN();  ///< when the filter failed, if known
  std::string reason;                                           ///< "" when ok
  /// "ok", "ok, with warnings: ...", "n/a (no camera in seg2)", "failed at t = 12.30 s: reason" or
  /// "failed: reason"
  std::string message;
  bool warned = false;  ///< ok, with warnings
  bool failed() const { return !ok && !not_applicable; }
  /// "ok", "ok, with warnings", "n/a" or "failed": the status column of the tables.
  std::string status() const;
};
/// exit_code < 0 means "did not exit normally" (then `signal` or `timed_out` say why).
RunVerdict judgeRun(int exit_code, int signal, bool timed_out, double timeout_s, const RunRecord& json,
                    const std::string& stderr_text);
RunVerdict judgeRun(const ChildOutcome& child, double timeout_s, const RunRecord& json, const std::string& stderr_text);

/// The last sentence a failed `dvio run` wrote to stderr ("dvio: " removed), or "".
std::string lastErrorLine(const std::string& stderr_text);

// ------------------------------------------------------------------ formatting and files
std::string readTextFile(const std::string& path);  ///< "" when missing
/// Writes `text` to `path` atomically (temporary file + rename); InputError naming the file on failure.
void writeTextFile(const std::string& path, const std::string& text);

/// RFC 4180 field: quoted when it holds a comma, quote or newline.
std::string csvField(const std::string& s);
/// Splits one CSV line (RFC 4180 quoting).
std::vector<std::string> splitCsvLine(const std::string& line);
/// %.9g, or "" for NaN (an empty CSV cell).
std::string csvNumber(double v);
/// A Markdown table cell: '|' escaped, newlines flattened.
std::string mdCell(const std::string& s);
/// Single-quoted for bash.
std::string shellQuote(const std::string& s);

/// Mean and sample standard deviation (n - 1; 0 for a single value) of the finite values.
struct MeanStd {
  double mean = std::numeric_limits<double>::quiet_NaN();
  double std = std::numeric_limits<double>::quiet_NaN();
  std::size_t n = 0;
};
MeanStd meanStd(const std::vector<double>& values);
/// "0.123 ± 0.004" (n > 1), "0.123" (n == 1), "–" (n == 0).
std::string formatMeanStd(const MeanStd& m, int decimals = 3);

/// FNV-1a, 64 bit (stable across platforms and runs: it names result folders).
std::uint64_t fnv1a64(const std::string& s);

/// A name usable as a file name: [A-Za-z0-9._-] kept, anything else '_'.
std::string fileSafe(const std::string& s);

}  // namespace dvio::app
