#include "dvio/runtime/time_sanity.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "dvio/error.hpp"

namespace dvio {

namespace {
std::string span(const StreamSpan& s) { return fmt::format("{}: {:.15g} .. {:.15g} s", s.file, s.t0, s.t1); }

/// The power of 1000 (1, 2 or 3) that `ratio` is within a factor 3 of, else 0.
int thousandsFactor(double ratio) {
  if (!(ratio > 0.0) || !std::isfinite(ratio)) return 0;
  const double k = std::log10(ratio) / 3.0;
  const double r = std::round(k);
  if (r < 1 || r > 3) return 0;
  return std::abs(std::log10(ratio) - 3.0 * r) < std::log10(3.0) ? static_cast<int>(r) : 0;
}
}  // namespace

void checkStreamTimes(const StreamSpan& imu, const std::vector<StreamSpan>& others, double imu_period) {
  static const char* kUnit[] = {"", "milliseconds", "microseconds", "nanoseconds"};
  // Unknown spans (a source that cannot tell without reading through) are not judged.
  if ((imu.count >= 0 && imu.count < 2) || !std::isfinite(imu.t0) || !std::isfinite(imu.t1)) return;
  const double imu_span = imu.t1 - imu.t0;
  // Stamps so large that a double cannot resolve the IMU's period (3e13 s: 4 ms steps) make every
  // dt wrong; a time base must be subtracted first.
  const double period = imu_period > 0.0 ? imu_period : (imu.count > 1 ? imu_span / (imu.count - 1) : 0.0);
  const double big = std::max(std::abs(imu.t0), std::abs(imu.t1));
  const double resolution = std::nextafter(big, HUGE_VAL) - big;
  if (period > 0.0 && resolution > 0.01 * period)
    throw InputError(fmt::format("{}: stamps of {:.6g} s resolve only {:.3g} s in double precision, {:.0f} % of the IMU "
                                 "period ({:.3g} s); subtract a time base from every file (docs/dataset.md).",
                                 span(imu), big, resolution, 100.0 * resolution / period, period));
  for (const auto& s : others) {
    if (s.count == 0 || !std::isfinite(s.t0) || !std::isfinite(s.t1)) continue;
    // A factor of 1000^k between the stamps (or, when both start near 0, between the spans).
    int k = 0;
    if (std::abs(imu.t1) > 0.0) k = thousandsFactor(std::abs(s.t1) / std::abs(imu.t1));
    if (k == 0 && s.t1 > s.t0 && imu_span > 0.0) k = thousandsFactor((s.t1 - s.t0) / imu_span);
    const bool overlap = s.t0 <= imu.t1 && s.t1 >= imu.t0;
    if (k > 0 && (!overlap || s.t1 - s.t0 > 100.0 * imu_span))
      throw InputError(fmt::format("{}: its stamps are about 1e{} times the IMU's ({}); is one file in {} and the "
                                   "other in seconds? Every file must be in seconds on one clock (docs/dataset.md).",
                                   span(s), 3 * k, span(imu), kUnit[k]));
    if (!overlap)
      throw InputError(fmt::format("{}: its stamps do not overlap the IMU's ({}); every file must be on one clock "
                                   "(docs/dataset.md).",
                                   span(s), span(imu)));
  }
}

void checkDatasetTimes(const Dataset& ds) {
  auto name = [&](const std::string& type) {
    return ds.directory.empty() ? "the '" + type + "' stream" : (std::filesystem::path(ds.directory) / (type + ".csv")).string();
  };
  if (ds.imu.empty()) return;
  const StreamSpan imu{name("imu"), ds.imu.front().t, ds.imu.back().t, static_cast<long>(ds.imu.size())};
  std::vector<StreamSpan> others;
  for (const auto& [type, ms] : ds.streams)
    if (!ms.empty()) others.push_back({name(type), ms.front()->t, ms.back()->t, static_cast<long>(ms.size())});
  checkStreamTimes(imu, others, ds.meta.imu_rate > 0.0 ? 1.0 / ds.meta.imu_rate : 0.0);
}

double silenceThreshold(std::vector<double> dts, double periods, double floor) {
  if (dts.empty()) return floor;
  const auto mid = dts.begin() + static_cast<long>(dts.size() / 2);
  std::nth_element(dts.begin(), mid, dts.end());
  return std::max(floor, periods * *mid);
}

}  // namespace dvio
