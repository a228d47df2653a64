#include "visual_msckf/track_drawing.hpp"

#include <algorithm>
#include <opencv2/imgproc.hpp>

namespace dvio::visual {

cv::Mat drawTracks(const cv::Mat& background, cv::Size size, const std::vector<DrawnPoint>& points,
                   const std::string& caption) {
  cv::Mat out;
  if (background.empty())
    out = cv::Mat::zeros(size, CV_8UC3);
  else if (background.channels() == 1)
    cv::cvtColor(background, out, cv::COLOR_GRAY2BGR);
  else
    out = background.clone();
  for (const auto& p : points) {
    cv::Scalar colour(255, 128, 0);  // new: blue
    if (p.age > 0) {
      const double a = std::min(1.0, p.age / 15.0);  // red -> green over one second at 15 Hz
      colour = cv::Scalar(0, 255.0 * a, 255.0 * (1.0 - a));
      cv::line(out, p.prev_px, p.px, colour, 1, cv::LINE_AA);
    }
    cv::circle(out, p.px, 2, colour, cv::FILLED, cv::LINE_AA);
  }
  cv::putText(out, caption, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1,
              cv::LINE_AA);
  return out;
}

}  // namespace dvio::visual
