// Standstill test over a window of IMU samples, scaled by the IMU's own noise figures and tolerant
// of vibration; shared by the initializer (static alignment) and the zero-velocity updater.
//
// What a still vehicle does to its IMU: the specific force is constant in a frame that follows the
// gyro (f = −Rᵀ g + b_a, the vehicle may tilt a little and the gyro carries that), and the samples
// scatter about it with the sensor's white noise (density σ_d, per-sample variance σ_d² f_s) plus
// vibration (rotors, thrusters, pumps: large, but fast).  Vehicle motion is slow.  So the window of
// N samples is cut into M blocks of τ seconds (n = N/M samples each) and the test looks at the
// block means, where the vibration has averaged down and the motion has not:
//
//   m_j   = gyro-compensated mean specific force of block j (rotated into the window's first
//           block by the integrated rate, the mean rate standing in for the bias)
//   S²    = Σ_j (m_j − m̄)² / (M − 1)                        per axis: the scatter of the block means
//   pred  = σ_d² / τ  +  max(s_w² − σ_d² f_s, 0) / n  +  a²   what a still IMU predicts for it:
//           white noise averaged over τ (exact for a white density, whatever the sample rate or
//           the IMU's internal filtering), the vibration measured inside the blocks (s_w² the pooled
//           within-block variance, its excess over the noise figure taken as white at the sample
//           rate: conservative for periodic vibration, which averages down faster), and an
//           allowance a for motion too small to matter (the initializer: its own roll/pitch sigma
//           times g, the tilt error such an acceleration causes)
//   ratio = S² / pred  ~  χ²(M − 1) / (M − 1) for a still IMU; "still" needs every axis below the
//           `percentile` quantile of that distribution.
//
// The gyro's block means get the same test (S_w² against σ_g²/τ + its vibration excess / n + r²,
// r the rate allowance): a still vehicle's rate is its constant bias, so a rate that changes from
// block to block is motion, however well the compensation above carries the tilt it causes.  (The
// static alignment takes the mean rate as the gyro bias, so r is what its prior admits.)
//
// and the mean specific force must have the magnitude of gravity,
//
//   | |m̄| − g |  ≤  k sqrt(σ_f² + σ_m²),   σ_m² = max_axis pred / M (the noise of m̄),
//
// σ_f the accelerometer bias (and scale) allowance.  A vertical acceleration shows here; a
// horizontal one, once it changes, in the scatter.  What no IMU test can see (Galilean invariance):
// a constant velocity, a constant acceleration along a constant tilt, a steady turn.  A DVL sees
// the first; a camera sees all three (disparity, the zero-velocity updater).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

#include "dvio/chi2.hpp"
#include "dvio/math.hpp"
#include "dvio/measurement.hpp"

namespace dvio {

struct StandstillOptions {
  double block = 0.2;             ///< s, block length τ: longer than vibration periods, shorter than motions
  double percentile = 0.999;      ///< per axis: quantile of χ²(M−1)/(M−1) the scatter ratio must stay below
  double accel_allowance = 0.05;  ///< m/s², a: low-frequency specific-force change that does not matter
  /// rad/s, r: low-frequency rate change that does not matter; infinite (the default): rates are
  /// not tested, for a vehicle that rocks in place has no velocity (the zero-velocity updater); the
  /// static alignment sets its gyro-bias prior.
  double rate_allowance = std::numeric_limits<double>::infinity();
  double force_sigma = 0.02;      ///< m/s², σ_f: accelerometer bias/scale allowance on |m̄| − g
  double force_k = 3.0;           ///< k of the magnitude test
  double gravity = 9.80733;       ///< m/s²
  double gyro_noise = 8.0e-5;     ///< rad/s/√Hz (the IMU's figure)
  double accel_noise = 4.2e-4;    ///< m/s²/√Hz
};

struct StandstillStats {
  bool ok = false;                ///< enough samples for at least 3 blocks
  int blocks = 0;                 ///< M
  double threshold = 0.0;         ///< χ²_q(M−1)/(M−1)
  double accel_ratio = 0.0;       ///< max over axes of S²/pred (compensated specific force)
  double gyro_ratio = 0.0;        ///< max over axes of S_w²/pred_w (angular rate)
  double force_norm = 0.0;        ///< |m̄|
  double force_tolerance = 0.0;   ///< k sqrt(σ_f² + σ_m²)
  Vec3 mean_rate = Vec3::Zero();  ///< mean gyro rate over the window
  double rate_sigma = 0.0;        ///< predicted sigma of that mean (noise + vibration), largest axis
  double accel_vibration = 0.0;   ///< m/s² rms inside the blocks beyond the noise figure, largest axis
  double gyro_vibration = 0.0;    ///< rad/s rms, same
  bool scatterOk() const { return ok && accel_ratio <= threshold && gyro_ratio <= threshold; }
  bool forceOk(double gravity) const { return ok && std::abs(force_norm - gravity) <= force_tolerance; }
  bool still(double gravity) const { return scatterOk() && forceOk(gravity); }
};

/// χ²_q(d)/d, the bound on the scatter ratio for d = M − 1 degrees of freedom.
inline double standstillThreshold(int dof, double percentile) {
  if (dof < 1) return 0.0;
  return Chi2Table(percentile).quantile(dof) / static_cast<double>(dof);
}

/// The statistics of imu[0, n) (time-sorted), threshold left 0 (StandstillTest fills it).  No
/// allocation; O(n) plus M small rotations.
inline StandstillStats standstillStats(const ImuSample* imu, std::size_t n, const StandstillOptions& o) {
  StandstillStats st;
  if (n < 6 || !(o.block > 0.0)) return st;
  const double span = imu[n - 1].t - imu[0].t;
  if (!(span > 0.0)) return st;
  const double fs = static_cast<double>(n - 1) / span;  // sample rate of the window
  const int M = static_cast<int>(std::floor(span / o.block + 1e-9));
  if (M < 3) return st;
  const std::size_t nb = n / static_cast<std::size_t>(M);  // samples per block
  if (nb < 2) return st;
  const std::size_t first = n - nb * static_cast<std::size_t>(M);  // the oldest leftover samples are not used
  const double nbd = static_cast<double>(nb);

  // Window mean rate (the bias stand-in for the compensation) and per-block sums.
  Vec3 mw_all = Vec3::Zero();
  for (std::size_t i = first; i < n; ++i) mw_all += imu[i].w;
  mw_all /= static_cast<double>(n - first);

  Vec3 sum_c = Vec3::Zero();
  Vec3 within_a = Vec3::Zero(), within_w = Vec3::Zero();
  constexpr int kMaxBlocks = 256;
  const int Mu = std::min(M, kMaxBlocks);
  Vec3 c[kMaxBlocks];
  Vec3 cw[kMaxBlocks];  // block mean rates
  Mat3 R = Mat3::Identity();  // rotation of the block start into the first block's frame
  for (int j = 0; j < Mu; ++j) {
    const std::size_t b0 = first + static_cast<std::size_t>(j) * nb;
    Vec3 ma = Vec3::Zero(), mw = Vec3::Zero();
    for (std::size_t i = b0; i < b0 + nb; ++i) {
      ma += imu[i].a;
      mw += imu[i].w;
    }
    ma /= nbd;
    mw /= nbd;
    for (std::size_t i = b0; i < b0 + nb; ++i) {
      within_a += (imu[i].a - ma).cwiseAbs2();
      within_w += (imu[i].w - mw).cwiseAbs2();
    }
    const double tau = imu[b0 + nb - 1].t - imu[b0].t + 1.0 / fs;
    const Vec3 dtheta = (mw - mw_all) * tau;
    const Mat3 R_mid = R * expSO3(0.5 * dtheta);
    c[j] = R_mid * ma;
    cw[j] = mw;
    sum_c += c[j];
    R = R * expSO3(dtheta);
  }
  const double Md = static_cast<double>(Mu);
  const Vec3 mean_c = sum_c / Md;
  Vec3 scatter = Vec3::Zero();
  Vec3 mean_w = Vec3::Zero();
  for (int j = 0; j < Mu; ++j) mean_w += cw[j];
  mean_w /= Md;
  Vec3 scatter_w = Vec3::Zero();
  for (int j = 0; j < Mu; ++j) {
    scatter += (c[j] - mean_c).cwiseAbs2();
    scatter_w += (cw[j] - mean_w).cwiseAbs2();
  }
  scatter /= (Md - 1.0);
  scatter_w /= (Md - 1.0);
  within_a /= Md * (nbd - 1.0);
  within_w /= Md * (nbd - 1.0);
  const double tau_b = nbd / fs;
  const double va = o.accel_noise * o.accel_noise, vg = o.gyro_noise * o.gyro_noise;
  double ratio = 0.0, ratio_w = 0.0, pred_max = 0.0, vib_a = 0.0, vib_g = 0.0, pred_w_max = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double excess_a = std::max(within_a(k) - va * fs, 0.0);
    const double excess_w = std::max(within_w(k) - vg * fs, 0.0);
    const double noise_pred = va / tau_b + excess_a / nbd;
    const double pred = noise_pred + o.accel_allowance * o.accel_allowance;
    // A noise-free IMU (simulated, figures 0) with a perfectly still window: 0/0 is still.
    const double r = pred > 0.0 ? scatter(k) / pred : (scatter(k) > 0.0 ? 1e300 : 0.0);
    ratio = std::max(ratio, r);
    pred_max = std::max(pred_max, noise_pred);
    const double noise_pred_w = vg / tau_b + excess_w / nbd;
    const double pred_w = noise_pred_w + o.rate_allowance * o.rate_allowance;
    if (std::isfinite(pred_w))
      ratio_w = std::max(ratio_w, pred_w > 0.0 ? scatter_w(k) / pred_w : (scatter_w(k) > 0.0 ? 1e300 : 0.0));
    pred_w_max = std::max(pred_w_max, noise_pred_w);
    vib_a = std::max(vib_a, std::sqrt(excess_a));
    vib_g = std::max(vib_g, std::sqrt(excess_w));
  }
  st.ok = true;
  st.blocks = Mu;
  st.accel_ratio = ratio;
  st.gyro_ratio = ratio_w;
  st.force_norm = mean_c.norm();
  st.force_tolerance = o.force_k * std::sqrt(o.force_sigma * o.force_sigma + pred_max / Md);
  st.mean_rate = mw_all;
  st.rate_sigma = std::sqrt(pred_w_max / Md);
  st.accel_vibration = vib_a;
  st.gyro_vibration = vib_g;
  return st;
}

/// The test with its options, keeping the χ² quantile of the last block count.
class StandstillTest {
 public:
  explicit StandstillTest(const StandstillOptions& o = {}) : o_(o) {}
  const StandstillOptions& options() const { return o_; }
  StandstillStats operator()(const ImuSample* imu, std::size_t n) {
    StandstillStats st = standstillStats(imu, n, o_);
    if (st.ok) {
      if (st.blocks != cached_blocks_) {
        cached_blocks_ = st.blocks;
        cached_threshold_ = standstillThreshold(st.blocks - 1, o_.percentile);
      }
      st.threshold = cached_threshold_;
    }
    return st;
  }

 private:
  StandstillOptions o_;
  int cached_blocks_ = -1;
  double cached_threshold_ = 0.0;
};

}  // namespace dvio
