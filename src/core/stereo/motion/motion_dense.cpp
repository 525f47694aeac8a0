// The second motion refinement on dense correspondences (DenseRefinementOptions).
#include "wide_baseline_stereo/stereo/dense/dense_matching.h"
#include "wide_baseline_stereo/stereo/motion/motion_refinement.h"
#include "wide_baseline_stereo/stereo/geometry/rectification.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>

namespace wide_baseline_stereo {
namespace {

double SecondsSince(const std::chrono::steady_clock::time_point& start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Where pixel `p` of the left camera lands in the right camera, through the rectification and a
// disparity map of the left rectified view at pyramid `level`; false where it has no disparity.
struct SeedMap {
  const Rectification* rectification;
  Eigen::Matrix3d right_from_rectified;  // inverse of the right view's homography
  cv::Mat disparity;                     // CV_32F, NaN undefined, at `level`
  int level = 0;

  bool Map(const Eigen::Vector2d& p, Eigen::Vector2d* right) const {
    const Eigen::Vector3d r = rectification->homography[0] * Eigen::Vector3d(p.x(), p.y(), 1.0);
    if (!(r.z() > 0)) return false;
    const double scale = 1 << level;
    // Pixel centres: x_level = (x + 0.5) / 2^level - 0.5.
    const int u = static_cast<int>(std::lround((r.x() / r.z() + 0.5) / scale - 0.5));
    const int v = static_cast<int>(std::lround((r.y() / r.z() + 0.5) / scale - 0.5));
    if (u < 0 || v < 0 || u >= disparity.cols || v >= disparity.rows) return false;
    // The nearest defined disparity within 2 px at this level: the seed only needs to fall in
    // the affine fit's basin, and sgbm leaves holes at weak texture.
    float d = disparity.at<float>(v, u);
    for (int ring = 1; ring <= 2 && !std::isfinite(d); ++ring) {
      for (int dv = -ring; dv <= ring && !std::isfinite(d); ++dv) {
        for (int du = -ring; du <= ring && !std::isfinite(d); ++du) {
          const int uu = u + du, vv = v + dv;
          if (uu >= 0 && vv >= 0 && uu < disparity.cols && vv < disparity.rows)
            d = disparity.at<float>(vv, uu);
        }
      }
    }
    if (!std::isfinite(d)) return false;
    const Eigen::Vector3d q =
        right_from_rectified * Eigen::Vector3d(r.x() / r.z() - d * scale, r.y() / r.z(), 1.0);
    if (!(q.z() > 0)) return false;
    *right = q.head<2>() / q.z();
    return true;
  }
};

// What does not change with the motion, for one choice of the left camera: the pixels, the
// right image with its gradients and each pixel's last fit.
struct DenseSide {
  bool ready = false;
  std::vector<Feature> pixels;
  cv::Mat target;            // AffineMatchTarget of the right image
  std::vector<char> fitted;  // the last fit converged (precise enough or not)
  std::vector<Match> fit;    // its correspondence, as a match of this side's left camera
};

// Pixels of the left camera spread over the whole image, the corners included, and the right
// image's affine target: found once per choice of the left camera (they do not depend on the
// motion).
void PrepareDenseSide(const cv::Mat& left_image, const cv::Mat& right_image, const cv::Mat& ready_target,
                      const MotionOptions& options, DenseSide* side, bool tracking = false) {
  const DenseRefinementOptions& dense = options.dense_refinement;
  ForstnerOptions forstner = options.forstner;
  forstner.grid_columns = tracking ? dense.lk_grid_columns : dense.grid_columns;
  forstner.grid_rows = tracking ? dense.lk_grid_rows : dense.grid_rows;
  forstner.max_features = tracking ? dense.lk_grid_columns * dense.lk_grid_rows : dense.max_correspondences;
  forstner.min_strength = dense.min_strength;
  forstner.min_roundness = dense.min_roundness;
  forstner.border_px = std::max(forstner.border_px, options.matching.affine_radius_px + 2);
  side->pixels = DetectForstner(left_image, forstner);
  if (!tracking) side->target = !ready_target.empty() ? ready_target : AffineMatchTarget(right_image);
  side->fitted.assign(side->pixels.size(), 0);
  side->fit.assign(side->pixels.size(), Match());
  side->ready = true;
}

// Each of `side`'s pixels in x and y between the original images, from the seed's position and
// shear: an affine fit where the last one does not still stand. The fits are kept in `side` for
// the next iteration; what is precise enough is returned, with the counts per stage.
std::vector<Match> FitDenseCorrespondences(const SeedMap& seeds, int left, const cv::Mat& left_image, int radius,
                                           const DenseRefinementOptions& dense, DenseSide* side,
                                           MatchingStats* stats) {
  const std::vector<Feature>& pixels = side->pixels;
  std::vector<Match> found(pixels.size());
  // How far each pixel got: 1 seeded, 2 fitted, 3 precise enough (a match).
  std::vector<char> stage(pixels.size(), 0);
  cv::parallel_for_(cv::Range(0, static_cast<int>(pixels.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      const Eigen::Vector2d p(pixels[i].position.x, pixels[i].position.y);
      Eigen::Vector2d centre, x_plus, x_minus, y_plus, y_minus;
      if (!seeds.Map(p, &centre)) continue;
      stage[i] = 1;
      // A fit converges to the same point from anywhere in its basin: where the last one
      // lies within the fit's 2 px of the new seed, it stands (and so does its precision).
      if (side->fitted[i]) {
        const Match& last = side->fit[i];
        const cv::Point2f in_right = left == 0 ? last.position1 : last.position0;
        if (std::hypot(in_right.x - centre.x(), in_right.y - centre.y()) <= 2.0) {
          stage[i] = 2;
          if (!(last.position_std <= dense.max_position_std_px)) continue;
          found[i] = last;
          stage[i] = 3;
          continue;
        }
      }
      // The local warp from the disparity 4 px either side; flat where a neighbour has none.
      const double step = 4.0;
      double affine[4] = {1, 0, 0, 1};
      if (seeds.Map(p + Eigen::Vector2d(step, 0), &x_plus) &&
          seeds.Map(p - Eigen::Vector2d(step, 0), &x_minus) &&
          seeds.Map(p + Eigen::Vector2d(0, step), &y_plus) &&
          seeds.Map(p - Eigen::Vector2d(0, step), &y_minus)) {
        const Eigen::Vector2d along_x = (x_plus - x_minus) / (2 * step),
                              along_y = (y_plus - y_minus) / (2 * step);
        affine[0] = along_x.x();
        affine[1] = along_y.x();
        affine[2] = along_x.y();
        affine[3] = along_y.y();
      }
      cv::Point2d t(centre.x(), centre.y());
      double std_px = 0;
      const cv::Point c0(cvRound(p.x()), cvRound(p.y()));
      side->fitted[i] = 0;
      Eigen::Matrix2d covariance;
      if (!RefineAffineMatch(left_image, side->target, c0, radius, affine, &t, &std_px, &covariance)) continue;
      stage[i] = 2;
      const cv::Point2f in_left(static_cast<float>(c0.x), static_cast<float>(c0.y));
      const cv::Point2f in_right(static_cast<float>(t.x), static_cast<float>(t.y));
      Match& fit = side->fit[i];
      fit.position0 = left == 0 ? in_left : in_right;
      fit.position1 = left == 0 ? in_right : in_left;
      fit.position_std = static_cast<float>(std_px);
      // The bundle's residual lies in camera 1: where the fit ran in camera 0 (camera 1 on the
      // left), its error reaches camera 1 through the inverse of the fit's warp.
      Eigen::Matrix2d warp;
      warp << affine[0], affine[1], affine[2], affine[3];
      const Eigen::Matrix2d in_camera1 =
          left == 0 ? covariance : Eigen::Matrix2d(warp.inverse() * covariance * warp.inverse().transpose());
      fit.covariance_xx = static_cast<float>(in_camera1(0, 0));
      fit.covariance_xy = static_cast<float>(in_camera1(0, 1));
      fit.covariance_yy = static_cast<float>(in_camera1(1, 1));
      side->fitted[i] = 1;
      if (!(std_px <= dense.max_position_std_px)) continue;
      found[i] = fit;
      stage[i] = 3;
    }
  });
  std::vector<Match> matches;
  *stats = MatchingStats();
  stats->features = static_cast<int>(pixels.size());
  for (size_t i = 0; i < found.size(); ++i) {
    stats->searched += stage[i] >= 1;
    stats->matched += stage[i] >= 2;
    if (stage[i] == 3) matches.push_back(found[i]);
  }
  // No ambiguity or neighbour test here: the seed decides where to look.
  stats->after_ambiguity = stats->matched;
  stats->after_position_std = stats->after_neighbours =
      static_cast<int>(matches.size());
  return matches;
}

// Camera 0's pixels at infinite depth in camera 1: Lucas-Kanade's start on far terrain.
Eigen::Matrix3d AtInfinity(const PinholeCamera& camera, const Eigen::Isometry3d& T_cam0_cam1) {
  const Eigen::Matrix3d K = camera.K();
  return K * T_cam0_cam1.rotation().transpose() * K.inverse();
}

// The high-passed image as 8 bits for OpenCV's tracker: gain removed with the slow illumination,
// scaled so that the quantisation stays well below the sensor noise.
cv::Mat TrackingImage(const cv::Mat& high_passed, double gain) {
  cv::Mat out;
  high_passed.convertTo(out, CV_8U, gain, 128);
  return out;
}

// The median of the matches' parallax: where image 1 holds them against where `at_infinity`
// puts them, per axis.
Eigen::Vector2d MedianParallax(const std::vector<Match>& matches, const Eigen::Matrix3d& at_infinity) {
  std::vector<double> x, y;
  for (const Match& match : matches) {
    const Eigen::Vector3d q = at_infinity * Eigen::Vector3d(match.position0.x, match.position0.y, 1.0);
    if (!(q.z() > 0)) continue;
    x.push_back(match.position1.x - q.x() / q.z());
    y.push_back(match.position1.y - q.y() / q.z());
  }
  if (x.empty()) return Eigen::Vector2d(NAN, NAN);
  auto median = [](std::vector<double>& v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  return Eigen::Vector2d(median(x), median(y));
}

// `pixels` of image 0 tracked into image 1 by OpenCV's pyramidal Lucas-Kanade, started where
// `at_infinity` puts them, shifted by the first solution's median `parallax`; kept where
// tracking back returns within lk_max_round_trip_px. Translation in a symmetric window carries
// no systematic vertical error on far terrain (a probe against the simulator's depth), where the
// affine fit's shear, seeded through a low-resolution disparity, does.
std::vector<Match> TrackCorrespondences(const std::vector<Feature>& pixels, const cv::Mat& track0,
                                        const cv::Mat& track1, const Eigen::Matrix3d& at_infinity,
                                        const Eigen::Vector2d& parallax, const DenseRefinementOptions& dense,
                                        MatchingStats* stats) {
  std::vector<cv::Point2f> from, to;
  for (const Feature& pixel : pixels) {
    const Eigen::Vector3d q = at_infinity * Eigen::Vector3d(pixel.position.x, pixel.position.y, 1.0);
    if (!(q.z() > 0)) continue;
    from.push_back(pixel.position);
    to.emplace_back(static_cast<float>(q.x() / q.z() + parallax.x()), static_cast<float>(q.y() / q.z() + parallax.y()));
  }
  *stats = MatchingStats();
  stats->features = static_cast<int>(pixels.size());
  stats->searched = static_cast<int>(from.size());
  std::vector<Match> matches;
  if (from.empty()) return matches;
  const cv::Size window(dense.lk_window_px, dense.lk_window_px);
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 1e-4);
  std::vector<unsigned char> forward_ok, backward_ok;
  std::vector<float> forward_error, backward_error;
  cv::calcOpticalFlowPyrLK(track0, track1, from, to, forward_ok, forward_error, window, dense.lk_levels,
                           criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
  std::vector<cv::Point2f> back = from;
  // The way back starts where the way there began, so it needs no coarse search
  // (lk_backward_levels).
  cv::calcOpticalFlowPyrLK(track1, track0, to, back, backward_ok, backward_error, window,
                           std::min(dense.lk_levels, dense.lk_backward_levels), criteria,
                           cv::OPTFLOW_USE_INITIAL_FLOW);
  for (size_t i = 0; i < from.size(); ++i) {
    if (!forward_ok[i] || !backward_ok[i]) continue;
    ++stats->matched;
    const double round_trip = std::hypot(back[i].x - from[i].x, back[i].y - from[i].y);
    if (!(round_trip <= dense.lk_max_round_trip_px)) continue;
    Match match;
    match.position0 = from[i];
    match.position1 = to[i];
    match.sad = forward_error[i];
    match.position_std = static_cast<float>(round_trip / 2);  // each way errs independently
    matches.push_back(match);
  }
  stats->after_ambiguity = stats->matched;
  stats->after_position_std = stats->after_neighbours = static_cast<int>(matches.size());
  return matches;
}

}  // namespace

std::vector<Match> RefitTrackedCorrespondences(const cv::Mat& image0, const cv::Mat& image1,
                                               const DenseRefinementOptions& dense, const std::vector<Match>& tracked) {
  CV_Assert(image0.type() == CV_32FC1 && image1.type() == CV_32FC1 && dense.lk_affine_radius_px > 0);
  const int radius = dense.lk_affine_radius_px;
  const cv::Mat target1 = AffineMatchTarget(image1);
  std::vector<Match> refitted;
  refitted.reserve(tracked.size());
  for (const Match& match : tracked) {
    const cv::Point c0(cvRound(match.position0.x), cvRound(match.position0.y));
    if (c0.x < radius || c0.y < radius || c0.x >= image0.cols - radius || c0.y >= image0.rows - radius) continue;
    double affine[4] = {1, 0, 0, 1};
    const cv::Point2d start(match.position1.x + (c0.x - match.position0.x), match.position1.y + (c0.y - match.position0.y));
    cv::Point2d t = start;
    double std_px = 0;
    Eigen::Matrix2d covariance;
    if (!RefineAffineMatch(image0, target1, c0, radius, affine, &t, &std_px, &covariance)) continue;
    if (!(std::hypot(t.x - start.x, t.y - start.y) <= dense.lk_affine_max_shift_px)) continue;
    Match fit = match;
    fit.position0 = cv::Point2f(static_cast<float>(c0.x), static_cast<float>(c0.y));
    fit.position1 = cv::Point2f(static_cast<float>(t.x), static_cast<float>(t.y));
    // The fit's own precision replaces the tracker's round trip (the bundle's weights read it
    // where bundle.weight_by_position_std is set); the fit ran in camera 0, so its covariance of
    // t is camera 1's.
    fit.position_std = static_cast<float>(std_px);
    fit.covariance_xx = static_cast<float>(covariance(0, 0));
    fit.covariance_xy = static_cast<float>(covariance(0, 1));
    fit.covariance_yy = static_cast<float>(covariance(1, 1));
    refitted.push_back(fit);
  }
  return refitted;
}

namespace {

// `next`, the bundle on `count` dense correspondences, becomes the solution; the sparse stage's
// own diagnostics and both stages' timings stay.
void AdoptDenseSolution(const MotionResult& next, int count, int iterations, double change, MotionResult* best) {
  MotionDiagnostics merged = best->diagnostics;
  merged.ransac_inliers = next.diagnostics.ransac_inliers;
  merged.bundle_inliers = next.diagnostics.bundle_inliers;
  merged.rms_residual_px = next.diagnostics.rms_residual_px;
  merged.iterations += next.diagnostics.iterations;
  merged.converged = next.diagnostics.converged;
  merged.covariance_valid = next.diagnostics.covariance_valid;
  merged.dense_iterations = iterations;
  merged.dense_correspondences = count;
  merged.dense_rotation_change_deg = change;
  merged.dense_failure.clear();
  best->T_cam0_cam1 = next.T_cam0_cam1;
  best->covariance = next.covariance;
  best->matches = next.matches;
  best->diagnostics = merged;
}

// The narrow lens's refinement: camera 0's pixels tracked once into camera 1 (the tracker's
// result does not depend on its start within its basin, so there is nothing to iterate), and
// the bundle re-run on them from the first solution.
MotionResult RefineMotionTracked(const cv::Mat& image0, const cv::Mat& image1, const PinholeCamera& camera,
                                 const Eigen::Isometry3d& prior_T_cam0_cam1, const MotionResult& first,
                                 const MotionOptions& options) {
  MotionResult best = first;
  const DenseRefinementOptions& dense = options.dense_refinement;
  MotionDiagnostics& d = best.diagnostics;
  // Tracking starts from one parallax for every pixel: that suits a far scene (a ridge, a
  // horizon), not near ground whose parallax spans hundreds of px.
  const Eigen::Matrix3d at_infinity = AtInfinity(camera, first.T_cam0_cam1);
  const Eigen::Vector2d parallax = MedianParallax(first.matches, at_infinity);
  if (!(parallax.norm() <= dense.lk_max_parallax_px)) {
    d.dense_failure = "a near scene for tracking: the matches' median parallax " + std::to_string(parallax.norm()) +
                      " px exceeds lk_max_parallax_px " + std::to_string(dense.lk_max_parallax_px) +
                      ", the sparse solution stands";
    return best;
  }
  auto start = std::chrono::steady_clock::now();
  DenseSide side;
  PrepareDenseSide(image0, cv::Mat(), cv::Mat(), options, &side, /*tracking=*/true);
  const cv::Mat track0 = TrackingImage(image0, dense.lk_high_pass_gain);
  const cv::Mat track1 = TrackingImage(image1, dense.lk_high_pass_gain);
  d.seconds_dense_features += SecondsSince(start);
  start = std::chrono::steady_clock::now();
  std::vector<Match> matches =
      TrackCorrespondences(side.pixels, track0, track1, at_infinity, parallax, dense, &d.dense_matching);
  if (dense.lk_affine_radius_px > 0) matches = RefitTrackedCorrespondences(image0, image1, dense, matches);
  d.seconds_dense_matching += SecondsSince(start);
  if (matches.size() <= first.matches.size()) {
    d.dense_failure = "only " + std::to_string(matches.size()) + " tracked correspondences, no more than the " +
                      std::to_string(first.matches.size()) + " sparse ones";
    return best;
  }
  start = std::chrono::steady_clock::now();
  const MotionResult next =
      RefineFromTrackedMatches(matches, camera, prior_T_cam0_cam1, options, first.T_cam0_cam1);
  d.seconds_dense_bundle += SecondsSince(start);
  if (!next.ok) {
    d.dense_failure = "the tracked bundle failed: " + next.diagnostics.failure;
    return best;
  }
  AdoptDenseSolution(next, static_cast<int>(matches.size()), 1,
                     RotationErrorDeg(next.T_cam0_cam1, first.T_cam0_cam1), &best);
  best.diagnostics.dense_matcher = "lucas_kanade";
  return best;
}

}  // namespace

MotionOptions DenseBundleOptions(const MotionOptions& options, const std::string& matcher) {
  // Neighbouring dense correspondences share texture: their errors are more correlated than
  // the sparse corners', so the covariance has its own factor.
  MotionOptions dense_bundle_options = options;
  if (matcher == "affine") {
    dense_bundle_options.bundle.covariance_scale = options.dense_refinement.covariance_scale;
    if (options.dense_refinement.loss_scale_px > 0)
      dense_bundle_options.bundle.loss_scale_px = options.dense_refinement.loss_scale_px;
    if (options.dense_refinement.weight_by_fit_covariance) {
      dense_bundle_options.bundle.weight_by_position_std = true;
      dense_bundle_options.bundle.weight_by_position_shape = true;
    }
  } else if (matcher == "lucas_kanade") {
    dense_bundle_options.bundle.covariance_scale = options.dense_refinement.lk_covariance_scale;
    dense_bundle_options.bundle.common_vertical_std_px = options.dense_refinement.lk_common_vertical_std_px;
    dense_bundle_options.bundle.direction_covariance_scale = options.dense_refinement.lk_direction_covariance_scale;
  }
  return dense_bundle_options;
}

MotionResult RefineFromTrackedMatches(const std::vector<Match>& matches, const PinholeCamera& camera,
                                     const Eigen::Isometry3d& prior_T_cam0_cam1, const MotionOptions& options,
                                     const Eigen::Isometry3d& start_T_cam0_cam1) {
  const MotionOptions bundle_options = DenseBundleOptions(options, "lucas_kanade");
  // Least squares first; then a Cauchy scale near its residuals (lk_loss_scale_ratio), from its
  // solution: started at the sparse solution, where the residuals are larger, 2 of 60 pairs did
  // not converge in 50 iterations. The least-squares solution stands if the robust one fails, and
  // below lk_loss_min_correspondences: a tail is a tail among many; among few the larger
  // residuals are the near ground that places the motion (a 320x240 mars_yard pair's 173: 0.02
  // -> 0.16 deg; the robust shift, 1.8 of the least-squares sigma, is no test: desert_ridge's
  // pairs shift by 0.03-2.2 of theirs).
  MotionResult next =
      RefineFromMatches(matches, camera, prior_T_cam0_cam1, bundle_options, &start_T_cam0_cam1);
  if (next.ok && options.dense_refinement.lk_loss_scale_ratio > 0 && next.diagnostics.rms_residual_px > 0 &&
      static_cast<int>(matches.size()) >= options.dense_refinement.lk_loss_min_correspondences) {
    MotionOptions robust_options = bundle_options;
    robust_options.bundle.loss_scale_px = options.dense_refinement.lk_loss_scale_ratio * next.diagnostics.rms_residual_px;
    robust_options.bundle.loss = "cauchy";
    robust_options.bundle.sandwich_unit_residual = true;
    const Eigen::Isometry3d least_squares_T = next.T_cam0_cam1;
    MotionResult robust =
        RefineFromMatches(matches, camera, prior_T_cam0_cam1, robust_options, &least_squares_T);
    if (robust.ok) next = std::move(robust);
  }
  return next;
}

MotionResult RefineMotionDense(const cv::Mat& gray0, const cv::Mat& gray1, const cv::Mat& image0,
                               const cv::Mat& image1, const PinholeCamera& camera,
                               const Eigen::Isometry3d& prior_T_cam0_cam1,
                               const MotionResult& first, const MotionOptions& options,
                               const cv::Mat& target1) {
  MotionResult best = first;
  if (!first.ok) return best;
  const DenseRefinementOptions& dense = options.dense_refinement;
  const MotionOptions dense_bundle_options = DenseBundleOptions(options, "affine");
  MotionDiagnostics& d = best.diagnostics;
  const int radius = options.matching.affine_radius_px;
  const double leverage = 0.25 * camera.width * camera.height / camera.fx;
  if (dense.matcher == "lucas_kanade" || (dense.matcher == "auto" && leverage < dense.lk_max_corner_leverage_px)) {
    return RefineMotionTracked(image0, image1, camera, prior_T_cam0_cam1, first, options);
  }
  if (dense.matcher == "auto" && leverage < dense.min_corner_leverage_px) {
    d.dense_failure = "a narrow field of view: yaw leverage " + std::to_string(leverage) + " < " +
                      std::to_string(dense.min_corner_leverage_px) +
                      " px/rad, the sparse solution stands";
    return best;
  }

  Eigen::Isometry3d current = first.T_cam0_cam1;
  DenseSide sides[2];
  for (int iteration = 0; iteration < dense.max_iterations; ++iteration) {
    // Seeds: the pair rectified with the current solution, and a quick disparity at low resolution.
    auto start = std::chrono::steady_clock::now();
    RectifyOptions rectify_options;
    rectify_options.min_overlap = 0.05;
    const Rectification rectification = Rectify(camera, {}, current, rectify_options);
    if (!rectification.ok) {
      d.dense_failure = "cannot rectify for seeding: " + rectification.refusal;
      break;
    }
    const int left = rectification.swapped ? 1 : 0;
    const cv::Mat& left_gray = left == 0 ? gray0 : gray1;
    const cv::Mat& right_gray = left == 0 ? gray1 : gray0;
    cv::Mat left_rect = RemapView(rectification, 0, left_gray);
    cv::Mat right_rect = RemapView(rectification, 1, right_gray);
    for (int level = 0; level < dense.seed_pyramid_level; ++level) {
      cv::pyrDown(left_rect, left_rect);
      cv::pyrDown(right_rect, right_rect);
    }
    const double scale = 1 << dense.seed_pyramid_level;
    const double fB = rectification.K_rectified(0, 0) * rectification.baseline_m / scale;
    DenseMatchOptions seed_options;
    seed_options.algorithm = "sgbm";
    seed_options.min_disparity = 0;
    seed_options.num_disparities = std::max(
        16, std::min(left_rect.cols / 2, static_cast<int>(std::ceil(fB / dense.seed_min_depth_m))));
    // SGBM leaves its leftmost num_disparities columns undefined (half the view at the widest
    // range); seed_whole_width pads both views on the left by that much.
    const int pad = dense.seed_whole_width ? seed_options.num_disparities : 0;
    cv::Mat left_padded, right_padded;
    cv::copyMakeBorder(left_rect, left_padded, 0, 0, pad, 0, cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::copyMakeBorder(right_rect, right_padded, 0, 0, pad, 0, cv::BORDER_CONSTANT, cv::Scalar(0));
    const DisparityResult seed = ComputeDisparity(left_padded, right_padded, seed_options);
    if (!seed.error.empty()) {
      d.dense_failure = "seeding disparity: " + seed.error;
      break;
    }
    const cv::Mat seed_disparity = seed.disparity(cv::Rect(pad, 0, left_rect.cols, left_rect.rows));
    SeedMap seeds{&rectification, rectification.homography[1].inverse(), seed_disparity,
                  dense.seed_pyramid_level};
    d.seconds_dense_seed += SecondsSince(start);

    // Pixels of the left camera spread over the whole image, the corners included; found
    // once per choice of the left camera, since they do not depend on the motion.
    start = std::chrono::steady_clock::now();
    const cv::Mat& left_image = left == 0 ? image0 : image1;
    const cv::Mat& right_image = left == 0 ? image1 : image0;
    DenseSide& side = sides[left];
    if (!side.ready) PrepareDenseSide(left_image, right_image, left == 0 ? target1 : cv::Mat(), options, &side);
    d.seconds_dense_features += SecondsSince(start);

    // Each pixel in x and y between the original images, from the seed's position and shear.
    start = std::chrono::steady_clock::now();
    const std::vector<Match> matches =
        FitDenseCorrespondences(seeds, left, left_image, radius, dense, &side, &d.dense_matching);
    d.seconds_dense_matching += SecondsSince(start);
    if (matches.size() <= first.matches.size()) {
      d.dense_failure = "only " + std::to_string(matches.size()) +
                        " dense correspondences, no more than the " +
                        std::to_string(first.matches.size()) + " sparse ones";
      break;
    }

    start = std::chrono::steady_clock::now();
    MotionResult next =
        RefineFromMatches(matches, camera, prior_T_cam0_cam1, dense_bundle_options, &current);
    d.seconds_dense_bundle += SecondsSince(start);
    if (!next.ok) {
      d.dense_failure = "the dense bundle failed: " + next.diagnostics.failure;
      break;
    }
    const double change = RotationErrorDeg(next.T_cam0_cam1, current);
    current = next.T_cam0_cam1;
    AdoptDenseSolution(next, static_cast<int>(matches.size()), iteration + 1, change, &best);
    best.diagnostics.dense_matcher = "affine";
    if (change < dense.stop_rotation_change_deg) break;
  }
  return best;
}

}  // namespace wide_baseline_stereo
