// Simulated IMU, DVL and pressure sensor (issue 3, item 3).  Each sensor turns one exact
// KinematicState of the IMU into one reading; noise comes from a std::mt19937_64 stream the caller
// owns (one stream per sensor, derived from the run seed by streamSeed), so runs are reproducible.
// Conventions: docs/conventions.md (q_ItoG, A_T_B = pose of B in A, t_IMU = t_sensor + t_d).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <random>
#include <string_view>

#include "dvio/dataset.hpp"
#include "dvio/math.hpp"
#include "dvio/measurement.hpp"
#include "dvio/sim/ice_surface.hpp"
#include "dvio/sim/spline.hpp"

namespace dvio::sim {

/// Seed of the random stream `stream` ("imu", "dvl", ...) of a run with seed `seed` (splitmix64 of
/// the seed mixed with a hash of the name): streams are independent and stable when one sensor is
/// switched off or its sample count changes.
std::uint64_t streamSeed(std::uint64_t seed, std::string_view stream);

/// Water column and atmosphere.  Depth grows downward: depth(z) = depth_at_start - z, i.e. the
/// water surface is the plane z = depth_at_start of G (docs/conventions.md).
struct EnvironmentParams {
  double depth_at_start = 4.0;  ///< m, depth of the G origin (the IMU at t = 0)
  double water_density = 1000.0;  ///< kg/m^3 (fresh water)
  double gravity = 9.80733;       ///< m/s^2
  double atmosphere = 101325.0;   ///< Pa
};

// ------------------------------------------------------------------ IMU

struct ImuSimParams {
  double rate = 100.0;  ///< Hz
  ImuNoise noise;       ///< densities and random walks (paper's field values by default)
  double gyro_bias_sigma = 5.0e-4;   ///< rad/s, SD of each axis of the random initial gyro bias
  double accel_bias_sigma = 1.0e-2;  ///< m/s^2, SD of each axis of the random initial accel bias
};

class ImuSimulator {
 public:
  /// Draws the initial biases from `rng`.
  ImuSimulator(const ImuSimParams& p, double gravity, std::mt19937_64& rng);

  /// ω_m = ω + b_g + n_g, a_m = R^T (a - g) + b_a + n_a with g = (0, 0, -gravity); white noise of SD
  /// density / sqrt(dt) per sample, then each bias takes one random-walk step of SD walk sqrt(dt).
  ImuSample measure(const KinematicState& s, std::mt19937_64& rng);
  /// The noise-free, bias-free reading of state s.
  static ImuSample ideal(const KinematicState& s, double gravity);

  const Vec3& gyroBias() const { return bg_; }   ///< bias of the next sample
  const Vec3& accelBias() const { return ba_; }
  const Vec3& initialGyroBias() const { return bg0_; }
  const Vec3& initialAccelBias() const { return ba0_; }

 private:
  ImuSimParams p_;
  double gravity_;
  Vec3 bg_, ba_, bg0_, ba0_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

// ------------------------------------------------------------------ DVL

/// Ray query against the world: origin and unit direction in G -> hit (nullopt: no return).
using RayCaster = std::function<std::optional<RayHit>(const Vec3& origin, const Vec3& dir, double max_range)>;
/// A RayCaster on the ice surface (keeps a copy of the surface handle).
RayCaster iceRayCaster(const IceSurface& ice);

struct DvlSimParams {
  double rate = 4.0;               ///< Hz
  double beam_angle_deg = 25.0;    ///< Janus angle of each beam off the DVL +z boresight
  double beam_azimuth_deg = 45.0;  ///< azimuth of beam 1 about +z from DVL +x; beams 90° apart
  /// SD (m/s) of the horizontal axes of the solved velocity with all 4 beams; the per-beam radial
  /// noise is velocity_sigma * sqrt(2) * sin(beam angle) (see beamSigma()).
  double velocity_sigma = 0.05;
  double range_sigma = 0.02;  ///< m, per beam
  double min_range = 0.2, max_range = 30.0;  ///< m: returns outside are dropped
  double scale = 1.0;         ///< multiplies the measured radial velocities (scale-factor error)
  double time_offset = 0.0;   ///< t_d: a reading stamped t_DVL is valid at t_DVL + t_d (IMU clock)
  Extrinsic imu_T_dvl;        ///< ^I_D R, ^I p_D
};

/// One DVL ping: the solved velocity and the four beam ranges.
struct DvlPing {
  Vec3 v = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());  ///< DVL frame, NaN when invalid
  bool valid = false;  ///< at least 3 beams returned
  int beams = 0;       ///< beams with a return
  std::array<double, 4> range{};  ///< m along each beam, NaN where no return
  std::array<bool, 4> hole{};     ///< the beam went up through a hole (water-surface range: an outlier)
};

class DvlSimulator {
 public:
  DvlSimulator(const DvlSimParams& p, RayCaster caster);

  /// Unit beam directions in the DVL frame: (sin α cos β_i, sin α sin β_i, cos α), β_i = β_1 + 90° i.
  static std::array<Vec3, 4> janusBeams(double beam_angle_deg, double azimuth_deg);
  const std::array<Vec3, 4>& beamDirs() const { return beams_; }
  /// Per-beam radial velocity SD giving velocity_sigma on the horizontal axes of the 4-beam solution.
  double beamSigma() const { return beam_sigma_; }

  /// Paper Eq. 5: the DVL's velocity in D, v_D = ^I_D R^T (^I_G R ^G v_I + ⌊^I ω⌋ ^I p_D).
  static Vec3 velocityInDvl(const KinematicState& s, const Extrinsic& imu_T_dvl);

  /// Casts each beam from the DVL's position in G, takes its radial velocity b_i · v_D (+ noise,
  /// times the scale), and solves v by least squares from the beams that returned (>= 3: valid).
  /// Always draws the same number of random numbers, so the stream stays aligned.
  DvlPing measure(const KinematicState& s, std::mt19937_64& rng) const;

 private:
  DvlSimParams p_;
  RayCaster caster_;
  std::array<Vec3, 4> beams_;
  double beam_sigma_;
};

// ------------------------------------------------------------------ pressure

struct PressureSimParams {
  double rate = 2.0;         ///< Hz
  double sigma = 100.0;      ///< Pa (about 1 cm of water)
  double time_offset = 0.0;  ///< t_d of the pressure sensor
  Extrinsic dvl_T_pressure;  ///< ^D_P R, ^D p_P (the paper's sensor sits on the DVL)
};

class PressureSimulator {
 public:
  PressureSimulator(const PressureSimParams& p, const EnvironmentParams& env, const Extrinsic& imu_T_dvl);
  /// Position of the pressure sensor in G: p_I + R (^I p_D + ^I_D R ^D p_P).
  Vec3 sensorPosition(const KinematicState& s) const;
  /// Noise-free absolute pressure: atmosphere + rho g (depth_at_start - z_P).
  double truePressure(const KinematicState& s) const;
  double measure(const KinematicState& s, std::mt19937_64& rng) const;

 private:
  PressureSimParams p_;
  EnvironmentParams env_;
  Vec3 p_IP_;  ///< sensor position in the IMU frame
};

}  // namespace dvio::sim
