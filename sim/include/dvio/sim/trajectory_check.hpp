// Sanity checks of a trajectory driven through the under-ice world (`dvio sim --trajectory`): a
// recorded path that leaves the water, or along which the upward sensors face away from the ice,
// gives a dataset with no DVL return and no feature, which is useless and says nothing about it.
//
// Checked along the trajectory (the vehicle pose is the IMU pose in G, z up):
//  - the IMU origin must stay below the water surface, and below the ice underside except in a hole;
//  - the camera must see ice (some ray of a grid over the image, through the lens model, reaches
//    the ice within the camera's max_range) with no gap longer than `max_blind_time`;
//  - the DVL must get a bottom (ice) lock (>= 3 beams returning, as DvlSimulator::measure) with no
//    gap longer than `max_blind_time`.
// Each kind of problem is reported once, at the first time it happens.
#pragma once

#include <string>
#include <vector>

#include "dvio/sim/simulator.hpp"

namespace dvio::sim {

struct TrajectoryProblem {
  double t = 0.0;       ///< simulation time (s from the start of the trajectory)
  std::string message;  ///< one sentence, naming the time (and the file's own time for a pose file)
};

struct TrajectoryCheckOptions {
  double max_blind_time = 3.0;  ///< s: longest tolerated stretch without ice in view or DVL lock
  double step = 0.05;           ///< s between checked poses (the surfacing check)
};

/// The first problem of each kind along s.trajectory() up to s.endTime(), in time order (empty
/// when the trajectory is usable).  The camera check is skipped when the camera mode is "none".
std::vector<TrajectoryProblem> checkTrajectory(const Simulator& s, const TrajectoryCheckOptions& o = {});

}  // namespace dvio::sim
