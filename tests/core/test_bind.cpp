// The two-phase plugin life cycle (issue 25 item 2): configure() registers what a plugin owns,
// bind() — after every plugin is configured, before the first measurement — resolves what it uses
// from the others.  A calibration no plugin registers, or one registered with another type, is an
// InputError at start (exit 1) naming the plugin that asks, the one that owns it (or is expected
// to), and the sensor frame; the plugins' order in the config does not matter.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "dvio/error.hpp"
#include "dvio/runtime/estimator.hpp"

using namespace dvio;

namespace {
Dataset staticDataset() {
  Dataset ds;
  ds.source = "test:static";
  for (int i = 0; i <= 300; ++i) {
    ImuSample s;
    s.t = i * 0.01;
    s.a = Vec3(0, 0, 9.80733);
    ds.imu.push_back(s);
  }
  return ds;
}

RunConfig config(const std::string& plugins) {
  ConfigNode root = parseConfigText("init: { type: testinit, after: 1.0 }\nplugins:\n" + plugins, "bind.yaml");
  return interpretRunConfig(root, "bind.yaml");
}

/// The error message of opening a run with these plugins ("" when it opens).
std::string openError(const std::string& plugins, bool* input_error = nullptr) {
  StderrLogger log(LogLevel::Off);
  try {
    Estimator est(config(plugins), log);
    est.open(staticDataset());
  } catch (const InputError& e) {
    if (input_error) *input_error = true;
    return e.what();
  } catch (const std::exception& e) {
    if (input_error) *input_error = false;
    return e.what();
  }
  return "";
}

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

class Bind : public ::testing::Test {
 protected:
  void SetUp() override { setenv("DVIO_PLUGIN_PATH", DVIO_TEST_BUILD_DIR "/test_plugins", 1); }
  void TearDown() override { unsetenv("DVIO_PLUGIN_PATH"); }
};
}  // namespace

TEST_F(Bind, AMissingRequiredCalibrationFailsAtStartNamingBothPluginsAndTheFrame) {
  bool input = false;
  const std::string e = openError("  asker: { type: testcalib, bind: required, frame: sonar, expected_owner: sonar_cal }\n",
                                  &input);
  EXPECT_TRUE(input) << e;
  EXPECT_TRUE(has(e, "plugin 'asker' needs the extrinsic rotation of sensor frame 'sonar'")) << e;
  EXPECT_TRUE(has(e, "'sonar_cal'")) << e;
}

TEST_F(Bind, ACalibrationOfAnotherTypeFailsAtStartNamingBothPlugins) {
  // Whichever comes first in the config: bind() runs after every configure().
  for (const std::string& plugins :
       {std::string("  owner: { type: testcalib, register_as: vec3 }\n  asker: { type: testcalib, bind: optional }\n"),
        std::string("  asker: { type: testcalib, bind: optional }\n  owner: { type: testcalib, register_as: vec3 }\n")}) {
    SCOPED_TRACE(plugins);
    bool input = false;
    const std::string e = openError(plugins, &input);
    EXPECT_TRUE(input) << e;
    EXPECT_TRUE(has(e, "plugin 'asker' uses the extrinsic rotation of sensor frame 'dvl' as a RotationVar")) << e;
    EXPECT_TRUE(has(e, "plugin 'owner' registers it as a Vec3Var")) << e;
  }
}

TEST_F(Bind, ARegisteredCalibrationOfTheRightTypeBindsWhateverTheOrder) {
  // The control of the two tests above: the same plugins, agreeing, run; the asker reads the
  // owner's variable, even when it comes first in the config.
  StderrLogger log(LogLevel::Off);
  Estimator est(config("  asker: { type: testcalib, bind: required }\n  owner: { type: testcalib, register_as: rotation }\n"),
                log);
  est.open(staticDataset());
  const RunSummary s = est.run();
  ASSERT_TRUE(s.ok) << s.failure;
  EXPECT_EQ(s.report.at("asker.bound"), 1.0);
  EXPECT_EQ(s.report.at("asker.estimated"), 1.0);
  EXPECT_EQ(s.report.at("asker.owner_is_named"), 1.0);
  EXPECT_EQ(s.report.at("owner.estimated"), 0.0);  // it bound nothing
}

TEST_F(Bind, AnOptionalCalibrationNoOneRegistersIsTheFixedValue) {
  StderrLogger log(LogLevel::Off);
  Estimator est(config("  asker: { type: testcalib, bind: optional }\n"), log);
  est.open(staticDataset());
  const RunSummary s = est.run();
  ASSERT_TRUE(s.ok) << s.failure;
  EXPECT_EQ(s.report.at("asker.bound"), 1.0);
  EXPECT_EQ(s.report.at("asker.estimated"), 0.0);
}
