#include "dvio/runtime/imu_guard.hpp"

#include <fmt/format.h>

#include <cmath>

#include "dvio/error.hpp"
#include "dvio/runtime/time_sanity.hpp"

namespace dvio {

namespace {
/// At most this many rejected samples are named one by one; the rest are counted.
constexpr long kNamedRejections = 10;

const char* implausible(const ImuSample& s, const ImuLimits& l) {
  if (!s.w.allFinite() || !s.a.allFinite() || !std::isfinite(s.t)) return "a non-finite value";
  if (s.w.cwiseAbs().maxCoeff() > l.gyro_range) return "an angular rate beyond the gyro's range";
  if (s.a.cwiseAbs().maxCoeff() > l.accel_range) return "a specific force beyond the accelerometer's range";
  return nullptr;
}
}  // namespace

ImuGuardStats guardImu(std::vector<ImuSample>& imu, const ImuLimits& limits, bool stop_on_gap,
                       const std::string& file, Logger& log) {
  ImuGuardStats st;
  // Rejection, in place (one pass, no allocation).
  size_t kept = 0;
  for (size_t i = 0; i < imu.size(); ++i) {
    if (const char* why = implausible(imu[i], limits)) {
      ++st.rejected;
      if (st.rejected <= kNamedRejections)
        log.log(LogLevel::Warn, "imu",
                fmt::format("{}, data row {}: sample at t = {:.6f} s rejected: {} (range {:g} rad/s, {:g} m/s^2 per "
                            "axis; config imu.gyro_range, imu.accel_range)",
                            file, i + 1, imu[i].t, why, limits.gyro_range, limits.accel_range));
      continue;
    }
    imu[kept++] = imu[i];
  }
  imu.resize(kept);
  if (st.rejected > kNamedRejections)
    log.log(LogLevel::Warn, "imu", fmt::format("{}: {} implausible samples rejected in all", file, st.rejected));

  // Gaps: the one dropout rule (10 nominal periods), without the 1 s floor of the slower streams.
  if (imu.size() < 3) return st;
  std::vector<double> dts;
  for (size_t i = 1; i < imu.size() && dts.size() < 50; ++i) dts.push_back(imu[i].t - imu[i - 1].t);
  const double threshold = silenceThreshold(dts, 10.0, 0.0);
  const double period = threshold / 10.0;
  for (size_t i = 1; i < imu.size(); ++i) {
    const double dt = imu[i].t - imu[i - 1].t;
    if (!(dt > threshold)) continue;
    ++st.gaps;
    st.longest_gap = std::max(st.longest_gap, dt);
    const std::string msg = fmt::format("{}: the IMU is silent from t = {:.6f} s to t = {:.6f} s ({:.3f} s, {:.0f} "
                                        "periods of {:.4g} s)",
                                        file, imu[i - 1].t, imu[i].t, dt, dt / period, period);
    if (stop_on_gap) throw InputError(msg + "; the run stops (filter.imu_gap: stop).");
    log.log(LogLevel::Warn, "imu", msg + "; the filter propagates across it on the IMU's noise model");
  }
  return st;
}

}  // namespace dvio
