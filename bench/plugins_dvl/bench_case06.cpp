// Case 6 benchmarks (issue 4; docs/performance.md): the DVL and pressure measurement models, the
// DVL-aided alignment of a 20 s window, and the whole case-6 run (configs/case06.yaml: IMU + DVL +
// pressure) on the 20-minute icewater scenario, reported as a real-time factor (data seconds per
// wall second; the target is at least 500x on one core).  The dataset is generated once, outside
// the timed loop.
#include <benchmark/benchmark.h>

#include <memory>
#include <random>
#include <string>
#include <vector>

#include "dvio/runtime/config.hpp"
#include "dvio/runtime/estimator.hpp"
#include "dvio/sim/simulator.hpp"
#include "dvl_imu_init_core.hpp"
#include "dvl_velocity_model.hpp"
#include "pressure_model.hpp"

using namespace dvio;

static void BM_DvlModelAndJacobians(benchmark::State& st) {
  dvl::DvlModelInput in;
  in.R_ItoG = rotationFromRpy(0.1, -0.05, 1.2);
  in.v_G = Vec3(0.4, 0.05, -0.02);
  in.w_m = Vec3(0.01, -0.02, 0.03);
  in.R_DtoI = rotationFromRpy(0.0, 0.0, 0.785);
  in.p_ID = Vec3(0.15, 0.0, 0.2);
  in.a_m = Vec3(0.1, 0.0, 9.81);
  for (auto _ : st) {
    in.v_G.x() += 1e-12;
    benchmark::DoNotOptimize(dvl::evaluateDvl(in));
  }
}
BENCHMARK(BM_DvlModelAndJacobians);

static void BM_PressureModelAndJacobians(benchmark::State& st) {
  pressure::PressureModelInput in;
  in.R_ItoG = rotationFromRpy(0.1, -0.05, 1.2);
  in.p_I = Vec3(3.0, 1.0, -2.0);
  in.R_DtoI = rotationFromRpy(0.0, 0.0, 0.785);
  in.p_ID = Vec3(0.15, 0.0, 0.2);
  in.p_DP = Vec3(0.0, 0.05, -0.05);
  for (auto _ : st) {
    in.p_I.z() += 1e-12;
    benchmark::DoNotOptimize(pressure::evaluatePressure(in));
  }
}
BENCHMARK(BM_PressureModelAndJacobians);

// One DVL-aided alignment attempt: 20 s of 100 Hz IMU and 80 DVL samples.
static void BM_DvlAidedAlignment20s(benchmark::State& st) {
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<ImuSample> imu;
  std::vector<init::DvlSampleI> dvl;
  for (int k = 0; k <= 2000; ++k) {
    const double t = 0.01 * k;
    imu.push_back({t, Vec3(0.01 * std::sin(t), 0.002, 0.001), Vec3(0.05 * std::cos(0.3 * t), 0.0, 9.80733)});
  }
  for (int j = 0; j < 80; ++j) dvl.push_back({0.013 + 0.25 * j, Vec3(0.4 + 0.05 * n(rng), 0.05 * n(rng), 0.05 * n(rng))});
  init::DvlAidedSolver solver;
  init::DvlAidedOptions o;
  for (auto _ : st) benchmark::DoNotOptimize(solver.solve(imu.data(), imu.size(), dvl.data(), dvl.size(), o));
}
BENCHMARK(BM_DvlAidedAlignment20s)->Unit(benchmark::kMillisecond);

// The whole case-6 run on the 20-minute scenario (seed 1, no camera output needed by case 6), with
// first-estimate Jacobians (argument 1, what case 6 runs with: filter.fej auto) and without (0).
static void BM_Case06WholeRun20min(benchmark::State& st) {
  static const Dataset ds = sim::syntheticDataset("icewater", {{"seed", "1"}, {"camera", "none"}},
                                                  {std::string(DVIO_SOURCE_DIR) + "/configs/scenarios"});
  const RunConfig cfg = loadRunConfig(std::string(DVIO_SOURCE_DIR) + "/configs/case06.yaml",
                                      {"output.trajectory=~", "output.covariance=~",
                                       st.range(0) ? "filter.fej=true" : "filter.fej=false"});
  const double data_seconds = ds.imu.back().t - ds.imu.front().t;
  double wall = 0.0;
  for (auto _ : st) {
    st.PauseTiming();
    StderrLogger log(LogLevel::Off);
    auto est = std::make_unique<Estimator>(cfg, log);
    Dataset copy = ds;
    st.ResumeTiming();
    est->open(std::move(copy));
    const RunSummary s = est->run();
    if (!s.ok) st.SkipWithError(s.failure.c_str());
    wall += s.wall_seconds;
    benchmark::DoNotOptimize(s.trajectory.data());
  }
  st.counters["data_s"] = data_seconds;
  st.counters["realtime_factor"] = data_seconds * static_cast<double>(st.iterations()) / wall;
}
BENCHMARK(BM_Case06WholeRun20min)->Arg(1)->Arg(0)->ArgName("fej")->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK_MAIN();
