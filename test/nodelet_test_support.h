#pragma once
// Shared by the nodelet's rostest nodes: reading its diagnostics, and the mast's transform.

#include <geometry_msgs/TransformStamped.h>
#include <ros/time.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include <cmath>
#include <map>
#include <string>

namespace wide_baseline_stereo {
namespace testing_nodelet {

/// A numeric diagnostic value, or -1 when the nodelet has not reported it.
inline double DiagnosticValue(const std::map<std::string, std::string>& diagnostics, const std::string& key) {
  const auto found = diagnostics.find(key);
  return found == diagnostics.end() ? -1.0 : std::stod(found->second);
}

/// base_link -> mast_camera_optical_frame: the identity, or (sideways) optical z along base +y
/// and optical x along base +x, so that driving along x moves the camera sideways.
inline void SendMastTransform(tf2_ros::StaticTransformBroadcaster* broadcaster, bool sideways) {
  geometry_msgs::TransformStamped mount;
  mount.header.stamp = ros::Time::now();
  mount.header.frame_id = "base_link";
  mount.child_frame_id = "mast_camera_optical_frame";
  mount.transform.rotation.x = sideways ? -std::sqrt(0.5) : 0.0;
  mount.transform.rotation.w = sideways ? std::sqrt(0.5) : 1.0;
  broadcaster->sendTransform(mount);
}

}  // namespace testing_nodelet
}  // namespace wide_baseline_stereo
