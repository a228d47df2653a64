// Issue 13 items 2 and 3: a sensor-agnostic meta.yaml (only the calibration of sensors with data
// is required; a missing one for a present sensor is an error naming file and line), and the IMU
// noise from the data (meta.yaml's figures unless the config sets imu:, each printed with its
// source).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "dvio/error.hpp"
#include "dvio/runtime/config.hpp"
#include "dvio/runtime/estimator.hpp"
#include "dvio/sources/folder.hpp"
#include "dvio/sources/sources.hpp"

namespace fs = std::filesystem;
using namespace dvio;

namespace {

class SensorSetup : public ::testing::Test {
 protected:
  void SetUp() override {
    sources::registerRecordingSources();  // Estimator::open(folder) opens it through the registry
    dir_ = fs::temp_directory_path() / ("dvio_sensor_setup_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    setenv("DVIO_PLUGIN_PATH", DVIO_TEST_BUILD_DIR "/test_plugins", 1);
  }
  void TearDown() override {
    fs::remove_all(dir_);
    unsetenv("DVIO_PLUGIN_PATH");
  }
  void write(const std::string& name, const std::string& text) { std::ofstream(dir_ / name) << text; }
  /// 5 s of a still IMU at 100 Hz.
  void writeImu() {
    std::ofstream f(dir_ / "imu.csv");
    f << "t,wx,wy,wz,ax,ay,az\n";
    for (int i = 0; i <= 500; ++i) f << i * 0.01 << ",0,0,0,0,0,9.80733\n";
  }
  std::string dir() const { return dir_.string(); }
  fs::path dir_;
};

const char* kImuOnlyMeta =
    "name: imu and camera rig\n"
    "rates: { imu: 100, camera: 20 }\n"
    "noise:\n"
    "  gyro_noise: 1.7e-4\n"
    "  accel_noise: 2.0e-3\n"
    "  gyro_walk: 1.9e-5\n"
    "  accel_walk: 3.0e-3\n";

TEST_F(SensorSetup, AMetaWithoutDvlAndPressureReads) {
  write("meta.yaml", kImuOnlyMeta);
  writeImu();
  const Dataset ds = readDatasetDirectory(dir());
  EXPECT_EQ(ds.imu.size(), 501u);
  EXPECT_EQ(ds.meta.imu_noise.gyro_noise, 1.7e-4);
  EXPECT_EQ(ds.meta.given.at("noise.gyro_noise"), (dir_ / "meta.yaml").string() + ":4");
  EXPECT_EQ(ds.meta.given.count("extrinsics.imu_T_dvl"), 0u);
}

TEST_F(SensorSetup, APresentSensorStillNeedsItsCalibration) {
  write("meta.yaml", std::string(kImuOnlyMeta) + "extrinsics:\n  imu_T_cam: {p: [0, 0, 0], q: [0, 0, 0, 1]}\n");
  writeImu();
  write("dvl.csv", "t,vx,vy,vz,valid\n0.5,0,0,0,1\n");
  try {
    readDatasetDirectory(dir());
    ADD_FAILURE() << "a DVL without imu_T_dvl was accepted";
  } catch (const InputError& e) {
    // The section is located at its key, `extrinsics:` on line 8 (the strict YAML reader's rule).
    EXPECT_EQ(std::string(e.what()), (dir_ / "meta.yaml").string() +
                                         ":8: required key 'extrinsics.imu_T_dvl' is missing (the dataset has DVL "
                                         "velocities).");
  }
  // A camera needs its intrinsics too; the file has no camera section: the message names the file.
  fs::remove(dir_ / "dvl.csv");
  write("camera.csv", "t,file\n0.5,img.png\n");
  try {
    readDatasetDirectory(dir());
    ADD_FAILURE() << "a camera without intrinsics was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              (dir_ / "meta.yaml").string() + ": required key 'camera.width' is missing (the dataset has camera images).");
  }
  // Pressure is located through the DVL frame: both extrinsics.
  fs::remove(dir_ / "camera.csv");
  write("pressure.csv", "t,pressure\n0.5,101325\n");
  EXPECT_THROW(readDatasetDirectory(dir()), InputError);
  // An empty stream (header only) is no sensor data.
  write("pressure.csv", "t,pressure\n");
  EXPECT_NO_THROW(readDatasetDirectory(dir()));
}

RunConfig testConfig(const std::string& extra) {
  const ConfigNode root = parseConfigText(
      "init: { type: testinit, after: 1.0 }\nplugins: { a: { type: testsensor, stream: dvl } }\n" + extra +
          "\nmissing_streams: idle\n", "setup.yaml");
  return interpretRunConfig(root, "setup.yaml");
}

TEST_F(SensorSetup, TheImuNoiseIsTheMetasUnlessTheConfigSetsIt) {
  write("meta.yaml", kImuOnlyMeta);
  writeImu();
  auto setupOf = [&](const std::string& extra) {
    StderrLogger log(LogLevel::Off);
    Estimator est(testConfig(extra), log);
    est.open(dir());
    const RunSummary s = est.run();
    EXPECT_EQ(est.meta().imu_noise.accel_noise, extra.empty() ? 2.0e-3 : 5.0e-4);  // what plugins see
    return s.setup;
  };
  const std::string meta = (dir_ / "meta.yaml").string();
  const auto from_meta = setupOf("");
  ASSERT_GE(from_meta.size(), 4u);
  EXPECT_EQ(from_meta[0], "imu.gyro_noise = 0.00017 rad/s/sqrt(Hz) (dataset " + meta + ":4)");
  EXPECT_EQ(from_meta[1], "imu.accel_noise = 0.002 m/s^2/sqrt(Hz) (dataset " + meta + ":5)");
  const auto from_config = setupOf("imu: { accel_noise: 5.0e-4 }\n");
  EXPECT_EQ(from_config[0], "imu.gyro_noise = 0.00017 rad/s/sqrt(Hz) (dataset " + meta + ":4)");
  EXPECT_EQ(from_config[1], "imu.accel_noise = 0.0005 m/s^2/sqrt(Hz) (config setup.yaml:3)");
}

TEST_F(SensorSetup, TheImuRangeIsTheMetasUnlessTheConfigSetsIt) {
  // meta.yaml limits: (the IMU's data sheet) sets the full scale beyond which samples are rejected.
  write("meta.yaml", std::string(kImuOnlyMeta) + "limits:\n  gyro_range: 5.0\n");
  {
    // 5 s of a still IMU at 100 Hz with one row (data row 3) at 6 rad/s: beyond this IMU's
    // 5 rad/s, within the default 34.9 rad/s.
    std::ofstream f(dir_ / "imu.csv");
    f << "t,wx,wy,wz,ax,ay,az\n";
    for (int i = 0; i <= 500; ++i) f << i * 0.01 << (i == 2 ? ",6.0" : ",0") << ",0,0,0,0,9.80733\n";
  }
  auto runWith = [&](const std::string& extra) {
    StderrLogger log(LogLevel::Off);
    Estimator est(testConfig(extra), log);
    est.open(dir());
    return est.run();
  };
  const std::string meta = (dir_ / "meta.yaml").string();
  const RunSummary s = runWith("");
  EXPECT_EQ(s.report.at("imu.rejected"), 1.0);
  EXPECT_NE(std::find(s.setup.begin(), s.setup.end(), "imu.gyro_range = 5 rad/s per axis (dataset " + meta + ":9)"),
            s.setup.end());
  const RunSummary c = runWith("imu: { gyro_range: 10.0 }\n");
  EXPECT_EQ(c.report.at("imu.rejected"), 0.0);
  EXPECT_NE(std::find(c.setup.begin(), c.setup.end(), "imu.gyro_range = 10 rad/s per axis (config setup.yaml:3)"),
            c.setup.end());
  EXPECT_NE(std::find(c.setup.begin(), c.setup.end(),
                      "imu.accel_range = 156.9 m/s^2 per axis (built-in default, a typical MEMS unit's full scale)"),
            c.setup.end());
}

TEST(SensorSetupShipped, TheCaseConfigsDoNotOverrideTheImuNoise) {
  for (const auto& e : fs::directory_iterator(std::string(DVIO_SOURCE_DIR) + "/configs")) {
    if (e.path().extension() != ".yaml" || e.path().filename().string().rfind("case", 0) != 0) continue;
    const RunConfig cfg = loadRunConfig(e.path().string(), {});
    EXPECT_TRUE(cfg.imu_given.empty()) << e.path() << " sets imu: " << cfg.imu_given.begin()->first;
  }
}

}  // namespace
