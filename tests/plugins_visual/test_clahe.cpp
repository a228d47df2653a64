// The front end's CLAHE (visual_msckf/clahe.hpp) against OpenCV's: byte for byte on every image
// size (divisible into the tiles or not), tile grid and clip limit the front end can be given.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <random>

#include "synthetic_images.hpp"
#include "visual_msckf/clahe.hpp"

using dvio::visual::Clahe;

namespace {

/// Speckle texture under an uneven illumination ramp (the kind of image CLAHE is used on), plus a
/// flat patch and a saturated patch so that clipping and the extreme LUT entries are exercised.
cv::Mat testImage(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  cv::Mat noise(h, w, CV_8UC1);
  cv::randu(noise, 0, 256);
  cv::Mat blurred;
  cv::GaussianBlur(noise, blurred, cv::Size(0, 0), 1.5);
  cv::Mat img(h, w, CV_8UC1);
  std::uniform_real_distribution<double> u(0.2, 1.0);
  const double gx = u(rng), gy = u(rng);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double ramp = 0.15 + 0.85 * (gx * x / std::max(1, w - 1) + gy * y / std::max(1, h - 1)) / (gx + gy);
      img.at<uchar>(y, x) = cv::saturate_cast<uchar>(20.0 + ramp * (blurred.at<uchar>(y, x) - 40.0) * 1.6);
    }
  if (w >= 8 && h >= 8) {
    img(cv::Rect(0, 0, w / 4, h / 4)).setTo(77);
    img(cv::Rect(w - w / 4, h - h / 4, w / 4, h / 4)).setTo(255);
  }
  return img;
}

cv::Mat opencvClahe(const cv::Mat& src, double clip, int tiles) {
  cv::Mat out;
  cv::createCLAHE(clip, cv::Size(tiles, tiles))->apply(src, out);
  return out;
}

}  // namespace

TEST(FrontEndClahe, MatchesOpenCvByteForByte) {
  const int sizes[][2] = {{808, 620}, {640, 480}, {1616, 1240}, {752, 480}, {37, 23}, {101, 77}, {8, 8}, {333, 9}};
  const double clips[] = {10.0, 2.0, 40.0, 0.0};
  const int tiles[] = {8, 1, 3, 5};
  unsigned seed = 1;
  int compared = 0;
  for (const auto& sz : sizes)
    for (double clip : clips)
      for (int t : tiles) {
        if (sz[0] < t || sz[1] < t) continue;
        const cv::Mat img = testImage(sz[0], sz[1], seed++);
        Clahe mine(clip, t, t);
        cv::Mat out;
        mine.apply(img, out);
        const cv::Mat ref = opencvClahe(img, clip, t);
        ASSERT_EQ(out.size(), ref.size());
        ASSERT_EQ(out.type(), ref.type());
        EXPECT_EQ(cv::norm(out, ref, cv::NORM_INF), 0.0)
            << sz[0] << "x" << sz[1] << " clip " << clip << " tiles " << t << ": "
            << cv::countNonZero(out != ref) << " pixels differ";
        ++compared;
      }
  EXPECT_GT(compared, 100);
}

TEST(FrontEndClahe, ReusesTheObjectAcrossSizesAndWritesIntoARoi) {
  Clahe clahe(10.0, 8, 8);
  cv::Mat out;
  for (const auto& sz : {cv::Size(808, 620), cv::Size(400, 300), cv::Size(808, 620)}) {
    const cv::Mat img = testImage(sz.width, sz.height, static_cast<unsigned>(sz.width));
    clahe.apply(img, out);
    EXPECT_EQ(cv::norm(out, opencvClahe(img, 10.0, 8), cv::NORM_INF), 0.0) << sz;
  }
  // Into the interior of a larger buffer (the front end's padded pyramid base): the buffer is
  // not reallocated and nothing outside the ROI is written.
  const cv::Mat img = testImage(808, 620, 5);
  cv::Mat padded(620 + 32, 808 + 32, CV_8UC1, cv::Scalar(9));
  cv::Mat roi = padded(cv::Rect(16, 16, 808, 620));
  const uchar* data = padded.data;
  clahe.apply(img, roi);
  EXPECT_EQ(padded.data, data);
  EXPECT_EQ(roi.data, padded.ptr(16) + 16);
  EXPECT_EQ(cv::norm(roi, opencvClahe(img, 10.0, 8), cv::NORM_INF), 0.0);
  cv::Mat outside = padded.clone();
  outside(cv::Rect(16, 16, 808, 620)).setTo(9);
  EXPECT_EQ(cv::countNonZero(outside != 9), 0);
}

TEST(FrontEndClahe, RejectsWhatItCannotEqualize) {
  EXPECT_THROW(Clahe(10.0, 0, 8), std::invalid_argument);
  Clahe c(10.0, 8, 8);
  cv::Mat out;
  EXPECT_THROW(c.apply(cv::Mat(20, 20, CV_8UC3, cv::Scalar::all(0)), out), std::invalid_argument);
  EXPECT_THROW(c.apply(cv::Mat(20, 20, CV_16UC1, cv::Scalar::all(0)), out), std::invalid_argument);
  EXPECT_THROW(c.apply(cv::Mat(4, 20, CV_8UC1, cv::Scalar::all(0)), out), std::invalid_argument);
}
