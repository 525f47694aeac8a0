// The pair pipeline (motion, rectification, dense matching, triangulation) end to end on a
// simulated pair, the frame buffer's baseline policy, and the odometry history.
#include "test_geometry.h"
#include "test_scenes.h"
#include "wide_baseline_stereo/evaluation/truth_comparison.h"
#include "wide_baseline_stereo/stereo/pipeline/frame_buffer.h"
#include "wide_baseline_stereo/stereo/motion/gyro_prior.h"
#include "wide_baseline_stereo/stereo/pipeline/pair_pipeline.h"
#include "wide_baseline_stereo/simulation/terrain_simulator.h"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <iostream>

namespace wbs = wide_baseline_stereo;
using wbs::testing_geometry::Pose;

namespace {

wbs::PinholeCamera TestCamera() { return wbs::testing_geometry::TestCamera(1000.0); }
constexpr double kBaselineStdFraction = 0.03;  // triangulation.baseline_std_fraction's default

// The accuracy policy for sigma_Z = range_std_m at distance_m, sigma_d 0.3 px.
wbs::FrameBufferOptions AccuracyPolicy(double distance_m, double range_std_m, double yaw_std_deg,
                                       double max_baseline_m = 10.0) {
  wbs::FrameBufferOptions options;
  options.policy = "accuracy";
  options.target_distance_m = distance_m;
  options.target_range_std_m = range_std_m;
  options.disparity_std_px = 0.3;
  options.yaw_std_deg = yaw_std_deg;
  options.max_baseline_m = max_baseline_m;
  return options;
}

// A camera looking along odom +y (optical z), moving along odom +x (its optical x: sideways).
wbs::BufferedFrame FrameAt(double stamp_s, double x_m, double yaw_deg = 0.0) {
  wbs::BufferedFrame frame;
  frame.stamp_s = stamp_s;
  Eigen::Matrix3d looking_along_y;
  looking_along_y << 1, 0, 0, 0, 0, 1, 0, -1, 0;  // columns: optical x, y, z in odom
  frame.T_odom_camera.linear() =
      Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix() * looking_along_y;
  frame.T_odom_camera.translation() = Eigen::Vector3d(x_m, 0, 0);
  return frame;
}

}  // namespace

TEST(PipelineOptions, ConfigYamlMirrorsTheStructDefaults) {
  const std::string path = std::string(WBS_CONFIG_DIR) + "/wide_baseline_stereo.yaml";
  wbs::PairPipelineOptions from_yaml, defaults;
  wbs::FrameBufferOptions buffer_from_yaml, buffer_defaults;
  wbs::GyroOptions gyro_from_yaml, gyro_defaults;
  std::vector<wbs::YamlSection> sections = from_yaml.Sections();
  sections.push_back({"buffer", buffer_from_yaml.Fields()});
  sections.push_back({"imu", gyro_from_yaml.Fields()});
  ASSERT_EQ(wbs::LoadYamlSections(path, sections), "");
  EXPECT_EQ(wbs::OptionFieldValues(from_yaml.Fields()), wbs::OptionFieldValues(defaults.Fields()));
  EXPECT_EQ(wbs::OptionFieldValues(buffer_from_yaml.Fields()), wbs::OptionFieldValues(buffer_defaults.Fields()));
  EXPECT_EQ(wbs::OptionFieldValues(gyro_from_yaml.Fields()), wbs::OptionFieldValues(gyro_defaults.Fields()));
  // Every field is spelled out in the YAML: a changed default there would show.
  wbs::PairPipelineOptions changed;
  changed.motion.bundle.loss = "huber";
  changed.dense.max_sigma_px = 9;
  changed.max_depth_m = 7;
  ASSERT_EQ(wbs::LoadYamlSections(path, changed.Sections()), "");
  EXPECT_EQ(changed.motion.bundle.loss, "cauchy");
  EXPECT_DOUBLE_EQ(changed.dense.max_sigma_px, 1.0);
  EXPECT_DOUBLE_EQ(changed.max_depth_m, 5000);
  // The fields a YAML cannot hold do not appear: the disparity range comes from range.*.
  for (const wbs::OptionField& field : defaults.Fields()) {
    EXPECT_NE(field.name, "dense.num_disparities");
  }
  changed.min_depth_m = 10;
  changed.max_depth_m = 5;
  EXPECT_NE(changed.Check().find("range"), std::string::npos);
}

TEST(FrameBuffer, FormsAPairOnlyOnceTheBaselineIsReached) {
  wbs::FrameBufferOptions options;  // fixed, 1..10 m, pairs 0.5 m apart
  wbs::FrameBuffer buffer(options, TestCamera(), kBaselineStdFraction);
  EXPECT_EQ(buffer.Add(FrameAt(0.0, 0.0)).reason_key, "first_frame");
  for (int i = 1; i < 5; ++i) {
    const wbs::PairDecision decision = buffer.Add(FrameAt(i, 0.2 * i));
    EXPECT_FALSE(decision.formed) << i;
    EXPECT_EQ(decision.reason_key, "baseline_short") << decision.reason;
  }
  wbs::PairDecision decision = buffer.Add(FrameAt(5, 1.0));
  ASSERT_TRUE(decision.formed) << decision.reason;
  EXPECT_NEAR(decision.baseline_m, 1.0, 1e-9);
  EXPECT_EQ(decision.earlier.stamp_s, 0.0);
  EXPECT_EQ(decision.later.stamp_s, 5.0);
  EXPECT_GT(decision.predicted_overlap, 0.9);
  // The next pair waits for min_pair_spacing_m of travel, then takes the narrowest >= 1 m.
  decision = buffer.Add(FrameAt(6, 1.2));
  EXPECT_EQ(decision.reason_key, "pair_spacing") << decision.reason;
  decision = buffer.Add(FrameAt(7, 1.6));
  ASSERT_TRUE(decision.formed) << decision.reason;
  EXPECT_EQ(decision.earlier.stamp_s, 3.0);  // 0.6 m -> 1.6 m: exactly 1 m
}

TEST(FrameBuffer, AccuracyPolicyDerivesTheBaseline) {
  const wbs::FrameBufferOptions options = AccuracyPolicy(500, 25, 0.0);
  // Matching alone: B = Z^2 sigma_d / (f sigma_Z) = 250000 * 0.3 / (1000 * 25) = 3 m
  EXPECT_NEAR(wbs::RequiredBaselineM(options, 1000, 0.0), 3.0, 1e-12);
  wbs::FrameBuffer buffer(options, TestCamera(), 0.0);
  buffer.Add(FrameAt(0, 0));
  EXPECT_FALSE(buffer.Add(FrameAt(1, 2.9)).formed);
  const wbs::PairDecision decision = buffer.Add(FrameAt(2, 3.1));
  ASSERT_TRUE(decision.formed) << decision.reason;
  EXPECT_NEAR(decision.predicted_range_std_fraction, 0.05 * 3.0 / 3.1, 1e-9);
  EXPECT_FALSE(decision.target_unreachable);
}

// sigma_Z/Z = sqrt((Z sd/(f B))^2 + (Z syaw/B)^2 + (sB/B)^2): worked for Z = 1 km, 2 %, f = 1000,
// sd = 0.3 px, 0.01 deg of yaw and sB = 1 % of B: B = 1000 * hypot(3e-4, 1.745e-4) / sqrt(4e-4 - 1e-4).
TEST(FrameBuffer, AccuracyPolicyCountsTheYawAndTheBaselineLength) {
  wbs::FrameBufferOptions options = AccuracyPolicy(1000, 20, 0.01, 40);
  const double yaw = 0.01 * M_PI / 180;
  const double expected = 1000 * std::hypot(3e-4, yaw) / std::sqrt(4e-4 - 1e-4);
  EXPECT_NEAR(wbs::RequiredBaselineM(options, 1000, 0.01), expected, 1e-9);
  EXPECT_NEAR(expected, 20.04, 0.01);
  EXPECT_NEAR(wbs::PredictedRangeStdFraction(1000, expected, 1000, 0.3, yaw, 0.01 * expected), 0.02, 1e-12);
  // Each term alone: the disparity's, the yaw's, the length's.
  EXPECT_NEAR(wbs::PredictedRangeStdFraction(1000, 10, 1000, 0.3, 0, 0), 0.03, 1e-12);
  EXPECT_NEAR(wbs::PredictedRangeStdFraction(1000, 10, 1000, 0, yaw, 0), 100 * yaw, 1e-12);
  EXPECT_NEAR(wbs::PredictedRangeStdFraction(1000, 10, 1000, 0, 0, 0.2), 0.02, 1e-12);

  wbs::FrameBuffer buffer(options, TestCamera(), 0.01);
  EXPECT_NEAR(buffer.RequiredBaselineNowM(), expected, 1e-9);
  buffer.Add(FrameAt(0, 0));
  wbs::PairDecision decision;
  for (int i = 1; i <= 19; ++i) {
    decision = buffer.Add(FrameAt(i, i * 1.0));
    ASSERT_FALSE(decision.formed) << i;
    EXPECT_EQ(decision.reason_key, "baseline_short");
  }
  EXPECT_NE(decision.reason.find("no pair meets"), std::string::npos) << decision.reason;
  decision = buffer.Add(FrameAt(20, 20.5));
  ASSERT_TRUE(decision.formed) << decision.reason;
  EXPECT_NEAR(decision.baseline_m, 20.5, 1e-9);  // the narrowest that meets 2 %
  EXPECT_LE(decision.predicted_range_std_fraction, 0.02);
  EXPECT_LT(decision.predicted_image_range_std_fraction, decision.predicted_range_std_fraction);

  // What the pairs achieve replaces the configured yaw sigma: twice the yaw, a wider pair.
  for (int i = 0; i < 3; ++i) buffer.RecordPairAccuracy(0.02, 0.3);
  buffer.RecordPairAccuracy(NAN, -1);  // ignored
  EXPECT_NEAR(buffer.YawStdDeg(), 0.02, 1e-12);
  EXPECT_NEAR(buffer.DisparityStdPx(), 0.3, 1e-12);
  EXPECT_NEAR(buffer.RequiredBaselineNowM(), 1000 * std::hypot(3e-4, 2 * yaw) / std::sqrt(3e-4), 1e-9);
  options.measured_pairs = 0;  // the configured ones only
  buffer.SetOptions(options);
  EXPECT_NEAR(buffer.YawStdDeg(), 0.01, 1e-12);
}

// A band's figures: the median |dZ|/Z and signed median over the band's points only, the sigma
// coverage over those with a sigma.
TEST(DepthBand, FiguresCountOnlyTheBandsPoints) {
  std::vector<wbs::DepthError> errors;
  // 500-2000 m: errors of +1, +2, -3 % with sigma 1.5 % of Z; one point without a sigma.
  for (double relative : {0.01, 0.02, -0.03}) errors.push_back({1000.0, 1000.0 * relative, 15.0, 10.0});
  errors.push_back({1500.0, 15.0, NAN, NAN});
  errors.push_back({100.0, 50.0, 1.0, 1.0});  // outside the band
  const wbs::DepthBandFigures far = wbs::SummariseDepthBand(errors, wbs::kFarBandMinM, wbs::kFarBandMaxM);
  EXPECT_EQ(far.count, 4);
  EXPECT_NEAR(far.median_abs_relative, 0.02, 1e-12);  // of 1, 1, 2, 3 % (the upper middle)
  EXPECT_NEAR(far.bias_relative, 0.01, 1e-12);        // of -3, 1, 1, 2 %
  EXPECT_NEAR(far.within_1_sigma, 1.0 / 3, 1e-12);    // 1 % of 1.5 %; 2 and 3 % beyond
  EXPECT_NEAR(far.within_3_sigma, 1.0, 1e-12);
  EXPECT_NEAR(far.beyond_5_sigma, 0.0, 1e-12);
  EXPECT_EQ(wbs::SummariseDepthBand(errors, 3000, 5000).count, 0);
  EXPECT_TRUE(std::isnan(wbs::SummariseDepthBand(errors, 3000, 5000).median_abs_relative));
}

TEST(FrameBuffer, AccuracyPolicySaysWhenTheTargetIsOutOfReach) {
  // 2 %; the image terms 0.3 / B: 2 % at 15 m.
  wbs::FrameBufferOptions options = AccuracyPolicy(1000, 20, 0.0, 40);
  // The odometry's 3 % of length alone exceeds 2 %: the image terms decide, and it says so.
  wbs::FrameBuffer scale_bound(options, TestCamera(), 0.03);
  EXPECT_NEAR(scale_bound.RequiredBaselineNowM(), 15.0, 1e-9);
  scale_bound.Add(FrameAt(0, 0));
  EXPECT_FALSE(scale_bound.Add(FrameAt(1, 14.5)).formed);
  wbs::PairDecision decision = scale_bound.Add(FrameAt(2, 15.5));
  ASSERT_TRUE(decision.formed) << decision.reason;
  EXPECT_NEAR(decision.baseline_m, 15.5, 1e-9);
  EXPECT_TRUE(decision.target_unreachable);
  EXPECT_NE(decision.policy_note.find("odometry"), std::string::npos) << decision.policy_note;
  EXPECT_GT(decision.predicted_range_std_fraction, 0.03);

  // No baseline up to max_baseline_m meets it: once the rover has driven that far, the widest
  // eligible pair is formed with the reason.
  options.max_baseline_m = 10;
  wbs::FrameBuffer too_far(options, TestCamera(), 0.0);
  too_far.Add(FrameAt(0, 0));
  for (int i = 1; i <= 9; ++i) EXPECT_FALSE(too_far.Add(FrameAt(i, i * 1.0)).formed) << i;
  decision = too_far.Add(FrameAt(10, 10.5));  // 10.5 m from the first: beyond max; 9.5 m from the second
  ASSERT_TRUE(decision.formed) << decision.reason;
  EXPECT_NEAR(decision.baseline_m, 9.5, 1e-9);
  EXPECT_TRUE(decision.target_unreachable);
  EXPECT_NE(decision.policy_note.find("max_baseline_m"), std::string::npos) << decision.policy_note;

  // 15 m would meet it and max_baseline_m is 16, but frames 2.4 m apart step from 14.4 m over
  // the window to 16.8 m: once past max_baseline_m the widest eligible pair is formed, where the
  // policy used to wait for ever (a far instance stopped after one pair with a large yaw sigma).
  options.max_baseline_m = 16;
  wbs::FrameBuffer stepped(options, TestCamera(), 0.0);
  stepped.Add(FrameAt(0, 0));
  for (int i = 1; i <= 6; ++i) decision = stepped.Add(FrameAt(i, i * 2.4));
  ASSERT_FALSE(decision.formed);
  EXPECT_EQ(decision.reason_key, "baseline_short");
  EXPECT_NE(decision.reason.find("the widest eligible, 14.40 m"), std::string::npos) << decision.reason;
  decision = stepped.Add(FrameAt(7, 7 * 2.4));
  ASSERT_TRUE(decision.formed) << decision.reason;
  EXPECT_NEAR(decision.baseline_m, 14.4, 1e-9);
  EXPECT_TRUE(decision.target_unreachable);
  EXPECT_NEAR(decision.predicted_range_std_fraction, 0.3 / 14.4, 1e-9);
  EXPECT_NE(decision.policy_note.find("the widest, 14.40 m"), std::string::npos) << decision.policy_note;
}

TEST(FrameBuffer, SkipsTurnsAndPoorOverlapWithTheReason) {
  wbs::FrameBufferOptions options;
  options.max_baseline_m = 100;
  wbs::FrameBuffer turning(options, TestCamera(), kBaselineStdFraction);
  turning.Add(FrameAt(0, 0));
  wbs::PairDecision decision = turning.Add(FrameAt(1, 2.0, 30.0));
  EXPECT_EQ(decision.reason_key, "rotation") << decision.reason;
  EXPECT_NE(decision.reason.find("30.0 deg"), std::string::npos) << decision.reason;

  wbs::FrameBuffer far(options, TestCamera(), kBaselineStdFraction);
  far.Add(FrameAt(0, 0));
  decision = far.Add(FrameAt(1, 40.0));  // 40 m sideways at 50 m: the views barely share
  EXPECT_EQ(decision.reason_key, "overlap") << decision.reason;
  EXPECT_LT(wbs::PredictedOverlap(TestCamera(), FrameAt(0, 0).T_odom_camera.inverse() *
                                                     FrameAt(1, 40).T_odom_camera, 50.0),
            0.4);
  options.max_baseline_m = 10;
  wbs::FrameBuffer wide(options, TestCamera(), kBaselineStdFraction);
  wide.Add(FrameAt(0, 0));
  EXPECT_EQ(wide.Add(FrameAt(1, 12.0)).reason_key, "baseline_wide");
}

TEST(FrameBuffer, BadTimeAndPosesAreNamedAndMemoryStaysBounded) {
  wbs::FrameBufferOptions options;
  options.max_frames = 5;
  wbs::FrameBuffer buffer(options, TestCamera(), kBaselineStdFraction);
  buffer.Add(FrameAt(0, 0));
  EXPECT_EQ(buffer.Add(FrameAt(0, 0.5)).reason_key, "duplicate_stamp");
  wbs::BufferedFrame nan_frame = FrameAt(1, 0.5);
  nan_frame.T_odom_camera.translation().x() = std::nan("");
  EXPECT_EQ(buffer.Add(nan_frame).reason_key, "bad_pose");
  for (int i = 1; i < 20; ++i) buffer.Add(FrameAt(i, 0.01 + 0.2 * i));
  EXPECT_LE(buffer.size(), 5u);
  const wbs::PairDecision decision = buffer.Add(FrameAt(3, 0.0));
  EXPECT_EQ(decision.reason_key, "time_backwards") << decision.reason;
  EXPECT_NE(decision.reason.find("buffer cleared"), std::string::npos);
  EXPECT_EQ(buffer.size(), 1u);
  // Frames closer than keyframe_spacing_m still pair, but are not kept.
  wbs::FrameBuffer spaced(wbs::FrameBufferOptions(), TestCamera(), kBaselineStdFraction);
  spaced.Add(FrameAt(0, 0));
  for (int i = 1; i <= 30; ++i) spaced.Add(FrameAt(i, 0.01 * i));
  EXPECT_LE(spaced.size(), 4u);
}

TEST(PoseHistory, InterpolatesThePositionCovarianceAndTheBaselineStdFollowsItsGrowth) {
  wbs::PoseHistory history(10.0);
  // Dead reckoning: the covariance grows along the drive (x), 0.02 m^2 per metre.
  EXPECT_EQ(history.Add(0.0, Pose({0, 0, 0}, {0, 0, 0}), 0.01 * Eigen::Matrix3d::Identity()), "");
  Eigen::Matrix3d grown = 0.01 * Eigen::Matrix3d::Identity();
  grown(0, 0) += 0.04;
  EXPECT_EQ(history.Add(2.0, Pose({0, 0, 0}, {2, 0, 0}), grown), "");
  Eigen::Isometry3d pose;
  Eigen::Matrix3d covariance;
  ASSERT_TRUE(history.Interpolate(1.0, &pose, 0.1, &covariance));
  EXPECT_NEAR(covariance(0, 0), 0.03, 1e-12);
  EXPECT_NEAR(covariance(1, 1), 0.01, 1e-12);
  // Grown by 0.04 m^2 along the 2 m baseline: sigma_B = 0.2 m; across it nothing grew.
  EXPECT_NEAR(wbs::BaselineStdFromOdometry({2, 0, 0}, 0.01 * Eigen::Matrix3d::Identity(), grown),
              0.2, 1e-12);
  EXPECT_TRUE(std::isnan(
      wbs::BaselineStdFromOdometry({0, 2, 0}, 0.01 * Eigen::Matrix3d::Identity(), grown)));
  // Unknown (zero) or broken covariances give NaN: the caller falls back on the fraction.
  EXPECT_TRUE(std::isnan(
      wbs::BaselineStdFromOdometry({2, 0, 0}, Eigen::Matrix3d::Zero(), Eigen::Matrix3d::Zero())));
  Eigen::Matrix3d broken = grown;
  broken(0, 0) = NAN;
  EXPECT_TRUE(std::isnan(wbs::BaselineStdFromOdometry({2, 0, 0}, grown, broken)));
  EXPECT_TRUE(std::isnan(wbs::BaselineStdFromOdometry({0, 0, 0}, Eigen::Matrix3d::Zero(), grown)));
  // A non-finite covariance is stored as unknown, and the pose still counts.
  EXPECT_EQ(history.Add(3.0, Pose({0, 0, 0}, {3, 0, 0}), broken), "");
  ASSERT_TRUE(history.Interpolate(3.0, &pose, 0.1, &covariance));
  EXPECT_TRUE(covariance.isZero());
}

TEST(PoseHistory, InterpolatesAndRefusesBadPoses) {
  wbs::PoseHistory history(10.0);
  EXPECT_EQ(history.Add(0.0, Pose({0, 0, 0}, {0, 0, 0})), "");
  EXPECT_EQ(history.Add(1.0, Pose({0, 0, 10}, {1, 0, 0})), "");
  Eigen::Isometry3d pose;
  ASSERT_TRUE(history.Interpolate(0.5, &pose));
  EXPECT_NEAR(pose.translation().x(), 0.5, 1e-12);
  EXPECT_NEAR(Eigen::AngleAxisd(pose.rotation()).angle() * 180 / M_PI, 5.0, 1e-9);
  EXPECT_FALSE(history.Interpolate(2.0, &pose));
  EXPECT_TRUE(history.Interpolate(1.05, &pose));
  Eigen::Isometry3d bad = Pose({0, 0, 0}, {std::nan(""), 0, 0});
  EXPECT_NE(history.Add(2.0, bad).find("not finite"), std::string::npos);
  Eigen::Isometry3d skewed = Eigen::Isometry3d::Identity();
  skewed.linear() *= 2.0;
  EXPECT_NE(history.Add(2.0, skewed).find("unit quaternion"), std::string::npos);
  EXPECT_NE(history.Add(1.0, Pose({0, 0, 0}, {0, 0, 0})).find("duplicate"), std::string::npos);
  EXPECT_NE(history.Add(0.5, Pose({0, 0, 0}, {0, 0, 0})).find("backwards"), std::string::npos);
  EXPECT_EQ(history.size(), 1u);
  for (int i = 1; i <= 100; ++i) history.Add(0.5 + i, Pose({0, 0, 0}, {0, 0, 0}));
  EXPECT_LE(history.size(), 12u);  // 10 s span
  // A 50 m jump in 0.1 s is an odometry reset, not motion.
  const std::string jump = history.Add(100.6, Pose({0, 0, 0}, {50, 0, 0}));
  EXPECT_NE(jump.find("jumped 50.00 m"), std::string::npos) << jump;
  EXPECT_NE(jump.find("cleared"), std::string::npos);
  EXPECT_EQ(history.size(), 1u);
}

TEST(CompareToTruthDepth, BilinearOnSmoothSurfacesNearestAtEdgesAndBands) {
  // A ramp 100 + u m, and a depth edge between columns 9 and 10.
  cv::Mat depth(20, 20, CV_32F);
  for (int v = 0; v < 20; ++v) {
    for (int u = 0; u < 20; ++u) depth.at<float>(v, u) = u < 10 ? 100.0f + u : 1000.0f;
  }
  EXPECT_NEAR(wbs::SampleTruthDepth(depth, 3.25, 5.5), 103.25, 1e-9);
  EXPECT_NEAR(wbs::SampleTruthDepth(depth, 9.4, 5.0), 109.0, 1e-9);   // nearest across the edge
  EXPECT_NEAR(wbs::SampleTruthDepth(depth, 9.6, 5.0), 1000.0, 1e-9);
  EXPECT_TRUE(std::isnan(wbs::SampleTruthDepth(depth, -1.0, 5.0)));
  depth.at<float>(6, 4) = NAN;
  EXPECT_NEAR(wbs::SampleTruthDepth(depth, 3.4, 5.6), 103.0, 1e-9);  // sky nearby: nearest

  // Points 2 % too far at 104 m and 5 % too near at 1000 m, in the truth camera's frame.
  wbs::PinholeCamera camera;
  camera.fx = camera.fy = 100;
  camera.cx = camera.cy = 0;
  camera.width = camera.height = 20;
  std::vector<wbs::TriangulatedPoint> points;
  for (int v = 1; v < 19; ++v) {
    // Row 6 of column 4 is sky; its neighbours fall back to the nearest pixel.
    for (const auto& [u, truth, factor] : {std::make_tuple(4, 104.0, 1.02), std::make_tuple(15, 1000.0, 0.95)}) {
      if (v == 6) continue;
      const double z = truth * factor;
      wbs::TriangulatedPoint point;
      point.x = static_cast<float>(u * z / camera.fx);
      point.y = static_cast<float>(v * z / camera.fy);
      point.z = static_cast<float>(z);
      // 1.98 and 4.95 sigma off in depth; range_sigma is along the ray, |p| / z longer.
      const double along = std::sqrt(1.0 + (u * u + v * v) / (camera.fx * camera.fx));
      point.range_sigma = static_cast<float>(0.0101 * truth * along);
      points.push_back(point);
    }
  }
  const wbs::DepthComparison comparison =
      wbs::CompareToTruthDepth(points, Eigen::Isometry3d::Identity(), camera, depth);
  ASSERT_EQ(comparison.bands.size(), wbs::DepthBandEdges().size() - 1);
  const auto& near_band = comparison.bands[3];  // 100-300 m
  const auto& far_band = comparison.bands[5];   // 1000-3000 m
  EXPECT_EQ(near_band.count, 17);
  EXPECT_NEAR(near_band.median_relative, 0.02, 1e-5);
  EXPECT_NEAR(near_band.median_abs_relative, 0.02, 1e-5);
  EXPECT_NEAR(near_band.within_3_sigma, 1.0, 1e-9);
  EXPECT_NEAR(near_band.within_2_sigma, 1.0, 1e-9);
  EXPECT_NEAR(near_band.within_1_sigma, 0.0, 1e-9);
  EXPECT_NEAR(near_band.z_rms, 0.02 / 0.0101, 1e-3);
  EXPECT_EQ(far_band.count, 17);
  EXPECT_NEAR(far_band.median_relative, -0.05, 1e-5);
  EXPECT_NEAR(far_band.rms_m, 50.0, 1e-2);
  EXPECT_NEAR(far_band.within_3_sigma, 0.0, 1e-9);
  EXPECT_NEAR(comparison.beyond_5_sigma, 0.0, 1e-9);
  EXPECT_NEAR(far_band.z_rms, 0.05 / 0.0101, 1e-3);
  EXPECT_NEAR(comparison.within_3_sigma, 0.5, 1e-9);
  // The true baseline 1/0.95 longer: the far band's error vanishes.
  const wbs::DepthComparison rescaled =
      wbs::CompareToTruthDepth(points, Eigen::Isometry3d::Identity(), camera, depth, 0.0, 1e9, 1.0 / 0.95);
  EXPECT_NEAR(rescaled.bands[5].median_relative, 0.0, 1e-5);
  // Each error names its point, also where points without a truth (outside the image) are left out.
  wbs::TriangulatedPoint outside;
  outside.x = 50;
  outside.z = 10;
  points.insert(points.begin() + 3, outside);
  const std::vector<wbs::DepthError> errors =
      wbs::TruthDepthErrors(points, Eigen::Isometry3d::Identity(), camera, depth);
  ASSERT_EQ(errors.size(), points.size() - 1);
  for (const wbs::DepthError& e : errors) {
    ASSERT_LT(e.point, points.size());
    EXPECT_NE(e.point, 3u);
    EXPECT_NEAR(points[e.point].z, e.truth_m + e.error_m, 1e-3);
  }
}

TEST(ProcessPair, SimulatedPairGivesRangeWithinItsPredictedSigma) {
  const auto scene = wbs::testing_scenes::MarsYardPair(WBS_CONFIG_DIR, 5);  // 1 m
  const Eigen::Isometry3d& truth = scene.truth;
  const auto& frame0 = scene.frame0;
  const auto& frame1 = scene.frame1;
  const wbs::PinholeCamera& camera = scene.camera;
  Eigen::Isometry3d prior = wbs::testing_scenes::WithHeadingError(truth, 1.0);
  const wbs::PairResult pair =
      wbs::ProcessPair(frame0.mono, frame1.mono, camera, {}, prior, wbs::PairPipelineOptions());
  ASSERT_TRUE(pair.ok) << pair.failed_stage << ": " << pair.failure;
  EXPECT_LT(wbs::RotationErrorDeg(pair.motion.T_cam0_cam1, truth), 0.3);
  ASSERT_GT(pair.points.size(), 20000u);
  const wbs::DepthComparison comparison = wbs::CompareToTruthDepth(
      pair.points, pair.rectification.T_cam0_left_rectified, camera, frame0.depth);
  std::cout << "mars_yard 1 m pair at 640x480: " << pair.points.size() << " points, depth error median "
            << 100 * comparison.median_abs_relative << " %, rms " << comparison.rms_m << " m, bias "
            << comparison.bias_m << " m, within 5 % " << comparison.within_5_percent << ", within 3 sigma "
            << comparison.within_3_sigma << "\n";
  for (const auto& bin : comparison.bins) {
    std::cout << "  true depth " << bin.min_depth_m << "-" << bin.max_depth_m << " m: " << bin.count
              << " points, rms " << bin.rms_m << " m, bias " << bin.bias_m << " m, predicted sigma "
              << bin.median_predicted_sigma_m << " m\n";
  }
  EXPECT_GT(comparison.compared, static_cast<int>(pair.points.size() * 0.9));
  // 3-28 m at a 1 m baseline. Measured: median 1.8 %; mismatches on the wall give a long tail
  // (rms 48 m), which the within-5 % fraction bounds.
  EXPECT_LT(comparison.median_abs_relative, 0.03);
  EXPECT_GT(comparison.within_5_percent, 0.85);  // measured 0.95

  // Nothing but the motion when the caller asks for no more.
  const wbs::PairResult motion_only = wbs::ProcessPair(frame0.mono, frame1.mono, camera, {}, prior,
                                                       wbs::PairPipelineOptions(), wbs::PairStages::kMotionOnly);
  EXPECT_TRUE(motion_only.ok);
  EXPECT_TRUE(motion_only.left_rect.empty());

  // On 1 and on 4 OpenCV threads the pair gives the same motion and the same points, bit for
  // bit: a rover's computer may have more cores than the two the figures here come from.
  const int threads = cv::getNumThreads();
  for (int count : {1, 4}) {
    cv::setNumThreads(count);
    const wbs::PairResult again =
        wbs::ProcessPair(frame0.mono, frame1.mono, camera, {}, prior, wbs::PairPipelineOptions());
    cv::setNumThreads(threads);
    ASSERT_TRUE(again.ok) << count << " threads";
    EXPECT_TRUE(again.motion.T_cam0_cam1.matrix() == pair.motion.T_cam0_cam1.matrix()) << count << " threads";
    ASSERT_EQ(again.points.size(), pair.points.size()) << count << " threads";
    size_t differ = 0;
    for (size_t i = 0; i < pair.points.size(); ++i) {
      const wbs::TriangulatedPoint &a = pair.points[i], &b = again.points[i];
      differ += a.x != b.x || a.y != b.y || a.z != b.z || a.range_sigma != b.range_sigma;
    }
    EXPECT_EQ(differ, 0u) << count << " threads";
  }
}

TEST(ProcessPair, BadInputIsNamedByStage) {
  const wbs::PinholeCamera camera = TestCamera();
  const cv::Mat image(768, 1024, CV_8UC1, cv::Scalar(100));
  const Eigen::Isometry3d sideways = Pose({0, 0, 0}, {1, 0, 0});
  wbs::PairResult result = wbs::ProcessPair(image, image, camera, {}, Pose({0, 0, 0}, {0, 0, 0}),
                                            wbs::PairPipelineOptions());
  EXPECT_EQ(result.failed_stage, "input");
  EXPECT_NE(result.failure.find("zero baseline"), std::string::npos);
  result = wbs::ProcessPair(image(cv::Rect(0, 0, 512, 384)).clone(), image, camera, {}, sideways,
                            wbs::PairPipelineOptions());
  EXPECT_EQ(result.failed_stage, "input");
  EXPECT_NE(result.failure.find("512x384"), std::string::npos);
  // A textureless pair fails in motion refinement with its reason.
  result = wbs::ProcessPair(image, image, camera, {}, sideways, wbs::PairPipelineOptions());
  EXPECT_EQ(result.failed_stage, "motion");
  EXPECT_NE(result.failure.find("no features"), std::string::npos) << result.failure;
}

TEST(GyroHistory, IntegratesAConstantRateAndRefusesWithAReason) {
  wbs::GyroOptions options;
  options.max_gap_s = 0.05;
  wbs::GyroHistory gyro(options);
  const Eigen::Vector3d rate(0.01, -0.02, 0.005);  // rad/s
  for (int k = 0; k <= 200; ++k) {
    wbs::GyroSample sample;
    sample.stamp_s = 10.0 + 0.01 * k;
    sample.angular_velocity = rate;
    ASSERT_EQ(gyro.Add(sample), "");
  }
  Eigen::Matrix3d rotation;
  ASSERT_EQ(gyro.Integrate(10.255, 11.755, &rotation), "");
  const Eigen::Matrix3d expected = Eigen::AngleAxisd(rate.norm() * 1.5, rate.normalized()).toRotationMatrix();
  EXPECT_LT((rotation - expected).norm(), 1e-12);
  EXPECT_NE(gyro.Integrate(9.0, 11.0, &rotation).find("do not cover"), std::string::npos);
  EXPECT_EQ(gyro.Integrate(11.0, 12.04, &rotation), "");  // the last sample holds for max_gap_s
  EXPECT_NE(gyro.Integrate(11.0, 12.06, &rotation).find("do not cover"), std::string::npos);
  wbs::GyroSample late;
  late.stamp_s = 12.2;  // a 0.2 s gap
  ASSERT_EQ(gyro.Add(late), "");
  EXPECT_NE(gyro.Integrate(11.5, 12.1, &rotation).find("gap"), std::string::npos);
  wbs::GyroSample bad = late;
  EXPECT_NE(gyro.Add(bad).find("backwards"), std::string::npos);
  bad.stamp_s = 13;
  bad.angular_velocity.x() = NAN;
  EXPECT_NE(gyro.Add(bad).find("not finite"), std::string::npos);
  // sigma = sqrt(noise^2 t + (bias t)^2): 0.005 deg/sqrt(s) and 0.0005 deg/s over 20 s.
  options.planet_rate_deg_per_h = 0;
  EXPECT_NEAR(options.RotationSigmaDeg(20.0), std::sqrt(0.005 * 0.005 * 20 + 0.01 * 0.01), 1e-12);
  // With the planet's rate taken out, a heading error misplaces its horizontal part:
  // 15.041 deg/h cos(60 deg) 20 s = 0.04178 deg, times 2 deg in rad.
  options.planet_rate_deg_per_h = 15.041;
  options.latitude_deg = 60;
  const double misplaced = 15.041 / 3600 * 0.5 * 20 * 2 * M_PI / 180;
  EXPECT_NEAR(options.RotationSigmaDeg(20.0),
              std::sqrt(0.005 * 0.005 * 20 + 0.01 * 0.01 + misplaced * misplaced), 1e-12);
  options.noise_deg_per_sqrt_s = options.bias_deg_per_s = 0;
  EXPECT_NE(options.Check(), "");
}

// A gyro on a turning planet: it measures the rover's rotation plus the planet's. Standing still
// at 34.2 deg N for 20 s, Earth turns it by 0.084 deg; taken out with the attitude, nothing is
// left. Driving a turn, what is left is the turn.
TEST(GyroHistory, ThePlanetsRotationIsTakenOut) {
  wbs::GyroOptions options;
  options.enabled = true;
  EXPECT_NE(options.Check().find("latitude_deg must be set"), std::string::npos) << options.Check();
  options.latitude_deg = 34.2;
  EXPECT_EQ(options.Check(), "");
  const Eigen::Vector3d planet_enu = wbs::PlanetRateEnu(15.041, 34.2);
  EXPECT_NEAR(planet_enu.norm(), 15.041 / 3600 * M_PI / 180, 1e-15);
  EXPECT_NEAR(planet_enu.x(), 0.0, 1e-18);
  EXPECT_NEAR(std::atan2(planet_enu.z(), planet_enu.y()) * 180 / M_PI, 34.2, 1e-9);
  // The IMU: x forward, y left, z up, the rover heading 30 deg from east and turning 0.5 deg/s
  // about its (level) z for 20 s: body rate + planet rate in the body at each instant.
  const double heading0 = 30 * M_PI / 180, turn_rate = 0.5 * M_PI / 180;
  wbs::GyroHistory gyro(options);
  for (int k = 0; k <= 2100; ++k) {
    const double t = 0.01 * k;
    // Over 0.01 s the attitude turns 0.005 deg: the sample's rate is the step's mean.
    const double heading = heading0 + turn_rate * (t + 0.005);
    const Eigen::Matrix3d R_odom_imu = Eigen::AngleAxisd(heading, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    wbs::GyroSample sample;
    sample.stamp_s = 100.0 + t;
    sample.angular_velocity = Eigen::Vector3d(0, 0, turn_rate) + R_odom_imu.transpose() * planet_enu;
    ASSERT_EQ(gyro.Add(sample), "");
  }
  const Eigen::Matrix3d R_odom_imu0 = Eigen::AngleAxisd(heading0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Eigen::Matrix3d inertial, surface;
  ASSERT_EQ(gyro.Integrate(100.0, 120.0, &inertial), "");
  ASSERT_EQ(gyro.IntegrateOverSurface(100.0, 120.0, R_odom_imu0, &surface), "");
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(turn_rate * 20, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const auto angle_deg = [](const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
    return Eigen::AngleAxisd(a.transpose() * b).angle() * 180 / M_PI;
  };
  EXPECT_NEAR(angle_deg(inertial, turn), 15.041 / 3600 * 20, 2e-4);  // left in: 0.084 deg
  EXPECT_LT(angle_deg(surface, turn), 1e-5);                          // taken out
  // The odometry frame turned from ENU: the attitude then says where north is.
  options.odom_x_from_east_deg = 90;  // odom x points north
  const Eigen::Matrix3d R_odom_enu =
      Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_LT((options.PlanetRateInOdom() - R_odom_enu * planet_enu).norm(), 1e-18);
  options.planet_rate_deg_per_h = -1;
  EXPECT_NE(options.Check().find("planet_rate_deg_per_h"), std::string::npos);
}

// A gyro prior weighted by its sigma holds yaw where the images alone cannot: the motion stays
// within a few sigma of an accurate prior, and the prior's sigma is what limits it.
TEST(RefineMotion, AGyroPriorOfAFewThousandthsOfADegreeIsKept) {
  const auto scene = wbs::testing_scenes::MarsYardPair(WBS_CONFIG_DIR, 5);
  Eigen::Isometry3d prior = scene.truth;
  prior.translation() = Eigen::AngleAxisd(1.0 * M_PI / 180, Eigen::Vector3d::UnitY()) * scene.truth.translation() * 1.03;
  prior.linear() = Eigen::AngleAxisd(0.002 * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix() * scene.truth.linear();
  wbs::MotionOptions options;
  options.bundle.prior_rotation_sigma_deg = 0.003;  // a gyro over 20 s at 0.0005 deg/s of bias
  const wbs::MotionResult result = wbs::RefineMotion(scene.frame0.mono, scene.frame1.mono, scene.camera, prior, options);
  ASSERT_TRUE(result.ok) << result.diagnostics.failure;
  const double error = wbs::RotationErrorDeg(result.T_cam0_cam1, scene.truth);
  std::cout << "mars_yard 1 m with a 0.003 deg gyro prior 0.002 deg off: rotation error " << error << " deg\n";
  EXPECT_LT(error, 0.006);
}

// A rotation prior counts for what its sigma says. The bundle scales its covariance by the
// residual it measures (matches fit to a few hundredths of a px, not to match_sigma_px), so the
// prior is weighed in that unit too: the stated posterior is the images' covariance combined with
// the prior's, (C^-1 + I / sigma^2)^-1. Weighed against match_sigma_px instead, a prior counted
// about a hundred times its weight and its stated sigma came out ten times too small.
TEST(RefineMotion, ARotationPriorCountsAsMuchAsItsSigmaSays) {
  const auto scene = wbs::testing_scenes::MarsYardPair(WBS_CONFIG_DIR, 5);
  const Eigen::Isometry3d prior = wbs::testing_scenes::WithHeadingError(scene.truth, 1.0);
  wbs::MotionOptions options;
  const wbs::MotionResult images = wbs::RefineMotion(scene.frame0.mono, scene.frame1.mono, scene.camera, prior, options);
  ASSERT_TRUE(images.ok) << images.diagnostics.failure;
  const Eigen::Matrix3d image_rotation = images.covariance.topLeftCorner<3, 3>();
  ASSERT_TRUE(image_rotation.allFinite());
  // A prior as strong as the images on their weakest rotation axis.
  const double sigma_rad = std::sqrt(image_rotation.diagonal().maxCoeff());
  options.bundle.prior_rotation_sigma_deg = sigma_rad * 180 / M_PI;
  Eigen::Isometry3d gyro_prior = prior;
  gyro_prior.linear() = scene.truth.linear();
  const wbs::MotionResult both =
      wbs::RefineMotion(scene.frame0.mono, scene.frame1.mono, scene.camera, gyro_prior, options);
  ASSERT_TRUE(both.ok) << both.diagnostics.failure;
  const Eigen::Matrix3d expected =
      (image_rotation.inverse() + Eigen::Matrix3d::Identity() / (sigma_rad * sigma_rad)).inverse();
  for (int axis = 0; axis < 3; ++axis) {
    const double ratio = std::sqrt(both.covariance(axis, axis) / expected(axis, axis));
    std::cout << "rotation axis " << axis << ": images " << std::sqrt(image_rotation(axis, axis)) * 180 / M_PI
              << " deg, prior " << sigma_rad * 180 / M_PI << " deg, stated "
              << std::sqrt(both.covariance(axis, axis)) * 180 / M_PI << " deg, expected "
              << std::sqrt(expected(axis, axis)) * 180 / M_PI << " deg (ratio " << ratio << ")\n";
    EXPECT_GT(ratio, 0.75) << axis;
    EXPECT_LT(ratio, 1.33) << axis;
  }
}

// A wide baseline on a wide image asks for more than the 2048 disparities a matcher searches:
// the range keeps its far end and gives up the nearest, so the published max_disparity is the
// searched one (ProcessPair sets num_disparities from it).
TEST(ProcessPair, TheSearchedRangeNeverExceedsWhatTheMatcherSearches) {
  wbs::Rectification rectification;
  rectification.K_rectified = Eigen::Matrix3d::Identity();
  rectification.K_rectified(0, 0) = rectification.K_rectified(1, 1) = 1000;
  rectification.baseline_m = 10;  // f B = 10000 px m: 3334 px at the 3 m minimum depth
  wbs::PairPipelineOptions options;
  options.min_depth_m = 3;
  options.max_depth_m = 5000;  // the far end: floor(10000 / 5000) = 2 px
  const wbs::DisparityRange range = wbs::SearchedDisparities(rectification, 8192, {}, options);
  ASSERT_EQ(range.problem, "");
  EXPECT_EQ(range.min, 2);
  EXPECT_EQ(range.max - range.min + 1, wbs::kMaxSearchedDisparities);
  // Within the bound nothing changes: 1024 px wide, half of it searched.
  const wbs::DisparityRange narrow = wbs::SearchedDisparities(rectification, 1024, {}, options);
  EXPECT_EQ(narrow.max, 512);
}

// range.from_sparse_matches narrows the search to the bundle's inlier disparities; without
// enough matches the depth range stands. On mars_yard features cover the scene, so the true
// disparities of the cloud's pixels stay inside the narrowed range.
TEST(ProcessPair, SparseMatchesNarrowTheSearchedDisparities) {
  const auto scene = wbs::testing_scenes::MarsYardPair(WBS_CONFIG_DIR, 5);  // 1 m
  const Eigen::Isometry3d prior = wbs::testing_scenes::WithHeadingError(scene.truth, 1.0);
  wbs::PairPipelineOptions options;
  const wbs::PairResult full = wbs::ProcessPair(scene.frame0.mono, scene.frame1.mono, scene.camera,
                                                {}, prior, options, wbs::PairStages::kRectify);
  ASSERT_TRUE(full.ok) << full.failure;
  const wbs::DisparityRange depth_range =
      wbs::SearchedDisparities(full.rectification, scene.camera.width, {}, options);
  EXPECT_FALSE(depth_range.from_matches);
  options.from_sparse_matches = true;
  const wbs::DisparityRange narrowed = wbs::SearchedDisparities(
      full.rectification, scene.camera.width, full.motion.matches, options);
  ASSERT_TRUE(narrowed.from_matches);
  std::cout << "searched disparities " << depth_range.min << ".." << depth_range.max << " px, from "
            << full.motion.matches.size() << " matches " << narrowed.min << ".." << narrowed.max
            << " px\n";
  EXPECT_GE(narrowed.min, depth_range.min);
  EXPECT_LE(narrowed.max, depth_range.max);
  EXPECT_LT(narrowed.max - narrowed.min, depth_range.max - depth_range.min);
  const wbs::PairResult pair =
      wbs::ProcessPair(scene.frame0.mono, scene.frame1.mono, scene.camera, {}, prior, options);
  ASSERT_TRUE(pair.ok) << pair.failure;
  EXPECT_TRUE(pair.disparity_range_from_matches);
  EXPECT_EQ(pair.min_disparity, narrowed.min);
  EXPECT_EQ(pair.max_disparity, narrowed.max);
  // The true disparity f B / Z of the cloud's pixels lies inside the narrowed range: the true
  // point on camera 0's ray through the estimate (the left view is camera 0 in this pair).
  ASSERT_FALSE(pair.rectification.swapped);
  const double fB = pair.rectification.K_rectified(0, 0) * pair.rectification.baseline_m;
  const Eigen::Isometry3d& cam0_rect = pair.rectification.T_cam0_left_rectified;
  int inside = 0, compared = 0;
  for (const wbs::TriangulatedPoint& point : pair.points) {
    const Eigen::Vector3d in_cam0 = cam0_rect * Eigen::Vector3d(point.x, point.y, point.z);
    const Eigen::Vector3d pixel = scene.camera.K() * in_cam0;
    const double truth_depth =
        wbs::SampleTruthDepth(scene.frame0.depth, pixel.x() / pixel.z(), pixel.y() / pixel.z());
    if (!std::isfinite(truth_depth)) continue;
    const Eigen::Vector3d truth_rect =
        cam0_rect.inverse() * (in_cam0 * (truth_depth / in_cam0.z()));
    const double truth_disparity = fB / truth_rect.z();
    ++compared;
    inside += truth_disparity >= narrowed.min - 1 && truth_disparity <= narrowed.max + 1;
  }
  ASSERT_GT(compared, 10000);
  EXPECT_GT(static_cast<double>(inside) / compared, 0.99);
}

// With bundle.require_convergence false a motion may come without a covariance. Its NaN must not
// reach range_sigma: the motion term is left out and the result says so, or the pair is refused.
TEST(ProcessPair, AnUnknownMotionCovarianceIsLeftOutAndSaidOrRefused) {
  const auto scene = wbs::testing_scenes::MarsYardPair(WBS_CONFIG_DIR, 5);  // 1 m
  wbs::MotionResult motion;
  motion.ok = true;
  motion.T_cam0_cam1 = scene.truth;  // covariance: NaN, as an unconverged bundle leaves it
  ASSERT_FALSE(motion.covariance.allFinite());
  wbs::PairPipelineOptions options;
  const wbs::PairResult pair =
      wbs::ProcessPairWithMotion(scene.frame0.mono, scene.frame1.mono, scene.camera, {}, motion, options);
  ASSERT_TRUE(pair.ok) << pair.failed_stage << ": " << pair.failure;
  EXPECT_FALSE(pair.uncertainty.has_motion_term);
  EXPECT_NE(pair.uncertainty_note.find("matching and baseline terms only"), std::string::npos)
      << pair.uncertainty_note;
  ASSERT_GT(pair.points.size(), 20000u);
  int finite = 0;
  for (const wbs::TriangulatedPoint& point : pair.points) {
    finite += std::isfinite(point.range_sigma) && point.range_sigma >= point.range_sigma_matching;
  }
  EXPECT_EQ(finite, static_cast<int>(pair.points.size()));
  // A known covariance leaves no note.
  motion.covariance.setZero();
  EXPECT_EQ(wbs::ProcessPairWithMotion(scene.frame0.mono, scene.frame1.mono, scene.camera, {}, motion, options,
                                       wbs::PairStages::kRectify)
                .uncertainty_note,
            "");
  motion.covariance.setConstant(NAN);
  options.triangulation.unknown_motion_covariance = "refuse";
  const wbs::PairResult refused =
      wbs::ProcessPairWithMotion(scene.frame0.mono, scene.frame1.mono, scene.camera, {}, motion, options);
  EXPECT_FALSE(refused.ok);
  EXPECT_EQ(refused.failed_stage, "motion");
  EXPECT_NE(refused.failure.find("unknown_motion_covariance is refuse"), std::string::npos) << refused.failure;
  options.triangulation.unknown_motion_covariance = "drop";
  EXPECT_NE(options.Check().find("unknown_motion_covariance"), std::string::npos);
}

// Camera 1 left of camera 0: the left rectified view is camera 1's, yet the cloud is placed
// through camera 0's odometry pose and the refined motion (CloudFrameInOdom). Undoing camera 1's
// odometry pose instead, as the evaluation once did, brings the prior's error back in.
TEST(ProcessPair, ASwappedPairsCloudIsPlacedAndEvaluatedThroughCameraZero) {
  const auto scene = wbs::testing_scenes::MarsYardPair(WBS_CONFIG_DIR, 5);
  // Played backwards: camera 0 is frame 5, camera 1 frame 0, which lies to its left.
  const Eigen::Isometry3d truth = scene.truth.inverse();
  Eigen::Isometry3d odometry = wbs::testing_scenes::WithHeadingError(truth, 1.0);
  odometry.linear() = Eigen::AngleAxisd(0.7 * M_PI / 180, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                      odometry.linear();  // and a pitch error: the prior's 0.5-1 deg
  const wbs::PairResult pair = wbs::ProcessPair(scene.frame1.mono, scene.frame0.mono, scene.camera, {},
                                                odometry, wbs::PairPipelineOptions());
  ASSERT_TRUE(pair.ok) << pair.failed_stage << ": " << pair.failure;
  ASSERT_TRUE(pair.rectification.swapped);
  Eigen::Isometry3d T_odom_cam0 = Eigen::Isometry3d::Identity();
  T_odom_cam0.translation() = Eigen::Vector3d(12, -3, 1.5);
  T_odom_cam0.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Isometry3d T_odom_cam1 = T_odom_cam0 * odometry;  // what the odometry says
  const Eigen::Isometry3d T_odom_cloud = wbs::CloudFrameInOdom(T_odom_cam0, pair.rectification);
  std::vector<wbs::TriangulatedPoint> in_odom = pair.points;
  for (wbs::TriangulatedPoint& point : in_odom) {
    const Eigen::Vector3d p = T_odom_cloud * Eigen::Vector3d(point.x, point.y, point.z);
    point.x = static_cast<float>(p.x());
    point.y = static_cast<float>(p.y());
    point.z = static_cast<float>(p.z());
  }
  const wbs::DepthComparison through_camera0 =
      wbs::CompareToTruthDepth(in_odom, T_odom_cam0.inverse(), scene.camera, scene.frame1.depth);
  const wbs::DepthComparison through_camera1_odometry =
      wbs::CompareToTruthDepth(in_odom, T_odom_cam1.inverse(), scene.camera, scene.frame0.depth);
  std::cout << "swapped pair: median depth error through camera 0 "
            << 100 * through_camera0.median_abs_relative << " %, through camera 1's odometry "
            << 100 * through_camera1_odometry.median_abs_relative << " %; within 5 % "
            << through_camera0.within_5_percent << " and " << through_camera1_odometry.within_5_percent
            << "; bias " << through_camera0.bias_m << " and " << through_camera1_odometry.bias_m << " m; within 3 sigma "
            << through_camera0.within_3_sigma << " and " << through_camera1_odometry.within_3_sigma << "\n";
  ASSERT_GT(through_camera0.compared, 20000);
  // Measured: median 2.2 %, 0.994 within 5 %; through camera 1's odometry 0.78 within 5 %.
  EXPECT_LT(through_camera0.median_abs_relative, 0.03);  // as the unswapped pair's
  EXPECT_GT(through_camera0.within_5_percent, 0.97);
  EXPECT_LT(through_camera1_odometry.within_5_percent, 0.9);
}

namespace {
// `image` as a camera with plumb-bob `distortion` would see it: each distorted pixel samples the
// undistorted image at its ideal position.
cv::Mat Distorted(const cv::Mat& image, const wbs::PinholeCamera& camera, const std::vector<double>& distortion) {
  cv::Mat K;
  cv::eigen2cv(camera.K(), K);
  std::vector<cv::Point2f> pixels, ideal;
  for (int v = 0; v < image.rows; ++v) {
    for (int u = 0; u < image.cols; ++u) pixels.emplace_back(u, v);
  }
  cv::undistortPoints(pixels, ideal, K, distortion, cv::noArray(), K);
  cv::Mat map(image.size(), CV_32FC2);
  for (int v = 0; v < image.rows; ++v) {
    for (int u = 0; u < image.cols; ++u) map.at<cv::Vec2f>(v, u) = {ideal[v * image.cols + u].x, ideal[v * image.cols + u].y};
  }
  cv::Mat out;
  cv::remap(image, out, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  return out;
}
}  // namespace

// pyrDown's pixel i is centred on the original's 2i: a spot at (u, v) lands at (u / 2, v / 2),
// and so must the principal point. The distortion coefficients stay.
TEST(HalveToFit, HalvesTheCameraAboutPyrDownsPixelCentres) {
  cv::Mat image(480, 640, CV_8UC1, cv::Scalar(0));
  cv::circle(image, {401, 157}, 6, cv::Scalar(255), cv::FILLED);
  wbs::PinholeCamera camera = TestCamera();
  camera.width = 640;
  camera.height = 480;
  const wbs::PinholeCamera full = camera;
  cv::Mat gray = image;
  EXPECT_EQ(wbs::HalveToFit(&gray, &camera, 640 * 480 / 3.0), 1);
  EXPECT_EQ(gray.size(), cv::Size(320, 240));
  EXPECT_EQ(camera.width, 320);
  EXPECT_DOUBLE_EQ(camera.fx, full.fx / 2);
  EXPECT_DOUBLE_EQ(camera.cx, full.cx / 2);
  EXPECT_DOUBLE_EQ(camera.cy, full.cy / 2);
  const cv::Moments m = cv::moments(gray);
  EXPECT_NEAR(m.m10 / m.m00, 401 / 2.0, 0.02);
  EXPECT_NEAR(m.m01 / m.m00, 157 / 2.0, 0.02);
  EXPECT_EQ(wbs::HalveToFit(&gray, &camera, 1e9), 0);  // it fits: nothing changes
  EXPECT_EQ(camera.width, 320);
}

// Uncorrected radial distortion looks like yaw. A distorted camera's pair gives the same motion
// at full size and halved (HalveToFit, the coefficients kept); dropping them, as the nodelet once
// did on downscale, does not.
TEST(ProcessPair, ADistortedCameraGivesTheSameMotionAtFullAndHalfSize) {
  const auto scene = wbs::testing_scenes::MarsYardPair(WBS_CONFIG_DIR, 5);
  const std::vector<double> distortion = {-0.2, 0.05, 0.0005, -0.0003, 0.0};
  const cv::Mat frame0 = Distorted(scene.frame0.mono, scene.camera, distortion);
  const cv::Mat frame1 = Distorted(scene.frame1.mono, scene.camera, distortion);
  const Eigen::Isometry3d prior = wbs::testing_scenes::WithHeadingError(scene.truth, 1.0);
  auto rotation_error = [&](cv::Mat gray0, cv::Mat gray1, double max_pixels, const std::vector<double>& kept) {
    wbs::PinholeCamera camera = scene.camera, camera1 = scene.camera;
    wbs::HalveToFit(&gray0, &camera, max_pixels);
    wbs::HalveToFit(&gray1, &camera1, max_pixels);
    const wbs::PairResult pair = wbs::ProcessPair(gray0, gray1, camera, kept, prior, wbs::PairPipelineOptions(),
                                                  wbs::PairStages::kRectify);
    EXPECT_TRUE(pair.ok) << pair.failed_stage << ": " << pair.failure;
    return pair.ok ? wbs::RotationErrorDeg(pair.motion.T_cam0_cam1, scene.truth) : 180.0;
  };
  const double full = rotation_error(frame0, frame1, 1e9, distortion);
  const double half = rotation_error(frame0, frame1, 640 * 480 / 2.0, distortion);
  const double half_dropped = rotation_error(frame0, frame1, 640 * 480 / 2.0, {});
  std::cout << "distorted camera: rotation error full size " << full << " deg, halved " << half
            << " deg, halved without the distortion " << half_dropped << " deg\n";
  // Measured 0.026, 0.021 and 3.0 deg (ProcessPair threw on any distorted camera before:
  // cv::undistort into its own input).
  EXPECT_LT(full, 0.05);
  EXPECT_LT(half, 0.05);
  EXPECT_GT(half_dropped, 1.0);
}

// The motion's stated covariance is a promise from both sides: over 12 seeded mars_yard pairs at
// the scenario's 1024x768 the rotation's error on the rectified axes, divided by its stated
// sigma, has an RMS near 1 (pooled over the three axes: too small a sigma gives > 1.3, an
// inflated one < 0.7). Measured 0.91. At 640x480 the same pairs give 1.56: where pixels are
// coarse, errors the residual does not show (rendering, interpolation) weigh more.
TEST(RefineMotion, TheStatedRotationSigmaMatchesTheErrorFromBothSides) {
  std::vector<double> z;
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    const auto scene = wbs::testing_scenes::MarsYardPair(WBS_CONFIG_DIR, 5, seed, true);  // 1 m
    const Eigen::Isometry3d prior =
        wbs::testing_scenes::WithHeadingError(scene.truth, seed % 2 ? 1.0 : -0.7);
    const wbs::PairResult pair = wbs::ProcessPair(scene.frame0.mono, scene.frame1.mono, scene.camera, {},
                                                  prior, wbs::PairPipelineOptions(), wbs::PairStages::kRectify);
    ASSERT_TRUE(pair.ok) << "seed " << seed << ": " << pair.failed_stage << ": " << pair.failure;
    const Eigen::Matrix<double, 5, 1> error = wbs::RectifiedMotionError(pair.rectification, scene.truth);
    const Eigen::Matrix<double, 5, 5> covariance =
        wbs::RectifiedMotionCovariance(pair.rectification, pair.motion.T_cam0_cam1, pair.motion.covariance);
    std::cout << "seed " << seed << ": rotation error / sigma (x, y = yaw, z)";
    for (int k = 0; k < 3; ++k) {
      ASSERT_GT(covariance(k, k), 0) << "seed " << seed;
      z.push_back(error(k) / std::sqrt(covariance(k, k)));
      std::cout << " " << z.back();
    }
    std::cout << "\n";
  }
  double squares = 0;
  for (double value : z) squares += value * value;
  const double rms = std::sqrt(squares / z.size());
  std::cout << "rotation error / stated sigma, RMS over " << z.size() << " axis-pairs: " << rms << "\n";
  EXPECT_GT(rms, 0.7);
  EXPECT_LT(rms, 1.3);
}

TEST(ProcessPair, ARotatedRectificationsFillEdgeIsNotMatched) {
  // crater's 5 m pair on its 60 m arc turns the views 4.8 deg: the rectified views' fill edges
  // slant across the near ground, and the two edges match each other 10x too far.
  const auto scene = wbs::testing_scenes::ScenarioPair(WBS_CONFIG_DIR, "crater", 0, 5, 4, false);
  const wbs::PairResult refined = wbs::ProcessPair(scene.frame0.mono, scene.frame1.mono, scene.camera, {},
                                                   scene.truth, wbs::PairPipelineOptions(), wbs::PairStages::kMotionOnly);
  ASSERT_TRUE(refined.ok) << refined.failed_stage << ": " << refined.failure;
  struct Bands {
    wbs::DepthBandFigures near, far;
    int dropped = 0;
  };
  auto bands_with_margin = [&](int margin_px) {  // < 0: the product's default
    wbs::PairPipelineOptions options;
    if (margin_px >= 0) options.dense.view_border_margin_px = margin_px;
    const wbs::PairResult pair = wbs::ProcessPairWithMotion(scene.frame0.mono, scene.frame1.mono, scene.camera, {},
                                                            refined.motion, options);
    EXPECT_TRUE(pair.ok) << pair.failed_stage << ": " << pair.failure;
    const std::vector<wbs::DepthError> errors = wbs::TruthDepthErrors(
        pair.points, pair.rectification.T_cam0_left_rectified, scene.camera, scene.frame0.depth);
    return Bands{wbs::SummariseDepthBand(errors, 3, 30), wbs::SummariseDepthBand(errors, 300, 1000),
                 pair.disparity.pruned_view_border};
  };
  const Bands without = bands_with_margin(0), with = bands_with_margin(-1);
  std::cout << "crater 5 m, 3-30 m: without the fill test " << without.near.count << " points, "
            << without.near.beyond_5_sigma << " beyond 5 sigma; with it " << with.near.count << ", "
            << with.near.beyond_5_sigma << " (" << with.dropped << " dropped); 300-1000 m " << without.far.count
            << " -> " << with.far.count << "\n";
  EXPECT_EQ(without.dropped, 0);
  // Measured: 3 454 points, 0.25 beyond 5 sigma; with it 2 596, none.
  EXPECT_GT(without.near.beyond_5_sigma, 0.1);
  EXPECT_LT(with.near.beyond_5_sigma, 0.02);
  // What it drops near the rover is the mismatched part, and it costs the far rim little.
  EXPECT_GT(with.near.count, (1 - without.near.beyond_5_sigma - 0.03) * without.near.count);
  EXPECT_GT(with.far.count, 0.98 * without.far.count);
}
