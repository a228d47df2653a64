// Issue 4 integration checks: configs/case06.yaml (IMU + DVL + pressure) run by the kernel on the
// in-process simulator.  DVL calibration (an injected 0.5 s delay; a 5% scale error) and a 30 s
// DVL dropout.
//
// Calibration needs excitation: the icewater plan's first minutes are a hover and a slow rise,
// from which the filter itself reports sigma(t_d) = 0.10 s after 120 s.  The calibration checks
// therefore run the scenario with its attitude and sway/heave oscillations enlarged (a
// "calibration manoeuvre"; scenario keys of configs/scenarios/icewater.yaml).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "dvio/runtime/config.hpp"
#include "dvio/runtime/dataset_io.hpp"
#include "dvio/runtime/estimator.hpp"
#include "dvio/sim/synthetic_scheme.hpp"

namespace {

using dvio::RunSummary;

const std::string kAttitudeExcitation =
    "&trajectory.roll.amplitude_deg=10&trajectory.roll.period=5&trajectory.pitch.amplitude_deg=8"
    "&trajectory.pitch.period=6";
const std::string kExcitation = kAttitudeExcitation +
                                "&trajectory.sway.amplitude=0.5&trajectory.sway.period=8"
                                "&trajectory.heave.amplitude=0.2&trajectory.heave.period=6";

struct CaseRun {
  RunSummary summary;
  std::vector<std::string> log;
  bool logged(const std::string& s) const {
    for (const auto& l : log)
      if (l.find(s) != std::string::npos) return true;
    return false;
  }
};

CaseRun runCase06(const std::string& dataset, std::vector<std::string> sets) {
  dvio::sim::registerSyntheticScheme();
  sets.push_back("dataset=" + dataset);
  sets.push_back("output.trajectory=~");
  sets.push_back("output.covariance=~");
  const dvio::RunConfig cfg = dvio::loadRunConfig(std::string(DVIO_SOURCE_DIR) + "/configs/case06.yaml", sets);
  dvio::StderrLogger log(dvio::LogLevel::Off);
  dvio::Estimator est(cfg, log);
  est.open();
  CaseRun r;
  r.summary = est.run();
  r.log = log.history();
  return r;
}

double report(const RunSummary& s, const std::string& key) {
  const auto it = s.report.find(key);
  return it == s.report.end() ? std::nan("") : it->second;
}

TEST(DvlE2E, TimeOffsetOfHalfASecondIsEstimatedWithin20msAfter120s) {
  // dvl_delay = 0.5: stamps lag the time of validity by 0.5 s, i.e. t_d = -0.5 (t_IMU = t_DVL + t_d).
  // rest_at_start=0: the excitation starts at t = 0, so the start is a moving one.
  const CaseRun r = runCase06("synthetic:icewater?seed=3&duration=142&camera=none&dvl_delay=0.5&trajectory.rest_at_start=0" +
                                  kExcitation,
                          {"plugins.dvl_velocity.estimate_time_offset=true", "plugins.dvl_velocity.time_offset=0",
                           "plugins.dvl_velocity.sigma_time_offset=1.0"});
  ASSERT_TRUE(r.summary.ok) << r.summary.failure;
  // The manoeuvre starts moving: the DVL-aided initialization takes the first 20 s.
  EXPECT_EQ(r.summary.init_method, "dvl-aided");
  EXPECT_GE(r.summary.end_time - r.summary.init_time, 119.9);
  const double td = report(r.summary, "dvl_velocity.time_offset_s");
  EXPECT_NEAR(td, -0.5, 0.02);
  EXPECT_LT(report(r.summary, "dvl_velocity.time_offset_sigma_s"), 0.02);
}

TEST(DvlE2E, ScaleErrorOfFivePercentIsEstimatedWithinHalfAPercent) {
  // Scale shows in velocity changes (IMU) against DVL velocities, and vertically against the
  // pressure depth: a wider sway and heave than for the time offset, and 10 minutes (sigma 0.2%;
  // seeds 1-8 all land within 0.5%).
  const CaseRun r = runCase06("synthetic:icewater?seed=1&duration=620&camera=none&dvl.scale=1.05" + kAttitudeExcitation +
                                  "&trajectory.sway.amplitude=1.0&trajectory.sway.period=10"
                                  "&trajectory.heave.amplitude=0.4&trajectory.heave.period=8",
                          {"plugins.dvl_velocity.estimate_scale=true"});
  ASSERT_TRUE(r.summary.ok) << r.summary.failure;
  EXPECT_GE(r.summary.end_time - r.summary.init_time, 599.9);
  EXPECT_NEAR(report(r.summary, "dvl_velocity.scale"), 1.05, 0.005);
  EXPECT_LT(report(r.summary, "dvl_velocity.scale_sigma"), 0.005);
}

TEST(DvlE2E, ThirtySecondDvlDropoutIsSurvivedReportedAndGrowsTheCovariance) {
  const CaseRun r = runCase06("synthetic:icewater?seed=1&duration=200&camera=none&dropouts.dvl=[[100,130]]", {});
  ASSERT_TRUE(r.summary.ok) << r.summary.failure;
  EXPECT_NEAR(r.summary.end_time, 200.0, 0.1);
  EXPECT_TRUE(r.logged("'dvl' went silent at t = 99.75 s and came back at t = 130.25 s"));
  EXPECT_EQ(report(r.summary, "dvl_velocity.silent_gaps"), 1.0);
  EXPECT_NEAR(report(r.summary, "dvl_velocity.longest_gap_s"), 30.5, 1e-9);
  // Horizontal position sigma at a given time.
  auto sigmaXY = [&](double t) {
    const dvio::PoseCovariance* best = nullptr;
    for (const auto& c : r.summary.covariances)
      if (!best || std::abs(c.t - t) < std::abs(best->t - t)) best = &c;
    return std::sqrt(best->P_pos(0, 0) + best->P_pos(1, 1));
  };
  const double before = sigmaXY(70.0), start = sigmaXY(99.7), end = sigmaXY(130.2), after = sigmaXY(140.0);
  // It grows in the gap, much faster than in the 30 s before it, and shrinks once the DVL is back.
  EXPECT_GT(end, 3.0 * start);
  EXPECT_GT(end - start, 5.0 * (start - before));
  EXPECT_LT(after, end);
}

}  // namespace
