// The under-ice world (PRODUCT.md §6): the ice underside as a height field with holes and a
// texture.  One model serves the DVL ray casts and the camera renderer, so visual depth and DVL
// ranges agree.  Global frame G: z up, origin at the vehicle's start position.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "dvio/math.hpp"

namespace dvio::sim {

struct Hole {
  double x = 0.0, y = 0.0;    ///< centre in G (m)
  double half_x = 0.5, half_y = 0.5;  ///< half extents (m): the deployment hole is 1 m x 1 m
  bool round = false;         ///< drilled holes are round (radius = half_x)
};

/// A disc of known albedo painted on the ice (test and calibration aid: e.g. the renderer's
/// projection test finds its intensity centroid).  Replaces the ice texture where it covers it.
struct SurfaceMarker {
  double x = 0.0, y = 0.0;  ///< centre in G (m)
  double radius = 0.02;     ///< m
  double edge = 0.002;      ///< half width of the linear anti-aliased rim (m)
  double albedo = 1.0;      ///< [0, 1]
};

struct IceSurfaceParams {
  double mean_z = 1.5;            ///< mean z of the ice underside in G (m); vehicle starts at z = 0
  double water_level_z = 1.8;     ///< z of the water surface inside a hole (m)
  // Smooth undulation: sum of a few sinusoids (amplitude, wavelength) plus roughness (fractal noise).
  // Both amplitudes are peak bounds: |undulation| <= undulation_amplitude, |roughness| <=
  // roughness_amplitude, so mean_z +- their sum bounds the underside.
  double undulation_amplitude = 0.25, undulation_wavelength = 12.0;
  double roughness_amplitude = 0.03, roughness_wavelength = 0.6;
  std::vector<Hole> holes;
  std::uint64_t seed = 1;

  // Texture (albedo).  The fine detail lives in a periodic tile of texture_size^2 texels (a power
  // of two) precomputed in the constructor; a metres-scale analytic brightness variation on top of
  // it keeps the repetition from showing.
  double texel = 0.004;               ///< m per texel (~1 camera pixel at 1.5 m range)
  int texture_size = 2048;            ///< texels per tile side (power of two, >= 16)
  double bubble_density = 80.0;       ///< air bubbles per m^2
  double crack_density = 0.3;         ///< cracks per m^2
  double brightness_variation = 0.3;  ///< relative peak of the smooth brightness variation
  double hole_albedo = 0.03;          ///< the dark water in a hole
  std::vector<SurfaceMarker> markers;
};

struct RayHit {
  double range = 0.0;  ///< distance along the ray (m)
  Vec3 point = Vec3::Zero();
  bool hole = false;   ///< the ray went up through a hole (range to the water surface there)
};

class CameraSimulator;

class IceSurface {
 public:
  /// Throws dvio::InputError naming the offending field when a parameter is out of range.
  explicit IceSurface(const IceSurfaceParams& p);
  const IceSurfaceParams& params() const { return p_; }

  /// z of the ice underside at (x, y) (ignores holes).
  double iceZ(double x, double y) const;
  /// Analytic gradient (dz/dx, dz/dy) of iceZ.
  Eigen::Vector2d iceGradient(double x, double y) const;
  /// Guaranteed bounds of iceZ over the whole plane.
  double minZ() const;
  double maxZ() const;
  bool inHole(double x, double y) const;
  /// Ray from `origin` along unit `dir` (dir.z > 0) to the ice, or to the water surface in a hole.
  /// Returns the first crossing of the underside (Lipschitz-safe march, then safeguarded Newton to
  /// ~1e-10 m).  If that crossing lies in a hole the ray goes on up the hole to the water level
  /// (hole = true), or to the hole's wall if it leaves the hole first (hole = true as well: either
  /// way the return is not from the underside).  No hit within max_range, a ray with dir.z <= 0 or
  /// an origin inside the ice give nullopt.
  std::optional<RayHit> cast(const Vec3& origin, const Vec3& dir, double max_range = 50.0) const;
  /// Texture value in [0, 1] at (x, y): ice with bubbles, cracks, brightness variation; holes dark.
  float albedo(double x, double y) const;

  /// The paper's site (Sec. V): the 1 m x 1 m deployment hole centred at (x0, y0) and small round
  /// drilled holes of `radius` every `spacing` m along +x up to `length`.
  static std::vector<Hole> transectHoles(double x0, double y0, double length, double spacing = 10.0,
                                         double radius = 0.1);

 private:
  friend class CameraSimulator;
  IceSurfaceParams p_;
  struct Impl;
  std::shared_ptr<const Impl> impl_;
};

}  // namespace dvio::sim
