// Simulated upward camera looking at the IceSurface: `render` mode ray-casts every pixel into the
// textured ice; `features` mode projects fixed landmarks on the surface (PRODUCT.md §6).
#pragma once

#include <memory>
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
  double max_range = 8.0;         ///< m (beyond it neither landmarks nor ice are seen)
  // Render mode: grey = ambient + gain * albedo * lamp(range, angle), see CameraSimulator::lamp.
  double gain = 215.0;            ///< grey levels for albedo 1 on the optical axis at reference_range
  double ambient = 6.0;           ///< grey levels where nothing is lit (no ice within max_range)
  double reference_range = 1.5;   ///< m
  // Features mode: the x/y extent of the ice covered with landmarks (the scenario's area).
  double landmark_x_min = -10.0, landmark_x_max = 60.0;
  double landmark_y_min = -10.0, landmark_y_max = 10.0;
  /// Render mode: shade one pixel at a time (the reference loop) instead of four at a time.  The
  /// two give the same image byte for byte (tests/sim_world: VectorizedShadingIsByteForByteTheScalarLoop);
  /// not a scenario parameter.
  bool scalar_shading = false;
};

class CameraSimulator {
 public:
  /// Keeps a copy of `ice` (cheap: its tables are shared).  Throws dvio::InputError naming the
  /// field when a parameter is out of range.
  CameraSimulator(const IceSurface& ice, const CameraModel& cam, const Extrinsic& imu_T_cam,
                  const CameraSimParams& p, std::uint64_t seed);

  /// 8-bit grey image seen from the IMU pose (q_ItoG, p_G).  `blur_to` (optional) is the pose at
  /// the end of the exposure for motion blur.  Thread-safe (const, no shared mutable state).
  cv::Mat render(const Quat& q_ItoG, const Vec3& p_G, std::uint64_t frame_seed,
                 const StampedPose* blur_to = nullptr) const;

  /// Noisy normalized observations of the landmarks in view (features mode).
  std::vector<FeatureObservation> observe(const Quat& q_ItoG, const Vec3& p_G, std::mt19937_64& rng) const;

  /// The landmark positions (G) — for tests and depth evaluation.
  const std::vector<Vec3>& landmarks() const;

  /// Lamp and lens illumination factor (1 on the axis at reference_range): range term
  /// (1 + f) / (1 + f (r / r_ref)^2) — spreading of the vehicle's lamp — times the off-axis term
  /// 1 - f sin^2(angle) (beam pattern and vignetting), f = falloff.
  double lamp(double range, double cos_angle) const;

  /// Camera pose in G for an IMU pose: R_CtoG = R_ItoG R_CtoI, p_C = p_G + R_ItoG ^I p_C.
  void cameraPose(const Quat& q_ItoG, const Vec3& p_G, Mat3& R_CtoG, Vec3& p_CinG) const;

  const CameraModel& camera() const { return cam_; }
  const CameraSimParams& params() const { return p_; }

 private:
  struct Tables;
  IceSurface ice_;
  CameraModel cam_;
  Extrinsic imu_T_cam_;
  CameraSimParams p_;
  std::uint64_t seed_;
  std::vector<Vec3> landmarks_;
  std::shared_ptr<const Tables> tables_;  ///< per-pixel rays, landmark grid, noise table
};

}  // namespace dvio::sim
