#include "run_report.hpp"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "dvio/error.hpp"

namespace dvio::app {

std::string fs_basename(const std::string& path) { return std::filesystem::path(path).filename().string(); }

std::string formatRunReport(const std::string& config, const std::string& source, const std::string& traj,
                            const RunSummary& sum, const eval::EvalResult* ate) {
  std::string s;
  s += fmt::format("dvio run {} on {}\n", config, source);
  s += fmt::format("  status        : {}\n", sum.ok ? "ok" : fmt::format("failed at t = {:.2f} s: {}", sum.fail_time, sum.failure));
  if (!sum.init_method.empty()) s += fmt::format("  initialized   : t = {:.2f} s ({} method)\n", sum.init_time, sum.init_method);
  const double span = sum.end_time - sum.init_time;
  s += fmt::format("  data          : {:.1f} s in {:.2f} s wall ({:.0f}x real time)\n", span, sum.wall_seconds,
                   sum.wall_seconds > 0 ? span / sum.wall_seconds : 0.0);
  s += fmt::format("  poses written : {}{}\n", sum.trajectory.size(), traj.empty() ? "" : " -> " + traj);
  for (const auto& [k, st] : sum.streams)
    s += fmt::format("  stream {:<22}: {} processed, {} late, {} before init, {} gaps\n", k, st.processed,
                     st.dropped_late, st.before_init, st.gaps);
  for (const auto& [k, u] : sum.updates)
    s += fmt::format("  updates {:<21}: {} accepted, {} rejected by the chi-square gate{}\n", k, u.accepted, u.rejected,
                     u.dof_sum > 0 ? fmt::format(" (mean chi2/dof {:.2f})", u.chi2_sum / u.dof_sum) : "");
  for (const auto& [k, v] : sum.report) s += fmt::format("  {:<30}: {:.6g}\n", k, v);
  if (ate) {
    s += "\n";
    s += eval::formatTable(*ate);
  }
  return s;
}

void writeRunJson(const std::string& path, const std::string& config, const std::string& source,
                  const RunSummary& sum, const eval::EvalResult* ate) {
  std::ofstream f(path);
  if (!f) throw InputError(path + ": cannot write the JSON summary.");
  auto esc = [](const std::string& x) {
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
  };
  auto num = [](double v) { return std::isfinite(v) ? fmt::format("{:.9g}", v) : std::string("null"); };
  f << "{\n";
  f << fmt::format("  \"config\": \"{}\",\n  \"dataset\": \"{}\",\n", esc(config), esc(source));
  f << fmt::format("  \"ok\": {},\n  \"fail_time\": {},\n  \"failure\": \"{}\",\n", sum.ok ? "true" : "false",
                   num(sum.fail_time), esc(sum.failure));
  f << fmt::format("  \"init_method\": \"{}\",\n  \"init_time\": {},\n  \"end_time\": {},\n  \"wall_seconds\": {},\n",
                   esc(sum.init_method), num(sum.init_time), num(sum.end_time), num(sum.wall_seconds));
  f << "  \"report\": {";
  bool first = true;
  for (const auto& [k, v] : sum.report) {
    f << (first ? "" : ",") << fmt::format("\n    \"{}\": {}", esc(k), num(v));
    first = false;
  }
  f << "\n  },\n  \"ate\": " << (ate ? eval::toJson(*ate) : std::string("null")) << "\n}\n";
}

}  // namespace dvio::app
