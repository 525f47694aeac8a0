#pragma once
// Buffering of one camera's frames until the baseline between two of them is wide enough
// (paper 000, section 2: the baseline is chosen for the range accuracy wanted). ROS-free: the
// nodelet feeds it frames with their odometry poses and runs the pairs it forms.

#include "wide_baseline_stereo/stereo/motion_refinement.h"

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <deque>
#include <map>
#include <string>
#include <vector>

namespace wide_baseline_stereo {

struct FrameBufferOptions {
  std::string policy = "fixed";        // fixed: baseline in [min_baseline_m, max_baseline_m];
                                       // accuracy: B = Z^2 sigma_d / (f sigma_Z) at the target
  double min_baseline_m = 1.0;         // fixed: narrowest pair formed
  double max_baseline_m = 10.0;        // both: widest pair formed (appearance changes)
  double target_distance_m = 500.0;    // accuracy: Z
  double target_range_std_m = 25.0;    // accuracy: sigma_Z wanted at Z
  double disparity_std_px = 0.3;       // accuracy: sigma_d the matcher achieves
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
  std::string reason_key;        // short, for diagnostics counters (see FrameBuffer::Add)
  std::string reason;            // a sentence for the log
};

/// The baseline the policy asks for, m: min_baseline_m, or Z^2 sigma_d / (f sigma_Z).
double RequiredBaselineM(const FrameBufferOptions& options, double focal_px);

/// Fraction of a grid over image 0, put at `depth_m`, that lands inside image 1 in front of it.
double PredictedOverlap(const PinholeCamera& camera, const Eigen::Isometry3d& T_cam0_cam1, double depth_m);

class FrameBuffer {
 public:
  FrameBuffer(const FrameBufferOptions& options, const PinholeCamera& camera);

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

 private:
  FrameBufferOptions options_;
  PinholeCamera camera_;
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
