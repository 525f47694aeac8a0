#include "wide_baseline_stereo/stereo/geometry/pinhole_camera.h"

#include <opencv2/imgproc.hpp>

#include <cmath>

namespace wide_baseline_stereo {

Eigen::Matrix3d PinholeCamera::K() const {
  Eigen::Matrix3d K;
  K << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return K;
}

std::string PinholeCamera::Check() const {
  if (!(fx > 0 && fy > 0)) return "focal lengths must be > 0 px";
  if (width <= 0 || height <= 0) return "image size must be positive";
  return "";
}

int HalveToFit(cv::Mat* gray, PinholeCamera* camera, double max_pixels) {
  int halvings = 0;
  while (static_cast<double>(gray->cols) * gray->rows > max_pixels && gray->cols > 1 && gray->rows > 1) {
    cv::Mat half;
    cv::pyrDown(*gray, half);
    *gray = half;
    ++halvings;
  }
  const double scale = std::ldexp(1.0, -halvings);
  camera->fx *= scale;
  camera->fy *= scale;
  camera->cx *= scale;
  camera->cy *= scale;
  camera->width = gray->cols;
  camera->height = gray->rows;
  return halvings;
}

}  // namespace wide_baseline_stereo
