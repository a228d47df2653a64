// `dvio eval`: absolute trajectory error (ATE) and relative pose error (RPE) of one or several
// estimates against ground truth (PRODUCT.md §3; paper Sec. V-B, Table II; docs/eval.md), or of
// results saved earlier (--compare).  All the work is in dvio_eval, which `dvio run` and
// `dvio matrix` use too; this file only maps the command line onto it.
#include <fmt/core.h>

#include <cctype>
#include <filesystem>
#include <iostream>
#include <memory>
#include <set>
#include <string>

#include "association_options.hpp"
#include "commands.hpp"
#include "dvio/error.hpp"
#include "dvio/eval/evaluate.hpp"
#include "dvio/eval/plot.hpp"
#include "dvio/eval/results_io.hpp"
#include "dvio/eval/rpe.hpp"
#include "dvio/runtime/trajectory_io.hpp"

namespace dvio::app {

namespace {
struct EvalCli {
  std::string gt, plot, save;
  std::vector<std::string> est, labels, cov, compare;
  std::string align = eval::alignModeName(eval::kDefaultAlign);
  double align_window = eval::kDefaultAlignWindow;
  std::string nees_frame = "initial";
  AssociationCli association;
  double min_travel = eval::EvalOptions{}.min_travel;
  std::string json;  ///< --json: "" not asked, "-" stdout, else the file
  bool rpe = false;
  eval::RpeOptions rpe_options;
  std::string delta_unit = "f";
};

// A file-safe folder name for a label.
std::string folderName(const std::string& label) {
  std::string s;
  for (char c : label) s += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.') ? c : '_';
  return s.empty() || s == "." || s == ".." ? "estimate" : s;
}

// Labels: --label, else each file's name without extension, else (on a clash) the path as given.
std::vector<std::string> labelsFor(const std::vector<std::string>& files, const std::vector<std::string>& given) {
  if (!given.empty()) {
    if (given.size() != files.size())
      throw UsageError(fmt::format("--label: {} label(s) for {} estimate(s); give one per --est.", given.size(),
                                   files.size()));
    return given;
  }
  std::vector<std::string> out;
  std::set<std::string> seen;
  bool clash = false;
  for (const auto& f : files) {
    out.push_back(std::filesystem::path(f).stem().string());
    clash = clash || !seen.insert(out.back()).second;
  }
  return clash ? files : out;
}

std::string jsonOf(const std::string* label, const eval::EvalResult& ate, const eval::RpeResult* rpe) {
  std::string s = eval::toJson(ate);
  if (label) s.insert(4, "\"label\": " + eval::jsonString(*label) + ",\n  ");
  if (rpe) {
    s.erase(s.size() - 2);  // "}\n"
    s += ",\n  \"rpe\": " + eval::rpeToJson(*rpe) + "\n}\n";
  }
  return s;
}

void printResults(const std::vector<eval::SavedEvaluation>& all, const EvalCli& o, JsonOutput& json, bool quiet) {
  std::vector<eval::EvalResult> ates;
  std::vector<eval::RpeResult> rpes;
  std::vector<std::string> labels;
  for (const auto& e : all) {
    ates.push_back(e.ate);
    labels.push_back(e.label);
    if (e.rpe) rpes.push_back(*e.rpe);
  }
  if (!rpes.empty() && rpes.size() != all.size())
    throw InputError("--compare: some of the saved evaluations have RPE results and some do not; save all with --rpe.");
  std::vector<std::string> plots;
  if (!o.plot.empty()) plots = eval::writeEvalPlots(o.plot, ates, labels, rpes);
  if (json.wanted()) {
    std::string s;
    if (all.size() == 1) {
      s = jsonOf(nullptr, ates.front(), rpes.empty() ? nullptr : &rpes.front());
    } else {
      s = "[\n";
      for (std::size_t k = 0; k < all.size(); ++k)
        s += (k ? ",\n" : "") + jsonOf(&labels[k], ates[k], rpes.empty() ? nullptr : &rpes[k]);
      s += "]\n";
    }
    json.write(s);
    if (json.toStdout()) return;
  }
  // One estimate: the table is labelled by its file name, as before several were possible.
  std::cout << eval::formatTable(ates, all.size() == 1 ? std::vector<std::string>{""} : labels);
  if (!rpes.empty())
    std::cout << "\n" << eval::formatRpeTable(rpes, all.size() == 1 ? std::vector<std::string>{ates[0].options.est_name} : labels);
  if (!quiet)
    for (const auto& p : plots) std::cout << "  plot: " << p << "\n";
}

}  // namespace

Command addEvalCommand(CLI::App& app, GlobalOptions& g) {
  auto o = std::make_shared<EvalCli>();
  CLI::App* sub = app.add_subcommand(
      "eval",
      "ATE of one or several estimates against ground truth (poses associated by timestamp, aligned over the first "
      "--align-window seconds; RMSE X / Y / XY (paper) / planar / 3D / orientation, drift, NEES), RPE and KITTI "
      "segment drift with --rpe, or results saved with --save tabulated again with --compare (docs/eval.md).");
  sub->add_option("--gt", o->gt, "ground-truth trajectory (TUM: t x y z qx qy qz qw)");
  sub->add_option("--est", o->est, "estimated trajectory or trajectories (TUM; any tool's), one column each")
      ->expected(1, -1);
  sub->add_option("--label", o->labels, "a name per --est for the table and plots (default: the file names)")
      ->expected(1, -1);
  addAlignmentOptions(sub, o->align, o->align_window);
  addAssociationOptions(sub, o->association);
  sub->add_option("--cov", o->cov,
                  "per-pose covariance CSV (t,pxx,pxy,pxz,pyy,pyz,pzz,rxx,rxy,rxz,ryy,ryz,rzz) for NEES, one per --est")
      ->expected(1, -1);
  sub->add_option("--nees-frame", o->nees_frame,
                  "frame of the NEES: initial (the filter's own frame: yaw + translation of the first pose only) or "
                  "alignment (the ATE alignment, which absorbs part of the error)")
      ->check(CLI::IsMember({"initial", "alignment"}));
  sub->add_option("--min-travel", o->min_travel,
                  "a ground truth that never gets this far (m) from its first pose is static: no drift percentage, "
                  "no segment drift, no rotation fitted to positions")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_flag("--rpe", o->rpe, "also the relative pose error (evo_rpe) and the KITTI segment drift table");
  sub->add_option("--delta", o->rpe_options.delta, "RPE: pose pairs this far apart (in --delta-unit)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--delta-unit", o->delta_unit,
                  "RPE: f (frames), s (seconds) or m (metres of ground-truth path)")
      ->check(CLI::IsMember({"f", "s", "m"}))
      ->capture_default_str();
  sub->add_flag("--all-pairs", o->rpe_options.all_pairs,
                "RPE: every pose starts a pair (overlapping), not only consecutive ones");
  sub->add_option("--delta-tol", o->rpe_options.delta_tol,
                  "RPE with --all-pairs in s or m: relative tolerance of a pair's span")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--segments", o->rpe_options.segments,
                  "RPE: KITTI segment lengths in m (default: 8 chosen to fit the run, e.g. 10, 20, ... 80 on 200 m)")
      ->expected(1, -1)
      ->check(CLI::PositiveNumber);
  sub->add_option("--plot", o->plot,
                  "write PNGs: FILE (top view and XY error over time), FILE_distance (error over distance travelled), "
                  "FILE_axes (x, y, z error over time) and, with --rpe, FILE_rpe (drift against segment length)");
  sub->add_option("--save", o->save,
                  "write per-pose errors (poses.csv), RPE pairs (rpe.csv) and the summary (summary.json) into this "
                  "folder (a sub-folder per label with several estimates), for --compare");
  sub->add_option("--compare", o->compare,
                  "tabulate and plot results saved with --save (folders), without re-evaluating")
      ->expected(1, -1);
  addJsonOption(sub, o->json);

  return {sub, [o, &g]() -> int {
            o->rpe_options.unit = eval::parseDeltaUnit(o->delta_unit);
            if (!o->compare.empty()) {
              if (!o->gt.empty() || !o->est.empty() || !o->save.empty())
                throw UsageError("--compare reads saved results: it takes no --gt, --est or --save.");
              std::vector<eval::SavedEvaluation> all;
              for (const auto& d : o->compare)
                for (const auto& f : eval::evaluationFolders(d)) all.push_back(eval::loadEvaluation(f));
              if (!o->labels.empty()) {
                if (o->labels.size() != all.size())
                  throw UsageError(fmt::format("--label: {} label(s) for {} saved evaluation(s).", o->labels.size(),
                                               all.size()));
                for (std::size_t k = 0; k < all.size(); ++k) all[k].label = o->labels[k];
              }
              JsonOutput json(o->json);
              printResults(all, *o, json, g.quiet);
              return 0;
            }
            if (o->gt.empty()) throw UsageError("--gt is required (or --compare DIR... for saved results).");
            if (o->est.empty()) throw UsageError("--est is required (one or more TUM files).");
            if (!o->cov.empty() && o->cov.size() != o->est.size())
              throw UsageError(fmt::format("--cov: {} file(s) for {} estimate(s); give one per --est.", o->cov.size(),
                                           o->est.size()));
            const std::vector<std::string> labels = labelsFor(o->est, o->labels);
            JsonOutput json(o->json);  // an unwritable --json FILE fails before the evaluation

            eval::EvalOptions opt;
            opt.align = eval::parseAlignMode(o->align);
            opt.align_window = o->align_window;
            opt.nees_frame = eval::parseNeesFrame(o->nees_frame);
            opt.association = o->association.options();
            opt.min_travel = o->min_travel;
            opt.gt_name = o->gt;
            const std::vector<StampedPose> gt = readTum(o->gt);
            std::vector<eval::SavedEvaluation> all;
            for (std::size_t k = 0; k < o->est.size(); ++k) {
              eval::EvalOptions ok = opt;
              ok.est_name = o->est[k];
              std::vector<PoseCovariance> cov;
              if (!o->cov.empty()) {
                ok.cov_name = o->cov[k];
                cov = readCovarianceCsv(o->cov[k]);
              }
              eval::SavedEvaluation e;
              e.label = labels[k];
              e.ate = eval::evaluate(gt, readTum(o->est[k]), ok, o->cov.empty() ? nullptr : &cov);
              if (o->rpe) e.rpe = eval::computeRpe(e.ate, o->rpe_options);
              all.push_back(std::move(e));
            }
            if (!o->save.empty()) {
              std::set<std::string> folders;
              for (const auto& e : all) {
                std::string dir = o->save;
                if (all.size() > 1) {
                  std::string name = folderName(e.label);
                  for (int n = 2; !folders.insert(name).second; ++n) name = folderName(e.label) + "_" + std::to_string(n);
                  dir = (std::filesystem::path(o->save) / name).string();
                }
                eval::saveEvaluation(dir, e);
              }
            }
            printResults(all, *o, json, g.quiet);
            if (!o->save.empty() && !json.toStdout() && !g.quiet) std::cout << "  saved: " << o->save << "\n";
            return 0;
          }};
}

}  // namespace dvio::app
