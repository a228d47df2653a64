// Whole-dataset generation: reproducible byte for byte for a seed, different noise for another
// seed, the sample grids and time offsets of meta.yaml, dropouts, lazily rendered frames and the
// `synthetic:` source's query keys.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include <fmt/format.h>

#include "dvio/camera_frame.hpp"
#include "dvio/runtime/dataset_io.hpp"
#include "dvio/sources/folder.hpp"
#include "dvio/sim/scenario.hpp"
#include "dvio/sim/simulator.hpp"
#include "dvio/sim/synthetic_scheme.hpp"
#include "sim_test_util.hpp"

namespace dvio::sim {
namespace {

namespace fs = std::filesystem;

ScenarioParams shortScenario(std::uint64_t seed, double duration, const std::string& camera = "features") {
  std::vector<std::string> o = {fmt::format("seed={}", seed), "camera.mode=" + camera};
  ScenarioParams sc = loadScenario(simtest::scenarioFile(), o);
  sc.duration = duration;
  return sc;
}

std::vector<std::string> scenarioDirs() { return {std::string(DVIO_SOURCE_DIR) + "/configs/scenarios"}; }

TEST(Simulator, SameSeedGivesByteIdenticalFiles) {
  const std::string a = simtest::freshDir("seed_a"), b = simtest::freshDir("seed_b");
  writeDatasetDirectory(Simulator(shortScenario(1, 10.0)).generate(), a);
  writeDatasetDirectory(Simulator(shortScenario(1, 10.0)).generate(), b);
  int files = 0;
  for (const auto& e : fs::directory_iterator(a)) {
    const std::string name = e.path().filename().string();
    ASSERT_TRUE(fs::exists(fs::path(b) / name)) << name;
    EXPECT_EQ(simtest::readBytes(e.path().string()), simtest::readBytes((fs::path(b) / name).string())) << name;
    ++files;
  }
  // meta, imu, dvl, dvl_beams, pressure, features, ground truth
  EXPECT_EQ(files, 7);
}

/// IMU noise of a dataset: measured minus the ideal reading of the true state.
std::vector<double> imuNoise(const Simulator& sim, const Dataset& ds) {
  std::vector<double> n;
  for (const ImuSample& m : ds.imu) {
    const ImuSample ideal = ImuSimulator::ideal(sim.trajectory().state(m.t), sim.environment().gravity);
    n.push_back(m.w.x() - ideal.w.x());
  }
  return n;
}

double correlation(const std::vector<double>& a, const std::vector<double>& b) {
  double ma = 0.0, mb = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    ma += a[i];
    mb += b[i];
  }
  ma /= a.size();
  mb /= b.size();
  double sab = 0.0, saa = 0.0, sbb = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

TEST(Simulator, DifferentSeedsGiveDifferentNoise) {
  const Simulator s1(shortScenario(1, 30.0, "none")), s2(shortScenario(2, 30.0, "none"));
  const Dataset d1 = s1.generate(), d2 = s2.generate();
  ASSERT_EQ(d1.imu.size(), d2.imu.size());
  // Same truth, different noise: the gyro x noise sequences are uncorrelated (|r| ~ 1/sqrt(3000)),
  // and the DVL velocities differ.
  const auto n1 = imuNoise(s1, d1), n2 = imuNoise(s2, d2);
  EXPECT_LT(std::abs(correlation(n1, n2)), 0.1);
  EXPECT_NE(d1.meta.extra.at("sim.gyro_bias0"), d2.meta.extra.at("sim.gyro_bias0"));
  const auto& v1 = d1.streams.at(mtype::kDvl);
  const auto& v2 = d2.streams.at(mtype::kDvl);
  ASSERT_EQ(v1.size(), v2.size());
  int differ = 0;
  for (size_t i = 0; i < v1.size(); ++i)
    differ += static_cast<const DvlVelocity&>(*v1[i]).v != static_cast<const DvlVelocity&>(*v2[i]).v ? 1 : 0;
  EXPECT_EQ(differ, static_cast<int>(v1.size()));
  // The same seed reproduces the same noise exactly.
  const Simulator s1b(shortScenario(1, 30.0, "none"));
  const auto n1b = imuNoise(s1b, s1b.generate());
  EXPECT_EQ(n1, n1b);
}

TEST(Simulator, SampleGridsRatesAndMeta) {
  const Simulator sim(shortScenario(1, 10.0));
  const Dataset ds = sim.generate();
  ASSERT_EQ(ds.imu.size(), 1001u);  // 100 Hz, both ends
  EXPECT_EQ(ds.imu[7].t, 0.07);
  EXPECT_EQ(ds.groundtruth.size(), 1001u);
  EXPECT_EQ(ds.streams.at(mtype::kDvl).size(), 41u);
  EXPECT_EQ(ds.streams.at(mtype::kDvlBeams).size(), 41u);
  EXPECT_EQ(ds.streams.at(mtype::kPressure).size(), 21u);
  EXPECT_EQ(ds.streams.at(mtype::kFeatures).size(), 151u);
  EXPECT_EQ(ds.streams.count(mtype::kCamera), 0u);
  // Ground truth starts at the origin with zero yaw (docs/conventions.md).
  EXPECT_LT(ds.groundtruth.front().p.norm(), 1e-12);
  // The figures of meta.yaml are those of the scenario.
  EXPECT_EQ(ds.meta.name, "icewater");
  EXPECT_EQ(ds.meta.imu_noise.gyro_noise, 8.0e-5);
  EXPECT_EQ(ds.meta.imu_noise.accel_walk, 2.9e-5);
  EXPECT_EQ(ds.meta.gravity, 9.80733);
  EXPECT_EQ(ds.meta.dvl.beam_angle_deg, 25.0);
  EXPECT_EQ(ds.meta.camera.width, 808);
  EXPECT_NEAR(std::acos(ds.meta.dvl.beam_dirs[2].z()), 25.0 * 3.14159265358979323846 / 180.0, 1e-12);
  EXPECT_EQ(ds.meta.extra.at("sim.seed"), "1");
  // Features come in normalized coordinates of a camera 1.5-2 m below the ice: plenty in view.
  const auto& f = static_cast<const FeatureFrame&>(*ds.streams.at(mtype::kFeatures).back());
  EXPECT_GT(f.observations.size(), 20u);
}

TEST(Simulator, DvlBeamsAreMostlyFromTheIceWithOutliersOverHoles) {
  // The first 3 min: rise under the deployment hole, then the first transect over drilled holes.
  ScenarioParams sc = shortScenario(1, 180.0, "none");
  makeNoiseFree(sc);
  const Simulator sim(sc);
  const Dataset ds = sim.generate();
  int outliers = 0, total = 0;
  const auto& beams = ds.streams.at(mtype::kDvlBeams);
  const auto dirs = ds.meta.dvl.beam_dirs;
  for (const auto& m : beams) {
    const auto& b = static_cast<const DvlBeamRanges&>(*m);
    const KinematicState s = sim.trajectory().state(b.t);
    const Vec3 o = s.p + s.q * ds.meta.imu_T_dvl.p;
    for (size_t i = 0; i < 4; ++i) {
      ASSERT_TRUE(b.hasReturn(static_cast<int>(i)));
      ++total;
      const Vec3 hit = o + b.range[i] * (s.q * (ds.meta.imu_T_dvl.q * dirs[i]));
      // A return lies on the ice underside, or (an outlier) up a hole: on the water surface in it,
      // or on its wall, above the underside and at most at the water level.
      const double ice_z = sim.world().ice.iceZ(hit.x(), hit.y());
      if (std::abs(hit.z() - ice_z) < 1e-6) continue;
      EXPECT_GT(hit.z(), ice_z);
      EXPECT_LE(hit.z(), sim.iceParams().water_level_z + 1e-6);
      ++outliers;
    }
  }
  EXPECT_GT(outliers, 0);
  EXPECT_LT(outliers, total / 10);
}

TEST(Simulator, DropoutWindowsRemoveReadings) {
  ScenarioParams sc = loadScenario(simtest::scenarioFile(),
                                   {"camera.mode=none", "dropouts.dvl=[[2.0, 3.0]]", "dropouts.pressure=[[1.0, 4.0]]"});
  sc.duration = 6.0;
  const Dataset ds = Simulator(sc).generate();
  for (const auto& m : ds.streams.at(mtype::kDvl)) EXPECT_FALSE(m->t >= 2.0 && m->t <= 3.0) << m->t;
  EXPECT_EQ(ds.streams.at(mtype::kDvl).size(), 25u - 5u);
  EXPECT_EQ(ds.streams.at(mtype::kPressure).size(), 13u - 7u);
  // The other readings are untouched: the same as without the dropout.
  ScenarioParams sc0 = loadScenario(simtest::scenarioFile(), {"camera.mode=none"});
  sc0.duration = 6.0;
  const Dataset d0 = Simulator(sc0).generate();
  const auto& a = static_cast<const DvlVelocity&>(*ds.streams.at(mtype::kDvl).back());
  const auto& b = static_cast<const DvlVelocity&>(*d0.streams.at(mtype::kDvl).back());
  EXPECT_EQ(a.t, b.t);
  EXPECT_EQ(a.v, b.v);
}

TEST(Simulator, RenderModeFramesAreRenderedLazilyAndDeterministically) {
  const Simulator sim(shortScenario(1, 0.2, "render"));
  const Dataset ds = sim.generate();
  const auto& cams = ds.streams.at(mtype::kCamera);
  ASSERT_EQ(cams.size(), 4u);  // 15 Hz over 0.2 s
  const auto& f = static_cast<const CameraFrame&>(*cams[2]);
  EXPECT_TRUE(f.path.empty());  // in process: no file
  const cv::Mat a = f.image(), b = f.image();
  ASSERT_EQ(a.rows, 620);
  ASSERT_EQ(a.cols, 808);
  EXPECT_EQ(a.type(), CV_8UC1);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  // With image paths (dvio sim --camera render) the frames are numbered files under images/.
  GenerateOptions o;
  o.image_paths = true;
  const Dataset dw = sim.generate(o);
  EXPECT_EQ(static_cast<const CameraFrame&>(*dw.streams.at(mtype::kCamera)[3]).path, "images/000003.png");
}

TEST(SyntheticSource, QueryKeysMapToScenarioSettings) {
  const Dataset ds = syntheticDataset(
      "icewater", {{"seed", "5"}, {"duration", "4"}, {"camera", "none"}, {"dvl_delay", "10"}, {"dvl.rate", "8"}},
      scenarioDirs());
  EXPECT_EQ(ds.meta.extra.at("sim.seed"), "5");
  EXPECT_EQ(ds.imu.back().t, 4.0);
  EXPECT_EQ(ds.streams.count(mtype::kFeatures), 0u);
  EXPECT_EQ(ds.meta.time_offset_dvl, -10.0);  // stamps lag 10 s: t_IMU = t_DVL - 10
  EXPECT_EQ(ds.meta.dvl_rate, 8.0);
  EXPECT_EQ(ds.streams.at(mtype::kDvl).front()->t, 10.0);
  simtest::expectInputError([&] { syntheticDataset("icewater", {{"sede", "1"}}, scenarioDirs()); },
                            {"synthetic:icewater", "unknown query key 'sede'"});
  simtest::expectInputError([&] { syntheticDataset("icewater", {{"dvl.rat", "3"}}, scenarioDirs()); },
                            {"synthetic:icewater", "unknown key 'dvl.rat'", "--set dvl.rat=3"});
  simtest::expectInputError([&] { syntheticDataset("nowhere", {}, scenarioDirs()); },
                            {"synthetic:nowhere", "no scenario named 'nowhere'"});
}

TEST(SyntheticSource, OpenDatasetUsesTheRegisteredScheme) {
  // The simulator library's own registration, with its default search path (the source tree's
  // configs/scenarios among it): what the dvio binary and the end-to-end tests call.
  registerSyntheticScheme();
  const Dataset ds = openDataset("synthetic:icewater?seed=3&duration=2&camera=none");
  EXPECT_EQ(ds.source, "synthetic:icewater?seed=3&duration=2&camera=none");
  EXPECT_TRUE(ds.directory.empty());
  EXPECT_EQ(ds.imu.size(), 201u);
}

TEST(SyntheticSource, ScenarioSearchPathPutsTheEnvironmentFirst) {
  ::setenv("DVIO_SCENARIO_PATH", "/first:/second", 1);
  const std::vector<std::string> dirs = scenarioSearchPath();
  ::unsetenv("DVIO_SCENARIO_PATH");
  ASSERT_GE(dirs.size(), 3u);
  EXPECT_EQ(dirs[0], "/first");
  EXPECT_EQ(dirs[1], "/second");
  EXPECT_EQ(dirs.back(), std::string(DVIO_SOURCE_DIR) + "/configs/scenarios");
}

}  // namespace
}  // namespace dvio::sim
