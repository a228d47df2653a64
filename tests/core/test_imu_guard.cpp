// The IMU guard as it streams (issue 17 item 3 on issue 12's streaming sources): implausible
// samples are dropped and named with their data row, gaps are reported with their span, and the
// reader looks ahead a bounded number of samples only (memory flat in the run's length).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "dvio/error.hpp"
#include "dvio/runtime/estimator.hpp"
#include "dvio/runtime/imu_guard.hpp"

namespace {

using dvio::ImuSample;

std::vector<ImuSample> steady(int n, double rate) {
  std::vector<ImuSample> v(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    v[static_cast<size_t>(i)].t = i / rate;
    v[static_cast<size_t>(i)].a = dvio::Vec3(0, 0, 9.81);
  }
  return v;
}

/// Counts how far the guard has read its inner reader.
class CountingReader final : public dvio::ImuReader {
 public:
  CountingReader(const std::vector<ImuSample>* v, long* reads) : v_(v), reads_(reads) {}
  bool next(ImuSample& s) override {
    if (i_ >= v_->size()) return false;
    s = (*v_)[i_++];
    ++*reads_;
    return true;
  }

 private:
  const std::vector<ImuSample>* v_;
  long* reads_;
  size_t i_ = 0;
};

TEST(ImuGuard, StreamedSpikeIsDroppedAndNamedWithItsRow) {
  std::vector<ImuSample> v = steady(1000, 200.0);
  v[300].w = dvio::Vec3(1e6, 0, 0);  // data row 301
  dvio::StderrLogger log(dvio::LogLevel::Off);
  dvio::ImuGuardStats st;
  dvio::ImuLimits limits;
  auto r = dvio::guardedImuReader(dvio::vectorImuReader(&v), limits, false, "imu.csv", log, &st);
  std::vector<double> times;
  ImuSample s;
  while (r->next(s)) times.push_back(s.t);
  ASSERT_EQ(times.size(), 999u);
  EXPECT_DOUBLE_EQ(times[299], 299 / 200.0);
  EXPECT_DOUBLE_EQ(times[300], 301 / 200.0);  // 300 is gone
  EXPECT_EQ(st.rejected, 1);
  EXPECT_EQ(st.gaps, 0);  // one missing sample is no gap
  ASSERT_FALSE(log.history().empty());
  EXPECT_NE(log.history().front().find("imu.csv, data row 301: sample at t = 1.500000 s rejected: an angular rate"),
            std::string::npos)
      << log.history().front();
}

TEST(ImuGuard, GapIsReportedWithItsSpanOrStopsTheRun) {
  std::vector<ImuSample> v = steady(4000, 200.0);
  v.erase(v.begin() + 2000, v.begin() + 3990);  // silent from 9.995 s to 19.95 s
  dvio::StderrLogger log(dvio::LogLevel::Off);
  dvio::ImuGuardStats st;
  auto r = dvio::guardedImuReader(dvio::vectorImuReader(&v), dvio::ImuLimits{}, false, "imu.csv", log, &st);
  ImuSample s;
  long n = 0;
  while (r->next(s)) ++n;
  EXPECT_EQ(n, 2010);
  EXPECT_EQ(st.gaps, 1);
  EXPECT_NEAR(st.longest_gap, 3990 / 200.0 - 1999 / 200.0, 1e-9);
  bool named = false;
  for (const auto& l : log.history())
    named = named || l.find("imu.csv: the IMU is silent from t = 9.995000 s to t = 19.950000 s (9.955 s, 1991 "
                            "periods of 0.005 s)") != std::string::npos;
  EXPECT_TRUE(named);

  dvio::ImuGuardStats st2;
  auto stop = dvio::guardedImuReader(dvio::vectorImuReader(&v), dvio::ImuLimits{}, true, "imu.csv", log, &st2);
  try {
    while (stop->next(s)) {
    }
    FAIL() << "no error at the gap";
  } catch (const dvio::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("the IMU is silent from t = 9.995000 s"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("the run stops (filter.imu_gap: stop)."), std::string::npos) << e.what();
  }
}

TEST(ImuGuard, LooksAheadOnlyABoundedNumberOfSamples) {
  const std::vector<ImuSample> v = steady(100000, 200.0);
  long reads = 0;
  dvio::StderrLogger log(dvio::LogLevel::Off);
  dvio::ImuGuardStats st;
  auto r = dvio::guardedImuReader(std::make_unique<CountingReader>(&v, &reads), dvio::ImuLimits{}, false, "imu.csv",
                                  log, &st);
  ImuSample s;
  ASSERT_TRUE(r->next(s));
  EXPECT_EQ(s.t, 0.0);
  EXPECT_LE(reads, 51);  // the period's estimate, not the recording
  for (int i = 0; i < 999; ++i) ASSERT_TRUE(r->next(s));
  EXPECT_EQ(reads, 1000);
}

}  // namespace
