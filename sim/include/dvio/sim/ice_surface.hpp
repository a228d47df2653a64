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

struct IceSurfaceParams {
  double mean_z = 1.5;            ///< mean z of the ice underside in G (m); vehicle starts at z = 0
  double water_level_z = 1.8;     ///< z of the water surface inside a hole (m)
  // Smooth undulation: sum of a few sinusoids (amplitude, wavelength) plus roughness (fractal noise).
  double undulation_amplitude = 0.25, undulation_wavelength = 12.0;
  double roughness_amplitude = 0.03, roughness_wavelength = 0.6;
  std::vector<Hole> holes;
  std::uint64_t seed = 1;
};

struct RayHit {
  double range = 0.0;  ///< distance along the ray (m)
  Vec3 point = Vec3::Zero();
  bool hole = false;   ///< the ray went up through a hole (range to the water surface there)
};

class IceSurface {
 public:
  explicit IceSurface(const IceSurfaceParams& p);
  const IceSurfaceParams& params() const { return p_; }

  /// z of the ice underside at (x, y) (ignores holes).
  double iceZ(double x, double y) const;
  bool inHole(double x, double y) const;
  /// Ray from `origin` along unit `dir` (dir.z > 0) to the ice, or to the water surface in a hole.
  std::optional<RayHit> cast(const Vec3& origin, const Vec3& dir, double max_range = 50.0) const;
  /// Texture value in [0, 1] at (x, y): ice with bubbles, cracks, brightness variation; holes dark.
  float albedo(double x, double y) const;

 private:
  IceSurfaceParams p_;
  struct Impl;
  std::shared_ptr<const Impl> impl_;
};

}  // namespace dvio::sim
