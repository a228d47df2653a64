// dvio::GapDetector (dvio/gap_detector.hpp), the one gap detector of the kernel's stream watch and
// of a plugin's usable-sample watch (dvl_velocity).
#include <gtest/gtest.h>

#include "dvio/gap_detector.hpp"

TEST(GapDetector, ReportsAGapLongerThanTheThresholdWhenTheStreamComesBack) {
  dvio::GapDetector g(1.0);
  EXPECT_FALSE(g.sample(0.0));
  EXPECT_FALSE(g.sample(0.5));
  EXPECT_FALSE(g.sample(1.5));  // exactly 1 s: not a gap
  const auto gap = g.sample(4.0);
  ASSERT_TRUE(gap);
  EXPECT_DOUBLE_EQ(gap->from, 1.5);
  EXPECT_DOUBLE_EQ(gap->to, 4.0);
  EXPECT_DOUBLE_EQ(gap->length, 2.5);
  EXPECT_FALSE(g.sample(4.2));
  EXPECT_TRUE(g.sample(5.7));
  EXPECT_EQ(g.gaps(), 2);
  EXPECT_DOUBLE_EQ(g.longest(), 2.5);
}

TEST(GapDetector, SaysOncePerSilenceWhenItStartsAndTheNextSampleEndsIt) {
  dvio::GapDetector g(1.0);
  EXPECT_FALSE(g.silentSince(5.0)) << "no sample yet: nothing to be silent after";
  g.sample(0.0);
  EXPECT_FALSE(g.silentSince(0.9));
  EXPECT_TRUE(g.silentSince(1.2));
  EXPECT_FALSE(g.silentSince(1.5)) << "once per silence";
  EXPECT_TRUE(g.silent());
  const auto gap = g.sample(1.6);  // 1.6 s after the last usable sample
  ASSERT_TRUE(gap);
  EXPECT_DOUBLE_EQ(gap->length, 1.6);
  EXPECT_FALSE(g.silent());
  EXPECT_FALSE(g.silentSince(2.0));
}
