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
#include "dvio/runtime/source.hpp"

namespace dvio {

struct ImuGuardStats {
  long rejected = 0;
  long gaps = 0;
  double longest_gap = 0.0;  ///< s
};

/// The guard on a streamed IMU: an ImuReader that passes on the plausible samples of `inner`,
/// reports the implausible ones and the gaps to `log` as they are read, and counts them in
/// `stats` (which must outlive it).  `file` names the IMU file in the messages ("imu.csv" or the
/// stream of in-process data), whose data rows are counted from 1.  The gap threshold needs the
/// nominal period: the first 51 plausible samples are read ahead (bounded memory).  InputError
/// at the first gap when `stop_on_gap`.
ImuReaderPtr guardedImuReader(ImuReaderPtr inner, const ImuLimits& limits, bool stop_on_gap, std::string file,
                              Logger& log, ImuGuardStats* stats);

}  // namespace dvio
