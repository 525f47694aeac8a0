#include "wide_baseline_stereo/stereo/geometry/rectification.h"

#include "test_geometry.h"

#include <gtest/gtest.h>

#include <random>

namespace wbs = wide_baseline_stereo;
using wbs::testing_geometry::Pose;

namespace {

wbs::PinholeCamera Camera() { return wbs::testing_geometry::TestCamera(800.0); }

Eigen::Vector2d Apply(const Eigen::Matrix3d& H, const Eigen::Vector2d& p) {
  const Eigen::Vector3d q = H * Eigen::Vector3d(p.x(), p.y(), 1.0);
  return q.head<2>() / q.z();
}

}  // namespace

TEST(Rectification, PureSidewaysTranslationIsTheIdentity) {
  const wbs::Rectification r =
      wbs::Rectify(Camera(), {}, Pose({0, 0, 0}, {0.5, 0, 0}), wbs::RectifyOptions());
  ASSERT_TRUE(r.ok) << r.refusal;
  EXPECT_FALSE(r.swapped);
  EXPECT_LT((r.homography[0] - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  EXPECT_LT((r.homography[1] - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  for (int y = 0; y < 768; y += 97) {
    for (int x = 0; x < 1024; x += 101) {
      EXPECT_NEAR(r.map_x[0].at<float>(y, x), x, 1e-3);
      EXPECT_NEAR(r.map_y[1].at<float>(y, x), y, 1e-3);
    }
  }
  EXPECT_DOUBLE_EQ(r.baseline_m, 0.5);
}

TEST(Rectification, ExactPosesPutCorrespondencesOnOneRow) {
  std::mt19937_64 random(7);
  std::uniform_real_distribution<double> u(0, 1024), v(0, 768), depth(3, 500);
  const wbs::PinholeCamera camera = Camera();
  for (const bool to_the_left : {false, true}) {
    const Eigen::Isometry3d T = Pose({1.5, -4.0, 2.0}, {to_the_left ? -2.0 : 2.0, 0.15, 0.4});
    const wbs::Rectification r = wbs::Rectify(camera, {}, T, wbs::RectifyOptions());
    ASSERT_TRUE(r.ok) << r.refusal;
    EXPECT_EQ(r.swapped, to_the_left);
    const Eigen::Matrix3d K = camera.K();
    int tested = 0;
    double worst = 0;
    for (int k = 0; k < 2000; ++k) {
      const double z = depth(random);
      const Eigen::Vector3d p0 = z * K.inverse() * Eigen::Vector3d(u(random), v(random), 1.0);
      const Eigen::Vector3d p1 = T.inverse() * p0;
      if (p1.z() < 0.5) continue;
      const Eigen::Vector2d x0 = (K * p0 / p0.z()).head<2>(), x1 = (K * p1 / p1.z()).head<2>();
      const Eigen::Vector2d left = Apply(r.homography[0], r.swapped ? x1 : x0);
      const Eigen::Vector2d right = Apply(r.homography[1], r.swapped ? x0 : x1);
      worst = std::max(worst, std::abs(left.y() - right.y()));
      // d = x_left - x_right = f B / Z_rect > 0 (index 0 is the left view, camera 1 if swapped).
      const Eigen::Vector3d in_rect = r.rectified_from_camera[0] * (r.swapped ? p1 : p0);
      EXPECT_NEAR(left.x() - right.x(), r.K_rectified(0, 0) * r.baseline_m / in_rect.z(), 1e-6);
      ++tested;
    }
    ASSERT_GT(tested, 1000);
    EXPECT_LT(worst, 0.05) << "px";
  }
}

// The rectification made from the estimate, the views really at a slightly different motion:
// the disparity measured at each left pixel moves by DisparityMotionJacobian times
// RectifiedMotionError, to first order.
TEST(Rectification, DisparityMotionJacobianPredictsTheShiftOfAWrongMotion) {
  std::mt19937_64 random(11);
  std::uniform_real_distribution<double> u(0, 1024), v(0, 768), inverse_depth(1.0 / 3000, 1.0 / 5);
  const wbs::PinholeCamera camera = Camera();
  const Eigen::Matrix3d K = camera.K();
  for (const bool to_the_left : {false, true}) {
    const Eigen::Isometry3d estimate =
        Pose({1.5, -4.0, 2.0}, {to_the_left ? -2.0 : 2.0, 0.15, 0.4});
    const wbs::Rectification r = wbs::Rectify(camera, {}, estimate, wbs::RectifyOptions());
    ASSERT_TRUE(r.ok) << r.refusal;
    EXPECT_LT(wbs::RectifiedMotionError(r, estimate).norm(), 1e-12);
    Eigen::Matrix<double, 5, 1> delta;
    delta << 2e-4, -3e-4, 1.5e-4, 4e-4, -2e-4;  // about 0.02 deg and 0.02 deg of direction
    const Eigen::Isometry3d actual = wbs::PerturbMotion(estimate, delta);
    const Eigen::Matrix<double, 5, 1> error = wbs::RectifiedMotionError(r, actual);
    EXPECT_GT(error.head<3>().norm(), 1e-4);
    int tested = 0;
    double worst = 0, largest_shift = 0;
    for (int k = 0; k < 2000; ++k) {
      // A point seen by the left view at (x, y) and depth Z in its rectified frame.
      const double x = u(random), y = v(random), z = 1.0 / inverse_depth(random);
      const Eigen::Vector3d in_rect = z * r.K_rectified.inverse() * Eigen::Vector3d(x, y, 1.0);
      const Eigen::Vector3d in_left = r.rectified_from_camera[0].transpose() * in_rect;
      // Where the right view, at the actual motion, sees it; then through the rectification made.
      const Eigen::Isometry3d T_left_right = r.swapped ? actual.inverse() : actual;
      const Eigen::Vector3d in_right = T_left_right.inverse() * in_left;
      if (in_right.z() < 0.5) continue;
      const Eigen::Vector2d right = Apply(r.homography[1], (K * in_right / in_right.z()).head<2>());
      const double d_nominal = r.K_rectified(0, 0) * r.baseline_m / z;
      const double shift = (x - right.x()) - d_nominal;
      const double predicted =
          (wbs::DisparityMotionJacobian(r.K_rectified, x, y, d_nominal) * error)(0, 0);
      worst = std::max(worst, std::abs(shift - predicted));
      largest_shift = std::max(largest_shift, std::abs(shift));
      ++tested;
    }
    ASSERT_GT(tested, 1000);
    EXPECT_GT(largest_shift, 0.3) << "px: the perturbation must matter";
    EXPECT_LT(worst, 0.02 * largest_shift) << "px: first order";
  }
}

TEST(Rectification, MotionCovarianceCarriesToTheRectifiedTerms) {
  const Eigen::Isometry3d estimate = Pose({1.5, -4.0, 2.0}, {2.0, 0.15, 0.4});
  const wbs::Rectification r = wbs::Rectify(Camera(), {}, estimate, wbs::RectifyOptions());
  ASSERT_TRUE(r.ok) << r.refusal;
  // A rank-one covariance along delta maps to the outer product of delta's rectified error.
  Eigen::Matrix<double, 5, 1> delta;
  delta << 1e-5, 2e-5, -1e-5, 3e-5, 1e-5;
  const Eigen::Matrix<double, 5, 5> carried =
      wbs::RectifiedMotionCovariance(r, estimate, delta * delta.transpose());
  const Eigen::Matrix<double, 5, 1> error =
      wbs::RectifiedMotionError(r, wbs::PerturbMotion(estimate, delta));
  EXPECT_LT((carried - error * error.transpose()).norm(), 1e-3 * error.squaredNorm());
  // Rotation is rotation: its size survives the change of axes.
  Eigen::Matrix<double, 5, 5> rotation_only = Eigen::Matrix<double, 5, 5>::Zero();
  rotation_only.topLeftCorner<3, 3>() = 1e-8 * Eigen::Matrix3d::Identity();
  const Eigen::Matrix<double, 5, 5> rotated =
      wbs::RectifiedMotionCovariance(r, estimate, rotation_only);
  EXPECT_NEAR(rotated.block(0, 0, 3, 3).trace(), 3e-8, 1e-9);
  // An unknown covariance stays unknown.
  const Eigen::Matrix<double, 5, 5> unknown = Eigen::Matrix<double, 5, 5>::Constant(NAN);
  EXPECT_FALSE(wbs::RectifiedMotionCovariance(r, estimate, unknown).allFinite());
}

TEST(Rectification, RemapTablesInvertTheHomographies) {
  const wbs::Rectification r = wbs::Rectify(Camera(), {0, 0, 0, 0, 0},
                                            Pose({0.5, 3.0, -1.0}, {1.0, 0.05, 0.2}),
                                            wbs::RectifyOptions());
  ASSERT_TRUE(r.ok) << r.refusal;
  for (int i = 0; i < 2; ++i) {
    for (int y = 50; y < 700; y += 131) {
      for (int x = 50; x < 1000; x += 137) {
        const Eigen::Vector2d original(r.map_x[i].at<float>(y, x), r.map_y[i].at<float>(y, x));
        const Eigen::Vector2d back = Apply(r.homography[i], original);
        EXPECT_NEAR(back.x(), x, 0.01);
        EXPECT_NEAR(back.y(), y, 0.01);
      }
    }
  }
  const cv::Mat image(768, 1024, CV_8UC1, cv::Scalar(200));
  EXPECT_EQ(wbs::RemapView(r, 1, image).size(), image.size());
}

TEST(Rectification, ViewCoverageIsWhereTheRemappedViewShowsItsImage) {
  // A rotated pair: both views leave their source image along slanted edges.
  const wbs::Rectification r =
      wbs::Rectify(Camera(), {}, Pose({1.0, 6.0, 3.0}, {1.0, 0.05, 0.2}), wbs::RectifyOptions());
  ASSERT_TRUE(r.ok) << r.refusal;
  const cv::Mat white(768, 1024, CV_8UC1, cv::Scalar(255));
  for (int i = 0; i < 2; ++i) {
    const cv::Mat coverage = wbs::RectifiedViewCoverage(r, i, white.size());
    const cv::Mat remapped = wbs::RemapView(r, i, white);
    ASSERT_EQ(coverage.size(), remapped.size());
    int covered = 0, filled = 0, disagree = 0;
    for (int y = 0; y < coverage.rows; ++y) {
      for (int x = 0; x < coverage.cols; ++x) {
        const bool is_covered = coverage.at<uint8_t>(y, x) == 255;
        (is_covered ? covered : filled)++;
        // Inside, every bilinear tap is the image's; outside, at least one is the fill.
        if (is_covered != (remapped.at<uint8_t>(y, x) >= 254)) ++disagree;
      }
    }
    EXPECT_GT(filled, 10000) << "view " << i << ": the rotation leaves part of the view unfilled";
    EXPECT_GT(covered, 500000);
    EXPECT_LT(disagree, 0.002 * coverage.total()) << "view " << i;  // the edge's sub-pixel row
  }
}

TEST(Rectification, RefusesDegenerateGeometryWithAReason) {
  const wbs::PinholeCamera camera = Camera();
  wbs::Rectification r = wbs::Rectify(camera, {}, Pose({0, 0, 0}, {0.1, 0, 1.0}), wbs::RectifyOptions());
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.refusal.find("epipole"), std::string::npos) << r.refusal;
  r = wbs::Rectify(camera, {}, Pose({0, 5, 0}, {0, 0, 0}), wbs::RectifyOptions());
  EXPECT_NE(r.refusal.find("zero baseline"), std::string::npos);
  // Views turned 60 degrees apart hardly overlap.
  r = wbs::Rectify(camera, {}, Pose({0, 60, 0}, {1, 0, 0}), wbs::RectifyOptions());
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.refusal.empty());
}

// One definition of the rectified frame: what Rectify builds, in both orders of the views, and
// what the evaluation's rotation error axes use.
TEST(Rectification, RectifiedFromCamera0IsRectifysFrame) {
  for (const double sideways : {0.8, -0.8}) {
    const Eigen::Isometry3d T = Pose({0.6, -2.5, 0.9}, {sideways, 0.05, 0.2});
    bool swapped = false;
    const Eigen::Matrix3d frame = wbs::RectifiedFromCamera0(T, &swapped);
    const wbs::Rectification r = wbs::Rectify(Camera(), {}, T, wbs::RectifyOptions());
    ASSERT_TRUE(r.ok) << r.refusal;
    EXPECT_EQ(swapped, r.swapped);
    EXPECT_EQ(swapped, sideways < 0);
    EXPECT_LT((frame - r.T_cam0_left_rectified.rotation().transpose()).norm(), 1e-12);
  }
}
