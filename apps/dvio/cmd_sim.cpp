// `dvio sim`: writes a synthetic dataset directory (PRODUCT.md §3, §5, §6).  The in-process
// `synthetic:` source that `dvio run` uses when no --data is given is the simulator library's
// (dvio/sim/synthetic_scheme.hpp).
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "commands.hpp"
#include "dvio/error.hpp"
#include "dvio/runtime/dataset_io.hpp"
#include "dvio/sources/folder.hpp"
#include "dvio/sim/scenario.hpp"
#include "dvio/sim/simulator.hpp"
#include "dvio/sim/synthetic_scheme.hpp"
#include "dvio/sim/trajectory_check.hpp"

namespace dvio::app {

namespace {

namespace fs = std::filesystem;

struct SimOptions {
  std::string scenario = "icewater", trajectory, out, camera;
  std::vector<std::string> sets;
  std::uint64_t seed = 1;
  double duration = 0.0;
  int jobs = 1;
  int png_compression = 3;
  bool force = false;
};

}  // namespace

Command addSimCommand(CLI::App& app, GlobalOptions& g) {
  auto o = std::make_shared<SimOptions>();
  CLI::App* sub = app.add_subcommand("sim", "Write a synthetic under-ice dataset directory (docs/dataset.md)");
  sub->add_option("--scenario", o->scenario,
                  "Scenario name (configs/scenarios/NAME.yaml) or path to a scenario YAML file")
      ->capture_default_str();
  sub->add_option("--trajectory", o->trajectory,
                  "Drive the sensors along this TUM pose file (t x y z qx qy qz qw) instead of the scenario's plan");
  CLI::Option* seed = sub->add_option("--seed", o->seed, "Run seed (all sensor noise); default: the scenario's");
  CLI::Option* dur =
      sub->add_option("--duration", o->duration, "Cut the scenario after this many seconds (default: all of it)")
          ->check(CLI::PositiveNumber);
  sub->add_option("--camera", o->camera, "Camera output: render (PNG images) or features (features.csv)")
      ->check(CLI::IsMember({"render", "features", "none"}));
  sub->add_option("--out", o->out, "Output dataset folder (created; existing files are overwritten)")->required();
  sub->add_option("--set", o->sets,
                  "Override a scenario key: key.path=value (repeatable), e.g. --set dvl.time_offset=-10");
  sub->add_option("--jobs,-j", o->jobs, "Threads rendering images (render mode)")->check(CLI::Range(1, 256));
  sub->add_option("--png-compression", o->png_compression,
                  "zlib level of the PNG images, 0 (stored: twice the size, ~10x faster to decode) to 9")
      ->check(CLI::Range(0, 9));
  sub->add_flag("--force", o->force,
                "With --trajectory: write the dataset even when the path leaves the water or its camera or DVL "
                "cannot see the ice (a warning instead of an error)");
  return {sub, [o, &g, seed, dur]() -> int {
    // Explicit options win over --set, which wins over the file.
    std::vector<std::string> overrides = o->sets;
    if (seed->count() > 0) overrides.push_back(fmt::format("seed={}", o->seed));
    if (dur->count() > 0) overrides.push_back(fmt::format("duration={}", o->duration));
    if (!o->camera.empty()) overrides.push_back("camera.mode=" + o->camera);
    if (!o->trajectory.empty()) {
      if (!fs::is_regular_file(o->trajectory))
        throw UsageError(fmt::format("--trajectory {}: no such file.", o->trajectory));
      overrides.push_back("pose_file.path=" + o->trajectory);
    }
    const std::string path = sim::resolveScenario(o->scenario, sim::scenarioSearchPath());
    sim::Simulator s(sim::loadScenario(path, overrides));
    const bool render = s.params().camera.mode == "render";
    if (!s.params().pose_file.path.empty()) {
      // A recorded path must stay under the ice with the upward sensors facing it (docs/dataset.md,
      // "Trajectory files"); otherwise the dataset has no DVL return and no feature to track.
      sim::TrajectoryCheckOptions co;
      co.max_blind_time = s.params().pose_file_max_blind_time;
      const std::vector<sim::TrajectoryProblem> problems = sim::checkTrajectory(s, co);
      const std::string file = s.params().pose_file.path;
      for (const auto& pr : problems)
        std::cerr << "dvio: " << (o->force ? "warning: " : "") << file << ": " << pr.message << "\n";
      if (!problems.empty() && !o->force)
        throw InputError(fmt::format("{}: the trajectory is not usable under the ice ({} problem{} above, the first at "
                                     "t = {:.2f} s); nothing written (--force writes the dataset anyway).",
                                     file, problems.size(), problems.size() > 1 ? "s" : "", problems[0].t));
    }

    const bool show = showProgress(g);
    auto bar = [show](const char* what) {
      return [show, what](double f) {
        if (!show) return;
        std::fprintf(stderr, "\r  %s: %3.0f%%", what, 100.0 * f);
        if (f >= 1.0) std::fprintf(stderr, "\n");
        std::fflush(stderr);
      };
    };
    sim::GenerateOptions go;
    go.image_paths = render;
    go.progress = bar("simulating");
    const Dataset ds = s.generate(go);

    DatasetWriteOptions wo;
    wo.write_images = render;
    wo.jobs = o->jobs;
    wo.png_compression = o->png_compression;
    wo.progress = bar("rendering images");
    writeDatasetDirectory(ds, o->out, wo);

    if (!g.quiet) {
      auto count = [&ds](const std::string& type) {
        auto it = ds.streams.find(type);
        return it == ds.streams.end() ? size_t{0} : it->second.size();
      };
      size_t valid = 0;
      if (auto it = ds.streams.find(mtype::kDvl); it != ds.streams.end())
        for (const auto& m : it->second) valid += static_cast<const DvlVelocity&>(*m).valid ? 1 : 0;
      const double te = s.endTime();
      std::cout << fmt::format(
          "wrote {}: scenario '{}' seed {}, {:.1f} s, {:.1f} m; imu {}, dvl {} ({} valid), pressure {}, {} {}\n", o->out,
          s.params().name, s.params().seed, te, sim::pathLength(s.trajectory(), 0.0, te), ds.imu.size(),
          count(mtype::kDvl), valid, count(mtype::kPressure),
          render ? count(mtype::kCamera) : count(mtype::kFeatures), render ? "images" : "feature frames");
    }
    return 0;
  }};
}

}  // namespace dvio::app
