// Measurements flowing through the kernel's event loop.  The dataset format (PRODUCT.md §5) fixes
// the standard types below; a plugin may define its own type (derive from Measurement, pick a new
// type string) and register a reader for its file (Kernel::registerReader).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "dvio/math.hpp"
#include "dvio/visibility.hpp"

namespace dvio {

/// Standard measurement type names (the stream a plugin subscribes to).
namespace mtype {
inline const std::string kDvl = "dvl";              ///< dvl.csv: body velocity in the DVL frame
inline const std::string kDvlBeams = "dvl_beams";   ///< dvl_beams.csv: 4 ranges along the beams
inline const std::string kPressure = "pressure";    ///< pressure.csv: absolute pressure (Pa)
inline const std::string kCamera = "camera";        ///< camera.csv: image files
inline const std::string kFeatures = "features";    ///< features.csv: simulated normalized tracks
}  // namespace mtype

class DVIO_VISIBLE Measurement {
 public:
  Measurement(double t, std::string type) : t(t), type(std::move(type)) {}
  virtual ~Measurement() = default;
  double t;          ///< sensor clock time of validity (s)
  std::string type;  ///< stream name
};
using MeasurementPtr = std::shared_ptr<const Measurement>;

/// One IMU sample (imu.csv).  Not dispatched to plugins: the kernel consumes it for propagation.
struct ImuSample {
  double t = 0.0;
  Vec3 w = Vec3::Zero();  ///< angular rate, rad/s, IMU frame
  Vec3 a = Vec3::Zero();  ///< specific force, m/s^2, IMU frame
};

/// dvl.csv row: bottom/ice-track velocity of the DVL in the DVL frame.
class DVIO_VISIBLE DvlVelocity final : public Measurement {
 public:
  DvlVelocity(double t, const Vec3& v, bool valid) : Measurement(t, mtype::kDvl), v(v), valid(valid) {}
  DvlVelocity(double t, const Vec3& v, bool valid, const Mat3& cov)
      : Measurement(t, mtype::kDvl), v(v), valid(valid), cov(cov) {}
  Vec3 v;
  bool valid;
  /// Covariance of v, (m/s)², when the DVL reports one (Water Linked, TwistWithCovariance); all
  /// zero when it does not (dvl.csv), and the plugin's configured sigma applies.
  Mat3 cov = Mat3::Zero();
  bool hasCovariance() const { return (cov.array() != 0.0).any(); }
};

/// dvl_beams.csv row: range along each of the 4 beams, NaN where the beam had no return.
class DVIO_VISIBLE DvlBeamRanges final : public Measurement {
 public:
  DvlBeamRanges(double t, const std::array<double, 4>& r) : Measurement(t, mtype::kDvlBeams), range(r) {}
  std::array<double, 4> range;
  bool hasReturn(int i) const { return std::isfinite(range[static_cast<size_t>(i)]); }
};

/// pressure.csv row.
class DVIO_VISIBLE PressureReading final : public Measurement {
 public:
  PressureReading(double t, double pa) : Measurement(t, mtype::kPressure), pascal(pa) {}
  double pascal;  ///< absolute pressure, Pa
};

/// One simulated feature observation in normalized (undistorted) image coordinates.
struct FeatureObservation {
  long id = 0;
  double u = 0.0, v = 0.0;
};

/// features.csv rows sharing one timestamp.
class DVIO_VISIBLE FeatureFrame final : public Measurement {
 public:
  FeatureFrame(double t, std::vector<FeatureObservation> obs)
      : Measurement(t, mtype::kFeatures), observations(std::move(obs)) {}
  std::vector<FeatureObservation> observations;
};

/// A posed ground-truth or estimated sample (TUM line).
struct StampedPose {
  double t = 0.0;
  Vec3 p = Vec3::Zero();
  Quat q = Quat::Identity();  ///< q_ItoG, Hamilton
};

}  // namespace dvio
