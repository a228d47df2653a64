// IMU propagation (paper §III.B): RK4 mean between IMU samples (linearly interpolated to the exact
// target time), error-state transition Φ and discrete noise Q from continuous noise densities.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "dvio/dataset.hpp"
#include "dvio/measurement.hpp"
#include "dvio/state.hpp"

namespace dvio {

using Mat15 = Eigen::Matrix<double, 15, 15>;

/// Mean of the IMU navigation state (orientation, position, velocity) and biases.
struct ImuNavState {
  Quat q = Quat::Identity();  ///< q_ItoG
  Vec3 p = Vec3::Zero(), v = Vec3::Zero(), bg = Vec3::Zero(), ba = Vec3::Zero();
};

class ImuPropagator {
 public:
  ImuPropagator(const ImuNoise& noise, double gravity) : noise_(noise), g_(0.0, 0.0, -gravity) {}

  /// One step of length dt with raw readings (w0, a0) at its start and (w1, a1) at its end.
  /// Returns the new mean; Phi and Qd (may be null) receive the step's transition and noise.
  ImuNavState step(const ImuNavState& x, const Vec3& w0, const Vec3& a0, const Vec3& w1, const Vec3& a1,
                   double dt, Mat15* Phi, Mat15* Qd) const;

  /// Propagates the state's mean and covariance from state.time to t (t >= state.time) using the
  /// time-sorted samples `imu`.  `cursor` is a hint (index of the first sample after state.time)
  /// kept between calls so a run never searches the buffer twice.
  void propagate(State& state, const std::vector<ImuSample>& imu, double t, size_t& cursor) const;

  /// Linear interpolation of the raw readings at time t (clamped at the ends).
  static ImuSample interpolate(const std::vector<ImuSample>& imu, double t, size_t& cursor);

  const Vec3& gravityVector() const { return g_; }
  const ImuNoise& noise() const { return noise_; }

 private:
  ImuNoise noise_;
  Vec3 g_;
};

}  // namespace dvio
