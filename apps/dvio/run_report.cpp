#include "run_report.hpp"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "dvio/runtime/trajectory_io.hpp"

#include "dvio/error.hpp"

namespace dvio::app {

std::string fs_basename(const std::string& path) { return std::filesystem::path(path).filename().string(); }

std::vector<std::string> healthWarnings(const RunSummary& sum) {
  std::vector<std::string> w;
  static const char* kCauses =
      "likely causes: a wrong extrinsic (rotation or lever arm), a time offset, an axis sign, a scale factor, or a "
      "noise figure set too small";
  w.insert(w.end(), sum.warnings.begin(), sum.warnings.end());
  for (const auto& [who, u] : sum.updates)
    if (u.recoveries > 0)
      w.push_back(fmt::format("{}: the kernel recovered from a run of gate rejections {} time{} (the state, not the "
                              "sensor, was taken to be wrong; filter.recovery_time, docs/reliability.md)",
                              who, u.recoveries, u.recoveries == 1 ? "" : "s"));
  for (const auto& [who, u] : sum.updates) {
    if (u.total() < kMinUpdatesForHealth) continue;
    if (u.rejectionRate() > kMaxRejectionRate)
      w.push_back(fmt::format("{}: {:.0f} % of its {} updates were rejected by the chi-square gate (a consistent filter "
                              "rejects about 5 %); {}",
                              who, 100.0 * u.rejectionRate(), u.total(), kCauses));
    if (u.worst_window_nis > kMaxWindowNisPerDof)
      w.push_back(fmt::format("{}: mean NIS {:.1f} per degree of freedom over its updates at t = {:.1f}..{:.1f} s "
                              "(about 1 for a consistent filter, warning above {:g}); {}",
                              who, u.worst_window_nis, u.worst_window_t0, u.worst_window_t1, kMaxWindowNisPerDof,
                              kCauses));
    if (u.lag_pairs >= kMinUpdatesForHealth && u.lag1Autocorrelation() > kMaxInnovationAutocorrelation &&
        u.lag1Significance() > kMinAutocorrelationSigma)
      w.push_back(fmt::format("{}: its innovations are correlated from one update to the next (lag-1 "
                              "autocorrelation {:.2f} over {} pairs, {:.0f} sigma; about 0 for a consistent filter, "
                              "warning above {:g}); likely causes: a time offset, a scale factor, a slowly wrong "
                              "extrinsic, or a bias the filter does not model",
                              who, u.lag1Autocorrelation(), u.lag_pairs, u.lag1Significance(),
                              kMaxInnovationAutocorrelation));
  }
  return w;
}

std::string runStatus(const RunSummary& sum, const std::vector<std::string>& source_warnings) {
  if (!sum.ok) return fmt::format("failed at t = {:.2f} s: {}", sum.fail_time, sum.failure);
  return healthWarnings(sum).empty() && source_warnings.empty() ? "ok" : "ok, with warnings";
}

std::string formatRunReport(const std::string& config, const std::string& source, const std::string& traj,
                            const RunSummary& sum, const eval::EvalResult* ate,
                            const std::vector<std::string>& source_warnings) {
  std::string s;
  s += fmt::format("dvio run {} on {}\n", config, source);
  s += fmt::format("  status        : {}\n", runStatus(sum, source_warnings));
  for (const auto& w : source_warnings) s += fmt::format("  warning       : {}\n", w);
  for (const auto& w : healthWarnings(sum)) s += fmt::format("  warning       : {}\n", w);
  if (!sum.init_method.empty()) s += fmt::format("  initialized   : t = {:.2f} s ({} method)\n", sum.init_time, sum.init_method);
  for (const auto& line : sum.setup) s += fmt::format("  setup         : {}\n", line);
  const double span = sum.end_time - sum.init_time;
  s += fmt::format("  data          : {:.1f} s in {:.2f} s wall ({:.0f}x real time)\n", span, sum.wall_seconds,
                   sum.wall_seconds > 0 ? span / sum.wall_seconds : 0.0);
  s += fmt::format("  poses written : {}{}\n", sum.poses, traj.empty() ? "" : " -> " + traj);
  for (const auto& [k, st] : sum.streams)
    s += fmt::format("  stream {:<22}: {} processed, {} late, {} before init, {} gaps\n", k, st.processed,
                     st.dropped_late, st.before_init, st.gaps);
  for (const auto& [k, u] : sum.updates)
    s += fmt::format("  updates {:<21}: {} accepted, {} rejected by the chi-square gate ({:.1f} %){}{}{}{}\n", k,
                     u.accepted, u.rejected, 100.0 * u.rejectionRate(),
                     u.recoveries > 0 ? fmt::format(", {} gate recoveries", u.recoveries) : "",
                     u.dof_sum > 0 ? fmt::format(", mean chi2/dof {:.2f} accepted", u.chi2_sum / u.dof_sum) : "",
                     u.nis_dof > 0 ? fmt::format(", mean NIS/dof {:.2f} all", u.meanNisPerDof()) : "",
                     u.lag_pairs > 0 ? fmt::format(", innovation autocorrelation {:.2f}", u.lag1Autocorrelation()) : "");
  for (const auto& [k, v] : sum.report) s += fmt::format("  {:<30}: {:.6g}\n", k, v);
  if (ate) {
    s += "\n";
    s += eval::formatTable(*ate);
  }
  return s;
}

namespace {
std::string jsonEscape(const std::string& x) {
  std::string o;
  for (char c : x) {
    if (c == '"' || c == '\\') o.push_back('\\');
    if (c == '\n') {
      o += "\\n";
      continue;
    }
    o.push_back(c);
  }
  return o;
}
}  // namespace

std::string notApplicableJson(const std::string& config, const std::string& data, const std::string& reason,
                              const std::string& message) {
  // What `dvio matrix` reads for an "n/a (reason)" cell: not ok, not failed (docs/sweeps.md).
  return fmt::format("{{\n  \"config\": \"{}\",\n  \"dataset\": \"{}\",\n  \"ok\": false,\n"
                     "  \"status\": \"n/a\",\n  \"not_applicable\": \"{}\",\n  \"message\": \"{}\"\n}}",
                     jsonEscape(config), jsonEscape(data), jsonEscape(reason), jsonEscape(message));
}

std::string runJson(const std::string& config, const std::string& source, const RunSummary& sum,
                    const eval::EvalResult* ate, const std::vector<std::string>& source_warnings) {
  std::ostringstream f;
  const auto esc = jsonEscape;
  auto num = [](double v) { return std::isfinite(v) ? fmt::format("{:.9g}", v) : std::string("null"); };
  f << "{\n";
  f << fmt::format("  \"config\": \"{}\",\n  \"dataset\": \"{}\",\n", esc(config), esc(source));
  f << fmt::format("  \"ok\": {},\n  \"fail_time\": {},\n  \"failure\": \"{}\",\n", sum.ok ? "true" : "false",
                   num(sum.fail_time), esc(sum.failure));
  f << fmt::format("  \"status\": \"{}\",\n  \"warnings\": [", esc(runStatus(sum, source_warnings)));
  {
    std::vector<std::string> w = source_warnings;
    for (const auto& h : healthWarnings(sum)) w.push_back(h);
    for (size_t i = 0; i < w.size(); ++i) f << (i ? ", " : "") << "\"" << esc(w[i]) << "\"";
  }
  f << "],\n  \"updates\": {";
  {
    bool first_u = true;
    for (const auto& [k, u] : sum.updates) {
      f << (first_u ? "" : ",")
        << fmt::format("\n    \"{}\": {{\"accepted\": {}, \"rejected\": {}, \"rejection_rate\": {}, "
                       "\"mean_nis_per_dof\": {}, \"worst_window_nis_per_dof\": {}, \"innovation_autocorrelation\": {}}}",
                       esc(k), u.accepted, u.rejected, num(u.rejectionRate()), num(u.meanNisPerDof()),
                       u.worst_window_nis >= 0 ? num(u.worst_window_nis) : std::string("null"),
                       num(u.lag1Autocorrelation()));
      first_u = false;
    }
  }
  f << "\n  },\n";
  f << fmt::format("  \"init_method\": \"{}\",\n  \"init_time\": {},\n  \"end_time\": {},\n  \"wall_seconds\": {},\n",
                   esc(sum.init_method), num(sum.init_time), num(sum.end_time), num(sum.wall_seconds));
  f << "  \"report\": {";
  bool first = true;
  for (const auto& [k, v] : sum.report) {
    f << (first ? "" : ",") << fmt::format("\n    \"{}\": {}", esc(k), num(v));
    first = false;
  }
  f << "\n  },\n  \"ate\": " << (ate ? eval::toJson(*ate) : std::string("null")) << "\n}";
  return f.str();
}

}  // namespace dvio::app
