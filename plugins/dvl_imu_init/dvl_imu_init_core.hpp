// DVL-IMU-pressure initialization (issue 4; after the paper's reference [INS-DVL-Pressure, Zhao
// 2022] and Troni & Whitcomb 2015), header-only so that tests/plugins_init checks the very code
// the plugin runs.
//
// Two alignments of roll, pitch and gyro bias (yaw is 0 by definition of G, docs/conventions.md):
//
//  * static: with ^G a = 0 and ω = 0 the accelerometer reads a_m = −R_ItoGᵀ g + b_a, so the mean
//    specific force points "up" in the IMU frame; the mean gyro rate is b_g (Earth rate, 7.3e-5
//    rad/s, is below a MEMS gyro's bias and is neglected).
//
//  * DVL-aided (moving start): gravity is the specific force minus the vehicle's acceleration, the
//    latter known from the DVL (Troni & Whitcomb 2015: expected acceleration from the DVL velocity
//    and its derivative, rotated into one frame).  Rather than differentiating the noisy 4 Hz
//    velocity we fit it: in the IMU frame at the window start, I0, the velocity
//    u(t) = R_0ᵀ ^G v(t) = ΔR(t) v_I(t) obeys du/dt = ΔR(t) f(t) + g_0 (f the specific force,
//    g_0 = R_0ᵀ g, ΔR = R_0ᵀ R(t) from the gyro), so
//        ΔR(τ_j) v_I(τ_j) − ∫_{t0}^{τ_j} ΔR f dt = v_0 + (τ_j − t_0) g_0                     (A)
//    for every DVL sample j, with v_I = R_DtoI v_D − ω × p_ID (Eq. 5 inverted).  (A) is the DVL
//    velocity fitted by the curve whose derivative is the rotated specific force plus gravity; it
//    is linear in v_0 and g_0 and is solved by least squares together with a correction of the gyro
//    bias (Gauss-Newton: ΔR depends on b_g through the usual preintegration Jacobian
//    ΔR(b + δb) ≈ ΔR(b) Exp(J δb)), with a prior on b_g (the mean rate) for its component that
//    the gravity direction cannot see (rotation about the vertical).  The accelerometer bias is not
//    separable from g_0 over a short window and is neglected (it tilts the solution by |b_a⊥|/g,
//    which the initial covariance carries as a correlation, see tiltAccelBiasJacobian).
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include "dvio/math.hpp"
#include "dvio/measurement.hpp"

namespace dvio::init {

/// A DVL velocity with its time already on the IMU clock (t_IMU = t_DVL + t_d).
struct DvlSampleI {
  double t = 0.0;
  Vec3 v = Vec3::Zero();  ///< DVL-frame velocity
};

/// A pressure sample on the IMU clock.
struct PressureSampleI {
  double t = 0.0;
  double pa = 0.0;
};

/// R_ItoG with yaw 0 whose "up" axis, seen from the IMU frame, is `up_I` (= R_ItoGᵀ e_z).
/// With R = Rz(ψ) Ry(θ) Rx(φ): Rᵀ e_z = (−sin θ, sin φ cos θ, cos φ cos θ).
inline Mat3 attitudeFromUp(const Vec3& up_I) {
  const Vec3 u = up_I.normalized();
  const double roll = std::atan2(u.y(), u.z());
  const double pitch = std::atan2(-u.x(), std::hypot(u.y(), u.z()));
  return rotationFromRpy(roll, pitch, 0.0);
}

/// Roll and pitch of R_ItoG (z-y-x convention of rotationFromRpy).
inline Eigen::Vector2d rollPitchOf(const Mat3& R_ItoG) {
  const Vec3 u = R_ItoG.transpose() * Vec3::UnitZ();
  return {std::atan2(u.y(), u.z()), std::atan2(-u.x(), std::hypot(u.y(), u.z()))};
}

/// First-order tilt error caused by an accelerometer bias the alignment neglects: the alignment
/// sees up + b_a/g instead of up, so (for R = R̂ Exp(δθ)) δθ = ⌊û⌋ b_a / g.  Used to correlate the
/// initial orientation and accelerometer-bias covariance.
inline Mat3 tiltAccelBiasJacobian(const Vec3& up_I, double gravity) {
  return skew(up_I.normalized()) / gravity;
}

/// Statistics of the motion test over a window.
struct MotionStats {
  double gyro_std = 0.0;   ///< largest per-axis standard deviation of ω_m (rad/s)
  double accel_std = 0.0;  ///< largest per-axis standard deviation of a_m (m/s^2)
  double dvl_speed = 0.0;  ///< |mean DVL velocity| (m/s), 0 without DVL samples
  double dvl_accel = 0.0;  ///< |least-squares slope of the DVL velocity| (m/s^2), 0 below 3 samples
  double dvl_accel_noise = 0.0;  ///< 99% bound of that norm from DVL noise alone (m/s^2)
  int dvl_count = 0;
};

inline MotionStats motionStats(const ImuSample* imu, std::size_t n, const DvlSampleI* dvl, std::size_t nd,
                               double dvl_sigma = 0.05) {
  MotionStats s;
  if (n < 2) return s;
  Vec3 mw = Vec3::Zero(), ma = Vec3::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    mw += imu[i].w;
    ma += imu[i].a;
  }
  mw /= static_cast<double>(n);
  ma /= static_cast<double>(n);
  Vec3 vw = Vec3::Zero(), va = Vec3::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    vw += (imu[i].w - mw).cwiseAbs2();
    va += (imu[i].a - ma).cwiseAbs2();
  }
  s.gyro_std = std::sqrt(vw.maxCoeff() / static_cast<double>(n - 1));
  s.accel_std = std::sqrt(va.maxCoeff() / static_cast<double>(n - 1));
  if (nd > 0) {
    Vec3 mv = Vec3::Zero();
    for (std::size_t j = 0; j < nd; ++j) mv += dvl[j].v;
    mv /= static_cast<double>(nd);
    s.dvl_speed = mv.norm();
    s.dvl_count = static_cast<int>(nd);
    // A vehicle slowing down through rest has a small mean velocity but an acceleration that would
    // tilt a static alignment by |a|/g: the velocity's slope catches it (frame-independent norm).
    if (nd >= 3) {
      double mt = 0.0;
      for (std::size_t j = 0; j < nd; ++j) mt += dvl[j].t;
      mt /= static_cast<double>(nd);
      double stt = 0.0;
      Vec3 stv = Vec3::Zero();
      for (std::size_t j = 0; j < nd; ++j) {
        stt += (dvl[j].t - mt) * (dvl[j].t - mt);
        stv += (dvl[j].t - mt) * (dvl[j].v - mv);
      }
      if (stt > 1e-9) {
        s.dvl_accel = (stv / stt).norm();
        // Each slope has sigma σ_v / sqrt(Σ(t − t̄)²); the norm of three stays below 3.37 sigma
        // (chi with 3 dof, 99%).
        s.dvl_accel_noise = 3.37 * dvl_sigma / std::sqrt(stt);
      }
    }
  }
  return s;
}

struct StaticAlignment {
  Mat3 R_ItoG = Mat3::Identity();
  Vec3 bg = Vec3::Zero();
  Vec3 up_I = Vec3::UnitZ();
  double specific_force_norm = 0.0;  ///< |mean a_m|, compared with g as a sanity check
  Vec3 mean_w = Vec3::Zero();
};

/// Static alignment over imu[0, n).
inline StaticAlignment staticAlignment(const ImuSample* imu, std::size_t n) {
  StaticAlignment out;
  Vec3 mw = Vec3::Zero(), ma = Vec3::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    mw += imu[i].w;
    ma += imu[i].a;
  }
  mw /= static_cast<double>(std::max<std::size_t>(n, 1));
  ma /= static_cast<double>(std::max<std::size_t>(n, 1));
  out.bg = mw;
  out.mean_w = mw;
  out.specific_force_norm = ma.norm();
  out.up_I = ma.normalized();
  out.R_ItoG = attitudeFromUp(out.up_I);
  return out;
}

struct DvlAidedOptions {
  Mat3 R_DtoI = Mat3::Identity();
  Vec3 p_ID = Vec3::Zero();
  Vec3 dvl_sigma = Vec3::Constant(0.05);  ///< per DVL axis, m/s
  Vec3 bg_prior = Vec3::Zero();           ///< prior mean of b_g (the mean rate over the window)
  double bg_prior_sigma = 1e-2;           ///< rad/s: weak, the mean rate includes any net rotation
  /// When the weak-prior solution agrees with the mean rate (Mahalanobis² below hold_chi2) the
  /// vehicle held its attitude on average and the fit is redone with this tight prior, which pins
  /// the component about the vertical that the gravity direction cannot see.  0 disables it.
  double bg_hold_sigma = 1e-4;            ///< rad/s
  double hold_chi2 = 11.34;               ///< chi-square 99% with 3 dof
  /// The rate the tight prior is centred on (the window's mean rate); NaN: bg_prior.  With the
  /// weak prior centred at zero (the turn-on bias), the test above only passes when the mean rate
  /// could be the bias: a turning vehicle's could not.
  Vec3 hold_rate = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
  /// For a window in which the heading cannot be seen (a static window): the bias component along
  /// up_hint (the vertical in the IMU frame) keeps the mean rate with this sigma.  0: not used.
  double bg_prior_sigma_vertical = 0.0;   ///< rad/s
  Vec3 up_hint = Vec3::Zero();
  int iterations = 5;                     ///< Gauss-Newton iterations on b_g
};

struct DvlAidedAlignment {
  bool ok = false;
  Mat3 R_ItoG_end = Mat3::Identity();  ///< at the last IMU sample, yaw 0
  Vec3 up_end = Vec3::UnitZ();         ///< R_ItoGᵀ e_z at the last sample
  Vec3 bg = Vec3::Zero();
  Vec3 v_I_end = Vec3::Zero();  ///< IMU velocity in the IMU frame at the last sample
  Vec3 g0 = Vec3::Zero();       ///< gravity in I0 (unconstrained estimate; |g0| ≈ g is a check)
  double chi2_per_dof = 0.0;    ///< normalized residual of (A)
  int dvl_used = 0;
  bool attitude_held = false;   ///< the tight bias prior was used (see DvlAidedOptions)
  Mat3 bg_cov = Mat3::Zero();   ///< posterior covariance of b_g
};

/// Solves (A) over the IMU samples imu[0, n) and the DVL samples inside their time span.
/// Its work arrays are reused between calls (no allocation once they have grown).
class DvlAidedSolver {
 public:
  DvlAidedAlignment solve(const ImuSample* imu, std::size_t n, const DvlSampleI* dvl, std::size_t nd,
                          const DvlAidedOptions& opt) {
    DvlAidedAlignment weak = solveWithPrior(imu, n, dvl, nd, opt, opt.bg_prior_sigma);
    if (!weak.ok || !(opt.bg_hold_sigma > 0.0)) return weak;
    const Vec3 rate = opt.hold_rate.allFinite() ? opt.hold_rate : opt.bg_prior;
    const Vec3 d = weak.bg - rate;
    const Mat3 C = weak.bg_cov + Mat3::Identity() * opt.bg_hold_sigma * opt.bg_hold_sigma;
    if (d.dot(C.ldlt().solve(d)) > opt.hold_chi2) return weak;
    DvlAidedOptions held_opt = opt;
    held_opt.bg_prior = rate;
    DvlAidedAlignment held = solveWithPrior(imu, n, dvl, nd, held_opt, opt.bg_hold_sigma);
    if (!held.ok) return solveWithPrior(imu, n, dvl, nd, opt, opt.bg_prior_sigma);  // (keeps its heights)
    held.attitude_held = true;
    return held;
  }

 private:
  DvlAidedAlignment solveWithPrior(const ImuSample* imu, std::size_t n, const DvlSampleI* dvl, std::size_t nd,
                                   const DvlAidedOptions& opt, double prior_sigma) {
    DvlAidedAlignment out;
    if (n < 3) return out;
    const double t0 = imu[0].t, tN = imu[n - 1].t;
    Vec3 b = opt.bg_prior;
    Eigen::Matrix<double, 9, 1> x = Eigen::Matrix<double, 9, 1>::Zero();
    Eigen::Matrix<double, 9, 9> AtA;
    for (int it = 0; it < std::max(1, opt.iterations); ++it) {
      preintegrate(imu, n, b);
      AtA.setZero();
      Eigen::Matrix<double, 9, 1> Atb = Eigen::Matrix<double, 9, 1>::Zero();
      const int used = forEachRow(imu, n, dvl, nd, b, opt, [&](double tau, const Row& row, const Mat3& W) {
        Eigen::Matrix<double, 3, 9> A;
        A << Mat3::Identity(), (tau - t0) * Mat3::Identity(), -row.Y;
        const Eigen::Matrix<double, 3, 9> WA = W * A;
        const Vec3 Wy = W * row.y;
        AtA += WA.transpose() * WA;
        Atb += WA.transpose() * Wy;
      });
      if (used < 4) return out;  // 12 equations for 9 unknowns at least
      // Prior on the total bias b + δb ≈ bg_prior; optionally tighter about the vertical.
      const Mat3 Wp = priorInformation(opt, prior_sigma);
      AtA.block<3, 3>(6, 6) += Wp;
      Atb.segment<3>(6) += Wp * (opt.bg_prior - b);
      x = AtA.ldlt().solve(Atb);
      if (!x.allFinite()) return out;
      b += x.segment<3>(6);
      if (x.segment<3>(6).norm() < 1e-10) break;
    }
    // Final pass at the converged bias for the residual and the end-of-window quantities.
    preintegrate(imu, n, b);
    const Vec3 v0 = x.head<3>(), g0 = x.segment<3>(3);
    double chi2 = 0.0;
    const int used = forEachRow(imu, n, dvl, nd, b, opt, [&](double tau, const Row& row, const Mat3& W) {
      chi2 += (W * (row.y - v0 - (tau - t0) * g0)).squaredNorm();
    });
    out.chi2_per_dof = used > 3 ? chi2 / (3.0 * used - 9.0) : 0.0;
    out.dvl_used = used;
    out.g0 = g0;
    out.bg = b;
    out.bg_cov = AtA.inverse().block<3, 3>(6, 6);
    // End of the window: up in I_end is ΔR_endᵀ (−ĝ_0) because g = −|g| e_z in G.
    const Mat3& dR = dR_[n - 1];
    out.up_end = dR.transpose() * (-g0.normalized());
    out.R_ItoG_end = attitudeFromUp(out.up_end);
    out.v_I_end = dR.transpose() * (v0 + (tN - t0) * g0 + S_[n - 1]);
    out.ok = g0.allFinite() && out.v_I_end.allFinite();
    // Height of the IMU over the window (G's vertical is −ĝ_0 in I0): the vertical component of
    // u(t) = v_0 + (t − t_0) g_0 + S(t), integrated by the trapezoid rule.  It carries the pressure
    // reference from the samples' times to the end of the window.
    const Vec3 up0 = -g0.normalized();
    ht_.resize(n);
    hz_.resize(n);
    ht_[0] = t0;
    hz_[0] = 0.0;
    double vz_prev = up0.dot(v0 + S_[0]);
    for (std::size_t k = 1; k < n; ++k) {
      const double vz = up0.dot(v0 + (imu[k].t - t0) * g0 + S_[k]);
      ht_[k] = imu[k].t;
      hz_[k] = hz_[k - 1] + 0.5 * (vz_prev + vz) * (imu[k].t - imu[k - 1].t);
      vz_prev = vz;
    }
    return out;
  }


 public:
  /// Height of the IMU at time t relative to the end of the last solved window (interpolated; held
  /// constant outside the window).
  double heightRelativeToEnd(double t) const {
    if (ht_.empty()) return 0.0;
    const auto it = std::upper_bound(ht_.begin(), ht_.end(), t);
    double z;
    if (it == ht_.begin()) {
      z = hz_.front();
    } else if (it == ht_.end()) {
      z = hz_.back();
    } else {
      const std::size_t k = static_cast<std::size_t>(it - ht_.begin());
      const double s = (t - ht_[k - 1]) / (ht_[k] - ht_[k - 1]);
      z = (1.0 - s) * hz_[k - 1] + s * hz_[k];
    }
    return z - hz_.back();
  }

 private:

  /// Information matrix of the bias prior: 1/σ² isotropically, or with the component along
  /// opt.up_hint held by bg_prior_sigma_vertical (when positive and smaller).
  static Mat3 priorInformation(const DvlAidedOptions& opt, double sigma) {
    Mat3 W = Mat3::Identity() / (sigma * sigma);
    if (opt.bg_prior_sigma_vertical > 0.0 && opt.bg_prior_sigma_vertical < sigma && opt.up_hint.norm() > 0.5) {
      const Vec3 u = opt.up_hint.normalized();
      W += (1.0 / (opt.bg_prior_sigma_vertical * opt.bg_prior_sigma_vertical) - 1.0 / (sigma * sigma)) * u * u.transpose();
    }
    return W;
  }

  struct Row {
    Vec3 y;  ///< left side of (A) at the current bias
    Mat3 Y;  ///< ∂y/∂b_g
    Mat3 M;  ///< ΔR R_DtoI (rotation of the DVL noise into I0)
  };

  /// ΔR_k = R_0ᵀ R(t_k), S_k = ∫ ΔR f dt (trapezoid), J_k = ∂ΔR_k/∂b_g (right perturbation) and
  /// dS_k = ∂S_k/∂b_g at the IMU sample times.
  void preintegrate(const ImuSample* imu, std::size_t n, const Vec3& b) {
    dR_.resize(n);
    S_.resize(n);
    J_.resize(n);
    dS_.resize(n);
    dR_[0].setIdentity();
    S_[0].setZero();
    J_[0].setZero();
    dS_[0].setZero();
    for (std::size_t k = 0; k + 1 < n; ++k) {
      const double dt = imu[k + 1].t - imu[k].t;
      const Vec3 w = 0.5 * (imu[k].w + imu[k + 1].w) - b;
      const Mat3 E = expSO3(w * dt);
      dR_[k + 1] = dR_[k] * E;
      J_[k + 1] = E.transpose() * J_[k] - rightJacobianSO3(w * dt) * dt;
      S_[k + 1] = S_[k] + 0.5 * dt * (dR_[k] * imu[k].a + dR_[k + 1] * imu[k + 1].a);
      dS_[k + 1] = dS_[k] - 0.5 * dt * (dR_[k] * skew(imu[k].a) * J_[k] + dR_[k + 1] * skew(imu[k + 1].a) * J_[k + 1]);
    }
  }

  /// The row of (A) for a DVL sample at IMU time tau (interpolated inside its IMU interval).
  /// Calls f(tau, row, W) for each DVL sample inside the IMU span that gives a row of (A) at the
  /// bias b, with W the whitening of its noise (the DVL noise rotated into I0 has covariance
  /// M Σ Mᵀ, M = ΔR R_DtoI); returns how many it called f for.
  template <class F>
  int forEachRow(const ImuSample* imu, std::size_t n, const DvlSampleI* dvl, std::size_t nd, const Vec3& b,
                 const DvlAidedOptions& opt, F&& f) {
    const double t0 = imu[0].t, tN = imu[n - 1].t;
    int used = 0;
    for (std::size_t j = 0; j < nd; ++j) {
      const double tau = dvl[j].t;
      if (tau < t0 || tau > tN) continue;
      Row row;
      if (!rowAt(imu, n, tau, dvl[j].v, b, opt, row)) continue;
      const Mat3 W = row.M * opt.dvl_sigma.cwiseInverse().asDiagonal() * row.M.transpose();
      f(tau, row, W);
      ++used;
    }
    return used;
  }

  bool rowAt(const ImuSample* imu, std::size_t n, double tau, const Vec3& v_D, const Vec3& b,
             const DvlAidedOptions& opt, Row& row) const {
    const auto it = std::upper_bound(imu, imu + n, tau, [](double t, const ImuSample& s) { return t < s.t; });
    std::size_t k = static_cast<std::size_t>(it - imu);
    k = k == 0 ? 0 : k - 1;
    if (k + 1 >= n) k = n - 2;
    const double dt = imu[k + 1].t - imu[k].t;
    if (!(dt > 0.0)) return false;
    const double s = std::clamp((tau - imu[k].t) / dt, 0.0, 1.0);
    const double h = s * dt;
    const Vec3 w_mid = 0.5 * (imu[k].w + imu[k + 1].w) - b;
    const Mat3 E = expSO3(w_mid * h);
    const Mat3 dR = dR_[k] * E;
    const Mat3 J = E.transpose() * J_[k] - rightJacobianSO3(w_mid * h) * h;
    const Vec3 f = (1.0 - s) * imu[k].a + s * imu[k + 1].a;
    const Vec3 S = S_[k] + 0.5 * h * (dR_[k] * imu[k].a + dR * f);
    const Mat3 dS = dS_[k] - 0.5 * h * (dR_[k] * skew(imu[k].a) * J_[k] + dR * skew(f) * J);
    const Vec3 w = (1.0 - s) * imu[k].w + s * imu[k + 1].w - b;
    // Eq. 5 inverted: v_I = R_DtoI v_D − ω × p_ID; ∂v_I/∂b_g = −⌊p_ID⌋.
    const Vec3 v_I = opt.R_DtoI * v_D - w.cross(opt.p_ID);
    row.y = dR * v_I - S;
    // y(b + δb) = ΔR Exp(J δb) v_I(b + δb) − S − dS δb ≈ y − ΔR (⌊v_I⌋ J + ⌊p_ID⌋) δb − dS δb.
    row.Y = -dR * (skew(v_I) * J + skew(opt.p_ID)) - dS;
    row.M = dR * opt.R_DtoI;
    return true;
  }

  std::vector<Mat3> dR_, J_, dS_;
  std::vector<Vec3> S_;
  std::vector<double> ht_, hz_;
};

/// Result of the DVL-IMU time-offset search (searchTimeOffset).
struct TimeOffsetSearch {
  bool ok = false;
  double t_d = 0.0;            ///< best offset, t_IMU = t_DVL + t_d (s)
  double sigma = 0.0;          ///< its 1-sigma uncertainty from the chi-square curvature (s)
  double chi2_per_dof = 0.0;   ///< fit at t_d
  double chi2_per_dof_at_center = 0.0;  ///< fit at the centre of the span (the configured offset)
  int candidates = 0;          ///< offsets tried
  int dvl_used = 0;            ///< DVL samples every candidate used
  bool at_edge = false;        ///< the minimum lies at the span's edge: the offset may be outside it
};

/// The DVL clock offset that makes the DVL-aided fit (A) hold best.  A DVL whose stamps lag the IMU
/// (a 1 Hz DVL reports the velocity averaged over its last ping, stamped at the end of processing)
/// shifts every row of (A) in time; with the vehicle turning or accelerating the residual grows
/// with the shift, so the chi-square of (A) as a function of t_d has its minimum at the true offset
/// (the same idea as the time-offset estimation of Li & Mourikis 2014, here as a search before
/// the filter starts).  Offsets t_d in [center − span, center + span] are tried on a grid of
/// `step`; the same DVL samples enter every candidate (those whose shifted time stays inside the
/// IMU window for the whole span), so that the chi-squares compare.  A parabola through the best
/// grid point and its neighbours refines the minimum; its curvature gives the uncertainty
/// (Δχ² = 1), inflated by the fit's chi-square per degree of freedom when that exceeds 1.
inline TimeOffsetSearch searchTimeOffset(DvlAidedSolver& solver, const ImuSample* imu, std::size_t n,
                                         const DvlSampleI* dvl_raw, std::size_t nd, const DvlAidedOptions& opt,
                                         double center, double span, double step, std::vector<DvlSampleI>& scratch) {
  TimeOffsetSearch out;
  if (n < 3 || !(step > 0.0) || !(span >= 0.0)) return out;
  const double t0 = imu[0].t, tN = imu[n - 1].t;
  std::vector<DvlSampleI> raw;
  for (std::size_t j = 0; j < nd; ++j)
    if (dvl_raw[j].t + center - span >= t0 && dvl_raw[j].t + center + span <= tN) raw.push_back(dvl_raw[j]);
  if (raw.size() < 4) return out;
  const int half = static_cast<int>(std::ceil(span / step - 1e-9));
  std::vector<double> tds, chi2;
  auto chi2At = [&](double td, DvlAidedAlignment* keep) {
    scratch.resize(raw.size());
    for (std::size_t j = 0; j < raw.size(); ++j) scratch[j] = {raw[j].t + td, raw[j].v};
    const DvlAidedAlignment a = solver.solve(imu, n, scratch.data(), scratch.size(), opt);
    if (keep) *keep = a;
    if (!a.ok || a.dvl_used < 4) return std::numeric_limits<double>::infinity();
    return a.chi2_per_dof * (3.0 * a.dvl_used - 9.0);
  };
  for (int k = -half; k <= half; ++k) {
    const double td = center + std::clamp(k * step, -span, span);
    tds.push_back(td);
    chi2.push_back(chi2At(td, nullptr));
  }
  out.candidates = static_cast<int>(tds.size());
  const std::size_t best = static_cast<std::size_t>(std::min_element(chi2.begin(), chi2.end()) - chi2.begin());
  if (!std::isfinite(chi2[best])) return out;
  out.at_edge = best == 0 || best + 1 == tds.size();
  double td = tds[best];
  double curvature = 0.0;  // d²χ²/dt_d²
  if (!out.at_edge && std::isfinite(chi2[best - 1]) && std::isfinite(chi2[best + 1])) {
    const double cm = chi2[best - 1], c0 = chi2[best], cp = chi2[best + 1];
    const double h = tds[best + 1] - tds[best];
    const double den = cm - 2.0 * c0 + cp;
    if (den > 0.0) {
      td = tds[best] - 0.5 * h * (cp - cm) / den;
      curvature = den / (h * h);
    }
  }
  DvlAidedAlignment a;
  const double c = chi2At(td, &a);
  DvlAidedAlignment a_center;
  const double c_center = chi2At(center, &a_center);
  if (!std::isfinite(c)) return out;
  const int dof = 3 * a.dvl_used - 9;
  out.ok = true;
  out.t_d = td;
  out.chi2_per_dof = c / std::max(dof, 1);
  out.chi2_per_dof_at_center = std::isfinite(c_center) ? c_center / std::max(dof, 1) : c_center;
  out.dvl_used = a.dvl_used;
  // Δχ² = 1 for one sigma; a flat curve (no turn, no acceleration) leaves the offset unseen: the
  // span's half-width is then the honest uncertainty.
  const double s = curvature > 0.0 ? std::sqrt(2.0 / curvature) : span;
  out.sigma = std::min(span, s * std::sqrt(std::max(1.0, out.chi2_per_dof)));
  return out;
}

/// White-noise level of an IMU window from its first differences: for a smooth motion sampled
/// fast, x_{k+1} − x_k is the difference of two noise samples, so std(Δx)/√2 is the per-sample
/// noise σ_d, and σ_d / √rate the density the filter uses.  Vibration (rotors, thrusters, sea
/// state) shows here as it does in the filter's innovations: it is noise to a model that does not
/// describe it (the real EuRoC rig: 12-15x its data sheet).  A pure tone counts too, which makes
/// the filter conservative where such a tone integrates to little.  Returns the largest axis.
struct ImuScatter {
  double gyro_density = 0.0;   ///< rad/s/sqrt(Hz)
  double accel_density = 0.0;  ///< m/s^2/sqrt(Hz)
  double span = 0.0;           ///< s
  std::size_t samples = 0;
};

inline ImuScatter imuScatter(const ImuSample* imu, std::size_t n) {
  ImuScatter out;
  if (n < 10) return out;
  Vec3 sw = Vec3::Zero(), sa = Vec3::Zero(), mw = Vec3::Zero(), ma = Vec3::Zero();
  for (std::size_t k = 1; k < n; ++k) {
    mw += imu[k].w - imu[k - 1].w;
    ma += imu[k].a - imu[k - 1].a;
  }
  const double m = static_cast<double>(n - 1);
  mw /= m;
  ma /= m;
  for (std::size_t k = 1; k < n; ++k) {
    sw += (imu[k].w - imu[k - 1].w - mw).cwiseAbs2();
    sa += (imu[k].a - imu[k - 1].a - ma).cwiseAbs2();
  }
  out.span = imu[n - 1].t - imu[0].t;
  const double rate = m / std::max(out.span, 1e-9);
  out.gyro_density = std::sqrt(sw.maxCoeff() / (m - 1.0) / 2.0) / std::sqrt(rate);
  out.accel_density = std::sqrt(sa.maxCoeff() / (m - 1.0) / 2.0) / std::sqrt(rate);
  out.samples = n;
  return out;
}

/// Static alignment that tolerates the small rotations of a hovering vehicle.  The plain mean
/// rate (staticAlignment) takes any net rotation during the window for gyro bias, and the mean
/// specific force averages the tilt over the window.  Here the equations (A) are solved with the
/// velocity known to be constant (zero-velocity pseudo-observations v_I = 0 every `stride` IMU
/// samples; v_0 absorbs a steady drift, see (A) with u constant): the gyro carries the tilt through
/// the window and the horizontal bias components follow from the tilt change the accelerometer
/// sees.  The component about the vertical keeps the mean rate (bg_prior).
inline DvlAidedAlignment gyroCompensatedStaticAlignment(DvlAidedSolver& solver, const ImuSample* imu, std::size_t n,
                                                        double sigma_v, DvlAidedOptions opt,
                                                        std::vector<DvlSampleI>& scratch, std::size_t stride = 5) {
  scratch.clear();
  for (std::size_t i = 0; i < n; i += std::max<std::size_t>(stride, 1)) scratch.push_back({imu[i].t, Vec3::Zero()});
  opt.R_DtoI.setIdentity();
  opt.p_ID.setZero();
  opt.dvl_sigma = Vec3::Constant(sigma_v);
  return solver.solve(imu, n, scratch.data(), scratch.size(), opt);
}

/// Pressure at time t from the samples: their mean for a still vehicle, else a straight-line fit
/// (when there are enough samples) so that a vertical motion during the window does not bias the
/// reference.
inline double pressureAt(const PressureSampleI* p, std::size_t n, double t, bool fit_line = true) {
  if (n == 0) return std::nan("");
  double mt = 0.0, mp = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    mt += p[i].t;
    mp += p[i].pa;
  }
  mt /= static_cast<double>(n);
  mp /= static_cast<double>(n);
  double stt = 0.0, stp = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    stt += (p[i].t - mt) * (p[i].t - mt);
    stp += (p[i].t - mt) * (p[i].pa - mp);
  }
  if (!fit_line || n < 3 || stt < 1e-6) return mp;
  return mp + (stp / stt) * (t - mt);
}

}  // namespace dvio::init
