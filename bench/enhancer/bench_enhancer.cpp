// Cost of the paper's two contributions per call, on the analytic plane scene of the unit tests:
// the inverse bilinear map (Eq. 10), one cloud matched against one feature (Algorithm 1 steps 2-3),
// a whole feature refinement with a 10 s buffer (40 clouds at 4 Hz) and a 15-clone window, and
// one keyframe decision.  Run: build/bench/bench_enhancer.
#include <benchmark/benchmark.h>

#include "enhancer_scene.hpp"
#include "feature_enhancer.hpp"
#include "keyframe_policy.hpp"

namespace {

namespace en = dvio::enhancer;
using dvio::Vec3;
using Vec2 = Eigen::Vector2d;

void BM_InverseBilinearMap(benchmark::State& st) {
  const en::BilinearMap m =
      en::BilinearMap::fromQuad({Vec2(0.1, -0.2), Vec2(0.9, 0.05), Vec2(1.1, 0.8), Vec2(-0.05, 0.7)});
  double xi = 0.0;
  for (auto _ : st) {
    xi += 0.618;
    if (xi > 1.0) xi -= 1.0;
    auto s = m.inverse(m.forward(xi, 0.37));
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_InverseBilinearMap);

struct SceneFixture {
  dvio::test::Scene sc;
  dvio::State s;
  en::FeatureEnhancer e;
  en::EnhancerExtrinsics ext;
  dvio::FeatureEstimate f;
  SceneFixture() {
    sc.ice = {1.5, 0.1, -0.05};
    sc.t_a = 100.0;
    sc.t_b = 101.0;
    // 15 clones over the last 7 s, 40 clouds over the last 10 s.
    for (int i = 0; i < 15; ++i) sc.fillClones(s, {94.0 + 0.5 * i});
    for (int i = 0; i < 40; ++i) {
      const double t = 91.25 + 0.25 * i;
      if (auto c = en::cloudFromRanges(t, sc.ranges(t), sc.beams)) e.addCloud(*c);
    }
    ext.imu_T_dvl = {sc.R_DtoI, sc.p_ID};
    ext.imu_T_cam = {sc.R_CtoI, sc.p_CinI};
    const Vec3 X = sc.pointAt(100.5, Vec2(0.02, 0.01));
    for (int i = 0; i < 15; ++i) f.observations[94.0 + 0.5 * i] = sc.project(94.0 + 0.5 * i, X);
    f.p_G = X + Vec3(0.0, 0.0, 0.2);
  }
};

void BM_MatchOneCloud(benchmark::State& st) {
  SceneFixture fx;
  const en::DvlCloud& c = fx.e.buffer().back();
  const en::Pose at = *en::poseAtTime(fx.s.clones(), c.t);
  en::Transform cam{fx.sc.R_CtoG(100.5), fx.sc.cameraCentre(100.5)};
  const en::MatchOptions mo;
  const Vec2 uv(0.02, 0.01);
  for (auto _ : st) {
    auto m = en::matchCloud(c, at, fx.ext.imu_T_dvl, cam, uv, mo);
    benchmark::DoNotOptimize(m);
  }
}
BENCHMARK(BM_MatchOneCloud);

void BM_RefineFeature(benchmark::State& st) {
  SceneFixture fx;
  long enhanced = 0;
  for (auto _ : st) {
    dvio::FeatureEstimate g = fx.f;
    enhanced += fx.e.refine(g, fx.s, fx.ext, "bench").verdict == en::FeatureVerdict::Enhanced;
    benchmark::DoNotOptimize(g.p_G);
  }
  st.counters["enhanced_fraction"] = static_cast<double>(enhanced) / static_cast<double>(st.iterations());
}
BENCHMARK(BM_RefineFeature);

void BM_KeyframeDecision(benchmark::State& st) {
  dvio::keyframe::KeyframePolicy pol;
  dvio::test::Scene sc;
  dvio::State s;
  for (int i = 0; i < 15; ++i) sc.fillClones(s, {94.0 + 0.5 * i});
  dvio::FrameSummary fs;
  fs.tracked = 150;
  fs.previous = 150;
  fs.lost = 20;
  for (auto _ : st) {
    s.imu.p->setValue(dvio::kernelAccessForTests(), Vec3(0.05, 0.0, 0.0));
    benchmark::DoNotOptimize(pol.acceptFrame(fs, s));
  }
}
BENCHMARK(BM_KeyframeDecision);

}  // namespace

BENCHMARK_MAIN();
