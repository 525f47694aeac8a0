#include "stereo_output_evaluation.h"

#include "image_conversions.h"
#include "wide_baseline_stereo/options_io.h"
#include "wide_baseline_stereo/statistics.h"

#include <cv_bridge/cv_bridge.h>
#include <geometry_msgs/PoseStamped.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <tf2_eigen/tf2_eigen.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace wide_baseline_stereo {
namespace {

Eigen::Isometry3d FromPose(const geometry_msgs::Pose& pose) {
  Eigen::Isometry3d transform;
  tf2::fromMsg(pose, transform);
  return transform;
}

cv::Mat ToFloat(const sensor_msgs::Image& image) {
  try {
    return cv_bridge::toCvCopy(image, "32FC1")->image;
  } catch (const std::exception&) {
    return cv::Mat();
  }
}

}  // namespace

std::string SimulatorTruth::Load(const std::string& bag_path) {
  path_ = bag_path;
  try {
    rosbag::Bag bag(bag_path, rosbag::bagmode::Read);
    rosbag::View view(bag, rosbag::TopicQuery(std::vector<std::string>{"/ground_truth/camera_pose", "/mast_camera/camera_info"}));
    bool have_camera = false;
    for (const rosbag::MessageInstance& message : view) {
      if (const auto pose = message.instantiate<geometry_msgs::PoseStamped>()) {
        poses_[pose->header.stamp.toSec()] = FromPose(pose->pose);
        last_image_stamp_s_ = std::max(last_image_stamp_s_, pose->header.stamp.toSec());
      } else if (const auto info = message.instantiate<sensor_msgs::CameraInfo>(); info && !have_camera) {
        std::vector<double> distortion;
        std::string error;
        if (!CameraFromInfo(*info, &camera_, &distortion, &error)) return bag_path + ": " + error;
        have_camera = true;
      }
    }
    has_dense_depth_ =
        rosbag::View(bag, rosbag::TopicQuery(std::string("/ground_truth/depth"))).size() > 0;
    if (poses_.empty() || !have_camera) {
      return bag_path + ": no /ground_truth/camera_pose or /mast_camera/camera_info (not a simulator bag?)";
    }
  } catch (const std::exception& exception) {
    return bag_path + ": " + exception.what();
  }
  return "";
}

bool SimulatorTruth::Pose(double stamp_s, Eigen::Isometry3d* world_from_camera) const {
  const auto found = poses_.lower_bound(stamp_s - 1e-6);
  if (found == poses_.end() || std::abs(found->first - stamp_s) > 1e-6) return false;
  *world_from_camera = found->second;
  return true;
}

std::string SimulatorTruth::Depth(double stamp_s, cv::Mat* depth) const {
  try {
    rosbag::Bag bag(path_, rosbag::bagmode::Read);
    rosbag::View view(bag, rosbag::TopicQuery(std::string("/ground_truth/depth")), ros::Time(stamp_s) - ros::Duration(1e-3),
                      ros::Time(stamp_s) + ros::Duration(1e-3));
    for (const rosbag::MessageInstance& message : view) {
      if (const auto image = message.instantiate<sensor_msgs::Image>()) {
        *depth = ToFloat(*image);
        if (!depth->empty()) return "";
      }
    }
  } catch (const std::exception& exception) {
    return path_ + ": " + exception.what();
  }
  return path_ + ": no ground_truth/depth at " + std::to_string(stamp_s) + " s";
}

std::string SimulatorTruth::SurveyedDepth(double stamp_s, double other_stamp_s,
                                          cv::Mat* depth) const {
  const auto kept = surveyed_depth_.find({stamp_s, other_stamp_s});
  if (kept != surveyed_depth_.end()) {
    *depth = kept->second;
    return "";
  }
  Eigen::Isometry3d world_a, world_b;
  if (!Pose(stamp_s, &world_a) || !Pose(other_stamp_s, &world_b))
    return path_ + ": no ground_truth/camera_pose at " + std::to_string(stamp_s) + " or " +
           std::to_string(other_stamp_s) + " s";
  std::map<double, cv::Mat> images;
  try {
    rosbag::Bag bag(path_, rosbag::bagmode::Read);
    for (double stamp : {stamp_s, other_stamp_s}) {
      rosbag::View view(bag, rosbag::TopicQuery(std::string("/mast_camera/image_raw")),
                        ros::Time(stamp) - ros::Duration(1e-3),
                        ros::Time(stamp) + ros::Duration(1e-3));
      for (const rosbag::MessageInstance& message : view) {
        const auto image = message.instantiate<sensor_msgs::Image>();
        std::string error;
        if (image && !ImageToGray8(*image, &images[stamp], &error)) return path_ + ": " + error;
      }
    }
  } catch (const std::exception& exception) {
    return path_ + ": " + exception.what();
  }
  if (images[stamp_s].empty() || images[other_stamp_s].empty())
    return path_ + ": no mast_camera/image_raw at " + std::to_string(stamp_s) + " or " +
           std::to_string(other_stamp_s) + " s";
  const std::vector<SurveyedPoint> points = SurveyedPoints(
      images[stamp_s], images[other_stamp_s], camera_.K(), world_a.inverse() * world_b);
  *depth = SparseDepthImage(points, images[stamp_s].size());
  surveyed_depth_[{stamp_s, other_stamp_s}] = *depth;
  return "";
}

OutputCollector::OutputCollector(ros::NodeHandle& node, const std::string& ns) {
  subscribers_.push_back(node.subscribe(ns + "/motion", 20, &OutputCollector::OnMotion, this));
  subscribers_.push_back(node.subscribe(ns + "/points2", 5, &OutputCollector::OnCloud, this));
  subscribers_.push_back(node.subscribe(ns + "/left/image_rect", 5, &OutputCollector::OnLeft, this));
  subscribers_.push_back(node.subscribe(ns + "/right/image_rect", 5, &OutputCollector::OnRight, this));
  subscribers_.push_back(node.subscribe(ns + "/disparity", 5, &OutputCollector::OnDisparity, this));
  subscribers_.push_back(
      node.subscribe(ns + "/left/camera_info", 5, &OutputCollector::OnLeftInfo, this));
  subscribers_.push_back(node.subscribe("/tf", 100, &OutputCollector::OnTf, this));
  subscribers_.push_back(node.subscribe("/diagnostics", 20, &OutputCollector::OnDiagnostics, this));
}

void OutputCollector::OnMotion(const WideBaselineMotion::ConstPtr& motion) {
  std::lock_guard<std::mutex> lock(mutex_);
  pairs_[motion->later_stamp.toSec()].motion = *motion;
}
void OutputCollector::OnCloud(const sensor_msgs::PointCloud2ConstPtr& cloud) {
  std::lock_guard<std::mutex> lock(mutex_);
  pairs_[cloud->header.stamp.toSec()].cloud = cloud;
}
void OutputCollector::OnLeft(const sensor_msgs::ImageConstPtr& image) { StoreRectified(*image, &PairOutputs::left_rect); }
void OutputCollector::OnRight(const sensor_msgs::ImageConstPtr& image) { StoreRectified(*image, &PairOutputs::right_rect); }
void OutputCollector::StoreRectified(const sensor_msgs::Image& image, cv::Mat PairOutputs::*view) {
  std::string error;
  cv::Mat gray;
  if (!ImageToGray8(image, &gray, &error)) return;  // the nodelet publishes mono8; nothing else is scored
  std::lock_guard<std::mutex> lock(mutex_);
  pairs_[image.header.stamp.toSec()].*view = gray;
}
void OutputCollector::OnDisparity(const stereo_msgs::DisparityImageConstPtr& disparity) {
  cv::Mat values = ToFloat(disparity->image);
  if (values.empty()) return;
  values.setTo(std::numeric_limits<float>::quiet_NaN(), values < disparity->min_disparity);
  std::lock_guard<std::mutex> lock(mutex_);
  PairOutputs& pair = pairs_[disparity->header.stamp.toSec()];
  pair.disparity = values;
  pair.disparity_f = disparity->f;
  pair.disparity_T = disparity->T;
}
void OutputCollector::OnLeftInfo(const sensor_msgs::CameraInfoConstPtr& info) {
  std::lock_guard<std::mutex> lock(mutex_);
  pairs_[info->header.stamp.toSec()].left_info = info;
}
void OutputCollector::OnTf(const tf2_msgs::TFMessageConstPtr& message) {
  const std::string suffix = "_rectified";
  for (const geometry_msgs::TransformStamped& transform : message->transforms) {
    const std::string& child = transform.child_frame_id;
    if (child.size() < suffix.size() ||
        child.compare(child.size() - suffix.size(), suffix.size(), suffix) != 0) {
      continue;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    PairOutputs& pair = pairs_[transform.header.stamp.toSec()];
    pair.rectified_tf_parent = transform.header.frame_id;
    pair.T_parent_rectified = tf2::transformToEigen(transform);
  }
}
void OutputCollector::OnDiagnostics(const diagnostic_msgs::DiagnosticArrayConstPtr& array) {
  for (const auto& status : array->status) {
    if (status.name.find("wide-baseline stereo") == std::string::npos) continue;
    std::lock_guard<std::mutex> lock(mutex_);
    diagnostics_.clear();
    diagnostics_["level"] = std::to_string(static_cast<int>(status.level));
    diagnostics_["message"] = status.message;
    for (const auto& value : status.values) diagnostics_[value.key] = value.value;
  }
}

bool OutputCollector::Idle(long frames) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto count = [this](const std::string& key) {
    const auto found = diagnostics_.find(key);
    return found == diagnostics_.end() ? -1L : std::stol(found->second);
  };
  const long formed = count("pairs formed"), processed = count("pairs processed"),
             dropped = count("pairs dropped (worker busy)");
  if (count("frames received") < frames || formed < 0 || processed + dropped < formed) return false;
  long motions = 0;
  for (const auto& [stamp, pair] : pairs_) motions += pair.motion.later_stamp.isZero() ? 0 : 1;
  return motions >= processed;
}

std::map<double, PairOutputs> OutputCollector::Pairs() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::map<double, PairOutputs> complete;
  for (const auto& [stamp, pair] : pairs_) {
    if (!pair.motion.later_stamp.isZero()) complete[stamp] = pair;
  }
  return complete;
}

std::map<std::string, std::string> OutputCollector::LatestDiagnostics() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return diagnostics_;
}

PairEvaluation EvaluatePair(const PairOutputs& outputs, const SimulatorTruth& truth, const ScdqemOptions& scdqem,
                            double min_truth_depth_m, double max_truth_depth_m) {
  PairEvaluation evaluation;
  const WideBaselineMotion& motion = outputs.motion;
  evaluation.earlier_stamp_s = motion.earlier_stamp.toSec();
  evaluation.later_stamp_s = motion.later_stamp.toSec();
  evaluation.baseline_m = motion.baseline_m;
  evaluation.latency_s = motion.latency_s;
  evaluation.seconds_motion = motion.seconds_motion;
  evaluation.seconds_rectify = motion.seconds_rectify;
  evaluation.seconds_disparity = motion.seconds_disparity;
  evaluation.seconds_triangulate = motion.seconds_triangulate;
  evaluation.seconds_motion_dense = motion.seconds_motion_dense;
  evaluation.min_disparity_px = motion.min_disparity_px;
  evaluation.max_disparity_px = motion.max_disparity_px;
  evaluation.seconds_disparity_guide = motion.seconds_disparity_guide;
  evaluation.seconds_disparity_matching = motion.seconds_disparity_matching;
  evaluation.seconds_disparity_subpixel_steps = motion.seconds_disparity_subpixel_steps;
  evaluation.seconds_disparity_centre_test = motion.seconds_disparity_centre_test;
  evaluation.seconds_disparity_filters = motion.seconds_disparity_filters;
  evaluation.seconds_disparity_sigma = motion.seconds_disparity_sigma;
  evaluation.ok = motion.ok;
  evaluation.failure = motion.failure;
  Eigen::Isometry3d world_cam0, world_cam1;
  if (truth.Pose(evaluation.earlier_stamp_s, &world_cam0) && truth.Pose(evaluation.later_stamp_s, &world_cam1)) {
    const Eigen::Isometry3d true_motion = world_cam0.inverse() * world_cam1;
    evaluation.rotation_error_deg = RotationErrorDeg(FromPose(motion.refined), true_motion);
    evaluation.direction_error_deg = DirectionErrorDeg(FromPose(motion.refined), true_motion);
    evaluation.prior_rotation_error_deg = RotationErrorDeg(FromPose(motion.prior), true_motion);
    evaluation.prior_direction_error_deg = DirectionErrorDeg(FromPose(motion.prior), true_motion);
    evaluation.true_baseline_m = true_motion.translation().norm();
    // On the rectified frame's axes (Rectify's, from the refined motion): y is the yaw.
    const Eigen::Isometry3d refined = FromPose(motion.refined);
    evaluation.rotation_error_axes_deg =
        RotationErrorAxesDeg(refined, true_motion, RectifiedFromCamera0(refined));
  }
  if (outputs.cloud) {
    const std::vector<TriangulatedPoint> points = CloudPoints(*outputs.cloud);
    evaluation.points = static_cast<int>(points.size());
    if (outputs.left_info && !outputs.disparity.empty() &&
        outputs.rectified_tf_parent == outputs.cloud->header.frame_id &&
        std::isfinite(outputs.disparity_T)) {
      // The cloud in the broadcast frame, projected with the published rectified camera.
      const Eigen::Isometry3d rectified_from_cloud = outputs.T_parent_rectified.inverse();
      const boost::array<double, 12>& P = outputs.left_info->P;
      std::vector<double> errors;
      for (size_t i = 0; i < points.size(); i += 7) {  // every 7th point is plenty
        const Eigen::Vector3d p =
            rectified_from_cloud * Eigen::Vector3d(points[i].x, points[i].y, points[i].z);
        if (!(p.z() > 0)) continue;
        const int u = static_cast<int>(std::lround(P[0] * p.x() / p.z() + P[2]));
        const int v = static_cast<int>(std::lround(P[5] * p.y() / p.z() + P[6]));
        if (u < 0 || v < 0 || u >= outputs.disparity.cols || v >= outputs.disparity.rows) continue;
        const float d = outputs.disparity.at<float>(v, u);
        if (std::isfinite(d))
          errors.push_back(std::abs(d - outputs.disparity_f * outputs.disparity_T / p.z()));
      }
      if (!errors.empty()) evaluation.rectified_frame_disparity_error_px = Median(errors);
    }
    // The cloud is in odom through camera 0's odometry pose whichever view is left
    // (CloudFrameInOdom): undo exactly that pose and compare with camera 0's truth, so the
    // comparison measures stereo, not odometry drift.
    const Eigen::Isometry3d odom_from_camera0 = FromPose(motion.camera0_in_odom);
    cv::Mat depth;
    const std::string no_depth =
        truth.has_dense_depth() ? truth.Depth(evaluation.earlier_stamp_s, &depth)
                                : truth.SurveyedDepth(evaluation.earlier_stamp_s, evaluation.later_stamp_s, &depth);
    if (no_depth.empty()) {
      evaluation.depth =
          CompareToTruthDepth(points, odom_from_camera0.inverse(), truth.camera(), depth, min_truth_depth_m,
                              max_truth_depth_m);
      evaluation.far_odometry_length = SummariseDepthBand(
          TruthDepthErrors(points, odom_from_camera0.inverse(), truth.camera(), depth), kFarBandMinM, kFarBandMaxM);
      if (std::isfinite(evaluation.true_baseline_m) && evaluation.baseline_m > 0) {
        const double scale = evaluation.true_baseline_m / evaluation.baseline_m;
        evaluation.depth_true_length =
            CompareToTruthDepth(points, odom_from_camera0.inverse(), truth.camera(), depth, min_truth_depth_m,
                                max_truth_depth_m, scale);
        evaluation.far_true_length =
            SummariseDepthBand(TruthDepthErrors(points, odom_from_camera0.inverse(), truth.camera(), depth, scale),
                               kFarBandMinM, kFarBandMaxM);
      }
    }
  }
  if (!outputs.left_rect.empty() && !outputs.right_rect.empty()) {
    evaluation.scdqem = ScorePair(outputs.left_rect, outputs.right_rect, cv::Mat(), cv::Mat(), scdqem);
  } else {
    evaluation.scdqem.error = "no rectified pair received";
  }
  return evaluation;
}

namespace {
std::string BandFiguresJson(const DepthBandFigures& band) {
  std::ostringstream json;
  json << "{\"count\": " << band.count << ", \"median_abs_relative\": " << JsonNumber(band.median_abs_relative)
       << ", \"bias_relative\": " << JsonNumber(band.bias_relative)
       << ", \"within_1_sigma\": " << JsonNumber(band.within_1_sigma)
       << ", \"within_3_sigma\": " << JsonNumber(band.within_3_sigma)
       << ", \"beyond_5_sigma\": " << JsonNumber(band.beyond_5_sigma) << "}";
  return json.str();
}
}  // namespace

std::string SummaryJson(const std::string& bag, const std::vector<PairEvaluation>& pairs,
                        const DatasetScore& scdqem, const std::map<std::string, std::string>& diagnostics) {
  std::ostringstream json;
  std::vector<double> far_median, far_bias;
  std::vector<double> rotation, direction, prior_rotation, prior_direction, depth_median, latency;
  long points = 0;
  int ok = 0;
  json << "{\n  \"bag\": " << JsonString(bag) << ",\n  \"pairs\": [";
  for (size_t i = 0; i < pairs.size(); ++i) {
    const PairEvaluation& p = pairs[i];
    json << (i ? "," : "") << "\n    {\"earlier_stamp\": " << JsonNumber(p.earlier_stamp_s)
         << ", \"later_stamp\": " << JsonNumber(p.later_stamp_s)
         << ", \"baseline_m\": " << JsonNumber(p.baseline_m)
         << ", \"ok\": " << (p.ok ? "true" : "false") << ", \"failure\": " << JsonString(p.failure)
         << ",\n     \"rotation_error_deg\": " << JsonNumber(p.rotation_error_deg)
         << ", \"direction_error_deg\": " << JsonNumber(p.direction_error_deg)
         << ", \"prior_rotation_error_deg\": " << JsonNumber(p.prior_rotation_error_deg)
         << ", \"prior_direction_error_deg\": " << JsonNumber(p.prior_direction_error_deg)
         << ",\n     \"points\": " << p.points << ", \"depth_compared\": " << p.depth.compared
         << ", \"depth_median_abs_relative\": "
         << JsonNumber(p.depth.compared ? p.depth.median_abs_relative : NAN)
         << ", \"depth_within_5_percent\": "
         << JsonNumber(p.depth.compared ? p.depth.within_5_percent : NAN)
         << ", \"depth_rms_m\": " << JsonNumber(p.depth.compared ? p.depth.rms_m : NAN)
         << ", \"depth_bias_m\": " << JsonNumber(p.depth.compared ? p.depth.bias_m : NAN)
         << ", \"depth_within_3_sigma\": "
         << JsonNumber(p.depth.compared ? p.depth.within_3_sigma : NAN)
         << ", \"depth_beyond_5_sigma\": "
         << JsonNumber(p.depth.compared ? p.depth.beyond_5_sigma : NAN)
         << ", \"depth_within_1_sigma\": "
         << JsonNumber(p.depth.compared ? p.depth.within_1_sigma : NAN)
         << ", \"depth_z_rms\": " << JsonNumber(p.depth.compared ? p.depth.z_rms : NAN)
         << ", \"true_baseline_m\": " << JsonNumber(p.true_baseline_m)
         << ",\n     \"rotation_error_axes_deg\": [" << JsonNumber(p.rotation_error_axes_deg.x())
         << ", " << JsonNumber(p.rotation_error_axes_deg.y()) << ", "
         << JsonNumber(p.rotation_error_axes_deg.z()) << "]"
         << ",\n     \"far_0_5_to_2_km\": {\"true_length\": " << BandFiguresJson(p.far_true_length)
         << ", \"odometry_length\": " << BandFiguresJson(p.far_odometry_length) << "}"
         << ",\n     \"depth_bands\": [";
    for (size_t b = 0; b < p.depth.bands.size(); ++b) {
      const DepthComparison::Band& odometry = p.depth.bands[b];
      const bool has_true = b < p.depth_true_length.bands.size();
      const DepthComparison::Band true_length = has_true ? p.depth_true_length.bands[b] : DepthComparison::Band();
      json << (b ? ", " : "") << "\n       {\"min_depth_m\": " << JsonNumber(odometry.min_depth_m)
           << ", \"max_depth_m\": " << JsonNumber(odometry.max_depth_m)
           << ", \"count\": " << odometry.count
           << ", \"median_abs_relative\": " << JsonNumber(odometry.median_abs_relative)
           << ", \"bias_relative\": " << JsonNumber(odometry.median_relative)
           << ", \"rms_m\": " << JsonNumber(odometry.rms_m)
           << ", \"within_1_sigma\": " << JsonNumber(odometry.within_1_sigma)
           << ", \"within_2_sigma\": " << JsonNumber(odometry.within_2_sigma)
           << ", \"within_3_sigma\": " << JsonNumber(odometry.within_3_sigma)
           << ", \"beyond_5_sigma\": " << JsonNumber(odometry.beyond_5_sigma)
           << ", \"z_rms\": " << JsonNumber(odometry.z_rms)
           << ", \"true_length_median_abs_relative\": "
           << JsonNumber(true_length.median_abs_relative)
           << ", \"true_length_bias_relative\": " << JsonNumber(true_length.median_relative)
           << ", \"true_length_rms_m\": " << JsonNumber(true_length.rms_m) << "}";
    }
    json << "]"
         << ",\n     \"depth_bins\": [";
    for (size_t b = 0; b < p.depth.bins.size(); ++b) {
      const auto& bin = p.depth.bins[b];
      json << (b ? ", " : "") << "{\"min_depth_m\": " << JsonNumber(bin.min_depth_m) << ", \"count\": " << bin.count
           << ", \"rms_m\": " << JsonNumber(bin.rms_m) << ", \"bias_m\": " << JsonNumber(bin.bias_m)
           << ", \"predicted_sigma_m\": " << JsonNumber(bin.median_predicted_sigma_m) << "}";
    }
    json << "],\n     \"avdisc_px\": "
         << JsonNumber(p.scdqem.error.empty() ? p.scdqem.calibration.avdisc : NAN)
         << ", \"rectified_matches_kept\": " << p.scdqem.calibration.matches_kept
         << ", \"latency_s\": " << JsonNumber(p.latency_s)
         << ",\n     \"seconds_motion\": " << JsonNumber(p.seconds_motion)
         << ", \"seconds_rectify\": " << JsonNumber(p.seconds_rectify)
         << ", \"seconds_disparity\": " << JsonNumber(p.seconds_disparity)
         << ", \"seconds_triangulate\": " << JsonNumber(p.seconds_triangulate)
         << ", \"seconds_motion_dense\": " << JsonNumber(p.seconds_motion_dense)
         << ", \"min_disparity_px\": " << p.min_disparity_px << ", \"max_disparity_px\": " << p.max_disparity_px
         << ",\n     \"seconds_disparity_guide\": " << JsonNumber(p.seconds_disparity_guide)
         << ", \"seconds_disparity_matching\": " << JsonNumber(p.seconds_disparity_matching)
         << ", \"seconds_disparity_subpixel_steps\": " << JsonNumber(p.seconds_disparity_subpixel_steps)
         << ", \"seconds_disparity_centre_test\": " << JsonNumber(p.seconds_disparity_centre_test)
         << ", \"seconds_disparity_filters\": " << JsonNumber(p.seconds_disparity_filters)
         << ", \"seconds_disparity_sigma\": " << JsonNumber(p.seconds_disparity_sigma) << "}";
    if (p.ok) ++ok;
    rotation.push_back(p.rotation_error_deg);
    direction.push_back(p.direction_error_deg);
    prior_rotation.push_back(p.prior_rotation_error_deg);
    prior_direction.push_back(p.prior_direction_error_deg);
    if (p.depth.compared) depth_median.push_back(p.depth.median_abs_relative);
    if (p.far_true_length.count > 0) {
      far_median.push_back(p.far_true_length.median_abs_relative);
      far_bias.push_back(p.far_true_length.bias_relative);
    }
    latency.push_back(p.latency_s);
    points += p.points;
  }
  json << "\n  ],\n  \"pairs_processed\": " << pairs.size() << ",\n  \"pairs_ok\": " << ok
       << ",\n  \"point_count\": " << points
       << ",\n  \"motion_rotation_error_deg_median\": " << JsonNumber(Median(rotation))
       << ",\n  \"motion_direction_error_deg_median\": " << JsonNumber(Median(direction))
       << ",\n  \"prior_rotation_error_deg_median\": " << JsonNumber(Median(prior_rotation))
       << ",\n  \"prior_direction_error_deg_median\": " << JsonNumber(Median(prior_direction))
       << ",\n  \"range_error_median_relative\": " << JsonNumber(Median(depth_median))
       << ",\n  \"far_0_5_to_2_km_median_abs_relative\": " << JsonNumber(Median(far_median))
       << ",\n  \"far_0_5_to_2_km_bias_relative\": " << JsonNumber(Median(far_bias))
       << ",\n  \"latency_s_median\": " << JsonNumber(Median(latency))
       << ",\n  \"rectified_dcb\": " << JsonNumber(scdqem.pairs ? scdqem.dcb : NAN)
       << ",\n  \"rectified_sdc\": " << JsonNumber(scdqem.pairs ? scdqem.sdc : NAN)
       << ",\n  \"diagnostics\": {";
  size_t i = 0;
  for (const auto& [key, value] : diagnostics) {
    json << (i++ ? ", " : "") << "\n    " << JsonString(key) << ": " << JsonString(value);
  }
  json << "\n  }\n}\n";
  return json.str();
}

}  // namespace wide_baseline_stereo
