// Dataset description (meta.yaml), the per-stream readers a source is made of, and the in-memory
// dataset that the in-process simulator produces.  See docs/dataset.md for the formats.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "dvio/camera_model.hpp"
#include "dvio/measurement.hpp"

namespace dvio {

/// Rigid transform of a child frame in a parent frame: R = R_child→parent, p = child origin in the
/// parent frame.  `imu_T_dvl` therefore holds the paper's ^I_D R and ^I p_D.
struct Extrinsic {
  Quat q = Quat::Identity();
  Vec3 p = Vec3::Zero();
  Mat3 R() const { return q.toRotationMatrix(); }
};

struct ImuNoise {
  double gyro_noise = 8.0e-5;   ///< rad/s/sqrt(Hz)
  double accel_noise = 4.2e-4;  ///< m/s^2/sqrt(Hz)
  double gyro_walk = 5.3e-6;    ///< rad/s^2/sqrt(Hz)
  double accel_walk = 2.9e-5;   ///< m/s^3/sqrt(Hz)
};

struct DvlGeometry {
  /// Unit beam directions in the DVL frame (beam i's return is at range_i * dir_i).
  std::array<Vec3, 4> beam_dirs{Vec3::UnitZ(), Vec3::UnitZ(), Vec3::UnitZ(), Vec3::UnitZ()};
  double beam_angle_deg = 25.0;  ///< Janus angle off the boresight
};

struct DatasetMeta {
  std::string name;
  /// Recording clock of t = 0, in ns: a measurement at t (s) was stamped time_origin_ns + t·1e9.
  /// Recordings stamped in ns since 1970 (EuRoC, ROS bags) keep their stamps exact this way,
  /// since a double of ~1.7e9 s resolves only ~0.2 µs.  0 for simulated data.
  std::int64_t time_origin_ns = 0;
  // Nominal rates (Hz)
  double imu_rate = 100.0, dvl_rate = 4.0, pressure_rate = 2.0, camera_rate = 15.0;
  // Extrinsics (child in parent)
  Extrinsic imu_T_dvl;       ///< ^I_D R, ^I p_D
  Extrinsic imu_T_cam;       ///< ^I_C R, ^I p_C
  Extrinsic dvl_T_pressure;  ///< ^D_P R, ^D p_P
  CameraModel camera;
  DvlGeometry dvl;
  // Environment
  double water_density = 1000.0;  ///< kg/m^3
  double gravity = 9.80733;       ///< m/s^2
  double atmosphere_pa = 101325.0;
  // Noise figures of the sensors (as simulated or from data sheets)
  ImuNoise imu_noise;  ///< in a run (Kernel::meta()): the figures the filter uses (config imu: wins)
  double dvl_velocity_sigma = 0.05;  ///< m/s per axis of the solved velocity
  double dvl_range_sigma = 0.02;     ///< m
  double pressure_sigma = 20.0;      ///< Pa
  double pixel_sigma = 1.0;          ///< px
  /// IMU full scale per axis from meta.yaml `limits:` (0: not given; the config's imu.gyro_range /
  /// imu.accel_range, else a typical MEMS data sheet's, docs/reliability.md).
  double imu_gyro_range = 0.0;   ///< rad/s
  double imu_accel_range = 0.0;  ///< m/s^2
  // Sensor clock offsets t_IMU = t_sensor + t_d (s); the filter may estimate them.
  double time_offset_dvl = 0.0, time_offset_camera = 0.0, time_offset_pressure = 0.0;
  /// Free-form keys under `extra:` in meta.yaml, for third-party sensors.
  std::map<std::string, std::string> extra;
  /// Keys the description set, as "section.key" -> where ("meta.yaml:LINE", or the source's name):
  /// a key not listed took its default.  Lets the run say where a figure came from and ask for a
  /// sensor's calibration only when its data are present (docs/dataset.md §2).
  std::map<std::string, std::string> given;
  /// The IMU's turn-on bias (1 sigma per axis; 0: not given): meta.yaml noise.gyro_bias and
  /// noise.accel_bias, or the config's imu.gyro_bias / imu.accel_bias as the kernel resolved them.
  /// Typical gyro figures: MEMS 1e-3..1e-2 rad/s, tactical 5e-6..5e-5, fibre-optic 5e-8..5e-7
  /// (docs/config.md).  Appended last: the members above keep their SDK 2.0 offsets.
  double imu_gyro_bias = 0.0;   ///< rad/s
  double imu_accel_bias = 0.0;  ///< m/s^2
};

/// Where a measurement came from: the file (or bag and topic) and, where the format has lines (CSV,
/// JSON lines), the 1-based line.  Cheap to copy (the name is shared), so a reader hands one out
/// with every measurement; error messages and the kernel's reports print it as "file:line".
struct Origin {
  std::shared_ptr<const std::string> file;  ///< null: in-process data
  long line = 0;                            ///< 0: the format has no lines
  std::string str() const {
    if (!file) return "in-process data";
    return line > 0 ? *file + ":" + std::to_string(line) : *file;
  }
};

/// One stream of a source, read lazily in time order: a dataset file, a bag topic, an in-memory
/// vector.  The kernel merges one reader per subscription with bounded look-ahead, so a reader
/// keeps only what its format needs (a row, a chunk), never the whole stream.
class DVIO_VISIBLE StreamReader {
 public:
  virtual ~StreamReader() = default;
  /// The next measurement (stamps do not decrease), or nullptr at the end of the stream.  Bad
  /// input: an InputError naming the file, line and field.
  virtual MeasurementPtr next() = 0;
  /// Origin of the measurement the last next() returned.
  virtual Origin origin() const { return {}; }
};
using StreamReaderPtr = std::unique_ptr<StreamReader>;

/// A StreamReader over measurements already in memory (a whole-file reader's result, a simulated
/// stream).  `keep` holds whatever owns them.
class VectorStreamReader final : public StreamReader {
 public:
  VectorStreamReader(const std::vector<MeasurementPtr>* v, std::shared_ptr<const void> keep, Origin origin = {})
      : v_(v), keep_(std::move(keep)), origin_(std::move(origin)) {}
  explicit VectorStreamReader(std::vector<MeasurementPtr> v, Origin origin = {})
      : own_(std::make_shared<std::vector<MeasurementPtr>>(std::move(v))), origin_(std::move(origin)) {
    v_ = own_.get();
  }
  MeasurementPtr next() override { return i_ < v_->size() ? (*v_)[i_++] : nullptr; }
  Origin origin() const override { return origin_; }

 private:
  const std::vector<MeasurementPtr>* v_ = nullptr;
  std::shared_ptr<const void> keep_;
  std::shared_ptr<std::vector<MeasurementPtr>> own_;
  Origin origin_;
  size_t i_ = 0;
};

/// A whole run in memory: what the simulator produces and what `dvio convert` writes.  The
/// kernel does not need one: it reads a Source (runtime/source.hpp) stream by stream.
struct Dataset {
  std::string source;     ///< directory path or synthetic URI
  std::string directory;  ///< folder holding the files (empty for in-process data)
  DatasetMeta meta;
  std::vector<ImuSample> imu;                               ///< time-sorted
  std::map<std::string, std::vector<MeasurementPtr>> streams;  ///< per type, time-sorted
  std::vector<StampedPose> groundtruth;                     ///< IMU pose in G (may be empty)
};

}  // namespace dvio
