// Plots drawn with OpenCV (no external plotting tool): the top view (x-y) of trajectories and a
// time series of errors, with axes, ticks, labels and a legend.  `dvio eval --plot` stacks both;
// `dvio matrix` can draw several estimates into one figure with the same functions.
#pragma once

#include <limits>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "dvio/eval/evaluate.hpp"
#include "dvio/eval/rpe.hpp"
#include "dvio/math.hpp"

namespace dvio::eval {

/// Distinct, print-friendly colours (BGR) for series i = 0, 1, ...; ground truth uses kGtColor.
cv::Scalar seriesColor(std::size_t i);
inline const cv::Scalar kGtColor{40, 40, 40};

struct PlotTrack {
  std::string label;
  std::vector<Vec3> p;  ///< positions; only x and y are drawn
  cv::Scalar color = kGtColor;
  int thickness = 2;
  bool end_marker = false;  ///< a cross at the last position (where a failed run stopped)
};

struct PlotCurve {
  std::string label;
  std::vector<double> t;
  std::vector<double> y;
  cv::Scalar color = kGtColor;
  bool end_marker = false;  ///< a cross at the last point
};

/// The data range a figure shows (instead of all of its data): what leaves it is cut at the
/// frame, and an end marker outside it is drawn on the frame's edge.
struct PlotRange {
  double x0 = 0.0, x1 = 1.0, y0 = 0.0, y1 = 1.0;
};

/// Top view with equal scale on both axes; a circle marks where the first track starts, a cross
/// where a track with `end_marker` ends (legend "failure").  `range`: the area to fit (default:
/// every track's).
cv::Mat drawTopView(const std::vector<PlotTrack>& tracks, const std::string& title, cv::Size size,
                    const PlotRange* range = nullptr);

/// Curves over time; [shade_t0, shade_t1] (if t1 > t0) is shaded and labelled `shade_label`.
/// `xlabel` names the abscissa when it is not time (e.g. distance travelled).  `y_limit` (when
/// finite): the top of the value axis, values above it cut at the frame.
cv::Mat drawTimeSeries(const std::vector<PlotCurve>& curves, const std::string& title, const std::string& ylabel,
                       cv::Size size, double shade_t0 = 0.0, double shade_t1 = 0.0,
                       const std::string& shade_label = "", const std::string& xlabel = "time since start [s]",
                       double y_limit = std::numeric_limits<double>::quiet_NaN());

/// The `dvio eval --plot` figure, 1000 px wide: top view of ground truth and aligned estimate
/// (height between the two limits below, following the data's aspect ratio), XY error below it.
cv::Mat drawEvalFigure(const EvalResult& r);
inline constexpr int kTopViewMinHeight = 380, kTopViewMaxHeight = 760, kErrorPanelHeight = 360;
/// The same figure for several estimates against one ground truth (one colour each, `labels`).
cv::Mat drawEvalFigure(const std::vector<EvalResult>& results, const std::vector<std::string>& labels);

/// 3D error against the ground-truth distance travelled, one curve per estimate.
cv::Mat drawErrorOverDistance(const std::vector<EvalResult>& results, const std::vector<std::string>& labels);
/// The x, y and z errors over time, one panel per axis, one curve per estimate.
cv::Mat drawAxisErrors(const std::vector<EvalResult>& results, const std::vector<std::string>& labels);
/// KITTI segment drift against segment length: translation (%) above, rotation (deg/100 m) below.
cv::Mat drawRpeSegments(const std::vector<RpeResult>& results, const std::vector<std::string>& labels);

/// What `dvio eval --plot FILE.png` writes: FILE.png (drawEvalFigure), FILE_distance.png,
/// FILE_axes.png and, with RPE results, FILE_rpe.png.  Returns the paths written.
std::vector<std::string> writeEvalPlots(const std::string& path, const std::vector<EvalResult>& results,
                                        const std::vector<std::string>& labels,
                                        const std::vector<RpeResult>& rpe = {});

/// Writes an image; throws dvio::InputError naming the file when it cannot.
void writeImage(const std::string& path, const cv::Mat& image);

}  // namespace dvio::eval
