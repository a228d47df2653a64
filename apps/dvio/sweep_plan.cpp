#include "sweep_plan.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <tuple>

#include "dvio/error.hpp"
#include "dvio/plugin.hpp"
#include "dvio/runtime/plugin_loader.hpp"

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

ParamLookup pluginParamLookup(const std::vector<std::string>& plugin_path) {
  struct Cache {
    std::unique_ptr<PluginLoader> loader;
    std::map<std::string, std::optional<std::vector<ParamSpec>>> schemas;
  };
  auto cache = std::make_shared<Cache>();
  cache->loader = std::make_unique<PluginLoader>(plugin_path);
  return [cache](const std::string& type, const std::string& param) -> std::optional<ParamSpec> {
    auto it = cache->schemas.find(type);
    if (it == cache->schemas.end()) {
      std::optional<std::vector<ParamSpec>> specs;
      try {
        ParamSchema schema;
        cache->loader->create(type)->declare(schema);  // the instance goes before its library
        specs = schema.specs();
      } catch (const Error&) {
        // Not loadable: the plugins' own check names it before any run starts.
      }
      it = cache->schemas.emplace(type, std::move(specs)).first;
    }
    if (!it->second) return std::nullopt;
    for (const ParamSpec& p : *it->second)
      if (p.name == param) return p;
    return std::nullopt;
  };
}

bool broadcastScalar(ConfigNode& root, const std::string& key, const ParamLookup& lookup) {
  std::vector<std::string> parts;
  for (std::size_t a = 0;;) {
    const std::size_t b = key.find('.', a);
    parts.push_back(key.substr(a, b == std::string::npos ? std::string::npos : b - a));
    if (b == std::string::npos) break;
    a = b + 1;
  }
  ConfigNode* section = nullptr;
  std::string type, param;
  if (parts.size() == 3 && parts[0] == "plugins") {
    ConfigNode* plugins = root.find("plugins");
    section = plugins && plugins->isMap() ? plugins->find(parts[1]) : nullptr;
    type = parts[1];  // the instance's name, unless it says `type:`
    param = parts[2];
  } else if (parts.size() == 2 && parts[0] == "init") {
    section = root.find("init");
    param = parts[1];
  } else {
    return false;
  }
  if (!section || !section->isMap() || param == "type") return false;
  if (const ConfigNode* t = section->find("type"); t && t->kind == ConfigNode::Kind::Scalar) type = t->scalar;
  if (type.empty()) return false;
  ConfigNode* n = section->find(param);
  if (!n || n->kind != ConfigNode::Kind::Scalar) return false;
  std::size_t used = 0;
  try {
    (void)std::stod(n->scalar, &used);
  } catch (const std::exception&) {
    return false;
  }
  if (used != n->scalar.size() || !lookup) return false;
  const std::optional<ParamSpec> spec = lookup(type, param);
  if (!spec || spec->type != ParamType::DoubleList) return false;
  std::size_t count = 1;
  if (spec->list_size > 0) {
    count = static_cast<std::size_t>(spec->list_size);
  } else if (spec->default_value) {
    if (const auto* d = std::get_if<std::vector<double>>(&*spec->default_value); d && !d->empty()) count = d->size();
  }
  ConfigNode list = *n;  // keeps where it came from (`--grid KEY`), for the plugins' messages
  list.kind = ConfigNode::Kind::Seq;
  list.scalar.clear();
  list.seq.assign(count, *n);
  *n = std::move(list);
  return true;
}

std::string paramDisplay(const std::string& yaml_value) {
  YAML::Node n;
  try {
    n = YAML::Load(yaml_value);
  } catch (const std::exception&) {
    return yaml_value;
  }
  if (n.IsNull()) return "(removed)";
  if (n.IsScalar()) return n.Scalar();
  if (n.IsSequence()) {
    std::vector<std::string> items;
    for (const auto& e : n) {
      if (!e.IsScalar()) return yaml_value;
      items.push_back(e.Scalar());
    }
    if (!items.empty() && std::all_of(items.begin(), items.end(), [&](const std::string& x) { return x == items[0]; }))
      return items[0];
    std::string s = "[";
    for (std::size_t i = 0; i < items.size(); ++i) s += (i ? ", " : "") + items[i];
    return s + "]";
  }
  return yaml_value;
}

SweepPlan planSweep(const SweepDefinition& def) {
  SweepPlan plan;
  // The keys given on the command line, whose scalars may be broadcast to list parameters.
  std::vector<std::string> command_keys;
  for (const auto& set : def.sets) command_keys.push_back(set.substr(0, set.find('=')));
  for (const auto& a : def.grid) command_keys.push_back(a.key);
  ParamLookup lookup = def.param_lookup;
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
    if (!lookup) lookup = pluginParamLookup(interpretRunConfig(root, def.base).plugin_path);
    for (const auto& k : command_keys) broadcastScalar(root, k, lookup);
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
      run.key = hex16(fnv1a64(fmt::format("dvio-sweep/1\n{}\ndata={}\nalign={} window={}\n{}", toYaml(r), dataset,
                                          def.align, def.align_window, def.association.keyText())));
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

SweepPlan mergeWithEarlier(const SweepPlan& current, const SweepPlan& earlier,
                           const std::function<bool(const SweepRun&)>& finished) {
  SweepPlan m;
  m.param_names = current.param_names;
  for (const auto& n : earlier.param_names)
    if (std::find(m.param_names.begin(), m.param_names.end(), n) == m.param_names.end()) m.param_names.push_back(n);
  // A run's values in the merged columns' order, "" for a key its sweep did not vary.
  auto normalized = [&m](const SweepRun& r) {
    ParamSet out;
    for (const auto& name : m.param_names) {
      std::string v;
      for (const auto& [k, val] : r.params)
        if (k == name) v = val;
      out.emplace_back(name, v);
    }
    return out;
  };
  m.points = current.points;
  std::set<std::string> keys;
  std::set<std::tuple<ParamSet, std::string, std::string>> points;
  for (SweepRun r : current.runs) {
    r.params = normalized(r);
    keys.insert(r.key);
    points.emplace(r.params, r.seed, r.dataset);
    m.runs.push_back(std::move(r));
  }
  for (SweepRun r : earlier.runs) {
    if (keys.count(r.key) || !finished(r)) continue;
    r.params = normalized(r);
    if (points.count({r.params, r.seed, r.dataset})) continue;  // superseded by this sweep's run
    keys.insert(r.key);
    points.emplace(r.params, r.seed, r.dataset);
    r.task = m.runs.size();
    r.config_yaml.clear();
    m.runs.push_back(std::move(r));
  }
  return m;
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
  const std::vector<std::string> args =
      runArguments("config.yaml", "DATA", def.align, def.align_window, def.association, def.log_level);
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

std::string sweepStatus(const SweepResult& r) { return r.finished ? r.verdict.status() : "missing"; }

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
/// A parameter's cell: its value as it reads ("" when this run's sweep did not vary it).
std::string paramCell(const std::string& v) { return v.empty() ? std::string("(base)") : paramDisplay(v); }
}  // namespace

std::string formatResultsCsv(const SweepPlan& plan, const std::vector<SweepResult>& results) {
  std::string s = "task,key";
  for (const auto& n : plan.param_names) s += "," + csvField(n);
  s += ",seed,dataset,status,message,fail_time_s,rmse_x_m,rmse_y_m,xy_paper_m,rmse_planar_m,rmse_3d_m,drift_percent,"
       "nees_position,nees_orientation,run_seconds,process_seconds\n";
  for (const auto& r : results) {
    const SweepRun& run = *r.run;
    const bool ok = r.finished && r.verdict.ok;
    auto m = [&](double v) { return csvNumber(ok && r.record.has_ate ? v : kNaN); };
    s += fmt::format("{},{}", run.task, run.key);
    for (const auto& [k, v] : run.params) s += "," + csvField(paramCell(v));
    s += "," + csvField(run.seed) + "," + csvField(run.dataset) + "," + csvField(sweepStatus(r)) + "," +
         csvField(r.verdict.message) + "," + csvNumber(r.verdict.fail_time) + "," + m(r.record.rmse_x) + "," +
         m(r.record.rmse_y) + "," + m(r.record.xy_paper) + "," + m(r.record.rmse_planar) + "," + m(r.record.rmse_3d) +
         "," + m(r.record.drift_percent) + "," + m(r.record.nees_position) + "," + m(r.record.nees_orientation) + "," +
         csvNumber(r.finished ? r.record.wall_seconds : kNaN) + "," + csvNumber(r.status.process_seconds) + "\n";
  }
  return s;
}

std::string formatSweepSummary(const SweepPlan& plan, const std::vector<SweepResult>& results) {
  // Parameter sets in plan order; each gathers its seeds.
  std::vector<ParamSet> sets;
  std::vector<std::vector<const SweepResult*>> groups;
  bool any_missing = false;
  for (const auto& r : results) {
    std::size_t g = 0;
    while (g < sets.size() && sets[g] != r.run->params) ++g;
    if (g == sets.size()) {
      sets.push_back(r.run->params);
      groups.emplace_back();
    }
    groups[g].push_back(&r);
    any_missing = any_missing || !r.finished;
  }
  std::string s = "|";
  std::string rule = "|";
  for (const auto& n : plan.param_names) {
    s += " " + mdCell(n) + " |";
    rule += "---|";
  }
  // The runs by status: "ok, with warnings" is its own (a run whose update statistics are far
  // from a consistent filter's), n/a (the case does not apply to the recording) is neither ok nor
  // failed.  The figures are over the runs that finished, with warnings or not.
  s += " ok | ok, with warnings | failed | n/a |";
  rule += "---:|---:|---:|---:|";
  if (any_missing) {
    s += " not finished |";
    rule += "---:|";
  }
  s += " RMSE(X) (m) | RMSE(Y) (m) | RMSE(X-Y) (m) | RMSE planar (m) | RMSE 3D (m) | final drift (%) | NEES position "
       "| NEES orientation | run time (s) |\n";
  rule += "---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  s += rule;
  for (std::size_t g = 0; g < sets.size(); ++g) {
    std::vector<double> x, y, xy, pl, d3, drift, np, no, t;
    std::size_t ok = 0, warned = 0, failed = 0, na = 0, missing = 0;
    for (const auto* r : groups[g]) {
      if (!r->finished) {
        ++missing;
        continue;
      }
      if (r->verdict.not_applicable) ++na;
      if (r->verdict.failed()) ++failed;
      if (!r->verdict.ok) continue;
      (r->verdict.warned ? warned : ok) += 1;
      t.push_back(r->record.wall_seconds);
      if (!r->record.has_ate) continue;
      x.push_back(r->record.rmse_x);
      y.push_back(r->record.rmse_y);
      xy.push_back(r->record.xy_paper);
      pl.push_back(r->record.rmse_planar);
      d3.push_back(r->record.rmse_3d);
      drift.push_back(r->record.drift_percent);
      np.push_back(r->record.nees_position);
      no.push_back(r->record.nees_orientation);
    }
    s += "|";
    for (const auto& [k, v] : sets[g]) s += " " + mdCell(paramCell(v)) + " |";
    s += fmt::format(" {} | {} | {} | {} |", ok, warned, failed, na);
    if (any_missing) s += fmt::format(" {} |", missing);
    s += fmt::format(" {} | {} | {} | {} | {} | {} | {} | {} | {} |\n", formatMeanStd(meanStd(x)),
                     formatMeanStd(meanStd(y)), formatMeanStd(meanStd(xy)), formatMeanStd(meanStd(pl)),
                     formatMeanStd(meanStd(d3)), formatMeanStd(meanStd(drift)), formatMeanStd(meanStd(np), 2),
                     formatMeanStd(meanStd(no), 2), formatMeanStd(meanStd(t), 2));
  }
  return s;
}

}  // namespace dvio::app
