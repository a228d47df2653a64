// camera.csv row: an image, loaded lazily (from disk, or rendered in process by the simulator), so
// a 20-minute run never holds more than the frame being processed.
#pragma once

#include <functional>
#include <opencv2/core.hpp>
#include <string>

#include "dvio/measurement.hpp"

namespace dvio {

class DVIO_VISIBLE CameraFrame final : public Measurement {
 public:
  CameraFrame(double t, std::string path, std::function<cv::Mat()> loader)
      : Measurement(t, mtype::kCamera), path(std::move(path)), loader_(std::move(loader)) {}
  std::string path;  ///< file relative to the dataset folder (empty for in-process frames)
  /// The 8-bit image; an empty Mat when the file cannot be read (the caller logs and skips).
  cv::Mat image() const { return loader_ ? loader_() : cv::Mat(); }

 private:
  std::function<cv::Mat()> loader_;
};

}  // namespace dvio
