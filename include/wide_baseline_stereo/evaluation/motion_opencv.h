#pragma once
// The OpenCV way of two-view motion, the baseline the benchmarks hold the product against
// (../shared/ANCHORS.md). Not used by the nodelet.

#include "wide_baseline_stereo/stereo/geometry/pinhole_camera.h"

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

namespace wide_baseline_stereo {

/// SIFT (4000), a 0.8 ratio test, findEssentialMat (RANSAC, 1 px) and recoverPose on two
/// CV_8UC1 images of `camera`. T_cam0_cam1 with a unit baseline; false where it gives no pose.
bool OpenCvTwoViewMotion(const cv::Mat& gray0, const cv::Mat& gray1, const PinholeCamera& camera,
                         Eigen::Isometry3d* T_cam0_cam1);

}  // namespace wide_baseline_stereo
