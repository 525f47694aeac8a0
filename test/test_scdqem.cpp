#include "wide_baseline_stereo/scoring/dataset_io.h"
#include "wide_baseline_stereo/scoring/scdqem.h"
#include "wide_baseline_stereo/scoring/scdqem_options.h"

#include "test_images.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <iostream>
#include <limits>

namespace wbs = wide_baseline_stereo;
using wbs::testing_images::TexturedImage;
using wbs::testing_images::Warp;

namespace {

constexpr uint64_t kSeed = 7;
const float kNaN = std::numeric_limits<float>::quiet_NaN();

// Background at disparity 10 everywhere, a foreground block at disparity 30 over columns
// [100, 150). The background pixels hidden in the right view are x in [80, 100): their side
// column x - 10 lies in [70, 90), under the foreground's [70, 120).
cv::Mat BlockDisparity(int width = 240, int height = 20) {
  cv::Mat disparity(height, width, CV_32F, cv::Scalar(10.0f));
  disparity.colRange(100, 150).setTo(30.0f);
  return disparity;
}

wbs::PairScore WithAvdisc(double avdisc) {
  wbs::PairScore score;
  score.calibration.matches_kept = 10;
  score.calibration.avdisc = avdisc;
  return score;
}

}  // namespace

TEST(Scdqem, VerticalShiftOfOneAndAHalfPixelsGivesAvdiscOneAndAHalf) {
  // The right image's content sits 1.5 px higher (y_right = y_left - 1.5) and 12 px to the left,
  // like a stereo pair with a vertical miscalibration.
  const cv::Mat left = TexturedImage(400, 300, kSeed);
  const cv::Mat right = Warp(left, wbs::testing_images::Translation(-12, -1.5));
  for (const char* detector : {"surf", "sift"}) {
    wbs::ScdqemOptions options;
    ASSERT_TRUE(wbs::ParseDetectorKind(detector, &options.features.detector));
    const wbs::CalibrationScore score = wbs::ScoreCalibration(left, right, options);
    EXPECT_GT(score.matches_kept, 50) << detector << " seed " << kSeed;
    EXPECT_NEAR(score.avdisc, 1.5, 0.05) << detector << " seed " << kSeed;
  }
  // And the opposite shift gives the opposite sign.
  const cv::Mat lower = Warp(left, wbs::testing_images::Translation(-12, 1.5));
  EXPECT_NEAR(wbs::ScoreCalibration(left, lower, wbs::ScdqemOptions()).avdisc, -1.5, 0.05);
}

TEST(Scdqem, HThresholdDropsMatchesBeyondH) {
  const cv::Mat left = TexturedImage(400, 300, kSeed);
  const cv::Mat right = Warp(left, wbs::testing_images::Translation(0, -3.0));
  wbs::ScdqemOptions options;
  options.h_threshold_px = 2.0;  // every correct match has |dy| = 3 > H
  const wbs::CalibrationScore strict = wbs::ScoreCalibration(left, right, options);
  options.h_threshold_px = 5.0;
  const wbs::CalibrationScore loose = wbs::ScoreCalibration(left, right, options);
  EXPECT_LT(strict.matches_kept * 5, loose.matches_kept);
  EXPECT_NEAR(loose.avdisc, 3.0, 0.1);
  for (float dy : strict.kept_dy) EXPECT_LE(std::abs(dy), 2.0f);
}

TEST(Scdqem, TexturelessPairHasNoMatchesAndNaNAvdisc) {
  const cv::Mat flat(120, 160, CV_8UC1, cv::Scalar(100));
  const wbs::CalibrationScore score = wbs::ScoreCalibration(flat, flat, wbs::ScdqemOptions());
  EXPECT_EQ(score.matches_kept, 0);
  EXPECT_TRUE(std::isnan(score.avdisc));
}

TEST(Scdqem, OccludedBandIsExactlyC) {
  const cv::Mat occluded = wbs::OcclusionFromGroundTruth(BlockDisparity(), 0.0);
  for (int r = 0; r < occluded.rows; ++r) {
    for (int x = 0; x < occluded.cols; ++x) {
      EXPECT_EQ(occluded.at<uint8_t>(r, x) != 0, x >= 80 && x < 100) << "x=" << x;
    }
  }
}

TEST(Scdqem, SubpixelToleranceFlagsSteepSlantsOnly) {
  // A surface slanted by 0.4 px of disparity per px: ordered, so never occluded at tolerance 0,
  // but flagged once the tolerance exceeds 1 - 0.4 = 0.6 px.
  cv::Mat slant(1, 100, CV_32F);
  for (int x = 0; x < 100; ++x) slant.at<float>(0, x) = 5.0f + 0.4f * x;
  EXPECT_EQ(cv::countNonZero(wbs::OcclusionFromGroundTruth(slant, 0.0)), 0);
  EXPECT_EQ(cv::countNonZero(wbs::OcclusionFromGroundTruth(slant, 0.5)), 0);
  EXPECT_EQ(cv::countNonZero(wbs::OcclusionFromGroundTruth(slant, 0.7)), 99);
}

TEST(Scdqem, UndefinedPixelsNeverEnterC) {
  cv::Mat disparity = BlockDisparity();
  disparity.colRange(80, 100).setTo(kNaN);  // ground truth that leaves the occlusion undefined
  EXPECT_EQ(cv::countNonZero(wbs::OcclusionFromGroundTruth(disparity, 0.0)), 0);
}

TEST(Scdqem, PoaOnHandBuiltCases) {
  const wbs::ScdqemOptions options;
  const int rows = 20;
  const int band = 20 * rows;  // |C|
  // 1. Dense GT that defines the occluded band (Scene Flow style), no mask: POA_e = 0.
  wbs::GroundTruthScore dense = wbs::ScoreGroundTruth(BlockDisparity(), cv::Mat(), options);
  EXPECT_EQ(dense.occluded_pixels, band);
  EXPECT_EQ(dense.occluded_marked, 0);
  EXPECT_DOUBLE_EQ(dense.poa, 0.0);
  // 2. A mask that marks the whole band occluded: POA_e = 1.
  cv::Mat mask(rows, 240, CV_8U, cv::Scalar(255));
  mask.colRange(80, 100).setTo(128);
  EXPECT_DOUBLE_EQ(wbs::ScoreGroundTruth(BlockDisparity(), mask, options).poa, 1.0);
  // 3. A mask that marks half of it: POA_e = 0.5.
  mask.colRange(90, 100).setTo(255);
  EXPECT_DOUBLE_EQ(wbs::ScoreGroundTruth(BlockDisparity(), mask, options).poa, 0.5);
  // 4. GT that leaves the band undefined: C is empty and POA_e = 1 by convention.
  cv::Mat holes = BlockDisparity();
  holes.colRange(80, 100).setTo(kNaN);
  EXPECT_DOUBLE_EQ(wbs::ScoreGroundTruth(holes, cv::Mat(), options).poa, 1.0);
  // 5. occlusion_min_fraction: a C below the fraction of |G| counts as empty.
  wbs::ScdqemOptions tolerant = options;
  tolerant.occlusion_min_fraction = 0.1;  // |C| / |G| = 400 / 4800 < 0.1
  EXPECT_DOUBLE_EQ(wbs::ScoreGroundTruth(BlockDisparity(), cv::Mat(), tolerant).poa, 1.0);
}

TEST(Scdqem, CplOnHandBuiltCases) {
  const int rows = 20;
  const int width = 240;
  wbs::ScdqemOptions options;
  // Background disparity 10: columns 0..9 map left of the side image (x - d < 0): not in A.
  // C = columns 80..99. A = 240 - 10 - 20 = 210 columns.
  cv::Mat disparity = BlockDisparity(width, rows);
  disparity(cv::Rect(200, 0, 30, rows)).setTo(kNaN);  // a 30-column hole in the GT
  const wbs::GroundTruthScore intersect = wbs::ScoreGroundTruth(disparity, cv::Mat(), options);
  EXPECT_EQ(intersect.matchable_pixels, 210 * rows);
  EXPECT_EQ(intersect.matchable_with_gt, 180 * rows);
  EXPECT_DOUBLE_EQ(intersect.cpl, 180.0 / 210.0);
  // Literal Eq. 6 counts the 10 out-of-frame columns in G \ C too: (240 - 30 - 20) / 210.
  options.cpl_reading = wbs::CplReading::kLiteral;
  const wbs::GroundTruthScore literal = wbs::ScoreGroundTruth(disparity, cv::Mat(), options);
  EXPECT_DOUBLE_EQ(literal.cpl, 190.0 / 210.0);
  // Without the hole the literal reading exceeds 1; the default stays at 1.
  options.cpl_reading = wbs::CplReading::kLiteral;
  EXPECT_GT(wbs::ScoreGroundTruth(BlockDisparity(width, rows), cv::Mat(), options).cpl, 1.0);
  options.cpl_reading = wbs::CplReading::kIntersect;
  EXPECT_DOUBLE_EQ(wbs::ScoreGroundTruth(BlockDisparity(width, rows), cv::Mat(), options).cpl,
                   1.0);
}

TEST(Scdqem, OcclusionMapMergesMask) {
  cv::Mat mask(20, 240, CV_8U, cv::Scalar(255));
  mask.colRange(0, 5).setTo(128);
  cv::Mat map;
  wbs::ScoreGroundTruth(BlockDisparity(), mask, wbs::ScdqemOptions(), &map);
  EXPECT_EQ(cv::countNonZero(map), (20 + 5) * 20);
}

TEST(Scdqem, NormalizeGroundTruthAppliesTheUndefinedRule) {
  cv::Mat raw = (cv::Mat_<float>(1, 5) << 0.0f, -1.0f, std::numeric_limits<float>::infinity(),
                 kNaN, 12.5f);
  const cv::Mat gt = wbs::NormalizeGroundTruth(raw, 0.0);
  for (int x = 0; x < 4; ++x) EXPECT_TRUE(std::isnan(gt.at<float>(0, x))) << x;
  EXPECT_FLOAT_EQ(gt.at<float>(0, 4), 12.5f);
  EXPECT_TRUE(std::isnan(wbs::NormalizeGroundTruth(raw, 20.0).at<float>(0, 4)));
}

TEST(Scdqem, DatasetMetricsOnKnownAvdiscs) {
  wbs::ScdqemOptions options;
  const std::vector<wbs::PairScore> pairs = {WithAvdisc(1.0), WithAvdisc(-1.0)};
  wbs::DatasetScore dataset = wbs::AggregateScores(pairs, options);
  EXPECT_EQ(dataset.pairs, 2);
  EXPECT_DOUBLE_EQ(dataset.mean_avdisc, 0.0);
  EXPECT_DOUBLE_EQ(dataset.dcb, 1.0);      // opposite offsets cancel in DCB...
  EXPECT_DOUBLE_EQ(dataset.std_avdisc, 1.0);
  EXPECT_DOUBLE_EQ(dataset.sdc, 0.5);      // ...and SDC catches them
  EXPECT_TRUE(std::isnan(dataset.poa));    // no ground truth
  // Eq. 3 as printed: deviations from DCB = 1 are 0 and -2: sqrt(2) -> 1 / (1 + sqrt(2)).
  options.sdc_formula = wbs::SdcFormula::kPrinted;
  dataset = wbs::AggregateScores(pairs, options);
  EXPECT_NEAR(dataset.sdc, 1.0 / (1.0 + std::sqrt(2.0)), 1e-12);
  // A perfect set: SDC = 1 with the std reading, about 0.5 with the printed one.
  const std::vector<wbs::PairScore> perfect = {WithAvdisc(0.0), WithAvdisc(0.0)};
  EXPECT_DOUBLE_EQ(wbs::AggregateScores(perfect, wbs::ScdqemOptions()).sdc, 1.0);
  EXPECT_DOUBLE_EQ(wbs::AggregateScores(perfect, options).sdc, 0.5);
}

TEST(Scdqem, PairsWithoutMatchesOrWithErrorsStayOutOfTheMeans) {
  wbs::PairScore no_matches;
  no_matches.calibration.avdisc = std::nan("");
  wbs::PairScore broken = WithAvdisc(100.0);
  broken.error = "size mismatch";
  wbs::PairScore with_gt = WithAvdisc(0.5);
  with_gt.has_ground_truth = true;
  with_gt.ground_truth.poa = 0.25;
  with_gt.ground_truth.cpl = 0.75;
  const wbs::DatasetScore dataset =
      wbs::AggregateScores({no_matches, broken, with_gt}, wbs::ScdqemOptions());
  EXPECT_EQ(dataset.pairs, 2);
  EXPECT_EQ(dataset.pairs_with_matches, 1);
  EXPECT_DOUBLE_EQ(dataset.mean_avdisc, 0.5);
  EXPECT_DOUBLE_EQ(dataset.poa, 0.25);
  EXPECT_DOUBLE_EQ(dataset.cpl, 0.75);
  EXPECT_TRUE(std::isnan(wbs::AggregateScores({}, wbs::ScdqemOptions()).dcb));
}

TEST(Scdqem, BadInputGivesAnErrorNotAnException) {
  const cv::Mat left = TexturedImage(160, 120, kSeed);
  const cv::Mat smaller = TexturedImage(150, 120, kSeed);
  wbs::PairScore score = wbs::ScorePair(left, smaller, cv::Mat(), cv::Mat(), wbs::ScdqemOptions());
  EXPECT_NE(score.error.find("160x120"), std::string::npos) << score.error;
  score = wbs::ScorePair(left, left, cv::Mat(10, 10, CV_32F), cv::Mat(), wbs::ScdqemOptions());
  EXPECT_NE(score.error.find("ground truth"), std::string::npos) << score.error;
  cv::Mat color;
  cv::cvtColor(left, color, cv::COLOR_GRAY2BGR);
  score = wbs::ScorePair(color, color, cv::Mat(), cv::Mat(), wbs::ScdqemOptions());
  EXPECT_NE(score.error.find("8-bit single channel"), std::string::npos);
  EXPECT_NE(wbs::ScorePair(cv::Mat(), left, cv::Mat(), cv::Mat(), wbs::ScdqemOptions()).error, "");
}

TEST(Scdqem, OptionsCheck) {
  wbs::ScdqemOptions options;
  EXPECT_EQ(options.Check(), "");
  options.h_threshold_px = 0;
  EXPECT_NE(options.Check().find("H"), std::string::npos);
  options = wbs::ScdqemOptions();
  options.mask_occluded_value = 300;
  EXPECT_NE(options.Check().find("mask_occluded_value"), std::string::npos);
  options = wbs::ScdqemOptions();
  options.features.surf.octave_layers = 0;
  EXPECT_NE(options.Check().find("surf"), std::string::npos);
  EXPECT_NE(options.Print().find("h_threshold_px=5"), std::string::npos);
}

TEST(Scdqem, EqualityRuleIsEq4AsPrinted) {
  // Integer disparities: the band is found by exact equality as by the ordering rule.
  const cv::Mat by_equality =
      wbs::OcclusionFromGroundTruth(BlockDisparity(), 0.0, wbs::OcclusionRule::kEquality);
  EXPECT_EQ(cv::countNonZero(by_equality != wbs::OcclusionFromGroundTruth(BlockDisparity(), 0.0)),
            0);
  // A foreground at a fractional disparity lands between background columns: exact equality
  // never holds, the ordering rule still sees the occlusion, and a 0.5 px tolerance recovers it.
  cv::Mat fractional = BlockDisparity();
  fractional.colRange(100, 150).setTo(30.5f);
  EXPECT_EQ(cv::countNonZero(wbs::OcclusionFromGroundTruth(fractional, 0.0,
                                                           wbs::OcclusionRule::kEquality)),
            0);
  EXPECT_EQ(cv::countNonZero(wbs::OcclusionFromGroundTruth(fractional, 0.0)), 20 * 20);
  // The two-sided 0.5 px window also takes x = 79 (u = 69 against u_c = 69.5): one column more.
  EXPECT_EQ(cv::countNonZero(wbs::OcclusionFromGroundTruth(fractional, 0.5,
                                                           wbs::OcclusionRule::kEquality)),
            21 * 20);
  wbs::OcclusionRule rule;
  EXPECT_TRUE(wbs::ParseOcclusionRule("equality", &rule));
  EXPECT_FALSE(wbs::ParseOcclusionRule("equal", &rule));
}

// --robust (the ratio test and cross-checking) recovers known vertical miscalibrations: the
// two Middlebury 2001 pairs with the right view shifted up by 0, 0.25, ..., 2.75 px. The plain
// best match lets mismatches pull the mean toward 0 (measured DCB 0.444 against the true
// 0.421, SDC 0.556 against 0.537); robust gives 0.424 and 0.542.
TEST(Scdqem, RobustMatchingRecoversInjectedVerticalShifts) {
  const wbs::DatasetLoad load = wbs::LoadDataset(wbs::DatasetFormat::kMiddlebury2003,
                                                 std::string(WBS_FIXTURES) + "/middlebury2003");
  ASSERT_EQ(load.samples.size(), 2u);
  wbs::ScdqemOptions plain, robust;
  wbs::UseRobustMatching(&robust);
  std::vector<wbs::PairScore> plain_scores, robust_scores;
  std::vector<double> shifts;
  for (const wbs::StereoSample& sample : load.samples) {
    const cv::Mat left = wbs::ToGray(sample.left), right = wbs::ToGray(sample.right);
    for (int k = 0; k < 12; ++k) {
      const double shift = 0.25 * k;  // y_right = y_left - shift: AVDISC +shift
      cv::Mat shifted;
      cv::warpAffine(right, shifted, cv::Mat(cv::Matx23d(1, 0, 0, 0, 1, -shift)), right.size(),
                     cv::INTER_CUBIC, cv::BORDER_REFLECT);
      wbs::PairScore score;
      score.calibration = wbs::ScoreCalibration(left, shifted, plain);
      plain_scores.push_back(score);
      score.calibration = wbs::ScoreCalibration(left, shifted, robust);
      robust_scores.push_back(score);
      shifts.push_back(shift);
    }
  }
  double mean = 0, squares = 0;
  for (double s : shifts) mean += s / shifts.size();
  for (double s : shifts) squares += (s - mean) * (s - mean) / shifts.size();
  const double true_dcb = 1 / (1 + mean), true_sdc = 1 / (1 + std::sqrt(squares));
  const wbs::DatasetScore p = wbs::AggregateScores(plain_scores, plain),
                          r = wbs::AggregateScores(robust_scores, robust);
  std::cout << "true DCB " << true_dcb << " SDC " << true_sdc << "; plain " << p.dcb << " " << p.sdc
            << "; robust " << r.dcb << " " << r.sdc << "\n";
  EXPECT_NEAR(r.dcb, true_dcb, 0.03);  // the bound; measured 0.003
  EXPECT_NEAR(r.sdc, true_sdc, 0.03);  // measured 0.005
  EXPECT_LT(std::abs(r.dcb - true_dcb), std::abs(p.dcb - true_dcb));
  EXPECT_LT(std::abs(r.sdc - true_sdc), std::abs(p.sdc - true_sdc));
}
