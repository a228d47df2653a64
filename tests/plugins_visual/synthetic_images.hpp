// Synthetic test images: a speckle texture of Gaussian blobs (like the bright and dark spots of an
// ice underside) whose blobs can be moved by a known sub-pixel amount, exactly.
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

namespace dvio::visual::testing {

struct Blob {
  double x, y;  ///< centre, px
  double s;     ///< standard deviation, px
  double a;     ///< amplitude, gray levels (signed)
};

inline std::vector<Blob> makeBlobs(cv::Size size, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(-20.0, size.width + 20.0), uy(-20.0, size.height + 20.0),
      us(1.5, 4.0), ua(40.0, 110.0);
  std::bernoulli_distribution sign(0.5);
  std::vector<Blob> b(static_cast<size_t>(n));
  for (auto& x : b) x = {ux(rng), uy(rng), us(rng), sign(rng) ? ua(rng) : -ua(rng)};
  return b;
}

/// Renders the blobs, each displaced by move(blob) (default none), on a mid-gray background.
inline cv::Mat renderBlobs(cv::Size size, const std::vector<Blob>& blobs,
                           const std::function<cv::Point2d(const Blob&)>& move = nullptr) {
  cv::Mat1f acc(size, 128.0f);
  for (const auto& b : blobs) {
    cv::Point2d c(b.x, b.y);
    if (move) c += move(b);
    const int r = static_cast<int>(std::ceil(3.5 * b.s));
    const int x0 = std::max(0, static_cast<int>(std::floor(c.x)) - r), x1 = std::min(size.width - 1, static_cast<int>(c.x) + r);
    const int y0 = std::max(0, static_cast<int>(std::floor(c.y)) - r), y1 = std::min(size.height - 1, static_cast<int>(c.y) + r);
    const double k = -0.5 / (b.s * b.s);
    for (int y = y0; y <= y1; ++y) {
      float* row = acc.ptr<float>(y);
      const double dy2 = (y - c.y) * (y - c.y);
      for (int x = x0; x <= x1; ++x) row[x] += static_cast<float>(b.a * std::exp(k * ((x - c.x) * (x - c.x) + dy2)));
    }
  }
  cv::Mat out;
  acc.convertTo(out, CV_8U);  // rounds and saturates
  return out;
}

}  // namespace dvio::visual::testing
