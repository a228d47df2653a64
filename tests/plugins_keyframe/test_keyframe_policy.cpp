// Keyframe policy (paper §III.F): the three keyframe criteria against hand-built frames and states,
// the floating-point lost ratio (the published code's integer-division defect), a hovering track
// that adds no keyframe, the two-pose marginalization plan of Fig. 3, and the plugin as the host
// loads it (parameters, role, report).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "dvio/plugin.hpp"
#include "keyframe_policy.hpp"
#include "plugin_test_util.hpp"

namespace {

using dvio::FrameSummary;
using dvio::Quat;
using dvio::State;
using dvio::Vec3;
using dvio::keyframe::KeyframeOptions;
using dvio::keyframe::KeyframePolicy;
using dvio::keyframe::TranslationMode;

/// Adds a clone at time t with position p (what Kernel::cloneCurrent does, without covariance
/// bookkeeping beyond the structure).
void addClone(State& s, double t, const Vec3& p) {
  auto c = std::make_shared<dvio::PoseVar>("clone." + std::to_string(t), t, Quat::Identity(), p);
  const int n = s.dim();
  s.addVariable(dvio::kernelAccessForTests(), c, Eigen::MatrixXd::Zero(n + 6, 6));
  s.insertClone(dvio::kernelAccessForTests(), c);
}

FrameSummary frame(double t, int tracked, int previous, int lost) {
  FrameSummary f;
  f.t = t;
  f.tracked = tracked;
  f.previous = previous;
  f.lost = lost;
  return f;
}

TEST(KeyframePolicy, FirstFrameIsAlwaysAKeyframe) {
  KeyframePolicy pol;
  State s;
  // Even with no features and no motion: an empty window has nothing to compare with.
  EXPECT_TRUE(pol.acceptFrame(frame(0.0, 0, 0, 0), s));
  EXPECT_EQ(pol.statistics().keyframes, 1);
  EXPECT_EQ(pol.statistics().frames, 1);
}

TEST(KeyframePolicy, LostRatioIsComputedInFloatingPoint) {
  // 9 of 100 lost is 0.09 (< 0.1: rejected), 11 of 100 is 0.11 (accepted); with integer division
  // both would be 0 and every frame rejected.
  EXPECT_DOUBLE_EQ(dvio::keyframe::lostRatio(frame(0, 100, 100, 9)), 0.09);
  EXPECT_DOUBLE_EQ(dvio::keyframe::lostRatio(frame(0, 100, 100, 11)), 0.11);
  EXPECT_DOUBLE_EQ(dvio::keyframe::lostRatio(frame(0, 60, 0, 0)), 1.0);  // all new

  KeyframeOptions o;
  o.lost_reference = dvio::keyframe::LostReference::Frame;  // the paper's wording: the previous frame
  KeyframePolicy pol(o);
  State s;
  addClone(s, 0.0, Vec3::Zero());
  s.imu.p->setValue(dvio::kernelAccessForTests(), Vec3(0.5, 0.0, 0.0));  // enough translation
  EXPECT_FALSE(pol.acceptFrame(frame(1.0, 100, 100, 9), s));
  EXPECT_EQ(pol.statistics().too_little_scene_change, 1);
  EXPECT_TRUE(pol.acceptFrame(frame(1.1, 100, 100, 11), s));
  EXPECT_TRUE(pol.acceptFrame(frame(1.2, 100, 100, 10), s));  // exactly 0.1: "at least"
}

TEST(KeyframePolicy, LostFractionSinceTheLastKeyframeAccumulates) {
  // Every frame loses 2 % of its features (the edge of the footprint at cruise speed).  Counted from
  // the previous frame that never reaches 10 %; counted from the last keyframe it does after n
  // frames with 1 − 0.98^n ≥ 0.1, i.e. n = 6 (0.98^5 = 0.904, 0.98^6 = 0.886).
  KeyframeOptions frame_opt;
  frame_opt.lost_reference = dvio::keyframe::LostReference::Frame;
  KeyframePolicy per_frame(frame_opt), since_keyframe;  // the default counts since the keyframe
  EXPECT_EQ(since_keyframe.options().lost_reference, dvio::keyframe::LostReference::Keyframe);
  State s;
  addClone(s, 0.0, Vec3::Zero());
  s.imu.p->setValue(dvio::kernelAccessForTests(), Vec3(5.0, 0.0, 0.0));  // translation is never the limit here
  std::vector<int> accepted_at;
  for (int i = 1; i <= 18; ++i) {
    const FrameSummary f = frame(i, 100, 100, 2);
    EXPECT_FALSE(per_frame.acceptFrame(f, s));
    if (since_keyframe.acceptFrame(f, s)) accepted_at.push_back(i);
    if (i == 5) {
      EXPECT_NEAR(since_keyframe.lostFraction(f), 1.0 - std::pow(0.98, 5), 1e-12);
    }
  }
  EXPECT_EQ(accepted_at, (std::vector<int>{6, 12, 18}));
  EXPECT_EQ(per_frame.statistics().too_little_scene_change, 18);
  // An empty previous frame means a new scene.
  KeyframePolicy fresh(frame_opt);
  EXPECT_TRUE(fresh.acceptFrame(frame(0, 0, 0, 0), State{}));
  EXPECT_TRUE(fresh.acceptFrame(frame(1, 80, 0, 0), s));
}

TEST(KeyframePolicy, NeedsEnoughTrackedFeatures) {
  KeyframePolicy pol;
  State s;
  addClone(s, 0.0, Vec3::Zero());
  s.imu.p->setValue(dvio::kernelAccessForTests(), Vec3(1.0, 0.0, 0.0));
  EXPECT_FALSE(pol.acceptFrame(frame(1.0, 49, 100, 50), s));
  EXPECT_EQ(pol.statistics().too_few_features, 1);
  EXPECT_TRUE(pol.acceptFrame(frame(1.1, 50, 100, 50), s));
}

TEST(KeyframePolicy, TranslationIsMeasuredFromTheLastKeyframeHorizontallyOr3d) {
  KeyframeOptions o;
  KeyframePolicy horizontal(o);
  o.translation_mode = TranslationMode::ThreeD;
  KeyframePolicy three_d(o);
  State s;
  addClone(s, 0.0, Vec3(5.0, 5.0, 5.0));
  addClone(s, 1.0, Vec3(10.0, 0.0, 0.0));  // the last keyframe
  // 0.08 m horizontally, 0.3 m vertically from the last keyframe (far from the first one).
  s.imu.p->setValue(dvio::kernelAccessForTests(), Vec3(10.0 + 0.08, 0.0, 0.3));
  const FrameSummary f = frame(2.0, 200, 200, 100);
  EXPECT_FALSE(horizontal.acceptFrame(f, s));
  EXPECT_EQ(horizontal.statistics().too_little_translation, 1);
  EXPECT_TRUE(three_d.acceptFrame(f, s));
  EXPECT_NEAR(dvio::keyframe::translation(Vec3(3, 4, 12), Vec3::Zero(), TranslationMode::Horizontal), 5.0, 1e-15);
  EXPECT_NEAR(dvio::keyframe::translation(Vec3(3, 4, 12), Vec3::Zero(), TranslationMode::ThreeD), 13.0, 1e-15);
}

TEST(KeyframePolicy, HoveringTrackCreatesNoKeyframe) {
  // A vehicle that moves 0.4 m/s for 2 s, hovers (random drift of 1 cm) for 20 s and moves on.
  // Frames at 15 Hz; plenty of features and scene change throughout (the loss criterion alone
  // would accept every frame), so only the translation criterion decides.
  KeyframePolicy pol;
  State s;
  const double dt = 1.0 / 15.0;
  int kf_moving1 = 0, kf_hover = 0, kf_moving2 = 0;
  Vec3 p = Vec3::Zero();
  for (int i = 0; i < static_cast<int>(24.0 / dt); ++i) {
    const double t = i * dt;
    if (t < 2.0) {
      p = Vec3(0.4 * t, 0.0, 0.0);
    } else if (t < 22.0) {
      p = Vec3(0.8 + 0.01 * std::sin(3.0 * t), 0.01 * std::cos(2.0 * t), 0.02 * std::sin(t));
    } else {
      p = Vec3(0.8 + 0.4 * (t - 22.0), 0.0, 0.0);
    }
    s.time = t;
    s.imu.p->setValue(dvio::kernelAccessForTests(), p);
    if (pol.acceptFrame(frame(t, 150, 150, 20), s)) {
      addClone(s, t, p);
      (t < 2.0 ? kf_moving1 : t < 22.0 ? kf_hover : kf_moving2)++;
    }
  }
  // Moving: one keyframe per 0.1 m (the first frame, then every 4th frame: 0.4 m/s / 15 Hz = 2.67 cm).
  EXPECT_GE(kf_moving1, 7);
  EXPECT_LE(kf_moving1, 9);
  // The hover: the filter's position stays within 6.5 cm of the last keyframe (at 0.747 m).
  EXPECT_EQ(kf_hover, 0);
  EXPECT_GE(kf_moving2, 6);
  EXPECT_GT(pol.statistics().too_little_translation, 300);
}

TEST(KeyframePolicy, MarginalizationPlanIsOldestAndSecondLatest) {
  KeyframeOptions o;
  o.max_keyframes = 4;
  KeyframePolicy pol(o);
  State s;
  for (int i = 0; i < 4; ++i) addClone(s, 10.0 + i, Vec3(i, 0, 0));
  EXPECT_FALSE(pol.needsMarginalization(s));  // 4 = max: not over capacity
  addClone(s, 14.5, Vec3(5, 0, 0));
  ASSERT_TRUE(pol.needsMarginalization(s));
  const dvio::MarginalizationPlan plan = pol.planMarginalization(s);
  EXPECT_DOUBLE_EQ(plan.remove_time, 10.0);
  ASSERT_EQ(plan.measurement_times.size(), 2u);
  EXPECT_DOUBLE_EQ(plan.measurement_times[0], 10.0);  // the oldest
  EXPECT_DOUBLE_EQ(plan.measurement_times[1], 13.0);  // the second-latest (the newest is 14.5)
  // After the oldest goes, the window is at capacity and the second-latest is still there.
  s.removeVariable(dvio::kernelAccessForTests(), *s.clone(10.0));
  EXPECT_FALSE(pol.needsMarginalization(s));
  EXPECT_NE(s.clone(13.0), nullptr);
  EXPECT_EQ(pol.statistics().marginalizations, 1);
}

// ------------------------------------------------------------------ the plugin as the host loads it

TEST(KeyframePlugin, LoadsAsTheClonePolicyAndReports) {
  auto lp = dvio::test::loadPlugin("keyframe");
  const dvio::PluginInfo info = lp.plugin->info();
  EXPECT_EQ(info.name, "keyframe");
  ASSERT_EQ(info.roles.size(), 1u);
  EXPECT_EQ(info.roles[0], dvio::Role::ClonePolicy);
  dvio::test::TestKernel k;
  lp.plugin->setInstanceName("keyframe");
  lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "keyframe", {{"max_keyframes", std::int64_t{3}}}), k);
  dvio::ClonePolicy* pol = lp.plugin->asClonePolicy();
  ASSERT_NE(pol, nullptr);

  State& s = k.mutableState();
  EXPECT_TRUE(pol->acceptFrame(frame(0.0, 100, 0, 0), s));
  addClone(s, 0.0, Vec3::Zero());
  s.imu.p->setValue(dvio::kernelAccessForTests(), Vec3(0.05, 0, 0));
  EXPECT_FALSE(pol->acceptFrame(frame(0.1, 100, 100, 20), s));
  for (int i = 1; i <= 3; ++i) {
    s.imu.p->setValue(dvio::kernelAccessForTests(), Vec3(0.2 * i, 0, 0));
    EXPECT_TRUE(pol->acceptFrame(frame(0.1 + i, 100, 100, 20), s));
    addClone(s, 0.1 + i, s.imu.p->value());
  }
  ASSERT_TRUE(pol->needsMarginalization(s));
  const auto plan = pol->planMarginalization(s);
  EXPECT_DOUBLE_EQ(plan.remove_time, 0.0);
  ASSERT_EQ(plan.measurement_times.size(), 2u);
  EXPECT_DOUBLE_EQ(plan.measurement_times[1], 2.1);
  lp.plugin->finish(k);
  EXPECT_EQ(k.reports.at("keyframe.frames"), 5.0);
  EXPECT_EQ(k.reports.at("keyframe.keyframes"), 4.0);
  EXPECT_DOUBLE_EQ(k.reports.at("keyframe.keyframe_fraction"), 0.8);
  EXPECT_EQ(k.reports.at("keyframe.rejected_translation"), 1.0);
  EXPECT_EQ(k.reports.at("keyframe.marginalizations"), 1.0);
}

TEST(KeyframePlugin, RejectsBadParametersNamingTheKey) {
  auto lp = dvio::test::loadPlugin("keyframe");
  dvio::test::TestKernel k;
  lp.plugin->setInstanceName("kf");
  auto expectError = [&](const std::string& name, const dvio::ParamValue& v) {
    try {
      lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "kf", {{name, v}}), k);
      ADD_FAILURE() << name << " accepted";
    } catch (const dvio::InputError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("key 'plugins.kf." + name + "' ", 0), 0u) << e.what();
    }
  };
  expectError("max_keyframes", std::int64_t{1});
  expectError("min_lost_ratio", 1.5);
  expectError("min_lost_ratio", -0.1);
  expectError("min_translation", -1.0);
  expectError("min_features", std::int64_t{-3});
}

}  // namespace
