#include "wide_baseline_stereo/stereo/dense_matching.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

namespace wide_baseline_stereo {
namespace {

const float kNaN = std::numeric_limits<float>::quiet_NaN();

// Lookup tables on the 8-bit absolute difference a, shared by ml and ml_sgm: the mixture's
// log-likelihood ll(D) = log((1 - P) exp(-D^2 / 2 s^2) + P) for the centre (D = alpha a) and
// the neighbours (D = 1 + alpha a), and the Gaussian term alone in intensity units
// (sigma_I = match_sigma / alpha), which gives the sub-pixel fit.
struct MlTables {
  float centre[256], neighbour[256], quadratic[256];
  float floor_log_likelihood;  // log(P): a pixel without a match
  explicit MlTables(const DenseMatchOptions& options) {
    const double p = options.outlier_probability, s = options.match_sigma_px;
    const double sigma_intensity = s / options.alpha_px_per_dn;
    for (int a = 0; a < 256; ++a) {
      const double d0 = options.alpha_px_per_dn * a, d1 = 1.0 + options.alpha_px_per_dn * a;
      centre[a] = static_cast<float>(std::log((1 - p) * std::exp(-d0 * d0 / (2 * s * s)) + p));
      neighbour[a] = static_cast<float>(std::log((1 - p) * std::exp(-d1 * d1 / (2 * s * s)) + p));
      quadratic[a] = static_cast<float>(-(a * a) / (2 * sigma_intensity * sigma_intensity));
    }
    floor_log_likelihood = static_cast<float>(std::log(p));
  }
};

// Removes estimates whose mean log-likelihood (if given) or margin to the next peak is too low,
// or whose sigma_d is too large, and counts each reason.
void Prune(const cv::Mat* mean, double min_mean, const cv::Mat& margin, double min_margin, double max_sigma,
           DisparityResult* result) {
  for (int y = 0; y < result->disparity.rows; ++y) {
    float* d = result->disparity.ptr<float>(y);
    float* sigma = result->sigma.ptr<float>(y);
    const float* m = mean != nullptr ? mean->ptr<float>(y) : nullptr;
    const float* g = margin.ptr<float>(y);
    for (int x = 0; x < result->disparity.cols; ++x) {
      if (!std::isfinite(d[x])) continue;
      if (m != nullptr && m[x] < min_mean) {
        d[x] = sigma[x] = kNaN;
        ++result->pruned_likelihood;
      } else if (g[x] < min_margin) {
        d[x] = sigma[x] = kNaN;
        ++result->pruned_ambiguous;
      } else if (sigma[x] > max_sigma) {
        d[x] = sigma[x] = kNaN;
        ++result->pruned_sigma;
      }
    }
  }
}

// Sub-pixel fit on the window sums q of the Gaussian term (-a^2 / 2 sigma_I^2, a quadratic in
// the shift) at best - 1, best, best + 1. With kappa = 2 q0 - q- - q+ (= sum g^2 / sigma_I^2) and
// b = (q+ - q-) / 2 the optimum lies at b / kappa, where the residual is r = -q0 - b^2 / (2 kappa)
// (= SSD_min / 2 sigma_I^2: the residual at the sub-pixel optimum, not at the whole pixel, which
// would add frac^2 kappa / 2). sigma_d^2 = (SSD_min / N) / sum g^2 = 2 r / (N kappa); the window's
// pixels are not independent (the rectification's resampling and the image's blur correlate
// neighbours), which `calibration` (= sqrt(N / N_eff), measured on the simulator) absorbs.
struct SubpixelFit {
  bool ok = false;
  float offset = 0, sigma = 0;
};
SubpixelFit FitSubpixel(float below, float centre, float above, float samples,
                        const DenseMatchOptions& options) {
  SubpixelFit fit;
  const float curvature = 2.0f * centre - below - above;
  if (!std::isfinite(below) || !std::isfinite(above) || !(curvature > 0))
    return fit;  // end of range, flat
  const float slope = 0.5f * (above - below);
  fit.offset = slope / curvature;
  // Beyond half a pixel the Gaussian term peaks at a neighbour of the mixture's best disparity:
  // the two disagree, and clamping would pile estimates up at x.5.
  if (std::abs(fit.offset) > 0.5f) return fit;
  const float residual = std::max(0.0f, -centre - slope * slope / (2.0f * curvature));
  fit.sigma = std::max(static_cast<float>(options.min_sigma_px),
                       static_cast<float>(options.sigma_calibration) *
                           std::sqrt(2.0f * residual / (samples * curvature)));
  fit.ok = true;
  return fit;
}

// Best log-likelihood sum per pixel, and the sums one disparity either side of it.
struct Peak {
  cv::Mat best;                // CV_32F
  // Sums of the Gaussian term alone (-a^2 / 2 sigma_I^2) at best - 1, best, best + 1: a
  // quadratic in the shift, so the parabola through them does not lock to whole pixels.
  cv::Mat below, centre, above;
  cv::Mat second;              // best sum at a disparity not adjacent to the best
  cv::Mat best_d;              // CV_32S
};

// Maximum-likelihood matching of rows [row0, row1) (of `left`), disparities streamed.
void MatchBand(const cv::Mat& left, const cv::Mat& right_padded, int row0, int row1,
               const DenseMatchOptions& options, const cv::Mat& table_centre,
               const cv::Mat& table_neighbour, const cv::Mat& table_quadratic, float floor_value,
               cv::Mat* disparity, cv::Mat* sigma, cv::Mat* mean_log_likelihood, cv::Mat* margin,
               cv::Mat* cross_check_failed) {
  const int r = options.window_radius_px;
  // The band plus the window's reach, clipped to the image.
  const int top = std::max(0, row0 - r), bottom = std::min(left.rows, row1 + r);
  const int rows = bottom - top, cols = left.cols;
  const cv::Mat band = left.rowRange(top, bottom);
  const int window = 2 * r + 1;
  Peak peak;
  peak.best = cv::Mat(rows, cols, CV_32F, cv::Scalar(-std::numeric_limits<float>::infinity()));
  peak.below = cv::Mat(rows, cols, CV_32F, cv::Scalar(kNaN));
  peak.centre = cv::Mat(rows, cols, CV_32F, cv::Scalar(kNaN));
  peak.above = cv::Mat(rows, cols, CV_32F, cv::Scalar(kNaN));
  peak.best_d = cv::Mat(rows, cols, CV_32S, cv::Scalar(-1));
  peak.second = cv::Mat(rows, cols, CV_32F, cv::Scalar(-std::numeric_limits<float>::infinity()));
  // The right view's winners from the same window sums: left x at d is right x - d, so the
  // left-right check needs no second matching pass.
  cv::Mat right_best(rows, cols, CV_32F, cv::Scalar(-std::numeric_limits<float>::infinity()));
  cv::Mat right_best_d(rows, cols, CV_32S, cv::Scalar(-1));
  cv::Mat previous, previous_quadratic;  // window sums at d - 1
  cv::Mat difference, likelihood, neighbour, sums, quadratic, quadratic_sums;
  for (int d = options.min_disparity; d < options.min_disparity + options.num_disparities; ++d) {
    likelihood.create(rows, cols, CV_32F);
    likelihood.setTo(floor_value);
    quadratic.create(rows, cols, CV_32F);
    quadratic.setTo(table_quadratic.at<float>(255));
    // Columns x with x - d - 1 >= 0 and x - d + 1 <= W - 1 compare against the right image.
    const int x0 = std::max(0, d + 1), x1 = std::min(cols, cols + d - 1);
    if (x1 > x0) {
      const cv::Mat l = band.colRange(x0, x1);
      // right_padded has one replicated pixel on every side: (x, y) is at (x + 1, y + 1).
      auto right_at = [&](int dx, int dy) {
        return right_padded(cv::Rect(x0 - d + dx + 1, top + dy + 1, x1 - x0, rows));
      };
      cv::Mat out = likelihood.colRange(x0, x1);
      cv::absdiff(l, right_at(0, 0), difference);
      cv::LUT(difference, table_centre, out);
      cv::Mat quadratic_out = quadratic.colRange(x0, x1);
      cv::LUT(difference, table_quadratic, quadratic_out);
      for (const cv::Point& q : {cv::Point(-1, 0), cv::Point(1, 0), cv::Point(0, -1), cv::Point(0, 1)}) {
        cv::absdiff(l, right_at(q.x, q.y), difference);
        cv::LUT(difference, table_neighbour, neighbour);
        cv::max(out, neighbour, out);
      }
    }
    cv::boxFilter(likelihood, sums, CV_32F, {window, window}, {-1, -1}, false, cv::BORDER_REPLICATE);
    cv::boxFilter(quadratic, quadratic_sums, CV_32F, {window, window}, {-1, -1}, false,
                  cv::BORDER_REPLICATE);
    for (int y = 0; y < rows; ++y) {
      const float* s = sums.ptr<float>(y);
      const float* q = quadratic_sums.ptr<float>(y);
      const float* pq = previous_quadratic.empty() ? nullptr : previous_quadratic.ptr<float>(y);
      float* best = peak.best.ptr<float>(y);
      float* below = peak.below.ptr<float>(y);
      float* centre = peak.centre.ptr<float>(y);
      float* above = peak.above.ptr<float>(y);
      int* best_d = peak.best_d.ptr<int>(y);
      float* second = peak.second.ptr<float>(y);
      float* best_right = right_best.ptr<float>(y);
      int* best_right_d = right_best_d.ptr<int>(y);
      for (int x = x0; x < x1; ++x) {
        if (s[x] > best_right[x - d]) {
          best_right[x - d] = s[x];
          best_right_d[x - d] = d;
        }
      }
      for (int x = 0; x < cols; ++x) {
        if (best_d[x] == d - 1) above[x] = q[x];
        if (s[x] > best[x]) {
          if (d - best_d[x] > 1) second[x] = std::max(second[x], best[x]);
          best[x] = s[x];
          best_d[x] = d;
          below[x] = pq != nullptr ? pq[x] : kNaN;
          centre[x] = q[x];
          above[x] = kNaN;
        } else if (d - best_d[x] > 1) {
          second[x] = std::max(second[x], s[x]);
        }
      }
    }
    std::swap(previous, sums);
    std::swap(previous_quadratic, quadratic_sums);
  }
  const float area = static_cast<float>(window * window);
  for (int y = row0; y < row1; ++y) {
    const int by = y - top;
    float* out_d = disparity->ptr<float>(y);
    float* out_sigma = sigma->ptr<float>(y);
    float* out_mean = mean_log_likelihood->ptr<float>(y);
    float* out_margin = margin->ptr<float>(y);
    uint8_t* out_cross = cross_check_failed->ptr<uint8_t>(y);
    for (int x = 0; x < cols; ++x) {
      const int winner = peak.best_d.at<int>(by, x), x_right = x - winner;
      out_cross[x] =
          winner < 0 || x_right < 0 || x_right >= cols ||
          std::abs(right_best_d.at<int>(by, x_right) - winner) > options.left_right_tolerance_px;
      const float b = peak.best.at<float>(by, x), lo = peak.below.at<float>(by, x),
                  hi = peak.above.at<float>(by, x), c = peak.centre.at<float>(by, x);
      out_mean[x] = b / area;
      out_margin[x] = (b - peak.second.at<float>(by, x)) / area;  // +inf if no other peak
      const SubpixelFit fit = FitSubpixel(lo, c, hi, area, options);
      if (!fit.ok) {
        out_d[x] = out_sigma[x] = kNaN;
        continue;
      }
      out_d[x] = static_cast<float>(peak.best_d.at<int>(by, x)) + fit.offset;
      out_sigma[x] = fit.sigma;
    }
  }
}

DisparityResult MaximumLikelihood(const cv::Mat& left, const cv::Mat& right,
                                  const DenseMatchOptions& options) {
  MlTables tables(options);
  const cv::Mat centre(1, 256, CV_32F, tables.centre), neighbour(1, 256, CV_32F, tables.neighbour),
      quadratic(1, 256, CV_32F, tables.quadratic);
  const float floor_value = tables.floor_log_likelihood;
  cv::Mat right_padded;
  cv::copyMakeBorder(right, right_padded, 1, 1, 1, 1, cv::BORDER_REPLICATE);
  DisparityResult result;
  result.disparity.create(left.size(), CV_32F);
  result.sigma.create(left.size(), CV_32F);
  cv::Mat mean(left.size(), CV_32F), margin(left.size(), CV_32F),
      cross_check_failed(left.size(), CV_8U);
  // Two bands of rows, one per core; each streams all disparities.
  const int bands = std::max(1, std::min(cv::getNumThreads(), left.rows / 32));
  cv::parallel_for_(cv::Range(0, bands), [&](const cv::Range& range) {
    for (int b = range.start; b < range.end; ++b) {
      const int row0 = left.rows * b / bands, row1 = left.rows * (b + 1) / bands;
      MatchBand(left, right_padded, row0, row1, options, centre, neighbour, quadratic, floor_value,
                &result.disparity, &result.sigma, &mean, &margin, &cross_check_failed);
    }
  });
  Prune(&mean, options.min_mean_log_likelihood, margin, options.min_likelihood_margin, options.max_sigma_px, &result);
  if (options.left_right_check) {
    for (int y = 0; y < left.rows; ++y) {
      float* d = result.disparity.ptr<float>(y);
      const uint8_t* failed = cross_check_failed.ptr<uint8_t>(y);
      for (int x = 0; x < left.cols; ++x) {
        if (std::isfinite(d[x]) && failed[x]) {
          d[x] = kNaN;
          ++result.pruned_left_right;
        }
      }
    }
  }
  return result;
}

// ml_sgm: the per-pixel ML cost (negative log-likelihood of the mixture, as in ml) over a small
// window, aggregated semi-globally along five causal paths (left, right, up, up-left,
// up-right) in one top-to-bottom pass, so only O(W D) is held. Rows split into one band per
// core; each band starts its vertical paths afresh.
void SemiGlobalBand(const cv::Mat& left, const cv::Mat& right_padded, int row0, int row1,
                    const DenseMatchOptions& options, const float* table_centre, const float* table_neighbour,
                    const float* table_quadratic, float floor_cost, cv::Mat* disparity, cv::Mat* sigma,
                    cv::Mat* margin) {
  const int W = left.cols, D = options.num_disparities, d0 = options.min_disparity;
  const int r = options.sgm_window_radius_px, window = 2 * r + 1;
  const float P1 = static_cast<float>(options.sgm_p1), P2 = static_cast<float>(options.sgm_p2);
  const size_t row_size = static_cast<size_t>(W) * D;
  // Per-pixel cost of image row y (clamped), all x and d: cost(x, d) = -max(ll centre, ll neighbours).
  auto pixel_costs = [&](int y, float* out) {
    y = std::min(std::max(y, 0), left.rows - 1);
    const uint8_t* l = left.ptr<uint8_t>(y);
    const uint8_t* rc = right_padded.ptr<uint8_t>(y + 1) + 1;  // padded: (x, y) at (x + 1, y + 1)
    const uint8_t* ru = right_padded.ptr<uint8_t>(y) + 1;
    const uint8_t* rd = right_padded.ptr<uint8_t>(y + 2) + 1;
    for (int x = 0; x < W; ++x) {
      float* c = out + static_cast<size_t>(x) * D;
      const int a = l[x];
      for (int k = 0; k < D; ++k) {
        const int xr = x - d0 - k;
        if (xr < 1 || xr > W - 2) {
          c[k] = floor_cost;
          continue;
        }
        float best = table_centre[std::abs(a - rc[xr])];
        best = std::max(best, table_neighbour[std::abs(a - rc[xr - 1])]);
        best = std::max(best, table_neighbour[std::abs(a - rc[xr + 1])]);
        best = std::max(best, table_neighbour[std::abs(a - ru[xr])]);
        best = std::max(best, table_neighbour[std::abs(a - rd[xr])]);
        c[k] = -best;
      }
    }
  };
  std::vector<float> ring(static_cast<size_t>(window) * row_size), vertical(row_size, 0.0f), cost(row_size);
  const int top = row0;
  for (int k = -r; k <= r; ++k) {  // vertical window sums for the first row of the band
    float* slot = ring.data() + static_cast<size_t>((k + r) % window) * row_size;
    pixel_costs(top + k, slot);
    for (size_t i = 0; i < row_size; ++i) vertical[i] += slot[i];
  }
  std::vector<float> path_lr(row_size), path_rl(row_size), up(row_size), up_left(row_size), up_right(row_size),
      next_up(row_size), next_up_left(row_size), next_up_right(row_size), total(row_size);
  std::vector<float> min_up(W), min_up_left(W), min_up_right(W), next_min_up(W), next_min_up_left(W),
      next_min_up_right(W);
  // One path step: out = c + min(prev(d), prev(d +- 1) + P1, min_prev + P2) - min_prev.
  auto step = [&](const float* c, const float* prev, float min_prev, float* out) {
    float smallest = std::numeric_limits<float>::infinity();
    for (int k = 0; k < D; ++k) {
      float v = std::min(prev[k], min_prev + P2);
      if (k > 0) v = std::min(v, prev[k - 1] + P1);
      if (k + 1 < D) v = std::min(v, prev[k + 1] + P1);
      out[k] = c[k] + v - min_prev;
      smallest = std::min(smallest, out[k]);
    }
    return smallest;
  };
  const float inv_area = 1.0f / static_cast<float>(window * window);
  for (int y = row0; y < row1; ++y) {
    if (y > row0) {  // slide the vertical window: drop row y - r - 1, add row y + r
      float* slot = ring.data() + static_cast<size_t>((y - row0 + 2 * r) % window) * row_size;
      for (size_t i = 0; i < row_size; ++i) vertical[i] -= slot[i];
      pixel_costs(y + r, slot);
      for (size_t i = 0; i < row_size; ++i) vertical[i] += slot[i];
    }
    // Horizontal window sums (replicated border), as the mean cost per pixel.
    for (int x = 0; x < W; ++x) {
      float* c = cost.data() + static_cast<size_t>(x) * D;
      std::fill(c, c + D, 0.0f);
      for (int dx = -r; dx <= r; ++dx) {
        const float* v = vertical.data() + static_cast<size_t>(std::min(std::max(x + dx, 0), W - 1)) * D;
        for (int k = 0; k < D; ++k) c[k] += v[k];
      }
      for (int k = 0; k < D; ++k) c[k] *= inv_area;
    }
    const bool first = y == row0;
    for (int x = 0; x < W; ++x) {
      const float* c = cost.data() + static_cast<size_t>(x) * D;
      float* lr = path_lr.data() + static_cast<size_t>(x) * D;
      if (x == 0) {
        std::copy(c, c + D, lr);
      } else {
        const float* prev = lr - D;
        step(c, prev, *std::min_element(prev, prev + D), lr);
      }
      float* u = next_up.data() + static_cast<size_t>(x) * D;
      float* ul = next_up_left.data() + static_cast<size_t>(x) * D;
      float* ur = next_up_right.data() + static_cast<size_t>(x) * D;
      if (first) {
        std::copy(c, c + D, u);
        next_min_up[x] = *std::min_element(c, c + D);
      } else {
        next_min_up[x] = step(c, up.data() + static_cast<size_t>(x) * D, min_up[x], u);
      }
      if (first || x == 0) {
        std::copy(c, c + D, ul);
        next_min_up_left[x] = *std::min_element(c, c + D);
      } else {
        next_min_up_left[x] = step(c, up_left.data() + static_cast<size_t>(x - 1) * D, min_up_left[x - 1], ul);
      }
      if (first || x == W - 1) {
        std::copy(c, c + D, ur);
        next_min_up_right[x] = *std::min_element(c, c + D);
      } else {
        next_min_up_right[x] = step(c, up_right.data() + static_cast<size_t>(x + 1) * D, min_up_right[x + 1], ur);
      }
    }
    for (int x = W - 1; x >= 0; --x) {
      const float* c = cost.data() + static_cast<size_t>(x) * D;
      float* rl = path_rl.data() + static_cast<size_t>(x) * D;
      if (x == W - 1) {
        std::copy(c, c + D, rl);
      } else {
        const float* prev = rl + D;
        step(c, prev, *std::min_element(prev, prev + D), rl);
      }
    }
    std::swap(up, next_up);
    std::swap(up_left, next_up_left);
    std::swap(up_right, next_up_right);
    std::swap(min_up, next_min_up);
    std::swap(min_up_left, next_min_up_left);
    std::swap(min_up_right, next_min_up_right);
    // Winner, margin to the best non-adjacent disparity, and sub-pixel from the ML Gaussian term.
    float* out_d = disparity->ptr<float>(y);
    float* out_sigma = sigma->ptr<float>(y);
    float* out_margin = margin->ptr<float>(y);
    for (int x = 0; x < W; ++x) {
      const size_t o = static_cast<size_t>(x) * D;
      int best = 0;
      float best_value = std::numeric_limits<float>::infinity();
      for (int k = 0; k < D; ++k) {
        const float v = path_lr[o + k] + path_rl[o + k] + up[o + k] + up_left[o + k] + up_right[o + k];
        total[o + k] = v;
        if (v < best_value) {
          best_value = v;
          best = k;
        }
      }
      float second = std::numeric_limits<float>::infinity();
      for (int k = 0; k < D; ++k) {
        if (std::abs(k - best) > 1) second = std::min(second, total[o + k]);
      }
      out_margin[x] = (second - best_value) / 5.0f;
      const int d = d0 + best;
      if (best == 0 || best == D - 1 || x - d - 1 < 0 || x - d + 1 > W - 1) {
        out_d[x] = out_sigma[x] = kNaN;
        continue;
      }
      // Window sums of the Gaussian term at d - 1, d, d + 1 (as ml does): no pixel-locking.
      float q[3] = {0, 0, 0};
      for (int dy = -r; dy <= r; ++dy) {
        const int yy = std::min(std::max(y + dy, 0), left.rows - 1);
        const uint8_t* l = left.ptr<uint8_t>(yy);
        const uint8_t* rr = right_padded.ptr<uint8_t>(yy + 1) + 1;
        for (int dx = -r; dx <= r; ++dx) {
          const int xx = std::min(std::max(x + dx, 0), W - 1);
          for (int j = 0; j < 3; ++j) {
            const int xr = std::min(std::max(xx - (d - 1 + j), -1), W);
            q[j] += table_quadratic[std::abs(l[xx] - rr[xr])];
          }
        }
      }
      const SubpixelFit fit =
          FitSubpixel(q[0], q[1], q[2], static_cast<float>(window * window), options);
      if (!fit.ok) {
        out_d[x] = out_sigma[x] = kNaN;
        continue;
      }
      out_d[x] = static_cast<float>(d) + fit.offset;
      out_sigma[x] = fit.sigma;
    }
  }
}

DisparityResult SemiGlobalMaximumLikelihood(const cv::Mat& left, const cv::Mat& right,
                                            const DenseMatchOptions& options) {
  const MlTables tables(options);
  cv::Mat right_padded;
  cv::copyMakeBorder(right, right_padded, 1, 1, 1, 1, cv::BORDER_REPLICATE);
  DisparityResult result;
  result.disparity.create(left.size(), CV_32F);
  result.sigma.create(left.size(), CV_32F);
  cv::Mat margin(left.size(), CV_32F);
  const int bands = std::max(1, std::min(cv::getNumThreads(), left.rows / 64));
  cv::parallel_for_(cv::Range(0, bands), [&](const cv::Range& range) {
    for (int b = range.start; b < range.end; ++b) {
      SemiGlobalBand(left, right_padded, left.rows * b / bands, left.rows * (b + 1) / bands, options, tables.centre,
                     tables.neighbour, tables.quadratic, -tables.floor_log_likelihood, &result.disparity,
                     &result.sigma, &margin);
    }
  });
  Prune(nullptr, 0.0, margin, options.sgm_min_margin, options.max_sigma_px, &result);
  return result;
}

// Gauss-Newton refinement of the sub-pixel disparity on the window: the right image is
// resampled at x - d, and d moves by -sum(g e) / sum(g^2) (g the right image's x gradient,
// e = L - R(x - d)). The parabola through whole-pixel scores is biased towards whole pixels
// wherever the texture is not linear between pixels; resampling at the estimate is not.
void RefineSubpixel(const cv::Mat& left, const cv::Mat& right, int radius, int iterations, cv::Mat* disparity) {
  cv::Mat left_f, right_f, gradient;
  left.convertTo(left_f, CV_32F);
  right.convertTo(right_f, CV_32F);
  cv::Sobel(right_f, gradient, CV_32F, 1, 0, 3, 1.0 / 8.0);
  const cv::Size window(2 * radius + 1, 2 * radius + 1);
  cv::Mat map_x(left.size(), CV_32F), map_y(left.size(), CV_32F);
  for (int y = 0; y < left.rows; ++y) {
    float* my = map_y.ptr<float>(y);
    for (int x = 0; x < left.cols; ++x) my[x] = static_cast<float>(y);
  }
  for (int iteration = 0; iteration < iterations; ++iteration) {
    for (int y = 0; y < left.rows; ++y) {
      const float* d = disparity->ptr<float>(y);
      float* mx = map_x.ptr<float>(y);
      for (int x = 0; x < left.cols; ++x) mx[x] = std::isfinite(d[x]) ? x - d[x] : -1e6f;
    }
    cv::Mat warped, warped_gradient;
    cv::remap(right_f, warped, map_x, map_y, cv::INTER_CUBIC, cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::remap(gradient, warped_gradient, map_x, map_y, cv::INTER_CUBIC, cv::BORDER_CONSTANT, cv::Scalar(0));
    const cv::Mat error = left_f - warped;
    cv::Mat numerator, denominator;
    cv::boxFilter(warped_gradient.mul(error), numerator, CV_32F, window, {-1, -1}, false);
    cv::boxFilter(warped_gradient.mul(warped_gradient), denominator, CV_32F, window, {-1, -1}, false);
    for (int y = 0; y < left.rows; ++y) {
      float* d = disparity->ptr<float>(y);
      const float* n = numerator.ptr<float>(y);
      const float* g2 = denominator.ptr<float>(y);
      for (int x = 0; x < left.cols; ++x) {
        if (!std::isfinite(d[x]) || !(g2[x] > 1e-3f)) continue;
        d[x] -= std::max(-0.5f, std::min(0.5f, n[x] / g2[x]));
      }
    }
  }
}

DisparityResult OpenCvMatcher(const cv::Mat& left, const cv::Mat& right,
                              const DenseMatchOptions& options) {
  const int count = (options.num_disparities + 15) / 16 * 16;
  cv::Ptr<cv::StereoMatcher> matcher;
  if (options.algorithm == "sgbm") {
    const int block = 5;
    auto sgbm = cv::StereoSGBM::create(options.min_disparity, count, block, 8 * block * block,
                                       32 * block * block, 1, 0, options.uniqueness_ratio,
                                       options.speckle_window_px,
                                       static_cast<int>(std::ceil(options.speckle_range_px)),
                                       cv::StereoSGBM::MODE_SGBM_3WAY);
    matcher = sgbm;
  } else {
    auto bm = cv::StereoBM::create(count, 15);
    bm->setPreFilterType(cv::StereoBM::PREFILTER_XSOBEL);
    bm->setMinDisparity(options.min_disparity);
    bm->setUniquenessRatio(options.uniqueness_ratio);
    bm->setSpeckleWindowSize(options.speckle_window_px);
    bm->setSpeckleRange(static_cast<int>(std::ceil(options.speckle_range_px)));
    bm->setDisp12MaxDiff(1);
    matcher = bm;
  }
  cv::Mat fixed_point;
  matcher->compute(left, right, fixed_point);
  DisparityResult result;
  fixed_point.convertTo(result.disparity, CV_32F, 1.0 / 16.0);
  result.disparity.setTo(kNaN, fixed_point < options.min_disparity * 16);
  result.sigma = cv::Mat(left.size(), CV_32F, cv::Scalar(kNaN));
  return result;
}

// A window that assumes one disparity over a slanted surface (near ground, a crater wall) sees
// disparities spread over +-r |grad d|, which the fit's residual does not reveal: add that spread,
// scaled by `factor` (measured on the simulator), to sigma_d. The gradient is the disparity
// map's own, over +-r (one side where the other is missing).
void AddSlantUncertainty(const cv::Mat& disparity, int radius, double factor, cv::Mat* sigma) {
  if (!(factor > 0)) return;
  const int rows = disparity.rows, cols = disparity.cols;
  auto at = [&](int y, int x) {
    return x < 0 || y < 0 || x >= cols || y >= rows ? kNaN : disparity.at<float>(y, x);
  };
  // One-sided or central difference over +-radius; 0 where neither side is known.
  auto slope = [&](float minus, float centre, float plus) {
    if (std::isfinite(minus) && std::isfinite(plus)) return (plus - minus) / (2.0f * radius);
    if (std::isfinite(plus)) return (plus - centre) / radius;
    if (std::isfinite(minus)) return (centre - minus) / radius;
    return 0.0f;
  };
  for (int y = 0; y < rows; ++y) {
    float* s = sigma->ptr<float>(y);
    for (int x = 0; x < cols; ++x) {
      const float d = at(y, x);
      if (!std::isfinite(d)) continue;
      const float gx = slope(at(y, x - radius), d, at(y, x + radius));
      const float gy = slope(at(y - radius, x), d, at(y + radius, x));
      const float spread = static_cast<float>(factor) * radius * std::sqrt(gx * gx + gy * gy);
      s[x] = std::sqrt(s[x] * s[x] + spread * spread);
    }
  }
}

}  // namespace

std::vector<OptionField> DenseMatchOptions::Fields() {
  return {{"algorithm", &algorithm},
          {"min_disparity", &min_disparity},
          {"num_disparities", &num_disparities},
          {"window_radius_px", &window_radius_px},
          {"prefilter_sigma_px", &prefilter_sigma_px},
          {"alpha_px_per_dn", &alpha_px_per_dn},
          {"match_sigma_px", &match_sigma_px},
          {"outlier_probability", &outlier_probability},
          {"min_mean_log_likelihood", &min_mean_log_likelihood},
          {"max_sigma_px", &max_sigma_px},
          {"sigma_calibration", &sigma_calibration},
          {"min_sigma_px", &min_sigma_px},
          {"sigma_slant_factor", &sigma_slant_factor},
          {"min_likelihood_margin", &min_likelihood_margin},
          {"speckle_window_px", &speckle_window_px},
          {"speckle_range_px", &speckle_range_px},
          {"left_right_check", &left_right_check},
          {"left_right_tolerance_px", &left_right_tolerance_px},
          {"left_right_require_match", &left_right_require_match},
          {"uniqueness_ratio", &uniqueness_ratio},
          {"subpixel_iterations", &subpixel_iterations},
          {"sgm_window_radius_px", &sgm_window_radius_px},
          {"sgm_p1", &sgm_p1},
          {"sgm_p2", &sgm_p2},
          {"sgm_min_margin", &sgm_min_margin}};
}

std::string DenseMatchOptions::Check() const {
  if (algorithm != "ml" && algorithm != "ml_sgm" && algorithm != "sgbm" && algorithm != "bm") {
    return "algorithm must be ml, ml_sgm, sgbm or bm, not '" + algorithm + "'";
  }
  if (subpixel_iterations < 0 || subpixel_iterations > 10) return "subpixel_iterations must be in 0..10";
  if (sgm_window_radius_px < 0 || sgm_window_radius_px > 7) return "sgm_window_radius_px must be in 0..7";
  if (!(sgm_p1 >= 0 && sgm_p2 >= sgm_p1)) return "sgm_p1 and sgm_p2 must satisfy 0 <= p1 <= p2";
  if (min_disparity < 0) return "min_disparity must be >= 0";
  if (num_disparities < 2 || num_disparities > 2048) return "num_disparities must be in 2..2048";
  if (window_radius_px < 1 || window_radius_px > 15) return "window_radius_px must be in 1..15";
  if (!(alpha_px_per_dn > 0)) return "alpha_px_per_dn must be > 0";
  if (!(prefilter_sigma_px >= 0)) return "prefilter_sigma_px must be >= 0 (0 = off)";
  if (!(match_sigma_px > 0)) return "match_sigma_px must be > 0";
  if (!(outlier_probability > 0 && outlier_probability < 1)) return "outlier_probability must be in (0, 1)";
  if (!(max_sigma_px > 0)) return "max_sigma_px must be > 0";
  if (!(sigma_calibration > 0)) return "sigma_calibration must be > 0";
  if (!(min_sigma_px >= 0)) return "min_sigma_px must be >= 0";
  if (!(sigma_slant_factor >= 0)) return "sigma_slant_factor must be >= 0 (0 = off)";
  if (speckle_window_px < 0 || !(speckle_range_px >= 0)) return "speckle settings must be >= 0";
  if (!(left_right_tolerance_px > 0)) return "left_right_tolerance_px must be > 0";
  if (uniqueness_ratio < 0 || uniqueness_ratio > 100) return "uniqueness_ratio must be in 0..100";
  return "";
}

int RemoveSpeckles(cv::Mat* disparity, int max_size, double max_difference) {
  CV_Assert(disparity->type() == CV_32FC1);
  if (max_size <= 0) return 0;
  const int rows = disparity->rows, cols = disparity->cols;
  std::vector<int> label(static_cast<size_t>(rows) * cols, -1);
  std::vector<int> stack, region;
  int removed = 0, next = 0;
  for (int start = 0; start < rows * cols; ++start) {
    const float value = disparity->at<float>(start / cols, start % cols);
    if (label[start] >= 0 || !std::isfinite(value)) continue;
    region.clear();
    stack.assign(1, start);
    label[start] = next;
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      region.push_back(i);
      const int y = i / cols, x = i % cols;
      const float here = disparity->at<float>(y, x);
      const int neighbours[4][2] = {{x - 1, y}, {x + 1, y}, {x, y - 1}, {x, y + 1}};
      for (const auto& n : neighbours) {
        if (n[0] < 0 || n[1] < 0 || n[0] >= cols || n[1] >= rows) continue;
        const int j = n[1] * cols + n[0];
        const float there = disparity->at<float>(n[1], n[0]);
        if (label[j] >= 0 || !std::isfinite(there) || std::abs(there - here) > max_difference) continue;
        label[j] = next;
        stack.push_back(j);
      }
    }
    ++next;
    if (static_cast<int>(region.size()) < max_size) {
      for (int i : region) disparity->at<float>(i / cols, i % cols) = kNaN;
      removed += static_cast<int>(region.size());
    }
  }
  return removed;
}

DisparityResult ComputeDisparity(const cv::Mat& left, const cv::Mat& right,
                                 const DenseMatchOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  DisparityResult result;
  std::string problem = options.Check();
  if (problem.empty() && (left.type() != CV_8UC1 || right.type() != CV_8UC1)) {
    problem = "images must be 8-bit single channel";
  }
  if (problem.empty() && left.size() != right.size()) problem = "left and right differ in size";
  if (problem.empty() && left.cols <= options.min_disparity + 2) problem = "image narrower than the disparity range";
  if (!problem.empty()) {
    result.error = problem;
    return result;
  }
  if (options.algorithm == "ml" || options.algorithm == "ml_sgm") {
    // High-pass both images around mid-grey: what remains is texture, not illumination.
    auto prefilter = [&](const cv::Mat& image) {
      if (options.prefilter_sigma_px <= 0) return image;
      cv::Mat blurred, out;
      cv::GaussianBlur(image, blurred, cv::Size(0, 0), options.prefilter_sigma_px);
      cv::addWeighted(image, 1.0, blurred, -1.0, 128.0, out, CV_8U);
      return out;
    };
    const cv::Mat left_filtered = prefilter(left), right_filtered = prefilter(right);
    const auto match = options.algorithm == "ml" ? MaximumLikelihood : SemiGlobalMaximumLikelihood;
    result = match(left_filtered, right_filtered, options);
    if (options.subpixel_iterations > 0) {
      RefineSubpixel(left_filtered, right_filtered, options.algorithm == "ml" ? options.window_radius_px
                                                                               : std::max(2, options.sgm_window_radius_px),
                     options.subpixel_iterations, &result.disparity);
    }
    result.pruned_speckle = RemoveSpeckles(&result.disparity, options.speckle_window_px,
                                           options.speckle_range_px);
    if (options.left_right_check && options.algorithm == "ml_sgm") {
      // ml checks in its own pass. ml_sgm: the right view's disparities from the mirrored
      // pair (flip both, swap them).
      cv::Mat flipped_left, flipped_right;
      cv::flip(right_filtered, flipped_left, 1);
      cv::flip(left_filtered, flipped_right, 1);
      DisparityResult mirrored = match(flipped_left, flipped_right, options);
      cv::Mat right_disparity;
      cv::flip(mirrored.disparity, right_disparity, 1);
      for (int y = 0; y < left.rows; ++y) {
        float* d = result.disparity.ptr<float>(y);
        for (int x = 0; x < left.cols; ++x) {
          if (!std::isfinite(d[x])) continue;
          const int xr = static_cast<int>(std::lround(x - d[x]));
          const float other = xr >= 0 && xr < left.cols ? right_disparity.at<float>(y, xr) : kNaN;
          const bool disagrees = std::isfinite(other)
                                     ? std::abs(other - d[x]) > options.left_right_tolerance_px
                                     : options.left_right_require_match;
          if (disagrees) {
            d[x] = kNaN;
            ++result.pruned_left_right;
          }
        }
      }
    }
    AddSlantUncertainty(result.disparity,
                        options.algorithm == "ml" ? options.window_radius_px
                                                  : std::max(1, options.sgm_window_radius_px),
                        options.sigma_slant_factor, &result.sigma);
    result.sigma.setTo(kNaN, ~(result.disparity == result.disparity));
  } else {
    result = OpenCvMatcher(left, right, options);
  }
  result.valid = cv::countNonZero(result.disparity == result.disparity);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace wide_baseline_stereo
