// Event loop: merges streams in processing-time order, propagates to each measurement, drops
// late measurements with one warning, reports dropouts, writes poses at the output rate.
#include <gtest/gtest.h>

#include <cstdlib>

#include "dvio/runtime/estimator.hpp"

using namespace dvio;

namespace {
Dataset staticDataset(double duration) {
  Dataset ds;
  ds.source = "test:static";
  for (int i = 0; i <= static_cast<int>(duration * 100); ++i) {
    ImuSample s;
    s.t = i * 0.01;
    s.a = Vec3(0, 0, 9.80733);
    ds.imu.push_back(s);
  }
  auto& dvl = ds.streams["dvl"];
  for (int i = 0; i <= static_cast<int>(duration * 4); ++i) {
    const double t = i * 0.25;
    if (t > 10.0 && t < 20.0) continue;  // a 10 s dropout
    dvl.push_back(std::make_shared<DvlVelocity>(t, Vec3::Zero(), true));
  }
  auto& pr = ds.streams["pressure"];
  for (int i = 0; i <= static_cast<int>(duration * 2); ++i)
    pr.push_back(std::make_shared<PressureReading>(i * 0.5 + 0.01, 101325.0));
  return ds;
}

RunConfig config(const std::vector<std::string>& sets) {
  ConfigNode root = parseConfigText(
      "init: { type: testinit, after: 1.0 }\n"
      "plugins:\n"
      "  a: { type: testsensor, stream: dvl }\n"
      "  b: { type: testsensor, stream: pressure, time_shift: -0.3 }\n"
      "output: { rate: 10 }\n",
      "test.yaml");
  for (const auto& s : sets) applyOverride(root, s);
  return interpretRunConfig(root, "test.yaml");
}

class EventLoop : public ::testing::Test {
 protected:
  void SetUp() override { setenv("DVIO_PLUGIN_PATH", DVIO_TEST_BUILD_DIR "/test_plugins", 1); }
  void TearDown() override { unsetenv("DVIO_PLUGIN_PATH"); }
};
}  // namespace

TEST_F(EventLoop, DispatchesInOrderAtTheProcessingTime) {
  StderrLogger log(LogLevel::Off);
  Estimator est(config({}), log);
  est.open(staticDataset(30.0));
  const RunSummary s = est.run();
  ASSERT_TRUE(s.ok) << s.failure;
  EXPECT_EQ(s.init_method, "test");
  EXPECT_NEAR(s.init_time, 1.0, 1e-9);
  // DVL: 121 samples minus the 39 in (10, 20), minus those before t = 1 s (t = 0, .25, .5, .75).
  EXPECT_EQ(s.report.at("a.count"), 121 - 39 - 4);
  EXPECT_EQ(s.report.at("a.max_time_error"), 0.0);
  EXPECT_EQ(s.report.at("a.out_of_order"), 0.0);
  // Pressure processed 0.3 s early: samples with t - 0.3 >= 1 s.
  EXPECT_EQ(s.report.at("b.count"), 61 - 3);
  EXPECT_EQ(s.report.at("b.max_time_error"), 0.0);
  EXPECT_EQ(s.streams.at("a/dvl").gaps, 1);
  // Static vehicle: the estimate stays at the origin.
  EXPECT_LT(s.trajectory.back().p.norm(), 1e-6);
  // 10 Hz poses from t = 1 to t = 30.
  EXPECT_NEAR(static_cast<double>(s.trajectory.size()), 291.0, 1.0);
  bool gap_logged = false;
  for (const auto& l : log.history())
    gap_logged = gap_logged || l.find("'dvl' went silent at t = 10.00 s and came back at t = 20.00 s") != std::string::npos;
  EXPECT_TRUE(gap_logged) << [&] {
    std::string all;
    for (const auto& l : log.history()) all += l + "\n";
    return all;
  }();
}

TEST_F(EventLoop, LateMeasurementsAreDroppedCountedAndWarnedOnce) {
  StderrLogger log(LogLevel::Off);
  Dataset ds = staticDataset(5.0);
  // Two pressure samples stamped out of order: older than the state when they come up.
  auto& pr = ds.streams["pressure"];
  pr.insert(pr.begin() + 6, std::make_shared<PressureReading>(2.3, 101325.0));  // after t = 2.51
  pr.insert(pr.begin() + 9, std::make_shared<PressureReading>(3.2, 101325.0));  // after t = 3.51
  Estimator est(config({"plugins.b.time_shift=0.0"}), log);
  est.open(std::move(ds));
  const RunSummary s = est.run();
  ASSERT_TRUE(s.ok);
  EXPECT_EQ(s.streams.at("b/pressure").dropped_late, 2);
  int warnings = 0;
  for (const auto& l : log.history()) warnings += l.find("dropped a 'pressure' measurement") != std::string::npos;
  EXPECT_EQ(warnings, 1);
}

TEST_F(EventLoop, AFailedRunStillReportsThePluginStatistics) {
  StderrLogger log(LogLevel::Off);
  Estimator est(config({"plugins.a.fail_at=5.0"}), log);
  est.open(staticDataset(30.0));
  const RunSummary s = est.run();
  ASSERT_FALSE(s.ok);
  EXPECT_NEAR(s.fail_time, 5.0, 1e-9);
  EXPECT_EQ(s.failure, "test failure");
  // DVL samples at 1.00, 1.25, ..., 4.75 s were processed before the failure at 5 s.
  EXPECT_EQ(s.report.at("a.count"), 16);
  EXPECT_TRUE(s.report.count("b.count"));
}

TEST_F(EventLoop, WarnsOnlyWhenNothingReachesAPlugin) {
  StderrLogger log(LogLevel::Info);
  // missing_streams: idle, or c (whose only stream is absent) would make the case not applicable.
  Estimator est(config({"plugins.a.also=camera", "plugins.c={type: testsensor, stream: heading}",
                        "missing_streams=idle"}),
                log);
  est.open(staticDataset(3.0));
  ASSERT_TRUE(est.run().ok);
  std::string warn_a, warn_c, info_a;
  for (const auto& l : log.history()) {
    if (l.find("has no 'camera' measurements") != std::string::npos) (l.find("receive nothing") == std::string::npos ? info_a : warn_a) = l;
    if (l.find("has no 'heading' measurements; this plugin will receive nothing") != std::string::npos) warn_c = l;
  }
  EXPECT_FALSE(info_a.empty());  // a still gets its DVL: a note, not a warning
  EXPECT_TRUE(warn_a.empty()) << warn_a;
  EXPECT_FALSE(warn_c.empty());
}

TEST_F(EventLoop, ACaseWithAPluginNoneOfWhoseStreamsExistsIsNotApplicable) {
  // Issue 26: c subscribes only to 'heading', which the recording lacks; a, with one of its two
  // streams present, applies.  The refusal comes at open(), before anything runs.
  StderrLogger log(LogLevel::Off);
  Estimator est(config({"plugins.a.also=camera", "plugins.c={type: testsensor, stream: heading, also: camera}"}), log);
  try {
    est.open(staticDataset(3.0));
    FAIL() << "open() accepted a case whose plugin 'c' has none of its streams";
  } catch (const NotApplicableError& e) {
    EXPECT_EQ(e.reason, "no heading in test:static");
    EXPECT_EQ(std::string(e.what()),
              "test.yaml: the case does not apply to test:static: plugin 'c' needs a 'heading' or 'camera' stream and "
              "the recording has none (missing_streams: idle runs it with the plugin idle).");
  }
  // Without c the case applies.
  Estimator ok(config({"plugins.a.also=camera"}), log);
  EXPECT_NO_THROW(ok.open(staticDataset(3.0)));
}

TEST_F(EventLoop, PosesComeAtTheOutputRateWhenTheFramesStop) {
  // Issue 26: a plugin consuming frames sets the pose clock to its frames; when they stop (20 Hz
  // frames from 1.001 to 3.001 s of a 6 s run) the poses go on at output.rate (10 Hz, on the grid
  // from the start at 1 s) once the frame watch's threshold (10 periods, at least 1 s) has passed.
  StderrLogger log(LogLevel::Off);
  Dataset ds = staticDataset(6.0);
  auto& frames = ds.streams["features"];
  for (int i = 0; i <= 40; ++i)
    frames.push_back(std::make_shared<FeatureFrame>(i * 0.05 + 1.001, std::vector<FeatureObservation>{}));
  Estimator est(config({"plugins.v={type: testsensor, stream: features}"}), log);
  est.open(std::move(ds));
  const RunSummary s = est.run();
  ASSERT_TRUE(s.ok) << s.failure;
  size_t framed = 0, clocked = 0;
  for (size_t i = 0; i < s.trajectory.size(); ++i) {
    const double t = s.trajectory[i].t;
    if (t <= 3.001 + 1e-9) {
      ++framed;
      continue;
    }
    ++clocked;
    EXPECT_GT(t, 4.0 - 1e-9);  // nothing before the silence was known (the DVL at 4.0 s came first)
    if (s.trajectory[i - 1].t > 3.001 + 1e-9) {
      EXPECT_NEAR(t - s.trajectory[i - 1].t, 0.1, 1e-9) << t;
    }
  }
  EXPECT_EQ(framed, 42u);   // the pose at the start (1 s) and one per frame
  EXPECT_EQ(clocked, 20u);  // 4.1, 4.2, ..., 6.0 s
  EXPECT_NEAR(s.trajectory.back().t, 6.0, 1e-9);
  ASSERT_FALSE(s.warnings.empty());
  EXPECT_NE(s.warnings.front().find("no camera frame since t = 3.00 s"), std::string::npos) << s.warnings.front();
}

TEST_F(EventLoop, MissingInitializerIsAnInputError) {
  StderrLogger log(LogLevel::Off);
  Estimator est(config({"init=~"}), log);
  est.open(staticDataset(2.0));
  EXPECT_THROW(est.run(), InputError);
}

TEST_F(EventLoop, TheInitializationMergesAtTheProcessingTimeAsTheLoopDoes) {
  // Issue 25 item 3: one time rule for both phases.  The initializer takes the DVL with a time
  // offset of +0.3 s (processing time = stamp + 0.3): each sample reaches it after the IMU samples
  // up to its processing time, with the state's clock there, exactly as the loop hands the same
  // DVL to plugin 'a' (time_shift 0.3).  The initializer was merged by stamp before: it took the
  // samples of 0.0, 0.25, 0.5 and 0.75 s by t = 1 s, with the clock at their stamps.
  StderrLogger log(LogLevel::Off);
  Estimator est(config({"init.stream=dvl", "init.time_shift=0.3", "plugins.a.time_shift=0.3"}), log);
  est.open(staticDataset(30.0));
  const RunSummary s = est.run();
  ASSERT_TRUE(s.ok) << s.failure;
  EXPECT_NEAR(s.init_time, 1.0, 1e-9);
  // Due by t = 1 s: the stamps 0.0, 0.25 and 0.5 s (due 0.3, 0.55, 0.8 s); 0.75 s is due at 1.05 s.
  EXPECT_EQ(s.streams.at("init/dvl").processed, 3);
  EXPECT_EQ(s.report.at("init.max_time_error"), 0.0);
  // The last IMU sample lies at most one IMU period (10 ms) behind the processing time, never after it.
  EXPECT_GE(s.report.at("init.imu_behind_min"), 0.0);
  EXPECT_LT(s.report.at("init.imu_behind_max"), 0.01 + 1e-9);
  // The loop applies the same rule: 'a' gets its DVL at the processing time, from 0.75 s (due
  // 1.05 s) on; the three due before the initial state are dropped as such, and the last two
  // (29.75 and 30 s, due after the IMU's end at 30 s) are never due.
  EXPECT_EQ(s.report.at("a.max_time_error"), 0.0);
  EXPECT_EQ(s.streams.at("a/dvl").before_init, 3);
  EXPECT_EQ(s.report.at("a.count"), 121 - 39 - 3 - 2);
}
