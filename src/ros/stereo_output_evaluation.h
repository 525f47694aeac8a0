#pragma once
// Collects what WideBaselineStereoNodelet publishes while a simulator bag plays, and scores it
// against the bag's ground truth: motion error, depth error against ground_truth/depth, point
// count, and SCDQEM DCB/SDC of the published rectified pairs. Shared by the demo_summary node
// and the end-to-end rostests, so the demo and the regression measure the same way.

#include "wide_baseline_stereo/evaluation/truth_comparison.h"
#include "wide_baseline_stereo/evaluation/surveyed_depth.h"
#include "cloud_conversions.h"
#include "wide_baseline_stereo/stereo/motion/motion_refinement.h"
#include "wide_baseline_stereo/stereo/pipeline/pair_pipeline.h"
#include "wide_baseline_stereo/scoring/scdqem.h"

#include <diagnostic_msgs/DiagnosticArray.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <stereo_msgs/DisparityImage.h>
#include <tf2_msgs/TFMessage.h>
#include <wide_baseline_stereo/WideBaselineMotion.h>

#include <limits>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace wide_baseline_stereo {

/// The simulator's truth: camera poses (world frame) by stamp, the camera, and depth images.
class SimulatorTruth {
 public:
  /// "" or why the bag has no usable truth (topics ground_truth/camera_pose, mast_camera/camera_info).
  std::string Load(const std::string& bag_path);
  bool Pose(double stamp_s, Eigen::Isometry3d* world_from_camera) const;
  /// The ground_truth/depth image at `stamp_s` (read from the bag on demand), CV_32F metres.
  std::string Depth(double stamp_s, cv::Mat* depth) const;
  /// Real sequences (sequence_to_bag) have surveyed poses and no depth images: SurveyedPoints of
  /// the raw images at `stamp_s` and `other_stamp_s` with the true cameras, as a sparse depth
  /// image of the view at `stamp_s`. Kept per pair of stamps: EvaluatePair runs once per
  /// depth range, and the SIFT triangulation is the expensive part (not thread-safe).
  std::string SurveyedDepth(double stamp_s, double other_stamp_s, cv::Mat* depth) const;
  bool has_dense_depth() const { return has_dense_depth_; }
  const PinholeCamera& camera() const { return camera_; }
  double last_image_stamp_s() const { return last_image_stamp_s_; }
  size_t image_count() const { return poses_.size(); }

 private:
  std::string path_;
  std::map<double, Eigen::Isometry3d> poses_;
  PinholeCamera camera_;
  double last_image_stamp_s_ = 0.0;
  bool has_dense_depth_ = false;
  mutable std::map<std::pair<double, double>, cv::Mat> surveyed_depth_;
};

struct PairOutputs {
  WideBaselineMotion motion;
  sensor_msgs::PointCloud2ConstPtr cloud;
  cv::Mat left_rect, right_rect, disparity;  // disparity CV_32F with NaN undefined
  double disparity_f = NAN, disparity_T = NAN;  // DisparityImage's f (px) and T (m)
  sensor_msgs::CameraInfoConstPtr left_info;    // left/camera_info of the rectified view
  // /tf's <camera>_rectified at the pair's stamp, if it was broadcast ("" parent: it was not).
  std::string rectified_tf_parent;
  Eigen::Isometry3d T_parent_rectified = Eigen::Isometry3d::Identity();
};

/// Subscribes to a nodelet's outputs under `nodelet_namespace` and to /diagnostics.
class OutputCollector {
 public:
  OutputCollector(ros::NodeHandle& node, const std::string& nodelet_namespace);
  /// The nodelet has received `frames` images, its diagnostics say no pair is pending, and a
  /// motion message has arrived for every pair it processed.
  bool Idle(long frames) const;
  std::map<double, PairOutputs> Pairs() const;  // by the later frame's stamp
  std::map<std::string, std::string> LatestDiagnostics() const;

 private:
  void OnMotion(const WideBaselineMotion::ConstPtr& motion);
  void OnCloud(const sensor_msgs::PointCloud2ConstPtr& cloud);
  void OnLeft(const sensor_msgs::ImageConstPtr& image);
  void OnRight(const sensor_msgs::ImageConstPtr& image);
  void StoreRectified(const sensor_msgs::Image& image, cv::Mat PairOutputs::*view);
  void OnDisparity(const stereo_msgs::DisparityImageConstPtr& disparity);
  void OnLeftInfo(const sensor_msgs::CameraInfoConstPtr& info);
  void OnTf(const tf2_msgs::TFMessageConstPtr& message);
  void OnDiagnostics(const diagnostic_msgs::DiagnosticArrayConstPtr& array);

  mutable std::mutex mutex_;
  std::map<double, PairOutputs> pairs_;
  std::map<std::string, std::string> diagnostics_;
  std::vector<ros::Subscriber> subscribers_;
};

struct PairEvaluation {
  double earlier_stamp_s = 0, later_stamp_s = 0, baseline_m = 0, latency_s = 0;
  // The pipeline's stages (WideBaselineMotion's seconds_*): latency_s also holds the queue.
  double seconds_motion = 0, seconds_rectify = 0, seconds_disparity = 0, seconds_triangulate = 0;
  double seconds_motion_dense = 0;  // of seconds_motion, the dense refinement's
  int min_disparity_px = 0, max_disparity_px = 0;  // the searched range
  // Of seconds_disparity (WideBaselineMotion's seconds_disparity_*, ml and ml_sgm): the prefilter
  // and guide, matching, sub-pixel steps, centre test, filters and sigma_d.
  double seconds_disparity_guide = 0, seconds_disparity_matching = 0, seconds_disparity_subpixel_steps = 0,
         seconds_disparity_centre_test = 0, seconds_disparity_filters = 0, seconds_disparity_sigma = 0;
  bool ok = false;
  std::string failure;
  double rotation_error_deg = NAN, direction_error_deg = NAN;            // refined vs truth
  double prior_rotation_error_deg = NAN, prior_direction_error_deg = NAN;  // odometry vs truth
  double true_baseline_m = NAN;  // the simulator's; baseline_m is the odometry's
  Eigen::Vector3d rotation_error_axes_deg = Eigen::Vector3d::Constant(NAN);  // rectified x, y (yaw), z
  int points = 0;
  // The cloud carried into <camera>_rectified by the broadcast tf and projected with the left
  // rectified camera_info lands where the disparity image says: median |d - f T / z| (px);
  // NaN where the tf, the camera_info or the disparity is missing.
  double rectified_frame_disparity_error_px = NAN;
  DepthComparison depth;             // with the odometry's baseline length, as published
  DepthComparison depth_true_length; // the cloud rescaled to the true length: the image-based error
  // 0.5-2 km (kFarBandMinM..kFarBandMaxM), with the true length and with the odometry's.
  DepthBandFigures far_true_length, far_odometry_length;
  PairScore scdqem;  // of the published rectified pair (no ground truth: DCB/SDC inputs only)
};

/// The depth comparison covers true depths in [min_truth_depth_m, max_truth_depth_m].
PairEvaluation EvaluatePair(const PairOutputs& outputs, const SimulatorTruth& truth, const ScdqemOptions& scdqem,
                            double min_truth_depth_m = 0.0,
                            double max_truth_depth_m = std::numeric_limits<double>::infinity());

/// The demo's summary.json: per pair and over all pairs (medians, DCB/SDC, total points).
std::string SummaryJson(const std::string& bag, const std::vector<PairEvaluation>& pairs,
                        const DatasetScore& scdqem, const std::map<std::string, std::string>& diagnostics);

}  // namespace wide_baseline_stereo
