#pragma once
// SCDQEM stereo-data quality metrics (Kaczmarek 2025, paper 001 section 3):
//   calibration:  AVDISC per pair, DCB and SDC per dataset (3.1)
//   occlusions:   the occluded set C of Eq. 4 and POA (3.2)
//   completeness: CPL (3.3)
// Conventions (docs/scdqem.md explains each reading):
//   AVDISC = mean over kept matches of (y_left - y_right), in px. A right image whose content sits
//   1.5 px higher than in the left image (y_right = y_left - 1.5) gives AVDISC = +1.5.
//   Ground-truth disparity is CV_32F in left-image pixels, NaN where undefined, and a left pixel
//   (x, y) with disparity d corresponds to the right pixel (x - d, y).

#include "wide_baseline_stereo/scoring/features.h"

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace wide_baseline_stereo {

/// How CPL_e is computed. kIntersect: |G ∩ A| / |A| (stays in [0, 1]).
/// kLiteral: |G \ C| / |A| as printed (Eq. 6), which can exceed 1.
enum class CplReading { kIntersect, kLiteral };
/// How Eq. 4 decides that ground-truth pixel x (side-image column u = x - d) is occluded by a
/// defined pixel x_c > x on the same row with side column u_c = x_c - d_c.
/// kOrdering: u_c <= u + tolerance (any ordering violation; robust for subpixel GT).
/// kEquality: |u_c - u| <= tolerance (Eq. 4 as printed; with tolerance 0, exact equality).
enum class OcclusionRule { kOrdering, kEquality };
/// How SDC is computed. kStdDev: 1 / (1 + std of AVDISC) (the evident intent).
/// kPrinted: Eq. 3 as printed, with DCB in place of the mean of AVDISC.
enum class SdcFormula { kStdDev, kPrinted };

bool ParseCplReading(const std::string& name, CplReading* reading);
bool ParseSdcFormula(const std::string& name, SdcFormula* formula);
bool ParseOcclusionRule(const std::string& name, OcclusionRule* rule);
std::string OcclusionRuleName(OcclusionRule rule);
std::string CplReadingName(CplReading reading);
std::string SdcFormulaName(SdcFormula formula);

struct ScdqemOptions {
  FeatureOptions features;             // detector (default SURF, Hessian 400) and matching
  double h_threshold_px = 5.0;         // H: matches with |y_left - y_right| > H are discarded
  // Eq. 4 with a tolerance for subpixel ground truth (see OcclusionRule). With the default
  // ordering rule, 0 reproduces the paper's equality for integer disparities and flags every
  // ordering violation; 0.5 also flags surfaces slanted by more than 0.5 px of disparity per px.
  OcclusionRule occlusion_rule = OcclusionRule::kOrdering;
  double occlusion_tolerance_px = 0.0;
  // C smaller than this fraction of the defined ground-truth pixels counts as empty (POA_e = 1);
  // 0 is the literal reading. Sparse LiDAR ground truth needs a small value (e.g. 0.001).
  double occlusion_min_fraction = 0.0;
  double gt_undefined_at_or_below = 0.0;  // px; GT values <= this (and non-finite) are undefined
  int mask_occluded_value = 128;          // occlusion-mask value that marks a pixel occluded
  CplReading cpl_reading = CplReading::kIntersect;
  SdcFormula sdc_formula = SdcFormula::kStdDev;

  std::string Check() const;
  std::string Print() const;
};

/// Keypoint statistics of one pair (section 3.1).
struct CalibrationScore {
  int keypoints_left = 0;
  int keypoints_right = 0;
  int matches = 0;
  int matches_kept = 0;          // |dy| <= H
  double avdisc = 0.0;           // px; NaN when matches_kept == 0
  std::vector<float> kept_dy;    // y_left - y_right of each kept match, px
};

/// Ground-truth statistics of one pair (sections 3.2, 3.3).
struct GroundTruthScore {
  int defined_pixels = 0;        // |G|
  int occluded_pixels = 0;       // |C| (before occlusion_min_fraction)
  int occluded_marked = 0;       // |(U ∪ M) ∩ C|, M = pixels the mask marks occluded
  int matchable_pixels = 0;      // |A|: not in C, not mask-occluded, x - d inside the side image
  int matchable_with_gt = 0;     // |G ∩ A|
  int defined_not_occluded = 0;  // |G \ C|
  double poa = 1.0;              // POA_e
  double cpl = 0.0;              // CPL_e
};

struct PairScore {
  CalibrationScore calibration;
  bool has_ground_truth = false;
  GroundTruthScore ground_truth;
  std::string error;  // non-empty: the pair could not be scored, and why
};

struct DatasetScore {
  int pairs = 0;
  int pairs_with_matches = 0;  // enter mean/std of AVDISC
  double mean_avdisc = 0.0;    // px, NaN if no pair has matches
  double std_avdisc = 0.0;     // px, population standard deviation
  double dcb = 0.0;
  double sdc = 0.0;
  int pairs_with_ground_truth = 0;
  double poa = 0.0;  // NaN without ground truth
  double cpl = 0.0;  // NaN without ground truth
};

/// Applies the undefined rule: CV_32F copy with NaN where `raw` is non-finite or <= threshold.
cv::Mat NormalizeGroundTruth(const cv::Mat& raw, double undefined_at_or_below);

/// Eq. 4: CV_8U map, 255 where the pixel is occluded. `disparity` is CV_32F with NaN undefined.
cv::Mat OcclusionFromGroundTruth(const cv::Mat& disparity, double tolerance_px,
                                 OcclusionRule rule = OcclusionRule::kOrdering);

/// Section 3.1 on one pair of CV_8UC1 images of equal size.
CalibrationScore ScoreCalibration(const cv::Mat& left_gray, const cv::Mat& right_gray,
                                  const ScdqemOptions& options);

/// Sections 3.2 and 3.3. `disparity`: CV_32F, NaN undefined. `occlusion_mask`: empty or CV_8U of
/// the same size. `occlusion_map` (optional out): 255 where Eq. 4 (or the mask) flags occlusion.
GroundTruthScore ScoreGroundTruth(const cv::Mat& disparity, const cv::Mat& occlusion_mask,
                                  const ScdqemOptions& options, cv::Mat* occlusion_map = nullptr);

/// Scores a pair. `raw_disparity` may be empty (no GT); undefined values follow the options.
/// Mismatched sizes or types give a PairScore with `error` set, never an exception.
PairScore ScorePair(const cv::Mat& left_gray, const cv::Mat& right_gray,
                    const cv::Mat& raw_disparity, const cv::Mat& occlusion_mask,
                    const ScdqemOptions& options, cv::Mat* occlusion_map = nullptr);

/// What the dataset figures need from a set of pairs, as sums, so that the sets of several
/// processes (shards) merge exactly: scdqem_scorer's JSON "partial", scdqem_merge.
struct ScorePartial {
  int pairs = 0, pairs_with_matches = 0, pairs_with_ground_truth = 0;
  double sum_avdisc = 0, sum_avdisc_squares = 0;  // over the pairs with kept matches, px, px^2
  double sum_poa = 0, sum_cpl = 0;  // of POA_e, CPL_e over the pairs with ground truth
  void Add(const PairScore& pair);  // pairs with `error` are not counted
  void Merge(const ScorePartial& other);
};

/// The dataset figures from the sums: the standard deviation about the centre c is
/// sqrt(sum v^2 / n - 2 c mean + c^2) (population).
DatasetScore FinishScores(const ScorePartial& partial, const ScdqemOptions& options);

/// DCB, SDC, POA, CPL over the pairs that were scored (pairs with `error` are skipped).
DatasetScore AggregateScores(const std::vector<PairScore>& pairs, const ScdqemOptions& options);

}  // namespace wide_baseline_stereo
