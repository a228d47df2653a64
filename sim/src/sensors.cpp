#include "dvio/sim/sensors.hpp"

#include <cmath>

namespace dvio::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

Vec3 gaussian3(std::normal_distribution<double>& n, std::mt19937_64& rng) {
  const double a = n(rng), b = n(rng), c = n(rng);  // sequenced: the order is fixed
  return {a, b, c};
}

}  // namespace

std::uint64_t streamSeed(std::uint64_t seed, std::string_view stream) {
  std::uint64_t h = 0xCBF29CE484222325ULL;  // FNV-1a of the stream name
  for (char c : stream) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001B3ULL;
  }
  return splitmix64(splitmix64(seed) ^ h);
}

// ------------------------------------------------------------------ IMU

ImuSimulator::ImuSimulator(const ImuSimParams& p, double gravity, std::mt19937_64& rng)
    : p_(p), gravity_(gravity) {
  bg0_ = p.gyro_bias_sigma * gaussian3(normal_, rng);
  ba0_ = p.accel_bias_sigma * gaussian3(normal_, rng);
  bg_ = bg0_;
  ba_ = ba0_;
}

ImuSample ImuSimulator::ideal(const KinematicState& s, double gravity) {
  ImuSample m;
  m.t = s.t;
  m.w = s.w;
  // Specific force a_m = R^T (a - g), g = (0, 0, -gravity) (docs/conventions.md, IMU model).
  m.a = s.q.conjugate() * (s.a + Vec3(0.0, 0.0, gravity));
  return m;
}

ImuSample ImuSimulator::measure(const KinematicState& s, std::mt19937_64& rng) {
  const double dt = 1.0 / p_.rate;
  const double sq = std::sqrt(dt);
  ImuSample m = ideal(s, gravity_);
  // Discrete white noise: a continuous density σ (unit/√Hz) sampled at 1/dt has SD σ/√dt.
  m.w += bg_ + (p_.noise.gyro_noise / sq) * gaussian3(normal_, rng);
  m.a += ba_ + (p_.noise.accel_noise / sq) * gaussian3(normal_, rng);
  // Bias random walk: ḃ = n_w with density σ_w, i.e. an increment of SD σ_w √dt per sample.
  bg_ += (p_.noise.gyro_walk * sq) * gaussian3(normal_, rng);
  ba_ += (p_.noise.accel_walk * sq) * gaussian3(normal_, rng);
  return m;
}

// ------------------------------------------------------------------ DVL

RayCaster iceRayCaster(const IceSurface& ice) {
  return [ice](const Vec3& o, const Vec3& d, double max_range) { return ice.cast(o, d, max_range); };
}

std::array<Vec3, 4> DvlSimulator::janusBeams(double beam_angle_deg, double azimuth_deg) {
  const double a = beam_angle_deg * kPi / 180.0;
  std::array<Vec3, 4> b;
  for (int i = 0; i < 4; ++i) {
    const double az = (azimuth_deg + 90.0 * i) * kPi / 180.0;
    b[static_cast<size_t>(i)] = Vec3(std::sin(a) * std::cos(az), std::sin(a) * std::sin(az), std::cos(a));
  }
  return b;
}

DvlSimulator::DvlSimulator(const DvlSimParams& p, RayCaster caster)
    : p_(p), caster_(std::move(caster)), beams_(janusBeams(p.beam_angle_deg, p.beam_azimuth_deg)) {
  // With 4 Janus beams at angle α, B^T B = diag(2 sin²α, 2 sin²α, 4 cos²α): the horizontal axes of
  // the least-squares velocity have SD σ_b / (√2 sin α).  Choose σ_b to give velocity_sigma there.
  beam_sigma_ = p.velocity_sigma * std::sqrt(2.0) * std::sin(p.beam_angle_deg * kPi / 180.0);
}

Vec3 DvlSimulator::velocityInDvl(const KinematicState& s, const Extrinsic& imu_T_dvl) {
  // Paper Eq. 5 with ^I_G R = R_ItoG^T.
  const Vec3 v_I = s.q.conjugate() * s.v;
  return imu_T_dvl.q.conjugate() * (v_I + s.w.cross(imu_T_dvl.p));
}

DvlPing DvlSimulator::measure(const KinematicState& s, std::mt19937_64& rng) const {
  std::normal_distribution<double> n(0.0, 1.0);
  double nv[4], nr[4];
  for (int i = 0; i < 4; ++i) {
    nv[i] = n(rng);
    nr[i] = n(rng);
  }
  const Vec3 v_D = velocityInDvl(s, p_.imu_T_dvl);
  const Vec3 origin = s.p + s.q * p_.imu_T_dvl.p;  // DVL position in G
  const Quat q_DtoG = s.q * p_.imu_T_dvl.q;

  DvlPing ping;
  Mat3 M = Mat3::Zero();
  Vec3 y = Vec3::Zero();
  for (int i = 0; i < 4; ++i) {
    const size_t k = static_cast<size_t>(i);
    ping.range[k] = std::numeric_limits<double>::quiet_NaN();
    const Vec3 dir = q_DtoG * beams_[k];
    if (dir.z() <= 0.0) continue;  // beam points down: nothing above to return from
    const auto hit = caster_(origin, dir, p_.max_range);
    if (!hit || hit->range < p_.min_range || hit->range > p_.max_range) continue;
    ping.hole[k] = hit->hole;
    ping.range[k] = hit->range + p_.range_sigma * nr[i];
    // Radial (along-beam) velocity of the DVL relative to the still ice or water surface.
    const double radial = p_.scale * beams_[k].dot(v_D) + beam_sigma_ * nv[i];
    M += beams_[k] * beams_[k].transpose();
    y += beams_[k] * radial;
    ++ping.beams;
  }
  if (ping.beams >= 3) {
    ping.v = M.ldlt().solve(y);
    ping.valid = true;
  }
  return ping;
}

// ------------------------------------------------------------------ pressure

PressureSimulator::PressureSimulator(const PressureSimParams& p, const EnvironmentParams& env,
                                     const Extrinsic& imu_T_dvl)
    : p_(p), env_(env), p_IP_(imu_T_dvl.p + imu_T_dvl.q * p.dvl_T_pressure.p) {}

Vec3 PressureSimulator::sensorPosition(const KinematicState& s) const { return s.p + s.q * p_IP_; }

double PressureSimulator::truePressure(const KinematicState& s) const {
  const double depth = env_.depth_at_start - sensorPosition(s).z();
  return env_.atmosphere + env_.water_density * env_.gravity * depth;
}

double PressureSimulator::measure(const KinematicState& s, std::mt19937_64& rng) const {
  std::normal_distribution<double> n(0.0, 1.0);
  return truePressure(s) + p_.sigma * n(rng);
}

}  // namespace dvio::sim
