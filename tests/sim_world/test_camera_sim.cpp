// CameraSimulator: a surface point projected with the camera model lands where the renderer draws
// it (marker centroid, distorted camera, rough ice); the lamp model on known geometry; noise SD;
// motion blur; determinism; features mode against an independent projection and visibility.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "dvio/error.hpp"
#include "dvio/sim/camera_sim.hpp"

namespace {

using dvio::Mat3;
using dvio::Quat;
using dvio::Vec3;
using dvio::sim::CameraSimParams;
using dvio::sim::CameraSimulator;
using dvio::sim::IceSurface;
using dvio::sim::IceSurfaceParams;
using dvio::sim::SurfaceMarker;

constexpr double kDeg = 3.141592653589793 / 180.0;

dvio::CameraModel distortedCamera() {
  dvio::CameraModel c;  // 808 x 620, f = 400
  c.cx = 401.3;
  c.cy = 312.6;
  c.dist = {-0.08, 0.012, 4e-4, -3e-4};
  return c;
}

/// Upward camera, turned 90 degrees about the IMU z axis and offset from the IMU.
dvio::Extrinsic cameraInImu() {
  dvio::Extrinsic e;
  e.q = Quat(Eigen::AngleAxisd(90.0 * kDeg, Vec3::UnitZ()) * Eigen::AngleAxisd(2.0 * kDeg, Vec3::UnitX()));
  e.p = Vec3(0.12, -0.03, 0.05);
  return e;
}

Quat tiltedPose() { return Quat(dvio::rotationFromRpy(5.0 * kDeg, -4.0 * kDeg, 30.0 * kDeg)); }

IceSurfaceParams quickIce() {
  IceSurfaceParams p;
  p.texture_size = 512;
  return p;
}

/// Independent camera model: the point in C for an IMU pose (conventions.md: imu_T_cam is the
/// pose of C in I).
Vec3 pointInCamera(const Vec3& pG, const Quat& q_ItoG, const Vec3& p_G, const dvio::Extrinsic& e) {
  const Mat3 R_ItoG = q_ItoG.toRotationMatrix();
  const Vec3 p_I = R_ItoG.transpose() * (pG - p_G);  // point in I
  return e.q.toRotationMatrix().transpose() * (p_I - e.p);
}

struct Centroid {
  double u = 0.0, v = 0.0, mass = 0.0, suu = 0.0;
};

/// Intensity centroid of (a - b) in a window around (u0, v0).
Centroid centroid(const cv::Mat& a, const cv::Mat& b, double u0, double v0, int half) {
  Centroid c;
  for (int v = std::max(0, static_cast<int>(v0) - half); v <= std::min(a.rows - 1, static_cast<int>(v0) + half); ++v)
    for (int u = std::max(0, static_cast<int>(u0) - half); u <= std::min(a.cols - 1, static_cast<int>(u0) + half); ++u) {
      const double w = static_cast<double>(a.at<std::uint8_t>(v, u)) - b.at<std::uint8_t>(v, u);
      c.u += w * u;
      c.v += w * v;
      c.suu += w * u * u;
      c.mass += w;
    }
  c.u /= c.mass;
  c.v /= c.mass;
  c.suu = c.suu / c.mass - c.u * c.u;
  return c;
}

/// Two surfaces identical but for the markers' albedo (1 and 0): their rendered difference is the
/// marker coverage times the lamp, whatever the ice texture underneath.
std::pair<IceSurface, IceSurface> markedPair(IceSurfaceParams p, const std::vector<SurfaceMarker>& markers) {
  p.markers = markers;
  for (auto& m : p.markers) m.albedo = 1.0;
  IceSurface on(p);
  for (auto& m : p.markers) m.albedo = 0.0;
  IceSurface off(p);
  return {on, off};
}

}  // namespace

TEST(CameraSimulator, ProjectedSurfacePointLandsWhereRendered) {
  const dvio::CameraModel cam = distortedCamera();
  const dvio::Extrinsic ext = cameraInImu();
  const Quat q = tiltedPose();
  const Vec3 p(2.0, 1.0, 0.2);
  CameraSimParams cp;
  cp.image_noise = 0.0;
  cp.gain = 150.0;
  const IceSurface base(quickIce());  // rough, undulating ice
  const CameraSimulator probe(base, cam, ext, cp, 1);
  Mat3 R_CtoG;
  Vec3 o;
  probe.cameraPose(q, p, R_CtoG, o);

  // Put markers where pixels spread over the image (also near the corners, where distortion is
  // strongest) see the ice; their 3-D position is (x, y, iceZ(x, y)).
  const std::vector<Eigen::Vector2d> targets{{60, 50},   {404, 310}, {750, 560}, {120, 580},
                                             {700, 70},  {250, 200}, {560, 420}, {780, 300}};
  std::vector<SurfaceMarker> markers;
  for (const auto& px : targets) {
    const Eigen::Vector2d n = cam.undistort(px);
    const Vec3 d = (R_CtoG * Vec3(n.x(), n.y(), 1.0)).normalized();
    const auto hit = base.cast(o, d);
    ASSERT_TRUE(hit.has_value());
    markers.push_back({hit->point.x(), hit->point.y(), 0.012, 0.002, 1.0});
  }
  const auto [on, off] = markedPair(quickIce(), markers);
  const CameraSimulator sim_on(on, cam, ext, cp, 1), sim_off(off, cam, ext, cp, 1);
  const cv::Mat img_on = sim_on.render(q, p, 5), img_off = sim_off.render(q, p, 5);

  double worst = 0.0;
  for (size_t k = 0; k < markers.size(); ++k) {
    const Vec3 pG(markers[k].x, markers[k].y, base.iceZ(markers[k].x, markers[k].y));
    const Vec3 pc = pointInCamera(pG, q, p, ext);
    const Eigen::Vector2d expected = cam.project(Eigen::Vector2d(pc.x() / pc.z(), pc.y() / pc.z()));
    const Centroid c = centroid(img_on, img_off, expected.x(), expected.y(), 12);
    ASSERT_GT(c.mass, 100.0) << "marker " << k << " not drawn";
    worst = std::max(worst, std::hypot(c.u - expected.x(), c.v - expected.y()));
    EXPECT_LT(std::hypot(c.u - expected.x(), c.v - expected.y()), 0.5)
        << "marker " << k << " at (" << c.u << ", " << c.v << ") expected (" << expected.x() << ", "
        << expected.y() << ")";
  }
  RecordProperty("worst_marker_error_px", std::to_string(worst));
}

TEST(CameraSimulator, LampModelOnKnownGeometry) {
  IceSurfaceParams ip = quickIce();
  ip.undulation_amplitude = ip.roughness_amplitude = 0.0;
  ip.brightness_variation = 0.0;
  ip.markers.push_back({0.0, 0.0, 1.5, 0.002, 0.7});  // uniform albedo under the whole view
  const IceSurface ice(ip);
  CameraSimParams cp;
  cp.image_noise = 0.0;
  const dvio::CameraModel cam = distortedCamera();
  dvio::Extrinsic up;  // C = I, looking up
  const CameraSimulator sim(ice, cam, up, cp, 1);
  for (double z : {0.0, 0.7}) {
    const cv::Mat img = sim.render(Quat::Identity(), Vec3(0, 0, z), 1);
    for (const Eigen::Vector2d& px : {Eigen::Vector2d(401, 313), Eigen::Vector2d(651, 313), Eigen::Vector2d(401, 80)}) {
      const Eigen::Vector2d n = cam.undistort(px);
      const Vec3 d = Vec3(n.x(), n.y(), 1.0).normalized();
      const double range = (ip.mean_z - z) / d.z();
      // grey = ambient + gain * albedo * (1 + f) / (1 + f (r / r_ref)^2) * (1 - f sin^2)
      const double f = cp.falloff, q = range / cp.reference_range;
      const double expected = cp.ambient + cp.gain * 0.7 * (1 + f) / (1 + f * q * q) * (1 - f * (1 - d.z() * d.z()));
      EXPECT_NEAR(img.at<std::uint8_t>(static_cast<int>(px.y()), static_cast<int>(px.x())), expected, 0.51)
          << "pixel " << px.transpose() << " z " << z;
      EXPECT_NEAR(sim.lamp(range, d.z()) * cp.gain * 0.7 + cp.ambient, expected, 1e-9);
    }
  }
}

TEST(CameraSimulator, ImageNoiseHasTheConfiguredDeviation) {
  CameraSimParams cp;
  cp.image_noise = 4.0;
  cp.gain = 120.0;  // stay clear of saturation
  const IceSurface ice(quickIce());
  const CameraSimulator sim(ice, distortedCamera(), cameraInImu(), cp, 3);
  const cv::Mat a = sim.render(tiltedPose(), Vec3(0, 0, 0), 1), b = sim.render(tiltedPose(), Vec3(0, 0, 0), 2);
  double s = 0.0, s2 = 0.0;
  long n = 0;
  for (int v = 0; v < a.rows; ++v)
    for (int u = 0; u < a.cols; ++u) {
      const int x = a.at<std::uint8_t>(v, u), y = b.at<std::uint8_t>(v, u);
      if (x < 15 || y < 15 || x > 240 || y > 240) continue;
      const double d = x - y;
      s += d;
      s2 += d * d;
      ++n;
    }
  ASSERT_GT(n, 400000);
  const double mean = s / n, sd = std::sqrt(s2 / n - mean * mean);
  // Difference of two independent frames: variance 2 sigma^2 plus two roundings of 1/12 each.
  EXPECT_NEAR(sd, std::sqrt(2.0 * 16.0 + 2.0 / 12.0), 0.03 * 5.67);
  EXPECT_NEAR(mean, 0.0, 0.05);
}

TEST(CameraSimulator, RenderIsDeterministicPerSeed) {
  const IceSurface ice(quickIce());
  const CameraSimParams cp;
  const CameraSimulator a(ice, distortedCamera(), cameraInImu(), cp, 4), b(ice, distortedCamera(), cameraInImu(), cp, 4);
  const Vec3 p(5.0, -1.0, 0.3);
  const cv::Mat i1 = a.render(tiltedPose(), p, 10), i2 = b.render(tiltedPose(), p, 10);
  EXPECT_EQ(cv::norm(i1, i2, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(i1, a.render(tiltedPose(), p, 11), cv::NORM_L1), 0.0);
  IceSurfaceParams other = quickIce();
  other.seed = 99;
  const CameraSimulator c(IceSurface(other), distortedCamera(), cameraInImu(), cp, 4);
  EXPECT_GT(cv::norm(i1, c.render(tiltedPose(), p, 10), cv::NORM_L1) / i1.total(), 5.0);
  // And the picture has texture for a feature tracker: a healthy spread of grey levels.
  cv::Scalar mean, sd;
  cv::meanStdDev(i1, mean, sd);
  EXPECT_GT(sd[0], 15.0);
  EXPECT_GT(mean[0], 60.0);
  EXPECT_LT(mean[0], 200.0);
}

TEST(CameraSimulator, MotionBlurAveragesTheSubPoses) {
  IceSurfaceParams ip = quickIce();
  const Quat q = Quat::Identity();
  const Vec3 p0(1.0, 0.0, 0.0), p1(1.06, 0.0, 0.0);  // 6 cm during the exposure
  const dvio::CameraModel cam = distortedCamera();
  const dvio::Extrinsic up;
  CameraSimParams cp;
  cp.image_noise = 0.0;
  cp.gain = 150.0;
  cp.blur_samples = 5;
  const IceSurface base(ip);
  const Vec3 mark(1.2, 0.3, base.iceZ(1.2, 0.3));
  const auto [on, off] = markedPair(ip, {{mark.x(), mark.y(), 0.01, 0.002, 1.0}});
  const CameraSimulator s_on(on, cam, up, cp, 1), s_off(off, cam, up, cp, 1);
  const dvio::StampedPose end{0.02, p1, q};
  const cv::Mat blur_on = s_on.render(q, p0, 1, &end), blur_off = s_off.render(q, p0, 1, &end);
  const cv::Mat sharp_on = s_on.render(q, p0, 1), sharp_off = s_off.render(q, p0, 1);
  // Expected: the mean of the marker's projections from the 5 sub-poses.
  double eu = 0.0, ev = 0.0;
  for (int k = 0; k < 5; ++k) {
    const Vec3 pc = pointInCamera(mark, q, p0 + (k / 4.0) * (p1 - p0), up);
    const Eigen::Vector2d px = cam.project(Eigen::Vector2d(pc.x() / pc.z(), pc.y() / pc.z()));
    eu += px.x() / 5.0;
    ev += px.y() / 5.0;
  }
  const Centroid cb = centroid(blur_on, blur_off, eu, ev, 20), cs = centroid(sharp_on, sharp_off, eu, ev, 30);
  EXPECT_LT(std::hypot(cb.u - eu, cb.v - ev), 0.5);
  // The vehicle moves +x, so the marker moves across the image: the blurred spot is much wider.
  EXPECT_GT(cb.suu, 4.0 * cs.suu);
  EXPECT_GT(std::abs(cb.u - cs.u), 5.0);
  // Blur towards the same pose changes nothing (up to rounding).
  const dvio::StampedPose same{0.02, p0, q};
  EXPECT_LE(cv::norm(s_on.render(q, p0, 1, &same), sharp_on, cv::NORM_INF), 1.0);
}

TEST(CameraSimulator, HoleIsDarkAndNoIceIsAmbient) {
  IceSurfaceParams ip = quickIce();
  ip.holes = IceSurface::transectHoles(0.0, 0.0, 0.0);
  const IceSurface ice(ip);
  CameraSimParams cp;
  cp.image_noise = 0.0;
  const dvio::Extrinsic up;
  const dvio::CameraModel cam = distortedCamera();
  const CameraSimulator sim(ice, cam, up, cp, 1);
  const cv::Mat img = sim.render(Quat::Identity(), Vec3(0, 0, 0), 1);
  // Principal point: straight up into the hole, water at 1.8 m.
  const double hole_grey = cp.ambient + cp.gain * ip.hole_albedo * sim.lamp(ip.water_level_z, 1.0);
  EXPECT_NEAR(img.at<std::uint8_t>(313, 401), hole_grey, 1.0);
  // Image corners see ice beside the hole: far brighter on average.
  const cv::Scalar corner = cv::mean(img(cv::Rect(0, 0, 100, 80)));
  EXPECT_GT(corner[0], hole_grey + 40.0);
  // Looking down at open water: nothing lit.
  const cv::Mat down = sim.render(Quat(Eigen::AngleAxisd(3.141592653589793, Vec3::UnitX())), Vec3(0, 0, 0), 1);
  double lo, hi;
  cv::minMaxLoc(down, &lo, &hi);
  EXPECT_EQ(lo, cp.ambient);
  EXPECT_EQ(hi, cp.ambient);
}

TEST(CameraSimulator, NoiseFreeObservationsEqualAnalyticProjection) {
  CameraSimParams cp;
  cp.pixel_noise = 0.0;
  const dvio::Extrinsic ext = cameraInImu();
  const IceSurface ice(quickIce());
  const CameraSimulator sim(ice, distortedCamera(), ext, cp, 8);
  std::mt19937_64 rng(1);
  const Quat q = tiltedPose();
  const Vec3 p(12.0, 2.0, 0.1);
  const auto obs = sim.observe(q, p, rng);
  ASSERT_GT(obs.size(), 20u);
  std::set<long> ids;
  for (const auto& f : obs) {
    ASSERT_GE(f.id, 0);
    ASSERT_LT(f.id, static_cast<long>(sim.landmarks().size()));
    EXPECT_TRUE(ids.insert(f.id).second) << "duplicate id";
    const Vec3 pc = pointInCamera(sim.landmarks()[static_cast<size_t>(f.id)], q, p, ext);
    EXPECT_NEAR(f.u, pc.x() / pc.z(), 1e-12);
    EXPECT_NEAR(f.v, pc.y() / pc.z(), 1e-12);
  }
}

TEST(CameraSimulator, ReportsExactlyTheLandmarksInView) {
  // Flat ice (no occlusion possible): the reported set equals a brute-force visibility test over
  // all landmarks — in front, within max_range, inside the image after distortion.
  IceSurfaceParams ip = quickIce();
  ip.undulation_amplitude = ip.roughness_amplitude = 0.0;
  const IceSurface ice(ip);
  CameraSimParams cp;
  cp.pixel_noise = 0.0;
  cp.max_range = 2.5;  // clips the image corners from z = 0 (ice 1.5 m up)
  const dvio::CameraModel cam = distortedCamera();
  const dvio::Extrinsic ext = cameraInImu();
  const CameraSimulator sim(ice, cam, ext, cp, 2);
  std::mt19937_64 rng(1);
  for (const Vec3& p : {Vec3(0, 0, 0), Vec3(25.0, -3.0, 0.5), Vec3(59.5, 9.5, 0.0)}) {
    const Quat q = tiltedPose();
    std::set<long> expected, got;
    for (size_t k = 0; k < sim.landmarks().size(); ++k) {
      const Vec3& L = sim.landmarks()[k];
      const Vec3 pc = pointInCamera(L, q, p, ext);
      if (pc.z() <= 0.0 || (L - p - q.toRotationMatrix() * ext.p).norm() > cp.max_range) continue;
      if (!cam.inImage(cam.project(Eigen::Vector2d(pc.x() / pc.z(), pc.y() / pc.z())))) continue;
      expected.insert(static_cast<long>(k));
    }
    for (const auto& f : sim.observe(q, p, rng)) got.insert(f.id);
    EXPECT_EQ(got, expected) << "pose " << p.transpose();
    EXPECT_GT(expected.size(), 5u);
  }
  // A camera looking down sees nothing.
  EXPECT_TRUE(sim.observe(Quat(Eigen::AngleAxisd(3.1, Vec3::UnitX())), Vec3(5, 0, 0), rng).empty());
}

TEST(CameraSimulator, OccludedLandmarksAreNotReported) {
  // Very rough ice seen at a slant: some landmarks hide behind ridges.  Reported ones have a clear
  // line of sight; skipped ones that pass every geometric test have ice in front of them —
  // checked by sampling the line of sight, independently of IceSurface::cast.
  IceSurfaceParams ip = quickIce();
  ip.roughness_amplitude = 0.25;
  ip.roughness_wavelength = 0.5;
  ip.mean_z = 1.0;
  const IceSurface ice(ip);
  CameraSimParams cp;
  cp.pixel_noise = 0.0;
  cp.landmark_density = 20.0;
  cp.max_range = 4.0;
  const dvio::CameraModel cam = distortedCamera();
  const dvio::Extrinsic up;
  const CameraSimulator sim(ice, cam, up, cp, 2);
  std::mt19937_64 rng(1);
  const Quat q(Eigen::AngleAxisd(55.0 * kDeg, Vec3::UnitY()));
  const Vec3 p(10.0, 0.0, 0.1);
  std::set<long> got;
  for (const auto& f : sim.observe(q, p, rng)) got.insert(f.id);
  const auto blocked = [&](const Vec3& L) {
    // 1 mm steps, then 20 um over the last 2 cm, where a grazing line of sight can clip the ice
    // by a few micrometres just before the landmark.
    const double dist = (L - p).norm();
    for (double t = 0.001; t < dist - 5e-5; t += (t < dist - 0.02 ? 1e-3 : 2e-5)) {
      const Vec3 s = p + (t / dist) * (L - p);
      if (s.z() > ice.iceZ(s.x(), s.y())) return true;
    }
    return false;
  };
  int occluded = 0;
  for (size_t k = 0; k < sim.landmarks().size(); ++k) {
    const Vec3& L = sim.landmarks()[k];
    const Vec3 pc = pointInCamera(L, q, p, up);
    if (pc.z() <= 0.0 || (L - p).norm() > cp.max_range) continue;
    if (!cam.inImage(cam.project(Eigen::Vector2d(pc.x() / pc.z(), pc.y() / pc.z())))) continue;
    const bool reported = got.count(static_cast<long>(k)) > 0;
    EXPECT_EQ(reported, !blocked(L)) << "landmark " << k;
    occluded += !reported;
  }
  EXPECT_GT(occluded, 10);
  EXPECT_GT(got.size(), 10u);
}

TEST(CameraSimulator, PixelNoiseIsAppliedInPixels) {
  // Different focal lengths per axis and a distorted lens: the noise is sigma on the pixel (the
  // paper's implementation applied it in normalized units, ../shared/spec/NOTES.md), so the stored normalized
  // point mapped back through the lens is off the true pixel by N(0, sigma²) per axis.
  CameraSimParams cp;
  cp.pixel_noise = 1.5;
  dvio::CameraModel cam = distortedCamera();
  cam.fx = 460.0;
  cam.fy = 350.0;
  const dvio::Extrinsic ext = cameraInImu();
  const IceSurface ice(quickIce());
  const CameraSimulator sim(ice, cam, ext, cp, 8);
  std::mt19937_64 rng(42);
  double s[2] = {0.0, 0.0}, s2[2] = {0.0, 0.0};
  long n = 0;
  for (int k = 0; k < 40; ++k) {
    const Vec3 p(-5.0 + 1.5 * k, 0.5, 0.0);
    for (const auto& f : sim.observe(tiltedPose(), p, rng)) {
      const Vec3 pc = pointInCamera(sim.landmarks()[static_cast<size_t>(f.id)], tiltedPose(), p, ext);
      const Eigen::Vector2d d =
          cam.project(Eigen::Vector2d(f.u, f.v)) - cam.project(Eigen::Vector2d(pc.x() / pc.z(), pc.y() / pc.z()));
      const double e[2] = {d.x(), d.y()};  // pixels
      for (int a = 0; a < 2; ++a) {
        s[a] += e[a];
        s2[a] += e[a] * e[a];
      }
      ++n;
    }
  }
  ASSERT_GT(n, 1000);
  for (int a = 0; a < 2; ++a) {
    const double mean = s[a] / n, sd = std::sqrt(s2[a] / n - mean * mean);
    EXPECT_NEAR(sd, 1.5, 0.08 * 1.5) << (a == 0 ? "u" : "v");
    EXPECT_NEAR(mean, 0.0, 4.0 * 1.5 / std::sqrt(static_cast<double>(n))) << (a == 0 ? "u" : "v");
  }
}

TEST(CameraSimulator, LandmarksLieOnTheIceOutsideHoles) {
  IceSurfaceParams ip = quickIce();
  ip.holes = IceSurface::transectHoles(0.0, 0.0, 40.0, 10.0, 0.4);
  const IceSurface ice(ip);
  CameraSimParams cp;
  cp.landmark_x_min = -5.0;
  cp.landmark_x_max = 45.0;
  cp.landmark_y_min = -3.0;
  cp.landmark_y_max = 3.0;
  const CameraSimulator sim(ice, distortedCamera(), cameraInImu(), cp, 5);
  const double area = 50.0 * 6.0 - 1.0 - 4 * 3.141592653589793 * 0.16;
  EXPECT_NEAR(static_cast<double>(sim.landmarks().size()), cp.landmark_density * area,
              4.0 * std::sqrt(cp.landmark_density * area));
  for (const Vec3& L : sim.landmarks()) {
    ASSERT_EQ(L.z(), ice.iceZ(L.x(), L.y()));
    ASSERT_FALSE(ice.inHole(L.x(), L.y()));
    ASSERT_TRUE(L.x() >= -5.0 && L.x() <= 45.0 && L.y() >= -3.0 && L.y() <= 3.0);
  }
  const CameraSimulator again(ice, distortedCamera(), cameraInImu(), cp, 5);
  EXPECT_EQ(again.landmarks(), sim.landmarks());
}

TEST(CameraSimulator, InvalidParametersNameTheField) {
  const IceSurface ice(quickIce());
  CameraSimParams cp;
  cp.falloff = 1.5;
  try {
    CameraSimulator sim(ice, distortedCamera(), cameraInImu(), cp, 1);
    ADD_FAILURE() << "no error";
  } catch (const dvio::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("falloff"), std::string::npos) << e.what();
  }
  dvio::CameraModel bad = distortedCamera();
  bad.fx = 0.0;
  EXPECT_THROW(CameraSimulator(ice, bad, cameraInImu(), CameraSimParams{}, 1), dvio::InputError);
}

namespace {

/// FNV-1a over the pixels.
std::uint64_t imageHash(const cv::Mat& img) {
  std::uint64_t h = 1469598103934665603ULL;
  for (int v = 0; v < img.rows; ++v)
    for (int u = 0; u < img.cols; ++u) h = (h ^ img.at<std::uint8_t>(v, u)) * 1099511628211ULL;
  return h;
}

}  // namespace

// The renderer shades four pixels at a time (issue 16: 13.8 -> under 10 ms a frame on one thread).
// It evaluates the same float expressions in the same order as the one-pixel reference loop, so
// every image is the same byte for byte: rough and flat ice, distorted camera, holes and markers in
// view, motion blur, frames looking away from the ice, the bench_sim_render camera.
TEST(CameraSimulator, VectorizedShadingIsByteForByteTheScalarLoop) {
  IceSurfaceParams ip = quickIce();
  ip.holes = IceSurface::transectHoles(0.0, 0.0, 12.0);
  ip.markers = {SurfaceMarker{3.0, 0.5, 0.08, 0.01, 1.0}, SurfaceMarker{6.0, -0.4, 0.05, 0.01, 0.0}};
  IceSurfaceParams flat = quickIce();
  flat.roughness_amplitude = 0.0;
  flat.undulation_amplitude = 0.0;
  dvio::CameraModel pinhole;  // 808 x 620, no distortion
  std::uint64_t all = 1469598103934665603ULL;
  int frames = 0;
  for (const IceSurfaceParams& p : {ip, flat}) {
    const IceSurface ice(p);
    for (const dvio::CameraModel& cam : {distortedCamera(), pinhole}) {
      CameraSimParams fast, ref;
      ref.scalar_shading = true;
      CameraSimParams fast_blur = fast, ref_blur = ref;
      fast_blur.blur_samples = ref_blur.blur_samples = 3;
      const CameraSimulator a(ice, cam, cameraInImu(), fast, 7), b(ice, cam, cameraInImu(), ref, 7);
      const CameraSimulator ab(ice, cam, cameraInImu(), fast_blur, 7), bb(ice, cam, cameraInImu(), ref_blur, 7);
      for (int k = 0; k < 12; ++k) {
        const Quat q(dvio::rotationFromRpy((k % 3 - 1) * 6.0 * kDeg, (k % 4 - 1.5) * 4.0 * kDeg, k * 31.0 * kDeg));
        const Vec3 pos(-1.0 + 1.1 * k, 0.4 * std::sin(k), 0.3 * std::cos(0.7 * k) - (k == 5 ? 1.2 : 0.0));
        const cv::Mat fi = a.render(q, pos, static_cast<std::uint64_t>(k)), ri = b.render(q, pos, static_cast<std::uint64_t>(k));
        ASSERT_EQ(cv::norm(fi, ri, cv::NORM_INF), 0.0) << "frame " << k << ": " << cv::countNonZero(fi != ri) << " pixels differ";
        all = (all ^ imageHash(fi)) * 1099511628211ULL;
        ++frames;
        if (k % 4 == 0) {
          const dvio::StampedPose end{0.0, pos + Vec3(0.02, 0.01, 0.0), Quat(q * Quat(Eigen::AngleAxisd(0.01, Vec3::UnitZ())))};
          const cv::Mat fb = ab.render(q, pos, 3, &end), rb = bb.render(q, pos, 3, &end);
          ASSERT_EQ(cv::norm(fb, rb, cv::NORM_INF), 0.0) << "blurred frame " << k;
        }
      }
      // Looking down, away from the ice: ambient only, both ways.
      const Quat down(Eigen::AngleAxisd(3.141592653589793, Vec3::UnitX()));
      EXPECT_EQ(cv::norm(a.render(down, Vec3::Zero(), 1), b.render(down, Vec3::Zero(), 1), cv::NORM_INF), 0.0);
    }
  }
  EXPECT_EQ(frames, 48);
  EXPECT_NE(all, 1469598103934665603ULL);
}
