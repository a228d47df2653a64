#include "dvio/sim/trajectory_check.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <random>

namespace dvio::sim {

namespace {

/// "t = 12.3 s" and, for a pose file, the file's own stamp of that moment.
std::string when(const Trajectory& traj, double t) {
  if (const auto* pf = dynamic_cast<const PoseFileTrajectory*>(&traj))
    return fmt::format("t = {:.2f} s (file time {:.3f})", t, t + pf->timeShift());
  return fmt::format("t = {:.2f} s", t);
}

/// Unit rays in C of a grid over the image (through the lens model), for the "sees ice" test.
std::vector<Vec3> gridRays(const CameraModel& cam) {
  std::vector<Vec3> rays;
  constexpr int kN = 7;
  const double r_fold = cam.foldRadius();
  for (int i = 0; i < kN; ++i) {
    for (int j = 0; j < kN; ++j) {
      const Eigen::Vector2d px((cam.width - 1) * (i + 0.5) / kN, (cam.height - 1) * (j + 0.5) / kN);
      Eigen::Vector2d n;
      if (cam.undistort(px, n, r_fold)) rays.push_back(Vec3(n.x(), n.y(), 1.0).normalized());
    }
  }
  return rays;
}

/// Longest-gap tracker: the first stretch of `false` samples longer than max_gap.
struct GapTracker {
  explicit GapTracker(double max_gap) : max_gap(max_gap) {}
  double max_gap;
  bool in_gap = false;        ///< a gap is open
  double start = 0.0;         ///< start of the current gap (when in_gap)
  bool has_found = false;     ///< a gap longer than max_gap was seen
  double found = 0.0;         ///< start of the first such gap (when has_found)
  double found_length = 0.0;
  /// Samples in time order; `last` closes a gap still open at the end.
  void sample(double t, bool ok, bool last) {
    if (has_found) return;
    if (!ok && !in_gap) {
      in_gap = true;
      start = t;
    }
    if (in_gap && (ok || last)) {
      const double len = t - start;
      if (len > max_gap) {
        has_found = true;
        found = start;
        found_length = len;
      }
      in_gap = false;
    }
  }
};

}  // namespace

std::vector<TrajectoryProblem> checkTrajectory(const Simulator& s, const TrajectoryCheckOptions& o) {
  std::vector<TrajectoryProblem> out;
  const Trajectory& traj = s.trajectory();
  const World& world = s.world();
  const IceSurface& ice = world.ice;
  const ScenarioParams& p = s.params();
  const double water_z = s.iceParams().water_level_z;
  const double te = s.endTime();
  const double step = std::max(1e-3, o.step);

  // ---- surfacing: the IMU origin above the water surface, or inside / above the ice
  for (double t = 0.0;; t += step) {
    const double tt = std::min(t, te);
    const Vec3 pos = traj.state(tt).p;
    if (pos.z() > water_z) {
      out.push_back({tt, fmt::format("at {} the pose is above the water surface (z = {:.2f} m, surface at "
                                     "{:.2f} m in the simulated world).",
                                     when(traj, tt), pos.z(), water_z)});
      break;
    }
    if (!ice.inHole(pos.x(), pos.y())) {
      const double iz = ice.iceZ(pos.x(), pos.y());
      if (pos.z() > iz) {
        out.push_back({tt, fmt::format("at {} the pose is above the ice underside (z = {:.2f} m, ice at {:.2f} m "
                                       "there): the path goes through the ice.",
                                       when(traj, tt), pos.z(), iz)});
        break;
      }
    }
    if (tt >= te) break;
  }

  // ---- the camera sees ice
  if (p.camera.mode != "none") {
    const std::vector<Vec3> rays = gridRays(p.camera.intrinsics);
    const double max_range = p.camera.sim.max_range;
    GapTracker gap{o.max_blind_time};
    const double dt = 1.0 / p.camera.sim.rate;
    for (long k = 0;; ++k) {
      const double t = std::min(static_cast<double>(k) * dt, te);
      const KinematicState st = traj.state(t);
      Mat3 R_CtoG;
      Vec3 p_C;
      world.camera.cameraPose(st.q, st.p, R_CtoG, p_C);
      bool sees = false;
      for (const Vec3& r : rays) {
        const Vec3 dir = R_CtoG * r;
        if (!(dir.z() > 0.0)) continue;
        const std::optional<RayHit> hit = ice.cast(p_C, dir, max_range);
        if (hit && !hit->hole && hit->range <= max_range) {
          sees = true;
          break;
        }
      }
      gap.sample(t, sees, t >= te);
      if (gap.has_found || t >= te) break;
    }
    if (gap.has_found)
      out.push_back({gap.found, fmt::format("from {} the camera sees no ice within its max_range of {} m for "
                                             "{:.1f} s (more than {} s): the path leaves the water or the optical axis "
                                             "(+z of imu_T_cam) does not point up at the ice (docs/dataset.md §4.2).",
                                             when(traj, gap.found), max_range, gap.found_length,
                                             o.max_blind_time)});
  }

  // ---- the DVL gets a return (>= 3 beams, as the DVL simulator decides)
  {
    const DvlSimulator dvl(p.dvl, iceRayCaster(ice));
    std::mt19937_64 rng(1);  // noise is irrelevant to the lock
    GapTracker gap{o.max_blind_time};
    const double dt = 1.0 / p.dvl.rate;
    for (long k = 0;; ++k) {
      const double t = std::min(static_cast<double>(k) * dt, te);
      const bool lock = dvl.measure(traj.state(t), rng).valid;
      gap.sample(t, lock, t >= te);
      if (gap.has_found || t >= te) break;
    }
    if (gap.has_found)
      out.push_back({gap.found, fmt::format("from {} the DVL gets no return from the ice (fewer than 3 of 4 beams "
                                             "within [{}, {}] m) for {:.1f} s (more than {} s): the path leaves the "
                                             "water or the boresight (+z of imu_T_dvl) does not point up at the ice "
                                             "(docs/dataset.md §4.2).",
                                             when(traj, gap.found), p.dvl.min_range, p.dvl.max_range, gap.found_length,
                                             o.max_blind_time)});
  }
  std::sort(out.begin(), out.end(), [](const TrajectoryProblem& a, const TrajectoryProblem& b) { return a.t < b.t; });
  return out;
}

}  // namespace dvio::sim
