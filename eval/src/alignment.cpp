#include "dvio/eval/alignment.hpp"

#include <fmt/format.h>

#include <Eigen/SVD>
#include <cmath>
#include <stdexcept>

#include "dvio/error.hpp"

namespace dvio::eval {
namespace {

// Below this mean squared spread (m²) a point set has no extent to fit a rotation to: 1 µm RMS.
constexpr double kMinSpread = 1e-12;

void requireSameSize(const std::vector<Vec3>& est, const std::vector<Vec3>& gt) {
  if (est.size() != gt.size())
    throw std::invalid_argument("align: the estimate and ground-truth point lists differ in length.");
}

Vec3 mean(const std::vector<Vec3>& v) {
  Vec3 m = Vec3::Zero();
  for (const Vec3& x : v) m += x;
  return m / static_cast<double>(v.size());
}

}  // namespace

const std::vector<std::string>& alignModeNames() {
  static const std::vector<std::string> names = {"se3", "sim3", "posyaw", "origin", "scale", "none"};
  return names;
}

AlignMode parseAlignMode(const std::string& name) {
  for (AlignMode m : {AlignMode::kSe3, AlignMode::kSim3, AlignMode::kPosYaw, AlignMode::kOrigin, AlignMode::kScale,
                      AlignMode::kNone})
    if (name == alignModeName(m)) return m;
  throw UsageError("unknown alignment '" + name + "' (expected se3, sim3, posyaw, origin, scale or none).");
}

const char* alignModeName(AlignMode mode) {
  switch (mode) {
    case AlignMode::kSe3:
      return "se3";
    case AlignMode::kSim3:
      return "sim3";
    case AlignMode::kPosYaw:
      return "posyaw";
    case AlignMode::kNone:
      return "none";
    case AlignMode::kOrigin:
      return "origin";
    case AlignMode::kScale:
      return "scale";
  }
  return "?";
}

int minimumAlignmentPoses(AlignMode mode) {
  switch (mode) {
    case AlignMode::kSe3:
    case AlignMode::kSim3:
    case AlignMode::kScale:
      return 3;
    case AlignMode::kPosYaw:
      return 2;
    case AlignMode::kOrigin:
      return 1;
    case AlignMode::kNone:
      return 0;
  }
  return 0;
}

namespace {

// Umeyama (1991) Eq. 34-43.  `check_rank`: refuse collinear points, whose rotation about their
// line is free (the scale c = tr(D S) / σ_x² is determined even then, which `scale` uses).
Similarity umeyama(const std::vector<Vec3>& est, const std::vector<Vec3>& gt, bool with_scale, bool check_rank,
                   const char* mode) {
  requireSameSize(est, gt);
  const std::size_t n = est.size();
  if (n < 3) throw InputError(fmt::format("{} alignment needs at least 3 poses but got {}.", mode, n));
  // Eq. 34-38: means, variance of the source, cross-covariance Σ_xy.
  const Vec3 mu_x = mean(est), mu_y = mean(gt);
  double var_x = 0.0;
  Mat3 sigma_xy = Mat3::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 dx = est[i] - mu_x;
    var_x += dx.squaredNorm();
    sigma_xy.noalias() += (gt[i] - mu_y) * dx.transpose();
  }
  const double inv_n = 1.0 / static_cast<double>(n);
  var_x *= inv_n;
  sigma_xy *= inv_n;
  if (var_x < kMinSpread)
    throw InputError(fmt::format("the {} estimated positions used for alignment all lie at one point.", n));

  Eigen::JacobiSVD<Mat3> svd(sigma_xy, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Vec3 d = svd.singularValues();
  // rank(Σ_xy) >= 2 is Umeyama's condition for a unique rotation; collinear points leave the
  // rotation about their common line free.
  if (check_rank && d(1) <= 1e-9 * d(0))
    throw InputError(fmt::format(
        "the {} positions used for alignment are collinear, so the rotation about their line is undetermined "
        "(use posyaw or a longer alignment window).",
        n));
  Vec3 s_diag(1.0, 1.0, 1.0);
  // S = diag(1, 1, -1) when U Vᵀ would be a reflection (Umeyama Eq. 43; with rank 2 this is
  // det(U) det(V) < 0, which also covers det(Σ_xy) < 0).
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) s_diag(2) = -1.0;

  Similarity T;
  T.R = svd.matrixU() * s_diag.asDiagonal() * svd.matrixV().transpose();
  T.s = with_scale ? d.dot(s_diag) / var_x : 1.0;  // Eq. 42: c = tr(D S) / σ_x²
  T.t = mu_y - T.s * T.R * mu_x;                   // Eq. 41
  return T;
}

}  // namespace

Similarity alignUmeyama(const std::vector<Vec3>& est, const std::vector<Vec3>& gt, bool with_scale) {
  return umeyama(est, gt, with_scale, true, with_scale ? "sim3" : "se3");
}

Similarity alignPosYaw(const std::vector<Vec3>& est, const std::vector<Vec3>& gt) {
  requireSameSize(est, gt);
  const std::size_t n = est.size();
  if (n < 2) throw InputError(fmt::format("posyaw alignment needs at least 2 poses but got {}.", n));
  const Vec3 mu_x = mean(est), mu_y = mean(gt);
  // Σ |b - Rz(ψ) a|² = const - 2 (C cos ψ + S sin ψ), with C = Σ a·b and S = Σ (a × b)_z over
  // the horizontal components; the z components do not depend on ψ.
  double C = 0.0, S = 0.0, spread_est = 0.0, spread_gt = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 a = est[i] - mu_x, b = gt[i] - mu_y;
    C += a.x() * b.x() + a.y() * b.y();
    S += a.x() * b.y() - a.y() * b.x();
    spread_est += a.head<2>().squaredNorm();
    spread_gt += b.head<2>().squaredNorm();
  }
  const double inv_n = 1.0 / static_cast<double>(n);
  if (spread_est * inv_n < kMinSpread || spread_gt * inv_n < kMinSpread)
    throw InputError(fmt::format(
        "the {} poses used for alignment do not move horizontally, so the yaw of the alignment is undetermined.", n));
  Similarity T;
  T.R = Eigen::AngleAxisd(std::atan2(S, C), Vec3::UnitZ()).toRotationMatrix();
  T.t = mu_y - T.R * mu_x;
  return T;
}

Similarity alignOrigin(const Vec3& p_est0, const Quat& q_est0, const Vec3& p_gt0, const Quat& q_gt0) {
  // T = T_gt0 T_est0⁻¹: R = R_gt0 R_est0ᵀ, t = p_gt0 - R p_est0.
  Similarity T;
  T.R = (q_gt0 * q_est0.conjugate()).normalized().toRotationMatrix();
  T.t = p_gt0 - T.R * p_est0;
  return T;
}

Similarity align(AlignMode mode, const std::vector<Vec3>& est, const std::vector<Vec3>& gt) {
  switch (mode) {
    case AlignMode::kSe3:
      return alignUmeyama(est, gt, false);
    case AlignMode::kSim3:
      return alignUmeyama(est, gt, true);
    case AlignMode::kPosYaw:
      return alignPosYaw(est, gt);
    case AlignMode::kScale: {
      // evo's correct_only_scale: the Umeyama scale, applied about the estimate's own origin.
      Similarity T;
      T.s = umeyama(est, gt, true, false, "scale").s;
      return T;
    }
    case AlignMode::kOrigin:
      throw std::invalid_argument("align: origin alignment needs the first poses' orientations (alignOrigin).");
    case AlignMode::kNone:
      break;
  }
  requireSameSize(est, gt);
  return {};
}

}  // namespace dvio::eval
