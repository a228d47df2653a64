// Cost of the simulated camera and ice (issue 3: render mode <= 10 ms per 808x620 frame, measured
// on one thread and on all cores as `dvio sim` renders; features mode fast enough for the 20-minute
// scenario in < 30 s).
//   ninja -C BUILD bench_sim_render && BUILD/bench/bench_sim_render
#include <benchmark/benchmark.h>

#include <time.h>

#include <opencv2/core.hpp>

#include "dvio/sim/camera_sim.hpp"

namespace {

using dvio::Quat;
using dvio::Vec3;
using namespace dvio::sim;

const IceSurface& ice() {
  static const IceSurface s([] {
    IceSurfaceParams p;  // defaults: the scenario's ice, full-size texture
    p.holes = IceSurface::transectHoles(0.0, 0.0, 40.0);
    return p;
  }());
  return s;
}

dvio::CameraModel camera() {
  dvio::CameraModel c;  // 808 x 620
  c.dist = {-0.08, 0.012, 4e-4, -3e-4};
  return c;
}

const CameraSimulator& simulator(int blur_samples = 0, bool scalar_shading = false) {
  static const CameraSimulator plain(ice(), camera(), dvio::Extrinsic{}, CameraSimParams{}, 1);
  static const CameraSimulator scalar(ice(), camera(), dvio::Extrinsic{}, [] {
    CameraSimParams p;
    p.scalar_shading = true;  // the one-pixel reference loop (the same image)
    return p;
  }(), 1);
  if (scalar_shading) return scalar;
  static const CameraSimulator blurred(ice(), camera(), dvio::Extrinsic{}, [] {
    CameraSimParams p;
    p.blur_samples = 4;
    return p;
  }(), 1);
  return blur_samples > 0 ? blurred : plain;
}

/// A pose along a transect 1.5 m under the ice (mean_z 1.5, vehicle at z = 0), slightly tilted.
void pose(int k, Quat& q, Vec3& p) {
  q = Quat(dvio::rotationFromRpy(0.03 * std::sin(0.1 * k), 0.02 * std::cos(0.13 * k), 0.01 * k));
  p = Vec3(5.0 + 0.027 * k, 0.3 * std::sin(0.05 * k), 0.05 * std::sin(0.07 * k));
}

void BM_Render(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  const int saved = cv::getNumThreads();
  cv::setNumThreads(threads);
  const CameraSimulator& sim = simulator(0, state.range(1) != 0);
  int k = 0;
  for (auto _ : state) {
    Quat q;
    Vec3 p;
    pose(k++ % 400, q, p);
    cv::Mat img = sim.render(q, p, static_cast<std::uint64_t>(k));
    benchmark::DoNotOptimize(img.data);
  }
  cv::setNumThreads(saved);
  state.counters["px/s"] = benchmark::Counter(808.0 * 620.0 * state.iterations(), benchmark::Counter::kIsRate);
}
// Args: threads, scalar shading (1: the one-pixel reference loop, for the lever's measured effect).
BENCHMARK(BM_Render)
    ->Args({1, 0})
    ->Args({2, 0})
    ->Args({1, 1})
    ->ArgNames({"threads", "scalar"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime();

/// The four-pixel shading lever against the one-pixel reference loop, alternating frame by frame on
/// one thread so that both see the same machine load; counters: thread CPU ms per frame of each.
void BM_RenderShadingAB(benchmark::State& state) {
  const int saved = cv::getNumThreads();
  cv::setNumThreads(1);
  const CameraSimulator& vec = simulator(0, false);
  const CameraSimulator& ref = simulator(0, true);
  const auto cpu = [] {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
  };
  double t_vec = 0.0, t_ref = 0.0;
  int k = 0;
  for (auto _ : state) {
    Quat q;
    Vec3 p;
    pose(k % 400, q, p);
    // Alternate which goes first (the second finds the raster's cache lines warm).
    const CameraSimulator& first = k % 2 == 0 ? vec : ref;
    const CameraSimulator& second = k % 2 == 0 ? ref : vec;
    const double c0 = cpu();
    cv::Mat a = first.render(q, p, static_cast<std::uint64_t>(k));
    const double c1 = cpu();
    cv::Mat b = second.render(q, p, static_cast<std::uint64_t>(k));
    const double c2 = cpu();
    (k % 2 == 0 ? t_vec : t_ref) += c1 - c0;
    (k % 2 == 0 ? t_ref : t_vec) += c2 - c1;
    benchmark::DoNotOptimize(a.data);
    benchmark::DoNotOptimize(b.data);
    ++k;
  }
  cv::setNumThreads(saved);
  state.counters["vector_ms"] = 1e3 * t_vec / static_cast<double>(state.iterations());
  state.counters["scalar_ms"] = 1e3 * t_ref / static_cast<double>(state.iterations());
}
BENCHMARK(BM_RenderShadingAB)->Unit(benchmark::kMillisecond);

void BM_RenderMotionBlur4(benchmark::State& state) {
  cv::setNumThreads(1);
  const CameraSimulator& sim = simulator(4);
  int k = 0;
  for (auto _ : state) {
    Quat q, q2;
    Vec3 p, p2;
    pose(k % 400, q, p);
    pose(k % 400 + 1, q2, p2);
    const dvio::StampedPose end{0.0, p2, q2};
    cv::Mat img = sim.render(q, p, static_cast<std::uint64_t>(k++), &end);
    benchmark::DoNotOptimize(img.data);
  }
}
BENCHMARK(BM_RenderMotionBlur4)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Observe(benchmark::State& state) {
  const CameraSimulator& sim = simulator();
  std::mt19937_64 rng(1);
  int k = 0;
  size_t seen = 0;
  for (auto _ : state) {
    Quat q;
    Vec3 p;
    pose(k++ % 1000, q, p);
    auto obs = sim.observe(q, p, rng);
    seen += obs.size();
    benchmark::DoNotOptimize(obs.data());
  }
  state.counters["features/frame"] = static_cast<double>(seen) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_Observe)->Unit(benchmark::kMicrosecond);

void BM_DvlBeamCast(benchmark::State& state) {
  const IceSurface& s = ice();
  const double a = 25.0 * 3.141592653589793 / 180.0;
  int k = 0;
  for (auto _ : state) {
    const double h = 0.785398 * (k % 4) + 0.01 * k;
    const Vec3 d(std::sin(a) * std::cos(h), std::sin(a) * std::sin(h), std::cos(a));
    auto hit = s.cast(Vec3(1.0 + 0.01 * (k % 3000), 0.2, 0.0), d);
    benchmark::DoNotOptimize(hit);
    ++k;
  }
}
BENCHMARK(BM_DvlBeamCast)->Unit(benchmark::kMicrosecond);

void BM_Albedo(benchmark::State& state) {
  const IceSurface& s = ice();
  double x = 0.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(s.albedo(x, 0.37 * x));
    x += 0.0031;
  }
}
BENCHMARK(BM_Albedo);

void BM_IceSurfaceConstruction(benchmark::State& state) {
  cv::setNumThreads(1);
  IceSurfaceParams p;
  for (auto _ : state) {
    IceSurface s(p);
    benchmark::DoNotOptimize(&s);
  }
}
BENCHMARK(BM_IceSurfaceConstruction)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_CameraSimulatorConstruction(benchmark::State& state) {
  cv::setNumThreads(1);
  ice();  // built outside the timing
  for (auto _ : state) {
    CameraSimulator c(ice(), camera(), dvio::Extrinsic{}, CameraSimParams{}, 1);
    benchmark::DoNotOptimize(&c);
  }
}
BENCHMARK(BM_CameraSimulatorConstruction)->Unit(benchmark::kMillisecond)->Iterations(3);

/// The per-pixel ray table is built on the first render() (features mode never pays for it).
void BM_FirstRender(benchmark::State& state) {
  cv::setNumThreads(1);
  ice();
  for (auto _ : state) {
    CameraSimulator c(ice(), camera(), dvio::Extrinsic{}, CameraSimParams{}, 1);
    cv::Mat img = c.render(Quat::Identity(), Vec3(5.0, 0.0, 0.0), 1);
    benchmark::DoNotOptimize(img.data);
  }
}
BENCHMARK(BM_FirstRender)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
