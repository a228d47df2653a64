// The filter's numerical services behind the Kernel interface: propagation, EKF update with a
// chi-square gate, stochastic cloning, marginalization, variable registration, health checks.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "dvio/kernel.hpp"
#include "dvio/runtime/chi2.hpp"
#include "dvio/runtime/config.hpp"
#include "dvio/runtime/propagator.hpp"

namespace dvio {

struct UpdateStats {
  long accepted = 0, rejected = 0;
  double chi2_sum = 0.0;  ///< over accepted updates
  long dof_sum = 0;
};

class FilterCore {
 public:
  FilterCore(const ImuNoise& noise, double gravity, const FilterOptions& opt);

  State& state() { return state_; }
  const State& state() const { return state_; }
  const ImuPropagator& propagator() const { return prop_; }

  /// Initial IMU state and covariance (15x15) at time t.
  void initialize(double t, const Quat& q, const Vec3& p, const Vec3& v, const Vec3& bg, const Vec3& ba,
                  const Eigen::Matrix<double, 15, 15>& P0);

  /// IMU buffer used by propagateTo (time-sorted; must outlive the filter's use of it).
  void setImu(const std::vector<ImuSample>* imu) {
    imu_ = imu;
    cursor_ = 0;
  }
  void propagateTo(double t);

  UpdateResult update(const std::vector<VariablePtr>& vars, const Eigen::MatrixXd& H, const Eigen::VectorXd& r,
                      const Eigen::MatrixXd& R, const UpdateOptions& options);
  PoseVarPtr cloneCurrent();
  void marginalize(const VariablePtr& v);
  void registerVariable(const VariablePtr& v, const Eigen::MatrixXd& P0);

  /// Throws RunError when the state is non-finite, the covariance has a negative or non-finite
  /// diagonal, or the divergence guard's bounds are exceeded.  `context` names the last step.
  void checkHealth(const std::string& context) const;

  const std::map<std::string, UpdateStats>& updateStats() const { return stats_; }

 private:
  State state_;
  ImuPropagator prop_;
  FilterOptions opt_;
  Chi2Gate chi2_;
  const std::vector<ImuSample>* imu_ = nullptr;
  size_t cursor_ = 0;
  std::map<std::string, UpdateStats> stats_;
  long clone_counter_ = 0;
};

}  // namespace dvio
