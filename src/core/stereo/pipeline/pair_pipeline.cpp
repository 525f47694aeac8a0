#include "wide_baseline_stereo/stereo/pipeline/pair_pipeline.h"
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
  const bool matched = result.disparity.error.empty();
  if (matched && dense.view_border_margin_px > 0) {
    const cv::Size source(camera.width, camera.height);
    DropNearViewBorder(RectifiedViewCoverage(result.rectification, 0, source),
                       RectifiedViewCoverage(result.rectification, 1, source), dense.view_border_margin_px,
                       &result.disparity);
  }
  // Part of the disparity stage, so that a published DisparityImage has it too. The test needs
  // the rectified columns to run down the camera's own (a sideways-looking mast camera's pairs; a
  // forward baseline turns them 90 deg).
  const Eigen::Vector3d camera_down = result.rectification.rectified_from_camera[0] * Eigen::Vector3d::UnitY();
  if (matched && options.triangulation.terrain_order_ratio > 0 && camera_down.y() >= std::cos(30.0 * M_PI / 180.0)) {
    result.terrain_order_dropped = DropFartherThanTerrainAbove(
        options.triangulation.terrain_order_ratio, &result.disparity.disparity, &result.disparity.sigma);
    result.disparity.valid -= result.terrain_order_dropped;
  }
  if (matched && options.triangulation.max_disparity_std_fraction > 0 && result.disparity.sigma.type() == CV_32FC1) {
    result.uncertain_dropped =
        DropUncertainDisparities(options.triangulation.max_disparity_std_fraction, result.rectification.K_rectified,
                                 result.uncertainty, &result.disparity.disparity, &result.disparity.sigma);
    result.disparity.valid -= result.uncertain_dropped;
  }
  result.seconds_disparity = SecondsSince(start);
  if (!matched) return fail("disparity", result.disparity.error);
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

PairAccuracy AchievedAccuracy(const PairResult& result) {
  PairAccuracy accuracy;
  accuracy.yaw_std_deg = std::sqrt(result.uncertainty.motion_covariance(1, 1)) * 180.0 / M_PI;
  const cv::Mat& sigma = result.disparity.sigma;
  if (sigma.type() != CV_32F) return accuracy;
  std::vector<float> values;
  for (int row = 0; row < sigma.rows; row += 4) {
    const float* line = sigma.ptr<float>(row);
    for (int column = 0; column < sigma.cols; column += 4)
      if (std::isfinite(line[column])) values.push_back(line[column]);
  }
  if (values.empty()) return accuracy;
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  accuracy.disparity_std_px = values[values.size() / 2];
  return accuracy;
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
