#include "dvio/sim/simulator.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstdlib>

#include "dvio/camera_frame.hpp"
#include "dvio/error.hpp"
#include "dvio/runtime/trajectory_io.hpp"

namespace dvio::sim {

namespace {

/// Sample indices k with stamp k / rate whose true time k / rate + t_d lies in [0, t_end].
struct StampRange {
  long first = 0, last = -1;
};
StampRange stampRange(double rate, double t_offset, double t_end) {
  StampRange r;
  r.first = static_cast<long>(std::ceil((0.0 - t_offset) * rate - 1e-9));
  r.last = static_cast<long>(std::floor((t_end - t_offset) * rate + 1e-9));
  return r;
}

std::string vec3String(const Vec3& v) { return fmt::format("{} {} {}", v.x(), v.y(), v.z()); }

}  // namespace

World::World(const IceSurfaceParams& ice_params, const CameraScenarioParams& cam)
    : ice(ice_params), camera(ice, cam.intrinsics, cam.imu_T_cam, cam.sim, cam.world_seed) {}

Simulator::Simulator(ScenarioParams params) : p_(std::move(params)) { init(); }

Simulator::Simulator(ScenarioParams params, TrajectoryPtr trajectory) : p_(std::move(params)), traj_(std::move(trajectory)) {
  init();
}

void Simulator::init() {
  env_ = p_.environment;
  if (!traj_) {
    if (!p_.pose_file.path.empty()) {
      const auto traj = std::make_shared<PoseFileTrajectory>(readTum(p_.pose_file.path), p_.pose_file.knot_spacing,
                                                             p_.pose_file.path);
      // A pose file is not under water: put the ice mean `clearance` above the path's mean height
      // and the water surface `draft` above the ice, so depth and DVL returns are plausible.
      env_.depth_at_start = traj->meanZ() + p_.pose_file_ice_clearance + p_.ice.draft;
      traj_ = traj;
    } else {
      traj_ = std::make_shared<PlannedTrajectory>(p_.trajectory);
    }
  }
  ice_params_.mean_z = env_.depth_at_start - p_.ice.draft;
  ice_params_.water_level_z = env_.depth_at_start;
  ice_params_.undulation_amplitude = p_.ice.undulation_amplitude;
  ice_params_.undulation_wavelength = p_.ice.undulation_wavelength;
  ice_params_.roughness_amplitude = p_.ice.roughness_amplitude;
  ice_params_.roughness_wavelength = p_.ice.roughness_wavelength;
  ice_params_.holes = p_.ice.holes;
  ice_params_.seed = p_.ice.seed;
  ice_params_.texel = p_.ice.texel;
  // The texture is only ever sampled by the renderer: without rendering a minimal tile saves its
  // construction (seconds for 2048^2); the geometry, holes and landmarks do not depend on it.
  ice_params_.texture_size = p_.camera.mode == "render" ? p_.ice.texture_size : 16;
  ice_params_.bubble_density = p_.ice.bubble_density;
  ice_params_.crack_density = p_.ice.crack_density;
  ice_params_.brightness_variation = p_.ice.brightness_variation;
  ice_params_.hole_albedo = p_.ice.hole_albedo;

  // Landmarks cover the part of the ice the camera can see: the trajectory's x/y extent plus a margin.
  CameraScenarioParams cam = p_.camera;
  double x0 = 0.0, x1 = 0.0, y0 = 0.0, y1 = 0.0;
  const double te = endTime();
  for (double t = 0.0;; t += 1.0) {
    const Vec3 p = traj_->state(std::min(t, te)).p;
    x0 = std::min(x0, p.x());
    x1 = std::max(x1, p.x());
    y0 = std::min(y0, p.y());
    y1 = std::max(y1, p.y());
    if (t >= te) break;
  }
  cam.sim.landmark_x_min = x0 - cam.landmark_margin;
  cam.sim.landmark_x_max = x1 + cam.landmark_margin;
  cam.sim.landmark_y_min = y0 - cam.landmark_margin;
  cam.sim.landmark_y_max = y1 + cam.landmark_margin;
  world_ = std::make_shared<const World>(ice_params_, cam);
}

double Simulator::endTime() const {
  const double te = traj_->endTime();
  return p_.duration > 0.0 ? std::min(te, p_.duration) : te;
}

DatasetMeta Simulator::meta() const {
  DatasetMeta m;
  m.name = p_.name;
  m.imu_rate = p_.imu.rate;
  m.dvl_rate = p_.dvl.rate;
  m.pressure_rate = p_.pressure.rate;
  m.camera_rate = p_.camera.sim.rate;
  m.imu_T_dvl = p_.dvl.imu_T_dvl;
  m.imu_T_cam = p_.camera.imu_T_cam;
  m.dvl_T_pressure = p_.pressure.dvl_T_pressure;
  m.camera = p_.camera.intrinsics;
  m.dvl.beam_dirs = DvlSimulator::janusBeams(p_.dvl.beam_angle_deg, p_.dvl.beam_azimuth_deg);
  m.dvl.beam_angle_deg = p_.dvl.beam_angle_deg;
  m.water_density = env_.water_density;
  m.gravity = env_.gravity;
  m.atmosphere_pa = env_.atmosphere;
  m.imu_noise = p_.imu.noise;
  m.dvl_velocity_sigma = p_.dvl.velocity_sigma;
  m.dvl_range_sigma = p_.dvl.range_sigma;
  m.pressure_sigma = p_.pressure.sigma;
  m.pixel_sigma = p_.camera.sim.pixel_noise;
  m.time_offset_dvl = p_.dvl.time_offset;
  m.time_offset_camera = p_.camera.time_offset;
  m.time_offset_pressure = p_.pressure.time_offset;

  // The initial biases are the first draws of the IMU stream (as in generate()).
  std::mt19937_64 rng(streamSeed(p_.seed, "imu"));
  const ImuSimulator imu(p_.imu, env_.gravity, rng);
  const DvlSimulator dvl(p_.dvl, nullptr);
  auto& x = m.extra;
  x["sim.scenario"] = p_.name;
  x["sim.seed"] = fmt::format("{}", p_.seed);
  x["sim.duration"] = fmt::format("{}", endTime());
  x["sim.noise"] = p_.noise ? "true" : "false";
  x["sim.camera_mode"] = p_.camera.mode;
  x["sim.trajectory"] = p_.pose_file.path.empty() ? std::string("plan") : p_.pose_file.path;
  x["sim.depth_at_start"] = fmt::format("{}", env_.depth_at_start);
  x["sim.ice_mean_z"] = fmt::format("{}", ice_params_.mean_z);
  x["sim.water_level_z"] = fmt::format("{}", ice_params_.water_level_z);
  x["sim.dvl_beam_sigma"] = fmt::format("{}", dvl.beamSigma());
  x["sim.dvl_scale"] = fmt::format("{}", p_.dvl.scale);
  x["sim.gyro_bias0"] = vec3String(imu.initialGyroBias());
  x["sim.accel_bias0"] = vec3String(imu.initialAccelBias());
  return m;
}

Dataset Simulator::generate(const GenerateOptions& o) const {
  Dataset ds;
  ds.source = p_.source;
  ds.meta = meta();
  const double te = endTime();
  const Trajectory& traj = *traj_;
  const bool features = p_.camera.mode == "features", render = p_.camera.mode == "render";
  // Progress: five stages of roughly comparable cost.
  const double n_stages = (features || render) ? 4.0 : 3.0;
  auto progress = [&](double stage, double t) {
    if (o.progress) o.progress(std::min(1.0, (stage + (te > 0.0 ? t / te : 1.0)) / n_stages));
  };

  // ---- IMU and ground truth (IMU pose in G)
  {
    std::mt19937_64 rng(streamSeed(p_.seed, "imu"));
    ImuSimulator imu(p_.imu, env_.gravity, rng);
    const long n = static_cast<long>(std::floor(te * p_.imu.rate + 1e-9));
    ds.imu.reserve(static_cast<size_t>(n + 1));
    const bool gt_with_imu = std::abs(p_.groundtruth_rate - p_.imu.rate) < 1e-12;
    if (gt_with_imu) ds.groundtruth.reserve(static_cast<size_t>(n + 1));
    for (long k = 0; k <= n; ++k) {
      const double t = static_cast<double>(k) / p_.imu.rate;
      const KinematicState s = traj.state(t);
      const ImuSample m = imu.measure(s, rng);  // the bias walks on through a dropout
      if (!Dropouts::hit(p_.dropouts.imu, t)) ds.imu.push_back(m);
      if (gt_with_imu) ds.groundtruth.push_back({t, s.p, s.q});
      if ((k & 4095) == 0) progress(0.0, t);
    }
    if (!gt_with_imu) {
      const long ng = static_cast<long>(std::floor(te * p_.groundtruth_rate + 1e-9));
      for (long k = 0; k <= ng; ++k) ds.groundtruth.push_back(traj.pose(static_cast<double>(k) / p_.groundtruth_rate));
    }
  }

  // ---- DVL: velocity (dvl.csv) and beam ranges (dvl_beams.csv), stamped t_DVL = t_true - t_d
  {
    std::mt19937_64 rng(streamSeed(p_.seed, "dvl"));
    const DvlSimulator dvl(p_.dvl, iceRayCaster(world_->ice));
    auto& vel = ds.streams[mtype::kDvl];
    auto& beams = ds.streams[mtype::kDvlBeams];
    const StampRange r = stampRange(p_.dvl.rate, p_.dvl.time_offset, te);
    for (long k = r.first; k <= r.last; ++k) {
      const double ts = static_cast<double>(k) / p_.dvl.rate;
      const DvlPing ping = dvl.measure(traj.state(ts + p_.dvl.time_offset), rng);
      if (Dropouts::hit(p_.dropouts.dvl, ts)) continue;
      vel.push_back(std::make_shared<DvlVelocity>(ts, ping.v, ping.valid));
      beams.push_back(std::make_shared<DvlBeamRanges>(ts, ping.range));
      if ((k & 63) == 0) progress(1.0, ts + p_.dvl.time_offset);
    }
  }

  // ---- pressure (absolute Pa)
  {
    std::mt19937_64 rng(streamSeed(p_.seed, "pressure"));
    const PressureSimulator pr(p_.pressure, env_, p_.dvl.imu_T_dvl);
    auto& out = ds.streams[mtype::kPressure];
    const StampRange r = stampRange(p_.pressure.rate, p_.pressure.time_offset, te);
    for (long k = r.first; k <= r.last; ++k) {
      const double ts = static_cast<double>(k) / p_.pressure.rate;
      const double pa = pr.measure(traj.state(ts + p_.pressure.time_offset), rng);
      if (Dropouts::hit(p_.dropouts.pressure, ts)) continue;
      out.push_back(std::make_shared<PressureReading>(ts, pa));
    }
    progress(2.0, te);
  }

  // ---- camera: feature observations, or lazily rendered frames
  if (features || render) {
    std::mt19937_64 rng(streamSeed(p_.seed, "camera"));
    const std::uint64_t frame_seed0 = streamSeed(p_.seed, "camera_frames");
    auto& out = ds.streams[features ? mtype::kFeatures : mtype::kCamera];
    const double rate = p_.camera.sim.rate, td = p_.camera.time_offset;
    const StampRange r = stampRange(rate, td, te);
    out.reserve(static_cast<size_t>(std::max(0L, r.last - r.first + 1)));
    long index = 0;
    for (long k = r.first; k <= r.last; ++k) {
      const double ts = static_cast<double>(k) / rate;
      const double tt = ts + td;
      const KinematicState s = traj.state(tt);
      if (features) {
        std::vector<FeatureObservation> obs = world_->camera.observe(s.q, s.p, rng);
        if (Dropouts::hit(p_.dropouts.camera, ts)) continue;
        out.push_back(std::make_shared<FeatureFrame>(ts, std::move(obs)));
      } else {
        if (Dropouts::hit(p_.dropouts.camera, ts)) continue;
        const std::uint64_t fseed = frame_seed0 + static_cast<std::uint64_t>(k - r.first);
        const bool blur = p_.camera.sim.blur_samples > 0 && p_.camera.sim.exposure > 0.0;
        const StampedPose end_pose = blur ? traj.pose(tt + p_.camera.sim.exposure) : StampedPose{};
        std::shared_ptr<const World> world = world_;
        const Quat q = s.q;
        const Vec3 p = s.p;
        auto loader = [world, q, p, fseed, blur, end_pose]() {
          return world->camera.render(q, p, fseed, blur ? &end_pose : nullptr);
        };
        const std::string path = o.image_paths ? fmt::format("images/{:06d}.png", index) : std::string();
        out.push_back(std::make_shared<CameraFrame>(ts, path, std::move(loader)));
        ++index;
      }
      if ((k & 63) == 0) progress(3.0, tt);
    }
  }
  if (o.progress) o.progress(1.0);
  return ds;
}

Dataset syntheticDataset(const std::string& what, const std::map<std::string, std::string>& query,
                         const std::vector<std::string>& scenario_dirs) {
  const std::string uri = "synthetic:" + what;
  std::vector<std::string> overrides;
  for (const auto& [k, v] : query) {
    if (k == "seed") {
      overrides.push_back("seed=" + v);
    } else if (k == "duration") {
      overrides.push_back("duration=" + v);
    } else if (k == "camera") {
      overrides.push_back("camera.mode=" + v);
    } else if (k == "noise") {
      overrides.push_back("noise=" + v);
    } else if (k == "trajectory") {
      overrides.push_back("pose_file.path=" + v);
    } else if (k == "dvl_delay") {
      // A DVL whose stamps lag the time of validity by D: t_DVL = t_true + D, so with
      // t_IMU = t_DVL + t_d (docs/conventions.md) the offset is t_d = -D.
      char* end = nullptr;
      const double d = std::strtod(v.c_str(), &end);
      if (v.empty() || *end != '\0' || !std::isfinite(d))
        throw InputError(fmt::format("dataset '{}': query key 'dvl_delay' should be a number of seconds but is '{}'.",
                                     uri, v));
      overrides.push_back(fmt::format("dvl.time_offset={}", -d));
    } else if (k.find('.') != std::string::npos) {
      overrides.push_back(k + "=" + v);
    } else {
      throw InputError(fmt::format(
          "dataset '{}': unknown query key '{}' (known: seed, duration, camera, noise, trajectory, dvl_delay, or a "
          "dotted scenario key such as dvl.velocity_sigma).",
          uri, k));
    }
  }
  try {
    const std::string path = resolveScenario(what.empty() ? "icewater" : what, scenario_dirs);
    ScenarioParams params = loadScenario(path, overrides);
    params.source = uri;
    const Simulator sim(std::move(params));
    return sim.generate();
  } catch (const UsageError& e) {
    // Inside a URI a bad override or scenario name is bad input, not command-line misuse.
    throw InputError(fmt::format("dataset '{}': {}", uri, e.what()));
  } catch (const InputError& e) {
    throw InputError(fmt::format("dataset '{}': {}", uri, e.what()));
  }
}

double pathLength(const Trajectory& traj, double t0, double t1) {
  const double h = 0.01;
  double len = 0.0;
  Vec3 prev = traj.state(t0).p;
  for (double t = t0 + h; t <= t1 + 1e-12; t += h) {
    const Vec3 p = traj.state(t).p;
    len += (p - prev).norm();
    prev = p;
  }
  return len;
}

}  // namespace dvio::sim
