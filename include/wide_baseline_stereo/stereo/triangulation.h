#pragma once
// Triangulation of a rectified disparity image (paper 000, step 4): points in the left
// rectified optical frame with their range standard deviation sigma_Z = Z^2 sigma_d / (f B).
// PCL stays out of this header; triangulation_pcl.h converts to a PCL cloud.

#include "wide_baseline_stereo/options_io.h"

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace wide_baseline_stereo {

struct TriangulationOptions {
  double min_disparity_px = 0.5;   // smaller disparities are too far to be useful
  double max_range_m = 5000.0;     // drop points beyond
  std::vector<OptionField> Fields();
  std::string Check() const;
};

struct TriangulatedPoint {
  float x = 0, y = 0, z = 0;  // m, left rectified optical frame (x right, y down, z forward)
  float intensity = 0;        // of the left rectified image, 0..255
  float range_sigma = 0;      // m; NaN where sigma_d is unknown
};

/// `disparity` and `sigma` (CV_32F, NaN undefined; sigma may be empty), `image` CV_8UC1 of the
/// same size; fx, cx, cy of the rectified camera, baseline in m.
std::vector<TriangulatedPoint> Triangulate(const cv::Mat& disparity, const cv::Mat& sigma,
                                           const cv::Mat& image, double fx, double cx, double cy,
                                           double baseline_m, const TriangulationOptions& options);

/// Binary PLY (x y z intensity range_sigma) through pcl::io; false if it cannot be written.
bool WritePly(const std::string& path, const std::vector<TriangulatedPoint>& points);

}  // namespace wide_baseline_stereo
