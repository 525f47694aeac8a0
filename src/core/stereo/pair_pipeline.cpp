#include "wide_baseline_stereo/stereo/pair_pipeline.h"
#include "wide_baseline_stereo/statistics.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>

namespace wide_baseline_stereo {
namespace {

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

bool AnyNonZero(const std::vector<double>& values) {
  return std::any_of(values.begin(), values.end(), [](double v) { return v != 0.0; });
}

}  // namespace

std::vector<YamlSection> PairPipelineOptions::Sections() {
  std::vector<YamlSection> sections = motion.Sections();
  std::vector<OptionField> dense_fields;
  for (const OptionField& field : dense.Fields()) {
    // The searched range follows from range.* and the refined baseline, never from a count.
    if (field.name != "min_disparity" && field.name != "num_disparities") dense_fields.push_back(field);
  }
  sections.push_back({"rectify", rectify.Fields()});
  sections.push_back({"dense", dense_fields});
  sections.push_back({"triangulation", triangulation.Fields()});
  sections.push_back({"range",
                      {{"min_depth_m", &min_depth_m},
                       {"max_depth_m", &max_depth_m},
                       {"max_disparity_fraction", &max_disparity_fraction},
                       {"from_sparse_matches", &from_sparse_matches},
                       {"sparse_percentile", &sparse_percentile},
                       {"sparse_margin", &sparse_margin},
                       {"sparse_min_matches", &sparse_min_matches}}});
  return sections;
}

std::vector<OptionField> PairPipelineOptions::Fields() { return FlattenSections(Sections()); }

std::string PairPipelineOptions::Check() const {
  for (const auto& [name, problem] :
       {std::make_pair("motion", motion.Check()), std::make_pair("rectify", rectify.Check()),
        std::make_pair("dense", dense.Check()),
        std::make_pair("triangulation", triangulation.Check())}) {
    if (!problem.empty()) return std::string(name) + ": " + problem;
  }
  if (!(min_depth_m > 0 && max_depth_m > min_depth_m)) {
    return "range: min_depth_m and max_depth_m must satisfy 0 < min_depth_m < max_depth_m";
  }
  if (!(max_disparity_fraction > 0 && max_disparity_fraction <= 1)) {
    return "range: max_disparity_fraction must be in (0, 1]";
  }
  if (!(sparse_percentile >= 0 && sparse_percentile < 0.5))
    return "range: sparse_percentile must be in [0, 0.5)";
  if (!(sparse_margin >= 0)) return "range: sparse_margin must be >= 0";
  if (sparse_min_matches < 2) return "range: sparse_min_matches must be >= 2";
  return "";
}

int HalveToFit(cv::Mat* gray, PinholeCamera* camera, double max_pixels) {
  int halvings = 0;
  while (static_cast<double>(gray->cols) * gray->rows > max_pixels && gray->cols > 1 && gray->rows > 1) {
    cv::Mat half;
    cv::pyrDown(*gray, half);
    *gray = half;
    ++halvings;
  }
  const double scale = std::ldexp(1.0, -halvings);
  camera->fx *= scale;
  camera->fy *= scale;
  camera->cx *= scale;
  camera->cy *= scale;
  camera->width = gray->cols;
  camera->height = gray->rows;
  return halvings;
}

Eigen::Isometry3d CloudFrameInOdom(const Eigen::Isometry3d& T_odom_cam0, const Rectification& rectification) {
  return T_odom_cam0 * rectification.T_cam0_left_rectified;
}

PairUncertainty PairUncertaintyOf(const Rectification& rectification,
                                  const Eigen::Isometry3d& T_cam0_cam1,
                                  const Eigen::Matrix<double, 5, 5>& motion_covariance,
                                  double baseline_std_m, double baseline_std_fraction) {
  PairUncertainty uncertainty;
  uncertainty.has_motion_term = motion_covariance.allFinite();
  if (uncertainty.has_motion_term) {
    uncertainty.motion_covariance =
        RectifiedMotionCovariance(rectification, T_cam0_cam1, motion_covariance);
  }
  uncertainty.baseline_std_m = std::isfinite(baseline_std_m) && baseline_std_m > 0
                                   ? baseline_std_m
                                   : baseline_std_fraction * rectification.baseline_m;
  return uncertainty;
}

DisparityRange SearchedDisparities(const Rectification& rectification, int image_width,
                                   const std::vector<Match>& matches,
                                   const PairPipelineOptions& options) {
  DisparityRange range;
  // d = f B / Z over the depth range, within a fraction of the width.
  const double fB = rectification.K_rectified(0, 0) * rectification.baseline_m;
  range.min = std::max(0, static_cast<int>(std::floor(fB / options.max_depth_m)));
  const int widest = static_cast<int>(image_width * options.max_disparity_fraction);
  range.max = std::min(widest, static_cast<int>(std::ceil(fB / options.min_depth_m)));
  // The matchers search at most 2048 disparities: keep the far end (the terrain this package is
  // for) and give up the nearest, so that what is published (DisparityImage.max_disparity) is
  // what was searched.
  range.max = std::min(range.max, range.min + kMaxSearchedDisparities - 1);
  if (range.max <= range.min + 1) {
    range.problem = "the depth range " + std::to_string(options.min_depth_m) + ".." +
                    std::to_string(options.max_depth_m) + " m gives no disparity to search at a " +
                    std::to_string(rectification.baseline_m) + " m baseline";
    return range;
  }
  if (!options.from_sparse_matches || static_cast<int>(matches.size()) < options.sparse_min_matches)
    return range;
  // The matches' disparities in the rectified frame (the left view is frame 1 when swapped).
  std::vector<double> disparities;
  disparities.reserve(matches.size());
  for (const Match& m : matches) {
    const cv::Point2f& left = rectification.swapped ? m.position1 : m.position0;
    const cv::Point2f& right = rectification.swapped ? m.position0 : m.position1;
    const Eigen::Vector3d l = rectification.homography[0] * Eigen::Vector3d(left.x, left.y, 1);
    const Eigen::Vector3d r = rectification.homography[1] * Eigen::Vector3d(right.x, right.y, 1);
    const double d = l.x() / l.z() - r.x() / r.z();
    if (std::isfinite(d)) disparities.push_back(d);
  }
  if (static_cast<int>(disparities.size()) < options.sparse_min_matches) return range;
  std::sort(disparities.begin(), disparities.end());
  const size_t n = disparities.size();
  const double low = disparities[static_cast<size_t>(options.sparse_percentile * (n - 1))];
  const double high = disparities[static_cast<size_t>((1 - options.sparse_percentile) * (n - 1))];
  const double widen = options.sparse_margin * (high - low) + 2;
  const int narrowed_min = std::max(range.min, static_cast<int>(std::floor(low - widen)));
  const int narrowed_max = std::min(range.max, static_cast<int>(std::ceil(high + widen)));
  if (narrowed_max > narrowed_min + 1) {
    range.min = narrowed_min;
    range.max = narrowed_max;
    range.from_matches = true;
  }
  return range;
}

PairResult ProcessPair(const cv::Mat& gray0, const cv::Mat& gray1, const PinholeCamera& camera,
                       const std::vector<double>& distortion,
                       const Eigen::Isometry3d& prior_T_cam0_cam1,
                       const PairPipelineOptions& options, PairStages stages,
                       double baseline_std_m) {
  PairResult result;
  auto fail = [&result](const std::string& stage, const std::string& why) {
    result.failed_stage = stage;
    result.failure = why;
    return result;
  };
  std::string problem = options.Check();
  if (problem.empty()) problem = camera.Check();
  if (problem.empty() && (gray0.type() != CV_8UC1 || gray1.type() != CV_8UC1)) {
    problem = "both frames must be 8-bit single-channel";
  }
  if (problem.empty() && (gray0.cols != camera.width || gray0.rows != camera.height ||
                          gray1.size() != gray0.size())) {
    problem = "frames of " + std::to_string(gray0.cols) + "x" + std::to_string(gray0.rows) + " and " +
              std::to_string(gray1.cols) + "x" + std::to_string(gray1.rows) + " for a camera of " +
              std::to_string(camera.width) + "x" + std::to_string(camera.height);
  }
  if (problem.empty() && !prior_T_cam0_cam1.matrix().allFinite()) problem = "the prior is not finite";
  if (problem.empty() && !(prior_T_cam0_cam1.translation().norm() > 1e-6)) {
    problem = "zero baseline in the prior: the pair has no stereo";
  }
  if (!problem.empty()) return fail("input", problem);

  // Motion refinement works on undistorted pixels; rectification undoes distortion itself.
  auto start = std::chrono::steady_clock::now();
  cv::Mat undistorted0 = gray0, undistorted1 = gray1;
  if (AnyNonZero(distortion)) {
    cv::Mat K;
    cv::eigen2cv(camera.K(), K);
    // Into new images: cv::undistort refuses to write over its input.
    undistorted0 = cv::Mat();
    undistorted1 = cv::Mat();
    cv::undistort(gray0, undistorted0, K, distortion);
    cv::undistort(gray1, undistorted1, K, distortion);
  }
  const MotionResult motion = RefineMotion(undistorted0, undistorted1, camera, prior_T_cam0_cam1, options.motion);
  const double seconds_motion = SecondsSince(start);
  result = ProcessPairWithMotion(gray0, gray1, camera, distortion, motion, options, stages, baseline_std_m);
  result.seconds_motion = seconds_motion;
  return result;
}

PairResult ProcessPairWithMotion(const cv::Mat& gray0, const cv::Mat& gray1, const PinholeCamera& camera,
                                 const std::vector<double>& distortion, const MotionResult& motion,
                                 const PairPipelineOptions& options, PairStages stages, double baseline_std_m) {
  PairResult result;
  auto fail = [&result](const std::string& stage, const std::string& why) {
    result.failed_stage = stage;
    result.failure = why;
    return result;
  };
  result.motion = motion;
  if (!result.motion.ok) return fail("motion", result.motion.diagnostics.failure);
  if (!result.motion.covariance.allFinite() && stages != PairStages::kMotionOnly) {
    const std::string why = "the motion's covariance is unknown (" +
                            std::string(result.motion.diagnostics.converged ? "not computable"
                                                                            : "the bundle did not converge") +
                            ")";
    if (options.triangulation.unknown_motion_covariance == "refuse") {
      return fail("motion", why + " and triangulation.unknown_motion_covariance is refuse");
    }
    result.uncertainty_note = why + ": range_std holds the matching and baseline terms only";
  }
  if (stages == PairStages::kMotionOnly) {
    result.ok = true;
    return result;
  }

  auto start = std::chrono::steady_clock::now();
  result.rectification = Rectify(camera, distortion, result.motion.T_cam0_cam1, options.rectify);
  if (!result.rectification.ok) return fail("rectification", result.rectification.refusal);
  result.uncertainty =
      PairUncertaintyOf(result.rectification, result.motion.T_cam0_cam1, result.motion.covariance,
                        baseline_std_m, options.triangulation.baseline_std_fraction);
  const int left = result.rectification.swapped ? 1 : 0;
  result.left_rect = RemapView(result.rectification, 0, left == 0 ? gray0 : gray1);
  result.right_rect = RemapView(result.rectification, 1, left == 0 ? gray1 : gray0);
  result.seconds_rectify = SecondsSince(start);
  if (stages == PairStages::kRectify) {
    result.ok = true;
    return result;
  }

  const DisparityRange range =
      SearchedDisparities(result.rectification, camera.width, result.motion.matches, options);
  if (!range.problem.empty()) return fail("disparity", range.problem);
  result.min_disparity = range.min;
  result.max_disparity = range.max;
  result.disparity_range_from_matches = range.from_matches;
  DenseMatchOptions dense = options.dense;
  dense.min_disparity = result.min_disparity;
  dense.num_disparities = result.max_disparity - result.min_disparity + 1;  // at most 2048
  start = std::chrono::steady_clock::now();
  result.disparity = ComputeDisparity(result.left_rect, result.right_rect, dense);
  result.seconds_disparity = SecondsSince(start);
  if (!result.disparity.error.empty()) return fail("disparity", result.disparity.error);
  if (stages == PairStages::kDisparity) {
    result.ok = true;
    return result;
  }

  start = std::chrono::steady_clock::now();
  result.points = Triangulate(result.disparity.disparity, result.disparity.sigma, result.left_rect,
                              result.rectification.K_rectified, result.rectification.baseline_m,
                              options.triangulation, result.uncertainty);
  result.seconds_triangulate = SecondsSince(start);
  result.ok = true;
  return result;
}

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
  for (const TriangulatedPoint& point : points) {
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
                      baseline_scale * point.range_sigma_matching * along});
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

cv::Mat ColourDisparity(const cv::Mat& disparity, double max_disparity) {
  CV_Assert(disparity.type() == CV_32FC1);
  cv::Mat scaled, colour;
  disparity.convertTo(scaled, CV_8U, 255.0 / std::max(1.0, max_disparity));
  cv::applyColorMap(scaled, colour, cv::COLORMAP_TURBO);
  colour.setTo(cv::Scalar(0, 0, 0), ~(disparity == disparity));
  return colour;
}

}  // namespace wide_baseline_stereo
