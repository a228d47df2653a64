// Typed state variables (after OpenVINS's ov_type): each knows its error-state size and where its
// block sits in the one covariance matrix of the filter.  Plugins keep shared_ptrs to const of the
// variables they update and bind them, with their Jacobians, in a Linearization for Kernel::update().
//
// Const-correct by construction (SDK ABI 5): a plugin reads a variable; only the kernel changes
// one.  Every mutator (index, value and first-estimate setters, boxplus) takes a KernelAccess, a
// passkey only kernel classes can construct, so a plugin cannot move the estimate behind the
// covariance's back or break the covariance indices, even through a variable it created itself.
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
#include <type_traits>
#include <utility>

#include "dvio/math.hpp"

#include "dvio/visibility.hpp"

namespace dvio {

class State;
class FilterCore;
class ImuPropagator;
class KernelAccess;
/// The passkey for the SDK's test tools (TestKernel, numericJacobian, tests that build a State by
/// hand); defined in dvio::core, so a plugin, built against the header-only SDK, cannot call it.
DVIO_VISIBLE KernelAccess kernelAccessForTests();

/// The kernel's passkey: the argument every state mutator takes.  Its constructor is private and
/// user-provided (so that `KernelAccess{}` is not aggregate initialization), and only the classes
/// of the kernel (the state, the filter core, the IMU propagator) and the SDK test tools may make
/// one: a plugin has no way to call a mutator.
class KernelAccess {
 private:
  KernelAccess() {}  // NOLINT(modernize-use-equals-default): = default would make it an aggregate in C++17
  friend class State;
  friend class FilterCore;
  friend class ImuPropagator;
  friend KernelAccess kernelAccessForTests();
};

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

  /// The variable's type as the SDK names it ("RotationVar", "Vec3Var", ...), for error messages
  /// (a calibration bound with another type than its owner registered, Kernel::bindCalibration).
  virtual std::string typeName() const = 0;

  /// Value as a flat vector (for logs and output): rotations as quaternion xyzw.
  virtual Eigen::VectorXd valueVector() const = 0;

  /// True while the kernel keeps this variable's first estimate fixed (FEJ); false: the first
  /// estimate follows the current value after each update.
  bool keepsFirstEstimate() const { return keep_fej_; }

  // ---- the kernel's mutators (KernelAccess)
  void setIndex(const KernelAccess&, int i) { index_ = i; }
  void setKeepsFirstEstimate(const KernelAccess&, bool keep) { keep_fej_ = keep; }
  /// First estimate ← current value.
  virtual void resetFirstEstimate(const KernelAccess&) = 0;
  /// x ← x ⊞ dx, with dx of length size() (the update).
  virtual void boxplus(const KernelAccess&, const Eigen::Ref<const Eigen::VectorXd>& dx) = 0;
  /// Value and first estimate from valueVector()'s form (Kernel::resetPrior).
  virtual void setValueVector(const KernelAccess&, const Eigen::Ref<const Eigen::VectorXd>& x) = 0;

 private:
  std::string name_;
  int size_;
  int index_ = -1;
  bool keep_fej_ = false;
};

using VariablePtr = std::shared_ptr<Variable>;
using VariableConstPtr = std::shared_ptr<const Variable>;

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
  static std::string staticTypeName() {
    return N == 3 ? "Vec3Var" : N == 1 ? "ScalarVar" : "VecVar<" + std::to_string(N) + ">";
  }
  std::string typeName() const override { return staticTypeName(); }
  Eigen::VectorXd valueVector() const override { return value_; }

  /// Sets the value and the first estimate (the kernel's propagation; an update moves the value only).
  void setValue(const KernelAccess&, const Vec& v) { value_ = fej_ = v; }
  void boxplus(const KernelAccess&, const Eigen::Ref<const Eigen::VectorXd>& dx) override { value_ += dx.head<N>(); }
  void resetFirstEstimate(const KernelAccess&) override { fej_ = value_; }
  void setValueVector(const KernelAccess&, const Eigen::Ref<const Eigen::VectorXd>& x) override {
    value_ = fej_ = x.head<N>();
  }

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
  static std::string staticTypeName() { return "RotationVar"; }
  std::string typeName() const override { return staticTypeName(); }
  Eigen::VectorXd valueVector() const override { return q_.coeffs(); }

  /// Sets the value and the first estimate (the kernel's propagation; an update moves the value only).
  void setQuat(const KernelAccess&, const Quat& q) { q_ = q_fej_ = q.normalized(); }
  void boxplus(const KernelAccess&, const Eigen::Ref<const Eigen::VectorXd>& dx) override {
    q_ = boxplusQuat(q_, dx.head<3>());
  }
  void resetFirstEstimate(const KernelAccess&) override { q_fej_ = q_; }
  void setValueVector(const KernelAccess&, const Eigen::Ref<const Eigen::VectorXd>& x) override {
    q_ = q_fej_ = Quat(x(3), x(0), x(1), x(2)).normalized();  // xyzw, as valueVector()
  }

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
  static std::string staticTypeName() { return "PoseVar"; }
  std::string typeName() const override { return staticTypeName(); }
  Eigen::VectorXd valueVector() const override {
    Eigen::VectorXd v(7);
    v << p_, q_.coeffs();
    return v;
  }

  /// Sets the pose and its first estimate (an update moves the pose only).
  void setPose(const KernelAccess&, const Quat& q, const Vec3& p) {
    q_ = q_fej_ = q.normalized();
    p_ = p_fej_ = p;
  }
  /// The first estimate, set by the kernel when it clones (the IMU's first estimate then).
  void setFirstEstimate(const KernelAccess&, const Quat& q, const Vec3& p) {
    q_fej_ = q.normalized();
    p_fej_ = p;
  }
  void resetFirstEstimate(const KernelAccess&) override {
    q_fej_ = q_;
    p_fej_ = p_;
  }
  void boxplus(const KernelAccess&, const Eigen::Ref<const Eigen::VectorXd>& dx) override {
    q_ = boxplusQuat(q_, dx.head<3>());
    p_ += dx.segment<3>(3);
  }
  void setValueVector(const KernelAccess&, const Eigen::Ref<const Eigen::VectorXd>& x) override {
    p_ = p_fej_ = x.head<3>();
    q_ = q_fej_ = Quat(x(6), x(3), x(4), x(5)).normalized();  // [p; q xyzw], as valueVector()
  }

 private:
  double time_;
  Quat q_;
  Vec3 p_;
  Quat q_fej_;
  Vec3 p_fej_;
};

using PoseVarPtr = std::shared_ptr<PoseVar>;
using PoseVarConstPtr = std::shared_ptr<const PoseVar>;

/// A variable the kernel owns, held by the state: read-only through a const owner (`const State&`
/// yields `const T*`), unlike std::shared_ptr, whose constness is shallow.  It converts to a
/// shared_ptr to const (a Linearization's key); the mutable pointer is the kernel's (KernelAccess).
template <class T>
class KernelOwned {
 public:
  explicit KernelOwned(std::shared_ptr<T> p) : p_(std::move(p)) {}
  const T* operator->() const { return p_.get(); }
  const T& operator*() const { return *p_; }
  T* operator->() { return p_.get(); }
  T& operator*() { return *p_; }
  const T* get() const { return p_.get(); }
  std::shared_ptr<const T> ptr() const { return p_; }
  /// A read-only handle of any base (std::shared_ptr<const Variable> for Linearization::add).
  template <class U, class = std::enable_if_t<std::is_convertible_v<const T*, const U*>>>
  operator std::shared_ptr<const U>() const {  // NOLINT(google-explicit-constructor): a handle, by design
    return p_;
  }
  const std::shared_ptr<T>& mutablePtr(const KernelAccess&) const { return p_; }

 private:
  std::shared_ptr<T> p_;
};

template <class T, class U>
bool operator==(const KernelOwned<T>& a, const std::shared_ptr<U>& b) {
  return static_cast<const void*>(a.get()) == static_cast<const void*>(b.get());
}
template <class T, class U>
bool operator==(const std::shared_ptr<U>& b, const KernelOwned<T>& a) {
  return a == b;
}

}  // namespace dvio
