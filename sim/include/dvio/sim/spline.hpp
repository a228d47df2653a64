// Smooth curves with analytic derivatives for the simulated trajectories (issue 3, item 2).
//
// The IMU's angular rate and specific force are computed from exact derivatives of the
// trajectory, so every curve here is at least C2 and returns its derivatives in closed form:
//  * PiecewisePolynomial: a scalar channel (x, y, z, yaw of the planned scenario) made of
//    polynomial pieces that match value, rate and acceleration at every knot (C2).
//  * Se3BSpline: a cumulative uniform cubic B-spline on SO(3) x R^3 (C2 in rotation and position)
//    whose control poses are a resampled pose file (`dvio sim --trajectory FILE.tum`).
#pragma once

#include <array>
#include <vector>

#include "dvio/math.hpp"
#include "dvio/measurement.hpp"

namespace dvio::sim {

/// Value and first three time derivatives of a scalar channel at one time.
struct Scalar3 {
  double f = 0.0, d1 = 0.0, d2 = 0.0, d3 = 0.0;
};

/// Piecewise polynomial f(t) = sum_k c_k (t - t0)^k on consecutive intervals [t0, t1).
/// Before the first piece it holds the first piece's start value, after the last piece the last
/// piece's end value (the vehicle is at rest there), so it is defined for every t.
class PiecewisePolynomial {
 public:
  static constexpr int kMaxCoeffs = 8;  ///< up to degree 7
  using Coeffs = std::array<double, kMaxCoeffs>;

  /// Appends a piece of length `duration` starting where the previous one ends.
  void append(double duration, const Coeffs& c);
  /// Appends a piece that holds value `v` (hover: the channel does not move).
  void appendConstant(double duration, double v);
  /// Rest-to-rest minimum-jerk move by `delta` over `duration` (quintic 10u^3-15u^4+6u^5; its
  /// peak rate is 1.875 delta/duration).  Value, rate and acceleration are continuous at both ends.
  void appendMinJerk(double duration, double delta);
  /// Rate ramp from rate r0 to r1 over `duration` with a quintic smoothstep in the rate, so the
  /// acceleration (and jerk) is zero at both ends: f is C3 across the joins.
  void appendRateRamp(double duration, double r0, double r1);
  /// Constant rate `r` (cruise along a transect).
  void appendConstantRate(double duration, double r);

  double startTime() const { return t0_; }
  double endTime() const { return pieces_.empty() ? t0_ : pieces_.back().t0 + pieces_.back().T; }
  double endValue() const;
  bool empty() const { return pieces_.empty(); }
  void setStartTime(double t0) { t0_ = t0; }
  void setStartValue(double v) { start_value_ = v; }

  Scalar3 eval(double t) const;

 private:
  struct Piece {
    double t0 = 0.0, T = 0.0;
    Coeffs c{};
  };
  double t0_ = 0.0, start_value_ = 0.0;
  std::vector<Piece> pieces_;
};

/// Pose and body-frame rates of a rigid body (the IMU) at time t, all in closed form.
struct KinematicState {
  double t = 0.0;
  Quat q = Quat::Identity();  ///< q_ItoG (Hamilton)
  Vec3 p = Vec3::Zero();      ///< ^G p_I
  Vec3 v = Vec3::Zero();      ///< ^G v_I
  Vec3 a = Vec3::Zero();      ///< ^G a_I
  Vec3 w = Vec3::Zero();      ///< ^I ω, body angular velocity (R^T Ṙ = ⌊ω⌋)
};

/// Cumulative uniform cubic B-spline on SO(3) x R^3.  Control pose k sits at t0 + k dt; on
/// [t0 + k dt, t0 + (k+1) dt) the curve uses control poses k-1 .. k+2:
///   p(u) = sum_j B_j(u) p_{k-1+j},   R(u) = R_{k-1} prod_{j=1..3} Exp(B~_j(u) Ω_j),
///   Ω_j = Log(R_{k-2+j}^T R_{k-1+j}),  with the cumulative basis
///   B~_1 = (5 + 3u - 3u^2 + u^3)/6,  B~_2 = (1 + 3u + 3u^2 - 2u^3)/6,  B~_3 = u^3/6.
/// The body rate follows from R^T Ṙ = sum_j (A_{j+1}..A_3)^T ⌊B~_j' Ω_j⌋ (A_{j+1}..A_3).
class Se3BSpline {
 public:
  /// `ctrl` are the control poses (their t fields are ignored); at least 4.  The curve is defined
  /// on [t0 + dt, t0 + (n-2) dt].
  Se3BSpline(double t0, double dt, std::vector<StampedPose> ctrl);

  double startTime() const { return t0_ + dt_; }
  double endTime() const { return t0_ + dt_ * static_cast<double>(ctrl_.size() - 2); }
  double knotSpacing() const { return dt_; }
  const std::vector<StampedPose>& controlPoses() const { return ctrl_; }

  KinematicState eval(double t) const;

 private:
  double t0_, dt_;
  std::vector<StampedPose> ctrl_;
  std::vector<Vec3> omega_;  ///< Ω between consecutive control rotations (Log(R_k^T R_{k+1}))
};

}  // namespace dvio::sim
