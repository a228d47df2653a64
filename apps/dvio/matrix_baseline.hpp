// The regression baseline of `dvio matrix` (tests/regression/baseline.yaml): for each named
// scenario (seeds, duration, camera mode, which cases) the expected status and XY RMSE of every
// case.  `dvio matrix --baseline FILE` compares a fresh matrix with it; `--write-baseline FILE`
// records the current results (scripts/regenerate-baseline.sh).
//
// A case regresses when it used to succeed and now fails (or no longer applies to the recordings),
// or when its XY RMSE — the paper's RMSE(X-Y) = (RMSE(X) + RMSE(Y)) / 2, Table II — exceeds the
// recorded one by more than the tolerance (25 % unless the file says otherwise).  Everything else
// (a new case, a case that now succeeds, a large improvement, a change between failing and not
// applicable) is a note asking for the baseline to be regenerated.
#pragma once

#include <limits>
#include <string>
#include <vector>

namespace dvio::app {

/// What the matrix measured for one case (over all its datasets).
struct CaseResult {
  std::string name;
  std::size_t runs = 0, ok = 0;
  /// Runs on recordings the case does not apply to (a stream it needs is missing): neither ok nor
  /// failed, and not counted in `applicable()`.
  std::size_t not_applicable = 0;
  std::string not_applicable_reason;  ///< of the first such run
  double xy_paper = std::numeric_limits<double>::quiet_NaN();     ///< mean over the datasets that ran
  double rmse_planar = std::numeric_limits<double>::quiet_NaN();  ///< likewise
  std::string first_failure;  ///< message of the first failed run ("" when none failed)
  /// The earliest failure time of its failed runs (NaN when none failed or the time is unknown):
  /// on a recording where a case is known to fail (a VIO whose images end), how long it lasts.
  double first_fail_time = std::numeric_limits<double>::quiet_NaN();
  std::size_t applicable() const { return runs - not_applicable; }
  /// Every run it applies to succeeded (and it applies to one at least).
  bool succeeded() const { return applicable() > 0 && ok == applicable(); }
  /// It applies to none of the recordings.
  bool allNotApplicable() const { return runs > 0 && not_applicable == runs; }
};

struct BaselineEntry {
  std::string name;
  bool ok = false;
  double xy_rmse = std::numeric_limits<double>::quiet_NaN();
  double planar_rmse = std::numeric_limits<double>::quiet_NaN();
  bool not_applicable = false;  ///< `status: n/a`: the case applies to none of the scenario's recordings
  /// `fail_time` of a failed case (s, optional): failing earlier than this by more than the
  /// tolerance is a regression.
  double fail_time = std::numeric_limits<double>::quiet_NaN();
};

struct BaselineScenario {
  std::string name;
  std::string seeds = "1";
  double duration = 0.0;           ///< s; 0 = the scenario's full length
  std::string camera;              ///< "" = the scenario's default
  bool all_cases = true;           ///< `cases: all`: every configs/caseNN.yaml
  std::vector<std::string> cases;  ///< when !all_cases
  double timeout = 0.0;            ///< per-run limit (s) the regression test passes to the matrix; 0 = none
  /// `data:` recordings (the matrix's --data), relative to the baseline file's folder; empty: the
  /// synthetic scenario with `seeds`, `duration`, `camera`.
  std::vector<std::string> data;
  /// The scenario's own `tolerance` (a fraction; NaN: the file's).
  double tolerance = std::numeric_limits<double>::quiet_NaN();
  std::vector<BaselineEntry> expect;
  const BaselineEntry* find(const std::string& case_name) const;
};

struct Baseline {
  double tolerance = 0.25;
  std::vector<BaselineScenario> scenarios;
  const BaselineScenario* find(const std::string& name) const;
  BaselineScenario* find(const std::string& name);
};

/// Reads a baseline file; InputError naming the file, line and key for anything malformed.
Baseline readBaseline(const std::string& path);
/// The file's text (with the comment header saying how to regenerate it).
std::string formatBaseline(const Baseline& b);

struct BaselineCheck {
  std::vector<std::string> regressions;  ///< each one sentence naming the case
  std::vector<std::string> notes;
  bool passed() const { return regressions.empty(); }
  std::string report(const std::string& scenario) const;
};

/// Compares the cases of one matrix with a scenario of the baseline.
BaselineCheck compareWithBaseline(const std::vector<CaseResult>& results, const BaselineScenario& scenario,
                                  double tolerance);

/// The expectations of a scenario from the current results (status ok only when every run of the
/// case succeeded).
std::vector<BaselineEntry> baselineEntries(const std::vector<CaseResult>& results);

}  // namespace dvio::app
