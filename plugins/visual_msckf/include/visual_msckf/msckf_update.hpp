// The MSCKF feature update (paper §III.E, Eq. 9-10; Mourikis & Roumeliotis 2007).
//
// For one feature seen in n clones, the stacked residual linearized about the triangulated ^G p_f is
//   r = H_x x̃ + H_f ^G p̃_f + n_C                                           (Eq. 9)
// with 2n rows.  Projecting on the left nullspace N of H_f (Householder QR of H_f: Qᵀ H_f = [R; 0],
// N = the last 2n-3 columns of Q) removes the feature error:
//   Nᵀ r = Nᵀ H_x x̃ + Nᵀ n_C                                                (Eq. 10)
// With a camera model in the options the residual of each observation is in pixels (the measured
// normalized point mapped back through the lens, minus the predicted pixel) and is whitened by σ_px;
// without one it is on the normalized plane, whitened by σ_px converted with the focal length
// (σ_px / f_x for u, σ_px / f_y for v), which is right only for a lens without distortion.  Either
// way the noise is the identity before and after the (orthogonal) projection.
// Each feature passes a chi-square test against its innovation covariance; the accepted features
// are stacked and compressed (QR of the stacked Jacobian, or the equivalent square-root
// information factor) into at most as many rows as state columns, handed to Kernel::update with R=I.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <optional>
#include <utility>
#include <vector>

#include "dvio/chi2.hpp"
#include "visual_msckf/camera_measurement.hpp"

namespace dvio::visual {

/// The per-feature test uses the SDK's chi-square table, the kernel's (dvio/chi2.hpp).
using dvio::Chi2Table;

/// One observation of a feature for the update: the clone's slot in the column layout and the
/// measured normalized undistorted coordinates.
struct SlotObservation {
  int slot = 0;
  Vec2 uv = Vec2::Zero();
};

enum class FeatureVerdict { Accepted, RejectedChi2, RejectedProjection, TooFewObservations };
const char* toString(FeatureVerdict v);

/// How the stacked system is reduced before the EKF update.
enum class Compression {
  Qr,           ///< Householder QR of the stacked [H | r]; keeps R (upper triangular) and Qᵀ r
  Information,  ///< square-root information factor of Σ Hᵀ H (pivoted Cholesky): the same Rᵀ R, faster
};

struct FeatureStats {
  double chi2 = 0.0;
  double threshold = 0.0;
  int dof = 0;
};

struct MsckfUpdateOptions {
  double sigma_u = 1.0 / 400.0;  ///< normalized-plane noise of u (σ_px / f_x)
  double sigma_v = 1.0 / 400.0;  ///< normalized-plane noise of v (σ_px / f_y)
  /// Lens model of the measurements: when set, pixel residuals whitened by sigma_px (sigma_u and
  /// sigma_v are then unused).
  std::optional<CameraModel> camera;
  double sigma_px = 1.0;  ///< pixel noise with `camera`
  double chi2_percentile = 0.95;
  double chi2_multiplier = 1.0;
  bool gate = true;
  /// Keep the projected rows Nᵀ H_x, Nᵀ r (needed by Compression::Qr and stackedH()); the
  /// information form needs only their products.
  bool stack = true;
};

/// Builds the visual update of one filter step.  Column layout: 6 per clone ([δθ, δp], in the
/// order of the `clones` given to reset()), then, when the extrinsic is estimated, 6 for it
/// ([δφ, δp_CinI]).
class MsckfUpdateBuilder {
 public:
  using Options = MsckfUpdateOptions;

  explicit MsckfUpdateBuilder(Options o = {});
  const Options& options() const { return opt_; }

  /// Starts a new update.  `P` is the prior covariance of the layout's variables (cols x cols).
  /// Jacobians and residuals are at these (current) poses; with filter.fej the plugin constrains
  /// the compressed Jacobian to the unobservable directions at the first estimates afterwards
  /// (dvio/observability.hpp).
  void reset(const std::vector<ClonePose>& clones, const CameraExtrinsic& ext, bool with_extrinsic,
             const Eigen::MatrixXd& P);

  int cols() const { return cols_; }
  int rows() const { return rows_; }
  int features() const { return features_; }
  /// Σ ‖rₒ‖² of the accepted features: their whitened, nullspace-projected residuals (Eq. 10).
  double residualSquaredNorm() const { return residual_sq_; }

  /// Linearizes one feature at p_G, projects on the nullspace of H_f, runs the chi-square test and,
  /// when accepted, appends its rows.  `gate` false skips the test (a relinearization of a feature
  /// that passed it at the prior, in the iterated update).
  FeatureVerdict addFeature(const Vec3& p_G, const std::vector<SlotObservation>& obs,
                            FeatureStats* stats = nullptr, bool gate = true);

  /// The stacked (uncompressed) system (with Options::stack).
  Eigen::Ref<const Eigen::MatrixXd> stackedH() const { return H_.topRows(opt_.stack ? rows_ : 0); }
  Eigen::Ref<const Eigen::VectorXd> stackedR() const { return r_.head(opt_.stack ? rows_ : 0); }

  /// Compressed system with noise covariance I: Hcᵀ Hc = Hᵀ H and Hcᵀ rc = Hᵀ r.
  void compress(Compression method, Eigen::MatrixXd& Hc, Eigen::VectorXd& rc) const;

  // ---- pieces exposed for tests
  /// Whitened Jacobians and residual of a feature before projection (2n rows).
  bool linearize(const Vec3& p_G, const std::vector<SlotObservation>& obs, Eigen::MatrixXd& Hx,
                 Eigen::MatrixXd& Hf, Eigen::VectorXd& r);
  /// In-place left-nullspace projection: on return the last rows-3 rows of Hx and r are Nᵀ Hx, Nᵀ r,
  /// and Hf is [R; 0].  Returns the number of projected rows (rows - 3).
  static int nullspaceProject(Eigen::Ref<Eigen::MatrixXd> Hf, Eigen::Ref<Eigen::MatrixXd> Hx,
                              Eigen::Ref<Eigen::VectorXd> r, Eigen::MatrixXd* M = nullptr);

 private:
  struct ObsJacobian {
    int slot;
    Mat26 J_clone;
    Mat26 J_ext;
    Vec2 r;
  };
  void ensureCapacity(int rows);
  /// The projected feature's chi-square (Eq. 10) from the linearization in jac_, Hf_, rf_; false
  /// when its innovation covariance is not positive definite.
  bool chiSquare(double& chi2);

  Options opt_;
  double r_fold_ = 0.0;  ///< opt_.camera's fold radius
  Chi2Table chi2_;
  std::vector<ClonePose> clones_;
  CameraExtrinsic ext_;
  bool with_ext_ = false;
  int cols_ = 0, ext_col_ = -1;
  Eigen::MatrixXd P_;
  // stacked rows and information form
  Eigen::MatrixXd H_;
  Eigen::VectorXd r_;
  int rows_ = 0, features_ = 0;
  double residual_sq_ = 0.0;
  Eigen::MatrixXd Lambda_;
  Eigen::VectorXd eta_;
  // per-feature scratch, reused
  std::vector<ObsJacobian> jac_;
  Eigen::MatrixXd Hx_, Hf_, M_, Y_;
  Eigen::VectorXd rf_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Eigen::Matrix<double, 3, Eigen::Dynamic> Tbuf_;
  Eigen::MatrixXd Tall_;  ///< the T = L⁻¹ H_fᵀ H_x rows of every accepted feature
};

}  // namespace dvio::visual
