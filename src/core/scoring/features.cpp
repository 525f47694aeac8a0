#include "wide_baseline_stereo/scoring/features.h"

#include <opencv2/features2d.hpp>

#include <sstream>

namespace wide_baseline_stereo {

bool ParseDetectorKind(const std::string& name, DetectorKind* kind) {
  if (name == "surf") *kind = DetectorKind::kSurf;
  else if (name == "sift") *kind = DetectorKind::kSift;
  else if (name == "akaze") *kind = DetectorKind::kAkaze;
  else if (name == "orb") *kind = DetectorKind::kOrb;
  else return false;
  return true;
}

std::string DetectorName(DetectorKind kind) {
  switch (kind) {
    case DetectorKind::kSurf: return "surf";
    case DetectorKind::kSift: return "sift";
    case DetectorKind::kAkaze: return "akaze";
    case DetectorKind::kOrb: return "orb";
  }
  return "unknown";
}

std::string FeatureOptions::Check() const {
  if (detector == DetectorKind::kSurf) {
    const std::string surf_error = surf.Check();
    if (!surf_error.empty()) return "surf: " + surf_error;
  }
  if (max_features < 0) return "max_features must be >= 0 (0 = detector default)";
  if (!(ratio_test == 0.0 || (ratio_test > 0.0 && ratio_test < 1.0))) {
    return "ratio_test must be 0 (off) or in (0, 1)";
  }
  return "";
}

std::string FeatureOptions::Print() const {
  std::ostringstream out;
  out << "FeatureOptions{detector=" << DetectorName(detector) << ", " << surf.Print()
      << ", max_features=" << max_features << ", ratio_test=" << ratio_test
      << ", cross_check=" << cross_check << "}";
  return out.str();
}

FeatureSet DetectAndDescribe(const cv::Mat& gray, const FeatureOptions& options) {
  CV_Assert(gray.type() == CV_8UC1);
  FeatureSet features;
  cv::Ptr<cv::Feature2D> detector;
  switch (options.detector) {
    case DetectorKind::kSurf:
      DetectAndDescribeSurf(gray, options.surf, &features.keypoints, &features.descriptors);
      return features;
    case DetectorKind::kSift:
      detector = cv::SIFT::create(options.max_features);
      break;
    case DetectorKind::kAkaze:
      detector = cv::AKAZE::create();
      break;
    case DetectorKind::kOrb:
      detector = cv::ORB::create(options.max_features > 0 ? options.max_features : 5000);
      break;
  }
  detector->detectAndCompute(gray, cv::noArray(), features.keypoints, features.descriptors);
  return features;
}

std::vector<cv::DMatch> MatchFeatures(const FeatureSet& left, const FeatureSet& right,
                                      const FeatureOptions& options) {
  std::vector<cv::DMatch> matches;
  if (left.descriptors.empty() || right.descriptors.empty()) return matches;
  const int norm = left.descriptors.depth() == CV_8U ? cv::NORM_HAMMING : cv::NORM_L2;
  cv::BFMatcher matcher(norm, false);
  const bool ours = norm == cv::NORM_L2 && KnnMatchL2Supported(left.descriptors, right.descriptors);
  // The best match of each row of `query` in `train`.
  auto best_matches = [&](const cv::Mat& query, const cv::Mat& train) {
    std::vector<cv::DMatch> best;
    if (!ours) {
      matcher.match(query, train, best);
      return best;
    }
    for (const auto& candidates : KnnMatchL2(query, train, 1)) best.push_back(candidates[0]);
    return best;
  };
  if (options.ratio_test > 0.0 && right.descriptors.rows >= 2) {
    std::vector<std::vector<cv::DMatch>> knn;
    if (ours) {
      knn = KnnMatchL2(left.descriptors, right.descriptors, 2);
    } else {
      matcher.knnMatch(left.descriptors, right.descriptors, knn, 2);
    }
    for (const auto& candidates : knn) {
      if (candidates.size() == 2 &&
          candidates[0].distance < options.ratio_test * candidates[1].distance) {
        matches.push_back(candidates[0]);
      }
    }
  } else {
    matches = best_matches(left.descriptors, right.descriptors);
  }
  if (options.cross_check) {
    const std::vector<cv::DMatch> backward = best_matches(right.descriptors, left.descriptors);
    std::vector<cv::DMatch> mutual;
    for (const cv::DMatch& match : matches) {
      if (backward[match.trainIdx].trainIdx == match.queryIdx) mutual.push_back(match);
    }
    matches.swap(mutual);
  }
  return matches;
}

}  // namespace wide_baseline_stereo
