#include "visual_msckf/triangulation.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>

namespace dvio::visual {

const char* toString(TriangulationStatus s) {
  switch (s) {
    case TriangulationStatus::Ok: return "ok";
    case TriangulationStatus::TooFewObservations: return "too few observations";
    case TriangulationStatus::IllConditioned: return "ill-conditioned (parallax too small)";
    case TriangulationStatus::DepthOutOfRange: return "depth out of range";
    case TriangulationStatus::NotFinite: return "not finite";
  }
  return "?";
}

size_t Triangulator::nearestToAxis(const std::vector<RayObservation>& obs) {
  size_t best = 0;
  double best_n = 1e300;
  for (size_t i = 0; i < obs.size(); ++i) {
    const double n = obs[i].uv.squaredNorm();
    if (n < best_n) {
      best_n = n;
      best = i;
    }
  }
  return best;
}

/// Sum of squared normalized-plane errors for inverse-depth parameters x = (α, β, ρ):
/// ρ ^Ci p_f = R_AtoCi [α, β, 1]ᵀ + ρ ^Ci p_A, whose projection is the prediction.
double Triangulator::cost(const std::vector<RelativeView>& v, const Vec3& x) {
  double c = 0.0;
  const Vec3 b(x.x(), x.y(), 1.0);
  for (const auto& o : v) {
    const Vec3 h = o.R_AtoC * b + x.z() * o.p_AinC;
    if (!(h.z() > 0.0)) return 1e300;
    c += (o.uv - h.head<2>() / h.z()).squaredNorm();
  }
  return c;
}

TriangulationResult Triangulator::triangulate(const std::vector<RayObservation>& obs, size_t anchor) const {
  TriangulationResult res;
  if (obs.size() < 2 || anchor >= obs.size()) return res;

  const CameraPose& A = obs[anchor].camera;
  const Mat3 R_GtoA = A.R_CtoG.transpose();

  // ---- 1. linear stage in the anchor frame: Σ (I - b bᵀ) x = Σ (I - b bᵀ) c_i, with b_i the unit
  // bearing and c_i the camera centre of observation i, both in the anchor frame.
  Mat3 M = Mat3::Zero();
  Vec3 y = Vec3::Zero();
  for (const auto& o : obs) {
    const Mat3 R_CtoA = R_GtoA * o.camera.R_CtoG;
    const Vec3 b = (R_CtoA * Vec3(o.uv.x(), o.uv.y(), 1.0)).normalized();
    const Vec3 c = R_GtoA * (o.camera.p_CinG - A.p_CinG);
    const Mat3 P = Mat3::Identity() - b * b.transpose();
    M += P;
    y += P * c;
  }
  Eigen::SelfAdjointEigenSolver<Mat3> eig;
  eig.computeDirect(M, Eigen::EigenvaluesOnly);  // closed form for 3x3
  const Vec3 ev = eig.eigenvalues();  // ascending
  res.condition = ev(0) > 0.0 ? ev(2) / ev(0) : std::numeric_limits<double>::infinity();
  if (!(res.condition < opt_.max_condition)) {
    res.status = TriangulationStatus::IllConditioned;
    return res;
  }
  const Vec3 p_lin = M.ldlt().solve(y);
  res.p_G_linear = A.R_CtoG * p_lin + A.p_CinG;
  if (!p_lin.allFinite()) {
    res.status = TriangulationStatus::NotFinite;
    return res;
  }
  if (!(p_lin.z() >= opt_.min_depth && p_lin.z() <= opt_.max_depth)) {
    res.status = TriangulationStatus::DepthOutOfRange;
    return res;
  }

  // ---- 2. inverse-depth Levenberg-Marquardt in the anchor frame.
  std::vector<RelativeView>& views = views_;
  views.clear();
  for (const auto& o : obs) {
    RelativeView v;
    const Mat3 R_GtoC = o.camera.R_CtoG.transpose();
    v.R_AtoC = R_GtoC * A.R_CtoG;
    v.p_AinC = R_GtoC * (A.p_CinG - o.camera.p_CinG);
    v.uv = o.uv;
    views.push_back(v);
  }
  Vec3 x(p_lin.x() / p_lin.z(), p_lin.y() / p_lin.z(), 1.0 / p_lin.z());
  double lambda = opt_.initial_lambda;
  double c = cost(views, x);
  int it = 0;
  for (; it < opt_.max_iterations; ++it) {
    Mat3 JtJ = Mat3::Zero();
    Vec3 Jtr = Vec3::Zero();
    const Vec3 b(x.x(), x.y(), 1.0);
    for (const auto& o : views) {
      const Vec3 h = o.R_AtoC * b + x.z() * o.p_AinC;
      Mat3 dh;  // ∂h/∂(α, β, ρ)
      dh << o.R_AtoC.col(0), o.R_AtoC.col(1), o.p_AinC;
      const Mat23 J = projectionJacobian(h) * dh;
      const Vec2 r = o.uv - h.head<2>() / h.z();
      JtJ.noalias() += J.transpose() * J;
      Jtr.noalias() += J.transpose() * r;
    }
    bool accepted = false;
    Vec3 dx = Vec3::Zero();
    for (int tries = 0; tries < 10 && !accepted; ++tries) {
      Mat3 A_lm = JtJ;
      A_lm.diagonal() += lambda * JtJ.diagonal().cwiseMax(1e-12);
      dx = A_lm.llt().solve(Jtr);  // positive definite: JᵀJ plus a positive damping
      const double c_new = cost(views, x + dx);
      if (c_new < c) {
        x += dx;
        c = c_new;
        lambda = std::max(lambda / 10.0, 1e-12);
        accepted = true;
      } else {
        lambda *= 10.0;
      }
    }
    if (!accepted || dx.norm() < opt_.step_tolerance * (x.norm() + opt_.step_tolerance)) break;
  }
  res.iterations = it;

  if (!x.allFinite() || !(x.z() > 0.0)) {
    res.status = x.allFinite() ? TriangulationStatus::DepthOutOfRange : TriangulationStatus::NotFinite;
    return res;
  }
  res.p_anchor = Vec3(x.x(), x.y(), 1.0) / x.z();
  res.p_G = A.R_CtoG * res.p_anchor + A.p_CinG;
  res.rms_error = std::sqrt(c / static_cast<double>(obs.size()));
  if (!(res.p_anchor.z() >= opt_.min_depth && res.p_anchor.z() <= opt_.max_depth)) {
    res.status = TriangulationStatus::DepthOutOfRange;
    return res;
  }
  for (const auto& o : obs) {
    const double z = (o.camera.R_CtoG.transpose() * (res.p_G - o.camera.p_CinG)).z();
    if (!(z > 0.0)) {
      res.status = TriangulationStatus::DepthOutOfRange;
      return res;
    }
  }
  res.status = TriangulationStatus::Ok;
  return res;
}

}  // namespace dvio::visual
