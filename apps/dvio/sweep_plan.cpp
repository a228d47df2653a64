#include "sweep_plan.hpp"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "dvio/error.hpp"

namespace dvio::app {

namespace fs = std::filesystem;

// ------------------------------------------------------------------ the grid
std::vector<std::string> splitTopLevel(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  int depth = 0;
  char quote = 0;
  for (char c : s) {
    if (quote) {
      if (c == quote) quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '[' || c == '{') {
      ++depth;
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    } else if (c == ',' && depth == 0) {
      out.push_back(cur);
      cur.clear();
      continue;
    }
    cur += c;
  }
  out.push_back(cur);
  return out;
}

GridAxis parseGridAxis(const std::string& arg) {
  const auto eq = arg.find('=');
  if (eq == std::string::npos || eq == 0)
    throw UsageError(
        fmt::format("--grid '{}': expected key.path=v1,v2,... (e.g. plugins.visual_msckf.sigma_px=0.5,1).", arg));
  GridAxis a;
  a.key = arg.substr(0, eq);
  if (a.key.find_first_of(" \t\n=") != std::string::npos)
    throw UsageError(fmt::format("--grid '{}': the key '{}' holds a space or '='.", arg, a.key));
  for (std::string v : splitTopLevel(arg.substr(eq + 1))) {
    const auto b = v.find_first_not_of(' '), e = v.find_last_not_of(' ');
    v = b == std::string::npos ? std::string() : v.substr(b, e - b + 1);
    if (v.empty()) throw UsageError(fmt::format("--grid '{}': an empty value (write ~ to remove the key).", arg));
    if (v.find_first_of("\t\n\r") != std::string::npos)
      throw UsageError(fmt::format("--grid '{}': a value holds a tab or newline.", arg));
    for (const auto& w : a.values)
      if (w == v) throw UsageError(fmt::format("--grid '{}': the value '{}' is given twice.", arg, v));
    a.values.push_back(v);
  }
  return a;
}

std::vector<ParamSet> cartesianProduct(const std::vector<GridAxis>& axes) {
  std::vector<ParamSet> out(1);
  for (const auto& axis : axes) {
    std::vector<ParamSet> next;
    next.reserve(out.size() * axis.values.size());
    for (const auto& partial : out)
      for (const auto& v : axis.values) {
        ParamSet p = partial;
        p.emplace_back(axis.key, v);
        next.push_back(std::move(p));
      }
    out = std::move(next);
  }
  return out;
}

// ------------------------------------------------------------------ the plan
namespace {

/// plugin_path entries are relative to the file that wrote them; the run's config lives elsewhere.
void absolutizePluginPath(ConfigNode& root) {
  ConfigNode* pp = root.find("plugin_path");
  if (!pp) return;
  auto fix = [](ConfigNode& e) {
    if (e.kind != ConfigNode::Kind::Scalar) return;
    fs::path p = e.scalar;
    if (p.is_relative()) p = fs::absolute(fs::path(e.file).parent_path() / p);
    e.scalar = p.lexically_normal().string();
  };
  if (pp->kind == ConfigNode::Kind::Seq)
    for (auto& e : pp->seq) fix(e);
  else
    fix(*pp);
}

std::string hex16(std::uint64_t h) { return fmt::format("{:016x}", h); }

void retag(ConfigNode& n, const std::string& origin) {
  n.file = origin;
  n.line = 0;
  for (auto& kv : n.map) retag(kv.second, origin);
  for (auto& e : n.seq) retag(e, origin);
}

/// Applies `key=value` like --set, then marks the value as coming from `--grid key`, so that a
/// plugin rejecting it names the option the user wrote.
void applyGridValue(ConfigNode& root, const std::string& key, const std::string& value) {
  applyOverride(root, key + "=" + value);
  ConfigNode* n = &root;
  std::size_t start = 0;
  while (n) {
    const std::size_t dot = key.find('.', start);
    const std::string part = key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (n->kind == ConfigNode::Kind::Seq && !part.empty() &&
        part.find_first_not_of("0123456789") == std::string::npos) {
      const std::size_t i = std::stoul(part);
      n = i < n->seq.size() ? &n->seq[i] : nullptr;
    } else {
      n = n->find(part);
    }
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  if (n) retag(*n, "--grid " + key);
}

}  // namespace

SweepPlan planSweep(const SweepDefinition& def) {
  SweepPlan plan;
  for (const auto& a : def.grid) {
    for (const auto& n : plan.param_names)
      if (n == a.key) throw UsageError(fmt::format("--grid {}: the key is swept twice.", a.key));
    plan.param_names.push_back(a.key);
  }
  if (def.datasets.empty()) throw UsageError("sweep: no dataset to run on.");
  std::map<std::string, std::size_t> keys;
  for (const ParamSet& ps : cartesianProduct(def.grid)) {
    ConfigNode root = loadConfigFile(def.base);
    for (const auto& s : def.sets) applyOverride(root, s);
    for (const auto& [k, v] : ps) applyGridValue(root, k, v);
    absolutizePluginPath(root);
    plan.points.push_back(interpretRunConfig(root, def.base));
    for (const auto& [seed, dataset] : def.datasets) {
      if (dataset.find_first_of("\t\n") != std::string::npos)
        throw UsageError(fmt::format("dataset '{}' holds a tab or newline.", dataset));
      ConfigNode r = root;
      ConfigNode d;
      d.kind = ConfigNode::Kind::Scalar;
      d.scalar = dataset;
      r.set("dataset", d);
      SweepRun run;
      run.task = plan.runs.size();
      run.params = ps;
      run.seed = seed;
      run.dataset = dataset;
      run.config_yaml = "# dvio sweep run: " + def.base + "\n";
      for (const auto& [k, v] : ps) run.config_yaml += "#   " + k + " = " + v + "\n";
      run.config_yaml += toYaml(r);
      // The key covers everything the result depends on: the whole configuration (so editing the
      // base config re-runs), the dataset and how the ATE is computed.
      run.key = hex16(fnv1a64(fmt::format("dvio-sweep/1\n{}\ndata={}\nalign={} window={}\n", toYaml(r), dataset,
                                          def.align, def.align_window)));
      if (auto it = keys.find(run.key); it != keys.end())
        throw UsageError(
            fmt::format("runs {} and {} of the sweep are the same run (a grid value that changes nothing?).",
                        it->second, run.task));
      keys[run.key] = run.task;
      plan.runs.push_back(std::move(run));
    }
  }
  return plan;
}

std::string formatManifest(const SweepPlan& plan) {
  std::string s = "# dvio sweep manifest: one run per line; the first column is the Slurm array task id.\n";
  s += "task\tkey\tseed\tdataset";
  for (const auto& n : plan.param_names) s += "\t" + n;
  s += "\n";
  for (const auto& r : plan.runs) {
    s += fmt::format("{}\t{}\t{}\t{}", r.task, r.key, r.seed, r.dataset);
    for (const auto& [k, v] : r.params) s += "\t" + v;
    s += "\n";
  }
  return s;
}

namespace {
std::vector<std::string> splitTabs(const std::string& line) {
  std::vector<std::string> out;
  std::size_t a = 0;
  while (true) {
    const auto b = line.find('\t', a);
    out.push_back(line.substr(a, b == std::string::npos ? std::string::npos : b - a));
    if (b == std::string::npos) break;
    a = b + 1;
  }
  return out;
}
}  // namespace

SweepPlan readManifest(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw InputError(path + ": no sweep manifest here (run `dvio sweep --emit slurm` or a local sweep first).");
  SweepPlan plan;
  std::string line;
  int lineno = 0;
  bool header = false;
  while (std::getline(f, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const auto cols = splitTabs(line);
    if (!header) {
      if (cols.size() < 4 || cols[0] != "task" || cols[1] != "key" || cols[2] != "seed" || cols[3] != "dataset")
        throw InputError(fmt::format(
            "{}:{}: expected the header 'task, key, seed, dataset, <grid keys>' (tab-separated).", path, lineno));
      plan.param_names.assign(cols.begin() + 4, cols.end());
      header = true;
      continue;
    }
    if (cols.size() != 4 + plan.param_names.size())
      throw InputError(fmt::format("{}:{}: {} columns where the header has {}.", path, lineno, cols.size(),
                                   4 + plan.param_names.size()));
    SweepRun r;
    try {
      std::size_t used = 0;
      r.task = std::stoul(cols[0], &used);
      if (used != cols[0].size()) throw std::invalid_argument("task");
    } catch (const std::exception&) {
      throw InputError(fmt::format("{}:{}: field 'task' should be an integer but is '{}'.", path, lineno, cols[0]));
    }
    if (r.task != plan.runs.size())
      throw InputError(fmt::format("{}:{}: field 'task' is {} where {} was expected (tasks count from 0).", path,
                                   lineno, r.task, plan.runs.size()));
    r.key = cols[1];
    if (r.key.size() != 16 || r.key.find_first_not_of("0123456789abcdef") != std::string::npos)
      throw InputError(fmt::format("{}:{}: field 'key' should be 16 hex digits but is '{}'.", path, lineno, r.key));
    r.seed = cols[2];
    r.dataset = cols[3];
    for (std::size_t i = 0; i < plan.param_names.size(); ++i) r.params.emplace_back(plan.param_names[i], cols[4 + i]);
    plan.runs.push_back(std::move(r));
  }
  if (!header) throw InputError(path + ": the manifest has no header line.");
  return plan;
}

// ------------------------------------------------------------------ status files
std::string formatStatus(const ChildOutcome& o, double timeout_s) {
  return fmt::format("exit_code: {}\nsignal: {}\ntimed_out: {}\ntimeout_s: {}\nprocess_seconds: {:.3f}\n",
                     o.spawn_failed ? 127 : o.exit_code, o.signal, o.timed_out ? "true" : "false", timeout_s, o.wall_s);
}

RunStatus readStatus(const std::string& path) {
  RunStatus s;
  std::ifstream f(path);
  if (!f) return s;
  std::string line;
  while (std::getline(f, line)) {
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    const std::string k = line.substr(0, colon);
    std::string v = line.substr(colon + 1);
    while (!v.empty() && (v.front() == ' ')) v.erase(v.begin());
    try {
      if (k == "exit_code")
        s.exit_code = std::stoi(v);
      else if (k == "signal")
        s.signal = std::stoi(v);
      else if (k == "timed_out")
        s.timed_out = v == "true";
      else if (k == "timeout_s")
        s.timeout_s = std::stod(v);
      else if (k == "process_seconds")
        s.process_seconds = std::stod(v);
    } catch (const std::exception&) {
      // A damaged status file reads as "finished, cause unknown": judgeRun reports the exit status.
    }
  }
  s.present = true;
  return s;
}

// ------------------------------------------------------------------ Slurm
std::string arrayRanges(const std::vector<std::size_t>& tasks) {
  std::string s;
  for (std::size_t i = 0; i < tasks.size();) {
    std::size_t j = i;
    while (j + 1 < tasks.size() && tasks[j + 1] == tasks[j] + 1) ++j;
    s += (s.empty() ? "" : ",") + (j == i ? std::to_string(tasks[i]) : fmt::format("{}-{}", tasks[i], tasks[j]));
    i = j + 1;
  }
  return s;
}

std::string formatSlurmScript(const SweepPlan& plan, const std::string& dir, const SweepDefinition& def,
                              const SlurmOptions& opt, const std::vector<std::size_t>& tasks) {
  std::vector<std::size_t> all;
  for (const auto& r : plan.runs) all.push_back(r.task);
  const std::vector<std::size_t>& array = tasks.empty() ? all : tasks;
  std::string s = "#!/bin/bash\n";
  s += fmt::format("# dvio sweep: {} runs of {} ({} parameter sets), written by `dvio sweep --emit slurm`.\n",
                   plan.runs.size(), def.base, plan.points.empty() ? 0 : plan.points.size());
  s += fmt::format("#   submit:  sbatch {}/sweep.sbatch\n", dir);
  s += fmt::format("#   collect: dvio sweep --collect {}\n", dir);
  s += "# Array task i runs the row of manifest.tsv whose first column is i, in runs/<key>/, and leaves\n";
  s += "# runs/<key>/status when it is done; a task whose run already finished exits at once.  Outside\n";
  s += "# Slurm a task runs as: SLURM_ARRAY_TASK_ID=i bash sweep.sbatch\n";
  s += "#SBATCH --job-name=" + opt.job_name + "\n";
  s += "#SBATCH --array=" + arrayRanges(array) + "\n";
  s += "#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n";
  s += fmt::format("#SBATCH --output={}/slurm/%A_%a.log\n", dir);
  for (const auto& o : opt.sbatch) s += "#SBATCH " + o + "\n";
  s += "set -u\n";
  s += "SWEEP_DIR=" + shellQuote(dir) + "\n";
  s += "DVIO=${DVIO:-" + shellQuote(opt.dvio) + "}\n";
  s += "task=${SLURM_ARRAY_TASK_ID:?\"set SLURM_ARRAY_TASK_ID to a task id of $SWEEP_DIR/manifest.tsv\"}\n";
  s += "row=$(awk -F'\\t' -v t=\"$task\" '$1 == t { print; exit }' \"$SWEEP_DIR/manifest.tsv\")\n";
  s += "if [ -z \"$row\" ]; then\n";
  s += "  echo \"dvio sweep: task $task is not in $SWEEP_DIR/manifest.tsv\" >&2\n  exit 2\nfi\n";
  s += "key=$(printf '%s\\n' \"$row\" | cut -f2)\n";
  s += "data=$(printf '%s\\n' \"$row\" | cut -f4)\n";
  s += "run=\"$SWEEP_DIR/runs/$key\"\n";
  s += "if [ -f \"$run/status\" ]; then\n";
  s += "  echo \"dvio sweep: task $task (run $key) already finished\"\n  exit 0\nfi\n";
  s += "cd \"$run\" || exit 1\n";
  s += "rm -f traj.tum run.json status.tmp\n";
  s += "start=$(date +%s.%N)\n";
  const std::vector<std::string> args = runArguments("config.yaml", "DATA", def.align, def.align_window);
  std::string cmd;
  for (const auto& a : args) cmd += " " + (a == "DATA" ? std::string("\"$data\"") : shellQuote(a));
  const bool limit = def.timeout > 0.0;
  s += (limit ? fmt::format("timeout {:g} ", def.timeout) : std::string()) + "\"$DVIO\"" + cmd +
       " >stdout.log 2>stderr.log\n";
  s += "rc=$?\n";
  s += "end=$(date +%s.%N)\n";
  s += "code=$rc; sig=0; timed_out=false\n";
  if (limit) s += "if [ \"$rc\" -eq 124 ]; then code=-1; timed_out=true; fi\n";
  s += "if [ \"$rc\" -gt 128 ]; then code=-1; sig=$((rc - 128)); fi\n";
  s += "secs=$(awk -v a=\"$start\" -v b=\"$end\" 'BEGIN { printf \"%.3f\", b - a }')\n";
  s += fmt::format(
      "printf 'exit_code: %s\\nsignal: %s\\ntimed_out: %s\\ntimeout_s: {:g}\\nprocess_seconds: %s\\n' \"$code\" "
      "\"$sig\" "
      "\"$timed_out\" \"$secs\" >status.tmp && mv status.tmp status\n",
      def.timeout);
  s += "exit \"$rc\"\n";
  return s;
}

// ------------------------------------------------------------------ results
SweepResult collectRun(const std::string& dir, const SweepRun& run) {
  SweepResult r;
  r.run = &run;
  const fs::path rd = fs::path(dir) / "runs" / run.key;
  r.status = readStatus((rd / "status").string());
  if (!r.status.present) {
    r.verdict.message = "missing: the run has not finished";
    r.verdict.reason = "not finished";
    return r;
  }
  r.finished = true;
  r.record = readRunJson((rd / "run.json").string());
  r.verdict = judgeRun(r.status.exit_code, r.status.signal, r.status.timed_out, r.status.timeout_s, r.record,
                       readTextFile((rd / "stderr.log").string()));
  if (r.verdict.ok && !r.record.has_ate) {
    r.verdict.message = "ok (no ATE: the dataset has no ground truth or the evaluation failed)";
  }
  return r;
}

std::string formatResultsCsv(const SweepPlan& plan, const std::vector<SweepResult>& results) {
  std::string s = "task,key";
  for (const auto& n : plan.param_names) s += "," + csvField(n);
  s += ",seed,dataset,status,message,fail_time_s,rmse_x_m,rmse_y_m,xy_paper_m,rmse_planar_m,run_seconds,"
       "process_seconds\n";
  for (const auto& r : results) {
    const SweepRun& run = *r.run;
    const bool ok = r.finished && r.verdict.ok;
    auto m = [&](double v) { return csvNumber(ok && r.record.has_ate ? v : std::numeric_limits<double>::quiet_NaN()); };
    s += fmt::format("{},{}", run.task, run.key);
    for (const auto& [k, v] : run.params) s += "," + csvField(v);
    s += "," + csvField(run.seed) + "," + csvField(run.dataset) + "," +
         (!r.finished ? "missing"
          : ok        ? "ok"
                      : "failed") +
         "," + csvField(r.verdict.message) + "," + csvNumber(r.verdict.fail_time) + "," + m(r.record.rmse_x) + "," +
         m(r.record.rmse_y) + "," + m(r.record.xy_paper) + "," + m(r.record.rmse_planar) + "," +
         csvNumber(r.finished ? r.record.wall_seconds : std::numeric_limits<double>::quiet_NaN()) + "," +
         csvNumber(r.status.process_seconds) + "\n";
  }
  return s;
}

std::string formatSweepSummary(const SweepPlan& plan, const std::vector<SweepResult>& results) {
  // Parameter sets in plan order; each gathers its seeds.
  std::vector<ParamSet> sets;
  std::vector<std::vector<const SweepResult*>> groups;
  for (const auto& r : results) {
    std::size_t g = 0;
    while (g < sets.size() && sets[g] != r.run->params) ++g;
    if (g == sets.size()) {
      sets.push_back(r.run->params);
      groups.emplace_back();
    }
    groups[g].push_back(&r);
  }
  std::string s = "|";
  std::string rule = "|";
  for (const auto& n : plan.param_names) {
    s += " " + mdCell(n) + " |";
    rule += "---|";
  }
  s += " runs ok | RMSE(X) (m) | RMSE(Y) (m) | RMSE(X-Y) (m) | RMSE planar (m) | run time (s) |\n";
  rule += "---:|---:|---:|---:|---:|---:|\n";
  s += rule;
  for (std::size_t g = 0; g < sets.size(); ++g) {
    std::vector<double> x, y, xy, pl, t;
    std::size_t ok = 0, finished = 0;
    for (const auto* r : groups[g]) {
      finished += r->finished ? 1 : 0;
      if (!(r->finished && r->verdict.ok)) continue;
      ++ok;
      t.push_back(r->record.wall_seconds);
      if (!r->record.has_ate) continue;
      x.push_back(r->record.rmse_x);
      y.push_back(r->record.rmse_y);
      xy.push_back(r->record.xy_paper);
      pl.push_back(r->record.rmse_planar);
    }
    s += "|";
    for (const auto& [k, v] : sets[g]) s += " " + mdCell(v) + " |";
    std::string runs = fmt::format("{}/{}", ok, groups[g].size());
    if (finished < groups[g].size()) runs += fmt::format(" ({} missing)", groups[g].size() - finished);
    s += fmt::format(" {} | {} | {} | {} | {} | {} |\n", runs, formatMeanStd(meanStd(x)), formatMeanStd(meanStd(y)),
                     formatMeanStd(meanStd(xy)), formatMeanStd(meanStd(pl)), formatMeanStd(meanStd(t), 2));
  }
  return s;
}

}  // namespace dvio::app
