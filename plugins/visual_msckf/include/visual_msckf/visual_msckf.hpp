// The visual MSCKF plugin (paper §III.E; issue 5): image front end or simulated tracks -> feature
// database -> clone policy -> triangulation -> feature refiners -> nullspace-projected, gated,
// stacked and compressed EKF update through the kernel -> marginalization.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dvio/plugin.hpp"
#include "dvio/sensor_plugin.hpp"
#include "visual_msckf/feature_database.hpp"
#include "visual_msckf/klt_front_end.hpp"
#include "visual_msckf/msckf_update.hpp"
#include "visual_msckf/triangulation.hpp"

namespace dvio::visual {

/// One feature in the frame being processed (from the front end or from features.csv).
struct FrameObservation {
  long id = 0;
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();  ///< normalized undistorted
  cv::Point2f px, prev_px;                       ///< for drawing only
  int age = 0;
};

struct VisualStatistics {
  long frames = 0, clones = 0;
  long features_seen = 0;           ///< Σ features per frame
  long tracks_ended = 0, track_frames = 0;  ///< for the mean track length (frames)
  long fe_previous = 0, fe_fb = 0, fe_inliers = 0, fe_kept = 0;  ///< front end sums
  long candidates = 0, too_few_observations = 0;
  long triangulation_failed = 0, ill_conditioned = 0, depth_rejected = 0;
  long refined = 0;
  long chi2_rejected = 0, projection_rejected = 0, accepted = 0;
  long updates = 0, update_rows = 0;
  long relinearizations = 0;   ///< extra linearizations of the iterated update
  long iterations_undone = 0;  ///< of those, iterates that did not lower the cost
};

/// Wall time of one camera frame's stages (s): what `profile_stages` collects for the whole-run
/// benchmark (docs/performance.md).  `update` is the MSCKF side without the refiners (keyframe
/// decision, triangulation, Jacobians, EKF update, marginalization); `total` spans the whole
/// onMeasurement, so total minus the sum of the stages is the plugin's bookkeeping.
struct FrameStageTimes {
  double decode = 0, clahe = 0, pyramid = 0, track = 0, ransac = 0, detect = 0, update = 0, enhancer = 0, total = 0;
};

class VisualMsckf final : public SensorPlugin {
 public:
  VisualMsckf();
  void declare(ParamSchema& schema) const override;
  void configure(const Params& params, Kernel& kernel) override;
  void onMeasurement(const Measurement& m, Kernel& kernel) override;
  double processingTime(const Measurement& m) const override { return m.t + time_offset_; }

  /// One frame at kernel.state().time (the kernel has propagated there).  `image` is the tracked
  /// image for --save-tracks (nullptr: none).
  void processFrame(const std::vector<FrameObservation>& obs, Kernel& kernel, const cv::Mat* image = nullptr);

  const FeatureDatabase& database() const { return db_; }
  const VisualStatistics& statistics() const { return stats_; }
  /// One entry per frame when `profile_stages` is on.
  const std::vector<FrameStageTimes>& stageTimes() const { return stage_times_; }

 private:
  /// finish(): the front end's and the update's statistics (VisualStatistics), the stage profile.
  void summarize(Kernel& kernel) override;
  enum class Input { Auto, Camera, Features };
  struct Candidate {
    long id;
    const std::vector<double>* times;  ///< restrict to these clone times (nullptr: all)
  };

  /// The window an update is made on, at the prior x₀: its variables (the clones in time order,
  /// then the extrinsic when estimated), their poses, and their marginal covariance.
  struct Window {
    std::vector<VariableConstPtr> vars;
    std::vector<ClonePose> poses;
    CameraExtrinsic ext;
    bool with_ext = false;
    bool fej_differs = false;  ///< some clone's first estimate is not its current value
    Eigen::MatrixXd P;
  };
  /// A feature that passed its chi-square test at the prior, kept for the iterated update.
  struct AcceptedFeature {
    size_t first, count;  ///< its observations in accepted_obs_
    Vec3 p_G0;            ///< triangulated (and refined) at the prior
    int anchor_slot;  ///< window slot of its anchor camera
    bool refined;
  };
  Linearization lin_;  ///< the compressed visual update, reused between frames
  UpdatePreview preview_;     ///< the kernel's preview of an iterate's step (windowStep)
  Eigen::VectorXd r_prior_;   ///< lin_'s residual while windowStep previews an iterate's
  std::vector<AcceptedFeature> accepted_;
  std::vector<SlotObservation> accepted_obs_;

  void lockInput(Input which, Kernel& kernel);
  CameraExtrinsic extrinsic() const;
  void registerExtrinsic(Kernel& kernel);
  void updateFeatures(const std::vector<Candidate>& cands, Kernel& kernel);
  /// Compresses the builder's rows into lin_ (bound to vars) and constrains them (filter.fej);
  /// false when nothing is left.
  bool linearizeWindow(const std::vector<VariableConstPtr>& vars, bool fej_differs, const State& s);
  /// The iterated update's relinearizations (visual_msckf.cpp): leaves lin_ at the last iterate
  /// x_i kept, its row count in `rows`, and returns x_i ⊟ x₀.
  Eigen::VectorXd iterate(const Window& w, const Kernel& kernel, int& rows);
  /// The camera rays of `obs` at these clone poses.
  static void raysAt(const std::vector<ClonePose>& poses, const CameraExtrinsic& ext,
                     const std::vector<SlotObservation>& obs, std::vector<RayObservation>& rays);
  /// The update lin_ at the iterate x₀ ⊞ delta makes on the window's columns (w.vars), previewed
  /// by the kernel (Kernel::previewUpdate) without applying it.
  Eigen::VectorXd windowStep(const Window& w, const Eigen::VectorXd& delta, const Kernel& kernel);
  /// Change of the window's relative geometry by d, as a fraction of its extent.
  static double geometryChange(const Eigen::VectorXd& d, size_t clones, double extent, double depth);
  void saveTracks(const std::vector<FrameObservation>& obs, const cv::Mat* image, double t);
  std::string key(const std::string& k) const { return "plugins." + instanceName() + "." + k; }

  // parameters
  Input input_ = Input::Auto;
  double sigma_px_ = 1.0;
  int min_observations_ = 3;
  int max_iterations_ = 3;
  double iteration_tolerance_ = 0.05;
  bool estimate_extrinsics_ = false;
  double ext_sigma_rot_ = 0.01, ext_sigma_pos_ = 0.01;
  std::string frame_ = "cam";
  std::string save_tracks_dir_;
  bool profile_stages_ = false;
  Compression compression_ = Compression::Information;
  MsckfUpdateBuilder::Options update_opt_;
  TriangulationOptions tri_opt_;
  FrontEndOptions fe_opt_;

  // run state
  Input active_ = Input::Auto;
  DatasetMeta meta_;
  double time_offset_ = 0.0;
  std::unique_ptr<KltFrontEnd> front_end_;
  std::unique_ptr<MsckfUpdateBuilder> builder_;
  Triangulator triangulator_;
  int max_clones_ = 11;  ///< the kernel's sliding window when no clone-policy plugin is configured
  FeatureDatabase db_;
  std::vector<long> previous_ids_;
  std::shared_ptr<const RotationVar> ext_q_;  ///< the estimated extrinsic (estimate_extrinsics), read-only
  std::shared_ptr<const Vec3Var> ext_p_;
  bool tracks_dir_ready_ = false;
  long saved_frames_ = 0;
  VisualStatistics stats_;
  std::vector<FrameStageTimes> stage_times_;
  double enhancer_seconds_ = 0.0;  ///< time in the refiners during the current frame
};

}  // namespace dvio::visual
