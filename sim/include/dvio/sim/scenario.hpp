// Scenario files (configs/scenarios/*.yaml): every figure of a simulated experiment — world,
// trajectory, sensors, noise, offsets, dropouts.  Keys are documented in docs/dataset.md; unknown
// keys and wrong types are InputErrors naming the file, line and key.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dvio/camera_model.hpp"
#include "dvio/dataset.hpp"
#include "dvio/sim/camera_sim.hpp"
#include "dvio/sim/ice_surface.hpp"
#include "dvio/sim/sensors.hpp"
#include "dvio/sim/trajectory.hpp"

namespace dvio::sim {

/// The ice as a physical description; converted to IceSurfaceParams with the environment.
struct IceParams {
  double draft = 0.27;  ///< m, depth of the mean ice underside below the water surface
  double undulation_amplitude = 0.25, undulation_wavelength = 12.0;  ///< m
  double roughness_amplitude = 0.03, roughness_wavelength = 0.6;     ///< m
  std::uint64_t seed = 7;  ///< world seed (fixed across run seeds: the site stays the same)
  std::vector<Hole> holes;
  // Texture (IceSurfaceParams has the meaning of each)
  double texel = 0.004;
  int texture_size = 2048;
  double bubble_density = 80.0, crack_density = 0.3, brightness_variation = 0.3, hole_albedo = 0.03;
};

struct CameraScenarioParams {
  std::string mode = "features";  ///< features | render | none
  CameraModel intrinsics;
  Extrinsic imu_T_cam;
  CameraSimParams sim;
  double time_offset = 0.0;      ///< t_d of the camera
  std::uint64_t world_seed = 3;  ///< landmarks and texture detail (fixed across run seeds)
  double landmark_margin = 6.0;  ///< m: landmarks cover the trajectory's x/y extent plus this
};

/// Closed interval [start, end] of sensor time during which a sensor gives no readings.
struct TimeWindow {
  double start = 0.0, end = 0.0;
  bool contains(double t) const { return t >= start && t <= end; }
};

struct Dropouts {
  std::vector<TimeWindow> imu, dvl, pressure, camera;
  static bool hit(const std::vector<TimeWindow>& w, double t) {
    for (const auto& x : w)
      if (x.contains(t)) return true;
    return false;
  }
};

struct ScenarioParams {
  std::string name = "icewater";
  std::string source;      ///< file the scenario came from
  std::uint64_t seed = 1;  ///< run seed: all sensor noise streams derive from it
  double duration = 0.0;   ///< s; 0: the whole trajectory, else the trajectory is cut there
  bool noise = true;       ///< false: every sensor noise, bias and random walk is zero
  EnvironmentParams environment;
  IceParams ice;
  PlanParams trajectory;
  PoseFileParams pose_file;       ///< used when pose_file.path is set (`dvio sim --trajectory`)
  double pose_file_ice_clearance = 1.5;  ///< m: ice mean above the pose file's mean height
  /// s: longest stretch of a pose file without ice in view or DVL lock (`dvio sim --trajectory` check)
  double pose_file_max_blind_time = 3.0;
  ImuSimParams imu;
  DvlSimParams dvl;
  PressureSimParams pressure;
  CameraScenarioParams camera;
  double groundtruth_rate = 100.0;  ///< Hz
  Dropouts dropouts;
};

/// Reads a scenario file and applies `overrides` ("key.path=value", YAML values, `~` removes the
/// key so its default applies) before validation, so an override is checked like the file.
ScenarioParams loadScenario(const std::string& path, const std::vector<std::string>& overrides = {});

/// A scenario name ("icewater") or path to its YAML file: a path to an existing file is taken as
/// is, a name is looked up as NAME.yaml in `dirs` in order.  UsageError listing the folders if not found.
std::string resolveScenario(const std::string& name_or_path, const std::vector<std::string>& dirs);

/// Sets every noise figure (sensor noise, random walk, initial biases, pixel and image noise) to 0.
void makeNoiseFree(ScenarioParams& p);

}  // namespace dvio::sim
