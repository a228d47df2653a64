// Images with the tracked features drawn (`--save-tracks DIR`, plugin parameter save_tracks_dir),
// for a person to check the front end.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace dvio::visual {

struct DrawnPoint {
  cv::Point2f px;
  cv::Point2f prev_px;
  int age = 0;  ///< frames tracked; 0 = detected in this frame
};

/// Colour image: `background` (gray or colour; an empty Mat gives a black canvas of `size`), each
/// feature a circle coloured by track age (new: blue, short: red, long: green) with a line from its
/// previous position, and `caption` at the top left.
cv::Mat drawTracks(const cv::Mat& background, cv::Size size, const std::vector<DrawnPoint>& points,
                   const std::string& caption);

}  // namespace dvio::visual
