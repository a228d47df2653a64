// IMU propagation (paper §III.B): RK4 mean between IMU samples (linearly interpolated to the exact
// target time), error-state transition Φ and discrete noise Q from continuous noise densities.
// Across an IMU gap (ImuGapModel) the unseen motion is process noise too.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "dvio/dataset.hpp"
#include "dvio/gap_detector.hpp"
#include "dvio/measurement.hpp"
#include "dvio/state.hpp"

namespace dvio {

using Mat15 = Eigen::Matrix<double, 15, 15>;

/// Mean of the IMU navigation state (orientation, position, velocity) and biases.
struct ImuNavState {
  Quat q = Quat::Identity();  ///< q_ItoG
  Vec3 p = Vec3::Zero(), v = Vec3::Zero(), bg = Vec3::Zero(), ba = Vec3::Zero();
};

/// How the propagator bridges an IMU gap: a step between consecutive samples longer than
/// `periods` nominal IMU periods (the rule of the gap report, imu_guard.hpp).  Across it the
/// readings are interpolated linearly between the samples that bound it (as between any two
/// samples), in sub-steps no longer than the nominal period, and the vehicle's unseen motion is
/// modelled as noise on the missing readings: the continuous gyro and accelerometer noise
/// densities become sqrt(n² + d²·min(1, T / (2 τ))) over a gap of length T, with d =
/// gyro_density, accel_density and τ = correlation_time.  That is the two regimes of a deviation
/// of standard deviation σ = d / √(2 τ) and correlation time τ: for T ≥ 2 τ a random walk of the
/// attitude (σθ = d_g √T), of the velocity (d_a √T) and, through the attitude, the gravity leak
/// g·d_g·√(T³/3) into the velocity; for a short gap the error of a held deviation, σθ = σ_g T,
/// so a 50 ms dropout costs 0.09° and not the 0.8° of the long-gap density.  The first updates
/// after (and during) the gap are then weighed against the covariance the gap implies instead
/// of being gated out (docs/reliability.md, "IMU gaps").
struct ImuGapModel {
  double nominal_period = 0.0;  ///< s; 0 or negative: unknown, gaps are not treated specially
  double periods = 10.0;        ///< a step longer than periods × nominal_period is a gap
  /// Unseen angular rate, rad/s/√Hz: a manoeuvring ROV's rates vary by a few 0.01 rad/s over
  /// seconds (the simulated survey's roll rate goes from +0.023 to −0.029 rad/s across 10 s);
  /// 0.03 rad/s over a correlation time of 2 s is a density of 0.03·√(2·2) = 0.06.
  double gyro_density = 0.06;
  /// Unseen specific force (beyond the attitude's gravity leak), m/s²/√Hz: 0.05 m/s² over 2 s.
  double accel_density = 0.1;
  /// τ, s: how long the unseen deviation of the readings stays alike.
  double correlation_time = 2.0;
  /// The gap threshold in seconds (infinite when the nominal period is unknown).
  double threshold() const { return nominal_period > 0.0 ? GapRule{periods, 0.0}.threshold(nominal_period) : 1e300; }
};

class ImuPropagator {
 public:
  ImuPropagator(const ImuNoise& noise, double gravity) : noise_(noise), g_(0.0, 0.0, -gravity) {}

  /// First-estimate Jacobians (filter.fej, variable.hpp): propagate() then builds Φ's attitude
  /// columns from the first estimate at the start of the interval and the propagated estimate at
  /// its end (Li & Mourikis 2013, Eq. 24-26 in this filter's body-frame attitude error), so that
  /// Φ(k+1,k) maps the unobservable directions of the state at k onto those at k+1 exactly.
  void setFirstEstimateJacobians(bool on) { fej_ = on; }
  bool firstEstimateJacobians() const { return fej_; }

  /// The gap model (default: no nominal period, so no gap handling until one is set).
  void setGapModel(const ImuGapModel& m) { gap_ = m; }
  const ImuGapModel& gapModel() const { return gap_; }

  /// One step of length dt with raw readings (w0, a0) at its start and (w1, a1) at its end.
  /// Returns the new mean; Phi and Qd (may be null) receive the step's transition and noise.
  ImuNavState step(const ImuNavState& x, const Vec3& w0, const Vec3& a0, const Vec3& w1, const Vec3& a1,
                   double dt, Mat15* Phi, Mat15* Qd) const {
    return step(x, w0, a0, w1, a1, dt, Phi, Qd, noise_);
  }
  /// The same with the continuous noise densities `noise` (the gap model's, across a gap).
  ImuNavState step(const ImuNavState& x, const Vec3& w0, const Vec3& a0, const Vec3& w1, const Vec3& a1,
                   double dt, Mat15* Phi, Mat15* Qd, const ImuNoise& noise) const;

  /// Propagates the state's mean and covariance from state.time to t (t >= state.time) using the
  /// time-sorted samples `imu`.  `cursor` is a hint (index of the first sample after state.time)
  /// kept between calls so a run never searches the buffer twice.  Returns the time spent in
  /// IMU gaps (s) during this propagation (0 without a gap; see ImuGapModel).
  /// `Phi` (may be null) receives the IMU block's transition over the whole interval.
  double propagate(State& state, const std::vector<ImuSample>& imu, double t, size_t& cursor,
                   Mat15* Phi = nullptr) const;

  /// The IMU noise widened by the gap model for a gap of `gap` seconds (what propagate uses
  /// across it).
  ImuNoise gapNoise(double gap) const;

  /// Median of the first (up to 50) sample intervals of `imu`: the nominal period (0 when fewer
  /// than 2 samples).
  static double nominalPeriod(const std::vector<ImuSample>& imu);

  /// Linear interpolation of the raw readings at time t (clamped at the ends).
  static ImuSample interpolate(const std::vector<ImuSample>& imu, double t, size_t& cursor);

  const Vec3& gravityVector() const { return g_; }
  const ImuNoise& noise() const { return noise_; }
  void setNoise(const ImuNoise& noise) { noise_ = noise; }

 private:
  /// Φ's attitude columns from the first estimates (R0, p0, v0) and the propagated x over T.
  void fejTransition(Mat15& Phi, const ImuNavState& x, const Mat3& R0, const Vec3& p0, const Vec3& v0,
                     double T) const;
  /// The covariance through the IMU block's transition Φ and process noise Q.
  static void propagateCovariance(State& state, const Mat15& Phi, const Mat15& Q);

  ImuNoise noise_;
  Vec3 g_;
  ImuGapModel gap_;
  bool fej_ = false;
};

}  // namespace dvio
