// Typed state variables (after OpenVINS's ov_type): each knows its error-state size and where its
// block sits in the one covariance matrix of the filter.  Plugins keep shared_ptrs to the variables
// they update and pass them, in column order, with their Jacobians to Kernel::update().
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

  // Set by the kernel only.
  void setIndex(int i) { index_ = i; }

 private:
  std::string name_;
  int size_;
  int index_ = -1;
};

using VariablePtr = std::shared_ptr<Variable>;

/// An N-vector with additive error.
template <int N>
class VecVar final : public Variable {
 public:
  using Vec = Eigen::Matrix<double, N, 1>;
  explicit VecVar(std::string name, const Vec& v = Vec::Zero()) : Variable(std::move(name), N), value_(v) {}
  const Vec& value() const { return value_; }
  void setValue(const Vec& v) { value_ = v; }
  void boxplus(const Eigen::Ref<const Eigen::VectorXd>& dx) override { value_ += dx.head<N>(); }
  Eigen::VectorXd valueVector() const override { return value_; }

 private:
  Vec value_;
};

using Vec3Var = VecVar<3>;
using ScalarVar = VecVar<1>;

/// A rotation R_AtoB stored as a Hamilton quaternion; error R = R̂ Exp(dθ) (paper Eq. 4).
class RotationVar final : public Variable {
 public:
  explicit RotationVar(std::string name, const Quat& q = Quat::Identity())
      : Variable(std::move(name), 3), q_(q.normalized()) {}
  const Quat& quat() const { return q_; }
  Mat3 R() const { return q_.toRotationMatrix(); }
  void setQuat(const Quat& q) { q_ = q.normalized(); }
  void boxplus(const Eigen::Ref<const Eigen::VectorXd>& dx) override {
    q_ = boxplusQuat(q_, dx.head<3>());
  }
  Eigen::VectorXd valueVector() const override { return q_.coeffs(); }

 private:
  Quat q_;
};

/// A cloned IMU pose (paper Eq. 3): R_ItoG and ^G p_I, error [dθ; dp] (6).
class PoseVar final : public Variable {
 public:
  PoseVar(std::string name, double time, const Quat& q_ItoG, const Vec3& p)
      : Variable(std::move(name), 6), time_(time), q_(q_ItoG.normalized()), p_(p) {}
  double time() const { return time_; }
  const Quat& quat() const { return q_; }
  Mat3 R_ItoG() const { return q_.toRotationMatrix(); }
  const Vec3& p() const { return p_; }
  void setPose(const Quat& q, const Vec3& p) {
    q_ = q.normalized();
    p_ = p;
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
};

using PoseVarPtr = std::shared_ptr<PoseVar>;

}  // namespace dvio
