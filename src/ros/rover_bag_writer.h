#pragma once
// Writes a mast-camera recording as the rover's drivers publish it, with its ground truth:
// mast_camera/image_raw, mast_camera/camera_info, odom (nav_msgs/Odometry), /tf (odom ->
// base_link), /tf_static (base_link -> the camera's optical frame) and ground_truth/camera_pose
// (PoseStamped in the world frame). The terrain simulator and sequence_to_bag share it.

#include <rosbag/bag.h>
#include <sensor_msgs/Image.h>
#include <Eigen/Geometry>

#include <string>
#include <vector>

namespace wide_baseline_stereo {

struct RoverBagFrames {
  std::string world = "world";
  std::string odom = "odom";
  std::string base = "base_link";
  std::string camera = "mast_camera_optical_frame";
};

class RoverBagWriter {
 public:
  /// Opens `path` for writing; throws rosbag::BagException.
  explicit RoverBagWriter(const std::string& path, const RoverBagFrames& frames = RoverBagFrames());
  void WriteCameraMount(const ros::Time& stamp, const Eigen::Isometry3d& base_from_camera);
  /// odom and /tf; the pose covariance states sigma_xy_m on x, y and sigma_yaw_rad on yaw.
  void WriteOdometry(const ros::Time& stamp, const Eigen::Isometry3d& odom_from_base,
                     double forward_speed_mps, double sigma_xy_m, double sigma_yaw_rad);
  /// image_raw (its header's frame_id set to the camera frame), camera_info (plumb_bob,
  /// `distortion` k1 k2 p1 p2 k3, empty = none) and ground_truth/camera_pose.
  void WriteFrame(const ros::Time& stamp, uint32_t seq, sensor_msgs::Image image,
                  const Eigen::Matrix3d& K, const std::vector<double>& distortion,
                  const Eigen::Isometry3d& world_from_camera);
  rosbag::Bag& bag() { return bag_; }
  const RoverBagFrames& frames() const { return frames_; }
  void Close() { bag_.close(); }

 private:
  rosbag::Bag bag_;
  RoverBagFrames frames_;
};

}  // namespace wide_baseline_stereo
