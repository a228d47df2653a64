// `dvio run` writes the recording's own clock (issue 23 A), as a user checks it: the first pose of
// a run on the EuRoC fixture carries a stamp of mav0/*/data.csv to the nanosecond; a bag's run
// carries the bag's header stamps; `dvio convert` keeps them; `dvio eval` pairs the output with
// the recording's own groundtruth.tum, and the ATE is the one `dvio run` printed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "cli_test_fixture.hpp"

namespace {

const std::string kFixture = DVIO_SOURCE_DIR "/../shared/data/euroc-v1-01-micro";

/// A decimal stamp to ns by text alone; `printed`: as dvio writes them, exactly 9 fraction digits.
std::int64_t stampNs(const std::string& s, bool printed = true) {
  const size_t dot = s.find('.');
  if (printed) {
    EXPECT_NE(dot, std::string::npos) << s;
    EXPECT_EQ(s.size() - dot - 1, 9u) << s;
  }
  if (dot == std::string::npos) return std::stoll(s) * 1000000000LL;
  std::string frac = s.substr(dot + 1);
  frac.resize(9, '0');
  return std::stoll(s.substr(0, dot)) * 1000000000LL + std::stoll(frac);
}

/// Rows of a TUM (or, with ',', CSV) file split into fields; comments and the header left out.
std::vector<std::vector<std::string>> rows(const std::string& text, char sep = ' ') {
  std::vector<std::vector<std::string>> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 't') continue;
    std::vector<std::string> f;
    std::istringstream ls(line);
    std::string x;
    while (std::getline(ls, x, sep))
      if (!x.empty()) f.push_back(x);
    out.push_back(f);
  }
  return out;
}

std::set<std::int64_t> aslStamps(const std::string& csv) {
  std::set<std::int64_t> s;
  for (const auto& r : rows(dvio::test::slurp(csv), ',')) s.insert(std::stoll(r[0]));
  return s;
}

/// A JSON number after "key": (the first one), for the figures both commands print.
double jsonNumber(const std::string& json, const std::string& key) {
  const size_t k = json.find("\"" + key + "\":");
  EXPECT_NE(k, std::string::npos) << key << "\n" << json;
  return k == std::string::npos ? NAN : std::stod(json.substr(k + key.size() + 3));
}

/// Two trajectories are the same run with stamps `offset_ns` apart, poses equal to the printed
/// precision (a pose's last digit may flip: the two runs read stamps through different paths).
void expectShifted(const std::string& a, const std::string& b, std::int64_t offset_ns, const std::string& what) {
  const auto ra = rows(a), rb = rows(b);
  ASSERT_EQ(ra.size(), rb.size()) << what;
  ASSERT_GT(ra.size(), 10u) << what;
  for (size_t i = 0; i < ra.size(); ++i) {
    ASSERT_EQ(stampNs(rb[i][0]) - stampNs(ra[i][0]), offset_ns)
        << what << " row " << i << ": " << ra[i][0] << " vs " << rb[i][0];
    for (int c = 1; c < 8; ++c)
      EXPECT_NEAR(std::stod(ra[i][c]), std::stod(rb[i][c]), c < 4 ? 1.5e-6 : 1.5e-9) << what << " row " << i;
  }
}

class StampsCli : public dvio::test::CliTest {};

TEST_F(StampsCli, EurocRunIsInTheRecordingsClockAndEvalPairsItWithItsGroundTruth) {
  if (!std::filesystem::exists(kFixture + "/mav0")) GTEST_SKIP() << kFixture << " is absent (the shared EuRoC fixture)";
  const auto r = run("run " DVIO_SOURCE_DIR "/configs/case08.yaml --data euroc:" + kFixture + " --out " +
                     path("e.tum") + " --cov " + path("e.cov.csv") + " --json " + path("run.json") + " -q");
  ASSERT_NE(r.out.find("initialized   : t = 2.00 s"), std::string::npos) << r.out << r.err;
  const auto tum = rows(dvio::test::slurp(path("e.tum")));
  const auto cov = rows(dvio::test::slurp(path("e.cov.csv")), ',');
  ASSERT_GT(tum.size(), 10u);
  ASSERT_EQ(cov.size(), tum.size());
  // The first pose, at the static initialization 2.00 s after the first IMU sample, is stamped
  // with the IMU sample and camera frame of that instant, to the nanosecond.
  const std::set<std::int64_t> imu = aslStamps(kFixture + "/mav0/imu0/data.csv");
  const std::set<std::int64_t> cam = aslStamps(kFixture + "/mav0/cam0/data.csv");
  const std::int64_t first = stampNs(tum[0][0]);
  EXPECT_EQ(first, *imu.begin() + 2000000000LL) << tum[0][0];
  EXPECT_TRUE(imu.count(first)) << tum[0][0];
  EXPECT_TRUE(cam.count(first)) << tum[0][0];
  EXPECT_EQ(tum[0][0], "1403715275.262142976");
  // A pose at each frame while there are frames (4.7 s); after the last one the kernel writes
  // them at output.rate (10 Hz, docs/config.md "Outputs") until the IMU-only run diverges.
  const std::int64_t last_frame = *cam.rbegin();
  size_t after = 0;
  for (size_t i = 0; i < tum.size(); ++i) {
    EXPECT_EQ(cov[i][0], tum[i][0]) << i;
    const std::int64_t t = stampNs(tum[i][0]);
    if (t <= last_frame) {
      EXPECT_TRUE(cam.count(t)) << "pose " << i << " at " << tum[i][0] << " is not a camera stamp";
    } else if (i > 0 && stampNs(tum[i - 1][0]) > last_frame) {
      ++after;
      EXPECT_NEAR(static_cast<double>(t - stampNs(tum[i - 1][0])), 1e8, 1e3) << "pose " << i << " at " << tum[i][0];
    }
  }
  EXPECT_GT(after, 100u);
  // The recording's own ground truth (seconds since 1970) pairs with it directly, and gives the
  // run's own figures.
  const auto e = run("eval --gt " + kFixture + "/groundtruth.tum --est " + path("e.tum") + " --cov " +
                     path("e.cov.csv") + " --json -");
  ASSERT_EQ(e.code, 0) << e.err;
  const std::string run_json = dvio::test::slurp(path("run.json"));
  EXPECT_EQ(jsonNumber(e.out, "associated"), static_cast<double>(tum.size())) << e.out;  // every pose paired
  EXPECT_NEAR(jsonNumber(e.out, "rmse_3d_m"), jsonNumber(run_json, "rmse_3d_m"), 1e-4);
  EXPECT_NEAR(jsonNumber(e.out, "position"), jsonNumber(run_json, "position"), 1e-2);  // NEES
}

TEST_F(StampsCli, EurocConvertedToAFolderAndABagRunsToTheSameStamps) {
  if (!std::filesystem::exists(kFixture + "/mav0")) GTEST_SKIP() << kFixture << " is absent (the shared EuRoC fixture)";
  ASSERT_EQ(run("convert euroc:" + kFixture + " --out " + path("dir") + " -q").code, 0);
  ASSERT_EQ(run("convert euroc:" + kFixture + " --to bag --out " + path("e.bag") + " -q").code, 0);
  std::string first;
  int k = 0;
  for (const std::string& data : {"euroc:" + kFixture, path("dir"), path("e.bag")}) {
    SCOPED_TRACE(data);
    // Each run fails (IMU only after the images end, see test_sources_cli) and keeps its
    // trajectory up to there, in its own file.
    const std::string out = path("x" + std::to_string(k++) + ".tum");
    run("run " DVIO_SOURCE_DIR "/configs/case08.yaml --no-eval -q --data " + data + " --out " + out);
    const std::string tum = dvio::test::slurp(out);
    if (first.empty())
      first = tum;
    else
      expectShifted(first, tum, 0, data);
  }
}

TEST_F(StampsCli, BagRunCarriesTheBagsHeaderStamps) {
  // A folder in plain seconds: its run keeps them.  Its bag is stamped at the writer's epoch
  // (docs/dataset.md §3c: ROS time 0 is "no time"), and a run on the bag carries those stamps.
  ASSERT_EQ(run("sim --duration 20 --camera none --seed 2 -q --out " + path("ds")).code, 0);
  const auto dir = run("run " DVIO_SOURCE_DIR "/configs/case06.yaml --no-eval -q --data " + path("ds") + " --out " +
                       path("dir.tum"));
  ASSERT_EQ(dir.code, 0) << dir.err;
  const std::string dir_tum = dvio::test::slurp(path("dir.tum"));
  const auto dr = rows(dir_tum);
  ASSERT_GT(dr.size(), 10u);
  std::set<std::int64_t> imu;
  for (const auto& r : rows(dvio::test::slurp(path("ds/imu.csv")), ',')) imu.insert(stampNs(r[0], false));
  EXPECT_TRUE(imu.count(stampNs(dr[0][0]))) << "first pose " << dr[0][0] << " is not an imu.csv stamp";

  ASSERT_EQ(run("convert " + path("ds") + " --to bag --out " + path("s.bag") + " -q").code, 0);
  const auto bag = run("run " DVIO_SOURCE_DIR "/configs/case06.yaml --no-eval -q --data " + path("s.bag") + " --out " +
                       path("bag.tum"));
  ASSERT_EQ(bag.code, 0) << bag.err;
  expectShifted(dir_tum, dvio::test::slurp(path("bag.tum")), 1700000000LL * 1000000000LL, "bag");
  // A folder given a recording clock (time_origin_ns in meta.yaml) writes origin + t, and so does
  // its bag, whose header stamps are origin + t.
  std::ofstream(path("ds/meta.yaml"), std::ios::app) << "time_origin_ns: 1403715273262142976\n";
  ASSERT_EQ(run("run " DVIO_SOURCE_DIR "/configs/case06.yaml --no-eval -q --data " + path("ds") + " --out " +
                path("epoch.tum"))
                .code,
            0);
  expectShifted(dir_tum, dvio::test::slurp(path("epoch.tum")), 1403715273262142976LL, "folder with an origin");
  ASSERT_EQ(run("convert " + path("ds") + " --to bag --out " + path("e.bag") + " -q").code, 0);
  ASSERT_EQ(run("run " DVIO_SOURCE_DIR "/configs/case06.yaml --no-eval -q --data " + path("e.bag") + " --out " +
                path("ebag.tum"))
                .code,
            0);
  expectShifted(dir_tum, dvio::test::slurp(path("ebag.tum")), 1403715273262142976LL, "bag with an origin");
}

TEST_F(StampsCli, MatrixEvaluatesAFolderWithARecordingClockAsWithout) {
  // The same data twice, the second with a recording clock: its runs write epoch stamps, and
  // `dvio matrix` evaluates them against its ground truth in that clock, to the same figures.
  ASSERT_EQ(run("sim --duration 30 --camera none --seed 4 -q --out " + path("plain")).code, 0);
  std::filesystem::copy(path("plain"), path("epoch"), std::filesystem::copy_options::recursive);
  std::ofstream(path("epoch/meta.yaml"), std::ios::app) << "time_origin_ns: 1403715273262142976\n";
  const auto r = run("matrix " DVIO_SOURCE_DIR "/configs/case06.yaml --data " + path("plain") + " " + path("epoch") +
                     " --out " + path("m"));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const auto csv = rows(dvio::test::slurp(path("m/table.csv")), ',');
  ASSERT_EQ(csv.size(), 3u);  // the header (starts with "case"), two runs
  EXPECT_EQ(csv[1][4], "ok");
  EXPECT_EQ(csv[2][4], "ok");
  for (size_t c = 7; c < 12; ++c) EXPECT_EQ(csv[1][c], csv[2][c]) << "column " << c;  // rmse_x_m ... rmse_z_m
  const auto gt = rows(dvio::test::slurp(path("m/groundtruth/epoch.tum")));
  ASSERT_FALSE(gt.empty());
  EXPECT_EQ(gt[0][0], "1403715273.262142976");
}

TEST_F(StampsCli, EvalReadsEpochAndSmallStampsAndNamesAClockMismatch) {
  // The same 40 poses on a 20 m parabola, in seconds from the start and in seconds since 1970.
  std::string small = "# t x y z qx qy qz qw\n", epoch = small;
  for (int k = 0; k < 40; ++k) {
    const std::string pose = " " + std::to_string(0.5 * k) + " " + std::to_string(0.01 * k * k) + " 0 0 0 0 1\n";
    small += std::to_string(k / 2) + (k % 2 ? ".500000000" : ".000000000") + pose;
    epoch += std::to_string(1403715273 + k / 2) + (k % 2 ? ".762142976" : ".262142976") + pose;
  }
  write("small.tum", small);
  write("epoch.tum", epoch);
  for (const char* name : {"small", "epoch"}) {
    const std::string f = name;
    const auto r = run("eval --gt " + path(f + ".tum") + " --est " + path(f + ".tum") + " --json -");
    EXPECT_EQ(r.code, 0) << f << ": " << r.err;
    EXPECT_EQ(jsonNumber(r.out, "associated"), 40.0) << f;
    EXPECT_EQ(jsonNumber(r.out, "rmse_3d_m"), 0.0) << f;
  }
  const auto r = run("eval --gt " + path("epoch.tum") + " --est " + path("small.tum"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("the ground truth is in seconds since 1970 and the estimate is not: they are in two clocks"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

}  // namespace
