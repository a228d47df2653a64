// `dvio run CONFIG`: one case on one dataset; writes the trajectory and prints the run summary and,
// when the dataset has ground truth, the ATE table.
#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include "association_options.hpp"
#include "commands.hpp"
#include "dvio/error.hpp"
#include "dvio/eval/evaluate.hpp"
#include "dvio/runtime/config.hpp"
#include "dvio/runtime/estimator.hpp"
#include "dvio/runtime/trajectory_io.hpp"
#include "run_report.hpp"

namespace dvio::app {

RunOutputs resolveRunOutputs(const std::string& out, const std::string& cov, const std::string& cfg_trajectory,
                             const std::string& cfg_covariance) {
  RunOutputs r;
  r.trajectory = !out.empty() ? out : cfg_trajectory;
  if (!cov.empty()) {
    r.covariance = cov;
  } else if (!out.empty() && !cfg_covariance.empty() &&
             !(std::filesystem::exists(out) && !std::filesystem::is_regular_file(out))) {
    // The config asks for a covariance file; with --out it goes beside the trajectory, named after
    // it (issue 13.8: never into the working directory when --out points elsewhere).  A device
    // (--out /dev/stdout) has no "beside": then only --cov writes a covariance.
    std::filesystem::path p(out);
    const std::string stem = p.extension() == ".tum" ? p.stem().string() : p.filename().string();
    r.covariance = (p.parent_path() / (stem + ".cov.csv")).string();
  } else {
    r.covariance = cfg_covariance;
  }
  if (!r.trajectory.empty() && r.trajectory == r.covariance)
    throw UsageError(fmt::format("--cov {}: the same file as the trajectory.", r.covariance));
  return r;
}

namespace {
/// The ATE table of a run, when it has ground truth and more than two poses; a figure that cannot
/// be computed (no overlap in time, too few poses in the alignment window) is a warning.
std::optional<eval::EvalResult> finishEvaluation(eval::StreamingEvaluator& ev, Logger& log) {
  ev.drainGroundtruth();  // a ground-truth file that cannot be read fails the run, as it always did
  if (ev.groundtruthCount() == 0 || ev.estimateCount() <= 2) return std::nullopt;
  try {
    return ev.finish();
  } catch (const InputError& e) {
    log.log(LogLevel::Warn, "eval", e.what());
  }
  return std::nullopt;
}

struct RunOptions {
  std::string config, data, out, cov, save_tracks, json;
  std::vector<std::string> sets;
  bool no_eval = false;
  bool strict = false;
  double align_window = eval::kDefaultAlignWindow;    // one default with `dvio eval`
  std::string align = eval::alignModeName(eval::kDefaultAlign);
  std::string nees_frame = "initial";
  AssociationCli association;  // one set of association options with `dvio eval` (issue 26)
};

/// `dvio run`: opens the outputs, runs the case, evaluates as it runs, prints the summary.
int runCase(const RunOptions& o, const GlobalOptions& g) {
  StderrLogger log(logLevel(g));
  RunConfig cfg = loadRunConfig(o.config, o.sets);
  if (!o.save_tracks.empty()) cfg.broadcast_params["save_tracks_dir"] = o.save_tracks;
  const RunOutputs paths = resolveRunOutputs(o.out, o.cov, cfg.output.trajectory, cfg.output.covariance);
  const std::string& traj = paths.trajectory;
  const std::string& cov = paths.covariance;
  // Opened before the data is read: an unwritable path fails now, not after the run.  The
  // poses are streamed into PATH.partial as the run goes and renamed at the end.
  StreamedFile traj_file, cov_file;
  if (!traj.empty()) traj_file = StreamedFile(traj, "trajectory file");
  if (!cov.empty()) cov_file = StreamedFile(cov, "covariance file");
  JsonOutput json(o.json);
  if (traj_file.isOpen()) traj_file.line("# t x y z qx qy qz qw", false);
  if (cov_file.isOpen()) cov_file.line(covarianceHeader(), false);

  RunSummary sum;
  std::string source;
  std::vector<std::string> source_warnings;
  std::optional<eval::EvalResult> ate;
  eval::EvalOptions eo;
  eo.align = eval::parseAlignMode(o.align);
  eo.align_window = o.align_window;
  eo.nees_frame = eval::parseNeesFrame(o.nees_frame);
  eo.association = o.association.options();
  try {
    // The estimator (and with it every plugin library) lives only in this scope; nothing that a
    // plugin created escapes it.
    Estimator est(cfg, log);
    est.open(o.data);
    source = est.source().uri();
    // The files carry the recording's own clock (origin + t, exact to the ns: docs/dataset.md
    // "Time"); the filter and the evaluation work in seconds after the origin.
    const std::int64_t origin_ns = est.source().meta().time_origin_ns;
    // A damaged recording that the source could still read (a bag cut off while recording, read
    // up to its last complete chunk; dropped messages) is a warning, and under --strict a refusal.
    source_warnings = est.source().warnings();
    for (const std::string& w : source_warnings) log.log(LogLevel::Warn, "source", w + ".");
    if (o.strict && !source_warnings.empty())
      throw InputError(fmt::format("{}: the recording is damaged or incomplete ({}) and --strict is set.", source,
                                   source_warnings.size() == 1 ? "1 warning"
                                                               : fmt::format("{} warnings", source_warnings.size())));
    // The evaluation streams with the run (issue 24): each pose is associated with the ground
    // truth as it is written, which is read only as far as the poses have come; nothing keeps
    // the trajectory, so the memory does not grow with the run's length.
    std::unique_ptr<eval::StreamingEvaluator> ev;
    if (!o.no_eval)
      ev = std::make_unique<eval::StreamingEvaluator>(eo, est.source().groundtruthStream(), false, true);
    est.setPoseSink([&](const StampedPose& p, const PoseCovariance& c) {
      const std::string cl = cov_file.isOpen() ? covarianceLine(c, origin_ns) : std::string();
      if (traj_file.isOpen()) traj_file.line(tumLine(p, origin_ns));
      if (cov_file.isOpen()) cov_file.line(cl);
      if (ev) ev->add(p, &c);
    });
    est.setKeepTrajectory(false);
    const bool show = showProgress(g);
    sum = est.run([&](double f) {
      if (show) {
        std::fprintf(stderr, "\r  running %s: %3.0f%%", fs_basename(o.config).c_str(), 100.0 * f);
        if (f >= 1.0) std::fprintf(stderr, "\n");
        std::fflush(stderr);
      }
    });
    // What the readers met on the way (a CSV file or log whose last line was cut off) is said now.
    for (const std::string& w : est.source().warnings())
      if (std::find(source_warnings.begin(), source_warnings.end(), w) == source_warnings.end()) {
        log.log(LogLevel::Warn, "source", w + ".");
        source_warnings.push_back(w);
      }
    if (ev) ate = finishEvaluation(*ev, log);
    // A failed run (diverged) keeps its trajectory up to the failure under the final name: the
    // run says so and exits 1 (docs/config.md).
    if (traj_file.isOpen()) traj_file.finish();
    if (cov_file.isOpen()) cov_file.finish();
  } catch (const NotApplicableError& e) {
    // Not a failure: nothing ran, so no output is left behind; the JSON says why (exit 3, main.cpp).
    traj_file.abandon();
    cov_file.abandon();
    json.write(notApplicableJson(o.config, o.data.empty() ? cfg.dataset : o.data, e.reason, e.what()));
    throw;
  } catch (...) {
    for (StreamedFile* f : {&traj_file, &cov_file}) {
      const std::string left = f->abandon();
      if (!left.empty())
        std::cerr << fmt::format("warning: run: the unfinished output is in {} ({} poses)\n", left, f->dataLines());
    }
    json.abandon();
    throw;
  }

  // The summary is what the run found: --quiet keeps it; JSON on stdout takes its place.
  if (!json.toStdout())
    std::cout << formatRunReport(o.config, source, traj, sum, ate ? &*ate : nullptr, source_warnings);
  json.write(runJson(o.config, source, sum, ate ? &*ate : nullptr, source_warnings));
  if (!sum.ok) {
    std::cerr << fmt::format("dvio: {}: run failed at t = {:.2f} s: {}\n", o.config, sum.fail_time, sum.failure);
    return 1;
  }
  if (o.strict && (!healthWarnings(sum).empty() || !source_warnings.empty())) {
    std::cerr << fmt::format("dvio: {}: run ended 'ok, with warnings' and --strict is set.\n", o.config);
    return 1;
  }
  return 0;
}
}  // namespace

Command addRunCommand(CLI::App& app, GlobalOptions& g) {
  auto o = std::make_shared<RunOptions>();
  CLI::App* sub = app.add_subcommand("run", "Run one case (a config file) and write its trajectory");
  sub->add_option("config", o->config, "Case config (YAML), e.g. configs/case06.yaml")->required();
  sub->add_option("--data", o->data, "Dataset folder or URI (default: the config's 'dataset', else the embedded "
                                     "synthetic:icewater?seed=1)");
  sub->add_option("--out", o->out, "Trajectory file (TUM); default: the config's output.trajectory");
  sub->add_option("--cov", o->cov, "Per-pose covariance CSV for NEES; default: the config's output.covariance");
  sub->add_option("--set", o->sets, "Override a config key: key.path=value (repeatable); value '~' removes the key");
  sub->add_option("--save-tracks", o->save_tracks, "Folder for images with the tracked features drawn");
  addJsonOption(sub, o->json);
  addAlignmentOptions(sub, o->align, o->align_window);
  sub->add_option("--nees-frame", o->nees_frame,
                  "Frame of the NEES: initial (the filter's own frame, anchored at the first pose) or alignment "
                  "(the ATE alignment)")
      ->check(CLI::IsMember({"initial", "alignment"}));
  addAssociationOptions(sub, o->association);
  sub->add_flag("--no-eval", o->no_eval, "Do not print the ATE table");
  addStrictOption(sub, o->strict);
  return {sub, [o, &g]() -> int { return runCase(*o, g); }};
}

}  // namespace dvio::app
