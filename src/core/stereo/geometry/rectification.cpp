#include "wide_baseline_stereo/stereo/geometry/rectification.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace wide_baseline_stereo {
namespace {

// Bounding box of the image border mapped by a homography.
cv::Rect2d MappedBounds(const Eigen::Matrix3d& H, int width, int height) {
  double x_low = 1e18, x_high = -1e18, y_low = 1e18, y_high = -1e18;
  for (int k = 0; k <= 40; ++k) {
    const double t = k / 40.0;
    for (const Eigen::Vector2d& p : {Eigen::Vector2d(t * (width - 1), 0), Eigen::Vector2d(t * (width - 1), height - 1),
                                     Eigen::Vector2d(0, t * (height - 1)), Eigen::Vector2d(width - 1, t * (height - 1))}) {
      const Eigen::Vector3d q = H * Eigen::Vector3d(p.x(), p.y(), 1.0);
      if (q.z() <= 0) return cv::Rect2d();  // part of the image maps behind the new camera
      x_low = std::min(x_low, q.x() / q.z());
      x_high = std::max(x_high, q.x() / q.z());
      y_low = std::min(y_low, q.y() / q.z());
      y_high = std::max(y_high, q.y() / q.z());
    }
  }
  return cv::Rect2d(x_low, y_low, x_high - x_low, y_high - y_low);
}

}  // namespace

std::vector<OptionField> RectifyOptions::Fields() {
  return {{"min_baseline_angle_deg", &min_baseline_angle_deg}, {"min_overlap", &min_overlap}};
}

std::string RectifyOptions::Check() const {
  if (!(min_baseline_angle_deg >= 0 && min_baseline_angle_deg < 90)) {
    return "min_baseline_angle_deg must be in [0, 90)";
  }
  if (!(min_overlap >= 0 && min_overlap < 1)) return "min_overlap must be in [0, 1)";
  return "";
}

Eigen::Matrix3d RectifiedFromCamera0(const Eigen::Isometry3d& T_cam0_cam1, bool* swapped) {
  // The "left" view first: the new x axis must point from the left camera to the right one, or
  // the rectified images would be upside down.
  Eigen::Vector3d x_axis = T_cam0_cam1.translation().normalized();
  const bool camera1_left = x_axis.x() < 0;
  if (camera1_left) x_axis = -x_axis;
  if (swapped != nullptr) *swapped = camera1_left;
  // Fusiello et al. 2000: y orthogonal to x and to the left view's old optical axis.
  const Eigen::Vector3d old_z =
      camera1_left ? Eigen::Vector3d(T_cam0_cam1.rotation().col(2)) : Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d y_axis = old_z.cross(x_axis).normalized();
  Eigen::Matrix3d rectified_from_camera0;
  rectified_from_camera0.row(0) = x_axis.transpose();
  rectified_from_camera0.row(1) = y_axis.transpose();
  rectified_from_camera0.row(2) = x_axis.cross(y_axis).transpose();
  return rectified_from_camera0;
}

Rectification Rectify(const PinholeCamera& camera, const std::vector<double>& distortion,
                      const Eigen::Isometry3d& T_cam0_cam1, const RectifyOptions& options) {
  Rectification result;
  std::string problem = options.Check();
  if (problem.empty()) problem = camera.Check();
  if (problem.empty() && !T_cam0_cam1.matrix().allFinite()) problem = "the pose is not finite";
  const Eigen::Vector3d baseline = T_cam0_cam1.translation();
  if (problem.empty() && !(baseline.norm() > 1e-9)) problem = "zero baseline: nothing to rectify";
  if (!problem.empty()) {
    result.refusal = problem;
    return result;
  }
  // Camera i's rotation into camera 0's frame, the left view first.
  const Eigen::Matrix3d rectified_from_reference = RectifiedFromCamera0(T_cam0_cam1, &result.swapped);
  Eigen::Matrix3d camera_rotation[2] = {Eigen::Matrix3d::Identity(), T_cam0_cam1.rotation()};
  if (result.swapped) std::swap(camera_rotation[0], camera_rotation[1]);
  const Eigen::Vector3d x_axis = rectified_from_reference.row(0).transpose();
  const double angle_to_axis = std::acos(std::min(1.0, std::abs(x_axis.z()))) * 180.0 / M_PI;
  if (angle_to_axis < options.min_baseline_angle_deg) {
    result.refusal = "the baseline is " + std::to_string(angle_to_axis) +
                     " degrees from the optical axis (motion along the view: the epipole is in "
                     "the image)";
    return result;
  }
  const Eigen::Matrix3d K = camera.K();
  for (int i = 0; i < 2; ++i) {
    result.rectified_from_camera[i] = rectified_from_reference * camera_rotation[i];
    result.homography[i] = K * result.rectified_from_camera[i] * K.inverse();
  }
  // Keep the focal length; move the principal point so the views' common area is centred.
  const cv::Rect2d bounds0 = MappedBounds(result.homography[0], camera.width, camera.height);
  const cv::Rect2d bounds1 = MappedBounds(result.homography[1], camera.width, camera.height);
  if (bounds0.area() <= 0 || bounds1.area() <= 0) {
    result.refusal = "part of a view maps behind the rectified camera (the views turn too far)";
    return result;
  }
  const double y_low = std::max(bounds0.y, bounds1.y), y_high = std::min(bounds0.br().y, bounds1.br().y);
  const double shift_y = 0.5 * (camera.height - 1) - 0.5 * (y_low + y_high);
  const double shift_x = 0.5 * (camera.width - 1) - 0.5 * (bounds0.x + bounds0.br().x);
  Eigen::Matrix3d shift = Eigen::Matrix3d::Identity();
  shift(0, 2) = shift_x;
  shift(1, 2) = shift_y;
  result.K_rectified = shift * K;
  for (int i = 0; i < 2; ++i) result.homography[i] = shift * result.homography[i];
  // Overlap: the rows both views cover, times the columns of the left view that can appear in
  // the right one at some disparity >= 0 (x_right <= x_left).
  const cv::Rect2d view(0, 0, camera.width, camera.height);
  const cv::Rect2d left = MappedBounds(result.homography[0], camera.width, camera.height) & view;
  const cv::Rect2d right = MappedBounds(result.homography[1], camera.width, camera.height) & view;
  const double rows = std::max(0.0, std::min(left.br().y, right.br().y) - std::max(left.y, right.y));
  const double columns = std::max(0.0, left.br().x - std::max(left.x, right.x));
  result.overlap = rows * columns / (static_cast<double>(camera.width) * camera.height);
  if (result.overlap < options.min_overlap) {
    result.refusal = "the rectified views overlap by " + std::to_string(result.overlap) +
                     " of the image, less than min_overlap";
    return result;
  }
  result.baseline_m = baseline.norm();
  result.T_cam0_left_rectified.linear() = rectified_from_reference.transpose();
  result.T_cam0_left_rectified.translation() = result.swapped ? baseline : Eigen::Vector3d::Zero();
  cv::Mat K_cv, K_new, distortion_cv(distortion, true);
  cv::eigen2cv(K, K_cv);
  cv::eigen2cv(result.K_rectified, K_new);
  for (int i = 0; i < 2; ++i) {
    cv::Mat R;
    cv::eigen2cv(result.rectified_from_camera[i], R);
    cv::initUndistortRectifyMap(K_cv, distortion_cv.empty() ? cv::Mat() : distortion_cv, R, K_new,
                                cv::Size(camera.width, camera.height), CV_32FC1, result.map_x[i],
                                result.map_y[i]);
  }
  result.ok = true;
  return result;
}

cv::Mat RemapView(const Rectification& rectification, int index, const cv::Mat& image) {
  CV_Assert(rectification.ok && (index == 0 || index == 1));
  cv::Mat out;
  cv::remap(image, out, rectification.map_x[index], rectification.map_y[index], cv::INTER_LINEAR,
            cv::BORDER_CONSTANT, cv::Scalar::all(0));
  return out;
}

cv::Mat RectifiedViewCoverage(const Rectification& rectification, int index, cv::Size source_size) {
  CV_Assert(rectification.ok && (index == 0 || index == 1));
  const cv::Mat& map_x = rectification.map_x[index];
  const cv::Mat& map_y = rectification.map_y[index];
  cv::Mat coverage(map_x.size(), CV_8UC1);
  const float max_x = static_cast<float>(source_size.width - 1), max_y = static_cast<float>(source_size.height - 1);
  for (int y = 0; y < coverage.rows; ++y) {
    const float* xs = map_x.ptr<float>(y);
    const float* ys = map_y.ptr<float>(y);
    uint8_t* out = coverage.ptr<uint8_t>(y);
    for (int x = 0; x < coverage.cols; ++x) {
      out[x] = (xs[x] >= 0 && xs[x] <= max_x && ys[x] >= 0 && ys[x] <= max_y) ? 255 : 0;
    }
  }
  return coverage;
}

Eigen::Matrix<double, 5, 1> RectifiedMotionError(const Rectification& rectification,
                                                 const Eigen::Isometry3d& actual_T_cam0_cam1) {
  // The right view b in the left view a's frame; the rectifying rotations stay those made.
  const Eigen::Isometry3d T_a_b =
      rectification.swapped ? actual_T_cam0_cam1.inverse() : actual_T_cam0_cam1;
  const Eigen::Matrix3d& rectified_from_left = rectification.rectified_from_camera[0];
  const Eigen::Matrix3d rotation = rectification.rectified_from_camera[1] *
                                   T_a_b.rotation().transpose() * rectified_from_left.transpose();
  const Eigen::AngleAxisd angle_axis(rotation);
  const Eigen::Vector3d centre =
      rectified_from_left * T_a_b.translation() / rectification.baseline_m;
  Eigen::Matrix<double, 5, 1> error;
  error.head<3>() = angle_axis.angle() * angle_axis.axis();
  error(3) = centre.y();
  error(4) = centre.z();
  return error;
}

Eigen::Matrix<double, 1, 5> DisparityMotionJacobian(const Eigen::Matrix3d& K_rectified, double x,
                                                    double y, double d) {
  const double f = K_rectified(0, 0);
  const double u_right = (x - d - K_rectified(0, 2)) / f, v = (y - K_rectified(1, 2)) / f;
  // d = x_left - x_right: minus f times the right view's normalised image motion.
  Eigen::Matrix<double, 1, 5> jacobian;
  jacobian << f * u_right * v, -f * (1 + u_right * u_right), f * v, 0.0, -u_right * d;
  return jacobian;
}

}  // namespace wide_baseline_stereo
