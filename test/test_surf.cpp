#include "wide_baseline_stereo/scoring/features.h"
#include "wide_baseline_stereo/scoring/surf.h"

#include "test_images.h"

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>

#include <cmath>

namespace wbs = wide_baseline_stereo;
using wbs::testing_images::TexturedImage;
using wbs::testing_images::Warp;

namespace {

constexpr uint64_t kSeed = 20261213;

// Fraction of keypoints in `a` (mapped by `a_to_b`, landing well inside b) that have a keypoint
// in `b` within `radius` px and a size within 30 %.
double Repeatability(const std::vector<cv::KeyPoint>& a, const std::vector<cv::KeyPoint>& b,
                     const cv::Matx23d& a_to_b, double scale, const cv::Size& size, double radius) {
  int considered = 0;
  int repeated = 0;
  for (const cv::KeyPoint& ka : a) {
    const cv::Point2d p(a_to_b(0, 0) * ka.pt.x + a_to_b(0, 1) * ka.pt.y + a_to_b(0, 2),
                        a_to_b(1, 0) * ka.pt.x + a_to_b(1, 1) * ka.pt.y + a_to_b(1, 2));
    if (p.x < 40 || p.y < 40 || p.x > size.width - 40 || p.y > size.height - 40) continue;
    ++considered;
    for (const cv::KeyPoint& kb : b) {
      const double distance = std::hypot(kb.pt.x - p.x, kb.pt.y - p.y);
      const double size_ratio = kb.size / (ka.size * scale);
      if (distance <= radius && size_ratio > 0.7 && size_ratio < 1.3) {
        ++repeated;
        break;
      }
    }
  }
  return considered > 0 ? static_cast<double>(repeated) / considered : 0.0;
}

}  // namespace

TEST(Surf, OptionsCheckNamesTheProblem) {
  wbs::SurfOptions options;
  EXPECT_EQ(options.Check(), "");
  options.octaves = 0;
  EXPECT_NE(options.Check().find("octaves"), std::string::npos);
  options = wbs::SurfOptions();
  options.hessian_threshold = -1;
  EXPECT_NE(options.Check().find("hessian_threshold"), std::string::npos);
}

TEST(Surf, TexturelessImageHasNoKeypoints) {
  const cv::Mat flat(240, 320, CV_8UC1, cv::Scalar(90));
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  wbs::DetectAndDescribeSurf(flat, wbs::SurfOptions(), &keypoints, &descriptors);
  EXPECT_TRUE(keypoints.empty());
  EXPECT_EQ(descriptors.rows, 0);
}

TEST(Surf, DetectsBlobAtItsScale) {
  // A dark disc of radius r on a bright background: the strongest response sits at its centre.
  cv::Mat image(200, 200, CV_8UC1, cv::Scalar(200));
  cv::circle(image, {100, 100}, 10, cv::Scalar(40), cv::FILLED, cv::LINE_AA);
  std::vector<cv::KeyPoint> keypoints;
  wbs::DetectAndDescribeSurf(image, wbs::SurfOptions(), &keypoints, nullptr);
  ASSERT_FALSE(keypoints.empty());
  const auto strongest = *std::max_element(
      keypoints.begin(), keypoints.end(),
      [](const cv::KeyPoint& a, const cv::KeyPoint& b) { return a.response < b.response; });
  EXPECT_NEAR(strongest.pt.x, 100.0, 1.0);
  EXPECT_NEAR(strongest.pt.y, 100.0, 1.0);
  // A disc of radius r responds most at sigma ~ r / sqrt(2); s = 1.2 * size / 9.
  const double sigma = 1.2 * strongest.size / 9.0;
  EXPECT_GT(sigma, 4.0);
  EXPECT_LT(sigma, 11.0);
  EXPECT_EQ(strongest.class_id, 1);  // dark blob: positive Laplacian
}

TEST(Surf, DescriptorsAreUnitLength64) {
  const cv::Mat image = TexturedImage(320, 240, kSeed);
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  wbs::DetectAndDescribeSurf(image, wbs::SurfOptions(), &keypoints, &descriptors);
  ASSERT_GT(keypoints.size(), 20u) << "seed " << kSeed;
  ASSERT_EQ(descriptors.cols, 64);
  ASSERT_EQ(descriptors.type(), CV_32F);
  for (int r = 0; r < descriptors.rows; ++r) {
    EXPECT_NEAR(cv::norm(descriptors.row(r)), 1.0, 1e-4);
  }
}

TEST(Surf, SamePointsAfterKnownRotationAndScale) {
  const cv::Mat image = TexturedImage(480, 480, kSeed);
  const double angle_deg = 30.0;
  const double scale = 1.3;
  const cv::Mat transform = cv::getRotationMatrix2D({240, 240}, angle_deg, scale);
  const cv::Mat warped = Warp(image, transform);
  wbs::FeatureOptions options;  // SURF, Hessian 400
  const wbs::FeatureSet a = wbs::DetectAndDescribe(image, options);
  const wbs::FeatureSet b = wbs::DetectAndDescribe(warped, options);
  ASSERT_GT(a.keypoints.size(), 50u) << "seed " << kSeed;
  const cv::Matx23d a_to_b(transform);
  const double repeatability =
      Repeatability(a.keypoints, b.keypoints, a_to_b, scale, image.size(), 2.5);
  EXPECT_GT(repeatability, 0.5) << "seed " << kSeed;

  // Descriptor matches land where the transform says, and the angle turns by -30 degrees
  // (getRotationMatrix2D turns the image content counter-clockwise, y pointing down).
  const std::vector<cv::DMatch> matches = wbs::MatchFeatures(a, b, options);
  int visible = 0;  // matches whose true position lies inside the warped image
  int correct = 0;
  int angle_ok = 0;
  for (const cv::DMatch& match : matches) {
    const cv::KeyPoint& ka = a.keypoints[match.queryIdx];
    const cv::KeyPoint& kb = b.keypoints[match.trainIdx];
    const double x = a_to_b(0, 0) * ka.pt.x + a_to_b(0, 1) * ka.pt.y + a_to_b(0, 2);
    const double y = a_to_b(1, 0) * ka.pt.x + a_to_b(1, 1) * ka.pt.y + a_to_b(1, 2);
    if (x < 20 || y < 20 || x > image.cols - 20 || y > image.rows - 20) continue;
    ++visible;
    if (std::hypot(kb.pt.x - x, kb.pt.y - y) > 3.0) continue;
    ++correct;
    double turn = kb.angle - ka.angle;
    turn = std::fmod(turn + 720.0, 360.0);
    if (std::abs(turn - (360.0 - angle_deg)) < 15.0) ++angle_ok;
  }
  ASSERT_GT(visible, 50);
  EXPECT_GT(static_cast<double>(correct) / visible, 0.6) << "seed " << kSeed;
  EXPECT_GT(static_cast<double>(angle_ok) / std::max(1, correct), 0.8) << "seed " << kSeed;
}

TEST(Surf, MaxKeypointsKeepsTheStrongest) {
  const cv::Mat image = TexturedImage(320, 240, kSeed);
  wbs::SurfOptions options;
  std::vector<cv::KeyPoint> all, capped;
  wbs::DetectAndDescribeSurf(image, options, &all, nullptr);
  options.max_keypoints = 10;
  wbs::DetectAndDescribeSurf(image, options, &capped, nullptr);
  ASSERT_EQ(capped.size(), 10u);
  std::vector<float> responses;
  for (const auto& k : all) responses.push_back(k.response);
  std::sort(responses.rbegin(), responses.rend());
  for (const auto& k : capped) EXPECT_GE(k.response, responses[9]);
}

TEST(Features, EveryDetectorFindsAndMatchesPoints) {
  const cv::Mat image = TexturedImage(320, 240, kSeed);
  const cv::Mat shifted = Warp(image, wbs::testing_images::Translation(-7, 0));
  for (const char* name : {"surf", "sift", "akaze", "orb"}) {
    wbs::FeatureOptions options;
    ASSERT_TRUE(wbs::ParseDetectorKind(name, &options.detector));
    EXPECT_EQ(wbs::DetectorName(options.detector), name);
    const wbs::FeatureSet a = wbs::DetectAndDescribe(image, options);
    const wbs::FeatureSet b = wbs::DetectAndDescribe(shifted, options);
    const auto matches = wbs::MatchFeatures(a, b, options);
    int correct = 0;
    for (const auto& m : matches) {
      const auto& pa = a.keypoints[m.queryIdx].pt;
      const auto& pb = b.keypoints[m.trainIdx].pt;
      if (std::abs(pa.x - 7 - pb.x) < 1.5 && std::abs(pa.y - pb.y) < 1.5) ++correct;
    }
    EXPECT_GT(matches.size(), 20u) << name;
    EXPECT_GT(static_cast<double>(correct) / matches.size(), 0.6) << name;
  }
  wbs::DetectorKind kind;
  EXPECT_FALSE(wbs::ParseDetectorKind("brisk", &kind));
}

TEST(Features, RatioTestAndCrossCheckOnlyRemoveMatches) {
  const cv::Mat image = TexturedImage(320, 240, kSeed);
  const cv::Mat shifted = Warp(image, wbs::testing_images::Translation(-5, 0));
  wbs::FeatureOptions plain;
  const auto a = wbs::DetectAndDescribe(image, plain);
  const auto b = wbs::DetectAndDescribe(shifted, plain);
  const size_t all = wbs::MatchFeatures(a, b, plain).size();
  wbs::FeatureOptions strict = plain;
  strict.ratio_test = 0.8;
  strict.cross_check = true;
  const size_t kept = wbs::MatchFeatures(a, b, strict).size();
  EXPECT_EQ(all, a.keypoints.size());
  EXPECT_LT(kept, all);
  EXPECT_GT(kept, 0u);
  strict.ratio_test = 1.5;
  EXPECT_NE(strict.Check(), "");
}

// KnnMatchL2 against OpenCV's BFMatcher on unit-length random descriptors (ties have zero
// probability): the same nearest row for every query, the distances to rounding, and the
// runner-up's distance for the ratio test; the edge cases and the widths it does not take.
TEST(Features, KnnMatchL2AgreesWithBruteForceMatcher) {
  cv::RNG rng(7);
  for (const cv::Size size : {cv::Size(64, 1), cv::Size(64, 333), cv::Size(128, 71)}) {
    cv::Mat query(size.height + 6, size.width, CV_32F), train(size.height, size.width, CV_32F);
    rng.fill(query, cv::RNG::NORMAL, 0, 1);
    rng.fill(train, cv::RNG::NORMAL, 0, 1);
    for (cv::Mat* m : {&query, &train}) {
      for (int r = 0; r < m->rows; ++r) cv::normalize(m->row(r), m->row(r));
    }
    // A query equal to a train row: distance 0 to it.
    train.row(0).copyTo(query.row(query.rows - 1));
    ASSERT_TRUE(wbs::KnnMatchL2Supported(query, train));
    cv::BFMatcher matcher(cv::NORM_L2, false);
    std::vector<std::vector<cv::DMatch>> reference;
    matcher.knnMatch(query, train, reference, 2);
    // Both kernels: the baseline one is tested even where AVX2 is chosen.
    for (const auto& [k, baseline] :
         {std::pair<int, bool>{1, false}, {2, false}, {1, true}, {2, true}}) {
      const auto ours = wbs::KnnMatchL2(query, train, k, baseline);
      ASSERT_EQ(ours.size(), static_cast<size_t>(query.rows));
      for (int i = 0; i < query.rows; ++i) {
        SCOPED_TRACE("k " + std::to_string(k) + (baseline ? " baseline" : "") + ", row " +
                     std::to_string(i) + " of " + std::to_string(size.height));
        ASSERT_EQ(ours[i].size(), std::min<size_t>(k, reference[i].size()));
        EXPECT_EQ(ours[i][0].queryIdx, i);
        EXPECT_EQ(ours[i][0].trainIdx, reference[i][0].trainIdx);
        EXPECT_NEAR(ours[i][0].distance, reference[i][0].distance, 1e-5);
        if (k == 2 && reference[i].size() == 2) {
          EXPECT_EQ(ours[i][1].trainIdx, -1);
          EXPECT_NEAR(ours[i][1].distance, reference[i][1].distance, 1e-5);
        }
      }
      EXPECT_EQ(ours.back()[0].trainIdx, 0);
      EXPECT_NEAR(ours.back()[0].distance, 0.0, 1e-3);
    }
  }
  // Views into wider matrices (rows not contiguous) match as their copies do.
  {
    cv::Mat wide_query(40, 96, CV_32F), wide_train(50, 96, CV_32F);
    rng.fill(wide_query, cv::RNG::NORMAL, 0, 1);
    rng.fill(wide_train, cv::RNG::NORMAL, 0, 1);
    const cv::Mat query = wide_query.colRange(8, 72), train = wide_train.colRange(16, 80);
    ASSERT_FALSE(query.isContinuous());
    const auto views = wbs::KnnMatchL2(query, train, 2);
    const auto copies = wbs::KnnMatchL2(query.clone(), train.clone(), 2);
    for (int i = 0; i < query.rows; ++i) {
      EXPECT_EQ(views[i][0].trainIdx, copies[i][0].trainIdx);
      EXPECT_EQ(views[i][0].distance, copies[i][0].distance);
      EXPECT_EQ(views[i][1].distance, copies[i][1].distance);
    }
  }
  // Widths it does not take, and no train rows.
  EXPECT_FALSE(wbs::KnnMatchL2Supported(cv::Mat(3, 61, CV_32F), cv::Mat(3, 61, CV_32F)));
  EXPECT_FALSE(wbs::KnnMatchL2Supported(cv::Mat(3, 64, CV_8U), cv::Mat(3, 64, CV_8U)));
  EXPECT_FALSE(wbs::KnnMatchL2Supported(cv::Mat(3, 64, CV_32F), cv::Mat(3, 128, CV_32F)));
  const auto none = wbs::KnnMatchL2(cv::Mat::ones(2, 64, CV_32F), cv::Mat(0, 64, CV_32F), 2);
  ASSERT_EQ(none.size(), 2u);
  EXPECT_TRUE(none[0].empty());
}
