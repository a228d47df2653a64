// Kernel micro-benchmarks (docs/performance.md): one IMU propagation step, and an EKF update on a
// state of 15 + 6x11 error states for measurement sizes 3 and 60.
#include <benchmark/benchmark.h>

#include <random>

#include "dvio/runtime/filter_core.hpp"
#include "dvio/runtime/propagator.hpp"

using namespace dvio;

static void BM_PropagationStep(benchmark::State& st) {
  ImuPropagator prop(ImuNoise{}, 9.80733);
  ImuNavState x;
  const Vec3 w0(0.01, -0.02, 0.1), a0(0.1, 0.0, 9.8), w1(0.011, -0.02, 0.1), a1(0.1, 0.01, 9.81);
  Mat15 Phi, Qd;
  for (auto _ : st) {
    x = prop.step(x, w0, a0, w1, a1, 0.01, &Phi, &Qd);
    benchmark::DoNotOptimize(x);
    benchmark::DoNotOptimize(Phi);
  }
}
BENCHMARK(BM_PropagationStep);

// Propagating the full 81-state covariance across 0.25 s of IMU (25 samples, one DVL period).
static void BM_PropagateCovariance81(benchmark::State& st) {
  std::vector<ImuSample> imu;
  for (int i = 0; i <= 100000; ++i) imu.push_back({i * 0.01, Vec3(0.01, 0.0, 0.05), Vec3(0.0, 0.1, 9.81)});
  FilterOptions o;
  FilterCore f(ImuNoise{}, 9.80733, o);
  f.setImu(&imu);
  f.initialize(0.0, Quat::Identity(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(),
               Eigen::Matrix<double, 15, 15>::Identity() * 1e-3);
  for (int c = 0; c < 11; ++c) {
    f.state().time += 0.0;
    f.propagateTo(0.01 * (c + 1));
    f.cloneCurrent();
  }
  double t = f.state().time;
  for (auto _ : st) {
    t += 0.25;
    if (t > 999.0) {
      st.PauseTiming();
      f.initialize(0.2, Quat::Identity(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(),
                   Eigen::Matrix<double, 15, 15>::Identity() * 1e-3);
      t = 0.45;
      st.ResumeTiming();
    }
    f.propagateTo(t);
  }
}
BENCHMARK(BM_PropagateCovariance81);

static void BM_EkfUpdate(benchmark::State& st) {
  const int m = static_cast<int>(st.range(0));
  FilterOptions o;
  FilterCore f(ImuNoise{}, 9.80733, o);
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 1.0);
  f.initialize(0.0, Quat::Identity(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(),
               Eigen::Matrix<double, 15, 15>::Identity() * 1e-2);
  std::vector<VariableConstPtr> vars;
  for (int c = 0; c < 11; ++c) {
    f.state().time = c;
    vars.push_back(f.cloneCurrent());
  }
  vars.push_back(f.state().imu.q);
  vars.push_back(f.state().imu.p);
  const Eigen::MatrixXd P0 = f.state().covariance();
  Eigen::MatrixXd H(m, 6 * 11 + 6);
  for (int i = 0; i < H.rows(); ++i)
    for (int j = 0; j < H.cols(); ++j) H(i, j) = n(rng);
  Eigen::VectorXd r = Eigen::VectorXd::Zero(m);
  const Eigen::MatrixXd R = Eigen::MatrixXd::Identity(m, m);
  UpdateOptions uo;
  uo.gate = false;
  for (auto _ : st) {
    st.PauseTiming();
    f.state().mutableCovariance(dvio::kernelAccessForTests()) = P0;
    st.ResumeTiming();
    benchmark::DoNotOptimize(f.update(vars, H, r, R, uo));
  }
  st.SetLabel("state 81, m = " + std::to_string(m));
}
BENCHMARK(BM_EkfUpdate)->Arg(3)->Arg(60);

BENCHMARK_MAIN();
