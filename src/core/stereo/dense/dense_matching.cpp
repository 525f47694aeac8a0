#include "wide_baseline_stereo/stereo/dense/dense_matching.h"

#include "sgm_band_buffers.h"
#include "sgm_kernel.h"
#include "wide_baseline_stereo/stereo/dense/runner_up.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <thread>
#include <vector>

namespace wide_baseline_stereo {
namespace {

const float kNaN = std::numeric_limits<float>::quiet_NaN();

// ComputeDisparities' workers match their pairs' bands in turn: the threads the band split uses.
thread_local bool bands_in_turn = false;
int BandThreads() { return bands_in_turn ? 1 : cv::getNumThreads(); }
// Runs body over [0, count) on OpenCV's threads, or in this thread for ComputeDisparities.
template <typename Body>
void ForEachBand(int count, const Body& body) {
  if (bands_in_turn) {
    body(cv::Range(0, count));
  } else {
    cv::parallel_for_(cv::Range(0, count), body, count);
  }
}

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

// ml: removes estimates whose mean log-likelihood or margin to the next peak is too low,
// or whose sigma_d is too large, and counts each reason.
void Prune(const cv::Mat& mean, double min_mean, const cv::Mat& margin, double min_margin,
           double max_sigma, DisparityResult* result) {
  for (int y = 0; y < result->disparity.rows; ++y) {
    float* d = result->disparity.ptr<float>(y);
    float* sigma = result->sigma.ptr<float>(y);
    const float* m = mean.ptr<float>(y);
    const float* g = margin.ptr<float>(y);
    for (int x = 0; x < result->disparity.cols; ++x) {
      if (!std::isfinite(d[x])) continue;
      if (m[x] < min_mean) {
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
  std::vector<RunnerUp> scores;  // per pixel, row-major
  // Sums of the Gaussian term alone (-a^2 / 2 sigma_I^2) at best - 1, best, best + 1: a
  // quadratic in the shift, so the parabola through them does not lock to whole pixels.
  cv::Mat below, centre, above;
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
  peak.scores.assign(static_cast<size_t>(rows) * cols, RunnerUp());
  peak.below = cv::Mat(rows, cols, CV_32F, cv::Scalar(kNaN));
  peak.centre = cv::Mat(rows, cols, CV_32F, cv::Scalar(kNaN));
  peak.above = cv::Mat(rows, cols, CV_32F, cv::Scalar(kNaN));
  // The right view's winners from the same window sums: left x at d is right x - d, so the
  // left-right check needs no second matching pass.
  cv::Mat right_best(rows, cols, CV_32F, cv::Scalar(-std::numeric_limits<float>::infinity()));
  cv::Mat right_best_d(rows, cols, CV_32S, cv::Scalar(-1));
  cv::Mat previous, two_back, previous_quadratic;  // window sums at d - 1 and d - 2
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
      const float* s2 = two_back.empty() ? nullptr : two_back.ptr<float>(y);
      RunnerUp* scores = peak.scores.data() + static_cast<size_t>(y) * cols;
      float* below = peak.below.ptr<float>(y);
      float* centre = peak.centre.ptr<float>(y);
      float* above = peak.above.ptr<float>(y);
      float* best_right = right_best.ptr<float>(y);
      int* best_right_d = right_best_d.ptr<int>(y);
      for (int x = x0; x < x1; ++x) {
        if (s[x] > best_right[x - d]) {
          best_right[x - d] = s[x];
          best_right_d[x - d] = d;
        }
      }
      for (int x = 0; x < cols; ++x) {
        if (scores[x].best_d == d - 1) above[x] = q[x];
        scores[x].Update(d, s[x], s2 != nullptr ? s2[x] : -std::numeric_limits<float>::infinity());
        if (scores[x].best_d == d) {
          below[x] = pq != nullptr ? pq[x] : kNaN;
          centre[x] = q[x];
          above[x] = kNaN;
        }
      }
    }
    std::swap(two_back, previous);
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
      const RunnerUp& score = peak.scores[static_cast<size_t>(by) * cols + x];
      const int winner = score.best_d, x_right = x - winner;
      out_cross[x] =
          winner < 0 || x_right < 0 || x_right >= cols ||
          std::abs(right_best_d.at<int>(by, x_right) - winner) > options.left_right_tolerance_px;
      const float b = score.best, lo = peak.below.at<float>(by, x),
                  hi = peak.above.at<float>(by, x), c = peak.centre.at<float>(by, x);
      out_mean[x] = b / area;
      out_margin[x] = (b - score.second) / area;  // +inf if no other peak
      const SubpixelFit fit = FitSubpixel(lo, c, hi, area, options);
      if (!fit.ok) {
        out_d[x] = out_sigma[x] = kNaN;
        continue;
      }
      out_d[x] = static_cast<float>(winner) + fit.offset;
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
  const int bands = std::max(1, std::min(BandThreads(), left.rows / 32));
  ForEachBand(bands, [&](const cv::Range& range) {
    for (int b = range.start; b < range.end; ++b) {
      const int row0 = left.rows * b / bands, row1 = left.rows * (b + 1) / bands;
      MatchBand(left, right_padded, row0, row1, options, centre, neighbour, quadratic, floor_value,
                &result.disparity, &result.sigma, &mean, &margin, &cross_check_failed);
    }
  });
  Prune(mean, options.min_mean_log_likelihood, margin, options.min_likelihood_margin,
        options.max_sigma_px, &result);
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

// ml_sgm: the per-pixel ML cost (the mixture's negative log-likelihood, as in ml) over a small
// window, aggregated semi-globally along five paths (left, right, up, up-left, up-right) in one
// streamed top-to-bottom pass of integer arithmetic (sgm_kernel.h; O(W D) memory). Rows split
// into bands (PlanSearchBands) on OpenCV's threads; each band starts its vertical paths afresh.
//
// The integer form: costs in units of 1 / scale of -log-likelihood, so that the window cost,
// P1 and P2 are window sums of the float model's per-pixel values, and all five paths fit int16.
// Costs in units of 1 / scale of -log-likelihood, the scale bounded so that every path's window
// cost plus P2 stays below 6000 and five of them below int16's 32767: a large P2 shrinks it.
double SemiGlobalCostScale(const DenseMatchOptions& options) {
  const int r = options.sgm_window_radius_px, area = (2 * r + 1) * (2 * r + 1);
  return std::min(16.0, 6000.0 / (area * (-std::log(options.outlier_probability) + options.sgm_p2)));
}
// Fewer integer levels than this between a perfect match and the outlier floor, and the cost
// table no longer tells matches apart.
constexpr double kMinSemiGlobalCostLevels = 8;

struct SemiGlobalPlan {
  sgm::BandInput input;  // without the band's rows
  float unit = 1;        // mean -log-likelihood per pixel of one integer step: 1 / (scale area)
};
SemiGlobalPlan PlanSemiGlobal(const cv::Mat& left, const cv::Mat& right, const cv::Mat& edge,
                              const DenseMatchOptions& options) {
  SemiGlobalPlan plan;
  sgm::BandInput& in = plan.input;
  const int r = options.sgm_window_radius_px, area = (2 * r + 1) * (2 * r + 1);
  const double p = options.outlier_probability, s = options.match_sigma_px;
  const double scale = SemiGlobalCostScale(options);
  for (int a = 0; a < sgm::kCostLevels; ++a) {
    const double distance = options.alpha_px_per_dn * a;
    const double ll = std::log((1 - p) * std::exp(-distance * distance / (2 * s * s)) + p);
    in.cost_table[a] = static_cast<uint8_t>(std::lround(std::min(255.0, -scale * ll)));
  }
  in.neighbour_shift =
      static_cast<uint8_t>(std::clamp<long>(std::lround(1.0 / options.alpha_px_per_dn), 0, 255));
  in.p1 = static_cast<int16_t>(std::lround(options.sgm_p1 * area * scale));
  in.p2 = static_cast<int16_t>(std::lround(options.sgm_p2 * area * scale));
  // The int16 headroom: a window's largest cost plus P2 within 6000 (and the rounding), so the
  // five paths' sum stays below 32767.
  CV_Assert(area * static_cast<int>(in.cost_table[sgm::kCostLevels - 1]) + in.p2 <= 6000 + area);
  in.diagonal_paths = options.sgm_paths == 5;
  if (options.sgm_p2_edge_dn > 0) {
    // Up to e DN of difference a jump costs P2; beyond, P2 e / g (Hirschmueller's P2 / g,
    // where image noise leaves P2 whole), never below P1.
    const double e = options.sgm_p2_edge_dn;
    for (int g = 0; g < 256; ++g) {
      const double factor = g <= e ? 1.0 : e / g;
      in.p2_by_difference[g] =
          static_cast<int16_t>(std::max<long>(in.p1, std::lround(in.p2 * factor)));
    }
    in.edge = edge.data;
    in.edge_step = edge.step;
  }
  sgm::SetImages(left.data, left.step, right.data, right.step, left.cols, left.rows, &in);
  sgm::SetDisparities(options.min_disparity, options.num_disparities, &in);
  in.radius = r;
  plan.unit = static_cast<float>(1.0 / (scale * area));
  return plan;
}

using SemiGlobalKernel = void (*)(const sgm::BandInput&, const sgm::BandBuffers&,
                                  const sgm::BandOutput&);

// The kernel `name` asks for ("auto": AVX2, else SSE4.1, where this build and CPU have it), or
// why none.
SemiGlobalKernel ChooseKernel(const std::string& name, std::string* chosen, std::string* problem) {
  struct Built {
    const char* name;
    bool built;
    int cpu_feature;
    SemiGlobalKernel kernel;
  };
  const Built dispatched[] = {
      {"avx2", sgm::Avx2KernelBuilt(), CV_CPU_AVX2, sgm::AggregateBandAvx2},
      {"sse41", sgm::Sse41KernelBuilt(), CV_CPU_SSE4_1, sgm::AggregateBandSse41}};
  if (name == "scalar") {
    *chosen = "scalar";
    return sgm::AggregateBandScalar;
  }
  for (const Built& build : dispatched) {
    const bool runs = build.built && cv::checkHardwareSupport(build.cpu_feature);
    if (name == build.name && !runs) {
      *problem =
          std::string("sgm_kernel ") + build.name +
          (build.built ? ": this CPU lacks its instructions" : ": this build has no such kernel");
      return nullptr;
    }
    if (name == build.name || (name == "auto" && runs)) {
      *chosen = build.name;
      return build.kernel;
    }
  }
  *chosen = "baseline";
  return sgm::AggregateBandBaseline;
}

// Window sums of (L - R(. - d))^2 over (2r+1)^2 at pixels of one row (replicated borders;
// `right_padded` has one more pixel on every side), for d = first, first + 1, first + 2.
// Winners come in runs of one disparity: for a run, the column sums are computed once (8
// columns at a time in SIMD) and each window is a difference of their prefix sums.
class RowSquaredDifferences {
 public:
  RowSquaredDifferences(const cv::Mat& left, const cv::Mat& right_padded, int y, int r,
                        const int16_t* winner, int min_disparity)
      : width_(left.cols),
        radius_(r),
        rows_(2 * r + 1),
        winner_(winner),
        min_disparity_(min_disparity) {
    for (int i = 0; i < rows_; ++i) {
      const int yy = std::min(std::max(y - r + i, 0), left.rows - 1);
      left_rows_[i] = left.ptr<uint8_t>(yy);
      right_rows_[i] = right_padded.ptr<uint8_t>(yy + 1) + 1;  // R(-1) and R(W) exist
    }
  }
  // sums[j] at d = first + j.
  void At(int x, int first, int* sums) {
    if (first != run_first_ || x < run_begin_ || x >= run_end_) {
      if (winner_[x] + min_disparity_ - 1 != first) {  // a refit off the winner: this pixel only
        const int count = 2 * radius_ + 1;
        FillColumns(x - radius_, count, first, &refit_);
        for (int j = 0; j < 3; ++j) {
          sums[j] = 0;
          for (int c = 0; c < count; ++c) sums[j] += refit_[j][c];
        }
        return;
      }
      BuildRun(x, first);
    }
    const int i = x - run_begin_;
    for (int j = 0; j < 3; ++j) sums[j] = prefix_[j][i + 2 * radius_ + 1] - prefix_[j][i];
  }

 private:
  // The run of pixels from x on with this winner, and the prefix sums of its columns.
  void BuildRun(int x, int first) {
    run_first_ = first;
    run_begin_ = x;
    run_end_ = x + 1;
    while (run_end_ < width_ && winner_[run_end_] + min_disparity_ - 1 == first) ++run_end_;
    const int count = run_end_ - run_begin_ + 2 * radius_;
    FillColumns(run_begin_ - radius_, count, first, &columns_);
    for (int j = 0; j < 3; ++j) {
      prefix_[j].resize(count + 1);
      prefix_[j][0] = 0;
      for (int c = 0; c < count; ++c) prefix_[j][c + 1] = prefix_[j][c] + columns_[j][c];
    }
  }
  // (*out)[j][c]: the column sums at x = begin + c (clamped) for d = first + j, c < count.
  void FillColumns(int begin, int count, int first, std::vector<int> (*out)[3]) const {
    for (int j = 0; j < 3; ++j) (*out)[j].resize(count);
    // Columns inside the image whose right pixels need no clamping: [simd_begin, simd_end).
    const int simd_begin = std::min(count, std::max(0, std::max(0, first + 1) - begin));
    const int simd_end = std::max(simd_begin, std::min(count, width_ - begin));
    int c = 0;
    for (; c < simd_begin; ++c) Columns(begin + c, first, out, c);
#if CV_SIMD128
    if (simd_end - simd_begin >= 8) {
      // 8 columns at a time; the last 8 overlap the previous ones rather than fall to scalar.
      for (;; c += 8) {
        if (c + 8 > simd_end) c = simd_end - 8;
        SimdColumns(begin + c, first, out, c);
        if (c + 8 == simd_end) break;
      }
      c = simd_end;
    }
#endif
    for (; c < count; ++c) Columns(begin + c, first, out, c);
  }
#if CV_SIMD128
  // Columns x0 .. x0 + 7, none clamped, into (*out)[j][c .. c + 7].
  void SimdColumns(int x0, int first, std::vector<int> (*out)[3], int c) const {
    cv::v_int32x4 low[3], high[3];
    for (int j = 0; j < 3; ++j) low[j] = high[j] = cv::v_setzero_s32();
    for (int i = 0; i < rows_; ++i) {
      const cv::v_int16x8 l = cv::v_reinterpret_as_s16(cv::v_load_expand(left_rows_[i] + x0));
      for (int j = 0; j < 3; ++j) {
        const cv::v_int16x8 difference =
            l - cv::v_reinterpret_as_s16(cv::v_load_expand(right_rows_[i] + x0 - first - j));
        cv::v_int32x4 a, b;
        cv::v_mul_expand(difference, difference, a, b);
        low[j] += a;
        high[j] += b;
      }
    }
    for (int j = 0; j < 3; ++j) {
      cv::v_store((*out)[j].data() + c, low[j]);
      cv::v_store((*out)[j].data() + c + 4, high[j]);
    }
  }
#endif
  // Column sums of the squared differences at x (clamped) for d = first + j, into (*out)[j][c].
  void Columns(int x, int first, std::vector<int> (*out)[3], int c) const {
    x = std::min(std::max(x, 0), width_ - 1);
    int xr[3];
    for (int j = 0; j < 3; ++j) xr[j] = std::min(std::max(x - first - j, -1), width_);
    int total[3] = {0, 0, 0};
    for (int i = 0; i < rows_; ++i) {
      const int l = left_rows_[i][x];
      const uint8_t* right = right_rows_[i];
      for (int j = 0; j < 3; ++j) {
        const int difference = l - right[xr[j]];
        total[j] += difference * difference;
      }
    }
    for (int j = 0; j < 3; ++j) (*out)[j][c] = total[j];
  }
  static constexpr int kMaxRows = 31;  // sgm_subpixel_radius_px <= 15
  int width_, radius_, rows_;
  const int16_t* winner_;
  int min_disparity_;
  const uint8_t* left_rows_[kMaxRows];
  const uint8_t* right_rows_[kMaxRows];
  int run_first_ = -1, run_begin_ = 0, run_end_ = 0;
  std::vector<int> columns_[3], prefix_[3], refit_[3];
};

// Pixels ml_sgm removed, by reason ("likelihood": the correlation test).
struct PruneCounts {
  int left_right = 0, ambiguous = 0, sigma = 0, likelihood = 0;
};

// Window sums of I and I^2 over the sub-pixel window (replicated border), for the correlation test.
struct WindowMoments {
  cv::Mat sum, squares;  // CV_32F
  WindowMoments(const cv::Mat& image, int radius, bool needed) {
    if (!needed) return;
    cv::Mat values;
    image.convertTo(values, CV_32F);
    const cv::Size window(2 * radius + 1, 2 * radius + 1);
    cv::boxFilter(values, sum, CV_32F, window, {-1, -1}, false, cv::BORDER_REPLICATE);
    cv::boxFilter(values.mul(values), squares, CV_32F, window, {-1, -1}, false,
                  cv::BORDER_REPLICATE);
  }
  float Scatter(int x, int y, float n) const {  // sum of (I - mean)^2
    const float s = sum.at<float>(y, x);
    return squares.at<float>(y, x) - s * s / n;
  }
};

// Sub-pixel disparity and sigma_d per pixel of rows [row0, row1) from the kernel's winners, and
// the pruning: the left-right check (the right view's winner at x - d is the left winner of
// lowest cost that lands there, as OpenCV's SGBM approximates it), the margin, sigma_d and the
// correlation test.
void FinishSemiGlobalBand(const cv::Mat& left, const cv::Mat& right_padded, int row0, int row1,
                          const SemiGlobalPlan& plan, const sgm::BandOutput& band,
                          const DenseMatchOptions& options, float quadratic_factor,
                          const WindowMoments& left_moments, const WindowMoments& right_moments,
                          cv::Mat* disparity, cv::Mat* sigma, PruneCounts* pruned) {
  const int W = left.cols, D = plan.input.disparities, d0 = plan.input.min_disparity;
  const int r = options.sgm_subpixel_radius_px, window = 2 * r + 1;
  std::vector<int16_t> right_cost(W), right_winner(W);
  for (int y = row0; y < row1; ++y) {
    const int16_t* winner = band.winner + static_cast<size_t>(y - row0) * W;
    const int16_t* best = band.best + static_cast<size_t>(y - row0) * W;
    const int16_t* second = band.second + static_cast<size_t>(y - row0) * W;
    const int16_t* below = band.below + static_cast<size_t>(y - row0) * W;
    const int16_t* above = band.above + static_cast<size_t>(y - row0) * W;
    std::fill(right_cost.begin(), right_cost.end(), sgm::kNoCost);
    std::fill(right_winner.begin(), right_winner.end(), -1);
    for (int x = 0; x < W; ++x) {
      const int xr = x - d0 - winner[x];
      if (xr >= 0 && best[x] < right_cost[xr]) {
        right_cost[xr] = best[x];
        right_winner[xr] = winner[x];
      }
    }
    float* out_d = disparity->ptr<float>(y);
    float* out_sigma = sigma->ptr<float>(y);
    int x = 0;
    int ssd[3];
    RowSquaredDifferences squared_differences(left, right_padded, y, r, winner, d0);
    auto FitAround = [&](int centre, int* sums) {
      squared_differences.At(x, centre - 1, sums);
      return FitSubpixel(quadratic_factor * sums[0], quadratic_factor * sums[1],
                         quadratic_factor * sums[2], static_cast<float>(window * window), options);
    };
    for (x = 0; x < W; ++x) {
      const int k = winner[x], d = d0 + k;
      out_d[x] = out_sigma[x] = kNaN;
      // The range's last disparity counts too (Middlebury 2001's tsukuba holds its lamp at the
      // last of 0..14): the window's parabola reads the images either side of it, and where the
      // truth lies beyond, it peaks beyond half a pixel and is refused. The first does not: far,
      // weak texture piles its mismatches there (desert_ridge 30-100 m: RMS 1.6 m -> 480 m).
      if (k == 0 || x - d - 1 < 0 || x - d + 1 > W - 1) continue;
      const bool at_end = k == D - 1;
      if (options.left_right_check &&
          std::abs(right_winner[x - d] - k) > options.left_right_tolerance_px) {
        ++pruned->left_right;
        continue;
      }
      // The margin to the best sum away from the winner, in mean -log-likelihood per path.
      if (static_cast<float>(second[x] - best[x]) * plan.unit / options.sgm_paths <
          options.sgm_min_margin) {
        ++pruned->ambiguous;
        continue;
      }
      // The Gaussian term's window sums at d - 1, d, d + 1 (as ml does): no pixel-locking. Where
      // its parabola peaks beyond half a pixel, the aggregation moved the winner off the window's
      // own optimum by one: fit again around that neighbour.
      int shift = 0;
      SubpixelFit fit = FitAround(d, ssd);
      if (!fit.ok && std::abs(fit.offset) > 0.5f && fit.offset == fit.offset) {
        shift = fit.offset > 0 ? 1 : -1;
        // Within the searched range and the image: below min_disparity means "invalid" downstream.
        if (k + shift >= 1 && k + shift <= D - 1 && x - (d + shift) - 1 >= 0 &&
            x - (d + shift) + 1 <= W - 1) {
          fit = FitAround(d + shift, ssd);
        }
      }
      if (!fit.ok && options.sgm_aggregated_subpixel && !at_end) {
        // Where the window's own term is flat or peaks elsewhere (little texture), the sub-pixel
        // offset comes from the aggregated sums' parabola, as SGBM's does, and sigma_d is the
        // largest kept (max_sigma_px): the window says nothing finer.
        const int curvature = below[x] + above[x] - 2 * best[x];
        shift = 0;
        fit.ok = true;
        fit.offset =
            curvature > 0 ? 0.5f * static_cast<float>(below[x] - above[x]) / curvature : 0.0f;
        fit.sigma = static_cast<float>(options.max_sigma_px);
      }
      if (!fit.ok) continue;
      if (fit.sigma > options.max_sigma_px) {
        ++pruned->sigma;
        continue;
      }
      // The window's correlation at the match, 1 - SSD / (scatter of L + scatter of R): near 1 for
      // the true match, near 0 for terrain whose disparity lies outside the searched range
      // (which the aggregation still gives a consistent, wrong disparity). Flat windows pass.
      if (options.sgm_min_correlation > -1) {
        const float samples = static_cast<float>(window * window);
        const float scatter =
            left_moments.Scatter(x, y, samples) + right_moments.Scatter(x - d - shift, y, samples);
        const float ssd_min = static_cast<float>(std::min({ssd[0], ssd[1], ssd[2]}));
        if (scatter > samples && 1.0f - ssd_min / scatter < options.sgm_min_correlation) {
          ++pruned->likelihood;
          continue;
        }
      }
      out_d[x] = static_cast<float>(d + shift) + fit.offset;
      out_sigma[x] = fit.sigma;
    }
  }
}

// The unguided search's bands of rows: two, as this package's two-thread machines split it when
// the split followed the threads (the figures in docs/ are theirs).
constexpr int kUnguidedBands = 2;

// A band of rows [row0, row1) and the disparities it searches; its paths start at `warm0`.
struct SearchBand {
  int warm0 = 0, row0 = 0, row1 = 0;
  int min_disparity = 0, disparities = 0;
  bool guided = false;
  bool skipped = false;  // the guide found (almost) nothing in its rows: left NaN
};

// Without a guide: kUnguidedBands bands over the whole range, a split that does not follow the
// thread count, so that a pair's disparities are the same on any machine (each band's paths start
// at its first row). With one (`guide`, the disparity at
// 1/2^level resolution, NaN undefined): bands of sgm_guide_band_rows, each over the span of the
// guide's estimates in its rows (and the fit window's), widened by the margin, within the range.
// The span is the band's across all columns, so terrain a band shares with nearer or farther
// terrain keeps the whole span of both.
std::vector<SearchBand> PlanSearchBands(int rows, const cv::Mat& guide,
                                        const DenseMatchOptions& options) {
  const int first = options.min_disparity,
            last = options.min_disparity + options.num_disparities - 1;
  std::vector<SearchBand> bands;
  if (guide.empty()) {
    const int count = std::max(1, std::min(kUnguidedBands, rows / 64));
    for (int b = 0; b < count; ++b) {
      SearchBand band;
      band.row0 = band.warm0 = rows * b / count;
      band.row1 = rows * (b + 1) / count;
      band.min_disparity = first;
      band.disparities = options.num_disparities;
      bands.push_back(band);
    }
    return bands;
  }
  const double scale = 1 << options.sgm_guide_level;
  const int reach = options.sgm_subpixel_radius_px + options.sgm_window_radius_px;
  std::vector<float> values;
  for (int row0 = 0; row0 < rows; row0 += options.sgm_guide_band_rows) {
    SearchBand band;
    band.row0 = row0;
    band.row1 = std::min(rows, row0 + options.sgm_guide_band_rows);
    band.warm0 = std::max(0, row0 - options.sgm_guide_warmup_rows);
    band.min_disparity = first;
    band.disparities = options.num_disparities;
    // The guide's rows that hold this band's rows, and the windows' reach beyond them.
    const int g0 = std::max(0, static_cast<int>(std::floor((band.warm0 - reach) / scale)));
    const int g1 =
        std::min(guide.rows, static_cast<int>(std::ceil((band.row1 + reach) / scale)) + 1);
    values.clear();
    for (int y = g0; y < g1; ++y) {
      const float* d = guide.ptr<float>(y);
      for (int x = 0; x < guide.cols; ++x) {
        if (d[x] == d[x]) values.push_back(d[x]);
      }
    }
    const size_t estimates = values.size();
    const double coverage = g1 > g0 ? estimates / (static_cast<double>(g1 - g0) * guide.cols) : 0;
    band.skipped = coverage < options.sgm_guide_skip_coverage;
    if (estimates > 0 && coverage >= options.sgm_guide_min_coverage) {
      // The span without the guide's own stray estimates (its tails' outlier fraction).
      const size_t tail = static_cast<size_t>(0.5 * options.sgm_guide_outlier_fraction * estimates);
      std::nth_element(values.begin(), values.begin() + tail, values.end());
      const float low = values[tail];
      std::nth_element(values.begin(), values.end() - 1 - tail, values.end());
      const float high = values[estimates - 1 - tail];
      const int lo =
          std::max(first, static_cast<int>(std::floor(low * scale)) - options.sgm_guide_margin_px);
      const int hi =
          std::min(last, static_cast<int>(std::ceil(high * scale)) + options.sgm_guide_margin_px);
      if (hi - lo + 1 < options.num_disparities && hi - lo >= 2) {
        band.min_disparity = lo;
        band.disparities = hi - lo + 1;
        band.guided = true;
      }
    }
    bands.push_back(band);
  }
  return bands;
}

// `cost_left`, `cost_right` feed the aggregated cost; `left`, `right` the sub-pixel fit, sigma_d
// and the correlation test. `guide` (may be empty): a disparity at 1/2^sgm_guide_level
// resolution that narrows each band's search (PlanSearchBands).
DisparityResult SemiGlobalMaximumLikelihood(const cv::Mat& left, const cv::Mat& right,
                                            const cv::Mat& cost_left, const cv::Mat& cost_right,
                                            const cv::Mat& edge, const cv::Mat& guide,
                                            const DenseMatchOptions& options) {
  DisparityResult result;
  std::string problem;
  const SemiGlobalKernel kernel = ChooseKernel(options.sgm_kernel, &result.kernel, &problem);
  if (kernel == nullptr) {
    result.error = problem;
    return result;
  }
  const SemiGlobalPlan plan = PlanSemiGlobal(cost_left, cost_right, edge, options);
  cv::Mat right_padded;
  cv::copyMakeBorder(right, right_padded, 1, 1, 1, 1, cv::BORDER_REPLICATE);
  // The Gaussian term alone: -a^2 / (2 sigma_I^2), sigma_I = match_sigma / alpha (MlTables).
  const double sigma_intensity = options.match_sigma_px / options.alpha_px_per_dn;
  const float quadratic_factor = static_cast<float>(-1.0 / (2 * sigma_intensity * sigma_intensity));
  result.disparity.create(left.size(), CV_32F);
  result.sigma.create(left.size(), CV_32F);
  const bool correlation_test = options.sgm_min_correlation > -1;
  const WindowMoments left_moments(left, options.sgm_subpixel_radius_px, correlation_test),
      right_moments(right, options.sgm_subpixel_radius_px, correlation_test);
  const std::vector<SearchBand> bands = PlanSearchBands(left.rows, guide, options);
  const int band_count = static_cast<int>(bands.size());
  std::vector<PruneCounts> pruned(band_count);
  ForEachBand(
      band_count,
      [&](const cv::Range& range) {
        for (int b = range.start; b < range.end; ++b) {
          const SearchBand& band = bands[b];
          if (band.skipped) {
            result.disparity.rowRange(band.row0, band.row1).setTo(kNaN);
            result.sigma.rowRange(band.row0, band.row1).setTo(kNaN);
            continue;
          }
          SemiGlobalPlan band_plan = plan;
          sgm::BandInput& in = band_plan.input;
          in.row0 = band.warm0;
          in.row1 = band.row1;
          sgm::SetDisparities(band.min_disparity, band.disparities, &in);
          thread_local sgm::BandStorage buffers;
          buffers.Prepare(in);
          kernel(in, buffers.view, buffers.Output(0));
          // The warm-up rows only settle the vertical paths: the output starts at row0.
          const sgm::BandOutput out =
              buffers.Output(static_cast<size_t>(band.row0 - band.warm0) * left.cols);
          FinishSemiGlobalBand(left, right_padded, band.row0, band.row1, band_plan, out, options,
                               quadratic_factor, left_moments, right_moments, &result.disparity,
                               &result.sigma, &pruned[b]);
        }
      });
  // The cells aggregated (warm-up rows included) against one pass over the whole range.
  double searched = 0, whole = 0;
  for (int x = 0; x < left.cols; ++x) whole += sgm::ActiveDisparities(plan.input, x);
  whole *= left.rows;
  for (const SearchBand& band : bands) {
    result.skipped_bands += band.skipped;
    if (band.skipped) continue;
    sgm::BandInput in = plan.input;
    sgm::SetDisparities(band.min_disparity, band.disparities, &in);
    for (int x = 0; x < left.cols; ++x)
      searched += static_cast<double>(band.row1 - band.warm0) * sgm::ActiveDisparities(in, x);
    result.guided_bands += band.guided;
  }
  result.searched_fraction = whole > 0 ? searched / whole : 1.0;
  for (const PruneCounts& count : pruned) {
    result.pruned_left_right += count.left_right;
    result.pruned_ambiguous += count.ambiguous;
    result.pruned_sigma += count.sigma;
    result.pruned_likelihood += count.likelihood;
  }
  return result;
}

// The four taps of Keys' cubic convolution (A = -0.5) at x0 - 1 .. x0 + 2 for a position x0 + t:
// it reproduces a quadratic exactly. OpenCV's INTER_CUBIC (A = -0.75) overshoots between pixels,
// and the sub-pixel steps on it were pulled towards whole pixels by up to 0.03 px on the
// simulator's renders (range_benchmark's "by the true disparity's phase").
inline void CubicWeights(float t, float weights[4]) {
  constexpr float A = -0.5f;
  const float u = 1 - t;
  weights[0] = ((A * (t + 1) - 5 * A) * (t + 1) + 8 * A) * (t + 1) - 4 * A;
  weights[1] = ((A + 2) * t - (A + 3)) * t * t + 1;
  weights[2] = ((A + 2) * u - (A + 3)) * u * u + 1;
  weights[3] = 1 - weights[0] - weights[1] - weights[2];
}

// The four taps at x0 - 1 .. x0 + 2; outside the row counts as 0.
inline float SampleRow(const float* row, int cols, const float weights[4], int x0) {
  if (x0 >= 1 && x0 + 2 < cols) {
    return weights[0] * row[x0 - 1] + weights[1] * row[x0] + weights[2] * row[x0 + 1] +
           weights[3] * row[x0 + 2];
  }
  float value = 0;
  for (int k = 0; k < 4; ++k) {
    const int xi = x0 - 1 + k;
    if (xi >= 0 && xi < cols) value += weights[k] * row[xi];
  }
  return value;
}

// The right image resampled at x - d (where d is finite) and its x gradient there, for the
// window sums of WindowFitSigma. Along the row alone (y is whole), with CubicWeights at the exact
// position (cv::remap rounds positions to 1/32 px), at a quarter of a 4 x 4 remap's taps and with
// the image's and its gradient's weights computed once; outside the row counts as 0.
struct WarpedRight {
  cv::Mat error, gradient;  // e = L - R(x - d), g = dR/dx at x - d; CV_32F
};
WarpedRight WarpRight(const cv::Mat& left_f, const cv::Mat& right_f, const cv::Mat& right_gradient,
                      const cv::Mat& disparity) {
  WarpedRight out;
  out.error.create(left_f.size(), CV_32F);
  out.gradient.create(left_f.size(), CV_32F);
  const int cols = left_f.cols;
  for (int y = 0; y < left_f.rows; ++y) {
    const float* d = disparity.ptr<float>(y);
    const float* left = left_f.ptr<float>(y);
    const float* right = right_f.ptr<float>(y);
    const float* gradient = right_gradient.ptr<float>(y);
    float* error = out.error.ptr<float>(y);
    float* warped_gradient = out.gradient.ptr<float>(y);
    for (int x = 0; x < cols; ++x) {
      float value = 0, slope = 0;
      const float at = x - d[x];
      if (std::isfinite(at) && at > -2 && at < cols + 1) {
        const int x0 = static_cast<int>(std::floor(at));
        float weights[4];
        CubicWeights(at - x0, weights);
        value = SampleRow(right, cols, weights, x0);
        slope = SampleRow(gradient, cols, weights, x0);
      }
      error[x] = left[x] - value;
      warped_gradient[x] = slope;
    }
  }
  return out;
}

// Both views resampled for RefineSubpixel, at mirrored sub-pixel phases: each pixel x with
// disparity d = n + f (n whole) compares L(x + s) with R(x + s - d) for s = 1/4 + f/2, whose phases
// are 1/4 + f/2 and 1/4 - f/2. An interpolator's position error is odd about whole and half
// pixels, about c sin(2 pi phase) for any kernel and texture, and is the same at these two
// phases, so it cancels: resampling the right view alone leaves -c sin(2 pi f) in the disparity,
// a pull towards whole pixels whose size depends on the texture's spectrum (INTER_CUBIC: -0.018
// px at f = 1/4 on a synthetic texture, -0.03 px on the simulator's renders; Keys' cubic
// +0.029 px and -0.01 px). `offset` is s, where the comparison lies.
struct MirroredWarp {
  cv::Mat error, gradient, offset;  // e = L(x + s) - R(x + s - d), g = dR/dx there; CV_32F
};
#if CV_SIMD128
// CubicWeights of four positions at once: the same float operations in the same order.
inline void CubicWeights4(const cv::v_float32x4& t, cv::v_float32x4 weights[4]) {
  constexpr float A = -0.5f;
  const cv::v_float32x4 one = cv::v_setall_f32(1.0f), t1 = t + one, u = one - t;
  weights[0] = ((cv::v_setall_f32(A) * t1 - cv::v_setall_f32(5 * A)) * t1 + cv::v_setall_f32(8 * A)) * t1 -
               cv::v_setall_f32(4 * A);
  weights[1] = (cv::v_setall_f32(A + 2) * t - cv::v_setall_f32(A + 3)) * t * t + one;
  weights[2] = (cv::v_setall_f32(A + 2) * u - cv::v_setall_f32(A + 3)) * u * u + one;
  weights[3] = one - weights[0] - weights[1] - weights[2];
}

// SampleRow of four lanes whose taps start at row + starts[i] - 1, all inside the row.
inline cv::v_float32x4 SampleRow4(const float* row, const int starts[4], const cv::v_float32x4 weights[4]) {
  cv::v_float32x4 tap0, tap1, tap2, tap3;
  cv::v_transpose4x4(cv::v_load(row + starts[0] - 1), cv::v_load(row + starts[1] - 1), cv::v_load(row + starts[2] - 1),
                     cv::v_load(row + starts[3] - 1), tap0, tap1, tap2, tap3);
  return weights[0] * tap0 + weights[1] * tap1 + weights[2] * tap2 + weights[3] * tap3;
}
#endif

// Rows [rows.start, rows.end) into `out`, whose buffers have the images' size.
// `one_at_a_time`: no SIMD (the reference that the SIMD path must equal bit for bit).
void WarpAtMirroredPhases(const cv::Mat& left_f, const cv::Mat& right_f, const cv::Mat& right_gradient,
                          const cv::Mat& disparity, const cv::Range& rows, bool one_at_a_time, MirroredWarp* out) {
  const int cols = left_f.cols;
  for (int y = rows.start; y < rows.end; ++y) {
    const float* d = disparity.ptr<float>(y);
    const float* left = left_f.ptr<float>(y);
    const float* right = right_f.ptr<float>(y);
    const float* gradient = right_gradient.ptr<float>(y);
    float* error = out->error.ptr<float>(y);
    float* warped_gradient = out->gradient.ptr<float>(y);
    float* offset = out->offset.ptr<float>(y);
    auto warp = [&](int x) {
      error[x] = warped_gradient[x] = offset[x] = 0.0f;
      if (!std::isfinite(d[x])) return;
      int whole = static_cast<int>(d[x]);
      whole -= whole > d[x];  // the floor, for negative disparities too
      const float f = d[x] - whole;
      // The left view at x + s (phase s, in [1/4, 3/4)); the right one at x + s - d, which is
      // base + phase with the phase 1/4 - f/2 brought into [0, 1).
      const float s = 0.25f + 0.5f * f;
      float phase = 0.25f - 0.5f * f;
      int base = x - whole;
      if (phase < 0) {
        phase += 1;
        --base;
      }
      if (!(base + phase > -2 && base + phase < cols + 1)) return;
      float left_weights[4], right_weights[4];
      CubicWeights(s, left_weights);
      CubicWeights(phase, right_weights);
      error[x] = SampleRow(left, cols, left_weights, x) - SampleRow(right, cols, right_weights, base);
      warped_gradient[x] = SampleRow(gradient, cols, right_weights, base);
      offset[x] = s;
    };
    int x = 0;
#if CV_SIMD128
    // Four pixels at once where every defined one's taps lie inside the row: the scalar code's
    // float operations lane by lane, so the results are bit-identical. Else the four go one by
    // one.
    const cv::v_float32x4 quarter = cv::v_setall_f32(0.25f), half = cv::v_setall_f32(0.5f),
                          one = cv::v_setall_f32(1.0f), zero = cv::v_setzero_f32(),
                          largest = cv::v_setall_f32(std::numeric_limits<float>::max());
    const cv::v_int32x4 lanes(0, 1, 2, 3), lowest_base = cv::v_setall_s32(1), highest_base = cv::v_setall_s32(cols - 3);
    if (!one_at_a_time && cols >= 6) {  // lanes x .. x + 3, their left taps x - 1 .. x + 5
      warp(0);
      for (x = 1; x + 6 <= cols; x += 4) {
        const cv::v_float32x4 dv = cv::v_load(d + x);
        const cv::v_float32x4 defined = cv::v_abs(dv) <= largest;
        cv::v_int32x4 whole = cv::v_trunc(dv);
        whole += cv::v_reinterpret_as_s32(cv::v_cvt_f32(whole) > dv);  // the floor: -1 where truncation rose
        const cv::v_float32x4 f = dv - cv::v_cvt_f32(whole);
        const cv::v_float32x4 s = quarter + half * f;
        cv::v_float32x4 phase = quarter - half * f;
        const cv::v_float32x4 wraps = phase < zero;
        phase = cv::v_select(wraps, phase + one, phase);
        const cv::v_int32x4 base = cv::v_setall_s32(x) + lanes - whole + cv::v_reinterpret_as_s32(wraps);
        // Undefined lanes give 0, as one by one; their taps are read at a harmless base.
        const cv::v_int32x4 defined_lanes = cv::v_reinterpret_as_s32(defined);
        const cv::v_int32x4 inside = (base >= lowest_base) & (base <= highest_base);
        if (!cv::v_check_all(inside | ~defined_lanes)) {
          for (int k = 0; k < 4; ++k) warp(x + k);
          continue;
        }
        int starts[4];
        cv::v_store(starts, cv::v_select(defined_lanes, base, lowest_base));
        cv::v_float32x4 left_weights[4], right_weights[4];
        CubicWeights4(s, left_weights);
        CubicWeights4(phase, right_weights);
        const cv::v_float32x4 left_sample = left_weights[0] * cv::v_load(left + x - 1) +
                                            left_weights[1] * cv::v_load(left + x) +
                                            left_weights[2] * cv::v_load(left + x + 1) +
                                            left_weights[3] * cv::v_load(left + x + 2);
        cv::v_store(error + x, cv::v_select(defined, left_sample - SampleRow4(right, starts, right_weights), zero));
        cv::v_store(warped_gradient + x, cv::v_select(defined, SampleRow4(gradient, starts, right_weights), zero));
        cv::v_store(offset + x, cv::v_select(defined, s, zero));
      }
    }
#endif
    for (; x < cols; ++x) warp(x);
  }
}

// RefineSubpixel's weights of one row: w = g^2 and h = g (g d - e) where d is defined, else 0.
// Branch-free, with restrict pointers, so that the compiler vectorises it (it may not evaluate
// the products only where d is defined). g and e are finite everywhere (0 where d is not), so
// the mask gives exactly the values a branch would; + 0 turns a -0 into the branch's +0.
void StepWeights(int cols, const float* __restrict d, const float* __restrict g, const float* __restrict e,
                 float* __restrict w, float* __restrict h) {
  for (int x = 0; x < cols; ++x) {
    const bool defined = std::abs(d[x]) <= std::numeric_limits<float>::max();  // false for NaN and inf
    const float mask = defined ? 1.0f : 0.0f, dx = defined ? d[x] : 0.0f;
    w[x] = mask * (g[x] * g[x]);
    h[x] = mask * (g[x] * (g[x] * dx - e[x])) + 0.0f;
  }
}

// PlaneWindowStep's column sums of w, w Y, w Y^2, w u, w u Y, w u^2, h, h Y and h u as the window
// moves down a row: the row sums (5 runs of `cols`: w, w u, w u^2, h, h u) of row y_in enter and
// those of row y_out leave; either may be null. Element by element these are the same additions
// in the same order as entering, then leaving, one row at a time, so the results are
// bit-identical; one pass, with restrict pointers, which the compiler vectorises.
void MoveColumnSums(int cols, const double* __restrict in, double y_in, const double* __restrict out, double y_out,
                    double* __restrict a0, double* __restrict a0y, double* __restrict a0yy, double* __restrict a1,
                    double* __restrict a1y, double* __restrict a2, double* __restrict b0, double* __restrict b0y,
                    double* __restrict b1) {
  if (!in || !out) {  // one row alone: the first and last rows of a strip
    const double* r = in ? in : out;
    if (!r) return;
    const double sign = in ? 1.0 : -1.0, Y = in ? y_in : y_out;
    for (int x = 0; x < cols; ++x) {
      const double c0 = sign * r[x], c1 = sign * r[cols + x], c3 = sign * r[3 * cols + x];
      a0[x] += c0;
      a0y[x] += c0 * Y;
      a0yy[x] += c0 * Y * Y;
      a1[x] += c1;
      a1y[x] += c1 * Y;
      a2[x] += sign * r[2 * cols + x];
      b0[x] += c3;
      b0y[x] += c3 * Y;
      b1[x] += sign * r[4 * cols + x];
    }
    return;
  }
  for (int x = 0; x < cols; ++x) {
    const double c0 = in[x], c1 = in[cols + x], c3 = in[3 * cols + x];
    const double e0 = -out[x], e1 = -out[cols + x], e3 = -out[3 * cols + x];
    a0[x] = a0[x] + c0 + e0;
    a0y[x] = a0y[x] + c0 * y_in + e0 * y_out;
    a0yy[x] = a0yy[x] + c0 * y_in * y_in + e0 * y_out * y_out;
    a1[x] = a1[x] + c1 + e1;
    a1y[x] = a1y[x] + c1 * y_in + e1 * y_out;
    a2[x] = a2[x] + in[2 * cols + x] + -out[2 * cols + x];
    b0[x] = b0[x] + c3 + e3;
    b0y[x] = b0y[x] + c3 * y_in + e3 * y_out;
    b1[x] = b1[x] + in[4 * cols + x] + -out[4 * cols + x];
  }
}

// One step of RefineSubpixel: with w = g^2 and h = g (g d - e) of each pixel q (at its own
// disparity d; e and g the error and gradient there) and (u, v) its offset from the window's
// centre (u from where its comparison lies, x + `offset`), the window's normal equations for
// the plane (d0, a, b) take the sums of w, w u, w v, w u^2, w u v, w v^2, h, h u and h v over
// the (2r + 1)^2 window. They come from running sums
// over absolute coordinates, in double: along each row as it enters the window (a ring of
// 2r + 2 rows), then down the columns, so that the step costs O(1) per pixel and allocates no
// image (page faults on fresh buffers cost more than the arithmetic here).
// Only the rows [output.start, output.end) of `band` change; the sums start `radius` rows above
// them, so that strips of rows can take their steps at once.
void PlaneWindowStep(const cv::Mat& w_all, const cv::Mat& h_all, const cv::Mat& offset_all, int radius, double ridge,
                     const cv::Range& output, cv::Mat* band_all) {
  const cv::Range reach(std::max(0, output.start - radius), std::min(w_all.rows, output.end + radius));
  const cv::Mat w = w_all.rowRange(reach), h = h_all.rowRange(reach), offset = offset_all.rowRange(reach);
  cv::Mat band_rows = band_all->rowRange(reach);
  cv::Mat* band = &band_rows;
  const int first_output = output.start - reach.start, end_output = output.end - reach.start;
  const int rows = w.rows, cols = w.cols;
  const int ring = 2 * radius + 2;
  // Per ring row: the row sums of w, w u, w u^2, h and h u over x - r .. x + r.
  std::vector<double> row_sums(static_cast<size_t>(ring) * 5 * cols);
  auto row_at = [&](int y, int k) { return row_sums.data() + (static_cast<size_t>(y % ring) * 5 + k) * cols; };
  auto sum_row = [&](int y) {
    const float* wy = w.ptr<float>(y);
    const float* hy = h.ptr<float>(y);
    const float* oy = offset.ptr<float>(y);
    double* rw = row_at(y, 0);
    double* rwu = row_at(y, 1);
    double* rwuu = row_at(y, 2);
    double* rh = row_at(y, 3);
    double* rhu = row_at(y, 4);
    double s0 = 0, s1 = 0, s2 = 0, t0 = 0, t1 = 0;  // sums of w, w X, w X^2, h, h X
    auto add = [&](int x, double sign) {
      const double X = x + oy[x], a = sign * wy[x], b = sign * hy[x];
      s0 += a;
      s1 += a * X;
      s2 += a * X * X;
      t0 += b;
      t1 += b * X;
    };
    for (int x = 0; x < std::min(radius, cols); ++x) add(x, 1);
    for (int x = 0; x < cols; ++x) {
      if (x + radius < cols) add(x + radius, 1);
      if (x - radius - 1 >= 0) add(x - radius - 1, -1);
      const double X = x;
      rw[x] = s0;
      rwu[x] = s1 - X * s0;
      rwuu[x] = s2 - 2 * X * s1 + X * X * s0;
      rh[x] = t0;
      rhu[x] = t1 - X * t0;
    }
  };
  // Down the columns: sums of the row sums, and of those of w, w u and h times Y (and w's
  // times Y^2), over y - r .. y + r.
  std::vector<double> a0(cols, 0), a0y(cols, 0), a0yy(cols, 0), a1(cols, 0), a1y(cols, 0), a2(cols, 0), b0(cols, 0),
      b0y(cols, 0), b1(cols, 0);
  auto move = [&](const double* in, int y_in, const double* out, int y_out) {
    MoveColumnSums(cols, in, y_in, out, y_out, a0.data(), a0y.data(), a0yy.data(), a1.data(), a1y.data(), a2.data(),
                   b0.data(), b0y.data(), b1.data());
  };
  for (int y = 0; y < std::min(radius, rows); ++y) {
    sum_row(y);
    move(row_at(y, 0), y, nullptr, 0);
  }
  for (int y = 0; y < rows; ++y) {
    const bool enters = y + radius < rows, leaves = y - radius - 1 >= 0;
    if (enters) sum_row(y + radius);
    move(enters ? row_at(y + radius, 0) : nullptr, y + radius, leaves ? row_at(y - radius - 1, 0) : nullptr,
         y - radius - 1);
    if (y < first_output || y >= end_output) continue;
    const double Y = y;
    float* d = band->ptr<float>(y);
    for (int x = 0; x < cols; ++x) {
      const double s = a0[x];
      if (!std::isfinite(d[x]) || !(s > 1e-3)) continue;
      const double lambda = ridge * s;
      const double a01 = a1[x], a02 = a0y[x] - Y * a0[x];
      const double a11 = a2[x] + lambda, a12 = a1y[x] - Y * a1[x];
      const double a22 = a0yy[x] - 2 * Y * a0y[x] + Y * Y * a0[x] + lambda;
      const double r0 = b0[x], r1 = b1[x], r2 = b0y[x] - Y * b0[x];
      const double minor = a11 * a22 - a12 * a12;
      const double det = s * minor - a01 * (a01 * a22 - a12 * a02) + a02 * (a01 * a12 - a11 * a02);
      if (!(std::abs(det) > 0)) continue;
      const double centre = (r0 * minor - a01 * (r1 * a22 - a12 * r2) + a02 * (r1 * a12 - a11 * r2)) / det;
      if (!std::isfinite(centre)) continue;
      d[x] += std::max(-0.5f, std::min(0.5f, static_cast<float>(centre) - d[x]));
    }
  }
}

// Gauss-Newton refinement of the sub-pixel disparity on a window that may be slanted: the
// window's disparity is a plane d0 + a u + b v (u, v the offset from its centre), and each
// pixel's error is linearised about its own current disparity, e(q) + g(q) (d0 + a u + b v -
// d(q)), with e = L(x + s) - R(x + s - d) at mirrored phases (WarpAtMirroredPhases) and g the
// right image's x gradient there. The least squares gives
// the centre's d0; a small ridge holds a and b where the texture runs one way. The parabola
// through whole-pixel scores is biased towards whole pixels wherever the texture is not linear
// between pixels, and a window on slanted ground (or a wall) spans a range of disparities that
// one constant disparity does not fit; the plane fits both. (A constant-disparity step that sums
// each pixel's own error over the window instead drifts with every step towards a per-pixel fit
// of the noise: on far terrain three such steps doubled the matching error.) `max_shift_px` > 0
// bounds how far the steps may take a disparity from the parabola's: at occlusion edges the
// window's plane blends two surfaces.
constexpr int kSubpixelStrips = 4;
// `one_at_a_time`: the warp without SIMD (sgm_kernel scalar, the reference).
void RefineSubpixel(const cv::Mat& left, const cv::Mat& right, int radius, int iterations, double max_shift_px,
                    bool one_at_a_time, cv::Mat* disparity) {
  // Only the rows that hold a disparity, and the window's reach around them: an undefined
  // disparity adds nothing to the sums (its gradient is 0), so outside the band counts as 0.
  int first = disparity->rows, last = -1;
  for (int y = 0; y < disparity->rows; ++y) {
    const float* d = disparity->ptr<float>(y);
    if (std::any_of(d, d + disparity->cols, [](float v) { return std::isfinite(v); })) {
      first = std::min(first, y);
      last = y;
    }
  }
  if (last < 0) return;
  const cv::Range rows(std::max(0, first - radius), std::min(disparity->rows, last + radius + 1));
  cv::Mat band = (*disparity)(rows, cv::Range::all());
  cv::Mat left_f, right_f, right_whole, gradient_whole;
  left(rows, cv::Range::all()).convertTo(left_f, CV_32F);
  right.convertTo(right_whole, CV_32F);
  cv::Sobel(right_whole, gradient_whole, CV_32F, 1, 0, 3, 1.0 / 8.0);  // it smooths across rows too
  right_f = right_whole(rows, cv::Range::all());
  const cv::Mat gradient = gradient_whole(rows, cv::Range::all());
  // The slopes' ridge, relative to the window's weight and its spread r^2.
  const double ridge = 1e-3 * radius * radius;
  cv::Mat w(band.size(), CV_32F), h(band.size(), CV_32F);
  const cv::Mat start = max_shift_px > 0 ? band.clone() : cv::Mat();
  const float reach = static_cast<float>(max_shift_px);
  MirroredWarp warped;
  warped.error.create(band.size(), CV_32F);
  warped.gradient.create(band.size(), CV_32F);
  warped.offset.create(band.size(), CV_32F);
  // Strips of rows on OpenCV's threads: a fixed split (not the thread count's), so that the
  // sums, and the result, are the same however many threads run them.
  const int strip_rows = std::max(64, (band.rows + kSubpixelStrips - 1) / kSubpixelStrips);
  const int strips = (band.rows + strip_rows - 1) / strip_rows;
  auto strip = [&](int i) { return cv::Range(i * strip_rows, std::min(band.rows, (i + 1) * strip_rows)); };
  for (int iteration = 0; iteration < iterations; ++iteration) {
    ForEachBand(strips, [&](const cv::Range& range) {
      for (int i = range.start; i < range.end; ++i) {
        const cv::Range rows_i = strip(i);
        WarpAtMirroredPhases(left_f, right_f, gradient, band, rows_i, one_at_a_time, &warped);
        for (int y = rows_i.start; y < rows_i.end; ++y) {
          StepWeights(band.cols, band.ptr<float>(y), warped.gradient.ptr<float>(y), warped.error.ptr<float>(y),
                      w.ptr<float>(y), h.ptr<float>(y));
        }
      }
    });
    ForEachBand(strips, [&](const cv::Range& range) {
      for (int i = range.start; i < range.end; ++i) {
        const cv::Range rows_i = strip(i);
        PlaneWindowStep(w, h, warped.offset, radius, ridge, rows_i, &band);
        if (start.empty()) continue;
        for (int y = rows_i.start; y < rows_i.end; ++y) {
          float* d = band.ptr<float>(y);
          const float* d0 = start.ptr<float>(y);
          for (int x = 0; x < band.cols; ++x) {
            if (std::isfinite(d[x])) d[x] = std::max(d0[x] - reach, std::min(d0[x] + reach, d[x]));
          }
        }
      }
    });
  }
}

// CentreCorrelation into `correlation` and `mean_squared_error` (created, or reused where they
// already have the size and type: the rover's pairs all do). One streamed pass: per row, each
// estimated pixel's 1, e^2, L, L^2, R and R^2 (R = L - e, the right view resampled with
// WarpRight's cubic, the images about 0) enter a ring of 2r + 1 rows; the centre row's window
// sums add the ring's rows, then 2r + 1 neighbours along the row (float sums of at most 31^2
// terms: exact enough, and the loops vectorise). No image-sized buffer besides the outputs
// (fresh pages cost more than this arithmetic on these machines).
void CentreCorrelationInto(const cv::Mat& left, const cv::Mat& right, const cv::Mat& disparity, int radius,
                           cv::Mat* correlation_out, cv::Mat* mean_squared_error) {
  CV_Assert(left.type() == CV_8UC1 && right.type() == CV_8UC1 && disparity.type() == CV_32FC1 &&
            left.size() == right.size() && left.size() == disparity.size() && radius >= 0);
  const int rows = left.rows, cols = left.cols, ring = 2 * radius + 1;
  constexpr int kTerms = 6;
  cv::Mat& correlation = *correlation_out;
  correlation.create(left.size(), CV_32F);
  if (mean_squared_error) mean_squared_error->create(left.size(), CV_32F);
  // Rows padded by the radius on either side, so that the sums along a row need no bounds.
  const int stride = cols + 2 * radius;
  thread_local std::vector<float> ring_rows, column_sums, window;
  ring_rows.assign(static_cast<size_t>(ring) * kTerms * stride, 0.0f);
  column_sums.assign(static_cast<size_t>(kTerms) * stride, 0.0f);
  window.resize(static_cast<size_t>(kTerms) * cols);
  auto ring_row = [&](int y) { return ring_rows.data() + static_cast<size_t>(y % ring) * kTerms * stride + radius; };
  auto enter = [&](int y) {
    float* terms = ring_row(y);
    for (int k = 0; k < kTerms; ++k) std::fill(terms + k * stride, terms + k * stride + cols, 0.0f);
    const float* d = disparity.ptr<float>(y);
    const uint8_t* l = left.ptr<uint8_t>(y);
    const uint8_t* r = right.ptr<uint8_t>(y);
    for (int x = 0; x < cols; ++x) {
      const float at = x - d[x];
      if (!(at > -2 && at < cols + 1)) continue;  // NaN too
      const int x0 = static_cast<int>(std::floor(at));
      float weights[4];
      CubicWeights(at - x0, weights);
      float value = 0;
      if (x0 >= 1 && x0 + 2 < cols) {
        for (int k = 0; k < 4; ++k) value += weights[k] * static_cast<float>(r[x0 - 1 + k]);
        value -= 128.0f;  // the weights sum to 1
      } else {
        for (int k = 0; k < 4; ++k) {
          const int xi = x0 - 1 + k;
          if (xi >= 0 && xi < cols) value += weights[k] * (static_cast<float>(r[xi]) - 128.0f);
        }
      }
      const float lv = static_cast<float>(l[x]) - 128.0f, e = lv - value;
      terms[x] = 1.0f;
      terms[stride + x] = e * e;
      terms[2 * stride + x] = lv;
      terms[3 * stride + x] = lv * lv;
      terms[4 * stride + x] = value;
      terms[5 * stride + x] = value * value;
    }
  };
  for (int y = 0; y < std::min(radius, rows); ++y) enter(y);
  for (int y = 0; y < rows; ++y) {
    if (y + radius < rows) enter(y + radius);
    // Column sums over rows y - r .. y + r (those inside the image), then along the row.
    std::fill(column_sums.begin(), column_sums.end(), 0.0f);
    for (int i = std::max(0, y - radius); i <= std::min(rows - 1, y + radius); ++i) {
      const float* terms = ring_row(i) - radius;
      float* sums = column_sums.data();
      for (int k = 0; k < kTerms * stride; ++k) sums[k] += terms[k];
    }
    for (int k = 0; k < kTerms; ++k) {
      const float* sums = column_sums.data() + static_cast<size_t>(k) * stride + radius;
      float* out = window.data() + static_cast<size_t>(k) * cols;
      for (int x = 0; x < cols; ++x) out[x] = sums[x];
      for (int j = 1; j <= radius; ++j)
        for (int x = 0; x < cols; ++x) out[x] += sums[x - j] + sums[x + j];
    }
    const float* d = disparity.ptr<float>(y);
    float* c = correlation.ptr<float>(y);
    float* m = mean_squared_error ? mean_squared_error->ptr<float>(y) : nullptr;
    const float* n = window.data();
    const float* e2 = n + cols;
    const float* l1 = n + 2 * cols;
    const float* l2 = n + 3 * cols;
    const float* r1 = n + 4 * cols;
    const float* r2 = n + 5 * cols;
    for (int x = 0; x < cols; ++x) {
      if (!std::isfinite(d[x]) || !(n[x] > 0.5f)) {
        c[x] = kNaN;
        if (m) m[x] = kNaN;
        continue;
      }
      const float scatter = (l2[x] - l1[x] * l1[x] / n[x]) + (r2[x] - r1[x] * r1[x] / n[x]);
      c[x] = scatter > n[x] ? 1.0f - e2[x] / scatter : 1.0f;
      if (m) m[x] = e2[x] / n[x];
    }
  }
}

}  // namespace

// A lone island of disparities, far from any other estimate, is most often ground nearer than
// the searched reach matched to a wrong shift (crater's ground under the mast: 100-200 px islands
// at a third of the true disparity, with nothing within 200 px). Counted per block of `block`
// px; a block whose 3 x 3 blocks (within the image) hold less than `min_fraction` estimated
// pixels loses its disparities. Returns how many.
int DropIsolatedRegions(int block, double min_fraction, cv::Mat* disparity) {
  CV_Assert(disparity != nullptr && disparity->type() == CV_32FC1 && block >= 1);
  if (!(min_fraction > 0)) return 0;
  const int rows = disparity->rows, cols = disparity->cols;
  const int block_rows = (rows + block - 1) / block, block_cols = (cols + block - 1) / block;
  std::vector<int> count(static_cast<size_t>(block_rows) * block_cols, 0);
  for (int y = 0; y < rows; ++y) {
    const float* d = disparity->ptr<float>(y);
    int* row_counts = &count[static_cast<size_t>(y / block) * block_cols];
    for (int x = 0; x < cols; ++x) row_counts[x / block] += d[x] == d[x];
  }
  std::vector<char> isolated(count.size(), 0);
  for (int by = 0; by < block_rows; ++by) {
    for (int bx = 0; bx < block_cols; ++bx) {
      if (count[static_cast<size_t>(by) * block_cols + bx] == 0) continue;
      long estimated = 0, area = 0;
      for (int ny = std::max(0, by - 1); ny <= std::min(block_rows - 1, by + 1); ++ny) {
        for (int nx = std::max(0, bx - 1); nx <= std::min(block_cols - 1, bx + 1); ++nx) {
          estimated += count[static_cast<size_t>(ny) * block_cols + nx];
          area += static_cast<long>(std::min(block, rows - ny * block)) * std::min(block, cols - nx * block);
        }
      }
      isolated[static_cast<size_t>(by) * block_cols + bx] = estimated < min_fraction * area;
    }
  }
  int dropped = 0;
  for (int y = 0; y < rows; ++y) {
    float* d = disparity->ptr<float>(y);
    const char* row_isolated = &isolated[static_cast<size_t>(y / block) * block_cols];
    for (int x = 0; x < cols; ++x) {
      if (row_isolated[x / block] && d[x] == d[x]) {
        d[x] = kNaN;
        ++dropped;
      }
    }
  }
  return dropped;
}

// Every semi-global path comes from above, so where a farther surface stands over a nearer one
// (a ridge over the foreground's top edge) the farther disparity runs on over the nearer
// surface's top rows, and the left-right check cannot see it: the views agree along the row.
// The foot of a tall run of estimates down a column, with a nearer estimate or none below it, is
// such an edge; its lowest rows are dropped. Columns are independent and a foot's rows lie above
// everything the scan looks at next, so the drops are written in place.
namespace {

// Trims `rows` estimates off one end of each run down (`downward`) or up a column, where the run
// is occlusion_edge_min_run_rows long or more and the column beyond its end holds, within
// occlusion_edge_search_rows, no estimate or one across a jump: nearer going down (a farther
// surface's disparity carried over the top of a nearer one by the paths from above), farther
// going up (a nearer surface's carried over the background above its crest by the windows).
int TrimRunsAtJumps(const DenseMatchOptions& options, int rows, double ratio, bool downward, cv::Mat* disparity) {
  if (rows <= 0) return 0;
  const int height = disparity->rows, width = disparity->cols;
  const size_t step = disparity->step1();
  float* const base = disparity->ptr<float>(0);
  // Whether `next`, beyond the run's `end`, lies across a jump in the walking direction.
  auto jump = [&](float next, float end) {
    const float nearer = downward ? next : end, farther = downward ? end : next;
    return nearer > ratio * farther && nearer - farther > options.occlusion_edge_min_jump_px;
  };
  int dropped = 0;
  for (int x = 0; x < width; ++x) {
    float* column = base + x;
    // i counts rows in the walking direction.
    auto at = [&](int i) -> float& {
      return column[static_cast<size_t>(downward ? i : height - 1 - i) * step];
    };
    int i = 0;
    while (i < height) {
      if (!(at(i) == at(i))) {
        ++i;
        continue;
      }
      const int start = i;
      while (i + 1 < height && at(i + 1) == at(i + 1) && !jump(at(i + 1), at(i))) ++i;
      const int end = i;
      ++i;
      if (end + 1 >= height || end - start + 1 < options.occlusion_edge_min_run_rows) continue;
      bool edge = at(end + 1) == at(end + 1);  // the run ended at a jump
      if (!edge) {
        const int last = std::min(height - 1, end + options.occlusion_edge_search_rows);
        int beyond = end + 1;
        while (beyond <= last && !(at(beyond) == at(beyond))) ++beyond;
        edge = beyond > last || jump(at(beyond), at(end));
      }
      if (!edge) continue;
      for (int k = 0; k < rows && end - k >= start; ++k) {
        at(end - k) = kNaN;
        ++dropped;
      }
    }
  }
  return dropped;
}

}  // namespace

int DropAboveOcclusionEdges(const DenseMatchOptions& options, cv::Mat* disparity) {
  CV_Assert(disparity != nullptr && disparity->type() == CV_32FC1);
  return TrimRunsAtJumps(options, options.occlusion_edge_rows, options.occlusion_edge_ratio, /*downward=*/true, disparity);
}

int DropBelowOcclusionCrests(const DenseMatchOptions& options, cv::Mat* disparity) {
  CV_Assert(disparity != nullptr && disparity->type() == CV_32FC1);
  return TrimRunsAtJumps(options, options.occlusion_crest_rows, options.occlusion_crest_ratio, /*downward=*/false,
                         disparity);
}

cv::Mat CentreCorrelation(const cv::Mat& left, const cv::Mat& right, const cv::Mat& disparity, int radius,
                          cv::Mat* mean_squared_error) {
  cv::Mat correlation;
  CentreCorrelationInto(left, right, disparity, radius, &correlation, mean_squared_error);
  return correlation;
}

namespace {

// Drops the disparities whose neighbourhood correlates less than `min_correlation` where its
// mean e^2 exceeds `min_residual_ratio` times the pair's median (ComputeDisparity then clears
// their sigma); returns how many.
int DropCentreMismatches(const cv::Mat& left, const cv::Mat& right, int radius, double min_correlation,
                         double min_residual_ratio, cv::Mat* disparity) {
  thread_local cv::Mat correlation, residual;  // reused: a pair's fresh pages cost more than the pass
  CentreCorrelationInto(left, right, *disparity, radius, &correlation, &residual);
  // The pair's typical residual (most disparities are right): noise and resampling.
  std::vector<float> values;
  for (int y = 0; y < residual.rows; y += 2) {
    const float* r = residual.ptr<float>(y);
    for (int x = 0; x < residual.cols; x += 2)
      if (std::isfinite(r[x])) values.push_back(r[x]);
  }
  float typical = 0;
  if (!values.empty()) {
    std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
    typical = values[values.size() / 2];
  }
  const float residual_floor = static_cast<float>(min_residual_ratio) * typical;
  int dropped = 0;
  for (int y = 0; y < disparity->rows; ++y) {
    float* d = disparity->ptr<float>(y);
    const float* c = correlation.ptr<float>(y);
    const float* r = residual.ptr<float>(y);
    for (int x = 0; x < disparity->cols; ++x) {
      if (std::isfinite(d[x]) && c[x] < min_correlation && r[x] > residual_floor) {
        d[x] = kNaN;
        ++dropped;
      }
    }
  }
  return dropped;
}

// sigma_d of a disparity map that came without one (OpenCV's matchers), from the window's SSD
// linearised at the given disparity (Gauss-Newton): the window's own optimum lies b = sum g e /
// sum g^2 away, with the residual r = sum e^2 - b sum g e there. sigma_d^2 = calibration^2
// (r / N) / sum g^2 (the quantity FitSubpixel takes from ml's parabola, so sigma_d means one thing
// for every matcher) + b^2: a disparity the window disagrees with is that much less certain.
// At least `min_sigma`; `max_sigma` where the window is flat (its disparity is a guess).
cv::Mat WindowFitSigma(const cv::Mat& left, const cv::Mat& right, const cv::Mat& disparity, int radius,
                       double calibration, double min_sigma, double max_sigma) {
  cv::Mat left_f, right_f, gradient;
  left.convertTo(left_f, CV_32F);
  right.convertTo(right_f, CV_32F);
  cv::Sobel(right_f, gradient, CV_32F, 1, 0, 3, 1.0 / 8.0);
  const WarpedRight warped = WarpRight(left_f, right_f, gradient, disparity);
  const cv::Size window(2 * radius + 1, 2 * radius + 1);
  cv::Mat squares, g2, ge;
  cv::boxFilter(warped.error.mul(warped.error), squares, CV_32F, window, {-1, -1}, false);
  cv::boxFilter(warped.gradient.mul(warped.gradient), g2, CV_32F, window, {-1, -1}, false);
  cv::boxFilter(warped.gradient.mul(warped.error), ge, CV_32F, window, {-1, -1}, false);
  const float samples = static_cast<float>(window.area());
  const float c = static_cast<float>(calibration);
  cv::Mat sigma(disparity.size(), CV_32F, cv::Scalar(kNaN));
  for (int y = 0; y < disparity.rows; ++y) {
    const float* d = disparity.ptr<float>(y);
    const float* e2 = squares.ptr<float>(y);
    const float* gg = g2.ptr<float>(y);
    const float* g_e = ge.ptr<float>(y);
    float* s = sigma.ptr<float>(y);
    for (int x = 0; x < disparity.cols; ++x) {
      if (!(d[x] == d[x])) continue;
      if (!(gg[x] > 1e-3f)) {
        s[x] = static_cast<float>(max_sigma);
        continue;
      }
      const float offset = g_e[x] / gg[x];
      const float residual = std::max(0.0f, e2[x] - offset * g_e[x]);
      const float variance = c * c * residual / (samples * gg[x]) + offset * offset;
      s[x] = std::max(static_cast<float>(min_sigma), std::sqrt(variance));
    }
  }
  return sigma;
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
  return result;
}

// A window that assumes one disparity over a slanted surface (near ground, a crater wall) sees
// disparities spread over +-r |grad d|, which the fit's residual does not reveal: add that spread,
// scaled by `factor` (measured on the simulator), to sigma_d. The gradient is the disparity
// map's own, over +-r (one side where the other is missing).
void AddSlantUncertainty(const cv::Mat& disparity, int radius, double factor, cv::Mat* sigma) {
  if (!(factor > 0)) return;
  const int rows = disparity.rows, cols = disparity.cols;
  // One-sided or central difference over +-radius; 0 where neither side is known.
  auto slope = [&](float minus, float centre, float plus) {
    if (minus == minus && plus == plus) return (plus - minus) / (2.0f * radius);
    if (plus == plus) return (plus - centre) / radius;
    if (minus == minus) return (centre - minus) / radius;
    return 0.0f;
  };
  const float scale = static_cast<float>(factor) * radius;
  for (int y = 0; y < rows; ++y) {
    float* s = sigma->ptr<float>(y);
    const float* row = disparity.ptr<float>(y);
    const float* above = y - radius >= 0 ? disparity.ptr<float>(y - radius) : nullptr;
    const float* below = y + radius < rows ? disparity.ptr<float>(y + radius) : nullptr;
    for (int x = 0; x < cols; ++x) {
      const float d = row[x];
      if (!(d == d)) continue;
      const float gx = slope(x >= radius ? row[x - radius] : kNaN, d,
                             x + radius < cols ? row[x + radius] : kNaN);
      const float gy =
          slope(above != nullptr ? above[x] : kNaN, d, below != nullptr ? below[x] : kNaN);
      const float spread = scale * std::sqrt(gx * gx + gy * gy);
      s[x] = std::sqrt(s[x] * s[x] + spread * spread);
    }
  }
}

// A disparity whose fit window lost most of its neighbours (dropped as mismatches, outside the
// searched range, weak texture) errs more than the window fit says: the fit assumes every pixel
// of the window lies on its surface. Measured on the simulator with the true motion (range_benchmark
// --modes truth), the error's RMS grows about as 1 / f, f the window's fraction of estimated
// pixels; sigma_d is divided by f^power (f floored at 1/16). Running column counts: no image-sized
// buffer (fresh pages cost more than the pass).
void AddSupportUncertainty(const cv::Mat& disparity, int radius, double power, cv::Mat* sigma) {
  if (!(power > 0)) return;
  const int rows = disparity.rows, cols = disparity.cols;
  const int window = (2 * radius + 1) * (2 * radius + 1);
  // f is a count over the window's pixels (outside the image counts as missing): one factor per count.
  std::vector<float> factor(static_cast<size_t>(window) + 1);
  for (int count = 0; count <= window; ++count) {
    factor[count] = static_cast<float>(std::pow(std::max(count / static_cast<double>(window), 1.0 / 16), -power));
  }
  std::vector<int> column(cols, 0);  // estimated pixels of rows y - r .. y + r, per column
  auto add_row = [&](int y, int sign) {
    const float* d = disparity.ptr<float>(y);
    for (int x = 0; x < cols; ++x) column[x] += sign * (d[x] == d[x]);
  };
  for (int y = 0; y <= std::min(radius, rows - 1); ++y) add_row(y, 1);
  for (int y = 0; y < rows; ++y) {
    const float* d = disparity.ptr<float>(y);
    float* s = sigma->ptr<float>(y);
    int count = 0;
    for (int x = 0; x <= std::min(radius, cols - 1); ++x) count += column[x];
    for (int x = 0; x < cols; ++x) {
      if (d[x] == d[x]) s[x] *= factor[count];
      if (x + radius + 1 < cols) count += column[x + radius + 1];
      if (x - radius >= 0) count -= column[x - radius];
    }
    if (y + radius + 1 < rows) add_row(y + radius + 1, 1);
    if (y - radius >= 0) add_row(y - radius, -1);
  }
}

// ml_sgm's guide (sgm_guide_level > 0): the same matcher on both images at 1/2^level, its range,
// windows and prefilter scaled; empty where off, or where the small images hold no range.
cv::Mat GuideDisparity(const cv::Mat& left, const cv::Mat& right,
                       const DenseMatchOptions& options) {
  if (options.sgm_guide_level <= 0) return cv::Mat();
  const int scale = 1 << options.sgm_guide_level;
  cv::Mat small_left = left, small_right = right;
  for (int level = 0; level < options.sgm_guide_level; ++level) {
    cv::pyrDown(small_left, small_left);
    cv::pyrDown(small_right, small_right);
  }
  DenseMatchOptions coarse = options;
  coarse.sgm_guide_level = 0;
  coarse.min_disparity = options.min_disparity / scale;
  coarse.num_disparities =
      std::max(2, (options.min_disparity + options.num_disparities + scale - 1) / scale + 1 -
                      coarse.min_disparity);
  coarse.prefilter_sigma_px = options.prefilter_sigma_px / scale;
  coarse.sgm_subpixel_radius_px = std::max(2, options.sgm_subpixel_radius_px / scale);
  coarse.speckle_window_px = options.speckle_window_px / (scale * scale);
  coarse.sigma_slant_factor = 0;
  coarse.sigma_support_power = 0;
  coarse.min_surrounding_fraction = 0;
  coarse.occlusion_edge_rows = 0;
  coarse.occlusion_crest_rows = 0;
  coarse.min_centre_correlation = -1;  // the guide only sets each band's span
  if (small_left.cols <= coarse.min_disparity + 2) return cv::Mat();
  const DisparityResult coarse_result = ComputeDisparity(small_left, small_right, coarse);
  return coarse_result.error.empty() ? coarse_result.disparity : cv::Mat();
}

}  // namespace

std::vector<DisparityResult> ComputeDisparities(const std::vector<cv::Mat>& lefts,
                                                const std::vector<cv::Mat>& rights,
                                                const std::vector<DenseMatchOptions>& options,
                                                int pairs_at_once) {
  std::vector<DisparityResult> results(lefts.size());
  if (lefts.size() != rights.size() || options.size() != lefts.size()) {
    for (DisparityResult& result : results) {
      result.error = "ComputeDisparities takes as many right images and options as left images";
    }
    return results;
  }
  // A pair that throws (out of memory, an OpenCV assertion) gets the reason as its error, in
  // either mode: a worker thread must not end the process.
  auto match = [&](size_t i) {
    try {
      results[i] = ComputeDisparity(lefts[i], rights[i], options[i]);
    } catch (const std::exception& exception) {
      results[i] = DisparityResult();
      results[i].error = std::string("matching threw: ") + exception.what();
    }
  };
  if (pairs_at_once <= 1) {
    for (size_t i = 0; i < lefts.size(); ++i) match(i);
    return results;
  }
  std::atomic<size_t> next{0};
  auto worker = [&] {
    bands_in_turn = true;
    for (size_t i = next++; i < lefts.size(); i = next++) match(i);
    bands_in_turn = false;
  };
  std::vector<std::thread> threads;
  const size_t count = std::min(lefts.size(), static_cast<size_t>(pairs_at_once));
  for (size_t t = 1; t < count; ++t) threads.emplace_back(worker);
  worker();  // this thread is one of them
  for (std::thread& thread : threads) thread.join();
  return results;
}

std::vector<DisparityResult> ComputeDisparities(const std::vector<cv::Mat>& lefts,
                                                const std::vector<cv::Mat>& rights,
                                                const DenseMatchOptions& options,
                                                int pairs_at_once) {
  return ComputeDisparities(lefts, rights, std::vector<DenseMatchOptions>(lefts.size(), options),
                            pairs_at_once);
}

std::string SemiGlobalKernelFor(const std::string& requested) {
  std::string chosen, problem;
  return ChooseKernel(requested, &chosen, &problem) != nullptr ? chosen : "";
}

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
          {"sigma_support_power", &sigma_support_power},
          {"min_surrounding_fraction", &min_surrounding_fraction},
          {"min_likelihood_margin", &min_likelihood_margin},
          {"speckle_window_px", &speckle_window_px},
          {"speckle_range_px", &speckle_range_px},
          {"left_right_check", &left_right_check},
          {"left_right_tolerance_px", &left_right_tolerance_px},
          {"sgm_aggregated_subpixel", &sgm_aggregated_subpixel},
          {"sgm_min_correlation", &sgm_min_correlation},
          {"sgm_kernel", &sgm_kernel},
          {"sgm_guide_level", &sgm_guide_level},
          {"sgm_guide_band_rows", &sgm_guide_band_rows},
          {"sgm_guide_warmup_rows", &sgm_guide_warmup_rows},
          {"sgm_guide_margin_px", &sgm_guide_margin_px},
          {"sgm_guide_min_coverage", &sgm_guide_min_coverage},
          {"sgm_guide_skip_coverage", &sgm_guide_skip_coverage},
          {"sgm_guide_outlier_fraction", &sgm_guide_outlier_fraction},
          {"uniqueness_ratio", &uniqueness_ratio},
          {"view_border_margin_px", &view_border_margin_px},
          {"min_centre_correlation", &min_centre_correlation},
          {"centre_radius_px", &centre_radius_px},
          {"surrounding_block_px", &surrounding_block_px},
          {"occlusion_edge_rows", &occlusion_edge_rows},
          {"occlusion_crest_rows", &occlusion_crest_rows},
          {"occlusion_crest_ratio", &occlusion_crest_ratio},
          {"occlusion_edge_ratio", &occlusion_edge_ratio},
          {"occlusion_edge_min_jump_px", &occlusion_edge_min_jump_px},
          {"occlusion_edge_search_rows", &occlusion_edge_search_rows},
          {"occlusion_edge_min_run_rows", &occlusion_edge_min_run_rows},
          {"centre_min_residual_ratio", &centre_min_residual_ratio},
          {"subpixel_iterations", &subpixel_iterations},
          {"subpixel_max_shift_px", &subpixel_max_shift_px},
          {"sgm_window_radius_px", &sgm_window_radius_px},
          {"sgm_subpixel_radius_px", &sgm_subpixel_radius_px},
          {"sgm_p1", &sgm_p1},
          {"sgm_p2", &sgm_p2},
          {"sgm_p2_edge_dn", &sgm_p2_edge_dn},
          {"sgm_paths", &sgm_paths},
          {"sgm_min_margin", &sgm_min_margin},
          {"sgm_cost", &sgm_cost},
          {"sgm_sobel_cap", &sgm_sobel_cap}};
}

std::string DenseMatchOptions::Check() const {
  if (algorithm != "ml" && algorithm != "ml_sgm" && algorithm != "sgbm" && algorithm != "bm") {
    return "algorithm must be ml, ml_sgm, sgbm or bm, not '" + algorithm + "'";
  }
  if (subpixel_iterations < 0 || subpixel_iterations > 10) return "subpixel_iterations must be in 0..10";
  if (!(subpixel_max_shift_px >= 0)) return "subpixel_max_shift_px must be >= 0 px (0 = no limit)";
  if (sgm_window_radius_px < 0 || sgm_window_radius_px > 7) return "sgm_window_radius_px must be in 0..7";
  if (sgm_subpixel_radius_px < 1 || sgm_subpixel_radius_px > 15)
    return "sgm_subpixel_radius_px must be in 1..15";
  if (!(sgm_min_correlation >= -1 && sgm_min_correlation <= 1)) {
    return "sgm_min_correlation must be in [-1, 1] (-1 = off)";
  }
  if (!(sgm_p1 >= 0 && sgm_p2 >= sgm_p1)) return "sgm_p1 and sgm_p2 must satisfy 0 <= p1 <= p2";
  if (!(sgm_p2_edge_dn >= 0)) return "sgm_p2_edge_dn must be >= 0 (0 = a constant P2)";
  if (sgm_paths != 3 && sgm_paths != 5) return "sgm_paths must be 3 or 5";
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
  if (!(sigma_support_power >= 0 && sigma_support_power <= 4))
    return "sigma_support_power must be in [0, 4] (0 = off)";
  if (!(min_surrounding_fraction >= 0 && min_surrounding_fraction < 1))
    return "min_surrounding_fraction must be in [0, 1) (0 = off)";
  if (occlusion_edge_rows < 0 || occlusion_edge_rows > 64) return "occlusion_edge_rows must be in 0..64 (0 = off)";
  if (occlusion_crest_rows < 0 || occlusion_crest_rows > 64) return "occlusion_crest_rows must be in 0..64 (0 = off)";
  if (!(occlusion_crest_ratio >= 1)) return "occlusion_crest_ratio must be >= 1";
  if (occlusion_edge_min_run_rows < 1) return "occlusion_edge_min_run_rows must be >= 1";
  if (occlusion_edge_search_rows < 1) return "occlusion_edge_search_rows must be >= 1";
  if (!(occlusion_edge_ratio >= 1)) return "occlusion_edge_ratio must be >= 1";
  if (!(occlusion_edge_min_jump_px >= 0)) return "occlusion_edge_min_jump_px must be >= 0 px";
  if (surrounding_block_px < 4) return "surrounding_block_px must be >= 4";
  if (speckle_window_px < 0 || !(speckle_range_px >= 0)) return "speckle settings must be >= 0";
  if (!(left_right_tolerance_px > 0)) return "left_right_tolerance_px must be > 0";
  if (view_border_margin_px < 0 || view_border_margin_px > 64) return "view_border_margin_px must be in 0..64 (0 = off)";
  if (!(min_centre_correlation >= -1 && min_centre_correlation <= 1))
    return "min_centre_correlation must be in [-1, 1] (-1 = off)";
  if (centre_radius_px < 1 || centre_radius_px > 15) return "centre_radius_px must be in 1..15";
  if (!(centre_min_residual_ratio >= 0)) return "centre_min_residual_ratio must be >= 0 (0 = the correlation alone)";
  if (sgm_kernel != "auto" && sgm_kernel != "avx2" && sgm_kernel != "sse41" &&
      sgm_kernel != "baseline" && sgm_kernel != "scalar") {
    return "sgm_kernel must be auto, avx2, sse41, baseline or scalar, not '" + sgm_kernel + "'";
  }
  if (algorithm == "ml_sgm") {
    // A large P2 shrinks the int16 cost scale (SemiGlobalCostScale) until the table is a few levels.
    const double floor = -std::log(outlier_probability);
    const double levels = SemiGlobalCostScale(*this) * floor;
    if (levels < kMinSemiGlobalCostLevels) {
      const int area = (2 * sgm_window_radius_px + 1) * (2 * sgm_window_radius_px + 1);
      const double largest = 6000.0 * floor / (area * kMinSemiGlobalCostLevels) - floor;
      return "sgm_p2 " + std::to_string(sgm_p2) + " leaves ml_sgm's int16 cost table " + std::to_string(levels) +
             " levels (< 8): at most " + std::to_string(largest) + " with sgm_window_radius_px " +
             std::to_string(sgm_window_radius_px) + " and outlier_probability " + std::to_string(outlier_probability);
    }
    // The kernel's cost index stops at 15 DN, and a neighbour is a whole number of DN away.
    if (alpha_px_per_dn * 15 < 3 * match_sigma_px) {
      return "ml_sgm needs alpha_px_per_dn x 15 >= 3 x match_sigma_px (its cost table has 16 "
             "levels)";
    }
    if (1.0 / alpha_px_per_dn > 255) return "ml_sgm needs alpha_px_per_dn >= 1/255";
  }
  if (sgm_guide_level < 0 || sgm_guide_level > 4)
    return "sgm_guide_level must be in 0..4 (0 = off)";
  if (sgm_guide_band_rows < 8) return "sgm_guide_band_rows must be >= 8";
  if (sgm_guide_warmup_rows < 0) return "sgm_guide_warmup_rows must be >= 0";
  if (sgm_guide_margin_px < 1) return "sgm_guide_margin_px must be >= 1";
  if (!(sgm_guide_min_coverage >= 0 && sgm_guide_min_coverage <= 1))
    return "sgm_guide_min_coverage must be in [0, 1]";
  if (!(sgm_guide_skip_coverage >= 0 && sgm_guide_skip_coverage <= sgm_guide_min_coverage))
    return "sgm_guide_skip_coverage must be in [0, sgm_guide_min_coverage]";
  if (!(sgm_guide_outlier_fraction >= 0 && sgm_guide_outlier_fraction < 0.5))
    return "sgm_guide_outlier_fraction must be in [0, 0.5)";
  if (sgm_cost != "sobel" && sgm_cost != "intensity")
    return "sgm_cost must be sobel or intensity, not '" + sgm_cost + "'";
  if (sgm_sobel_cap < 1 || sgm_sobel_cap > 127) return "sgm_sobel_cap must be in 1..127";
  if (uniqueness_ratio < 0 || uniqueness_ratio > 100) return "uniqueness_ratio must be in 0..100";
  return "";
}

void DropNearViewBorder(const cv::Mat& left_coverage, const cv::Mat& right_coverage, int margin_px,
                        DisparityResult* result) {
  cv::Mat& disparity = result->disparity;
  CV_Assert(disparity.type() == CV_32FC1 && left_coverage.type() == CV_8UC1 && right_coverage.type() == CV_8UC1 &&
            left_coverage.size() == disparity.size() && right_coverage.size() == disparity.size());
  if (margin_px <= 0) return;
  // Eroded by the margin; outside the frame counts as covered (erode's default border).
  const cv::Mat square = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * margin_px + 1, 2 * margin_px + 1));
  cv::Mat left_inside, right_inside;
  cv::erode(left_coverage, left_inside, square);
  cv::erode(right_coverage, right_inside, square);
  const bool has_sigma = !result->sigma.empty();
  int dropped = 0;
  for (int y = 0; y < disparity.rows; ++y) {
    float* d = disparity.ptr<float>(y);
    float* sigma = has_sigma ? result->sigma.ptr<float>(y) : nullptr;
    const uint8_t* left = left_inside.ptr<uint8_t>(y);
    const uint8_t* right = right_inside.ptr<uint8_t>(y);
    for (int x = 0; x < disparity.cols; ++x) {
      if (!std::isfinite(d[x])) continue;
      const int x_right = static_cast<int>(std::lround(x - d[x]));
      const bool right_inside_frame = x_right >= 0 && x_right < disparity.cols;
      if (left[x] && (!right_inside_frame || right[x_right])) continue;
      d[x] = std::numeric_limits<float>::quiet_NaN();
      if (sigma) sigma[x] = std::numeric_limits<float>::quiet_NaN();
      ++dropped;
    }
  }
  result->pruned_view_border += dropped;
  result->valid -= dropped;
}

int RemoveSpeckles(cv::Mat* disparity, int max_size, double max_difference) {
  CV_Assert(disparity->type() == CV_32FC1);
  if (max_size <= 0) return 0;
  float low = std::numeric_limits<float>::infinity(), high = -low;
  for (int y = 0; y < disparity->rows; ++y) {
    const float* d = disparity->ptr<float>(y);
    for (int x = 0; x < disparity->cols; ++x) {
      if (d[x] == d[x]) {
        low = std::min(low, d[x]);
        high = std::max(high, d[x]);
      }
    }
  }
  if (!(low <= high)) return 0;  // nothing estimated
  // OpenCV's filterSpeckles (as StereoSGBM) on fixed point: 1/16 px, coarser only where the
  // disparities span more than int16 holds at that step. Regions of at most max_size - 1 px whose
  // neighbours differ by at most max_difference (to the step); -1 = none.
  const double steps_per_px = std::min(16.0, 32000.0 / std::max(1.0, static_cast<double>(high - low)));
  cv::Mat fixed_point(disparity->size(), CV_16S);
  for (int y = 0; y < disparity->rows; ++y) {
    const float* d = disparity->ptr<float>(y);
    int16_t* f = fixed_point.ptr<int16_t>(y);
    for (int x = 0; x < disparity->cols; ++x) {
      f[x] = d[x] == d[x] ? static_cast<int16_t>(std::lround((d[x] - low) * steps_per_px)) : -1;
    }
  }
  cv::filterSpeckles(fixed_point, -1, max_size - 1, std::floor(max_difference * steps_per_px));
  int removed = 0;
  for (int y = 0; y < disparity->rows; ++y) {
    float* d = disparity->ptr<float>(y);
    const int16_t* f = fixed_point.ptr<int16_t>(y);
    for (int x = 0; x < disparity->cols; ++x) {
      if (f[x] < 0 && d[x] == d[x]) {
        d[x] = kNaN;
        ++removed;
      }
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
  // High-pass both images around mid-grey: what remains is texture, not illumination.
  auto prefilter = [&](const cv::Mat& image) {
    if (options.prefilter_sigma_px <= 0) return image;
    cv::Mat blurred, out;
    cv::GaussianBlur(image, blurred, cv::Size(0, 0), options.prefilter_sigma_px);
    cv::addWeighted(image, 1.0, blurred, -1.0, 128.0, out, CV_8U);
    return out;
  };
  if (options.algorithm == "ml" || options.algorithm == "ml_sgm") {
    // Each stage's seconds since the last mark.
    DisparityResult::StageSeconds stages;
    auto mark = start;
    auto lap = [&mark](double* seconds) {
      const auto now = std::chrono::steady_clock::now();
      *seconds = std::chrono::duration<double>(now - mark).count();
      mark = now;
    };
    const cv::Mat left_filtered = prefilter(left), right_filtered = prefilter(right);
    const cv::Mat guide =
        options.algorithm == "ml_sgm" ? GuideDisparity(left, right, options) : cv::Mat();
    lap(&stages.guide);
    if (options.algorithm == "ml") {
      result = MaximumLikelihood(left_filtered, right_filtered, options);
    } else if (options.sgm_cost == "sobel") {
      // The aggregated cost on the x derivative, clipped (as SGBM prefilters): it ignores the
      // views' gain and offset differences, and its table does not saturate on contrast as
      // early as the intensity's. The fit and sigma_d stay on the high-passed intensities.
      auto derivative = [&](const cv::Mat& image) {
        cv::Mat dx, out;
        cv::Sobel(image, dx, CV_16S, 1, 0, 3);
        const int cap = options.sgm_sobel_cap;
        cv::min(cv::max(dx, -cap), cap, dx);
        dx.convertTo(out, CV_8U, 1.0, 128.0);
        return out;
      };
      result = SemiGlobalMaximumLikelihood(left_filtered, right_filtered, derivative(left),
                                           derivative(right), left, guide, options);
    } else {
      result = SemiGlobalMaximumLikelihood(left_filtered, right_filtered, left_filtered,
                                           right_filtered, left, guide, options);
    }
    if (!result.error.empty()) return result;
    lap(&stages.matching);
    // The window the sub-pixel fit and sigma_d come from.
    const int fit_radius =
        options.algorithm == "ml" ? options.window_radius_px : options.sgm_subpixel_radius_px;
    if (options.subpixel_iterations > 0) {
      RefineSubpixel(left_filtered, right_filtered, fit_radius, options.subpixel_iterations,
                     options.subpixel_max_shift_px, options.sgm_kernel == "scalar", &result.disparity);
    }
    lap(&stages.subpixel_steps);
    if (options.min_centre_correlation > -1) {
      result.pruned_centre = DropCentreMismatches(left_filtered, right_filtered, options.centre_radius_px,
                                                  options.min_centre_correlation,
                                                  options.centre_min_residual_ratio, &result.disparity);
    }
    lap(&stages.centre_test);
    result.pruned_speckle =
        RemoveSpeckles(&result.disparity, options.speckle_window_px, options.speckle_range_px);
    result.pruned_isolated =
        DropIsolatedRegions(options.surrounding_block_px, options.min_surrounding_fraction, &result.disparity);
    result.pruned_occlusion_edge = DropAboveOcclusionEdges(options, &result.disparity);
    result.pruned_occlusion_crest = DropBelowOcclusionCrests(options, &result.disparity);
    lap(&stages.filters);
    AddSlantUncertainty(result.disparity, fit_radius, options.sigma_slant_factor, &result.sigma);
    AddSupportUncertainty(result.disparity, fit_radius, options.sigma_support_power, &result.sigma);
    result.sigma.setTo(kNaN, ~(result.disparity == result.disparity));
    result.sigma_source = "cost_fit";
    lap(&stages.sigma);
    result.stage_seconds = stages;
  } else {
    result = OpenCvMatcher(left, right, options);
    // OpenCV gives no sigma_d: the window fit at its disparity, on the high-passed images, with
    // the sub-pixel window, calibration and slant term of ml_sgm.
    const int fit_radius = options.sgm_subpixel_radius_px;
    result.sigma = WindowFitSigma(prefilter(left), prefilter(right), result.disparity, fit_radius,
                                  options.sigma_calibration, options.min_sigma_px, options.max_sigma_px);
    AddSlantUncertainty(result.disparity, fit_radius, options.sigma_slant_factor, &result.sigma);
    AddSupportUncertainty(result.disparity, fit_radius, options.sigma_support_power, &result.sigma);
    result.sigma_source = "window_fit";
  }
  result.valid = cv::countNonZero(result.disparity == result.disparity);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace wide_baseline_stereo
