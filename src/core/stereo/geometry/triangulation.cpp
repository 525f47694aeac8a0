#include "wide_baseline_stereo/stereo/geometry/triangulation.h"
#include "wide_baseline_stereo/stereo/geometry/rectification.h"
#include "wide_baseline_stereo/stereo/geometry/triangulation_pcl.h"

#include <pcl/io/ply_io.h>

#include <cmath>
#include <limits>

namespace wide_baseline_stereo {

std::vector<OptionField> TriangulationOptions::Fields() {
  return {{"min_disparity_px", &min_disparity_px},
          {"max_range_m", &max_range_m},
          {"baseline_std_fraction", &baseline_std_fraction},
          {"unknown_motion_covariance", &unknown_motion_covariance}};
}

std::string TriangulationOptions::Check() const {
  if (!(min_disparity_px > 0)) return "min_disparity_px must be > 0";
  if (!(max_range_m > 0)) return "max_range_m must be > 0";
  if (!(baseline_std_fraction >= 0 && baseline_std_fraction < 1))
    return "baseline_std_fraction must be in [0, 1)";
  if (unknown_motion_covariance != "omit_motion_term" && unknown_motion_covariance != "refuse") {
    return "unknown_motion_covariance must be omit_motion_term or refuse, not '" +
           unknown_motion_covariance + "'";
  }
  return "";
}

DepthStd DepthStandardDeviation(const Eigen::Matrix3d& K_rectified, double baseline_m, double x,
                                double y, double d, double sigma_d,
                                const PairUncertainty& uncertainty) {
  const double fB = K_rectified(0, 0) * baseline_m, z = fB / d;
  // First order: dZ = -Z^2 / (f B) dd, and dZ = Z dB / B.
  const double per_px = z * z / fB;
  const Eigen::Matrix<double, 1, 5> J = DisparityMotionJacobian(K_rectified, x, y, d);
  const double motion_variance = (J * uncertainty.motion_covariance * J.transpose())(0, 0);
  const double baseline_term = z * uncertainty.baseline_std_m / baseline_m;
  DepthStd std_m;
  std_m.matching = per_px * sigma_d;
  std_m.total = std::sqrt(per_px * per_px * (sigma_d * sigma_d + motion_variance) +
                          baseline_term * baseline_term);
  return std_m;
}

DepthStd RangeStandardDeviation(const Eigen::Matrix3d& K_rectified, double baseline_m, double x,
                                double y, double d, double sigma_d,
                                const PairUncertainty& uncertainty) {
  DepthStd std_m = DepthStandardDeviation(K_rectified, baseline_m, x, y, d, sigma_d, uncertainty);
  // The error lies along the ray, |p| / Z longer than its z.
  const double f = K_rectified(0, 0), u = (x - K_rectified(0, 2)) / f,
               v = (y - K_rectified(1, 2)) / f;
  const double along = std::sqrt(1.0 + u * u + v * v);
  std_m.matching *= along;
  std_m.total *= along;
  return std_m;
}

cv::Mat RangeStdImage(const cv::Mat& disparity, const cv::Mat& sigma,
                      const Eigen::Matrix3d& K_rectified, double baseline_m,
                      const PairUncertainty& uncertainty) {
  CV_Assert(disparity.type() == CV_32FC1 && sigma.type() == CV_32FC1 &&
            sigma.size() == disparity.size());
  cv::Mat out(disparity.size(), CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  for (int v = 0; v < disparity.rows; ++v) {
    for (int u = 0; u < disparity.cols; ++u) {
      const float d = disparity.at<float>(v, u);
      if (!std::isfinite(d) || !(d > 0)) continue;
      out.at<float>(v, u) =
          static_cast<float>(RangeStandardDeviation(K_rectified, baseline_m, u, v, d,
                                                    sigma.at<float>(v, u), uncertainty)
                                 .total);
    }
  }
  return out;
}

std::vector<TriangulatedPoint> Triangulate(const cv::Mat& disparity, const cv::Mat& sigma,
                                           const cv::Mat& image, const Eigen::Matrix3d& K_rectified,
                                           double baseline_m, const TriangulationOptions& options,
                                           const PairUncertainty& uncertainty) {
  CV_Assert(disparity.type() == CV_32FC1 && image.type() == CV_8UC1 && image.size() == disparity.size());
  CV_Assert(sigma.empty() || (sigma.type() == CV_32FC1 && sigma.size() == disparity.size()));
  std::vector<TriangulatedPoint> points;
  const double fx = K_rectified(0, 0), cx = K_rectified(0, 2), cy = K_rectified(1, 2);
  const double fB = fx * baseline_m;
  for (int v = 0; v < disparity.rows; ++v) {
    for (int u = 0; u < disparity.cols; ++u) {
      const float d = disparity.at<float>(v, u);
      if (!std::isfinite(d) || d < options.min_disparity_px) continue;
      const double z = fB / d;  // Z = f B / d
      if (z > options.max_range_m) continue;
      TriangulatedPoint point;
      point.z = static_cast<float>(z);
      point.x = static_cast<float>((u - cx) * z / fx);
      point.y = static_cast<float>((v - cy) * z / fx);
      point.intensity = image.at<uint8_t>(v, u);
      const float sigma_d = sigma.empty() ? std::numeric_limits<float>::quiet_NaN() : sigma.at<float>(v, u);
      const DepthStd std_m =
          RangeStandardDeviation(K_rectified, baseline_m, u, v, d, sigma_d, uncertainty);
      point.range_sigma = static_cast<float>(std_m.total);
      point.range_sigma_matching = static_cast<float>(std_m.matching);
      points.push_back(point);
    }
  }
  return points;
}

pcl::PointCloud<PointXYZIRangeSigma> ToPointCloud(const std::vector<TriangulatedPoint>& points) {
  pcl::PointCloud<PointXYZIRangeSigma> cloud;
  cloud.reserve(points.size());
  for (const TriangulatedPoint& p : points) {
    PointXYZIRangeSigma q;
    q.x = p.x;
    q.y = p.y;
    q.z = p.z;
    q.intensity = p.intensity;
    q.range_sigma = p.range_sigma;
    q.range_sigma_matching = p.range_sigma_matching;
    cloud.push_back(q);
  }
  cloud.width = static_cast<uint32_t>(cloud.size());
  cloud.height = 1;
  cloud.is_dense = false;
  return cloud;
}

bool WritePly(const std::string& path, const std::vector<TriangulatedPoint>& points) {
  const pcl::PointCloud<PointXYZIRangeSigma> cloud = ToPointCloud(points);
  if (cloud.empty()) return false;
  try {
    return pcl::io::savePLYFileBinary(path, cloud) == 0;
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace wide_baseline_stereo
