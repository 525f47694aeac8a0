#pragma once
// Triangulation of a rectified disparity image (paper 000, step 4): points in the left
// rectified optical frame with the standard deviation of their depth from three independent
// sources (docs/uncertainty.md):
//   matching   sigma_d, the matcher's own:                         Z^2 sigma_d / (f B)
//   motion     the motion's covariance carried to this pixel's d:  Z^2 sqrt(J C J^T) / (f B)
//   baseline   the odometry's uncertainty of the baseline length:  Z sigma_B / B
// The motion and baseline terms are one draw per pair: their errors are correlated across the
// whole cloud, the matching term's are not. PCL stays out of this header; triangulation_pcl.h
// converts to a PCL cloud.

#include "wide_baseline_stereo/options_io.h"

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <limits>
#include <string>
#include <vector>

namespace wide_baseline_stereo {

struct TriangulationOptions {
  double min_disparity_px = 0.5;   // smaller disparities are too far to be useful
  double max_range_m = 5000.0;     // drop points beyond
  // sigma_B / B where the odometry states no baseline uncertainty of its own: wheel odometry's
  // scale error (slip), as one standard deviation.
  double baseline_std_fraction = 0.03;
  // When the motion's covariance is unknown (NaN: the bundle did not converge and
  // bundle.require_convergence is false): omit_motion_term publishes range_sigma from the
  // matching and baseline terms alone and says so (PairResult::uncertainty_note); refuse fails
  // the pair in the motion stage.
  std::string unknown_motion_covariance = "omit_motion_term";
  // Terrain is a height field: down an image column it only comes nearer. A pixel whose
  // disparity is below this fraction of the nearest terrain found higher in its column is
  // dropped: ground nearer than the searched range, matched to something far (mars_yard 3-10 m:
  // RMS 36 m -> 0.15 m over 20 pairs). Applied where the rectified columns run within 30 deg of
  // the camera's; 0 = off.
  double terrain_order_ratio = 0.5;
  // A disparity whose sigma from the matching and the motion exceeds this fraction of it is
  // dropped: its range Z = f B / d is then far from Gaussian (at 0.2 one sigma either way is
  // -17 % and +25 %), so no range_sigma would be a promise (a crater pair with 0.31 deg of yaw
  // sigma put 43 % of its 300-1000 m points beyond 5 sigma); 0 = off (the rover's is 0.2).
  double max_disparity_std_fraction = 0.0;
  std::vector<OptionField> Fields();
  std::string Check() const;
};

/// The terrain-order test above on a CV_32F disparity map (NaN undefined). The terrain higher in
/// a column: 8 x 8 px block medians, each the median of three blocks side by side, and per block
/// column the longest chain of them that comes nearer going down (10 % slack); a pixel's
/// reference is the largest chain disparity at least one block row above its own. Pixels below
/// `ratio` x their reference become NaN in `disparity` and in `sigma` (same size, may be empty).
/// Returns how many.
int DropFartherThanTerrainAbove(double ratio, cv::Mat* disparity, cv::Mat* sigma);

struct TriangulatedPoint {
  float x = 0, y = 0, z = 0;  // m, left rectified optical frame (x right, y down, z forward)
  float intensity = 0;        // of the left rectified image, 0..255
  // Standard deviations of the range |p| (the error lies along the left camera's ray), m:
  float range_sigma = 0;           // from all three sources; NaN where sigma_d is unknown
  float range_sigma_matching = 0;  // from sigma_d alone
};

/// What besides sigma_d makes a depth uncertain: both are one draw for the whole pair.
struct PairUncertainty {
  /// RectifiedMotionCovariance (rotation x y z, rad; centre offsets y z, / B); NaN: unknown,
  /// and then every range_sigma is NaN too.
  Eigen::Matrix<double, 5, 5> motion_covariance = Eigen::Matrix<double, 5, 5>::Zero();
  double baseline_std_m = 0;  // sigma_B
  bool has_motion_term = true;  // false: the motion's covariance was unknown and is left out
};

/// `disparity` and `sigma` (CV_32F, NaN undefined; sigma may be empty), `image` CV_8UC1 of the
/// same size; K_rectified the rectified camera, baseline in m.
std::vector<TriangulatedPoint> Triangulate(const cv::Mat& disparity, const cv::Mat& sigma,
                                           const cv::Mat& image, const Eigen::Matrix3d& K_rectified,
                                           double baseline_m, const TriangulationOptions& options,
                                           const PairUncertainty& uncertainty = PairUncertainty());

/// The standard deviations of one depth (m): the matching term alone and the total.
struct DepthStd {
  double matching = 0, total = 0;
};
/// The max_disparity_std_fraction test above: pixels of `disparity` (CV_32F, NaN undefined; the
/// left rectified view) whose sqrt(sigma_d^2 + the motion's share) exceeds `fraction` x d become
/// NaN there and in `sigma` (same size). Returns how many.
int DropUncertainDisparities(double fraction, const Eigen::Matrix3d& K_rectified,
                             const PairUncertainty& uncertainty, cv::Mat* disparity, cv::Mat* sigma);

/// The motion's share of the variance of the disparity d at left rectified pixel (x, y), px^2.
double MotionDisparityVariance(const Eigen::Matrix3d& K_rectified, double x, double y, double d,
                               const PairUncertainty& uncertainty);

/// At left rectified pixel (x, y) with disparity d and its sigma_d (px): of the depth Z.
DepthStd DepthStandardDeviation(const Eigen::Matrix3d& K_rectified, double baseline_m, double x,
                                double y, double d, double sigma_d,
                                const PairUncertainty& uncertainty);
/// The same of the range |p| (the error lies along the ray): what range_sigma holds.
DepthStd RangeStandardDeviation(const Eigen::Matrix3d& K_rectified, double baseline_m, double x,
                                double y, double d, double sigma_d,
                                const PairUncertainty& uncertainty);
/// range_sigma per left rectified pixel (CV_32F, m; NaN where there is no disparity).
cv::Mat RangeStdImage(const cv::Mat& disparity, const cv::Mat& sigma,
                      const Eigen::Matrix3d& K_rectified, double baseline_m,
                      const PairUncertainty& uncertainty);

/// Binary PLY (x y z intensity range_sigma range_sigma_matching) through pcl::io; false if it
/// cannot be written.
bool WritePly(const std::string& path, const std::vector<TriangulatedPoint>& points);

}  // namespace wide_baseline_stereo
