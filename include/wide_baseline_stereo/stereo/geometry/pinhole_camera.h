#pragma once
// The pinhole camera every stage shares (its distortion travels beside it as plumb_bob
// coefficients, which act on normalised coordinates), and halving it with its image.

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <string>

namespace wide_baseline_stereo {

struct PinholeCamera {
  double fx = 0, fy = 0, cx = 0, cy = 0;  // px
  int width = 0, height = 0;
  Eigen::Matrix3d K() const;
  std::string Check() const;
};

/// Halves `gray` (cv::pyrDown) until it has at most `max_pixels`, and `camera` with it:
/// pyrDown's pixel i is centred on the original's 2i, so fx, fy, cx and cy halve. The distortion
/// coefficients act on normalised coordinates and stay as they are. Returns the halvings.
int HalveToFit(cv::Mat* gray, PinholeCamera* camera, double max_pixels);

}  // namespace wide_baseline_stereo
