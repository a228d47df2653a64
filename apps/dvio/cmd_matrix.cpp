// `dvio matrix CONFIG...`: every case on every dataset (or seed), each run a separate `dvio run`
// child of this same binary, at most --jobs at a time; then the paper's Table II (Sec. V-B: ATE
// RMSE in X, Y and X-Y after aligning over the first 90 s), a CSV row per run and the two figures
// of Fig. 6.  A run that diverges, is rejected, crashes or times out is a row saying why; the matrix
// itself goes on.  With --baseline it is also the regression check of tests/regression.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <thread>

#include "commands.hpp"
#include "dvio/error.hpp"
#include "dvio/runtime/source.hpp"
#include "dvio/eval/evaluate.hpp"
#include "dvio/eval/plot.hpp"
#include "dvio/eval/results_io.hpp"
#include "dvio/eval/rpe.hpp"
#include "dvio/runtime/dataset_io.hpp"
#include "dvio/runtime/trajectory_io.hpp"
#include "matrix_baseline.hpp"
#include "matrix_common.hpp"
#include "matrix_report.hpp"

namespace dvio::app {

namespace {

namespace fs = std::filesystem;

struct MatrixOptions : BatchOptions {
  std::vector<std::string> configs, sets;
  std::string out;
  std::string baseline, baseline_scenario, write_baseline;
  std::string plot_dataset;  ///< draw only this dataset's figures ("" = every dataset's)
};

struct DatasetSpec {
  std::string label;  ///< "seed 3", a folder's name, or the URI
  std::string spec;   ///< what `dvio run --data` gets (an absolute folder or a URI)
  std::string file;   ///< file-safe label
};

std::vector<DatasetSpec> datasetsOf(const MatrixOptions& o) {
  std::vector<DatasetSpec> out;
  if (!o.data.empty()) {
    std::set<std::string> files;
    for (const auto& d : o.data) {
      DatasetSpec s;
      s.spec = resolveDataArgument(d);
      if (uriScheme(d).empty()) {
        const std::string name = fs::path(s.spec).filename().string();
        s.label = name.empty() ? s.spec : name;
      } else {
        s.label = d;
      }
      s.file = fileSafe(s.label);
      for (int k = 2; files.count(s.file); ++k) s.file = fileSafe(s.label) + "_" + std::to_string(k);
      files.insert(s.file);
      out.push_back(s);
    }
    return out;
  }
  for (long seed : parseSeeds(o.seeds.empty() ? "1" : o.seeds)) {
    DatasetSpec s;
    s.spec = syntheticUri(o.scenario, seed, o.duration, o.camera);
    s.label = fmt::format("seed {}", seed);
    s.file = fmt::format("seed{}", seed);
    out.push_back(s);
  }
  return out;
}

/// The ground truth of each dataset as a TUM file in the runs' clock (origin + t): a folder's
/// groundtruth.tum when its origin is 0, else the source's ground truth (an EuRoC folder, a bag, a
/// URI's simulation) written to OUT/groundtruth/ (so `dvio eval` can be pointed at it).
struct GroundTruth {
  std::string path;   ///< "" when the dataset has none
  std::string error;  ///< why, when it could not be had
};

GroundTruth groundTruthOf(const DatasetSpec& d, const fs::path& out) {
  GroundTruth g;
  try {
    const SourcePtr src = openSource(d.spec);
    const std::int64_t origin_ns = src->meta().time_origin_ns;
    // A dataset folder's groundtruth.tum is in the folder's own seconds; the runs write origin + t
    // (the recording's clock), so it is used as it is only when the origin is 0.
    if (src->kind() == "dataset folder" && origin_ns == 0) {
      const fs::path p = fs::path(d.spec) / "groundtruth.tum";
      if (fs::is_regular_file(p))
        g.path = p.string();
      else
        g.error = p.string() + " does not exist";
      return g;
    }
    const std::vector<StampedPose> gt = src->groundtruth();
    if (gt.empty()) {
      g.error = "the dataset has no ground truth";
      return g;
    }
    const fs::path p = out / "groundtruth" / (d.file + ".tum");
    writeTum(p.string(), gt, origin_ns);
    g.path = p.string();
  } catch (const std::exception& e) {
    g.error = e.what();
  }
  return g;
}

std::string describeDatasets(const MatrixOptions& o, const std::vector<DatasetSpec>& ds) {
  if (!o.data.empty()) {
    std::string s = "Datasets: ";
    for (std::size_t i = 0; i < ds.size(); ++i) s += (i ? ", " : "") + ds[i].spec;
    return s + ".";
  }
  return fmt::format("Datasets: seeds {} of the synthetic '{}' scenario ({}, camera {}).",
                     o.seeds.empty() ? "1" : o.seeds, o.scenario,
                     o.duration > 0.0 ? fmt::format("first {:g} s", o.duration) : std::string("full length"),
                     o.camera.empty() ? std::string("as the scenario sets it") : o.camera);
}

/// A recording as a baseline records it: a path relative to the baseline file's folder (so the
/// file means the same in every checkout), a URI's scheme kept ("euroc:PATH"); a name that is no
/// path (synthetic:...) as given.
std::string baselineDataEntry(const std::string& data, const std::string& baseline_file) {
  const std::size_t colon = data.find(':');
  const bool scheme = colon != std::string::npos && colon > 1 && data.find('/') > colon;
  const std::string prefix = scheme ? data.substr(0, colon + 1) : std::string();
  const std::string path = scheme ? data.substr(colon + 1) : data;
  std::error_code ec;
  if (!fs::exists(path, ec)) return data;
  const fs::path dir = fs::absolute(baseline_file).parent_path();
  return prefix + fs::relative(fs::weakly_canonical(path), fs::weakly_canonical(dir), ec).generic_string();
}

/// The other way: a baseline's `data:` entry as a path the matrix can open.
std::string resolveBaselineData(const std::string& entry, const std::string& baseline_file) {
  const std::size_t colon = entry.find(':');
  const bool scheme = colon != std::string::npos && colon > 1 && entry.find('/') > colon;
  const std::string prefix = scheme ? entry.substr(0, colon + 1) : std::string();
  const fs::path path = scheme ? entry.substr(colon + 1) : entry;
  if (entry.rfind("synthetic:", 0) == 0) return entry;
  const fs::path full = path.is_absolute() ? path : fs::absolute(baseline_file).parent_path() / path;
  return prefix + fs::weakly_canonical(full).string();
}

void checkScenarioMatches(const BaselineScenario& sc, const MatrixOptions& o, const std::string& file) {
  std::vector<std::string> diffs;
  if (!sc.data.empty() || !o.data.empty()) {
    // Recordings: the same ones, in any order (seeds, duration and camera do not apply).
    std::vector<std::string> here, there;
    for (const auto& d : o.data) here.push_back(resolveBaselineData(baselineDataEntry(d, file), file));
    for (const auto& d : sc.data) there.push_back(resolveBaselineData(d, file));
    std::sort(here.begin(), here.end());
    std::sort(there.begin(), there.end());
    if (sc.data.empty()) {
      diffs.push_back("this matrix ran on --data, the baseline on seeds");
    } else if (o.data.empty()) {
      diffs.push_back("this matrix ran on seeds, the baseline on recordings");
    } else if (here != there) {
      std::string a, b;
      for (const auto& x : o.data) a += (a.empty() ? "" : ", ") + x;
      for (const auto& x : sc.data) b += (b.empty() ? "" : ", ") + x;
      diffs.push_back(fmt::format("--data {} here, {} there", a, b));
    }
    if (!diffs.empty())
      throw UsageError(fmt::format("--baseline {}: scenario '{}' was recorded on other data ({}).", file, sc.name,
                                   diffs.front()));
    return;
  }
  if (parseSeeds(o.seeds.empty() ? "1" : o.seeds) != parseSeeds(sc.seeds, file + " seeds"))
    diffs.push_back(fmt::format("seeds {} here, {} there", o.seeds.empty() ? "1" : o.seeds, sc.seeds));
  if (std::abs(o.duration - sc.duration) > 1e-9)
    diffs.push_back(fmt::format("duration {:g} s here, {:g} s there", o.duration, sc.duration));
  if (o.camera != sc.camera) diffs.push_back(fmt::format("camera '{}' here, '{}' there", o.camera, sc.camera));
  if (!diffs.empty()) {
    std::string s;
    for (std::size_t i = 0; i < diffs.size(); ++i) s += (i ? "; " : "") + diffs[i];
    throw UsageError(fmt::format("--baseline {}: scenario '{}' was recorded on other data ({}).", file, sc.name, s));
  }
}

std::string pickScenario(const Baseline& b, const std::string& wanted, const std::string& file) {
  if (!wanted.empty()) {
    if (!b.find(wanted)) {
      std::string names;
      for (const auto& s : b.scenarios) names += (names.empty() ? "" : ", ") + s.name;
      throw UsageError(fmt::format("--baseline-scenario {}: {} has no such scenario (it has: {}).", wanted, file,
                                   names.empty() ? "none" : names));
    }
    return wanted;
  }
  if (b.scenarios.size() != 1)
    throw UsageError(fmt::format("--baseline {}: the file has {} scenarios; name one with --baseline-scenario.", file,
                                 b.scenarios.size()));
  return b.scenarios.front().name;
}

}  // namespace

Command addMatrixCommand(CLI::App& app, GlobalOptions& g) {
  auto o = std::make_shared<MatrixOptions>();
  CLI::App* sub = app.add_subcommand(
      "matrix",
      "Run several case configs on one or more datasets (or seeds of the synthetic scenario), each run a separate "
      "process, and write the paper's Table II (table.md), table.csv, trajectories.png and errors.png");
  sub->add_option("configs", o->configs, "Case configs (YAML), e.g. configs/case*.yaml")->required();
  addBatchOptions(sub, *o,
                  "Seeds of the synthetic scenario, e.g. 1-5 or 1,3,7 (default 1; runs synthetic:SCENARIO?seed=N)");
  sub->add_option("--set", o->sets, "Override a key in every case: key.path=value (repeatable; '~' removes it)");
  sub->add_option("--out", o->out, "Output folder (table.md, table.csv, trajectories.png, errors.png, runs/)")
      ->required();
  sub->add_option("--baseline", o->baseline,
                  "Compare with a regression baseline (tests/regression/baseline.yaml); exit 1 on a regression");
  sub->add_option("--baseline-scenario", o->baseline_scenario,
                  "Scenario of the baseline file to compare with or write");
  sub->add_option("--write-baseline", o->write_baseline,
                  "Record these results as the baseline scenario in this file (scripts/regenerate-baseline.sh)");
  sub->add_option("--plot-dataset", o->plot_dataset,
                  "Draw trajectories.png and errors.png on this dataset only (its label: a folder's name, 'seed 3'); "
                  "default: the first dataset's there, and every dataset's in plots/DATASET/");
  return {sub, [o, &g]() -> int {
    const std::vector<DatasetSpec> datasets = datasetsOf(*o);
    const eval::AssociationOptions association = o->association.options();
    std::size_t plot_index = 0;  // the dataset of trajectories.png and errors.png
    if (!o->plot_dataset.empty()) {
      std::string labels;
      plot_index = datasets.size();
      for (std::size_t di = 0; di < datasets.size(); ++di) {
        if (datasets[di].label == o->plot_dataset || datasets[di].file == o->plot_dataset) plot_index = di;
        labels += (di ? ", " : "") + datasets[di].label;
      }
      if (plot_index == datasets.size())
        throw UsageError(fmt::format("--plot-dataset {}: no such dataset in this matrix (it has: {}).",
                                     o->plot_dataset, labels));
    }
    // Cases are named after their file (case06.yaml -> case06), the columns of Table II.
    std::vector<std::string> names;
    for (const auto& cfg : o->configs) {
      const std::string name = fs::path(cfg).stem().string();
      for (const auto& n : names)
        if (n == name) throw UsageError(fmt::format("two configs are named '{}': case names must be unique.", name));
      names.push_back(name);
    }
    std::optional<Baseline> baseline;
    std::string scenario;
    if (!o->baseline.empty()) {
      baseline = readBaseline(o->baseline);
      scenario = pickScenario(*baseline, o->baseline_scenario, o->baseline);
      checkScenarioMatches(*baseline->find(scenario), *o, o->baseline);
    }

    const fs::path out = fs::absolute(o->out);
    std::error_code ec;
    fs::create_directories(out / "groundtruth", ec);
    if (ec) throw InputError(fmt::format("--out {}: cannot create the folder ({}).", o->out, ec.message()));
    const std::string exe = selfExecutable();
    std::vector<MatrixCell> cells;
    std::vector<ChildSpec> specs;
    std::vector<std::size_t> cell_dataset;
    for (std::size_t ci = 0; ci < o->configs.size(); ++ci)
      for (std::size_t di = 0; di < datasets.size(); ++di) {
        const fs::path dir = out / "runs" / fileSafe(names[ci]) / datasets[di].file;
        fs::create_directories(dir);
        for (const char* f : {"traj.tum", "traj.tum.partial", "run.json"}) fs::remove(dir / f);
        fs::remove_all(dir / "eval");
        MatrixCell cell;
        cell.case_name = names[ci];
        cell.config = fs::absolute(o->configs[ci]).lexically_normal().string();
        cell.dataset_label = datasets[di].label;
        cell.dataset = datasets[di].spec;
        cell.trajectory = (dir / "traj.tum").string();
        ChildSpec s;
        s.argv = {exe};
        for (auto& a :
             runArguments(cell.config, cell.dataset, o->align, o->align_window, o->association, g.log_level))
          s.argv.push_back(std::move(a));
        for (const auto& set : o->sets) {
          s.argv.push_back("--set");
          s.argv.push_back(set);
        }
        s.cwd = dir.string();
        s.stdout_path = (dir / "stdout.log").string();
        s.stderr_path = (dir / "stderr.log").string();
        s.timeout_s = o->timeout;
        cells.push_back(cell);
        specs.push_back(s);
        cell_dataset.push_back(di);
      }

    // The ground truth is simulated here while the children run (it is the same deterministic
    // simulation the children make in process).
    std::vector<GroundTruth> gts(datasets.size());
    struct Joiner {  // joins on every way out of this scope, exceptions included
      std::thread t;
      ~Joiner() {
        if (t.joinable()) t.join();
      }
    } gt_thread{std::thread([&] {
      for (std::size_t di = 0; di < datasets.size(); ++di) gts[di] = groundTruthOf(datasets[di], out);
    })};

    const int jobs = batchJobs(*o);
    ProgressLine progress(showProgress(g), "matrix", specs.size());
    std::vector<ChildOutcome> outcomes(specs.size());
    std::size_t failed = 0;
    runChildren(
        specs, jobs,
        [&](std::size_t i, const ChildOutcome& oc) {
          outcomes[i] = oc;
          failed += oc.ok() || oc.exit_code == kExitNotApplicable ? 0 : 1;  // n/a is not a failure
        },
        [&](std::size_t done, std::size_t running) { progress.update(done, failed, running); });
    progress.finish();
    gt_thread.t.join();

    eval::EvalOptions eo;
    eo.align = eval::parseAlignMode(o->align);
    eo.align_window = o->align_window;
    eo.association = association;

    MatrixInfo info;
    info.cases = names;
    for (const auto& d : datasets) info.datasets.push_back(d.label);
    info.datasets_line = describeDatasets(*o, datasets);
    info.alignment_line =
        o->align == "none"
            ? std::string("Estimates are not aligned.")
            : fmt::format(
                  "Each estimate is aligned to the ground truth with {} over the first {:g} s (paper Sec. V-B).",
                  o->align, o->align_window);

    // Dataset by dataset: its runs judged and evaluated, its figures drawn, then its per-pose
    // errors dropped (they are large on long runs).
    std::vector<std::string> figures;
    for (std::size_t di = 0; di < datasets.size(); ++di) {
      const GroundTruth& gt = gts[di];
      std::vector<StampedPose> gt_poses;
      std::string gt_error = gt.error;
      if (!gt.path.empty()) {
        try {
          gt_poses = readTum(gt.path);
        } catch (const Error& e) {
          gt_error = e.what();
        }
      }
      for (std::size_t i = 0; i < cells.size(); ++i) {
        if (cell_dataset[i] != di) continue;
        MatrixCell& cell = cells[i];
        const fs::path dir = fs::path(specs[i].cwd);
        const RunRecord rec = readRunJson((dir / "run.json").string());
        cell.verdict = judgeRun(outcomes[i], o->timeout, rec, readTextFile(specs[i].stderr_path));
        cell.run_seconds = rec.wall_seconds;
        cell.groundtruth = gt.path;
        if (cell.verdict.not_applicable) continue;
        if (gt_poses.empty()) {
          if (cell.verdict.ok) cell.eval_note = gt_error.empty() ? "the ground truth has no poses" : gt_error;
          continue;
        }
        eval::EvalOptions e = eo;
        e.gt_name = gt.path;
        e.est_name = cell.trajectory;
        if (cell.verdict.failed()) {
          // Up to the failure: the trajectory the run kept (a crash leaves it as .partial), for
          // the figures only.  Too short for the alignment's fit, it is placed by its first pose.
          std::string traj = cell.trajectory;
          if (!fs::is_regular_file(traj)) traj += ".partial";
          if (!fs::is_regular_file(traj)) continue;
          try {
            const std::vector<StampedPose> est = readTum(traj);
            try {
              cell.partial = eval::evaluate(gt_poses, est, e);
            } catch (const InputError&) {
              e.align = eval::AlignMode::kOrigin;
              cell.partial = eval::evaluate(gt_poses, est, e);
            }
          } catch (const Error&) {
            // Nothing to draw (no pose, or none near the ground truth): the table says why it failed.
          }
          continue;
        }
        try {
          cell.ate = eval::evaluate(gt_poses, readTum(cell.trajectory), e);
          cell.rpe = eval::computeRpe(*cell.ate);
          // Kept per run for `dvio eval --compare` (docs/eval.md) before the per-pose data go.
          eval::saveEvaluation((dir / "eval").string(), {cell.case_name, *cell.ate, cell.rpe});
          cell.rpe->pairs.clear();
        } catch (const Error& ex) {
          cell.eval_note = ex.what();
        }
      }
      // The figures: trajectories.png and errors.png on the first (or the named) dataset, and
      // with several datasets (none named) every dataset's in plots/DATASET/.
      std::vector<fs::path> where;
      if (di == plot_index) where.push_back(out);
      if (o->plot_dataset.empty() && datasets.size() > 1) where.push_back(out / "plots" / datasets[di].file);
      if (!where.empty()) {
        const MatrixFigure top = matrixTopView(info, cells, datasets[di].label, gt_poses);
        const MatrixFigure err =
            matrixErrorFigure(info, cells, datasets[di].label, gt_poses.empty() ? 0.0 : gt_poses.front().t);
        const cv::Mat top_img = drawMatrixFigure(top), err_img = drawMatrixFigure(err);
        for (const fs::path& w : where) {
          fs::create_directories(w);
          eval::writeImage((w / "trajectories.png").string(), top_img);
          eval::writeImage((w / "errors.png").string(), err_img);
          // What each figure draws, as data (the ground truth, each run, where a failed one stopped).
          writeTextFile((w / "trajectories.csv").string(), formatFigureCsv(top));
          writeTextFile((w / "errors.csv").string(), formatFigureCsv(err));
          figures.push_back(fs::relative(w / "trajectories.png", out).string());
          figures.push_back(fs::relative(w / "errors.png", out).string());
        }
      }
      for (std::size_t i = 0; i < cells.size(); ++i)
        if (cell_dataset[i] == di) {
          if (cells[i].ate) cells[i].ate->poses.clear();
          cells[i].partial.reset();
        }
    }

    writeTextFile((out / "table.md").string(), formatMatrixMarkdown(info, cells));
    writeTextFile((out / "table.csv").string(), formatMatrixCsv(cells));

    std::size_t n_failed = 0, n_na = 0;
    for (const auto& cell : cells) {
      n_failed += cell.verdict.failed() ? 1 : 0;
      n_na += cell.verdict.not_applicable ? 1 : 0;
    }
    // The tables and the runs that did not end ok are what the matrix found (--quiet keeps
    // them); which files it wrote is a note.
    std::cout << formatTableII(info, cells) << "\n" << formatRpeTableII(info, cells) << "\n";
    for (const auto& cell : cells)
      if (!cell.verdict.ok)
        std::cout << fmt::format("{} on {}: {}\n", cell.case_name, cell.dataset_label, cell.verdict.message);
    std::string figs;
    for (const auto& f : figures) figs += ", " + f;
    std::cout << fmt::format("{} runs ({} failed, {} not applicable)", cells.size(), n_failed, n_na)
              << (g.quiet ? std::string() : fmt::format("; wrote {}/table.md, table.csv{}", out.string(), figs))
              << "\n";

    const std::vector<CaseResult> results = caseResults(info, cells);
    if (!o->write_baseline.empty()) {
      Baseline b;
      if (fs::exists(o->write_baseline)) b = readBaseline(o->write_baseline);
      const std::string name = o->baseline_scenario.empty() ? std::string("default") : o->baseline_scenario;
      BaselineScenario* sc = b.find(name);
      if (!sc) {
        BaselineScenario fresh;
        fresh.name = name;
        fresh.all_cases = false;
        fresh.cases = names;
        fresh.timeout = o->timeout;
        b.scenarios.push_back(fresh);
        sc = &b.scenarios.back();
      }
      sc->seeds = o->seeds.empty() ? "1" : o->seeds;
      sc->duration = o->duration;
      sc->camera = o->camera;
      sc->data.clear();
      for (const auto& d : o->data) sc->data.push_back(baselineDataEntry(d, o->write_baseline));
      sc->expect = baselineEntries(results);
      writeTextFile(o->write_baseline, formatBaseline(b));
      if (!g.quiet) std::cout << fmt::format("wrote the baseline scenario '{}' to {}\n", name, o->write_baseline);
    }
    if (baseline) {
      const BaselineScenario& sc = *baseline->find(scenario);
      const BaselineCheck check =
          compareWithBaseline(results, sc, std::isfinite(sc.tolerance) ? sc.tolerance : baseline->tolerance);
      // The verdict goes to stdout even with --quiet: it is what the caller asked for.
      std::cout << check.report(scenario);
      if (!check.passed()) return 1;
    }
    return 0;
  }};
}

}  // namespace dvio::app
