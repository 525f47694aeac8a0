#include "wide_baseline_stereo/stereo/dense/dense_matching.h"
#include "wide_baseline_stereo/stereo/pipeline/pair_pipeline.h"
#include "wide_baseline_stereo/stereo/dense/runner_up.h"

#include "test_images.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>

namespace wbs = wide_baseline_stereo;
using wbs::testing_images::TexturedImage;
using wbs::testing_images::Warp;

namespace {
constexpr uint64_t kSeed = 17;

cv::Mat Noisy(const cv::Mat& image, uint64_t seed) {
  cv::Mat noise(image.size(), CV_16S), out;
  cv::RNG(seed).fill(noise, cv::RNG::NORMAL, 0, 1.0);
  cv::Mat wide;
  image.convertTo(wide, CV_16S);
  cv::Mat sum = wide + noise;
  sum.convertTo(out, CV_8U);
  return out;
}
// A pair with an exact sub-pixel disparity and no interpolation blur in one image only: both
// views are area-downsampled from one 4x image, shifted by a whole number of its pixels.
void ShiftedPair(double disparity, uint64_t seed, cv::Mat* left, cv::Mat* right) {
  const cv::Mat big = TexturedImage(4 * 320 + 200, 4 * 240, seed);
  const int shift = static_cast<int>(std::lround(4 * disparity));
  // right(x - d) = left(x): the right view starts 4 d big pixels further into the texture.
  cv::resize(big(cv::Rect(0, 0, 4 * 320, 4 * 240)), *left, {320, 240}, 0, 0, cv::INTER_AREA);
  cv::resize(big(cv::Rect(shift, 0, 4 * 320, 4 * 240)), *right, {320, 240}, 0, 0, cv::INTER_AREA);
}

// ml_sgm's disparity over [0, disparities) once `change` has set the options under test.
cv::Mat SemiGlobalDisparity(const cv::Mat& left, const cv::Mat& right, int disparities,
                            const std::function<void(wbs::DenseMatchOptions*)>& change) {
  wbs::DenseMatchOptions options;
  options.algorithm = "ml_sgm";
  options.num_disparities = disparities;
  change(&options);
  const wbs::DisparityResult result = wbs::ComputeDisparity(left, right, options);
  EXPECT_EQ(result.error, "");
  return result.disparity;
}

// Rows above `near_row` at `far_disparity` px and the rows from it on at `near_disparity` px,
// both area-downsampled from one 4x texture (exact disparities, whole px).
void RowBandPair(uint64_t seed, int far_disparity, int near_disparity, int near_row, cv::Mat* left, cv::Mat* right) {
  const cv::Mat big = TexturedImage(4 * 320 + 400, 4 * 240, seed);
  cv::Mat far_right, near_right;
  cv::resize(big(cv::Rect(0, 0, 4 * 320, 4 * 240)), *left, {320, 240}, 0, 0, cv::INTER_AREA);
  cv::resize(big(cv::Rect(4 * far_disparity, 0, 4 * 320, 4 * 240)), far_right, {320, 240}, 0, 0, cv::INTER_AREA);
  cv::resize(big(cv::Rect(4 * near_disparity, 0, 4 * 320, 4 * 240)), near_right, {320, 240}, 0, 0,
             cv::INTER_AREA);
  *right = far_right.clone();
  const cv::Rect below(0, near_row, 320, 240 - near_row);
  near_right(below).copyTo((*right)(below));
}

}  // namespace

TEST(DenseMatching, KnownConstantDisparityWithinTwoHundredthsOfAPixel) {
  const double disparity = 12.25;
  cv::Mat left, right;
  ShiftedPair(disparity, kSeed, &left, &right);
  wbs::DenseMatchOptions options;
  options.num_disparities = 32;
  options.subpixel_iterations = 3;  // off by default: it costs bad-1 on Middlebury (docs/dense_matching.md)
  const wbs::DisparityResult result = wbs::ComputeDisparity(left, right, options);
  ASSERT_EQ(result.error, "");
  const cv::Rect inner(40, 20, 240, 200);
  const cv::Mat d = result.disparity(inner);
  const cv::Mat valid = d == d;
  ASSERT_GT(cv::countNonZero(valid), 0.95 * inner.area()) << "seed " << kSeed;
  std::vector<float> values;
  for (int y = 0; y < d.rows; ++y) {
    for (int x = 0; x < d.cols; ++x) {
      if (std::isfinite(d.at<float>(y, x))) values.push_back(d.at<float>(y, x));
    }
  }
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  std::cout << "median " << values[values.size() / 2] << " mean " << cv::mean(d, valid)[0] << "\n";
  // The target, 0.02 px. Measured: median 12.2489, mean 12.2491 with three Gauss-Newton steps
  // (12.2327 when they resampled the right view alone, with INTER_CUBIC's kernel); the parabola
  // alone gives 12.219 (a 0.031 px pull to the whole pixel).
  EXPECT_NEAR(values[values.size() / 2], disparity, 0.02);
  EXPECT_NEAR(cv::mean(d, valid)[0], disparity, 0.02);
  double worst = 0;
  for (int y = 0; y < d.rows; ++y) {
    for (int x = 0; x < d.cols; ++x) {
      if (std::isfinite(d.at<float>(y, x))) worst = std::max(worst, std::abs(d.at<float>(y, x) - disparity));
    }
  }
  EXPECT_LT(worst, 0.25);
  // sigma_d is reported where the disparity is, and is small on good texture.
  EXPECT_LT(cv::mean(result.sigma(inner), valid)[0], 0.2);
}

// Ground seen from a mast: the disparity grows down the image, here by 0.25 px per row, so a
// 15 px window spans 3.5 px of it. Both views are area-downsampled from one 4x image, the right
// one sheared by the disparity first, and carry 1 DN of noise.
void SlantedPair(double slope, uint64_t seed, cv::Mat* left, cv::Mat* right, double* first_disparity) {
  const cv::Mat big = TexturedImage(4 * 320, 4 * 240, seed);
  *first_disparity = 6.0;
  cv::Mat map_x(big.size(), CV_32F), map_y(big.size(), CV_32F);
  for (int y = 0; y < big.rows; ++y) {
    const double row = (y + 0.5) / 4 - 0.5;  // the small image's row
    for (int x = 0; x < big.cols; ++x) {
      map_x.at<float>(y, x) = static_cast<float>(x + 4 * (*first_disparity + slope * row));  // right(x - d) = left(x)
      map_y.at<float>(y, x) = static_cast<float>(y);
    }
  }
  cv::Mat sheared;
  cv::remap(big, sheared, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REFLECT101);
  cv::Mat small_left, small_right;
  cv::resize(big, small_left, {320, 240}, 0, 0, cv::INTER_AREA);
  cv::resize(sheared, small_right, {320, 240}, 0, 0, cv::INTER_AREA);
  *left = Noisy(small_left, seed + 1);
  *right = Noisy(small_right, seed + 2);
}

// The error of ml_sgm's disparity against a known one over the inner part of the view.
struct DisparityErrors {
  double bias = 0, rms = 0;
  int count = 0;
};
DisparityErrors ErrorsAgainst(const cv::Mat& disparity, const std::function<double(int, int)>& truth) {
  DisparityErrors out;
  double sum = 0, squares = 0;
  for (int y = 30; y < 210; ++y) {
    for (int x = 80; x < 280; ++x) {
      const float d = disparity.at<float>(y, x);
      if (!std::isfinite(d)) continue;
      const double e = d - truth(x, y);
      sum += e;
      squares += e * e;
      ++out.count;
    }
  }
  if (out.count > 0) {
    out.bias = sum / out.count;
    out.rms = std::sqrt(squares / out.count);
  }
  return out;
}

// The sub-pixel steps fit a plane to the window: on slanted ground they take away what a
// constant window misses, and taking more of them does not fit the noise. Measured: slanted rms
// 0.355 px (parabola) -> 0.010 px (three steps); flat 0.037 -> 0.008 -> 0.008 px after 0, 3, 10.
// The steps before (each pixel's own error summed over a constant window) gave 0.277 px on the
// slanted pair, and drifted towards a per-pixel fit of the noise: 0.036 -> 0.154 px after ten.
TEST(DenseMatching, SubpixelStepsFitASlantedWindowAndDoNotFitTheNoise) {
  auto errors = [](const cv::Mat& left, const cv::Mat& right, int disparities, int steps,
                   const std::function<double(int, int)>& truth) {
    wbs::DenseMatchOptions options;
    options.algorithm = "ml_sgm";
    options.num_disparities = disparities;
    options.subpixel_iterations = steps;
    const wbs::DisparityResult result = wbs::ComputeDisparity(left, right, options);
    EXPECT_EQ(result.error, "");
    return ErrorsAgainst(result.disparity, truth);
  };
  cv::Mat left, right;
  double first = 0;
  const double slope = 0.25;
  SlantedPair(slope, kSeed, &left, &right, &first);
  auto slanted = [&](int, int y) { return first + slope * y; };
  const DisparityErrors parabola = errors(left, right, 80, 0, slanted), steps = errors(left, right, 80, 3, slanted);
  std::cout << "slanted: parabola bias " << parabola.bias << " rms " << parabola.rms << " px (" << parabola.count
            << "), three steps bias " << steps.bias << " rms " << steps.rms << " px (" << steps.count << ")\n";
  ASSERT_GT(steps.count, 30000);
  EXPECT_LT(steps.rms, 0.6 * parabola.rms);
  EXPECT_LT(std::abs(steps.bias), 0.01);

  cv::Mat flat_left, flat_right;
  ShiftedPair(10.25, kSeed, &flat_left, &flat_right);
  flat_left = Noisy(flat_left, 5);
  flat_right = Noisy(flat_right, 6);
  auto flat = [](int, int) { return 10.25; };
  const DisparityErrors none = errors(flat_left, flat_right, 32, 0, flat), three = errors(flat_left, flat_right, 32, 3, flat),
                        ten = errors(flat_left, flat_right, 32, 10, flat);
  std::cout << "flat: rms after 0 / 3 / 10 steps " << none.rms << " / " << three.rms << " / " << ten.rms << " px\n";
  EXPECT_LT(three.rms, 1.1 * none.rms);
  EXPECT_LT(ten.rms, 1.1 * three.rms);
}

// The sub-pixel steps resample both views at mirrored phases (WarpAtMirroredPhases), so that the
// interpolator's position error cancels whatever the texture's spectrum. Resampling the right
// view alone pulled them towards whole pixels or pushed them away, by an amount that depends on
// the texture and the kernel, an error every pair of a traverse repeats at the same disparity.
// Measured, median error at 10.25 / 10.5 / 10.75 px: -0.0014, -0.0004, +0.0008 px; the right view
// alone gave -0.018, -0.000, +0.018 px with INTER_CUBIC's kernel (A = -0.75) and +0.029, +0.000,
// -0.029 px with Keys' (A = -0.5).
TEST(DenseMatching, SubpixelStepsAreNotPulledTowardsWholePixels) {
  for (const double disparity : {10.25, 10.5, 10.75}) {
    cv::Mat left, right;
    ShiftedPair(disparity, kSeed, &left, &right);
    wbs::DenseMatchOptions options;
    options.algorithm = "ml_sgm";
    options.num_disparities = 32;
    options.subpixel_iterations = 3;
    const wbs::DisparityResult result =
        wbs::ComputeDisparity(Noisy(left, 5), Noisy(right, 6), options);
    ASSERT_EQ(result.error, "");
    const DisparityErrors e = ErrorsAgainst(result.disparity, [&](int, int) { return disparity; });
    std::vector<float> values;
    for (int y = 20; y < 220; ++y) {
      for (int x = 40; x < 280; ++x) {
        const float d = result.disparity.at<float>(y, x);
        if (std::isfinite(d)) values.push_back(d);
      }
    }
    ASSERT_GT(values.size(), 30000u);
    std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
    const double median_error = values[values.size() / 2] - disparity;
    std::cout << disparity << " px: median error " << median_error << ", bias " << e.bias << ", rms " << e.rms << "\n";
    EXPECT_LT(std::abs(median_error), 0.005) << disparity;
  }
}

// subpixel_max_shift_px bounds how far the steps take a disparity from the parabola's (an
// occlusion edge's window blends two surfaces): on the slanted pair, where the parabola is off
// by 0.36 px RMS, no disparity moves further than 0.1 px, and without the bound many do.
TEST(DenseMatching, SubpixelStepsStayWithinTheirMaximumShift) {
  cv::Mat left, right;
  double first = 0;
  SlantedPair(0.25, kSeed, &left, &right, &first);
  auto disparity = [&](int steps, double max_shift) {
    wbs::DenseMatchOptions options;
    options.algorithm = "ml_sgm";
    options.num_disparities = 80;
    options.subpixel_iterations = steps;
    options.subpixel_max_shift_px = max_shift;
    options.speckle_window_px = 0;  // the same pixels with and without the steps
    const wbs::DisparityResult result = wbs::ComputeDisparity(left, right, options);
    EXPECT_EQ(result.error, "");
    return result.disparity;
  };
  const cv::Mat parabola = disparity(0, 0), bounded = disparity(3, 0.1), free = disparity(3, 0);
  double worst_bounded = 0;
  int compared = 0, moved_free = 0;
  for (int y = 0; y < parabola.rows; ++y) {
    for (int x = 0; x < parabola.cols; ++x) {
      const float p = parabola.at<float>(y, x), b = bounded.at<float>(y, x), f = free.at<float>(y, x);
      if (!std::isfinite(p) || !std::isfinite(b) || !std::isfinite(f)) continue;
      ++compared;
      worst_bounded = std::max(worst_bounded, static_cast<double>(std::abs(b - p)));
      moved_free += std::abs(f - p) > 0.1f;
    }
  }
  std::cout << compared << " pixels: bounded moved at most " << worst_bounded << " px; unbounded moved " << moved_free
            << " more than 0.1 px\n";
  ASSERT_GT(compared, 30000);
  EXPECT_LE(worst_bounded, 0.1 + 1e-5);
  EXPECT_GT(moved_free, compared / 4);
  wbs::DenseMatchOptions wrong;
  wrong.subpixel_max_shift_px = -1;
  EXPECT_NE(wrong.Check().find("subpixel_max_shift_px"), std::string::npos);
}

TEST(DenseMatching, SigmaPredictsTheObservedError) {
  cv::Mat left, right;
  ShiftedPair(8.75, kSeed, &left, &right);
  const wbs::DisparityResult result =
      wbs::ComputeDisparity(Noisy(left, 4), Noisy(right, 3), wbs::DenseMatchOptions());
  double squares = 0, predicted = 0, sum = 0;
  int n = 0;
  for (int y = 20; y < 220; ++y) {
    for (int x = 40; x < 280; ++x) {
      const float d = result.disparity.at<float>(y, x);
      if (!std::isfinite(d)) continue;
      squares += (d - 8.75) * (d - 8.75);
      sum += d - 8.75;
      predicted += result.sigma.at<float>(y, x) * result.sigma.at<float>(y, x);
      ++n;
    }
  }
  ASSERT_GT(n, 30000);
  const double rms = std::sqrt(squares / n), predicted_rms = std::sqrt(predicted / n), bias = sum / n;
  const double spread = std::sqrt(std::max(0.0, squares / n - bias * bias));
  std::cout << "observed rms " << rms << " px (bias " << bias << ", spread " << spread << "), predicted "
            << predicted_rms << " px\n";
  EXPECT_LT(rms, 0.1);
  // Measured: the error is a 0.031 px bias (the parabola's pull to whole pixels, which the
  // Gauss-Newton steps remove: KnownConstantDisparity...) and a 0.019 px spread, which sigma_d
  // (0.022) predicts: 1.15x. sigma_d is the random part; the bias bound is 1.5x the measured.
  EXPECT_LT(std::abs(bias), 0.047);
  EXPECT_GT(predicted_rms, 0.7 * spread);
  EXPECT_LT(predicted_rms, 1.3 * spread);
}

// OpenCV's matchers have no sigma_d of their own: every disparity they give gets the window
// fit's, and it predicts their error as ml's predicts ml's.
TEST(DenseMatching, OpenCvMatchersStateASigmaForEveryDisparity) {
  cv::Mat left, right;
  ShiftedPair(8.75, kSeed, &left, &right);
  for (const char* algorithm : {"sgbm", "bm"}) {
    wbs::DenseMatchOptions options;
    options.algorithm = algorithm;
    options.num_disparities = 32;
    const wbs::DisparityResult result = wbs::ComputeDisparity(Noisy(left, 4), Noisy(right, 3), options);
    ASSERT_EQ(result.error, "") << algorithm;
    EXPECT_EQ(result.sigma_source, "window_fit");
    double squares = 0, predicted = 0;
    int n = 0, without_sigma = 0;
    for (int y = 0; y < left.rows; ++y) {
      for (int x = 0; x < left.cols; ++x) {
        const float d = result.disparity.at<float>(y, x), s = result.sigma.at<float>(y, x);
        if (!std::isfinite(d)) {
          EXPECT_FALSE(std::isfinite(s)) << algorithm << " sigma without a disparity at " << x << ", " << y;
          continue;
        }
        if (!(std::isfinite(s) && s > 0)) ++without_sigma;
        if (y < 20 || y >= 220 || x < 40 || x >= 280) continue;
        squares += (d - 8.75) * (d - 8.75);
        predicted += s * s;
        ++n;
      }
    }
    EXPECT_EQ(without_sigma, 0) << algorithm;
    ASSERT_GT(n, 20000) << algorithm;
    const double rms = std::sqrt(squares / n), predicted_rms = std::sqrt(predicted / n);
    std::cout << algorithm << ": observed rms " << rms << " px, predicted " << predicted_rms << " px\n";
    // Measured 0.31 predicted against 0.23 observed (sgbm), 0.083 against 0.063 (bm): 1.3x;
    // the bounds are that ratio /1.5 and x1.5.
    EXPECT_GT(predicted_rms, 0.9 * rms) << algorithm;
    EXPECT_LT(predicted_rms, 2.0 * rms) << algorithm;
  }
}

// A surface whose disparity changes along the rows (ground seen from a mast): a flat window
// meets a spread of disparities that its fit's residual does not show; the slant term adds it.
TEST(DenseMatching, SigmaGrowsOnSlantedSurfaces) {
  const cv::Mat left = TexturedImage(320, 240, kSeed);
  cv::Mat map_x(left.size(), CV_32F), map_y(left.size(), CV_32F);
  const double slope = 0.1;  // px of disparity per row
  for (int y = 0; y < left.rows; ++y) {
    for (int x = 0; x < left.cols; ++x) {
      map_x.at<float>(y, x) = static_cast<float>(x + 6.0 + slope * y);  // right(x - d) = left(x)
      map_y.at<float>(y, x) = static_cast<float>(y);
    }
  }
  cv::Mat right;
  cv::remap(left, right, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REFLECT101);
  wbs::DenseMatchOptions options;
  options.num_disparities = 48;
  auto mean_sigma = [&](double factor) {
    options.sigma_slant_factor = factor;
    const wbs::DisparityResult result = wbs::ComputeDisparity(left, right, options);
    const cv::Rect inner(60, 30, 200, 180);
    const cv::Mat valid = result.disparity(inner) == result.disparity(inner);
    EXPECT_GT(cv::countNonZero(valid), inner.area() / 2);
    return cv::mean(result.sigma(inner), valid)[0];
  };
  const double without = mean_sigma(0.0), with = mean_sigma(0.3);
  std::cout << "mean sigma_d without the slant term " << without << " px, with " << with << " px\n";
  // 0.3 r |grad d| = 0.3 x 7 x 0.1 = 0.21 px, added in quadrature.
  EXPECT_NEAR(with, std::sqrt(without * without + 0.21 * 0.21), 0.03);
}

// A foreground square at 20 px over a background at 5 px: the background just left of the
// square is seen by the left view only. Its matches are wrong, and the left-right check, made
// from the same window sums as the left view's, removes them (the likelihood pruning, which
// catches most of them too, is off here).
TEST(DenseMatching, LeftRightCheckRemovesTheHalfOccludedBand) {
  const cv::Mat background = TexturedImage(400, 200, 3), foreground = TexturedImage(400, 200, 4);
  const cv::Rect square(180, 50, 100, 100);
  cv::Mat left(200, 320, CV_8U), right(200, 320, CV_8U);
  for (int y = 0; y < 200; ++y) {
    for (int x = 0; x < 320; ++x) {
      left.at<uint8_t>(y, x) =
          square.contains({x, y}) ? foreground.at<uint8_t>(y, x) : background.at<uint8_t>(y, x);
      // right(x) = left(x + d): the square at d = 20, the background at d = 5.
      right.at<uint8_t>(y, x) = square.contains({x + 20, y}) ? foreground.at<uint8_t>(y, x + 20)
                                                             : background.at<uint8_t>(y, x + 5);
    }
  }
  auto wrong_in_band = [&](bool check) {
    wbs::DenseMatchOptions options;
    options.num_disparities = 32;
    options.left_right_check = check;
    // The likelihood pruning alone removes most of this band; off, so the check is seen alone.
    options.min_mean_log_likelihood = -100;
    options.min_likelihood_margin = 0;
    options.max_sigma_px = 100;
    options.speckle_window_px = 0;
    const wbs::DisparityResult result = wbs::ComputeDisparity(left, right, options);
    EXPECT_EQ(result.error, "");
    if (check) {
      EXPECT_GT(result.pruned_left_right, 0);
    }
    int wrong = 0;
    // Background pixels left of the square that the right view sees as the square: x in [165, 180).
    for (int y = 60; y < 140; ++y) {
      for (int x = 165; x < 180; ++x) {
        const float d = result.disparity.at<float>(y, x);
        wrong += std::isfinite(d) && std::abs(d - 5.0f) > 1.0f;
      }
    }
    // The visible background and the square stay.
    int good = 0;
    for (int y = 60; y < 140; ++y) {
      for (int x = 200; x < 260; ++x)
        good += std::abs(result.disparity.at<float>(y, x) - 20.0f) <= 1.0f;
      for (int x = 60; x < 140; ++x)
        good += std::abs(result.disparity.at<float>(y, x) - 5.0f) <= 1.0f;
    }
    EXPECT_GT(good, 0.9 * 80 * 140);
    return wrong;
  };
  const int without = wrong_in_band(false), with = wrong_in_band(true);
  std::cout << "wrong estimates in the half-occluded band: " << without << " without the check, "
            << with << " with it\n";
  EXPECT_GT(without, 100);
  EXPECT_LT(with, without / 3);  // measured 148 -> 31
}

TEST(DenseMatching, PruningRemovesAnInjectedSpeckle) {
  cv::Mat disparity(60, 60, CV_32F, cv::Scalar(10.0f));
  disparity(cv::Rect(20, 20, 4, 4)).setTo(30.0f);  // a 16-pixel island
  EXPECT_EQ(wbs::RemoveSpeckles(&disparity, 100, 2.0), 16);
  EXPECT_TRUE(std::isnan(disparity.at<float>(21, 21)));
  EXPECT_FLOAT_EQ(disparity.at<float>(5, 5), 10.0f);
  EXPECT_EQ(wbs::RemoveSpeckles(&disparity, 100, 2.0), 0);  // the large region stays
}

TEST(DenseMatching, TexturelessAndOccludedPixelsGetNoEstimate) {
  cv::Mat left = TexturedImage(320, 240, kSeed);
  left(cv::Rect(100, 60, 80, 80)).setTo(120);  // no texture there
  const cv::Mat right = Warp(left, wbs::testing_images::Translation(-10, 0));
  const wbs::DisparityResult result =
      wbs::ComputeDisparity(Noisy(left, 5), Noisy(right, 6), wbs::DenseMatchOptions());
  const cv::Mat inside = result.disparity(cv::Rect(120, 80, 40, 40));
  EXPECT_LT(cv::countNonZero(inside == inside), 0.1 * inside.total());
  EXPECT_GT(result.pruned_likelihood + result.pruned_ambiguous + result.pruned_sigma +
                result.pruned_speckle,
            1000);
}

// Beside a textureless square the fit window holds fewer estimated pixels; sigma_d there is
// divided by f^power, f that window's fraction of estimated pixels, and nothing else moves.
TEST(DenseMatching, SigmaGrowsWhereTheFitWindowLostItsNeighbours) {
  cv::Mat left = TexturedImage(320, 240, kSeed);
  left(cv::Rect(100, 60, 80, 80)).setTo(120);
  const cv::Mat right = Warp(left, wbs::testing_images::Translation(-10, 0));
  wbs::DenseMatchOptions options;
  options.algorithm = "ml_sgm";
  options.num_disparities = 32;
  const cv::Mat noisy_left = Noisy(left, 5), noisy_right = Noisy(right, 6);
  const wbs::DisparityResult plain = wbs::ComputeDisparity(noisy_left, noisy_right, options);
  options.sigma_support_power = 0.5;
  const wbs::DisparityResult supported = wbs::ComputeDisparity(noisy_left, noisy_right, options);
  ASSERT_EQ(plain.error, "");
  ASSERT_EQ(supported.error, "");
  const int r = options.sgm_subpixel_radius_px;
  int full = 0, partial = 0;
  double largest_ratio = 1;
  for (int y = 0; y < left.rows; ++y) {
    for (int x = 0; x < left.cols; ++x) {
      const float d = plain.disparity.at<float>(y, x);
      ASSERT_EQ(d == d, supported.disparity.at<float>(y, x) == supported.disparity.at<float>(y, x));
      if (!(d == d)) continue;
      ASSERT_EQ(d, supported.disparity.at<float>(y, x));
      int estimated = 0;
      for (int dy = -r; dy <= r; ++dy) {
        for (int dx = -r; dx <= r; ++dx) {
          const int yy = y + dy, xx = x + dx;
          if (yy < 0 || xx < 0 || yy >= left.rows || xx >= left.cols) continue;
          const float n = plain.disparity.at<float>(yy, xx);
          estimated += n == n;
        }
      }
      const double fraction = estimated / static_cast<double>((2 * r + 1) * (2 * r + 1));
      const double ratio = supported.sigma.at<float>(y, x) / plain.sigma.at<float>(y, x);
      ASSERT_NEAR(ratio, fraction >= 0.999 ? 1.0 : 1 / std::sqrt(std::max(fraction, 1.0 / 16)), 1e-3)
          << "at (" << x << ", " << y << "), fraction " << fraction;
      ++(fraction >= 0.999 ? full : partial);
      largest_ratio = std::max(largest_ratio, ratio);
    }
  }
  std::cout << full << " disparities with a full window, " << partial
            << " beside the square or the border; largest sigma_d ratio " << largest_ratio << "\n";
  EXPECT_GT(full, 10000);
  EXPECT_GT(partial, 2000);
  EXPECT_GT(largest_ratio, 1.3);  // f < 0.6 next to the square's corner
}

// A 12 x 10 px island 200 px from any other estimate is dropped; a fragment of the same size
// beside a dense region, and the region, keep theirs. Then the same through the rover's matcher.
TEST(DenseMatching, ALoneIslandFarFromAnyOtherEstimateIsDropped) {
  cv::Mat disparity(240, 480, CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  const cv::Rect dense(0, 0, 160, 240), fragment(176, 100, 12, 10), island(400, 100, 12, 10);
  for (const cv::Rect& part : {dense, fragment, island}) disparity(part).setTo(10.0f);
  auto estimated = [](const cv::Mat& map, const cv::Rect& where) {
    const cv::Mat part = map(where);
    return cv::countNonZero(part == part);
  };
  cv::Mat kept = disparity.clone();
  // The island's 3 x 3 blocks of 32 px: 120 of 9216 pixels, 1.3 %.
  EXPECT_EQ(wbs::DropIsolatedRegions(32, 0.015, &kept), island.area());
  EXPECT_EQ(estimated(kept, island), 0);
  EXPECT_EQ(estimated(kept, fragment), fragment.area());
  EXPECT_EQ(estimated(kept, dense), dense.area());
  cv::Mat untouched = disparity.clone();
  EXPECT_EQ(wbs::DropIsolatedRegions(32, 0.0, &untouched), 0);
  EXPECT_EQ(wbs::DropIsolatedRegions(32, 0.012, &untouched), 0);  // 1.3 % is not below 1.2 %

  // Through the rover's matcher: the view lies at 60 px, beyond the searched 0..31 (the
  // correlation test leaves it without estimates), but for a 22 x 18 px patch at 10 px; blocks
  // of 64 px, so that the patch and what its window carries around it (about 280 estimates)
  // are under 1.5 % of their 192 x 192 px.
  const cv::Mat big = TexturedImage(4 * 480 + 400, 4 * 240, kSeed + 9);
  cv::Mat left, right, patch_right;
  cv::resize(big(cv::Rect(0, 0, 4 * 480, 4 * 240)), left, {480, 240}, 0, 0, cv::INTER_AREA);
  cv::resize(big(cv::Rect(4 * 60, 0, 4 * 480, 4 * 240)), right, {480, 240}, 0, 0, cv::INTER_AREA);
  cv::resize(big(cv::Rect(4 * 10, 0, 4 * 480, 4 * 240)), patch_right, {480, 240}, 0, 0, cv::INTER_AREA);
  const cv::Rect patch(388, 100, 22, 18);
  patch_right(patch).copyTo(right(patch));
  wbs::DenseMatchOptions options = wbs::PairPipelineOptions().dense;
  options.min_disparity = 0;
  options.num_disparities = 32;
  options.surrounding_block_px = 64;
  options.occlusion_edge_rows = 0;  // the patch's feet would go to it first
  options.occlusion_crest_rows = 0;  // and its crests
  auto match = [&](double min_fraction) {
    options.min_surrounding_fraction = min_fraction;
    const wbs::DisparityResult result = wbs::ComputeDisparity(Noisy(left, 5), Noisy(right, 6), options);
    EXPECT_EQ(result.error, "");
    return result;
  };
  const wbs::DisparityResult off = match(0), on = match(0.015);
  std::cout << "patch at 10 px: " << estimated(off.disparity, patch) << " estimates without the test, "
            << estimated(on.disparity, patch) << " with it (" << on.pruned_isolated << " dropped in the view of "
            << off.valid << ")\n";
  EXPECT_EQ(off.pruned_isolated, 0);
  EXPECT_GT(estimated(off.disparity, patch), 100);  // it survives every other test
  EXPECT_EQ(estimated(on.disparity, patch), 0);
  EXPECT_EQ(on.pruned_isolated, off.valid - on.valid);
  EXPECT_GT(on.pruned_isolated, 100);
  // A view textured throughout at 10 px: nothing is alone, nothing is dropped.
  const cv::Mat textured_left = TexturedImage(480, 240, kSeed);
  const cv::Mat textured_right = Warp(textured_left, wbs::testing_images::Translation(-10, 0));
  options.surrounding_block_px = 32;
  options.min_surrounding_fraction = 0.015;
  const wbs::DisparityResult whole =
      wbs::ComputeDisparity(Noisy(textured_left, 5), Noisy(textured_right, 6), options);
  EXPECT_EQ(whole.pruned_isolated, 0);
  EXPECT_GT(whole.valid, textured_left.total() / 2);
  wbs::DenseMatchOptions bad;
  bad.min_surrounding_fraction = 1;
  EXPECT_NE(bad.Check().find("min_surrounding_fraction"), std::string::npos);
  bad = wbs::DenseMatchOptions();
  bad.surrounding_block_px = 2;
  EXPECT_NE(bad.Check().find("surrounding_block_px"), std::string::npos);
}

// A far surface at 8 px (rows 0-99) over a near one at 24 px (rows 100-199), each with its own
// contrast, for the occlusion tests: left(x) = right(x - d).
struct TwoSurfaces {
  static constexpr int kWidth = 320, kHeight = 200, kBoundary = 100;
  cv::Mat left, right;
  // The rover's matcher over 0..47 px, with noise seeded by `noise_seed` and the next seed.
  wbs::DisparityResult Match(wbs::DenseMatchOptions options, int noise_seed) const {
    options.min_disparity = 0;
    options.num_disparities = 48;
    const wbs::DisparityResult result = wbs::ComputeDisparity(Noisy(left, noise_seed), Noisy(right, noise_seed + 1), options);
    EXPECT_EQ(result.error, "");
    return result;
  }
  // A trim's effect: `off` and `on` matched without and with it, `pruned` its count, the wrong
  // disparities in rows y0..y1 - 1 (truth `truth`) at least `min_carried` without it and under
  // a quarter of that with it, and the trim taking what it counts and under 2 % of the view.
  void ExpectTrimmed(const wbs::DisparityResult& off, const wbs::DisparityResult& on,
                     int wbs::DisparityResult::*pruned, int y0, int y1, float truth, int min_carried,
                     const char* what) const {
    const int before = OffTruth(off, y0, y1, truth), after = OffTruth(on, y0, y1, truth);
    std::cout << what << ": " << before << " without the trim, " << after << " with it (" << on.*pruned
              << " dropped of " << off.valid << ")\n";
    EXPECT_EQ(off.*pruned, 0);
    EXPECT_GT(before, min_carried);
    EXPECT_LT(after, before / 4);
    EXPECT_EQ(on.*pruned, off.valid - on.valid);
    EXPECT_LT(on.*pruned, off.valid / 50);
  }
  // Disparities in rows y0..y1 - 1 more than 4 px from `truth`.
  int OffTruth(const wbs::DisparityResult& result, int y0, int y1, float truth) const {
    int count = 0;
    for (int y = y0; y < y1; ++y) {
      for (int x = 0; x < kWidth; ++x) {
        const float d = result.disparity.at<float>(y, x);
        count += d == d && std::abs(d - truth) > 4;
      }
    }
    return count;
  }
};

TwoSurfaces FarOverNear(double far_contrast, double near_contrast, uint64_t seed) {
  TwoSurfaces scene;
  const cv::Mat texture = TexturedImage(TwoSurfaces::kWidth + 64, TwoSurfaces::kHeight, seed);
  scene.left.create(TwoSurfaces::kHeight, TwoSurfaces::kWidth, CV_8U);
  scene.right.create(TwoSurfaces::kHeight, TwoSurfaces::kWidth, CV_8U);
  auto fill = [&](int y0, int y1, int shift, double contrast, cv::Mat* view) {
    for (int y = y0; y < y1; ++y) {
      for (int x = 0; x < TwoSurfaces::kWidth; ++x) {
        const double value = 128 + contrast * (texture.at<uint8_t>(y, x + shift) - 128.0);
        view->at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(value);
      }
    }
  };
  // The right view reads the texture d further on.
  fill(0, TwoSurfaces::kBoundary, 0, far_contrast, &scene.left);
  fill(0, TwoSurfaces::kBoundary, 8, far_contrast, &scene.right);
  fill(TwoSurfaces::kBoundary, TwoSurfaces::kHeight, 0, near_contrast, &scene.left);
  fill(TwoSurfaces::kBoundary, TwoSurfaces::kHeight, 24, near_contrast, &scene.right);
  return scene;
}

// The foot of a tall run above a nearer surface, or above nothing, loses its lowest rows; ground
// that goes on across a gap, a short island and a run cut by the image keep theirs. Then the
// same through the rover's matcher, on a far view over a near one.
TEST(DenseMatching, TheFootOfAFartherSurfaceOverANearerOneIsDropped) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cv::Mat disparity(120, 6, CV_32F, cv::Scalar(nan));
  enum Column { kGapThenNearer, kNearerAdjacent, kNothingBelow, kGroundAcrossAGap, kShortIsland, kToTheBottom };
  for (int y = 0; y < 120; ++y) {
    float* d = disparity.ptr<float>(y);
    if (y < 50) d[kGapThenNearer] = 10; else if (y >= 60) d[kGapThenNearer] = 40;
    d[kNearerAdjacent] = y < 50 ? 10 : 40;
    if (y < 50) d[kNothingBelow] = 10;
    if (y < 50 || y >= 60) d[kGroundAcrossAGap] = 20 + 0.1f * y;  // 24.9 -> 26.0 across the gap
    if (y >= 20 && y < 28) d[kShortIsland] = 10;
    d[kToTheBottom] = 10;
  }
  wbs::DenseMatchOptions options;
  EXPECT_EQ(options.occlusion_edge_rows, 0);  // off in the library
  cv::Mat untouched = disparity.clone();
  EXPECT_EQ(wbs::DropAboveOcclusionEdges(options, &untouched), 0);
  options.occlusion_edge_rows = 2;
  cv::Mat trimmed = disparity.clone();
  EXPECT_EQ(wbs::DropAboveOcclusionEdges(options, &trimmed), 6);
  auto has = [&](int y, int x) { return trimmed.at<float>(y, x) == trimmed.at<float>(y, x); };
  for (int x : {kGapThenNearer, kNearerAdjacent, kNothingBelow}) {
    EXPECT_TRUE(has(47, x)) << x;
    EXPECT_FALSE(has(48, x)) << x;
    EXPECT_FALSE(has(49, x)) << x;
  }
  EXPECT_TRUE(has(50, kNearerAdjacent));  // the nearer surface keeps its top row
  EXPECT_TRUE(has(49, kGroundAcrossAGap));
  EXPECT_TRUE(has(27, kShortIsland));
  EXPECT_TRUE(has(119, kToTheBottom));
  options.occlusion_edge_min_run_rows = 60;  // every run here is shorter but the last column's
  cv::Mat tall_only = disparity.clone();
  EXPECT_EQ(wbs::DropAboveOcclusionEdges(options, &tall_only), 0);

  // Through the rover's matcher: rows 0-99 at 8 px (far) over rows 100-199 at 24 px (near,
  // with a quarter of the contrast). Without the test the far disparity runs on below row 100.
  const TwoSurfaces scene = FarOverNear(1.0, 0.25, kSeed + 11);
  wbs::DenseMatchOptions rover = wbs::PairPipelineOptions().dense;
  auto match = [&](int rows) {
    rover.occlusion_edge_rows = rows;
    return scene.Match(rover, 5);
  };
  // Far disparities on the near surface's rows (the truth there is 24 px): 112 measured without
  // the trim, 12 with it; the feet alone dropped, 636 of 55 003.
  scene.ExpectTrimmed(match(0), match(2), &wbs::DisparityResult::pruned_occlusion_edge, TwoSurfaces::kBoundary,
                      TwoSurfaces::kHeight, 24, 50, "far disparities on the near rows");

  wbs::DenseMatchOptions bad;
  bad.occlusion_edge_rows = -1;
  EXPECT_NE(bad.Check().find("occlusion_edge_rows"), std::string::npos);
  bad = wbs::DenseMatchOptions();
  bad.occlusion_edge_ratio = 0.5;
  EXPECT_NE(bad.Check().find("occlusion_edge_ratio"), std::string::npos);
}

// The head of a tall run below a farther surface, or below nothing, loses its highest rows; a
// slope that comes nearer gently, a short island and a run cut by the image's first row keep
// theirs, and the foot's trim leaves them alone.
TEST(DenseMatching, TheCrestOfANearerSurfaceBelowAFartherOneIsDropped) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cv::Mat disparity(120, 6, CV_32F, cv::Scalar(nan));
  enum Column { kFartherAdjacent, kGapThenFarther, kNothingAbove, kGentleSlope, kShortIsland, kFromTheTop };
  for (int y = 0; y < 120; ++y) {
    float* d = disparity.ptr<float>(y);
    // A rock at 150 px whose crest (rows 60-61) the windows carried over ground at 120 px.
    d[kFartherAdjacent] = y < 60 ? 120 : 150;
    if (y < 50) d[kGapThenFarther] = 120; else if (y >= 60) d[kGapThenFarther] = 150;
    if (y >= 60) d[kNothingAbove] = 150;
    d[kGentleSlope] = 100 + 0.5f * y;  // 1.005 x the row above at most
    if (y >= 90 && y < 98) d[kShortIsland] = 150;
    d[kFromTheTop] = 150;
  }
  wbs::DenseMatchOptions options;
  EXPECT_EQ(options.occlusion_crest_rows, 0);  // off in the library
  cv::Mat untouched = disparity.clone();
  EXPECT_EQ(wbs::DropBelowOcclusionCrests(options, &untouched), 0);
  options.occlusion_crest_rows = 2;
  options.occlusion_crest_ratio = 1.2;
  cv::Mat trimmed = disparity.clone();
  EXPECT_EQ(wbs::DropBelowOcclusionCrests(options, &trimmed), 6);
  auto has = [&](const cv::Mat& m, int y, int x) { return m.at<float>(y, x) == m.at<float>(y, x); };
  for (int x : {kFartherAdjacent, kGapThenFarther, kNothingAbove}) {
    EXPECT_FALSE(has(trimmed, 60, x)) << x;
    EXPECT_FALSE(has(trimmed, 61, x)) << x;
    EXPECT_TRUE(has(trimmed, 62, x)) << x;
  }
  EXPECT_TRUE(has(trimmed, 59, kFartherAdjacent));  // the farther ground keeps its foot
  for (int y = 0; y < 120; ++y) EXPECT_TRUE(has(trimmed, y, kGentleSlope)) << y;
  EXPECT_TRUE(has(trimmed, 90, kShortIsland));
  EXPECT_TRUE(has(trimmed, 0, kFromTheTop));
  // A jump below the ratio is no crest: 150 over 130 is 1.15.
  cv::Mat mild = disparity.clone();
  for (int y = 0; y < 60; ++y) mild.at<float>(y, kFartherAdjacent) = 130;
  EXPECT_EQ(wbs::DropBelowOcclusionCrests(options, &mild), 4);
  EXPECT_TRUE(has(mild, 60, kFartherAdjacent));
  // Down the columns no tall run ends above a surface 1.5 x nearer or above nothing (the runs
  // reach the last row): the foot's trim, the other direction, drops none of these.
  options.occlusion_edge_rows = 2;
  cv::Mat feet = disparity.clone();
  EXPECT_EQ(wbs::DropAboveOcclusionEdges(options, &feet), 0);

  // Through the rover's matcher: rows 0-99 at 8 px (far, with a quarter of the contrast) over
  // rows 100-199 at 24 px (near). The windows carry the near disparity up over row 100.
  const TwoSurfaces scene = FarOverNear(0.25, 1.0, kSeed + 12);
  wbs::DenseMatchOptions rover = wbs::PairPipelineOptions().dense;
  EXPECT_EQ(rover.occlusion_crest_rows, 2);  // on for the rover
  auto match = [&](int rows) {
    rover.occlusion_crest_rows = rows;
    return scene.Match(rover, 7);
  };
  // Near disparities on the far surface's rows (the truth there is 8 px): 29 measured without the
  // trim, 3 with it; the crests alone dropped, 652 of 55 072.
  scene.ExpectTrimmed(match(0), match(2), &wbs::DisparityResult::pruned_occlusion_crest, 0, TwoSurfaces::kBoundary,
                      8, 20, "near disparities on the far rows");

  wbs::DenseMatchOptions bad;
  bad.occlusion_crest_rows = 65;
  EXPECT_NE(bad.Check().find("occlusion_crest_rows"), std::string::npos);
  bad = wbs::DenseMatchOptions();
  bad.occlusion_crest_ratio = 0.9;
  EXPECT_NE(bad.Check().find("occlusion_crest_ratio"), std::string::npos);
}

TEST(DenseMatching, LeftRightCheckAndOpenCvBaselinesBehindTheSameInterface) {
  const cv::Mat left = TexturedImage(320, 240, kSeed);
  const cv::Mat right = Warp(left, wbs::testing_images::Translation(-20, 0));
  for (const char* algorithm : {"ml", "sgbm", "bm"}) {
    wbs::DenseMatchOptions options;
    options.algorithm = algorithm;
    options.num_disparities = 48;
    options.left_right_check = true;
    const wbs::DisparityResult result = wbs::ComputeDisparity(left, right, options);
    ASSERT_EQ(result.error, "") << algorithm;
    const cv::Mat d = result.disparity(cv::Rect(60, 30, 220, 180));
    const cv::Mat valid = d == d;
    EXPECT_GT(cv::countNonZero(valid), 0.8 * d.total()) << algorithm;
    EXPECT_NEAR(cv::mean(d, valid)[0], 20.0, 0.3) << algorithm;
  }
}

TEST(DenseMatching, BadInputIsAnErrorNotAnException) {
  const cv::Mat left = TexturedImage(64, 48, kSeed);
  wbs::DenseMatchOptions options;
  EXPECT_NE(wbs::ComputeDisparity(left, left(cv::Rect(0, 0, 60, 48)).clone(), options).error, "");
  cv::Mat color;
  cv::cvtColor(left, color, cv::COLOR_GRAY2BGR);
  EXPECT_NE(wbs::ComputeDisparity(color, color, options).error.find("8-bit"), std::string::npos);
  options.algorithm = "census";
  EXPECT_NE(wbs::ComputeDisparity(left, left, options).error.find("algorithm"), std::string::npos);
}

TEST(DenseMatching, SemiGlobalMlRecoversAConstantDisparityAndAStep) {
  cv::Mat left, right;
  ShiftedPair(12.25, kSeed, &left, &right);
  wbs::DenseMatchOptions options;
  options.algorithm = "ml_sgm";
  options.num_disparities = 32;
  wbs::DisparityResult result = wbs::ComputeDisparity(left, right, options);
  ASSERT_EQ(result.error, "");
  const cv::Rect inner(40, 20, 240, 200);
  cv::Mat d = result.disparity(inner);
  const cv::Mat valid = d == d;
  ASSERT_GT(cv::countNonZero(valid), 0.95 * inner.area());
  std::cout << "ml_sgm constant 12.25: mean " << cv::mean(d, valid)[0] << "\n";
  EXPECT_NEAR(cv::mean(d, valid)[0], 12.25, 0.04);  // measured 12.216 (the parabola alone)
  EXPECT_LT(cv::mean(result.sigma(inner), valid)[0], 0.2);

  // A step: the left half at 8 px, the right half at 20 px. Aggregation must keep the edge.
  const cv::Mat big = TexturedImage(4 * 320 + 200, 4 * 240, kSeed + 1);
  cv::Mat near_left, near_right, far_left, far_right;
  cv::resize(big(cv::Rect(0, 0, 4 * 320, 4 * 240)), far_left, {320, 240}, 0, 0, cv::INTER_AREA);
  cv::resize(big(cv::Rect(32, 0, 4 * 320, 4 * 240)), far_right, {320, 240}, 0, 0, cv::INTER_AREA);
  cv::resize(big(cv::Rect(80, 0, 4 * 320, 4 * 240)), near_right, {320, 240}, 0, 0, cv::INTER_AREA);
  left = far_left.clone();
  right = far_right.clone();
  near_right(cv::Rect(140, 0, 180, 240)).copyTo(right(cv::Rect(140, 0, 180, 240)));  // x >= 160 at 20 px
  result = wbs::ComputeDisparity(left, right, options);
  ASSERT_EQ(result.error, "");
  int right_on_near = 0, right_on_far = 0, near_total = 0, far_total = 0;
  for (int y = 20; y < 220; ++y) {
    for (int x = 40; x < 300; ++x) {
      if (std::abs(x - 160) < 12) continue;  // the occluded band at the edge
      const float v = result.disparity.at<float>(y, x);
      if (!std::isfinite(v)) continue;
      if (x > 160) {
        ++near_total;
        right_on_near += std::abs(v - 20.0f) < 1.0f;
      } else {
        ++far_total;
        right_on_far += std::abs(v - 8.0f) < 1.0f;
      }
    }
  }
  ASSERT_GT(near_total, 1000);
  ASSERT_GT(far_total, 1000);
  EXPECT_GT(static_cast<double>(right_on_near) / near_total, 0.95);
  EXPECT_GT(static_cast<double>(right_on_far) / far_total, 0.95);
}

// The views' exposures differ (right = 1.8 left - 70, clipped): the Sobel cost compares
// derivatives clipped at +-15, which a gain barely changes, while the high-passed intensities
// differ by 80 % of the texture's contrast. The sub-pixel fit stays on the intensities in both.
TEST(DenseMatching, SobelCostHoldsAcrossAGainAndOffsetBetweenTheViews) {
  cv::Mat left, right;
  ShiftedPair(9.5, kSeed + 3, &left, &right);
  right.convertTo(right, CV_8U, 1.8, -70.0);
  left = Noisy(left, 5);
  right = Noisy(right, 6);
  auto correct = [&](const std::string& cost) {
    const cv::Mat d = SemiGlobalDisparity(left, right, 32, [&](wbs::DenseMatchOptions* o) {
      o->sgm_cost = cost;
    })(cv::Rect(40, 20, 240, 200));
    const cv::Mat good = (d == d) & (cv::abs(d - 9.5) < 1.0);
    const double fraction = static_cast<double>(cv::countNonZero(good)) / d.total();
    std::cout << "ml_sgm, " << cost << " cost, gain 1.8 and offset -70: " << 100 * fraction
              << " % within 1 px\n";
    return fraction;
  };
  const double sobel = correct("sobel"), intensity = correct("intensity");
  EXPECT_GT(sobel, 0.95);
  EXPECT_GT(sobel, intensity + 0.05);  // measured 99.98 % against 86.6 % (100 and 89.5 % with
                                       // five paths, P1 0.1 and P2 1.6)
  wbs::DenseMatchOptions bad;
  bad.sgm_cost = "census";
  EXPECT_NE(bad.Check().find("sgm_cost"), std::string::npos);
  bad.sgm_cost = "sobel";
  bad.sgm_sobel_cap = 0;
  EXPECT_NE(bad.Check().find("sgm_sobel_cap"), std::string::npos);
}

// Every build of the ml_sgm kernel gives the scalar reference's result bit for bit: odd sizes, a
// disparity range that is not a whole number of vectors, an offset range, a flat patch (ties
// everywhere) with saturated texture beside it, P2 constant or following the image's edges, and
// five paths or three; with the sub-pixel steps, whose warp takes four pixels at a time but
// one by one for the scalar reference (undefined lanes, the views' edges).
TEST(DenseMatching, SemiGlobalKernelsAgreeBitForBitWithTheScalarReference) {
  cv::Mat left, right;
  ShiftedPair(9.5, kSeed + 3, &left, &right);
  left = left(cv::Rect(3, 5, 157, 61)).clone();
  right = right(cv::Rect(3, 5, 157, 61)).clone();
  left(cv::Rect(60, 20, 30, 20)).setTo(128);
  right(cv::Rect(50, 20, 30, 20)).setTo(128);
  left(cv::Rect(120, 0, 20, 15)).setTo(255);
  struct Case {
    int min_disparity, disparities;
    double edge_dn;
    int paths;
    int subpixel_iterations = 0;
  };
  std::vector<Case> cases;
  for (const auto& range :
       {std::pair<int, int>{0, 40}, std::pair<int, int>{5, 17}, std::pair<int, int>{2, 64},
        // Nearly every column left of the range: the paths over its active disparities only.
        std::pair<int, int>{1, 150}}) {
    for (const double edge_dn : {0.0, 12.0}) {
      for (const int paths : {5, 3}) cases.push_back({range.first, range.second, edge_dn, paths});
    }
  }
  cases.push_back({0, 40, 12.0, 3, 3});
  cases.push_back({1, 150, 0.0, 5, 2});
  std::vector<std::string> kernels = {"baseline", "auto"};
  if (cv::checkHardwareSupport(CV_CPU_AVX2)) kernels.push_back("avx2");
  if (cv::checkHardwareSupport(CV_CPU_SSE4_1)) kernels.push_back("sse41");
  for (const Case& c : cases) {
    wbs::DenseMatchOptions options;
    options.algorithm = "ml_sgm";
    options.min_disparity = c.min_disparity;
    options.num_disparities = c.disparities;
    options.sgm_p2_edge_dn = c.edge_dn;
    options.sgm_paths = c.paths;
    options.subpixel_iterations = c.subpixel_iterations;
    options.sgm_kernel = "scalar";
    const wbs::DisparityResult reference = wbs::ComputeDisparity(left, right, options);
    ASSERT_EQ(reference.error, "");
    ASSERT_EQ(reference.kernel, "scalar");
    ASSERT_GT(reference.valid, left.total() / 4);
    for (const std::string& kernel : kernels) {
      options.sgm_kernel = kernel;
      const wbs::DisparityResult result = wbs::ComputeDisparity(left, right, options);
      ASSERT_EQ(result.error, "") << kernel;
      SCOPED_TRACE(kernel + " (ran " + result.kernel + "), range " +
                   std::to_string(c.min_disparity) + "+" + std::to_string(c.disparities) +
                   ", edge " + std::to_string(c.edge_dn) + ", paths " + std::to_string(c.paths) +
                   ", sub-pixel steps " + std::to_string(c.subpixel_iterations));
      EXPECT_EQ(result.valid, reference.valid);
      EXPECT_EQ(std::memcmp(result.disparity.data, reference.disparity.data,
                            left.total() * sizeof(float)),
                0);
      EXPECT_EQ(std::memcmp(result.sigma.data, reference.sigma.data, left.total() * sizeof(float)),
                0);
    }
  }
}

// A peak that drifts across adjacent disparities keeps the earlier values that end up two or
// more away from it (issue 14: for [1,0,0,4,5,6,0,0] the runner-up is 4, not 1).
TEST(DenseMatching, RunnerUpSurvivesAPeakThatDriftsAcrossAdjacentDisparities) {
  auto runner_up = [](const std::vector<float>& scores) {
    wbs::RunnerUp tracker;
    for (size_t d = 0; d < scores.size(); ++d) {
      tracker.Update(static_cast<int>(d), scores[d], d >= 2 ? scores[d - 2] : -INFINITY);
    }
    return tracker;
  };
  wbs::RunnerUp drift = runner_up({1, 0, 0, 4, 5, 6, 0, 0});
  EXPECT_EQ(drift.best_d, 5);
  EXPECT_EQ(drift.best, 6);
  EXPECT_EQ(drift.second, 4);
  // Brute force on random sequences: the best score with |d - best_d| > 1.
  cv::RNG rng(kSeed);
  for (int trial = 0; trial < 500; ++trial) {
    std::vector<float> scores(2 + rng.uniform(0, 20));
    for (float& v : scores) v = static_cast<float>(rng.uniform(0, 8));  // ties on purpose
    const wbs::RunnerUp tracked = runner_up(scores);
    const int best_d =
        static_cast<int>(std::max_element(scores.begin(), scores.end()) - scores.begin());
    float second = -INFINITY;
    for (int d = 0; d < static_cast<int>(scores.size()); ++d) {
      if (std::abs(d - best_d) > 1) second = std::max(second, scores[d]);
    }
    ASSERT_EQ(tracked.best_d, best_d) << trial;
    ASSERT_EQ(tracked.second, second) << trial;
  }
}

// Terrain whose disparity lies beyond the searched range gets a consistent, wrong disparity
// from ml_sgm's aggregation; the correlation test (sgm_min_correlation) removes it and keeps
// the terrain inside the range.
TEST(DenseMatching, CorrelationTestRemovesTerrainBeyondTheSearchedRange) {
  cv::Mat left, right;
  RowBandPair(kSeed + 5, 10, 60, 160, &left, &right);  // rows >= 160 at 60 px
  wbs::DenseMatchOptions options;
  options.algorithm = "ml_sgm";
  options.num_disparities = 32;  // 0..31: the bottom band lies beyond it
  auto count = [&](double min_correlation, int* far_right_count, int* near_count) {
    options.sgm_min_correlation = min_correlation;
    const wbs::DisparityResult result = wbs::ComputeDisparity(left, right, options);
    EXPECT_EQ(result.error, "");
    *far_right_count = *near_count = 0;
    for (int y = 20; y < 220; ++y) {
      for (int x = 80; x < 300; ++x) {
        const float d = result.disparity.at<float>(y, x);
        if (!std::isfinite(d) || std::abs(y - 160) < 12) continue;
        if (y < 160)
          *far_right_count += std::abs(d - 10.0f) < 1.0f;
        else
          ++*near_count;  // every estimate there is wrong
      }
    }
  };
  int far_off = 0, near_off = 0, far_on = 0, near_on = 0;
  count(-1, &far_off, &near_off);
  count(0.5, &far_on, &near_on);
  std::cout << "beyond the range: " << near_off << " estimates without the test, " << near_on
            << " with it; inside: " << far_off << " and " << far_on << " right\n";
  EXPECT_GT(near_off, 1000);  // the aggregation's wrong, consistent disparity
  EXPECT_LT(near_on, near_off / 10);
  EXPECT_GT(far_on, 0.95 * far_off);  // the terrain inside the range stays
}

// The same scene with the rover's correlation test on: its 15 px window still lets the far
// band's disparity reach down across the edge into the rows whose own surface lies beyond the
// range (edge fattening), where the window's upper part matches. The centre test, a 5 x 5
// neighbourhood at the final disparities, removes them and keeps the far band.
TEST(DenseMatching, CentreTestRemovesTheDisparitiesAWideWindowCarriesAcrossAnEdge) {
  cv::Mat left, right;
  RowBandPair(kSeed + 5, 10, 60, 160, &left, &right);  // rows >= 160 at 60 px
  left = Noisy(left, kSeed + 1);
  right = Noisy(right, kSeed + 2);
  wbs::DenseMatchOptions options;
  options.algorithm = "ml_sgm";
  options.num_disparities = 32;
  options.sgm_min_correlation = 0.5;
  options.subpixel_iterations = 3;
  // fattened[0]: estimates in the first two rows below the edge, [1]: further down.
  auto count = [&](double min_centre_correlation, int* far_right_count, int fattened[2]) {
    options.min_centre_correlation = min_centre_correlation;
    options.centre_min_residual_ratio = 4;
    const wbs::DisparityResult result = wbs::ComputeDisparity(left, right, options);
    EXPECT_EQ(result.error, "");
    *far_right_count = fattened[0] = fattened[1] = 0;
    for (int y = 20; y < 220; ++y) {
      for (int x = 80; x < 300; ++x) {
        const float d = result.disparity.at<float>(y, x);
        if (!std::isfinite(d)) continue;
        if (y < 160)
          *far_right_count += std::abs(d - 10.0f) < 1.0f;
        else
          ++fattened[y >= 162];  // every estimate there is wrong
      }
    }
    return result.pruned_centre;
  };
  int far_off = 0, far_on = 0, off[2], on[2];
  EXPECT_EQ(count(-1, &far_off, off), 0);
  const int dropped = count(0.7, &far_on, on);
  std::cout << "below the edge, rows 160-161 / beyond: " << off[0] << " / " << off[1]
            << " estimates without the centre test, " << on[0] << " / " << on[1] << " with it (" << dropped
            << " dropped); above: " << far_off << " and " << far_on << " right\n";
  // Measured: 209 / 41 without, 82 / 8 with it; the far band keeps 99.8 % of its right ones.
  EXPECT_GT(off[0] + off[1], 150);
  EXPECT_LT(on[0] + on[1], (off[0] + off[1]) / 2);
  EXPECT_LT(on[1], off[1] / 3);
  EXPECT_GT(far_on, 0.99 * far_off);
}

TEST(DenseMatching, CentreCorrelationIsOneAtTheTrueDisparityAndNearZeroAway) {
  cv::Mat left, right;
  ShiftedPair(6.0, kSeed, &left, &right);
  cv::Mat truth(left.size(), CV_32F, cv::Scalar(6.0)), wrong(left.size(), CV_32F, cv::Scalar(17.0));
  const cv::Mat at_truth = wbs::CentreCorrelation(left, right, truth, 2);
  const cv::Mat away = wbs::CentreCorrelation(left, right, wrong, 2);
  const cv::Rect inside(40, 20, 240, 200);
  const double mean_truth = cv::mean(at_truth(inside))[0], mean_away = cv::mean(away(inside))[0];
  std::cout << "centre correlation: " << mean_truth << " at the truth, " << mean_away << " 11 px away\n";
  // Measured: 1.00 and -0.54.
  EXPECT_GT(mean_truth, 0.95);
  EXPECT_LT(mean_away, 0.2);  // the raw views' means differ too: negative
  // A flat window has nothing to test: it passes.
  const cv::Mat flat(left.size(), CV_8U, cv::Scalar(128));
  const cv::Mat at_flat = wbs::CentreCorrelation(flat, flat, wrong, 2);
  EXPECT_FLOAT_EQ(at_flat.at<float>(100, 100), 1.0f);
  cv::Mat none(left.size(), CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  EXPECT_TRUE(std::isnan(wbs::CentreCorrelation(left, right, none, 2).at<float>(100, 100)));
  wbs::DenseMatchOptions bad;
  bad.min_centre_correlation = 2;
  EXPECT_NE(bad.Check().find("min_centre_correlation"), std::string::npos);
  bad = wbs::DenseMatchOptions();
  bad.centre_radius_px = 0;
  EXPECT_NE(bad.Check().find("centre_radius_px"), std::string::npos);
  bad = wbs::DenseMatchOptions();
  bad.centre_min_residual_ratio = -1;
  EXPECT_NE(bad.Check().find("centre_min_residual_ratio"), std::string::npos);
}

// Rows 0-127 are flat, rows 128-191 lie at 10 px and rows 192-255 at 40 px, searched over 0..95.
// The guide (ml_sgm at 1/4 resolution) narrows the bands of 64 rows that reach textured rows to
// the disparities they hold, and leaves the first band, where it found nothing, to the whole
// range; what the narrowed bands find agrees with the search over the whole range.
TEST(DenseMatching, GuideNarrowsEachBandOfRowsToTheDisparitiesItHolds) {
  const cv::Mat big = TexturedImage(4 * 320 + 400, 4 * 256, kSeed + 6);
  cv::Mat left, right, near_right;
  cv::resize(big(cv::Rect(0, 0, 4 * 320, 4 * 256)), left, {320, 256}, 0, 0, cv::INTER_AREA);
  cv::resize(big(cv::Rect(40, 0, 4 * 320, 4 * 256)), right, {320, 256}, 0, 0, cv::INTER_AREA);
  cv::resize(big(cv::Rect(160, 0, 4 * 320, 4 * 256)), near_right, {320, 256}, 0, 0, cv::INTER_AREA);
  near_right.rowRange(192, 256).copyTo(right.rowRange(192, 256));
  left.rowRange(0, 128).setTo(128);
  right.rowRange(0, 128).setTo(128);
  wbs::DenseMatchOptions options;
  options.algorithm = "ml_sgm";
  options.num_disparities = 96;
  options.sgm_aggregated_subpixel = false;  // the rover's settings (PairPipelineOptions)
  options.sgm_min_correlation = 0.5;
  const wbs::DisparityResult whole = wbs::ComputeDisparity(left, right, options);
  ASSERT_EQ(whole.error, "");
  EXPECT_EQ(whole.guided_bands, 0);
  EXPECT_DOUBLE_EQ(whole.searched_fraction, 1.0);
  options.sgm_guide_level = 2;
  const wbs::DisparityResult guided = wbs::ComputeDisparity(left, right, options);
  ASSERT_EQ(guided.error, "");
  std::cout << "guided: " << guided.guided_bands << " of 4 bands narrowed, "
            << guided.searched_fraction << " of the cells searched\n";
  EXPECT_EQ(guided.guided_bands, 3);         // the flat band keeps the whole range
  EXPECT_LT(guided.searched_fraction, 0.8);  // measured 0.76: the flat band is a quarter of it
  int both = 0, agree = 0, whole_count = 0, guided_count = 0, right_count = 0;
  for (int y = 136; y < 248; ++y) {
    if (std::abs(y - 192) < 12) continue;  // the rows the windows straddle
    for (int x = 60; x < 310; ++x) {
      const float a = whole.disparity.at<float>(y, x), b = guided.disparity.at<float>(y, x);
      whole_count += std::isfinite(a);
      guided_count += std::isfinite(b);
      right_count += std::isfinite(b) && std::abs(b - (y < 192 ? 10.0f : 40.0f)) < 1.0f;
      if (std::isfinite(a) && std::isfinite(b)) {
        ++both;
        agree += std::abs(a - b) < 0.05f;
      }
    }
  }
  ASSERT_GT(whole_count, 18000);
  EXPECT_GT(guided_count, 0.98 * whole_count);
  EXPECT_GT(agree, 0.97 * both);
  EXPECT_GT(right_count, 0.97 * guided_count);

  // With sgm_guide_skip_coverage the flat band, where the guide found nothing, is not searched:
  // it stays NaN, and the textured bands come out as before.
  options.sgm_guide_skip_coverage = 0.01;
  const wbs::DisparityResult skipping = wbs::ComputeDisparity(left, right, options);
  ASSERT_EQ(skipping.error, "");
  EXPECT_EQ(skipping.skipped_bands, 1);
  EXPECT_EQ(skipping.guided_bands, 3);
  EXPECT_EQ(guided.skipped_bands, 0);
  // The stages' seconds: each stage ran, within the matcher's whole time (no timing bound here).
  const wbs::DisparityResult::StageSeconds& stage = guided.stage_seconds;
  const double stages_total = stage.guide + stage.matching + stage.subpixel_steps + stage.centre_test +
                              stage.filters + stage.sigma;
  EXPECT_GT(stage.guide, 0.0);
  EXPECT_GT(stage.matching, 0.0);
  EXPECT_GT(stage.filters, 0.0);
  EXPECT_GT(stage.sigma, 0.0);
  EXPECT_LE(stages_total, guided.seconds);
  EXPECT_NEAR(skipping.searched_fraction, guided.searched_fraction - 0.25, 0.02);
  const cv::Mat flat_rows = skipping.disparity.rowRange(0, 64);
  EXPECT_EQ(cv::countNonZero(flat_rows == flat_rows), 0);
  int kept = 0, kept_before = 0, kept_same = 0;
  double largest = 0;
  for (int y = 64; y < 256; ++y) {
    for (int x = 0; x < 320; ++x) {
      const float a = guided.disparity.at<float>(y, x), b = skipping.disparity.at<float>(y, x);
      kept_before += std::isfinite(a);
      kept += std::isfinite(b);
      if (std::isfinite(a) && std::isfinite(b)) {
        ++kept_same;
        largest = std::max(largest, static_cast<double>(std::abs(a - b)));
      }
    }
  }
  std::cout << "skipping the flat band: " << kept << " estimates below it (" << kept_before
            << " before), " << kept_same << " in both, largest difference " << largest << " px\n";
  // Measured: 37 981 of 37 981, identical: each band's paths run on its own rows.
  EXPECT_GT(kept, 30000);
  EXPECT_EQ(kept, kept_before);
  EXPECT_EQ(kept_same, kept);
  EXPECT_EQ(largest, 0.0);
  options.sgm_guide_skip_coverage = 0.5;  // above sgm_guide_min_coverage
  EXPECT_NE(wbs::ComputeDisparity(left, right, options).error.find("sgm_guide_skip_coverage"),
            std::string::npos);
  options.sgm_guide_skip_coverage = 0;

  options.sgm_guide_band_rows = 4;
  EXPECT_NE(wbs::ComputeDisparity(left, right, options).error.find("sgm_guide_band_rows"),
            std::string::npos);
}

// The last disparity of the range can come out: the window's parabola reads the images either
// side of it, beyond the aggregated range.
TEST(DenseMatching, SemiGlobalMlEstimatesTheLastDisparityOfTheRange) {
  cv::Mat left, right;
  ShiftedPair(31.0, kSeed + 7, &left, &right);
  const cv::Rect inner(60, 20, 240, 200);
  wbs::DenseMatchOptions options;
  options.algorithm = "ml_sgm";
  for (const auto& [min_disparity, count] : {std::make_pair(0, 32), std::make_pair(24, 8)}) {
    options.min_disparity = min_disparity;
    options.num_disparities = count;  // 31 is the last disparity searched
    const wbs::DisparityResult result = wbs::ComputeDisparity(left, right, options);
    ASSERT_EQ(result.error, "");
    const cv::Mat d = result.disparity(inner);
    const cv::Mat valid = d == d;
    EXPECT_GT(cv::countNonZero(valid), 0.95 * inner.area()) << min_disparity << " + " << count;
    EXPECT_NEAR(cv::mean(d, valid)[0], 31.0, 0.05) << min_disparity << " + " << count;
    double low = 0, high = 0;
    cv::minMaxLoc(d, &low, &high, nullptr, nullptr, valid);
    EXPECT_GE(low, min_disparity - 0.5);
    EXPECT_LE(high, min_disparity + count - 1 + 0.5);
  }
}

// A textured square in front of weak background texture: with P2 following the left image's
// edges (sgm_p2_edge_dn), the square's disparity stops at its intensity edge instead of
// spreading over the background beside it (foreground fattening).
TEST(DenseMatching, EdgeAwareP2KeepsTheForegroundInsideItsImageEdge) {
  const int width = 320, height = 240, near = 14, far = 4;
  const cv::Rect square(140, 70, 90, 100);  // in the left image
  cv::Mat background, foreground;
  TexturedImage(width + 32, height, kSeed + 7).convertTo(background, CV_8U, 0.25, 70);
  TexturedImage(width + 32, height, kSeed + 8).convertTo(foreground, CV_8U, 0.5, 150);
  cv::Mat left(height, width, CV_8U), right(height, width, CV_8U);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      left.at<uint8_t>(y, x) =
          square.contains({x, y}) ? foreground.at<uint8_t>(y, x) : background.at<uint8_t>(y, x);
      // right(x) shows the left's x + d: the square where x + near lies inside it.
      right.at<uint8_t>(y, x) = square.contains({x + near, y}) ? foreground.at<uint8_t>(y, x + near)
                                                               : background.at<uint8_t>(y, x + far);
    }
  }
  left = Noisy(left, kSeed + 9);
  right = Noisy(right, kSeed + 10);
  // The background in the 8 columns right of the square, where fattening puts the square.
  const cv::Rect beside(square.x + square.width, square.y, 8, square.height);
  struct Counts {
    int wrong_beside, right_beside, right_inside;
  };
  auto count = [&](double edge_dn) {
    const cv::Mat disparity = SemiGlobalDisparity(
        left, right, 24, [&](wbs::DenseMatchOptions* o) { o->sgm_p2_edge_dn = edge_dn; });
    const cv::Mat d = disparity(beside);
    const int wrong = cv::countNonZero((d == d) & (cv::abs(d - far) > 2));
    const int right_estimates = cv::countNonZero((d == d) & (cv::abs(d - far) <= 1));
    const cv::Mat inside = disparity(square);
    const int square_right = cv::countNonZero((inside == inside) & (cv::abs(inside - near) <= 1));
    std::cout << "edge " << edge_dn << ": beside the square " << wrong << " wrong, "
              << right_estimates << " within 1 px of " << far << " of " << beside.area()
              << "; the square " << square_right << " of " << square.area() << "\n";
    return Counts{wrong, right_estimates, square_right};
  };
  const Counts constant = count(0), edge_aware = count(8);
  // Measured with the defaults (three paths, P1 0.5, P2 3): 127 wrong beside the square with a
  // constant P2, 74 with edge_dn 8; 507 and 583 within 1 px; the square 8912 and 8940 of 9000.
  // (Five paths, P1 0.3, P2 2.5: 140 and 53 wrong.)
  EXPECT_LT(edge_aware.wrong_beside, 0.7 * constant.wrong_beside);
  EXPECT_GT(edge_aware.right_beside, constant.right_beside + 40);
  EXPECT_GT(edge_aware.right_inside, 0.98 * square.area());
}

// The semi-global settings' check names the setting that is wrong.
TEST(DenseMatching, CheckNamesTheWrongSemiGlobalSetting) {
  auto problem = [](const std::function<void(wbs::DenseMatchOptions*)>& change) {
    wbs::DenseMatchOptions options;
    options.algorithm = "ml_sgm";
    change(&options);
    return options.Check();
  };
  EXPECT_EQ(problem([](wbs::DenseMatchOptions*) {}), "");
  EXPECT_NE(problem([](wbs::DenseMatchOptions* o) { o->sgm_paths = 4; }).find("sgm_paths"),
            std::string::npos);
  EXPECT_NE(
      problem([](wbs::DenseMatchOptions* o) { o->sgm_p2_edge_dn = -1; }).find("sgm_p2_edge_dn"),
      std::string::npos);
  EXPECT_NE(problem([](wbs::DenseMatchOptions* o) { o->sgm_kernel = "sse3"; }).find("sse41"),
            std::string::npos);
}

// A large P2 shrinks ml_sgm's int16 cost scale (every path's window cost plus P2 within 6000)
// until the cost table is a few levels and no longer tells matches apart: Check refuses it
// and says how large P2 may be. At r = 3 and an outlier probability of 0.15 that is 27.1.
TEST(DenseMatchOptions, AP2ThatWouldCollapseTheCostTableIsRefused) {
  wide_baseline_stereo::DenseMatchOptions options;
  options.algorithm = "ml_sgm";
  options.sgm_window_radius_px = 3;
  options.outlier_probability = 0.15;
  options.sgm_p2 = 27.0;
  EXPECT_EQ(options.Check(), "");
  options.sgm_p2 = 100.0;  // 2.3 levels
  const std::string problem = options.Check();
  EXPECT_NE(problem.find("sgm_p2"), std::string::npos) << problem;
  EXPECT_NE(problem.find("at most 27.1"), std::string::npos) << problem;
  options.sgm_window_radius_px = 7;  // a wider window leaves less room: at most 4.4
  options.sgm_p2 = 5.0;
  EXPECT_NE(options.Check().find("at most 4.4"), std::string::npos) << options.Check();
  options.algorithm = "sgbm";  // OpenCV's own P2 scale: not bounded here
  EXPECT_EQ(options.Check(), "");
}

// The throughput mode: two pairs at once, each matched in one thread, gives every pair what
// ComputeDisparity gives it on one OpenCV thread, bit for bit and in the pairs' order; a bad pair
// gets its own error and the others go on.
// The sub-pixel steps run in strips of rows on OpenCV's threads, split the same way whatever
// their number: one thread and two give the same disparities, bit for bit (ml, whose whole-pixel
// stage does not depend on the threads; ml_sgm below).
TEST(DenseMatching, SubpixelStripsGiveTheSameDisparitiesOnOneThreadOrTwo) {
  cv::Mat left, right;
  ShiftedPair(10.25, kSeed, &left, &right);
  left = Noisy(left, 5);
  right = Noisy(right, 6);
  wbs::DenseMatchOptions options;
  options.algorithm = "ml";
  options.num_disparities = 32;
  options.subpixel_iterations = 3;
  const int threads = cv::getNumThreads();
  cv::setNumThreads(2);
  const wbs::DisparityResult two = wbs::ComputeDisparity(left, right, options);
  cv::setNumThreads(1);
  const wbs::DisparityResult one = wbs::ComputeDisparity(left, right, options);
  cv::setNumThreads(threads);
  ASSERT_EQ(two.error, "");
  ASSERT_EQ(one.error, "");
  ASSERT_GT(one.valid, 0.8 * left.total());
  const cv::Mat both_nan = ~(two.disparity == two.disparity) & ~(one.disparity == one.disparity);
  const cv::Mat same = (two.disparity == one.disparity) | both_nan;
  EXPECT_EQ(cv::countNonZero(same), static_cast<int>(left.total()));
}

// ml_sgm's bands of rows do not follow the thread count either, guided or not: 1, 2, 3, 4 and 8
// threads give the same disparities, bit for bit. (When the unguided split followed the threads,
// 3, 4 and 8 changed 1.3-5 % of a desert_ridge pair's disparities against 2.)
TEST(DenseMatching, SemiGlobalBandsGiveTheSameDisparitiesOnAnyThreadCount) {
  cv::Mat left, right;
  ShiftedPair(10.25, kSeed, &left, &right);
  left = Noisy(left, 5);
  right = Noisy(right, 6);
  const int threads = cv::getNumThreads();
  for (int guide_level : {0, 2}) {
    wbs::DenseMatchOptions options;
    options.algorithm = "ml_sgm";
    options.num_disparities = 32;
    options.subpixel_iterations = 3;
    options.sgm_guide_level = guide_level;
    cv::setNumThreads(2);
    const wbs::DisparityResult two = wbs::ComputeDisparity(left, right, options);
    ASSERT_EQ(two.error, "");
    ASSERT_GT(two.valid, 0.8 * left.total());
    for (int count : {1, 3, 4, 8}) {
      cv::setNumThreads(count);
      const wbs::DisparityResult other = wbs::ComputeDisparity(left, right, options);
      ASSERT_EQ(other.error, "");
      const cv::Mat both_nan = ~(two.disparity == two.disparity) & ~(other.disparity == other.disparity);
      const cv::Mat same = (two.disparity == other.disparity) | both_nan;
      EXPECT_EQ(cv::countNonZero(same), static_cast<int>(left.total()))
          << count << " threads, guide level " << guide_level;
    }
  }
  cv::setNumThreads(threads);
}

TEST(DenseMatching, TwoPairsAtOnceMatchEachPairAsOneThreadDoes) {
  std::vector<cv::Mat> lefts, rights;
  for (int i = 0; i < 5; ++i) {
    cv::Mat left, right;
    ShiftedPair(6.5 + 2.25 * i, kSeed + i, &left, &right);
    lefts.push_back(left);
    rights.push_back(right);
  }
  lefts.push_back(lefts[0](cv::Rect(0, 0, 200, 100)).clone());  // sizes differ: an error
  rights.push_back(rights[0]);
  for (const char* algorithm : {"ml_sgm", "ml"}) {
    wbs::DenseMatchOptions options;
    options.algorithm = algorithm;
    options.num_disparities = 32;
    const std::vector<wbs::DisparityResult> batch =
        wbs::ComputeDisparities(lefts, rights, options, 2);
    ASSERT_EQ(batch.size(), lefts.size());
    const int threads = cv::getNumThreads();
    cv::setNumThreads(1);
    for (size_t i = 0; i + 1 < lefts.size(); ++i) {
      const wbs::DisparityResult alone = wbs::ComputeDisparity(lefts[i], rights[i], options);
      ASSERT_EQ(batch[i].error, "") << algorithm << " pair " << i;
      ASSERT_EQ(alone.error, "");
      // ml prunes most of this small pair; ml_sgm keeps most of it.
      const double least = algorithm == std::string("ml_sgm") ? 0.8 * lefts[i].total() : 100;
      EXPECT_GT(batch[i].valid, least) << algorithm << " pair " << i;
      EXPECT_EQ(batch[i].valid, alone.valid) << algorithm << " pair " << i;
      const cv::Mat both_nan =
          ~(batch[i].disparity == batch[i].disparity) & ~(alone.disparity == alone.disparity);
      const cv::Mat same = (batch[i].disparity == alone.disparity) | both_nan;
      EXPECT_EQ(cv::countNonZero(same), static_cast<int>(lefts[i].total()))
          << algorithm << " pair " << i;
    }
    cv::setNumThreads(threads);
    EXPECT_EQ(batch.back().error, "left and right differ in size");
  }
  // Each pair its own options; too few options is every pair's error.
  wbs::DenseMatchOptions narrow;
  narrow.algorithm = "ml_sgm";
  narrow.num_disparities = 16;
  std::vector<wbs::DenseMatchOptions> per_pair(lefts.size(), narrow);
  per_pair[4].num_disparities = 32;  // pair 4 lies at 15.5 px: beyond 16 disparities
  const std::vector<wbs::DisparityResult> own = wbs::ComputeDisparities(lefts, rights, per_pair, 2);
  const cv::Rect inner(40, 20, 240, 200);
  const cv::Mat d4 = own[4].disparity(inner), d0 = own[0].disparity(inner);
  EXPECT_NEAR(cv::mean(d4, d4 == d4)[0], 15.5, 0.1);
  EXPECT_NEAR(cv::mean(d0, d0 == d0)[0], 6.5, 0.1);
  per_pair.pop_back();
  EXPECT_NE(wbs::ComputeDisparities(lefts, rights, per_pair, 2)[0].error, "");
  // The first pairs differ: the order is the pairs'.
  wbs::DenseMatchOptions options;
  options.algorithm = "ml_sgm";
  options.num_disparities = 32;
  const std::vector<wbs::DisparityResult> sequential =
      wbs::ComputeDisparities(lefts, rights, options, 1);
  for (int i = 0; i < 5; ++i) {
    const cv::Mat d = sequential[i].disparity(inner);
    EXPECT_NEAR(cv::mean(d, d == d)[0], 6.5 + 2.25 * i, 0.1) << "pair " << i;
  }
}

TEST(DenseMatching, DisparitiesWhoseWindowReachesAViewsFillAreDropped) {
  // Every pixel has d = 20; the left view is filled left of x = 100 and the right view below
  // y = 200 and right of x = 250.
  wbs::DisparityResult result;
  result.disparity = cv::Mat(240, 320, CV_32F, cv::Scalar(20));
  result.sigma = cv::Mat(240, 320, CV_32F, cv::Scalar(0.1));
  result.valid = 240 * 320;
  cv::Mat left(240, 320, CV_8UC1, cv::Scalar(255)), right(240, 320, CV_8UC1, cv::Scalar(255));
  left.colRange(0, 100).setTo(0);
  right(cv::Rect(250, 200, 70, 40)).setTo(0);
  const int margin = 7;
  wbs::DropNearViewBorder(left, right, margin, &result);
  int expected_dropped = 0;
  for (int y = 0; y < 240; ++y) {
    for (int x = 0; x < 320; ++x) {
      const int x_right = x - 20;
      const bool near_left_fill = x < 100 + margin;
      const bool near_right_fill = x_right >= 250 - margin && y >= 200 - margin;
      const bool dropped = near_left_fill || near_right_fill;
      expected_dropped += dropped;
      ASSERT_EQ(std::isnan(result.disparity.at<float>(y, x)), dropped) << x << ", " << y;
      ASSERT_EQ(std::isnan(result.sigma.at<float>(y, x)), dropped) << x << ", " << y;
    }
  }
  // The image frame is not a fill: the top, bottom and right rows and columns stay.
  EXPECT_FALSE(std::isnan(result.disparity.at<float>(0, 200)));
  EXPECT_FALSE(std::isnan(result.disparity.at<float>(239, 200)));
  EXPECT_EQ(result.pruned_view_border, expected_dropped);
  EXPECT_EQ(result.valid, 240 * 320 - expected_dropped);
  // A margin of 0 leaves everything.
  wbs::DisparityResult untouched;
  untouched.disparity = cv::Mat(240, 320, CV_32F, cv::Scalar(20));
  wbs::DropNearViewBorder(left, right, 0, &untouched);
  EXPECT_EQ(untouched.pruned_view_border, 0);
  EXPECT_EQ(cv::countNonZero(untouched.disparity == untouched.disparity), 240 * 320);
}
