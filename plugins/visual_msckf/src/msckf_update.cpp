#include "visual_msckf/msckf_update.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace dvio::visual {

const char* toString(FeatureVerdict v) {
  switch (v) {
    case FeatureVerdict::Accepted: return "accepted";
    case FeatureVerdict::RejectedChi2: return "rejected by the chi-square test";
    case FeatureVerdict::RejectedProjection: return "behind a camera";
    case FeatureVerdict::TooFewObservations: return "too few observations";
  }
  return "?";
}

MsckfUpdateBuilder::MsckfUpdateBuilder(Options o)
    : opt_(std::move(o)), r_fold_(opt_.camera ? opt_.camera->foldRadius() : 0.0), chi2_(opt_.chi2_percentile) {}

void MsckfUpdateBuilder::reset(const std::vector<ClonePose>& clones, const CameraExtrinsic& ext, bool with_extrinsic,
                               const Eigen::MatrixXd& P) {
  clones_ = clones;
  ext_ = ext;
  with_ext_ = with_extrinsic;
  cols_ = 6 * static_cast<int>(clones.size()) + (with_extrinsic ? 6 : 0);
  ext_col_ = with_extrinsic ? 6 * static_cast<int>(clones.size()) : -1;
  P_ = P;
  rows_ = 0;
  features_ = 0;
  residual_sq_ = 0.0;
  if (H_.cols() != cols_) H_.resize(H_.rows(), cols_);
  Lambda_.setZero(cols_, cols_);
  eta_.setZero(cols_);
}

void MsckfUpdateBuilder::ensureCapacity(int rows) {
  if (H_.rows() >= rows) return;
  const int n = std::max(rows, 2 * static_cast<int>(H_.rows()) + 64);
  H_.conservativeResize(n, cols_);
  r_.conservativeResize(n);
}

bool MsckfUpdateBuilder::linearize(const Vec3& p_G, const std::vector<SlotObservation>& obs,
                                   Eigen::MatrixXd& Hx, Eigen::MatrixXd& Hf, Eigen::VectorXd& r) {
  const int m = 2 * static_cast<int>(obs.size());
  // The dense H_x is needed only for stacking (QR compression, inspection); the information form
  // works from the per-observation blocks in jac_.
  const bool dense = opt_.stack || &Hx != &Hx_;
  if (dense) Hx.setZero(m, cols_);
  Hf.resize(m, 3);
  r.resize(m);
  jac_.resize(obs.size());
  // Whitening: dividing row u by σ_u and row v by σ_v makes the noise the identity (the defect of
  // the published code was a pixel σ applied in normalized units).
  // With a lens model, pixel residuals: the pixel noise is isotropic there, not on the normalized
  // plane (whose σ grows towards a fisheye's border as 1 / ∂px/∂n).
  const CameraModel* cam = opt_.camera ? &*opt_.camera : nullptr;
  const Eigen::Vector2d w = cam ? Eigen::Vector2d::Constant(1.0 / opt_.sigma_px)
                                : Eigen::Vector2d(1.0 / opt_.sigma_u, 1.0 / opt_.sigma_v);
  ProjectionJacobians pj;
  for (size_t j = 0; j < obs.size(); ++j) {
    const SlotObservation& o = obs[j];
    const ClonePose& clone = clones_[static_cast<size_t>(o.slot)];
    if (cam ? !projectPixelWithJacobians(clone, ext_, *cam, p_G, pj, r_fold_)
            : !projectWithJacobians(clone, ext_, p_G, pj))
      return false;
    ObsJacobian& J = jac_[j];
    J.slot = o.slot;
    J.J_clone = w.asDiagonal() * pj.H_clone;
    J.J_ext = w.asDiagonal() * pj.H_extrinsic;
    J.r = w.asDiagonal() * ((cam ? cam->project(o.uv) : o.uv) - pj.z);
    const int row = 2 * static_cast<int>(j);
    if (dense) {
      Hx.block<2, 6>(row, 6 * o.slot) = J.J_clone;
      if (with_ext_) Hx.block<2, 6>(row, ext_col_) = J.J_ext;
    }
    Hf.middleRows<2>(row) = w.asDiagonal() * pj.H_feature;
    r.segment<2>(row) = J.r;
  }
  return true;
}

int MsckfUpdateBuilder::nullspaceProject(Eigen::Ref<Eigen::MatrixXd> Hf, Eigen::Ref<Eigen::MatrixXd> Hx,
                                         Eigen::Ref<Eigen::VectorXd> r, Eigen::MatrixXd* M) {
  const int m = static_cast<int>(Hf.rows());
  const int k_max = std::min<int>(3, m);
  Eigen::VectorXd v(m);
  for (int k = 0; k < k_max; ++k) {
    // Householder reflector (I - 2 v vᵀ) mapping Hf(k:m, k) onto the k-th axis.
    const int len = m - k;
    auto x = Hf.col(k).tail(len);
    const double nx = x.norm();
    if (!(nx > 0.0)) continue;  // column already zero below the diagonal
    const double alpha = x(0) > 0.0 ? -nx : nx;
    auto vk = v.head(len);
    vk = x;
    vk(0) -= alpha;
    const double nv = vk.norm();
    if (!(nv > 0.0)) continue;
    vk /= nv;
    auto apply = [&](auto&& A) {  // A(k:m, :) ← (I - 2 v vᵀ) A(k:m, :)
      auto blk = A.bottomRows(len);
      const Eigen::RowVectorXd t = vk.transpose() * blk;
      blk.noalias() -= 2.0 * vk * t;
    };
    apply(Hf.rightCols(3 - k));
    apply(Hx);
    {
      auto rb = r.tail(len);
      const double t = vk.dot(rb);
      rb -= 2.0 * t * vk;
    }
    if (M) {  // M ← Q_kᵀ M Q_k on both sides
      auto rows = M->bottomRows(len);
      const Eigen::RowVectorXd t = vk.transpose() * rows;
      rows.noalias() -= 2.0 * vk * t;
      auto cols = M->rightCols(len);
      const Eigen::VectorXd u = cols * vk;
      cols.noalias() -= 2.0 * u * vk.transpose();
    }
  }
  return m - k_max;
}

bool MsckfUpdateBuilder::chiSquare(double& chi2) {
  // Innovation covariance before projection, A = H_x P H_xᵀ + I, block by block: each observation
  // touches only its clone's 6 columns (and the extrinsic's 6), so A_jl = J_j P_{s_j s_l} J_lᵀ
  // with fixed-size 6x6 blocks of P.
  const int m = static_cast<int>(rf_.size());
  const int nobs = static_cast<int>(jac_.size());
  M_.resize(m, m);
  for (int j = 0; j < nobs; ++j) {
    const ObsJacobian& Jj = jac_[static_cast<size_t>(j)];
    const int cj = 6 * Jj.slot;
    Mat26 E = Mat26::Zero();  // the extrinsic column part of row j of H_x P
    if (with_ext_)
      E.noalias() = Jj.J_clone * P_.block<6, 6>(cj, ext_col_) + Jj.J_ext * P_.block<6, 6>(ext_col_, ext_col_);
    for (int l = j; l < nobs; ++l) {
      const ObsJacobian& Jl = jac_[static_cast<size_t>(l)];
      const int cl = 6 * Jl.slot;
      Mat26 K = Jj.J_clone * P_.block<6, 6>(cj, cl);
      if (with_ext_) K.noalias() += Jj.J_ext * P_.block<6, 6>(ext_col_, cl);
      Eigen::Matrix2d b = K * Jl.J_clone.transpose();
      if (with_ext_) b.noalias() += E * Jl.J_ext.transpose();
      M_.block<2, 2>(2 * j, 2 * l) = b;
      M_.block<2, 2>(2 * l, 2 * j) = b.transpose();
    }
  }
  M_.diagonal().array() += 1.0;

  // Chi-square test of Eq. 10 without forming N: with A = H_x P H_xᵀ + I and Π = N Nᵀ the
  // projector onto the left nullspace of H_f,
  //   rₒᵀ (Nᵀ A N)⁻¹ rₒ = rᵀ A⁻¹ r - bᵀ C⁻¹ b,  b = H_fᵀ A⁻¹ r,  C = H_fᵀ A⁻¹ H_f,
  // which equals rₒᵀ (Hₒ P Hₒᵀ + I)⁻¹ rₒ for rₒ = Nᵀ r, Hₒ = Nᵀ H_x (dof = 2n - 3).
  llt_.compute(M_);
  if (llt_.info() != Eigen::Success) return false;
  Y_.resize(m, 4);
  Y_.col(0) = rf_;
  Y_.rightCols<3>() = Hf_;
  llt_.solveInPlace(Y_);
  const Eigen::Vector3d bvec = Hf_.transpose() * Y_.col(0);
  const Mat3 C = Hf_.transpose() * Y_.rightCols<3>();
  chi2 = rf_.dot(Y_.col(0)) - bvec.dot(C.llt().solve(bvec));
  return true;
}

FeatureVerdict MsckfUpdateBuilder::addFeature(const Vec3& p_G, const std::vector<SlotObservation>& obs,
                                              FeatureStats* stats, bool gate) {
  if (obs.size() < 2) return FeatureVerdict::TooFewObservations;
  if (!linearize(p_G, obs, Hx_, Hf_, rf_)) return FeatureVerdict::RejectedProjection;
  const int m = static_cast<int>(rf_.size());
  const int nobs = static_cast<int>(obs.size());
  const int mo = m - 3;
  if (mo < 1) return FeatureVerdict::TooFewObservations;
  gate = gate && opt_.gate;

  if (gate || stats) {
    double chi2 = 0.0;
    if (!chiSquare(chi2)) return FeatureVerdict::RejectedProjection;
    const double thr = opt_.chi2_multiplier * chi2_.quantile(mo);
    if (stats) {
      stats->chi2 = chi2;
      stats->threshold = thr;
      stats->dof = mo;
    }
    if (gate && !(chi2 <= thr)) return FeatureVerdict::RejectedChi2;
  }
  ++features_;

  // Information form of the projected rows: Hₒᵀ Hₒ = H_xᵀ Π H_x = H_xᵀ H_x - Tᵀ T with
  // T = L⁻¹ H_fᵀ H_x and L Lᵀ = H_fᵀ H_f; likewise Hₒᵀ rₒ = H_xᵀ r - Tᵀ L⁻¹ H_fᵀ r.  H_xᵀ H_x is
  // block diagonal per clone (plus the extrinsic), and the Tᵀ T of all features is one product
  // at compression time.
  const Eigen::LLT<Mat3> F(Hf_.transpose() * Hf_);
  Eigen::Matrix<double, 3, Eigen::Dynamic>& T = Tbuf_;
  T.setZero(3, cols_);
  Eigen::Vector3d tr = Eigen::Vector3d::Zero();
  for (int j = 0; j < nobs; ++j) {
    const ObsJacobian& J = jac_[static_cast<size_t>(j)];
    const int c = 6 * J.slot;
    const Eigen::Matrix<double, 2, 3> hf = Hf_.middleRows<2>(2 * j);
    T.middleCols<6>(c).noalias() += hf.transpose() * J.J_clone;
    tr.noalias() += hf.transpose() * J.r;
    Lambda_.block<6, 6>(c, c).noalias() += J.J_clone.transpose() * J.J_clone;
    eta_.segment<6>(c).noalias() += J.J_clone.transpose() * J.r;
    if (with_ext_) {
      T.middleCols<6>(ext_col_).noalias() += hf.transpose() * J.J_ext;
      const Eigen::Matrix<double, 6, 6> ce = J.J_ext.transpose() * J.J_clone;  // (ext, clone)
      Lambda_.block<6, 6>(ext_col_, c) += ce;
      Lambda_.block<6, 6>(c, ext_col_) += ce.transpose();
      Lambda_.block<6, 6>(ext_col_, ext_col_).noalias() += J.J_ext.transpose() * J.J_ext;
      eta_.segment<6>(ext_col_).noalias() += J.J_ext.transpose() * J.r;
    }
  }
  F.matrixL().solveInPlace(T);
  F.matrixL().solveInPlace(tr);
  // ‖rₒ‖² = rᵀ Π r = ‖r‖² − ‖L⁻¹ H_fᵀ r‖²: the feature's whitened reprojection error, the feature
  // position eliminated (to first order).
  residual_sq_ += std::max(0.0, rf_.squaredNorm() - tr.squaredNorm());
  eta_.noalias() -= T.transpose() * tr;
  if (Tall_.cols() != cols_) Tall_.resize(Tall_.rows(), cols_);
  if (Tall_.rows() < 3 * features_) Tall_.conservativeResize(std::max(3 * features_, 2 * static_cast<int>(Tall_.rows()) + 48), cols_);
  Tall_.middleRows<3>(3 * (features_ - 1)) = T;

  // The projected rows themselves (Eq. 10) for the QR compression and for inspection.
  if (opt_.stack) {
    nullspaceProject(Hf_, Hx_, rf_);
    ensureCapacity(rows_ + mo);
    H_.middleRows(rows_, mo) = Hx_.bottomRows(mo);
    r_.segment(rows_, mo) = rf_.tail(mo);
  }
  rows_ += mo;
  return FeatureVerdict::Accepted;
}

void MsckfUpdateBuilder::compress(Compression method, Eigen::MatrixXd& Hc, Eigen::VectorXd& rc) const {
  if (rows_ == 0) {
    Hc.resize(0, cols_);
    rc.resize(0);
    return;
  }
  if (method == Compression::Qr) {
    if (!opt_.stack) throw std::logic_error("QR compression needs MsckfUpdateOptions::stack");
    if (rows_ <= cols_) {  // nothing to gain
      Hc = H_.topRows(rows_);
      rc = r_.head(rows_);
      return;
    }
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(H_.topRows(rows_));
    Hc = qr.matrixQR().topRows(cols_).triangularView<Eigen::Upper>();
    rc = (qr.householderQ().adjoint() * r_.head(rows_)).head(cols_);
    return;
  }
  // Square-root information factor: Λ = Σ Hₒᵀ Hₒ = Pᵀ L Lᵀ P by Cholesky with diagonal pivoting,
  // which reveals the rank (Λ is singular along the unobservable directions: global position and
  // yaw) and keeps |L_ij| <= 1.  Hc = Lᵀ P and rc = L⁻¹ P η satisfy Hcᵀ Hc = Λ, Hcᵀ rc = η.
  const int n = cols_;
  // Λ - Σ TᵀT on the lower triangle only (a symmetric rank-3k update, half the flops of a product).
  Eigen::MatrixXd L = Lambda_;
  if (features_ > 0) L.selfadjointView<Eigen::Lower>().rankUpdate(Tall_.topRows(3 * features_).transpose(), -1.0);
  Eigen::MatrixXd A = L.selfadjointView<Eigen::Lower>();
  std::vector<int> perm(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) perm[static_cast<size_t>(i)] = i;
  const double tol = 1e-10 * std::max(A.diagonal().maxCoeff(), 0.0);
  int rank = 0;
  for (int k = 0; k < n; ++k) {
    int p = k;
    A.diagonal().tail(n - k).maxCoeff(&p);
    p += k;
    if (!(A(p, p) > tol)) break;
    if (p != k) {
      A.row(k).swap(A.row(p));
      A.col(k).swap(A.col(p));
      std::swap(perm[static_cast<size_t>(k)], perm[static_cast<size_t>(p)]);
    }
    const double d = std::sqrt(A(k, k));
    A(k, k) = d;
    const int t = n - k - 1;
    A.col(k).tail(t) /= d;
    // Full (not one-triangle) Schur update: later row/column swaps read both triangles.
    A.bottomRightCorner(t, t).noalias() -= A.col(k).tail(t) * A.col(k).tail(t).transpose();
    A.row(k).tail(t).setZero();
    ++rank;
  }
  Hc.setZero(rank, n);
  for (int i = 0; i < n; ++i) Hc.col(perm[static_cast<size_t>(i)]) = A.row(i).head(rank).transpose();
  Eigen::VectorXd ep(rank);
  for (int i = 0; i < rank; ++i) ep(i) = eta_(perm[static_cast<size_t>(i)]);
  rc = A.topLeftCorner(rank, rank).triangularView<Eigen::Lower>().solve(ep);
}

}  // namespace dvio::visual
