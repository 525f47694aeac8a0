// The OpenCV way of two-view motion, the baseline the refinement is measured against.
#include "wide_baseline_stereo/evaluation/motion_opencv.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/features2d.hpp>

namespace wide_baseline_stereo {

bool OpenCvTwoViewMotion(const cv::Mat& gray0, const cv::Mat& gray1, const PinholeCamera& camera,
                         Eigen::Isometry3d* T_cam0_cam1) {
  cv::Ptr<cv::SIFT> sift = cv::SIFT::create(4000);
  std::vector<cv::KeyPoint> k0, k1;
  cv::Mat d0, d1;
  sift->detectAndCompute(gray0, cv::noArray(), k0, d0);
  sift->detectAndCompute(gray1, cv::noArray(), k1, d1);
  if (d0.empty() || d1.rows < 2) return false;
  std::vector<std::vector<cv::DMatch>> knn;
  cv::BFMatcher(cv::NORM_L2).knnMatch(d0, d1, knn, 2);
  std::vector<cv::Point2f> p0, p1;
  for (const auto& pair : knn) {
    if (pair.size() == 2 && pair[0].distance < 0.8f * pair[1].distance) {
      p0.push_back(k0[pair[0].queryIdx].pt);
      p1.push_back(k1[pair[0].trainIdx].pt);
    }
  }
  if (p0.size() < 8) return false;
  cv::Mat K;
  cv::eigen2cv(camera.K(), K);
  cv::Mat mask;
  const cv::Mat E = cv::findEssentialMat(p0, p1, K, cv::RANSAC, 0.999, 1.0, mask);
  if (E.rows != 3 || E.cols != 3) return false;
  cv::Mat R, t;
  if (cv::recoverPose(E, p0, p1, K, R, t, mask) <= 0) return false;
  // recoverPose gives cam1_from_cam0 = [R | t], |t| = 1.
  Eigen::Matrix3d rotation;
  Eigen::Vector3d direction;
  cv::cv2eigen(R, rotation);
  cv::cv2eigen(t, direction);
  Eigen::Isometry3d cam1_from_cam0 = Eigen::Isometry3d::Identity();
  cam1_from_cam0.linear() = rotation;
  cam1_from_cam0.translation() = direction.normalized();
  *T_cam0_cam1 = cam1_from_cam0.inverse();
  return true;
}

}  // namespace wide_baseline_stereo
