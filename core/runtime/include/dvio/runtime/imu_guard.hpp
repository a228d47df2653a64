// Implausible IMU data caught where it enters the filter (issue 17, docs/reliability.md): samples
// beyond the sensor's range are rejected and named, gaps (a silence longer than 10 nominal
// periods, the rule of silenceThreshold) are reported with their span.  Across a gap the filter
// propagates on the IMU's noise model (too small a covariance for a manoeuvring vehicle:
// docs/reliability.md); with `filter.imu_gap: stop` the run stops with the gap's message instead.
#pragma once

#include <string>
#include <vector>

#include "dvio/log.hpp"
#include "dvio/measurement.hpp"
#include "dvio/runtime/config.hpp"

namespace dvio {

struct ImuGuardStats {
  long rejected = 0;
  long gaps = 0;
  double longest_gap = 0.0;  ///< s
};

/// Removes the implausible samples of `imu` (time-sorted) in place and reports them and the gaps
/// to `log`; `file` names the IMU file in the messages ("imu.csv" or the stream of in-process
/// data), whose data rows are counted from 1.  InputError at the first gap when `stop_on_gap`.
ImuGuardStats guardImu(std::vector<ImuSample>& imu, const ImuLimits& limits, bool stop_on_gap,
                       const std::string& file, Logger& log);

}  // namespace dvio
