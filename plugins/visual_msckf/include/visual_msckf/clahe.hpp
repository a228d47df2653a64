// Contrast-limited adaptive histogram equalization for the front end (issue 16: CLAHE was ~30 % of
// the front end's instructions in OpenCV 4.6's scalar interpolation loop).  The output is
// byte for byte OpenCV's cv::CLAHE (createCLAHE(clip, Size(tiles, tiles))->apply) on 8-bit
// single-channel images: the same tile layout (an image not divisible into the tiles is extended
// with BORDER_REFLECT_101 by `tiles - size % tiles` on each axis for the histograms, as OpenCV
// does), the same clipping and redistribution, the same LUT rounding and the same float
// interpolation evaluated in the same order, four pixels at a time with OpenCV's universal
// intrinsics (tests/plugins_visual: FrontEndClahe.MatchesOpenCvByteForByte).
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

namespace dvio::visual {

class Clahe {
 public:
  Clahe(double clip_limit, int tiles_x, int tiles_y);

  /// dst = CLAHE(src); src CV_8UC1 (any size with at least one pixel per tile and axis).  dst is
  /// (re)allocated only when its size or type differs, so it may be a ROI of a larger buffer.
  void apply(const cv::Mat& src, cv::Mat& dst);

 private:
  double clip_;
  int tiles_x_, tiles_y_;
  cv::Mat ext_;                      ///< the image extended to a multiple of the tiles
  std::vector<std::uint8_t> lut_;    ///< tiles_y * tiles_x LUTs of 256 entries
  std::vector<int> hist_;            ///< one tile row's histograms, four partial ones per tile
  std::vector<std::uint32_t> quad_;  ///< per (tile row, tile column) pair: 4 LUT values packed
  std::vector<int> x_pair_;          ///< per column: the tile-column pair's offset in a quad_ row
  struct Run {
    int x0, x1, pair;                ///< columns [x0, x1) blend tile-column pair `pair` (offset)
  };
  std::vector<Run> runs_;
  std::vector<float> xa_, xa1_;      ///< per column: interpolation weights
  int cols_ = -1;                    ///< image width the per-column tables were built for
  int tile_w_ = 0;
};

}  // namespace dvio::visual
