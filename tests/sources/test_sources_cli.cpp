// `dvio info` / `dvio convert` / `dvio run` on recordings, as a user meets them: a dataset folder
// converted to a bag (lz4 and bz2) and back gives identical trajectories; bad bags exit 1 with one
// sentence naming the file.
#include <fmt/format.h>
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
#include "ros_msg.hpp"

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

TEST_F(SourcesCli, CutOffBagRunsUpToItsLastChunkAndBrokenBagsExitWith1) {
  ASSERT_EQ(run("sim --duration 40 --camera none --seed 2 -q --out " + path("ds")).code, 0);
  // Chunks of 32 KiB (about 2 s of data each), so that a cut loses little.
  ASSERT_EQ(run("convert " + path("ds") + " --to bag --chunk-kb 32 --out " + path("ok.bag")).code, 0);
  const std::string bytes = dvio::test::slurp(path("ok.bag"));
  write("cut.bag", bytes.substr(0, bytes.size() * 6 / 10));
  const std::string run_args = "run " DVIO_SOURCE_DIR "/configs/case06.yaml -q --no-eval --out ";
  // dvio info and dvio run read the cut bag up to its last complete chunk and say so.
  auto i = run("info " + path("cut.bag"));
  EXPECT_EQ(i.code, 0) << i.err;
  EXPECT_NE(i.out.find("warning:  " + path("cut.bag") + ": the bag has no index"), std::string::npos) << i.out;
  auto whole = run(run_args + path("whole.tum") + " --data " + path("ok.bag"));
  ASSERT_EQ(whole.code, 0) << whole.err;
  auto cut = run(run_args + path("cut.tum") + " --data " + path("cut.bag"));
  ASSERT_EQ(cut.code, 0) << cut.err;
  for (const std::string* text : {&cut.err, &cut.out}) {
    EXPECT_NE(text->find(path("cut.bag") + ": the bag has no index"), std::string::npos) << *text;
    EXPECT_NE(text->find(" bytes ("), std::string::npos) << *text;
    EXPECT_NE(text->find("are lost"), std::string::npos) << *text;
  }
  EXPECT_NE(cut.out.find("status        : ok, with warnings"), std::string::npos) << cut.out;
  // The same trajectory as the whole bag's, pose for pose, up to the last second of the cut one
  // (the run's end differs: the streams end there).
  std::istringstream a(dvio::test::slurp(path("whole.tum"))), b(dvio::test::slurp(path("cut.tum")));
  std::vector<std::string> la, lb;
  for (std::string l; std::getline(a, l);) la.push_back(l);
  for (std::string l; std::getline(b, l);) lb.push_back(l);
  ASSERT_GT(lb.size(), 100u);
  ASSERT_LT(lb.size(), la.size());
  const double t_end = std::stod(lb.back().substr(0, lb.back().find(' ')));
  EXPECT_GT(t_end, 40.0 * 0.5);
  size_t same = 0;
  for (size_t k = 1; k < lb.size(); ++k) {
    if (std::stod(lb[k].substr(0, lb[k].find(' '))) > t_end - 1.0) break;
    EXPECT_EQ(lb[k], la[k]) << "pose " << k;
    ++same;
  }
  EXPECT_GT(same, lb.size() * 9 / 10);
  // --strict refuses the cut bag: exit 1, the file named, one line.
  auto strict = run(run_args + path("s.tum") + " --strict --data " + path("cut.bag"));
  EXPECT_EQ(strict.code, 1) << strict.err;
  EXPECT_NE(strict.err.find("dvio: " + path("cut.bag") + ": the recording is damaged or incomplete"), std::string::npos)
      << strict.err;

  // A broken container: the planted fuzz finding, exit 1 with one sentence (no segfault).
  const std::string planted = DVIO_SOURCE_DIR "/fuzz/regressions/bag_container/chunk_index_outside_chunk.bag";
  for (const std::string& args : {"info " + planted, run_args + path("p.tum") + " --data " + planted}) {
    const auto r = run(args);
    EXPECT_EQ(r.code, 1) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(planted + ": not a readable ROS1 bag: at byte "), std::string::npos) << r.err;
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

// Issue 24: rosbag_storage printed "Error: Index entry for topic ... contains invalid time" for a
// message received at t = 0 (once per reader) and dropped it silently.  dvio info prints no such
// line; the message is left out and counted in one warning.
TEST_F(SourcesCli, InfoOnABagWithAMessageAtTimeZeroPrintsNoLibraryLines) {
  const std::string bag = path("t0.bag");
  {
    dvio::sources::BagWriter w(bag, "none");
    const std::string type = "geometry_msgs/PoseStamped";
    for (int k = 0; k < 3; ++k) {
      dvio::sources::ros::Encoder e;
      e.u32(static_cast<std::uint32_t>(k + 11));
      e.u32(static_cast<std::uint32_t>(1700000000 + k));
      e.u32(123456789u);
      e.string("map");
      for (double v : {1.5 + k, -2.25, 0.75, 0.125, 0.25, 0.5, 0.8}) e.f64(v);
      // The first at 1 ns, patched to 0 below: rosbag_storage refuses to write t = 0.
      w.write("/ground_truth", type, dvio::sources::ros::definitionOf(type),
              k == 0 ? 1 : 1700000000LL * 1000000000LL + k * 1000000000LL, e.buf);
    }
    w.close();
  }
  std::string b = dvio::test::slurp(bag);
  const std::string one_ns("\x00\x00\x00\x00\x01\x00\x00\x00", 8), zero(8, '\0');
  for (size_t p = b.find(one_ns); p != std::string::npos; p = b.find(one_ns, p + 8)) b.replace(p, 8, zero);
  std::ofstream(bag, std::ios::binary | std::ios::trunc) << b;
  const auto r = run("info " + bag);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  for (const char* raw : {"Error:", "[ERROR]", "invalid time", "will not be loaded"}) {
    EXPECT_EQ(r.out.find(raw), std::string::npos) << raw << "\n" << r.out;
  }
  EXPECT_NE(r.out.find("warning:  " + bag + ": 1 message with a receive time of 0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("ground truth: 2 poses"), std::string::npos) << r.out;
}

// Issue 24: a dataset folder whose file ends in a row cut off while being written (no end of
// line, not a whole row) is read up to the row before, with a warning naming the file and line;
// --strict refuses it.
TEST_F(SourcesCli, ACsvFileCutInItsLastRowIsReadUpToTheRowBefore) {
  ASSERT_EQ(run("sim --duration 15 --camera none --seed 4 -q --out " + path("ds")).code, 0);
  const std::string imu = path("ds") + "/imu.csv";
  std::string text = dvio::test::slurp(imu);
  ASSERT_EQ(text.back(), '\n');
  const long rows = std::count(text.begin(), text.end(), '\n');
  // Cut the last row after its third field: "t,wx,wy" without an end of line.
  const size_t last = text.rfind('\n', text.size() - 2) + 1;
  size_t cut = last;
  for (int k = 0; k < 3; ++k) cut = text.find(',', cut) + 1;
  text.resize(cut - 1);
  std::ofstream(imu, std::ios::binary | std::ios::trunc) << text;
  const std::string args = "run " DVIO_SOURCE_DIR "/configs/case06.yaml -q --no-eval --data " + path("ds") + " --out ";
  const auto r = run(args + path("a.tum"));
  EXPECT_EQ(r.code, 0) << r.err;
  const std::string want = imu + ":" + std::to_string(rows) + ": the last line has no end of line and is not a whole row (3 of 7 fields)";
  EXPECT_NE(r.err.find(want), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("status        : ok, with warnings"), std::string::npos) << r.out;
  EXPECT_EQ(run(args + path("b.tum") + " --strict").code, 1);
  const auto i = run("info " + path("ds"));
  EXPECT_EQ(i.code, 0) << i.err;
  EXPECT_NE(i.out.find("warning:  " + want), std::string::npos) << i.out;
  // The IMU stream holds every whole row: rows - 2 (the header and the cut row).
  EXPECT_NE(i.out.find(fmt::format(" {:>8} ", rows - 2)), std::string::npos) << i.out;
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
