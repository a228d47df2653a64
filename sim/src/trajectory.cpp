#include "dvio/sim/trajectory.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "dvio/error.hpp"

namespace dvio::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
// A rest-to-rest minimum-jerk move of length L at peak rate r takes 1.875 L / r
// (peak of d/du (10u^3 - 15u^4 + 6u^5) is 1.875 at u = 1/2).
constexpr double kMinJerkPeak = 1.875;

/// m(t) = e(t) A sin(ω t + φ) with its first two derivatives, e the fade-in envelope.
struct Faded {
  double f = 0.0, d1 = 0.0, d2 = 0.0;
};

Faded fadedSinusoid(const Sinusoid& s, double t, const Scalar3& e) {
  Faded out;
  if (s.amplitude == 0.0) return out;
  const double w = 2.0 * kPi / s.period;
  const double sn = std::sin(w * t + s.phase), cs = std::cos(w * t + s.phase);
  const double m = s.amplitude * sn, m1 = s.amplitude * w * cs, m2 = -s.amplitude * w * w * sn;
  out.f = e.f * m;
  out.d1 = e.d1 * m + e.f * m1;
  out.d2 = e.d2 * m + 2.0 * e.d1 * m1 + e.f * m2;
  return out;
}

}  // namespace

// ------------------------------------------------------------------ PlannedTrajectory

PlannedTrajectory::PlannedTrajectory(const PlanParams& p) : p_(p) {
  double heading = 0.0;  // planned yaw (rad): transects run along it
  double t = 0.0;
  auto push = [&](Maneuver::Kind k, double T) {
    segments_.push_back({k, t, t + T});
    t += T;
  };
  for (const Maneuver& m : p.plan) {
    switch (m.kind) {
      case Maneuver::Kind::Hover: {
        const double T = m.value;
        x_.appendConstant(T, x_.endValue());
        y_.appendConstant(T, y_.endValue());
        z_.appendConstant(T, z_.endValue());
        yaw_.appendConstant(T, yaw_.endValue());
        push(m.kind, T);
        break;
      }
      case Maneuver::Kind::Rise: {
        const double T = kMinJerkPeak * std::abs(m.value) / p.vertical_speed;
        x_.appendConstant(T, x_.endValue());
        y_.appendConstant(T, y_.endValue());
        z_.appendMinJerk(T, m.value);
        yaw_.appendConstant(T, yaw_.endValue());
        push(m.kind, T);
        break;
      }
      case Maneuver::Kind::Turn: {
        const double d = m.value * kDeg;
        const double T = kMinJerkPeak * std::abs(m.value) / p.turn_rate_deg;
        x_.appendConstant(T, x_.endValue());
        y_.appendConstant(T, y_.endValue());
        z_.appendConstant(T, z_.endValue());
        yaw_.appendMinJerk(T, d);
        heading += d;
        push(m.kind, T);
        break;
      }
      case Maneuver::Kind::Transect: {
        const double L = m.value, V = p.speed, Ta = p.accel_time;
        const double c = std::cos(heading), s = std::sin(heading);
        double T = 0.0;
        if (L >= V * Ta) {
          // Accelerate (covers V Ta / 2), cruise, decelerate (V Ta / 2): every join C3.
          const double Tc = (L - V * Ta) / V;
          x_.appendRateRamp(Ta, 0.0, V * c);
          y_.appendRateRamp(Ta, 0.0, V * s);
          if (Tc > 0.0) {
            x_.appendConstantRate(Tc, V * c);
            y_.appendConstantRate(Tc, V * s);
          }
          x_.appendRateRamp(Ta, V * c, 0.0);
          y_.appendRateRamp(Ta, V * s, 0.0);
          T = 2.0 * Ta + std::max(Tc, 0.0);
        } else {
          // Too short to reach cruise speed: one minimum-jerk move peaking at V.
          T = kMinJerkPeak * L / V;
          x_.appendMinJerk(T, L * c);
          y_.appendMinJerk(T, L * s);
        }
        z_.appendConstant(T, z_.endValue());
        yaw_.appendConstant(T, yaw_.endValue());
        push(m.kind, T);
        break;
      }
    }
  }
  end_ = t;
}

KinematicState PlannedTrajectory::state(double t) const {
  // Fade-in envelope e(t): 0 until rest_at_start, then 0 -> 1 min-jerk over motion_fade_in, so
  // the start is exactly at rest (a static initialization's window sees the gyro bias alone).
  Scalar3 e;
  const double tf = t - p_.rest_at_start;
  if (tf <= 0.0) {
    // at rest: e = 0
  } else if (p_.motion_fade_in <= 0.0 || tf >= p_.motion_fade_in) {
    e.f = 1.0;
  } else {
    const double T = p_.motion_fade_in, u = tf / T;
    e.f = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
    e.d1 = 30.0 * u * u * (1.0 - u) * (1.0 - u) / T;
    e.d2 = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (T * T);
  }
  const Scalar3 X = x_.eval(t), Y = y_.eval(t), Z = z_.eval(t), PSI = yaw_.eval(t);
  const Faded sw = fadedSinusoid(p_.sway, t, e), hv = fadedSinusoid(p_.heave, t, e);
  const Faded ro = fadedSinusoid(p_.roll, t, e), pi = fadedSinusoid(p_.pitch, t, e),
              yw = fadedSinusoid(p_.yaw, t, e);

  KinematicState s;
  s.t = t;
  // Sway is across the transects (G y), heave vertical.
  s.p = Vec3(X.f, Y.f + sw.f, Z.f + hv.f);
  s.v = Vec3(X.d1, Y.d1 + sw.d1, Z.d1 + hv.d1);
  s.a = Vec3(X.d2, Y.d2 + sw.d2, Z.d2 + hv.d2);

  const double phi = ro.f, th = pi.f, psi = PSI.f + yw.f;
  const double dphi = ro.d1, dth = pi.d1, dpsi = PSI.d1 + yw.d1;
  s.q = Quat(rotationFromRpy(phi, th, psi));
  // Body rate of R = Rz(ψ) Ry(θ) Rx(φ): ω = e_x φ' + Rx^T e_y θ' + (Ry Rx)^T e_z ψ', i.e.
  //   ω_x = φ' - ψ' sin θ,  ω_y = θ' cos φ + ψ' sin φ cos θ,  ω_z = -θ' sin φ + ψ' cos φ cos θ.
  const double sphi = std::sin(phi), cphi = std::cos(phi), sth = std::sin(th), cth = std::cos(th);
  s.w = Vec3(dphi - dpsi * sth, dth * cphi + dpsi * sphi * cth, -dth * sphi + dpsi * cphi * cth);
  return s;
}

// ------------------------------------------------------------------ PoseFileTrajectory

PoseFileTrajectory::PoseFileTrajectory(const std::vector<StampedPose>& poses, double dt, const std::string& source) {
  if (!(dt > 0.0)) throw InputError(fmt::format("{}: the spline knot spacing must be positive.", source));
  if (poses.size() < 2 || poses.back().t - poses.front().t < 2.0 * dt)
    throw InputError(fmt::format("{}: the pose file must span at least {} s (two knot spacings); it has {} poses.",
                                 source, 2.0 * dt, poses.size()));
  t_shift_ = poses.front().t;
  const double span = poses.back().t - t_shift_;
  const size_t K = static_cast<size_t>(std::floor(span / dt + 1e-9));

  // Resample onto the uniform knot grid τ_k = k dt (linear in position, slerp in rotation).
  std::vector<StampedPose> grid(K + 1);
  size_t j = 0;
  for (size_t k = 0; k <= K; ++k) {
    const double tau = static_cast<double>(k) * dt + t_shift_;
    while (j + 2 < poses.size() && poses[j + 1].t <= tau) ++j;
    const StampedPose& a = poses[j];
    const StampedPose& b = poses[std::min(j + 1, poses.size() - 1)];
    const double w = b.t > a.t ? std::clamp((tau - a.t) / (b.t - a.t), 0.0, 1.0) : 0.0;
    grid[k].p = (1.0 - w) * a.p + w * b.p;
    grid[k].q = a.q.slerp(w, b.q).normalized();
  }

  // One extrapolated control pose at each end so the curve covers [0, K dt].
  auto extrapolate = [](const StampedPose& edge, const StampedPose& inner) {
    StampedPose e;
    e.p = 2.0 * edge.p - inner.p;
    e.q = (edge.q * expQuat(-logQuat(edge.q.conjugate() * inner.q))).normalized();
    return e;
  };
  std::vector<StampedPose> ctrl;
  ctrl.reserve(K + 3);
  ctrl.push_back(extrapolate(grid.front(), grid[1]));
  ctrl.insert(ctrl.end(), grid.begin(), grid.end());
  ctrl.push_back(extrapolate(grid.back(), grid[K - 1]));

  // Move the control poses rigidly so that the curve itself starts at the origin with yaw 0
  // (G: origin at the IMU start, x along the initial heading).  A rigid motion of the control
  // poses moves the cumulative B-spline by the same motion.
  const KinematicState s0 = Se3BSpline(-dt, dt, ctrl).eval(0.0);
  const Mat3 Rc = Eigen::AngleAxisd(-yawOf(s0.q.toRotationMatrix()), Vec3::UnitZ()).toRotationMatrix();
  const Quat qc(Rc);
  for (auto& c : ctrl) {
    c.p = Rc * (c.p - s0.p);
    c.q = (qc * c.q).normalized();
  }
  spline_ = std::make_unique<Se3BSpline>(-dt, dt, std::move(ctrl));
  end_ = static_cast<double>(K) * dt;

  double zsum = 0.0;
  for (size_t k = 0; k <= K; ++k) zsum += spline_->eval(static_cast<double>(k) * dt).p.z();
  mean_z_ = zsum / static_cast<double>(K + 1);
}

KinematicState PoseFileTrajectory::state(double t) const { return spline_->eval(t); }

}  // namespace dvio::sim
