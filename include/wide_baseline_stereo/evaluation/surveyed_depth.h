#pragma once
// Depth truth for real sequences with surveyed cameras, which have no dense depth.

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <vector>

namespace wide_baseline_stereo {

/// Depth truth for real images with surveyed cameras (no dense truth): SIFT matches (4000
/// features, ratio 0.8) of two CV_8UC1 views of one undistorted camera, triangulated with the
/// surveyed T_a_b (midpoint of the rays), kept where both reprojection errors are below
/// `max_reprojection_px`. Points in camera a's frame, with their pixel in image a.
struct SurveyedPoint {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  cv::Point2f pixel;
};
std::vector<SurveyedPoint> SurveyedPoints(const cv::Mat& gray_a, const cv::Mat& gray_b,
                                          const Eigen::Matrix3d& K, const Eigen::Isometry3d& T_a_b,
                                          double max_reprojection_px = 0.5);
/// The points as a sparse depth image of camera a for CompareToTruthDepth: z at each point's
/// nearest pixel, NaN elsewhere.
cv::Mat SparseDepthImage(const std::vector<SurveyedPoint>& points, const cv::Size& size);

}  // namespace wide_baseline_stereo
