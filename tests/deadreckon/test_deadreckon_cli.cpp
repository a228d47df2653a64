// `dvio deadreckon` as a user runs it.  On a simulated dataset with exact sensors the dead
// reckoning lands on the ground truth, which the test reads itself from groundtruth.tum (the
// simulator's closed-form trajectory, independent of the command); a constant gyro bias added to
// the IMU file and given with --gyro-bias changes nothing; on the real A-KIT segments the final
// horizontal error is the data README's (seg1 0.77 %, seg2 0.21 %, seg3 0.19 % of the distance).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "cli_test_fixture.hpp"

namespace {

struct Pose {
  Eigen::Vector3d p;
  Eigen::Quaterniond q;
};

/// A TUM file keyed by its stamp text (the command writes the source's stamps, so the ground
/// truth's and the estimate's stamps match as text).
std::map<std::string, Pose> readTum(const std::string& path) {
  std::map<std::string, Pose> out;
  std::ifstream f(path);
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    std::string t;
    double x, y, z, qx, qy, qz, qw;
    s >> t >> x >> y >> z >> qx >> qy >> qz >> qw;
    out[t] = Pose{Eigen::Vector3d(x, y, z), Eigen::Quaterniond(qw, qx, qy, qz).normalized()};
  }
  return out;
}

/// "12.5" -> "12.500000000": the simulator writes the shortest text, dvio's TUM 9 digits.
std::string nineDigits(const std::string& t) {
  const size_t dot = t.find('.');
  if (dot == std::string::npos) return t + ".000000000";
  return t + std::string(9 - (t.size() - dot - 1), '0');
}

double jsonNumber(const std::string& json, const std::string& key) {
  const size_t k = json.find("\"" + key + "\":");
  EXPECT_NE(k, std::string::npos) << key << "\n" << json;
  return k == std::string::npos ? NAN : std::stod(json.substr(k + key.size() + 3));
}

struct Worst {
  double position = 0.0, angle_deg = 0.0;
  size_t compared = 0;
};

/// The largest position and attitude difference between the dead reckoning and the ground truth
/// at the ground truth's stamps.
Worst compareWithGroundTruth(const std::string& est_path, const std::string& gt_path) {
  const auto est = readTum(est_path);
  Worst w;
  for (const auto& [t, g] : readTum(gt_path)) {
    auto it = est.find(nineDigits(t));
    if (it == est.end()) continue;
    w.position = std::max(w.position, (it->second.p - g.p).norm());
    w.angle_deg = std::max(w.angle_deg, it->second.q.angularDistance(g.q) * 180.0 / M_PI);
    ++w.compared;
  }
  return w;
}

class DeadReckonCli : public dvio::test::CliTest {
 protected:
  /// Exact sensors (noise=0: no noise, biases or walks) along the icewater plan: 300 s, 62 m of
  /// transects, turns and hovers, with the scenario's DVL lever arm (0.15, 0, 0.2) m at 45°.
  void simulate(const std::string& out, const std::string& extra = "", int duration = 300) {
    const auto r = run("sim --scenario icewater --camera none --set noise=false -q --duration " +
                       std::to_string(duration) + " " + extra + " --out " + out);
    ASSERT_EQ(r.code, 0) << r.err;
  }
};

TEST_F(DeadReckonCli, ExactSensorsAtTheImuRateLandOnTheGroundTruth) {
  // The DVL at the IMU's 100 Hz: the hold spans one IMU step, so what is left is the integration
  // itself (a hold of 10 ms at 0.4 m/s: 4 mm at most).  The lever arm matters here: with
  // imu_T_dvl's p set to zero in meta.yaml (ω × p ignored) the same run ends 0.30 m off.
  simulate(path("ds"), "--set dvl.rate=100");
  const auto r = run("deadreckon --data " + path("ds") + " --out " + path("dr.tum") + " --align none");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("depth from pressure"), std::string::npos) << r.out;
  const Worst w = compareWithGroundTruth(path("dr.tum"), path("ds/groundtruth.tum"));
  EXPECT_GT(w.compared, 29000u);
  EXPECT_LT(w.position, 0.004);
  EXPECT_LT(w.angle_deg, 1e-3);
  // The same with the depth integrated from the DVL instead of the pressure sensor.
  ASSERT_EQ(run("deadreckon --data " + path("ds") + " --depth integrated --out " + path("dri.tum")).code, 0);
  const Worst wi = compareWithGroundTruth(path("dri.tum"), path("ds/groundtruth.tum"));
  EXPECT_LT(wi.position, 0.004);
}

TEST_F(DeadReckonCli, TheDvlRatesHoldBoundsTheError) {
  // At the scenario's 4 Hz the held velocity lags the true one by at most one period: the
  // position is off by at most speed × period = 0.4 m/s × 0.25 s while it moves, and the lag does
  // not accumulate (it is returned when the vehicle stops).
  simulate(path("ds"));
  const auto r = run("deadreckon --data " + path("ds") + " --out " + path("dr.tum") + " --json - --align none");
  ASSERT_EQ(r.code, 0) << r.err;
  const Worst w = compareWithGroundTruth(path("dr.tum"), path("ds/groundtruth.tum"));
  EXPECT_LT(w.position, 0.1);
  EXPECT_LT(w.angle_deg, 1e-3);
  EXPECT_NEAR(jsonNumber(r.out, "distance_m"), 62.5, 1.0);
  EXPECT_LT(jsonNumber(r.out, "final_horizontal_error_m"), 0.1);
  EXPECT_EQ(jsonNumber(r.out, "dvl_valid"), 1201.0);  // 300 s at 4 Hz, both ends
  // The same data as a ROS1 bag: the same dead reckoning, in the bag's clock (1700000000 s + t
  // for a folder in plain seconds, docs/dataset.md "Time").
  ASSERT_EQ(run("convert " + path("ds") + " --to bag --out " + path("ds.bag") + " -q").code, 0);
  const auto b = run("deadreckon --data " + path("ds.bag") + " --out " + path("bag.tum") + " --json - --align none");
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_NEAR(jsonNumber(b.out, "final_horizontal_error_m"), jsonNumber(r.out, "final_horizontal_error_m"), 1e-9);
  const auto folder = readTum(path("dr.tum")), bag = readTum(path("bag.tum"));
  ASSERT_EQ(folder.size(), bag.size());
  ASSERT_TRUE(bag.count("1700000012.340000000")) << bag.begin()->first;
  EXPECT_LT((bag.at("1700000012.340000000").p - folder.at("12.340000000").p).norm(), 1e-6);
}

TEST_F(DeadReckonCli, AGivenGyroBiasIsTakenOut) {
  simulate(path("ds"), "", 120);
  // Add a constant bias to every gyro sample of imu.csv (t,wx,wy,wz,ax,ay,az).
  const double b[3] = {2e-3, -1e-3, 3e-3};
  std::ifstream in(path("ds/imu.csv"));
  std::ostringstream out;
  std::string line;
  std::getline(in, line);
  out << line << "\n";
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::istringstream ls(line);
    std::string x;
    while (std::getline(ls, x, ',')) f.push_back(x);
    out << f[0];
    for (size_t i = 1; i < f.size(); ++i) {
      char buf[64];
      std::snprintf(buf, sizeof buf, ",%.17g", std::stod(f[i]) + (i <= 3 ? b[i - 1] : 0.0));
      out << buf;
    }
    out << "\n";
  }
  in.close();
  write("ds/imu.csv", out.str());
  ASSERT_EQ(run("deadreckon --data " + path("ds") + " --out " + path("biased.tum")).code, 0);
  const auto r = run("deadreckon --data " + path("ds") + " --gyro-bias 2e-3 -1e-3 3e-3 --out " + path("fixed.tum"));
  ASSERT_EQ(r.code, 0) << r.err;
  const Worst biased = compareWithGroundTruth(path("biased.tum"), path("ds/groundtruth.tum"));
  const Worst fixed = compareWithGroundTruth(path("fixed.tum"), path("ds/groundtruth.tum"));
  EXPECT_GT(biased.angle_deg, 10.0);  // 3.7e-3 rad/s for 120 s: 25°
  EXPECT_LT(fixed.angle_deg, 1e-3);
  EXPECT_LT(fixed.position, 0.1);
}

TEST_F(DeadReckonCli, BadInputIsOneSentenceAndExit1) {
  simulate(path("ds"), "", 10);
  std::filesystem::remove(path("ds/pressure.csv"));
  auto r = run("deadreckon --data " + path("ds") + " --depth pressure");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find(path("ds") + ": --depth pressure, but the source has no pressure stream."), std::string::npos)
      << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  std::filesystem::remove(path("ds/dvl.csv"));
  std::filesystem::remove(path("ds/dvl_beams.csv"));
  r = run("deadreckon --data " + path("ds"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("the source has no DVL stream"), std::string::npos) << r.err;
  EXPECT_EQ(run("deadreckon --data " + path("ds") + " --depth sideways").code, 2);
  EXPECT_EQ(run("deadreckon --data " + path("ds") + " --gyro-bias 1 2").code, 2);
}

TEST_F(DeadReckonCli, AkitSegmentsGiveTheReadmeFigures) {
  const std::string root = DVIO_SOURCE_DIR "/../shared/data/akit-snapir";
  if (!std::filesystem::exists(root)) GTEST_SKIP() << root << " is absent (the shared A-KIT recordings)";
  // ../shared/data/akit-snapir/README.md: 5.79 m of 755 m (0.77 %), 1.40 m of 669 m (0.21 %),
  // 1.27 m of 680 m (0.19 %).
  const struct {
    const char* seg;
    double percent, distance;
  } expected[] = {{"seg1", 0.77, 755}, {"seg2", 0.21, 669}, {"seg3", 0.19, 680}};
  for (const auto& e : expected) {
    SCOPED_TRACE(e.seg);
    const auto r =
        run("deadreckon --data " + root + "/" + e.seg + " --json - --out " + path(std::string(e.seg) + ".tum"));
    ASSERT_EQ(r.code, 0) << r.err;
    const double pct = jsonNumber(r.out, "final_horizontal_error_percent");
    std::cout << e.seg << ": final horizontal error " << jsonNumber(r.out, "final_horizontal_error_m") << " m of "
              << jsonNumber(r.out, "distance_m") << " m (" << pct << " %), ATE RMSE 3D "
              << jsonNumber(r.out, "rmse_3d_m") << " m\n";
    EXPECT_NEAR(pct, e.percent, 0.1);
    EXPECT_NEAR(jsonNumber(r.out, "distance_m"), e.distance, 1.0);
    // The dataset folder's stamps are plain seconds (1000 s + the segment's time): kept as they are.
    std::ifstream tum(path(std::string(e.seg) + ".tum"));
    std::string header, first;
    std::getline(tum, header);
    tum >> first;
    EXPECT_EQ(first, "1000.000000000");
  }
}

}  // namespace
