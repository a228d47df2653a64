// Heading (AHRS / compass yaw) measurement: the new measurement type "heading", its file reader
// and its measurement model with the Jacobian.  Header-only and SDK-only, so that the unit test
// (tests/test_heading_model.cpp) checks exactly the code the plugin (heading.cpp) runs.
//
// Model.  The sensor reports the yaw of the vehicle, i.e. of the IMU's x axis projected on the
// horizontal plane of the global frame G (z up, docs/conventions.md), shifted by a constant offset
// between the sensor's reference and G's x axis:
//
//   z = yaw(R_ItoG) + yaw_offset + n,   yaw(R) = atan2(R(1,0), R(0,0)),   n ~ N(0, sigma²).
//
// Jacobian.  dvio's orientation error is on the right, R = R̂ Exp(δθ) (paper Eq. 4 rewritten for
// the Hamilton q_ItoG, docs/conventions.md).  The first column of R, c = R e_x, then moves by
// δc = R̂ ⌊δθ⌋ e_x = −R̂ ⌊e_x⌋ δθ, and with yaw = atan2(c_y, c_x):
//
//   ∂yaw/∂δθ = (c_x e_yᵀ − c_y e_xᵀ) (−R̂ ⌊e_x⌋) / (c_x² + c_y²).
//
// It is zero in the other IMU-state blocks (p, v, b_g, b_a), so the update names only imu.q.  When
// the x axis points (nearly) straight up or down, c_x² + c_y² → 0 and the yaw is undefined: the
// model then reports the measurement as not observable instead of a huge Jacobian.
//
// Residual.  Angles live on a circle: r = wrap(z − h) with wrap to (−π, π], so that a heading of
// +179° against a prediction of −179° is a 2° residual, not 358°.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "dvio/csv.hpp"
#include "dvio/dataset.hpp"
#include "dvio/error.hpp"
#include "dvio/math.hpp"
#include "dvio/measurement.hpp"
#include "dvio/visibility.hpp"

namespace heading {

inline const std::string kType = "heading";      ///< stream name a plugin subscribes to
inline const std::string kFile = "heading.csv";  ///< file in the dataset folder: t,yaw

constexpr double kPi = 3.14159265358979323846;

/// One heading.csv row.  Visible so that another plugin sharing this header can dynamic_cast it.
class DVIO_VISIBLE HeadingMeasurement final : public dvio::Measurement {
 public:
  HeadingMeasurement(double t, double yaw) : dvio::Measurement(t, kType), yaw(yaw) {}
  double yaw;  ///< rad, as written in the file (sensor reference)
};

/// Angle wrapped to (−π, π].
inline double wrapAngle(double a) {
  double w = std::remainder(a, 2.0 * kPi);  // [−π, π]
  if (w <= -kPi) w += 2.0 * kPi;
  return w;
}

/// Yaw of R_ItoG: heading of the IMU x axis in G, counter-clockwise about G's z from G's x.
inline double yawOf(const dvio::Mat3& R_ItoG) { return std::atan2(R_ItoG(1, 0), R_ItoG(0, 0)); }

/// Below this value of c_x² + c_y² (= cos² pitch) the yaw is not defined (pitch within ~0.6° of ±90°).
constexpr double kMinHorizontalNorm2 = 1e-4;

/// ∂yaw(R̂ Exp(δθ))/∂δθ at δθ = 0 (header comment).  Zero when the yaw is undefined.
inline Eigen::RowVector3d yawJacobian(const dvio::Mat3& R_ItoG) {
  const dvio::Vec3 c = R_ItoG.col(0);
  const double n2 = c.x() * c.x() + c.y() * c.y();
  if (n2 < kMinHorizontalNorm2) return Eigen::RowVector3d::Zero();
  const Eigen::RowVector3d dyaw_dc(-c.y() / n2, c.x() / n2, 0.0);
  return dyaw_dc * (-R_ItoG * dvio::skew(dvio::Vec3::UnitX()));
}

/// What one heading update hands the kernel.
struct HeadingUpdate {
  bool observable = false;                       ///< false: the yaw is undefined, skip the update
  double predicted = 0.0;                        ///< h = wrap(yaw(R̂) + yaw_offset), rad
  double residual = 0.0;                         ///< r = wrap(z − h), rad, in (−π, π]
  Eigen::RowVector3d H = Eigen::RowVector3d::Zero();  ///< ∂h/∂δθ of imu.q
};

inline HeadingUpdate headingUpdate(const dvio::Mat3& R_ItoG, double z, double yaw_offset) {
  HeadingUpdate u;
  const dvio::Vec3 c = R_ItoG.col(0);
  u.observable = c.x() * c.x() + c.y() * c.y() >= kMinHorizontalNorm2;
  if (!u.observable) return u;
  u.predicted = wrapAngle(yawOf(R_ItoG) + yaw_offset);
  u.residual = wrapAngle(z - u.predicted);
  u.H = yawJacobian(R_ItoG);
  return u;
}

/// Reads heading.csv (header `t,yaw`; s, rad) row by row, as the kernel asks for the next
/// measurement: a run never holds the whole file.  Every error names the file, the line and the field.
class HeadingCsvReader final : public dvio::StreamReader {
 public:
  explicit HeadingCsvReader(const std::string& path)
      : file_(std::make_shared<const std::string>(path)), csv_(path, {"t", "yaw"}) {}

  dvio::MeasurementPtr next() override {
    if (!csv_.next(row_)) return nullptr;
    const double t = row_[0], yaw = row_[1];
    if (!std::isfinite(t)) throw csv_.error(0, "must be a finite time in seconds, got '" + csv_.field(0) + "'.");
    if (!(t > previous_t_))
      throw csv_.error(0, "must increase from row to row, but " + csv_.field(0) + " s does not follow the previous row.");
    if (!std::isfinite(yaw))
      throw csv_.error(1, "must be a finite angle in radians, got '" + csv_.field(1) + "'.");
    // A yaw beyond one turn is almost surely written in degrees.
    if (std::abs(yaw) > 2.0 * kPi + 1e-9)
      throw csv_.error(1, "is " + csv_.field(1) + ", outside [-2 pi, 2 pi]: heading.csv holds radians, not degrees.");
    previous_t_ = t;
    return std::make_shared<HeadingMeasurement>(t, yaw);
  }
  dvio::Origin origin() const override { return dvio::Origin{file_, csv_.line()}; }

 private:
  std::shared_ptr<const std::string> file_;
  dvio::CsvReader csv_;
  std::vector<double> row_;
  double previous_t_ = -std::numeric_limits<double>::infinity();
};

/// The whole file at once (tests): the same checks as HeadingCsvReader.
inline std::vector<dvio::MeasurementPtr> readHeadingCsv(const std::string& path) {
  HeadingCsvReader reader(path);
  std::vector<dvio::MeasurementPtr> out;
  while (dvio::MeasurementPtr m = reader.next()) out.push_back(std::move(m));
  return out;
}

}  // namespace heading
