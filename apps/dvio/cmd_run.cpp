// `dvio run CONFIG`: one case on one dataset; writes the trajectory and prints the run summary and,
// when the dataset has ground truth, the ATE table.
#include <fmt/format.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <iostream>

#include "commands.hpp"
#include "dvio/error.hpp"
#include "dvio/eval/evaluate.hpp"
#include "dvio/runtime/config.hpp"
#include "dvio/runtime/estimator.hpp"
#include "dvio/runtime/trajectory_io.hpp"
#include "run_report.hpp"

namespace dvio::app {

namespace {
struct RunOptions {
  std::string config, data, out, cov, save_tracks, json;
  std::vector<std::string> sets;
  bool no_eval = false;
  double align_window = 90.0;
  std::string align = "se3";
  std::string nees_frame = "initial";
};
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
  sub->add_option("--json", o->json, "Write the run summary and ATE as JSON to this file");
  sub->add_option("--align", o->align, "Alignment for the ATE table")->check(CLI::IsMember({"se3", "sim3", "posyaw", "none"}));
  sub->add_option("--align-window", o->align_window, "Alignment window from the start (s)");
  sub->add_option("--nees-frame", o->nees_frame,
                  "Frame of the NEES: initial (the filter's own frame, anchored at the first pose) or alignment "
                  "(the ATE alignment)")
      ->check(CLI::IsMember({"initial", "alignment"}));
  sub->add_flag("--no-eval", o->no_eval, "Do not print the ATE table");
  sub->add_flag("--quiet,-q", g.quiet, "Only warnings and errors");
  sub->add_option("--log-level", g.log_level, "debug, info, warn, error, off");

  Command c;
  c.sub = sub;
  c.run = [o, &g]() -> int {
    StderrLogger log(g.quiet ? LogLevel::Warn : parseLogLevel(g.log_level));
    RunConfig cfg = loadRunConfig(o->config, o->sets);
    if (!o->save_tracks.empty()) cfg.broadcast_params["save_tracks_dir"] = o->save_tracks;
    const std::string traj = !o->out.empty() ? o->out : cfg.output.trajectory;
    const std::string cov = !o->cov.empty() ? o->cov : cfg.output.covariance;

    RunSummary sum;
    std::vector<StampedPose> gt;
    std::string source;
    {
      // The estimator (and with it every plugin library) lives only in this scope; nothing that a
      // plugin created escapes it.
      Estimator est(cfg, log);
      est.open(o->data);
      source = est.dataset().source;
      gt = est.dataset().groundtruth;
      const bool show = !g.quiet && isatty(STDOUT_FILENO);
      sum = est.run([&](double f) {
        if (show) {
          std::fprintf(stderr, "\r  running %s: %3.0f%%", fs_basename(o->config).c_str(), 100.0 * f);
          if (f >= 1.0) std::fprintf(stderr, "\n");
          std::fflush(stderr);
        }
      });
    }
    if (!traj.empty()) writeTum(traj, sum.trajectory);
    if (!cov.empty()) writeCovarianceCsv(cov, sum.covariances);

    std::optional<eval::EvalResult> ate;
    if (!o->no_eval && !gt.empty() && sum.trajectory.size() > 2) {
      eval::EvalOptions eo;
      eo.align = eval::parseAlignMode(o->align);
      eo.align_window = o->align_window;
      eo.nees_frame = eval::parseNeesFrame(o->nees_frame);
      try {
        ate = eval::evaluate(gt, sum.trajectory, eo, &sum.covariances);
      } catch (const InputError& e) {
        log.log(LogLevel::Warn, "eval", e.what());
      }
    }
    std::cout << formatRunReport(o->config, source, traj, sum, ate ? &*ate : nullptr);
    if (!o->json.empty()) writeRunJson(o->json, o->config, source, sum, ate ? &*ate : nullptr);
    if (!sum.ok) {
      std::cerr << fmt::format("dvio: {}: run failed at t = {:.2f} s: {}\n", o->config, sum.fail_time, sum.failure);
      return 1;
    }
    return 0;
  };
  return c;
}

}  // namespace dvio::app
