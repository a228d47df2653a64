// `dvio info` / `dvio convert` / `dvio run` on recordings, as a user meets them: a dataset folder
// converted to a bag (lz4 and bz2) and back gives identical trajectories; bad bags exit 1 with one
// sentence naming the file.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "cli_test_fixture.hpp"

namespace {

/// Two TUM files agree to their printed precision: the same stamps, positions within one unit of
/// the 6th decimal and quaternions within one unit of the 9th.  (A 15 Hz camera's stamps k/15 s
/// are not whole nanoseconds, so a bag's ns stamps move them by < 0.5 ns and the last printed
/// digit of a pose can flip.)
void expectSameTrajectory(const std::string& a, const std::string& b, const std::string& what) {
  std::istringstream ia(a), ib(b);
  std::string la, lb;
  long n = 0, exact = 0;
  while (std::getline(ia, la)) {
    ASSERT_TRUE(std::getline(ib, lb)) << what << ": shorter after " << n << " lines";
    ++n;
    if (la == lb) {
      ++exact;
      continue;
    }
    std::istringstream fa(la), fb(lb);
    std::string ta, tb;
    fa >> ta;
    fb >> tb;
    ASSERT_EQ(ta, tb) << what << " line " << n;
    for (int i = 0; i < 7; ++i) {
      double x = 0, y = 0;
      fa >> x;
      fb >> y;
      EXPECT_LE(std::abs(x - y), i < 3 ? 1.5e-6 : 1.5e-9) << what << " line " << n << " column " << i + 2;
    }
  }
  EXPECT_FALSE(std::getline(ib, lb)) << what << ": longer";
  EXPECT_GT(exact, n * 9 / 10) << what;
}

class SourcesCli : public dvio::test::CliTest {
 protected:
  std::string runCase(const std::string& c, const std::string& data, const std::string& tag) {
    const std::string tum = path(tag + ".tum");
    const auto r = run("run " DVIO_SOURCE_DIR "/configs/" + c + ".yaml --data " + data + " --out " + tum + " --cov " +
                       path(tag + ".cov.csv") + " -q --no-eval");
    EXPECT_EQ(r.code, 0) << tag << ": " << r.err;
    return dvio::test::slurp(tum);
  }
};

TEST_F(SourcesCli, FolderToBagAndBackRunsToIdenticalTrajectories) {
  ASSERT_EQ(run("sim --duration 45 --camera features --seed 3 -q --out " + path("ds")).code, 0);
  auto r = run("convert " + path("ds") + " --to bag --out " + path("lz4.bag"));
  ASSERT_EQ(r.code, 0) << r.err;
  r = run("convert " + path("ds") + " --to bag --compression bz2 --out " + path("bz2.bag"));
  ASSERT_EQ(r.code, 0) << r.err;
  r = run("convert " + path("lz4.bag") + " --out " + path("back"));
  ASSERT_EQ(r.code, 0) << r.err;

  r = run("info " + path("bz2.bag"));
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* s : {"ROS1 bag", "/imu", "sensor_msgs/Imu", "geometry_msgs/TwistWithCovarianceStamped",
                        "sensor_msgs/FluidPressure", "dvio_msgs/FeatureFrame", "-> dvl", "ground truth: "})
    EXPECT_NE(r.out.find(s), std::string::npos) << s << "\n" << r.out;

  for (const std::string c : {"case06", "case01"}) {
    SCOPED_TRACE(c);
    const std::string folder = runCase(c, path("ds"), c + "_dir");
    ASSERT_GT(folder.size(), 1000u);
    expectSameTrajectory(folder, runCase(c, path("lz4.bag"), c + "_lz4"), c + " lz4 bag");
    expectSameTrajectory(folder, runCase(c, path("bz2.bag"), c + "_bz2"), c + " bz2 bag");
    expectSameTrajectory(folder, runCase(c, path("back"), c + "_back"), c + " folder from the bag");
    if (c == "case06") {
      EXPECT_EQ(runCase(c, path("lz4.bag"), c + "_lz4b"), folder);  // ns-exact stamps: bit for bit
    }
  }
}

TEST_F(SourcesCli, BadBagsExitWith1NamingTheFile) {
  ASSERT_EQ(run("sim --duration 10 --camera none -q --out " + path("ds")).code, 0);
  ASSERT_EQ(run("convert " + path("ds") + " --to bag --out " + path("ok.bag")).code, 0);
  const std::string bytes = dvio::test::slurp(path("ok.bag"));
  write("cut.bag", bytes.substr(0, bytes.size() / 3));
  for (const std::string cmd : {"info", "run " DVIO_SOURCE_DIR "/configs/case06.yaml -q --no-eval --out " }) {
    const std::string args = cmd == "info" ? "info " + path("cut.bag")
                                           : cmd + path("x.tum") + " --cov " + path("x.cov") + " --data " + path("cut.bag");
    const auto r = run(args);
    EXPECT_EQ(r.code, 1) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(path("cut.bag")), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
  // A mapped topic of the wrong type, from the config's topics: section.
  const std::string cfg = write("m.yaml", "include: " DVIO_SOURCE_DIR "/configs/case06.yaml\ntopics:\n  dvl: /imu\n");
  const auto r = run("run " + cfg + " -q --no-eval --out " + path("y.tum") + " --cov " + path("y.cov") + " --data " +
                     path("ok.bag"));
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("topic '/imu' is a sensor_msgs/Imu, which has no adapter to stream 'dvl'"), std::string::npos)
      << r.err;
  EXPECT_EQ(run("convert " + path("ds") + " --to bag --out " + path("nobag.txt")).code, 2);
}

}  // namespace
