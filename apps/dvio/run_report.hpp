// The summary `dvio run` prints: initialization, per-stream counts, updates, plugin figures, ATE.
#pragma once

#include <string>
#include <vector>

#include "dvio/eval/evaluate.hpp"
#include "dvio/runtime/estimator.hpp"

namespace dvio::app {

std::string fs_basename(const std::string& path);

/// The run health check (issue 17, docs/reliability.md): one warning per update plugin whose
/// statistics are far from a consistent filter's (more than 30 % of its updates rejected by the
/// gate, a mean NIS above 3x its dimension over a window of updates, or innovations correlated from
/// one update to the next), naming the plugin and
/// the likely causes.  Plugins with fewer than kMinUpdatesForHealth updates are not judged.
constexpr long kMinUpdatesForHealth = 20;
constexpr double kMaxRejectionRate = 0.30;
constexpr double kMaxWindowNisPerDof = 3.0;
/// Innovations are not white when their lag-1 autocorrelation exceeds this and is significant
/// (more than kMinAutocorrelationSigma standard deviations of a white sequence, about
/// 1/sqrt(pairs * dim)): a clear effect, not chance.
constexpr double kMaxInnovationAutocorrelation = 0.15;
constexpr double kMinAutocorrelationSigma = 4.0;
std::vector<std::string> healthWarnings(const RunSummary& sum);
/// "ok", "ok, with warnings" or "failed at t = ... s: ...".  `source_warnings`: what the source
/// left out of a damaged recording (Source::warnings), which also makes the status "with warnings".
std::string runStatus(const RunSummary& sum, const std::vector<std::string>& source_warnings = {});
std::string formatRunReport(const std::string& config, const std::string& source, const std::string& traj,
                            const RunSummary& sum, const eval::EvalResult* ate,
                            const std::vector<std::string>& source_warnings = {});
/// The JSON summary `dvio run --json` writes.
/// The `--json` summary of a case that does not apply to the recording (NotApplicableError):
/// "ok": false, "status": "n/a", "not_applicable": the short reason ("no camera in seg2").
std::string notApplicableJson(const std::string& config, const std::string& data, const std::string& reason,
                              const std::string& message);
std::string runJson(const std::string& config, const std::string& source, const RunSummary& sum,
                    const eval::EvalResult* ate, const std::vector<std::string>& source_warnings = {});
/// Where `dvio run` writes: --out / --cov win; with --out and no --cov, a covariance the config
/// asks for goes beside the trajectory as STEM.cov.csv.
struct RunOutputs {
  std::string trajectory, covariance;
};
RunOutputs resolveRunOutputs(const std::string& out, const std::string& cov, const std::string& cfg_trajectory,
                             const std::string& cfg_covariance);

}  // namespace dvio::app
