// Sensor models against independent expectations: the paper's Eq. 5 for the DVL, ray-plane
// distances on a flat ice, holes as outliers, the hydrostatic pressure, noise levels, and noise-free
// IMU data that the kernel's propagator integrates back onto the ground truth.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "dvio/runtime/propagator.hpp"
#include "dvio/sim/scenario.hpp"
#include "dvio/sim/sensors.hpp"
#include "dvio/sim/simulator.hpp"
#include "sim_test_util.hpp"

namespace dvio::sim {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

ScenarioParams noiseFreeScenario(double duration) {
  ScenarioParams sc = loadScenario(simtest::scenarioFile(), {"camera.mode=none"});
  makeNoiseFree(sc);
  sc.duration = duration;
  return sc;
}

/// A tilted, turning, moving state (independent of any trajectory class).
KinematicState movingState() {
  KinematicState s;
  s.t = 3.0;
  s.q = Quat(rotationFromRpy(4.0 * kDeg, -3.0 * kDeg, 37.0 * kDeg));
  s.p = Vec3(1.0, -2.0, 0.3);
  s.v = Vec3(0.35, -0.12, 0.05);
  s.a = Vec3(0.02, 0.01, -0.03);
  s.w = Vec3(0.03, -0.02, 0.15);
  return s;
}

/// Eq. 5 written out with rotation matrices: v_D = ^I_D R^T (^I_G R ^G v + ⌊ω⌋ ^I p_D).
Vec3 eq5(const KinematicState& s, const Extrinsic& e) {
  const Mat3 R_GtoI = s.q.toRotationMatrix().transpose();
  const Mat3 R_DtoI = e.q.toRotationMatrix();
  return R_DtoI.transpose() * (R_GtoI * s.v + skew(s.w) * e.p);
}

IceSurfaceParams flatIce(double z) {
  IceSurfaceParams p;
  p.mean_z = z;
  p.water_level_z = z + 0.3;
  p.undulation_amplitude = 0.0;
  p.roughness_amplitude = 0.0;
  p.texture_size = 16;
  return p;
}

DvlSimParams dvlParams() {
  DvlSimParams d;
  d.imu_T_dvl.p = Vec3(0.15, 0.02, 0.2);
  d.imu_T_dvl.q = Quat(rotationFromRpy(1.0 * kDeg, -2.0 * kDeg, 45.0 * kDeg));
  d.velocity_sigma = 0.0;
  d.range_sigma = 0.0;
  return d;
}

TEST(DvlSimulator, JanusBeamsAreUnitAt25DegreesAndSymmetric) {
  const auto b = DvlSimulator::janusBeams(25.0, 45.0);
  Vec3 sum = Vec3::Zero();
  for (const Vec3& d : b) {
    EXPECT_NEAR(d.norm(), 1.0, 1e-15);
    EXPECT_NEAR(std::acos(d.z()), 25.0 * kDeg, 1e-12);
    sum += d;
  }
  EXPECT_NEAR(sum.x(), 0.0, 1e-15);
  EXPECT_NEAR(sum.y(), 0.0, 1e-15);
  EXPECT_NEAR(std::atan2(b[0].y(), b[0].x()), 45.0 * kDeg, 1e-12);
}

TEST(DvlSimulator, NoiseFreeVelocityEqualsEq5AndRangesEqualRayPlaneDistances) {
  const double h = 1.8;
  const IceSurface ice(flatIce(h));
  const DvlSimParams dp = dvlParams();
  const DvlSimulator dvl(dp, iceRayCaster(ice));
  std::mt19937_64 rng(1);
  for (int k = 0; k < 20; ++k) {
    KinematicState s = movingState();
    s.q = Quat(rotationFromRpy(0.01 * k, -0.015 * k, 0.3 * k));
    s.w = Vec3(0.01 * k, -0.02, 0.1 - 0.01 * k);
    s.p.z() = -0.5 + 0.05 * k;
    const DvlPing ping = dvl.measure(s, rng);
    ASSERT_TRUE(ping.valid);
    EXPECT_EQ(ping.beams, 4);
    EXPECT_LT((ping.v - eq5(s, dp.imu_T_dvl)).norm(), 1e-9);
    // Ray-plane distance from the DVL's position along each rotated beam.
    const Mat3 R = s.q.toRotationMatrix(), R_DI = dp.imu_T_dvl.q.toRotationMatrix();
    const Vec3 o = s.p + R * dp.imu_T_dvl.p;
    const auto beams = DvlSimulator::janusBeams(25.0, 45.0);
    for (size_t i = 0; i < 4; ++i) {
      const Vec3 d = R * R_DI * beams[i];
      EXPECT_NEAR(ping.range[i], (h - o.z()) / d.z(), 1e-7) << "beam " << i;
      EXPECT_FALSE(ping.hole[i]);
    }
  }
}

TEST(DvlSimulator, BeamThroughAHoleReturnsTheWaterSurfaceRange) {
  const double h = 1.5;
  IceSurfaceParams ip = flatIce(h);
  // A drilled hole where beam 1 of a level DVL at the origin meets the ice.
  const auto beams = DvlSimulator::janusBeams(25.0, 45.0);
  const Vec3 hit = beams[0] * (h / beams[0].z());
  Hole hole;
  hole.x = hit.x();
  hole.y = hit.y();
  hole.half_x = hole.half_y = 0.15;
  hole.round = true;
  ip.holes = {hole};
  const IceSurface ice(ip);
  DvlSimParams dp;
  dp.velocity_sigma = 0.0;
  dp.range_sigma = 0.0;
  const DvlSimulator dvl(dp, iceRayCaster(ice));
  KinematicState s;
  s.v = Vec3(0.3, 0.0, 0.0);
  std::mt19937_64 rng(1);
  const DvlPing ping = dvl.measure(s, rng);
  EXPECT_TRUE(ping.hole[0]);
  EXPECT_NEAR(ping.range[0], ip.water_level_z / beams[0].z(), 1e-6);  // the outlier: longer by 0.3/cos25
  EXPECT_GT(ping.range[0] - h / beams[0].z(), 0.3);
  for (size_t i = 1; i < 4; ++i) {
    EXPECT_FALSE(ping.hole[i]);
    EXPECT_NEAR(ping.range[i], h / beams[i].z(), 1e-7);
  }
  EXPECT_TRUE(ping.valid);
  EXPECT_LT((ping.v - s.v).norm(), 1e-12);  // the still water in the hole reflects the same Doppler
}

TEST(DvlSimulator, ThreeBeamsStillSolveTwoDoNot) {
  const DvlSimParams dp = dvlParams();
  const KinematicState s = movingState();
  // A caster with beams lost selectively (by the sign of the beam's G x and y components).
  auto plane = [](const Vec3& o, const Vec3& d, double) -> std::optional<RayHit> {
    RayHit r;
    r.range = (2.0 - o.z()) / d.z();
    r.point = o + r.range * d;
    return r;
  };
  std::mt19937_64 rng(3);
  const DvlSimulator three(dp, [&](const Vec3& o, const Vec3& d, double m) -> std::optional<RayHit> {
    if (d.x() < 0.0 && d.y() < 0.0) return std::nullopt;
    return plane(o, d, m);
  });
  const DvlPing p3 = three.measure(s, rng);
  EXPECT_EQ(p3.beams, 3);
  ASSERT_TRUE(p3.valid);
  EXPECT_LT((p3.v - eq5(s, dp.imu_T_dvl)).norm(), 1e-9);
  EXPECT_EQ(std::count_if(p3.range.begin(), p3.range.end(), [](double r) { return std::isnan(r); }), 1);

  const DvlSimulator two(dp, [&](const Vec3& o, const Vec3& d, double m) -> std::optional<RayHit> {
    if (d.x() < 0.0) return std::nullopt;
    return plane(o, d, m);
  });
  const DvlPing p2 = two.measure(s, rng);
  EXPECT_EQ(p2.beams, 2);
  EXPECT_FALSE(p2.valid);
  EXPECT_TRUE(p2.v.array().isNaN().all());
}

TEST(DvlSimulator, SolvedVelocityNoiseIsVelocitySigmaOnTheHorizontalAxes) {
  DvlSimParams dp = dvlParams();
  dp.velocity_sigma = 0.05;
  dp.range_sigma = 0.02;
  const IceSurface ice(flatIce(1.7));
  const DvlSimulator dvl(dp, iceRayCaster(ice));
  KinematicState s;  // level, at rest: truth is zero (beyond the lever arm, zero here)
  std::mt19937_64 rng(11);
  const int n = 20000;
  Vec3 sum2 = Vec3::Zero();
  for (int i = 0; i < n; ++i) sum2 += dvl.measure(s, rng).v.cwiseAbs2();
  const Vec3 sd = (sum2 / n).cwiseSqrt();
  // Tolerances: 3-4 standard errors of an SD estimate from n samples (SD/sqrt(2n) = 0.5 %).
  EXPECT_NEAR(sd.x(), 0.05, 0.05 * 0.02);
  EXPECT_NEAR(sd.y(), 0.05, 0.05 * 0.02);
  const double sz = 0.05 * std::sqrt(2.0) * std::sin(25.0 * kDeg) / (2.0 * std::cos(25.0 * kDeg));
  EXPECT_NEAR(sd.z(), sz, sz * 0.02);
  EXPECT_NEAR(dvl.beamSigma(), 0.05 * std::sqrt(2.0) * std::sin(25.0 * kDeg), 1e-15);
}

TEST(DvlSimulator, RangeNoiseHasRangeSigma) {
  DvlSimParams dp;
  dp.velocity_sigma = 0.0;
  dp.range_sigma = 0.02;
  const IceSurface ice(flatIce(1.7));
  const DvlSimulator dvl(dp, iceRayCaster(ice));
  const KinematicState s;
  std::mt19937_64 rng(5);
  const double r0 = 1.7 / dvl.beamDirs()[0].z();
  double m = 0.0, m2 = 0.0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double e = dvl.measure(s, rng).range[0] - r0;
    m += e;
    m2 += e * e;
  }
  EXPECT_NEAR(m / n, 0.0, 4.0 * 0.02 / std::sqrt(n));
  EXPECT_NEAR(std::sqrt(m2 / n), 0.02, 0.02 * 0.02);
}

TEST(PressureSimulator, HydrostaticPressureOfTheSensorDepth) {
  EnvironmentParams env;
  env.depth_at_start = 4.0;
  PressureSimParams pp;
  pp.sigma = 0.0;
  pp.dvl_T_pressure.p = Vec3(0.0, 0.05, -0.05);
  pp.dvl_T_pressure.q = Quat(rotationFromRpy(0.0, 0.0, 0.3));
  Extrinsic imu_T_dvl;
  imu_T_dvl.p = Vec3(0.15, 0.0, 0.2);
  imu_T_dvl.q = Quat(rotationFromRpy(0.0, 0.0, 45.0 * kDeg));
  const PressureSimulator pr(pp, env, imu_T_dvl);
  std::mt19937_64 rng(1);
  // Level at the origin: the sensor is 0.2 - 0.05 = 0.15 m above the IMU, so 3.85 m deep.
  KinematicState s0;
  EXPECT_NEAR(pr.measure(s0, rng), 101325.0 + 1000.0 * 9.80733 * 3.85, 1e-8);
  // Tilted and raised: z of p_I + R (^I p_D + ^I_D R ^D p_P), written out.
  const KinematicState s = movingState();
  const Vec3 p_IP = imu_T_dvl.p + imu_T_dvl.q.toRotationMatrix() * pp.dvl_T_pressure.p;
  const double z = (s.p + s.q.toRotationMatrix() * p_IP).z();
  EXPECT_NEAR(pr.measure(s, rng), 101325.0 + 1000.0 * 9.80733 * (4.0 - z), 1e-8);
}

TEST(ImuSimulator, IdealReadingIsBodyRateAndSpecificForce) {
  const KinematicState s = movingState();
  const ImuSample m = ImuSimulator::ideal(s, 9.80733);
  EXPECT_LT((m.w - s.w).norm(), 1e-15);
  const Vec3 f = s.q.toRotationMatrix().transpose() * (s.a - Vec3(0.0, 0.0, -9.80733));
  EXPECT_LT((m.a - f).norm(), 1e-12);
  // At rest and level the accelerometer reads +g up.
  EXPECT_NEAR(ImuSimulator::ideal(KinematicState{}, 9.80733).a.z(), 9.80733, 1e-15);
}

TEST(ImuSimulator, WhiteNoiseIsDensityOverSqrtDt) {
  ImuSimParams p;
  p.gyro_bias_sigma = p.accel_bias_sigma = 0.0;
  p.noise.gyro_walk = p.noise.accel_walk = 0.0;
  std::mt19937_64 rng(7);
  ImuSimulator imu(p, 9.80733, rng);
  const KinematicState s;
  const ImuSample ideal = ImuSimulator::ideal(s, 9.80733);
  const int n = 20000;
  double g2 = 0.0, a2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const ImuSample m = imu.measure(s, rng);
    g2 += (m.w - ideal.w).squaredNorm();
    a2 += (m.a - ideal.a).squaredNorm();
  }
  const double dt = 1.0 / p.rate;
  EXPECT_NEAR(std::sqrt(g2 / (3 * n)), 8.0e-5 / std::sqrt(dt), 8.0e-5 / std::sqrt(dt) * 0.015);
  EXPECT_NEAR(std::sqrt(a2 / (3 * n)), 4.2e-4 / std::sqrt(dt), 4.2e-4 / std::sqrt(dt) * 0.015);
}

TEST(ImuSimulator, BiasRandomWalkGrowsAsWalkTimesSqrtTime) {
  ImuSimParams p;
  p.noise.gyro_noise = p.noise.accel_noise = 0.0;
  p.gyro_bias_sigma = p.accel_bias_sigma = 0.0;
  p.noise.gyro_walk = 1e-3;
  p.noise.accel_walk = 2e-3;
  const int runs = 400, steps = 400;  // 4 s each
  double g2 = 0.0, a2 = 0.0;
  for (int r = 0; r < runs; ++r) {
    std::mt19937_64 rng(streamSeed(r, "walk"));
    ImuSimulator imu(p, 9.80733, rng);
    for (int k = 0; k < steps; ++k) imu.measure(KinematicState{}, rng);
    g2 += imu.gyroBias().squaredNorm();
    a2 += imu.accelBias().squaredNorm();
  }
  const double T = steps / p.rate;
  // 1200 samples of a zero-mean Gaussian: the SD estimate is good to ~2 % (1 sigma).
  EXPECT_NEAR(std::sqrt(g2 / (3 * runs)), 1e-3 * std::sqrt(T), 1e-3 * std::sqrt(T) * 0.07);
  EXPECT_NEAR(std::sqrt(a2 / (3 * runs)), 2e-3 * std::sqrt(T), 2e-3 * std::sqrt(T) * 0.07);
}

TEST(ImuSimulator, InitialBiasesAreRandomWithTheirSigma) {
  ImuSimParams p;
  p.gyro_bias_sigma = 5e-4;
  p.accel_bias_sigma = 1e-2;
  double g2 = 0.0, a2 = 0.0;
  const int n = 2000;
  for (int r = 0; r < n; ++r) {
    std::mt19937_64 rng(streamSeed(r, "bias"));
    const ImuSimulator imu(p, 9.80733, rng);
    g2 += imu.initialGyroBias().squaredNorm();
    a2 += imu.initialAccelBias().squaredNorm();
  }
  EXPECT_NEAR(std::sqrt(g2 / (3 * n)), 5e-4, 5e-4 * 0.05);
  EXPECT_NEAR(std::sqrt(a2 / (3 * n)), 1e-2, 1e-2 * 0.05);
}

/// Integrates noise-free IMU samples of the icewater scenario from the true state at t0 for 60 s
/// with the kernel's propagator and returns the position error against the ground truth.
double deadReckoningError(double t0) {
  const Simulator sim(noiseFreeScenario(t0 + 61.0));
  const Dataset ds = sim.generate();
  const Trajectory& tr = sim.trajectory();
  const ImuPropagator prop(ds.meta.imu_noise, ds.meta.gravity);
  const KinematicState s0 = tr.state(t0);
  ImuNavState x;
  x.q = s0.q;
  x.p = s0.p;
  x.v = s0.v;
  size_t k = 0;
  while (ds.imu[k].t < t0 - 1e-9) ++k;
  EXPECT_NEAR(ds.imu[k].t, t0, 1e-9);
  for (; k + 1 < ds.imu.size() && ds.imu[k + 1].t <= t0 + 60.0 + 1e-9; ++k) {
    const ImuSample& a = ds.imu[k];
    const ImuSample& b = ds.imu[k + 1];
    x = prop.step(x, a.w, a.a, b.w, b.a, b.t - a.t, nullptr, nullptr);
  }
  EXPECT_NEAR(ds.imu[k].t, t0 + 60.0, 1e-9);
  const KinematicState s1 = tr.state(t0 + 60.0);
  EXPECT_LT(x.q.angularDistance(s1.q), 1e-4);
  return (x.p - s1.p).norm();
}

TEST(SimulatedImu, NoiseFreeSamplesIntegrateOntoTheGroundTruth) {
  // From the start (hover, rise) and through a turn and a transect.
  EXPECT_LT(deadReckoningError(0.0), 0.02);
  EXPECT_LT(deadReckoningError(160.0), 0.02);
}

TEST(SimulatedDvl, NoiseFreeStreamEqualsEq5OfTheTrueStateWithATimeOffset) {
  ScenarioParams sc = noiseFreeScenario(120.0);
  sc.dvl.time_offset = -10.0;  // stamps lag by 10 s: a stamp t is valid at t - 10
  const Simulator sim(sc);
  const Dataset ds = sim.generate();
  const auto& dvl = ds.streams.at(mtype::kDvl);
  ASSERT_GT(dvl.size(), 400u);
  EXPECT_NEAR(dvl.front()->t, 10.0, 1e-12);  // true time 0
  EXPECT_NEAR(dvl.back()->t, 130.0, 1e-12);
  int valid = 0;
  for (const auto& m : dvl) {
    const auto& d = static_cast<const DvlVelocity&>(*m);
    if (!d.valid) continue;
    ++valid;
    const KinematicState s = sim.trajectory().state(d.t + sc.dvl.time_offset);
    ASSERT_LT((d.v - eq5(s, sc.dvl.imu_T_dvl)).norm(), 1e-9) << "t = " << d.t;
  }
  EXPECT_GT(valid, static_cast<int>(dvl.size()) * 9 / 10);
  EXPECT_EQ(ds.meta.time_offset_dvl, -10.0);
}

TEST(SimulatedPressure, NoiseFreeStreamIsTheDepthOfTheSensor) {
  const Simulator sim(noiseFreeScenario(60.0));
  const Dataset ds = sim.generate();
  const auto& pr = ds.streams.at(mtype::kPressure);
  ASSERT_EQ(pr.size(), 121u);
  const Vec3 p_IP = ds.meta.imu_T_dvl.p + ds.meta.imu_T_dvl.R() * ds.meta.dvl_T_pressure.p;
  for (const auto& m : pr) {
    const KinematicState s = sim.trajectory().state(m->t);
    const double z = (s.p + s.q.toRotationMatrix() * p_IP).z();
    EXPECT_NEAR(static_cast<const PressureReading&>(*m).pascal, 101325.0 + 1000.0 * 9.80733 * (4.0 - z), 1e-7);
  }
  // After the 2 m rise the sensor reads ~2 m (19.6 kPa) less.
  const double p0 = static_cast<const PressureReading&>(*pr.front()).pascal;
  const double p1 = static_cast<const PressureReading&>(*pr.back()).pascal;
  EXPECT_NEAR(p0 - p1, 1000.0 * 9.80733 * 2.0, 1000.0 * 9.80733 * 0.05);
}

}  // namespace
}  // namespace dvio::sim
