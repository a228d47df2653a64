// Image front end on synthetic images with known motion (paper §V: CLAHE + KLT + RANSAC).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <set>

#include "synthetic_images.hpp"
#include "visual_msckf/klt_front_end.hpp"

using namespace dvio;
using namespace dvio::visual;
using dvio::visual::testing::Blob;
using dvio::visual::testing::makeBlobs;
using dvio::visual::testing::renderBlobs;

namespace {

CameraModel camera808() {
  CameraModel c;
  c.width = 808;
  c.height = 620;
  c.fx = c.fy = 400.0;
  c.cx = 403.5;
  c.cy = 309.5;
  return c;
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * (v.size() - 1))];
}

const cv::Size kSize(808, 620);

}  // namespace

TEST(FrontEnd, DetectionFillsTheGridWithMinimumDistance) {
  FrontEndOptions o;
  KltFrontEnd fe(camera808(), o);
  const auto& pts = fe.process(renderBlobs(kSize, makeBlobs(kSize, 5000, 1)));
  ASSERT_EQ(static_cast<int>(pts.size()), o.max_features);
  EXPECT_EQ(fe.lastStats().detected, o.max_features);
  double dmin = 1e9;
  for (size_t i = 0; i < pts.size(); ++i)
    for (size_t j = i + 1; j < pts.size(); ++j) dmin = std::min(dmin, cv::norm(pts[i].px - pts[j].px));
  EXPECT_GE(dmin, o.min_distance_px - 0.5);  // the mask works on rounded pixels
  // No grid cell above its quota, every cell used.
  const int quota = (o.max_features + 14) / 15;
  std::vector<int> cell(15, 0);
  for (const auto& p : pts) {
    const int cx = std::min(4, static_cast<int>(p.px.x) / (808 / 5)), cy = std::min(2, static_cast<int>(p.px.y) / (620 / 3));
    ++cell[static_cast<size_t>(cy * 5 + cx)];
  }
  for (int c : cell) {
    EXPECT_LE(c, quota);
    EXPECT_GT(c, quota / 2);
  }
  std::set<long> ids;
  for (const auto& p : pts) ids.insert(p.id);
  EXPECT_EQ(ids.size(), pts.size());
}

TEST(FrontEnd, KltRecoversAKnownSubpixelShift) {
  FrontEndOptions o;
  o.clahe = false;  // CLAHE's fixed tiles are not shift invariant; tested separately
  KltFrontEnd fe(camera808(), o);
  const auto blobs = makeBlobs(kSize, 5000, 2);
  const cv::Point2d shift(2.37, -1.61);
  fe.process(renderBlobs(kSize, blobs));
  const auto& pts = fe.process(renderBlobs(kSize, blobs, [&](const Blob&) { return shift; }));
  std::vector<double> err;
  for (const auto& p : pts) {
    if (p.age == 0) continue;
    err.push_back(cv::norm(cv::Point2d(p.px - p.prev_px) - shift));
  }
  ASSERT_GT(err.size(), 200u);
  EXPECT_GE(fe.lastStats().kept, 0.9 * fe.lastStats().previous);
  EXPECT_LT(percentile(err, 0.5), 0.03);
  EXPECT_LT(percentile(err, 0.95), 0.1);
}

TEST(FrontEnd, KltWithClaheStillTracksTheShift) {
  FrontEndOptions o;  // defaults: CLAHE clip 10, 8x8 tiles
  KltFrontEnd fe(camera808(), o);
  const auto blobs = makeBlobs(kSize, 5000, 3);
  const cv::Point2d shift(-3.2, 0.45);
  fe.process(renderBlobs(kSize, blobs));
  const auto& pts = fe.process(renderBlobs(kSize, blobs, [&](const Blob&) { return shift; }));
  std::vector<double> err;
  for (const auto& p : pts)
    if (p.age > 0) err.push_back(cv::norm(cv::Point2d(p.px - p.prev_px) - shift));
  ASSERT_GT(err.size(), 200u);
  EXPECT_LT(percentile(err, 0.5), 0.1);
}

TEST(FrontEnd, RansacRemovesInjectedOutliers) {
  // The camera translates along x over an uneven (non-planar) surface, so the image moves
  // horizontally by a disparity d(x, y) that is not affine in the pixel (an affine one would be a
  // plane, for which the fundamental matrix is not unique); epipolar lines are horizontal.  Blobs
  // inside six patches also move 5 px vertically, like bubbles drifting: KLT tracks them, the
  // epipolar constraint does not hold, RANSAC must drop them.
  FrontEndOptions o;
  o.clahe = false;
  KltFrontEnd fe(camera808(), o);
  const auto blobs = makeBlobs(kSize, 5000, 4);
  std::vector<cv::Rect> patches;
  for (int i = 0; i < 6; ++i) patches.emplace_back(60 + 120 * i, 80 + 70 * (i % 3) * 2, 70, 70);
  auto inPatch = [&](double x, double y, int margin) {
    for (const auto& r : patches)
      if (x >= r.x - margin && x < r.x + r.width + margin && y >= r.y - margin && y < r.y + r.height + margin) return true;
    return false;
  };
  auto d = [](double x, double y) {
    return 2.5 + 1.5 * std::sin(2.0 * M_PI * y / 620.0) + std::cos(3.0 * M_PI * x / 808.0);
  };
  fe.process(renderBlobs(kSize, blobs));
  const auto& pts = fe.process(renderBlobs(kSize, blobs, [&](const Blob& b) {
    return inPatch(b.x, b.y, 0) ? cv::Point2d(d(b.x, b.y), 5.0) : cv::Point2d(d(b.x, b.y), 0.0);
  }));
  const FrontEndStats st = fe.lastStats();
  for (const auto& p : pts) {
    if (p.age == 0) continue;
    const cv::Point2f m = p.px - p.prev_px;
    EXPECT_LT(std::abs(m.y), 1.0) << "a track with vertical motion survived at " << p.prev_px;
    EXPECT_FALSE(inPatch(p.prev_px.x, p.prev_px.y, -8)) << "an outlier survived at " << p.prev_px;
    // Along the epipolar line the disparity varies by up to ~0.2 px across a KLT window (blobs
    // overlap with different disparities); RANSAC cannot and need not see that.
    EXPECT_NEAR(m.x, d(p.prev_px.x, p.prev_px.y), 0.6);
  }
  EXPECT_LT(st.inliers, st.fb);        // RANSAC dropped something
  EXPECT_GT(st.inliers, 0.85 * st.fb);  // ... but not the consistent majority
}

TEST(FrontEnd, ForwardBackwardCheckDropsTracksIntoAFeaturelessRegion) {
  FrontEndOptions o;
  o.clahe = false;
  KltFrontEnd fe(camera808(), o);
  const auto blobs = makeBlobs(kSize, 5000, 5);
  fe.process(renderBlobs(kSize, blobs));
  cv::Mat next = renderBlobs(kSize, blobs, [](const Blob&) { return cv::Point2d(1.5, 1.0); });
  const cv::Rect hole(300, 200, 200, 180);  // e.g. the dark deployment hole
  next(hole).setTo(20);
  const auto& pts = fe.process(next);
  int inside = 0;
  for (const auto& p : pts)
    if (p.age > 0 && p.prev_px.x > hole.x + 10 && p.prev_px.x < hole.x + hole.width - 10 && p.prev_px.y > hole.y + 10 &&
        p.prev_px.y < hole.y + hole.height - 10)
      ++inside;
  EXPECT_EQ(inside, 0);
  EXPECT_LT(fe.lastStats().fb, fe.lastStats().previous);
}

TEST(FrontEnd, UndistortedCoordinatesRoundTripThroughTheCamera) {
  CameraModel cam = camera808();
  cam.dist = {-0.21, 0.04, 8e-4, -5e-4};
  KltFrontEnd fe(cam, FrontEndOptions{});
  const auto& pts = fe.process(renderBlobs(kSize, makeBlobs(kSize, 5000, 6)));
  ASSERT_FALSE(pts.empty());
  for (const auto& p : pts) {
    const Eigen::Vector2d px = cam.project(p.uv);
    EXPECT_NEAR(px.x(), p.px.x, 1e-3);
    EXPECT_NEAR(px.y(), p.px.y, 1e-3);
  }
}

TEST(FrontEnd, DownsamplingScalesTheIntrinsics) {
  CameraModel full = camera808();
  full.width = 1616;
  full.height = 1240;
  full.fx = full.fy = 800.0;
  full.cx = 807.5;
  full.cy = 619.5;
  FrontEndOptions o;
  o.downsample = 0.5;
  KltFrontEnd fe(full, o);
  EXPECT_EQ(fe.trackingCamera().width, 808);
  EXPECT_DOUBLE_EQ(fe.trackingCamera().fx, 400.0);
  const cv::Size big(1616, 1240);
  const auto blobs = makeBlobs(big, 8000, 7);
  fe.process(renderBlobs(big, blobs));
  const auto& pts = fe.process(renderBlobs(big, blobs, [](const Blob&) { return cv::Point2d(4.0, -2.0); }));
  ASSERT_GT(pts.size(), 100u);
  std::vector<double> err;
  for (const auto& p : pts) {
    EXPECT_LT(p.px.x, 808.f);
    // The normalized coordinates are those of the full-resolution camera: pixel centres map as
    // (x + 0.5) / s - 0.5.
    const Eigen::Vector2d px_full = full.project(p.uv);
    EXPECT_NEAR(px_full.x(), (p.px.x + 0.5) / 0.5 - 0.5, 1e-3);
    EXPECT_NEAR(px_full.y(), (p.px.y + 0.5) / 0.5 - 0.5, 1e-3);
    if (p.age > 0) err.push_back(cv::norm(cv::Point2d(p.px - p.prev_px) - cv::Point2d(2.0, -1.0)));
  }
  EXPECT_LT(percentile(err, 0.5), 0.1);  // a 4 px shift at full size is 2 px tracked
}

TEST(FrontEnd, ColourAndSixteenBitImagesGiveTheSameFeatures) {
  const cv::Mat gray = renderBlobs(kSize, makeBlobs(kSize, 5000, 8));
  cv::Mat bgr, gray16;
  cv::cvtColor(gray, bgr, cv::COLOR_GRAY2BGR);
  gray.convertTo(gray16, CV_16U, 256.0);
  KltFrontEnd a(camera808(), FrontEndOptions{}), b(camera808(), FrontEndOptions{}), c(camera808(), FrontEndOptions{});
  const auto pa = a.process(gray), pb = b.process(bgr), pc = c.process(gray16);
  ASSERT_EQ(pa.size(), pb.size());
  ASSERT_EQ(pa.size(), pc.size());
  for (size_t i = 0; i < pa.size(); ++i) {
    EXPECT_EQ(pa[i].px, pb[i].px);
    EXPECT_EQ(pa[i].px, pc[i].px);
  }
}

TEST(FrontEnd, RejectsAnImageOfTheWrongSize) {
  KltFrontEnd fe(camera808(), FrontEndOptions{});
  EXPECT_THROW(fe.process(cv::Mat(480, 640, CV_8UC1, cv::Scalar(0))), std::invalid_argument);
  EXPECT_THROW(fe.process(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(fe.process(cv::Mat(620, 808, CV_32FC1, cv::Scalar(0))), std::invalid_argument);
}

TEST(FrontEnd, LostTracksAreReplacedWithFreshIds) {
  KltFrontEnd fe(camera808(), FrontEndOptions{});
  const auto first = fe.process(renderBlobs(kSize, makeBlobs(kSize, 5000, 9)));
  long max_id = 0;
  for (const auto& p : first) max_id = std::max(max_id, p.id);
  fe.process(cv::Mat(kSize, CV_8UC1, cv::Scalar(128)));  // blank: every track lost, nothing to detect
  EXPECT_EQ(fe.points().size(), 0u);
  const auto& again = fe.process(renderBlobs(kSize, makeBlobs(kSize, 5000, 10)));
  ASSERT_FALSE(again.empty());
  for (const auto& p : again) {
    EXPECT_GT(p.id, max_id);
    EXPECT_EQ(p.age, 0);
  }
}

// Issue 17: a minimum distance larger than the image (up to 1e308, inf, or NaN) must neither hang
// in cv::circle nor overflow lround.  A distance beyond the image diagonal leaves room for exactly
// one feature, with either detector, also while tracking.
TEST(FrontEnd, HugeMinimumDistanceKeepsOneFeature) {
  const auto blobs = makeBlobs(kSize, 5000, 12);
  const cv::Mat f0 = renderBlobs(kSize, blobs, [](const Blob&) { return cv::Point2d(0.0, 0.0); });
  const cv::Mat f1 = renderBlobs(kSize, blobs, [](const Blob&) { return cv::Point2d(1.5, 0.5); });
  for (const char* detector : {"fast", "shi_tomasi"}) {
    for (double d : {1e4, 1e9, 1e308, std::numeric_limits<double>::infinity()}) {
      FrontEndOptions o;
      o.detector = detector;
      o.min_distance_px = d;
      KltFrontEnd fe(camera808(), o);
      EXPECT_EQ(fe.process(f0).size(), 1u) << detector << " " << d;
      EXPECT_EQ(fe.process(f1).size(), 1u) << detector << " " << d;
      EXPECT_EQ(fe.lastStats().kept, 1) << detector << " " << d;
    }
  }
}

// A distance the image can hold many times is honoured exactly (to the pixel rounding of the
// mask), and a value below one pixel or NaN behaves as one pixel.
TEST(FrontEnd, LargeAndTinyMinimumDistances) {
  const cv::Mat img = renderBlobs(kSize, makeBlobs(kSize, 5000, 13));
  FrontEndOptions o;
  o.min_distance_px = 150.0;
  KltFrontEnd fe(camera808(), o);
  const auto& pts = fe.process(img);
  ASSERT_GE(pts.size(), 6u);  // 808 x 620 holds at least 5 x 4 discs' centres 150 px apart
  for (size_t i = 0; i < pts.size(); ++i)
    for (size_t j = i + 1; j < pts.size(); ++j) EXPECT_GE(cv::norm(pts[i].px - pts[j].px), 150.0 - 1.0);
  FrontEndOptions one = FrontEndOptions{}, tiny = one, nan = one;
  one.min_distance_px = 1.0;
  tiny.min_distance_px = 1e-300;
  nan.min_distance_px = std::numeric_limits<double>::quiet_NaN();
  KltFrontEnd a(camera808(), one), b(camera808(), tiny), c(camera808(), nan);
  const auto pa = a.process(img), pb = b.process(img), pc = c.process(img);
  ASSERT_EQ(pa.size(), pb.size());
  ASSERT_EQ(pa.size(), pc.size());
  for (size_t i = 0; i < pa.size(); ++i) {
    EXPECT_EQ(pa[i].px, pb[i].px);
    EXPECT_EQ(pa[i].px, pc[i].px);
  }
}

// Shi-Tomasi detection honours the same mask as FAST (goodFeaturesToTrack searches where its mask
// is non-zero, the complement of the exclusion discs): it fills the frame, keeps the minimum
// distance and stays off the KLT border.
TEST(FrontEnd, ShiTomasiDetectionFillsTheFrameWithMinimumDistance) {
  FrontEndOptions o;
  o.detector = "shi_tomasi";
  KltFrontEnd fe(camera808(), o);
  const auto& pts = fe.process(renderBlobs(kSize, makeBlobs(kSize, 5000, 14)));
  EXPECT_GE(static_cast<int>(pts.size()), o.max_features * 9 / 10);
  const float border = static_cast<float>(o.klt_window / 2 + 1) - 0.5f;
  for (size_t i = 0; i < pts.size(); ++i) {
    EXPECT_GE(pts[i].px.x, border);
    EXPECT_GE(pts[i].px.y, border);
    EXPECT_LE(pts[i].px.x, 808.0f - border);
    EXPECT_LE(pts[i].px.y, 620.0f - border);
    for (size_t j = i + 1; j < pts.size(); ++j) EXPECT_GE(cv::norm(pts[i].px - pts[j].px), o.min_distance_px - 1.0);
  }
}
