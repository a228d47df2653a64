// Simulator benchmarks: one whole generation of the 20-minute icewater scenario (features mode,
// in memory and written to disk, as `dvio sim` does), and the per-call cost of its parts.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "dvio/sources/folder.hpp"
#include "dvio/sim/scenario.hpp"
#include "dvio/sim/simulator.hpp"

namespace {

using namespace dvio;
using namespace dvio::sim;

std::string scenarioFile() { return std::string(DVIO_SOURCE_DIR) + "/configs/scenarios/icewater.yaml"; }

void countStreams(benchmark::State& state, const Dataset& ds, double seconds) {
  size_t obs = 0;
  for (const auto& m : ds.streams.at(mtype::kFeatures)) obs += static_cast<const FeatureFrame&>(*m).observations.size();
  state.counters["sim_s"] = seconds;
  state.counters["imu"] = static_cast<double>(ds.imu.size());
  state.counters["frames"] = static_cast<double>(ds.streams.at(mtype::kFeatures).size());
  state.counters["observations"] = static_cast<double>(obs);
}

/// Everything `dvio sim --camera features` does in memory: world, trajectory, all sensors.
void BM_IcewaterFeaturesGenerate(benchmark::State& state) {
  double te = 0.0;
  for (auto _ : state) {
    const Simulator sim(loadScenario(scenarioFile(), {"camera.mode=features"}));
    Dataset ds = sim.generate();
    te = sim.endTime();
    benchmark::DoNotOptimize(ds.imu.data());
    state.PauseTiming();
    countStreams(state, ds, te);
    state.ResumeTiming();
  }
}
BENCHMARK(BM_IcewaterFeaturesGenerate)->Unit(benchmark::kSecond)->Iterations(1);

/// The same plus writing the dataset folder (CSV files, ground truth).
void BM_IcewaterFeaturesGenerateAndWrite(benchmark::State& state) {
  const std::string dir = std::string(DVIO_BENCH_TMP) + "/icewater_features";
  for (auto _ : state) {
    const Simulator sim(loadScenario(scenarioFile(), {"camera.mode=features"}));
    writeDatasetDirectory(sim.generate(), dir);
  }
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
}
BENCHMARK(BM_IcewaterFeaturesGenerateAndWrite)->Unit(benchmark::kSecond)->Iterations(1);

void BM_PlannedTrajectoryState(benchmark::State& state) {
  const PlannedTrajectory tr(loadScenario(scenarioFile()).trajectory);
  double t = 0.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(tr.state(t));
    t += 0.01;
    if (t > tr.endTime()) t = 0.0;
  }
}
BENCHMARK(BM_PlannedTrajectoryState);

void BM_DvlPing(benchmark::State& state) {
  const ScenarioParams sc = loadScenario(scenarioFile(), {"camera.mode=none"});
  const Simulator sim(sc);
  const DvlSimulator dvl(sc.dvl, iceRayCaster(sim.world().ice));
  std::mt19937_64 rng(1);
  double t = 100.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(dvl.measure(sim.trajectory().state(t), rng));
    t += 0.25;
    if (t > sim.endTime()) t = 100.0;
  }
}
BENCHMARK(BM_DvlPing);

void BM_FeatureFrame(benchmark::State& state) {
  const Simulator sim(loadScenario(scenarioFile(), {"camera.mode=features"}));
  std::mt19937_64 rng(1);
  double t = 100.0;
  for (auto _ : state) {
    const KinematicState s = sim.trajectory().state(t);
    benchmark::DoNotOptimize(sim.world().camera.observe(s.q, s.p, rng));
    t += 1.0 / 15.0;
    if (t > sim.endTime()) t = 100.0;
  }
}
BENCHMARK(BM_FeatureFrame);

}  // namespace

BENCHMARK_MAIN();
