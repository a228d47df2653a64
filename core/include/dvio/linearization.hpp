// One EKF update's linearized measurement: residual r, noise R and the Jacobian H, whose column
// blocks are added together with the variable they belong to ("bound Jacobians"), so that H and
// the list of variables cannot disagree.  A plugin keeps one per update kind and reuses it: after
// the first measurement, reset() and add() do not allocate.
//
//   lin.reset(3);                                  // a 3-row measurement
//   lin.add(s.imu.q, H_theta);                     // ∂h/∂δθ, 3 x 3, at the first estimate
//   lin.add(s.imu.v, H_v);
//   lin.residual() = z - h;                        // at the current estimate
//   lin.noise() = R;
//   const dvio::UpdateResult res = k.update(lin, options);
//
// The variables are keys (read-only handles, std::shared_ptr<const Variable>): the kernel finds
// their blocks by index() and moves the estimate itself.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "dvio/error.hpp"
#include "dvio/variable.hpp"

namespace dvio {

class Linearization {
 public:
  Linearization() = default;
  explicit Linearization(int rows) { reset(rows); }

  /// Starts a new measurement of `rows` rows: no variables, r = 0, R = 0.  Keeps the capacity.
  void reset(int rows) {
    if (rows < 0) throw Error("Linearization::reset: a negative number of rows");
    rows_ = rows;
    cols_ = 0;
    vars_.clear();
    offsets_.clear();
    if (H_.rows() != rows) H_.resize(rows, H_.cols());
    if (r_.size() != rows) r_.resize(rows);
    if (R_.rows() != rows) R_.resize(rows, rows);
    r_.setZero();
    R_.setZero();
  }

  /// Adds ∂h/∂δv, the rows() x v->size() Jacobian of the measurement with respect to v's error.
  /// Adding a variable that is already bound adds J to its block.
  template <class Derived>
  void add(const VariableConstPtr& v, const Eigen::MatrixBase<Derived>& J) {
    if (!v) throw Error("Linearization::add: a null variable");
    if (J.rows() != rows_ || J.cols() != v->size())
      throw Error("Linearization::add: the block of '" + v->name() + "' is " + std::to_string(J.rows()) + "x" +
                  std::to_string(J.cols()) + " but the measurement has " + std::to_string(rows_) +
                  " rows and the variable " + std::to_string(v->size()) + " degrees of freedom");
    for (size_t i = 0; i < vars_.size(); ++i)
      if (vars_[i] == v) {
        H_.middleCols(offsets_[i], v->size()) += J;
        return;
      }
    if (H_.cols() < cols_ + v->size()) H_.conservativeResize(rows_, std::max<Eigen::Index>(2 * H_.cols(), cols_ + v->size()));
    H_.middleCols(cols_, v->size()) = J;
    vars_.push_back(v);
    offsets_.push_back(cols_);
    cols_ += v->size();
  }

  Eigen::VectorXd& residual() { return r_; }  ///< r = z − h(x̂), rows()
  Eigen::MatrixXd& noise() { return R_; }     ///< R, rows() x rows()

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  /// The bound variables, in column order.
  const std::vector<VariableConstPtr>& variables() const { return vars_; }
  /// First column of v's block, -1 when v is not bound.
  int column(const VariableConstPtr& v) const {
    for (size_t i = 0; i < vars_.size(); ++i)
      if (vars_[i] == v) return offsets_[i];
    return -1;
  }
  /// H: rows() x cols(), one block per variable of variables().
  Eigen::Block<const Eigen::MatrixXd> H() const { return H_.topLeftCorner(rows_, cols_); }
  /// H to change in place (dvio/observability.hpp), rows() x cols().
  Eigen::Block<Eigen::MatrixXd> mutableH() { return H_.topLeftCorner(rows_, cols_); }
  const Eigen::VectorXd& r() const { return r_; }
  const Eigen::MatrixXd& R() const { return R_; }

 private:
  int rows_ = 0, cols_ = 0;
  std::vector<VariableConstPtr> vars_;
  std::vector<int> offsets_;
  Eigen::MatrixXd H_;
  Eigen::VectorXd r_;
  Eigen::MatrixXd R_;
};

}  // namespace dvio
