// RANSAC on the essential matrix and the Levenberg-Marquardt refinement, and the pipeline.
#include "wide_baseline_stereo/stereo/motion_cost.h"
#include "wide_baseline_stereo/stereo/motion_refinement.h"

#include <ceres/ceres.h>
#include <ceres/covariance.h>
#include <ceres/sphere_manifold.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <chrono>
#include <cmath>
#include <limits>
#include <memory>

namespace wide_baseline_stereo {
namespace {

double SecondsSince(const std::chrono::steady_clock::time_point& start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

Eigen::Vector2d Normalized(const PinholeCamera& camera, const cv::Point2f& x) {
  return Eigen::Vector2d((x.x - camera.cx) / camera.fx, (x.y - camera.cy) / camera.fy);
}

// Inverse depth of a correspondence under cam1_from_cam0 = [R | b]: least squares on
// rho in  x1 ~ R x0 + rho b  (linear in rho after cross-multiplying with x1), not below
// `lowest`: a start clamped at zero would hold distant points against a wrong rotation.
double TriangulateInverseDepth(const Eigen::Matrix3d& R, const Eigen::Vector3d& b,
                               const Eigen::Vector2d& x0, const Eigen::Vector2d& x1, double lowest) {
  const Eigen::Vector3d r = R * Eigen::Vector3d(x0.x(), x0.y(), 1.0);
  // (r + rho b) x (x1, 1) = 0: two independent rows.
  const double a1 = b.x() - x1.x() * b.z(), c1 = r.x() - x1.x() * r.z();
  const double a2 = b.y() - x1.y() * b.z(), c2 = r.y() - x1.y() * r.z();
  const double denominator = a1 * a1 + a2 * a2;
  if (denominator < 1e-18) return 0.0;
  return std::max(lowest, -(a1 * c1 + a2 * c2) / denominator);
}

}  // namespace

Eigen::Matrix3d PinholeCamera::K() const {
  Eigen::Matrix3d K;
  K << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return K;
}

std::string PinholeCamera::Check() const {
  if (!(fx > 0 && fy > 0)) return "focal lengths must be > 0 px";
  if (width <= 0 || height <= 0) return "image size must be positive";
  return "";
}

std::vector<OptionField> RansacOptions::Fields() {
  return {{"enabled", &enabled}, {"threshold_px", &threshold_px}, {"confidence", &confidence}};
}
std::string RansacOptions::Check() const {
  if (!(threshold_px > 0)) return "threshold_px must be > 0";
  if (!(confidence > 0 && confidence < 1)) return "confidence must be in (0, 1)";
  return "";
}

std::vector<OptionField> BundleOptions::Fields() {
  return {{"loss", &loss},
          {"loss_scale_px", &loss_scale_px},
          {"max_iterations", &max_iterations},
          {"inlier_threshold_px", &inlier_threshold_px},
          {"prior_rotation_sigma_deg", &prior_rotation_sigma_deg},
          {"prior_direction_sigma_deg", &prior_direction_sigma_deg},
          {"match_sigma_px", &match_sigma_px},
          {"covariance_scale", &covariance_scale},
          {"weight_by_position_std", &weight_by_position_std},
          {"min_position_std_px", &min_position_std_px},
          {"max_negative_disparity_px", &max_negative_disparity_px},
          {"require_convergence", &require_convergence}};
}
std::string BundleOptions::Check() const {
  if (loss != "cauchy" && loss != "huber" && loss != "none") {
    return "loss must be cauchy, huber or none, not '" + loss + "'";
  }
  if (!(loss_scale_px > 0)) return "loss_scale_px must be > 0";
  if (max_iterations < 1) return "max_iterations must be >= 1";
  if (!(inlier_threshold_px > 0)) return "inlier_threshold_px must be > 0";
  if (!(prior_rotation_sigma_deg >= 0 && prior_direction_sigma_deg >= 0)) {
    return "prior sigmas must be >= 0 (0 = off)";
  }
  if (!(match_sigma_px > 0)) return "match_sigma_px must be > 0";
  if (!(covariance_scale > 0)) return "covariance_scale must be > 0";
  if (!(min_position_std_px > 0)) return "min_position_std_px must be > 0";
  if (!(max_negative_disparity_px >= 0)) return "max_negative_disparity_px must be >= 0";
  return "";
}

std::vector<OptionField> DenseRefinementOptions::Fields() {
  return {{"enabled", &enabled},
          {"min_corner_leverage_px", &min_corner_leverage_px},
          {"grid_columns", &grid_columns},
          {"grid_rows", &grid_rows},
          {"max_correspondences", &max_correspondences},
          {"min_strength", &min_strength},
          {"min_roundness", &min_roundness},
          {"seed_pyramid_level", &seed_pyramid_level},
          {"seed_min_depth_m", &seed_min_depth_m},
          {"max_position_std_px", &max_position_std_px},
          {"max_iterations", &max_iterations},
          {"stop_rotation_change_deg", &stop_rotation_change_deg},
          {"covariance_scale", &covariance_scale}};
}
std::string DenseRefinementOptions::Check() const {
  if (!(min_corner_leverage_px >= 0)) return "min_corner_leverage_px must be >= 0 (0 = always)";
  if (grid_columns < 1 || grid_rows < 1) return "grid_columns and grid_rows must be >= 1";
  if (max_correspondences < 12) return "max_correspondences must be >= 12";
  if (!(min_strength >= 0)) return "min_strength must be >= 0";
  if (!(min_roundness >= 0 && min_roundness <= 1)) return "min_roundness must be in [0, 1]";
  if (seed_pyramid_level < 0 || seed_pyramid_level > 3) return "seed_pyramid_level must be in 0..3";
  if (!(seed_min_depth_m > 0)) return "seed_min_depth_m must be > 0";
  if (!(max_position_std_px > 0)) return "max_position_std_px must be > 0";
  if (max_iterations < 1) return "max_iterations must be >= 1";
  if (!(stop_rotation_change_deg > 0)) return "stop_rotation_change_deg must be > 0";
  if (!(covariance_scale > 0)) return "covariance_scale must be > 0";
  return "";
}

std::vector<YamlSection> MotionOptions::Sections() {
  return {{"high_pass", high_pass.Fields()}, {"forstner", forstner.Fields()},
          {"matching", matching.Fields()},   {"ransac", ransac.Fields()},
          {"bundle", bundle.Fields()},       {"dense_refinement", dense_refinement.Fields()},
          {"motion", {{"min_matches", &min_matches}, {"rematch_iterations", &rematch_iterations}}}};
}

std::vector<OptionField> MotionOptions::Fields() {
  std::vector<YamlSection> sections = Sections();
  sections.pop_back();  // min_matches keeps its short name on the command line
  std::vector<OptionField> all = FlattenSections(sections);
  all.push_back({"min_matches", &min_matches});
  all.push_back({"rematch_iterations", &rematch_iterations});
  return all;
}

std::string MotionOptions::Check() const {
  for (const auto& [name, problem] :
       {std::make_pair("high_pass", high_pass.Check()), std::make_pair("forstner", forstner.Check()),
        std::make_pair("matching", matching.Check()), std::make_pair("ransac", ransac.Check()),
        std::make_pair("bundle", bundle.Check()),
        std::make_pair("dense_refinement", dense_refinement.Check())}) {
    if (!problem.empty()) return std::string(name) + "." + problem;
  }
  if (min_matches < 6) return "min_matches must be >= 6";
  if (rematch_iterations < 0) return "rematch_iterations must be >= 0";
  return "";
}

namespace {

// The bundle's parameters of a motion: cam1_from_cam0's angle-axis and its unit translation.
void BundleParameters(const Eigen::Isometry3d& T_cam0_cam1, double* axis_angle, double* unit) {
  const Eigen::Isometry3d cam1_from_cam0 = T_cam0_cam1.inverse();
  const Eigen::AngleAxisd angle_axis(cam1_from_cam0.rotation());
  Eigen::Map<Eigen::Vector3d> rotation_vector(axis_angle), direction_vector(unit);
  rotation_vector = angle_axis.angle() * angle_axis.axis();
  direction_vector = cam1_from_cam0.translation().normalized();
}

}  // namespace

Eigen::Isometry3d PerturbMotion(const Eigen::Isometry3d& T_cam0_cam1,
                                const Eigen::Matrix<double, 5, 1>& delta) {
  Eigen::Vector3d rotation, direction;
  BundleParameters(T_cam0_cam1, rotation.data(), direction.data());
  rotation += delta.head<3>();
  const double length = T_cam0_cam1.translation().norm();
  Eigen::Vector3d moved;
  ceres::SphereManifold<3>().Plus(direction.data(), delta.tail<2>().data(), moved.data());
  Eigen::Isometry3d perturbed = Eigen::Isometry3d::Identity();
  const double angle = rotation.norm();
  perturbed.linear() = angle > 0 ? Eigen::AngleAxisd(angle, rotation / angle).toRotationMatrix()
                                 : Eigen::Matrix3d::Identity();
  perturbed.translation() = length * moved.normalized();
  return perturbed.inverse();
}

MotionResult RefineFromMatches(const std::vector<Match>& input, const PinholeCamera& camera,
                               const Eigen::Isometry3d& prior_T_cam0_cam1,
                               const MotionOptions& options, const Eigen::Isometry3d* start_T_cam0_cam1) {
  MotionResult result;
  MotionDiagnostics& d = result.diagnostics;
  const double baseline = prior_T_cam0_cam1.translation().norm();
  if (!(baseline > 1e-6)) {
    d.failure = "zero baseline in the prior: the motion's scale is unknown";
    return result;
  }
  if (static_cast<int>(input.size()) < options.min_matches) {
    d.failure = "too few matches (" + std::to_string(input.size()) + " < " +
                std::to_string(options.min_matches) + ")";
    return result;
  }

  // RANSAC on the essential matrix removes gross outliers before the iterative step.
  auto start = std::chrono::steady_clock::now();
  std::vector<Match> matches = input;
  if (options.ransac.enabled) {
    std::vector<cv::Point2f> p0, p1;
    for (const Match& m : matches) {
      p0.push_back(m.position0);
      p1.push_back(m.position1);
    }
    cv::Mat K;
    cv::eigen2cv(camera.K(), K);
    cv::Mat mask;
    const cv::Mat E = cv::findEssentialMat(p0, p1, K, cv::RANSAC, options.ransac.confidence,
                                           options.ransac.threshold_px, mask);
    if (E.empty() || mask.empty()) {
      d.failure = "RANSAC found no essential matrix";
      return result;
    }
    std::vector<Match> inliers;
    for (size_t i = 0; i < matches.size(); ++i) {
      if (mask.at<uint8_t>(static_cast<int>(i))) inliers.push_back(matches[i]);
    }
    matches.swap(inliers);
  }
  d.ransac_inliers = static_cast<int>(matches.size());
  d.seconds_ransac = SecondsSince(start);
  if (d.ransac_inliers < options.min_matches) {
    d.failure = "too few RANSAC inliers (" + std::to_string(d.ransac_inliers) + ")";
    return result;
  }

  // Levenberg-Marquardt from the start (the prior unless given): cam1_from_cam0 = [R | B t].
  start = std::chrono::steady_clock::now();
  double prior_axis_angle[3], prior_direction[3], rotation[3], direction[3];
  BundleParameters(prior_T_cam0_cam1, prior_axis_angle, prior_direction);
  BundleParameters(start_T_cam0_cam1 ? *start_T_cam0_cam1 : prior_T_cam0_cam1, rotation, direction);
  // rho = d / (f B): the lowest inverse depth the bound allows.
  const double lowest_inverse_depth =
      -options.bundle.max_negative_disparity_px / (std::max(camera.fx, camera.fy) * baseline);
  // (match_sigma / position std)^2, or 1 where matches are not weighted.
  auto weight_of = [&options](const Match& match) {
    if (!options.bundle.weight_by_position_std || !(match.position_std > 0)) return 1.0;
    const double ratio =
        options.bundle.match_sigma_px / std::max<double>(match.position_std, options.bundle.min_position_std_px);
    return ratio * ratio;
  };

  for (int pass = 0; pass < 3; ++pass) {
    // Pass 0 on the RANSAC inliers; pass 1 on those within inlier_threshold_px; pass 2 on those
    // within 6 x the median residual, which removes false matches that lie near their
    // epipolar line (a free depth absorbs the along-line part of their error).
    ceres::Problem problem;
    std::vector<double> inverse_depths(matches.size());
    double column_major[9];
    ceres::AngleAxisToRotationMatrix(rotation, column_major);
    const Eigen::Matrix3d R = Eigen::Map<Eigen::Matrix3d>(column_major);
    const Eigen::Vector3d b = baseline * Eigen::Map<Eigen::Vector3d>(direction);
    for (size_t i = 0; i < matches.size(); ++i) {
      const Eigen::Vector2d x0 = Normalized(camera, matches[i].position0);
      const Eigen::Vector2d x1 = Normalized(camera, matches[i].position1);
      inverse_depths[i] = TriangulateInverseDepth(R, b, x0, x1, lowest_inverse_depth);
      ceres::LossFunction* loss = nullptr;
      if (options.bundle.loss == "cauchy") loss = new ceres::CauchyLoss(options.bundle.loss_scale_px);
      if (options.bundle.loss == "huber") loss = new ceres::HuberLoss(options.bundle.loss_scale_px);
      if (weight_of(matches[i]) != 1.0) {
        loss = new ceres::ScaledLoss(loss, weight_of(matches[i]), ceres::TAKE_OWNERSHIP);
      }
      problem.AddResidualBlock(
          ReprojectionCost::Create(x0, Eigen::Vector2d(matches[i].position1.x, matches[i].position1.y),
                                   camera.fx, camera.fy, camera.cx, camera.cy, baseline),
          loss, rotation, direction, &inverse_depths[i]);
      problem.SetParameterLowerBound(&inverse_depths[i], 0, lowest_inverse_depth);
    }
    problem.SetManifold(direction, new ceres::SphereManifold<3>());
    // Prior residual (value - prior) / sigma, in units of the match noise.
    const double degree = M_PI / 180.0;
    if (options.bundle.prior_rotation_sigma_deg > 0) {
      problem.AddResidualBlock(
          PriorCost<3>::Create(prior_axis_angle, options.bundle.match_sigma_px /
                                                   (options.bundle.prior_rotation_sigma_deg * degree)),
          nullptr, rotation);
    }
    if (options.bundle.prior_direction_sigma_deg > 0) {
      problem.AddResidualBlock(
          PriorCost<3>::Create(prior_direction, options.bundle.match_sigma_px /
                                                    (options.bundle.prior_direction_sigma_deg * degree)),
          nullptr, direction);
    }
    ceres::Solver::Options solver;
    solver.linear_solver_type = ceres::DENSE_SCHUR;
    solver.max_num_iterations = options.bundle.max_iterations;
    // 100x tighter than Ceres' default cost tolerance: over 30 pairs of mars_yard and crater the
    // rotation error was no worse than at 1e-12 (0.0168 against 0.0187 deg, 0.045 against
    // 0.054 deg), the dense bundles took 35 % less time, and one crater pair that did not
    // converge in 50 iterations at 1e-12 converged.
    solver.function_tolerance = 1e-8;
    solver.gradient_tolerance = 1e-10;
    solver.parameter_tolerance = 1e-8;
    // One thread: on two hyperthreads, Ceres' thread pool doubled the time of these small
    // problems (1000 residuals: 0.21 s against 0.11 s over two mars_yard pairs).
    solver.num_threads = 1;
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);
    d.iterations += static_cast<int>(summary.iterations.size());
    d.converged = summary.termination_type == ceres::CONVERGENCE;
    if (!summary.IsSolutionUsable()) {
      d.failure = "Levenberg-Marquardt failed: " + summary.message;
      return result;
    }
    // Inliers by residual.
    std::vector<double> norms(matches.size());
    for (size_t i = 0; i < matches.size(); ++i) {
      const ReprojectionCost cost(Normalized(camera, matches[i].position0),
                                  Eigen::Vector2d(matches[i].position1.x, matches[i].position1.y),
                                  camera.fx, camera.fy, camera.cx, camera.cy, baseline);
      double residual[2];
      cost(rotation, direction, &inverse_depths[i], residual);
      norms[i] = std::hypot(residual[0], residual[1]);
    }
    double threshold = options.bundle.inlier_threshold_px;
    if (pass >= 1) {
      std::vector<double> sorted = norms;
      std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
      threshold = std::min(threshold, std::max(1e-4, 6.0 * sorted[sorted.size() / 2]));
    }
    std::vector<Match> kept;
    double squares = 0.0, weighted_squares = 0.0;
    for (size_t i = 0; i < matches.size(); ++i) {
      if (norms[i] <= threshold) {
        kept.push_back(matches[i]);
        squares += norms[i] * norms[i];
        weighted_squares += weight_of(matches[i]) * norms[i] * norms[i];
      }
    }
    d.bundle_inliers = static_cast<int>(kept.size());
    d.rms_residual_px = kept.empty() ? 0.0 : std::sqrt(squares / kept.size());
    if (d.bundle_inliers < options.min_matches) {
      d.failure = "too few inliers after Levenberg-Marquardt (" + std::to_string(kept.size()) + ")";
      return result;
    }
    if (pass == 2 || (pass >= 1 && kept.size() == matches.size())) {
      // Covariance of rotation (3) and direction (2, tangent space), scaled by the residual
      // variance because the residuals are in px, not whitened.
      ceres::Covariance::Options covariance_options;
      ceres::Covariance covariance(covariance_options);
      const std::vector<std::pair<const double*, const double*>> blocks = {
          {rotation, rotation}, {rotation, direction}, {direction, direction}};
      result.diagnostics.covariance_valid = covariance.Compute(blocks, &problem);
      result.covariance.setConstant(std::numeric_limits<double>::quiet_NaN());
      if (result.diagnostics.covariance_valid) {
        double rr[9], rd[6], dd[4];
        covariance.GetCovarianceBlockInTangentSpace(rotation, rotation, rr);
        covariance.GetCovarianceBlockInTangentSpace(rotation, direction, rd);
        covariance.GetCovarianceBlockInTangentSpace(direction, direction, dd);
        // The variance of a residual of unit weight (all of them, unweighted).
        const double variance =
            std::max(1e-12, weighted_squares / static_cast<double>(kept.size())) *
            options.bundle.covariance_scale * options.bundle.covariance_scale;
        for (int i = 0; i < 3; ++i) {
          for (int j = 0; j < 3; ++j) result.covariance(i, j) = rr[3 * i + j] * variance;
          for (int j = 0; j < 2; ++j) {
            result.covariance(i, 3 + j) = result.covariance(3 + j, i) = rd[2 * i + j] * variance;
          }
        }
        for (int i = 0; i < 2; ++i) {
          for (int j = 0; j < 2; ++j) result.covariance(3 + i, 3 + j) = dd[2 * i + j] * variance;
        }
      }
      matches.swap(kept);
      break;
    }
    matches.swap(kept);
  }
  d.seconds_bundle = SecondsSince(start);
  if (options.bundle.require_convergence && !d.converged) {
    d.failure = "Levenberg-Marquardt did not converge in " + std::to_string(options.bundle.max_iterations) +
                " iterations (bundle.require_convergence)";
    return result;
  }
  if (options.bundle.require_convergence && !d.covariance_valid) {
    d.failure = "the motion's covariance could not be computed (bundle.require_convergence)";
    return result;
  }

  Eigen::Isometry3d cam1_from_cam0 = Eigen::Isometry3d::Identity();
  double column_major[9];
  ceres::AngleAxisToRotationMatrix(rotation, column_major);
  cam1_from_cam0.linear() = Eigen::Map<Eigen::Matrix3d>(column_major);
  cam1_from_cam0.translation() = baseline * Eigen::Map<Eigen::Vector3d>(direction).normalized();
  result.T_cam0_cam1 = cam1_from_cam0.inverse();
  result.matches = matches;
  result.ok = true;
  return result;
}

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
  const std::vector<Match> matches = MatchFeatures(image0, image1, features, camera,
                                                   prior_T_cam0_cam1, options.matching, &stats);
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
    const std::vector<Match> again =
        MatchFeatures(image0, image1, features, camera, result.T_cam0_cam1, options.matching, &again_stats);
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
    result = RefineMotionDense(gray0, gray1, image0, image1, camera, prior_T_cam0_cam1, result, options);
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
