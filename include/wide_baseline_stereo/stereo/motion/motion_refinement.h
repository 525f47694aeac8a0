#pragma once
// Motion refinement (paper 000, sections 2-3): from an odometry prior to an accurate relative
// pose of two views of one camera.
//   high-pass -> Förstner features in image 0 -> hierarchical SAD matching into image 1, seeded
//   by the prior and a depth range -> pruning (ambiguity, position std, neighbour disparity)
//   -> RANSAC on the essential matrix -> Levenberg-Marquardt (Ceres) over rotation, baseline
//   direction and one inverse depth per feature, robust loss; baseline length from odometry.
// Poses: T_cam0_cam1 is camera 1 in camera 0's optical frame (x right, y down, z forward), m.

#include "wide_baseline_stereo/options_io.h"
#include "wide_baseline_stereo/stereo/geometry/pinhole_camera.h"
#include "wide_baseline_stereo/stereo/geometry/rectification.h"

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <limits>
#include <string>
#include <vector>

namespace wide_baseline_stereo {

struct HighPassOptions {
  double sigma_px = 6.0;  // Gaussian whose blur is subtracted; removes slow illumination changes
  std::vector<OptionField> Fields();
  std::string Check() const;
};
/// CV_8UC1 -> CV_32F: image minus its Gaussian blur.
cv::Mat HighPass(const cv::Mat& gray, const HighPassOptions& options);

struct ForstnerOptions {
  int window_radius_px = 3;     // structure tensor summed over (2r+1)^2
  double min_strength = 1.0;    // w = det N / tr N, (DN/px)^2 of the high-passed image; sensor
                                // noise of 1 DN gives about 0.06
  double min_roundness = 0.5;   // q = 4 det N / (tr N)^2 in [0, 1]
  int max_features = 256;
  int grid_columns = 16;        // the best feature of each grid cell is kept
  int grid_rows = 16;
  int border_px = 24;           // no feature closer to the border (matching templates fit)
  std::vector<OptionField> Fields();
  std::string Check() const;
};

struct Feature {
  cv::Point2f position;  // px
  float strength = 0;
  float roundness = 0;
};
/// Förstner interest points on a CV_32F image, spread over a grid; a featureless image gives none.
std::vector<Feature> DetectForstner(const cv::Mat& image, const ForstnerOptions& options);

struct MatchingOptions {
  int pyramid_levels = 4;        // level 0 is full resolution
  int template_radius_px = 5;    // SAD template (2r+1)^2 at every level
  double min_depth_m = 1.0;      // the depth range that, with the prior, predicts the search
  double max_depth_m = 5000.0;
  double prior_margin_px = 40.0; // full-resolution margin around the predicted segment
  int candidates = 3;            // coarse-level candidates refined down the pyramid
  int refine_radius_px = 2;      // search radius at each finer level
  double max_ambiguity = 0.85;   // drop if best SAD > max_ambiguity * second-best SAD
  double max_position_std_px = 0.3;  // drop if the sub-pixel position is this uncertain
  bool affine_refinement = true; // least-squares affine refinement of the SAD match (sub-pixel,
                                 // robust to foreshortening); its covariance gives the std
  int affine_radius_px = 7;      // template radius of the affine refinement
  int neighbours = 6;            // disparity check against this many nearest matches
  double max_neighbour_deviation_px = 25.0;  // |d - median of neighbours' d| (x and y) may be
  double max_neighbour_deviation_ratio = 0.3;  // this many px plus this fraction of |median d|
  std::vector<OptionField> Fields();
  std::string Check() const;
};

struct Match {
  cv::Point2f position0;
  cv::Point2f position1;
  float sad = 0;           // per-pixel mean absolute difference at full resolution
  float ambiguity = 0;     // best / second-best SAD
  float position_std = 0;  // px
  // position1's error as a 2x2 covariance (xx, xy, yy), px^2, where the fit gives one: texture
  // that varies in one direction (streaks) pins a match across it, not along it. All 0: the
  // error is position_std in every direction.
  float covariance_xx = 0, covariance_xy = 0, covariance_yy = 0;
};

struct MatchingStats {
  int features = 0;
  int searched = 0;          // features whose predicted region lay in image 1
  int matched = 0;
  int after_ambiguity = 0;
  int after_position_std = 0;
  int after_neighbours = 0;
};

/// What MatchFeatures reads of a pair (both high-passed CV_32F), built once for all its rounds:
/// the pyramids (level 0 the images themselves) and, with options.affine_refinement, image 1's
/// AffineMatchTarget (the dense refinement uses it too).
struct MatchingImages {
  std::vector<cv::Mat> pyramid0, pyramid1;
  cv::Mat target1;
};
MatchingImages PrepareMatching(const cv::Mat& image0, const cv::Mat& image1,
                               const MatchingOptions& options);

/// Matches features of image 0 into image 1 around where the prior and the depth range predict
/// them.
std::vector<Match> MatchFeatures(const MatchingImages& images, const std::vector<Feature>& features,
                                 const PinholeCamera& camera,
                                 const Eigen::Isometry3d& prior_T_cam0_cam1,
                                 const MatchingOptions& options, MatchingStats* stats);
/// The same for one round: PrepareMatching, then MatchFeatures.
std::vector<Match> MatchFeatures(const cv::Mat& image0, const cv::Mat& image1,
                                 const std::vector<Feature>& features,
                                 const PinholeCamera& camera,
                                 const Eigen::Isometry3d& prior_T_cam0_cam1,
                                 const MatchingOptions& options, MatchingStats* stats);

/// What RefineAffineMatch samples in the second image: CV_32FC3 of (intensity, Sobel / 8 in x,
/// in y) per pixel, so that one bilinear interpolation of one place serves all three. `image`
/// is CV_32FC1.
cv::Mat AffineMatchTarget(const cv::Mat& image);

/// Gauss-Newton on an affine warp x1 = t + A (x0 - c0) of the (2r+1)^2 template of `image0`
/// around c0 into the second image (forward additive Lucas-Kanade; `image0` CV_32FC1, `target1`
/// from AffineMatchTarget). `affine` (A row-major, 4) and `t` (px) are the start and the
/// result. False if it leaves the image, shears or shrinks implausibly, or moves more than 2 px
/// from the start. `std_px` from the covariance of the translation: sigma_r^2 (J^T J)^-1, the
/// residual's noise alone. It leaves out what the residual cannot show (interpolation and
/// quantisation of a warped image: error / std_px is about 2.8 on the test's synthetic warp), so
/// it is a relative weight; the bundle scales its covariance by the residual it measures.
/// `translation_covariance` (optional): the same covariance of t, px^2, whose larger diagonal
/// std_px is.
bool RefineAffineMatch(const cv::Mat& image0, const cv::Mat& target1, const cv::Point& c0,
                       int radius, double* affine, cv::Point2d* t, double* std_px,
                       Eigen::Matrix2d* translation_covariance = nullptr);

struct RansacOptions {
  bool enabled = true;
  double threshold_px = 1.0;  // Sampson distance threshold
  double confidence = 0.999;
  std::vector<OptionField> Fields();
  std::string Check() const;
};

struct BundleOptions {
  std::string loss = "cauchy";  // cauchy | huber | none
  double loss_scale_px = 4.0;   // deliberately large (paper 000, section 3)
  // The residual of unit weight (the priors' weight, the covariance's scale) in the sandwich form
  // sum(weight w^2 r^2) / sum(w), w = rho'(r^2), instead of sum(weight r^2) / n: right where the
  // loss acts (the tracked bundle's Cauchy scale sets it); the other bundles' covariance_scale
  // and priors were calibrated on the plain form (on for all: mars_yard 0.014 -> 0.018 deg).
  bool sandwich_unit_residual = false;
  // A vertical offset that every match in camera 1 shares, px (0 = none): the residuals cannot
  // show it, since the pitch and the centre's height absorb it, so its share of the motion's
  // error is added to the covariance through the bundle's response to it.
  double common_vertical_std_px = 0.0;
  // The covariance's baseline-direction rows and columns times this (its sigmas times this, the
  // correlations kept; 1 = as solved). The tracked bundle's comes from
  // dense_refinement.lk_direction_covariance_scale.
  double direction_covariance_scale = 1.0;
  int max_iterations = 50;
  double inlier_threshold_px = 2.0;  // residual for counting inliers after the solve
  // The odometry prior as soft constraints (0 = off): weak geometry (short baselines, distant
  // or planar scenes) then falls back on odometry instead of sliding along its ambiguity.
  double prior_rotation_sigma_deg = 0.0;   // off: the data fix rotation well, and a prior
                                           // pulled it 0.1 deg off on distant scenes
  // The odometry's baseline direction in camera 0, sigma = sqrt(s0^2 + (s_per_m B)^2): a heading
  // error that grows by k per metre puts the chord k B / 2 off camera 0's heading (the
  // simulator's 0.3 deg/m: 0.4-0.9 deg over 2.5-5 m pairs, 5 deg over 32 m). Far scenes do not fix
  // the direction: a loose prior let it wander 2 deg at 2.5 m, and a tight one on a 32 m pair
  // held it 3 deg off, and yaw with it. 0 and 0 = off.
  double prior_direction_sigma_deg = 1.0;
  double prior_direction_sigma_deg_per_m = 0.15;
  /// The direction prior's sigma for a baseline of `baseline_m`, deg.
  double PriorDirectionSigmaDeg(double baseline_m) const {
    return std::hypot(prior_direction_sigma_deg, prior_direction_sigma_deg_per_m * baseline_m);
  }
  // Pass 0's residual of unit weight, px, which weighs the priors against the matches until the
  // bundle has measured its own (each later pass uses that of the one before).
  double match_sigma_px = 0.5;
  // Each match weighted by (match_sigma_px / its position std)^2, the std floored at
  // min_position_std_px: precise matches count for more, as their Fisher information says.
  bool weight_by_position_std = false;  // off: measured mixed (better on crater, worse on
                                        // mars_yard and desert_ridge), docs/motion_refinement.md
  double min_position_std_px = 0.03;
  // Each match's residual weighted along the axes of its position's covariance (where the fit
  // gives one) by its smaller std over that axis's: a match on streaks counts across them, not
  // along them, where texture cannot place it. Its scale stays weight_by_position_std's.
  bool weight_by_position_shape = false;
  // Inverse depths may go this far below zero (as a disparity, px): noise puts some distant
  // points "beyond infinity", and a bound at zero would bend the rotation to hold them.
  double max_negative_disparity_px = 2.0;
  // A bundle that did not converge, or whose covariance could not be computed, fails the pair
  // (no cloud from that motion) unless this is false.
  bool require_convergence = true;
  // The covariance's standard deviations times this: the matches are not independent (their
  // errors share texture, foreshortening and the prior's search), so the bundle's own
  // covariance is too small; measured on the simulator (docs/uncertainty.md), not per scene.
  double covariance_scale = 1.4;
  std::vector<OptionField> Fields();
  std::string Check() const;
};

/// The second refinement on dense correspondences: thousands of textured pixels spread over
/// the whole image, each seeded by a quick disparity of the pair rectified with the first
/// solution (position and local shear, so that slanted ground 30-300 m away matches too), then
/// matched in x and y between the original images by affine least squares, and the bundle
/// re-run from the first solution; repeated until the rotation changes by less than
/// stop_rotation_change_deg. Yaw (about the axis perpendicular to the baseline) is seen only
/// through the vertical term delta x y / f; a wide spread of depths keeps it apart from the
/// baseline direction, and its Cramer-Rao bound falls with the square root of the number of
/// correspondences and with their precision.
struct DenseRefinementOptions {
  bool enabled = true;
  // The affine matcher only where yaw has leverage: (width / 2) (height / 2) / f, the vertical
  // shift in px per radian of yaw at the image corner. Matching biases of a fixed size in px cost
  // yaw in proportion to 1 / leverage; measured, the affine matches gave a 2-5x better rotation
  // at 159 (mars_yard) and 221 (crater) but a 2-3x worse one at 68 (desert_ridge's 20 deg lens),
  // where matcher auto tracks instead. 0 = always affine.
  double min_corner_leverage_px = 100.0;
  int grid_columns = 64;            // one pixel per cell, the Forstner-strongest
  int grid_rows = 48;
  int max_correspondences = 3072;
  double min_strength = 0.15;       // Forstner w of the high-passed image, (DN/px)^2: low, since
  double min_roundness = 0.1;       // the affine fit's own std decides what is precise enough
  int seed_pyramid_level = 1;       // the seeding disparity at 1/2^level resolution (sgbm)
  double seed_min_depth_m = 3.0;    // nearest terrain the seeding disparity searches
  // The seeding disparity (OpenCV's SGBM) leaves its leftmost num_disparities columns undefined,
  // up to half the view, and no pixel there is matched; true pads the views so that the whole
  // width is seeded. Off: on crater the far walls it adds carried a common vertical bias (yaw
  // signed median -0.027 deg, 0.5-2 km -6.3 %), though on mars_yard it helped (docs/
  // motion_refinement.md).
  bool seed_whole_width = false;
  double max_position_std_px = 0.2; // drop matches whose affine fit is less precise
  int max_iterations = 3;
  double stop_rotation_change_deg = 0.0005;
  double covariance_scale = 2.0;  // bundle.covariance_scale for the dense correspondences
  double loss_scale_px = 0.0;     // bundle.loss_scale_px for them; 0 keeps the bundle's own
  // The affine matcher's bundle weights each correspondence by its fit's covariance (bundle.
  // weight_by_position_std and weight_by_position_shape for that bundle alone): on a far wall's
  // streaks a fit is 3x less precise along them than across. For a wide lens on far terrain
  // (crater: rotation p90 0.104 -> 0.047 deg, 300-1000 m 8.7 -> 5.4 %); off, since near scenes
  // lost a little (mars_yard 0.014 -> 0.017 deg, Herz-Jesu; docs/motion_refinement.md).
  bool weight_by_fit_covariance = false;
  // How the pixels are matched: "affine" (seeded through a low-resolution disparity, then
  // RefineAffineMatch on the high-passed images: position and shear, for near slanted ground),
  // "lucas_kanade" (OpenCV's pyramidal Lucas-Kanade on the high-passed images, started at
  // infinite depth through the first solution's rotation, translation only, a forward-backward
  // check: far terrain) or "auto": affine where the yaw leverage reaches min_corner_leverage_px,
  // lucas_kanade below lk_max_corner_leverage_px (where the scene is far: lk_max_parallax_px),
  // and between the two the sparse solution stands (mars_yard at 640x480, 99 px/rad: tracking
  // its 3-30 m ground from one parallax was worse than the sparse corners).
  std::string matcher = "auto";
  double lk_max_corner_leverage_px = 80.0;
  // Lucas-Kanade window side (odd). Larger windows average more noise but span more depths:
  // on a noise-free desert_ridge pair 21 px gave no x y / f term, 31 and 41 px -0.016 and -0.041 deg.
  int lk_window_px = 21;
  int lk_grid_columns = 96;           // its pixels: one per cell, the Forstner-strongest (a finer
  int lk_grid_rows = 72;              // grid than the affine one's: tracking is cheaper per pixel)
  int lk_levels = 3;                  // pyramid levels above full resolution
  // Tracking starts every pixel at infinity plus the first solution's median parallax; where
  // that exceeds this (near ground), the sparse solution stands.
  double lk_max_parallax_px = 64.0;
  // Pyramid levels of the forward-backward check's way back, which starts at the answer (at most
  // lk_levels). 20 seeds each of desert_ridge 5 m and 2.5 m, motion only, rotation median / p90 at
  // 3 -> 1 -> 0: 0.0081 / 0.018 -> 0.0085 / 0.018 -> 0.0077 / 0.019 deg and 0.0080 / 0.017 ->
  // 0.0073 / 0.017 -> 0.0073 / 0.018 deg (held out, seeds 21-40: 0.0094, 0.0091, 0.0090 and
  // 0.0111, 0.0111, 0.0105); the way back 61 -> 32 -> 16 ms. At 0 the 2.5 m direction error grew
  // on both seed sets (0.50 -> 0.78 deg, 0.75 -> 0.90 deg). At 1 two rostests' single pairs moved
  // past their bounds (nodelet_desert_ridge: a band under its 2000 points; nodelet_desert_ridge_imu:
  // z RMS 0.65 at 300-1000 m against 0.7), so the rover keeps 3 until they are re-measured.
  int lk_backward_levels = 3;
  double lk_high_pass_gain = 3.0;     // the high-passed image x this + 128, as 8 bits
  // bundle.covariance_scale for the tracked correspondences: 21 px windows 8-11 px apart overlap,
  // so their errors correlate. With the Cauchy scale (lk_loss_scale_ratio) and the bundle's
  // sandwich unit, 20 pairs of desert_ridge 5 m and 2.5 m: yaw error / stated sigma RMS 0.93 and
  // 1.03 at 3.5, 0.5-2 km within 1 sigma 0.68 and 0.64 (3.0: 0.64, 0.58; 4.0: 0.74, 0.75).
  double lk_covariance_scale = 3.5;
  // bundle.common_vertical_std_px for the tracked correspondences: far terrain moves by about
  // one vertical sub-pixel phase between the views, so the interpolation's phase error is one
  // offset for all of them (against the simulator's truth, 20 seeds each of desert_ridge 2.5 m,
  // 5 m and far: 0.022-0.030 px RMS, about as large at every pair, as a phase error's sine is;
  // 0.012 px with both images blurred by 1.2 px first, which made the yaw worse).
  double lk_common_vertical_std_px = 0.028;
  // The tracked bundle's baseline-direction sigmas times this (its rotation ones stay): the far
  // correspondences set the direction too (re-run with them exact, its error goes 12 -> 0.2
  // mrad), through errors that the independent-error covariance does not hold. 20 seeds,
  // centre y / z error / sigma RMS at 1.0 -> 1.6: desert_ridge 5 m 1.59 / 1.24 -> 0.99 / 0.78,
  // 2.5 m 1.90 / 2.08 -> 1.19 / 1.31 (held-out seeds 21-40: 1.94 / 1.29 -> 1.22 / 0.81 and
  // 2.68 / 2.08 -> 1.68 / 1.30); the range bands' coverage moves by at most 0.01 but at 10-30 m.
  double lk_direction_covariance_scale = 1.6;
  // The tracked bundle's Cauchy scale, as this x the RMS residual of a least-squares solve that
  // comes first; 0 keeps bundle.loss_scale_px (4 px: least squares at these correspondences'
  // 0.02-0.07 px). Their errors have a heavy tail that the 6 x median cut leaves in:
  // desert_ridge_5m, 20 seeds, rotation median / p90 0.0127 / 0.029 deg least squares, 0.0080 /
  // 0.018 at 0.02 px (0.77 of its 0.026 px RMS; 0.0115 -> 0.0063 deg without sensor noise); the
  // far overlay's 32.5 m pairs were best at 0.05 px (0.74 of 0.067 px). A fixed 0.02 px took a
  // halved 320x240 mars_yard pair from 0.02 to 0.19 deg.
  double lk_loss_scale_ratio = 0.75;
  // Fewer tracked correspondences than this keep the least-squares solution (desert_ridge's
  // pairs give 970-1400; a halved 320x240 mars_yard pair 173, whose larger residuals are its
  // near ground, not a tail).
  int lk_loss_min_correspondences = 500;
  double lk_max_round_trip_px = 0.05; // |backward(forward(p)) - p| allowed
  // > 0: each tracked correspondence re-fitted with an affine warp (RefineAffineMatch) of this
  // radius on the high-passed images, kept where the fit moves it by no more than
  // lk_affine_max_shift_px: a long baseline's view change shears the translation window
  // (config/far_terrain.yaml's 32.5 m pairs: the bundle's RMS residual 0.067 -> 0.028 px,
  // rotation median 0.037 -> 0.016 deg; at 5 m no gain, 0.0081 -> 0.0090 deg); 0 = off.
  int lk_affine_radius_px = 0;
  double lk_affine_max_shift_px = 0.5;
  std::vector<OptionField> Fields();
  std::string Check() const;
};

struct MotionOptions {
  HighPassOptions high_pass;
  ForstnerOptions forstner;
  MatchingOptions matching;
  RansacOptions ransac;
  BundleOptions bundle;
  DenseRefinementOptions dense_refinement;
  int min_matches = 12;
  // The features matched again with the refined motion as the prediction (a search centred on
  // the right place, not one odometry's heading error away) and the bundle re-run from it, up to
  // this many times, until the rotation changes by less than dense_refinement's stop.
  int rematch_iterations = 2;

  /// All fields, keyed "section.field" (e.g. "forstner.min_strength"); min_matches unprefixed.
  std::vector<OptionField> Fields();
  /// The YAML sections high_pass, forstner, matching, ransac, bundle, dense_refinement and
  /// motion (min_matches).
  std::vector<YamlSection> Sections();
  std::string Check() const;
};

struct MotionDiagnostics {
  MatchingStats matching;
  int ransac_inliers = 0;
  int bundle_inliers = 0;
  double rms_residual_px = 0.0;       // over bundle inliers
  double prior_unit_px = 0.0;         // the residual unit the last solve weighed the priors in
  int iterations = 0;
  bool converged = false;
  bool covariance_valid = false;      // false: the 5x5 covariance could not be computed (zeros)
  std::string failure;                // empty on success
  double seconds_high_pass = 0, seconds_features = 0, seconds_matching = 0,
         seconds_ransac = 0, seconds_bundle = 0;
  // The second, dense refinement (zeros when off or when the first solution failed).
  int dense_iterations = 0;
  int dense_correspondences = 0;      // matched in the last iteration
  MatchingStats dense_matching;       // of the last iteration
  double dense_rotation_change_deg = 0;  // in the last iteration
  std::string dense_failure;          // why the dense refinement was not used (first kept)
  std::string dense_matcher;          // whose bundle gave the motion: "affine", "lucas_kanade";
                                      // empty where the sparse solution stands
  double seconds_dense_features = 0, seconds_dense_seed = 0, seconds_dense_matching = 0,
         seconds_dense_bundle = 0;
};

struct MotionResult {
  bool ok = false;
  Eigen::Isometry3d T_cam0_cam1 = Eigen::Isometry3d::Identity();
  /// 5x5 covariance in the tangent space of (rotation [rad, 3], baseline direction [rad, 2]):
  /// PerturbMotion says what a step in it does. NaN where diagnostics.covariance_valid is false.
  Eigen::Matrix<double, 5, 5> covariance =
      Eigen::Matrix<double, 5, 5>::Constant(std::numeric_limits<double>::quiet_NaN());
  std::vector<Match> matches;         // those the bundle kept as inliers
  MotionDiagnostics diagnostics;
};

/// Refines the relative pose from correspondences alone (the last two stages); `matches` in px.
/// The baseline length is the prior's. The bundle starts from `start_T_cam0_cam1` (the prior
/// where none is given); the soft priors stay on the prior.
MotionResult RefineFromMatches(const std::vector<Match>& matches, const PinholeCamera& camera,
                               const Eigen::Isometry3d& prior_T_cam0_cam1,
                               const MotionOptions& options,
                               const Eigen::Isometry3d* start_T_cam0_cam1 = nullptr);

/// The options of a dense refinement's bundle, `matcher` "affine" or "lucas_kanade" (a
/// diagnostics' dense_matcher; empty: `options` as they are): the affine one's covariance_scale,
/// with weight_by_fit_covariance each correspondence weighted by its fit's covariance; the
/// tracker's lk_covariance_scale.
MotionOptions DenseBundleOptions(const MotionOptions& options, const std::string& matcher);

/// Tracked correspondences re-fitted one by one with an affine warp of
/// `dense.lk_affine_radius_px` (RefineAffineMatch, from the identity at the tracked position),
/// each at the whole pixel of camera 0 nearest its position0; dropped where the fit fails or
/// moves it more than lk_affine_max_shift_px. Each keeps the fit's position_std and 2x2
/// covariance in place of the tracker's round trip. `image0`, `image1`: CV_32FC1 high-passed,
/// as tracked.
std::vector<Match> RefitTrackedCorrespondences(const cv::Mat& image0, const cv::Mat& image1,
                                               const DenseRefinementOptions& dense,
                                               const std::vector<Match>& tracked);

/// The tracked correspondences' bundle: least squares (DenseBundleOptions "lucas_kanade") from
/// `start_T_cam0_cam1`, then, with lk_loss_min_correspondences or more, a Cauchy scale of
/// lk_loss_scale_ratio x its RMS residual from its solution (which stands if that one fails).
MotionResult RefineFromTrackedMatches(const std::vector<Match>& matches, const PinholeCamera& camera,
                                      const Eigen::Isometry3d& prior_T_cam0_cam1, const MotionOptions& options,
                                      const Eigen::Isometry3d& start_T_cam0_cam1);

/// The second refinement on dense correspondences, from `first`: `gray0`, `gray1` the CV_8UC1
/// (undistorted) frames, `image0`, `image1` their high-passed CV_32F versions, `target1`
/// AffineMatchTarget(image1) where the caller has it (else empty: built here). Returns `first`
/// unchanged, with diagnostics.dense_failure saying why, if it cannot improve on it.
MotionResult RefineMotionDense(const cv::Mat& gray0, const cv::Mat& gray1, const cv::Mat& image0,
                               const cv::Mat& image1, const PinholeCamera& camera,
                               const Eigen::Isometry3d& prior_T_cam0_cam1,
                               const MotionResult& first, const MotionOptions& options,
                               const cv::Mat& target1 = cv::Mat());

/// The motion moved by `delta` in the tangent space of MotionResult::covariance: the rotation
/// vector of cam1_from_cam0 plus delta[0..2] (rad), its unit translation moved on the sphere by
/// delta[3..4] (Ceres' SphereManifold), the baseline length kept.
Eigen::Isometry3d PerturbMotion(const Eigen::Isometry3d& T_cam0_cam1,
                                const Eigen::Matrix<double, 5, 1>& delta);

/// The whole pipeline on two CV_8UC1 images of one camera.
MotionResult RefineMotion(const cv::Mat& gray0, const cv::Mat& gray1, const PinholeCamera& camera,
                          const Eigen::Isometry3d& prior_T_cam0_cam1, const MotionOptions& options);

/// Loads sections high_pass:, forstner:, matching:, ransac:, bundle: (and min_matches under
/// motion:) of a YAML file over `options`; "" or the error naming the file and key.
std::string LoadMotionOptions(const std::string& path, MotionOptions* options);

/// Reads `rotation: [qx, qy, qz, qw]` and `translation: [tx, ty, tz]` (T_cam0_cam1), and, if
/// asked for, the optional `baseline_std_m: S` (the odometry's sigma of the length; NaN if absent).
std::string ReadPoseYaml(const std::string& path, Eigen::Isometry3d* pose,
                         double* baseline_std_m = nullptr);

struct Rectification;
/// {"prior": {...}, "refined": {"rotation": [qx, qy, qz, qw], "translation": [...]},
///  "covariance": [25 numbers, row-major], "diagnostics": {...}, "baseline_std_m": S,
///  "rectification": {"T_cam0_left_rectified": {...}, "swapped": b, "K_rectified": [9],
///  "baseline_m": B} or null}
std::string MotionJson(const Eigen::Isometry3d& prior_T_cam0_cam1, const MotionResult& result,
                       const Rectification* rectification = nullptr,
                       double baseline_std_m = std::numeric_limits<double>::quiet_NaN());

/// Angle of the rotation between two poses, and angle between their baseline directions, deg.
double RotationErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);
/// The rotation error of `estimate` against `truth` as a rotation vector (deg) on the axes of a
/// frame given by `frame_from_cam0` (the rectified frame: x along the baseline, y down, z ahead;
/// its y component is the yaw that shifts every disparity).
Eigen::Vector3d RotationErrorAxesDeg(const Eigen::Isometry3d& estimate, const Eigen::Isometry3d& truth,
                                     const Eigen::Matrix3d& frame_from_cam0);
double DirectionErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);

/// Mean distance (px) of correspondences (x0 in image 0, x1 in image 1) from the epipolar lines
/// that T_cam0_cam1 predicts in image 1.
double MeanEpipolarErrorPx(const std::vector<cv::Point2f>& x0, const std::vector<cv::Point2f>& x1,
                           const PinholeCamera& camera, const Eigen::Isometry3d& T_cam0_cam1);

/// The motion's 5x5 covariance (MotionResult::covariance, in PerturbMotion's tangent space at
/// `T_cam0_cam1`, the motion `rectification` was made from) carried to RectifiedMotionError's
/// five terms. NaN stays NaN.
Eigen::Matrix<double, 5, 5> RectifiedMotionCovariance(
    const Rectification& rectification, const Eigen::Isometry3d& T_cam0_cam1,
    const Eigen::Matrix<double, 5, 5>& covariance);

}  // namespace wide_baseline_stereo
