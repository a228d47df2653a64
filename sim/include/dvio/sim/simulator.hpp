// The synthetic under-ice experiment (PRODUCT.md §6): a scenario's trajectory driven through the
// ice world by the IMU, DVL, pressure and camera simulators, producing a Dataset in memory (the
// `synthetic:` source of `dvio run`) or on disk (`dvio sim`, via writeDatasetDirectory).
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>
#include <memory>

#include "dvio/dataset.hpp"
#include "dvio/sim/camera_sim.hpp"
#include "dvio/sim/ice_surface.hpp"
#include "dvio/sim/scenario.hpp"
#include "dvio/sim/sensors.hpp"
#include "dvio/sim/trajectory.hpp"

namespace dvio::sim {

struct GenerateOptions {
  /// Render mode: CameraFrame::path is "images/NNNNNN.png" (to write the frames with
  /// writeDatasetDirectory) instead of "" (in-process frames).  The image is always rendered
  /// lazily by CameraFrame::image().
  bool image_paths = false;
  /// Called with the fraction done (0..1), now and then.
  std::function<void(double)> progress;
};

/// Surface and camera simulator together: the camera keeps a reference to the surface, and lazy
/// render-mode frames keep the whole world alive through a shared_ptr.
struct World {
  World(const IceSurfaceParams& ice, const CameraScenarioParams& cam);
  IceSurface ice;
  CameraSimulator camera;
};

class Simulator {
 public:
  /// Builds the trajectory (the plan, or the pose file when params.pose_file.path is set), the
  /// ice (depth of the water surface and ice from the environment; for a pose file the ice mean is
  /// placed pose_file_ice_clearance above the trajectory's mean height) and the sensors.
  explicit Simulator(ScenarioParams params);
  /// Same, with a trajectory supplied by the caller (tests).
  Simulator(ScenarioParams params, TrajectoryPtr trajectory);

  const ScenarioParams& params() const { return p_; }
  const Trajectory& trajectory() const { return *traj_; }
  TrajectoryPtr trajectoryPtr() const { return traj_; }
  const World& world() const { return *world_; }
  const IceSurfaceParams& iceParams() const { return ice_params_; }
  /// Environment as simulated (depth_at_start adjusted for a pose file).
  const EnvironmentParams& environment() const { return env_; }
  /// Last simulated time: the trajectory's end, or `duration` when that is shorter.
  double endTime() const;

  /// meta.yaml of the dataset: rates, extrinsics, intrinsics, beams, environment, noise figures,
  /// time offsets; simulator facts (seed, initial biases, ...) under `extra` as "sim.*".
  DatasetMeta meta() const;

  Dataset generate(const GenerateOptions& options = {}) const;

 private:
  void init();
  ScenarioParams p_;
  TrajectoryPtr traj_;
  EnvironmentParams env_;
  IceSurfaceParams ice_params_;
  std::shared_ptr<const World> world_;
};

/// The in-process source `synthetic:WHAT?key=value&...` (docs/dataset.md).  WHAT is a scenario
/// name (looked up in `scenario_dirs`, default icewater) or file.  Query keys: seed, duration,
/// camera (features|render|none), noise (0|1), trajectory (TUM file), dvl_delay (s the DVL stamps
/// lag their time of validity: dvl.time_offset = -dvl_delay), or any dotted scenario key
/// (`dvl.velocity_sigma=0.1`).  Bad input of any kind is an InputError naming the URI.
Dataset syntheticDataset(const std::string& what, const std::map<std::string, std::string>& query,
                         const std::vector<std::string>& scenario_dirs);

/// Total path length of the trajectory between t0 and t1 (sum of |Δp| at 100 Hz).
double pathLength(const Trajectory& traj, double t0, double t1);

}  // namespace dvio::sim
