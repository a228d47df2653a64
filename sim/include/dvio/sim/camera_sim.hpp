// Simulated upward camera looking at the IceSurface: `render` mode ray-casts every pixel into the
// textured ice; `features` mode projects fixed landmarks on the surface (PRODUCT.md §6).
#pragma once

#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "dvio/camera_model.hpp"
#include "dvio/dataset.hpp"
#include "dvio/measurement.hpp"
#include "dvio/sim/ice_surface.hpp"

namespace dvio::sim {

struct CameraSimParams {
  double rate = 15.0;             ///< Hz
  double pixel_noise = 1.0;       ///< px, features mode (applied in pixels, stored normalized)
  double image_noise = 2.0;       ///< grey levels SD, render mode
  double falloff = 0.35;          ///< illumination fall-off strength (vignetting + range)
  double exposure = 0.02;         ///< s, for motion blur (0: none)
  int blur_samples = 0;           ///< sub-poses for motion blur (0: off)
  double landmark_density = 6.0;  ///< landmarks per m^2 of ice, features mode
  double max_range = 8.0;         ///< m
};

class CameraSimulator {
 public:
  CameraSimulator(const IceSurface& ice, const PinholeRadtan& cam, const Extrinsic& imu_T_cam,
                  const CameraSimParams& p, std::uint64_t seed);

  /// 8-bit grey image seen from the IMU pose (q_ItoG, p_G).  `blur_to` (optional) is the pose at
  /// the end of the exposure for motion blur.
  cv::Mat render(const Quat& q_ItoG, const Vec3& p_G, std::uint64_t frame_seed,
                 const StampedPose* blur_to = nullptr) const;

  /// Noisy normalized observations of the landmarks in view (features mode).
  std::vector<FeatureObservation> observe(const Quat& q_ItoG, const Vec3& p_G, std::mt19937_64& rng) const;

  /// The landmark positions (G) — for tests and depth evaluation.
  const std::vector<Vec3>& landmarks() const;
};

}  // namespace dvio::sim
