// High-pass filter, Förstner interest operator and hierarchical SAD matching.
#include "wide_baseline_stereo/stereo/motion/motion_refinement.h"

#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace wide_baseline_stereo {
namespace {

// Mean absolute difference between the (2r+1)^2 template of `a` at (ax, ay) and `b` at (bx, by),
// integer positions; +inf if either window leaves its image.
float Sad(const cv::Mat& a, int ax, int ay, const cv::Mat& b, int bx, int by, int r) {
  if (ax - r < 0 || ay - r < 0 || ax + r >= a.cols || ay + r >= a.rows || bx - r < 0 ||
      by - r < 0 || bx + r >= b.cols || by + r >= b.rows) {
    return std::numeric_limits<float>::infinity();
  }
  float sum = 0.0f;
  for (int dy = -r; dy <= r; ++dy) {
    const float* pa = a.ptr<float>(ay + dy) + ax - r;
    const float* pb = b.ptr<float>(by + dy) + bx - r;
    for (int k = 0; k < 2 * r + 1; ++k) sum += std::abs(pa[k] - pb[k]);
  }
  return sum / static_cast<float>((2 * r + 1) * (2 * r + 1));
}

struct Candidate {
  cv::Point position;  // at the current level
  float sad = 0;
};

// Local minima of a SAD map, best first.
std::vector<Candidate> LocalMinima(const cv::Mat& sad, const cv::Point& origin, int count) {
  std::vector<Candidate> minima;
  for (int y = 0; y < sad.rows; ++y) {
    for (int x = 0; x < sad.cols; ++x) {
      const float value = sad.at<float>(y, x);
      if (!std::isfinite(value)) continue;
      bool minimum = true;
      for (int dy = -1; dy <= 1 && minimum; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          if (dx == 0 && dy == 0) continue;
          const int nx = x + dx, ny = y + dy;
          if (nx < 0 || ny < 0 || nx >= sad.cols || ny >= sad.rows) continue;
          const float other = sad.at<float>(ny, nx);
          // Ties break towards the first in scan order so plateaus give one minimum.
          if (other < value || (other == value && (dy < 0 || (dy == 0 && dx < 0)))) {
            minimum = false;
            break;
          }
        }
      }
      if (minimum) minima.push_back({origin + cv::Point(x, y), value});
    }
  }
  std::sort(minima.begin(), minima.end(),
            [](const Candidate& a, const Candidate& b) { return a.sad < b.sad; });
  if (static_cast<int>(minima.size()) > count) minima.resize(count);
  return minima;
}

// Projects the point at `depth` along the ray of pixel x0 into camera 1; false if behind it.
bool ProjectAtDepth(const PinholeCamera& camera, const Eigen::Isometry3d& cam1_from_cam0,
                    const cv::Point2f& x0, double depth, Eigen::Vector2d* x1) {
  const Eigen::Vector3d ray((x0.x - camera.cx) / camera.fx, (x0.y - camera.cy) / camera.fy, 1.0);
  const Eigen::Vector3d p = cam1_from_cam0 * (depth * ray);
  if (p.z() <= 1e-6) return false;
  *x1 = Eigen::Vector2d(camera.fx * p.x() / p.z() + camera.cx, camera.fy * p.y() / p.z() + camera.cy);
  return true;
}

// Two doubles: SIMD where the target has 64-bit float lanes (SSE2, AArch64), else the same
// arithmetic lane by lane (32-bit ARM's NEON has none).
#if CV_SIMD128_64F
using Double2 = cv::v_float64x2;
inline Double2 Double2Of(double a, double b) { return cv::v_float64x2(a, b); }
inline Double2 Double2All(double a) { return cv::v_setall_f64(a); }
inline void Store(double* out, const Double2& v) { cv::v_store(out, v); }
#else
struct Double2 {
  double lane[2];
};
inline Double2 Double2Of(double a, double b) { return {{a, b}}; }
inline Double2 Double2All(double a) { return {{a, a}}; }
inline Double2 operator*(const Double2& a, const Double2& b) {
  return {{a.lane[0] * b.lane[0], a.lane[1] * b.lane[1]}};
}
inline Double2& operator+=(Double2& a, const Double2& b) {
  a.lane[0] += b.lane[0];
  a.lane[1] += b.lane[1];
  return a;
}
inline void Store(double* out, const Double2& v) {
  out[0] = v.lane[0];
  out[1] = v.lane[1];
}
#endif

}  // namespace

cv::Mat AffineMatchTarget(const cv::Mat& image) {
  CV_Assert(image.type() == CV_32FC1);
  cv::Mat gx, gy, target;
  cv::Sobel(image, gx, CV_32F, 1, 0, 3, 1.0 / 8.0);
  cv::Sobel(image, gy, CV_32F, 0, 1, 3, 1.0 / 8.0);
  cv::merge(std::vector<cv::Mat>{image, gx, gy}, target);
  return target;
}

bool RefineAffineMatch(const cv::Mat& image0, const cv::Mat& target1, const cv::Point& c0,
                       int radius, double* a, cv::Point2d* t, double* std_px,
                       Eigen::Matrix2d* translation_covariance) {
  CV_Assert(image0.type() == CV_32FC1 && target1.type() == CV_32FC3);
  const cv::Point2d start = *t;
  const int side = 2 * radius + 1;
  const int n = side * side;
  // The template does not move: read it once.
  float template0[51 * 51];
  CV_Assert(side <= 51);
  for (int v = -radius; v <= radius; ++v) {
    const float* row = image0.ptr<float>(c0.y + v) + c0.x;
    for (int u = -radius; u <= radius; ++u) template0[(v + radius) * side + u + radius] = row[u];
  }
  for (int iteration = 0; iteration < 15; ++iteration) {
    // The upper triangle of H = sum J J^T, row i from column 2 (i / 2) on, in two-double
    // vectors: every element is the same product, summed in the same order, as one scalar
    // accumulator per element would give.
    Double2 h[6][3], g[3];
    for (int i = 0; i < 6; ++i) h[i][0] = h[i][1] = h[i][2] = Double2All(0.0);
    g[0] = g[1] = g[2] = Double2All(0.0);
    double squares = 0.0;
    for (int v = -radius; v <= radius; ++v) {
      const float* template_row = template0 + (v + radius) * side + radius;
      for (int u = -radius; u <= radius; ++u) {
        const double x = t->x + a[0] * u + a[1] * v, y = t->y + a[2] * u + a[3] * v;
        if (x < 1 || y < 1 || x > target1.cols - 3 || y > target1.rows - 3) return false;
        // x, y >= 1 here, so truncation is the floor (std::floor is a libm call on SSE2).
        const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
        const float tx = static_cast<float>(x - x0), ty = static_cast<float>(y - y0);
        // Intensity and both gradients in the first three lanes (x0 + 2 exists, so the fourth
        // lane's read stays inside the row).
        const float* row0 = target1.ptr<float>(y0) + 3 * x0;
        const float* row1 = target1.ptr<float>(y0 + 1) + 3 * x0;
        const cv::v_float32x4 wx0 = cv::v_setall_f32(1 - tx), wx1 = cv::v_setall_f32(tx);
        const cv::v_float32x4 top = wx0 * cv::v_load(row0) + wx1 * cv::v_load(row0 + 3);
        const cv::v_float32x4 bottom = wx0 * cv::v_load(row1) + wx1 * cv::v_load(row1 + 3);
        float sampled[4];
        cv::v_store(sampled, cv::v_setall_f32(1 - ty) * top + cv::v_setall_f32(ty) * bottom);
        const double r = sampled[0] - template_row[u];
        const double gx = sampled[1], gy = sampled[2];
        const Double2 J[3] = {Double2Of(gx * u, gx * v), Double2Of(gy * u, gy * v),
                              Double2Of(gx, gy)};
        const double Js[6] = {gx * u, gx * v, gy * u, gy * v, gx, gy};
        const Double2 residual = Double2All(r);
        for (int i = 0; i < 6; ++i) {
          const Double2 Ji = Double2All(Js[i]);
          for (int k = i / 2; k < 3; ++k) h[i][k] += Ji * J[k];
        }
        for (int k = 0; k < 3; ++k) g[k] += J[k] * residual;
        squares += r * r;
      }
    }
    double rows[6][6], gradient_values[6];
    for (int i = 0; i < 6; ++i) {
      for (int k = i / 2; k < 3; ++k) Store(&rows[i][2 * k], h[i][k]);
    }
    for (int k = 0; k < 3; ++k) Store(&gradient_values[2 * k], g[k]);
    Eigen::Matrix<double, 6, 6> H;
    Eigen::Matrix<double, 6, 1> gradient;
    for (int i = 0; i < 6; ++i) {
      for (int j = i; j < 6; ++j) H(i, j) = H(j, i) = rows[i][j];
      gradient[i] = gradient_values[i];
    }
    const Eigen::Matrix<double, 6, 1> step = -H.ldlt().solve(gradient);
    if (!step.allFinite()) return false;
    a[0] += step[0];
    a[1] += step[1];
    a[2] += step[2];
    a[3] += step[3];
    t->x += step[4];
    t->y += step[5];
    const double det = a[0] * a[3] - a[1] * a[2];
    if (!(det > 0.4 && det < 2.5) || std::hypot(t->x - start.x, t->y - start.y) > 2.0) return false;
    if (std::hypot(step[4], step[5]) < 1e-3 || iteration == 14) {
      const Eigen::Matrix<double, 6, 6> covariance = H.inverse() * (squares / std::max(1, n - 6));
      *std_px = std::sqrt(std::max(covariance(4, 4), covariance(5, 5)));
      if (translation_covariance) *translation_covariance = covariance.block<2, 2>(4, 4);
      return std::isfinite(*std_px);
    }
  }
  return false;
}

std::vector<OptionField> HighPassOptions::Fields() { return {{"sigma_px", &sigma_px}}; }
std::string HighPassOptions::Check() const {
  return sigma_px > 0.5 && sigma_px < 100 ? "" : "sigma_px must be in (0.5, 100)";
}

cv::Mat HighPass(const cv::Mat& gray, const HighPassOptions& options) {
  CV_Assert(gray.type() == CV_8UC1);
  cv::Mat image, blurred;
  gray.convertTo(image, CV_32F);
  cv::GaussianBlur(image, blurred, cv::Size(0, 0), options.sigma_px);
  return image - blurred;
}

std::vector<OptionField> ForstnerOptions::Fields() {
  return {{"window_radius_px", &window_radius_px}, {"min_strength", &min_strength},
          {"min_roundness", &min_roundness},       {"max_features", &max_features},
          {"grid_columns", &grid_columns},         {"grid_rows", &grid_rows},
          {"border_px", &border_px}};
}

std::string ForstnerOptions::Check() const {
  if (window_radius_px < 1 || window_radius_px > 15) return "window_radius_px must be in 1..15";
  if (!(min_strength >= 0)) return "min_strength must be >= 0";
  if (!(min_roundness >= 0 && min_roundness <= 1)) return "min_roundness must be in [0, 1]";
  if (max_features < 1) return "max_features must be >= 1";
  if (grid_columns < 1 || grid_rows < 1) return "grid_columns and grid_rows must be >= 1";
  if (border_px < 0) return "border_px must be >= 0";
  return "";
}

std::vector<Feature> DetectForstner(const cv::Mat& image, const ForstnerOptions& options) {
  CV_Assert(image.type() == CV_32FC1);
  // Image-sized buffers kept for the next call on this thread: the nodelet's dense refinement
  // found fresh pages for them on some pairs (a heap the previous pair had left fragmented),
  // and on this VM those page faults cost 40 ms, four times the detector's own work.
  thread_local cv::Mat gx, gy, product, nxx, nyy, nxy, strength, roundness, dilated;
  // Sobel / 8: gradients in intensity units per pixel.
  cv::Sobel(image, gx, CV_32F, 1, 0, 3, 1.0 / 8.0);
  cv::Sobel(image, gy, CV_32F, 0, 1, 3, 1.0 / 8.0);
  const int size = 2 * options.window_radius_px + 1;
  cv::multiply(gx, gx, product);
  cv::boxFilter(product, nxx, CV_32F, {size, size}, {-1, -1}, false);
  cv::multiply(gy, gy, product);
  cv::boxFilter(product, nyy, CV_32F, {size, size}, {-1, -1}, false);
  cv::multiply(gx, gy, product);
  cv::boxFilter(product, nxy, CV_32F, {size, size}, {-1, -1}, false);
  const float area = static_cast<float>(size * size);
  strength.create(image.size(), CV_32F);
  roundness.create(image.size(), CV_32F);
  strength.setTo(0);
  roundness.setTo(0);
  for (int r = 0; r < image.rows; ++r) {
    for (int c = 0; c < image.cols; ++c) {
      // Mean structure tensor N over the window.
      const float a = nxx.at<float>(r, c) / area, b = nyy.at<float>(r, c) / area,
                  d = nxy.at<float>(r, c) / area;
      const float det = a * b - d * d;
      const float trace = a + b;
      if (trace <= 1e-6f || det <= 0) continue;
      strength.at<float>(r, c) = det / trace;              // w
      roundness.at<float>(r, c) = 4.0f * det / (trace * trace);  // q
    }
  }
  cv::dilate(strength, dilated, cv::Mat::ones(5, 5, CV_8U));
  const int border = std::max(options.border_px, options.window_radius_px + 1);
  const double cell_w = static_cast<double>(image.cols) / options.grid_columns;
  const double cell_h = static_cast<double>(image.rows) / options.grid_rows;
  std::vector<Feature> best(static_cast<size_t>(options.grid_columns) * options.grid_rows);
  for (int r = border; r < image.rows - border; ++r) {
    for (int c = border; c < image.cols - border; ++c) {
      const float w = strength.at<float>(r, c);
      if (w < options.min_strength || w < dilated.at<float>(r, c)) continue;
      if (roundness.at<float>(r, c) < options.min_roundness) continue;
      const int cell = std::min(options.grid_rows - 1, static_cast<int>(r / cell_h)) *
                           options.grid_columns +
                       std::min(options.grid_columns - 1, static_cast<int>(c / cell_w));
      if (w > best[cell].strength) {
        best[cell] = {cv::Point2f(static_cast<float>(c), static_cast<float>(r)), w,
                      roundness.at<float>(r, c)};
      }
    }
  }
  std::vector<Feature> features;
  for (const Feature& feature : best) {
    if (feature.strength > 0) features.push_back(feature);
  }
  std::sort(features.begin(), features.end(),
            [](const Feature& a, const Feature& b) { return a.strength > b.strength; });
  if (static_cast<int>(features.size()) > options.max_features) features.resize(options.max_features);
  return features;
}

std::vector<OptionField> MatchingOptions::Fields() {
  return {{"pyramid_levels", &pyramid_levels},
          {"template_radius_px", &template_radius_px},
          {"min_depth_m", &min_depth_m},
          {"max_depth_m", &max_depth_m},
          {"prior_margin_px", &prior_margin_px},
          {"candidates", &candidates},
          {"refine_radius_px", &refine_radius_px},
          {"max_ambiguity", &max_ambiguity},
          {"max_position_std_px", &max_position_std_px},
          {"affine_refinement", &affine_refinement},
          {"affine_radius_px", &affine_radius_px},
          {"neighbours", &neighbours},
          {"max_neighbour_deviation_px", &max_neighbour_deviation_px},
          {"max_neighbour_deviation_ratio", &max_neighbour_deviation_ratio}};
}

std::string MatchingOptions::Check() const {
  if (pyramid_levels < 1 || pyramid_levels > 8) return "pyramid_levels must be in 1..8";
  if (template_radius_px < 2 || template_radius_px > 20) return "template_radius_px must be in 2..20";
  if (!(min_depth_m > 0 && max_depth_m > min_depth_m)) {
    return "depth range must satisfy 0 < min_depth_m < max_depth_m";
  }
  if (!(prior_margin_px >= 0)) return "prior_margin_px must be >= 0";
  if (candidates < 1 || refine_radius_px < 1) return "candidates and refine_radius_px must be >= 1";
  if (!(max_ambiguity > 0 && max_ambiguity <= 1)) return "max_ambiguity must be in (0, 1]";
  if (!(max_position_std_px > 0)) return "max_position_std_px must be > 0";
  if (neighbours < 0) return "neighbours must be >= 0 (0 = no neighbour check)";
  if (affine_radius_px < 3 || affine_radius_px > 25) return "affine_radius_px must be in 3..25";
  return "";
}

MatchingImages PrepareMatching(const cv::Mat& image0, const cv::Mat& image1,
                               const MatchingOptions& options) {
  CV_Assert(image0.type() == CV_32FC1 && image1.type() == CV_32FC1);
  MatchingImages images;
  cv::buildPyramid(image0, images.pyramid0, options.pyramid_levels - 1);
  cv::buildPyramid(image1, images.pyramid1, options.pyramid_levels - 1);
  if (options.affine_refinement) images.target1 = AffineMatchTarget(image1);
  return images;
}

std::vector<Match> MatchFeatures(const cv::Mat& image0, const cv::Mat& image1,
                                 const std::vector<Feature>& features,
                                 const PinholeCamera& camera,
                                 const Eigen::Isometry3d& prior_T_cam0_cam1,
                                 const MatchingOptions& options, MatchingStats* stats) {
  return MatchFeatures(PrepareMatching(image0, image1, options), features, camera,
                       prior_T_cam0_cam1, options, stats);
}

namespace {

// What MatchOne found for one feature.
enum class FeatureMatch { kNotSearched, kNoMatch, kMatched };

// One feature of image 0 into image 1: SAD over the region the prior predicts for depths in
// [min, max] at the coarsest level, each candidate refined level by level, the best one's
// sub-pixel position and precision, then the affine fit.
FeatureMatch MatchOne(const MatchingImages& images, const Feature& feature, const PinholeCamera& camera,
                      const Eigen::Isometry3d& cam1_from_cam0, const MatchingOptions& options, Match* out) {
  const std::vector<cv::Mat>&pyramid0 = images.pyramid0, &pyramid1 = images.pyramid1;
  const cv::Mat& image0 = pyramid0[0];
  const cv::Mat& target1 = images.target1;
  const int top = static_cast<int>(pyramid0.size()) - 1;
  const int r = options.template_radius_px;
  const cv::Point2f& x0 = feature.position;
  // The segment the prior predicts for depths in [min, max], plus a margin.
  Eigen::Vector2d near_point, far_point;
  const bool near_ok = ProjectAtDepth(camera, cam1_from_cam0, x0, options.min_depth_m, &near_point);
  const bool far_ok = ProjectAtDepth(camera, cam1_from_cam0, x0, options.max_depth_m, &far_point);
  if (!near_ok && !far_ok) return FeatureMatch::kNotSearched;
  if (!near_ok) near_point = far_point;
  if (!far_ok) far_point = near_point;
  const double margin = options.prior_margin_px;
  const double x_low = std::max(0.0, std::min(near_point.x(), far_point.x()) - margin);
  const double x_high = std::min(camera.width - 1.0, std::max(near_point.x(), far_point.x()) + margin);
  const double y_low = std::max(0.0, std::min(near_point.y(), far_point.y()) - margin);
  const double y_high = std::min(camera.height - 1.0, std::max(near_point.y(), far_point.y()) + margin);
  if (x_low > x_high || y_low > y_high) return FeatureMatch::kNotSearched;
  // Coarsest level: SAD over the whole predicted region.
  const double scale = 1 << top;
  const cv::Point template_top(cvRound(x0.x / scale), cvRound(x0.y / scale));
  const cv::Point origin(static_cast<int>(std::floor(x_low / scale)),
                         static_cast<int>(std::floor(y_low / scale)));
  const cv::Point end(static_cast<int>(std::ceil(x_high / scale)),
                      static_cast<int>(std::ceil(y_high / scale)));
  cv::Mat sad(end.y - origin.y + 1, end.x - origin.x + 1, CV_32F);
  for (int y = 0; y < sad.rows; ++y) {
    for (int x = 0; x < sad.cols; ++x) {
      sad.at<float>(y, x) = Sad(pyramid0[top], template_top.x, template_top.y, pyramid1[top],
                                origin.x + x, origin.y + y, r);
    }
  }
  std::vector<Candidate> candidates = LocalMinima(sad, origin, options.candidates);
  if (candidates.empty()) return FeatureMatch::kNoMatch;
  // Refine every candidate level by level; keep the best two at full resolution.
  float best = std::numeric_limits<float>::infinity(), second = best;
  cv::Point best_position;
  for (Candidate candidate : candidates) {
    cv::Mat window;
    for (int level = top - 1; level >= 0; --level) {
      const double level_scale = 1 << level;
      const cv::Point t(cvRound(x0.x / level_scale), cvRound(x0.y / level_scale));
      const cv::Point centre = candidate.position * 2;
      const int radius = options.refine_radius_px;
      window.create(2 * radius + 1, 2 * radius + 1, CV_32F);
      Candidate refined{centre, std::numeric_limits<float>::infinity()};
      for (int dy = -radius; dy <= radius; ++dy) {
        for (int dx = -radius; dx <= radius; ++dx) {
          const float value = Sad(pyramid0[level], t.x, t.y, pyramid1[level], centre.x + dx,
                                  centre.y + dy, r);
          window.at<float>(dy + radius, dx + radius) = value;
          if (value < refined.sad) refined = {centre + cv::Point(dx, dy), value};
        }
      }
      candidate = refined;
    }
    if (candidate.sad < best) {
      second = best;
      best = candidate.sad;
      best_position = candidate.position;
    } else if (candidate.sad < second) {
      second = candidate.sad;
    }
  }
  if (!std::isfinite(best)) return FeatureMatch::kNoMatch;
  // Subpixel: parabola through the neighbours; std from the curvature of the score.
  auto score = [&](int dx, int dy) {
    const float value = Sad(pyramid0[0], cvRound(x0.x), cvRound(x0.y), pyramid1[0],
                            best_position.x + dx, best_position.y + dy, r);
    return static_cast<double>(value);
  };
  const double s0 = best, sxm = score(-1, 0), sxp = score(1, 0), sym = score(0, -1),
               syp = score(0, 1);
  if (!std::isfinite(sxm + sxp + sym + syp)) return FeatureMatch::kNoMatch;
  const double ax = 0.5 * (sxm + sxp - 2 * s0), ay = 0.5 * (sym + syp - 2 * s0);
  if (ax <= 1e-6 || ay <= 1e-6) return FeatureMatch::kNoMatch;
  const double offset_x = std::clamp((sxm - sxp) / (4 * ax), -0.5, 0.5);
  const double offset_y = std::clamp((sym - syp) / (4 * ay), -0.5, 0.5);
  Match match;
  match.position0 = cv::Point2f(static_cast<float>(cvRound(x0.x)), static_cast<float>(cvRound(x0.y)));
  match.position1 = cv::Point2f(static_cast<float>(best_position.x + offset_x),
                                static_cast<float>(best_position.y + offset_y));
  match.sad = best;
  match.ambiguity = std::isfinite(second) && second > 0 ? best / second : 0.0f;
  // Position std of a template of N pixels: residual level over the score's rise per px,
  // averaged over the template (s0 / (a sqrt N)); large where the minimum is flat.
  const double pixels = (2.0 * r + 1) * (2.0 * r + 1);
  match.position_std =
      static_cast<float>(std::max(s0, 0.5) / (std::min(ax, ay) * std::sqrt(pixels)));
  if (options.affine_refinement) {
    const cv::Point c0(cvRound(x0.x), cvRound(x0.y));
    const int ar = options.affine_radius_px;
    if (c0.x - ar < 0 || c0.y - ar < 0 || c0.x + ar >= image0.cols || c0.y + ar >= image0.rows) {
      return FeatureMatch::kNoMatch;
    }
    cv::Point2d t(match.position1.x, match.position1.y);
    double std_px = 0.0;
    double affine[4] = {1, 0, 0, 1};
    Eigen::Matrix2d covariance;
    if (!RefineAffineMatch(image0, target1, c0, ar, affine, &t, &std_px, &covariance)) return FeatureMatch::kNoMatch;
    match.position1 = cv::Point2f(static_cast<float>(t.x), static_cast<float>(t.y));
    match.position_std = static_cast<float>(std_px);
    match.covariance_xx = static_cast<float>(covariance(0, 0));
    match.covariance_xy = static_cast<float>(covariance(0, 1));
    match.covariance_yy = static_cast<float>(covariance(1, 1));
  }
  *out = match;
  return FeatureMatch::kMatched;
}

// The matches whose disparity agrees with the median of their nearest matches'.
std::vector<Match> CoherentWithNeighbours(const std::vector<Match>& matches, const MatchingOptions& options) {
  std::vector<Match> kept;
  for (size_t i = 0; i < matches.size(); ++i) {
    std::vector<std::pair<float, size_t>> by_distance;
    for (size_t j = 0; j < matches.size(); ++j) {
      if (j == i) continue;
      const cv::Point2f d = matches[j].position0 - matches[i].position0;
      by_distance.emplace_back(d.dot(d), j);
    }
    std::partial_sort(by_distance.begin(), by_distance.begin() + options.neighbours,
                      by_distance.end());
    std::vector<float> dx, dy;
    for (int k = 0; k < options.neighbours; ++k) {
      const Match& other = matches[by_distance[k].second];
      dx.push_back(other.position1.x - other.position0.x);
      dy.push_back(other.position1.y - other.position0.y);
    }
    std::nth_element(dx.begin(), dx.begin() + dx.size() / 2, dx.end());
    std::nth_element(dy.begin(), dy.begin() + dy.size() / 2, dy.end());
    const float own_dx = matches[i].position1.x - matches[i].position0.x;
    const float own_dy = matches[i].position1.y - matches[i].position0.y;
    const float median_dx = dx[dx.size() / 2], median_dy = dy[dy.size() / 2];
    // Wide baselines see neighbours at other depths: allow a fraction of the disparity.
    const double allowed = options.max_neighbour_deviation_px +
                           options.max_neighbour_deviation_ratio * std::hypot(median_dx, median_dy);
    if (std::abs(own_dx - median_dx) <= allowed && std::abs(own_dy - median_dy) <= allowed) {
      kept.push_back(matches[i]);
    }
  }
  return kept;
}

}  // namespace

std::vector<Match> MatchFeatures(const MatchingImages& images, const std::vector<Feature>& features,
                                 const PinholeCamera& camera,
                                 const Eigen::Isometry3d& prior_T_cam0_cam1,
                                 const MatchingOptions& options, MatchingStats* stats) {
  CV_Assert(static_cast<int>(images.pyramid0.size()) == options.pyramid_levels &&
            images.pyramid1.size() == images.pyramid0.size() &&
            (!options.affine_refinement || !images.target1.empty()));
  MatchingStats local;
  MatchingStats& s = stats != nullptr ? *stats : local;
  s = MatchingStats();
  s.features = static_cast<int>(features.size());
  const Eigen::Isometry3d cam1_from_cam0 = prior_T_cam0_cam1.inverse();

  std::vector<Match> raw(features.size());
  std::vector<char> found(features.size(), 0);
  std::vector<char> searched(features.size(), 0);
  cv::parallel_for_(cv::Range(0, static_cast<int>(features.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      const FeatureMatch outcome = MatchOne(images, features[i], camera, cam1_from_cam0, options, &raw[i]);
      searched[i] = outcome != FeatureMatch::kNotSearched;
      found[i] = outcome == FeatureMatch::kMatched;
    }
  });

  std::vector<Match> matches;
  for (size_t i = 0; i < raw.size(); ++i) {
    s.searched += searched[i];
    if (!found[i]) continue;
    ++s.matched;
    if (raw[i].ambiguity > options.max_ambiguity) continue;
    ++s.after_ambiguity;
    if (raw[i].position_std > options.max_position_std_px) continue;
    ++s.after_position_std;
    matches.push_back(raw[i]);
  }
  // Neighbour check: a match's disparity must agree with the median of its nearest matches.
  if (options.neighbours > 0 && static_cast<int>(matches.size()) > options.neighbours) {
    matches = CoherentWithNeighbours(matches, options);
  }
  s.after_neighbours = static_cast<int>(matches.size());
  return matches;
}

}  // namespace wide_baseline_stereo
