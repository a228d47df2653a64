// Plots drawn with OpenCV (no external plotting tool): the top view (x-y) of trajectories and a
// time series of errors, with axes, ticks, labels and a legend.  `dvio eval --plot` stacks both;
// `dvio matrix` can draw several estimates into one figure with the same functions.
#pragma once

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
};

struct PlotCurve {
  std::string label;
  std::vector<double> t;
  std::vector<double> y;
  cv::Scalar color = kGtColor;
};

/// Top view with equal scale on both axes; a circle marks where each track starts.
cv::Mat drawTopView(const std::vector<PlotTrack>& tracks, const std::string& title, cv::Size size);

/// Curves over time; [shade_t0, shade_t1] (if t1 > t0) is shaded and labelled `shade_label`.
/// `xlabel` names the abscissa when it is not time (e.g. distance travelled).
cv::Mat drawTimeSeries(const std::vector<PlotCurve>& curves, const std::string& title, const std::string& ylabel,
                       cv::Size size, double shade_t0 = 0.0, double shade_t1 = 0.0,
                       const std::string& shade_label = "", const std::string& xlabel = "time since start [s]");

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
