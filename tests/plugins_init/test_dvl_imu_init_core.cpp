// Alignment algorithms of the dvl_imu_init initializer (dvl_imu_init_core.hpp) on simulated noisy
// IMU/DVL data synthesized from known motions: roll/pitch within 0.1 degrees and gyro bias within
// 10% (issue 4), for the static window and for moving starts.
#include <gtest/gtest.h>

#include <vector>

#include "analytic_motion.hpp"
#include "dvl_imu_init_core.hpp"

namespace {

using dvio::Mat3;
using dvio::Vec3;
namespace di = dvio::init;
using dvio::test::AnalyticMotion;
using dvio::test::NoiseGen;

constexpr double kDeg = 3.14159265358979323846 / 180.0;
// IMU of PRODUCT.md §4 / NOTES (GLRC): densities, sampled at 100 Hz.
constexpr double kRate = 100.0;
constexpr double kGyroSigma = 8.0e-5 * 10.0;   // rad/s per sample
constexpr double kAccelSigma = 4.2e-4 * 10.0;  // m/s^2 per sample
constexpr double kDvlSigma = 0.05;             // m/s per axis
constexpr double kWindow = 20.0;               // s, the plugin's default dvl_window

struct Sim {
  std::vector<dvio::ImuSample> imu;
  std::vector<di::DvlSampleI> dvl;
};

const Mat3 kR_DtoI = dvio::rotationFromRpy(3.14159265358979323846, 0.0, 0.1);  // an upward-looking DVL
const Vec3 kP_ID(0.25, -0.05, 0.30);

Sim simulate(const AnalyticMotion& m, double t0, double t1, unsigned seed) {
  NoiseGen noise(seed);
  Sim s;
  for (double t = t0; t <= t1 + 1e-9; t += 1.0 / kRate) {
    dvio::ImuSample x = m.imu(t);
    x.w += noise.vec(kGyroSigma);
    x.a += noise.vec(kAccelSigma);
    s.imu.push_back(x);
  }
  for (double t = t0 + 0.013; t <= t1; t += 0.25) {
    const auto st = m.at(t);
    const Vec3 v_D = kR_DtoI.transpose() * (st.R.transpose() * st.v + st.w.cross(kP_ID));
    s.dvl.push_back({t, v_D + noise.vec(kDvlSigma)});
  }
  return s;
}

di::DvlAidedOptions options(const Sim& s) {
  di::DvlAidedOptions o;
  o.R_DtoI = kR_DtoI;
  o.p_ID = kP_ID;
  o.dvl_sigma = Vec3::Constant(kDvlSigma);
  Vec3 mw = Vec3::Zero();
  for (const auto& x : s.imu) mw += x.w;
  o.bg_prior = mw / static_cast<double>(s.imu.size());
  o.bg_prior_sigma = 0.01;
  return o;
}

double tiltErrorDeg(const Mat3& R_est, const Mat3& R_true) {
  const Eigen::Vector2d a = di::rollPitchOf(R_est), b = di::rollPitchOf(R_true);
  return std::max(std::abs(a(0) - b(0)), std::abs(a(1) - b(1))) / kDeg;
}

TEST(DvlImuInitCore, AttitudeFromUpInvertsRollPitch) {
  for (double roll : {-0.4, 0.0, 0.1, 0.7})
    for (double pitch : {-0.5, 0.0, 0.3}) {
      const Mat3 R = dvio::rotationFromRpy(roll, pitch, 1.3);
      const Mat3 A = di::attitudeFromUp(R.transpose() * Vec3::UnitZ());
      const Eigen::Vector2d rp = di::rollPitchOf(A);
      EXPECT_NEAR(rp(0), roll, 1e-12);
      EXPECT_NEAR(rp(1), pitch, 1e-12);
      EXPECT_NEAR(dvio::yawOf(A), 0.0, 1e-12);
    }
}

TEST(DvlImuInitCore, StaticWindowRecoversRollPitchAndGyroBias) {
  for (unsigned seed = 1; seed <= 5; ++seed) {
    AnalyticMotion m;
    m.R0 = dvio::rotationFromRpy(4.0 * kDeg, -3.0 * kDeg, 0.8);
    m.p0 = Vec3(0.0, 0.0, -4.0);
    m.bg = Vec3(0.002, -0.003, 0.0015);
    m.ba = Vec3(0.003, -0.002, 0.004);
    const Sim s = simulate(m, 0.0, 2.0, seed);
    const di::StaticAlignment a = di::staticAlignment(s.imu.data(), s.imu.size());
    EXPECT_LT(tiltErrorDeg(a.R_ItoG, m.R0), 0.1) << "seed " << seed;
    EXPECT_LT((a.bg - m.bg).norm(), 0.1 * m.bg.norm()) << "seed " << seed;
    EXPECT_NEAR(dvio::yawOf(a.R_ItoG), 0.0, 1e-12);
    EXPECT_NEAR(a.specific_force_norm, m.gravity, 0.01);
  }
}

/// A hovering vehicle rolls and pitches a little (here 0.5 and 0.4 degrees at 3-5 s periods): the
/// mean rate then misreads the bias by the net rotation of the window (here by several times the
/// bias), the gyro-compensated alignment does not (its horizontal components; the vertical one
/// keeps the mean rate).  Over 2 s its own noise floor is about 1e-4 rad/s.
TEST(DvlImuInitCore, GyroCompensatedStaticAlignmentToleratesSmallRotations) {
  for (unsigned seed = 1; seed <= 5; ++seed) {
    AnalyticMotion m;
    m.R0 = dvio::rotationFromRpy(4.0 * kDeg, -3.0 * kDeg, 0.8);
    m.roll = {0.5 * kDeg, 2.0, 0.3};
    m.pitch = {0.4 * kDeg, 1.3, 1.1};
    m.bg = Vec3(0.002, -0.0015, 0.001);
    m.ba = Vec3(0.003, -0.002, 0.004);
    const Sim s = simulate(m, 0.0, 2.0, 300 + seed);
    const di::StaticAlignment mean = di::staticAlignment(s.imu.data(), s.imu.size());
    di::DvlAidedOptions o;
    o.bg_prior = mean.mean_w;
    di::DvlAidedSolver solver;
    std::vector<di::DvlSampleI> scratch;
    const di::DvlAidedAlignment a =
        di::gyroCompensatedStaticAlignment(solver, s.imu.data(), s.imu.size(), 0.003, o, scratch);
    ASSERT_TRUE(a.ok);
    const auto truth = m.at(s.imu.back().t);
    EXPECT_LT(tiltErrorDeg(a.R_ItoG_end, truth.R), 0.1) << "seed " << seed;
    const Vec3 up = truth.R.transpose() * Vec3::UnitZ();
    auto horizontal = [&](const Vec3& e) { return Vec3(e - up * up.dot(e)); };
    EXPECT_LT(horizontal(a.bg - m.bg).norm(), 0.1 * m.bg.norm()) << "seed " << seed;
    // The mean rate is off by far more (the test is not blind).
    EXPECT_GT(horizontal(mean.bg - m.bg).norm(), 0.5 * m.bg.norm()) << "seed " << seed;
  }
}

/// The initial covariance's tilt/accelerometer-bias correlation: the error an uncorrected b_a
/// causes is δθ = ⌊û⌋ b_a / g (first order), checked on noise-free data.
TEST(DvlImuInitCore, TiltErrorFromAccelBiasMatchesItsJacobian) {
  AnalyticMotion m;
  m.R0 = dvio::rotationFromRpy(6.0 * kDeg, 2.0 * kDeg, 0.0);
  m.ba = Vec3(0.05, -0.03, 0.02);
  std::vector<dvio::ImuSample> imu;
  for (int k = 0; k < 100; ++k) imu.push_back(m.imu(0.01 * k));
  const di::StaticAlignment a = di::staticAlignment(imu.data(), imu.size());
  const Vec3 dtheta = dvio::logSO3(a.R_ItoG.transpose() * m.R0);  // R = R̂ Exp(δθ)
  const Vec3 up = a.up_I;
  const Vec3 perp = dtheta - up * up.dot(dtheta);
  const Vec3 predicted = di::tiltAccelBiasJacobian(up, m.gravity) * m.ba;
  EXPECT_GT(predicted.norm(), 1e-3);
  EXPECT_LT((perp - predicted).norm(), 0.02 * predicted.norm());
}

AnalyticMotion surgingVehicle() {
  // Holds its attitude while surging, swaying and heaving: a mean surge acceleration of 0.06 m/s^2
  // over the window, i.e. 0.3 degrees of apparent tilt for a static alignment.
  AnalyticMotion m;
  m.R0 = dvio::rotationFromRpy(3.0 * kDeg, -5.0 * kDeg, 0.5);
  m.vel = Vec3(0.3, 0.05, 0.0);
  m.px = {4.0, 0.15, -0.38};  // surge: a half period of its acceleration spans the window
  m.py = {0.3, 0.5, 1.0};
  m.pz = {0.1, 0.6, 0.0};
  m.bg = Vec3(0.002, -0.003, 0.0015);
  m.ba = Vec3(0.002, -0.001, 0.003);
  return m;
}

TEST(DvlImuInitCore, DvlAidedRecoversRollPitchBiasAndVelocityFromAMovingStart) {
  for (unsigned seed = 1; seed <= 5; ++seed) {
    const AnalyticMotion m = surgingVehicle();
    const double t0 = 3.0, t1 = 3.0 + kWindow;
    const Sim s = simulate(m, t0, t1, 100 + seed);
    di::DvlAidedSolver solver;
    const di::DvlAidedAlignment a = solver.solve(s.imu.data(), s.imu.size(), s.dvl.data(), s.dvl.size(), options(s));
    ASSERT_TRUE(a.ok);
    const auto truth = m.at(s.imu.back().t);
    EXPECT_LT(tiltErrorDeg(a.R_ItoG_end, truth.R), 0.1) << "seed " << seed;
    EXPECT_LT((a.bg - m.bg).norm(), 0.1 * m.bg.norm()) << "seed " << seed << ": " << a.bg.transpose();
    EXPECT_NEAR(a.g0.norm(), m.gravity, 0.05);
    // IMU-frame velocity at the end of the window (the global one differs by the yaw convention).
    EXPECT_LT((a.v_I_end - truth.R.transpose() * truth.v).norm(), 0.05) << "seed " << seed;
    EXPECT_LT(a.chi2_per_dof, 2.0);
    EXPECT_TRUE(a.attitude_held);
    EXPECT_EQ(a.dvl_used, static_cast<int>(s.dvl.size()));
    // The static method on the same window is off by far more than the tolerance.
    const di::StaticAlignment st = di::staticAlignment(s.imu.data(), s.imu.size());
    EXPECT_GT(tiltErrorDeg(st.R_ItoG, m.R0), 0.2);
  }
}

/// A vehicle that rolls, pitches and yaws while moving: the gravity direction is tracked through
/// the gyro, and the bias components the tilt sees are corrected by the joint fit.  The component
/// about the vertical is unobservable here (a turn and a bias look alike) and is not checked.
TEST(DvlImuInitCore, DvlAidedHandlesRotationDuringTheWindow) {
  for (unsigned seed = 1; seed <= 5; ++seed) {
    AnalyticMotion m = surgingVehicle();
    m.roll = {3.0 * kDeg, 0.9, 0.2};
    m.pitch = {2.0 * kDeg, 0.6, 1.0};
    m.yaw = {8.0 * kDeg, 0.3, 0.0};
    const Sim s = simulate(m, 0.0, kWindow, 200 + seed);
    di::DvlAidedSolver solver;
    const di::DvlAidedAlignment a = solver.solve(s.imu.data(), s.imu.size(), s.dvl.data(), s.dvl.size(), options(s));
    ASSERT_TRUE(a.ok);
    const auto truth = m.at(s.imu.back().t);
    EXPECT_LT(tiltErrorDeg(a.R_ItoG_end, truth.R), 0.1) << "seed " << seed;
    const Vec3 up = truth.R.transpose() * Vec3::UnitZ();
    const Vec3 err = a.bg - m.bg;
    EXPECT_LT((err - up * up.dot(err)).norm(), 0.1 * m.bg.norm()) << "seed " << seed;
    // The whole bias error is consistent with the covariance the fit reports (chi-square 3 dof,
    // 99.9%): the initializer hands that covariance to the filter.
    EXPECT_LT(err.dot(a.bg_cov.ldlt().solve(err)), 16.27) << "seed " << seed;
    EXPECT_LT((a.v_I_end - truth.R.transpose() * truth.v).norm(), 0.05) << "seed " << seed;
    EXPECT_FALSE(a.attitude_held);
  }
}

TEST(DvlImuInitCore, PressureReferenceFollowsAVerticalMotion) {
  // Rising at 0.1 m/s: the reference at the window end is the pressure there, not the mean.
  std::vector<di::PressureSampleI> p;
  NoiseGen noise(5);
  const double rho_g = 1025.0 * 9.80733;
  for (double t = 0.0; t <= 8.0; t += 0.5) p.push_back({t, 101325.0 + rho_g * (4.0 - 0.1 * t) + noise.scalar(20.0)});
  const double expected = 101325.0 + rho_g * (4.0 - 0.1 * 8.0);
  EXPECT_NEAR(di::pressureAt(p.data(), p.size(), 8.0), expected, 30.0);
  // Two samples: their mean (a line through two noisy points would extrapolate the noise).
  EXPECT_DOUBLE_EQ(di::pressureAt(p.data(), 2, 8.0), 0.5 * (p[0].pa + p[1].pa));
}

}  // namespace

/// The DVL-IMU time offset (issue 23): a DVL whose stamps lag the IMU by t_d (its samples are
/// stamped t − t_d for the velocity at IMU time t) is found by the search over +-2 s, to within a
/// few hundredths of a second, and its reported sigma covers the error; the fit at the found offset
/// holds while the one at 0 does not.  A 1 Hz DVL as on the real survey, a turning vehicle.
TEST(DvlImuInitCore, TheTimeOffsetSearchFindsALaggingDvlClock) {
  constexpr double kSigma = 0.02;  // the real survey's DVL (its README)
  for (double td_true : {1.0, -0.6, 0.25}) {
    AnalyticMotion m = surgingVehicle();
    m.yaw = {25.0 * kDeg, 0.4, 0.0};  // turning: the rotated velocity changes within a second
    m.roll = {3.0 * kDeg, 0.9, 0.2};
    const double t0 = 0.0, t1 = 26.0;
    NoiseGen noise(300);
    std::vector<dvio::ImuSample> imu;
    for (double t = t0; t <= t1 + 1e-9; t += 1.0 / kRate) {
      dvio::ImuSample x = m.imu(t);
      x.w += noise.vec(kGyroSigma);
      x.a += noise.vec(kAccelSigma);
      imu.push_back(x);
    }
    std::vector<di::DvlSampleI> dvl_raw;  // on the DVL's clock
    for (double t = t0 + 0.37; t <= t1; t += 1.0) {
      const auto st = m.at(t);
      const Vec3 v_D = kR_DtoI.transpose() * (st.R.transpose() * st.v + st.w.cross(kP_ID));
      dvl_raw.push_back({t - td_true, v_D + noise.vec(kSigma)});
    }
    di::DvlAidedOptions o;
    o.R_DtoI = kR_DtoI;
    o.p_ID = kP_ID;
    o.dvl_sigma = Vec3::Constant(kSigma);
    o.bg_prior_sigma = 0.01;
    o.bg_hold_sigma = 0.0;
    di::DvlAidedSolver solver;
    std::vector<di::DvlSampleI> scratch;
    const di::TimeOffsetSearch r = di::searchTimeOffset(solver, imu.data(), imu.size(), dvl_raw.data(), dvl_raw.size(),
                                                        o, 0.0, 2.0, 0.05, scratch);
    ASSERT_TRUE(r.ok);
    EXPECT_FALSE(r.at_edge);
    EXPECT_NEAR(r.t_d, td_true, 0.1) << "true offset " << td_true;
    EXPECT_LT(std::abs(r.t_d - td_true), 3.0 * r.sigma) << "sigma " << r.sigma;
    EXPECT_LT(r.sigma, 0.06);
    EXPECT_LT(r.chi2_per_dof, 2.0);
    if (std::abs(td_true) > 0.5) {
      EXPECT_GT(r.chi2_per_dof_at_center, 3.0 * r.chi2_per_dof);
    }
  }
}

/// The white-noise level from first differences: the generating sigma of a smooth motion's
/// readings, within 15 % (the largest of three axes), whatever the motion (the turning vehicle
/// above); broadband vibration of 0.35 m/s^2 per sample shows as its density.
TEST(DvlImuInitCore, TheImuScatterIsTheReadingsWhiteNoise) {
  AnalyticMotion m = surgingVehicle();
  m.yaw = {25.0 * kDeg, 0.4, 0.0};
  auto make = [&](double broadband, unsigned seed) {
    NoiseGen noise(seed);
    std::vector<dvio::ImuSample> imu;
    for (double t = 0.0; t <= 20.0; t += 1.0 / kRate) {
      dvio::ImuSample x = m.imu(t);
      x.w += noise.vec(kGyroSigma);
      x.a += noise.vec(kAccelSigma) + noise.vec(broadband);
      imu.push_back(x);
    }
    return di::imuScatter(imu.data(), imu.size());
  };
  const double d_g = kGyroSigma / std::sqrt(kRate), d_a = kAccelSigma / std::sqrt(kRate);
  const di::ImuScatter white = make(0.0, 301);
  EXPECT_NEAR(white.gyro_density, d_g, 0.15 * d_g);
  EXPECT_NEAR(white.accel_density, d_a, 0.15 * d_a);
  EXPECT_NEAR(white.span, 20.0, 0.02);
  const double vib = 0.35;
  const di::ImuScatter v = make(vib, 302);
  const double expected = std::hypot(kAccelSigma, vib) / std::sqrt(kRate);
  EXPECT_NEAR(v.accel_density, expected, 0.15 * expected);
}
