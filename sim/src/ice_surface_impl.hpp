// Internal to dvio_sim: the precomputed tables behind IceSurface, shared with the camera renderer
// (camera_sim.cpp) so that its per-pixel loop can inline the same height and texture functions
// that IceSurface::iceZ / albedo use (one surface model for DVL beams and camera, PRODUCT.md §6).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "dvio/sim/ice_surface.hpp"

namespace dvio::sim::detail {

/// splitmix64 finalizer: a cheap, platform-independent hash, so that a seed gives the same world on
/// every compiler and standard library (std:: distributions are implementation-defined).
inline std::uint64_t mix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

/// Hash of an integer lattice point under a key (one mixing round over a linear combination).
inline std::uint64_t hashLattice(std::int64_t i, std::int64_t j, std::uint64_t key) {
  return mix64(key + static_cast<std::uint64_t>(i) * 0x9e3779b97f4a7c15ULL +
               static_cast<std::uint64_t>(j) * 0xc2b2ae3d27d4eb4fULL);
}

/// Uniform double in [0, 1) from 53 bits of a hash.
inline double unit(std::uint64_t h) { return static_cast<double>(h >> 11) * 0x1.0p-53; }

/// Sequential deterministic random stream (splitmix64), platform independent.
struct SplitMix {
  std::uint64_t state;
  explicit SplitMix(std::uint64_t seed) : state(seed) {}
  std::uint64_t next() {
    const std::uint64_t z = state;
    state += 0x9e3779b97f4a7c15ULL;
    return mix64(z);  // mix64 adds the increment: the standard splitmix64 output
  }
  double uniform() { return unit(next()); }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  /// Standard normal by Box-Muller (one sample per call; the pair's second value is dropped).
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
};

/// floor() for the per-pixel loops (std::floor is a libm call without SSE4.1).
inline int fastFloor(double x) {
  const int i = static_cast<int>(x);
  return i - (x < static_cast<double>(i));
}
inline int fastFloor(float x) {
  const int i = static_cast<int>(x);
  return i - (x < static_cast<float>(i));
}

/// Quintic fade 6t^5 - 15t^4 + 10t^3 and its derivative: zero first and second derivatives at the
/// lattice lines, so the noise (and the ice height built from it) is C2 — the IMU/DVL/camera
/// simulation never sees kinks.
inline double fade(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }
inline double fadeDeriv(double t) { return 30.0 * t * t * (t * (t - 2.0) + 1.0); }

/// 2-D gradient ("Perlin") noise with a 256-entry table of unit gradients.  |n| <= sqrt(1/2), so
/// n * kGradientNoiseNorm lies in [-1, 1].
constexpr double kGradientNoiseNorm = 1.4142135623730951;
/// Bound on |grad n| per lattice unit: |sum w_i g_i| <= 1 plus |fade'| <= 15/8 times the two
/// corner dot products (each <= sqrt 2) of the interpolated edge: 1 + 2 * 1.875 * sqrt(2).
constexpr double kGradientNoiseSlope = 1.0 + 2.0 * 1.875 * 1.4142135623730951;

struct GradientTable {
  std::array<double, 256> gx{}, gy{};
  GradientTable() {
    for (int k = 0; k < 256; ++k) {
      // Evenly spaced directions (offset so that none is axis-aligned).
      const double a = 6.283185307179586 * (k + 0.5) / 256.0;
      gx[static_cast<size_t>(k)] = std::cos(a);
      gy[static_cast<size_t>(k)] = std::sin(a);
    }
  }
};

/// Gradient noise at (x, y) in lattice units; `period` > 0 wraps the lattice (tileable texture).
/// Returns n and writes dn/dx, dn/dy when the pointers are non-null.
inline double gradientNoise(const GradientTable& G, std::uint64_t key, double x, double y, int period,
                            double* dndx = nullptr, double* dndy = nullptr) {
  const int xi = fastFloor(x), yi = fastFloor(y);
  const double fx = x - xi, fy = y - yi;
  int x0 = xi, y0 = yi, x1 = xi + 1, y1 = yi + 1;
  if (period > 0) {
    x0 = ((x0 % period) + period) % period;
    y0 = ((y0 % period) + period) % period;
    x1 = (x0 + 1) % period;
    y1 = (y0 + 1) % period;
  }
  const auto g = [&](int i, int j, double& gxo, double& gyo) {
    const size_t k = static_cast<size_t>(hashLattice(i, j, key) >> 56);
    gxo = G.gx[k];
    gyo = G.gy[k];
  };
  double g00x, g00y, g10x, g10y, g01x, g01y, g11x, g11y;
  g(x0, y0, g00x, g00y);
  g(x1, y0, g10x, g10y);
  g(x0, y1, g01x, g01y);
  g(x1, y1, g11x, g11y);
  const double n00 = g00x * fx + g00y * fy;
  const double n10 = g10x * (fx - 1.0) + g10y * fy;
  const double n01 = g01x * fx + g01y * (fy - 1.0);
  const double n11 = g11x * (fx - 1.0) + g11y * (fy - 1.0);
  const double u = fade(fx), v = fade(fy);
  const double kx = n10 - n00, ky = n01 - n00, kxy = n00 - n10 - n01 + n11;
  if (dndx != nullptr) {
    const double du = fadeDeriv(fx), dv = fadeDeriv(fy);
    *dndx = g00x + u * (g10x - g00x) + v * (g01x - g00x) + u * v * (g00x - g10x - g01x + g11x) +
            du * (kx + v * kxy);
    *dndy = g00y + u * (g10y - g00y) + v * (g01y - g00y) + u * v * (g00y - g10y - g01y + g11y) +
            dv * (ky + u * kxy);
  }
  return n00 + u * kx + v * ky + u * v * kxy;
}

/// Gradient noise without derivatives from the four corner gradients g = {g00x, g00y, g10x, g10y,
/// g01x, g01y, g11x, g11y} of the cell and the position (fx, fy) inside it (same value as
/// gradientNoise).
inline double gradientNoiseInCell(const double* g, double fx, double fy) {
  const double n00 = g[0] * fx + g[1] * fy;
  const double n10 = g[2] * (fx - 1.0) + g[3] * fy;
  const double n01 = g[4] * fx + g[5] * (fy - 1.0);
  const double n11 = g[6] * (fx - 1.0) + g[7] * (fy - 1.0);
  const double u = fade(fx), v = fade(fy);
  return n00 + u * (n10 - n00) + v * (n01 - n00) + u * v * (n00 - n10 - n01 + n11);
}

/// One noise octave placed in the world: rotated, offset and scaled lattice.
struct NoiseOctave {
  double c = 1.0, s = 0.0;     ///< rotation of the lattice against G (avoids axis-aligned artefacts)
  double inv_wavelength = 1.0;  ///< lattice cells per metre
  double ox = 0.0, oy = 0.0;    ///< lattice offset
  double amplitude = 0.0;       ///< metres (height) or brightness units
  std::uint64_t key = 0;
  int period = 0;               ///< 0: unbounded lattice

  /// amplitude * normalized noise in [-amplitude, amplitude] and its world-frame gradient.
  double eval(const GradientTable& G, double x, double y, double* gx = nullptr, double* gy = nullptr) const {
    const double lx = (c * x + s * y) * inv_wavelength + ox;
    const double ly = (-s * x + c * y) * inv_wavelength + oy;
    double dx = 0.0, dy = 0.0;
    const double n = gradientNoise(G, key, lx, ly, period, gx ? &dx : nullptr, gx ? &dy : nullptr);
    const double a = amplitude * kGradientNoiseNorm;
    if (gx != nullptr) {
      // Chain rule through the rotation: d(l)/d(x,y) = inv_wavelength * [c s; -s c].
      *gx = a * inv_wavelength * (dx * c - dy * s);
      *gy = a * inv_wavelength * (dx * s + dy * c);
    }
    return a * n;
  }

  /// Adds eval(x0 + i step, y) to out[i], i < n, hashing the lattice gradients only when the row
  /// enters a new lattice cell (the renderer's height raster samples ~7-30 points per cell).
  void addRow(const GradientTable& G, double x0, double y, double step, int n, float* out) const {
    const double lx0 = (c * x0 + s * y) * inv_wavelength + ox, ly0 = (-s * x0 + c * y) * inv_wavelength + oy;
    const double dlx = c * step * inv_wavelength, dly = -s * step * inv_wavelength;
    const double a = amplitude * kGradientNoiseNorm;
    int cx = 0, cy = 0;
    bool have = false;
    double g[8];
    for (int i = 0; i < n; ++i) {
      const double lx = lx0 + i * dlx, ly = ly0 + i * dly;
      const int xi = fastFloor(lx), yi = fastFloor(ly);
      if (!have || xi != cx || yi != cy) {
        int x0i = xi, y0i = yi, x1i = xi + 1, y1i = yi + 1;
        if (period > 0) {
          x0i = ((x0i % period) + period) % period;
          y0i = ((y0i % period) + period) % period;
          x1i = (x0i + 1) % period;
          y1i = (y0i + 1) % period;
        }
        const int corners[4][2] = {{x0i, y0i}, {x1i, y0i}, {x0i, y1i}, {x1i, y1i}};
        for (int k = 0; k < 4; ++k) {
          const size_t h = static_cast<size_t>(hashLattice(corners[k][0], corners[k][1], key) >> 56);
          g[2 * k] = G.gx[h];
          g[2 * k + 1] = G.gy[h];
        }
        cx = xi;
        cy = yi;
        have = true;
      }
      out[i] += static_cast<float>(a * gradientNoiseInCell(g, lx - xi, ly - yi));
    }
  }
};

/// A plane wave of the smooth undulation: a cos(k . x + phase).
struct Undulation {
  double kx = 0.0, ky = 0.0, phase = 0.0, amplitude = 0.0;
};

struct IceSurfaceTables {
  GradientTable grad;
  double mean_z = 0.0, water_level_z = 0.0;
  std::vector<Undulation> waves;
  std::vector<NoiseOctave> roughness;
  std::vector<NoiseOctave> brightness;  ///< low-frequency multiplicative brightness (analytic)
  double brightness_base = 1.0;
  double z_min = 0.0, z_max = 0.0;  ///< bounds of iceZ (holes ignored)
  double slope_bound = 0.0;         ///< Lipschitz bound of iceZ (|grad| <= slope_bound)

  // Fine texture (bubbles, cracks, mottling): periodic tile of N x N texels, N a power of two.
  std::vector<std::uint8_t> texture;
  int tex_n = 0, tex_mask = 0;
  double texel = 0.004, inv_texel = 250.0;

  std::vector<Hole> holes;
  std::vector<SurfaceMarker> markers;
  double hole_albedo = 0.03;

  /// iceZ and its gradient (holes ignored).
  double height(double x, double y, double* gx = nullptr, double* gy = nullptr) const {
    double z = mean_z, dzx = 0.0, dzy = 0.0;
    for (const Undulation& w : waves) {
      const double arg = w.kx * x + w.ky * y + w.phase;
      z += w.amplitude * std::cos(arg);
      if (gx != nullptr) {
        const double d = -w.amplitude * std::sin(arg);
        dzx += d * w.kx;
        dzy += d * w.ky;
      }
    }
    for (const NoiseOctave& o : roughness) {
      double ox = 0.0, oy = 0.0;
      z += o.eval(grad, x, y, gx ? &ox : nullptr, gx ? &oy : nullptr);
      dzx += ox;
      dzy += oy;
    }
    if (gx != nullptr) {
      *gx = dzx;
      *gy = dzy;
    }
    return z;
  }

  /// iceZ - mean_z at the n points (x0 + i step, y), for the renderer's height raster: the plane
  /// waves by a rotation recurrence along the row (no cos per point), the roughness directly.
  void heightRow(double x0, double y, double step, int n, float* out) const {
    for (int i = 0; i < n; ++i) out[i] = 0.0f;
    for (const Undulation& w : waves) {
      const double a0 = w.kx * x0 + w.ky * y + w.phase, da = w.kx * step;
      double c = std::cos(a0), s = std::sin(a0);
      const double cd = std::cos(da), sd = std::sin(da);
      for (int i = 0; i < n; ++i) {
        out[i] += static_cast<float>(w.amplitude * c);
        const double c2 = c * cd - s * sd;
        s = s * cd + c * sd;
        c = c2;
        if ((i & 63) == 63) {  // re-anchor: keeps the recurrence's rounding drift far below 1e-12
          c = std::cos(a0 + (i + 1) * da);
          s = std::sin(a0 + (i + 1) * da);
        }
      }
    }
    for (const NoiseOctave& o : roughness) o.addRow(grad, x0, y, step, n, out);
  }

  /// Smooth multiplicative brightness variation of the ice (patchy snow cover above it, ice
  /// thickness): metres-scale, evaluated analytically.
  double brightnessFactor(double x, double y) const {
    double b = brightness_base;
    for (const NoiseOctave& o : brightness) b += o.eval(grad, x, y);
    return b;
  }

  /// Bilinear lookup of the fine texture tile at texture coordinates (u, v) in texels, where texel
  /// (i, j) has its centre at (i, j).  Float version for the renderer.
  float fineTexture(float u, float v) const {
    const int i = fastFloor(u), j = fastFloor(v);
    const float a = u - static_cast<float>(i), b = v - static_cast<float>(j);
    const int i0 = i & tex_mask, i1 = (i + 1) & tex_mask;
    const size_t r0 = static_cast<size_t>(j & tex_mask) * static_cast<size_t>(tex_n);
    const size_t r1 = static_cast<size_t>((j + 1) & tex_mask) * static_cast<size_t>(tex_n);
    const float t00 = texture[r0 + static_cast<size_t>(i0)], t10 = texture[r0 + static_cast<size_t>(i1)];
    const float t01 = texture[r1 + static_cast<size_t>(i0)], t11 = texture[r1 + static_cast<size_t>(i1)];
    const float top = t00 + a * (t10 - t00), bot = t01 + a * (t11 - t01);
    return (top + b * (bot - top)) * (1.0f / 255.0f);
  }

  /// Texture coordinates of world point (x, y), reduced modulo the tile so floats keep precision.
  void textureCoords(double x, double y, double& u, double& v) const {
    const double period = static_cast<double>(tex_n);
    u = x * inv_texel - 0.5;
    v = y * inv_texel - 0.5;
    u -= period * std::floor(u / period);
    v -= period * std::floor(v / period);
  }

  /// Ice albedo without holes and markers: fine texture times the smooth brightness, in [0, 1].
  float iceAlbedo(double x, double y) const {
    double u, v;
    textureCoords(x, y, u, v);
    const double a = fineTexture(static_cast<float>(u), static_cast<float>(v)) * brightnessFactor(x, y);
    return static_cast<float>(std::min(1.0, std::max(0.0, a)));
  }
};

inline bool insideHole(const Hole& h, double x, double y) {
  const double dx = x - h.x, dy = y - h.y;
  if (h.round) return dx * dx + dy * dy <= h.half_x * h.half_x;
  return std::abs(dx) <= h.half_x && std::abs(dy) <= h.half_y;
}

/// Marker coverage in [0, 1] at distance d from its centre: 1 inside, linear edge of +-edge (so the
/// rendered disc is anti-aliased and its intensity centroid is unbiased).
inline double markerCoverage(const SurfaceMarker& m, double x, double y) {
  const double dx = x - m.x, dy = y - m.y, e = std::max(m.edge, 1e-9), reach = m.radius + e;
  if (dx * dx + dy * dy >= reach * reach) return 0.0;
  const double d = std::sqrt(dx * dx + dy * dy);
  if (d <= m.radius - e) return 1.0;
  if (d >= m.radius + e) return 0.0;
  return 0.5 * (m.radius + e - d) / e;
}

}  // namespace dvio::sim::detail

namespace dvio::sim {
/// The tables are the whole of IceSurface's hidden state.
struct IceSurface::Impl : detail::IceSurfaceTables {};
}  // namespace dvio::sim
