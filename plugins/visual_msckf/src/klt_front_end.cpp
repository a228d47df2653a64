#include "visual_msckf/klt_front_end.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/video/tracking.hpp>
#include <stdexcept>
#include <string>

namespace dvio::visual {

namespace {
using Clock = std::chrono::steady_clock;
/// Seconds since `t`, and restarts `t` (one clock read per stage boundary).
double lap(Clock::time_point& t) {
  const Clock::time_point now = Clock::now();
  const double s = std::chrono::duration<double>(now - t).count();
  t = now;
  return s;
}
}  // namespace

KltFrontEnd::KltFrontEnd(const CameraModel& camera, FrontEndOptions opt)
    : opt_(std::move(opt)), cam_full_(camera), cam_(camera) {
  if (!(opt_.downsample > 0.0 && opt_.downsample <= 1.0))
    throw std::invalid_argument("downsample must be in (0, 1]");
  if (opt_.downsample != 1.0) cam_ = camera.scaled(opt_.downsample);
  focal_ = 0.5 * (cam_.fx + cam_.fy);
  if (opt_.clahe)
    clahe_ = std::make_unique<Clahe>(opt_.clahe_clip, opt_.clahe_tiles, opt_.clahe_tiles);
  if (opt_.detector != "fast" && opt_.detector != "shi_tomasi")
    throw std::invalid_argument("detector must be 'fast' or 'shi_tomasi'");
  // Any min_distance_px is usable (issue 17): a distance beyond the image diagonal excludes the
  // whole image just as well as a larger one, so it is clamped there before it is rounded (1e308
  // would overflow lround) and before it sizes a cv::circle (1e9 would rasterize for minutes) or
  // goodFeaturesToTrack's grid.  NaN and values below one pixel mean one pixel.
  const double diagonal = std::ceil(std::hypot(static_cast<double>(cam_.width), static_cast<double>(cam_.height)));
  min_distance_ = opt_.min_distance_px >= 1.0 ? std::min(opt_.min_distance_px, diagonal) : 1.0;
  mask_radius_ = static_cast<int>(std::lround(min_distance_));
}

void KltFrontEnd::toGray(const cv::Mat& image) {
  if (image.empty()) throw std::invalid_argument("the image is empty");
  if (image.cols != cam_full_.width || image.rows != cam_full_.height)
    throw std::invalid_argument("the image is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                                " px but the camera model is " + std::to_string(cam_full_.width) + "x" +
                                std::to_string(cam_full_.height) + " px");
  cv::Mat src = image;
  if (image.depth() == CV_16U) {
    image.convertTo(gray_, CV_MAKETYPE(CV_8U, image.channels()), 1.0 / 256.0);
    src = gray_;
  } else if (image.depth() != CV_8U) {
    throw std::invalid_argument("the image is neither 8- nor 16-bit");
  }
  switch (src.channels()) {
    case 1: gray_ = src; break;
    case 3: cv::cvtColor(src, gray_, cv::COLOR_BGR2GRAY); break;
    case 4: cv::cvtColor(src, gray_, cv::COLOR_BGRA2GRAY); break;
    default: throw std::invalid_argument("the image has " + std::to_string(src.channels()) + " channels");
  }
  const cv::Mat* g = &gray_;
  if (opt_.downsample != 1.0) {
    cv::resize(gray_, scaled_, cv::Size(cam_.width, cam_.height), 0, 0, cv::INTER_AREA);
    g = &scaled_;
  }
  // Contrast-limited adaptive histogram equalization evens out the dim, uneven lighting under ice.
  if (clahe_)
    clahe_->apply(*g, img_);
  else
    g->copyTo(img_);
}

const std::vector<TrackedPoint>& KltFrontEnd::process(const cv::Mat& image) {
  times_ = FrontEndTimes{};
  Clock::time_point clock = Clock::now();
  toGray(image);
  times_.clahe = lap(clock);
  const cv::Size win(opt_.klt_window, opt_.klt_window);
  cv::buildOpticalFlowPyramid(img_, pyr_cur_, win, opt_.klt_levels, true);
  times_.pyramid = lap(clock);

  stats_ = FrontEndStats{};
  stats_.previous = static_cast<int>(points_.size());
  std::vector<TrackedPoint> next;
  next.reserve(static_cast<size_t>(opt_.max_features));

  if (!points_.empty() && !pyr_prev_.empty()) {
    const size_t n = points_.size();
    p0_.resize(n);
    for (size_t i = 0; i < n; ++i) p0_[i] = points_[i].px;
    p1_ = p0_;  // initial guess: no motion
    const cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, opt_.klt_iterations,
                                opt_.klt_epsilon);
    cv::calcOpticalFlowPyrLK(pyr_prev_, pyr_cur_, p0_, p1_, st1_, cv::noArray(), win, opt_.klt_levels, crit,
                             cv::OPTFLOW_USE_INITIAL_FLOW);
    // Forward-backward check: track back and require landing near the start.
    pb_ = p0_;
    const int fb_levels = opt_.fb_levels < 0 ? opt_.klt_levels : std::min(opt_.fb_levels, opt_.klt_levels);
    cv::calcOpticalFlowPyrLK(pyr_cur_, pyr_prev_, p1_, pb_, st2_, cv::noArray(), win, fb_levels, crit,
                             cv::OPTFLOW_USE_INITIAL_FLOW);
    std::vector<int> idx;
    idx.reserve(n);
    const double fb2 = opt_.fb_threshold_px * opt_.fb_threshold_px;
    for (size_t i = 0; i < n; ++i) {
      if (!st1_[i]) continue;
      const cv::Point2f& q = p1_[i];
      if (!(q.x >= 0.f && q.y >= 0.f && q.x <= cam_.width - 1.f && q.y <= cam_.height - 1.f)) continue;
      ++stats_.klt;
      const cv::Point2f d = pb_[i] - p0_[i];
      if (!st2_[i] || d.dot(d) > fb2) continue;
      idx.push_back(static_cast<int>(i));
    }
    stats_.fb = static_cast<int>(idx.size());
    times_.track = lap(clock);

    // RANSAC on the fundamental matrix in normalized undistorted coordinates: the epipolar
    // constraint holds there for the radial-tangential camera; the pixel threshold is converted
    // with the focal length.
    std::vector<cv::Point2f> n0, n1;
    std::vector<Eigen::Vector2d> uv1(idx.size());
    n0.reserve(idx.size());
    n1.reserve(idx.size());
    for (size_t k = 0; k < idx.size(); ++k) {
      const TrackedPoint& tp = points_[static_cast<size_t>(idx[k])];
      const cv::Point2f& q = p1_[static_cast<size_t>(idx[k])];
      uv1[k] = cam_.undistort(Eigen::Vector2d(q.x, q.y));
      n0.emplace_back(static_cast<float>(tp.uv.x()), static_cast<float>(tp.uv.y()));
      n1.emplace_back(static_cast<float>(uv1[k].x()), static_cast<float>(uv1[k].y()));
    }
    std::vector<uchar> inlier(idx.size(), 1);
    if (idx.size() >= 8) {
      cv::Mat F = cv::findFundamentalMat(n0, n1, cv::FM_RANSAC, opt_.ransac_threshold_px / focal_,
                                         opt_.ransac_confidence, inlier);
      if (F.empty()) std::fill(inlier.begin(), inlier.end(), 1);  // degenerate: keep all
    }
    // Oldest tracks first, so that of two tracks converged onto one spot the longer survives.
    std::vector<size_t> order;
    for (size_t k = 0; k < idx.size(); ++k)
      if (inlier[k]) order.push_back(k);
    stats_.inliers = static_cast<int>(order.size());
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
      return points_[static_cast<size_t>(idx[a])].age > points_[static_cast<size_t>(idx[b])].age;
    });
    mask_.create(cam_.height, cam_.width, CV_8UC1);
    mask_.setTo(0);
    const int rad = mask_radius_;
    for (size_t k : order) {
      const TrackedPoint& old = points_[static_cast<size_t>(idx[k])];
      const cv::Point2f& q = p1_[static_cast<size_t>(idx[k])];
      const cv::Point ip(static_cast<int>(q.x + 0.5f), static_cast<int>(q.y + 0.5f));
      if (mask_.at<uchar>(ip)) continue;  // duplicate
      cv::circle(mask_, ip, rad, cv::Scalar(255), cv::FILLED);
      TrackedPoint t;
      t.id = old.id;
      t.prev_px = old.px;
      t.px = q;
      t.uv = uv1[k];
      t.age = old.age + 1;
      next.push_back(t);
    }
    stats_.kept = static_cast<int>(next.size());
  } else {
    mask_.create(cam_.height, cam_.width, CV_8UC1);
    mask_.setTo(0);
  }
  times_.ransac = lap(clock);

  const int missing = opt_.max_features - static_cast<int>(next.size());
  if (missing > 0 && (missing >= std::max(1, opt_.detect_min_missing) || points_.empty())) detect(next);
  times_.detect = lap(clock);
  stats_.total = static_cast<int>(next.size());
  points_.swap(next);
  std::swap(pyr_prev_, pyr_cur_);
  return points_;
}

void KltFrontEnd::detect(std::vector<TrackedPoint>& out) {
  const int gc = std::max(1, opt_.grid_cols), gr = std::max(1, opt_.grid_rows);
  const int cells = gc * gr;
  const int quota = (opt_.max_features + cells - 1) / cells;
  const int cw = cam_.width / gc, ch = cam_.height / gr;
  std::vector<int> count(static_cast<size_t>(cells), 0);
  for (const auto& p : out) {
    const int cx = std::min(gc - 1, static_cast<int>(p.px.x) / std::max(1, cw));
    const int cy = std::min(gr - 1, static_cast<int>(p.px.y) / std::max(1, ch));
    ++count[static_cast<size_t>(cy * gc + cx)];
  }
  const int rad = mask_radius_;
  // A border where the KLT window would leave the image, masked so that Shi-Tomasi spends its
  // candidates inside (with a minimum distance beyond the cell size it returns only one per cell).
  const int border = std::min({opt_.klt_window / 2 + 1, cam_.width / 2, cam_.height / 2});
  mask_.rowRange(0, border).setTo(255);
  mask_.rowRange(cam_.height - border, cam_.height).setTo(255);
  mask_.colRange(0, border).setTo(255);
  mask_.colRange(cam_.width - border, cam_.width).setTo(255);
  int total = static_cast<int>(out.size());
  for (int cy = 0; cy < gr && total < opt_.max_features; ++cy) {
    for (int cx = 0; cx < gc && total < opt_.max_features; ++cx) {
      int want = quota - count[static_cast<size_t>(cy * gc + cx)];
      if (want <= 0) continue;
      const int x0 = cx * cw, y0 = cy * ch;
      const int x1 = cx == gc - 1 ? cam_.width : x0 + cw, y1 = cy == gr - 1 ? cam_.height : y0 + ch;
      const cv::Rect roi(x0, y0, x1 - x0, y1 - y0);
      kps_.clear();
      if (opt_.detector == "fast") {
        cv::FAST(img_(roi), kps_, opt_.fast_threshold, true);
      } else {
        // goodFeaturesToTrack searches where its mask is non-zero: the complement of ours.
        std::vector<cv::Point2f> corners;
        cv::bitwise_not(mask_(roi), allowed_);
        cv::goodFeaturesToTrack(img_(roi), corners, want * 4, opt_.shi_tomasi_quality, min_distance_, allowed_);
        for (size_t i = 0; i < corners.size(); ++i)
          kps_.emplace_back(corners[i], 1.f, -1.f, static_cast<float>(corners.size() - i));
      }
      // Strongest first.  A cell holds thousands of corners and few are wanted, so only a prefix
      // is ordered (a larger one when the mask rejected the whole prefix).
      const auto stronger = [](const cv::KeyPoint& a, const cv::KeyPoint& b) { return a.response > b.response; };
      size_t sorted = 0;
      for (size_t k = 0; k < kps_.size(); ++k) {
        if (want <= 0 || total >= opt_.max_features) break;
        if (k == sorted) {
          const size_t end = std::min(kps_.size(), std::max<size_t>(2 * sorted, 8 * static_cast<size_t>(want) + 16));
          std::partial_sort(kps_.begin() + static_cast<std::ptrdiff_t>(sorted),
                            kps_.begin() + static_cast<std::ptrdiff_t>(end), kps_.end(), stronger);
          sorted = end;
        }
        const cv::KeyPoint& kp = kps_[k];
        const cv::Point2f q(kp.pt.x + static_cast<float>(x0), kp.pt.y + static_cast<float>(y0));
        const cv::Point ip(static_cast<int>(q.x + 0.5f), static_cast<int>(q.y + 0.5f));
        if (ip.x < border || ip.y < border || ip.x >= cam_.width - border || ip.y >= cam_.height - border)
          continue;
        if (mask_.at<uchar>(ip)) continue;
        cv::circle(mask_, ip, rad, cv::Scalar(255), cv::FILLED);
        TrackedPoint t;
        t.id = next_id_++;
        t.px = q;
        t.prev_px = q;
        t.uv = cam_.undistort(Eigen::Vector2d(q.x, q.y));
        t.age = 0;
        out.push_back(t);
        ++stats_.detected;
        ++total;
        --want;
      }
    }
  }
}

}  // namespace dvio::visual
