// The enhancer on the icewater scenario (issue 6, "Checked by"): the whole filter (case 1 of
// Table I: DVL, pressure, visual MSCKF, keyframes, enhancement) runs in process on the first
// minutes of the synthetic under-ice run, the enhancer logs every feature's anchor depth before
// (z_b, triangulated) and after (z_a, from the DVL cloud), and both are compared with the true depth:
// the ray from the true anchor camera through the feature's measured normalized coordinate, cast
// against the simulator's ice surface.  The enhanced depth must be the better one (medians).
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "dvio/runtime/config.hpp"
#include "dvio/runtime/estimator.hpp"
#include "dvio/sim/simulator.hpp"

namespace fs = std::filesystem;

namespace {

struct Row {
  long id = 0;
  double t = 0, u = 0, v = 0, z_b = 0, z_a = 0;
  std::string verdict;
};

std::vector<Row> readDepthLog(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::vector<std::string> c;
    for (std::string s; std::getline(ss, s, ',');) c.push_back(s);
    if (c.size() != 7) continue;
    Row r;
    r.id = std::stol(c[0]);
    r.t = std::stod(c[1]);
    r.u = std::stod(c[2]);
    r.v = std::stod(c[3]);
    r.z_b = std::stod(c[4]);
    r.z_a = std::stod(c[5]);
    r.verdict = c[6];
    rows.push_back(r);
  }
  return rows;
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  const size_t n = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(n), v.end());
  return v[n];
}

TEST(EnhancerIcewater, EnhancedDepthIsCloserToTheIceThanTriangulatedDepth) {
  const std::string scenario_dir = std::string(DVIO_SOURCE_DIR) + "/configs/scenarios";
  // 3 minutes keep the test in seconds; DVIO_ENHANCER_E2E_DURATION=0 runs the whole scenario and
  // DVIO_ENHANCER_E2E_SEED another seed (for docs and reports, not CI).
  const char* env_d = std::getenv("DVIO_ENHANCER_E2E_DURATION");
  const char* env_s = std::getenv("DVIO_ENHANCER_E2E_SEED");
  const std::string duration = env_d ? env_d : "180", seed = env_s ? env_s : "1";
  const fs::path dir = fs::temp_directory_path() / ("dvio_enhancer_icewater_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string log = (dir / "depths.csv").string(), cfg_path = (dir / "case01.yaml").string();
  std::ofstream(cfg_path) << "init: { type: dvl_imu_init }\n"
                             "plugins:\n"
                             "  dvl_velocity: {}\n"
                             "  pressure: {}\n"
                             "  visual_msckf: {}\n"
                             "  keyframe: {}\n"
                             "  dvl_enhancer: { depth_log: '"
                          << log << "' }\n";

  // The run: in-process synthetic data with simulated feature tracks.
  dvio::Dataset ds = dvio::sim::syntheticDataset(
      "icewater", {{"seed", seed}, {"duration", duration}, {"camera", "features"}}, {scenario_dir});
  const dvio::DatasetMeta meta = ds.meta;
  dvio::StderrLogger logger(dvio::LogLevel::Warn);
  dvio::RunSummary sum;
  {
    dvio::Estimator est(dvio::loadRunConfig(cfg_path, {}), logger);
    est.open(std::move(ds));
    sum = est.run();
  }  // plugins finish and close the log
  ASSERT_TRUE(sum.ok) << sum.failure;

  // The truth: the same world and trajectory (deterministic given the scenario and seed).
  const dvio::sim::Simulator sim(
      dvio::sim::loadScenario(scenario_dir + "/icewater.yaml", {"seed=" + seed, "duration=" + duration}));
  const dvio::Mat3 R_CtoI = meta.imu_T_cam.R();
  const dvio::Vec3 p_CinI = meta.imu_T_cam.p;

  std::vector<double> err_b_enh, err_a_enh, err_b_all;
  long enhanced = 0, considered = 0;
  for (const Row& r : readDepthLog(log)) {
    if (!std::isfinite(r.z_b) || !std::isfinite(r.u)) continue;
    const dvio::StampedPose gt = sim.trajectory().pose(r.t);
    const dvio::Mat3 R_CtoG = gt.q.toRotationMatrix() * R_CtoI;
    const dvio::Vec3 C = gt.p + gt.q.toRotationMatrix() * p_CinI;
    const dvio::Vec3 dir_G = (R_CtoG * dvio::Vec3(r.u, r.v, 1.0)).normalized();
    const auto hit = sim.world().ice.cast(C, dir_G);
    if (!hit || hit->hole) continue;
    const double z_true = (R_CtoG.transpose() * (hit->point - C)).z();
    ++considered;
    err_b_all.push_back(std::abs(r.z_b - z_true));
    if (r.verdict == "enhanced") {
      ++enhanced;
      err_b_enh.push_back(std::abs(r.z_b - z_true));
      err_a_enh.push_back(std::abs(r.z_a - z_true));
    }
  }
  const double med_b = median(err_b_enh), med_a = median(err_a_enh), med_all = median(err_b_all);
  std::printf("icewater seed %s, duration %s s: %ld features, %ld enhanced; median |depth error| triangulated %.4f m "
              "(all features %.4f m), enhanced %.4f m\n",
              seed.c_str(), duration.c_str(), considered, enhanced, med_b, med_all, med_a);
  RecordProperty("features", static_cast<int>(considered));
  RecordProperty("enhanced", static_cast<int>(enhanced));
  RecordProperty("median_error_triangulated_mm", static_cast<int>(std::lround(1000 * med_b)));
  RecordProperty("median_error_enhanced_mm", static_cast<int>(std::lround(1000 * med_a)));
  ASSERT_GE(enhanced, 30);
  EXPECT_LT(med_a, med_b);
  fs::remove_all(dir);
}

}  // namespace
