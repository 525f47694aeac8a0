// RefineMotion: the motion stage's order (high-pass, features, matching, the bundle, re-matching
// around the refined motion, the dense refinement), and the error measures of a motion.
#include "wide_baseline_stereo/stereo/motion/motion_refinement.h"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace wide_baseline_stereo {
namespace {

double SecondsSince(const std::chrono::steady_clock::time_point& start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

MotionResult RefineMotion(const cv::Mat& gray0, const cv::Mat& gray1, const PinholeCamera& camera,
                          const Eigen::Isometry3d& prior_T_cam0_cam1, const MotionOptions& options) {
  MotionResult failed;
  std::string problem = options.Check();
  if (problem.empty()) problem = camera.Check();
  if (problem.empty() && (gray0.type() != CV_8UC1 || gray1.type() != CV_8UC1)) {
    problem = "images must be 8-bit single channel";
  }
  if (problem.empty() && (gray0.size() != gray1.size() ||
                          gray0.size() != cv::Size(camera.width, camera.height))) {
    problem = "the two images and the camera must have the same size";
  }
  if (problem.empty() && !(prior_T_cam0_cam1.matrix().allFinite())) problem = "the prior is not finite";
  if (!problem.empty()) {
    failed.diagnostics.failure = problem;
    return failed;
  }
  auto start = std::chrono::steady_clock::now();
  const cv::Mat image0 = HighPass(gray0, options.high_pass);
  const cv::Mat image1 = HighPass(gray1, options.high_pass);
  const double seconds_high_pass = SecondsSince(start);
  start = std::chrono::steady_clock::now();
  const std::vector<Feature> features = DetectForstner(image0, options.forstner);
  const double seconds_features = SecondsSince(start);
  start = std::chrono::steady_clock::now();
  MatchingStats stats;
  // The pyramids and image 1's affine target serve every round, and the dense refinement.
  const MatchingImages matching_images = PrepareMatching(image0, image1, options.matching);
  const std::vector<Match> matches =
      MatchFeatures(matching_images, features, camera, prior_T_cam0_cam1, options.matching, &stats);
  double seconds_matching = SecondsSince(start);
  MotionResult result;
  if (features.empty()) {
    result.diagnostics.failure = "no features (textureless image?)";
  } else {
    result = RefineFromMatches(matches, camera, prior_T_cam0_cam1, options);
  }
  // Matched again around the refined motion: the first search was predicted by odometry.
  start = std::chrono::steady_clock::now();
  for (int iteration = 0; result.ok && iteration < options.rematch_iterations; ++iteration) {
    MatchingStats again_stats;
    const std::vector<Match> again = MatchFeatures(
        matching_images, features, camera, result.T_cam0_cam1, options.matching, &again_stats);
    const Eigen::Isometry3d start_from = result.T_cam0_cam1;
    MotionResult next = RefineFromMatches(again, camera, prior_T_cam0_cam1, options, &start_from);
    if (!next.ok) break;  // the first solution stands
    const double change = RotationErrorDeg(next.T_cam0_cam1, result.T_cam0_cam1);
    next.diagnostics.iterations += result.diagnostics.iterations;
    result = next;
    stats = again_stats;
    if (change < options.dense_refinement.stop_rotation_change_deg) break;
  }
  seconds_matching += SecondsSince(start);  // the re-matching, with its bundles
  if (result.ok && options.dense_refinement.enabled) {
    result = RefineMotionDense(gray0, gray1, image0, image1, camera, prior_T_cam0_cam1, result,
                               options, matching_images.target1);
  }
  result.diagnostics.matching = stats;
  result.diagnostics.seconds_high_pass = seconds_high_pass;
  result.diagnostics.seconds_features = seconds_features;
  result.diagnostics.seconds_matching = seconds_matching;
  return result;
}

double RotationErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.rotation().transpose() * b.rotation()).angle() * 180.0 / M_PI;
}

Eigen::Vector3d RotationErrorAxesDeg(const Eigen::Isometry3d& estimate, const Eigen::Isometry3d& truth,
                                     const Eigen::Matrix3d& frame_from_cam0) {
  // The extra rotation of camera 1 in camera 0's frame, as a rotation vector on the frame's axes.
  const Eigen::AngleAxisd error(estimate.rotation() * truth.rotation().transpose());
  return frame_from_cam0 * (error.angle() * error.axis()) * 180.0 / M_PI;
}

double DirectionErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const double cosine = a.translation().normalized().dot(b.translation().normalized());
  return std::acos(std::clamp(cosine, -1.0, 1.0)) * 180.0 / M_PI;
}

double MeanEpipolarErrorPx(const std::vector<cv::Point2f>& x0, const std::vector<cv::Point2f>& x1,
                           const PinholeCamera& camera, const Eigen::Isometry3d& T_cam0_cam1) {
  const Eigen::Isometry3d cam1_from_cam0 = T_cam0_cam1.inverse();
  const Eigen::Vector3d t = cam1_from_cam0.translation();
  Eigen::Matrix3d t_cross;
  t_cross << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  const Eigen::Matrix3d K_inverse = camera.K().inverse();
  // F = K^-T [t]x R K^-1 maps a pixel of image 0 to its epipolar line in image 1.
  const Eigen::Matrix3d F = K_inverse.transpose() * t_cross * cam1_from_cam0.rotation() * K_inverse;
  double sum = 0.0;
  for (size_t i = 0; i < x0.size(); ++i) {
    const Eigen::Vector3d line = F * Eigen::Vector3d(x0[i].x, x0[i].y, 1.0);
    sum += std::abs(line.dot(Eigen::Vector3d(x1[i].x, x1[i].y, 1.0))) / line.head<2>().norm();
  }
  return x0.empty() ? 0.0 : sum / x0.size();
}

}  // namespace wide_baseline_stereo
