// Stamps in the recording's clock (issue 23 A): origin + t written from integer ns, read back
// exactly.  Expectations are written out by hand or built from integers, never from the code under
// test.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "dvio/error.hpp"
#include "dvio/runtime/trajectory_io.hpp"

namespace {

using dvio::PoseCovariance;
using dvio::StampedPose;

const std::int64_t kEuroc = 1403715273262142976;  // the first IMU stamp of EuRoC V1_01

/// "SECONDS.NNNNNNNNN" of a non-negative ns count, by integer arithmetic only.
std::string byHand(std::int64_t ns) {
  std::string frac = std::to_string(ns % 1000000000);
  return std::to_string(ns / 1000000000) + "." + std::string(9 - frac.size(), '0') + frac;
}

std::vector<std::string> firstColumn(const std::string& path, char sep) {
  std::ifstream f(path);
  std::vector<std::string> out;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 't') continue;
    out.push_back(line.substr(0, line.find(sep)));
  }
  return out;
}

std::string tmpPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("dvio_stamps_" + std::to_string(::getpid()) + "_" + name)).string();
}

TEST(Stamps, FormatIsOriginPlusRoundedNanoseconds) {
  EXPECT_EQ(dvio::formatStamp(kEuroc, 0.0), "1403715273.262142976");
  EXPECT_EQ(dvio::formatStamp(kEuroc, 2.0), "1403715275.262142976");
  EXPECT_EQ(dvio::formatStamp(kEuroc, 0.005000000), "1403715273.267142976");
  // 1/3 s is not a whole number of ns: rounded, not truncated, and in ns, not in the double sum.
  EXPECT_EQ(dvio::formatStamp(kEuroc, 2.0 / 3.0), "1403715273.928809643");
  EXPECT_EQ(dvio::formatStamp(0, 1000.01), "1000.010000000");  // plain seconds stay what they were
  EXPECT_EQ(dvio::formatStamp(0, -0.5), "-0.500000000");
  EXPECT_EQ(dvio::formatStamp(1000000000, -0.25), "0.750000000");
}

TEST(Stamps, ParseIsExactForPlainDecimals) {
  std::int64_t ns = 0;
  ASSERT_TRUE(dvio::parseStampNs("1403715273.262142976", ns));
  EXPECT_EQ(ns, kEuroc);
  ASSERT_TRUE(dvio::parseStampNs("1403715273.26214", ns));  // EuRoC's groundtruth.tum has 5 digits
  EXPECT_EQ(ns, 1403715273262140000);
  ASSERT_TRUE(dvio::parseStampNs("-0.25", ns));
  EXPECT_EQ(ns, -250000000);
  ASSERT_TRUE(dvio::parseStampNs("12.3456789995", ns));  // the 10th digit rounds half up
  EXPECT_EQ(ns, 12345679000);
  ASSERT_TRUE(dvio::parseStampNs("7", ns));
  EXPECT_EQ(ns, 7000000000);
  ASSERT_TRUE(dvio::parseStampNs("1.5e3", ns));  // other number forms through strtod
  EXPECT_EQ(ns, 1500000000000);
  for (const char* bad : {"", ".", "-", "abc", "1.2.3", "nan", "1e20", "99999999999.5"})
    EXPECT_FALSE(dvio::parseStampNs(bad, ns)) << bad;
}

TEST(Stamps, TumRoundTripAtEpochKeepsEveryNanosecond) {
  // Stamps 1.4e9 s into the epoch, 5 ms + 3 ns apart: a double of the absolute time cannot hold them.
  std::vector<StampedPose> poses;
  std::vector<std::int64_t> offsets;
  for (int k = 0; k < 200; ++k) {
    const std::int64_t off = k * 5000003LL;
    offsets.push_back(off);
    StampedPose p;
    p.t = static_cast<double>(off) / 1e9;
    p.p = dvio::Vec3(0.125 * k, -2.0, 3.5);  // printed exactly at 6 decimals
    poses.push_back(p);
  }
  const std::string path = tmpPath("rt.tum");
  dvio::writeTum(path, poses, kEuroc);
  const std::vector<std::string> text = firstColumn(path, ' ');
  ASSERT_EQ(text.size(), poses.size());
  for (size_t k = 0; k < text.size(); ++k) EXPECT_EQ(text[k], byHand(kEuroc + offsets[k])) << k;

  // Read back against the same origin: the very same t (in ns) as written.
  const std::vector<StampedPose> back = dvio::readTum(path, kEuroc);
  ASSERT_EQ(back.size(), poses.size());
  for (size_t k = 0; k < back.size(); ++k) {
    EXPECT_EQ(dvio::secondsToNs(back[k].t), offsets[k]) << k;
    EXPECT_EQ(back[k].p, poses[k].p) << k;
  }
  // Without an origin the absolute seconds, to the double's resolution there (2.4e-7 s).
  const std::vector<StampedPose> abs = dvio::readTum(path);
  EXPECT_NEAR(abs[7].t, 1403715273.262142976 + 7 * 0.005000003, 5e-7);
  // Written again from what was read: byte for byte the same file.
  const std::string again = tmpPath("rt2.tum");
  dvio::writeTum(again, back, kEuroc);
  std::stringstream a, b;
  a << std::ifstream(path).rdbuf();
  b << std::ifstream(again).rdbuf();
  EXPECT_EQ(a.str(), b.str());
  std::filesystem::remove(path);
  std::filesystem::remove(again);
}

TEST(Stamps, CovarianceRoundTripAtEpochKeepsEveryNanosecond) {
  std::vector<PoseCovariance> covs;
  for (int k = 0; k < 50; ++k) {
    PoseCovariance c;
    c.t = static_cast<double>(k * 66666667LL) / 1e9;  // a 15 Hz camera, ns-rounded
    c.P_pos = dvio::Mat3::Identity() * (1e-4 * (k + 1));
    c.P_rot = dvio::Mat3::Identity() * 1e-6;
    covs.push_back(c);
  }
  const std::string path = tmpPath("rt.cov.csv");
  dvio::writeCovarianceCsv(path, covs, kEuroc);
  const std::vector<std::string> text = firstColumn(path, ',');
  ASSERT_EQ(text.size(), covs.size());
  for (size_t k = 0; k < text.size(); ++k)
    EXPECT_EQ(text[k], byHand(kEuroc + static_cast<std::int64_t>(k) * 66666667LL));
  const std::vector<PoseCovariance> back = dvio::readCovarianceCsv(path, kEuroc);
  ASSERT_EQ(back.size(), covs.size());
  for (size_t k = 0; k < back.size(); ++k) {
    EXPECT_EQ(dvio::secondsToNs(back[k].t), static_cast<std::int64_t>(k) * 66666667LL);
    EXPECT_DOUBLE_EQ(back[k].P_pos(1, 1), covs[k].P_pos(1, 1));
  }
  std::filesystem::remove(path);
}

TEST(Stamps, StampsOneNanosecondApartStillIncreaseAndBadOnesNameTheLine) {
  const std::string path = tmpPath("ns.tum");
  std::ofstream(path) << "# t x y z qx qy qz qw\n1403715273.000000001 0 0 0 0 0 0 1\n"
                         "1403715273.000000002 0 0 0 0 0 0 1\n";
  const auto poses = dvio::readTum(path, 1403715273000000000);
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(dvio::secondsToNs(poses[1].t - poses[0].t), 1);
  std::ofstream(path) << "1403715273.000000002 0 0 0 0 0 0 1\n1403715273.000000002 0 0 0 0 0 0 1\n";
  try {
    dvio::readTum(path);
    ADD_FAILURE() << "equal stamps were accepted";
  } catch (const dvio::InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path + ":2: timestamps must increase (1403715273.000000002 after "
                                                "1403715273.000000002)."),
              std::string::npos)
        << e.what();
  }
  std::filesystem::remove(path);
}

}  // namespace
