#pragma once
// Paper 000, steps 1-4 on one pair of frames of one camera: motion refinement from the odometry
// prior, Fusiello rectification, dense disparity over the search range that the depth limits
// and the refined baseline give, and triangulation. The offline tool and the nodelet both run
// exactly this, so what the tests measure is what the rover runs.

#include "wide_baseline_stereo/stereo/dense/dense_matching.h"
#include "wide_baseline_stereo/stereo/motion/motion_refinement.h"
#include "wide_baseline_stereo/stereo/geometry/rectification.h"
#include "wide_baseline_stereo/stereo/geometry/triangulation.h"

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace wide_baseline_stereo {

struct PairPipelineOptions {
  MotionOptions motion;
  RectifyOptions rectify;
  // min_disparity / num_disparities are set from the range. The rover's matcher is ml_sgm with
  // the correlation test (the searched range leaves out the ground under the mast, which the
  // aggregation would give a wrong disparity) and without the aggregated sub-pixel fallback
  // (it biases the near ground by +0.5 %), and guided by a quarter-resolution pass: terrain
  // holds a narrow span of disparities per band of rows (mars_yard: 36 % of the range's cells).
  // Its P2 is constant, with the smaller P1 and P2, on five paths: on the simulator's terrain the
  // image-edge P2 let gross errors into desert_ridge's 30-300 m and widened mars_yard's guided
  // spans, and three paths let them into mars_yard's 3-10 m. Disparities whose sub-pixel window
  // reaches a rectified view's fill are dropped (a rotated rectification's fill edge matches
  // itself: crater 3-10 m, 6 700 of 8 300 points 10x too far), and so are those whose 5 x 5
  // neighbourhood does not match at its disparities where its residual is well above the pair's
  // (a depth edge's disparity carried across it by the wide window: crater 3-10 m, 691 of 1 323
  // points, median error 51 %). sigma_d widens where the fit window lost its neighbours (near
  // ground at 10-100 m: within 1 sigma 0.46-0.54 -> 0.57-0.63), and a lone island of
  // disparities far from any other is dropped (crater's ground under the mast matched at a third
  // of its disparity), and so are the two lowest rows of a tall run above nearer ground or none
  // (every path comes from above: a ridge's disparity runs on over the foreground's top rows),
  // and the two highest of a tall run below farther ground or none (the windows carry a rock's
  // or hill's disparity over the background just above its crest).
  DenseMatchOptions dense = [] {
    DenseMatchOptions rover;
    rover.algorithm = "ml_sgm";
    rover.sgm_min_correlation = 0.5;
    rover.sgm_aggregated_subpixel = false;
    rover.sgm_guide_level = 2;
    rover.sgm_guide_skip_coverage = 0.01;
    rover.sgm_p1 = 0.1;
    rover.sgm_p2 = 1.6;
    rover.sgm_p2_edge_dn = 4;
    rover.sgm_paths = 3;  // config/: with the later filters, 3 beat 5 in every near band
    rover.view_border_margin_px = 7;
    rover.subpixel_iterations = 3;
    rover.min_centre_correlation = 0.7;
    rover.centre_min_residual_ratio = 8;
    rover.sigma_support_power = 0.5;
    rover.min_surrounding_fraction = 0.015;
    rover.occlusion_edge_rows = 2;
    rover.occlusion_crest_rows = 2;
    rover.occlusion_crest_ratio = 1.2;
    return rover;
  }();
  // The rover's triangulation: disparities too uncertain for a Gaussian range are dropped.
  TriangulationOptions triangulation = [] {
    TriangulationOptions rover;
    rover.max_disparity_std_fraction = 0.2;
    return rover;
  }();
  double min_depth_m = 3.0;         // nearest terrain searched densely: the largest disparity
  double max_depth_m = 5000.0;      // farthest: the smallest disparity
  double max_disparity_fraction = 0.5;  // never search more than this fraction of the width
  // Narrow the search to the disparities of the bundle's inlier matches: their
  // [sparse_percentile, 1 - sparse_percentile] span widened by sparse_margin (a fraction of it,
  // plus 2 px), within the depth range; where fewer than sparse_min_matches, the depth range.
  bool from_sparse_matches = false;
  double sparse_percentile = 0.005;
  double sparse_margin = 0.25;
  int sparse_min_matches = 30;

  /// Keys "high_pass.*", "forstner.*", "matching.*", "ransac.*", "bundle.*", "motion.min_matches",
  /// "rectify.*", "dense.*" (without the two disparity counts), "triangulation.*", "range.*".
  std::vector<OptionField> Fields();
  std::vector<YamlSection> Sections();
  std::string Check() const;
};

/// The most disparities a matcher searches (DenseMatchOptions::num_disparities' bound).
constexpr int kMaxSearchedDisparities = 2048;
/// The disparities dense matching searches on `rectification` (PairPipelineOptions' range),
/// at most kMaxSearchedDisparities of them: beyond, the nearest are given up.
struct DisparityRange {
  int min = 0, max = 0;       // px, inclusive
  bool from_matches = false;  // narrowed by the sparse matches
  std::string problem;        // non-empty: nothing to search, and why
};
/// `matches`: the bundle's inliers, undistorted px of frames 0 and 1 (may be empty).
DisparityRange SearchedDisparities(const Rectification& rectification, int image_width,
                                   const std::vector<Match>& matches,
                                   const PairPipelineOptions& options);

/// Which stages run: a caller with nobody listening to clouds skips the dense stages.
enum class PairStages { kMotionOnly, kRectify, kDisparity, kAll };

struct PairResult {
  bool ok = false;                  // every requested stage succeeded
  std::string failed_stage;         // "", "input", "motion", "rectification" or "disparity"
  std::string failure;              // why, when !ok
  MotionResult motion;
  Rectification rectification;
  cv::Mat left_rect, right_rect;    // CV_8UC1 rectified views (left may be frame 1: see swapped)
  int min_disparity = 0, max_disparity = 0;  // px, the searched range
  int terrain_order_dropped = 0;  // disparities dropped as farther than the terrain above them
  int uncertain_dropped = 0;      // disparities dropped as too uncertain (max_disparity_std_fraction)
  bool disparity_range_from_matches = false;  // narrowed by the sparse matches
  DisparityResult disparity;
  PairUncertainty uncertainty;  // the motion's and the baseline's, behind every range_sigma
  std::string uncertainty_note;  // non-empty: range_sigma leaves a source out, and why
  std::vector<TriangulatedPoint> points;  // left rectified optical frame
  double seconds_motion = 0, seconds_rectify = 0, seconds_disparity = 0, seconds_triangulate = 0;
};

/// `gray0`, `gray1`: CV_8UC1 frames of `camera` (distortion: plumb_bob, may be empty or zero).
/// `prior_T_cam0_cam1` from odometry; its length fixes the scale, and `baseline_std_m` is the
/// odometry's standard deviation of that length (NaN or 0: triangulation.baseline_std_fraction
/// of it).
PairResult ProcessPair(const cv::Mat& gray0, const cv::Mat& gray1, const PinholeCamera& camera,
                       const std::vector<double>& distortion,
                       const Eigen::Isometry3d& prior_T_cam0_cam1,
                       const PairPipelineOptions& options, PairStages stages = PairStages::kAll,
                       double baseline_std_m = std::numeric_limits<double>::quiet_NaN());

/// ProcessPair's stages after the motion, from a motion given (refined or not: a benchmark's
/// true or OpenCV motion, with its covariance or zeros). `gray0`, `gray1` as ProcessPair's,
/// already checked by the caller; seconds_motion stays 0.
PairResult ProcessPairWithMotion(const cv::Mat& gray0, const cv::Mat& gray1, const PinholeCamera& camera,
                                 const std::vector<double>& distortion, const MotionResult& motion,
                                 const PairPipelineOptions& options, PairStages stages = PairStages::kAll,
                                 double baseline_std_m = std::numeric_limits<double>::quiet_NaN());

/// Where a pair's cloud lies in odom: its points (the left rectified optical frame) placed
/// through camera 0's odometry pose alone, whichever view rectification made the left one (when
/// camera 1 is left, T_cam0_left_rectified holds the refined motion, not camera 1's odometry).
/// The nodelet publishes through it; an evaluation maps the cloud back with camera 0's pose and
/// compares it with camera 0's truth, so that the pair's own motion error is all that remains.
Eigen::Isometry3d CloudFrameInOdom(const Eigen::Isometry3d& T_odom_cam0, const Rectification& rectification);

/// The uncertainty behind every range_sigma of a pair rectified with `rectification` from the
/// motion `T_cam0_cam1` and its covariance (MotionResult::covariance): that covariance carried
/// to the rectified frame, and sigma_B = `baseline_std_m` where it is finite and > 0, else
/// `baseline_std_fraction` of the baseline. An unknown (non-finite) covariance becomes zeros
/// with has_motion_term false.
PairUncertainty PairUncertaintyOf(const Rectification& rectification,
                                  const Eigen::Isometry3d& T_cam0_cam1,
                                  const Eigen::Matrix<double, 5, 5>& motion_covariance,
                                  double baseline_std_m, double baseline_std_fraction);

/// What a processed pair achieved, as the accuracy policy takes it back
/// (FrameBuffer::RecordPairAccuracy): the refined yaw's sigma (deg, rectified y axis; NaN without
/// a valid covariance) and the median sigma_d over every 4th pixel of every 4th row (px; NaN
/// where there is none, as with OpenCV's matchers).
struct PairAccuracy {
  double yaw_std_deg = std::numeric_limits<double>::quiet_NaN();
  double disparity_std_px = std::numeric_limits<double>::quiet_NaN();
};
PairAccuracy AchievedAccuracy(const PairResult& result);

/// Disparity colour map for people: TURBO over [0, max_disparity], black where undefined.
cv::Mat ColourDisparity(const cv::Mat& disparity, double max_disparity);

}  // namespace wide_baseline_stereo
