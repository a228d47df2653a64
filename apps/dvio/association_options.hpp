// The association options of `dvio eval`, `dvio run`, `dvio matrix` and `dvio sweep`, declared in
// one place (issue 26 item 4) so that the four commands spell and check them alike, and handed on
// to the `dvio run` children of a matrix or a sweep; and the alignment options they share with
// `dvio deadreckon`.
#pragma once

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <string>
#include <vector>

#include "dvio/error.hpp"
#include "dvio/eval/alignment.hpp"
#include "dvio/eval/association.hpp"

namespace dvio::app {

struct AssociationCli {
  double t_max_diff = eval::AssociationOptions{}.max_dt;
  bool interpolate = false;
  std::string max_interpolation_gap = "auto";

  /// The options for dvio_eval; UsageError for a bad --max-interpolation-gap.
  eval::AssociationOptions options() const {
    eval::AssociationOptions a;
    a.max_dt = t_max_diff;
    a.interpolate = interpolate;
    a.max_interpolation_gap = eval::parseInterpolationGap(max_interpolation_gap);
    return a;
  }
  bool isDefault() const {
    const eval::AssociationOptions d;
    const eval::AssociationOptions a = options();
    return a.max_dt == d.max_dt && a.interpolate == d.interpolate && a.max_interpolation_gap == d.max_interpolation_gap;
  }
  /// The same options on a `dvio run` command line.
  std::vector<std::string> runArguments() const {
    std::vector<std::string> out = {"--t-max-diff", fmt::format("{}", t_max_diff), "--max-interpolation-gap",
                                    eval::interpolationGapText(options().max_interpolation_gap)};
    if (interpolate) out.push_back("--interpolate");
    return out;
  }
  /// One line naming the options (for a sweep run's key); "" when they are the defaults, so the
  /// keys of runs made before these options existed stay valid.
  std::string keyText() const {
    if (isDefault()) return "";
    return fmt::format("t_max_diff={} interpolate={} max_interpolation_gap={}\n", t_max_diff, interpolate ? 1 : 0,
                       eval::interpolationGapText(options().max_interpolation_gap));
  }
};

/// Declares --align and --align-window on `sub`: one wording, one check and one default (dvio_eval's)
/// for run, eval, matrix, sweep and deadreckon.
inline void addAlignmentOptions(CLI::App* sub, std::string& align, double& align_window) {
  sub->add_option("--align", align,
                  "alignment of the estimate to the ground truth: se3 (rotation + translation), sim3 (with scale), "
                  "posyaw (translation + yaw, the 4 unobservable DoF of a VIO), origin (the first pose onto the first "
                  "ground-truth pose), scale (scale only, for monocular runs) or none")
      ->check(CLI::IsMember(eval::alignModeNames()))
      ->capture_default_str();
  sub->add_option("--align-window", align_window,
                  "seconds from the first associated pose used to fit the alignment (0 = the whole run; the paper: 90)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
}

/// Declares --t-max-diff, --interpolate and --max-interpolation-gap on `sub` (the underscore
/// spellings reach them too: main.cpp reads every option name with dashes).
inline void addAssociationOptions(CLI::App* sub, AssociationCli& o) {
  sub->add_option("--t-max-diff", o.t_max_diff,
                  "largest timestamp difference of a nearest-neighbour pair of poses (s)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_flag("--interpolate", o.interpolate,
                "interpolate the ground truth at the estimate's stamps instead of taking the nearest pose (a ground "
                "truth sparser than the estimate is always scored at its own stamps, the estimate interpolated)");
  sub->add_option("--max-interpolation-gap", o.max_interpolation_gap,
                  "longest span between the two poses an interpolation uses (s); auto: 3 times the ground truth's "
                  "median period; 0: never interpolate (the nearest rule alone, as evo)")
      ->check(CLI::Validator(
          [](std::string& v) -> std::string {
            try {
              eval::parseInterpolationGap(v);
            } catch (const UsageError& e) {
              return e.what();
            }
            return "";
          },
          "auto|SECONDS"))
      ->capture_default_str();
}

}  // namespace dvio::app
