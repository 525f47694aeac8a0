#include "wide_baseline_stereo/evaluation/truth_comparison.h"
#include "wide_baseline_stereo/statistics.h"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>

namespace wide_baseline_stereo {

DepthBandFigures SummariseDepthBand(const std::vector<DepthError>& errors, double min_truth_depth_m,
                                    double max_truth_depth_m) {
  std::vector<double> relative, absolute;
  int within_1 = 0, within_3 = 0, beyond_5 = 0, with_sigma = 0;
  for (const DepthError& e : errors) {
    if (e.truth_m < min_truth_depth_m || e.truth_m >= max_truth_depth_m) continue;
    relative.push_back(e.error_m / e.truth_m);
    absolute.push_back(std::abs(e.error_m) / e.truth_m);
    if (!(std::isfinite(e.sigma_m) && e.sigma_m > 0)) continue;
    ++with_sigma;
    const double z = std::abs(e.error_m) / e.sigma_m;
    within_1 += z <= 1;
    within_3 += z <= 3;
    beyond_5 += z > 5;
  }
  DepthBandFigures figures;
  figures.count = static_cast<int>(relative.size());
  if (relative.empty()) return figures;
  figures.median_abs_relative = Median(absolute);
  figures.bias_relative = Median(relative);
  if (with_sigma > 0) {
    figures.within_1_sigma = static_cast<double>(within_1) / with_sigma;
    figures.within_3_sigma = static_cast<double>(within_3) / with_sigma;
    figures.beyond_5_sigma = static_cast<double>(beyond_5) / with_sigma;
  }
  return figures;
}

const std::vector<double>& DepthBandEdges() {
  static const std::vector<double> edges = {3, 10, 30, 100, 300, 1000, 3000};
  return edges;
}

double SampleTruthDepth(const cv::Mat& depth, double u, double v) {
  CV_Assert(depth.type() == CV_32FC1);
  const int nearest_u = static_cast<int>(std::lround(u)), nearest_v = static_cast<int>(std::lround(v));
  if (nearest_u < 0 || nearest_v < 0 || nearest_u >= depth.cols || nearest_v >= depth.rows) return NAN;
  const double nearest = depth.at<float>(nearest_v, nearest_u);
  const int u0 = static_cast<int>(std::floor(u)), v0 = static_cast<int>(std::floor(v));
  if (u0 < 0 || v0 < 0 || u0 + 1 >= depth.cols || v0 + 1 >= depth.rows) return nearest;
  const double a = depth.at<float>(v0, u0), b = depth.at<float>(v0, u0 + 1), c = depth.at<float>(v0 + 1, u0),
               d = depth.at<float>(v0 + 1, u0 + 1);
  // std::min and std::max skip NaN silently, so finiteness is checked first.
  if (!std::isfinite(a) || !std::isfinite(b) || !std::isfinite(c) || !std::isfinite(d)) return nearest;
  if (std::max({a, b, c, d}) > 1.05 * std::min({a, b, c, d})) return nearest;
  const double tu = u - u0, tv = v - v0;
  return (1 - tv) * ((1 - tu) * a + tu * b) + tv * ((1 - tu) * c + tu * d);
}

namespace {

// Counts of |z| = |dz| / sigma for one set of points.
struct SigmaCounts {
  int with_sigma = 0, within[3] = {0, 0, 0}, beyond_5 = 0, inside_5 = 0;
  double inside_5_squares = 0;
  void Add(double error, double sigma) {
    if (!(std::isfinite(sigma) && sigma > 0)) return;
    ++with_sigma;
    const double z = std::abs(error) / sigma;
    for (int k = 0; k < 3; ++k) within[k] += z <= k + 1;
    if (z > 5) {
      ++beyond_5;
    } else {
      ++inside_5;
      inside_5_squares += z * z;
    }
  }
  template <typename Out>
  void Fill(Out* out) const {
    if (with_sigma == 0) return;
    const double n = with_sigma;
    out->within_1_sigma = within[0] / n;
    out->within_2_sigma = within[1] / n;
    out->within_3_sigma = within[2] / n;
    out->beyond_5_sigma = beyond_5 / n;
    out->z_rms = inside_5 > 0 ? std::sqrt(inside_5_squares / inside_5) : NAN;
  }
};

}  // namespace

std::vector<DepthError> TruthDepthErrors(const std::vector<TriangulatedPoint>& points,
                                         const Eigen::Isometry3d& T_truth_points,
                                         const PinholeCamera& camera, const cv::Mat& truth_depth,
                                         double baseline_scale, int* outside) {
  CV_Assert(truth_depth.type() == CV_32FC1);
  std::vector<DepthError> errors;
  errors.reserve(points.size());
  for (size_t index = 0; index < points.size(); ++index) {
    const TriangulatedPoint& point = points[index];
    const Eigen::Vector3d in_points(point.x, point.y, point.z);
    const Eigen::Vector3d p = baseline_scale * (T_truth_points * in_points);
    const double truth = p.z() > 0
                             ? SampleTruthDepth(truth_depth, camera.fx * p.x() / p.z() + camera.cx,
                                                camera.fy * p.y() / p.z() + camera.cy)
                             : NAN;
    if (!std::isfinite(truth)) {
      if (outside != nullptr) ++*outside;
      continue;
    }
    // range_sigma lies along the ray; its z in the truth camera (whose centre is near the
    // ray's origin) is range_sigma z / |p|.
    const double along = p.z() / p.norm();
    errors.push_back({truth, p.z() - truth, baseline_scale * point.range_sigma * along,
                      baseline_scale * point.range_sigma_matching * along, index});
  }
  return errors;
}

DepthComparison SummariseDepthErrors(const std::vector<DepthError>& errors,
                                     double min_truth_depth_m, double max_truth_depth_m) {
  DepthComparison comparison;
  std::vector<double> relative;
  double sum = 0, sum_squares = 0;
  SigmaCounts all;
  struct Accumulator {
    int count = 0;
    double sum = 0, sum_squares = 0;
    std::vector<double> sigmas;
  };
  std::vector<Accumulator> bins;
  const std::vector<double>& edges = DepthBandEdges();
  struct BandAccumulator {
    std::vector<double> relative;  // signed dz / z
    double squares_m = 0;
    SigmaCounts sigma;
  };
  std::vector<BandAccumulator> bands(edges.size() - 1);
  for (const DepthError& e : errors) {
    const double truth = e.truth_m, error = e.error_m, sigma = e.sigma_m;
    if (truth < min_truth_depth_m || truth > max_truth_depth_m) continue;
    ++comparison.compared;
    relative.push_back(std::abs(error) / truth);
    sum += error;
    sum_squares += error * error;
    all.Add(error, sigma);
    const size_t bin = static_cast<size_t>(std::max(0.0, std::floor(std::log2(std::max(truth, 1.0)))));
    if (bins.size() <= bin) bins.resize(bin + 1);
    bins[bin].count++;
    bins[bin].sum += error;
    bins[bin].sum_squares += error * error;
    if (std::isfinite(sigma)) bins[bin].sigmas.push_back(sigma);
    const auto upper = std::upper_bound(edges.begin(), edges.end(), truth);
    if (upper != edges.begin() && upper != edges.end()) {
      BandAccumulator& band = bands[static_cast<size_t>(upper - edges.begin()) - 1];
      band.relative.push_back(error / truth);
      band.squares_m += error * error;
      band.sigma.Add(error, sigma);
    }
  }
  for (size_t i = 0; i < bands.size(); ++i) {
    DepthComparison::Band band;
    band.min_depth_m = edges[i];
    band.max_depth_m = edges[i + 1];
    std::vector<double>& values = bands[i].relative;
    band.count = static_cast<int>(values.size());
    if (!values.empty()) {
      double squares = 0;
      std::vector<double> magnitudes;
      for (double value : values) {
        squares += value * value;
        magnitudes.push_back(std::abs(value));
      }
      band.median_abs_relative = Median(magnitudes);
      band.median_relative = Median(values);
      band.rms_relative = std::sqrt(squares / values.size());
      band.rms_m = std::sqrt(bands[i].squares_m / values.size());
      bands[i].sigma.Fill(&band);
    }
    comparison.bands.push_back(band);
  }
  if (comparison.compared == 0) return comparison;
  comparison.within_5_percent =
      std::count_if(relative.begin(), relative.end(), [](double r) { return r <= 0.05; }) /
      static_cast<double>(relative.size());
  comparison.median_abs_relative = Median(relative);
  comparison.bias_m = sum / comparison.compared;
  comparison.rms_m = std::sqrt(sum_squares / comparison.compared);
  all.Fill(&comparison);
  for (size_t i = 0; i < bins.size(); ++i) {
    if (bins[i].count == 0) continue;
    DepthComparison::Bin bin;
    bin.min_depth_m = std::pow(2.0, static_cast<double>(i));
    bin.max_depth_m = 2 * bin.min_depth_m;
    bin.count = bins[i].count;
    bin.bias_m = bins[i].sum / bin.count;
    bin.rms_m = std::sqrt(bins[i].sum_squares / bin.count);
    if (!bins[i].sigmas.empty()) bin.median_predicted_sigma_m = Median(bins[i].sigmas);
    comparison.bins.push_back(bin);
  }
  return comparison;
}

DepthComparison CompareToTruthDepth(const std::vector<TriangulatedPoint>& points,
                                    const Eigen::Isometry3d& T_truth_points,
                                    const PinholeCamera& camera, const cv::Mat& truth_depth,
                                    double min_truth_depth_m, double max_truth_depth_m,
                                    double baseline_scale) {
  int outside = 0;
  DepthComparison comparison = SummariseDepthErrors(
      TruthDepthErrors(points, T_truth_points, camera, truth_depth, baseline_scale, &outside),
      min_truth_depth_m, max_truth_depth_m);
  comparison.outside = outside;
  return comparison;
}

namespace {

// Where the truth puts `match`'s image-0 pixel in image 1 (`u1`, `v1`), and its true depth;
// false where the depth is undefined or the point lies behind camera 1.
bool TrueCorrespondence(const Match& match, const PinholeCamera& camera, const cv::Mat& depth0,
                        const Eigen::Isometry3d& T_cam1_cam0, double* depth, double* u1, double* v1) {
  *depth = SampleTruthDepth(depth0, match.position0.x, match.position0.y);
  if (!(*depth > 0)) return false;
  const Eigen::Vector3d in0(*depth * (match.position0.x - camera.cx) / camera.fx,
                            *depth * (match.position0.y - camera.cy) / camera.fy, *depth);
  const Eigen::Vector3d in1 = T_cam1_cam0 * in0;
  if (!(in1.z() > 0)) return false;
  *u1 = camera.fx * in1.x() / in1.z() + camera.cx;
  *v1 = camera.fy * in1.y() / in1.z() + camera.cy;
  return true;
}

}  // namespace

std::vector<Match> WithExactCorrespondences(const std::vector<Match>& matches, const PinholeCamera& camera,
                                            const cv::Mat& depth0, const Eigen::Isometry3d& T_cam0_cam1,
                                            double min_depth_m, double max_depth_m) {
  std::vector<Match> exact = matches;
  const Eigen::Isometry3d T_cam1_cam0 = T_cam0_cam1.inverse();
  for (Match& match : exact) {
    double depth, u1, v1;
    if (!TrueCorrespondence(match, camera, depth0, T_cam1_cam0, &depth, &u1, &v1)) continue;
    if (depth >= min_depth_m && depth < max_depth_m)
      match.position1 = cv::Point2f(static_cast<float>(u1), static_cast<float>(v1));
  }
  return exact;
}

CorrespondenceErrors MeasureCorrespondences(const std::vector<Match>& matches, const PinholeCamera& camera,
                                            const cv::Mat& depth0, const Eigen::Isometry3d& T_cam0_cam1,
                                            double min_depth_m) {
  std::vector<double> horizontal, vertical;
  std::vector<Eigen::Vector4d> rows;
  const Eigen::Isometry3d T_cam1_cam0 = T_cam0_cam1.inverse();
  for (const Match& match : matches) {
    double depth, u1, v1;
    if (!TrueCorrespondence(match, camera, depth0, T_cam1_cam0, &depth, &u1, &v1)) continue;
    if (!(depth >= min_depth_m)) continue;
    horizontal.push_back(match.position1.x - u1);
    vertical.push_back(match.position1.y - v1);
    const double x = u1 - camera.cx, y = v1 - camera.cy, f = camera.fy;
    rows.emplace_back(f + y * y / f, x, x * y / f, y);
  }
  CorrespondenceErrors errors;
  errors.count = static_cast<int>(vertical.size());
  if (errors.count < 10) return errors;
  auto mad = [](std::vector<double> values) {
    const double centre = Median(values);
    for (double& v : values) v = std::abs(v - centre);
    return Median(values);
  };
  errors.mad_horizontal_px = mad(horizontal);
  errors.mad_vertical_px = mad(vertical);
  Eigen::MatrixXd A(errors.count, 4);
  Eigen::VectorXd b(errors.count);
  for (int i = 0; i < errors.count; ++i) {
    A.row(i) = rows[i].transpose();
    b(i) = vertical[i];
  }
  const Eigen::Matrix4d normal = A.transpose() * A;
  const Eigen::Vector4d solution = normal.ldlt().solve(A.transpose() * b);
  const double residual_variance = (A * solution - b).squaredNorm() / std::max(1, errors.count - 4);
  errors.yaw_term_deg = solution(2) * 180 / M_PI;
  errors.pitch_term_deg = solution(0) * 180 / M_PI;
  errors.yaw_term_std_deg = std::sqrt(residual_variance * normal.inverse()(2, 2)) * 180 / M_PI;
  return errors;
}


}  // namespace wide_baseline_stereo
