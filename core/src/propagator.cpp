#include "dvio/runtime/propagator.hpp"

#include <algorithm>
#include <cmath>

namespace dvio {

namespace {

struct Deriv {
  Eigen::Vector4d dq;  // quaternion derivative (w, x, y, z)
  Vec3 dp, dv;
};

// q̇ = ½ q ⊗ [0, ω] (Hamilton, body rate), ṗ = v, v̇ = R(q) a + g.
inline Deriv dynamics(const Eigen::Vector4d& qwxyz, const Vec3& v, const Vec3& w, const Vec3& a, const Vec3& g) {
  const Quat q(qwxyz[0], qwxyz[1], qwxyz[2], qwxyz[3]);
  const Quat qn = q.normalized();
  Deriv d;
  const Quat omega(0.0, w.x(), w.y(), w.z());
  const Quat qd = q * omega;
  d.dq << 0.5 * qd.w(), 0.5 * qd.x(), 0.5 * qd.y(), 0.5 * qd.z();
  d.dp = v;
  d.dv = qn * a + g;
  return d;
}

}  // namespace

ImuNavState ImuPropagator::step(const ImuNavState& x, const Vec3& w0_raw, const Vec3& a0_raw, const Vec3& w1_raw,
                                const Vec3& a1_raw, double dt, Mat15* Phi, Mat15* Qd, const ImuNoise& noise) const {
  const Vec3 w0 = w0_raw - x.bg, w1 = w1_raw - x.bg;
  const Vec3 a0 = a0_raw - x.ba, a1 = a1_raw - x.ba;
  const Vec3 wm = 0.5 * (w0 + w1), am = 0.5 * (a0 + a1);

  // RK4 on (q, p, v) with readings varying linearly over the step.
  const Eigen::Vector4d q0(x.q.w(), x.q.x(), x.q.y(), x.q.z());
  const Deriv k1 = dynamics(q0, x.v, w0, a0, g_);
  const Deriv k2 = dynamics(q0 + 0.5 * dt * k1.dq, x.v + 0.5 * dt * k1.dv, wm, am, g_);
  const Deriv k3 = dynamics(q0 + 0.5 * dt * k2.dq, x.v + 0.5 * dt * k2.dv, wm, am, g_);
  const Deriv k4 = dynamics(q0 + dt * k3.dq, x.v + dt * k3.dv, w1, a1, g_);
  const Eigen::Vector4d q1 = q0 + dt / 6.0 * (k1.dq + 2.0 * k2.dq + 2.0 * k3.dq + k4.dq);

  ImuNavState y = x;
  y.q = Quat(q1[0], q1[1], q1[2], q1[3]).normalized();
  y.p = x.p + dt / 6.0 * (k1.dp + 2.0 * k2.dp + 2.0 * k3.dp + k4.dp);
  y.v = x.v + dt / 6.0 * (k1.dv + 2.0 * k2.dv + 2.0 * k3.dv + k4.dv);

  if (Phi || Qd) {
    // Error dynamics for R = R̂ Exp(δθ) (docs/conventions.md), with ω, a held at their mid-step
    // values and R at mid-step:
    //   δθ̇ = -⌊ω⌋δθ - δbg - n_g,  δṗ = δv,  δv̇ = -R⌊a⌋δθ - R δba - R n_a,  δḃ = n_w.
    // The blocks below are the closed-form integrals of that system over dt.
    const Mat3 R = (x.q * expQuat(0.5 * dt * wm)).toRotationMatrix();
    const Mat3 W = skew(wm);
    const Mat3 A = R * skew(am);
    const Mat3 I = Mat3::Identity();
    const double dt2 = dt * dt, dt3 = dt2 * dt;
    const Mat3 Jr = rightJacobianSO3(wm * dt);
    const Mat3 S1 = dt * Jr;                   // ∫0^dt Exp(-ω s) ds
    const Mat3 S2 = 0.5 * dt2 * I - W * dt3 / 6.0;  // ∫0^dt S1(s) ds (to 2nd order)

    Mat15 F = Mat15::Identity();
    F.block<3, 3>(0, 0) = expSO3(-wm * dt);
    F.block<3, 3>(0, 9) = -S1;
    F.block<3, 3>(3, 0) = -A * S2;
    F.block<3, 3>(3, 6) = dt * I;
    F.block<3, 3>(3, 9) = A * dt3 / 6.0;
    F.block<3, 3>(3, 12) = -0.5 * dt2 * R;
    F.block<3, 3>(6, 0) = -A * S1;
    F.block<3, 3>(6, 9) = A * S2;
    F.block<3, 3>(6, 12) = -dt * R;
    if (Phi) *Phi = F;

    if (Qd) {
      // Qd ≈ ½ (Φ G Qc Gᵀ Φᵀ + G Qc Gᵀ) dt (trapezoid), G Qc Gᵀ block-diagonal since R Rᵀ = I.
      const double sg2 = noise.gyro_noise * noise.gyro_noise, sa2 = noise.accel_noise * noise.accel_noise;
      const double sbg2 = noise.gyro_walk * noise.gyro_walk, sba2 = noise.accel_walk * noise.accel_walk;
      Mat15 GQG = Mat15::Zero();
      GQG.block<3, 3>(0, 0) = sg2 * I;
      GQG.block<3, 3>(6, 6) = sa2 * I;
      GQG.block<3, 3>(9, 9) = sbg2 * I;
      GQG.block<3, 3>(12, 12) = sba2 * I;
      *Qd = 0.5 * dt * (F * GQG * F.transpose() + GQG);
    }
  }
  return y;
}

ImuSample ImuPropagator::interpolate(const std::vector<ImuSample>& imu, double t, size_t& cursor) {
  if (imu.empty()) return ImuSample{t, Vec3::Zero(), Vec3::Zero()};
  if (t <= imu.front().t) {
    ImuSample s = imu.front();
    s.t = t;
    return s;
  }
  if (t >= imu.back().t) {
    ImuSample s = imu.back();
    s.t = t;
    return s;
  }
  // Move the cursor so that imu[cursor-1].t <= t < imu[cursor].t.
  if (cursor >= imu.size() || cursor == 0 || imu[cursor - 1].t > t) {
    cursor = static_cast<size_t>(std::upper_bound(imu.begin(), imu.end(), t,
                                                  [](double v, const ImuSample& s) { return v < s.t; }) -
                                 imu.begin());
  }
  while (cursor < imu.size() && imu[cursor].t <= t) ++cursor;
  const ImuSample& a = imu[cursor - 1];
  const ImuSample& b = imu[cursor];
  const double l = (t - a.t) / (b.t - a.t);
  ImuSample s;
  s.t = t;
  s.w = (1.0 - l) * a.w + l * b.w;
  s.a = (1.0 - l) * a.a + l * b.a;
  return s;
}

ImuNoise ImuPropagator::gapNoise(double gap) const {
  const double tc = 2.0 * gap_.correlation_time;
  const double f = tc > 0.0 ? std::sqrt(std::min(1.0, std::max(0.0, gap) / tc)) : 1.0;
  ImuNoise n = noise_;
  n.gyro_noise = std::hypot(noise_.gyro_noise, f * gap_.gyro_density);
  n.accel_noise = std::hypot(noise_.accel_noise, f * gap_.accel_density);
  return n;
}

double ImuPropagator::nominalPeriod(const std::vector<ImuSample>& imu) {
  return GapRule::period(GapRule::firstSteps(imu, 50, [](const ImuSample& s) { return s.t; }));
}

void ImuPropagator::fejTransition(Mat15& Phi, const ImuNavState& x, const Mat3& R0, const Vec3& p0, const Vec3& v0,
                                  double T) const {
  // FEJ transition (Li & Mourikis 2013): the attitude columns from the estimates themselves,
  // with the first estimate (R0, p0, v0) at the start and the propagated one (R1, p1, v1) at the
  // end of the interval T.  With the error R = R̂ Exp(δθ) (body frame) these are
  //   Φ_θθ = R1ᵀ R0,  Φ_pθ = −⌊p1 − p0 − v0 T − ½ g T²⌋ R0,  Φ_vθ = −⌊v1 − v0 − g T⌋ R0,
  // which equal the IMU-reading form to first order, and map the unobservable directions
  // N(x) = [Rᵀ e_z; −⌊p⌋ e_z; −⌊v⌋ e_z; 0; 0] (global yaw) and [0; I; 0; 0; 0] (global
  // position) at (R0, p0, v0) exactly onto N at (R1, p1, v1): the product of the transitions
  // of consecutive intervals is then the transition over both, as for the true system.
  const Mat3 R1 = x.q.toRotationMatrix();
  Phi.block<3, 3>(0, 0) = R1.transpose() * R0;
  Phi.block<3, 3>(3, 0) = -skew(x.p - p0 - v0 * T - 0.5 * T * T * g_) * R0;
  Phi.block<3, 3>(6, 0) = -skew(x.v - v0 - g_ * T) * R0;
}

void ImuPropagator::propagateCovariance(State& state, const Mat15& Phi, const Mat15& Q) {
  // P ← [Φ P_II Φᵀ + Q, Φ P_IX; P_XI Φᵀ, P_XX]; the IMU block is always first (State).
  const KernelAccess key;
  Eigen::MatrixXd& P = state.mutableCovariance(key);
  const int n = static_cast<int>(P.rows());
  const Mat15 PII = P.topLeftCorner<15, 15>();
  P.topLeftCorner<15, 15>() = Phi * PII * Phi.transpose() + Q;
  if (n > 15) {
    P.topRightCorner(15, n - 15) = Phi * P.topRightCorner(15, n - 15);
    P.bottomLeftCorner(n - 15, 15) = P.topRightCorner(15, n - 15).transpose();
  }
  P.topLeftCorner<15, 15>() = 0.5 * (P.topLeftCorner<15, 15>() + P.topLeftCorner<15, 15>().transpose()).eval();
}

double ImuPropagator::propagate(State& state, const std::vector<ImuSample>& imu, double t, size_t& cursor,
                                Mat15* Phi_out) const {
  if (t <= state.time) return 0.0;
  const double t0 = state.time;
  // The first estimate at the start of the interval (equal to the current estimate without FEJ
  // or when no update came since the last propagation).
  const Mat3 R0_fej = state.imu.q->fejR();
  const Vec3 p0_fej = state.imu.p->fej(), v0_fej = state.imu.v->fej();
  ImuNavState x;
  x.q = state.imu.q->quat();
  x.p = state.imu.p->value();
  x.v = state.imu.v->value();
  x.bg = state.imu.bg->value();
  x.ba = state.imu.ba->value();

  Mat15 PhiTot = Mat15::Identity(), QTot = Mat15::Zero(), Phi, Qd;
  auto accumulate = [&] {
    PhiTot = Phi * PhiTot;
    QTot = Phi * QTot * Phi.transpose() + Qd;
  };
  const double gap_threshold = gap_.threshold();
  double in_gap = 0.0;
  size_t c = cursor;
  ImuSample s0 = interpolate(imu, state.time, c);
  // Step through every sample strictly inside (state.time, t), then to t itself.
  size_t k = c;
  while (true) {
    const bool last = (k >= imu.size() || imu[k].t >= t);
    ImuSample s1;
    if (last) {
      size_t c2 = k;
      s1 = interpolate(imu, t, c2);
    } else {
      s1 = imu[k];
    }
    const double dt = s1.t - s0.t;
    // [s0, s1] lies between the samples k-1 and k: inside a gap when they are too far apart.
    const bool gap = k >= 1 && k < imu.size() && GapRule::isGap(imu[k].t - imu[k - 1].t, gap_threshold);
    if (dt > 0.0 && gap) {
      // Sub-steps of at most the nominal period (bounded: at most 1e5 per call), readings
      // interpolated between s0 and s1, on the gap model's noise for this gap's length.
      const ImuNoise gap_noise = gapNoise(imu[k].t - imu[k - 1].t);
      const double n_real = std::min(1e5, std::ceil(dt / gap_.nominal_period));
      const int n = std::max(1, static_cast<int>(n_real));
      ImuSample a = s0;
      for (int i = 1; i <= n; ++i) {
        const double l = static_cast<double>(i) / n;
        ImuSample b;
        b.t = i == n ? s1.t : s0.t + l * dt;
        b.w = (1.0 - l) * s0.w + l * s1.w;
        b.a = (1.0 - l) * s0.a + l * s1.a;
        x = step(x, a.w, a.a, b.w, b.a, b.t - a.t, &Phi, &Qd, gap_noise);
        accumulate();
        a = b;
      }
      in_gap += dt;
    } else if (dt > 0.0) {
      x = step(x, s0.w, s0.a, s1.w, s1.a, dt, &Phi, &Qd);
      accumulate();
    }
    s0 = s1;
    if (last) break;
    ++k;
  }
  cursor = k;

  if (fej_) fejTransition(PhiTot, x, R0_fej, p0_fej, v0_fej, t - t0);
  if (Phi_out) *Phi_out = PhiTot;
  const KernelAccess key;
  state.imu.q->setQuat(key, x.q);
  state.imu.p->setValue(key, x.p);
  state.imu.v->setValue(key, x.v);
  propagateCovariance(state, PhiTot, QTot);
  state.time = t;
  return in_gap;
}

}  // namespace dvio
