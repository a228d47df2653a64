// The filter's numerical services behind the Kernel interface: propagation, EKF update with a
// chi-square gate, stochastic cloning, marginalization, variable registration, health checks.
#pragma once

#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "dvio/error.hpp"
#include "dvio/kalman_step.hpp"
#include "dvio/kernel.hpp"
#include "dvio/runtime/chi2.hpp"
#include "dvio/runtime/config.hpp"
#include "dvio/runtime/propagator.hpp"
#include "dvio/runtime/sliding_window_policy.hpp"
#include "dvio/runtime/source.hpp"

namespace dvio {

struct UpdateStats {
  long accepted = 0, rejected = 0;
  double chi2_sum = 0.0;  ///< over accepted updates
  long dof_sum = 0;
  /// Normalized innovation squared r^T S^-1 r of every update, accepted or not (a consistent
  /// filter gives a mean of its dimension), and the worst mean per degree of freedom over
  /// consecutive windows of kNisWindow updates, with the window's time span (the run health
  /// check, docs/reliability.md).
  static constexpr int kNisWindow = 50;
  double nis_sum = 0.0;
  long nis_dof = 0;
  double window_nis = 0.0;
  long window_dof = 0;
  int window_n = 0;
  double window_t0 = 0.0;
  double worst_window_nis = -1.0;  ///< per dof; negative: no complete window yet
  double worst_window_t0 = 0.0, worst_window_t1 = 0.0;
  /// Whiteness of the innovations: the whitened innovation w = L^-1 r (S = L L^T) of a consistent
  /// filter is uncorrelated from one update to the next; a time offset or a slowly varying model
  /// error makes consecutive ones alike.  lag1 = sum w_k . w_(k-1), over pairs of equal size.
  Eigen::VectorXd prev_white;
  double lag1_sum = 0.0, lag0_sum = 0.0;
  long lag_pairs = 0;
  /// Lag-1 autocorrelation of the whitened innovations (0 when too few pairs).
  double lag1Autocorrelation() const { return lag0_sum > 0.0 ? lag1_sum / lag0_sum : 0.0; }
  /// Its significance: white innovations give lag1_sum ~ N(0, lag0_sum), so this is ~ N(0, 1).
  double lag1Significance() const { return lag0_sum > 0.0 ? lag1_sum / std::sqrt(lag0_sum) : 0.0; }
  /// Gate recovery (FilterOptions::recovery_time): the current run of rejections without an
  /// acceptance between, and how often the kernel recovered from one.
  long reject_run = 0;
  double reject_run_start = 0.0;
  long recoveries = 0;
  double last_recovery_t = 0.0;
  long total() const { return accepted + rejected; }
  double rejectionRate() const { return total() > 0 ? static_cast<double>(rejected) / total() : 0.0; }
  double meanNisPerDof() const { return nis_dof > 0 ? nis_sum / nis_dof : 0.0; }
  void addNis(double t, double nis, int dof) {
    nis_sum += nis;
    nis_dof += dof;
    if (window_n == 0) window_t0 = t;
    window_nis += nis;
    window_dof += dof;
    if (++window_n == kNisWindow) {
      const double m = window_nis / static_cast<double>(window_dof);
      if (m > worst_window_nis) {
        worst_window_nis = m;
        worst_window_t0 = window_t0;
        worst_window_t1 = t;
      }
      window_nis = 0.0;
      window_dof = 0;
      window_n = 0;
    }
  }
};

class FilterCore {
 public:
  FilterCore(const ImuNoise& noise, double gravity, const FilterOptions& opt);

  State& state() { return state_; }
  const State& state() const { return state_; }
  const ImuPropagator& propagator() const { return prop_; }
  /// FEJ on or off (FilterOptions::fej), before the first clone.
  void setFirstEstimateJacobians(bool on);

  /// Initial IMU state and covariance (15x15) at time t.
  void initialize(double t, const Quat& q, const Vec3& p, const Vec3& v, const Vec3& bg, const Vec3& ba,
                  const Eigen::Matrix<double, 15, 15>& P0);

  /// IMU window used by propagateTo (must outlive the filter's use of it); propagateTo reads it
  /// ahead to the target time and releases what lies more than its history behind the state.
  void setImu(ImuBuffer* imu) {
    imu_ = imu;
    owned_imu_.reset();
    cursor_ = 0;
  }
  /// A time-sorted vector in memory (benchmarks, tests); it must outlive the filter's use of it.
  void setImu(const std::vector<ImuSample>* imu) {
    owned_imu_ = std::make_unique<ImuBuffer>(vectorImuReader(imu), 1e300);
    imu_ = owned_imu_.get();
    cursor_ = 0;
  }
  void propagateTo(double t);

  /// How propagation bridges IMU gaps (ImuGapModel).  Without a nominal period (the default
  /// model) propagateTo takes the median of the first sample intervals it sees.
  void setImuGapModel(const ImuGapModel& m) { prop_.setGapModel(m); }
  const ImuGapModel& imuGapModel() const { return prop_.gapModel(); }
  /// Time propagated across IMU gaps so far (s).
  double imuGapTime() const { return imu_gap_time_; }

  /// What the gate recovery did (FilterOptions::recovery_time), for the kernel's log.
  struct Recovery {
    std::string who;
    double t = 0.0;
    double factor = 0.0;      ///< covariance of the observed variables multiplied by this
    double chi2 = 0.0;        ///< the update's chi-square before, and after the inflation
    double chi2_after = 0.0;
    double threshold = 0.0;
    double rejected_for = 0.0;  ///< s of rejections before it
    long rejected_updates = 0;
    std::string variables;    ///< names of the inflated variables
    bool failed = false;      ///< no inflation within the cap made the update pass
  };
  void setRecoveryListener(std::function<void(const Recovery&)> f) { on_recovery_ = std::move(f); }
  /// Replaces the IMU noise densities (the kernel's measured-noise check at initialization).
  void setImuNoise(const ImuNoise& noise) { prop_.setNoise(noise); }
  /// Clears v's covariance rows and columns and sets its block to P0 (Kernel::resetPrior).
  void resetPrior(const VariableConstPtr& v, const Eigen::VectorXd& value, const Eigen::MatrixXd& P0);

  UpdateResult update(const std::vector<VariableConstPtr>& vars, const Eigen::Ref<const Eigen::MatrixXd>& H,
                      const Eigen::Ref<const Eigen::VectorXd>& r, const Eigen::Ref<const Eigen::MatrixXd>& R,
                      const UpdateOptions& options);
  UpdateResult update(const Linearization& lin, const UpdateOptions& options) {
    return update(lin.variables(), lin.H(), lin.r(), lin.R(), options);
  }
  PoseVarConstPtr cloneCurrent();
  /// The clone window (Kernel::offerFrame, Kernel::shrinkWindow): `policy` null takes the default
  /// sliding window of `max_clones`.
  PoseVarConstPtr offerFrame(ClonePolicy* policy, const FrameSummary& frame, int max_clones);
  int shrinkWindow(ClonePolicy* policy,
                   const std::function<void(const MarginalizationPlan& plan, const PoseVar& leaving)>& update);
  void marginalize(const VariableConstPtr& v);
  void registerVariable(const VariablePtr& v, const Eigen::MatrixXd& P0);
  /// Calibration by role (Kernel::registerCalibration): `owner` is the registering instance.
  void registerCalibration(const std::string& owner, const CalibrationKey& key, const VariablePtr& v,
                           const Eigen::MatrixXd& P0);
  /// Kernel::bindCalibrationSlot for instance `user`.
  std::shared_ptr<const CalibrationSlot> bindCalibration(const std::string& user, const CalibrationKey& key,
                                                         const CalibrationUse& use);
  VariableConstPtr calibration(const CalibrationKey& key) const {
    auto it = calib_roles_.find(key);
    return it == calib_roles_.end() ? nullptr : it->second.slot->variable;
  }
  std::string calibrationOwner(const CalibrationKey& key) const {
    auto it = calib_roles_.find(key);
    return it == calib_roles_.end() ? std::string() : it->second.slot->owner;
  }

  /// Throws RunError when the state is non-finite, the covariance has a negative or non-finite
  /// diagonal, or the divergence guard's bounds are exceeded.  `context` names the last step.
  void checkHealth(const std::string& context) const;

  const std::map<std::string, UpdateStats>& updateStats() const { return stats_; }

 private:
  void resetImuFirstEstimates();
  /// The gate recovery's inflation factor k (D P D, D = √k on the variables `inflate` marks) that
  /// brings the chi-square below half the threshold; `blocks` holds H_a P_ab H_bᵀ for the update's
  /// variables a, b.  0 when none up to the cap.
  static double recoveryFactor(const std::vector<Eigen::MatrixXd>& blocks,
                               const std::vector<bool>& inflate, const Eigen::MatrixXd& R, const Eigen::VectorXd& r,
                               double threshold, double* chi2_after);
  bool recoverFromRejections(const std::vector<VariableConstPtr>& vars, const Eigen::Ref<const Eigen::MatrixXd>& H,
                             const Eigen::Ref<const Eigen::VectorXd>& r, const Eigen::Ref<const Eigen::MatrixXd>& R,
                             const UpdateResult& res, UpdateStats& st, const std::string& who);
  std::function<void(const Recovery&)> on_recovery_;

  static InputError calibrationTypeError(const std::string& user, const CalibrationUse& use, const std::string& owner,
                                         const Variable& v, const CalibrationKey& key);

  KernelAccess key_;  ///< the passkey of the state's mutators (variable.hpp)
  State state_;
  ImuPropagator prop_;
  FilterOptions opt_;
  Chi2Gate chi2_;
  ImuBuffer* imu_ = nullptr;
  std::unique_ptr<ImuBuffer> owned_imu_;
  size_t cursor_ = 0;
  double imu_gap_time_ = 0.0;
  std::map<std::string, UpdateStats> stats_;
  long clone_counter_ = 0;
  /// One calibration key: the slot every user shares, and who bound it with which type.
  struct CalibrationRole {
    std::shared_ptr<CalibrationSlot> slot = std::make_shared<CalibrationSlot>();
    std::vector<std::pair<std::string, CalibrationUse>> uses;
  };
  std::map<CalibrationKey, CalibrationRole> calib_roles_;
  SlidingWindowPolicy sliding_window_;
  KalmanStep step_;     ///< the update's algebra and buffers (one factorization of S per update)
  Eigen::VectorXd dx_;  ///< the update's correction
};

}  // namespace dvio
