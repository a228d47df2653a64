// Feature triangulation for the MSCKF update (paper §III.E: the feature position ^G p_f that Eq. 8 is
// linearized about).  Two stages:
//  1. linear: the point closest (least squares, perpendicular distances) to all observation rays,
//     solved in the anchor camera frame; the condition number of its 3x3 normal matrix measures the
//     parallax (for two rays at angle θ it is 4/θ²), so pure rotation and too small baselines fail it;
//  2. inverse-depth Levenberg-Marquardt on the normalized-plane reprojection error in the anchor
//     frame, with (α, β, ρ) = (x/z, y/z, 1/z), which stays well behaved for distant points.
// Depth checks bound the result in the anchor and require it in front of every camera.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "visual_msckf/camera_measurement.hpp"

namespace dvio::visual {

struct TriangulationOptions {
  double max_condition = 1e4;  ///< linear stage: largest allowed λmax/λmin of the normal matrix
  double min_depth = 0.1;      ///< m, in the anchor frame (and > 0 in every observing camera)
  double max_depth = 50.0;     ///< m, in the anchor frame
  int max_iterations = 20;     ///< Levenberg-Marquardt iterations
  double initial_lambda = 1e-3;
  /// Stop when the (α, β, ρ) step is below this (relative): 1e-8 of a normalized coordinate is
  /// 4e-6 px at f = 400, far below the pixel noise.
  double step_tolerance = 1e-8;
};

/// One observation: the camera pose of the clone in G and the normalized undistorted coordinates.
struct RayObservation {
  CameraPose camera;
  Vec2 uv = Vec2::Zero();
};

enum class TriangulationStatus {
  Ok,
  TooFewObservations,
  IllConditioned,    ///< parallax too small (pure rotation, short baseline)
  DepthOutOfRange,   ///< behind a camera, nearer than min_depth or beyond max_depth
  NotFinite,
};

const char* toString(TriangulationStatus s);

struct TriangulationResult {
  TriangulationStatus status = TriangulationStatus::TooFewObservations;
  Vec3 p_G = Vec3::Zero();        ///< refined position in G
  Vec3 p_anchor = Vec3::Zero();   ///< refined position in the anchor camera frame
  Vec3 p_G_linear = Vec3::Zero(); ///< linear-stage position in G
  double condition = 0.0;         ///< of the linear normal matrix
  double rms_error = 0.0;         ///< RMS normalized-plane reprojection error after refinement
  int iterations = 0;
  bool ok() const { return status == TriangulationStatus::Ok; }
};

class Triangulator {
 public:
  explicit Triangulator(TriangulationOptions o = {}) : opt_(o) {}
  const TriangulationOptions& options() const { return opt_; }

  /// Triangulates from `obs` with obs[anchor] as the anchor frame.
  TriangulationResult triangulate(const std::vector<RayObservation>& obs, size_t anchor) const;

  /// The anchor a caller would pick: the observation nearest the optical axis (smallest |uv|),
  /// where the inverse-depth parameters (α, β) are smallest.
  static size_t nearestToAxis(const std::vector<RayObservation>& obs);

 private:
  TriangulationOptions opt_;
  /// Anchor-relative views of the feature being refined; kept to avoid an allocation per feature
  /// (a Triangulator is used by one thread at a time).
  struct RelativeView {
    Mat3 R_AtoC;
    Vec3 p_AinC;
    Vec2 uv;
  };
  mutable std::vector<RelativeView> views_;
  static double cost(const std::vector<RelativeView>& v, const Vec3& x);
};

}  // namespace dvio::visual
