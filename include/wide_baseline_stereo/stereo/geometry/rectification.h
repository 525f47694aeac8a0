#pragma once
// Fusiello–Trucco–Verri rectification of two views of one camera from their relative pose.
// Both views get the same new orientation, whose x axis is the baseline, and the same new
// camera matrix, so corresponding points share a row and d = x_left - x_right = f B / Z.
// Poses: T_cam0_cam1 is camera 1 in camera 0's optical frame (metres).

#include "wide_baseline_stereo/options_io.h"
#include "wide_baseline_stereo/stereo/geometry/pinhole_camera.h"

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace wide_baseline_stereo {

struct RectifyOptions {
  double min_baseline_angle_deg = 15.0;  // refuse when the baseline is closer to the optical
                                         // axis than this (the epipole is near the image)
  double min_overlap = 0.25;             // refuse when the rectified views share less area
  std::vector<OptionField> Fields();
  std::string Check() const;
};

struct Rectification {
  bool ok = false;
  std::string refusal;                // why not, when !ok
  bool swapped = false;               // camera 1 is left of camera 0: view 1 became "left"
  Eigen::Matrix3d K_rectified = Eigen::Matrix3d::Identity();  // shared new camera matrix
  Eigen::Matrix3d rectified_from_camera[2];  // R_rect_cam for the left and right views
  Eigen::Matrix3d homography[2];             // original pixel -> rectified pixel
  double baseline_m = 0.0;
  /// The left rectified optical frame in camera 0's frame: triangulated points map through it.
  Eigen::Isometry3d T_cam0_left_rectified = Eigen::Isometry3d::Identity();
  double overlap = 0.0;               // shared fraction of the rectified image area
  cv::Mat map_x[2], map_y[2];         // CV_32F remap tables, rectified pixel -> original pixel
};

/// The rectified frame's axes in camera 0's frame (Fusiello et al. 2000): x along the baseline
/// from the left camera to the right one, y orthogonal to it and to the left view's optical
/// axis, z completing them; `swapped`: camera 1 is the left view. Rectify's frame, and the one
/// every rotation error "on the rectified axes" is given in.
Eigen::Matrix3d RectifiedFromCamera0(const Eigen::Isometry3d& T_cam0_cam1, bool* swapped = nullptr);

/// Rectifies from the camera (pinhole K plus plumb_bob distortion `distortion`, may be empty)
/// and the relative pose. Distortion is undone by the remap tables.
Rectification Rectify(const PinholeCamera& camera, const std::vector<double>& distortion,
                      const Eigen::Isometry3d& T_cam0_cam1, const RectifyOptions& options);

/// The right view's pose error in the left rectified frame when the views are really at
/// `actual_T_cam0_cam1` but were rectified with `rectification`'s motion: its small rotation
/// (rotation vector, rad: x, y, z) and its centre's offsets across the baseline (y / B, z / B).
/// Zero at the rectified motion itself.
Eigen::Matrix<double, 5, 1> RectifiedMotionError(const Rectification& rectification,
                                                 const Eigen::Isometry3d& actual_T_cam0_cam1);

/// How the measured disparity at left rectified pixel (x, y) with disparity d (px) moves with
/// RectifiedMotionError's five terms: the right view's rotation shifts it by f (1 + u_r^2) about
/// y, -f u_r v about x and -f v about z (u_r = (x - d - cx) / f, v = (y - cy) / f), and its
/// centre's offset along the optical axis by u_r d; the offset along y moves only rows.
Eigen::Matrix<double, 1, 5> DisparityMotionJacobian(const Eigen::Matrix3d& K_rectified, double x,
                                                    double y, double d);

/// Applies the remap tables of view `index` (0 = left) to an image of the original camera.
cv::Mat RemapView(const Rectification& rectification, int index, const cv::Mat& image);

/// CV_8UC1 of the rectified size: 255 where view `index` samples inside its source image of
/// `source_size` (RemapView's bilinear taps all inside), 0 where RemapView fills.
cv::Mat RectifiedViewCoverage(const Rectification& rectification, int index, cv::Size source_size);

}  // namespace wide_baseline_stereo
