// Image front end of the visual MSCKF (paper §V: CLAHE + KLT, chosen over descriptor matching, which
// air bubbles in the ice confused).  Per frame:
//   grayscale -> optional downsampling (intrinsics scaled) -> CLAHE -> pyramidal KLT from the
//   previous frame with a forward-backward check -> fundamental-matrix RANSAC in normalized
//   coordinates -> removal of converged duplicates -> grid detection (FAST or Shi-Tomasi) topped up
//   to `max_features` with a minimum pixel distance -> undistortion (radial-tangential).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "dvio/camera_model.hpp"
#include "visual_msckf/clahe.hpp"

namespace dvio::visual {

struct FrontEndOptions {
  double downsample = 1.0;        ///< image scale factor before tracking (0.5 halves each side)
  bool clahe = true;
  double clahe_clip = 10.0;       ///< CLAHE clip limit
  int clahe_tiles = 8;            ///< CLAHE tiles per side
  std::string detector = "fast";  ///< "fast" or "shi_tomasi"
  int fast_threshold = 15;
  double shi_tomasi_quality = 0.01;
  int grid_cols = 5, grid_rows = 3;
  int max_features = 250;
  /// Detection runs only when at least this many features are missing from `max_features` (1:
  /// every frame that lost one).  FAST on CLAHE-equalized ice finds ~40 000 corners per frame, so
  /// topping up one or two lost tracks per frame costs more than all the tracking; OpenVINS's KLT
  /// tracker skips detection the same way.  The first frame always detects.
  int detect_min_missing = 20;
  double min_distance_px = 8.0;
  /// Square window side, px.  16, not the published 15: OpenCV's KLT processes a window row eight
  /// pixels at a time and the remainder one by one, so 15 columns cost about as much as 23 and 16
  /// is ~30 % cheaper than 15 (issue 16, docs/performance.md); XY accuracy is the same or better.
  int klt_window = 16;
  int klt_levels = 3;             ///< pyramid levels above the base (OpenCV maxLevel)
  int klt_iterations = 10;
  double klt_epsilon = 0.01;
  double fb_threshold_px = 1.0;   ///< forward-backward: max distance back to the start, px
  /// Pyramid levels above the base of the backward track (-1: klt_levels).  It starts at the
  /// forward track's origin, so for a track that passes the check the answer is within
  /// fb_threshold_px of the start and the coarse levels add little (issue 16: 1 is ~13 % cheaper
  /// than the full pyramid, with the same tracks on the benchmark's first frames).
  int fb_levels = 1;
  double ransac_threshold_px = 1.0;  ///< epipolar distance, px (converted with the focal length)
  double ransac_confidence = 0.999;
};

/// One feature in the current frame.
struct TrackedPoint {
  long id = 0;
  cv::Point2f px;       ///< pixel at the tracking resolution
  cv::Point2f prev_px;  ///< pixel in the previous frame (== px when new)
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();  ///< normalized undistorted coordinates
  int age = 0;          ///< frames tracked before this one (0: detected now)
};

struct FrontEndStats {
  int previous = 0;  ///< features of the previous frame
  int klt = 0;       ///< of those, converged in KLT
  int fb = 0;        ///< ... and passed the forward-backward check
  int inliers = 0;   ///< ... and were RANSAC inliers
  int kept = 0;      ///< ... and were not duplicates
  int detected = 0;  ///< new features this frame
  int total = 0;     ///< features in this frame
};

/// Wall time of the last frame's stages (s), for the stage profile of the whole-run benchmark
/// (docs/performance.md).  CLAHE includes the grayscale conversion and downsampling; RANSAC the
/// undistortion and the duplicate mask.
struct FrontEndTimes {
  double clahe = 0.0, pyramid = 0.0, track = 0.0, ransac = 0.0, detect = 0.0;
};

class KltFrontEnd {
 public:
  /// `camera` describes the input images (full resolution).
  KltFrontEnd(const CameraModel& camera, FrontEndOptions opt);

  const FrontEndOptions& options() const { return opt_; }
  /// Intrinsics at the tracking resolution (camera.scaled(downsample)).
  const CameraModel& trackingCamera() const { return cam_; }

  /// Tracks into `image` (8- or 16-bit, 1, 3 or 4 channels, the size of the camera).  Throws
  /// std::invalid_argument for an image it cannot use.
  const std::vector<TrackedPoint>& process(const cv::Mat& image);

  const std::vector<TrackedPoint>& points() const { return points_; }
  const FrontEndStats& lastStats() const { return stats_; }
  const FrontEndTimes& lastTimes() const { return times_; }
  /// The preprocessed (gray, scaled, CLAHE) image of the last frame.
  const cv::Mat& lastImage() const { return img_; }

 private:
  void toGray(const cv::Mat& image);
  void detect(std::vector<TrackedPoint>& out);

  FrontEndOptions opt_;
  CameraModel cam_full_, cam_;
  double focal_ = 1.0;
  double min_distance_ = 8.0;  ///< opt_.min_distance_px clamped to [1, image diagonal]
  int mask_radius_ = 8;        ///< its rounded value, the radius of the exclusion discs
  std::unique_ptr<Clahe> clahe_;  ///< byte for byte cv::CLAHE, vectorized (clahe.hpp)
  cv::Mat gray_, scaled_, img_, mask_, allowed_;
  std::vector<cv::Mat> pyr_prev_, pyr_cur_;
  std::vector<TrackedPoint> points_;
  long next_id_ = 1;
  FrontEndStats stats_;
  FrontEndTimes times_;
  // scratch reused between frames
  std::vector<cv::Point2f> p0_, p1_, pb_;
  std::vector<uchar> st1_, st2_;
  std::vector<cv::KeyPoint> kps_;
};

}  // namespace dvio::visual
