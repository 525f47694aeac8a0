#include "wide_baseline_stereo/scoring/scdqem.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>

namespace wide_baseline_stereo {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

bool ParseCplReading(const std::string& name, CplReading* reading) {
  if (name == "intersect") *reading = CplReading::kIntersect;
  else if (name == "literal") *reading = CplReading::kLiteral;
  else return false;
  return true;
}

bool ParseSdcFormula(const std::string& name, SdcFormula* formula) {
  if (name == "stddev") *formula = SdcFormula::kStdDev;
  else if (name == "printed") *formula = SdcFormula::kPrinted;
  else return false;
  return true;
}

bool ParseOcclusionRule(const std::string& name, OcclusionRule* rule) {
  if (name == "ordering") *rule = OcclusionRule::kOrdering;
  else if (name == "equality") *rule = OcclusionRule::kEquality;
  else return false;
  return true;
}

std::string OcclusionRuleName(OcclusionRule rule) {
  return rule == OcclusionRule::kOrdering ? "ordering" : "equality";
}

std::string CplReadingName(CplReading reading) {
  return reading == CplReading::kIntersect ? "intersect" : "literal";
}

std::string SdcFormulaName(SdcFormula formula) {
  return formula == SdcFormula::kStdDev ? "stddev" : "printed";
}

std::string ScdqemOptions::Check() const {
  const std::string feature_error = features.Check();
  if (!feature_error.empty()) return feature_error;
  if (!(h_threshold_px > 0.0)) return "h_threshold_px (H) must be > 0 px";
  if (!(occlusion_tolerance_px >= 0.0 && occlusion_tolerance_px < 5.0)) {
    return "occlusion_tolerance_px must be in [0, 5) px";
  }
  if (!(occlusion_min_fraction >= 0.0 && occlusion_min_fraction < 1.0)) {
    return "occlusion_min_fraction must be in [0, 1)";
  }
  if (!std::isfinite(gt_undefined_at_or_below)) return "gt_undefined_at_or_below must be finite";
  if (mask_occluded_value < 0 || mask_occluded_value > 255) {
    return "mask_occluded_value must be in 0..255";
  }
  return "";
}

std::string ScdqemOptions::Print() const {
  std::ostringstream out;
  out << "ScdqemOptions{" << features.Print() << ", h_threshold_px=" << h_threshold_px
      << ", occlusion_rule=" << OcclusionRuleName(occlusion_rule)
      << ", occlusion_tolerance_px=" << occlusion_tolerance_px
      << ", occlusion_min_fraction=" << occlusion_min_fraction
      << ", gt_undefined_at_or_below=" << gt_undefined_at_or_below
      << ", mask_occluded_value=" << mask_occluded_value
      << ", cpl_reading=" << CplReadingName(cpl_reading)
      << ", sdc_formula=" << SdcFormulaName(sdc_formula) << "}";
  return out.str();
}

cv::Mat NormalizeGroundTruth(const cv::Mat& raw, double undefined_at_or_below) {
  cv::Mat disparity;
  raw.convertTo(disparity, CV_32F);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int r = 0; r < disparity.rows; ++r) {
    float* row = disparity.ptr<float>(r);
    for (int c = 0; c < disparity.cols; ++c) {
      if (!std::isfinite(row[c]) || row[c] <= undefined_at_or_below) row[c] = nan;
    }
  }
  return disparity;
}

cv::Mat OcclusionFromGroundTruth(const cv::Mat& disparity, double tolerance_px,
                                 OcclusionRule rule) {
  CV_Assert(disparity.type() == CV_32FC1);
  cv::Mat occluded = cv::Mat::zeros(disparity.size(), CV_8U);
  if (rule == OcclusionRule::kEquality) {
    std::multiset<double> seen;  // side columns of the defined pixels to the right of x
    for (int r = 0; r < disparity.rows; ++r) {
      const float* d = disparity.ptr<float>(r);
      uint8_t* out = occluded.ptr<uint8_t>(r);
      seen.clear();
      for (int x = disparity.cols - 1; x >= 0; --x) {
        if (!std::isfinite(d[x])) continue;
        const double side_column = x - static_cast<double>(d[x]);
        const auto nearest = seen.lower_bound(side_column - tolerance_px);
        if (nearest != seen.end() && *nearest <= side_column + tolerance_px) out[x] = 255;
        seen.insert(side_column);
      }
    }
    return occluded;
  }
  for (int r = 0; r < disparity.rows; ++r) {
    const float* d = disparity.ptr<float>(r);
    uint8_t* out = occluded.ptr<uint8_t>(r);
    // Scan right to left keeping the smallest side-image column u_c = x_c - d_c seen so far:
    // x is hidden when a pixel to its right lands on or left of its own column u = x - d.
    double min_side_column = std::numeric_limits<double>::infinity();
    for (int x = disparity.cols - 1; x >= 0; --x) {
      if (!std::isfinite(d[x])) continue;
      const double side_column = x - static_cast<double>(d[x]);
      if (min_side_column <= side_column + tolerance_px) out[x] = 255;
      if (side_column < min_side_column) min_side_column = side_column;
    }
  }
  return occluded;
}

CalibrationScore ScoreCalibration(const cv::Mat& left_gray, const cv::Mat& right_gray,
                                  const ScdqemOptions& options) {
  CalibrationScore score;
  const FeatureSet left = DetectAndDescribe(left_gray, options.features);
  const FeatureSet right = DetectAndDescribe(right_gray, options.features);
  score.keypoints_left = static_cast<int>(left.keypoints.size());
  score.keypoints_right = static_cast<int>(right.keypoints.size());
  const std::vector<cv::DMatch> matches = MatchFeatures(left, right, options.features);
  score.matches = static_cast<int>(matches.size());
  double sum = 0.0;
  for (const cv::DMatch& match : matches) {
    const double dy = left.keypoints[match.queryIdx].pt.y - right.keypoints[match.trainIdx].pt.y;
    if (std::abs(dy) > options.h_threshold_px) continue;
    score.kept_dy.push_back(static_cast<float>(dy));
    sum += dy;
  }
  score.matches_kept = static_cast<int>(score.kept_dy.size());
  score.avdisc = score.matches_kept > 0 ? sum / score.matches_kept : kNaN;
  return score;
}

GroundTruthScore ScoreGroundTruth(const cv::Mat& disparity, const cv::Mat& occlusion_mask,
                                  const ScdqemOptions& options, cv::Mat* occlusion_map) {
  CV_Assert(disparity.type() == CV_32FC1);
  CV_Assert(occlusion_mask.empty() ||
            (occlusion_mask.type() == CV_8UC1 && occlusion_mask.size() == disparity.size()));
  GroundTruthScore score;
  const cv::Mat occluded = OcclusionFromGroundTruth(disparity, options.occlusion_tolerance_px,
                                                    options.occlusion_rule);
  const bool has_mask = !occlusion_mask.empty();
  for (int r = 0; r < disparity.rows; ++r) {
    const float* d = disparity.ptr<float>(r);
    const uint8_t* in_c = occluded.ptr<uint8_t>(r);
    const uint8_t* mask = has_mask ? occlusion_mask.ptr<uint8_t>(r) : nullptr;
    for (int x = 0; x < disparity.cols; ++x) {
      const bool defined = std::isfinite(d[x]);
      const bool in_occluded_set = in_c[x] != 0;
      const bool mask_occluded = has_mask && mask[x] == options.mask_occluded_value;
      const bool out_of_frame = defined && (x - d[x] < -0.5);  // x - d left of the side image
      if (defined) ++score.defined_pixels;
      if (in_occluded_set) {
        ++score.occluded_pixels;
        if (!defined || mask_occluded) ++score.occluded_marked;
      }
      if (defined && !in_occluded_set) ++score.defined_not_occluded;
      const bool matchable = !in_occluded_set && !mask_occluded && !out_of_frame;
      if (matchable) {
        ++score.matchable_pixels;
        if (defined) ++score.matchable_with_gt;
      }
    }
  }
  const bool treat_c_as_empty =
      score.occluded_pixels == 0 ||
      score.occluded_pixels < options.occlusion_min_fraction * score.defined_pixels;
  score.poa = treat_c_as_empty ? 1.0
                               : static_cast<double>(score.occluded_marked) / score.occluded_pixels;
  const int numerator = options.cpl_reading == CplReading::kIntersect ? score.matchable_with_gt
                                                                      : score.defined_not_occluded;
  score.cpl = score.matchable_pixels > 0 ? static_cast<double>(numerator) / score.matchable_pixels
                                         : 0.0;
  if (occlusion_map != nullptr) {
    *occlusion_map = occluded.clone();
    if (has_mask) occlusion_map->setTo(255, occlusion_mask == options.mask_occluded_value);
  }
  return score;
}

PairScore ScorePair(const cv::Mat& left_gray, const cv::Mat& right_gray,
                    const cv::Mat& raw_disparity, const cv::Mat& occlusion_mask,
                    const ScdqemOptions& options, cv::Mat* occlusion_map) {
  PairScore score;
  if (left_gray.empty() || right_gray.empty()) {
    score.error = "empty image";
    return score;
  }
  if (left_gray.type() != CV_8UC1 || right_gray.type() != CV_8UC1) {
    score.error = "images must be 8-bit single channel";
    return score;
  }
  if (left_gray.size() != right_gray.size()) {
    std::ostringstream out;
    out << "left is " << left_gray.cols << "x" << left_gray.rows << " but right is "
        << right_gray.cols << "x" << right_gray.rows;
    score.error = out.str();
    return score;
  }
  if (!raw_disparity.empty()) {
    if (raw_disparity.size() != left_gray.size() || raw_disparity.channels() != 1) {
      std::ostringstream out;
      out << "ground truth is " << raw_disparity.cols << "x" << raw_disparity.rows << "x"
          << raw_disparity.channels() << " but the left image is " << left_gray.cols << "x"
          << left_gray.rows << "x1";
      score.error = out.str();
      return score;
    }
    if (!occlusion_mask.empty() &&
        (occlusion_mask.size() != left_gray.size() || occlusion_mask.type() != CV_8UC1)) {
      score.error = "occlusion mask must be 8-bit single channel and the size of the left image";
      return score;
    }
  }
  score.calibration = ScoreCalibration(left_gray, right_gray, options);
  if (!raw_disparity.empty()) {
    score.has_ground_truth = true;
    const cv::Mat disparity = NormalizeGroundTruth(raw_disparity, options.gt_undefined_at_or_below);
    score.ground_truth = ScoreGroundTruth(disparity, occlusion_mask, options, occlusion_map);
  }
  return score;
}

void ScorePartial::Add(const PairScore& pair) {
  if (!pair.error.empty()) return;
  ++pairs;
  if (pair.calibration.matches_kept > 0) {
    ++pairs_with_matches;
    sum_avdisc += pair.calibration.avdisc;
    sum_avdisc_squares += pair.calibration.avdisc * pair.calibration.avdisc;
  }
  if (pair.has_ground_truth) {
    ++pairs_with_ground_truth;
    sum_poa += pair.ground_truth.poa;
    sum_cpl += pair.ground_truth.cpl;
  }
}

void ScorePartial::Merge(const ScorePartial& other) {
  pairs += other.pairs;
  pairs_with_matches += other.pairs_with_matches;
  pairs_with_ground_truth += other.pairs_with_ground_truth;
  sum_avdisc += other.sum_avdisc;
  sum_avdisc_squares += other.sum_avdisc_squares;
  sum_poa += other.sum_poa;
  sum_cpl += other.sum_cpl;
}

DatasetScore FinishScores(const ScorePartial& partial, const ScdqemOptions& options) {
  DatasetScore dataset;
  dataset.pairs = partial.pairs;
  dataset.pairs_with_matches = partial.pairs_with_matches;
  dataset.pairs_with_ground_truth = partial.pairs_with_ground_truth;
  if (partial.pairs_with_matches == 0) {
    dataset.mean_avdisc = dataset.std_avdisc = dataset.dcb = dataset.sdc = kNaN;
  } else {
    const double n = partial.pairs_with_matches;
    dataset.mean_avdisc = partial.sum_avdisc / n;
    // Eq. 3 as printed subtracts DCB; the evident intent is the mean AVDISC (docs/scdqem.md).
    const double centre = options.sdc_formula == SdcFormula::kStdDev
                              ? dataset.mean_avdisc
                              : 1.0 / (1.0 + std::abs(dataset.mean_avdisc));
    const double variance =
        partial.sum_avdisc_squares / n - 2.0 * centre * dataset.mean_avdisc + centre * centre;
    dataset.std_avdisc = std::sqrt(std::max(0.0, variance));
    dataset.dcb = 1.0 / (1.0 + std::abs(dataset.mean_avdisc));
    dataset.sdc = 1.0 / (1.0 + dataset.std_avdisc);
  }
  if (partial.pairs_with_ground_truth > 0) {
    dataset.poa = partial.sum_poa / partial.pairs_with_ground_truth;
    dataset.cpl = partial.sum_cpl / partial.pairs_with_ground_truth;
  } else {
    dataset.poa = dataset.cpl = kNaN;
  }
  return dataset;
}

DatasetScore AggregateScores(const std::vector<PairScore>& pairs, const ScdqemOptions& options) {
  ScorePartial partial;
  for (const PairScore& pair : pairs) partial.Add(pair);
  return FinishScores(partial, options);
}

}  // namespace wide_baseline_stereo
