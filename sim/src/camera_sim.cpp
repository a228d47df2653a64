// Upward camera of the icewater scenario (PRODUCT.md §6): renders the IceSurface that the DVL
// beams hit, or projects landmarks fixed on it (the paper's Eq. 7 measurement model).
#include "dvio/sim/camera_sim.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <opencv2/core/hal/intrin.hpp>
#include <string>

#include "dvio/error.hpp"
#include "ice_surface_impl.hpp"

namespace dvio::sim {

using detail::fastFloor;

struct CameraSimulator::Tables {
  int width = 0, height = 0;
  // Unit ray of every pixel in C (structure of arrays); rz = 0 marks a pixel outside the region
  // where the distortion model can be inverted.  Undistortion is done once, at the first render()
  // (features mode never needs it), not per frame.
  mutable std::once_flag rays_once;
  mutable std::vector<float> rx, ry, rz;
  mutable std::vector<float> lamp_angle;  ///< off-axis part of the lamp factor per pixel
  std::vector<Vec3> border_rays;          ///< unit rays sampled along the image border (footprints)
  double r_fold = std::numeric_limits<double>::infinity();  ///< radial distortion folds beyond |n|
  void buildRays(const CameraModel& cam, double falloff) const;
  // Landmarks binned on a grid (CSR), for observe().
  double grid_x0 = 0.0, grid_y0 = 0.0, grid_cell = 1.0;
  int grid_nx = 0, grid_ny = 0;
  std::vector<int> cell_start, cell_items;
  // Inverse normal CDF at (k + 0.5) / kNoiseLevels: image noise by table lookup from 12 hash bits.
  static constexpr int kNoiseBits = 12, kNoiseLevels = 1 << kNoiseBits;
  std::vector<float> normal_icdf;
};

namespace {

void require(bool ok, const char* field, const std::string& rule, double value) {
  if (!ok) throw InputError(fmt::format("camera simulator: field '{}' must be {} (got {}).", field, rule, value));
}

void validate(const CameraModel& c, const CameraSimParams& p) {
  require(c.width > 0 && c.width <= 16384, "camera.width", "in [1, 16384]", c.width);
  require(c.height > 0 && c.height <= 16384, "camera.height", "in [1, 16384]", c.height);
  require(std::isfinite(c.fx) && c.fx > 0.0, "camera.fx", "> 0", c.fx);
  require(std::isfinite(c.fy) && c.fy > 0.0, "camera.fy", "> 0", c.fy);
  require(std::isfinite(c.cx) && std::isfinite(c.cy), "camera.cx/cy", "finite", std::isfinite(c.cx) ? c.cy : c.cx);
  for (double k : c.dist) require(std::isfinite(k), "camera.distortion", "finite", k);
  require(std::isfinite(p.rate) && p.rate > 0.0, "rate", "> 0", p.rate);
  require(std::isfinite(p.pixel_noise) && p.pixel_noise >= 0.0, "pixel_noise", ">= 0", p.pixel_noise);
  require(std::isfinite(p.image_noise) && p.image_noise >= 0.0, "image_noise", ">= 0", p.image_noise);
  require(p.falloff >= 0.0 && p.falloff < 1.0, "falloff", "in [0, 1)", p.falloff);
  require(std::isfinite(p.exposure) && p.exposure >= 0.0, "exposure", ">= 0", p.exposure);
  require(p.blur_samples >= 0 && p.blur_samples <= 64, "blur_samples", "in [0, 64]", p.blur_samples);
  require(std::isfinite(p.landmark_density) && p.landmark_density >= 0.0, "landmark_density", ">= 0",
          p.landmark_density);
  require(std::isfinite(p.max_range) && p.max_range > 0.0, "max_range", "> 0", p.max_range);
  require(std::isfinite(p.gain) && p.gain >= 0.0, "gain", ">= 0", p.gain);
  require(std::isfinite(p.ambient) && p.ambient >= 0.0 && p.ambient <= 255.0, "ambient", "in [0, 255]", p.ambient);
  require(std::isfinite(p.reference_range) && p.reference_range > 0.0, "reference_range", "> 0",
          p.reference_range);
  require(p.landmark_x_max > p.landmark_x_min, "landmark_x_max", "> landmark_x_min", p.landmark_x_max);
  require(p.landmark_y_max > p.landmark_y_min, "landmark_y_max", "> landmark_y_min", p.landmark_y_max);
  const double n = p.landmark_density * (p.landmark_x_max - p.landmark_x_min) * (p.landmark_y_max - p.landmark_y_min);
  require(n <= 5e7, "landmark_density", "small enough for at most 5e7 landmarks over the area", p.landmark_density);
}

/// Undistorted normalized coordinates of pixel (u, v) by the camera model (CameraModel::undistort).
/// False when it does not converge or the point lies beyond the fold radius (no ray for this pixel).
bool undistortPixel(const CameraModel& c, double r_fold, double u, double v, double& nx, double& ny) {
  Eigen::Vector2d n;
  const bool ok = c.undistort(Eigen::Vector2d(u, v), n, r_fold);
  nx = n.x();
  ny = n.y();
  return ok;
}

double normalCdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

/// Footprint of a camera pose on the ice slab [z_min, z_max]: the bounding box of the border rays'
/// points between the two planes (the central projection maps the image's interior inside its
/// border).  Empty when no pixel can see the ice.
struct Box {
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0;
  double x1 = -std::numeric_limits<double>::infinity(), y1 = x1;
  void add(double x, double y) {
    x0 = std::min(x0, x);
    y0 = std::min(y0, y);
    x1 = std::max(x1, x);
    y1 = std::max(y1, y);
  }
  bool empty() const { return !(x1 >= x0 && y1 >= y0); }
};

/// Adds to `box` where a camera at o with rotation R_CtoG can see the ice slab [z_min, z_max]
/// within max_range.  When a border ray misses the slab or is cut by max_range the box becomes
/// the whole max_range square around the camera (conservative).
void addFootprint(Box& box, const std::vector<Vec3>& border_rays, const Mat3& R_CtoG, const Vec3& o, double z_min,
                  double z_max, double max_range) {
  bool clipped = false;
  for (const Vec3& rc : border_rays) {
    const Vec3 d = R_CtoG * rc;
    if (d.z() <= 1e-6) {
      clipped = true;
      continue;
    }
    const double t1 = std::max(0.0, (z_min - o.z()) / d.z()), t2 = (z_max - o.z()) / d.z();
    if (t2 < 0.0 || t1 > max_range) continue;
    if (t2 > max_range) clipped = true;
    for (double t : {t1, std::min(t2, max_range)}) box.add(o.x() + t * d.x(), o.y() + t * d.y());
  }
  if (clipped) {
    box.add(o.x() - max_range, o.y() - max_range);
    box.add(o.x() + max_range, o.y() + max_range);
  }
}

}  // namespace

// ---- construction -------------------------------------------------------------------------------

CameraSimulator::CameraSimulator(const IceSurface& ice, const CameraModel& cam, const Extrinsic& imu_T_cam,
                                 const CameraSimParams& p, std::uint64_t seed)
    : ice_(ice), cam_(cam), imu_T_cam_(imu_T_cam), p_(p), seed_(seed) {
  validate(cam_, p_);
  imu_T_cam_.q.normalize();
  auto T = std::make_shared<Tables>();
  const int W = cam_.width, H = cam_.height;
  T->width = W;
  T->height = H;
  T->r_fold = cam_.foldRadius();
  // Border samples every 8 px plus the corners; where the distortion cannot be inverted the
  // outermost valid ray, walking towards the principal point, stands in for the border.
  const auto addBorder = [&](int u, int v) {
    const int uc = std::clamp(static_cast<int>(cam_.cx), 0, W - 1), vc = std::clamp(static_cast<int>(cam_.cy), 0, H - 1);
    for (int k = 0; k < 4096; ++k) {
      double nx = std::numeric_limits<double>::quiet_NaN(), ny = nx;
      if (undistortPixel(cam_, T->r_fold, u, v, nx, ny)) {
        T->border_rays.push_back(Vec3(nx, ny, 1.0).normalized());
        return;
      }
      if (u == uc && v == vc) return;
      u += (uc > u) - (uc < u);
      v += (vc > v) - (vc < v);
    }
  };
  for (int u = 0; u < W; u += 8) {
    addBorder(u, 0);
    addBorder(u, H - 1);
  }
  for (int v = 0; v < H; v += 8) {
    addBorder(0, v);
    addBorder(W - 1, v);
  }
  addBorder(W - 1, 0);
  addBorder(W - 1, H - 1);
  addBorder(0, H - 1);

  // Image noise table (inverse normal CDF by bisection on erfc; done once).
  T->normal_icdf.resize(Tables::kNoiseLevels);
  for (int k = 0; k < Tables::kNoiseLevels; ++k) {
    const double q = (k + 0.5) / Tables::kNoiseLevels;
    double lo = -10.0, hi = 10.0;
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (lo + hi);
      (normalCdf(mid) < q ? lo : hi) = mid;
    }
    T->normal_icdf[static_cast<size_t>(k)] = static_cast<float>(0.5 * (lo + hi));
  }

  // Landmarks: uniform on the ice over the covered area (never in a hole: nothing to track on
  // open water), binned on a grid of >= 1 m cells.
  detail::SplitMix rng(detail::mix64(seed_ ^ 0x6c616e646d61726bULL));
  const double area = (p_.landmark_x_max - p_.landmark_x_min) * (p_.landmark_y_max - p_.landmark_y_min);
  const long count = std::lround(p_.landmark_density * area);
  landmarks_.reserve(static_cast<size_t>(count));
  for (long k = 0; k < count; ++k) {
    const double x = rng.uniform(p_.landmark_x_min, p_.landmark_x_max);
    const double y = rng.uniform(p_.landmark_y_min, p_.landmark_y_max);
    if (ice_.inHole(x, y)) continue;
    landmarks_.emplace_back(x, y, ice_.iceZ(x, y));
  }
  T->grid_x0 = p_.landmark_x_min;
  T->grid_y0 = p_.landmark_y_min;
  T->grid_cell = std::max(1.0, std::sqrt(area / 1e6));  // <= ~1e6 cells even over kilometres
  T->grid_nx = std::max(1, static_cast<int>(std::ceil((p_.landmark_x_max - p_.landmark_x_min) / T->grid_cell)));
  T->grid_ny = std::max(1, static_cast<int>(std::ceil((p_.landmark_y_max - p_.landmark_y_min) / T->grid_cell)));
  const size_t cells = static_cast<size_t>(T->grid_nx) * static_cast<size_t>(T->grid_ny);
  const auto cellOf = [&](const Vec3& L) {
    const int i = std::clamp(static_cast<int>((L.x() - T->grid_x0) / T->grid_cell), 0, T->grid_nx - 1);
    const int j = std::clamp(static_cast<int>((L.y() - T->grid_y0) / T->grid_cell), 0, T->grid_ny - 1);
    return static_cast<size_t>(j) * static_cast<size_t>(T->grid_nx) + static_cast<size_t>(i);
  };
  T->cell_start.assign(cells + 1, 0);
  for (const Vec3& L : landmarks_) ++T->cell_start[cellOf(L) + 1];
  for (size_t c = 0; c < cells; ++c) T->cell_start[c + 1] += T->cell_start[c];
  T->cell_items.resize(landmarks_.size());
  std::vector<int> fill(T->cell_start.begin(), T->cell_start.end() - 1);
  for (size_t k = 0; k < landmarks_.size(); ++k)
    T->cell_items[static_cast<size_t>(fill[cellOf(landmarks_[k])]++)] = static_cast<int>(k);
  tables_ = std::move(T);
}

void CameraSimulator::Tables::buildRays(const CameraModel& cam, double falloff) const {
  const size_t N = static_cast<size_t>(width) * static_cast<size_t>(height);
  rx.assign(N, 0.0f);
  ry.assign(N, 0.0f);
  rz.assign(N, 0.0f);
  lamp_angle.assign(N, 0.0f);
  // Every pixel undistorted by the camera model (CameraModel::undistort).
  cv::parallel_for_(cv::Range(0, height), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      double nx = std::numeric_limits<double>::quiet_NaN(), ny = nx;
      for (int u = 0; u < width; ++u) {
        if (!undistortPixel(cam, r_fold, u, v, nx, ny)) {
          nx = ny = std::numeric_limits<double>::quiet_NaN();
          continue;
        }
        const size_t idx = static_cast<size_t>(v) * static_cast<size_t>(width) + static_cast<size_t>(u);
        const double inv = 1.0 / std::sqrt(nx * nx + ny * ny + 1.0);
        rx[idx] = static_cast<float>(nx * inv);
        ry[idx] = static_cast<float>(ny * inv);
        rz[idx] = static_cast<float>(inv);
        lamp_angle[idx] = static_cast<float>(1.0 - falloff * (1.0 - inv * inv));  // 1 - f sin^2
      }
    }
  });
}

const std::vector<Vec3>& CameraSimulator::landmarks() const { return landmarks_; }

double CameraSimulator::lamp(double range, double cos_angle) const {
  const double f = p_.falloff, q = range / p_.reference_range;
  return (1.0 + f) / (1.0 + f * q * q) * (1.0 - f * (1.0 - cos_angle * cos_angle));
}

void CameraSimulator::cameraPose(const Quat& q_ItoG, const Vec3& p_G, Mat3& R_CtoG, Vec3& p_CinG) const {
  const Mat3 R_ItoG = q_ItoG.normalized().toRotationMatrix();
  R_CtoG = R_ItoG * imu_T_cam_.R();
  p_CinG = p_G + R_ItoG * imu_T_cam_.p;
}

// ---- render mode --------------------------------------------------------------------------------

namespace {

/// Height and brightness of the ice sampled on a regular grid over the frame's footprint.  The
/// per-pixel ray cast then runs Newton on its bilinear interpolant (a few ns per pixel) instead of
/// on the analytic field (~120 ns per evaluation).  With cells of ~2.5 cm (1.5 m range) the
/// interpolant is within ~0.5 mm of iceZ: under 0.15 px of parallax even at the image border.
struct HeightRaster {
  double x0 = 0.0, y0 = 0.0, cell = 0.01;
  int nx = 0, ny = 0;
  std::vector<float> hb;  ///< per node: iceZ - mean_z, brightness factor (interleaved, row-major)
};

constexpr int kRasterBudget = 24000;  // nodes per frame
constexpr double kRasterMinCell = 0.01;
constexpr int kBrightnessStride = 4;  // brightness (metres-scale) is sampled 4x coarser
constexpr int kBlockRows = 16;        // rows per block; a block's first row warm-starts along the row
constexpr int kAnchorStep = 4;        // pixels between the anchors where Newton runs (both axes)

/// Hit of an anchor pixel: raster coordinates, range, brightness factor, lamp range factor.
struct AnchorHit {
  float X = 0.0f, Y = 0.0f, t = 0.0f, b = 0.0f, L = 0.0f;
  bool valid = false;
};

struct SubPose {
  Mat3 R;  // R_CtoG
  Vec3 o;  // camera centre in G
};

/// Per sub-pose constants of the pixel loop, in the raster frame and in float.
struct PoseConsts {
  float R[9];
  float ocx, ocy, oz;  // camera centre in raster cells; height above mean_z (m)
  Vec3 o;              // camera centre in G (holes, in double)
};

void buildRaster(HeightRaster& R, const detail::IceSurfaceTables& S, const Box& box) {
  const double ex = box.x1 - box.x0, ey = box.y1 - box.y0;
  R.cell = std::max(kRasterMinCell, std::sqrt(std::max(ex * ey, 1e-12) / kRasterBudget));
  R.cell = std::max(R.cell, std::max(ex, ey) / 4000.0);  // keep degenerate boxes bounded
  R.x0 = box.x0 - 2.0 * R.cell;
  R.y0 = box.y0 - 2.0 * R.cell;
  R.nx = static_cast<int>(std::ceil(ex / R.cell)) + 5;
  R.ny = static_cast<int>(std::ceil(ey / R.cell)) + 5;
  R.hb.resize(2 * static_cast<size_t>(R.nx) * static_cast<size_t>(R.ny));
  // Coarse brightness grid, bilinearly refined onto the nodes.
  const int cnx = (R.nx - 1) / kBrightnessStride + 2, cny = (R.ny - 1) / kBrightnessStride + 2;
  std::vector<float> bc(static_cast<size_t>(cnx) * static_cast<size_t>(cny));
  const double ccell = kBrightnessStride * R.cell;
  for (int j = 0; j < cny; ++j)
    for (int i = 0; i < cnx; ++i)
      bc[static_cast<size_t>(j) * static_cast<size_t>(cnx) + static_cast<size_t>(i)] =
          static_cast<float>(S.brightnessFactor(R.x0 + i * ccell, R.y0 + j * ccell));
  cv::parallel_for_(cv::Range(0, R.ny), [&](const cv::Range& rows) {
    std::vector<float> h(static_cast<size_t>(R.nx));
    for (int j = rows.start; j < rows.end; ++j) {
      S.heightRow(R.x0, R.y0 + j * R.cell, R.cell, R.nx, h.data());
      const int jc = j / kBrightnessStride;
      const float b = static_cast<float>(j - jc * kBrightnessStride) / kBrightnessStride;
      const float* c0 = &bc[static_cast<size_t>(jc) * static_cast<size_t>(cnx)];
      const float* c1 = c0 + cnx;
      float* node = &R.hb[2 * static_cast<size_t>(j) * static_cast<size_t>(R.nx)];
      for (int i = 0; i < R.nx; ++i) {
        const int ic = i / kBrightnessStride;
        const float a = static_cast<float>(i - ic * kBrightnessStride) / kBrightnessStride;
        const float top = c0[ic] + a * (c0[ic + 1] - c0[ic]), bot = c1[ic] + a * (c1[ic + 1] - c1[ic]);
        node[2 * i] = h[static_cast<size_t>(i)];
        node[2 * i + 1] = top + b * (bot - top);
      }
    }
  });
}

/// Newton on f(t) = z(t) - h(x(t), y(t)) over the bilinear raster, along the ray (gx, gy) in cells
/// per metre and dz per metre.  Returns t; writes the raster cell and weights of the last point.
struct RasterHit {
  size_t k00;
  float a, b;
};
inline float rasterNewton(const HeightRaster& R, const PoseConsts& pc, float gx, float gy, float dz, float t,
                          int max_iter, float tol, RasterHit& rh) {
  const size_t nx = static_cast<size_t>(R.nx);
  const float* hb = R.hb.data();
  for (int it = 0; it < max_iter; ++it) {
    const float X = pc.ocx + t * gx, Y = pc.ocy + t * gy;
    const int i = std::clamp(fastFloor(X), 0, R.nx - 2), j = std::clamp(fastFloor(Y), 0, R.ny - 2);
    const float a = std::clamp(X - static_cast<float>(i), 0.0f, 1.0f);
    const float b = std::clamp(Y - static_cast<float>(j), 0.0f, 1.0f);
    const size_t k = static_cast<size_t>(j) * nx + static_cast<size_t>(i);
    const float h00 = hb[2 * k], h10 = hb[2 * k + 2], h01 = hb[2 * (k + nx)], h11 = hb[2 * (k + nx) + 2];
    const float hx0 = h10 - h00, hx1 = h11 - h01;
    const float hb0 = h00 + a * hx0, hb1 = h01 + a * hx1;
    const float h = hb0 + b * (hb1 - hb0);
    const float dhdX = hx0 + b * (hx1 - hx0), dhdY = hb1 - hb0;
    const float f = pc.oz + t * dz - h;
    // Guard against a vanishing slope (grazing ray): never divide by less than dz / 10.
    const float fp = std::max(dz - (dhdX * gx + dhdY * gy), 0.1f * dz);
    const float step = f / fp;
    t -= step;
    rh = {k, a, b};
    if (std::abs(step) < tol) break;
  }
  return t;
}

}  // namespace

cv::Mat CameraSimulator::render(const Quat& q_ItoG, const Vec3& p_G, std::uint64_t frame_seed,
                                const StampedPose* blur_to) const {
  const Tables& T = *tables_;
  std::call_once(T.rays_once, [&] { T.buildRays(cam_, p_.falloff); });
  const detail::IceSurfaceTables& S = *ice_.impl_;
  const int W = T.width, H = T.height;

  // Sub-poses over the exposure (motion blur): slerp/lerp between the two poses.
  std::vector<SubPose> poses;
  const int n_sub = (blur_to != nullptr && p_.blur_samples > 1) ? p_.blur_samples : 1;
  const Quat q0 = q_ItoG.normalized();
  for (int k = 0; k < n_sub; ++k) {
    const double s = n_sub == 1 ? 0.0 : static_cast<double>(k) / (n_sub - 1);
    const Quat q = n_sub == 1 ? q0 : q0.slerp(s, blur_to->q.normalized());
    const Vec3 p = n_sub == 1 ? p_G : Vec3((1.0 - s) * p_G + s * blur_to->p);
    SubPose sp;
    cameraPose(q, p, sp.R, sp.o);
    poses.push_back(sp);
  }

  // Footprint of all sub-poses.
  Box box;
  for (const SubPose& sp : poses) addFootprint(box, T.border_rays, sp.R, sp.o, S.z_min, S.z_max, p_.max_range);

  HeightRaster R;
  std::vector<const Hole*> holes;
  std::vector<const SurfaceMarker*> markers;
  if (!box.empty()) {
    buildRaster(R, S, box);
    // Holes and markers that can appear in this frame (usually none): tested per pixel only then.
    for (const Hole& h : S.holes) {
      const double hx = h.half_x, hy = h.round ? h.half_x : h.half_y;
      if (h.x + hx >= box.x0 && h.x - hx <= box.x1 && h.y + hy >= box.y0 && h.y - hy <= box.y1) holes.push_back(&h);
    }
    for (const SurfaceMarker& m : S.markers) {
      const double r = m.radius + m.edge;
      if (m.x + r >= box.x0 && m.x - r <= box.x1 && m.y + r >= box.y0 && m.y - r <= box.y1) markers.push_back(&m);
    }
  }
  std::vector<PoseConsts> pcs(poses.size());
  for (size_t s = 0; s < poses.size(); ++s) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) pcs[s].R[3 * r + c] = static_cast<float>(poses[s].R(r, c));
    pcs[s].ocx = static_cast<float>((poses[s].o.x() - R.x0) / R.cell);
    pcs[s].ocy = static_cast<float>((poses[s].o.y() - R.y0) / R.cell);
    pcs[s].oz = static_cast<float>(poses[s].o.z() - S.mean_z);
    pcs[s].o = poses[s].o;
  }

  cv::Mat img(H, W, CV_8UC1);
  const std::uint64_t frame_key = detail::mix64(detail::mix64(seed_) ^ detail::mix64(frame_seed + 0x66726d));
  const float weight = 1.0f / static_cast<float>(n_sub);
  const float gain = static_cast<float>(p_.gain), fall = static_cast<float>(p_.falloff);
  const float lamp_num = gain * weight * (1.0f + fall);
  const float fall_rref2 = static_cast<float>(p_.falloff / (p_.reference_range * p_.reference_range));
  const float max_range = static_cast<float>(p_.max_range);
  const float hole_albedo = static_cast<float>(S.hole_albedo);
  const float inv_cell = static_cast<float>(1.0 / R.cell);
  // Texture coordinates of the raster origin, reduced modulo the tile so floats keep precision.
  double tu0 = R.x0 * S.inv_texel - 0.5, tv0 = R.y0 * S.inv_texel - 0.5;
  tu0 -= S.tex_n * std::floor(tu0 / S.tex_n);
  tv0 -= S.tex_n * std::floor(tv0 / S.tex_n);
  const float fu0 = static_cast<float>(tu0), fv0 = static_cast<float>(tv0);
  const float cell_tex = static_cast<float>(R.cell * S.inv_texel);
  const float sigma = static_cast<float>(p_.image_noise), ambient = static_cast<float>(p_.ambient);
  const bool special = !holes.empty() || !markers.empty();
  const bool vector_shading = !p_.scalar_shading;
  // In a frame that sees a hole or a marker, the four-pixel loop shades pixels whose hits lie
  // outside every hole's and marker's box (raster cells, with a margin of two cells against
  // float rounding): there the reference loop's hole and marker terms change nothing (no hole,
  // marker coverage 0).  Other pixels are shaded one at a time.
  struct RasterBox {
    float x0, y0, x1, y1;
  };
  std::vector<RasterBox> special_boxes;
  for (const Hole* h : holes) {
    const double hx = h->half_x, hy = h->round ? h->half_x : h->half_y;
    special_boxes.push_back({static_cast<float>((h->x - hx - R.x0) / R.cell - 2.0), static_cast<float>((h->y - hy - R.y0) / R.cell - 2.0),
                             static_cast<float>((h->x + hx - R.x0) / R.cell + 2.0), static_cast<float>((h->y + hy - R.y0) / R.cell + 2.0)});
  }
  for (const SurfaceMarker* m : markers) {
    const double r = m->radius + std::max(m->edge, 1e-9);
    special_boxes.push_back({static_cast<float>((m->x - r - R.x0) / R.cell - 2.0), static_cast<float>((m->y - r - R.y0) / R.cell - 2.0),
                             static_cast<float>((m->x + r - R.x0) / R.cell + 2.0), static_cast<float>((m->y + r - R.y0) / R.cell + 2.0)});
  }
  const int n_blocks = (H + kBlockRows - 1) / kBlockRows;

  // Blocks of rows are independent (and fixed, so the image does not depend on the thread count).
  // The hit point varies smoothly across the image (the finest roughness wavelength spans ~40 px),
  // so Newton runs only at anchor pixels on a kAnchorStep grid, each warm-started from the anchor
  // above; pixels in between interpolate the hit bilinearly (error ~0.05 px).
  const int n_cols = (W - 1 + kAnchorStep - 1) / kAnchorStep + 1;  // last anchor column: W - 1
  const auto anchorColumn = [&](int a) { return std::min(a * kAnchorStep, W - 1); };
  const auto lampRange = [&](float range) { return lamp_num / (1.0f + fall_rref2 * range * range); };
  cv::parallel_for_(cv::Range(0, n_blocks), [&](const cv::Range& blocks) {
    const size_t n_sub_z = R.hb.empty() ? 0 : poses.size();
    std::vector<float> acc(static_cast<size_t>(W)), noise(static_cast<size_t>(W));
    // Anchor rows above (top) and below (bot) the current row, and the row's interpolation (mid).
    std::vector<AnchorHit> top(static_cast<size_t>(n_cols) * n_sub_z), bot(top.size()), mid(static_cast<size_t>(n_cols));
    std::vector<int> top_row(n_sub_z), bot_row(n_sub_z);
    for (int blk = blocks.start; blk < blocks.end; ++blk) {
      const int v0 = blk * kBlockRows, v1 = std::min(H, v0 + kBlockRows);
      for (int v = v0; v < v1; ++v) {
        std::fill(acc.begin(), acc.end(), 0.0f);
        const size_t row = static_cast<size_t>(v) * static_cast<size_t>(W);
        const float* rzs = &T.rz[row];
        const float* lamp_angle = &T.lamp_angle[row];
        for (size_t s = 0; s < n_sub_z; ++s) {
          const PoseConsts& pc = pcs[s];
          AnchorHit* tp = &top[s * static_cast<size_t>(n_cols)];
          AnchorHit* bt = &bot[s * static_cast<size_t>(n_cols)];
          // Hit of pixel (u, vv) by Newton on the raster from t0 (t0 <= 0: from the mean plane).
          const auto castPixel = [&](int u, int vv, float t0, int iters, float tol, AnchorHit& h) {
            h.valid = false;
            const size_t idx = static_cast<size_t>(vv) * static_cast<size_t>(W) + static_cast<size_t>(u);
            const float cx = T.rx[idx], cy = T.ry[idx], cz = T.rz[idx];
            if (cz == 0.0f) return;
            const float dz = pc.R[6] * cx + pc.R[7] * cy + pc.R[8] * cz;
            if (dz <= 1e-3f) return;
            const float gx = (pc.R[0] * cx + pc.R[1] * cy + pc.R[2] * cz) * inv_cell;
            const float gy = (pc.R[3] * cx + pc.R[4] * cy + pc.R[5] * cz) * inv_cell;
            if (!(t0 > 0.0f)) {
              t0 = std::max(0.0f, -pc.oz / dz);
              iters = 12;
              tol = 1e-6f;
            }
            RasterHit rh{};
            const float t = rasterNewton(R, pc, gx, gy, dz, t0, iters, tol, rh);
            if (!(t > 0.0f) || t > max_range) return;
            const float* n0 = &R.hb[2 * rh.k00];
            const float* n1 = n0 + 2 * static_cast<size_t>(R.nx);
            const float br0 = n0[1] + rh.a * (n0[3] - n0[1]), br1 = n1[1] + rh.a * (n1[3] - n1[1]);
            h = {pc.ocx + t * gx, pc.ocy + t * gy, t, br0 + rh.b * (br1 - br0), lampRange(t), true};
          };
          // Anchor row at vv: from the anchor row `above` (a few mm away: 2 Newton steps), or along
          // the row itself (a block's first anchor row).
          // Four anchors of such a row at once, each warm-started from the anchor above: castPixel
          // with its two Newton steps (no early exit at tolerance 0), the same float operations per
          // lane in the same order.
          const auto cast4Above = [&](int a0, int vv, const AnchorHit* above, AnchorHit* out) {
            using cv::v_float32x4;
            using cv::v_int32x4;
            const size_t r = static_cast<size_t>(vv) * static_cast<size_t>(W);
            const auto at = [&](const std::vector<float>& tab, int k) { return tab[r + static_cast<size_t>(anchorColumn(a0 + k))]; };
            const v_float32x4 cx(at(T.rx, 0), at(T.rx, 1), at(T.rx, 2), at(T.rx, 3));
            const v_float32x4 cy(at(T.ry, 0), at(T.ry, 1), at(T.ry, 2), at(T.ry, 3));
            const v_float32x4 cz(at(T.rz, 0), at(T.rz, 1), at(T.rz, 2), at(T.rz, 3));
            const auto all = [](float x) { return cv::v_setall_f32(x); };
            const v_float32x4 dz = all(pc.R[6]) * cx + all(pc.R[7]) * cy + all(pc.R[8]) * cz;
            const v_float32x4 gx = (all(pc.R[0]) * cx + all(pc.R[1]) * cy + all(pc.R[2]) * cz) * all(inv_cell);
            const v_float32x4 gy = (all(pc.R[3]) * cx + all(pc.R[4]) * cy + all(pc.R[5]) * cz) * all(inv_cell);
            v_float32x4 t(above[a0].t, above[a0 + 1].t, above[a0 + 2].t, above[a0 + 3].t);
            const v_int32x4 i_hi = cv::v_setall_s32(R.nx - 2), j_hi = cv::v_setall_s32(R.ny - 2), zero_i = cv::v_setzero_s32();
            const v_float32x4 zero = cv::v_setzero_f32(), one = all(1.0f);
            const float* hb = R.hb.data();
            const size_t nx = static_cast<size_t>(R.nx);
            alignas(16) int kk[4];
            v_float32x4 wa = zero, wb = zero;
            for (int it = 0; it < 2; ++it) {  // rasterNewton, four lanes
              const v_float32x4 X = all(pc.ocx) + t * gx, Y = all(pc.ocy) + t * gy;
              v_int32x4 i = cv::v_trunc(X), j = cv::v_trunc(Y);
              i += cv::v_reinterpret_as_s32(X < cv::v_cvt_f32(i));
              j += cv::v_reinterpret_as_s32(Y < cv::v_cvt_f32(j));
              i = cv::v_max(cv::v_min(i, i_hi), zero_i);
              j = cv::v_max(cv::v_min(j, j_hi), zero_i);
              wa = cv::v_min(cv::v_max(X - cv::v_cvt_f32(i), zero), one);
              wb = cv::v_min(cv::v_max(Y - cv::v_cvt_f32(j), zero), one);
              alignas(16) int ii[4], jj[4];
              cv::v_store_aligned(ii, i);
              cv::v_store_aligned(jj, j);
              float h00[4], h10[4], h01[4], h11[4];
              for (int k = 0; k < 4; ++k) {
                kk[k] = jj[k] * R.nx + ii[k];
                const float* n = hb + 2 * static_cast<size_t>(kk[k]);
                h00[k] = n[0];
                h10[k] = n[2];
                h01[k] = n[2 * nx];
                h11[k] = n[2 * nx + 2];
              }
              const v_float32x4 H00(h00[0], h00[1], h00[2], h00[3]), H10(h10[0], h10[1], h10[2], h10[3]);
              const v_float32x4 H01(h01[0], h01[1], h01[2], h01[3]), H11(h11[0], h11[1], h11[2], h11[3]);
              const v_float32x4 hx0 = H10 - H00, hx1 = H11 - H01;
              const v_float32x4 hb0 = H00 + wa * hx0, hb1 = H01 + wa * hx1;
              const v_float32x4 hgt = hb0 + wb * (hb1 - hb0);
              const v_float32x4 dhdX = hx0 + wb * (hx1 - hx0), dhdY = hb1 - hb0;
              const v_float32x4 f = all(pc.oz) + t * dz - hgt;
              const v_float32x4 fp = cv::v_max(dz - (dhdX * gx + dhdY * gy), all(0.1f) * dz);
              t = t - f / fp;
            }
            alignas(16) float tt[4], ga[4], gb[4], gxs[4], gys[4], ok[4];
            cv::v_store_aligned(tt, t);
            cv::v_store_aligned(ga, wa);
            cv::v_store_aligned(gb, wb);
            cv::v_store_aligned(gxs, gx);
            cv::v_store_aligned(gys, gy);
            // castPixel's rejections: no ray, grazing or downward ray, behind or beyond the lamp.
            const v_float32x4 valid = (cz != zero) & (dz > all(1e-3f)) & (t > zero) & (t <= all(max_range));
            cv::v_store_aligned(ok, valid);
            for (int k = 0; k < 4; ++k) {
              AnchorHit& h = out[a0 + k];
              h.valid = false;
              const float tk = tt[k];
              if (ok[k] == 0.0f || !(tk > 0.0f) || tk > max_range) continue;
              const float* n0 = &R.hb[2 * static_cast<size_t>(kk[k])];
              const float* n1 = n0 + 2 * nx;
              const float br0 = n0[1] + ga[k] * (n0[3] - n0[1]), br1 = n1[1] + ga[k] * (n1[3] - n1[1]);
              h = {pc.ocx + tk * gxs[k], pc.ocy + tk * gys[k], tk, br0 + gb[k] * (br1 - br0), lampRange(tk), true};
            }
          };
          const auto anchorRow = [&](int vv, const AnchorHit* above, AnchorHit* out) {
            float t_left = -1.0f;
            for (int a = 0; a < n_cols;) {
              if (vector_shading && above != nullptr && a + 4 <= n_cols && above[a].valid && above[a + 1].valid &&
                  above[a + 2].valid && above[a + 3].valid) {
                cast4Above(a, vv, above, out);
                a += 4;
              } else {
                if (above != nullptr && above[a].valid)
                  castPixel(anchorColumn(a), vv, above[a].t, 2, 0.0f, out[a]);
                else
                  castPixel(anchorColumn(a), vv, t_left, 12, 1e-6f, out[a]);
                ++a;
              }
              t_left = out[a - 1].valid ? out[a - 1].t : -1.0f;
            }
          };
          if (v == v0) {
            top_row[s] = v0;
            anchorRow(v0, nullptr, tp);
            bot_row[s] = std::min(v0 + kAnchorStep, H - 1);
            anchorRow(bot_row[s], tp, bt);
          } else if (v > bot_row[s]) {
            std::swap_ranges(tp, tp + n_cols, bt);
            top_row[s] = bot_row[s];
            bot_row[s] = std::min(top_row[s] + kAnchorStep, H - 1);
            anchorRow(bot_row[s], tp, bt);
          }
          const float wv = bot_row[s] == top_row[s] ? 0.0f
                                                    : static_cast<float>(v - top_row[s]) / static_cast<float>(bot_row[s] - top_row[s]);
          for (int a = 0; a < n_cols; ++a) {
            const AnchorHit &h0 = tp[a], &h1 = bt[a];
            mid[static_cast<size_t>(a)] = {h0.X + wv * (h1.X - h0.X), h0.Y + wv * (h1.Y - h0.Y), h0.t + wv * (h1.t - h0.t),
                                           h0.b + wv * (h1.b - h0.b), h0.L + wv * (h1.L - h0.L), h0.valid && h1.valid};
          }
          // Holes and markers (rare: only frames that see one) are shaded out of line.
          const auto shadeSpecial = [&](int u, const AnchorHit& h) __attribute__((noinline)) {
            float alb = std::min(1.0f, S.fineTexture(fu0 + h.X * cell_tex, fv0 + h.Y * cell_tex) * h.b);
            float L = h.L;
            {
              const double wx = R.x0 + static_cast<double>(h.X) * R.cell, wy = R.y0 + static_cast<double>(h.Y) * R.cell;
              bool in_hole = false;
              for (const Hole* hp : holes) {
                if (!detail::insideHole(*hp, wx, wy)) continue;
                // Up the hole to the water surface, or to its wall (as IceSurface::cast).
                const Vec3& o = pc.o;
                const Vec3 d = poses[s].R * Vec3(T.rx[row + static_cast<size_t>(u)], T.ry[row + static_cast<size_t>(u)], rzs[u]);
                const double t_water = std::max((S.water_level_z - o.z()) / d.z(), static_cast<double>(h.t));
                double t_exit = std::numeric_limits<double>::infinity();
                if (hp->round) {
                  const double px = o.x() - hp->x, py = o.y() - hp->y, aa = d.x() * d.x() + d.y() * d.y();
                  const double bb = px * d.x() + py * d.y(), cc = px * px + py * py - hp->half_x * hp->half_x;
                  const double disc = bb * bb - aa * cc;
                  if (aa > 1e-300 && disc > 0.0) t_exit = (-bb + std::sqrt(disc)) / aa;
                } else {
                  if (d.x() != 0.0) t_exit = std::min(t_exit, ((d.x() > 0 ? hp->x + hp->half_x : hp->x - hp->half_x) - o.x()) / d.x());
                  if (d.y() != 0.0) t_exit = std::min(t_exit, ((d.y() > 0 ? hp->y + hp->half_y : hp->y - hp->half_y) - o.y()) / d.y());
                }
                L = lampRange(static_cast<float>(std::min(t_water, std::max(t_exit, static_cast<double>(h.t)))));
                alb = hole_albedo;
                in_hole = true;
                break;
              }
              if (!in_hole)
                for (const SurfaceMarker* m : markers) {
                  const float c = static_cast<float>(detail::markerCoverage(*m, wx, wy));
                  alb += c * (static_cast<float>(m->albedo) - alb);
                }
            }
            acc[static_cast<size_t>(u)] += alb * lamp_angle[u] * L;
          };
          const auto shade = [&](int u, const AnchorHit& h) __attribute__((always_inline)) {
            if (special) return shadeSpecial(u, h);
            const float alb = std::min(1.0f, S.fineTexture(fu0 + h.X * cell_tex, fv0 + h.Y * cell_tex) * h.b);
            // Lamp: range spreading (interpolated L) and off-axis fall-off (CameraSimulator::lamp).
            acc[static_cast<size_t>(u)] += alb * lamp_angle[u] * h.L;
          };
          // Four pixels of a segment at once: the same float operations, in the same order, per lane
          // (lane k's hit is the anchor's plus k sequential steps, as the scalar loop adds them).
          const auto shade4 = [&](int u0, const AnchorHit& h0, const AnchorHit& dh) __attribute__((always_inline)) -> bool {
            // (Vectors are built from registers, not through memory: four narrow stores and a wide
            // load stall on store forwarding.)
            const auto steps = [](float x0, float d) {
              const float x1 = x0 + d, x2 = x1 + d, x3 = x2 + d;
              return cv::v_float32x4(x0, x1, x2, x3);
            };
            const cv::v_float32x4 X = steps(h0.X, dh.X), Y = steps(h0.Y, dh.Y), B = steps(h0.b, dh.b), L = steps(h0.L, dh.L);
            if (special) {
              const float x_lo = cv::v_reduce_min(X), x_hi = cv::v_reduce_max(X), y_lo = cv::v_reduce_min(Y), y_hi = cv::v_reduce_max(Y);
              for (const RasterBox& b : special_boxes)
                if (!(x_hi < b.x0 || x_lo > b.x1 || y_hi < b.y0 || y_lo > b.y1)) return false;
            }
            const cv::v_float32x4 tu = cv::v_setall_f32(fu0) + X * cv::v_setall_f32(cell_tex);
            const cv::v_float32x4 tv = cv::v_setall_f32(fv0) + Y * cv::v_setall_f32(cell_tex);
            // fastFloor: truncate, minus one where that rounded up.
            cv::v_int32x4 iu = cv::v_trunc(tu), iv = cv::v_trunc(tv);
            iu += cv::v_reinterpret_as_s32(tu < cv::v_cvt_f32(iu));
            iv += cv::v_reinterpret_as_s32(tv < cv::v_cvt_f32(iv));
            const cv::v_float32x4 fa = tu - cv::v_cvt_f32(iu), fb = tv - cv::v_cvt_f32(iv);
            alignas(16) int ii[4], jj[4];
            cv::v_store_aligned(ii, iu);
            cv::v_store_aligned(jj, iv);
            const std::uint8_t* tex = S.texture.data();
            const int tmask = S.tex_mask;
            const size_t tn = static_cast<size_t>(S.tex_n);
            struct Texels {
              int t00, t10, t01, t11;
            };
            const auto texels = [&](int k) {
              const int i0 = ii[k] & tmask, i1 = (ii[k] + 1) & tmask;
              const std::uint8_t* r0 = tex + static_cast<size_t>(jj[k] & tmask) * tn;
              const std::uint8_t* r1 = tex + static_cast<size_t>((jj[k] + 1) & tmask) * tn;
              if (i0 != tmask) {  // the two texels of a row side by side (no wrap): one 16-bit load
                std::uint16_t w0, w1;
                std::memcpy(&w0, r0 + i0, 2);
                std::memcpy(&w1, r1 + i0, 2);
                return Texels{w0 & 0xFF, w0 >> 8, w1 & 0xFF, w1 >> 8};
              }
              return Texels{r0[i0], r0[i1], r1[i0], r1[i1]};
            };
            const Texels q0 = texels(0), q1 = texels(1), q2 = texels(2), q3 = texels(3);
            const cv::v_float32x4 f00 = cv::v_cvt_f32(cv::v_int32x4(q0.t00, q1.t00, q2.t00, q3.t00));
            const cv::v_float32x4 f10 = cv::v_cvt_f32(cv::v_int32x4(q0.t10, q1.t10, q2.t10, q3.t10));
            const cv::v_float32x4 f01 = cv::v_cvt_f32(cv::v_int32x4(q0.t01, q1.t01, q2.t01, q3.t01));
            const cv::v_float32x4 f11 = cv::v_cvt_f32(cv::v_int32x4(q0.t11, q1.t11, q2.t11, q3.t11));
            const cv::v_float32x4 top = f00 + fa * (f10 - f00), bot = f01 + fa * (f11 - f01);
            const cv::v_float32x4 texv = (top + fb * (bot - top)) * cv::v_setall_f32(1.0f / 255.0f);
            const cv::v_float32x4 alb = cv::v_min(texv * B, cv::v_setall_f32(1.0f));
            const cv::v_float32x4 add = alb * cv::v_load(lamp_angle + u0) * L;
            const cv::v_float32x4 lit = cv::v_load(rzs + u0) != cv::v_setzero_f32();
            float* a4 = &acc[static_cast<size_t>(u0)];
            cv::v_store(a4, cv::v_load(a4) + (add & lit));
            return true;
          };
          for (int a = 0; a + 1 < n_cols; ++a) {
            const AnchorHit &h0 = mid[static_cast<size_t>(a)], &h1 = mid[static_cast<size_t>(a) + 1];
            const int u0 = anchorColumn(a), u1 = anchorColumn(a + 1);
            const int u_end = a + 2 == n_cols ? u1 + 1 : u1;  // the last segment includes its end
            if (h0.valid && h1.valid) {
              const float inv = 1.0f / static_cast<float>(u1 - u0);
              const AnchorHit dh{(h1.X - h0.X) * inv, (h1.Y - h0.Y) * inv, (h1.t - h0.t) * inv,
                                 (h1.b - h0.b) * inv, (h1.L - h0.L) * inv, true};
              AnchorHit h = h0;
              int u = u0;
              if (vector_shading && u_end - u0 >= 4 && shade4(u0, h0, dh)) {
                for (int k = 0; k < 4; ++k) {  // the state after four pixels, for the rest
                  h.X += dh.X;
                  h.Y += dh.Y;
                  h.t += dh.t;
                  h.b += dh.b;
                  h.L += dh.L;
                }
                u = u0 + 4;
              }
              for (; u < u_end; ++u) {
                if (rzs[u] != 0.0f) shade(u, h);
                h.X += dh.X;
                h.Y += dh.Y;
                h.t += dh.t;
                h.b += dh.b;
                h.L += dh.L;
              }
            } else {
              // Next to the image's dark region or the limit of the lamp: cast these pixels alone.
              for (int u = u0; u < u_end; ++u) {
                AnchorHit h;
                castPixel(u, v, h0.valid ? h0.t : (h1.valid ? h1.t : -1.0f), 12, 1e-6f, h);
                if (h.valid) shade(u, h);
              }
            }
          }
        }
        // Sensor noise (a hash of frame, row and pixel group: independent of the threading; 12 bits
        // per sample, five samples per hash) and the 8-bit output.
        std::uint8_t* out = img.ptr<std::uint8_t>(v);
        const std::uint64_t row_key = detail::mix64(frame_key + static_cast<std::uint64_t>(v) * 0x9e3779b97f4a7c15ULL);
        int u_done = 0;
        if (vector_shading && sigma > 0.0f) {
          // The samples into a row buffer, then the sum, rounding and clamping eight pixels at a time
          // (the same float operations as below: (ambient + acc) + sigma * n, + 0.5, truncated).
          for (int u0 = 0; u0 < W; u0 += 5) {
            std::uint64_t hsh = detail::mix64(row_key + static_cast<std::uint64_t>(u0));
            for (int u = u0; u < std::min(W, u0 + 5); ++u) {
              noise[static_cast<size_t>(u)] = T.normal_icdf[static_cast<size_t>(hsh & (Tables::kNoiseLevels - 1))];
              hsh >>= Tables::kNoiseBits;
            }
          }
          const cv::v_float32x4 vamb = cv::v_setall_f32(ambient), vsig = cv::v_setall_f32(sigma), half = cv::v_setall_f32(0.5f);
          const auto grey4 = [&](int u) {
            const cv::v_float32x4 val = (vamb + cv::v_load(&acc[static_cast<size_t>(u)])) + vsig * cv::v_load(&noise[static_cast<size_t>(u)]);
            return cv::v_trunc(val + half);
          };
          for (; u_done + 8 <= W; u_done += 8) cv::v_pack_u_store(out + u_done, cv::v_pack(grey4(u_done), grey4(u_done + 4)));
          for (int u = u_done; u < W; ++u) {
            const float val = (ambient + acc[static_cast<size_t>(u)]) + sigma * noise[static_cast<size_t>(u)];
            out[u] = static_cast<std::uint8_t>(std::clamp(static_cast<int>(val + 0.5f), 0, 255));
          }
          u_done = W;
        }
        for (int u0 = u_done; u0 < W; u0 += 5) {
          std::uint64_t hsh = sigma > 0.0f ? detail::mix64(row_key + static_cast<std::uint64_t>(u0)) : 0;
          for (int u = u0; u < std::min(W, u0 + 5); ++u) {
            float val = ambient + acc[static_cast<size_t>(u)];
            if (sigma > 0.0f) val += sigma * T.normal_icdf[static_cast<size_t>(hsh & (Tables::kNoiseLevels - 1))];
            hsh >>= Tables::kNoiseBits;
            out[u] = static_cast<std::uint8_t>(std::clamp(static_cast<int>(val + 0.5f), 0, 255));
          }
        }
      }
    }
  });
  return img;
}

// ---- features mode ------------------------------------------------------------------------------

std::vector<FeatureObservation> CameraSimulator::observe(const Quat& q_ItoG, const Vec3& p_G,
                                                         std::mt19937_64& rng) const {
  const Tables& T = *tables_;
  const detail::IceSurfaceTables& S = *ice_.impl_;
  Mat3 R_CtoG;
  Vec3 o;
  cameraPose(q_ItoG, p_G, R_CtoG, o);
  const Mat3 R_GtoC = R_CtoG.transpose();

  // Candidate cells: the frame's footprint on the ice slab.
  Box box;
  addFootprint(box, T.border_rays, R_CtoG, o, S.z_min, S.z_max, p_.max_range);
  std::vector<FeatureObservation> obs;
  if (box.empty() || landmarks_.empty()) return obs;
  const int i0 = std::max(0, static_cast<int>(std::floor((box.x0 - T.grid_x0) / T.grid_cell)));
  const int i1 = std::min(T.grid_nx - 1, static_cast<int>(std::floor((box.x1 - T.grid_x0) / T.grid_cell)));
  const int j0 = std::max(0, static_cast<int>(std::floor((box.y0 - T.grid_y0) / T.grid_cell)));
  const int j1 = std::min(T.grid_ny - 1, static_cast<int>(std::floor((box.y1 - T.grid_y0) / T.grid_cell)));

  // Pixel noise, Box-Muller on the caller's engine (its raw output is fully specified by the
  // standard, unlike std::normal_distribution): applied in pixels, stored normalized (the paper's
  // implementation got this wrong, ../shared/spec/NOTES.md).
  const auto gauss = [&rng]() {
    const double u1 = (static_cast<double>(rng() >> 11) + 1.0) * 0x1.0p-53;  // (0, 1]
    const double u2 = static_cast<double>(rng() >> 11) * 0x1.0p-53;
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  };
  const double max_r2 = p_.max_range * p_.max_range;
  for (int j = j0; j <= j1; ++j) {
    for (int i = i0; i <= i1; ++i) {
      const size_t c = static_cast<size_t>(j) * static_cast<size_t>(T.grid_nx) + static_cast<size_t>(i);
      for (int k = T.cell_start[c]; k < T.cell_start[c + 1]; ++k) {
        const int id = T.cell_items[static_cast<size_t>(k)];
        const Vec3& L = landmarks_[static_cast<size_t>(id)];
        const Vec3 rel = L - o;
        const double dist2 = rel.squaredNorm();
        if (dist2 > max_r2) continue;
        const Vec3 pc = R_GtoC * rel;
        if (pc.z() <= 1e-6) continue;  // behind the camera
        // Normalized coordinates (paper Eq. 7), in the image after distortion.
        const Eigen::Vector2d n(pc.x() / pc.z(), pc.y() / pc.z());
        if (n.norm() >= T.r_fold) continue;
        const Eigen::Vector2d px = cam_.project(n);
        if (!cam_.inImage(px)) continue;
        // Occlusion: the line of sight must reach the landmark before any other ice.
        const double dist = std::sqrt(dist2);
        const Vec3 dir = rel / dist;
        if (!(dir.z() > 0.0)) continue;
        const std::optional<RayHit> hit = ice_.cast(o, dir, dist + 1e-3);
        if (!hit || hit->hole || hit->range < dist - 1e-5) continue;
        FeatureObservation f;
        f.id = id;
        f.u = n.x();
        f.v = n.y();
        if (p_.pixel_noise > 0.0) {
          // Noise on the pixel, then back through the camera model: a pixel σ is σ/f in
          // normalized units only at the centre of an undistorted image.
          const double du = p_.pixel_noise * gauss(), dv = p_.pixel_noise * gauss();
          Eigen::Vector2d nn;
          if (!cam_.undistort(px + Eigen::Vector2d(du, dv), nn, T.r_fold)) continue;
          f.u = nn.x();
          f.v = nn.y();
        }
        obs.push_back(f);
      }
    }
  }
  return obs;
}

}  // namespace dvio::sim
