// zero_velocity models: the update Jacobians against central differences, the rotation-compensated
// disparity on known camera motions, and the standstill test (dvio/standstill.hpp) on simulated
// still / vibrating / moving IMUs and on the real EuRoC fixture.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "dvio/standstill.hpp"
#include "euroc_fixture.hpp"
#include "zero_velocity_model.hpp"

namespace {

using dvio::Mat3;
using dvio::Vec3;
namespace zv = dvio::zupt;
constexpr double kG = 9.80733;
constexpr double kPi = 3.14159265358979323846;

TEST(ZeroVelocityModel, ImuMeasurementJacobiansMatchCentralDifferences) {
  const Mat3 R = dvio::rotationFromRpy(0.3, -0.2, 1.1);
  const Vec3 bg(0.01, -0.02, 0.005), ba(0.05, -0.03, 0.02);
  const Vec3 mw(0.012, -0.018, 0.004), ma(0.3, -0.4, 9.7);
  const zv::ImuUpdate u = zv::imuUpdate(mw, ma, R, bg, ba, kG);
  const double h = 1e-6;
  for (int i = 0; i < 3; ++i) {
    const Vec3 e = Vec3::Unit(i) * h;
    // r = z − h(x): ∂r/∂x = −∂h/∂x, and H is ∂h/∂x for the error R = R̂ Exp(δθ), b = b̂ + δb.
    const Eigen::Matrix<double, 6, 1> num_theta = (zv::stillImuReadings(R * dvio::expSO3(e), bg, ba, kG) -
                            zv::stillImuReadings(R * dvio::expSO3(-e), bg, ba, kG)) /
                           (2 * h);
    const Eigen::Matrix<double, 6, 1> num_bg = (zv::stillImuReadings(R, bg + e, ba, kG) - zv::stillImuReadings(R, bg - e, ba, kG)) / (2 * h);
    const Eigen::Matrix<double, 6, 1> num_ba = (zv::stillImuReadings(R, bg, ba + e, kG) - zv::stillImuReadings(R, bg, ba - e, kG)) / (2 * h);
    EXPECT_LT((num_theta - u.H_theta.col(i)).norm(), 1e-6 * std::max(1.0, num_theta.norm())) << i;
    EXPECT_LT((num_bg - u.H_bg.col(i)).norm(), 1e-8) << i;
    EXPECT_LT((num_ba - u.H_ba.col(i)).norm(), 1e-8) << i;
  }
  // The residual is z − h(x̂).
  const Eigen::Matrix<double, 6, 1> h_hat = zv::stillImuReadings(R, bg, ba, kG);
  EXPECT_LT((u.r.head<3>() - (mw - h_hat.head<3>())).norm(), 1e-12);
  EXPECT_LT((u.r.tail<3>() - (ma - h_hat.tail<3>())).norm(), 1e-12);
}

TEST(ZeroVelocityModel, StillImuReadingsAreWhatAStillImuMeasures) {
  // Independent expectation: a level IMU reads +g on z; rolled by 90° about x, +g on y.
  EXPECT_LT((zv::stillImuReadings(Mat3::Identity(), Vec3::Zero(), Vec3::Zero(), kG).tail<3>() - Vec3(0, 0, kG)).norm(),
            1e-12);
  const Mat3 roll90 = dvio::rotationFromRpy(kPi / 2, 0.0, 0.0);
  EXPECT_LT((zv::stillImuReadings(roll90, Vec3::Zero(), Vec3::Zero(), kG).tail<3>() - Vec3(0, kG, 0)).norm(), 1e-9);
}

TEST(ZeroVelocityModel, VelocityJacobianMatchesCentralDifferences) {
  const Vec3 v(0.02, -0.01, 0.005);
  const zv::VelocityUpdate u = zv::velocityUpdate(v);
  EXPECT_LT((u.r + v).norm(), 1e-15);
  const double h = 1e-6;
  for (int i = 0; i < 3; ++i) {
    const Vec3 e = Vec3::Unit(i) * h;
    // h(v) = v; r = 0 − h
    const Vec3 num = ((v + e) - (v - e)) / (2 * h);
    EXPECT_LT((num - u.H_v.col(i)).norm(), 1e-9);
  }
}

/// Two frames of a camera at depth 2-8 m looking at points; the second frame is rotated by `dR`
/// (R_C1toC2) and translated by `t` (in C2).
std::vector<zv::Correspondence> twoFrames(const Mat3& R_C1toC2, const Vec3& t_C2, double px_sigma, double f,
                                          unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(-0.5, 0.5), D(2.0, 8.0);
  std::normal_distribution<double> N(0.0, px_sigma / f);
  std::vector<zv::Correspondence> c;
  for (int i = 0; i < 200; ++i) {
    const Vec3 p1 = Vec3(U(rng), U(rng), 1.0) * D(rng);
    const Vec3 p2 = R_C1toC2 * p1 + t_C2;
    c.push_back({Eigen::Vector2d(p1.x() / p1.z() + N(rng), p1.y() / p1.z() + N(rng)),
                 Eigen::Vector2d(p2.x() / p2.z() + N(rng), p2.y() / p2.z() + N(rng))});
  }
  return c;
}

TEST(ZeroVelocityModel, DisparityRemovesRotationAndSeesTranslation) {
  const double f = 450.0, sigma = 0.5;
  std::vector<double> scratch;
  const Mat3 R = dvio::rotationFromRpy(0.02, -0.015, 0.03);  // ~1.5 deg: ~12 px of raw disparity
  const double q = [] {
    const boost::math::chi_squared d(400.0);
    return boost::math::quantile(d, 0.999) / 400.0;
  }();
  const double bound = zv::disparityBound(sigma, 0.0, q);
  // Pure rotation: after compensation only the pixel noise is left and passes its own bound.
  const auto rot = zv::rotationCompensatedDisparity(twoFrames(R, Vec3::Zero(), sigma, f, 1), R, f, scratch);
  EXPECT_EQ(rot.count, 200);
  EXPECT_NEAR(rot.mean_sq_px, 4.0 * sigma * sigma, 0.3 * 4.0 * sigma * sigma);  // two components of N(0, 2 sigma^2)
  EXPECT_LE(rot.mean_sq_px, bound);
  // Without compensation the same frames are far from still.
  const auto raw = zv::rotationCompensatedDisparity(twoFrames(R, Vec3::Zero(), sigma, f, 1), Mat3::Identity(), f, scratch);
  EXPECT_GT(raw.median_px, 10.0);
  // 2 cm of translation between frames at 2-8 m: ~2-4 px, far above the bound.
  const auto tr = zv::rotationCompensatedDisparity(twoFrames(R, Vec3(0.02, 0.0, 0.0), sigma, f, 2), R, f, scratch);
  EXPECT_GT(tr.mean_sq_px, 3.0 * bound);
}

// ------------------------------------------------------------------ standstill test

struct ImuSim {
  double rate = 200.0, gyro_density = 1.7e-4, accel_density = 2.0e-3;
  double vib_accel = 0.0, vib_gyro = 0.0;  // amplitude of rotor-like vibration (two tones)
  Mat3 R0 = dvio::rotationFromRpy(0.05, -0.03, 0.4);
  Vec3 bg = Vec3(0.002, -0.001, 0.003), ba = Vec3(0.03, -0.02, 0.01);
  // Motion: a horizontal acceleration a_amp sin(2π t / period) in G, and a roll wobble
  // wobble sin(2π t / period) (rad) with zero mean rate over a window of one period.
  double a_amp = 0.0, period = 2.0, wobble = 0.0;
  std::vector<dvio::ImuSample> make(double t0, double duration, unsigned seed) const {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> N(0.0, 1.0);
    std::vector<dvio::ImuSample> out;
    const double sg = gyro_density * std::sqrt(rate), sa = accel_density * std::sqrt(rate);
    for (int i = 0; i <= static_cast<int>(duration * rate); ++i) {
      const double t = t0 + i / rate;
      const double ph = 2 * kPi * (t - t0) / period;
      const Mat3 R = R0 * dvio::expSO3(Vec3(wobble * std::sin(ph), 0, 0));
      const double roll_rate = wobble * 2 * kPi / period * std::cos(ph);
      const Vec3 a_G(a_amp * std::sin(2 * kPi * (t - t0) / period), 0.0, 0.0);
      dvio::ImuSample s;
      s.t = t;
      s.w = Vec3(roll_rate, 0, 0) + bg + sg * Vec3(N(rng), N(rng), N(rng));
      s.a = R.transpose() * (a_G + Vec3(0, 0, kG)) + ba + sa * Vec3(N(rng), N(rng), N(rng));
      const double v1 = std::sin(2 * kPi * 61.3 * t), v2 = std::sin(2 * kPi * 87.1 * t + 1.0);
      s.a += vib_accel * Vec3(v1, v2, 0.5 * (v1 + v2));
      s.w += vib_gyro * Vec3(v2, v1, 0.5 * (v1 - v2));
      out.push_back(s);
    }
    return out;
  }
};

dvio::StandstillOptions optionsFor(const ImuSim& m) {
  dvio::StandstillOptions o;
  o.gyro_noise = m.gyro_density;
  o.accel_noise = m.accel_density;
  o.gravity = kG;
  o.force_sigma = 0.05;
  return o;
}

/// Fraction of `trials` 2 s windows the test calls still.
double stillFraction(const ImuSim& m, int trials, dvio::StandstillOptions o) {
  dvio::StandstillTest test(o);
  int still = 0;
  for (int k = 0; k < trials; ++k) {
    const auto imu = m.make(10.0 * k, 2.0, 100 + static_cast<unsigned>(k));
    still += test(imu.data(), imu.size()).still(kG) ? 1 : 0;
  }
  return static_cast<double>(still) / trials;
}

TEST(Standstill, AStillImuPassesAtItsFalseAlarmRate) {
  ImuSim m;
  // Three accelerometer axes at 99.9 % each (and the magnitude test at 3 sigma): ~0.6 % false alarms.
  EXPECT_GE(stillFraction(m, 200, optionsFor(m)), 0.98);
}

TEST(Standstill, RotorVibrationFortyTimesTheNoiseIsStillStill) {
  ImuSim m;
  m.vib_accel = 0.8;   // m/s², the EuRoC MAV on the floor (README of the fixture)
  m.vib_gyro = 0.06;   // rad/s
  EXPECT_GE(stillFraction(m, 100, optionsFor(m)), 0.97);
  // The old absolute thresholds (0.005 rad/s, 0.02 m/s² per-axis std) would never pass it.
  const auto imu = m.make(0.0, 2.0, 7);
  const dvio::StandstillStats st = dvio::StandstillTest(optionsFor(m))(imu.data(), imu.size());
  EXPECT_GT(st.accel_vibration, 0.4);  // measured, and reported
}

TEST(Standstill, AWobblingButUnacceleratedImuIsStill) {
  // 3 deg of roll wobble changes the specific force by up to 0.5 m/s² over the window: the gyro
  // compensation keeps it constant.  (A steady turn is not still: its rate is not the bias.)
  ImuSim m;
  m.wobble = 3.0 * kPi / 180.0;
  EXPECT_GE(stillFraction(m, 100, optionsFor(m)), 0.97);
  // A large gyro bias (0.08 rad/s, the EuRoC unit's z axis) is not a rotation either.
  ImuSim biased = m;
  biased.bg = Vec3(-0.002, 0.02, 0.08);
  EXPECT_GE(stillFraction(biased, 100, optionsFor(biased)), 0.97);
}

TEST(Standstill, AcceleratingIsMovingAndTheTestScalesWithTheNoise) {
  ImuSim m;
  m.a_amp = 0.3;  // m/s², a vehicle surging back and forth (period 2 s)
  EXPECT_LE(stillFraction(m, 100, optionsFor(m)), 0.02);
  // A gentler motion (0.2 m/s²) hides in a noisy, vibrating IMU but not in a quiet one.
  ImuSim quiet = m, noisy = m;
  quiet.a_amp = noisy.a_amp = 0.2;
  quiet.accel_density = 4.2e-4;
  quiet.gyro_density = 8e-5;
  noisy.vib_accel = 2.5;
  EXPECT_LE(stillFraction(quiet, 100, optionsFor(quiet)), 0.02);
  EXPECT_GE(stillFraction(noisy, 100, optionsFor(noisy)), 0.9);
}

TEST(Standstill, AVerticalAccelerationFailsTheGravityMagnitude) {
  ImuSim m;
  std::vector<dvio::ImuSample> imu = m.make(0.0, 2.0, 3);
  for (auto& s : imu) s.a *= (kG + 0.4) / kG;  // a constant 0.4 m/s² upwards: no scatter, wrong |f|
  const dvio::StandstillStats st = dvio::StandstillTest(optionsFor(m))(imu.data(), imu.size());
  EXPECT_TRUE(st.scatterOk());
  EXPECT_FALSE(st.forceOk(kG));
}

// ------------------------------------------------------------------ the real EuRoC fixture

TEST(Standstill, EurocFixtureStillOnTheFloorMovingInFlight) {
  if (!dvio::test::eurocFixturePresent()) GTEST_SKIP() << "EuRoC fixture not found at " << dvio::test::eurocFixtureDir();
  const dvio::Dataset ds = dvio::test::eurocFixtureDataset(false);
  dvio::StandstillOptions o;
  o.gyro_noise = ds.meta.imu_noise.gyro_noise;
  o.accel_noise = ds.meta.imu_noise.accel_noise;
  o.gravity = ds.meta.gravity;
  o.force_sigma = 0.05;
  dvio::StandstillTest test(o);
  const double t0 = ds.imu.front().t;
  auto verdict = [&](double from, double len) {
    std::size_t a = 0;
    while (ds.imu[a].t < t0 + from) ++a;
    std::size_t b = a;
    while (b < ds.imu.size() && ds.imu[b].t < t0 + from + len) ++b;
    return test(ds.imu.data() + a, b - a);
  };
  // The MAV stands on the floor for ~5 s (ground truth moves < 3 mm): every 2 s window ending by
  // 3.5 s is still, despite rotor vibration of up to 0.8 m/s².
  for (double from = 0.0; from <= 1.5 + 1e-9; from += 0.25) {
    const dvio::StandstillStats st = verdict(from, 2.0);
    EXPECT_TRUE(st.still(ds.meta.gravity)) << "window at " << from << " s: ratio " << st.accel_ratio << ", gyro "
                                           << st.gyro_ratio << " of "
                                           << st.threshold << ", |f| " << st.force_norm;
  }
  // In flight (ground truth: moving from 5.5 s on) most 2 s windows are moving; the MAV's slow
  // stretches (constant velocity, hover-like) are what no IMU test can tell from standing.
  int moving = 0, n = 0;
  for (double from = 10.0; from < 140.0; from += 2.0, ++n) moving += verdict(from, 2.0).still(ds.meta.gravity) ? 0 : 1;
  std::cout << "EuRoC flight: " << moving << " of " << n << " 2 s windows moving\n";
  EXPECT_GE(static_cast<double>(moving) / n, 0.75) << moving << " of " << n;

  // The initializer also tests the gyro's block means (rate allowance = its gyro-bias prior,
  // 5e-4 rad/s): the window it starts from (0-2 s) is still.  (Later floor windows are marginal,
  // ratio up to 4.2 of 3.3: the rotors' vibration, aliased by the 200 Hz sampling, does not average
  // down as white noise over a block.)
  dvio::StandstillOptions oi = o;
  oi.rate_allowance = 5e-4;
  dvio::StandstillTest init_test(oi);
  {
    std::size_t b = 0;
    while (b < ds.imu.size() && ds.imu[b].t < t0 + 2.0) ++b;
    const dvio::StandstillStats st = init_test(ds.imu.data(), b);
    EXPECT_TRUE(st.still(ds.meta.gravity)) << "gyro ratio " << st.gyro_ratio << " of " << st.threshold;
    EXPECT_GT(st.gyro_ratio, 0.0);
  }
}

TEST(Standstill, ARateThatChangesIsMovingForTheInitializerButNotForZeroVelocity) {
  // A 3 deg roll wobble (period 2 s): the gyro-compensated specific force stays put, the rate swings
  // by 0.16 rad/s.  A vehicle rocking in place has no velocity (zero-velocity updates apply), but
  // the static alignment, which takes the window's mean rate as the gyro bias, must not start
  // from it (DvlE2E: the calibration manoeuvre's start took 0.005 rad/s of roll rate as bias).
  ImuSim m;
  m.wobble = 3.0 * kPi / 180.0;
  dvio::StandstillOptions zv = optionsFor(m), init = optionsFor(m);
  init.rate_allowance = 5e-4;
  EXPECT_GE(stillFraction(m, 100, zv), 0.97);
  EXPECT_LE(stillFraction(m, 100, init), 0.02);
  // A still IMU (with a large bias) passes both.
  ImuSim still;
  still.bg = Vec3(-0.002, 0.02, 0.08);
  dvio::StandstillOptions init_still = optionsFor(still);
  init_still.rate_allowance = 5e-4;
  EXPECT_GE(stillFraction(still, 200, init_still), 0.97);
}

}  // namespace
