// Benchmarks of the visual MSCKF plugin (docs/performance.md: Google Benchmark, -O2).
//   BM_FrontEnd/808x620      one frame of CLAHE + KLT (forward-backward) + RANSAC + detection
//   BM_FrontEnd/1616x1240/2  the paper's full-size images downsampled by 0.5 first
//   BM_FrontEndRenderedIce   the same on the simulator's rendered ice (CLAHE finds ~40 000 FAST
//                            corners there), with OpenCV's default threads and with one thread
//   BM_MsckfUpdate/...       100 features seen in all 11 clones: triangulation, Jacobians,
//                            nullspace projection, chi-square test, stacking and compression
//   BM_EkfApply              the EKF update with the compressed system on a 15 + 66 state
#include <benchmark/benchmark.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <random>

#include "dvio/sim/camera_sim.hpp"
#include "synthetic_images.hpp"
#include "visual_msckf/klt_front_end.hpp"
#include "visual_msckf/msckf_update.hpp"
#include "visual_msckf/triangulation.hpp"

using namespace dvio;
using namespace dvio::visual;

namespace {

/// A ping-pong sequence of speckle images moving ~2 px per frame with a depth-dependent parallax.
std::vector<cv::Mat> sequence(cv::Size size, int frames, double scale) {
  const auto blobs = testing::makeBlobs(size, static_cast<int>(5000 * scale * scale), 11);
  std::vector<cv::Mat> out;
  for (int f = 0; f < frames; ++f) {
    out.push_back(testing::renderBlobs(size, blobs, [&](const testing::Blob& b) {
      const double d = scale * f * (2.0 + 0.5 * std::sin(6.0 * b.y / size.height));
      return cv::Point2d(d, 0.3 * scale * f);
    }));
  }
  for (int f = frames - 2; f > 0; --f) out.push_back(out[static_cast<size_t>(f)]);
  return out;
}

void BM_FrontEnd(benchmark::State& state) {
  const int w = static_cast<int>(state.range(0)), h = static_cast<int>(state.range(1));
  const double downsample = 1.0 / static_cast<double>(state.range(2));
  CameraModel cam;
  cam.width = w;
  cam.height = h;
  cam.fx = cam.fy = 0.5 * w;
  cam.cx = 0.5 * w - 0.5;
  cam.cy = 0.5 * h - 0.5;
  cam.dist = {-0.05, 0.01, 0.0, 0.0};
  FrontEndOptions o;  // the published values: CLAHE 10 / 8x8, FAST 15 on 5x3, 250 features, ...
  o.downsample = downsample;
  KltFrontEnd fe(cam, o);
  const auto frames = sequence(cv::Size(w, h), 12, w / 808.0);
  size_t i = 0;
  long tracked = 0, n = 0;
  for (auto _ : state) {
    const auto& pts = fe.process(frames[i]);
    tracked += static_cast<long>(pts.size());
    ++n;
    i = (i + 1) % frames.size();
  }
  state.counters["features"] = static_cast<double>(tracked) / static_cast<double>(n);
}
BENCHMARK(BM_FrontEnd)
    ->Args({808, 620, 1})
    ->Args({1616, 1240, 2})
    ->ArgNames({"w", "h", "down"})
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

/// 60 frames (4 s at 15 Hz) of the rendered ice along a transect 1.5 m below it, forward and back.
const std::vector<cv::Mat>& renderedIce() {
  static const std::vector<cv::Mat> frames = [] {
    sim::IceSurfaceParams ip;  // the scenario's ice, full-size texture
    ip.holes = sim::IceSurface::transectHoles(0.0, 0.0, 40.0);
    const sim::IceSurface ice(ip);
    CameraModel cam;  // 808 x 620, the scenario's camera
    cam.dist = {-0.05, 0.01, 5e-4, -3e-4};
    const sim::CameraSimulator camsim(ice, cam, Extrinsic{}, sim::CameraSimParams{}, 1);
    std::vector<cv::Mat> out;
    for (int k = 0; k < 60; ++k) {
      const Quat q(rotationFromRpy(0.03 * std::sin(0.4 * k), 0.02 * std::cos(0.5 * k), 0.0));
      const Vec3 p(5.0 + 0.4 * k / 15.0, 0.1 * std::sin(0.1 * k), 0.0);
      out.push_back(camsim.render(q, p, static_cast<std::uint64_t>(k)));
    }
    for (int k = 58; k > 0; --k) out.push_back(out[static_cast<size_t>(k)]);
    return out;
  }();
  return frames;
}

void BM_FrontEndRenderedIce(benchmark::State& state) {
  const int saved = cv::getNumThreads();
  if (state.range(0) > 0) cv::setNumThreads(static_cast<int>(state.range(0)));
  const auto& frames = renderedIce();
  CameraModel cam;
  cam.dist = {-0.05, 0.01, 5e-4, -3e-4};
  KltFrontEnd fe(cam, FrontEndOptions{});
  size_t i = 0;
  long tracked = 0, n = 0;
  for (auto _ : state) {
    tracked += static_cast<long>(fe.process(frames[i]).size());
    ++n;
    i = (i + 1) % frames.size();
  }
  cv::setNumThreads(saved);
  state.counters["features"] = static_cast<double>(tracked) / static_cast<double>(n);
}
BENCHMARK(BM_FrontEndRenderedIce)
    ->Arg(0)
    ->Arg(1)
    ->ArgName("threads")
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

struct UpdateProblem {
  std::vector<ClonePose> clones;
  CameraExtrinsic ext;
  Eigen::MatrixXd P;
  std::vector<std::vector<SlotObservation>> obs;
  std::vector<std::vector<RayObservation>> rays;
};

UpdateProblem makeProblem(int features, int nclones, bool with_ext) {
  UpdateProblem p;
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  p.ext.R_CtoI = rotationFromRpy(0.0, 0.0, 1.5707963267948966);
  p.ext.p_CinI = Vec3(0.1, 0.0, 0.05);
  for (int i = 0; i < nclones; ++i)
    p.clones.push_back({rotationFromRpy(0.02 * std::sin(i), 0.01 * i, 0.005 * i), Vec3(0.027 * i, 0.001 * i, 0.0)});
  const int cols = 6 * nclones + (with_ext ? 6 : 0);
  Eigen::MatrixXd A = Eigen::MatrixXd::Random(cols, cols);
  p.P = 1e-5 * (A * A.transpose() + cols * Eigen::MatrixXd::Identity(cols, cols));
  std::uniform_real_distribution<double> u(-0.6, 0.6), d(1.2, 2.0);
  for (int f = 0; f < features; ++f) {
    const CameraPose c0 = cameraPose(p.clones[static_cast<size_t>(nclones / 2)], p.ext);
    const double z = d(rng);
    const Vec3 pf = c0.R_CtoG * Vec3(u(rng) * z, u(rng) * z, z) + c0.p_CinG;
    std::vector<SlotObservation> o;
    std::vector<RayObservation> r;
    for (int i = 0; i < nclones; ++i) {
      const Vec3 pc = pointInCamera(p.clones[static_cast<size_t>(i)], p.ext, pf);
      const Vec2 uv = pc.head<2>() / pc.z() + Vec2(g(rng), g(rng)) / 400.0;
      o.push_back({i, uv});
      r.push_back({cameraPose(p.clones[static_cast<size_t>(i)], p.ext), uv});
    }
    p.obs.push_back(o);
    p.rays.push_back(r);
  }
  return p;
}

void BM_MsckfUpdate(benchmark::State& state) {
  const int features = static_cast<int>(state.range(0)), nclones = static_cast<int>(state.range(1));
  const bool with_ext = state.range(2) != 0;
  const Compression method = state.range(3) == 0 ? Compression::Information : Compression::Qr;
  const UpdateProblem p = makeProblem(features, nclones, with_ext);
  MsckfUpdateOptions o;
  o.sigma_u = o.sigma_v = 1.0 / 400.0;
  o.stack = method == Compression::Qr;  // as the plugin configures it
  MsckfUpdateBuilder b(o);
  Triangulator tri;
  Eigen::MatrixXd Hc;
  Eigen::VectorXd rc;
  long accepted = 0, rows = 0;
  for (auto _ : state) {
    b.reset(p.clones, p.ext, with_ext, p.P);
    for (int f = 0; f < features; ++f) {
      const auto& rays = p.rays[static_cast<size_t>(f)];
      const auto t = tri.triangulate(rays, Triangulator::nearestToAxis(rays));
      if (t.ok()) accepted += b.addFeature(t.p_G, p.obs[static_cast<size_t>(f)]) == FeatureVerdict::Accepted;
    }
    b.compress(method, Hc, rc);
    rows += Hc.rows();
    benchmark::DoNotOptimize(rc.data());
  }
  state.counters["accepted"] = static_cast<double>(accepted) / static_cast<double>(state.iterations());
  state.counters["rows"] = static_cast<double>(rows) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_MsckfUpdate)
    ->Args({100, 11, 0, 0})
    ->Args({100, 11, 0, 1})
    ->Args({100, 11, 1, 0})
    ->Args({100, 11, 1, 1})
    ->ArgNames({"features", "clones", "extrinsic", "qr"})
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

void BM_EkfApply(benchmark::State& state) {
  // What the kernel then does with the compressed system (≤ 66 rows) on 15 + 6·11 states.
  const int n = 15 + 66, m = 66;
  Eigen::MatrixXd A = Eigen::MatrixXd::Random(n, n);
  const Eigen::MatrixXd P = A * A.transpose() + n * Eigen::MatrixXd::Identity(n, n);
  const Eigen::MatrixXd H = Eigen::MatrixXd::Random(m, n);
  const Eigen::VectorXd r = Eigen::VectorXd::Random(m);
  for (auto _ : state) {
    const Eigen::MatrixXd PHt = P * H.transpose();
    Eigen::MatrixXd S = H * PHt;
    S.diagonal().array() += 1.0;
    const Eigen::LLT<Eigen::MatrixXd> llt(S);
    const Eigen::MatrixXd Kt = llt.solve(PHt.transpose());
    const Eigen::VectorXd dx = Kt.transpose() * r;
    const Eigen::MatrixXd Pn = P - PHt * Kt;
    benchmark::DoNotOptimize(dx.data());
    benchmark::DoNotOptimize(Pn.data());
  }
}
void BM_Triangulate(benchmark::State& state) {
  const UpdateProblem p = makeProblem(100, 11, false);
  Triangulator tri;
  for (auto _ : state) {
    for (const auto& rays : p.rays) {
      const auto t = tri.triangulate(rays, Triangulator::nearestToAxis(rays));
      benchmark::DoNotOptimize(t.p_G.data());
    }
  }
}
BENCHMARK(BM_Triangulate)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();

BENCHMARK(BM_EkfApply)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->Repetitions(5)->ReportAggregatesOnly(true);

}  // namespace

BENCHMARK_MAIN();
