#pragma once
// Seeded synthetic test images shared by the core tests.

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdint>

namespace wide_baseline_stereo {
namespace testing_images {

/// Blobs and lines of many sizes on a smooth background: corners and blobs at every scale.
inline cv::Mat TexturedImage(int width, int height, uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat image(height, width, CV_8UC1, cv::Scalar(128));
  cv::Mat noise(height / 8 + 1, width / 8 + 1, CV_8UC1);
  rng.fill(noise, cv::RNG::UNIFORM, 60, 200);
  cv::resize(noise, image, image.size(), 0, 0, cv::INTER_CUBIC);
  const int shapes = width * height / 900;
  for (int i = 0; i < shapes; ++i) {
    const cv::Point centre(rng.uniform(0, width), rng.uniform(0, height));
    const int radius = rng.uniform(2, 14);
    const int value = rng.uniform(0, 256);
    if (i % 3 == 0) {
      cv::rectangle(image, centre, centre + cv::Point(radius * 2, radius), cv::Scalar(value),
                    cv::FILLED, cv::LINE_AA);
    } else {
      cv::circle(image, centre, radius, cv::Scalar(value), cv::FILLED, cv::LINE_AA);
    }
  }
  cv::GaussianBlur(image, image, cv::Size(0, 0), 0.8);
  return image;
}

/// 2x3 affine that moves content by (dx, dy) px.
inline cv::Mat Translation(double dx, double dy) {
  return cv::Mat(cv::Matx23d(1, 0, dx, 0, 1, dy));
}

/// Warps `image` by the 2x3 affine `transform` (linear interpolation, reflected border).
inline cv::Mat Warp(const cv::Mat& image, const cv::Mat& transform) {
  cv::Mat out;
  cv::warpAffine(image, out, transform, image.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT101);
  return out;
}

}  // namespace testing_images
}  // namespace wide_baseline_stereo
