// The nodelet as a standalone node: rosrun wide_baseline_stereo wide_baseline_stereo_node
//   image:=/mast_camera/image_raw camera_info:=/mast_camera/camera_info odom:=/odom
// Parameters in its private namespace, as for the nodelet (config/wide_baseline_stereo.yaml).
#include "wide_baseline_stereo_nodelet.h"

#include <ros/ros.h>

int main(int argc, char** argv) {
  ros::init(argc, argv, "wide_baseline_stereo");
  wide_baseline_stereo::WideBaselineStereoNodelet nodelet;
  try {
    nodelet.init(ros::this_node::getName(), ros::names::getRemappings(), nodelet::V_string());
  } catch (const std::exception& exception) {
    ROS_FATAL("%s", exception.what());
    return 2;
  }
  ros::spin();
  return 0;
}
