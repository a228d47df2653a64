#include "dvio/runtime/time_sanity.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "dvio/error.hpp"
#include "dvio/gap_detector.hpp"
#include "dvio/runtime/source.hpp"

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

std::string streamName(const Source& src, const StreamInfo& info) {
  if (info.where != "memory" && !info.where.empty()) return info.where;
  if (!src.directory().empty()) return (std::filesystem::path(src.directory()) / (info.type + ".csv")).string();
  return "the '" + info.type + "' stream";
}

void checkSourceTimes(const Source& src) {
  const std::vector<StreamInfo> infos = src.streams();
  const auto imu_it = std::find_if(infos.begin(), infos.end(), [](const StreamInfo& i) { return i.type == kImuStream; });
  if (imu_it == infos.end()) return;
  const StreamSpan imu{streamName(src, *imu_it), imu_it->first, imu_it->last, imu_it->count};
  std::vector<StreamSpan> others;
  for (const StreamInfo& i : infos)
    if (i.type != kImuStream) others.push_back({streamName(src, i), i.first, i.last, i.count});
  double period = src.meta().imu_rate > 0.0 ? 1.0 / src.meta().imu_rate : 0.0;
  if (!(period > 0.0) && std::isfinite(imu.t0)) {
    // The median step of the first samples: a bounded read (the span alone needs the count).
    const ImuReaderPtr r = src.openImu();
    std::vector<double> dts;
    ImuSample a, b;
    if (r && r->next(a))
      while (dts.size() < 50 && r->next(b)) {
        dts.push_back(b.t - a.t);
        a = b;
      }
    period = GapRule::period(std::move(dts));
  }
  checkStreamTimes(imu, others, period);
}

double silenceThreshold(std::vector<double> dts, double periods, double floor) {
  return GapRule{periods, floor}.thresholdOfSteps(std::move(dts));
}

}  // namespace dvio
