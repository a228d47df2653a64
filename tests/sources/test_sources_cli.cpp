// `dvio info` / `dvio convert` / `dvio run` on recordings, as a user meets them: a dataset folder
// converted to a bag (lz4 and bz2) and back gives identical trajectories; bad bags exit 1 with one
// sentence naming the file.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <vector>

#include "dvio/runtime/source.hpp"
#include "dvio/sources/sources.hpp"

#include "cli_test_fixture.hpp"

namespace {

/// A stamp as dvio prints it ("SECONDS.NNNNNNNNN") in ns, by text alone.
long long stampNs(const std::string& s) {
  const size_t dot = s.find('.');
  return std::stoll(s.substr(0, dot)) * 1000000000LL + std::stoll(s.substr(dot + 1));
}

/// Two TUM files agree to their printed precision: the same stamps, `offset_ns` apart (a bag
/// written from a folder in plain seconds is stamped from 1700000000 s, and its run carries the
/// bag's stamps), positions within one unit of the 6th decimal and quaternions within one unit of
/// the 9th.  (A 15 Hz camera's stamps k/15 s are not whole nanoseconds, so a bag's ns stamps move
/// them by < 0.5 ns and the last printed digit of a pose can flip.)
void expectSameTrajectory(const std::string& a, const std::string& b, const std::string& what,
                          long long offset_ns = 0) {
  std::istringstream ia(a), ib(b);
  std::string la, lb;
  long n = 0, exact = 0;
  while (std::getline(ia, la)) {
    ASSERT_TRUE(std::getline(ib, lb)) << what << ": shorter after " << n << " lines";
    ++n;
    std::istringstream fa(la), fb(lb);
    std::string ta, tb;
    fa >> ta;
    fb >> tb;
    if (ta == "#") {
      ASSERT_EQ(la, lb) << what;
      continue;
    }
    ASSERT_EQ(stampNs(tb) - stampNs(ta), offset_ns) << what << " line " << n << ": " << ta << " vs " << tb;
    if (la.substr(ta.size()) == lb.substr(tb.size())) {
      ++exact;
      continue;
    }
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
    const long long bag_epoch = 1700000000LL * 1000000000LL;
    const std::string lz4 = runCase(c, path("lz4.bag"), c + "_lz4");
    expectSameTrajectory(folder, lz4, c + " lz4 bag", bag_epoch);
    expectSameTrajectory(folder, runCase(c, path("bz2.bag"), c + "_bz2"), c + " bz2 bag", bag_epoch);
    // The folder from the bag keeps the bag's clock (time_origin_ns in its meta.yaml).
    expectSameTrajectory(folder, runCase(c, path("back"), c + "_back"), c + " folder from the bag", bag_epoch);
    if (c == "case06") {
      EXPECT_EQ(runCase(c, path("lz4.bag"), c + "_lz4b"), lz4);  // ns-exact stamps: bit for bit
      expectSameTrajectory(folder, lz4, c + " lz4 bag, every pose", bag_epoch);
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

// Issue 13's check, exactly as a user types it: the real EuRoC fixture through the ASL reader, the
// default case configs, no --set.  (The fixture's images end at 4.7 s, before take-off; the 140 s
// of flight after them are IMU only, where any VIO drifts away: the run ends "failed" there, long
// after what is checked here.)
TEST_F(SourcesCli, EurocFixtureStartsStaticWithinTwoSecondsAndCase11HoldsStill) {
  const std::string fixture = DVIO_SOURCE_DIR "/../shared/data/euroc-v1-01-micro";
  if (!std::filesystem::exists(fixture)) GTEST_SKIP() << fixture << " is absent (the shared EuRoC fixture)";
  // The run writes the recording's clock (ns since 1970, docs/dataset.md "Time"); the checks
  // below are in seconds after the first IMU sample, where the source puts t = 0.
  const long long origin = [&] {
    std::ifstream imu(fixture + "/mav0/imu0/data.csv");
    std::string l;
    while (std::getline(imu, l) && (l.empty() || l[0] == '#')) {
    }
    return std::stoll(l.substr(0, l.find(',')));
  }();
  auto firstPoses = [origin](const std::string& tum, double until) {
    std::vector<std::vector<double>> rows;
    std::istringstream in(tum);
    std::string l;
    while (std::getline(in, l)) {
      if (l.empty() || l[0] == '#') continue;
      std::istringstream f(l);
      std::string stamp;
      f >> stamp;
      std::vector<double> r(8);
      r[0] = static_cast<double>(stampNs(stamp) - origin) / 1e9;
      for (int i = 1; i < 8; ++i) f >> r[static_cast<size_t>(i)];
      if (r[0] <= until) rows.push_back(r);
    }
    return rows;
  };
  const auto r8 = run("run " DVIO_SOURCE_DIR "/configs/case08.yaml --data " + fixture + " --out " + path("c8.tum"));
  EXPECT_NE(r8.out.find("initialized   : t = 2.00 s (static method)"), std::string::npos) << r8.out << r8.err;
  const auto p8 = firstPoses(dvio::test::slurp(path("c8.tum")), 4.7);
  ASSERT_GT(p8.size(), 10u);
  EXPECT_NEAR(p8.front()[0], 2.0, 1e-6);
  // Roll and pitch of the first pose against the fixture's ground truth (the IMU's gravity
  // direction, in the IMU frame), compared as the angle between the two.
  const dvio::SourcePtr src = dvio::sources::openEuroc(fixture);
  const std::vector<dvio::StampedPose> gt = src->groundtruth();
  ASSERT_FALSE(gt.empty());
  const auto g = std::min_element(gt.begin(), gt.end(), [&](const dvio::StampedPose& a, const dvio::StampedPose& b) {
    return std::abs(a.t - p8.front()[0]) < std::abs(b.t - p8.front()[0]);
  });
  ASSERT_LT(std::abs(g->t - p8.front()[0]), 0.03);
  const Eigen::Quaterniond q(p8.front()[7], p8.front()[4], p8.front()[5], p8.front()[6]);
  const Eigen::Vector3d up_est = q.toRotationMatrix().transpose() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d up_gt = g->q.toRotationMatrix().transpose() * Eigen::Vector3d::UnitZ();
  const double tilt_deg = std::acos(std::clamp(up_est.dot(up_gt), -1.0, 1.0)) * 180.0 / M_PI;
  std::cout << "EuRoC case 8: static init at 2.00 s, tilt error " << tilt_deg << " deg\n";
  EXPECT_LT(tilt_deg, 1.5);

  // Case 11 (case 8 + zero-velocity updates): the position moves less than 2 cm while on the floor.
  const auto r11 = run("run " DVIO_SOURCE_DIR "/configs/case11.yaml --data " + fixture + " --out " + path("c11.tum"));
  EXPECT_NE(r11.out.find("initialized   : t = 2.00 s (static method)"), std::string::npos) << r11.out << r11.err;
  const auto p11 = firstPoses(dvio::test::slurp(path("c11.tum")), 4.7);
  ASSERT_GT(p11.size(), 10u);
  double moved = 0.0;
  for (const auto& p : p11)
    moved = std::max(moved, std::hypot(p[1] - p11.front()[1], p[2] - p11.front()[2], p[3] - p11.front()[3]));
  std::cout << "EuRoC case 11: moved " << moved * 1000.0 << " mm on the floor (2.0-4.7 s)\n";
  EXPECT_LT(moved, 0.02);
}

}  // namespace
