#include "wide_baseline_stereo/evaluation/truth_comparison.h"
#include "wide_baseline_stereo/stereo/motion/motion_cost.h"
#include "wide_baseline_stereo/stereo/motion/motion_refinement.h"
#include "wide_baseline_stereo/simulation/terrain_simulator.h"

#include "test_geometry.h"
#include "test_scenes.h"
#include "test_images.h"

#include <ceres/ceres.h>
#include <ceres/covariance.h>
#include <ceres/gradient_checker.h>
#include <ceres/sphere_manifold.h>
#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include <fstream>
#include <random>
#include <thread>

namespace wbs = wide_baseline_stereo;
using wbs::testing_geometry::Pose;

namespace {

constexpr uint64_t kSeed = 99;

// The data alone: the soft odometry prior off, so exact data must give the exact motion.
wbs::MotionOptions WithoutPrior() {
  wbs::MotionOptions options;
  options.bundle.prior_rotation_sigma_deg = 0.0;
  options.bundle.prior_direction_sigma_deg = options.bundle.prior_direction_sigma_deg_per_m = 0.0;
  return options;
}

wbs::PinholeCamera Camera640() {
  wbs::PinholeCamera camera;
  camera.fx = camera.fy = 500.0;
  camera.cx = 319.5;
  camera.cy = 239.5;
  camera.width = 640;
  camera.height = 480;
  return camera;
}

// Exact correspondences of random points 3-60 m in front of camera 0, seen by both cameras.
std::vector<wbs::Match> ExactMatches(const wbs::PinholeCamera& camera,
                                     const Eigen::Isometry3d& T_cam0_cam1, int count,
                                     std::mt19937_64* random) {
  std::uniform_real_distribution<double> u(0, camera.width), v(0, camera.height), depth(3, 60);
  const Eigen::Isometry3d cam1_from_cam0 = T_cam0_cam1.inverse();
  std::vector<wbs::Match> matches;
  while (static_cast<int>(matches.size()) < count) {
    const double x = u(*random), y = v(*random), z = depth(*random);
    const Eigen::Vector3d p0((x - camera.cx) / camera.fx * z, (y - camera.cy) / camera.fy * z, z);
    const Eigen::Vector3d p1 = cam1_from_cam0 * p0;
    if (p1.z() < 0.5) continue;
    const double x1 = camera.fx * p1.x() / p1.z() + camera.cx, y1 = camera.fy * p1.y() / p1.z() + camera.cy;
    if (x1 < 0 || y1 < 0 || x1 >= camera.width || y1 >= camera.height) continue;
    wbs::Match match;
    match.position0 = cv::Point2f(static_cast<float>(x), static_cast<float>(y));
    match.position1 = cv::Point2f(static_cast<float>(x1), static_cast<float>(y1));
    matches.push_back(match);
  }
  return matches;
}

// Gaussian noise of `sigma_px` on each match's camera-1 position, x then y.
void AddNoise(double sigma_px, std::mt19937_64* random, std::vector<wbs::Match>* matches) {
  std::normal_distribution<double> noise(0.0, sigma_px);
  for (wbs::Match& match : *matches)
    match.position1 += cv::Point2f(static_cast<float>(noise(*random)), static_cast<float>(noise(*random)));
}

}  // namespace

TEST(HighPass, RemovesSlowIllumination) {
  cv::Mat ramp(100, 100, CV_8UC1);
  for (int r = 0; r < 100; ++r) {
    for (int c = 0; c < 100; ++c) ramp.at<uint8_t>(r, c) = static_cast<uint8_t>(50 + c);
  }
  const cv::Mat filtered = wbs::HighPass(ramp, wbs::HighPassOptions());
  // A linear ramp survives a Gaussian blur unchanged (away from the border), so it is removed.
  EXPECT_LT(cv::norm(filtered(cv::Rect(30, 30, 40, 40)), cv::NORM_INF), 0.5);
}

TEST(Forstner, FindsTheCornersOfASquareAndNothingOnFlatImages) {
  cv::Mat image(200, 200, CV_8UC1, cv::Scalar(200));
  cv::rectangle(image, {60, 70}, {139, 149}, cv::Scalar(40), cv::FILLED);
  // The strength peaks about 2 px inside an L-corner (the window must hold both edges).
  wbs::ForstnerOptions options;
  options.border_px = 10;
  options.grid_columns = options.grid_rows = 4;
  const auto features = wbs::DetectForstner(wbs::HighPass(image, wbs::HighPassOptions()), options);
  const std::vector<cv::Point2f> corners = {{60, 70}, {139, 70}, {60, 149}, {139, 149}};
  for (const cv::Point2f& corner : corners) {
    double nearest = 1e9;
    for (const auto& f : features) nearest = std::min<double>(nearest, cv::norm(f.position - corner));
    EXPECT_LT(nearest, 3.0) << corner;
  }
  // Straight edges are not round: no feature sits mid-edge.
  for (const auto& f : features) {
    double nearest = 1e9;
    for (const auto& corner : corners) nearest = std::min<double>(nearest, cv::norm(f.position - corner));
    EXPECT_LT(nearest, 6.0) << f.position;
  }
  const cv::Mat flat(200, 200, CV_8UC1, cv::Scalar(90));
  EXPECT_TRUE(wbs::DetectForstner(wbs::HighPass(flat, wbs::HighPassOptions()), options).empty());
  EXPECT_NE(wbs::ForstnerOptions{0}.Check(), "");
}

TEST(Forstner, SpreadsUpTo256FeaturesOverTheGrid) {
  const cv::Mat image = wbs::testing_images::TexturedImage(640, 480, kSeed);
  const auto features = wbs::DetectForstner(wbs::HighPass(image, wbs::HighPassOptions()),
                                            wbs::ForstnerOptions());
  EXPECT_GT(features.size(), 150u) << "seed " << kSeed;
  EXPECT_LE(features.size(), 256u);
  int left = 0;
  for (const auto& f : features) left += f.position.x < 320;
  EXPECT_GT(left, static_cast<int>(features.size()) / 3);
  EXPECT_LT(left, 2 * static_cast<int>(features.size()) / 3);
}

// The detector keeps its image buffers between calls on a thread: a call after one on a
// textured image of another size, or on a flat one, finds what a first call finds.
TEST(Forstner, BuffersKeptBetweenCallsLeaveNoTrace) {
  const cv::Mat textured = wbs::HighPass(wbs::testing_images::TexturedImage(640, 480, kSeed), wbs::HighPassOptions());
  const cv::Mat other = wbs::HighPass(wbs::testing_images::TexturedImage(320, 200, kSeed + 1), wbs::HighPassOptions());
  const cv::Mat flat = wbs::HighPass(cv::Mat(480, 640, CV_8UC1, cv::Scalar(90)), wbs::HighPassOptions());
  const wbs::ForstnerOptions options;
  std::vector<wbs::Feature> first;
  std::thread([&] { first = wbs::DetectForstner(textured, options); }).join();  // a thread's first call
  ASSERT_GT(first.size(), 150u);
  auto same = [&](const std::vector<wbs::Feature>& features) {
    if (features.size() != first.size()) return false;
    for (size_t i = 0; i < first.size(); ++i) {
      if (features[i].position != first[i].position || features[i].strength != first[i].strength) return false;
    }
    return true;
  };
  EXPECT_TRUE(same(wbs::DetectForstner(textured, options)));
  EXPECT_FALSE(wbs::DetectForstner(other, options).empty());
  EXPECT_TRUE(same(wbs::DetectForstner(textured, options)));
  EXPECT_TRUE(wbs::DetectForstner(flat, options).empty());  // no strength left from before
  EXPECT_TRUE(same(wbs::DetectForstner(textured, options)));
}

TEST(Matching, RecoversAKnownWarp) {
  const wbs::PinholeCamera camera = Camera640();
  const cv::Mat image0 = wbs::testing_images::TexturedImage(640, 480, kSeed);
  // Content moves 23.4 px left and 1.3 px down, as from a camera moving right past a wall.
  const cv::Mat image1 = wbs::testing_images::Warp(image0, wbs::testing_images::Translation(-23.4, 1.3));
  const Eigen::Isometry3d prior = Pose({0, 0, 0}, {1.0, 0, 0});
  wbs::MatchingOptions options;
  options.min_depth_m = 5.0;     // disparity 100 px at most
  options.max_depth_m = 1000.0;  // 0.5 px at least
  wbs::MatchingStats stats;
  const cv::Mat h0 = wbs::HighPass(image0, wbs::HighPassOptions());
  const cv::Mat h1 = wbs::HighPass(image1, wbs::HighPassOptions());
  const auto features = wbs::DetectForstner(h0, wbs::ForstnerOptions());
  const auto matches = wbs::MatchFeatures(h0, h1, features, camera, prior, options, &stats);
  ASSERT_GT(matches.size(), 0.6 * features.size())
      << "seed " << kSeed << ": features " << stats.features << ", searched " << stats.searched
      << ", matched " << stats.matched << ", unambiguous " << stats.after_ambiguity
      << ", precise " << stats.after_position_std << ", coherent " << stats.after_neighbours;
  EXPECT_LE(stats.after_neighbours, stats.after_position_std);
  EXPECT_LE(stats.after_position_std, stats.after_ambiguity);
  EXPECT_LE(stats.after_ambiguity, stats.matched);
  std::vector<double> errors;
  for (const auto& m : matches) {
    errors.push_back(cv::norm(m.position1 - (m.position0 + cv::Point2f(-23.4f, 1.3f))));
  }
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.2) << "median px";
  EXPECT_LT(errors[errors.size() * 9 / 10], 0.5) << "90th percentile px";
}

TEST(RefineAffineMatch, RecoversAKnownAffineWarpAndRefusesAStartTooFarOff) {
  const cv::Mat image0 = wbs::testing_images::TexturedImage(320, 240, kSeed);
  // x1 = M x0 + d: 4 % larger, a 3 % shear, and a sub-pixel translation.
  const cv::Matx23d warp(1.04, 0.03, -7.3, -0.02, 0.98, 2.6);
  const cv::Mat image1 = wbs::testing_images::Warp(image0, cv::Mat(warp));
  const cv::Mat h0 = wbs::HighPass(image0, wbs::HighPassOptions());
  const cv::Mat target1 = wbs::AffineMatchTarget(wbs::HighPass(image1, wbs::HighPassOptions()));
  ASSERT_EQ(target1.type(), CV_32FC3);
  std::vector<double> position_errors, shape_errors, normalised_errors;
  int refused_far_starts = 0, places = 0;
  for (int y = 30; y <= 210; y += 20) {
    for (int x = 30; x <= 290; x += 20) {
      ++places;
      const cv::Point c0(x, y);
      const cv::Point2d truth(warp(0, 0) * x + warp(0, 1) * y + warp(0, 2),
                              warp(1, 0) * x + warp(1, 1) * y + warp(1, 2));
      // From the nearest whole pixel and no shear, as the SAD search leaves it.
      double affine[4] = {1, 0, 0, 1};
      cv::Point2d t(std::round(truth.x), std::round(truth.y));
      double std_px = 0;
      if (wbs::RefineAffineMatch(h0, target1, c0, 7, affine, &t, &std_px)) {
        const double error = std::hypot(t.x - truth.x, t.y - truth.y);
        position_errors.push_back(error);
        normalised_errors.push_back(error / std_px);
        shape_errors.push_back(
            std::max({std::abs(affine[0] - warp(0, 0)), std::abs(affine[1] - warp(0, 1)),
                      std::abs(affine[2] - warp(1, 0)), std::abs(affine[3] - warp(1, 1))}));
      }
      // The fit may move 2 px at most: 3.5 px off, it refuses.
      double start_affine[4] = {1, 0, 0, 1};
      cv::Point2d far_start(truth.x + 3.5, truth.y);
      refused_far_starts +=
          !wbs::RefineAffineMatch(h0, target1, c0, 7, start_affine, &far_start, &std_px);
    }
  }
  ASSERT_GE(position_errors.size(), 0.9 * places);
  EXPECT_EQ(refused_far_starts, places);
  auto quantile = [](std::vector<double> values, double q) {
    std::sort(values.begin(), values.end());
    return values[static_cast<size_t>(q * (values.size() - 1))];
  };
  // Measured: 0.067 and 0.149 px, shape 0.016. The 8-bit, bilinearly warped image is part of
  // the error and not of std_px, the residual's noise alone (the API says so): error / std_px
  // has a median of 2.8 here; the bounds are that /1.5 and x1.5.
  EXPECT_LT(quantile(position_errors, 0.5), 0.1);
  EXPECT_LT(quantile(position_errors, 0.9), 0.25);
  EXPECT_LT(quantile(shape_errors, 0.5), 0.03);
  for (double ratio : normalised_errors) EXPECT_TRUE(std::isfinite(ratio) && ratio >= 0);
  std::cout << "affine fit: error / std_px median " << quantile(normalised_errors, 0.5) << "\n";
  EXPECT_GT(quantile(normalised_errors, 0.5), 2.8 / 1.5);
  EXPECT_LT(quantile(normalised_errors, 0.5), 2.8 * 1.5);
  // A template that would sample outside the second image.
  double affine[4] = {1, 0, 0, 1};
  cv::Point2d at_border(2.0, 120.0);
  double std_px = 0;
  EXPECT_FALSE(
      wbs::RefineAffineMatch(h0, target1, cv::Point(40, 120), 7, affine, &at_border, &std_px));
}

// Tracked correspondences under a long baseline's shear: each re-fitted at the whole pixel of
// camera 0 nearest it lands on the warp, from 0.39 px off; one started further off than
// lk_affine_max_shift_px allows is dropped, not moved.
TEST(RefitTrackedCorrespondences, LandOnTheWarpFromATranslationWindowsError) {
  const cv::Mat image0 = wbs::testing_images::TexturedImage(320, 240, kSeed);
  const cv::Matx23d warp(1.04, 0.03, -7.3, -0.02, 0.98, 2.6);  // as the affine fit's test
  const cv::Mat image1 = wbs::testing_images::Warp(image0, cv::Mat(warp));
  const cv::Mat h0 = wbs::HighPass(image0, wbs::HighPassOptions());
  const cv::Mat h1 = wbs::HighPass(image1, wbs::HighPassOptions());
  auto warped = [&](double x, double y) {
    return cv::Point2f(static_cast<float>(warp(0, 0) * x + warp(0, 1) * y + warp(0, 2)),
                       static_cast<float>(warp(1, 0) * x + warp(1, 1) * y + warp(1, 2)));
  };
  std::vector<wbs::Match> near_the_truth, far_off;
  for (int y = 30; y <= 210; y += 20) {
    for (int x = 30; x <= 290; x += 20) {
      wbs::Match match;
      match.position0 = cv::Point2f(x + 0.3f, y - 0.2f);  // a Forstner pixel's sub-pixel place
      const cv::Point2f truth = warped(match.position0.x, match.position0.y);
      match.position1 = truth + cv::Point2f(0.3f, -0.25f);
      near_the_truth.push_back(match);
      match.position1 = truth + cv::Point2f(1.2f, 0.0f);
      far_off.push_back(match);
    }
  }
  wbs::DenseRefinementOptions dense;
  EXPECT_EQ(dense.lk_affine_radius_px, 0);  // off in the library
  dense.lk_affine_radius_px = 10;
  const std::vector<wbs::Match> refitted = wbs::RefitTrackedCorrespondences(h0, h1, dense, near_the_truth);
  ASSERT_GE(refitted.size(), 0.9 * near_the_truth.size());
  std::vector<double> errors;
  for (const wbs::Match& match : refitted) {
    EXPECT_EQ(match.position0.x, std::round(match.position0.x));
    EXPECT_EQ(match.position0.y, std::round(match.position0.y));
    EXPECT_GT(match.position_std, 0);  // the fit's, not the tracker's
    EXPECT_GT(match.covariance_xx, 0);
    EXPECT_GT(match.covariance_yy, 0);
    const cv::Point2f truth = warped(match.position0.x, match.position0.y);
    errors.push_back(std::hypot(match.position1.x - truth.x, match.position1.y - truth.y));
  }
  std::sort(errors.begin(), errors.end());
  std::cout << "refitted: error median " << errors[errors.size() / 2] << " px, 90th percentile "
            << errors[errors.size() * 9 / 10] << " px, from 0.39 px\n";
  EXPECT_LT(errors[errors.size() / 2], 0.1);
  EXPECT_LT(errors[errors.size() * 9 / 10], 0.2);
  EXPECT_TRUE(wbs::RefitTrackedCorrespondences(h0, h1, dense, far_off).empty());
  dense.lk_affine_radius_px = 26;
  EXPECT_NE(dense.Check().find("lk_affine_radius_px"), std::string::npos);
}

TEST(ReprojectionCost, HandWorkedResidual) {
  // R = I, t = (1, 0, 0), B = 2, rho = 0.5, x0 = (0.1, 0.2): p ~ (1.1, 0.2, 1).
  const wbs::ReprojectionCost cost({0.1, 0.2}, {860.0, 345.0}, 500, 500, 320, 240, 2.0);
  const double rotation[3] = {0, 0, 0}, direction[3] = {1, 0, 0}, inverse_depth[1] = {0.5};
  double residual[2];
  ASSERT_TRUE(cost(rotation, direction, inverse_depth, residual));
  EXPECT_DOUBLE_EQ(residual[0], 500 * 1.1 + 320 - 860);  // 10
  EXPECT_DOUBLE_EQ(residual[1], 500 * 0.2 + 240 - 345);  // -5
  // A point at infinity (rho = 0) projects by the rotation alone.
  const double at_infinity[1] = {0.0};
  ASSERT_TRUE(cost(rotation, direction, at_infinity, residual));
  EXPECT_DOUBLE_EQ(residual[0], 500 * 0.1 + 320 - 860);
}

TEST(ReprojectionCost, GradientCheckerAgreesWithAutodiff) {
  std::unique_ptr<ceres::CostFunction> cost(
      wbs::ReprojectionCost::Create({0.05, -0.12}, {400.0, 250.0}, 800, 790, 320, 240, 1.5));
  ceres::SphereManifold<3> sphere;
  const std::vector<const ceres::Manifold*> manifolds = {nullptr, &sphere, nullptr};
  ceres::NumericDiffOptions numeric;
  ceres::GradientChecker checker(cost.get(), &manifolds, numeric);
  const Eigen::Vector3d direction = Eigen::Vector3d(0.9, 0.1, -0.2).normalized();
  const double rotation[3] = {0.02, -0.05, 0.1}, inverse_depth[1] = {0.07};
  const double* parameters[3] = {rotation, direction.data(), inverse_depth};
  ceres::GradientChecker::ProbeResults results;
  EXPECT_TRUE(checker.Probe(parameters, 1e-7, &results)) << results.error_log;
}

TEST(RefineFromMatches, ExactCorrespondencesGiveTheMotionTo1e6) {
  std::mt19937_64 random(kSeed);
  const wbs::PinholeCamera camera = Camera640();
  const Eigen::Isometry3d truth = Pose({0.5, 12.0, -1.0}, {2.0, 0.1, 0.3});
  const auto matches = ExactMatches(camera, truth, 150, &random);
  // The prior is off by 1-2 degrees in rotation and ~3 degrees in direction.
  Eigen::Isometry3d prior = Pose({1.2, 13.5, -0.2}, {2.0, 0.0, 0.4});
  prior.translation() = prior.translation().normalized() * truth.translation().norm();
  const wbs::MotionResult result = wbs::RefineFromMatches(matches, camera, prior, WithoutPrior());
  ASSERT_TRUE(result.ok) << result.diagnostics.failure;
  EXPECT_LT(wbs::RotationErrorDeg(result.T_cam0_cam1, truth) * M_PI / 180, 1e-6);
  EXPECT_LT(wbs::DirectionErrorDeg(result.T_cam0_cam1, truth) * M_PI / 180, 1e-6);
  EXPECT_GE(result.diagnostics.bundle_inliers, 120);
  EXPECT_LT(result.diagnostics.rms_residual_px, 1e-3);
  EXPECT_GT(wbs::RotationErrorDeg(prior, truth), 1.0);
  // With the soft prior (the default) the data still dominate: well under 0.01 degrees.
  const wbs::MotionResult soft = wbs::RefineFromMatches(matches, camera, prior, wbs::MotionOptions());
  ASSERT_TRUE(soft.ok);
  EXPECT_LT(wbs::RotationErrorDeg(soft.T_cam0_cam1, truth), 0.01);
  EXPECT_LT(wbs::DirectionErrorDeg(soft.T_cam0_cam1, truth), 0.05);
}

// RefineFromMatches solves its bundle with its own Levenberg-Marquardt (the depths eliminated per
// match): the same problem built in Ceres, from the same matches, gives the same motion and the
// same covariance, so the motion's published sigma is the one Ceres' covariance gave.
TEST(RefineFromMatches, SolutionAndCovarianceAgreeWithCeres) {
  std::mt19937_64 random(kSeed + 7);
  const wbs::PinholeCamera camera = Camera640();
  const Eigen::Isometry3d truth = Pose({0.4, 8.0, -0.6}, {1.5, 0.05, 0.2});
  std::vector<wbs::Match> matches = ExactMatches(camera, truth, 300, &random);
  AddNoise(0.4, &random, &matches);
  Eigen::Isometry3d prior = Pose({1.0, 9.0, 0.0}, {1.5, 0.0, 0.25});
  prior.translation() = prior.translation().normalized() * truth.translation().norm();
  const wbs::MotionOptions options;  // Cauchy loss, the direction's soft prior, RANSAC
  const wbs::MotionResult ours = wbs::RefineFromMatches(matches, camera, prior, options);
  ASSERT_TRUE(ours.ok) << ours.diagnostics.failure;
  ASSERT_TRUE(ours.diagnostics.covariance_valid);
  ASSERT_GT(ours.matches.size(), 250u);

  // Ceres on the final inliers, from our solution, to tight tolerances.
  auto parameters = [](const Eigen::Isometry3d& T_cam0_cam1, double* rotation, double* direction) {
    const Eigen::Isometry3d cam1_from_cam0 = T_cam0_cam1.inverse();
    const Eigen::AngleAxisd angle_axis(cam1_from_cam0.rotation());
    Eigen::Map<Eigen::Vector3d> rotation_vector(rotation), direction_vector(direction);
    rotation_vector = angle_axis.angle() * angle_axis.axis();
    direction_vector = cam1_from_cam0.translation().normalized();
  };
  double rotation[3], direction[3], prior_rotation[3], prior_direction[3];
  parameters(ours.T_cam0_cam1, rotation, direction);
  parameters(prior, prior_rotation, prior_direction);
  const double baseline = prior.translation().norm();
  const double lowest = -options.bundle.max_negative_disparity_px / (camera.fx * baseline);
  ceres::Problem problem;
  std::vector<double> inverse_depths(ours.matches.size(), 0.1);
  for (size_t i = 0; i < ours.matches.size(); ++i) {
    const wbs::Match& m = ours.matches[i];
    const Eigen::Vector2d x0((m.position0.x - camera.cx) / camera.fx,
                             (m.position0.y - camera.cy) / camera.fy);
    problem.AddResidualBlock(
        wbs::ReprojectionCost::Create(x0, {m.position1.x, m.position1.y}, camera.fx, camera.fy,
                                      camera.cx, camera.cy, baseline),
        new ceres::CauchyLoss(options.bundle.loss_scale_px), rotation, direction,
        &inverse_depths[i]);
    problem.SetParameterLowerBound(&inverse_depths[i], 0, lowest);
  }
  problem.SetManifold(direction, new ceres::SphereManifold<3>());
  // The prior in the residual unit the bundle's last solve weighed it in.
  ASSERT_GT(ours.diagnostics.prior_unit_px, 0);
  problem.AddResidualBlock(
      wbs::PriorCost<3>::Create(
          prior_direction,
          ours.diagnostics.prior_unit_px / (options.bundle.PriorDirectionSigmaDeg(baseline) * M_PI / 180)),
      nullptr, direction);
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_SCHUR;
  solver.max_num_iterations = 200;
  solver.function_tolerance = solver.gradient_tolerance = solver.parameter_tolerance = 1e-15;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  ASSERT_TRUE(summary.IsSolutionUsable()) << summary.BriefReport();
  ceres::Covariance covariance{ceres::Covariance::Options()};
  ASSERT_TRUE(covariance.Compute(
      {{rotation, rotation}, {rotation, direction}, {direction, direction}}, &problem));
  double rr[9], rd[6], dd[4];
  covariance.GetCovarianceBlockInTangentSpace(rotation, rotation, rr);
  covariance.GetCovarianceBlockInTangentSpace(rotation, direction, rd);
  covariance.GetCovarianceBlockInTangentSpace(direction, direction, dd);
  Eigen::Matrix<double, 5, 5> reference;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) reference(i, j) = rr[3 * i + j];
    for (int j = 0; j < 2; ++j) reference(i, 3 + j) = reference(3 + j, i) = rd[2 * i + j];
  }
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 2; ++j) reference(3 + i, 3 + j) = dd[2 * i + j];
  }
  // RefineFromMatches scales by the residuals' variance times covariance_scale squared (the plain
  // unit: sandwich_unit_residual is the tracked bundle's robust solve's alone).
  ASSERT_FALSE(options.bundle.sandwich_unit_residual);
  double squares = 0;
  for (size_t i = 0; i < ours.matches.size(); ++i) {
    const wbs::Match& m = ours.matches[i];
    const wbs::ReprojectionCost cost(
        {(m.position0.x - camera.cx) / camera.fx, (m.position0.y - camera.cy) / camera.fy},
        {m.position1.x, m.position1.y}, camera.fx, camera.fy, camera.cx, camera.cy, baseline);
    double residual[2];
    cost(rotation, direction, &inverse_depths[i], residual);
    squares += residual[0] * residual[0] + residual[1] * residual[1];
  }
  reference *= squares / ours.matches.size() * options.bundle.covariance_scale *
               options.bundle.covariance_scale;

  Eigen::Isometry3d ceres_cam1_from_cam0 = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d axis(rotation[0], rotation[1], rotation[2]);
  ceres_cam1_from_cam0.linear() =
      Eigen::AngleAxisd(axis.norm(), axis.normalized()).toRotationMatrix();
  ceres_cam1_from_cam0.translation() =
      baseline * Eigen::Vector3d(direction[0], direction[1], direction[2]);
  const Eigen::Isometry3d ceres_T = ceres_cam1_from_cam0.inverse();
  // The two solutions lie within a hundredth of the solution's own sigma of each other.
  const double rotation_sigma_deg = std::sqrt(reference.topLeftCorner<3, 3>().trace()) * 180 / M_PI;
  const double direction_sigma_deg =
      std::sqrt(reference.bottomRightCorner<2, 2>().trace()) * 180 / M_PI;
  EXPECT_LT(wbs::RotationErrorDeg(ours.T_cam0_cam1, ceres_T), 0.01 * rotation_sigma_deg);
  EXPECT_LT(wbs::DirectionErrorDeg(ours.T_cam0_cam1, ceres_T), 0.01 * direction_sigma_deg);
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) {
      EXPECT_NEAR(ours.covariance(i, j), reference(i, j),
                  1e-3 * std::sqrt(reference(i, i) * reference(j, j)))
          << "covariance (" << i << ", " << j << ")";
    }
  }
  EXPECT_GT(wbs::RotationErrorDeg(prior, truth), 1.0);
  EXPECT_LT(wbs::RotationErrorDeg(ours.T_cam0_cam1, truth), 3 * rotation_sigma_deg);
}

TEST(RefineFromMatches, ThirtyPercentOutliersStillGiveTheMotionTo1e6) {
  std::mt19937_64 random(kSeed + 1);
  const wbs::PinholeCamera camera = Camera640();
  const Eigen::Isometry3d truth = Pose({-0.3, 4.0, 0.5}, {1.0, -0.05, 0.1});
  auto matches = ExactMatches(camera, truth, 140, &random);
  std::uniform_real_distribution<double> u(0, camera.width), v(0, camera.height);
  for (int i = 0; i < 60; ++i) {  // 60 / 200 = 30 %
    wbs::Match outlier;
    outlier.position0 = cv::Point2f(static_cast<float>(u(random)), static_cast<float>(v(random)));
    outlier.position1 = cv::Point2f(static_cast<float>(u(random)), static_cast<float>(v(random)));
    matches.push_back(outlier);
  }
  std::shuffle(matches.begin(), matches.end(), random);
  const Eigen::Isometry3d prior =
      Pose({0.5, 5.5, 0.0}, Eigen::Vector3d(1.0, 0.0, 0.15).normalized() * truth.translation().norm());
  const wbs::MotionResult result = wbs::RefineFromMatches(matches, camera, prior, WithoutPrior());
  ASSERT_TRUE(result.ok) << result.diagnostics.failure;
  EXPECT_LT(wbs::RotationErrorDeg(result.T_cam0_cam1, truth) * M_PI / 180, 1e-6);
  EXPECT_LT(wbs::DirectionErrorDeg(result.T_cam0_cam1, truth) * M_PI / 180, 1e-6);
  // The last pass keeps matches within 6 x the median residual, which here is float rounding:
  // a few true matches go too, and no false one stays.
  EXPECT_GE(result.diagnostics.bundle_inliers, 110);
  EXPECT_LE(result.diagnostics.bundle_inliers, 140);
  EXPECT_TRUE(result.diagnostics.covariance_valid);
}

// Distant terrain with match noise puts some points "beyond infinity", and a prior 1 degree off
// puts most of them there at the start. Points at 2-50 km, 0.2 px of noise: the rotation comes
// out within the noise bound, with the bound on inverse depth below zero and at zero alike.
TEST(RefineFromMatches, DistantPointsFromAPriorOneDegreeOffGiveTheRotationWithinItsNoise) {
  std::mt19937_64 random(kSeed + 2);
  wbs::PinholeCamera camera = Camera640();
  camera.fx = camera.fy = 2900.0;  // desert_ridge's narrow lens
  const Eigen::Isometry3d truth = Pose({0.0, 0.0, 0.0}, {2.5, 0.0, 0.0});
  std::uniform_real_distribution<double> u(0, camera.width), v(0, camera.height), inverse(1.0 / 50000, 1.0 / 2000);
  std::normal_distribution<double> noise(0.0, 0.2);
  std::vector<wbs::Match> matches;
  for (int i = 0; i < 2000; ++i) {
    const double x = u(random), y = v(random), z = 1.0 / inverse(random);
    const Eigen::Vector3d p1 =
        truth.inverse() * Eigen::Vector3d((x - camera.cx) / camera.fx * z, (y - camera.cy) / camera.fy * z, z);
    wbs::Match match;
    match.position0 = cv::Point2f(static_cast<float>(x), static_cast<float>(y));
    match.position1 = cv::Point2f(static_cast<float>(camera.fx * p1.x() / p1.z() + camera.cx + noise(random)),
                                  static_cast<float>(camera.fy * p1.y() / p1.z() + camera.cy + noise(random)));
    matches.push_back(match);
  }
  // 1 degree of heading: the prior's triangulation puts most of these points beyond infinity.
  const Eigen::Isometry3d prior = wbs::testing_scenes::WithHeadingError(truth, 1.0);
  wbs::MotionOptions options = WithoutPrior();
  options.ransac.enabled = false;
  const wbs::MotionResult free = wbs::RefineFromMatches(matches, camera, prior, options);
  options.bundle.max_negative_disparity_px = 0.0;  // the old bound at zero
  const wbs::MotionResult clamped = wbs::RefineFromMatches(matches, camera, prior, options);
  ASSERT_TRUE(free.ok) << free.diagnostics.failure;
  ASSERT_TRUE(clamped.ok) << clamped.diagnostics.failure;
  const double free_error = wbs::RotationErrorDeg(free.T_cam0_cam1, truth);
  const double clamped_error = wbs::RotationErrorDeg(clamped.T_cam0_cam1, truth);
  std::cout << "distant points, seed " << kSeed + 2 << ": rotation error " << free_error << " deg, with the bound at zero "
            << clamped_error << " deg\n";
  // The Cramer-Rao bound of yaw here is about 0.03 degrees (640 px at f = 2900, 0.2 px noise).
  EXPECT_LT(free_error, 0.03);
  EXPECT_LT(clamped_error, 0.03);
}

TEST(RotationErrorAxesDeg, SplitsAKnownErrorOnTheFrameAxes) {
  const Eigen::Isometry3d truth = Pose({0.0, 0.0, 0.0}, {1.0, 0.0, 0.0});
  Eigen::Isometry3d estimate = truth;
  estimate.linear() = (Eigen::AngleAxisd(0.02 * M_PI / 180, Eigen::Vector3d::UnitY()) *
                       Eigen::AngleAxisd(-0.01 * M_PI / 180, Eigen::Vector3d::UnitX()))
                          .toRotationMatrix() *
                      truth.linear();
  const Eigen::Vector3d in_cam0 = wbs::RotationErrorAxesDeg(estimate, truth, Eigen::Matrix3d::Identity());
  // Second-order terms of the composition are below 1e-5 degrees.
  EXPECT_NEAR(in_cam0.x(), -0.01, 1e-5);
  EXPECT_NEAR(in_cam0.y(), 0.02, 1e-5);
  EXPECT_NEAR(in_cam0.z(), 0.0, 1e-5);
  // A frame turned 90 degrees about z: its x is camera 0's y.
  const Eigen::Matrix3d frame_from_cam0 = Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d in_frame = wbs::RotationErrorAxesDeg(estimate, truth, frame_from_cam0);
  EXPECT_NEAR(in_frame.x(), 0.02, 1e-5);
  EXPECT_NEAR(in_frame.y(), 0.01, 1e-5);
}

TEST(RefineFromMatches, RefusesWithAReason) {
  const wbs::PinholeCamera camera = Camera640();
  std::mt19937_64 random(kSeed);
  const Eigen::Isometry3d truth = Pose({0, 3, 0}, {1, 0, 0});
  const auto matches = ExactMatches(camera, truth, 50, &random);
  auto result = wbs::RefineFromMatches(matches, camera, Pose({0, 3, 0}, {0, 0, 0}), wbs::MotionOptions());
  EXPECT_FALSE(result.ok);
  EXPECT_NE(result.diagnostics.failure.find("zero baseline"), std::string::npos);
  result = wbs::RefineFromMatches({matches.begin(), matches.begin() + 5}, camera, truth,
                                  wbs::MotionOptions());
  EXPECT_NE(result.diagnostics.failure.find("too few matches"), std::string::npos);
  const cv::Mat flat(480, 640, CV_8UC1, cv::Scalar(128));
  result = wbs::RefineMotion(flat, flat, camera, truth, wbs::MotionOptions());
  EXPECT_NE(result.diagnostics.failure.find("no features"), std::string::npos);
  result = wbs::RefineMotion(flat, flat(cv::Rect(0, 0, 320, 240)).clone(), camera, truth,
                             wbs::MotionOptions());
  EXPECT_NE(result.diagnostics.failure.find("same size"), std::string::npos);
  Eigen::Isometry3d nan_prior = truth;
  nan_prior.translation().x() = std::nan("");
  result = wbs::RefineMotion(flat, flat, camera, nan_prior, wbs::MotionOptions());
  EXPECT_NE(result.diagnostics.failure.find("not finite"), std::string::npos);
}

TEST(RefineMotion, SimulatedMarsYardPairBeatsItsPrior) {
  const auto scene = wbs::testing_scenes::MarsYardPair(WBS_CONFIG_DIR, 4);  // 0.8 m
  const Eigen::Isometry3d& truth = scene.truth;
  const auto& frame0 = scene.frame0;
  const auto& frame1 = scene.frame1;
  const wbs::PinholeCamera& camera = scene.camera;
  // Prior: 1 degree of heading and 3 % of length off, as drifting odometry would be.
  Eigen::Isometry3d prior = wbs::testing_scenes::WithHeadingError(truth, 1.0);
  prior.translation() = Eigen::AngleAxisd(3.0 * M_PI / 180, Eigen::Vector3d::UnitY()) *
                        truth.translation() * 1.03;
  const wbs::MotionResult result = wbs::RefineMotion(frame0.mono, frame1.mono, camera, prior,
                                                     wbs::MotionOptions());
  const wbs::MatchingStats& stats = result.diagnostics.matching;
  ASSERT_TRUE(result.ok) << result.diagnostics.failure << "; features " << stats.features
                         << ", matched " << stats.matched << ", unambiguous "
                         << stats.after_ambiguity << ", precise " << stats.after_position_std
                         << ", coherent " << stats.after_neighbours << ", RANSAC "
                         << result.diagnostics.ransac_inliers;
  const double rotation_error = wbs::RotationErrorDeg(result.T_cam0_cam1, truth);
  const double direction_error = wbs::DirectionErrorDeg(result.T_cam0_cam1, truth);
  std::cout << "mars_yard 0.8 m pair: rotation error " << rotation_error << " deg (prior "
            << wbs::RotationErrorDeg(prior, truth) << "), direction error " << direction_error
            << " deg (prior " << wbs::DirectionErrorDeg(prior, truth) << "), "
            << result.diagnostics.bundle_inliers << " inliers, rms "
            << result.diagnostics.rms_residual_px << " px\n";
  // Both errors well under the prior's 1 and 3 degrees (measured 0.03 and 0.10 degrees).
  EXPECT_LT(rotation_error, 0.2);
  EXPECT_LT(direction_error, 0.6);
}

TEST(MotionOptions, PoseYamlAndJson) {
  const std::string path = std::string(WBS_TEST_OUT) + "/prior.yaml";
  std::ofstream(path) << "# prior\nrotation: [0, 0.0871557, 0, 0.9961947]  # 10 deg about y\n"
                         "translation: [1.0, 0.0, 0.1]\n";
  Eigen::Isometry3d pose;
  ASSERT_EQ(wbs::ReadPoseYaml(path, &pose), "");
  EXPECT_NEAR(Eigen::AngleAxisd(pose.rotation()).angle() * 180 / M_PI, 10.0, 1e-4);
  EXPECT_DOUBLE_EQ(pose.translation().z(), 0.1);
  std::ofstream(path) << "rotation: [0, 0, 0]\ntranslation: [1, 0, 0]\n";
  EXPECT_NE(wbs::ReadPoseYaml(path, &pose).find("qx, qy, qz, qw"), std::string::npos);
  std::ofstream(path) << "rotation: [0, 0, 0, 2]\ntranslation: [1, 0, 0]\n";
  EXPECT_NE(wbs::ReadPoseYaml(path, &pose).find("unit"), std::string::npos);
  // The optional baseline_std_m: NaN when absent, checked when present.
  double baseline_std_m = 0;
  std::ofstream(path) << "rotation: [0, 0, 0, 1]\ntranslation: [1, 0, 0]\n";
  ASSERT_EQ(wbs::ReadPoseYaml(path, &pose, &baseline_std_m), "");
  EXPECT_TRUE(std::isnan(baseline_std_m));
  std::ofstream(path) << "rotation: [0, 0, 0, 1]\ntranslation: [1, 0, 0]\nbaseline_std_m: 0.05\n";
  ASSERT_EQ(wbs::ReadPoseYaml(path, &pose, &baseline_std_m), "");
  EXPECT_DOUBLE_EQ(baseline_std_m, 0.05);
  std::ofstream(path) << "rotation: [0, 0, 0, 1]\ntranslation: [1, 0, 0]\nbaseline_std_m: -1\n";
  EXPECT_NE(wbs::ReadPoseYaml(path, &pose, &baseline_std_m).find("baseline_std_m"),
            std::string::npos);
  std::ofstream(path) << "rotation: [0, 0, 0, 1]\ntranslation: [1, 0, 0]\nbaseline_std_m: [1]\n";
  EXPECT_NE(wbs::ReadPoseYaml(path, &pose, &baseline_std_m).find("must be a number"),
            std::string::npos);
  wbs::MotionResult result;
  result.ok = true;
  result.T_cam0_cam1 = pose;
  const std::string json = wbs::MotionJson(pose, result);
  for (const char* key : {"\"prior\"", "\"refined\"", "\"covariance\"", "\"diagnostics\"",
                          "\"rotation\"", "\"translation\"", "\"bundle_inliers\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key;
  }
}

TEST(PriorCost, HandWorkedResidualAndGradientChecker) {
  const double prior[3] = {0.1, -0.2, 0.3};
  const wbs::PriorCost<3> cost(prior, 10.0);
  const double value[3] = {0.15, -0.2, 0.0};
  double residual[3];
  ASSERT_TRUE(cost(value, residual));
  EXPECT_DOUBLE_EQ(residual[0], 0.5);
  EXPECT_DOUBLE_EQ(residual[1], 0.0);
  EXPECT_DOUBLE_EQ(residual[2], -3.0);
  std::unique_ptr<ceres::CostFunction> function(wbs::PriorCost<3>::Create(prior, 10.0));
  ceres::NumericDiffOptions numeric;
  const std::vector<const ceres::Manifold*> no_manifolds = {nullptr};
  ceres::GradientChecker checker(function.get(), &no_manifolds, numeric);
  const double* parameters[1] = {value};
  ceres::GradientChecker::ProbeResults results;
  EXPECT_TRUE(checker.Probe(parameters, 1e-7, &results)) << results.error_log;
}

TEST(MotionOptions, FailureReasonsAreEscapedInTheJson) {
  wbs::MotionResult result;
  result.diagnostics.failure = "solver said \"no\" \\ stop";
  const std::string json = wbs::MotionJson(Eigen::Isometry3d::Identity(), result);
  EXPECT_NE(json.find(R"("failure": "solver said \"no\" \\ stop")"), std::string::npos) << json;
  EXPECT_NE(json.find("\"refined\": null"), std::string::npos);
}

// Issue 26: the correspondences that fix a narrow lens's yaw must carry no systematic error. A
// noise-free desert_ridge pair (20 deg lens, 5 m, terrain seed 3) from a prior 1 deg off in
// heading: the correspondences beyond 300 m that the final bundle used, against the simulator's
// exact ones. Measured: the tracked 1229 give +0.0026 +- 0.0052 deg and 0.010 px (rotation error
// 0.001 deg); 31 and 41 px windows gave -0.016 and -0.041 deg (a window spanning the ridge's
// depths); the sparse stage alone, 66 corners, +0.038 +- 0.022 deg (printed, not asserted).
TEST(RefineMotion, ANarrowLensFarCorrespondencesCarryNoSystematicYaw) {
  const auto scene = wbs::testing_scenes::ScenarioPair(WBS_CONFIG_DIR, "desert_ridge", 0, 2, 3, false, true);
  const Eigen::Isometry3d prior = wbs::testing_scenes::WithHeadingError(scene.truth, 1.0);
  wbs::MotionOptions sparse_only;
  sparse_only.dense_refinement.enabled = false;
  const wbs::MotionResult sparse =
      wbs::RefineMotion(scene.frame0.mono, scene.frame1.mono, scene.camera, prior, sparse_only);
  // The correspondences as the tracker gives them, cut by the least-squares bundle: with the
  // bundle's Cauchy scale (lk_loss_scale_ratio) the kept set here loses one correspondence and
  // the term reads 0.0042 +- 0.0052 deg, a measure of that cut, not of the correspondences.
  wbs::MotionOptions tracked_options;
  tracked_options.dense_refinement.lk_loss_scale_ratio = 0;
  const wbs::MotionResult tracked =
      wbs::RefineMotion(scene.frame0.mono, scene.frame1.mono, scene.camera, prior, tracked_options);
  ASSERT_TRUE(sparse.ok) << sparse.diagnostics.failure;
  ASSERT_TRUE(tracked.ok) << tracked.diagnostics.failure;
  ASSERT_TRUE(tracked.diagnostics.dense_failure.empty()) << tracked.diagnostics.dense_failure;
  const wbs::CorrespondenceErrors sparse_far =
      wbs::MeasureCorrespondences(sparse.matches, scene.camera, scene.frame0.depth, scene.truth, 300);
  const wbs::CorrespondenceErrors far =
      wbs::MeasureCorrespondences(tracked.matches, scene.camera, scene.frame0.depth, scene.truth, 300);
  std::cout << "desert_ridge 5 m, noise-free, beyond 300 m: sparse " << sparse_far.count << " matches, x y / f term "
            << sparse_far.yaw_term_deg << " +- " << sparse_far.yaw_term_std_deg << " deg, vertical MAD "
            << sparse_far.mad_vertical_px << " px, rotation error " << wbs::RotationErrorDeg(sparse.T_cam0_cam1, scene.truth)
            << " deg; tracked " << far.count << ", " << far.yaw_term_deg << " +- " << far.yaw_term_std_deg
            << " deg, " << far.mad_vertical_px << " px, rotation error "
            << wbs::RotationErrorDeg(tracked.T_cam0_cam1, scene.truth) << " deg\n";
  EXPECT_GE(far.count, 500);
  EXPECT_LE(std::abs(far.yaw_term_deg), 0.004);
  EXPECT_LE(far.mad_vertical_px, 0.015);
}

// Texture that varies across one direction only (the stretched texture of a steep far wall)
// places a match across its streaks, not along them: the fit's covariance says so, and
// std_px is its larger diagonal.
TEST(RefineAffineMatch, CovarianceIsLongAlongStreaks) {
  const int width = 320, height = 240;
  const double streak_deg = 60;  // the streaks' direction, from the x axis
  const Eigen::Vector2d across(-std::sin(streak_deg * M_PI / 180), std::cos(streak_deg * M_PI / 180));
  cv::RNG rng(kSeed);
  std::vector<float> profile(2 * (width + height));
  for (float& value : profile) value = static_cast<float>(rng.uniform(40.0, 220.0));
  cv::Mat image0(height, width, CV_8UC1);
  const cv::Mat speckle = wbs::testing_images::TexturedImage(width, height, kSeed + 1);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      // The profile along `across`, linearly interpolated at 1.5 px a sample, and 5 % of an
      // isotropic texture so that the fit is not singular along the streaks.
      const double t = (across.x() * x + across.y() * y) / 1.5 + width + height / 2.0;
      const int i = static_cast<int>(std::floor(t));
      const double f = t - i;
      const double value = (1 - f) * profile[i] + f * profile[i + 1];
      image0.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(0.95 * value + 0.05 * speckle.at<uint8_t>(y, x));
    }
  }
  cv::GaussianBlur(image0, image0, cv::Size(0, 0), 0.8);
  const cv::Matx23d shift(1, 0, -2.3, 0, 1, 1.6);
  const cv::Mat image1 = wbs::testing_images::Warp(image0, cv::Mat(shift));
  const cv::Mat h0 = wbs::HighPass(image0, wbs::HighPassOptions());
  const cv::Mat target1 = wbs::AffineMatchTarget(wbs::HighPass(image1, wbs::HighPassOptions()));
  std::vector<double> ratios, axis_errors_deg;
  for (int y = 30; y <= 210; y += 30) {
    for (int x = 30; x <= 290; x += 30) {
      double affine[4] = {1, 0, 0, 1};
      cv::Point2d t(std::round(x + shift(0, 2)), std::round(y + shift(1, 2)));
      double std_px = 0;
      Eigen::Matrix2d covariance;
      if (!wbs::RefineAffineMatch(h0, target1, cv::Point(x, y), 7, affine, &t, &std_px, &covariance)) continue;
      EXPECT_NEAR(std_px, std::sqrt(std::max(covariance(0, 0), covariance(1, 1))), 1e-9);
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> solver(covariance);
      ratios.push_back(std::sqrt(solver.eigenvalues()[1] / solver.eigenvalues()[0]));
      const Eigen::Vector2d longest = solver.eigenvectors().col(1);
      axis_errors_deg.push_back(std::acos(std::min(1.0, std::abs(longest.dot(across)))) * 180 / M_PI);
    }
  }
  ASSERT_GE(ratios.size(), 20u);  // of 63: along streaks a fit may slide beyond its 2 px
  std::sort(ratios.begin(), ratios.end());
  std::sort(axis_errors_deg.begin(), axis_errors_deg.end());
  std::cout << "streaks: std ratio median " << ratios[ratios.size() / 2] << ", long axis from the streaks median "
            << 90 - axis_errors_deg[axis_errors_deg.size() / 2] << " deg\n";
  // The long axis lies along the streaks (90 deg from `across`), several times the short one.
  EXPECT_GT(ratios[ratios.size() / 2], 3.0);
  EXPECT_GT(axis_errors_deg[axis_errors_deg.size() / 2], 80.0);
}

// Matches whose errors lie along a direction their covariance calls imprecise: shape weighting
// takes the motion from the precise direction (the streaks' across), where the plain weight
// averages both.
TEST(RefineFromMatches, ShapeWeightingTakesEachMatchAcrossItsStreaks) {
  std::mt19937_64 random(kSeed + 11);
  const wbs::PinholeCamera camera = Camera640();
  const Eigen::Isometry3d truth = Pose({0.3, 5.0, -0.4}, {1.0, 0.05, 0.1});
  std::vector<wbs::Match> matches = ExactMatches(camera, truth, 400, &random);
  std::uniform_real_distribution<double> angle(0, M_PI);
  std::normal_distribution<double> along(0.0, 0.4), across(0.0, 0.02);
  for (wbs::Match& match : matches) {
    const double a = angle(random);
    const Eigen::Vector2d streak(std::cos(a), std::sin(a)), normal(-std::sin(a), std::cos(a));
    const Eigen::Vector2d error = along(random) * streak + across(random) * normal;
    match.position1 += cv::Point2f(static_cast<float>(error.x()), static_cast<float>(error.y()));
    const Eigen::Matrix2d covariance =
        0.4 * 0.4 * streak * streak.transpose() + 0.02 * 0.02 * normal * normal.transpose();
    match.position_std = static_cast<float>(std::sqrt(std::max(covariance(0, 0), covariance(1, 1))));
    match.covariance_xx = static_cast<float>(covariance(0, 0));
    match.covariance_xy = static_cast<float>(covariance(0, 1));
    match.covariance_yy = static_cast<float>(covariance(1, 1));
  }
  wbs::MotionOptions plain = WithoutPrior();
  plain.bundle.weight_by_position_std = true;
  plain.bundle.loss = "none";
  plain.bundle.inlier_threshold_px = 10;
  wbs::MotionOptions shaped = plain;
  shaped.bundle.weight_by_position_shape = true;
  const wbs::MotionResult a = wbs::RefineFromMatches(matches, camera, truth, plain);
  const wbs::MotionResult b = wbs::RefineFromMatches(matches, camera, truth, shaped);
  ASSERT_TRUE(a.ok) << a.diagnostics.failure;
  ASSERT_TRUE(b.ok) << b.diagnostics.failure;
  const double plain_error = wbs::RotationErrorDeg(a.T_cam0_cam1, truth);
  const double shaped_error = wbs::RotationErrorDeg(b.T_cam0_cam1, truth);
  std::cout << "errors along streaks: rotation error " << plain_error << " deg weighted by std, " << shaped_error
            << " deg by shape\n";
  // Information across each match is 400 times that along it: the shaped estimate is several
  // times better, and its stated sigma reflects it.
  EXPECT_LT(shaped_error, plain_error / 3);
  const double shaped_variance = b.covariance.topLeftCorner(3, 3).trace(),
               plain_variance = a.covariance.topLeftCorner(3, 3).trace();
  EXPECT_LT(shaped_variance, plain_variance / 3);
  // With no covariance in the matches, shape weighting changes nothing.
  for (wbs::Match& match : matches) match.covariance_xx = match.covariance_xy = match.covariance_yy = 0;
  const wbs::MotionResult c = wbs::RefineFromMatches(matches, camera, truth, plain);
  const wbs::MotionResult d = wbs::RefineFromMatches(matches, camera, truth, shaped);
  ASSERT_TRUE(c.ok && d.ok);
  EXPECT_NEAR(wbs::RotationErrorDeg(c.T_cam0_cam1, d.T_cam0_cam1), 0.0, 1e-9);
}

// Tracked correspondences are precise to about 0.01 px, with a tail a few times wider that the
// 6 x median cut keeps. A Cauchy scale near the residuals (dense_refinement.lk_loss_scale_ratio)
// takes the motion from the core; the bundle's 4 px scale is least squares there, and a tail
// that shares a direction moves the rotation.
TEST(RefineFromMatches, ACauchyScaleNearTheResidualsDiscountsTheirTail) {
  std::mt19937_64 random(kSeed + 12);
  const wbs::PinholeCamera camera = Camera640();
  const Eigen::Isometry3d truth = Pose({0.3, 5.0, -0.4}, {1.0, 0.05, 0.1});
  std::vector<wbs::Match> matches = ExactMatches(camera, truth, 600, &random);
  std::normal_distribution<double> core(0.0, 0.01);
  std::bernoulli_distribution in_tail(0.35);
  int tail = 0;
  for (wbs::Match& match : matches) {
    match.position1 += cv::Point2f(static_cast<float>(core(random)), static_cast<float>(core(random)));
    // A third of the upper right quarter's matches 0.08 px low: a yaw-like x y pattern.
    if (match.position0.x > camera.cx && match.position0.y < camera.cy && in_tail(random)) {
      match.position1.y += 0.08f;
      ++tail;
    }
  }
  ASSERT_GT(tail, 30);
  wbs::MotionOptions least_squares = WithoutPrior();
  wbs::MotionOptions robust = least_squares;
  robust.bundle.loss_scale_px = 0.02;
  const wbs::MotionResult a = wbs::RefineFromMatches(matches, camera, truth, least_squares);
  const wbs::MotionResult b = wbs::RefineFromMatches(matches, camera, truth, robust);
  ASSERT_TRUE(a.ok) << a.diagnostics.failure;
  ASSERT_TRUE(b.ok) << b.diagnostics.failure;
  const double least_squares_error = wbs::RotationErrorDeg(a.T_cam0_cam1, truth);
  const double robust_error = wbs::RotationErrorDeg(b.T_cam0_cam1, truth);
  std::cout << tail << " of " << matches.size() << " matches 0.08 px off: rotation error " << least_squares_error
            << " deg at 4 px, " << robust_error << " deg at 0.02 px\n";
  EXPECT_GT(a.diagnostics.bundle_inliers, static_cast<int>(matches.size()) * 9 / 10);  // the cut kept the tail
  EXPECT_LT(robust_error, least_squares_error / 3);

  // The product's tracked bundle: least squares, then the Cauchy scale at lk_loss_scale_ratio x
  // its RMS residual; below lk_loss_min_correspondences the least-squares solution stands.
  wbs::MotionOptions tracked = WithoutPrior();
  const wbs::MotionResult product = wbs::RefineFromTrackedMatches(matches, camera, truth, tracked, truth);
  ASSERT_TRUE(product.ok) << product.diagnostics.failure;
  const double product_error = wbs::RotationErrorDeg(product.T_cam0_cam1, truth);
  tracked.dense_refinement.lk_loss_min_correspondences = static_cast<int>(matches.size()) + 1;
  const wbs::MotionResult too_few = wbs::RefineFromTrackedMatches(matches, camera, truth, tracked, truth);
  const wbs::MotionResult plain =
      wbs::RefineFromMatches(matches, camera, truth, wbs::DenseBundleOptions(tracked, "lucas_kanade"), &truth);
  ASSERT_TRUE(too_few.ok && plain.ok);
  std::cout << "RefineFromTrackedMatches: " << product_error << " deg; under its minimum count "
            << wbs::RotationErrorDeg(too_few.T_cam0_cam1, truth) << " deg\n";
  EXPECT_LT(product_error, least_squares_error / 3);
  EXPECT_NEAR(wbs::RotationErrorDeg(too_few.T_cam0_cam1, plain.T_cam0_cam1), 0.0, 1e-12);
}

// The tracked bundle's direction sigmas are widened by lk_direction_covariance_scale (its far
// correspondences' shared errors move the direction more than their covariance says); the
// solution, the rotation's sigmas and the correlations stay.
TEST(RefineFromTrackedMatches, TheDirectionScaleWidensTheDirectionAlone) {
  std::mt19937_64 random(kSeed + 13);
  const wbs::PinholeCamera camera = Camera640();
  const Eigen::Isometry3d truth = Pose({0.3, 5.0, -0.4}, {1.0, 0.05, 0.1});
  std::vector<wbs::Match> matches = ExactMatches(camera, truth, 600, &random);
  AddNoise(0.02, &random, &matches);
  wbs::MotionOptions plain = WithoutPrior();
  plain.dense_refinement.lk_direction_covariance_scale = 1.0;
  wbs::MotionOptions widened = plain;
  widened.dense_refinement.lk_direction_covariance_scale = 1.6;
  const wbs::MotionResult a = wbs::RefineFromTrackedMatches(matches, camera, truth, plain, truth);
  const wbs::MotionResult b = wbs::RefineFromTrackedMatches(matches, camera, truth, widened, truth);
  ASSERT_TRUE(a.ok && b.ok);
  ASSERT_TRUE(a.diagnostics.covariance_valid && b.diagnostics.covariance_valid);
  EXPECT_NEAR(wbs::RotationErrorDeg(a.T_cam0_cam1, b.T_cam0_cam1), 0.0, 1e-12);
  const Eigen::Matrix<double, 5, 5> ratio = b.covariance.cwiseQuotient(a.covariance);
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) {
      const double expected = (i >= 3 ? 1.6 : 1.0) * (j >= 3 ? 1.6 : 1.0);
      EXPECT_NEAR(ratio(i, j), expected, 1e-9) << "covariance entry " << i << ", " << j;
    }
  }
  wbs::MotionOptions zero = plain;
  zero.dense_refinement.lk_direction_covariance_scale = 0;
  EXPECT_NE(zero.dense_refinement.Check().find("lk_direction_covariance_scale"), std::string::npos);
  zero.bundle.direction_covariance_scale = 0;
  EXPECT_NE(zero.bundle.Check().find("direction_covariance_scale"), std::string::npos);
}

// The affine refinement's seeds: OpenCV's SGBM leaves its leftmost num_disparities columns
// undefined, half of mars_yard's 1024 px view at a 1 m baseline, and seed_whole_width fills them.
TEST(RefineMotion, SeedWholeWidthMatchesTheColumnsSgbmLeaves) {
  const auto scene = wbs::testing_scenes::MarsYardPair(WBS_CONFIG_DIR, 5, 4, true);
  const Eigen::Isometry3d prior = wbs::testing_scenes::WithHeadingError(scene.truth, 0.5);
  int left_third[2] = {0, 0};
  size_t matches[2] = {0, 0};
  for (int whole = 0; whole < 2; ++whole) {
    wbs::MotionOptions options;
    options.dense_refinement.seed_whole_width = whole == 1;
    const wbs::MotionResult result = wbs::RefineMotion(scene.frame0.mono, scene.frame1.mono, scene.camera, prior, options);
    ASSERT_TRUE(result.ok) << result.diagnostics.failure;
    ASSERT_TRUE(result.diagnostics.dense_failure.empty()) << result.diagnostics.dense_failure;
    ASSERT_GT(result.diagnostics.seconds_dense_seed, 0.0);  // the affine matcher ran
    ASSERT_EQ(result.diagnostics.dense_matcher, "affine");
    for (const wbs::Match& match : result.matches) left_third[whole] += match.position0.x < scene.camera.width / 3.0;
    matches[whole] = result.matches.size();
    std::cout << "mars_yard 1 m, seed_whole_width " << whole << ": " << matches[whole] << " dense correspondences, "
              << left_third[whole] << " in the left third, rotation error "
              << wbs::RotationErrorDeg(result.T_cam0_cam1, scene.truth) << " deg\n";
  }
  EXPECT_EQ(left_third[0], 0);
  EXPECT_GT(left_third[1], 0.15 * matches[1]);
}

// A narrow lens takes the tracker (its yaw leverage is below lk_max_corner_leverage_px), a wide
// one the affine matcher; the diagnostics say whose bundle gave the motion, and DenseBundleOptions
// gives that bundle's options (range_benchmark re-runs it from them).
TEST(RefineMotion, DiagnosticsNameTheDenseMatcherWhoseBundleGaveTheMotion) {
  const auto scene = wbs::testing_scenes::ScenarioPair(WBS_CONFIG_DIR, "desert_ridge", 0, 2, 1, false);
  const Eigen::Isometry3d prior = wbs::testing_scenes::WithHeadingError(scene.truth, 0.5);
  wbs::MotionOptions options;
  const wbs::MotionResult result = wbs::RefineMotion(scene.frame0.mono, scene.frame1.mono, scene.camera, prior, options);
  ASSERT_TRUE(result.ok) << result.diagnostics.failure;
  EXPECT_EQ(result.diagnostics.dense_failure, "");
  EXPECT_EQ(result.diagnostics.dense_matcher, "lucas_kanade");
  EXPECT_EQ(result.diagnostics.seconds_dense_seed, 0.0);
  EXPECT_GT(result.diagnostics.dense_correspondences, 500);
  std::cout << "desert_ridge 5 m: " << result.diagnostics.dense_correspondences << " tracked correspondences, rotation error "
            << wbs::RotationErrorDeg(result.T_cam0_cam1, scene.truth) << " deg\n";
  EXPECT_LT(wbs::RotationErrorDeg(result.T_cam0_cam1, scene.truth), 0.1);

  options.dense_refinement.weight_by_fit_covariance = true;
  const wbs::MotionOptions tracked = wbs::DenseBundleOptions(options, "lucas_kanade");
  EXPECT_EQ(tracked.bundle.covariance_scale, options.dense_refinement.lk_covariance_scale);
  EXPECT_FALSE(tracked.bundle.weight_by_position_shape);
  const wbs::MotionOptions affine = wbs::DenseBundleOptions(options, "affine");
  EXPECT_EQ(affine.bundle.covariance_scale, options.dense_refinement.covariance_scale);
  EXPECT_TRUE(affine.bundle.weight_by_position_std && affine.bundle.weight_by_position_shape);
  EXPECT_EQ(affine.bundle.loss_scale_px, options.bundle.loss_scale_px);  // dense_refinement.loss_scale_px 0: the bundle's
  options.dense_refinement.loss_scale_px = 0.1;
  EXPECT_EQ(wbs::DenseBundleOptions(options, "affine").bundle.loss_scale_px, 0.1);
  EXPECT_EQ(wbs::DenseBundleOptions(options, "lucas_kanade").bundle.loss_scale_px, options.bundle.loss_scale_px);
  const wbs::MotionOptions sparse = wbs::DenseBundleOptions(options, "");
  EXPECT_EQ(sparse.bundle.covariance_scale, options.bundle.covariance_scale);
  EXPECT_EQ(sparse.bundle.loss_scale_px, options.bundle.loss_scale_px);
  EXPECT_FALSE(sparse.bundle.weight_by_position_shape);
}

// A vertical offset that every match in camera 1 shares moves the motion by the bundle's
// response to it, which the residuals cannot show (the pitch absorbs it): with
// bundle.common_vertical_std_px = s the covariance grows by s^2 times that response's outer
// product. The response is checked against re-solving with every match shifted, and it is the
// rotation of eps / f about camera x that such a shift is.
TEST(RefineFromMatches, ACommonVerticalOffsetEntersTheCovarianceAsTheBundlesResponseToIt) {
  std::mt19937_64 random(kSeed + 21);
  const wbs::PinholeCamera camera = Camera640();
  const Eigen::Isometry3d truth = Pose({0.2, 3.0, -0.3}, {1.0, 0.02, 0.05});
  std::vector<wbs::Match> matches = ExactMatches(camera, truth, 400, &random);
  AddNoise(0.02, &random, &matches);
  const wbs::MotionOptions plain = WithoutPrior();
  wbs::MotionOptions with_offset = plain;
  const double offset_std_px = 0.05;
  with_offset.bundle.common_vertical_std_px = offset_std_px;
  const wbs::MotionResult a = wbs::RefineFromMatches(matches, camera, truth, plain);
  const wbs::MotionResult b = wbs::RefineFromMatches(matches, camera, truth, with_offset);
  ASSERT_TRUE(a.ok && b.ok) << a.diagnostics.failure << b.diagnostics.failure;
  ASSERT_TRUE(a.diagnostics.covariance_valid && b.diagnostics.covariance_valid);
  EXPECT_NEAR(wbs::RotationErrorDeg(a.T_cam0_cam1, b.T_cam0_cam1), 0.0, 1e-12);  // the estimate stays

  const float eps_px = 0.01f;
  std::vector<wbs::Match> shifted = matches;
  for (wbs::Match& match : shifted) match.position1.y += eps_px;
  const wbs::MotionResult c = wbs::RefineFromMatches(shifted, camera, truth, plain, &a.T_cam0_cam1);
  ASSERT_TRUE(c.ok) << c.diagnostics.failure;
  ASSERT_EQ(c.matches.size(), a.matches.size());
  // The bundle's rotation parameters: the angle-axis of cam1_from_cam0.
  auto rotation = [](const Eigen::Isometry3d& T_cam0_cam1) {
    const Eigen::AngleAxisd angle_axis(T_cam0_cam1.inverse().rotation());
    return Eigen::Vector3d(angle_axis.angle() * angle_axis.axis());
  };
  const Eigen::Vector3d per_px = (rotation(c.T_cam0_cam1) - rotation(a.T_cam0_cam1)) / eps_px;
  const Eigen::Matrix3d added = b.covariance.topLeftCorner<3, 3>() - a.covariance.topLeftCorner<3, 3>();
  const Eigen::Matrix3d expected = offset_std_px * offset_std_px * per_px * per_px.transpose();
  std::cout << "per px of common vertical offset: rotation " << per_px.transpose() << " rad (1 / f = "
            << 1.0 / camera.fy << "); pitch sigma " << std::sqrt(a.covariance(0, 0)) << " -> "
            << std::sqrt(b.covariance(0, 0)) << " rad\n";
  EXPECT_NEAR(std::abs(per_px.x()), 1.0 / camera.fy, 0.1 / camera.fy);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(added(i, i), expected(i, i), 0.03 * expected.diagonal().maxCoeff()) << i;
  }
  EXPECT_GT(std::sqrt(b.covariance(0, 0)), 3 * std::sqrt(a.covariance(0, 0)));
}
