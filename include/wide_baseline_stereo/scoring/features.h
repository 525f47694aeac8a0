#pragma once
// Keypoint detection, description and brute-force matching behind one interface, so the
// SCDQEM scorer can switch between our SURF and OpenCV's SIFT, AKAZE and ORB.

#include "wide_baseline_stereo/scoring/surf.h"

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace wide_baseline_stereo {

enum class DetectorKind { kSurf, kSift, kAkaze, kOrb };

/// "surf" | "sift" | "akaze" | "orb"; returns false for anything else.
bool ParseDetectorKind(const std::string& name, DetectorKind* kind);
std::string DetectorName(DetectorKind kind);

struct FeatureOptions {
  DetectorKind detector = DetectorKind::kSurf;  // paper 001 default
  SurfOptions surf;                             // used when detector == kSurf
  int max_features = 0;       // SIFT/ORB cap on keypoints; 0 = detector default (ORB: 5000)
  double ratio_test = 0.0;    // Lowe ratio (e.g. 0.8) on the two best matches; 0 = plain best match
  bool cross_check = false;   // keep only mutual best matches

  std::string Check() const;
  std::string Print() const;
};

struct FeatureSet {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;  // one row per keypoint; CV_32F (SURF, SIFT) or CV_8U (AKAZE, ORB)
};

/// Detects and describes keypoints on a CV_8UC1 image.
FeatureSet DetectAndDescribe(const cv::Mat& gray, const FeatureOptions& options);

/// Brute-force matching: L2 for float descriptors (KnnMatchL2 where it applies, else OpenCV's
/// BFMatcher), Hamming for binary ones. queryIdx indexes `left`, trainIdx indexes `right`.
std::vector<cv::DMatch> MatchFeatures(const FeatureSet& left, const FeatureSet& right,
                                      const FeatureOptions& options);

/// True where KnnMatchL2 takes the descriptors: both CV_32FC1, the same width, a multiple of 8.
bool KnnMatchL2Supported(const cv::Mat& query, const cv::Mat& train);
/// BFMatcher(NORM_L2).knnMatch for k = 1 or 2 in SIMD (AVX2 and FMA chosen at run time): per
/// query row the nearest train row (the first on ties) and, for k = 2, the runner-up's distance
/// (its trainIdx is -1: the ratio test needs only the distance). Distances are summed in
/// another order than BFMatcher's, so they agree with its to rounding. `baseline_kernel`: the
/// compiler's baseline SIMD build even where AVX2 is there (for tests).
std::vector<std::vector<cv::DMatch>> KnnMatchL2(const cv::Mat& query, const cv::Mat& train, int k,
                                                bool baseline_kernel = false);

}  // namespace wide_baseline_stereo
