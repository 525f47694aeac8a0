// Sparse depth truth from surveyed cameras: what real data with known poses and no depth maps
// can tell about a cloud's range.
#include "wide_baseline_stereo/evaluation/surveyed_depth.h"

#include <opencv2/features2d.hpp>

#include <cmath>

namespace wide_baseline_stereo {

std::vector<SurveyedPoint> SurveyedPoints(const cv::Mat& gray_a, const cv::Mat& gray_b,
                                          const Eigen::Matrix3d& K, const Eigen::Isometry3d& T_a_b,
                                          double max_reprojection_px) {
  cv::Ptr<cv::SIFT> sift = cv::SIFT::create(4000);
  std::vector<cv::KeyPoint> keys_a, keys_b;
  cv::Mat descriptors_a, descriptors_b;
  sift->detectAndCompute(gray_a, cv::noArray(), keys_a, descriptors_a);
  sift->detectAndCompute(gray_b, cv::noArray(), keys_b, descriptors_b);
  std::vector<SurveyedPoint> points;
  if (keys_a.size() < 2 || keys_b.size() < 2) return points;
  std::vector<std::vector<cv::DMatch>> knn;
  cv::BFMatcher(cv::NORM_L2).knnMatch(descriptors_a, descriptors_b, knn, 2);
  const Eigen::Isometry3d b_from_a = T_a_b.inverse();
  const Eigen::Matrix3d K_inverse = K.inverse();
  auto project = [&K](const Eigen::Vector3d& p) {
    return Eigen::Vector2d((K * p / p.z()).head<2>());
  };
  for (const auto& pair : knn) {
    if (pair.size() < 2 || pair[0].distance > 0.8f * pair[1].distance) continue;
    const cv::Point2f pa = keys_a[pair[0].queryIdx].pt, pb = keys_b[pair[0].trainIdx].pt;
    // Midpoint of the two rays, in camera a's frame.
    const Eigen::Vector3d ray_a = K_inverse * Eigen::Vector3d(pa.x, pa.y, 1.0);
    const Eigen::Vector3d ray_b = T_a_b.linear() * (K_inverse * Eigen::Vector3d(pb.x, pb.y, 1.0));
    const Eigen::Vector3d centre_b = T_a_b.translation();
    Eigen::Matrix2d A;
    A << ray_a.dot(ray_a), -ray_a.dot(ray_b), ray_a.dot(ray_b), -ray_b.dot(ray_b);
    if (std::abs(A.determinant()) < 1e-12) continue;  // parallel rays
    const Eigen::Vector2d s =
        A.inverse() * Eigen::Vector2d(ray_a.dot(centre_b), ray_b.dot(centre_b));
    if (!(s.x() > 0 && s.y() > 0)) continue;
    const Eigen::Vector3d p = 0.5 * (s.x() * ray_a + centre_b + s.y() * ray_b);
    const Eigen::Vector3d in_b = b_from_a * p;
    if (p.z() <= 0 || in_b.z() <= 0) continue;
    if ((project(p) - Eigen::Vector2d(pa.x, pa.y)).norm() < max_reprojection_px &&
        (project(in_b) - Eigen::Vector2d(pb.x, pb.y)).norm() < max_reprojection_px) {
      points.push_back({p, pa});
    }
  }
  return points;
}

cv::Mat SparseDepthImage(const std::vector<SurveyedPoint>& points, const cv::Size& size) {
  cv::Mat depth(size, CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  for (const SurveyedPoint& point : points) {
    const int u = static_cast<int>(std::lround(point.pixel.x)),
              v = static_cast<int>(std::lround(point.pixel.y));
    if (u >= 0 && v >= 0 && u < size.width && v < size.height)
      depth.at<float>(v, u) = static_cast<float>(point.position.z());
  }
  return depth;
}

}  // namespace wide_baseline_stereo
