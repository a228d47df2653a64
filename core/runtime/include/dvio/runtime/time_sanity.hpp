// Time sanity before a run (issue 13.6, docs/reliability.md): every sensor stream must share the
// IMU's clock and units.  A stream whose stamps do not overlap the IMU's span, or whose span is
// about 1e3, 1e6 or 1e9 times the IMU's (milliseconds, microseconds or nanoseconds beside
// seconds), is an InputError naming both files and their spans; so are IMU stamps too large for
// double precision to resolve the IMU's period.
#pragma once

#include <string>
#include <vector>

#include "dvio/dataset.hpp"

namespace dvio {

struct StreamSpan {
  std::string file;  ///< "imu.csv", "camera.csv", ... (or the stream's type for in-process data)
  double t0 = 0.0, t1 = 0.0;
  long count = 0;  ///< -1: unknown (the stream is judged when its span is known)
};

/// Throws InputError for the first stream of `others` that cannot share the IMU's clock, or when
/// the IMU's stamps are too large for a double to resolve 1 % of its period (`imu_period`, s;
/// 0: from its span and count).
void checkStreamTimes(const StreamSpan& imu, const std::vector<StreamSpan>& others, double imu_period = 0.0);

class Source;
struct StreamInfo;

/// How messages name a source's stream: its file or topic, or the file it was read from for an
/// in-memory copy of a dataset folder, or "the '<type>' stream" for in-process data.
std::string streamName(const Source& src, const StreamInfo& info);

/// checkStreamTimes on a source, from what it knows without reading its streams through (the
/// spans of StreamInfo) and the IMU's period (meta.yaml imu_rate, else the median step of its
/// first samples).  Streams whose spans are unknown are not judged.
void checkSourceTimes(const Source& src);

/// The silence after which a stream counts as dropped out: `periods` times its nominal period
/// (the median of the steps `dts` between its first stamps), and at least `floor` seconds.  One
/// rule for every stream: the kernel's dropout report and the IMU's gap check use it.
double silenceThreshold(std::vector<double> dts, double periods = 10.0, double floor = 1.0);

}  // namespace dvio
