// A known vehicle motion with closed-form derivatives, for the DVL / pressure / initializer tests:
// R_ItoG(t) = R0 Exp(f1 e_z) Exp(f2 e_y) Exp(f3 e_x) with sinusoidal angles, position p0 + c t +
// sinusoids per axis.  Body rate ω (Ṙ = R ⌊ω⌋) and angular acceleration α = ω̇ are analytic, and
// the ideal IMU readings follow the model of docs/conventions.md: ω_m = ω + b_g,
// a_m = Rᵀ (a_G − g) + b_a with g = (0, 0, −9.80733).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <random>

#include "dvio/math.hpp"
#include "dvio/measurement.hpp"

namespace dvio::test {

struct Sinusoid {
  double amp = 0.0, freq = 0.0, phase = 0.0;  // amp sin(freq t + phase)
  double f(double t) const { return amp * std::sin(freq * t + phase); }
  double df(double t) const { return amp * freq * std::cos(freq * t + phase); }
  double ddf(double t) const { return -amp * freq * freq * std::sin(freq * t + phase); }
};

struct MotionState {
  Mat3 R = Mat3::Identity();
  Vec3 p = Vec3::Zero(), v = Vec3::Zero(), a = Vec3::Zero();
  Vec3 w = Vec3::Zero(), alpha = Vec3::Zero();
};

struct AnalyticMotion {
  Mat3 R0 = Mat3::Identity();
  Sinusoid yaw, pitch, roll;  // f1 about z, f2 about y, f3 about x
  Vec3 p0 = Vec3::Zero(), vel = Vec3::Zero();
  Sinusoid px, py, pz;
  Vec3 bg = Vec3::Zero(), ba = Vec3::Zero();
  double gravity = 9.80733;

  MotionState at(double t) const {
    MotionState s;
    const Vec3 ez = Vec3::UnitZ(), ey = Vec3::UnitY(), ex = Vec3::UnitX();
    const double f1 = yaw.f(t), f2 = pitch.f(t), f3 = roll.f(t);
    const double d1 = yaw.df(t), d2 = pitch.df(t), d3 = roll.df(t);
    const double dd1 = yaw.ddf(t), dd2 = pitch.ddf(t), dd3 = roll.ddf(t);
    const Mat3 E1 = expSO3(f1 * ez), E2 = expSO3(f2 * ey), E3 = expSO3(f3 * ex);
    s.R = R0 * E1 * E2 * E3;
    // Ṙ = R ⌊ω⌋ with ω = E3ᵀE2ᵀ e_z ḟ1 + E3ᵀ e_y ḟ2 + e_x ḟ3; d/dt Exp(−f e)= −ḟ ⌊e⌋ Exp(−f e).
    const Mat3 C1 = E3.transpose() * E2.transpose(), C2 = E3.transpose();
    s.w = C1 * ez * d1 + C2 * ey * d2 + ex * d3;
    const Mat3 dC1 = -d3 * skew(ex) * E3.transpose() * E2.transpose() - E3.transpose() * d2 * skew(ey) * E2.transpose();
    const Mat3 dC2 = -d3 * skew(ex) * E3.transpose();
    s.alpha = dC1 * ez * d1 + C1 * ez * dd1 + dC2 * ey * d2 + C2 * ey * dd2 + ex * dd3;
    s.p = p0 + vel * t + Vec3(px.f(t), py.f(t), pz.f(t));
    s.v = vel + Vec3(px.df(t), py.df(t), pz.df(t));
    s.a = Vec3(px.ddf(t), py.ddf(t), pz.ddf(t));
    return s;
  }

  /// Ideal IMU readings (no noise).
  ImuSample imu(double t) const {
    const MotionState s = at(t);
    ImuSample m;
    m.t = t;
    m.w = s.w + bg;
    m.a = s.R.transpose() * (s.a - Vec3(0.0, 0.0, -gravity)) + ba;
    return m;
  }
};

/// White noise with the discrete sigma of a density sampled at `rate` (σ_d = density · √rate).
struct NoiseGen {
  explicit NoiseGen(unsigned seed) : rng(seed) {}
  // Drawn z, y, x: the order in which GCC evaluated the former Vec3(n(rng), n(rng), n(rng)) (unspecified
  // in C++; clang goes left to right), so that every compiler draws the noise the tests were tuned on.
  Vec3 vec(double sigma) {
    const double z = n(rng), y = n(rng), x = n(rng);
    return Vec3(sigma * x, sigma * y, sigma * z);
  }
  double scalar(double sigma) { return sigma * n(rng); }
  std::mt19937 rng;
  std::normal_distribution<double> n{0.0, 1.0};
};

}  // namespace dvio::test
