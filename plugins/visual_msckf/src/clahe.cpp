#include "visual_msckf/clahe.hpp"

#include <algorithm>
#include <cstring>
#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace dvio::visual {

Clahe::Clahe(double clip_limit, int tiles_x, int tiles_y) : clip_(clip_limit), tiles_x_(tiles_x), tiles_y_(tiles_y) {
  if (tiles_x_ < 1 || tiles_y_ < 1) throw std::invalid_argument("CLAHE needs at least one tile per axis");
}

void Clahe::apply(const cv::Mat& src, cv::Mat& dst) {
  if (src.type() != CV_8UC1) throw std::invalid_argument("CLAHE takes 8-bit single-channel images");
  const int W = src.cols, H = src.rows, tx = tiles_x_, ty = tiles_y_;
  if (W < tx || H < ty) throw std::invalid_argument("the image is smaller than the CLAHE tile grid");

  // Tiles as OpenCV lays them out: an image that does not divide into the tiles is extended (for
  // the histograms only) by tiles - size % tiles on *both* axes, reflected.
  const cv::Mat* lut_src = &src;
  if (W % tx != 0 || H % ty != 0) {
    cv::copyMakeBorder(src, ext_, 0, ty - H % ty, 0, tx - W % tx, cv::BORDER_REFLECT_101);
    lut_src = &ext_;
  }
  const int tw = lut_src->cols / tx, th = lut_src->rows / ty;
  const int tile_area = tw * th;
  const float lut_scale = 255.0f / static_cast<float>(tile_area);
  int clip = 0;
  if (clip_ > 0.0) clip = std::max(1, static_cast<int>(clip_ * tile_area / 256));

  // Histograms, clipping with redistribution, cumulative LUTs (CLAHE_CalcLut_Body).
  lut_.resize(static_cast<size_t>(tx) * static_cast<size_t>(ty) * 256);
  // Four partial histograms per tile, summed afterwards: the dim raw image puts neighbouring pixels
  // in the same bin, and one histogram would serialize on those increments.
  hist_.resize(static_cast<size_t>(tx) * 256 * 4);
  std::vector<int> sum_hist(256);
  for (int j = 0; j < ty; ++j) {
    std::fill(hist_.begin(), hist_.end(), 0);
    for (int y = j * th; y < (j + 1) * th; ++y) {
      const std::uint8_t* row = lut_src->ptr<std::uint8_t>(y);
      for (int i = 0; i < tx; ++i) {
        int* h = &hist_[static_cast<size_t>(i) * 1024];
        const std::uint8_t* p = row + i * tw;
        int x = 0;
        for (; x + 4 <= tw; x += 4) {
          ++h[p[x]];
          ++h[256 + p[x + 1]];
          ++h[512 + p[x + 2]];
          ++h[768 + p[x + 3]];
        }
        for (; x < tw; ++x) ++h[p[x]];
      }
    }
    for (int i = 0; i < tx; ++i) {
      const int* parts = &hist_[static_cast<size_t>(i) * 1024];
      int* h = sum_hist.data();
      for (int k = 0; k < 256; ++k) h[k] = parts[k] + parts[256 + k] + parts[512 + k] + parts[768 + k];
      if (clip > 0) {
        int clipped = 0;
        for (int k = 0; k < 256; ++k)
          if (h[k] > clip) {
            clipped += h[k] - clip;
            h[k] = clip;
          }
        const int batch = clipped / 256;
        int residual = clipped - batch * 256;
        for (int k = 0; k < 256; ++k) h[k] += batch;
        if (residual != 0) {
          const int step = std::max(256 / residual, 1);
          for (int k = 0; k < 256 && residual > 0; k += step, --residual) ++h[k];
        }
      }
      std::uint8_t* lut = &lut_[(static_cast<size_t>(j) * static_cast<size_t>(tx) + static_cast<size_t>(i)) * 256];
      int sum = 0;
      for (int k = 0; k < 256; ++k) {
        sum += h[k];
        lut[k] = cv::saturate_cast<std::uint8_t>(static_cast<float>(sum) * lut_scale);
      }
    }
  }

  // Per column: the pair of tiles it blends (pair p: tiles p-1 and p, clamped to the grid) and its
  // weights, exactly as CLAHE_Interpolation_Body computes them.
  if (cols_ != W || tile_w_ != tw) {
    x_pair_.resize(static_cast<size_t>(W));
    xa_.resize(static_cast<size_t>(W));
    xa1_.resize(static_cast<size_t>(W));
    const float inv_tw = 1.0f / static_cast<float>(tw);
    for (int x = 0; x < W; ++x) {
      const float txf = static_cast<float>(x) * inv_tw - 0.5f;
      const int t1 = cvFloor(txf);
      xa_[static_cast<size_t>(x)] = txf - static_cast<float>(t1);
      xa1_[static_cast<size_t>(x)] = 1.0f - xa_[static_cast<size_t>(x)];
      x_pair_[static_cast<size_t>(x)] = (std::min(t1 + 1, tx)) * 256;  // t1 >= -1
    }
    runs_.clear();
    for (int x = 0; x < W; ++x)
      if (runs_.empty() || runs_.back().pair != x_pair_[static_cast<size_t>(x)])
        runs_.push_back({x, x + 1, x_pair_[static_cast<size_t>(x)]});
      else
        runs_.back().x1 = x + 1;
    cols_ = W;
    tile_w_ = tw;
  }
  // The four LUT values a pixel blends, packed in one word per (tile row pair, tile column pair,
  // grey level): one table lookup per pixel instead of four.
  const int px = tx + 1;
  quad_.resize(static_cast<size_t>(ty + 1) * static_cast<size_t>(px) * 256);
  for (int q = 0; q <= ty; ++q) {
    const int r1 = std::max(q - 1, 0), r2 = std::min(q, ty - 1);
    for (int p = 0; p <= tx; ++p) {
      const int c1 = std::max(p - 1, 0), c2 = std::min(p, tx - 1);
      const std::uint8_t* l11 = &lut_[(static_cast<size_t>(r1) * static_cast<size_t>(tx) + static_cast<size_t>(c1)) * 256];
      const std::uint8_t* l12 = &lut_[(static_cast<size_t>(r1) * static_cast<size_t>(tx) + static_cast<size_t>(c2)) * 256];
      const std::uint8_t* l21 = &lut_[(static_cast<size_t>(r2) * static_cast<size_t>(tx) + static_cast<size_t>(c1)) * 256];
      const std::uint8_t* l22 = &lut_[(static_cast<size_t>(r2) * static_cast<size_t>(tx) + static_cast<size_t>(c2)) * 256];
      std::uint32_t* out = &quad_[(static_cast<size_t>(q) * static_cast<size_t>(px) + static_cast<size_t>(p)) * 256];
      for (int k = 0; k < 256; ++k)
        out[k] = static_cast<std::uint32_t>(l11[k]) | static_cast<std::uint32_t>(l12[k]) << 8 |
                 static_cast<std::uint32_t>(l21[k]) << 16 | static_cast<std::uint32_t>(l22[k]) << 24;
    }
  }

  // Bilinear blend of the four tiles' LUTs (CLAHE_Interpolation_Body, same float expression).
  if (dst.rows != H || dst.cols != W || dst.type() != CV_8UC1) dst.create(H, W, CV_8UC1);
  const float inv_th = 1.0f / static_cast<float>(th);
  for (int y = 0; y < H; ++y) {
    const float tyf = static_cast<float>(y) * inv_th - 0.5f;
    const int t1 = cvFloor(tyf);
    const float ya = tyf - static_cast<float>(t1), ya1 = 1.0f - ya;
    const std::uint32_t* qrow = &quad_[static_cast<size_t>(std::min(t1 + 1, ty)) * static_cast<size_t>(px) * 256];
    const std::uint8_t* s = src.ptr<std::uint8_t>(y);
    std::uint8_t* d = dst.ptr<std::uint8_t>(y);
    const float* wa = xa_.data();
    const float* wa1 = xa1_.data();
    // Runs of columns that blend the same pair of tiles: one table per run.
    for (const Run& run : runs_) {
      const std::uint32_t* q = qrow + run.pair;
      int x = run.x0;
#if CV_SIMD128
      const cv::v_uint32x4 mask = cv::v_setall_u32(0xFFu);
      const cv::v_float32x4 vya = cv::v_setall_f32(ya), vya1 = cv::v_setall_f32(ya1);
      for (; x + 4 <= run.x1; x += 4) {
        const cv::v_uint32x4 v(q[s[x]], q[s[x + 1]], q[s[x + 2]], q[s[x + 3]]);
        const cv::v_float32x4 l11 = cv::v_cvt_f32(cv::v_reinterpret_as_s32(v & mask));
        const cv::v_float32x4 l12 = cv::v_cvt_f32(cv::v_reinterpret_as_s32((v >> 8) & mask));
        const cv::v_float32x4 l21 = cv::v_cvt_f32(cv::v_reinterpret_as_s32((v >> 16) & mask));
        const cv::v_float32x4 l22 = cv::v_cvt_f32(cv::v_reinterpret_as_s32(v >> 24));
        const cv::v_float32x4 a1 = cv::v_load(wa1 + x), a = cv::v_load(wa + x);
        // (l11 * xa1 + l12 * xa) * ya1 + (l21 * xa1 + l22 * xa) * ya, unfused, as OpenCV evaluates it.
        const cv::v_float32x4 top = l11 * a1 + l12 * a, bot = l21 * a1 + l22 * a;
        const cv::v_int32x4 r = cv::v_round(top * vya1 + bot * vya);
        const cv::v_int16x8 r16 = cv::v_pack(r, r);
        const std::uint32_t four = cv::v_reinterpret_as_u32(cv::v_pack_u(r16, r16)).get0();
        std::memcpy(d + x, &four, 4);
      }
#endif
      for (; x < run.x1; ++x) {
        const std::uint32_t v = q[s[x]];
        const float l11 = static_cast<float>(v & 0xFFu), l12 = static_cast<float>((v >> 8) & 0xFFu);
        const float l21 = static_cast<float>((v >> 16) & 0xFFu), l22 = static_cast<float>(v >> 24);
        const float res = (l11 * wa1[x] + l12 * wa[x]) * ya1 + (l21 * wa1[x] + l22 * wa[x]) * ya;
        d[x] = cv::saturate_cast<std::uint8_t>(res);
      }
    }
  }
}

}  // namespace dvio::visual
