#include "wide_baseline_stereo/stereo/triangulation.h"
#include "wide_baseline_stereo/stereo/triangulation_pcl.h"

#include <pcl/io/ply_io.h>

#include <cmath>
#include <limits>

namespace wide_baseline_stereo {

std::vector<OptionField> TriangulationOptions::Fields() {
  return {{"min_disparity_px", &min_disparity_px}, {"max_range_m", &max_range_m}};
}

std::string TriangulationOptions::Check() const {
  if (!(min_disparity_px > 0)) return "min_disparity_px must be > 0";
  if (!(max_range_m > 0)) return "max_range_m must be > 0";
  return "";
}

std::vector<TriangulatedPoint> Triangulate(const cv::Mat& disparity, const cv::Mat& sigma,
                                           const cv::Mat& image, double fx, double cx, double cy,
                                           double baseline_m, const TriangulationOptions& options) {
  CV_Assert(disparity.type() == CV_32FC1 && image.type() == CV_8UC1 && image.size() == disparity.size());
  CV_Assert(sigma.empty() || (sigma.type() == CV_32FC1 && sigma.size() == disparity.size()));
  std::vector<TriangulatedPoint> points;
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
      // sigma_Z = Z^2 sigma_d / (f B): first-order propagation of the disparity error.
      point.range_sigma = static_cast<float>(z * z * sigma_d / fB);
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
