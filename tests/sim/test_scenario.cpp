// Scenario files: every figure read from the YAML, overrides validated like the file, and bad input
// rejected with the file, line and key.
#include <gtest/gtest.h>

#include "dvio/sim/scenario.hpp"
#include "dvio/sim/simulator.hpp"
#include "sim_test_util.hpp"

namespace dvio::sim {
namespace {

std::string writeScenario(const std::string& name, const std::string& text) {
  const std::string path = simtest::freshDir("scenario_" + name) + "/" + name + ".yaml";
  simtest::writeText(path, text);
  return path;
}

TEST(Scenario, IcewaterFileIsReadCompletely) {
  const ScenarioParams p = loadScenario(simtest::scenarioFile());
  EXPECT_EQ(p.name, "icewater");
  EXPECT_EQ(p.environment.depth_at_start, 4.0);
  EXPECT_EQ(p.imu.rate, 100.0);
  EXPECT_EQ(p.imu.noise.gyro_noise, 8.0e-5);
  EXPECT_EQ(p.imu.noise.gyro_walk, 5.3e-6);
  EXPECT_EQ(p.imu.noise.accel_noise, 4.2e-4);
  EXPECT_EQ(p.imu.noise.accel_walk, 2.9e-5);
  EXPECT_EQ(p.dvl.rate, 4.0);
  EXPECT_EQ(p.dvl.beam_angle_deg, 25.0);
  EXPECT_EQ(p.pressure.rate, 2.0);
  EXPECT_EQ(p.camera.sim.rate, 15.0);
  EXPECT_EQ(p.camera.intrinsics.width, 808);
  EXPECT_EQ(p.camera.intrinsics.height, 620);
  EXPECT_EQ(p.trajectory.speed, 0.4);
  ASSERT_GE(p.ice.holes.size(), 2u);
  EXPECT_FALSE(p.ice.holes[0].round);  // the 1 m x 1 m deployment hole
  EXPECT_EQ(p.ice.holes[0].half_x, 0.5);
  EXPECT_TRUE(p.ice.holes[1].round);
  EXPECT_TRUE(p.noise);
  // rpy_deg of imu_T_dvl: a 45° yaw.
  EXPECT_NEAR(yawOf(p.dvl.imu_T_dvl.R()), 3.14159265358979323846 / 4.0, 1e-12);
}

TEST(Scenario, OverridesAreAppliedAndValidated) {
  const ScenarioParams p = loadScenario(simtest::scenarioFile(),
                                        {"dvl.velocity_sigma=0.1", "trajectory.plan.0.hover=20", "seed=42",
                                         "dropouts.camera=[[10, 12], [20, 21]]", "ice.holes=~"});
  EXPECT_EQ(p.dvl.velocity_sigma, 0.1);
  EXPECT_EQ(p.trajectory.plan[0].value, 20.0);
  EXPECT_EQ(p.seed, 42u);
  ASSERT_EQ(p.dropouts.camera.size(), 2u);
  EXPECT_EQ(p.dropouts.camera[1].start, 20.0);
  EXPECT_TRUE(p.ice.holes.empty());  // '~' removed the key: its default (no holes)
  simtest::expectInputError([] { loadScenario(simtest::scenarioFile(), {"trajectory.speed=fast"}); },
                            {"--set trajectory.speed=fast", "'trajectory.speed'", "number"});
  simtest::expectInputError([] { loadScenario(simtest::scenarioFile(), {"imu.rat=3"}); },
                            {"--set imu.rat=3", "unknown key 'imu.rat'"});
  EXPECT_THROW(loadScenario(simtest::scenarioFile(), {"noequals"}), UsageError);
  EXPECT_THROW(loadScenario(simtest::scenarioFile(), {"trajectory.plan.99.hover=1"}), UsageError);
}

TEST(Scenario, NoiseFalseZeroesEveryNoiseFigure) {
  const ScenarioParams p = loadScenario(simtest::scenarioFile(), {"noise=false"});
  EXPECT_FALSE(p.noise);
  EXPECT_EQ(p.imu.noise.gyro_noise, 0.0);
  EXPECT_EQ(p.imu.noise.accel_walk, 0.0);
  EXPECT_EQ(p.imu.gyro_bias_sigma, 0.0);
  EXPECT_EQ(p.dvl.velocity_sigma, 0.0);
  EXPECT_EQ(p.dvl.range_sigma, 0.0);
  EXPECT_EQ(p.pressure.sigma, 0.0);
  EXPECT_EQ(p.camera.sim.pixel_noise, 0.0);
}

TEST(Scenario, UnknownKeyNamesFileLineAndKey) {
  const std::string f = writeScenario("unknown", "name: x\ntrajectory:\n  speed: 0.3\n  sped: 0.4\n  plan:\n    - hover: 1\n");
  simtest::expectInputError([&] { loadScenario(f); }, {f + ":4:", "unknown key 'trajectory.sped'"});
  const std::string g = writeScenario("top", "name: x\ncolour: red\n");
  simtest::expectInputError([&] { loadScenario(g); }, {g + ":2:", "unknown key 'colour'"});
}

TEST(Scenario, AnOverrideNamesWhatItWroteOnly) {
  // What an override wrote is named by it; what it removed (`~`) leaves its section the file's.
  const std::string f =
      writeScenario("override_loc", "trajectory:\n  plan:\n    - hover: 1\ndvl:\n  rate: -4\n  imu_T_dvl: {p: [0, 0, 0]}\n");
  simtest::expectInputError([&] { loadScenario(f, {"dvl.imu_T_dvl=~"}); }, {f + ":5:", "'dvl.rate'", "positive"});
  simtest::expectInputError([&] { loadScenario(f, {"dvl.scale=0"}); }, {f + ":5:", "'dvl.rate'"});
  simtest::expectInputError([&] { loadScenario(f, {"dvl.rate=2", "dvl.scale=0"}); }, {"--set dvl.scale=0", "'dvl.scale'"});
}

TEST(Scenario, WrongTypesAndValuesNameFileLineAndKey) {
  const std::string f = writeScenario("type", "trajectory:\n  plan:\n    - hover: 1\nimu:\n  rate: fast\n");
  simtest::expectInputError([&] { loadScenario(f); }, {f + ":5:", "'imu.rate'", "number", "fast"});
  const std::string g = writeScenario("neg", "trajectory:\n  plan:\n    - hover: 1\ndvl:\n  rate: -4\n");
  simtest::expectInputError([&] { loadScenario(g); }, {g + ":5:", "'dvl.rate'", "positive"});
  const std::string h = writeScenario("maneuver", "trajectory:\n  plan:\n    - hover: 1\n    - jump: 3\n");
  simtest::expectInputError([&] { loadScenario(h); }, {h + ":4:", "unknown maneuver 'jump'"});
  const std::string i = writeScenario("list", "trajectory:\n  plan:\n    - hover: 1\ncamera:\n  intrinsics:\n    distortion: [1, 2]\n");
  simtest::expectInputError([&] { loadScenario(i); }, {i + ":6:", "'camera.intrinsics.distortion'", "4 numbers"});
  const std::string j = writeScenario("mode", "trajectory:\n  plan:\n    - hover: 1\ncamera:\n  mode: video\n");
  simtest::expectInputError([&] { loadScenario(j); }, {j + ":5:", "'camera.mode'", "video"});
  const std::string k = writeScenario("window", "trajectory:\n  plan:\n    - hover: 1\ndropouts:\n  dvl: [[5, 2]]\n");
  simtest::expectInputError([&] { loadScenario(k); }, {k + ":5:", "'dropouts.dvl'"});
  const std::string y = writeScenario("yaml", "trajectory: [\n");
  simtest::expectInputError([&] { loadScenario(y); }, {y + ":", "not valid YAML"});
  simtest::expectInputError([] { loadScenario("/nonexistent/s.yaml"); }, {"/nonexistent/s.yaml", "cannot open"});
}

TEST(Scenario, ResolveByNameOrPath) {
  const std::vector<std::string> dirs = {"/nonexistent", std::string(DVIO_SOURCE_DIR) + "/configs/scenarios"};
  EXPECT_EQ(resolveScenario("icewater", dirs), dirs[1] + "/icewater.yaml");
  EXPECT_EQ(resolveScenario(simtest::scenarioFile(), {}), simtest::scenarioFile());
  EXPECT_THROW(resolveScenario("nosuch", dirs), UsageError);
  EXPECT_THROW(resolveScenario("/tmp/nosuch.yaml", dirs), UsageError);
}

TEST(Scenario, CameraModelKeyReachesTheSimulatedCameraAndMeta) {
  EXPECT_EQ(loadScenario(simtest::scenarioFile(), {}).camera.intrinsics.model, DistortionModel::Radtan);
  ScenarioParams p = loadScenario(simtest::scenarioFile(), {"camera.model=pinhole-equidistant", "camera.mode=none"});
  EXPECT_EQ(p.camera.intrinsics.model, DistortionModel::Equidistant);
  p.duration = 5.0;
  const Simulator s(p);
  EXPECT_EQ(s.meta().camera.model, DistortionModel::Equidistant);
  EXPECT_EQ(s.world().camera.camera().model, DistortionModel::Equidistant);
  simtest::expectInputError([] { loadScenario(simtest::scenarioFile(), {"camera.model=fisheye"}); },
                            {"camera.model", "pinhole-equidistant", "fisheye"});
}

}  // namespace
}  // namespace dvio::sim
