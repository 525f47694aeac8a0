#include "wide_baseline_stereo/stereo/geometry/triangulation.h"
#include "wide_baseline_stereo/stereo/geometry/rectification.h"
#include "wide_baseline_stereo/stereo/geometry/triangulation_pcl.h"

#include <pcl/io/ply_io.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace wide_baseline_stereo {

std::vector<OptionField> TriangulationOptions::Fields() {
  return {{"min_disparity_px", &min_disparity_px},
          {"max_range_m", &max_range_m},
          {"baseline_std_fraction", &baseline_std_fraction},
          {"unknown_motion_covariance", &unknown_motion_covariance},
          {"terrain_order_ratio", &terrain_order_ratio},
          {"max_disparity_std_fraction", &max_disparity_std_fraction}};
}

std::string TriangulationOptions::Check() const {
  if (!(min_disparity_px > 0)) return "min_disparity_px must be > 0";
  if (!(max_range_m > 0)) return "max_range_m must be > 0";
  if (!(baseline_std_fraction >= 0 && baseline_std_fraction < 1))
    return "baseline_std_fraction must be in [0, 1)";
  if (!(terrain_order_ratio >= 0 && terrain_order_ratio < 1))
    return "terrain_order_ratio must be in [0, 1) (0 = off)";
  if (!(max_disparity_std_fraction >= 0)) return "max_disparity_std_fraction must be >= 0 (0 = off)";
  if (unknown_motion_covariance != "omit_motion_term" && unknown_motion_covariance != "refuse") {
    return "unknown_motion_covariance must be omit_motion_term or refuse, not '" +
           unknown_motion_covariance + "'";
  }
  return "";
}

double MotionDisparityVariance(const Eigen::Matrix3d& K_rectified, double x, double y, double d,
                               const PairUncertainty& uncertainty) {
  const Eigen::Matrix<double, 1, 5> J = DisparityMotionJacobian(K_rectified, x, y, d);
  return (J * uncertainty.motion_covariance * J.transpose())(0, 0);
}

DepthStd DepthStandardDeviation(const Eigen::Matrix3d& K_rectified, double baseline_m, double x,
                                double y, double d, double sigma_d,
                                const PairUncertainty& uncertainty) {
  const double fB = K_rectified(0, 0) * baseline_m, z = fB / d;
  // First order: dZ = -Z^2 / (f B) dd, and dZ = Z dB / B.
  const double per_px = z * z / fB;
  const double motion_variance = MotionDisparityVariance(K_rectified, x, y, d, uncertainty);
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
  points.reserve(disparity.total());  // pages are touched only as points are written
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

int DropUncertainDisparities(double fraction, const Eigen::Matrix3d& K_rectified,
                             const PairUncertainty& uncertainty, cv::Mat* disparity, cv::Mat* sigma) {
  CV_Assert(disparity != nullptr && disparity->type() == CV_32FC1 && sigma != nullptr &&
            sigma->type() == CV_32FC1 && sigma->size() == disparity->size());
  if (!(fraction > 0)) return 0;
  int dropped = 0;
  for (int v = 0; v < disparity->rows; ++v) {
    float* d = disparity->ptr<float>(v);
    float* s = sigma->ptr<float>(v);
    for (int u = 0; u < disparity->cols; ++u) {
      if (!std::isfinite(d[u]) || !(d[u] > 0)) continue;
      const double motion_variance = MotionDisparityVariance(K_rectified, u, v, d[u], uncertainty);
      const double matching = std::isfinite(s[u]) ? s[u] : 0.0;
      if (matching * matching + motion_variance > fraction * fraction * d[u] * d[u]) {
        d[u] = s[u] = std::numeric_limits<float>::quiet_NaN();
        ++dropped;
      }
    }
  }
  return dropped;
}

int DropFartherThanTerrainAbove(double ratio, cv::Mat* disparity, cv::Mat* sigma) {
  CV_Assert(disparity != nullptr && disparity->type() == CV_32FC1);
  if (!(ratio > 0)) return 0;
  constexpr int kBlock = 8;
  const int block_rows = disparity->rows / kBlock, block_columns = disparity->cols / kBlock;
  if (block_rows < 3 || block_columns < 1) return 0;
  // Each block's median disparity where a quarter of it is defined.
  cv::Mat medians(block_rows, block_columns, CV_32F, cv::Scalar(NAN));
  std::vector<float> values;
  for (int by = 0; by < block_rows; ++by) {
    for (int bx = 0; bx < block_columns; ++bx) {
      values.clear();
      for (int y = by * kBlock; y < (by + 1) * kBlock; ++y) {
        const float* row = disparity->ptr<float>(y);
        for (int x = bx * kBlock; x < (bx + 1) * kBlock; ++x)
          if (std::isfinite(row[x])) values.push_back(row[x]);
      }
      if (static_cast<int>(values.size()) < kBlock * kBlock / 4) continue;
      std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
      medians.at<float>(by, bx) = values[values.size() / 2];
    }
  }
  // Per block column, the median of three blocks side by side (a lone wrong block does not
  // count), then the longest chain of them that comes nearer going down (within 10 %): the
  // terrain. Blocks off the chain (a mismatched patch of sky above the ridge, the ground under
  // the mast matched too far) do not set what lies above a pixel. The reference for a pixel is
  // the largest chain disparity at least one block row above its own.
  cv::Mat nearest_above(block_rows, block_columns, CV_32F, cv::Scalar(NAN));
  std::vector<float> side_by_side(block_rows);
  std::vector<int> chain_length(block_rows), previous(block_rows);
  for (int bx = 0; bx < block_columns; ++bx) {
    for (int by = 0; by < block_rows; ++by) {
      values.clear();
      for (int dx = -1; dx <= 1; ++dx) {
        const int x = bx + dx;
        if (x >= 0 && x < block_columns && std::isfinite(medians.at<float>(by, x))) values.push_back(medians.at<float>(by, x));
      }
      std::sort(values.begin(), values.end());
      side_by_side[by] = values.size() == 3 ? values[1] : values.size() == 2 ? values[0] : NAN;
    }
    int best_end = -1;
    for (int by = 0; by < block_rows; ++by) {
      chain_length[by] = 0;
      previous[by] = -1;
      if (!std::isfinite(side_by_side[by])) continue;
      chain_length[by] = 1;
      for (int above = 0; above < by; ++above) {
        if (chain_length[above] + 1 > chain_length[by] && side_by_side[above] <= 1.1f * side_by_side[by]) {
          chain_length[by] = chain_length[above] + 1;
          previous[by] = above;
        }
      }
      if (best_end < 0 || chain_length[by] > chain_length[best_end]) best_end = by;
    }
    std::vector<char> on_chain(block_rows, 0);
    for (int by = best_end; by >= 0; by = previous[by]) on_chain[by] = 1;
    float running = NAN;
    for (int by = 2; by < block_rows; ++by) {
      if (on_chain[by - 2]) running = std::isfinite(running) ? std::max(running, side_by_side[by - 2]) : side_by_side[by - 2];
      nearest_above.at<float>(by, bx) = running;
    }
  }
  int dropped = 0;
  for (int y = 0; y < block_rows * kBlock; ++y) {
    float* row = disparity->ptr<float>(y);
    float* sigma_row = sigma != nullptr && !sigma->empty() ? sigma->ptr<float>(y) : nullptr;
    for (int x = 0; x < block_columns * kBlock; ++x) {
      const float above = nearest_above.at<float>(y / kBlock, x / kBlock);
      if (!std::isfinite(row[x]) || !std::isfinite(above) || !(row[x] < ratio * above)) continue;
      row[x] = NAN;
      if (sigma_row != nullptr) sigma_row[x] = NAN;
      ++dropped;
    }
  }
  return dropped;
}

}  // namespace wide_baseline_stereo
