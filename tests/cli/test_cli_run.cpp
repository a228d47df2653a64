// `dvio run` / `dvio plugins` as a user meets them: exit codes (0 ok, 1 failed run or rejected
// input, 2 usage) and one-sentence errors naming file, line and key.  Runs the built binary.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "cli_test_fixture.hpp"

namespace fs = std::filesystem;

namespace {
using Result = dvio::test::CliResult;
class Cli : public dvio::test::CliTest {};
}  // namespace

TEST_F(Cli, UsageErrorsExitWith2) {
  EXPECT_EQ(run("").code, 2);
  EXPECT_EQ(run("run").code, 2);
  EXPECT_EQ(run("frobnicate").code, 2);
  const std::string c = write("ok.yaml", "init: { type: dvl_imu_init }\nplugins: { dvl_velocity: {} }\n");
  const Result r = run("run " + c + " --set nonsense");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("expected key.path=value"), std::string::npos) << r.err;
  EXPECT_EQ(run("run --help").code, 0);
}

TEST_F(Cli, ExitCodeFollowsTheErrorType) {
  // Issue 24: one mistake written in the config file (rejected input, 1) and given with --set
  // (a usage error, 2), a run that works (0).  Only the exit codes are checked, so the test does
  // not depend on any message's wording.
  const std::string data = " --data 'synthetic:icewater?seed=1&duration=12&camera=none' -q --no-eval --out ";
  const std::string ok = write("ok.yaml", "init: { type: dvl_imu_init }\nplugins: { dvl_velocity: {}, pressure: {} }\n");
  EXPECT_EQ(run("run " + ok + data + path("ok.tum")).code, 0);
  const std::vector<std::pair<std::string, std::string>> mistakes = {
      {"output: { rate: 1e308 }", "output.rate=1e308"},                                     // kernel range
      {"plugins: { dvl_velocity: { max_speed: -1 } }", "plugins.dvl_velocity.max_speed=-1"},  // plugin range
      {"filter: { gravty: 9.8 }", "filter.gravty=9.8"},                                      // unknown key
  };
  int k = 0;
  for (const auto& [text, set] : mistakes) {
    SCOPED_TRACE(set);
    const std::string f = write("m" + std::to_string(k) + ".yaml", "include: " + ok + "\n" + text + "\n");
    EXPECT_EQ(run("run " + f + data + path("f" + std::to_string(k) + ".tum")).code, 1);
    EXPECT_EQ(run("run " + ok + data + path("s" + std::to_string(k) + ".tum") + " --set " + set).code, 2);
    ++k;
  }
  // A run that cannot write its output fails (1); a bad option is a usage error (2).
  EXPECT_EQ(run("run " + ok + data + "/dev/full").code, 1);
  EXPECT_EQ(run("run " + ok + data + path("o.tum") + " --no-such-option").code, 2);
}

TEST_F(Cli, MissingConfigAndBadKeysExitWith1NamingFileAndLine) {
  Result r = run("run " + (dir_ / "nothere.yaml").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("nothere.yaml: config file not found."), std::string::npos) << r.err;

  const std::string c = write("bad.yaml", "init: { type: dvl_imu_init }\nplugins:\n  dvl_velocity:\n    sigmaa: [1, 1, 1]\n");
  r = run("run " + c + " --data 'synthetic:icewater?seed=1&duration=20&camera=features'");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("bad.yaml:4: unknown key 'plugins.dvl_velocity.sigmaa' (did you mean 'sigma'?)"),
            std::string::npos)
      << r.err;
  // One sentence on one line.
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

TEST_F(Cli, BadPluginValueExitsWith1NamingFileLineAndKey) {
  const std::string data = " --data 'synthetic:icewater?seed=1&duration=20&camera=features'";
  // From a file: the file, the line the key is written on, the key, what is allowed.
  const std::string c = write("bad_value.yaml",
                              "init: { type: dvl_imu_init }\nplugins:\n  dvl_velocity:\n    max_speed: -1\n");
  Result r = run("run " + c + data);
  EXPECT_EQ(r.code, 1) << r.err;
  const std::string file = fs::weakly_canonical(c).string();
  EXPECT_NE(r.err.find("dvio: " + file + ":4: key 'plugins.dvl_velocity.max_speed' is -1 but must lie in [0.01, 100] m/s."),
            std::string::npos)
      << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;

  // From --set: the override and the key; a usage error (docs/reliability.md).
  const std::string ok = write("ok.yaml", "init: { type: dvl_imu_init }\nplugins: { dvl_velocity: {}, pressure: {} }\n");
  r = run("run " + ok + data + " --set plugins.dvl_velocity.max_speed=-1");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("--set plugins.dvl_velocity.max_speed: key 'plugins.dvl_velocity.max_speed' is -1 but must "
                       "lie in [0.01, 100] m/s."),
            std::string::npos)
      << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;

  // A shared geometry parameter (dvio/param_geometry.hpp) and a relation of the initializer.
  // Params::invalid throws a UsageError for this --set value from the plugin's configure(), and
  // Estimator::open keeps its type: a usage error (docs/reliability.md, exit codes).
  r = run("run " + ok + data + " --set plugins.pressure.R_DtoI=[0,0,1]");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("key 'plugins.pressure.R_DtoI' needs 4 numbers (quaternion x, y, z, w)"), std::string::npos)
      << r.err;
  const std::string bad_init = write("bad_init.yaml",
                                     "init:\n  type: dvl_imu_init\n  min_dvl_samples: 2\nplugins: { dvl_velocity: {} }\n");
  r = run("run " + bad_init + data);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find(fs::weakly_canonical(bad_init).string() + ":3: key 'init.min_dvl_samples' is 2 but must lie in [4, "
                       "100000]."),
            std::string::npos)
      << r.err;
}

TEST_F(Cli, AMissingOrMistypedCalibrationExitsWith1NamingBothPlugins) {
  // Issue 25 item 2, as a user meets it: bind() runs before the first measurement, so the run stops
  // at start.  testcalib (tests/core/plugins) stands in for a third-party plugin.
  setenv("DVIO_PLUGIN_PATH", DVIO_TEST_BUILD_DIR "/test_plugins", 1);
  const std::string data = " --data 'synthetic:icewater?seed=1&duration=12&camera=none' -q --no-eval --out ";
  // pressure reads the DVL frame's extrinsic rotation as a rotation; 'fake' registers it as a 3-vector.
  const std::string typed = write("typed.yaml", "init: { type: dvl_imu_init }\nplugins:\n  pressure: {}\n"
                                                "  fake: { type: testcalib, register_as: vec3, frame: dvl }\n");
  const Result t = run("run " + typed + data + path("typed.tum"));
  EXPECT_EQ(t.code, 1) << t.err;
  EXPECT_NE(t.err.find("plugin 'pressure' uses the extrinsic rotation of sensor frame 'dvl' as a RotationVar, but "
                       "plugin 'fake' registers it as a Vec3Var"),
            std::string::npos)
      << t.err;
  const std::string missing = write("missing.yaml", "init: { type: dvl_imu_init }\nplugins:\n  pressure: {}\n"
                                                    "  asker: { type: testcalib, bind: required, frame: dvl }\n");
  const Result m = run("run " + missing + data + path("missing.tum"));
  EXPECT_EQ(m.code, 1) << m.err;
  EXPECT_NE(m.err.find("plugin 'asker' needs the extrinsic rotation of sensor frame 'dvl', but no plugin estimates it"),
            std::string::npos)
      << m.err;
  EXPECT_NE(m.err.find("'dvl_velocity'"), std::string::npos) << m.err;
  unsetenv("DVIO_PLUGIN_PATH");
}

TEST_F(Cli, UnknownPluginSaysWhereItLooked) {
  const std::string c = write("c.yaml", "init: { type: dvl_imu_init }\nplugins:\n  sonar_xyz: {}\n");
  const Result r = run("run " + c);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no plugin named 'sonar_xyz'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("found: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("dvl_velocity"), std::string::npos) << r.err;
}

TEST_F(Cli, BrokenDatasetFileNamesFileAndLine) {
  const std::string ds = (dir_ / "ds").string();
  const Result sim = run("sim --duration 5 --camera none --quiet --out " + ds);
  ASSERT_EQ(sim.code, 0) << sim.err;
  {
    std::ofstream f(ds + "/imu.csv", std::ios::app);
    f << "12.0,0.1,zz,0,0,0,9.8\n";
  }
  const std::string c = write("c.yaml", "init: { type: dvl_imu_init }\nplugins: { dvl_velocity: {} }\n");
  const Result r = run("run " + c + " --data " + ds);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("imu.csv:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("'wy'"), std::string::npos) << r.err;
}

TEST_F(Cli, PluginsListsAndDescribes) {
  Result r = run("plugins");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("dvl_velocity"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("sensor-update"), std::string::npos) << r.out;
  r = run("plugins --describe dvl_velocity");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("sigma"), std::string::npos) << r.out;
  r = run("plugins --describe no_such_plugin");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no plugin named 'no_such_plugin'"), std::string::npos) << r.err;
}

TEST_F(Cli, ShortRunWritesTrajectoryAndPrintsAte) {
  const std::string c = write("c.yaml", "init: { type: dvl_imu_init }\nplugins: { dvl_velocity: {}, pressure: {} }\n");
  const std::string out = (dir_ / "est.tum").string();
  const Result r = run("run " + c + " --quiet --data 'synthetic:icewater?seed=2&duration=60&camera=features' --out " + out);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(out));
  EXPECT_NE(r.out.find("RMSE X"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("status        : ok"), std::string::npos) << r.out;
}

TEST_F(Cli, SimTrajectoryThroughTheIceExitsWith1OrWarnsWithForce) {
  // A level IMU path that climbs 8 m at 0.5 m/s after 10 s (file times from 1000 s): it goes
  // through the ice, which sits 1.5 m above the path's mean height.
  std::ostringstream tum;
  tum << "# t x y z qx qy qz qw\n";
  for (int k = 0; k <= 800; ++k) {
    const double t = 0.05 * k, z = t < 10.0 ? 0.0 : std::min(8.0, 0.5 * (t - 10.0));
    tum << 1000.0 + t << " " << 0.3 * t << " 0 " << z << " 0 0 0 1\n";
  }
  const std::string f = write("climb.tum", tum.str());
  const std::string out = (dir_ / "ds").string();
  const Result r = run("sim --trajectory " + f + " --camera none --quiet --out " + out);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("climb.tum"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("above the ice underside"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("(file time 10"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out)) << "nothing is written on a rejected trajectory";
  const Result forced = run("sim --trajectory " + f + " --camera none --quiet --force --out " + out);
  EXPECT_EQ(forced.code, 0) << forced.err;
  EXPECT_NE(forced.err.find("warning"), std::string::npos) << forced.err;
  EXPECT_TRUE(fs::exists(out + "/meta.yaml"));
}
