#pragma once
// Buffering of one camera's frames until the baseline between two of them is wide enough
// (paper 000, section 2: the baseline is chosen for the range accuracy wanted). ROS-free: the
// nodelet feeds it frames with their odometry poses and runs the pairs it forms.

#include "wide_baseline_stereo/stereo/motion/motion_refinement.h"

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <deque>
#include <map>
#include <string>
#include <vector>

namespace wide_baseline_stereo {

struct FrameBufferOptions {
  std::string policy = "fixed";        // fixed: baseline in [min_baseline_m, max_baseline_m];
                                       // accuracy: the narrowest pair whose predicted sigma_Z
                                       // at target_distance_m meets target_range_std_m, with
                                       // sigma_Z/Z = sqrt((Z sd/(f B))^2 + (Z syaw/B)^2 + (sB/B)^2)
  double min_baseline_m = 1.0;         // fixed: narrowest pair formed
  double max_baseline_m = 10.0;        // both: widest pair formed (appearance changes)
  double target_distance_m = 500.0;    // accuracy: Z
  double target_range_std_m = 25.0;    // accuracy: sigma_Z wanted at Z
  double disparity_std_px = 0.3;       // accuracy: sigma_d until pairs have measured theirs
  double yaw_std_deg = 0.01;           // accuracy: the refined yaw's sigma until pairs have
                                       // measured theirs (20 deg lens, images only: ~0.01)
  int measured_pairs = 5;              // accuracy: sigma_d and the yaw sigma are the medians of
                                       // the last this many pairs (0: the configured ones)
  double max_rotation_deg = 20.0;      // skip pairs whose views turn more than this
  double min_predicted_overlap = 0.4;  // skip pairs sharing less of the image at overlap_depth_m
  double overlap_depth_m = 50.0;       // depth of the scene assumed for the overlap prediction
  double keyframe_spacing_m = 0.1;     // a frame is kept only this far from the last one kept
  double min_pair_spacing_m = 0.5;     // the newer frames of successive pairs are this far apart
  int max_frames = 60;                 // frames kept (oldest dropped first)
  double max_age_s = 600.0;            // frames older than this are dropped

  std::vector<OptionField> Fields();
  std::string Check() const;
};

struct BufferedFrame {
  double stamp_s = 0.0;
  cv::Mat image;                          // CV_8UC1
  Eigen::Isometry3d T_odom_camera = Eigen::Isometry3d::Identity();  // optical frame in odom
  Eigen::Matrix3d position_covariance = Eigen::Matrix3d::Zero();    // odometry's, m^2 (0: unknown)
  std::string frame_id;
};

struct PairDecision {
  bool formed = false;
  BufferedFrame earlier, later;  // when formed: camera 0 and camera 1
  double baseline_m = 0.0, rotation_deg = 0.0, predicted_overlap = 0.0;
  // accuracy policy: the pair's predicted sigma_Z / Z at target_distance_m, all terms and
  // the image terms alone (NaN with the fixed policy), and whether the target is out of reach
  // (the odometry's baseline sigma alone exceeds it, or no baseline up to max_baseline_m
  // meets it: the pair then formed is the best there is, and `policy_note` says why).
  double predicted_range_std_fraction = NAN, predicted_image_range_std_fraction = NAN;
  bool target_unreachable = false;
  std::string policy_note;
  std::string reason_key;        // short, for diagnostics counters (see FrameBuffer::Add)
  std::string reason;            // a sentence for the log
};

/// sigma_Z / Z at distance Z for baseline B: the disparity's, the yaw's and the baseline
/// length's parts, sqrt((Z sd/(f B))^2 + (Z syaw/B)^2 + (sB/B)^2). yaw in rad.
double PredictedRangeStdFraction(double distance_m, double baseline_m, double focal_px,
                                 double disparity_std_px, double yaw_std_rad, double baseline_std_m);

/// The baseline the policy asks for, m: min_baseline_m (fixed), or the narrowest B whose
/// PredictedRangeStdFraction meets target_range_std_m / target_distance_m with sigma_B =
/// `baseline_std_fraction` B: B = Z sqrt((sd/f)^2 + syaw^2) / sqrt(s^2 - k^2). Where k >= s no
/// baseline can, and the image terms alone decide (k dropped).
double RequiredBaselineM(const FrameBufferOptions& options, double focal_px, double disparity_std_px,
                         double yaw_std_deg, double baseline_std_fraction);
/// With the options' configured disparity_std_px and yaw_std_deg.
double RequiredBaselineM(const FrameBufferOptions& options, double focal_px, double baseline_std_fraction);

/// Fraction of a grid over image 0, put at `depth_m`, that lands inside image 1 in front of it.
double PredictedOverlap(const PinholeCamera& camera, const Eigen::Isometry3d& T_cam0_cam1, double depth_m);

class FrameBuffer {
 public:
  /// `baseline_std_fraction`: sigma_B / B where the odometry's covariance says nothing
  /// (triangulation.baseline_std_fraction).
  FrameBuffer(const FrameBufferOptions& options, const PinholeCamera& camera, double baseline_std_fraction);

  /// Offers the newest frame and says whether it forms a pair with a buffered one. reason_key:
  ///   "formed", "first_frame", "baseline_short", "baseline_wide", "rotation", "overlap",
  ///   "pair_spacing", "duplicate_stamp" (frame dropped), "time_backwards" (buffer cleared),
  ///   "bad_pose" (frame dropped).
  PairDecision Add(const BufferedFrame& frame);

  void Clear();
  /// New thresholds; the buffered frames stay (a checked `options`).
  void SetOptions(const FrameBufferOptions& options) { options_ = options; }
  size_t size() const { return frames_.size(); }
  const FrameBufferOptions& options() const { return options_; }

  /// What a processed pair achieved: its refined yaw's sigma (deg, rectified y axis) and its
  /// median sigma_d (px). Non-finite or non-positive values are ignored.
  void RecordPairAccuracy(double yaw_std_deg, double disparity_std_px);
  /// The sigmas the accuracy policy uses now: medians of the last measured_pairs, or the
  /// configured ones until there are some.
  double YawStdDeg() const;
  double DisparityStdPx() const;
  /// The baseline the accuracy policy asks for now (min_baseline_m with the fixed policy).
  double RequiredBaselineNowM() const;

 private:
  FrameBufferOptions options_;
  PinholeCamera camera_;
  double baseline_std_fraction_;
  std::deque<double> measured_yaw_std_deg_, measured_disparity_std_px_;
  std::deque<BufferedFrame> frames_;
  bool have_last_pair_ = false;
  Eigen::Vector3d last_pair_position_ = Eigen::Vector3d::Zero();
  double newest_stamp_s_ = -1e300;
};

/// Odometry poses over time, bounded, interpolated at image stamps (slerp and lerp).
class PoseHistory {
 public:
  explicit PoseHistory(double max_span_s = 30.0, size_t max_poses = 2000, double max_speed_mps = 5.0)
      : max_span_s_(max_span_s), max_poses_(max_poses), max_speed_mps_(max_speed_mps) {}
  /// "" or why the pose was refused: not finite, not a rotation, or a duplicate stamp. A pose
  /// older than the newest (a bag loop or a clock reset) or more than 0.5 m beyond what
  /// `max_speed_mps` allows from it (a jump: an odometry reset or relocalisation) clears the
  /// history first and is kept; the text then contains "cleared". `position_covariance`: the pose's
  /// position covariance (m^2, odometry frame), zero if unknown.
  std::string Add(double stamp_s, const Eigen::Isometry3d& pose,
                  const Eigen::Matrix3d& position_covariance = Eigen::Matrix3d::Zero());
  /// false when `stamp_s` is outside the span held (beyond `max_extrapolation_s`). The position
  /// covariance, if asked for, is interpolated like the position.
  bool Interpolate(double stamp_s, Eigen::Isometry3d* pose, double max_extrapolation_s = 0.1,
                   Eigen::Matrix3d* position_covariance = nullptr) const;
  size_t size() const { return poses_.size(); }
  double newest_stamp_s() const { return poses_.empty() ? -1e300 : poses_.back().stamp_s; }
  void Clear() { poses_.clear(); }

 private:
  double max_span_s_;
  size_t max_poses_;
  double max_speed_mps_;
  struct Entry {
    double stamp_s;
    Eigen::Isometry3d pose;
    Eigen::Matrix3d position_covariance;
  };
  std::deque<Entry> poses_;
};

/// sigma_B, the standard deviation of the baseline's length, from the two frames' odometry
/// position covariances: dead reckoning accumulates covariance, so what it grew by between
/// the frames along the baseline is the uncertainty of the distance driven. NaN where the
/// covariances are unknown (zero), not finite, or did not grow: the caller then falls back on
/// triangulation.baseline_std_fraction.
double BaselineStdFromOdometry(const Eigen::Vector3d& baseline_in_odom,
                               const Eigen::Matrix3d& earlier_covariance,
                               const Eigen::Matrix3d& later_covariance);

}  // namespace wide_baseline_stereo
