#include "dvio/sim/spline.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace dvio::sim {

// ------------------------------------------------------------------ PiecewisePolynomial

void PiecewisePolynomial::append(double duration, const Coeffs& c) {
  if (!(duration > 0.0)) throw std::invalid_argument("PiecewisePolynomial: a piece needs a positive duration");
  Piece p;
  p.t0 = endTime();
  p.T = duration;
  p.c = c;
  pieces_.push_back(p);
}

double PiecewisePolynomial::endValue() const {
  if (pieces_.empty()) return start_value_;
  const Piece& p = pieces_.back();
  double f = 0.0;
  for (int k = kMaxCoeffs - 1; k >= 0; --k) f = f * p.T + p.c[static_cast<size_t>(k)];
  return f;
}

void PiecewisePolynomial::appendConstant(double duration, double v) {
  Coeffs c{};
  c[0] = v;
  append(duration, c);
}

void PiecewisePolynomial::appendMinJerk(double duration, double delta) {
  const double T = duration;
  Coeffs c{};
  c[0] = endValue();
  c[3] = 10.0 * delta / (T * T * T);
  c[4] = -15.0 * delta / (T * T * T * T);
  c[5] = 6.0 * delta / (T * T * T * T * T);
  append(duration, c);
}

void PiecewisePolynomial::appendRateRamp(double duration, double r0, double r1) {
  // rate(u) = r0 + (r1 - r0) (10u^3 - 15u^4 + 6u^5), u = τ/T; integrated once:
  // f(τ) = f0 + r0 τ + (r1 - r0) (2.5 τ^4/T^3 - 3 τ^5/T^4 + τ^6/T^5).
  const double T = duration, d = r1 - r0;
  Coeffs c{};
  c[0] = endValue();
  c[1] = r0;
  c[4] = 2.5 * d / (T * T * T);
  c[5] = -3.0 * d / (T * T * T * T);
  c[6] = d / (T * T * T * T * T);
  append(duration, c);
}

void PiecewisePolynomial::appendConstantRate(double duration, double r) {
  Coeffs c{};
  c[0] = endValue();
  c[1] = r;
  append(duration, c);
}

Scalar3 PiecewisePolynomial::eval(double t) const {
  Scalar3 out;
  if (pieces_.empty()) {
    out.f = start_value_;
    return out;
  }
  if (t <= pieces_.front().t0) {
    out.f = pieces_.front().c[0];
    return out;
  }
  if (t >= endTime()) {
    out.f = endValue();
    return out;
  }
  // Last piece starting at or before t.
  auto it = std::upper_bound(pieces_.begin(), pieces_.end(), t,
                             [](double tt, const Piece& p) { return tt < p.t0; });
  const Piece& p = *(it - 1);
  const double tau = t - p.t0;
  // Horner for the value and the first three derivatives.
  double f = 0.0, d1 = 0.0, d2 = 0.0, d3 = 0.0;
  for (int k = kMaxCoeffs - 1; k >= 0; --k) {
    const double ck = p.c[static_cast<size_t>(k)];
    f = f * tau + ck;
    if (k >= 1) d1 = d1 * tau + k * ck;
    if (k >= 2) d2 = d2 * tau + k * (k - 1) * ck;
    if (k >= 3) d3 = d3 * tau + k * (k - 1) * (k - 2) * ck;
  }
  out.f = f;
  out.d1 = d1;
  out.d2 = d2;
  out.d3 = d3;
  return out;
}

// ------------------------------------------------------------------ Se3BSpline

Se3BSpline::Se3BSpline(double t0, double dt, std::vector<StampedPose> ctrl)
    : t0_(t0), dt_(dt), ctrl_(std::move(ctrl)) {
  if (ctrl_.size() < 4) throw std::invalid_argument("Se3BSpline needs at least 4 control poses");
  if (!(dt_ > 0.0)) throw std::invalid_argument("Se3BSpline needs a positive knot spacing");
  omega_.resize(ctrl_.size() - 1);
  for (size_t k = 0; k + 1 < ctrl_.size(); ++k)
    omega_[k] = logQuat(ctrl_[k].q.conjugate() * ctrl_[k + 1].q);
}

KinematicState Se3BSpline::eval(double t) const {
  KinematicState s;
  s.t = t;
  // Segment index k (1 .. n-3) and local parameter u in [0, 1].
  const double x = (t - t0_) / dt_;
  const long n = static_cast<long>(ctrl_.size());
  long k = static_cast<long>(std::floor(x));
  k = std::clamp(k, 1L, n - 3);
  const double u = std::clamp(x - static_cast<double>(k), 0.0, 1.0);
  const double u2 = u * u, u3 = u2 * u;
  const double inv = 1.0 / dt_, inv2 = inv * inv;

  // Position: ordinary uniform cubic B-spline basis and its derivatives.
  const double B[4] = {(1.0 - u) * (1.0 - u) * (1.0 - u) / 6.0, (3.0 * u3 - 6.0 * u2 + 4.0) / 6.0,
                       (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) / 6.0, u3 / 6.0};
  const double dB[4] = {-0.5 * (1.0 - u) * (1.0 - u), (3.0 * u2 - 4.0 * u) / 2.0, (-3.0 * u2 + 2.0 * u + 1.0) / 2.0,
                        0.5 * u2};
  const double ddB[4] = {1.0 - u, 3.0 * u - 2.0, -3.0 * u + 1.0, u};
  s.p.setZero();
  s.v.setZero();
  s.a.setZero();
  for (int j = 0; j < 4; ++j) {
    const Vec3& c = ctrl_[static_cast<size_t>(k - 1 + j)].p;
    s.p += B[j] * c;
    s.v += dB[j] * inv * c;
    s.a += ddB[j] * inv2 * c;
  }

  // Rotation: cumulative basis (B~_1..3) and its derivative.
  const double Bc[3] = {(5.0 + 3.0 * u - 3.0 * u2 + u3) / 6.0, (1.0 + 3.0 * u + 3.0 * u2 - 2.0 * u3) / 6.0, u3 / 6.0};
  const double dBc[3] = {(3.0 - 6.0 * u + 3.0 * u2) / 6.0, (3.0 + 6.0 * u - 6.0 * u2) / 6.0, 0.5 * u2};
  Quat q = ctrl_[static_cast<size_t>(k - 1)].q;
  Vec3 w = Vec3::Zero();
  for (int j = 0; j < 3; ++j) {
    const Vec3& Om = omega_[static_cast<size_t>(k - 1 + j)];
    const Quat A = expQuat(Bc[j] * Om);
    q = q * A;
    // ω_j = A_j^T ω_{j-1} + B~_j' Ω_j (A_j^T Ω_j = Ω_j: same axis).
    w = A.conjugate() * w + dBc[j] * inv * Om;
  }
  s.q = q.normalized();
  s.w = w;
  return s;
}

}  // namespace dvio::sim
