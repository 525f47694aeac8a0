#pragma once
// A pair's cloud against ground-truth depth (the simulator's dense depth, or the surveyed depth of
// real sequences): the figures the tests, the benchmarks and the demo's summary report. Not
// used by the nodelet.

#include "wide_baseline_stereo/stereo/geometry/pinhole_camera.h"
#include "wide_baseline_stereo/stereo/geometry/triangulation.h"
#include "wide_baseline_stereo/stereo/motion/motion_refinement.h"

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <cmath>
#include <limits>
#include <vector>

namespace wide_baseline_stereo {

/// Points compared with a ground-truth depth image (the simulator's) of the camera they are
/// expressed in after `T_truth_points`. Depth error dz = estimated z - true z at the pixel; the
/// truth is sampled bilinearly where the four pixels around the projection agree within 5 %
/// (smooth surface), else at the nearest pixel (depth edges).
struct DepthComparison {
  int compared = 0;                 // points that project onto a finite truth depth
  int outside = 0;                  // points that project outside the image or onto sky
  double median_abs_relative = 0;   // median |dz| / z_true
  double within_5_percent = 0;      // fraction with |dz| / z_true <= 0.05
  double rms_m = 0, bias_m = 0;     // of dz
  // Calibration of range_sigma (finite sigma only; the sigma carried along the point's ray into
  // the truth camera's z): the fractions with |dz| <= k sigma, and beyond 5 sigma (gross
  // mismatches); z_rms the RMS of dz / sigma over the points within 5 sigma.
  double within_1_sigma = 0, within_2_sigma = 0, within_3_sigma = 0;
  double beyond_5_sigma = 0;
  double z_rms = 0;
  struct Bin {
    double min_depth_m = 0, max_depth_m = 0;
    int count = 0;
    double rms_m = 0, bias_m = 0, median_predicted_sigma_m = 0;
  };
  std::vector<Bin> bins;            // by true depth, doubling from 1 m
  /// The distance bands of DepthBandEdges(): one entry per band, count 0 where empty.
  struct Band {
    double min_depth_m = 0, max_depth_m = 0;
    int count = 0;
    double median_abs_relative = NAN;  // median |dz| / z_true
    double median_relative = NAN;      // median dz / z_true, signed: the bias
    double rms_relative = NAN;         // RMS of dz / z_true
    double rms_m = NAN;                // RMS of dz
    double within_1_sigma = NAN, within_2_sigma = NAN, within_3_sigma = NAN;  // as above,
    double beyond_5_sigma = NAN, z_rms = NAN;                                 // within the band
  };
  std::vector<Band> bands;
};
/// One point against the truth: its true depth, dz, and its sigma (total and from matching
/// alone) carried into the truth camera's z.
struct DepthError {
  double truth_m = 0, error_m = 0, sigma_m = NAN, sigma_matching_m = NAN;
  size_t point = 0;  // index of the point it is the error of
};
/// The points that project onto a finite truth depth (the others counted in `outside`), as
/// CompareToTruthDepth compares them.
std::vector<DepthError> TruthDepthErrors(const std::vector<TriangulatedPoint>& points,
                                         const Eigen::Isometry3d& T_truth_points,
                                         const PinholeCamera& camera, const cv::Mat& truth_depth,
                                         double baseline_scale = 1.0, int* outside = nullptr);
/// The figures of DepthComparison over any set of errors (of one pair or pooled over many).
DepthComparison SummariseDepthErrors(
    const std::vector<DepthError>& errors, double min_truth_depth_m = 0.0,
    double max_truth_depth_m = std::numeric_limits<double>::infinity());
/// One band of errors in a few figures: median |dZ|/Z, the signed median (bias), and how many lie
/// within 1 and 3 sigma and beyond 5 (points with a finite sigma only). NaN where empty.
struct DepthBandFigures {
  int count = 0;
  double median_abs_relative = NAN, bias_relative = NAN, within_1_sigma = NAN, within_3_sigma = NAN,
         beyond_5_sigma = NAN;
};
/// The errors with a true depth in [min_truth_depth_m, max_truth_depth_m).
DepthBandFigures SummariseDepthBand(const std::vector<DepthError>& errors, double min_truth_depth_m,
                                    double max_truth_depth_m);
/// 0.5-2 km: the far-terrain band the far figures are given in.
constexpr double kFarBandMinM = 500, kFarBandMaxM = 2000;
/// 3, 10, 30, 100, 300, 1000, 3000 m: the edges of the bands every range figure is given in.
const std::vector<double>& DepthBandEdges();
/// Only points whose true depth lies in [min_truth_depth_m, max_truth_depth_m] are compared.
/// `baseline_scale` multiplies the points in the truth camera's frame (whose origin is a camera
/// of the pair) before comparing: true / estimated baseline length there gives the image-based
/// error alone, with the odometry's scale error taken out.
DepthComparison CompareToTruthDepth(const std::vector<TriangulatedPoint>& points,
                                    const Eigen::Isometry3d& T_truth_points, const PinholeCamera& camera,
                                    const cv::Mat& truth_depth, double min_truth_depth_m = 0.0,
                                    double max_truth_depth_m = std::numeric_limits<double>::infinity(),
                                    double baseline_scale = 1.0);

/// Depth of `depth` (CV_32F, NaN undefined) at the sub-pixel position (u, v): bilinear where the
/// four neighbours are finite and agree within 5 %, else the nearest pixel; NaN outside.
double SampleTruthDepth(const cv::Mat& depth, double u, double v);

/// Correspondences (image 0 to image 1) against the exact ones: image 0's pixel, its true depth
/// in `depth0`, and where the true motion `T_cam0_cam1` puts it in image 1; only those at
/// `min_depth_m` or farther. The vertical error is fitted with the rotations' signatures
/// (centred px x, y; f): pitch f + y^2/f, roll x, yaw x y / f and a vertical scale y; the yaw
/// term is what a matching bias costs in yaw.
struct CorrespondenceErrors {
  int count = 0;
  double mad_horizontal_px = NAN, mad_vertical_px = NAN;  // about the median
  double yaw_term_deg = NAN, yaw_term_std_deg = NAN;      // the fitted x y / f term and its sigma
  double pitch_term_deg = NAN;  // the fitted f + y^2 / f term: what a common vertical offset costs in pitch
};
/// `matches` with position1 moved to where the truth puts it (camera 0's true depth in `depth0`,
/// the true motion `T_cam0_cam1`) for those whose true depth lies in [min_depth_m, max_depth_m);
/// the others unchanged. Re-running the bundle on them shows how much of its error comes from
/// that depth range's correspondences.
std::vector<Match> WithExactCorrespondences(const std::vector<Match>& matches, const PinholeCamera& camera,
                                            const cv::Mat& depth0, const Eigen::Isometry3d& T_cam0_cam1,
                                            double min_depth_m, double max_depth_m);

CorrespondenceErrors MeasureCorrespondences(const std::vector<Match>& matches, const PinholeCamera& camera,
                                            const cv::Mat& depth0, const Eigen::Isometry3d& T_cam0_cam1,
                                            double min_depth_m);

}  // namespace wide_baseline_stereo
