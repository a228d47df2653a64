// Issue 13 item 1 through the kernel: the initializer on the real EuRoC fixture with the shipped
// case 8 config (no --set), and its stream selection (case 8 ignores DVL and pressure even when the
// dataset has them; the run summary says which streams it used).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "dvio/runtime/config.hpp"
#include "dvio/runtime/dataset_io.hpp"
#include "dvio/runtime/estimator.hpp"
#include "dvio/sim/synthetic_scheme.hpp"
#include "dvl_imu_init_core.hpp"
#include "case_config.hpp"
#include "euroc_fixture.hpp"

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

using dvio::test::caseConfig;
using dvio::test::joined;

TEST(InitE2e, EurocCase08StartsByTheStaticMethodWithinTwoSeconds) {
  if (!dvio::test::eurocFixturePresent()) GTEST_SKIP() << "EuRoC fixture not found at " << dvio::test::eurocFixtureDir();
  dvio::Dataset ds = dvio::test::eurocFixtureDataset(true);
  const double t0 = ds.imu.front().t;
  // The initialization is what is checked: 6 s of data (the images end at 4.7 s).
  while (ds.imu.back().t > t0 + 6.0) ds.imu.pop_back();
  dvio::StderrLogger log(dvio::LogLevel::Off);
  dvio::Estimator est(caseConfig("case08"), log);
  est.open(dvio::Dataset(ds));
  const dvio::RunSummary s = est.run();
  ASSERT_EQ(s.init_method, "static") << joined(log.history());
  EXPECT_LE(s.init_time - t0, 2.0 + 1.0 / ds.meta.imu_rate + 1e-9);
  const dvio::InitialState* st = est.initialState();
  ASSERT_NE(st, nullptr);
  const Eigen::Vector2d rp = dvio::init::rollPitchOf(st->q_ItoG.toRotationMatrix());
  const Eigen::Vector2d rp_gt = dvio::init::rollPitchOf(dvio::test::groundTruthAt(ds, st->t).q.toRotationMatrix());
  std::cout << "EuRoC static init at +" << s.init_time - t0 << " s: roll " << rp(0) / kDeg << " deg (truth "
            << rp_gt(0) / kDeg << "), pitch " << rp(1) / kDeg << " deg (truth " << rp_gt(1) / kDeg << ")\n";
  // (roll is near 180 deg on this rig: compare on the circle)
  EXPECT_LT(std::abs(std::remainder(rp(0) - rp_gt(0), 360.0 * kDeg)), 1.5 * kDeg);
  EXPECT_LT(std::abs(std::remainder(rp(1) - rp_gt(1), 360.0 * kDeg)), 1.5 * kDeg);
  // The run summary says where the IMU noise came from and which streams the initializer used.
  bool noise = false, streams = false;
  for (const auto& l : s.setup) {
    noise = noise || l.find("imu.gyro_noise = 0.00016968") != std::string::npos;
    streams = streams || l == "initializer streams: imu; ignored: dvl, pressure (no sensor plugin of this case uses them)";
  }
  EXPECT_TRUE(noise) << joined(s.setup);
  EXPECT_TRUE(streams) << joined(s.setup);
}

TEST(InitE2e, Case08IgnoresDvlAndPressureEvenWhenTheDatasetHasThem) {
  dvio::sim::registerSyntheticScheme();
  const dvio::Dataset full = dvio::openDataset("synthetic:icewater?seed=2&duration=25&camera=features");
  ASSERT_FALSE(full.streams.at(dvio::mtype::kDvl).empty());
  ASSERT_FALSE(full.streams.at(dvio::mtype::kPressure).empty());
  dvio::Dataset stripped = full;
  stripped.streams.erase(dvio::mtype::kDvl);
  stripped.streams.erase(dvio::mtype::kDvlBeams);
  stripped.streams.erase(dvio::mtype::kPressure);
  auto runOn = [](dvio::Dataset ds, const std::string& c) {
    dvio::StderrLogger log(dvio::LogLevel::Off);
    dvio::Estimator est(caseConfig(c), log);
    est.open(std::move(ds));
    return est.run();
  };
  const dvio::RunSummary a = runOn(full, "case08"), b = runOn(stripped, "case08");
  ASSERT_FALSE(a.trajectory.empty());
  EXPECT_EQ(a.init_method, b.init_method);
  EXPECT_EQ(a.init_time, b.init_time);
  ASSERT_EQ(a.trajectory.size(), b.trajectory.size());
  for (size_t i = 0; i < a.trajectory.size(); ++i) {
    ASSERT_EQ(a.trajectory[i].t, b.trajectory[i].t) << i;
    ASSERT_EQ(a.trajectory[i].p, b.trajectory[i].p) << i;
    ASSERT_EQ(a.trajectory[i].q.coeffs(), b.trajectory[i].q.coeffs()) << i;
  }
  // The check can fail: case 6 (whose initializer takes the DVL and pressure) does depend on them.
  const dvio::RunSummary c = runOn(full, "case06");
  bool uses_dvl = false;
  for (const auto& l : c.setup) uses_dvl = uses_dvl || l.rfind("initializer streams: imu, dvl (", 0) == 0;
  EXPECT_TRUE(uses_dvl) << joined(c.setup);
  EXPECT_GT(c.streams.at("init/dvl").processed, 0);
}

}  // namespace
