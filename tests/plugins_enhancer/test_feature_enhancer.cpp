// The DVL-aided feature enhancer (paper §IV) end to end on an analytic scene: a feature with a wrong
// depth under a flat or tilted ice plane is moved to the plane's depth at its normalized coordinate;
// the anchor is the observation nearest the optical axis; the m clouds are tried nearest in time
// first and the first bounding one wins; a cloud over a hole is rejected by σ_z; clouds outside the
// clone span are skipped.  Then the plugin as the host loads it: time offset, estimated extrinsics,
// the depth log, the run report and parameter errors.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

#include "enhancer_scene.hpp"
#include "feature_enhancer.hpp"
#include "plugin_test_util.hpp"

namespace {

using dvio::Mat3;
using dvio::Quat;
using dvio::State;
using dvio::Vec3;
using dvio::test::Scene;
namespace en = dvio::enhancer;
using Vec2 = Eigen::Vector2d;

en::EnhancerExtrinsics extrinsicsOf(const Scene& sc) {
  en::EnhancerExtrinsics e;
  e.imu_T_dvl = {sc.R_DtoI, sc.p_ID};
  e.imu_T_cam = {sc.R_CtoI, sc.p_CinI};
  return e;
}

en::DvlCloud cloudAt(const Scene& sc, double t) {
  const auto c = en::cloudFromRanges(t, sc.ranges(t), sc.beams);
  EXPECT_TRUE(c.has_value());
  return *c;
}

/// A feature on the ice seen near the optical axis at t_b, with its depth along the t_b bearing
/// wrong by `depth_factor` (what a short-baseline triangulation gives); the visual plugin's own
/// anchor_time is set to the other clone on purpose.
dvio::FeatureEstimate featureAt(const Scene& sc, const Vec2& uv_b, double depth_factor, Vec3* truth) {
  const Vec3 X = sc.pointAt(sc.t_b, uv_b);
  if (truth) *truth = X;
  dvio::FeatureEstimate f;
  f.id = 42;
  f.observations[sc.t_a] = sc.project(sc.t_a, X);
  f.observations[sc.t_b] = uv_b;
  const Vec3 C = sc.cameraCentre(sc.t_b);
  f.p_G = C + depth_factor * (X - C);
  f.anchor_time = sc.t_a;
  return f;
}

TEST(FeatureEnhancer, TiltedPlaneFeatureIsScaledToThePlaneDepthAtItsPixel) {
  Scene sc;
  sc.ice = {1.5, 0.10, -0.05};  // 6.4 degrees of tilt
  State s;
  sc.fillClones(s, {sc.t_a, sc.t_b});
  en::FeatureEnhancer e;
  for (double t : {100.25, 100.5, 100.75}) e.addCloud(cloudAt(sc, t));
  Vec3 X;
  dvio::FeatureEstimate f = featureAt(sc, Vec2(0.01, -0.02), 1.3, &X);
  ASSERT_GT(f.observations[sc.t_a].norm(), f.observations[sc.t_b].norm());

  const en::FeatureResult r = e.refine(f, s, extrinsicsOf(sc), "dvl_enhancer");
  ASSERT_EQ(r.verdict, en::FeatureVerdict::Enhanced);
  EXPECT_DOUBLE_EQ(r.anchor_time, sc.t_b);       // nearest the optical axis, not the visual's anchor
  EXPECT_DOUBLE_EQ(r.cloud_time, 100.75);        // nearest in time to the anchor
  EXPECT_NEAR(r.z_b, 1.3 * sc.depth(sc.t_b, X), 1e-12);
  EXPECT_NEAR(r.z_a, sc.depth(sc.t_b, X), 1e-9);  // the plane's depth along the ray (analytic)
  EXPECT_LT((f.p_G - X).norm(), 1e-9);
  EXPECT_TRUE(f.refined);
  EXPECT_EQ(f.refined_by, "dvl_enhancer");
  EXPECT_EQ(e.statistics().enhanced, 1);
  EXPECT_NEAR(e.statistics().sum_abs_depth_change, 0.3 * sc.depth(sc.t_b, X), 1e-9);

  // A triangulated point off the measured ray keeps its own bearing; only its anchor depth changes.
  dvio::FeatureEstimate g = featureAt(sc, Vec2(0.01, -0.02), 0.8, nullptr);
  const Mat3 Rc = sc.R_CtoG(sc.t_b);
  g.p_G += Rc * Vec3(0.01, -0.005, 0.0);
  const Vec3 before_C = Rc.transpose() * (g.p_G - sc.cameraCentre(sc.t_b));
  ASSERT_EQ(e.refine(g, s, extrinsicsOf(sc), "x").verdict, en::FeatureVerdict::Enhanced);
  const Vec3 after_C = Rc.transpose() * (g.p_G - sc.cameraCentre(sc.t_b));
  EXPECT_NEAR(after_C.z(), sc.depth(sc.t_b, X), 1e-9);
  EXPECT_LT((after_C.normalized() - before_C.normalized()).norm(), 1e-12);
}

TEST(FeatureEnhancer, DepthInterpolationIsExactOnlyForAFrontoParallelPlane) {
  // Level vehicle turning about z under level ice: the plane is parallel to the image plane, so
  // depth itself is constant and either interpolation is exact.
  Scene level;
  level.w = Vec3(0.0, 0.0, 0.15);
  level.R_DtoI = Mat3::Identity();
  State s1;
  level.fillClones(s1, {level.t_a, level.t_b});
  en::EnhancerOptions o;
  o.match.interpolation = en::DepthInterpolation::Depth;
  en::FeatureEnhancer depth_mode(o);
  depth_mode.addCloud(cloudAt(level, 100.8));
  Vec3 X;
  dvio::FeatureEstimate f = featureAt(level, Vec2(0.03, 0.02), 0.7, &X);
  ASSERT_EQ(depth_mode.refine(f, s1, extrinsicsOf(level), "x").verdict, en::FeatureVerdict::Enhanced);
  EXPECT_LT((f.p_G - X).norm(), 1e-9);

  // Tilted ice: interpolating depth is off at second order in the tilt, inverse depth is exact.
  Scene tilted;
  tilted.ice = {1.4, 0.15, 0.1};
  State s2;
  tilted.fillClones(s2, {tilted.t_a, tilted.t_b});
  en::FeatureEnhancer d2(o), inv;
  d2.addCloud(cloudAt(tilted, 100.8));
  inv.addCloud(cloudAt(tilted, 100.8));
  dvio::FeatureEstimate fd = featureAt(tilted, Vec2(0.12, -0.1), 1.2, &X), fi = fd;
  ASSERT_EQ(d2.refine(fd, s2, extrinsicsOf(tilted), "x").verdict, en::FeatureVerdict::Enhanced);
  ASSERT_EQ(inv.refine(fi, s2, extrinsicsOf(tilted), "x").verdict, en::FeatureVerdict::Enhanced);
  EXPECT_LT((fi.p_G - X).norm(), 1e-9);
  const double err_depth = (fd.p_G - X).norm();
  EXPECT_GT(err_depth, 1e-5);
  EXPECT_LT(err_depth, 0.02);
}

TEST(FeatureEnhancer, CloudOverAHoleIsRejectedBySigmaZ) {
  Scene sc;
  State s;
  sc.fillClones(s, {sc.t_a, sc.t_b});
  Vec3 X;
  const dvio::FeatureEstimate f0 = featureAt(sc, Vec2(0.0, 0.0), 1.25, &X);
  // Beam 3 goes up a hole to the water surface 0.9 m above the underside: its range is long.
  en::DvlCloud hole = cloudAt(sc, 100.9);
  const Vec3 dir = hole.p_D[2].normalized();
  const Vec3 dir_G = sc.R(100.9) * sc.R_DtoI * dir;
  hole.p_D[2] = (hole.p_D[2].norm() + 0.9 / dir_G.z()) * dir;

  // Algorithm 1 step 2 on its own: on level ice the hits are at {z, z, z + 0.9, z} whatever the
  // vehicle's tilt, a spread of 0.9·√3/4.
  const en::Pose at{sc.R(100.9), sc.p(100.9)};
  en::Transform cam;
  cam.R = sc.R_CtoG(sc.t_b);
  cam.p = sc.cameraCentre(sc.t_b);
  en::MatchOptions mo;
  const en::CloudMatch m = en::matchCloud(hole, at, {sc.R_DtoI, sc.p_ID}, cam, f0.observations.at(sc.t_b), mo);
  EXPECT_EQ(m.verdict, en::CloudVerdict::Hole);
  EXPECT_NEAR(m.sigma_z, 0.9 * std::sqrt(3.0) / 4.0, 1e-9);

  // In the enhancer: the hole cloud is nearest in time, rejected; the next one is used.
  en::FeatureEnhancer e;
  e.addCloud(cloudAt(sc, 100.5));
  e.addCloud(hole);
  dvio::FeatureEstimate f = f0;
  const en::FeatureResult r = e.refine(f, s, extrinsicsOf(sc), "x");
  ASSERT_EQ(r.verdict, en::FeatureVerdict::Enhanced);
  EXPECT_DOUBLE_EQ(r.cloud_time, 100.5);
  EXPECT_LT((f.p_G - X).norm(), 1e-9);
  EXPECT_EQ(e.statistics().cloud_holes, 1);

  // Only the hole cloud: the feature is left alone, and counted as a hole.
  en::FeatureEnhancer only;
  only.addCloud(hole);
  f = f0;
  EXPECT_EQ(only.refine(f, s, extrinsicsOf(sc), "x").verdict, en::FeatureVerdict::Hole);
  EXPECT_EQ(f.p_G, f0.p_G);
  EXPECT_FALSE(f.refined);
  EXPECT_EQ(only.statistics().hole, 1);

  // Without the test (σ_z large) the hole cloud bounds the feature and pulls it to a wrong depth.
  en::EnhancerOptions loose;
  loose.match.sigma_z = 10.0;
  en::FeatureEnhancer no_test(loose);
  no_test.addCloud(hole);
  f = f0;
  ASSERT_EQ(no_test.refine(f, s, extrinsicsOf(sc), "x").verdict, en::FeatureVerdict::Enhanced);
  EXPECT_GT((f.p_G - X).norm(), 0.05);
}

TEST(FeatureEnhancer, CloudsAreTriedNearestInTimeFirstAndTheFirstBoundingOneWins) {
  Scene sc;
  en::FeatureEnhancer e;
  for (double t : {100.12, 100.44, 100.55, 100.9}) e.addCloud(cloudAt(sc, t));
  const std::vector<size_t>& idx = e.nearestClouds(100.5);
  ASSERT_EQ(idx.size(), 4u);
  EXPECT_DOUBLE_EQ(e.buffer()[idx[0]].t, 100.55);
  EXPECT_DOUBLE_EQ(e.buffer()[idx[1]].t, 100.44);
  EXPECT_DOUBLE_EQ(e.buffer()[idx[2]].t, 100.12);
  EXPECT_DOUBLE_EQ(e.buffer()[idx[3]].t, 100.9);
  EXPECT_EQ(e.nearestClouds(200.0).size(), 4u);
  EXPECT_DOUBLE_EQ(e.buffer()[e.nearestClouds(200.0)[0]].t, 100.9);

  // Three clouds near the anchor t_b: the nearest (100.95) does not bound the feature (short
  // ranges: its quadrilateral is small and off to the side), the next (100.8) does and comes from
  // ice at 1.5 m, the third (100.6) from ice at 1.6 m.  The first bounding one decides.
  State s;
  sc.fillClones(s, {sc.t_a, sc.t_b});
  Vec3 X;
  const dvio::FeatureEstimate f0 = featureAt(sc, Vec2(0.02, 0.01), 1.2, &X);
  Scene higher = sc;
  higher.ice.z0 = 1.6;
  en::DvlCloud small = cloudAt(sc, 100.95);
  for (auto& p : small.p_D) p *= 0.2;
  en::FeatureEnhancer f_e;
  f_e.addCloud(cloudAt(higher, 100.6));
  f_e.addCloud(cloudAt(sc, 100.8));
  f_e.addCloud(small);
  dvio::FeatureEstimate f = f0;
  const en::FeatureResult r = f_e.refine(f, s, extrinsicsOf(sc), "x");
  ASSERT_EQ(r.verdict, en::FeatureVerdict::Enhanced);
  EXPECT_DOUBLE_EQ(r.cloud_time, 100.8);
  EXPECT_LT((f.p_G - X).norm(), 1e-9);

  // With m = 1 only the small cloud is tried: not bounded.
  en::EnhancerOptions one;
  one.clouds = 1;
  en::FeatureEnhancer m1(one);
  m1.addCloud(cloudAt(sc, 100.8));
  m1.addCloud(small);
  f = f0;
  EXPECT_EQ(m1.refine(f, s, extrinsicsOf(sc), "x").verdict, en::FeatureVerdict::NotBounded);
  EXPECT_EQ(f.p_G, f0.p_G);
}

TEST(FeatureEnhancer, SkipsCloudsOutsideTheCloneSpanAndFeaturesWithoutAnchor) {
  Scene sc;
  State s;
  sc.fillClones(s, {sc.t_a, sc.t_b});
  const dvio::FeatureEstimate f0 = featureAt(sc, Vec2(0.0, 0.0), 1.2, nullptr);
  en::FeatureEnhancer empty;
  dvio::FeatureEstimate f = f0;
  EXPECT_EQ(empty.refine(f, s, extrinsicsOf(sc), "x").verdict, en::FeatureVerdict::NoClouds);

  en::FeatureEnhancer e;
  e.addCloud(cloudAt(sc, 99.9));   // before the first clone
  e.addCloud(cloudAt(sc, 101.1));  // after the last one: the pose there is not known (Algorithm 1 step 1)
  f = f0;
  EXPECT_EQ(e.refine(f, s, extrinsicsOf(sc), "x").verdict, en::FeatureVerdict::OutsideCloneSpan);
  EXPECT_EQ(f.p_G, f0.p_G);
  // Once the window reaches the cloud's time the same cloud is usable.
  sc.fillClones(s, {101.2});
  f = f0;
  EXPECT_EQ(e.refine(f, s, extrinsicsOf(sc), "x").verdict, en::FeatureVerdict::Enhanced);

  // Far off the axis the feature is outside every cloud's quadrilateral.
  Vec3 X;
  dvio::FeatureEstimate far = featureAt(sc, Vec2(0.9, -0.9), 1.2, &X);
  far.observations.erase(sc.t_a);
  EXPECT_EQ(e.refine(far, s, extrinsicsOf(sc), "x").verdict, en::FeatureVerdict::NotBounded);

  // No observation at a clone of the window: no anchor.
  dvio::FeatureEstimate lost = f0;
  lost.observations = {{50.0, Vec2(0, 0)}};
  EXPECT_EQ(e.refine(lost, s, extrinsicsOf(sc), "x").verdict, en::FeatureVerdict::NoAnchor);
  EXPECT_EQ(e.statistics().no_anchor, 1);
  EXPECT_EQ(e.statistics().outside_span, 1);
  EXPECT_EQ(e.statistics().not_bounded, 1);
}

TEST(FeatureEnhancer, BufferKeepsTheLastBufferSeconds) {
  en::FeatureEnhancer e;  // 10 s
  Scene sc;
  for (int i = 0; i <= 80; ++i) e.addCloud(en::DvlCloud{0.25 * i, {}});
  EXPECT_DOUBLE_EQ(e.buffer().back().t, 20.0);
  EXPECT_DOUBLE_EQ(e.buffer().front().t, 10.0);
  EXPECT_EQ(e.buffer().size(), 41u);
  EXPECT_EQ(e.statistics().clouds_received, 81);
}

// ------------------------------------------------------------------ the plugin as the host loads it

void configureMeta(dvio::test::TestKernel& k, const Scene& sc) {
  auto& meta = k.mutableMeta();
  meta.imu_T_dvl.q = Quat(sc.R_DtoI);
  meta.imu_T_dvl.p = sc.p_ID;
  meta.imu_T_cam.q = Quat(sc.R_CtoI);
  meta.imu_T_cam.p = sc.p_CinI;
  meta.dvl.beam_dirs = sc.beams;
  meta.time_offset_dvl = 0.05;
}

std::string tempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / (name + "_" + std::to_string(::getpid()) + ".csv")).string();
}

TEST(DvlEnhancerPlugin, RefinesThroughTheFeatureRefinerRoleAndLogsDepths) {
  auto dvl = dvio::test::loadPlugin("dvl_velocity");  // outlives the enhancer and the kernel
  auto lp = dvio::test::loadPlugin("dvl_enhancer");
  EXPECT_EQ(lp.plugin->info().name, "dvl_enhancer");
  ASSERT_EQ(lp.plugin->info().roles.size(), 1u);
  EXPECT_EQ(lp.plugin->info().roles[0], dvio::Role::FeatureRefiner);
  Scene sc;
  sc.ice = {1.5, -0.08, 0.04};
  dvio::test::TestKernel k;
  configureMeta(k, sc);
  // The DVL plugin estimates the lever arm; meta.yaml's value is 0.3 m off.  The enhancer must use
  // the estimate (the state's calibration variable), so the result is exact only if it does.
  k.mutableMeta().imu_T_dvl.p = sc.p_ID + Vec3(0.3, 0.0, 0.0);
  // The DVL instance has a name of its own: the enhancer asks the kernel for the DVL frame's
  // extrinsic, whoever estimates it.
  k.configure(*dvl.plugin, "dvl_starboard",
              {{"estimate_translation", true},
               {"sigma_translation", 0.01},
               {"p_ID", std::vector<double>{sc.p_ID.x(), sc.p_ID.y(), sc.p_ID.z()}}});
  const std::string log = tempPath("dvio_enhancer_depths");
  lp.plugin->setInstanceName("dvl_enhancer");
  lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "dvl_enhancer", {{"depth_log", log}}), k);
  lp.plugin->bind(k);  // the second phase of the life cycle (Plugin::bind)
  EXPECT_EQ(k.subscriptions, (std::vector<std::string>{"dvl", "dvl_beams"}));  // the DVL's, then the enhancer's
  // Stamps are on the DVL clock: t_IMU = t_DVL + 0.05 (meta.yaml time_offset_dvl).
  EXPECT_DOUBLE_EQ(lp.plugin->processingTime(dvio::DvlBeamRanges(100.7, {1, 1, 1, 1})), 100.75);
  lp.plugin->onMeasurement(dvio::DvlBeamRanges(100.7, sc.ranges(100.75)), k);
  lp.plugin->onMeasurement(dvio::DvlBeamRanges(100.8, {1.0, std::nan(""), 1.0, 1.0}), k);  // 3 beams: skipped

  sc.fillClones(k.mutableState(), {sc.t_a, sc.t_b});
  dvio::FeatureRefiner* ref = lp.plugin->asFeatureRefiner();
  ASSERT_NE(ref, nullptr);
  Vec3 X;
  dvio::FeatureEstimate f = featureAt(sc, Vec2(-0.02, 0.03), 0.75, &X);
  EXPECT_TRUE(ref->refine(f, k.state(), k));
  EXPECT_LT((f.p_G - X).norm(), 1e-9);
  EXPECT_TRUE(f.refined);
  EXPECT_EQ(f.refined_by, "dvl_enhancer");
  dvio::FeatureEstimate far = featureAt(sc, Vec2(1.0, 1.0), 0.75, nullptr);
  far.id = 7;
  far.observations.erase(sc.t_a);
  const Vec3 far_before = far.p_G;
  EXPECT_FALSE(ref->refine(far, k.state(), k));
  EXPECT_EQ(far.p_G, far_before);

  lp.plugin->finish(k);
  EXPECT_EQ(k.reports.at("dvl_enhancer.clouds"), 2.0);
  EXPECT_EQ(k.reports.at("dvl_enhancer.clouds_incomplete"), 1.0);
  EXPECT_EQ(k.reports.at("dvl_enhancer.features"), 2.0);
  EXPECT_EQ(k.reports.at("dvl_enhancer.enhanced"), 1.0);
  EXPECT_DOUBLE_EQ(k.reports.at("dvl_enhancer.fraction_enhanced"), 0.5);
  EXPECT_NEAR(k.reports.at("dvl_enhancer.mean_abs_depth_change_m"), 0.25 * sc.depth(sc.t_b, X), 1e-9);
  EXPECT_EQ(k.reports.at("dvl_enhancer.not_bounded"), 1.0);

  // The depth log: a header and one row per feature considered.
  lp.plugin.reset();  // closes the file
  std::ifstream in(log);
  std::string header, row1, row2, extra;
  ASSERT_TRUE(std::getline(in, header));
  EXPECT_EQ(header, "id,anchor_time,u,v,z_b,z_a,verdict");
  ASSERT_TRUE(std::getline(in, row1));
  ASSERT_TRUE(std::getline(in, row2));
  EXPECT_FALSE(std::getline(in, extra));
  std::stringstream ss(row1);
  std::vector<std::string> cols;
  for (std::string c; std::getline(ss, c, ',');) cols.push_back(c);
  ASSERT_EQ(cols.size(), 7u);
  EXPECT_EQ(cols[0], "42");
  EXPECT_NEAR(std::stod(cols[1]), sc.t_b, 1e-9);
  EXPECT_NEAR(std::stod(cols[2]), -0.02, 1e-9);
  EXPECT_NEAR(std::stod(cols[4]), 0.75 * sc.depth(sc.t_b, X), 1e-8);
  EXPECT_NEAR(std::stod(cols[5]), sc.depth(sc.t_b, X), 1e-8);
  EXPECT_EQ(cols[6], "enhanced");
  EXPECT_NE(row2.find("not_bounded"), std::string::npos);
  EXPECT_EQ(row2.substr(0, 2), "7,");
  std::remove(log.c_str());
}

TEST(DvlEnhancerPlugin, RejectsBadParametersNamingTheKey) {
  auto lp = dvio::test::loadPlugin("dvl_enhancer");
  dvio::test::TestKernel k;
  configureMeta(k, Scene{});
  lp.plugin->setInstanceName("enh");
  auto expectError = [&](const std::string& name, const dvio::ParamValue& v) {
    try {
      lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "enh", {{name, v}}), k);
      ADD_FAILURE() << name << " accepted";
    } catch (const dvio::InputError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("key 'plugins.enh." + name + "' ", 0), 0u) << e.what();
    }
  };
  expectError("clouds", std::int64_t{0});
  expectError("sigma_z", -0.2);
  expectError("sigma_z", 0.0);
  expectError("buffer_seconds", 0.0);
  expectError("depth_log", std::string("/nonexistent-folder/x/depths.csv"));
  // A zero beam direction in meta.yaml cannot make a cloud.
  k.mutableMeta().dvl.beam_dirs[2] = Vec3::Zero();
  EXPECT_THROW(lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "enh", {}), k), dvio::InputError);
}

}  // namespace
