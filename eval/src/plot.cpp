#include "dvio/eval/plot.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "dvio/error.hpp"

namespace dvio::eval {
namespace {
/// The horizontal extent of every track's points, widened into [xmin, xmax] x [ymin, ymax].
void tracksExtent(const std::vector<PlotTrack>& tracks, double& xmin, double& xmax, double& ymin, double& ymax) {
  for (const auto& tr : tracks)
    for (const Vec3& p : tr.p) {
      xmin = std::min(xmin, p.x());
      xmax = std::max(xmax, p.x());
      ymin = std::min(ymin, p.y());
      ymax = std::max(ymax, p.y());
    }
}

const cv::Scalar kWhite{255, 255, 255};
const cv::Scalar kBlack{0, 0, 0};
const cv::Scalar kGrid{225, 225, 225};
const cv::Scalar kShade{245, 228, 205};  // light blue (BGR)
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kTickScale = 0.45, kLabelScale = 0.55, kTitleScale = 0.6;
constexpr int kShift = 4;  // sub-pixel bits for anti-aliased lines
constexpr double kSub = 16.0;
constexpr int kLegendRow = 22, kLegendPad = 8, kLegendSample = 30, kLegendMargin = 10;

// Tick spacing of 1, 2 or 5 x 10^k giving about `target` intervals over `span`.
double niceStep(double span, int target) {
  const double raw = span / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  return (f < 1.5 ? 1.0 : f < 3.0 ? 2.0 : f < 7.0 ? 5.0 : 10.0) * mag;
}

int decimalsFor(double step) { return std::max(0, static_cast<int>(std::ceil(-std::log10(step) - 1e-9))); }

cv::Size textSize(const std::string& s, double scale, int* baseline = nullptr) {
  int b = 0;
  cv::Size sz = cv::getTextSize(s, kFont, scale, 1, &b);
  if (baseline) *baseline = b;
  return sz;
}

enum class Align { kLeft, kCenter, kRight };

// Draws text with its top edge at y.
void putText(cv::Mat& img, const std::string& s, cv::Point at, double scale, Align align,
             const cv::Scalar& color = kBlack, int thickness = 1) {
  const cv::Size sz = textSize(s, scale);
  int x = at.x;
  if (align == Align::kCenter) x -= sz.width / 2;
  if (align == Align::kRight) x -= sz.width;
  cv::putText(img, s, {x, at.y + sz.height}, kFont, scale, color, thickness, cv::LINE_AA);
}

// Text turned 90° counter-clockwise, centred on `center` (the y-axis label).
void putVerticalText(cv::Mat& img, const std::string& s, cv::Point center, double scale) {
  int base = 0;
  const cv::Size sz = textSize(s, scale, &base);
  cv::Mat strip(sz.height + base + 4, sz.width + 4, img.type(), kWhite);
  cv::putText(strip, s, {2, sz.height + 2}, kFont, scale, kBlack, 1, cv::LINE_AA);
  cv::Mat turned;
  cv::rotate(strip, turned, cv::ROTATE_90_COUNTERCLOCKWISE);
  cv::Rect roi(center.x - turned.cols / 2, center.y - turned.rows / 2, turned.cols, turned.rows);
  roi &= cv::Rect(0, 0, img.cols, img.rows);
  if (roi.area() > 0) turned(cv::Rect(0, 0, roi.width, roi.height)).copyTo(img(roi));
}

struct Axes {
  cv::Rect box;
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  cv::Point2d toPixel(double x, double y) const {
    return {box.x + (x - x0) / (x1 - x0) * box.width, box.y + box.height - (y - y0) / (y1 - y0) * box.height};
  }
  cv::Point toFixed(double x, double y) const {
    const cv::Point2d p = toPixel(x, y);
    return {cvRound(p.x * kSub), cvRound(p.y * kSub)};
  }
};

// Frame, grid, ticks, tick labels, axis labels and title around `ax.box`.
void drawAxes(cv::Mat& img, const Axes& ax, const std::string& title, const std::string& xlabel,
              const std::string& ylabel) {
  const int nx = std::max(3, ax.box.width / 110), ny = std::max(3, ax.box.height / 70);
  const double sx = niceStep(ax.x1 - ax.x0, nx), sy = niceStep(ax.y1 - ax.y0, ny);
  const int dx = decimalsFor(sx), dy = decimalsFor(sy);
  const int bottom = ax.box.y + ax.box.height, left = ax.box.x, right = ax.box.x + ax.box.width;
  int widest_ylabel = 0;
  for (double v = std::ceil(ax.x0 / sx) * sx; v <= ax.x1 + 1e-9 * sx; v += sx) {
    const int px = cvRound(ax.toPixel(v, ax.y0).x);
    cv::line(img, {px, ax.box.y}, {px, bottom}, kGrid, 1);
    cv::line(img, {px, bottom}, {px, bottom + 5}, kBlack, 1);
    putText(img, fmt::format("{:.{}f}", std::abs(v) < 0.5 * sx ? 0.0 : v, dx), {px, bottom + 9}, kTickScale,
            Align::kCenter);
  }
  for (double v = std::ceil(ax.y0 / sy) * sy; v <= ax.y1 + 1e-9 * sy; v += sy) {
    const int py = cvRound(ax.toPixel(ax.x0, v).y);
    cv::line(img, {left, py}, {right, py}, kGrid, 1);
    cv::line(img, {left - 5, py}, {left, py}, kBlack, 1);
    const std::string s = fmt::format("{:.{}f}", std::abs(v) < 0.5 * sy ? 0.0 : v, dy);
    const cv::Size sz = textSize(s, kTickScale);
    widest_ylabel = std::max(widest_ylabel, sz.width);
    putText(img, s, {left - 9, py - sz.height / 2}, kTickScale, Align::kRight);
  }
  cv::rectangle(img, ax.box, kBlack, 1);
  const int tick_h = textSize("0", kTickScale).height;
  putText(img, xlabel, {ax.box.x + ax.box.width / 2, bottom + 9 + tick_h + 10}, kLabelScale, Align::kCenter);
  putVerticalText(img, ylabel, {left - 9 - widest_ylabel - 16, ax.box.y + ax.box.height / 2}, kLabelScale);
  putText(img, title, {ax.box.x + ax.box.width / 2, ax.box.y - 28}, kTitleScale, Align::kCenter, kBlack, 1);
}

struct LegendEntry {
  enum Kind { kLine, kMarker, kPatch, kCross };
  std::string label;
  cv::Scalar color;
  Kind kind = kLine;
};

cv::Size legendSize(const std::vector<LegendEntry>& entries) {
  int w = 0;
  for (const auto& e : entries) w = std::max(w, textSize(e.label, kLabelScale).width);
  return {kLegendPad * 3 + kLegendSample + w, kLegendPad * 2 + kLegendRow * static_cast<int>(entries.size()) - 4};
}

// The four candidate legend rectangles: top-left, top-right, bottom-left, bottom-right.
std::array<cv::Rect, 4> legendSlots(const Axes& ax, cv::Size size) {
  const int m = kLegendMargin, l = ax.box.x + m, r = ax.box.x + ax.box.width - m - size.width, t = ax.box.y + m,
            b = ax.box.y + ax.box.height - m - size.height;
  return {cv::Rect({l, t}, size), cv::Rect({r, t}, size), cv::Rect({l, b}, size), cv::Rect({r, b}, size)};
}

// Number of polyline segments (data coordinates) that cross `slot` once drawn on `ax`.
std::size_t slotLoad(const Axes& ax, const cv::Rect& slot, const std::vector<std::vector<cv::Point2d>>& lines) {
  const cv::Rect grown(slot.x - 3, slot.y - 3, slot.width + 6, slot.height + 6);  // line thickness
  std::size_t n = 0;
  for (const auto& line : lines)
    for (std::size_t i = 0; i < line.size(); ++i) {
      const cv::Point2d a = ax.toPixel(line[i].x, line[i].y);
      const cv::Point2d b = i + 1 < line.size() ? ax.toPixel(line[i + 1].x, line[i + 1].y) : a;
      cv::Point pa(cvRound(a.x), cvRound(a.y)), pb(cvRound(b.x), cvRound(b.y));
      if (cv::clipLine(grown, pa, pb)) ++n;
    }
  return n;
}

// Least-covered slot and its load.
std::pair<std::size_t, std::size_t> bestSlot(const Axes& ax, cv::Size size,
                                             const std::vector<std::vector<cv::Point2d>>& lines) {
  const auto slots = legendSlots(ax, size);
  std::size_t best = 0, load = std::numeric_limits<std::size_t>::max();
  for (std::size_t c = 0; c < slots.size(); ++c)
    if (const std::size_t n = slotLoad(ax, slots[c], lines); n < load) {
      best = c;
      load = n;
    }
  return {best, load};
}

// The failure marker: a cross, 8 px from the centre to each tip.
void drawCross(cv::Mat& img, cv::Point c, const cv::Scalar& color) {
  const int d = 8;
  cv::line(img, c + cv::Point(-d, -d), c + cv::Point(d, d), color, 3, cv::LINE_AA);
  cv::line(img, c + cv::Point(-d, d), c + cv::Point(d, -d), color, 3, cv::LINE_AA);
}

void drawLegendAt(cv::Mat& img, const cv::Rect& r, const std::vector<LegendEntry>& entries) {
  if (entries.empty()) return;
  cv::rectangle(img, r, kWhite, cv::FILLED);
  cv::rectangle(img, r, cv::Scalar(150, 150, 150), 1);
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const int cy = r.y + kLegendPad + static_cast<int>(i) * kLegendRow + 7;
    const cv::Point a(r.x + kLegendPad, cy), b(r.x + kLegendPad + kLegendSample, cy);
    switch (entries[i].kind) {
      case LegendEntry::kMarker:
        cv::circle(img, (a + b) / 2, 7, entries[i].color, 2, cv::LINE_AA);
        break;
      case LegendEntry::kCross:
        drawCross(img, (a + b) / 2, entries[i].color);
        break;
      case LegendEntry::kPatch:
        cv::rectangle(img, a - cv::Point(0, 7), b + cv::Point(0, 7), entries[i].color, cv::FILLED);
        break;
      case LegendEntry::kLine:
        cv::line(img, a, b, entries[i].color, 3, cv::LINE_AA);
        break;
    }
    putText(img, entries[i].label,
            {r.x + 2 * kLegendPad + kLegendSample, cy - textSize("Ag", kLabelScale).height / 2 - 1}, kLabelScale,
            Align::kLeft);
  }
}

cv::Rect plotBox(cv::Size size) {
  const int left = 95, right = 25, top = 55, bottom = 62;
  return {left, top, std::max(10, size.width - left - right), std::max(10, size.height - top - bottom)};
}

// An end marker at a data point, moved onto the frame's edge when the point lies outside it.
void drawEndMarker(cv::Mat& img, const Axes& ax, const cv::Point2d& data, const cv::Scalar& color) {
  cv::Point2d p = ax.toPixel(data.x, data.y);
  if (!std::isfinite(p.x) || !std::isfinite(p.y)) return;
  p.x = std::clamp(p.x, static_cast<double>(ax.box.x), static_cast<double>(ax.box.x + ax.box.width));
  p.y = std::clamp(p.y, static_cast<double>(ax.box.y), static_cast<double>(ax.box.y + ax.box.height));
  drawCross(img, {cvRound(p.x), cvRound(p.y)}, color);
}

// Clips the segment a-b to `r` (Liang-Barsky, in doubles); false when nothing of it is inside.
bool clipSegment(const cv::Rect2d& r, cv::Point2d& a, cv::Point2d& b) {
  double t0 = 0.0, t1 = 1.0;
  const double dx = b.x - a.x, dy = b.y - a.y;
  const double p[4] = {-dx, dx, -dy, dy};
  const double q[4] = {a.x - r.x, r.x + r.width - a.x, a.y - r.y, r.y + r.height - a.y};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0.0) {
      if (q[i] < 0.0) return false;
      continue;
    }
    const double t = q[i] / p[i];
    if (p[i] < 0.0)
      t0 = std::max(t0, t);
    else
      t1 = std::min(t1, t);
    if (t0 > t1) return false;
  }
  const cv::Point2d a0 = a;
  a = a0 + t0 * cv::Point2d(dx, dy);
  b = a0 + t1 * cv::Point2d(dx, dy);
  return true;
}

void drawPolyline(cv::Mat& img, const Axes& ax, const std::vector<cv::Point2d>& px, const cv::Scalar& color,
                  int thickness) {
  if (px.size() < 2) return;
  cv::Mat clip = img(ax.box);  // lines stay inside the frame
  const cv::Point2d off(ax.box.x, ax.box.y);
  // Points far outside the frame (a diverged run, kilometres off) are clipped in doubles first:
  // their fixed-point pixel coordinates would overflow an int.
  const cv::Rect2d near(-20.0, -20.0, ax.box.width + 40.0, ax.box.height + 40.0);
  auto fixed = [](const cv::Point2d& p) { return cv::Point(cvRound(p.x * kSub), cvRound(p.y * kSub)); };
  std::vector<cv::Point> run;
  auto flush = [&] {
    if (run.size() >= 2) cv::polylines(clip, run, false, color, thickness, cv::LINE_AA, kShift);
    run.clear();
  };
  for (std::size_t i = 0; i + 1 < px.size(); ++i) {
    cv::Point2d a = px[i] - off, b = px[i + 1] - off;
    if (!std::isfinite(a.x) || !std::isfinite(a.y) || !std::isfinite(b.x) || !std::isfinite(b.y)) {
      flush();
      continue;
    }
    if (near.contains(a) && near.contains(b)) {
      if (run.empty()) run.push_back(fixed(a));
      run.push_back(fixed(b));
      continue;
    }
    flush();
    if (clipSegment(near, a, b)) cv::line(clip, fixed(a), fixed(b), color, thickness, cv::LINE_AA, kShift);
  }
  flush();
}

}  // namespace

cv::Scalar seriesColor(std::size_t i) {
  // Tableau-10 without grey (BGR): blue, orange, green, red, purple, brown, pink, olive, cyan.
  static const std::array<cv::Scalar, 9> palette = {
      cv::Scalar(180, 119, 31),  cv::Scalar(14, 127, 255),  cv::Scalar(44, 160, 44),
      cv::Scalar(40, 39, 214),   cv::Scalar(189, 103, 148), cv::Scalar(75, 86, 140),
      cv::Scalar(194, 119, 227), cv::Scalar(34, 189, 188),  cv::Scalar(207, 190, 23)};
  return palette[i % palette.size()];
}

cv::Mat drawTopView(const std::vector<PlotTrack>& tracks, const std::string& title, cv::Size size,
                    const PlotRange* range) {
  cv::Mat img(size, CV_8UC3, kWhite);
  double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin, ymin = xmin, ymax = -xmin;
  if (range) {
    xmin = range->x0, xmax = range->x1, ymin = range->y0, ymax = range->y1;
  } else {
    tracksExtent(tracks, xmin, xmax, ymin, ymax);
  }
  if (!std::isfinite(xmin) || !std::isfinite(xmax) || !std::isfinite(ymin) || !std::isfinite(ymax))
    xmin = ymin = 0.0, xmax = ymax = 1.0;
  std::vector<LegendEntry> legend;
  std::vector<std::vector<cv::Point2d>> lines;
  bool any_marker = false;
  for (const auto& tr : tracks) {
    legend.push_back({tr.label, tr.color, LegendEntry::kLine});
    lines.emplace_back();
    lines.back().reserve(tr.p.size());
    for (const Vec3& p : tr.p) lines.back().emplace_back(p.x(), p.y());
    any_marker = any_marker || (tr.end_marker && !tr.p.empty());
  }
  const bool has_start = !tracks.empty() && !tracks.front().p.empty();
  if (has_start) legend.push_back({"start", kBlack, LegendEntry::kMarker});
  if (any_marker) legend.push_back({"failure", kBlack, LegendEntry::kCross});
  const cv::Size lsize = legendSize(legend);

  // Equal scale on both axes (a top view must not distort shapes), 6% margin around the data;
  // `top_px` pixels at the top of the box are kept free of data (room for the legend).
  const cv::Rect box = plotBox(size);
  const double span = std::max({xmax - xmin, ymax - ymin, 1e-3});
  const double pad = 0.06 * span;
  auto fit = [&](int top_px) {
    Axes ax;
    ax.box = box;
    const double rx = xmax - xmin + 2 * pad, ry = ymax - ymin + 2 * pad;
    const double h = std::max(1, box.height - top_px);
    const double scale = std::min(box.width / rx, h / ry);  // px per m
    const double cx = 0.5 * (xmin + xmax);
    ax.x0 = cx - 0.5 * box.width / scale;
    ax.x1 = cx + 0.5 * box.width / scale;
    ax.y0 = (ymin - pad) - 0.5 * (h / scale - ry);
    ax.y1 = ax.y0 + box.height / scale;
    return ax;
  };
  Axes ax = fit(0);
  auto [slot, load] = bestSlot(ax, lsize, lines);
  if (load > 0 && !legend.empty()) {  // every corner is crossed: make room above the data
    ax = fit(lsize.height + 2 * kLegendMargin);
    slot = bestSlot(ax, lsize, lines).first;
  }
  drawAxes(img, ax, title, "x [m]", "y [m]");
  for (std::size_t k = 0; k < tracks.size(); ++k) {
    std::vector<cv::Point2d> px;
    px.reserve(lines[k].size());
    for (const auto& p : lines[k]) px.push_back(ax.toPixel(p.x, p.y));
    drawPolyline(img, ax, px, tracks[k].color, tracks[k].thickness);
  }
  // One ring where the first track (the ground truth) starts; aligned estimates start nearby.
  if (has_start) {
    const cv::Point2d s = ax.toPixel(tracks.front().p.front().x(), tracks.front().p.front().y());
    cv::circle(img, {cvRound(s.x * kSub), cvRound(s.y * kSub)}, 7 * 16, kBlack, 2, cv::LINE_AA, kShift);
  }
  for (const auto& tr : tracks)
    if (tr.end_marker && !tr.p.empty()) drawEndMarker(img, ax, {tr.p.back().x(), tr.p.back().y()}, tr.color);
  drawLegendAt(img, legendSlots(ax, lsize)[slot], legend);
  return img;
}

cv::Mat drawTimeSeries(const std::vector<PlotCurve>& curves, const std::string& title, const std::string& ylabel,
                       cv::Size size, double shade_t0, double shade_t1, const std::string& shade_label,
                       const std::string& xlabel, double y_limit) {
  cv::Mat img(size, CV_8UC3, kWhite);
  double tmin = std::numeric_limits<double>::infinity(), tmax = -tmin, ymin = 0.0, ymax = 0.0;
  for (const auto& c : curves) {
    for (double t : c.t) {
      tmin = std::min(tmin, t);
      tmax = std::max(tmax, t);
    }
    for (double y : c.y)
      if (std::isfinite(y)) {
        ymin = std::min(ymin, y);
        ymax = std::max(ymax, y);
      }
  }
  if (std::isfinite(y_limit) && y_limit > ymin) ymax = y_limit;
  if (!std::isfinite(tmin)) tmin = 0.0, tmax = 1.0;
  if (tmax <= tmin) tmax = tmin + 1.0;
  if (ymax <= ymin) ymax = ymin + 1.0;
  std::vector<LegendEntry> legend;
  std::vector<std::vector<cv::Point2d>> lines;
  bool any_marker = false;
  for (const auto& c : curves) {
    legend.push_back({c.label, c.color, LegendEntry::kLine});
    lines.emplace_back();
    const std::size_t n = std::min(c.t.size(), c.y.size());
    lines.back().reserve(n);
    for (std::size_t i = 0; i < n; ++i)
      if (std::isfinite(c.y[i])) lines.back().emplace_back(c.t[i], c.y[i]);
    any_marker = any_marker || (c.end_marker && !lines.back().empty());
  }
  const bool shaded = shade_t1 > shade_t0;
  if (shaded && !shade_label.empty()) legend.push_back({shade_label, kShade, LegendEntry::kPatch});
  if (any_marker) legend.push_back({"failure", kBlack, LegendEntry::kCross});
  const cv::Size lsize = legendSize(legend);

  Axes ax;
  ax.box = plotBox(size);
  ax.x0 = tmin;
  ax.x1 = tmax;
  ax.y0 = ymin;
  ax.y1 = ymax + 0.08 * (ymax - ymin);
  auto [slot, load] = bestSlot(ax, lsize, lines);
  if (load > 0 && !legend.empty()) {  // every corner is crossed: raise the top so the data stay below
    const double free_px = lsize.height + 2.0 * kLegendMargin;
    ax.y1 = ymin + (ymax - ymin) * ax.box.height / std::max(1.0, ax.box.height - free_px);
    slot = bestSlot(ax, lsize, lines).first;
  }
  if (shaded) {
    const double a = std::max(shade_t0, ax.x0), b = std::min(shade_t1, ax.x1);
    if (b > a) {
      const cv::Point2d pa = ax.toPixel(a, ax.y1), pb = ax.toPixel(b, ax.y0);
      cv::rectangle(img, cv::Point(cvRound(pa.x), cvRound(pa.y)), cv::Point(cvRound(pb.x), cvRound(pb.y)), kShade,
                    cv::FILLED);
    }
  }
  drawAxes(img, ax, title, xlabel, ylabel);
  for (std::size_t k = 0; k < curves.size(); ++k) {
    std::vector<cv::Point2d> px;
    px.reserve(lines[k].size());
    for (const auto& p : lines[k]) px.push_back(ax.toPixel(p.x, p.y));
    drawPolyline(img, ax, px, curves[k].color, 2);
  }
  for (std::size_t k = 0; k < curves.size(); ++k)
    if (curves[k].end_marker && !lines[k].empty()) drawEndMarker(img, ax, lines[k].back(), curves[k].color);
  drawLegendAt(img, legendSlots(ax, lsize)[slot], legend);
  return img;
}

namespace {
// The top view keeps equal scales, so its height follows the data's aspect ratio (a long
// transect gets a short panel) within readable limits.
int evalTopViewHeight(const std::vector<PlotTrack>& tracks, int width) {
  // Finite sentinels: with no point at all the aspect below is then 1, not inf / inf.
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
  tracksExtent(tracks, xmin, xmax, ymin, ymax);
  const cv::Rect box = plotBox({width, 0});
  const double span = std::max({xmax - xmin, ymax - ymin, 1e-3});
  const double aspect = (ymax - ymin + 0.12 * span) / (xmax - xmin + 0.12 * span);
  const int chrome = 55 + 62;  // plotBox margins above and below
  return std::clamp(static_cast<int>(std::lround(box.width * aspect)) + chrome, kTopViewMinHeight, kTopViewMaxHeight);
}

std::string baseName(const std::string& path) {
  const auto k = path.find_last_of('/');
  return k == std::string::npos ? path : path.substr(k + 1);
}
}  // namespace

cv::Mat drawEvalFigure(const EvalResult& r) {
  const EvalOptions& o = r.options;
  PlotTrack gt{"ground truth (" + baseName(o.gt_name) + ")", {}, kGtColor, 2};
  PlotTrack est{"estimate (" + baseName(o.est_name) + ")", {}, seriesColor(0), 2};
  PlotCurve err{"XY error", {}, {}, seriesColor(3)};
  gt.p.reserve(r.poses.size());
  est.p.reserve(r.poses.size());
  err.t.reserve(r.poses.size());
  err.y.reserve(r.poses.size());
  double t_window_end = r.t_first;
  for (const PoseError& e : r.poses) {
    gt.p.push_back(e.p_gt);
    est.p.push_back(e.p_est);
    err.t.push_back(e.t - r.t_first);
    err.y.push_back(e.errorXY());
    if (e.in_window) t_window_end = e.t;
  }
  std::string how = "not aligned";
  if (o.align != AlignMode::kNone)
    how = fmt::format(
        "aligned with {} over {}", alignModeName(o.align),
        o.align_window > 0.0 ? fmt::format("the first {:g} s", o.align_window) : std::string("the whole run"));
  if (r.align_used == AlignMode::kOrigin) how = "aligned by the first pose";
  const int width = 1000;
  cv::Mat top = drawTopView({gt, est}, "Top view (x-y), estimate " + how, {width, evalTopViewHeight({gt, est}, width)});
  const bool shade = o.align != AlignMode::kNone && o.align_window > 0.0;
  cv::Mat bottom = drawTimeSeries(
      {err},
      fmt::format("XY error sqrt(dx^2 + dy^2): RMSE planar {:.3f} m, paper XY {:.3f} m, max 3D {:.3f} m", r.rmse_planar,
                  r.xy_paper, r.max_3d),
      "XY error [m]", {width, kErrorPanelHeight}, 0.0, shade ? t_window_end - r.t_first : 0.0, "alignment window");
  cv::Mat fig;
  cv::vconcat(top, bottom, fig);
  return fig;
}

namespace {

std::string howAligned(const EvalResult& r) {
  const EvalOptions& o = r.options;
  if (r.align_used == AlignMode::kNone) return "not aligned";
  if (r.align_used == AlignMode::kOrigin) return "aligned by the first pose";
  return fmt::format(
      "aligned with {} over {}", alignModeName(r.align_used),
      o.align_window > 0.0 ? fmt::format("the first {:g} s", o.align_window) : std::string("the whole run"));
}

void requireLabels(std::size_t n, const std::vector<std::string>& labels) {
  if (n == 0 || labels.size() != n) throw std::invalid_argument("plot: one label per result, at least one result.");
}

}  // namespace

cv::Mat drawEvalFigure(const std::vector<EvalResult>& results, const std::vector<std::string>& labels) {
  requireLabels(results.size(), labels);
  if (results.size() == 1) return drawEvalFigure(results.front());
  // Ground truth over the estimate with the most associated poses (they share one ground truth).
  const EvalResult* longest = &results.front();
  for (const auto& r : results)
    if (r.poses.size() > longest->poses.size()) longest = &r;
  std::vector<PlotTrack> tracks{{"ground truth (" + baseName(results.front().options.gt_name) + ")", {}, kGtColor, 3}};
  for (const auto& e : longest->poses) tracks.front().p.push_back(e.p_gt);
  std::vector<PlotCurve> curves;
  double shade_end = 0.0;
  for (std::size_t k = 0; k < results.size(); ++k) {
    const EvalResult& r = results[k];
    PlotTrack t{labels[k], {}, seriesColor(k), 2};
    PlotCurve c{labels[k], {}, {}, seriesColor(k)};
    for (const PoseError& e : r.poses) {
      t.p.push_back(e.p_est);
      c.t.push_back(e.t - longest->t_first);
      c.y.push_back(e.errorXY());
      if (e.in_window && k == 0) shade_end = e.t - longest->t_first;
    }
    tracks.push_back(std::move(t));
    curves.push_back(std::move(c));
  }
  const int width = 1000;
  cv::Mat top = drawTopView(tracks, "Top view (x-y), estimates " + howAligned(results.front()),
                            {width, evalTopViewHeight(tracks, width)});
  const bool shade = results.front().align_used != AlignMode::kNone && results.front().options.align_window > 0.0;
  cv::Mat bottom = drawTimeSeries(curves, "XY error sqrt(dx^2 + dy^2) over time", "XY error [m]",
                                  {width, kErrorPanelHeight}, 0.0, shade ? shade_end : 0.0,
                                  shade ? "alignment window (" + labels.front() + ")" : "");
  cv::Mat fig;
  cv::vconcat(top, bottom, fig);
  return fig;
}

cv::Mat drawErrorOverDistance(const std::vector<EvalResult>& results, const std::vector<std::string>& labels) {
  requireLabels(results.size(), labels);
  std::vector<PlotCurve> curves;
  for (std::size_t k = 0; k < results.size(); ++k) {
    PlotCurve c{labels[k], {}, {}, seriesColor(k)};
    for (const PoseError& e : results[k].poses) {
      c.t.push_back(e.distance);
      c.y.push_back(e.e_p.norm());
    }
    curves.push_back(std::move(c));
  }
  return drawTimeSeries(curves, "3D error over the distance travelled (ATE, " + howAligned(results.front()) + ")",
                        "3D error [m]", {1000, 420}, 0.0, 0.0, "", "ground-truth distance travelled [m]");
}

cv::Mat drawAxisErrors(const std::vector<EvalResult>& results, const std::vector<std::string>& labels) {
  requireLabels(results.size(), labels);
  double t0 = results.front().t_first;
  for (const auto& r : results) t0 = std::min(t0, r.t_first);
  std::vector<cv::Mat> panels;
  const char* axis[] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    std::vector<PlotCurve> curves;
    for (std::size_t k = 0; k < results.size(); ++k) {
      PlotCurve c{labels[k], {}, {}, seriesColor(k)};
      for (const PoseError& e : results[k].poses) {
        c.t.push_back(e.t - t0);
        c.y.push_back(e.e_p(a));
      }
      curves.push_back(std::move(c));
    }
    panels.push_back(drawTimeSeries(curves, fmt::format("{} error (estimate - ground truth) over time", axis[a]),
                                    fmt::format("d{} [m]", axis[a]), {1000, 300}));
  }
  cv::Mat fig;
  cv::vconcat(panels, fig);
  return fig;
}

cv::Mat drawRpeSegments(const std::vector<RpeResult>& results, const std::vector<std::string>& labels) {
  requireLabels(results.size(), labels);
  std::vector<PlotCurve> trans, rot;
  for (std::size_t k = 0; k < results.size(); ++k) {
    PlotCurve t{labels[k], {}, {}, seriesColor(k)}, r{labels[k], {}, {}, seriesColor(k)};
    for (const RpeSegment& s : results[k].segments)
      if (s.n > 0) {
        t.t.push_back(s.length);
        t.y.push_back(s.trans_percent);
        r.t.push_back(s.length);
        r.y.push_back(s.rot_deg_per_100m);
      }
    trans.push_back(std::move(t));
    rot.push_back(std::move(r));
  }
  cv::Mat top = drawTimeSeries(trans, "RPE over segments (KITTI): translational drift against segment length",
                               "translation [%]", {1000, 360}, 0.0, 0.0, "", "segment length [m]");
  cv::Mat bottom = drawTimeSeries(rot, "RPE over segments (KITTI): rotational drift against segment length",
                                  "rotation [deg/100 m]", {1000, 360}, 0.0, 0.0, "", "segment length [m]");
  cv::Mat fig;
  cv::vconcat(top, bottom, fig);
  return fig;
}

std::vector<std::string> writeEvalPlots(const std::string& path, const std::vector<EvalResult>& results,
                                        const std::vector<std::string>& labels, const std::vector<RpeResult>& rpe) {
  // FILE.png -> FILE_distance.png, ... beside it (evo's --save_plot names its figures the same way).
  const auto dot = path.find_last_of('.');
  const auto slash = path.find_last_of('/');
  const bool has_ext = dot != std::string::npos && (slash == std::string::npos || dot > slash);
  const std::string stem = has_ext ? path.substr(0, dot) : path, ext = has_ext ? path.substr(dot) : ".png";
  std::vector<std::string> written{path};
  writeImage(path, drawEvalFigure(results, labels));
  written.push_back(stem + "_distance" + ext);
  writeImage(written.back(), drawErrorOverDistance(results, labels));
  written.push_back(stem + "_axes" + ext);
  writeImage(written.back(), drawAxisErrors(results, labels));
  if (!rpe.empty()) {
    written.push_back(stem + "_rpe" + ext);
    writeImage(written.back(), drawRpeSegments(rpe, labels));
  }
  return written;
}

void writeImage(const std::string& path, const cv::Mat& image) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, image);
  } catch (const cv::Exception& e) {
    throw InputError(path + ": cannot write the image (" + e.err + ").");
  }
  if (!ok) throw InputError(path + ": cannot write the image (check the folder and the extension, e.g. .png).");
}

}  // namespace dvio::eval
