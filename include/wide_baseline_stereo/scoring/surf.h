#pragma once
// SURF (Bay, Tuytelaars, Van Gool, "Speeded-Up Robust Features", ECCV 2006 / CVIU 2008),
// written for this package because Debian's OpenCV ships without the nonfree xfeatures2d module.
// Fast-Hessian detection on an integral image, Haar-wavelet orientation and the 64-dimensional
// descriptor. Responses are normalised like OpenCV's SURF, so hessian_threshold = 400 means
// the same as cv::xfeatures2d::SURF::create(400) on 8-bit images.

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace wide_baseline_stereo {

struct SurfOptions {
  double hessian_threshold = 400.0;  // det(H) threshold on box-filter responses, 8-bit intensity^2
  int octaves = 4;                   // number of octaves; filter sizes double per octave
  int octave_layers = 3;             // interior layers per octave (NMS runs on these)
  bool upright = false;              // true: skip orientation (U-SURF), angle stays 0
  int max_keypoints = 0;             // keep the strongest N keypoints; 0 = keep all

  /// Empty when valid, else a sentence saying what is wrong.
  std::string Check() const;
  std::string Print() const;
};

/// Detects SURF keypoints and computes their 64-float descriptors (one row each, L2-normalised).
/// `image` must be CV_8UC1. KeyPoint::size is the filter side length in pixels (as in OpenCV),
/// KeyPoint::angle is in degrees, KeyPoint::response is det(H), KeyPoint::class_id the sign of
/// the Laplacian (+1 / -1).
void DetectAndDescribeSurf(const cv::Mat& image, const SurfOptions& options,
                           std::vector<cv::KeyPoint>* keypoints, cv::Mat* descriptors);

}  // namespace wide_baseline_stereo
