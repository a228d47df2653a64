// `dvio sweep`: a parameter sweep over the cartesian product of --grid axes times seeds (PRODUCT.md
// §3).  Each run is a `dvio run` child in its own folder keyed by a hash of its configuration and
// dataset, so a rerun skips the finished runs; `--emit slurm` writes the same runs as an sbatch job
// array instead, and `--collect DIR` merges whatever has finished into results.csv.
#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <memory>
#include <thread>

#include "commands.hpp"
#include "dvio/error.hpp"
#include "dvio/runtime/estimator.hpp"
#include "matrix_common.hpp"
#include "sweep_plan.hpp"

namespace dvio::app {

namespace {

namespace fs = std::filesystem;

struct SweepOptions : BatchOptions {
  std::string base, out, collect, emit;
  std::vector<std::string> grid, sets, sbatch;
  bool retry_failed = false;
  bool fresh = false;
};

/// What a sweep leaves in its folder (docs/sweeps.md), removed by --fresh; nothing else is touched.
const char* const kSweepOutputs[] = {"runs", "manifest.tsv", "results.csv", "summary.md", "sweep.sbatch", "slurm"};

/// results.csv and summary.md from whatever has finished; returns the number of missing runs.
std::size_t collect(const std::string& dir, const SweepPlan& plan, bool print, bool quiet) {
  std::vector<SweepResult> results;
  results.reserve(plan.runs.size());
  for (const auto& r : plan.runs) results.push_back(collectRun(dir, r));
  writeTextFile((fs::path(dir) / "results.csv").string(), formatResultsCsv(plan, results));
  const std::string summary = formatSweepSummary(plan, results);
  writeTextFile((fs::path(dir) / "summary.md").string(), summary);
  std::size_t missing = 0, ok = 0, warned = 0, failed = 0, na = 0;
  for (const auto& r : results) {
    missing += r.finished ? 0 : 1;
    if (!r.finished) continue;
    ok += r.verdict.ok && !r.verdict.warned ? 1 : 0;
    warned += r.verdict.ok && r.verdict.warned ? 1 : 0;
    failed += r.verdict.failed() ? 1 : 0;
    na += r.verdict.not_applicable ? 1 : 0;
  }
  if (print) {  // the summary is what the sweep found (--quiet keeps it); where it went is a note
    std::cout << summary << "\n";
    for (const auto& r : results)
      if (r.finished && !r.verdict.ok) {
        std::string what;
        for (const auto& [k, v] : r.run->params)
          if (!v.empty()) what += fmt::format("{}={} ", k, paramDisplay(v));
        std::cout << fmt::format("task {} ({}seed {}): {}\n", r.run->task, what,
                                 r.run->seed.empty() ? "-" : r.run->seed, r.verdict.message);
      }
    std::cout << fmt::format("{} runs: {} ok, {} ok with warnings, {} failed, {} not applicable, {} not finished",
                             results.size(), ok, warned, failed, na, missing)
              << (quiet ? std::string() : fmt::format("; wrote {}/results.csv and summary.md", dir)) << "\n";
  }
  return missing;
}

}  // namespace

Command addSweepCommand(CLI::App& app, GlobalOptions& g) {
  auto o = std::make_shared<SweepOptions>();
  CLI::App* sub = app.add_subcommand(
      "sweep",
      "Parameter sweep: the cartesian product of --grid axes times the seeds, one `dvio run` process per run, "
      "resumable; results.csv has one row per run.  --emit slurm writes an sbatch job array instead.");
  sub->add_option("--base", o->base, "Base case config (YAML)");
  sub->add_option("--grid", o->grid,
                  "key.path=v1,v2,... (repeatable); values are YAML, '~' removes the key: plugins.keyframe=~,{}");
  sub->add_option("--set", o->sets, "Fixed override for every run: key.path=value (repeatable)");
  addBatchOptions(sub, *o,
                  "Seeds of the synthetic scenario, e.g. 1-5 (runs synthetic:SCENARIO?seed=N; default: the base "
                  "config's dataset)");
  sub->add_option("--out", o->out, "Sweep folder (manifest.tsv, runs/, results.csv, summary.md)");
  sub->add_option("--emit", o->emit, "Write a job script instead of running: slurm (sbatch array + manifest)")
      ->check(CLI::IsMember({"slurm"}));
  sub->add_option("--sbatch", o->sbatch,
                  "With --emit slurm: an extra #SBATCH option, written --sbatch=--partition=short (repeatable)");
  sub->add_flag("--retry-failed", o->retry_failed, "Run again the runs that finished with a failure");
  sub->add_flag("--fresh", o->fresh,
                "Start over: remove this folder's earlier runs and results first (by default a rerun keeps the "
                "results of earlier grids, merged by parameter point)");
  sub->add_option("--collect", o->collect, "Merge the finished runs of this sweep folder into results.csv and stop")
      ->excludes("--base")
      ->excludes("--grid")
      ->excludes("--emit");
  return {sub, [o, &g]() -> int {
    if (!o->collect.empty()) {
      const std::string dir = fs::absolute(o->collect).lexically_normal().string();
      const SweepPlan plan = readManifest((fs::path(dir) / "manifest.tsv").string());
      collect(dir, plan, true, g.quiet);
      return 0;
    }
    if (o->base.empty()) throw UsageError("sweep: --base CONFIG is required (or --collect DIR).");
    if (o->out.empty()) throw UsageError("sweep: --out DIR is required.");
    if (!fs::is_regular_file(o->base)) throw InputError(o->base + ": config file not found.");

    SweepDefinition def;
    def.base = fs::absolute(o->base).lexically_normal().string();
    for (const auto& gr : o->grid) def.grid.push_back(parseGridAxis(gr));
    def.sets = o->sets;
    def.align = o->align;
    def.align_window = o->align_window;
    def.association = o->association;
    (void)def.association.options();  // a bad --max-interpolation-gap is an error now, not in every run
    def.timeout = o->timeout;
    def.log_level = g.log_level;
    if (!o->data.empty()) {
      for (const auto& d : o->data) def.datasets.emplace_back("", resolveDataArgument(d));
    } else if (o->seeds.empty()) {
      if (o->duration > 0.0 || !o->camera.empty())
        throw UsageError(
            "sweep: --duration and --camera shape the synthetic data of --seeds; add --seeds (e.g. --seeds 1).");
      // Neither --seeds nor --data: the base config's own dataset (synthetic:icewater?seed=1 unless
      // it names another).  Runs execute in their own folders, so a relative folder is made absolute.
      std::string d = loadRunConfig(o->base, o->sets).dataset;
      if (fs::is_directory(d)) d = fs::absolute(d).lexically_normal().string();
      def.datasets.emplace_back("", d);
    } else {
      for (long seed : parseSeeds(o->seeds))
        def.datasets.emplace_back(std::to_string(seed), syntheticUri(o->scenario, seed, o->duration, o->camera));
    }
    const SweepPlan plan = planSweep(def);
    {
      // Every parameter set is checked by the plugins themselves before a single run starts, so a
      // misspelt grid key is one error now rather than a failed row per run.
      StderrLogger quiet_log(LogLevel::Error);
      for (const RunConfig& cfg : plan.points) Estimator check(cfg, quiet_log);
    }

    const std::string dir = fs::absolute(o->out).lexically_normal().string();
    if (o->fresh)
      for (const char* f : kSweepOutputs) {
        std::error_code ec;
        fs::remove_all(fs::path(dir) / f, ec);
        if (ec) throw InputError(fmt::format("--fresh: cannot remove {} ({}).", (fs::path(dir) / f).string(), ec.message()));
      }
    // The results of an earlier sweep in this folder stay in the tables (merged by parameter
    // point) unless --fresh: a rerun with a smaller grid does not silently drop them.
    const fs::path manifest = fs::path(dir) / "manifest.tsv";
    SweepPlan all = plan;
    std::size_t kept = 0;
    if (fs::exists(manifest)) {
      SweepPlan earlier;
      try {
        earlier = readManifest(manifest.string());
      } catch (const InputError& e) {
        throw InputError(std::string(e.what()) + " (--fresh starts the sweep folder over)");
      }
      all = mergeWithEarlier(plan, earlier, [&dir](const SweepRun& r) {
        return readStatus((fs::path(dir) / "runs" / r.key / "status").string()).present;
      });
      kept = all.runs.size() - plan.runs.size();
    }
    fs::create_directories(fs::path(dir) / "runs");
    std::vector<std::size_t> pending;
    std::size_t finished_ok = 0, finished_failed = 0;
    for (const auto& r : plan.runs) {
      const fs::path rd = fs::path(dir) / "runs" / r.key;
      fs::create_directories(rd);
      if (readTextFile((rd / "config.yaml").string()) != r.config_yaml)
        writeTextFile((rd / "config.yaml").string(), r.config_yaml);
      const SweepResult prior = collectRun(dir, r);
      if (prior.finished && (!prior.verdict.failed() || !o->retry_failed)) {
        (prior.verdict.failed() ? finished_failed : finished_ok) += 1;
        continue;
      }
      if (prior.finished) fs::remove(rd / "status");
      pending.push_back(r.task);
    }
    writeTextFile(manifest.string(), formatManifest(all));

    if (o->emit == "slurm") {
      fs::create_directories(fs::path(dir) / "slurm");
      SlurmOptions so;
      so.dvio = selfExecutable();
      so.sbatch = o->sbatch;
      const std::string script = (fs::path(dir) / "sweep.sbatch").string();
      writeTextFile(script, formatSlurmScript(plan, dir, def, so, pending));
      fs::permissions(script, fs::perms::owner_exec | fs::perms::group_exec | fs::perms::others_exec,
                      fs::perm_options::add);
      if (!g.quiet)
        std::cout << fmt::format(
            "wrote {} ({} of {} runs to do), manifest.tsv and runs/<key>/config.yaml\n  submit:  sbatch {}\n  "
            "collect: dvio sweep --collect {}\n",
            script, pending.empty() ? plan.runs.size() : pending.size(), plan.runs.size(), script, dir);
      return 0;
    }

    if (!g.quiet && (finished_ok + finished_failed) > 0)
      std::cout << fmt::format("{} of {} runs already finished ({} failed); running the other {}\n",
                               finished_ok + finished_failed, plan.runs.size(), finished_failed, pending.size());
    if (!g.quiet && kept > 0)
      std::cout << fmt::format(
          "{} finished run(s) of an earlier grid in {} are kept in the tables (--fresh starts over)\n", kept, dir);
    const std::string exe = selfExecutable();
    std::vector<ChildSpec> specs;
    for (std::size_t t : pending) {
      const SweepRun& r = plan.runs[t];
      const fs::path rd = fs::path(dir) / "runs" / r.key;
      for (const char* f : {"traj.tum", "run.json"}) fs::remove(rd / f);
      ChildSpec s;
      s.argv.push_back(exe);
      for (const auto& a :
           runArguments("config.yaml", r.dataset, def.align, def.align_window, def.association, def.log_level))
        s.argv.push_back(a);
      s.cwd = rd.string();
      s.stdout_path = (rd / "stdout.log").string();
      s.stderr_path = (rd / "stderr.log").string();
      s.timeout_s = def.timeout;
      specs.push_back(s);
    }
    const int jobs = batchJobs(*o);
    ProgressLine progress(showProgress(g), "sweep", specs.size());
    std::size_t failed = 0;
    runChildren(
        specs, jobs,
        [&](std::size_t i, const ChildOutcome& oc) {
          failed += oc.ok() || oc.exit_code == kExitNotApplicable ? 0 : 1;  // n/a is not a failure
          // The status file is the "finished" mark: written last, atomically.
          writeTextFile((fs::path(specs[i].cwd) / "status").string(), formatStatus(oc, def.timeout));
        },
        [&](std::size_t done, std::size_t running) { progress.update(done, failed, running); });
    progress.finish();
    collect(dir, all, true, g.quiet);
    return 0;
  }};
}

}  // namespace dvio::app
