// Trajectory alignment before the absolute trajectory error (ATE) is computed.
//
// Umeyama (1991), "Least-squares estimation of transformation parameters between two point
// patterns": for points x_i (estimate) and y_i (ground truth) it finds the rotation R, translation
// t and scale c minimizing (1/n) Σ |y_i - (c R x_i + t)|² in closed form from the SVD of the
// cross-covariance Σ_xy = (1/n) Σ (y_i - μ_y)(x_i - μ_x)ᵀ = U D Vᵀ:
//   R = U S Vᵀ, S = diag(1, 1, det(U) det(V)),  c = tr(D S) / σ_x²,  t = μ_y - c R μ_x.
// `posyaw` restricts R to a rotation about the global z axis (no scale): for a VIO the gravity
// direction (roll, pitch) is observable, so only the 4 unobservable degrees of freedom (position
// and yaw) may be fitted away (Zhang & Scaramuzza 2018, the paper's ATE reference).
// `origin` puts the first estimated pose onto the first ground-truth pose (evo's --align_origin);
// `scale` applies only the Umeyama scale (evo's --correct_scale without --align), for monocular runs.
#pragma once

#include <string>
#include <vector>

#include "dvio/math.hpp"

namespace dvio::eval {

enum class AlignMode {
  kSe3,     ///< rotation + translation (Umeyama without scale)
  kSim3,    ///< rotation + translation + scale (Umeyama)
  kPosYaw,  ///< translation + rotation about the gravity (z) axis
  kNone,    ///< identity
  kOrigin,  ///< the rigid transform that puts the first estimated pose on the first ground-truth pose
  kScale,   ///< the Umeyama (sim3) scale alone, about the estimate's origin; no rotation or translation
};

/// The one default of `dvio eval`, `dvio run`, `dvio matrix` and `dvio sweep` (issue 13 item 8):
/// se3 over the first 90 s, the paper's Table II (Sec. V-B) and evo's `-a` on that window.
inline constexpr AlignMode kDefaultAlign = AlignMode::kSe3;
inline constexpr double kDefaultAlignWindow = 90.0;

/// Every mode's name, for the command lines' choices.
const std::vector<std::string>& alignModeNames();

/// "se3", "sim3", "posyaw", "none", "origin", "scale" -> mode; anything else throws dvio::UsageError.
AlignMode parseAlignMode(const std::string& name);
const char* alignModeName(AlignMode mode);
/// Fewest point pairs that determine the transform (3 for se3/sim3/scale, 2 for posyaw, 1 for
/// origin, 0 for none).
int minimumAlignmentPoses(AlignMode mode);

/// A similarity transform x -> s R x + t applied to an estimated trajectory.
struct Similarity {
  Mat3 R = Mat3::Identity();
  Vec3 t = Vec3::Zero();
  double s = 1.0;
  Vec3 apply(const Vec3& p) const { return s * (R * p) + t; }
  /// Orientation of a body after the transform: R_ItoG' = R R_ItoG.
  Quat apply(const Quat& q_ItoG) const { return (Quat(R) * q_ItoG).normalized(); }
  double yaw() const { return yawOf(R); }
};

/// Umeyama fit of `est` onto `gt` (same length).  Throws dvio::InputError when fewer than 3 pairs
/// are given, when the estimate points do not spread (all at one place) or when they are collinear
/// (the rotation about their line is then undetermined).
Similarity alignUmeyama(const std::vector<Vec3>& est, const std::vector<Vec3>& gt, bool with_scale);

/// Yaw + translation fit: with centred points a_i = x_i - μ_x, b_i = y_i - μ_y the cost
/// Σ |b_i - Rz(ψ) a_i|² is minimal at ψ = atan2(Σ (a_x b_y - a_y b_x), Σ (a_x b_x + a_y b_y)).
/// Throws dvio::InputError with fewer than 2 pairs or no horizontal spread.
Similarity alignPosYaw(const std::vector<Vec3>& est, const std::vector<Vec3>& gt);

/// The rigid transform T with T * est0 = gt0 (positions and orientations): evo's align_origin.
Similarity alignOrigin(const Vec3& p_est0, const Quat& q_est0, const Vec3& p_gt0, const Quat& q_gt0);

/// Dispatches on the positional modes (kNone returns the identity; kOrigin is alignOrigin's and
/// throws std::invalid_argument here).
Similarity align(AlignMode mode, const std::vector<Vec3>& est, const std::vector<Vec3>& gt);

}  // namespace dvio::eval
