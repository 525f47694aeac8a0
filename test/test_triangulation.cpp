#include "wide_baseline_stereo/stereo/geometry/triangulation.h"
#include "wide_baseline_stereo/stereo/geometry/triangulation_pcl.h"

#include <gtest/gtest.h>
#include <pcl/io/ply_io.h>

#include <cmath>

namespace wbs = wide_baseline_stereo;

TEST(Triangulation, DepthAndRangeSigmaFromDisparity) {
  cv::Mat disparity(20, 30, CV_32F, cv::Scalar(10.0f));
  disparity.at<float>(0, 0) = std::nanf("");
  disparity.at<float>(0, 1) = 0.2f;  // below min_disparity_px
  const cv::Mat sigma(20, 30, CV_32F, cv::Scalar(0.1f));
  const cv::Mat image(20, 30, CV_8UC1, cv::Scalar(77));
  // f = 500 px, B = 0.5 m: Z = f B / d = 25 m, sigma_Z = Z^2 sigma_d / (f B) = 0.25 m.
  Eigen::Matrix3d K;
  K << 500, 0, 14.5, 0, 500, 9.5, 0, 0, 1;
  const auto points =
      wbs::Triangulate(disparity, sigma, image, K, 0.5, wbs::TriangulationOptions());
  ASSERT_EQ(points.size(), 20u * 30u - 2u);
  for (const auto& p : points) {
    EXPECT_FLOAT_EQ(p.z, 25.0f);
    // range_sigma is along the ray: sigma_Z |p| / Z.
    const float along = std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z) / p.z;
    EXPECT_FLOAT_EQ(p.range_sigma, 0.25f * along);
    EXPECT_FLOAT_EQ(p.range_sigma_matching, 0.25f * along);
    EXPECT_FLOAT_EQ(p.intensity, 77.0f);
  }
  // The pixel (u, v) = (29, 19) sees x = (29 - 14.5) Z / f.
  EXPECT_FLOAT_EQ(points.back().x, static_cast<float>(14.5 * 25.0 / 500.0));
  EXPECT_FLOAT_EQ(points.back().y, static_cast<float>(9.5 * 25.0 / 500.0));
  wbs::TriangulationOptions near_only;
  near_only.max_range_m = 20.0;
  EXPECT_TRUE(wbs::Triangulate(disparity, sigma, image, K, 0.5, near_only).empty());
}

TEST(Triangulation, PlyRoundTripThroughPcl) {
  std::vector<wbs::TriangulatedPoint> points(3);
  for (int i = 0; i < 3; ++i) {
    points[i].x = static_cast<float>(i);
    points[i].z = 10.0f + i;
    points[i].intensity = 100.0f + i;
    points[i].range_sigma = 0.5f * i;
  }
  const std::string path = std::string(WBS_TEST_OUT) + "/points.ply";
  ASSERT_TRUE(wbs::WritePly(path, points));
  pcl::PointCloud<wbs::PointXYZIRangeSigma> cloud;
  ASSERT_EQ(pcl::io::loadPLYFile(path, cloud), 0);
  ASSERT_EQ(cloud.size(), 3u);
  EXPECT_FLOAT_EQ(cloud[2].z, 12.0f);
  EXPECT_FLOAT_EQ(cloud[2].intensity, 102.0f);
  EXPECT_FLOAT_EQ(cloud[2].range_sigma, 1.0f);
  EXPECT_FALSE(wbs::WritePly(path, {}));
}

// Down an image column terrain only comes nearer: what is farther than half the nearest terrain
// above it goes, the rest stays, and one wrong block above does not decide for the column.
TEST(Triangulation, DisparitiesFartherThanTheTerrainAboveAreDropped) {
  cv::Mat disparity(160, 96, CV_32F), sigma(160, 96, CV_32F, cv::Scalar(0.1f));
  for (int y = 0; y < disparity.rows; ++y)
    for (int x = 0; x < disparity.cols; ++x) disparity.at<float>(y, x) = 20.0f + y;  // ground
  disparity.rowRange(0, 16).setTo(NAN);                                             // sky
  // The bottom rows: ground nearer than the searched range, matched 10x too far.
  disparity(cv::Rect(0, 144, 48, 16)).setTo(17.0f);
  // A lone block of too-large disparity higher up, in column block 9 only.
  disparity(cv::Rect(72, 40, 8, 8)).setTo(400.0f);
  cv::Mat before = disparity.clone();
  const int dropped = wbs::DropFartherThanTerrainAbove(0.5, &disparity, &sigma);
  EXPECT_EQ(dropped, 48 * 16);
  for (int y = 0; y < disparity.rows; ++y) {
    for (int x = 0; x < disparity.cols; ++x) {
      const bool wrong = y >= 144 && x < 48;
      EXPECT_EQ(std::isnan(disparity.at<float>(y, x)), wrong || y < 16) << x << ", " << y;
      EXPECT_EQ(std::isnan(sigma.at<float>(y, x)), wrong) << x << ", " << y;
    }
  }
  // Off, nothing moves.
  EXPECT_EQ(wbs::DropFartherThanTerrainAbove(0.0, &before, nullptr), 0);
  wbs::TriangulationOptions options;
  options.terrain_order_ratio = 1.0;
  EXPECT_NE(options.Check().find("terrain_order_ratio"), std::string::npos);
}

// A disparity whose sigma from the matching and the motion exceeds the fraction of it goes: the
// yaw's share at the principal point is f sigma_yaw (d = x_l - x_r, the right view turning by
// sigma_yaw moves x_r by f (1 + u_r^2) of it).
TEST(Triangulation, DisparitiesTooUncertainForAGaussianRangeAreDropped) {
  Eigen::Matrix3d K;
  K << 500, 0, 14.5, 0, 500, 9.5, 0, 0, 1;
  cv::Mat disparity(20, 30, CV_32F, cv::Scalar(10.0f));
  cv::Mat sigma(20, 30, CV_32F, cv::Scalar(0.1f));
  for (int v = 0; v < 20; ++v) disparity.at<float>(v, 29) = 4.0f;  // a far column
  disparity.at<float>(5, 5) = std::nanf("");
  wbs::PairUncertainty uncertainty;
  uncertainty.motion_covariance.setZero();
  const double yaw_std_rad = 1.0 / 500;  // 1 px of disparity
  uncertainty.motion_covariance(1, 1) = yaw_std_rad * yaw_std_rad;
  // sqrt(0.1^2 + 1^2 (1 + u_r^2)^2) against 0.2 d: the far column's 1.0 px > 0.8 px goes, the
  // 10 px ones' 1.0 px < 2 px stay.
  cv::Mat kept_disparity = disparity.clone(), kept_sigma = sigma.clone();
  EXPECT_EQ(wbs::DropUncertainDisparities(0.2, K, uncertainty, &kept_disparity, &kept_sigma), 20);
  for (int v = 0; v < 20; ++v) {
    EXPECT_TRUE(std::isnan(kept_disparity.at<float>(v, 29)) && std::isnan(kept_sigma.at<float>(v, 29)));
    EXPECT_FLOAT_EQ(kept_disparity.at<float>(v, 28), 10.0f);
  }
  // Off at 0; and the matching's sigma alone counts too.
  cv::Mat untouched = disparity.clone();
  EXPECT_EQ(wbs::DropUncertainDisparities(0.0, K, uncertainty, &untouched, &kept_sigma), 0);
  uncertainty.motion_covariance.setZero();
  cv::Mat noisy_sigma(20, 30, CV_32F, cv::Scalar(2.5f));
  cv::Mat noisy = disparity.clone();
  EXPECT_EQ(wbs::DropUncertainDisparities(0.2, K, uncertainty, &noisy, &noisy_sigma), 20 * 30 - 1);
}
