// The heading measurement model against independent expectations: yaw of rotations built from known
// angles, the analytic Jacobian against central differences of yaw(R̂ Exp(δθ)) (the error of
// docs/conventions.md), the angle wrap at the seam, and the reader's values and error messages.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <random>
#include <string>

#include "heading_model.hpp"

using dvio::Mat3;
using dvio::Vec3;
using heading::kPi;

namespace {

std::string writeFile(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

std::string readError(const std::string& path) {
  try {
    heading::readHeadingCsv(path);
  } catch (const dvio::InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(HeadingModel, YawOfRotationsBuiltFromKnownAngles) {
  // R = Rz(yaw) Ry(pitch) Rx(roll): the yaw is recovered whatever the roll and pitch.
  for (double yaw : {-3.0, -1.2, 0.0, 0.4, 2.9})
    for (double pitch : {-1.2, 0.0, 0.7})
      for (double roll : {-2.5, 0.0, 0.3})
        EXPECT_NEAR(heading::yawOf(dvio::rotationFromRpy(roll, pitch, yaw)), yaw, 1e-12)
            << "roll " << roll << " pitch " << pitch;
}

TEST(HeadingModel, JacobianMatchesCentralDifferences) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> yaw(-kPi, kPi), tilt(-1.3, 1.3), roll(-kPi, kPi);
  const double h = 1e-6;
  for (int trial = 0; trial < 200; ++trial) {
    const Mat3 R = dvio::rotationFromRpy(roll(rng), tilt(rng), yaw(rng));
    const Eigen::RowVector3d H = heading::yawJacobian(R);
    Eigen::RowVector3d numeric;
    for (int i = 0; i < 3; ++i) {
      const Vec3 d = h * Vec3::Unit(i);
      // Differences of wrapped yaws: a yaw near ±π must not produce a 2π jump.
      numeric(i) = heading::wrapAngle(heading::yawOf(R * dvio::expSO3(d)) - heading::yawOf(R * dvio::expSO3(-d))) /
                   (2.0 * h);
    }
    EXPECT_LT((H - numeric).cwiseAbs().maxCoeff(), 1e-6 * (1.0 + numeric.norm()))
        << "analytic " << H << " numeric " << numeric;
  }
}

TEST(HeadingModel, JacobianOfALevelVehicleIsTheYawAxis) {
  // Level: yaw(R Exp(δθ)) = yaw + δθ_z to first order, whatever the yaw.
  for (double yaw : {-3.1, -0.5, 0.0, 1.0, 3.1}) {
    const Eigen::RowVector3d H = heading::yawJacobian(dvio::rotationFromRpy(0.0, 0.0, yaw));
    EXPECT_NEAR(H(0), 0.0, 1e-12);
    EXPECT_NEAR(H(1), 0.0, 1e-12);
    EXPECT_NEAR(H(2), 1.0, 1e-12);
  }
}

TEST(HeadingModel, WrapIsIntoTheHalfOpenInterval) {
  EXPECT_DOUBLE_EQ(heading::wrapAngle(0.25), 0.25);
  EXPECT_DOUBLE_EQ(heading::wrapAngle(-0.25), -0.25);
  EXPECT_NEAR(heading::wrapAngle(kPi), kPi, 1e-15);
  EXPECT_NEAR(heading::wrapAngle(-kPi), kPi, 1e-15);  // −π is outside (−π, π]
  EXPECT_NEAR(heading::wrapAngle(3.0 * kPi), kPi, 1e-14);
  EXPECT_NEAR(heading::wrapAngle(1.5 * kPi), -0.5 * kPi, 1e-14);
  EXPECT_NEAR(heading::wrapAngle(-1.5 * kPi), 0.5 * kPi, 1e-14);
  EXPECT_NEAR(heading::wrapAngle(7.0), 7.0 - 2.0 * kPi, 1e-14);
  for (double a = -20.0; a < 20.0; a += 0.37) {
    const double w = heading::wrapAngle(a);
    EXPECT_GT(w, -kPi);
    EXPECT_LE(w, kPi);
    EXPECT_NEAR(std::remainder(w - a, 2.0 * kPi), 0.0, 1e-12);  // same angle on the circle
  }
}

TEST(HeadingModel, ResidualAcrossTheSeamIsSmall) {
  // Vehicle at yaw −179°, sensor says +179°: the residual is −2°, not +358°.
  const double deg = kPi / 180.0;
  const heading::HeadingUpdate u =
      heading::headingUpdate(dvio::rotationFromRpy(0.05, -0.02, -179.0 * deg), 179.0 * deg, 0.0);
  ASSERT_TRUE(u.observable);
  EXPECT_NEAR(u.residual, -2.0 * deg, 1e-12);
  EXPECT_NEAR(u.predicted, -179.0 * deg, 1e-12);
  // The offset shifts the prediction: z = yaw + offset.
  const heading::HeadingUpdate v = heading::headingUpdate(dvio::rotationFromRpy(0.0, 0.0, 0.3), 0.5, 0.2);
  EXPECT_NEAR(v.predicted, 0.5, 1e-12);
  EXPECT_NEAR(v.residual, 0.0, 1e-12);
}

TEST(HeadingModel, PointingStraightUpIsNotObservable) {
  const heading::HeadingUpdate u = heading::headingUpdate(dvio::rotationFromRpy(0.0, -kPi / 2, 0.3), 0.3, 0.0);
  EXPECT_FALSE(u.observable);
  EXPECT_EQ(heading::yawJacobian(dvio::rotationFromRpy(0.0, -kPi / 2, 0.3)), Eigen::RowVector3d::Zero());
  EXPECT_TRUE(heading::headingUpdate(dvio::rotationFromRpy(0.0, 1.5, 0.3), 0.3, 0.0).observable);  // 86°
}

TEST(HeadingReader, ReadsRowsSkippingComments) {
  const std::string path = writeFile("heading_ok.csv", "# AHRS export\nt,yaw\n0.0,0.1\n# a comment\n0.1,-3.0\n0.2,  6.0\n");
  const auto ms = heading::readHeadingCsv(path);
  ASSERT_EQ(ms.size(), 3u);
  const auto* m = dynamic_cast<const heading::HeadingMeasurement*>(ms[1].get());
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->type, heading::kType);
  EXPECT_DOUBLE_EQ(m->t, 0.1);
  EXPECT_DOUBLE_EQ(m->yaw, -3.0);
  EXPECT_DOUBLE_EQ(dynamic_cast<const heading::HeadingMeasurement&>(*ms[2]).yaw, 6.0);
}

TEST(HeadingReader, ErrorsNameTheFileTheLineAndTheField) {
  struct BadFile {
    const char* name;
    const char* text;
    const char* error;  ///< after "<path>"
  };
  const BadFile files[] = {
      {"heading_header.csv", "t,heading\n0.0,0.1\n", ":1: header column 2 should be 'yaw' but is 'heading'"},
      {"heading_text.csv", "t,yaw\n0.0,0.1\n0.1,north\n", ":3: field 'yaw' is not a number: 'north'"},
      {"heading_empty.csv", "t,yaw\n0.0,\n", ":2: field 'yaw' must be a finite angle in radians"},
      {"heading_deg.csv", "t,yaw\n0.0,0.1\n0.1,0.2\n0.2,90\n", ":4: field 'yaw' is 90, outside [-2 pi, 2 pi]"},
      {"heading_order.csv", "t,yaw\n0.0,0.1\n0.2,0.1\n0.2,0.1\n", ":4: field 't' must increase"},
  };
  for (const BadFile& f : files) {
    const std::string path = writeFile(f.name, f.text);
    const std::string error = readError(path);
    EXPECT_NE(error.find(path + f.error), std::string::npos) << error;
  }

  const std::string missing = ::testing::TempDir() + "no_such_heading.csv";
  EXPECT_NE(readError(missing).find(missing + ": cannot open the file."), std::string::npos) << readError(missing);
}
