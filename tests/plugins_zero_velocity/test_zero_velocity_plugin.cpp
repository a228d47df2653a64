// The zero_velocity plugin in the real kernel (Estimator on in-memory datasets): standstill
// detection on simulated still and moving data, the covariance while still (Monte Carlo NEES: no
// overconfident collapse), and on the real EuRoC fixture with configs/case11.yaml (the MAV's 4.7 s
// on the floor before take-off: the position must move less than 2 cm).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <boost/math/distributions/chi_squared.hpp>

#include "dvio/runtime/config.hpp"
#include "dvio/runtime/estimator.hpp"
#include "euroc_fixture.hpp"

namespace {

using dvio::Mat3;
using dvio::Vec3;
constexpr double kG = 9.80733;
constexpr double kPi = 3.14159265358979323846;

struct Scene {
  double duration = 30.0, imu_rate = 100.0, cam_rate = 15.0;
  double gyro_density = 8e-5, accel_density = 4.2e-4;  // the simulator's (paper's) figures
  double vib_accel = 0.0;                              // m/s², two-tone rotor-like vibration
  double speed = 0.0;                                  // m/s along G x, constant (an IMU cannot see it)
  double surge = 0.0;                                  // m/s², amplitude of a 4 s back-and-forth acceleration
  int features = 60;
  double pixel_sigma = 1.0, f = 400.0;
  Mat3 R0 = dvio::rotationFromRpy(0.04, -0.03, 0.0);
};

/// IMU of a vehicle at attitude R0 (biases drawn per seed), and a camera (= IMU frame) seeing
/// landmarks 4 m ahead, with pixel noise.  Truth: position x(t) = speed t + surge motion.
dvio::Dataset makeDataset(const Scene& sc, unsigned seed, Vec3* bg_out = nullptr) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> N(0.0, 1.0);
  dvio::Dataset ds;
  ds.source = "test:zero_velocity";
  ds.meta.imu_rate = sc.imu_rate;
  ds.meta.camera_rate = sc.cam_rate;
  ds.meta.imu_noise.gyro_noise = sc.gyro_density;
  ds.meta.imu_noise.accel_noise = sc.accel_density;
  ds.meta.pixel_sigma = sc.pixel_sigma;
  ds.meta.camera.fx = ds.meta.camera.fy = sc.f;
  const Vec3 bg = 5e-4 * Vec3(N(rng), N(rng), N(rng)), ba = 1e-2 * Vec3(N(rng), N(rng), N(rng));
  if (bg_out) *bg_out = bg;
  const double sg = sc.gyro_density * std::sqrt(sc.imu_rate), sa = sc.accel_density * std::sqrt(sc.imu_rate);
  const double w_s = 2 * kPi / 4.0;
  auto accelG = [&](double t) { return Vec3(sc.surge * std::sin(w_s * t), 0, 0); };
  auto posG = [&](double t) {
    return Vec3(sc.speed * t + sc.surge / w_s * (t - std::sin(w_s * t) / w_s), 0, 0);
  };
  for (int i = 0; i <= static_cast<int>(sc.duration * sc.imu_rate); ++i) {
    const double t = i / sc.imu_rate;
    dvio::ImuSample s;
    s.t = t;
    s.w = bg + sg * Vec3(N(rng), N(rng), N(rng));
    s.a = sc.R0.transpose() * (accelG(t) + Vec3(0, 0, kG)) + ba + sa * Vec3(N(rng), N(rng), N(rng));
    const double v1 = std::sin(2 * kPi * 37.3 * t), v2 = std::sin(2 * kPi * 43.9 * t + 1.0);
    s.a += sc.vib_accel * Vec3(v1, v2, 0.5 * (v1 + v2));
    ds.imu.push_back(s);
  }
  // Landmarks in G, ahead of the camera (camera = IMU frame, looking along its z).
  std::uniform_real_distribution<double> U(-1.5, 1.5);
  std::vector<Vec3> L;
  for (int j = 0; j < sc.features; ++j) L.push_back(sc.R0 * Vec3(U(rng), U(rng), 4.0));
  auto& frames = ds.streams[dvio::mtype::kFeatures];
  for (int i = 0; i <= static_cast<int>(sc.duration * sc.cam_rate); ++i) {
    const double t = i / sc.cam_rate + 0.003;
    std::vector<dvio::FeatureObservation> obs;
    for (int j = 0; j < sc.features; ++j) {
      const Vec3 p = sc.R0.transpose() * (L[static_cast<size_t>(j)] - posG(t));
      obs.push_back({j, p.x() / p.z() + sc.pixel_sigma / sc.f * N(rng), p.y() / p.z() + sc.pixel_sigma / sc.f * N(rng)});
    }
    frames.push_back(std::make_shared<dvio::FeatureFrame>(t, std::move(obs)));
  }
  return ds;
}

dvio::RunConfig zuptConfig(const std::string& extra = "") {
  const dvio::ConfigNode root = dvio::parseConfigText(
      "init: { type: dvl_imu_init }\n"
      // The scenes' vibration is a pure two-tone sinusoid (it integrates to millimetres per second):
      // the consistency checked here is against the densities the data were made with, so the
      // run keeps them instead of the scatter it measures (imu.noise_from_data, docs/config.md).
      "imu: { noise_from_data: false }\n"
      "plugins:\n"
      "  zero_velocity: { streams: [features]" + extra + " }\n"
      "output: { rate: 10 }\n",
      "zupt_test.yaml");
  return dvio::interpretRunConfig(root, "zupt_test.yaml");
}

struct Outcome {
  dvio::RunSummary sum;
  Vec3 v, p;
  Mat3 P_v, P_p;
  double p_sigma0 = 0.0;
};

Outcome run(const dvio::RunConfig& cfg, dvio::Dataset ds) {
  dvio::StderrLogger log(dvio::LogLevel::Off);
  dvio::Estimator est(cfg, log);
  est.open(std::move(ds));
  Outcome o;
  o.sum = est.run();
  const auto& s = est.state();
  o.v = s.imu.v->value();
  o.p = s.imu.p->value();
  o.P_v = s.covariance().block<3, 3>(s.imu.v->index(), s.imu.v->index());
  o.P_p = s.covariance().block<3, 3>(s.imu.p->index(), s.imu.p->index());
  if (!o.sum.covariances.empty()) o.p_sigma0 = std::sqrt(o.sum.covariances.front().P_pos.trace());
  return o;
}

double reportOf(const dvio::RunSummary& s, const std::string& key) {
  const auto it = s.report.find("zero_velocity." + key);
  return it == s.report.end() ? -1.0 : it->second;
}

/// χ²(dof) quantile over dof: bounds of a mean NEES over seeds.
double chi2PerDof(double dof, double q) { return boost::math::quantile(boost::math::chi_squared(dof), q) / dof; }

TEST(ZeroVelocityPlugin, StillVehicleStaysPutWithAnHonestCovariance) {
  for (const double vib : {0.0, 0.5}) {
    Scene sc;
    sc.vib_accel = vib;
    const int seeds = 12;
    double nees_v = 0.0, nees_p = 0.0;
    for (int k = 0; k < seeds; ++k) {
      const Outcome o = run(zuptConfig(), makeDataset(sc, 10 + static_cast<unsigned>(k)));
      ASSERT_TRUE(o.sum.ok) << o.sum.failure;
      ASSERT_EQ(o.sum.init_method, "static");
      // Every frame after the IMU window is full is a standstill, decided by the disparity.
      EXPECT_GT(reportOf(o.sum, "still_by_disparity"), 0.9 * sc.duration * sc.cam_rate - 40) << vib;
      EXPECT_GT(reportOf(o.sum, "velocity_updates"), 0.9 * reportOf(o.sum, "still"));
      EXPECT_LT(o.p.norm(), 0.01) << "seed " << k << " vib " << vib;
      // The position is unobservable: its sigma grows from the initial one, never collapses.
      EXPECT_GT(std::sqrt(o.P_p.trace()), o.p_sigma0);
      nees_v += o.v.dot(o.P_v.ldlt().solve(o.v));
      nees_p += o.p.dot(o.P_p.ldlt().solve(o.p));
    }
    nees_v /= seeds;
    nees_p /= seeds;
    // Mean NEES of a 3-vector over 12 seeds: 99 % band of chi2(36)/12 (times 3 / 3).
    const double lo = 3.0 * chi2PerDof(3.0 * seeds, 0.005), hi = 3.0 * chi2PerDof(3.0 * seeds, 0.995);
    EXPECT_LT(nees_v, hi) << "velocity NEES (overconfident?), vibration " << vib;
    EXPECT_LT(nees_p, hi) << "position NEES, vibration " << vib;
    // Not grossly pessimistic either (a NEES far below its dimension hides information).
    EXPECT_GT(nees_v, 0.1 * lo) << "velocity NEES, vibration " << vib;
  }
}

TEST(ZeroVelocityPlugin, AConstantVelocityIsSeenByTheCameraNotByTheImu) {
  Scene sc;
  sc.speed = 0.2;  // 20 mm per frame at 4 m (1.3 px, near the 1 px noise); 10 px over the 0.5 s
                   // disparity baseline.  The IMU test alone would call it still.
  const Outcome o = run(zuptConfig(), makeDataset(sc, 3));
  EXPECT_EQ(reportOf(o.sum, "still"), 0.0);
  EXPECT_GT(reportOf(o.sum, "moving_by_disparity"), 0.9 * sc.duration * sc.cam_rate - 40);
  EXPECT_EQ(reportOf(o.sum, "velocity_updates"), 0.0);
}

TEST(ZeroVelocityPlugin, WithoutTracksTheImuDecides) {
  Scene sc;
  sc.features = 0;  // frames without tracks: only the trigger
  {  // still: updates from the IMU test
    const Outcome o = run(zuptConfig(), makeDataset(sc, 4));
    ASSERT_TRUE(o.sum.ok) << o.sum.failure;
    EXPECT_EQ(reportOf(o.sum, "still_by_disparity"), 0.0);
    EXPECT_GT(reportOf(o.sum, "still"), 0.9 * sc.duration * sc.cam_rate - 40);
    EXPECT_LT(o.p.norm(), 0.01);
  }
  {  // surging back and forth after a still start: no update while it accelerates
    Scene m = sc;
    m.surge = 0.3;
    dvio::Dataset ds = makeDataset(m, 5);
    const Outcome o = run(zuptConfig(), std::move(ds));
    // The first 2 s are still only for the initializer's window, then the surge shows (its
    // acceleration is a sine that starts at 0): most triggers are moving.
    EXPECT_LT(reportOf(o.sum, "still"), 0.1 * m.duration * m.cam_rate);
  }
}

TEST(ZeroVelocityPlugin, RejectsBadParameters) {
  dvio::StderrLogger log(dvio::LogLevel::Off);
  auto expectError = [&](const std::string& extra, const std::string& key) {
    try {
      dvio::Estimator est(zuptConfig(extra), log);
      est.open(makeDataset(Scene{}, 1));
      ADD_FAILURE() << "no error for " << extra;
    } catch (const dvio::InputError& e) {
      EXPECT_NE(std::string(e.what()).find("plugins.zero_velocity." + key), std::string::npos) << e.what();
    }
  };
  expectError(", window: 0.4, block: 0.2", "block");
  expectError(", sigma_v: 0", "sigma_v");
  expectError(", percentile: 1.5", "percentile");
  expectError(", disparity_baseline: -1", "disparity_baseline");
}

// ------------------------------------------------------------------ the real EuRoC fixture

TEST(ZeroVelocityPlugin, EurocCase11HoldsThePositionOnTheFloor) {
  if (!dvio::test::eurocFixturePresent()) GTEST_SKIP() << "EuRoC fixture not found at " << dvio::test::eurocFixtureDir();
  dvio::Dataset ds = dvio::test::eurocFixtureDataset(true);
  const double t_last_frame = ds.streams[dvio::mtype::kCamera].back()->t;
  // Only the still part: the images end 4.7 s in, before take-off (ground truth moves < 3 mm).
  while (!ds.imu.empty() && ds.imu.back().t > t_last_frame + 0.01) ds.imu.pop_back();
  for (const std::string c : {"case08", "case11"}) {
    const dvio::RunConfig cfg = dvio::loadRunConfig(std::string(DVIO_SOURCE_DIR) + "/configs/" + c + ".yaml", {});
    dvio::StderrLogger log(dvio::LogLevel::Off);
    dvio::Estimator est(cfg, log);
    est.open(dvio::Dataset(ds));
    const dvio::RunSummary s = est.run();
    ASSERT_FALSE(s.trajectory.empty()) << c << ": " << s.failure;
    EXPECT_EQ(s.init_method, "static") << c;
    double moved = 0.0;
    for (const auto& p : s.trajectory) moved = std::max(moved, (p.p - s.trajectory.front().p).norm());
    std::cout << c << ": status " << (s.ok ? "ok" : s.failure) << ", largest excursion over the still part "
              << moved * 100 << " cm, " << s.trajectory.size() << " poses\n";
    if (c == "case11") {
      EXPECT_TRUE(s.ok) << s.failure;
      EXPECT_LT(moved, 0.02) << "case 11 on the floor";
      EXPECT_GT(s.report.at("zero_velocity.velocity_updates"), 40.0);
    }
  }
}

}  // namespace
