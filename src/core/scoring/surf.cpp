#include "wide_baseline_stereo/scoring/surf.h"

#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <type_traits>

namespace wide_baseline_stereo {
namespace {

constexpr int kBaseFilterSize = 9;    // 9x9 box filter approximates a Gaussian with sigma 1.2
constexpr int kFilterSizeStep = 6;    // per layer, within the first octave
constexpr double kOrientationSigma = 2.5;  // in units of scale s (as in OpenCV)
constexpr double kDescriptorSigma = 3.3;   // in units of s (Bay et al.)
constexpr int kResponseBands = 8;          // row bands per layer, the parallel tasks

// Sums of axis-aligned boxes on an integral image ((rows+1) x (cols+1)): int32 where the whole
// image's sum fits (255 x pixels < 2^31, up to 8.4 Mpx), which halves the memory traffic of the
// double version the larger images take; the sums are exact either way.
// std::lround without the library call for x >= 0 (halves away from zero; it may differ only
// an ulp below a half).
inline int Round(double x) {
  return x >= 0 && x < 2147483647.0 ? static_cast<int>(x + 0.5) : static_cast<int>(std::lround(x));
}

template <typename Sum>
class IntegralImage {
 public:
  explicit IntegralImage(const cv::Mat& image) {
    cv::integral(image, sum_, cv::DataType<Sum>::depth);
    rows_ = image.rows;
    cols_ = image.cols;
  }
  int rows() const { return rows_; }
  int cols() const { return cols_; }

  // Sum over rows [r0, r1) and columns [c0, c1), clipped to the image.
  double Box(int r0, int c0, int r1, int c1) const {
    r0 = std::clamp(r0, 0, rows_);
    r1 = std::clamp(r1, 0, rows_);
    c0 = std::clamp(c0, 0, cols_);
    c1 = std::clamp(c1, 0, cols_);
    if (r1 <= r0 || c1 <= c0) return 0.0;
    return BoxInside(r0, c0, r1, c1);
  }
  const Sum* Row(int r) const { return sum_.ptr<Sum>(r); }
  // Unclipped version for the detector, whose loops keep every box inside the image.
  double BoxInside(int r0, int c0, int r1, int c1) const {
    const Sum* top = sum_.ptr<Sum>(r0);
    const Sum* bottom = sum_.ptr<Sum>(r1);
    using Wide = std::conditional_t<std::is_integral_v<Sum>, int64_t, double>;
    return static_cast<double>(static_cast<Wide>(bottom[c1]) - top[c1] - bottom[c0] + top[c0]);
  }

  // Haar wavelet responses of side `size` centred at (x, y): right minus left, bottom minus top.
  // Where the wavelet lies inside the image (nearly always), the boxes need no clipping.
  void Haar(double x, double y, int size, double* dx, double* dy) const {
    const int half = size / 2;
    const int c = Round(x);
    const int r = Round(y);
    if (r - half >= 0 && c - half >= 0 && r + half <= rows_ && c + half <= cols_) {
      *dx = BoxInside(r - half, c, r + half, c + half) - BoxInside(r - half, c - half, r + half, c);
      *dy = BoxInside(r, c - half, r + half, c + half) - BoxInside(r - half, c - half, r, c + half);
      return;
    }
    *dx = Box(r - half, c, r + half, c + half) - Box(r - half, c - half, r + half, c);
    *dy = Box(r, c - half, r + half, c + half) - Box(r - half, c - half, r, c + half);
  }

 private:
  cv::Mat sum_;
  int rows_ = 0;
  int cols_ = 0;
};

// det(H) and trace sign on the sampling grid of one layer.
struct ResponseLayer {
  int filter_size = 0;
  int step = 1;      // sampling step in pixels
  int margin = 0;    // grid cells at the border without a response
  cv::Mat det;       // CV_32F, grid rows x grid cols
  cv::Mat laplacian_sign;  // CV_8S
};

// Sizes the layer's grids for this image (ComputeResponses zeroes them).
template <typename Sum>
void PrepareLayer(const IntegralImage<Sum>& integral, ResponseLayer* layer) {
  const int grid_rows = integral.rows() / layer->step;
  const int grid_cols = integral.cols() / layer->step;
  // create() keeps the previous image's memory when the size is the same (the layers are reused
  // per thread): fresh pages for every image cost more than the responses.
  layer->det.create(grid_rows, grid_cols, CV_32F);
  layer->laplacian_sign.create(grid_rows, grid_cols, CV_8S);
  layer->margin = (layer->filter_size / 2 + 1) / layer->step + 1;
}

// The responses of grid rows [row_begin, row_end) of a prepared layer, zero where a cell has
// none (the border).
template <typename Sum>
void ComputeResponses(const IntegralImage<Sum>& integral, int row_begin, int row_end,
                      ResponseLayer* layer) {
  const int size = layer->filter_size;
  const int lobe = size / 3;
  const int half = size / 2;
  // Each lobe is normalised by its own area, as in OpenCV, so responses are in intensity units
  // and the same threshold means the same contrast at every scale.
  const double inverse_lobe_area = 1.0 / (static_cast<double>(lobe) * (2 * lobe - 1));
  const double inverse_square_area = 1.0 / (static_cast<double>(lobe) * lobe);
  const int grid_rows = layer->det.rows;
  const int grid_cols = layer->det.cols;
  layer->det.rowRange(row_begin, row_end).setTo(0);
  layer->laplacian_sign.rowRange(row_begin, row_end).setTo(0);
  using Wide = std::conditional_t<std::is_integral_v<Sum>, int32_t, double>;
  for (int gr = std::max(row_begin, layer->margin);
       gr < std::min(row_end, grid_rows - layer->margin); ++gr) {
    const int r = gr * layer->step;
    if (r - half < 0 || r + half + 1 > integral.rows()) continue;
    float* det_row = layer->det.ptr<float>(gr);
    int8_t* sign_row = layer->laplacian_sign.ptr<int8_t>(gr);
    // The ten integral rows this grid row's boxes read, once per row.
    const Sum *xx_top = integral.Row(r - lobe + 1), *xx_bottom = integral.Row(r + lobe);
    const Sum *yy_top = integral.Row(r - half), *yy_bottom = integral.Row(r + half + 1);
    const Sum *yy_mid_top = integral.Row(r - lobe / 2),
              *yy_mid_bottom = integral.Row(r - lobe / 2 + lobe);
    const Sum *xy_top = integral.Row(r - lobe), *xy_centre = integral.Row(r);
    const Sum *xy_below = integral.Row(r + 1), *xy_bottom = integral.Row(r + lobe + 1);
    // int32 integral: the corners' difference wraps modulo 2^32 to the exact box sum, which is
    // small (< 255 x 27 x 27 x 3 with the lobes' factors), so int32 holds every response term.
    auto box = [](const Sum* top, const Sum* bottom, int c0, int c1) {
      if constexpr (std::is_integral_v<Sum>) {
        return static_cast<Wide>(
            static_cast<uint32_t>(bottom[c1]) - static_cast<uint32_t>(top[c1]) -
            static_cast<uint32_t>(bottom[c0]) + static_cast<uint32_t>(top[c0]));
      } else {
        return bottom[c1] - top[c1] - bottom[c0] + top[c0];
      }
    };
    // The columns whose boxes lie inside the image: no test in the loop, which the compiler
    // can then vectorise.
    const int step = layer->step;
    const int gc_begin = std::max(layer->margin, (half + step - 1) / step);
    const int gc_end = std::min(grid_cols - layer->margin, (integral.cols() - half - 1) / step + 1);
    int gc = gc_begin;
#if CV_SIMD128_64F
    // The first octave (step 1, most of the work) four columns at a time: the same int32 box
    // sums and the same double products in the same order, so the responses are bit-identical.
    if constexpr (std::is_integral_v<Sum> && sizeof(Sum) == 4) {
      if (step == 1) {
        const cv::v_float64x2 lobe_scale = cv::v_setall_f64(inverse_lobe_area),
                              square_scale = cv::v_setall_f64(inverse_square_area),
                              balance = cv::v_setall_f64(0.81);
        auto vbox = [](const Sum* top, const Sum* bottom, int c0, int c1) {
          return (cv::v_load(reinterpret_cast<const int*>(bottom) + c1) -
                  cv::v_load(reinterpret_cast<const int*>(top) + c1)) -
                 (cv::v_load(reinterpret_cast<const int*>(bottom) + c0) -
                  cv::v_load(reinterpret_cast<const int*>(top) + c0));
        };
        for (; gc + 4 <= gc_end; gc += 4) {
          const int c = gc;
          const cv::v_int32x4 xx_lobe = vbox(xx_top, xx_bottom, c - lobe / 2, c - lobe / 2 + lobe);
          const cv::v_int32x4 yy_lobe = vbox(yy_mid_top, yy_mid_bottom, c - lobe + 1, c + lobe);
          const cv::v_int32x4 dxx =
              vbox(xx_top, xx_bottom, c - half, c + half + 1) - (xx_lobe + xx_lobe + xx_lobe);
          const cv::v_int32x4 dyy =
              vbox(yy_top, yy_bottom, c - lobe + 1, c + lobe) - (yy_lobe + yy_lobe + yy_lobe);
          const cv::v_int32x4 dxy = vbox(xy_top, xy_centre, c - lobe, c) +
                                    vbox(xy_below, xy_bottom, c + 1, c + lobe + 1) -
                                    vbox(xy_top, xy_centre, c + 1, c + lobe + 1) -
                                    vbox(xy_below, xy_bottom, c - lobe, c);
          const cv::v_float64x2 nxx_low = cv::v_cvt_f64(dxx) * lobe_scale,
                                nxx_high = cv::v_cvt_f64_high(dxx) * lobe_scale;
          const cv::v_float64x2 nyy_low = cv::v_cvt_f64(dyy) * lobe_scale,
                                nyy_high = cv::v_cvt_f64_high(dyy) * lobe_scale;
          const cv::v_float64x2 nxy_low = cv::v_cvt_f64(dxy) * square_scale,
                                nxy_high = cv::v_cvt_f64_high(dxy) * square_scale;
          cv::v_store(det_row + gc,
                      cv::v_cvt_f32(nxx_low * nyy_low - balance * nxy_low * nxy_low,
                                    nxx_high * nyy_high - balance * nxy_high * nxy_high));
          double trace[4];
          cv::v_store(trace, nxx_low + nyy_low);
          cv::v_store(trace + 2, nxx_high + nyy_high);
          for (int k = 0; k < 4; ++k) sign_row[gc + k] = trace[k] >= 0 ? 1 : -1;
        }
      }
    }
#endif
    for (; gc < gc_end; ++gc) {
      const int c = gc * step;
      // Dxx: lobes +1 -2 +1 side by side along x, each lobe x lobe wide, 2*lobe-1 tall.
      const Wide dxx = box(xx_top, xx_bottom, c - half, c + half + 1) -
                       3 * box(xx_top, xx_bottom, c - lobe / 2, c - lobe / 2 + lobe);
      const Wide dyy = box(yy_top, yy_bottom, c - lobe + 1, c + lobe) -
                       3 * box(yy_mid_top, yy_mid_bottom, c - lobe + 1, c + lobe);
      // Dxy: four lobe x lobe squares around the centre, one pixel apart.
      const Wide dxy =
          box(xy_top, xy_centre, c - lobe, c) + box(xy_below, xy_bottom, c + 1, c + lobe + 1) -
          box(xy_top, xy_centre, c + 1, c + lobe + 1) - box(xy_below, xy_bottom, c - lobe, c);
      const double nxx = static_cast<double>(dxx) * inverse_lobe_area;
      const double nyy = static_cast<double>(dyy) * inverse_lobe_area;
      const double nxy = static_cast<double>(dxy) * inverse_square_area;
      // 0.9 balances the box approximation against the Gaussian (Bay et al., eq. 3).
      det_row[gc] = static_cast<float>(nxx * nyy - 0.81 * nxy * nxy);
      sign_row[gc] = (nxx + nyy) >= 0 ? 1 : -1;
    }
  }
}

// Value of a layer at the grid of a finer-or-equal layer: layers within an octave share a grid.
inline float At(const ResponseLayer& layer, int gr, int gc) {
  return layer.det.at<float>(gr, gc);
}

bool IsLocalMaximum(const ResponseLayer& below, const ResponseLayer& middle,
                    const ResponseLayer& above, int gr, int gc, float value) {
  for (int dr = -1; dr <= 1; ++dr) {
    for (int dc = -1; dc <= 1; ++dc) {
      if (At(below, gr + dr, gc + dc) >= value || At(above, gr + dr, gc + dc) >= value) return false;
      if ((dr != 0 || dc != 0) && At(middle, gr + dr, gc + dc) >= value) return false;
    }
  }
  return true;
}

// Quadratic fit of det(H) in (x, y, layer); returns false when the peak lies over a cell away.
bool InterpolatePeak(const ResponseLayer& below, const ResponseLayer& middle,
                     const ResponseLayer& above, int gr, int gc, cv::Vec3d* offset) {
  const double v = At(middle, gr, gc);
  const double dx = (At(middle, gr, gc + 1) - At(middle, gr, gc - 1)) / 2.0;
  const double dy = (At(middle, gr + 1, gc) - At(middle, gr - 1, gc)) / 2.0;
  const double ds = (At(above, gr, gc) - At(below, gr, gc)) / 2.0;
  const double dxx = At(middle, gr, gc + 1) + At(middle, gr, gc - 1) - 2 * v;
  const double dyy = At(middle, gr + 1, gc) + At(middle, gr - 1, gc) - 2 * v;
  const double dss = At(above, gr, gc) + At(below, gr, gc) - 2 * v;
  const double dxy = (At(middle, gr + 1, gc + 1) - At(middle, gr + 1, gc - 1) -
                      At(middle, gr - 1, gc + 1) + At(middle, gr - 1, gc - 1)) / 4.0;
  const double dxs = (At(above, gr, gc + 1) - At(above, gr, gc - 1) - At(below, gr, gc + 1) +
                      At(below, gr, gc - 1)) / 4.0;
  const double dys = (At(above, gr + 1, gc) - At(above, gr - 1, gc) - At(below, gr + 1, gc) +
                      At(below, gr - 1, gc)) / 4.0;
  const cv::Matx33d hessian(dxx, dxy, dxs, dxy, dyy, dys, dxs, dys, dss);
  const cv::Vec3d gradient(dx, dy, ds);
  cv::Vec3d solution;
  if (!cv::solve(hessian, -gradient, solution, cv::DECOMP_LU)) return false;
  if (std::abs(solution[0]) >= 1.0 || std::abs(solution[1]) >= 1.0 ||
      std::abs(solution[2]) >= 1.0) {
    return false;
  }
  *offset = solution;
  return true;
}

// Gaussian weights by squared sample distance (in units of s), computed once.
struct GaussianTables {
  double orientation[37];   // i*i + j*j in 0..36
  double descriptor[20][20];
  GaussianTables() {
    for (int d2 = 0; d2 <= 36; ++d2) {
      orientation[d2] = std::exp(-d2 / (2.0 * kOrientationSigma * kOrientationSigma));
    }
    for (int i = 0; i < 20; ++i) {
      for (int j = 0; j < 20; ++j) {
        const double u = j - 9.5;
        const double v = i - 9.5;
        descriptor[i][j] = std::exp(-(u * u + v * v) / (2.0 * kDescriptorSigma * kDescriptorSigma));
      }
    }
  }
};
const GaussianTables& Gaussians() {
  static const GaussianTables tables;
  return tables;
}

// floor((atan2(dy, dx) + pi) / (pi / 36)), exactly as std::atan2 gives it: a polynomial for
// atan (|error| < 1e-5 rad, Abramowitz & Stegun 4.4.49) decides unless it lands within 2e-3 of a
// bin's edge (1.7e-4 rad), where std::atan2 does. atan2 per sample was a tenth of all SURF time.
inline int OrientationBin(double dx, double dy) {
  constexpr double kBinWidth = CV_PI / 36.0, kEdge = 2e-3;
  const double ax = std::abs(dx), ay = std::abs(dy);
  const double big = std::max(ax, ay), small = std::min(ax, ay);
  if (big > 0) {
    const double z = small / big, z2 = z * z;
    double angle =
        z * (0.9998660 + z2 * (-0.3302995 + z2 * (0.1801410 + z2 * (-0.0851330 + z2 * 0.0208351))));
    if (ay > ax) angle = CV_PI / 2 - angle;
    if (dx < 0) angle = CV_PI - angle;
    if (dy < 0) angle = -angle;
    const double position = (angle + CV_PI) / kBinWidth;
    if (position > kEdge) {
      const int bin = static_cast<int>(position);
      const double fraction = position - bin;
      if (fraction > kEdge && fraction < 1 - kEdge) return bin;
    }
  }
  return static_cast<int>((std::atan2(dy, dx) + CV_PI) / kBinWidth);
}

template <typename Sum>
float DominantOrientation(const IntegralImage<Sum>& integral, const cv::KeyPoint& keypoint) {
  const double s = keypoint.size * 1.2 / kBaseFilterSize;
  const int haar_size = std::max(2, 2 * static_cast<int>(std::lround(2.0 * s)));  // ~4s, even
  // The responses summed per 5-degree bin of their angle: a window of pi/3 starting at bin
  // `step` holds exactly the samples of bins step .. step + 11 (mod 72), so the 72 windows cost
  // 72 x 12 additions instead of 72 passes over the 109 samples.
  constexpr int kBins = 72, kWindowBins = 12;
  double bin_x[kBins + kWindowBins] = {}, bin_y[kBins + kWindowBins] = {};
  for (int i = -6; i <= 6; ++i) {
    for (int j = -6; j <= 6; ++j) {
      if (i * i + j * j >= 36) continue;
      double dx = 0.0;
      double dy = 0.0;
      integral.Haar(keypoint.pt.x + j * s, keypoint.pt.y + i * s, haar_size, &dx, &dy);
      const double weight = Gaussians().orientation[i * i + j * j];
      const int bin = OrientationBin(dx, dy);
      bin_x[bin % kBins] += weight * dx;
      bin_y[bin % kBins] += weight * dy;
    }
  }
  // The longest summed vector over the windows gives the angle.
  double best_norm = -1.0;
  double best_angle = 0.0;
  // The first window's bins again after the last: the windows read on without a modulo.
  for (int k = 0; k < kWindowBins; ++k) {
    bin_x[kBins + k] = bin_x[k];
    bin_y[kBins + k] = bin_y[k];
  }
  for (int step = 0; step < kBins; ++step) {
    double sum_x = 0.0;
    double sum_y = 0.0;
    for (int k = 0; k < kWindowBins; ++k) {
      sum_x += bin_x[step + k];
      sum_y += bin_y[step + k];
    }
    const double norm = sum_x * sum_x + sum_y * sum_y;
    if (norm > best_norm) {
      best_norm = norm;
      best_angle = std::atan2(sum_y, sum_x);
    }
  }
  double degrees = best_angle * 180.0 / CV_PI;
  if (degrees < 0) degrees += 360.0;
  return static_cast<float>(degrees);
}

// 4x4 sub-regions x (sum dx, sum dy, sum |dx|, sum |dy|) over a 20s square rotated to the angle.
template <typename Sum>
void Describe(const IntegralImage<Sum>& integral, const cv::KeyPoint& keypoint, float* descriptor) {
  const double s = keypoint.size * 1.2 / kBaseFilterSize;
  const int haar_size = std::max(2, 2 * static_cast<int>(std::lround(s)));  // ~2s, even
  const double angle = keypoint.angle * CV_PI / 180.0;
  const double cos_a = std::cos(angle);
  const double sin_a = std::sin(angle);
  const auto& weights = Gaussians().descriptor;
  // Sums per cell in locals; each cell still adds its samples in raster order.
  float sums[64] = {};
  for (int i = 0; i < 20; ++i) {  // rows of samples, v in units of s
    const double v = i - 9.5;
    const double v_sin = v * sin_a, v_cos = v * cos_a;
    float* row_cells = sums + 16 * (i / 5);
    for (int j = 0; j < 20; ++j) {  // columns, u in units of s
      const double u = j - 9.5;
      // Sample position rotated into the image.
      const double x = keypoint.pt.x + s * (u * cos_a - v_sin);
      const double y = keypoint.pt.y + s * (u * sin_a + v_cos);
      double dx = 0.0;
      double dy = 0.0;
      integral.Haar(x, y, haar_size, &dx, &dy);
      // Rotate the response into the keypoint frame.
      const double rx = cos_a * dx + sin_a * dy;
      const double ry = -sin_a * dx + cos_a * dy;
      const double weight = weights[i][j];
      float* cell = row_cells + 4 * (j / 5);
      cell[0] += static_cast<float>(weight * rx);
      cell[1] += static_cast<float>(weight * ry);
      cell[2] += static_cast<float>(weight * std::abs(rx));
      cell[3] += static_cast<float>(weight * std::abs(ry));
    }
  }
  std::copy(sums, sums + 64, descriptor);
  double norm = 0.0;
  for (int k = 0; k < 64; ++k) norm += descriptor[k] * descriptor[k];
  norm = std::sqrt(norm);
  if (norm > 0) {
    for (int k = 0; k < 64; ++k) descriptor[k] = static_cast<float>(descriptor[k] / norm);
  }
}

}  // namespace

std::string SurfOptions::Check() const {
  if (!(hessian_threshold >= 0.0)) return "hessian_threshold must be >= 0";
  if (octaves < 1 || octaves > 8) return "octaves must be in 1..8";
  if (octave_layers < 1 || octave_layers > 8) return "octave_layers must be in 1..8";
  if (max_keypoints < 0) return "max_keypoints must be >= 0 (0 = all)";
  return "";
}

std::string SurfOptions::Print() const {
  std::ostringstream out;
  out << "SurfOptions{hessian_threshold=" << hessian_threshold << ", octaves=" << octaves
      << ", octave_layers=" << octave_layers << ", upright=" << upright
      << ", max_keypoints=" << max_keypoints << "}";
  return out.str();
}

namespace {

template <typename Sum>
void DetectAndDescribeOn(const cv::Mat& image, const SurfOptions& options,
                         std::vector<cv::KeyPoint>* keypoints, cv::Mat* descriptors) {
  const IntegralImage<Sum> integral(image);
  const int layers_per_octave = options.octave_layers + 2;
#if CV_SIMD128
  // The largest float <= the threshold: a float exceeds it exactly where it exceeds the
  // double threshold, which is the scalar test.
  float threshold_float = static_cast<float>(options.hessian_threshold);
  if (static_cast<double>(threshold_float) > options.hessian_threshold) {
    threshold_float = std::nextafter(threshold_float, -std::numeric_limits<float>::infinity());
  }
  const cv::v_float32x4 threshold_vector = cv::v_setall_f32(threshold_float);
#endif

  for (int octave = 0; octave < options.octaves; ++octave) {
    const int step = 1 << octave;
    const int largest = (kBaseFilterSize + kFilterSizeStep * (layers_per_octave - 1)) << octave;
    if (largest + 2 * step > std::min(image.rows, image.cols)) break;
    // One set of layers per octave and thread, kept between images (see ComputeResponses).
    thread_local std::vector<std::vector<ResponseLayer>> kept_layers;
    if (static_cast<int>(kept_layers.size()) <= octave) kept_layers.resize(octave + 1);
    std::vector<ResponseLayer>& layers = kept_layers[octave];
    layers.resize(layers_per_octave);
    for (int l = 0; l < layers_per_octave; ++l) {
      layers[l].filter_size = (kBaseFilterSize + kFilterSizeStep * l) << octave;
      layers[l].step = step;
    }
    for (ResponseLayer& layer : layers) PrepareLayer(integral, &layer);
    // Bands of rows of every layer: five layers alone would leave one of two threads idle for
    // a fifth of the time.
    const int grid_rows = layers[0].det.rows;
    const int bands = std::max(1, std::min(kResponseBands, grid_rows / 16));
    cv::parallel_for_(cv::Range(0, layers_per_octave * bands), [&](const cv::Range& range) {
      for (int task = range.start; task < range.end; ++task) {
        const int band = task % bands;
        ComputeResponses(integral, grid_rows * band / bands, grid_rows * (band + 1) / bands,
                         &layers[task / bands]);
      }
    });
    // The extrema, per band of rows in parallel, joined in row order (the order of one pass).
    const int size_step = kFilterSizeStep << octave;
    for (int l = 1; l + 1 < layers_per_octave; ++l) {
      const ResponseLayer& below = layers[l - 1];
      const ResponseLayer& middle = layers[l];
      const ResponseLayer& above = layers[l + 1];
      const int margin = above.margin + 1;  // the largest filter must fit, plus the 3x3 window
      std::vector<std::vector<cv::KeyPoint>> found(bands);
      cv::parallel_for_(cv::Range(0, bands), [&](const cv::Range& range) {
        for (int band = range.start; band < range.end; ++band) {
          const int row_begin = std::max(margin, grid_rows * band / bands);
          const int row_end = std::min(middle.det.rows - margin, grid_rows * (band + 1) / bands);
          for (int gr = row_begin; gr < row_end; ++gr) {
            const float* row = middle.det.ptr<float>(gr);
            const int gc_end = middle.det.cols - margin;
            for (int gc = margin; gc < gc_end; ++gc) {
#if CV_SIMD128
              // Nearly every cell is below the threshold: skip four at a time.
              if (gc + 4 <= gc_end && !cv::v_check_any(cv::v_load(row + gc) > threshold_vector)) {
                gc += 3;
                continue;
              }
#endif
              const float value = row[gc];
              if (value <= options.hessian_threshold) continue;
              if (!IsLocalMaximum(below, middle, above, gr, gc, value)) continue;
              cv::Vec3d offset;
              if (!InterpolatePeak(below, middle, above, gr, gc, &offset)) continue;
              cv::KeyPoint keypoint;
              keypoint.pt.x = static_cast<float>((gc + offset[0]) * step);
              keypoint.pt.y = static_cast<float>((gr + offset[1]) * step);
              keypoint.size = static_cast<float>(middle.filter_size + offset[2] * size_step);
              keypoint.response = value;
              keypoint.octave = octave;
              keypoint.class_id = middle.laplacian_sign.at<int8_t>(gr, gc);
              found[band].push_back(keypoint);
            }
          }
        }
      });
      for (const auto& band_keypoints : found) {
        keypoints->insert(keypoints->end(), band_keypoints.begin(), band_keypoints.end());
      }
    }
  }

  if (options.max_keypoints > 0 && static_cast<int>(keypoints->size()) > options.max_keypoints) {
    std::nth_element(keypoints->begin(), keypoints->begin() + options.max_keypoints,
                     keypoints->end(), [](const cv::KeyPoint& a, const cv::KeyPoint& b) {
                       return a.response > b.response;
                     });
    keypoints->resize(options.max_keypoints);
  }

  // Keypoints are independent: orientation and description run in parallel (as OpenCV's do).
  if (descriptors != nullptr) descriptors->create(static_cast<int>(keypoints->size()), 64, CV_32F);
  cv::parallel_for_(cv::Range(0, static_cast<int>(keypoints->size())), [&](const cv::Range& range) {
    for (int k = range.start; k < range.end; ++k) {
      cv::KeyPoint& keypoint = (*keypoints)[k];
      keypoint.angle = options.upright ? 0.0f : DominantOrientation(integral, keypoint);
      if (descriptors != nullptr) Describe(integral, keypoint, descriptors->ptr<float>(k));
    }
  });
}

}  // namespace

void DetectAndDescribeSurf(const cv::Mat& image, const SurfOptions& options,
                           std::vector<cv::KeyPoint>* keypoints, cv::Mat* descriptors) {
  CV_Assert(image.type() == CV_8UC1);
  CV_Assert(keypoints != nullptr);
  keypoints->clear();
  if (255.0 * (image.rows + 1.0) * (image.cols + 1.0) < 2147483647.0) {
    DetectAndDescribeOn<int>(image, options, keypoints, descriptors);
  } else {
    DetectAndDescribeOn<double>(image, options, keypoints, descriptors);
  }
}

}  // namespace wide_baseline_stereo
