// The dvl_imu_init plugin as the host loads it, fed IMU, DVL and pressure samples of known motions
// in time order (as the kernel does before initialization): which method it picks and when, the
// initial state it returns (roll/pitch, gyro bias, GLOBAL velocity, pressure reference, covariance).
#include <gtest/gtest.h>

#include <cmath>
#include <optional>

#include "analytic_motion.hpp"
#include "dvl_imu_init_core.hpp"
#include "plugin_test_util.hpp"

namespace {

using dvio::Mat3;
using dvio::ParamValue;
using dvio::Quat;
using dvio::Vec3;
using dvio::test::AnalyticMotion;
using dvio::test::NoiseGen;
using dvio::test::TestKernel;

constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr double kRhoG = 1000.0 * 9.80733;

void configureMeta(TestKernel& k) {
  auto& meta = k.mutableMeta();
  meta.imu_T_dvl.q = Quat(dvio::rotationFromRpy(0.0, 0.0, 45.0 * kDeg));
  meta.imu_T_dvl.p = Vec3(0.15, 0.0, 0.20);
  meta.dvl_velocity_sigma = 0.05;
  // These DVLs share the IMU's clock, and the description says so: no time-offset search (the
  // search has its own tests, test_dvl_imu_init_core and tests/realdata).
  meta.time_offset_dvl = 0.0;
  meta.given["time_offsets.dvl"] = "test meta";
  // The vehicles' MEMS gyros have biases of 1-2e-3 rad/s per axis: their turn-on bias figure.
  meta.imu_gyro_bias = 2e-3;
}

struct Feed {
  std::optional<dvio::InitialState> result;
  double called_until = 0.0;
};

/// Feeds IMU (100 Hz), DVL (4 Hz) and pressure (2 Hz) in time order, asking for the initial state
/// after each item, until it comes or `t_end` is reached.
/// `dvl_lag`: the DVL's samples are stamped this much before the IMU time they hold (t_d).
Feed run(dvio::Plugin& p, TestKernel& k, const AnalyticMotion& m, double t_end, unsigned seed, double dvl_lag = 0.0) {
  NoiseGen noise(seed);
  const Mat3 R_DtoI = k.meta().imu_T_dvl.R();
  const Vec3 p_ID = k.meta().imu_T_dvl.p;
  dvio::Initializer* init = p.asInitializer();
  Feed f;
  int i = 0, j = 0, l = 0;
  while (true) {
    const double ti = 0.01 * i, tj = 0.013 + 0.25 * j, tl = 0.1 + 0.5 * l;
    const double t = std::min({ti, tj, tl});
    if (t > t_end) break;
    if (t == ti) {
      dvio::ImuSample s = m.imu(ti);
      s.w += noise.vec(8e-4);
      s.a += noise.vec(4.2e-3);
      init->addImu(s);
      ++i;
    } else if (t == tj) {
      const auto s = m.at(tj + dvl_lag);
      const Vec3 v = R_DtoI.transpose() * (s.R.transpose() * s.v + s.w.cross(p_ID)) + noise.vec(0.05);
      p.onMeasurement(dvio::DvlVelocity(tj, v, true), k);
      ++j;
    } else {
      const auto s = m.at(tl);
      p.onMeasurement(dvio::PressureReading(tl, 101325.0 + kRhoG * (4.0 - s.p.z()) + noise.scalar(100.0)), k);
      ++l;
    }
    f.called_until = t;
    if ((f.result = init->tryInitialize())) break;
  }
  return f;
}

double tiltErrorDeg(const Mat3& R_est, const Mat3& R_true) {
  const Eigen::Vector2d a = dvio::init::rollPitchOf(R_est), b = dvio::init::rollPitchOf(R_true);
  return std::max(std::abs(a(0) - b(0)), std::abs(a(1) - b(1))) / kDeg;
}

dvio::test::LoadedPlugin configured(TestKernel& k, const std::map<std::string, ParamValue>& over) {
  auto lp = dvio::test::loadPlugin("dvl_imu_init");
  lp.plugin->setInstanceName("init");
  lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "init", over), k);
  return lp;
}

AnalyticMotion hoveringVehicle() {
  AnalyticMotion m;
  m.R0 = dvio::rotationFromRpy(4.0 * kDeg, -3.0 * kDeg, 0.8);
  m.p0 = Vec3(0.0, 0.0, 0.0);
  m.bg = Vec3(0.002, -0.0015, 0.001);
  m.ba = Vec3(0.002, -0.003, 0.001);
  return m;
}

AnalyticMotion drivingVehicle() {
  // Strongly tilted so that an IMU-frame velocity would differ from the global one by ~0.2 m/s.
  AnalyticMotion m;
  m.R0 = dvio::rotationFromRpy(10.0 * kDeg, -15.0 * kDeg, 0.6);
  m.vel = Vec3(0.6, 0.05, 0.0);
  m.px = {3.0, 0.15, -0.38};  // surge 0.15-1.05 m/s: never slow enough to pass for static
  m.py = {0.3, 0.5, 1.0};
  m.pz = {0.5, 0.3, 0.0};
  m.bg = Vec3(0.002, -0.0015, 0.001);
  m.ba = Vec3(0.002, -0.003, 0.001);
  return m;
}

TEST(DvlImuInitPlugin, IsAnInitializerSubscribedToDvlAndPressure) {
  TestKernel k;
  configureMeta(k);
  auto lp = configured(k, {});
  EXPECT_EQ(lp.plugin->info().name, "dvl_imu_init");
  ASSERT_NE(lp.plugin->asInitializer(), nullptr);
  EXPECT_EQ(lp.plugin->info().roles, std::vector<dvio::Role>({dvio::Role::Initializer}));
  EXPECT_EQ(k.subscriptions, (std::vector<std::string>{"dvl", "pressure"}));
}

TEST(DvlImuInitPlugin, AutoModeUsesTheStaticMethodOnAHoveringStart) {
  TestKernel k;
  configureMeta(k);
  auto lp = configured(k, {});
  const AnalyticMotion m = hoveringVehicle();
  const Feed f = run(*lp.plugin, k, m, 30.0, 1);
  ASSERT_TRUE(f.result);
  const dvio::InitialState& s = *f.result;
  EXPECT_EQ(s.method, "static");
  EXPECT_NEAR(s.t, 2.0, 0.011);  // as soon as one static window (2 s) is full
  EXPECT_LT(tiltErrorDeg(s.q_ItoG.toRotationMatrix(), m.R0), 0.1);
  EXPECT_NEAR(dvio::yawOf(s.q_ItoG.toRotationMatrix()), 0.0, 1e-9);
  EXPECT_LT((s.bg - m.bg).norm(), 0.1 * m.bg.norm());
  EXPECT_LT(s.v.norm(), 0.06);
  EXPECT_EQ(s.p.norm(), 0.0);
  ASSERT_EQ(s.references.count("pressure_reference_pa"), 1u);
  EXPECT_NEAR(s.references.at("pressure_reference_pa"), 101325.0 + kRhoG * 4.0, 100.0);
  EXPECT_TRUE(k.logger_.contains("initialized at t = 2.000 s by the static method"));
  // Covariance: symmetric positive definite with the configured sigmas.
  const Eigen::Matrix<double, 15, 15> P = s.P;
  EXPECT_LT((P - P.transpose()).norm(), 1e-15);
  const Eigen::LLT<Eigen::Matrix<double, 15, 15>> llt(P);
  EXPECT_EQ(llt.info(), Eigen::Success);
  EXPECT_NEAR(P(6, 6), 0.05 * 0.05, 1e-15);
  EXPECT_NEAR(P(12, 12), 0.02 * 0.02, 1e-15);
  EXPECT_GT((P.block<3, 3>(0, 12).norm()), 0.0);  // tilt / accelerometer-bias correlation
  // Roll/pitch sigma about the global horizontal axes, yaw sigma about the vertical.
  const Mat3 R = s.q_ItoG.toRotationMatrix();
  const Mat3 PG = R * P.block<3, 3>(0, 0) * R.transpose();
  EXPECT_NEAR(std::sqrt(PG(2, 2)), 0.001, 1e-4);
  EXPECT_GT(std::sqrt(PG(0, 0)), 0.005);
}

TEST(DvlImuInitPlugin, AutoModeUsesTheDvlAidedMethodOnAMovingStartWithAGlobalVelocity) {
  TestKernel k;
  configureMeta(k);
  auto lp = configured(k, {});
  const AnalyticMotion m = drivingVehicle();
  const Feed f = run(*lp.plugin, k, m, 60.0, 2);
  ASSERT_TRUE(f.result);
  const dvio::InitialState& s = *f.result;
  EXPECT_EQ(s.method, "dvl-aided");
  EXPECT_NEAR(s.t, 20.0, 0.3);  // the first full 20 s window
  EXPECT_TRUE(k.logger_.contains("moving start"));
  EXPECT_TRUE(k.logger_.contains("by the DVL-aided method"));
  const auto truth = m.at(s.t);
  const Mat3 R = s.q_ItoG.toRotationMatrix();
  EXPECT_LT(tiltErrorDeg(R, truth.R), 0.1);
  EXPECT_LT((s.bg - m.bg).norm(), 0.1 * m.bg.norm());
  // The true velocity in the estimate's global frame (which has the initial yaw as 0).
  const Mat3 Rz = Eigen::AngleAxisd(-dvio::yawOf(truth.R), Vec3::UnitZ()).toRotationMatrix();
  const Vec3 v_true = Rz * truth.v;
  EXPECT_LT((s.v - v_true).norm(), 0.05) << s.v.transpose() << " vs " << v_true.transpose();
  ASSERT_EQ(s.references.count("pressure_reference_pa"), 1u);
  // The vehicle heaves by up to 0.5 m (5 kPa): the reference is the pressure at s.t within the
  // noise of the few samples it uses (100 Pa each, i.e. 1 cm).
  EXPECT_NEAR(s.references.at("pressure_reference_pa"), 101325.0 + kRhoG * (4.0 - truth.p.z()), 150.0);
  EXPECT_EQ(k.reports.at("init.dvl_aided"), 1.0);
}

TEST(DvlImuInitPlugin, ForcedModes) {
  {  // static mode on a moving start: waits, says why, never uses moving data
    TestKernel k;
    configureMeta(k);
    auto lp = configured(k, {{"mode", std::string("static")}});
    const Feed f = run(*lp.plugin, k, drivingVehicle(), 25.0, 3);
    EXPECT_FALSE(f.result);
    EXPECT_TRUE(k.logger_.contains("mode static: cannot start until a window is static"));
  }
  {  // dvl_aided mode on a hovering start
    TestKernel k;
    configureMeta(k);
    auto lp = configured(k, {{"mode", std::string("dvl_aided")}, {"dvl_window", 10.0}});
    const AnalyticMotion m = hoveringVehicle();
    const Feed f = run(*lp.plugin, k, m, 30.0, 4);
    ASSERT_TRUE(f.result);
    EXPECT_EQ(f.result->method, "dvl-aided");
    EXPECT_NEAR(f.result->t, 10.0, 0.3);
    EXPECT_LT(tiltErrorDeg(f.result->q_ItoG.toRotationMatrix(), m.R0), 0.1);
  }
}

/// IMU only (no DVL, no pressure), 100 Hz, with white noise and an optional two-tone vibration of
/// amplitude `vib` (m/s^2; a tenth of it in rad/s on the gyro), until a state comes or t_end.
Feed runImuOnly(dvio::Plugin& p, const AnalyticMotion& m, double t_end, unsigned seed, double vib = 0.0) {
  NoiseGen noise(seed);
  dvio::Initializer* init = p.asInitializer();
  Feed f;
  for (int i = 0; 0.01 * i <= t_end; ++i) {
    const double t = 0.01 * i;
    dvio::ImuSample s = m.imu(t);
    s.w += noise.vec(8e-4);
    s.a += noise.vec(4.2e-3);
    const double v1 = std::sin(2 * 3.14159265358979 * 31.7 * t), v2 = std::sin(2 * 3.14159265358979 * 43.1 * t + 1);
    s.a += vib * Vec3(v1, v2, 0.5 * (v1 + v2));
    s.w += 0.1 * vib * Vec3(v2, v1, 0.5 * (v1 - v2));
    init->addImu(s);
    f.called_until = t;
    if ((f.result = init->tryInitialize())) break;
  }
  return f;
}

TEST(DvlImuInitPlugin, AVibratingStillStartIsStatic) {
  // 0.5 m/s^2 and 0.05 rad/s of vibration: 100 times the sample noise; the old absolute thresholds
  // (0.02 m/s^2, 0.005 rad/s per-axis std) never passed it.
  TestKernel k;
  configureMeta(k);
  auto lp = configured(k, {});
  const AnalyticMotion m = hoveringVehicle();
  const Feed f = runImuOnly(*lp.plugin, m, 10.0, 11, 0.5);
  ASSERT_TRUE(f.result);
  EXPECT_EQ(f.result->method, "static");
  EXPECT_NEAR(f.result->t, 2.0, 0.011);
  EXPECT_LT(tiltErrorDeg(f.result->q_ItoG.toRotationMatrix(), m.R0), 0.3);
  EXPECT_TRUE(k.logger_.contains("vibration"));
}

TEST(DvlImuInitPlugin, WithoutADvlItNeverWaitsForOneAndSaysOnceWhy) {
  TestKernel k;
  configureMeta(k);
  auto lp = configured(k, {});
  // Manoeuvring (surge of 1.9 m/s^2 amplitude, period 2.5 s): no window is static.
  AnalyticMotion m = drivingVehicle();
  m.px = {0.3, 2.5, 0.0};
  const Feed f = runImuOnly(*lp.plugin, m, 30.0, 12);
  EXPECT_FALSE(f.result);
  int said = 0;
  for (const auto& l : k.logger_.lines) said += l.second.find("no DVL samples") != std::string::npos ? 1 : 0;
  EXPECT_EQ(said, 1);
  EXPECT_FALSE(k.logger_.contains("window for the DVL-aided alignment"));
  EXPECT_TRUE(k.logger_.contains("init.static_accel_allowance"));  // what to set
  lp.plugin->finish(k);
  EXPECT_TRUE(k.logger_.contains("never initialized: no window was static and there is no DVL"));
}

TEST(DvlImuInitPlugin, RejectsBadParameters) {
  auto expectError = [](const std::map<std::string, ParamValue>& over, const std::string& key) {
    TestKernel k;
    // The exception is caught while its library is loaded (its type lives there).
    auto lp = dvio::test::loadPlugin("dvl_imu_init");
    lp.plugin->setInstanceName("init");
    try {
      lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "init", over), k);
      ADD_FAILURE() << "no error for " << key;
    } catch (const dvio::InputError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("key 'init." + key + "' ", 0), 0u) << e.what();
    }
  };
  expectError({{"dvl_sigma", std::vector<double>{0.05, 0.05}}}, "dvl_sigma");
  expectError({{"static_window", 0.0}}, "static_window");
  expectError({{"min_dvl_samples", std::int64_t{2}}}, "min_dvl_samples");
  expectError({{"p_ID", std::vector<double>{1.0, 2.0}}}, "p_ID");
  expectError({{"R_DtoI", std::vector<double>{0.0, 0.0, 0.0, 0.0}}}, "R_DtoI");
  expectError({{"dvl_sigma", std::vector<double>{0.05, 0.0, 0.05}}}, "dvl_sigma");
  expectError({{"static_block", 1.0}}, "static_block");  // 3 blocks must fit into the 2 s window
  expectError({{"static_percentile", 1.0}}, "static_percentile");
  expectError({{"static_accel_allowance", std::vector<double>{-0.1}}}, "static_accel_allowance");
}

}  // namespace

/// Issue 23: a DVL whose clock the description does not give is searched for, found, and handed
/// on: the DVL stamps of the driving vehicle lag by 0.7 s.
TEST(DvlImuInitPlugin, AMovingStartFindsAnUnknownDvlClockAndHandsItOn) {
  TestKernel k;
  configureMeta(k);
  k.mutableMeta().given.erase("time_offsets.dvl");
  auto lp = configured(k, {});
  AnalyticMotion m = drivingVehicle();
  m.yaw = {20.0 * kDeg, 0.3, 0.0};  // a turning vehicle: the offset shows in the fit
  const Feed f = run(*lp.plugin, k, m, 60.0, 5, /*dvl_lag=*/0.7);
  ASSERT_TRUE(f.result);
  EXPECT_EQ(f.result->method, "dvl-aided");
  ASSERT_EQ(f.result->references.count("time_offset.dvl"), 1u);
  ASSERT_EQ(f.result->references.count("time_offset_sigma.dvl"), 1u);
  const double td = f.result->references.at("time_offset.dvl"), sigma = f.result->references.at("time_offset_sigma.dvl");
  EXPECT_NEAR(td, 0.7, 0.15);
  EXPECT_LT(std::abs(td - 0.7), 3.0 * sigma) << "sigma " << sigma;
  EXPECT_LT(sigma, 0.2);
  EXPECT_NEAR(k.reports.at("init.dvl_time_offset_s"), f.result->references.at("time_offset.dvl"), 1e-12);
  bool said = false;
  for (const auto& l : k.setup_notes) said = said || l.find("DVL time offset") != std::string::npos;
  EXPECT_TRUE(said);
}
