// `dvio sim --trajectory` input checks (issue 13 item 7): surfacing, through-the-ice, camera and
// DVL facing away from the ice, each named at the first time it happens.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "dvio/runtime/trajectory_io.hpp"
#include "dvio/sim/scenario.hpp"
#include "dvio/sim/simulator.hpp"
#include "dvio/sim/trajectory_check.hpp"
#include "sim_test_util.hpp"

namespace dvio::sim {
namespace {

/// A 20 Hz pose file of the IMU: level (or rolled by `roll`), moving along x at 0.3 m/s, with z(t).
template <class Z>
std::string writePath(const std::string& name, double duration, double roll, Z z) {
  std::vector<StampedPose> poses;
  for (int k = 0; k <= static_cast<int>(duration * 20.0); ++k) {
    const double t = 0.05 * k;
    StampedPose p;
    p.t = 500.0 + t;  // file time, to check that messages give it too
    p.p = Vec3(0.3 * t, 0.0, z(t));
    p.q = Quat(rotationFromRpy(roll, 0.0, 0.0));
    poses.push_back(p);
  }
  // A folder per file: ctest runs these tests in parallel, and freshDir empties the folder.
  const std::string f = simtest::freshDir("trajectory_check_" + name) + "/" + name;
  writeTum(f, poses);
  return f;
}

Simulator simulatorFor(const std::string& file, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> o = {"pose_file.path=" + file};
  o.insert(o.end(), extra.begin(), extra.end());
  return Simulator(loadScenario(simtest::scenarioFile(), o));
}

TEST(TrajectoryCheck, LevelPathUnderTheIceIsFine) {
  const Simulator s = simulatorFor(writePath("level.tum", 30.0, 0.0, [](double) { return 0.0; }));
  const auto problems = checkTrajectory(s);
  for (const auto& p : problems) ADD_FAILURE() << p.message;
}

TEST(TrajectoryCheck, ClimbThroughTheIceIsNamedAtItsFirstTime) {
  // 10 s level, then up 8 m at 0.5 m/s, then level: the mean height is ~4.3 m, the ice ~1.5 m
  // above that, so the path reaches the ice during the climb.
  const auto z = [](double t) { return t < 10.0 ? 0.0 : std::min(8.0, 0.5 * (t - 10.0)); };
  const Simulator s = simulatorFor(writePath("climb.tum", 40.0, 0.0, z));
  const auto problems = checkTrajectory(s);
  // The DVL and camera go blind on the way up (the DVL within its minimum range): reported too,
  // earlier, in time order.
  const TrajectoryProblem* found = nullptr;
  for (const auto& q : problems)
    if (q.message.find("above the ice underside") != std::string::npos) found = &q;
  ASSERT_NE(found, nullptr);
  const TrajectoryProblem& p = *found;
  for (size_t i = 1; i < problems.size(); ++i) EXPECT_LE(problems[i - 1].t, problems[i].t);
  // The first pose above the ice: where z(t) crosses the ice height at that x (independent check
  // with the world's own ice model, to the checker's 0.05 s step).
  const IceSurface& ice = s.world().ice;
  double t_cross = -1.0;
  for (double t = 0.0; t < s.endTime(); t += 0.001) {
    const Vec3 pos = s.trajectory().state(t).p;
    if (!ice.inHole(pos.x(), pos.y()) && pos.z() > ice.iceZ(pos.x(), pos.y())) {
      t_cross = t;
      break;
    }
  }
  ASSERT_GT(t_cross, 10.0);
  EXPECT_NEAR(p.t, t_cross, 0.06);
  EXPECT_NE(p.message.find(fmt::format("(file time {:.3f})", 500.0 + p.t)), std::string::npos) << p.message;
}

TEST(TrajectoryCheck, AboveTheWaterSurfaceInAHole) {
  // Straight up out of the deployment hole at the origin of the icewater scenario's world (the
  // pose file starts at the G origin): in the hole there is no ice, only the water surface.
  const auto z = [](double t) { return t < 5.0 ? 0.0 : 0.5 * (t - 5.0); };
  std::vector<StampedPose> poses;
  for (int k = 0; k <= 600; ++k) {
    StampedPose p;
    p.t = 0.05 * k;
    p.p = Vec3(0.0, 0.0, z(p.t));
    poses.push_back(p);
  }
  const std::string f = simtest::freshDir("trajectory_check_hole") + "/up.tum";
  writeTum(f, poses);
  const Simulator s = simulatorFor(f);  // the scenario's 1 m x 1 m deployment hole is at the origin
  ASSERT_TRUE(s.world().ice.inHole(0.0, 0.0));
  const auto problems = checkTrajectory(s);
  ASSERT_FALSE(problems.empty());
  bool surfaced = false;
  for (const auto& p : problems) {
    if (p.message.find("above the water surface") == std::string::npos) continue;
    surfaced = true;
    // z(t) = 0.5 (t - 5) crosses the water level at t = 5 + 2 z_w (the path starts at z = 0).
    const double z_w = s.iceParams().water_level_z;
    EXPECT_NEAR(p.t, 5.0 + 2.0 * z_w, 0.06) << p.message;
  }
  EXPECT_TRUE(surfaced);
}

TEST(TrajectoryCheck, UpsideDownSensorsSeeNoIce) {
  // IMU z down (an FRD/NED body frame): the upward camera and DVL face the sea floor.
  const Simulator s = simulatorFor(writePath("flipped.tum", 20.0, M_PI, [](double) { return 0.0; }));
  const auto problems = checkTrajectory(s);
  ASSERT_EQ(problems.size(), 2u);
  bool camera = false, dvl = false;
  for (const auto& p : problems) {
    EXPECT_NEAR(p.t, 0.0, 1e-9) << p.message;
    camera = camera || p.message.find("camera sees no ice") != std::string::npos;
    dvl = dvl || p.message.find("DVL gets no return") != std::string::npos;
  }
  EXPECT_TRUE(camera);
  EXPECT_TRUE(dvl);
  // Without a camera only the DVL is checked.
  const Simulator n = simulatorFor(writePath("flipped.tum", 20.0, M_PI, [](double) { return 0.0; }),
                                   {"camera.mode=none"});
  const auto pn = checkTrajectory(n);
  ASSERT_EQ(pn.size(), 1u);
  EXPECT_NE(pn[0].message.find("DVL"), std::string::npos);
}

TEST(TrajectoryCheck, ShortBlindStretchIsTolerated) {
  // Level, then rolled upside down for 2 s in the middle: shorter than max_blind_time (3 s) passes,
  // a 1.5 s limit does not and names the start of the stretch.
  std::vector<StampedPose> poses;
  for (int k = 0; k <= 600; ++k) {
    StampedPose p;
    p.t = 0.05 * k;
    p.p = Vec3(0.3 * p.t, 0.0, 0.0);
    const double roll = (p.t > 12.0 && p.t < 14.0) ? M_PI : 0.0;
    p.q = Quat(rotationFromRpy(roll, 0.0, 0.0));
    poses.push_back(p);
  }
  const std::string f = simtest::freshDir("trajectory_check_blink") + "/blink.tum";
  writeTum(f, poses);
  const Simulator s = simulatorFor(f, {"pose_file.knot_spacing=0.05"});
  EXPECT_TRUE(checkTrajectory(s).empty());
  TrajectoryCheckOptions o;
  o.max_blind_time = 1.5;
  const auto problems = checkTrajectory(s, o);
  ASSERT_FALSE(problems.empty());
  for (const auto& p : problems) {
    EXPECT_GT(p.t, 11.5) << p.message;
    EXPECT_LT(p.t, 12.6) << p.message;
  }
}

TEST(TrajectoryCheck, RecordedHandHeldTrajectory) {
  // The TUM VI corridor (../shared/data/trajectories/README.md): its IMU frame has z up, the path
  // spans 1.4 m in height, so under ice placed 1.5 m above its mean it is usable as it is.  The
  // same path with the body frame rolled by 90 degrees (sensors looking sideways) is not: at most
  // two of the DVL's four beams point up.
  const std::string f = std::string(DVIO_SOURCE_DIR) + "/../shared/data/trajectories/tum_corridor1_512_16_okvis.txt";
  if (!std::filesystem::exists(f)) GTEST_SKIP() << "pose file not available: " << f;
  {
    const Simulator s = simulatorFor(f, {"camera.mode=none"});
    for (const auto& p : checkTrajectory(s)) ADD_FAILURE() << p.message;
  }
  std::vector<StampedPose> poses = readTum(f);
  const Quat roll(rotationFromRpy(M_PI / 2.0, 0.0, 0.0));
  for (auto& p : poses) p.q = p.q * roll;
  const std::string g = simtest::freshDir("trajectory_check_corridor") + "/sideways.tum";
  writeTum(g, poses);
  const Simulator s = simulatorFor(g, {"camera.mode=none"});
  const auto problems = checkTrajectory(s);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].message.find("DVL gets no return"), std::string::npos) << problems[0].message;
  EXPECT_LT(problems[0].t, 1.0) << problems[0].message;
}

}  // namespace
}  // namespace dvio::sim
