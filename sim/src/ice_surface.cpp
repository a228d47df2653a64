// The under-ice world of the icewater scenario (PRODUCT.md §6; the paper's Sec. V site: ice ~1-2 m
// above the vehicle, a 1 m x 1 m deployment hole and small drilled holes every 10 m).
#include "dvio/sim/ice_surface.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <string>

#include "dvio/error.hpp"
#include "ice_surface_impl.hpp"

namespace dvio::sim {
namespace {

constexpr double kTwoPi = 6.283185307179586;

void require(bool ok, const char* field, const std::string& rule, double value) {
  if (!ok) {
    throw InputError(fmt::format("ice surface: field '{}' must be {} (got {}).", field, rule, value));
  }
}

void validate(const IceSurfaceParams& p) {
  require(std::isfinite(p.mean_z), "mean_z", "finite", p.mean_z);
  require(std::isfinite(p.water_level_z), "water_level_z", "finite", p.water_level_z);
  require(std::isfinite(p.undulation_amplitude) && p.undulation_amplitude >= 0.0, "undulation_amplitude",
          ">= 0", p.undulation_amplitude);
  require(std::isfinite(p.undulation_wavelength) && p.undulation_wavelength > 0.0, "undulation_wavelength",
          "> 0", p.undulation_wavelength);
  require(std::isfinite(p.roughness_amplitude) && p.roughness_amplitude >= 0.0, "roughness_amplitude",
          ">= 0", p.roughness_amplitude);
  require(std::isfinite(p.roughness_wavelength) && p.roughness_wavelength > 0.0, "roughness_wavelength",
          "> 0", p.roughness_wavelength);
  require(std::isfinite(p.texel) && p.texel > 0.0, "texel", "> 0", p.texel);
  const int n = p.texture_size;
  require(n >= 16 && n <= 16384 && (n & (n - 1)) == 0, "texture_size", "a power of two in [16, 16384]", n);
  require(std::isfinite(p.bubble_density) && p.bubble_density >= 0.0 && p.bubble_density <= 1e4,
          "bubble_density", "in [0, 1e4] per m^2", p.bubble_density);
  require(std::isfinite(p.crack_density) && p.crack_density >= 0.0 && p.crack_density <= 100.0,
          "crack_density", "in [0, 100] per m^2", p.crack_density);
  require(p.brightness_variation >= 0.0 && p.brightness_variation < 1.0, "brightness_variation",
          "in [0, 1)", p.brightness_variation);
  require(p.hole_albedo >= 0.0 && p.hole_albedo <= 1.0, "hole_albedo", "in [0, 1]", p.hole_albedo);
  for (const Hole& h : p.holes) {
    require(std::isfinite(h.x) && std::isfinite(h.y), "holes[].x/y", "finite", std::isfinite(h.x) ? h.y : h.x);
    require(h.half_x > 0.0, "holes[].half_x", "> 0", h.half_x);
    if (!h.round) require(h.half_y > 0.0, "holes[].half_y", "> 0", h.half_y);
  }
  for (const SurfaceMarker& m : p.markers) {
    require(m.radius > 0.0, "markers[].radius", "> 0", m.radius);
    require(m.edge >= 0.0 && m.edge < m.radius, "markers[].edge", "in [0, radius)", m.edge);
    require(m.albedo >= 0.0 && m.albedo <= 1.0, "markers[].albedo", "in [0, 1]", m.albedo);
  }
}

/// Independent sub-streams of the seed for each part of the world, so that e.g. changing the
/// bubble density does not move the cracks.
std::uint64_t subSeed(std::uint64_t seed, std::uint64_t part) { return detail::mix64(seed ^ detail::mix64(part)); }

detail::NoiseOctave makeOctave(detail::SplitMix& rng, double wavelength, double amplitude, int period = 0) {
  detail::NoiseOctave o;
  const double a = period > 0 ? 0.0 : rng.uniform(0.0, kTwoPi);  // a tileable lattice stays axis-aligned
  o.c = std::cos(a);
  o.s = std::sin(a);
  o.inv_wavelength = 1.0 / wavelength;
  o.ox = rng.uniform(0.0, 256.0);
  o.oy = rng.uniform(0.0, 256.0);
  if (period > 0) o.ox = o.oy = 0.0;
  o.amplitude = amplitude;
  o.key = rng.next();
  o.period = period;
  return o;
}

// ---- fine texture tile -------------------------------------------------------------------------

/// Adds `f(dx, dy)` to every texel centre within `reach` of (cx, cy) on the periodic tile.
template <class F>
void splat(std::vector<float>& buf, int n, double texel, double cx, double cy, double reach, F&& f) {
  const int mask = n - 1;
  const int i0 = detail::fastFloor((cx - reach) / texel - 0.5), i1 = detail::fastFloor((cx + reach) / texel - 0.5) + 1;
  const int j0 = detail::fastFloor((cy - reach) / texel - 0.5), j1 = detail::fastFloor((cy + reach) / texel - 0.5) + 1;
  for (int j = j0; j <= j1; ++j) {
    const double y = (j + 0.5) * texel - cy;
    float* row = buf.data() + static_cast<size_t>(j & mask) * static_cast<size_t>(n);
    for (int i = i0; i <= i1; ++i) {
      const double x = (i + 0.5) * texel - cx;
      f(row[i & mask], x, y);
    }
  }
}

/// The ice texture seen from below: mottled brightness at several scales (brine channels,
/// granular ice), air bubbles (bright, some dark) and cracks (thin dark lines), all tileable.
std::vector<std::uint8_t> makeTexture(const IceSurfaceParams& p, const detail::GradientTable& G) {
  const int n = p.texture_size;
  const double tile = n * p.texel;
  detail::SplitMix rng(subSeed(p.seed, 3));

  // Mottling: three tileable octaves; the lattice period must divide the tile.
  std::vector<float> base(static_cast<size_t>(n) * static_cast<size_t>(n), 0.55f);
  // Each octave is sampled at a quarter of its wavelength or finer (stride texels), then refined
  // bilinearly onto the tile with wrap-around; rows are independent: parallel and deterministic.
  for (auto [wl, w] : {std::pair{0.45, 0.17}, std::pair{0.12, 0.12}, std::pair{0.03, 0.07}}) {
    const int period = std::max(1, static_cast<int>(std::lround(tile / wl)));
    const detail::NoiseOctave o = makeOctave(rng, tile / period, w, period);
    int stride = 1;
    while (stride < 8 && n % (2 * stride) == 0 && 2 * stride * p.texel <= 0.1 * wl) stride *= 2;
    const int m = n / stride;
    std::vector<float> coarse(static_cast<size_t>(m) * static_cast<size_t>(m), 0.0f);
    cv::parallel_for_(cv::Range(0, m), [&](const cv::Range& r) {
      for (int j = r.start; j < r.end; ++j)
        o.addRow(G, 0.5 * p.texel, (j * stride + 0.5) * p.texel, stride * p.texel, m,
                 &coarse[static_cast<size_t>(j) * static_cast<size_t>(m)]);
    });
    cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& r) {
      for (int j = r.start; j < r.end; ++j) {
        const int jc = j / stride, jc1 = (jc + 1) % m;
        const float b = static_cast<float>(j - jc * stride) / stride;
        const float* c0 = &coarse[static_cast<size_t>(jc) * static_cast<size_t>(m)];
        const float* c1 = &coarse[static_cast<size_t>(jc1) * static_cast<size_t>(m)];
        float* row = &base[static_cast<size_t>(j) * static_cast<size_t>(n)];
        for (int i = 0; i < n; ++i) {
          const int ic = i / stride, ic1 = (ic + 1) % m;
          const float a = static_cast<float>(i - ic * stride) / stride;
          const float top = c0[ic] + a * (c0[ic1] - c0[ic]), bot = c1[ic] + a * (c1[ic1] - c1[ic]);
          row[i] += top + b * (bot - top);
        }
      }
    });
  }

  // Air bubbles: smooth bumps (1 - (d/r)^2)^2, 3 of 4 bright (light scattered back by the air),
  // the rest dark.  Radii log-uniform in [2, 8] mm (0.5-2 px at 1.5 m).
  const long n_bubbles = std::lround(p.bubble_density * tile * tile);
  for (long k = 0; k < n_bubbles; ++k) {
    const double cx = rng.uniform(0.0, tile), cy = rng.uniform(0.0, tile);
    const double r = 0.002 * std::exp(rng.uniform(0.0, std::log(4.0)));
    const double a = rng.uniform() < 0.75 ? rng.uniform(0.15, 0.4) : -rng.uniform(0.1, 0.25);
    // A bubble smaller than a texel is still drawn, spread over one texel, with its energy kept.
    const double re = std::max(r, 0.75 * p.texel);
    const double ae = a * (r * r) / (re * re);
    splat(base, n, p.texel, cx, cy, re, [&](float& t, double x, double y) {
      const double q = (x * x + y * y) / (re * re);
      if (q < 1.0) t += static_cast<float>(ae * (1.0 - q) * (1.0 - q));
    });
  }

  // Cracks: random-walk polylines (1 cm steps, slowly turning), 1-2.5 mm half width, anti-aliased,
  // some with one branch; darkness multiplies (minimum where cracks cross, no double darkening).
  std::vector<float> crack(base.size(), 1.0f);
  const long n_cracks = std::lround(p.crack_density * tile * tile);
  const auto drawCrack = [&](double x, double y, double heading, double length, double hw, double dark) {
    const double step = 0.01;
    const int steps = std::max(1, static_cast<int>(length / step));
    for (int s = 0; s < steps; ++s) {
      heading += 0.12 * rng.normal();
      const double x2 = x + step * std::cos(heading), y2 = y + step * std::sin(heading);
      const double sx = x2 - x, sy = y2 - y, l2 = sx * sx + sy * sy;
      const double mx = 0.5 * (x + x2), my = 0.5 * (y + y2);
      splat(crack, n, p.texel, mx, my, 0.5 * step + hw + p.texel, [&](float& t, double px, double py) {
        // (px, py) is relative to the segment's midpoint; distance to the segment.
        const double ax = px + 0.5 * sx, ay = py + 0.5 * sy;
        const double u = std::clamp((ax * sx + ay * sy) / l2, 0.0, 1.0);
        const double d = std::hypot(ax - u * sx, ay - u * sy);
        const double cover = std::clamp((hw + 0.5 * p.texel - d) / p.texel, 0.0, 1.0);
        t = std::min(t, static_cast<float>(1.0 - dark * cover));
      });
      x = x2;
      y = y2;
    }
    return std::pair{x, y};
  };
  for (long k = 0; k < n_cracks; ++k) {
    const double x = rng.uniform(0.0, tile), y = rng.uniform(0.0, tile);
    const double heading = rng.uniform(0.0, kTwoPi), length = rng.uniform(0.4, 2.5);
    const double hw = rng.uniform(0.001, 0.0025), dark = rng.uniform(0.35, 0.6);
    const bool branch = rng.uniform() < 0.3;
    const double split = rng.uniform(0.2, 0.8);
    auto [bx, by] = drawCrack(x, y, heading, split * length, hw, dark);
    drawCrack(bx, by, heading, (1.0 - split) * length, hw, dark);
    if (branch) drawCrack(bx, by, heading + (rng.uniform() < 0.5 ? 1.0 : -1.0) * rng.uniform(0.5, 1.2),
                          rng.uniform(0.2, 0.6) * length, 0.7 * hw, dark);
  }

  std::vector<std::uint8_t> tex(base.size());
  for (size_t k = 0; k < base.size(); ++k) {
    const float v = std::clamp(base[k] * crack[k], 0.0f, 1.0f);
    tex[k] = static_cast<std::uint8_t>(static_cast<int>(255.0f * v + 0.5f));
  }
  return tex;
}

/// Ray parameter where the ray leaves hole h's footprint (in xy), or +inf if it never does.
double holeExit(const Hole& h, const Vec3& o, const Vec3& d) {
  if (h.round) {
    const double px = o.x() - h.x, py = o.y() - h.y;
    const double a = d.x() * d.x() + d.y() * d.y();
    if (a < 1e-300) return std::numeric_limits<double>::infinity();
    const double b = px * d.x() + py * d.y(), c = px * px + py * py - h.half_x * h.half_x;
    const double disc = b * b - a * c;
    return disc <= 0.0 ? -std::numeric_limits<double>::infinity() : (-b + std::sqrt(disc)) / a;
  }
  double t = std::numeric_limits<double>::infinity();
  if (d.x() != 0.0) t = std::min(t, ((d.x() > 0.0 ? h.x + h.half_x : h.x - h.half_x) - o.x()) / d.x());
  if (d.y() != 0.0) t = std::min(t, ((d.y() > 0.0 ? h.y + h.half_y : h.y - h.half_y) - o.y()) / d.y());
  return t;
}

}  // namespace

IceSurface::IceSurface(const IceSurfaceParams& p) : p_(p) {
  validate(p_);
  auto impl = std::make_shared<Impl>();
  impl->mean_z = p_.mean_z;
  impl->water_level_z = p_.water_level_z;
  impl->holes = p_.holes;
  impl->markers = p_.markers;
  impl->hole_albedo = p_.hole_albedo;

  // Undulation: three plane waves of wavelengths around undulation_wavelength in random directions;
  // amplitudes sum to undulation_amplitude (a peak bound).
  detail::SplitMix rng_u(subSeed(p_.seed, 1));
  double slope = 0.0;
  if (p_.undulation_amplitude > 0.0) {
    for (auto [scale, weight] : {std::pair{1.0, 0.5}, std::pair{0.63, 0.3}, std::pair{1.6, 0.2}}) {
      const double wl = p_.undulation_wavelength * scale * rng_u.uniform(0.9, 1.1);
      const double dir = rng_u.uniform(0.0, kTwoPi), k = kTwoPi / wl;
      detail::Undulation w{k * std::cos(dir), k * std::sin(dir), rng_u.uniform(0.0, kTwoPi),
                           weight * p_.undulation_amplitude};
      slope += w.amplitude * k;
      impl->waves.push_back(w);
    }
  }
  // Roughness: three octaves of gradient noise (wavelength halving, amplitude 4:2:1, summing to
  // roughness_amplitude), each lattice rotated and shifted.
  detail::SplitMix rng_r(subSeed(p_.seed, 2));
  if (p_.roughness_amplitude > 0.0) {
    for (auto [scale, weight] : {std::pair{1.0, 4.0 / 7.0}, std::pair{0.5, 2.0 / 7.0}, std::pair{0.25, 1.0 / 7.0}}) {
      const double wl = p_.roughness_wavelength * scale;
      detail::NoiseOctave o = makeOctave(rng_r, wl, weight * p_.roughness_amplitude);
      slope += o.amplitude * detail::kGradientNoiseNorm * detail::kGradientNoiseSlope / wl;
      impl->roughness.push_back(o);
    }
  }
  impl->slope_bound = slope;
  const double amp = p_.undulation_amplitude + p_.roughness_amplitude;
  impl->z_min = p_.mean_z - amp;
  impl->z_max = p_.mean_z + amp;

  // Metres-scale brightness (analytic; evaluated per pixel via the renderer's height raster).
  detail::SplitMix rng_b(subSeed(p_.seed, 4));
  impl->brightness_base = 1.0;
  if (p_.brightness_variation > 0.0) {
    impl->brightness.push_back(makeOctave(rng_b, 4.0, 0.65 * p_.brightness_variation));
    impl->brightness.push_back(makeOctave(rng_b, 1.3, 0.35 * p_.brightness_variation));
  }

  impl->tex_n = p_.texture_size;
  impl->tex_mask = p_.texture_size - 1;
  impl->texel = p_.texel;
  impl->inv_texel = 1.0 / p_.texel;
  impl->texture = makeTexture(p_, impl->grad);
  impl_ = std::move(impl);
}

double IceSurface::iceZ(double x, double y) const { return impl_->height(x, y); }

Eigen::Vector2d IceSurface::iceGradient(double x, double y) const {
  double gx = 0.0, gy = 0.0;
  impl_->height(x, y, &gx, &gy);
  return {gx, gy};
}

double IceSurface::minZ() const { return impl_->z_min; }
double IceSurface::maxZ() const { return impl_->z_max; }

bool IceSurface::inHole(double x, double y) const {
  for (const Hole& h : impl_->holes)
    if (detail::insideHole(h, x, y)) return true;
  return false;
}

namespace {

/// First crossing of the (hole-free) underside along o + t d, t in [t_begin, max_range].
/// f(t) = z(t) - iceZ(x(t), y(t)) < 0 below the ice; |f'| <= L = d_z + slope_bound |d_xy|, so a
/// step of -f/L can never jump over a crossing (Lipschitz march).  Close to the surface a
/// Newton overshoot brackets the root, then safeguarded Newton refines it.
std::optional<double> firstCrossing(const detail::IceSurfaceTables& T, const Vec3& o, const Vec3& d,
                                    double t_begin, double max_range) {
  const double dxy = std::hypot(d.x(), d.y());
  const double L = d.z() + T.slope_bound * dxy;
  const auto eval = [&](double t, double& fp) {
    double gx = 0.0, gy = 0.0;
    const double h = T.height(o.x() + t * d.x(), o.y() + t * d.y(), &gx, &gy);
    fp = d.z() - gx * d.x() - gy * d.y();
    return o.z() + t * d.z() - h;
  };
  const auto refine = [&](double a, double b, double fb, double fpb) {
    // Invariant: f(a) < 0 <= f(b).
    double t = b, f = fb, fp = fpb;
    for (int k = 0; k < 200 && std::abs(f) > 1e-11 && b - a > 1e-13; ++k) {
      double m = t - f / fp;
      if (!(fp > 0.0) || !(m > a) || !(m < b)) m = 0.5 * (a + b);
      t = m;
      f = eval(t, fp);
      (f < 0.0 ? a : b) = t;
    }
    return t;
  };
  // Beyond t_top the ray is above every point of the underside.
  const double t_top = (T.z_max - o.z()) / d.z();
  const double t_end = std::min(max_range, t_top);
  double t = std::max(t_begin, (T.z_min - o.z()) / d.z());
  if (t > t_end) return std::nullopt;
  double t_prev = t;
  constexpr double kMinStep = 1e-5;  // m: a ridge the ray grazes by less than this is not a hit
  for (int it = 0; it < 200000; ++it) {
    double fp = 0.0;
    const double f = eval(t, fp);
    if (f >= 0.0) {
      if (t == t_prev) return t;  // on the surface at the start of the slab
      return refine(t_prev, t, f, fp);
    }
    if (f > -1e-12) return t;
    if (-f < 1e-3 && fp > 0.25 * L) {
      // Steady approach within a millimetre: twice the Newton step brackets the root (the height
      // field is smooth over this distance: its finest wavelength is roughness_wavelength / 4).
      const double tb = t - 2.0 * f / fp;
      double fpb = 0.0;
      const double fb = tb <= t_end ? eval(tb, fpb) : -1.0;
      if (fb >= 0.0) return refine(t, tb, fb, fpb);
    }
    t_prev = t;
    t += std::max(-f / L, kMinStep);
    if (t >= t_end) {
      // Last chance at the end of the range (at t_top the ray is above the ice: f >= 0 there).
      double fpe = 0.0;
      const double fe = eval(t_end, fpe);
      if (fe >= 0.0) return refine(t_prev, t_end, fe, fpe);
      return std::nullopt;
    }
  }
  return std::nullopt;  // pathological grazing ray: report no return
}

}  // namespace

std::optional<RayHit> IceSurface::cast(const Vec3& origin, const Vec3& dir, double max_range) const {
  const detail::IceSurfaceTables& T = *impl_;
  if (!(dir.z() > 1e-12) || !(max_range > 0.0) || !origin.allFinite()) return std::nullopt;
  const Vec3 d = dir.normalized();
  Vec3 o = origin;
  double t0 = 0.0;  // range already travelled (when re-entering from a hole wall)
  for (int pass = 0; pass < 8; ++pass) {
    // An origin in a hole's column above the underside is in the hole's water (the vehicle
    // surfacing): it sees the water surface or the hole wall.
    std::optional<double> tc;
    const Hole* hole = nullptr;
    const double fz = o.z() - T.height(o.x(), o.y());
    if (fz >= 0.0) {
      for (const Hole& h : T.holes)
        if (detail::insideHole(h, o.x(), o.y())) hole = &h;
      if (hole == nullptr) return std::nullopt;  // inside the ice
      tc = 0.0;
    } else {
      tc = firstCrossing(T, o, d, 0.0, max_range - t0);
      if (!tc) return std::nullopt;
      const Vec3 p = o + *tc * d;
      for (const Hole& h : T.holes)
        if (detail::insideHole(h, p.x(), p.y())) {
          hole = &h;
          break;
        }
      if (hole == nullptr) return RayHit{t0 + *tc, p, false};
    }
    // Up the hole: the water surface, unless the ray leaves the hole's footprint first (wall).
    const double t_water = std::max((T.water_level_z - o.z()) / d.z(), *tc);
    const double t_exit = holeExit(*hole, o, d);
    if (t_water <= t_exit) {
      if (t0 + t_water > max_range) return std::nullopt;
      return RayHit{t0 + t_water, o + t_water * d, true};
    }
    const Vec3 pw = o + t_exit * d;
    if (t0 + t_exit > max_range) return std::nullopt;
    if (pw.z() >= T.height(pw.x(), pw.y())) return RayHit{t0 + t_exit, pw, true};  // the wall
    // Left the hole below the underside (grazing ray): carry on under the ice from there.
    t0 += t_exit + 1e-9;
    o = pw + 1e-9 * d;
  }
  return std::nullopt;
}

float IceSurface::albedo(double x, double y) const {
  const detail::IceSurfaceTables& T = *impl_;
  for (const Hole& h : T.holes)
    if (detail::insideHole(h, x, y)) return static_cast<float>(T.hole_albedo);
  double a = T.iceAlbedo(x, y);
  for (const SurfaceMarker& m : T.markers) {
    const double c = detail::markerCoverage(m, x, y);
    a += c * (m.albedo - a);
  }
  return static_cast<float>(a);
}

std::vector<Hole> IceSurface::transectHoles(double x0, double y0, double length, double spacing, double radius) {
  std::vector<Hole> holes;
  holes.push_back(Hole{x0, y0, 0.5, 0.5, false});
  if (spacing > 0.0)
    for (double x = spacing; x <= length + 1e-9; x += spacing) holes.push_back(Hole{x0 + x, y0, radius, radius, true});
  return holes;
}

}  // namespace dvio::sim
