#include "rover_bag_writer.h"

#include <geometry_msgs/PoseStamped.h>
#include <nav_msgs/Odometry.h>
#include <sensor_msgs/CameraInfo.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_msgs/TFMessage.h>

#include <algorithm>
#include <cmath>

namespace wide_baseline_stereo {
namespace {

geometry_msgs::TransformStamped Transform(const Eigen::Isometry3d& parent_from_child,
                                          const ros::Time& stamp, const std::string& parent,
                                          const std::string& child) {
  geometry_msgs::TransformStamped transform = tf2::eigenToTransform(parent_from_child);
  transform.header.stamp = stamp;
  transform.header.frame_id = parent;
  transform.child_frame_id = child;
  return transform;
}

}  // namespace

RoverBagWriter::RoverBagWriter(const std::string& path, const RoverBagFrames& frames)
    : frames_(frames) {
  bag_.open(path, rosbag::bagmode::Write);
}

void RoverBagWriter::WriteCameraMount(const ros::Time& stamp,
                                      const Eigen::Isometry3d& base_from_camera) {
  tf2_msgs::TFMessage static_tf;
  static_tf.transforms.push_back(Transform(base_from_camera, stamp, frames_.base, frames_.camera));
  bag_.write("/tf_static", stamp, static_tf);
}

void RoverBagWriter::WriteOdometry(const ros::Time& stamp, const Eigen::Isometry3d& odom_from_base,
                                   double forward_speed_mps, double sigma_xy_m,
                                   double sigma_yaw_rad) {
  nav_msgs::Odometry odom;
  odom.header.stamp = stamp;
  odom.header.frame_id = frames_.odom;
  odom.child_frame_id = frames_.base;
  odom.pose.pose = tf2::toMsg(odom_from_base);
  const double xy = std::max(1e-4, sigma_xy_m), yaw = std::max(1e-4, sigma_yaw_rad);
  odom.pose.covariance[0] = odom.pose.covariance[7] = xy * xy;
  odom.pose.covariance[14] = odom.pose.covariance[21] = odom.pose.covariance[28] = 1e-6;
  odom.pose.covariance[35] = yaw * yaw;
  odom.twist.twist.linear.x = forward_speed_mps;
  bag_.write("/odom", stamp, odom);
  tf2_msgs::TFMessage tf;
  tf.transforms.push_back(Transform(odom_from_base, stamp, frames_.odom, frames_.base));
  bag_.write("/tf", stamp, tf);
}

void RoverBagWriter::WriteFrame(const ros::Time& stamp, uint32_t seq, sensor_msgs::Image image,
                                const Eigen::Matrix3d& K, const std::vector<double>& distortion,
                                const Eigen::Isometry3d& world_from_camera) {
  image.header.stamp = stamp;
  image.header.seq = seq;
  image.header.frame_id = frames_.camera;
  bag_.write("/mast_camera/image_raw", stamp, image);
  sensor_msgs::CameraInfo info;
  info.header = image.header;
  info.width = image.width;
  info.height = image.height;
  info.distortion_model = "plumb_bob";
  info.D = distortion.empty() ? std::vector<double>(5, 0.0) : distortion;
  info.D.resize(5, 0.0);
  info.K = {K(0, 0), K(0, 1), K(0, 2), 0, K(1, 1), K(1, 2), 0, 0, 1};
  info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  info.P = {K(0, 0), K(0, 1), K(0, 2), 0, 0, K(1, 1), K(1, 2), 0, 0, 0, 1, 0};
  bag_.write("/mast_camera/camera_info", stamp, info);
  geometry_msgs::PoseStamped truth;
  truth.header.stamp = stamp;
  truth.header.frame_id = frames_.world;
  truth.pose = tf2::toMsg(world_from_camera);
  bag_.write("/ground_truth/camera_pose", stamp, truth);
}

}  // namespace wide_baseline_stereo
