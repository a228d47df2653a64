// `dvio eval`: absolute trajectory error of an estimate against ground truth (PRODUCT.md §3;
// paper Sec. V-B, Table II).  All the work is in dvio_eval, which `dvio run` and `dvio matrix`
// use too; this file only maps the command line onto it.
#include <fmt/core.h>

#include <iostream>
#include <memory>
#include <string>

#include "commands.hpp"
#include "dvio/error.hpp"
#include "dvio/eval/evaluate.hpp"
#include "dvio/eval/plot.hpp"
#include "dvio/runtime/trajectory_io.hpp"

namespace dvio::app {

namespace {
struct EvalCli {
  std::string gt, est, cov, plot;
  std::string align = "posyaw";
  double align_window = 90.0;
  std::string nees_frame = "initial";
  double max_dt = 0.02;
  bool interpolate = false;
  bool json = false;
};
}  // namespace

Command addEvalCommand(CLI::App& app, GlobalOptions& g) {
  auto o = std::make_shared<EvalCli>();
  CLI::App* sub = app.add_subcommand(
      "eval",
      "ATE of an estimate against ground truth: poses associated by timestamp, aligned over the first "
      "--align-window seconds, RMSE X / Y / XY (paper) / planar / 3D / orientation, drift, NEES.");
  sub->add_option("--gt", o->gt, "ground-truth trajectory (TUM: t x y z qx qy qz qw)")->required();
  sub->add_option("--est", o->est, "estimated trajectory (TUM)")->required();
  sub->add_option("--align", o->align,
                  "alignment: posyaw (translation + yaw, the 4 unobservable DoF of a VIO), se3, sim3 (with "
                  "scale; what the paper used through evo) or none")
      ->check(CLI::IsMember({"se3", "sim3", "posyaw", "none"}))
      ->capture_default_str();
  sub->add_option("--align-window", o->align_window,
                  "seconds from the first associated pose used to fit the alignment (0 = the whole run)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--t-max-diff", o->max_dt, "largest timestamp difference of an associated pair (s)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_flag("--interpolate", o->interpolate,
                "interpolate the ground truth at the estimate's timestamps instead of taking the nearest pose");
  sub->add_option("--cov", o->cov,
                  "per-pose covariance CSV (t,pxx,pxy,pxz,pyy,pyz,pzz,rxx,rxy,rxz,ryy,ryz,rzz) for NEES");
  sub->add_option("--nees-frame", o->nees_frame,
                  "frame of the NEES: initial (the filter's own frame: yaw + translation of the first pose only) or "
                  "alignment (the ATE alignment, which absorbs part of the error)")
      ->check(CLI::IsMember({"initial", "alignment"}));
  sub->add_option("--plot", o->plot, "write a PNG: top view of both trajectories and the XY error over time");
  sub->add_flag("--json", o->json, "print the result as JSON on stdout instead of the table");

  return {sub, [o, &g]() -> int {
            eval::EvalOptions opt;
            opt.align = eval::parseAlignMode(o->align);
            opt.align_window = o->align_window;
            opt.nees_frame = eval::parseNeesFrame(o->nees_frame);
            opt.association.max_dt = o->max_dt;
            opt.association.interpolate = o->interpolate;
            opt.gt_name = o->gt;
            opt.est_name = o->est;
            opt.cov_name = o->cov;
            const std::vector<StampedPose> gt = readTum(o->gt);
            const std::vector<StampedPose> est = readTum(o->est);
            std::vector<PoseCovariance> cov;
            if (!o->cov.empty()) cov = readCovarianceCsv(o->cov);
            const eval::EvalResult r = eval::evaluate(gt, est, opt, o->cov.empty() ? nullptr : &cov);
            if (!o->plot.empty()) eval::writeImage(o->plot, eval::drawEvalFigure(r));
            if (o->json) {
              std::cout << eval::toJson(r);
            } else {
              std::cout << eval::formatTable(r);
              if (!o->plot.empty() && !g.quiet) std::cout << "  plot: " << o->plot << "\n";
            }
            return 0;
          }};
}

}  // namespace dvio::app
