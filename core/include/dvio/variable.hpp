// Typed state variables (after OpenVINS's ov_type): each knows its error-state size and where its
// block sits in the one covariance matrix of the filter.  Plugins keep shared_ptrs to the variables
// they update and pass them, in column order, with their Jacobians to Kernel::update().
//
// First estimates (FEJ; Huang, Mourikis & Roumeliotis 2010, Li & Mourikis 2013): besides its
// current value every variable holds the value its Jacobians are evaluated at, `fej...()`.  The
// kernel sets it.  With `filter.fej: true` (the default) the variables that carry the global frame
// (the IMU orientation, position and velocity, and the clones) keep the estimate they had when they
// entered the state (for the IMU: the propagated estimate, before the updates at that time), so
// that every Jacobian sees the same linearization point and the filter gains no information along
// the unobservable global yaw and position; calibration and biases follow their current value
// (their error is not moved by the unobservable directions).  With `filter.fej: false` the first
// estimate follows the current value after every update.  Residuals are always computed at the
// current value (docs/architecture.md, "First-estimate Jacobians").  The setters set both; only
// boxplus (the update) moves the value alone.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <utility>

#include "dvio/math.hpp"

#include "dvio/visibility.hpp"

namespace dvio {

/// Base of every estimated quantity.  `index()` is its first row/column in State::covariance(),
/// -1 while it is not (or no longer) part of the state.
class DVIO_VISIBLE Variable {
 public:
  Variable(std::string name, int size) : name_(std::move(name)), size_(size) {}
  virtual ~Variable() = default;
  Variable(const Variable&) = delete;
  Variable& operator=(const Variable&) = delete;

  const std::string& name() const { return name_; }
  int size() const { return size_; }
  int index() const { return index_; }
  bool inState() const { return index_ >= 0; }

  /// x ← x ⊞ dx, with dx of length size().
  virtual void boxplus(const Eigen::Ref<const Eigen::VectorXd>& dx) = 0;

  /// Value as a flat vector (for logs and output): rotations as quaternion xyzw.
  virtual Eigen::VectorXd valueVector() const = 0;

  /// True while the kernel keeps this variable's first estimate fixed (FEJ); false: the first
  /// estimate follows the current value after each update.
  bool keepsFirstEstimate() const { return keep_fej_; }

  // Set by the kernel only.
  void setIndex(int i) { index_ = i; }
  void setKeepsFirstEstimate(bool keep) { keep_fej_ = keep; }
  /// First estimate ← current value.
  virtual void resetFirstEstimate() = 0;

 private:
  std::string name_;
  int size_;
  int index_ = -1;
  bool keep_fej_ = false;
};

using VariablePtr = std::shared_ptr<Variable>;

/// An N-vector with additive error.
template <int N>
class VecVar final : public Variable {
 public:
  using Vec = Eigen::Matrix<double, N, 1>;
  explicit VecVar(std::string name, const Vec& v = Vec::Zero())
      : Variable(std::move(name), N), value_(v), fej_(v) {}
  const Vec& value() const { return value_; }
  /// The value Jacobians are evaluated at (see the top of this file).
  const Vec& fej() const { return fej_; }
  /// Sets the value and the first estimate (the kernel's propagation; an update moves the value only).
  void setValue(const Vec& v) { value_ = fej_ = v; }
  void boxplus(const Eigen::Ref<const Eigen::VectorXd>& dx) override { value_ += dx.head<N>(); }
  Eigen::VectorXd valueVector() const override { return value_; }
  void resetFirstEstimate() override { fej_ = value_; }

 private:
  Vec value_;
  Vec fej_;
};

using Vec3Var = VecVar<3>;
using ScalarVar = VecVar<1>;

/// A rotation R_AtoB stored as a Hamilton quaternion; error R = R̂ Exp(dθ) (paper Eq. 4).
class RotationVar final : public Variable {
 public:
  explicit RotationVar(std::string name, const Quat& q = Quat::Identity())
      : Variable(std::move(name), 3), q_(q.normalized()), q_fej_(q_) {}
  const Quat& quat() const { return q_; }
  Mat3 R() const { return q_.toRotationMatrix(); }
  /// The rotation Jacobians are evaluated at (see the top of this file).
  const Quat& fejQuat() const { return q_fej_; }
  Mat3 fejR() const { return q_fej_.toRotationMatrix(); }
  /// Sets the value and the first estimate (the kernel's propagation; an update moves the value only).
  void setQuat(const Quat& q) { q_ = q_fej_ = q.normalized(); }
  void boxplus(const Eigen::Ref<const Eigen::VectorXd>& dx) override {
    q_ = boxplusQuat(q_, dx.head<3>());
  }
  Eigen::VectorXd valueVector() const override { return q_.coeffs(); }
  void resetFirstEstimate() override { q_fej_ = q_; }

 private:
  Quat q_;
  Quat q_fej_;
};

/// A cloned IMU pose (paper Eq. 3): R_ItoG and ^G p_I, error [dθ; dp] (6).
class PoseVar final : public Variable {
 public:
  PoseVar(std::string name, double time, const Quat& q_ItoG, const Vec3& p)
      : Variable(std::move(name), 6), time_(time), q_(q_ItoG.normalized()), p_(p), q_fej_(q_), p_fej_(p) {}
  double time() const { return time_; }
  const Quat& quat() const { return q_; }
  Mat3 R_ItoG() const { return q_.toRotationMatrix(); }
  const Vec3& p() const { return p_; }
  /// The pose Jacobians are evaluated at (see the top of this file): with FEJ, the IMU's first
  /// estimate at the clone's time, kept for the clone's life.
  const Quat& fejQuat() const { return q_fej_; }
  Mat3 fejR_ItoG() const { return q_fej_.toRotationMatrix(); }
  const Vec3& fejP() const { return p_fej_; }
  /// Sets the pose and its first estimate (an update moves the pose only).
  void setPose(const Quat& q, const Vec3& p) {
    q_ = q_fej_ = q.normalized();
    p_ = p_fej_ = p;
  }
  /// The first estimate, set by the kernel when it clones (the IMU's first estimate then).
  void setFirstEstimate(const Quat& q, const Vec3& p) {
    q_fej_ = q.normalized();
    p_fej_ = p;
  }
  void resetFirstEstimate() override {
    q_fej_ = q_;
    p_fej_ = p_;
  }
  void boxplus(const Eigen::Ref<const Eigen::VectorXd>& dx) override {
    q_ = boxplusQuat(q_, dx.head<3>());
    p_ += dx.segment<3>(3);
  }
  Eigen::VectorXd valueVector() const override {
    Eigen::VectorXd v(7);
    v << p_, q_.coeffs();
    return v;
  }

 private:
  double time_;
  Quat q_;
  Vec3 p_;
  Quat q_fej_;
  Vec3 p_fej_;
};

using PoseVarPtr = std::shared_ptr<PoseVar>;

}  // namespace dvio
