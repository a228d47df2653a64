// The --plot figure: written as a PNG, both trajectories drawn in their colours, equal scale on
// both axes of the top view, the error curve in the lower panel.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "dvio/error.hpp"
#include "dvio/eval/plot.hpp"
#include "eval_test_util.hpp"

namespace dvio::eval {
namespace {

// Pixels within `tol` of a colour (anti-aliasing blends the edges).
cv::Mat colourMask(const cv::Mat& img, const cv::Scalar& c, int tol = 12) {
  cv::Mat mask;
  cv::inRange(img, c - cv::Scalar(tol, tol, tol), c + cv::Scalar(tol, tol, tol), mask);
  return mask;
}

TEST(Plot, EvalFigureShowsBothTrajectoriesAndTheErrorCurve) {
  const auto gt = test::makeTrajectory(300.0, 10.0);
  auto est = gt;
  for (auto& p : est) p.p += Vec3(0.0, 0.01 * p.t, 0.0);  // drifts 3 m sideways
  EvalOptions o;
  o.align = AlignMode::kPosYaw;
  const EvalResult r = evaluate(gt, est, o);
  const cv::Mat fig = drawEvalFigure(r);
  ASSERT_EQ(fig.type(), CV_8UC3);
  EXPECT_EQ(fig.cols, 1000);
  ASSERT_GE(fig.rows, kTopViewMinHeight + kErrorPanelHeight);
  ASSERT_LE(fig.rows, kTopViewMaxHeight + kErrorPanelHeight);
  const int top_h = fig.rows - kErrorPanelHeight;
  // 120 m x 6 m of path: the equal-scale top view gets its shortest height.
  EXPECT_EQ(top_h, kTopViewMinHeight);
  const cv::Rect top(0, 0, 1000, top_h), bottom(0, top_h, 1000, kErrorPanelHeight);
  // Estimate colour in the top view, error-curve colour in the lower panel only.
  EXPECT_GT(cv::countNonZero(colourMask(fig(top), seriesColor(0))), 2000);
  EXPECT_GT(cv::countNonZero(colourMask(fig(top), kGtColor)), 500);  // partly hidden under the estimate
  EXPECT_GT(cv::countNonZero(colourMask(fig(bottom), seriesColor(3))), 1000);
  EXPECT_EQ(cv::countNonZero(colourMask(fig(top), seriesColor(3))), 0);
}

TEST(Plot, TopViewUsesEqualScaleOnBothAxes) {
  // A 10 m x 10 m square must be drawn square even in a wide panel.
  PlotTrack sq{"square", {}, seriesColor(2), 2};
  for (int i = 0; i <= 400; ++i) {
    const double s = 40.0 * i / 400.0;  // perimeter position
    const double side = std::floor(s / 10.0), f = s - 10.0 * side;
    const Vec3 p = side == 0   ? Vec3(f, 0, 0)
                   : side == 1 ? Vec3(10, f, 0)
                   : side == 2 ? Vec3(10 - f, 10, 0)
                               : Vec3(0, 10 - f, 0);
    sq.p.push_back(p);
  }
  const cv::Mat img = drawTopView({sq}, "square", {1200, 600});
  const cv::Mat mask = colourMask(img, seriesColor(2), 30);
  // The legend's line sample shares the colour: measure the largest connected blob, the square.
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids);
  int best = 1;
  for (int i = 1; i < n; ++i)
    if (stats.at<int>(i, cv::CC_STAT_AREA) > stats.at<int>(best, cv::CC_STAT_AREA)) best = i;
  ASSERT_GT(n, 1);
  const int w = stats.at<int>(best, cv::CC_STAT_WIDTH), h = stats.at<int>(best, cv::CC_STAT_HEIGHT);
  EXPECT_NEAR(w, h, 3) << "square drawn " << w << " x " << h;
  EXPECT_GT(h, 300);  // fills most of the panel height
}

TEST(Plot, TimeSeriesMapsValuesLinearly) {
  // A straight ramp y = t from 0 to 100: the drawn curve is a straight line from the lower left
  // corner of the plot box to near its top right (8% headroom).
  PlotCurve c{"ramp", {}, {}, seriesColor(1)};
  for (int i = 0; i <= 100; ++i) {
    c.t.push_back(i);
    c.y.push_back(i);
  }
  const cv::Mat img = drawTimeSeries({c}, "ramp", "y", {800, 400});
  const cv::Mat mask = colourMask(img, seriesColor(1), 30);
  std::vector<cv::Point> pts;
  cv::findNonZero(mask, pts);
  ASSERT_GT(pts.size(), 300u);
  // Fit a line through the curve pixels in the middle columns, away from the legend (whose line
  // sample has the curve's colour) in a corner.
  std::vector<cv::Point2f> line_pts;
  for (const auto& p : pts)
    if (p.x > 0.3 * img.cols && p.x < 0.7 * img.cols)
      line_pts.emplace_back(static_cast<float>(p.x), static_cast<float>(p.y));
  cv::Vec4f L;
  cv::fitLine(line_pts, L, cv::DIST_L2, 0, 0.01, 0.01);
  double max_dev = 0.0;
  for (const auto& p : line_pts)
    max_dev = std::max(max_dev, static_cast<double>(std::abs((p.x - L[2]) * L[1] - (p.y - L[3]) * L[0])));
  EXPECT_LT(max_dev, 2.5);
  // Plot box 680 x 283 px spans t 0..100 and y 0..108: slope -(283/108)/(680/100) ≈ -0.385.
  EXPECT_NEAR(L[1] / L[0], -(283.0 / 108.0) / (680.0 / 100.0), 0.02);
}

TEST(Plot, WritesAPngAndNamesAnUnwritablePath) {
  const auto gt = test::makeTrajectory(100.0, 10.0);
  const EvalResult r = evaluate(gt, gt);
  const std::string path = (std::filesystem::temp_directory_path() / "dvio_eval_plot_test.png").string();
  const cv::Mat fig = drawEvalFigure(r);
  writeImage(path, fig);
  const cv::Mat back = cv::imread(path);
  ASSERT_EQ(back.size(), fig.size());
  EXPECT_EQ(cv::norm(back, fig, cv::NORM_INF), 0.0);  // PNG is lossless
  std::remove(path.c_str());
  try {
    writeImage("/nonexistent-dir/plot.png", back);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("/nonexistent-dir/plot.png: ", 0), 0u) << e.what();
  }
}

}  // namespace
}  // namespace dvio::eval
