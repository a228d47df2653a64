// Time sanity before a run (issue 13.6): streams that cannot share the IMU's clock.
#include <gtest/gtest.h>

#include "dvio/error.hpp"
#include "dvio/runtime/time_sanity.hpp"

using namespace dvio;

namespace {
std::string errorOf(const StreamSpan& imu, const std::vector<StreamSpan>& others) {
  try {
    checkStreamTimes(imu, others);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(TimeSanity, OverlappingStreamsInSecondsPass) {
  const StreamSpan imu{"imu.csv", 1403636579.76, 1403636661.0, 8000};
  EXPECT_EQ(errorOf(imu, {{"dvl.csv", 1403636580.0, 1403636660.0, 320}, {"camera.csv", 1403636579.8, 1403636661.0, 1600}}),
            "");
  // A stream that starts late or ends early still overlaps; an empty one is not judged.
  const StreamSpan sim{"imu.csv", 0.0, 60.0, 12000};
  EXPECT_EQ(errorOf(sim, {{"pressure.csv", 30.0, 90.0, 100}, {"features.csv", 0, 0, 0}}), "");
}

TEST(TimeSanity, NanosecondsBesideSecondsAreNamed) {
  const StreamSpan imu{"imu.csv", 1403636579.76, 1403636661.0, 8000};
  EXPECT_EQ(errorOf(imu, {{"camera.csv", 1403636579763555584.0, 1403636661013555712.0, 1600}}),
            "camera.csv: 1.40363657976356e+18 .. 1.40363666101356e+18 s: its stamps are about 1e9 times the IMU's (imu.csv: "
            "1403636579.76 .. 1403636661 s); is one file in nanoseconds and the other in seconds? Every file "
            "must be in seconds on one clock (docs/dataset.md).");
  // Milliseconds on a clock starting at 0 overlap the IMU's span but stretch 1000 times beyond it.
  const StreamSpan sim{"imu.csv", 0.0, 60.0, 12000};
  EXPECT_NE(errorOf(sim, {{"dvl.csv", 0.0, 60000.0, 240}}).find("about 1e3 times the IMU's"), std::string::npos);
  EXPECT_NE(errorOf(sim, {{"dvl.csv", 0.0, 60.0e6, 240}}).find("in microseconds"), std::string::npos);
}

TEST(TimeSanity, DisjointSpansAreNamed) {
  const StreamSpan imu{"imu.csv", 0.0, 60.0, 12000};
  EXPECT_EQ(errorOf(imu, {{"dvl.csv", 100.0, 160.0, 240}}),
            "dvl.csv: 100 .. 160 s: its stamps do not overlap the IMU's (imu.csv: 0 .. 60 s); every file must be on one "
            "clock (docs/dataset.md).");
  // A factor that is not a power of 1000 is only a clock mismatch.
  EXPECT_NE(errorOf(imu, {{"dvl.csv", 6000.0, 6100.0, 240}}).find("do not overlap"), std::string::npos);
}

TEST(TimeSanity, StampsTooLargeForDoublePrecisionAreNamed) {
  // 3e13 s: a double steps by 3.9 ms there, 39 % of a 100 Hz IMU's period.
  const StreamSpan imu{"imu.csv", 3e13, 3e13 + 20.0, 2001};
  EXPECT_EQ(errorOf(imu, {}),
            "imu.csv: 30000000000000 .. 30000000000020 s: stamps of 3e+13 s resolve only 0.00391 s in double precision, "
            "39 % of the IMU period (0.01 s); subtract a time base from every file (docs/dataset.md).");
  // A Unix-epoch clock in seconds resolves 0.24 us: fine for a 1 kHz IMU.
  EXPECT_EQ(errorOf({"imu.csv", 1.7e9, 1.7e9 + 60.0, 60001}, {}), "");
}

TEST(TimeSanity, SilenceThresholdIsTenMedianPeriodsWithAFloor) {
  // 4 Hz with one late sample: the median ignores it.
  EXPECT_DOUBLE_EQ(silenceThreshold({0.25, 0.25, 0.25, 3.0, 0.25}), 2.5);
  EXPECT_DOUBLE_EQ(silenceThreshold({0.01, 0.01, 0.01}), 1.0);            // 100 Hz: the 1 s floor
  EXPECT_DOUBLE_EQ(silenceThreshold({0.01, 0.01, 0.01}, 10.0, 0.0), 0.1);  // the IMU's rule: no floor
  EXPECT_DOUBLE_EQ(silenceThreshold({}), 1.0);
}
