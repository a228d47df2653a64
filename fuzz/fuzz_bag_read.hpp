// Shared by fuzz_bag and fuzz_bag_container: a bag file opened through the bag source and read
// through (every stream, the camera images, the ground truth).  Besides "only dvio::Error", the
// readers' promises are checked: IMU stamps strictly increase, every stamp is finite.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "dvio/camera_frame.hpp"
#include "dvio/sources/sources.hpp"
#include "fuzz_common.hpp"

namespace dvio::fuzz {

/// Opens PATH (no topics: section, no meta needed, as `dvio info`) and reads all of it.
inline void readWholeBag(const std::string& path) {
  dvio::SourcePtr src;
  expectOnlyDvioErrors([&] {
    dvio::SourceOptions o;
    o.need_meta = false;  // a bag without /dvio/meta still lists and reads (dvio info, convert)
    src = dvio::sources::openBag(path, o);
  });
  if (!src) return;
  expectOnlyDvioErrors([&] { (void)dvio::sources::bagTopics(*src); });
  std::vector<dvio::StreamInfo> streams;
  expectOnlyDvioErrors([&] { streams = src->streams(); });
  for (const dvio::StreamInfo& s : streams) {
    expectOnlyDvioErrors([&] {
      if (s.type == dvio::kImuStream) {
        dvio::ImuReaderPtr r = src->openImu();
        dvio::ImuSample x;
        double prev = -INFINITY;
        // Bounded: each next() consumes at least one message of a finite bag.
        while (r->next(x)) {
          if (!std::isfinite(x.t) || !(x.t > prev)) std::abort();
          prev = x.t;
        }
        return;
      }
      dvio::StreamReaderPtr r = src->openStream(s.type);
      if (!r) return;
      while (dvio::MeasurementPtr m = r->next()) {
        if (!std::isfinite(m->t)) std::abort();
        if (const auto* f = dynamic_cast<const dvio::CameraFrame*>(m.get())) (void)f->image();
      }
    });
  }
  expectOnlyDvioErrors([&] {
    for (const dvio::StampedPose& p : src->groundtruth())
      if (!std::isfinite(p.t)) std::abort();
  });
}

}  // namespace dvio::fuzz
