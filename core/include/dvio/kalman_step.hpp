// One EKF update's algebra (paper §III, the generic update; Eq. 5-6 and the visual update of
// §III.E all go through it): the innovation covariance S = H P Hᵀ + R, its one factorization, the
// chi-square r^T S⁻¹ r, the whitened innovation and the correction δx = K r, K = P Hᵀ S⁻¹.  The
// kernel's update (core/src/filter_core.cpp) and its preview (Kernel::previewUpdate) both use it,
// so that a preview is the update's own arithmetic, not a second copy of the Kalman step.
//
// S is factored once per update: a Cholesky factorization S = L Lᵀ serves the gate (r^T S⁻¹ r =
// ‖L⁻¹ r‖²), the whiteness statistic (w = L⁻¹ r) and the gain.  Only when Cholesky fails (S not
// positive definite to working precision) is a pivoted LDLᵀ tried, and an S that is not positive
// there either is refused (compute() returns false): the kernel reports it as before.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <vector>

#include "dvio/variable.hpp"

namespace dvio {

class KalmanStep {
 public:
  /// P Hᵀ and S = H P Hᵀ + R for the variables `vars` (H's column blocks in that order, each
  /// v->size() wide, v in the state), touching only their columns of P: O(n m Σsize) instead of
  /// O(n² m).  Factors S; false when it is not positive definite (nothing else is valid then).
  /// The buffers are kept from one call to the next (no allocation once sized).
  bool compute(const Eigen::MatrixXd& P, const std::vector<VariableConstPtr>& vars,
               const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& r,
               const Eigen::Ref<const Eigen::MatrixXd>& R) {
    const Eigen::Index n = P.rows(), m = r.size();
    PHt_.setZero(n, m);
    Eigen::Index off = 0;
    for (const auto& v : vars) {
      PHt_.noalias() += P.middleCols(v->index(), v->size()) * H.middleCols(off, v->size()).transpose();
      off += v->size();
    }
    S_ = R;
    off = 0;
    for (const auto& v : vars) {
      S_.noalias() += H.middleCols(off, v->size()) * PHt_.middleRows(v->index(), v->size());
      off += v->size();
    }
    S_ = 0.5 * (S_ + S_.transpose()).eval();
    return factor(r);
  }

  /// Factors S (after compute(), or after the caller changed S()): Cholesky, LDLᵀ when that fails.
  bool factor(const Eigen::Ref<const Eigen::VectorXd>& r) {
    llt_.compute(S_);
    cholesky_ = llt_.info() == Eigen::Success;
    if (cholesky_) {
      white_ = llt_.matrixL().solve(r);
      chi2_ = white_.squaredNorm();
      Sinv_r_ = llt_.solve(r);
      return ok_ = true;
    }
    ldlt_.compute(S_);
    ok_ = ldlt_.info() == Eigen::Success && ldlt_.isPositive();
    white_.resize(0);
    if (!ok_) return false;
    Sinv_r_ = ldlt_.solve(r);
    chi2_ = r.dot(Sinv_r_);
    return true;
  }

  bool ok() const { return ok_; }
  /// r^T S⁻¹ r, the normalized innovation squared the gate compares with its quantile.
  double chi2() const { return chi2_; }
  /// True when S was factored by Cholesky: whitened() is valid.
  bool cholesky() const { return cholesky_; }
  /// The whitened innovation w = L⁻¹ r (S = L Lᵀ; empty after the LDLᵀ fallback).
  const Eigen::VectorXd& whitened() const { return white_; }
  /// P Hᵀ, n x m.
  const Eigen::MatrixXd& PHt() const { return PHt_; }
  /// S = H P Hᵀ + R, m x m (symmetrized).
  const Eigen::MatrixXd& S() const { return S_; }

  /// The correction δx = K r = P Hᵀ (S⁻¹ r), n: what the update adds to the state (x ⊞ δx).
  template <class Derived>
  void correction(Eigen::MatrixBase<Derived>& dx) const {
    dx.noalias() = PHt_ * Sinv_r_;
  }
  /// Kᵀ = S⁻¹ (P Hᵀ)ᵀ, m x n: the covariance update is P ← P − (P Hᵀ) Kᵀ (= P − K S Kᵀ).
  void gainTranspose(Eigen::MatrixXd& Kt) const {
    if (cholesky_)
      Kt = llt_.solve(PHt_.transpose());
    else
      Kt = ldlt_.solve(PHt_.transpose());
  }
  /// P ← P − (P Hᵀ) Kᵀ, kept symmetric (Joseph's form is not needed: K is the optimal gain).
  void updateCovariance(Eigen::MatrixXd& P) {
    gainTranspose(Kt_);
    P.noalias() -= PHt_ * Kt_;
    P = 0.5 * (P + P.transpose()).eval();
  }

 private:
  Eigen::MatrixXd PHt_, S_, Kt_;
  Eigen::VectorXd white_, Sinv_r_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Eigen::LDLT<Eigen::MatrixXd> ldlt_;
  double chi2_ = 0.0;
  bool ok_ = false, cholesky_ = false;
};

}  // namespace dvio
