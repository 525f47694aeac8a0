// rostest (test/nodelet_reload.test): the nodelet is unloaded and loaded again, five times, in
// a running manager, taking frames in between. The manager's resident memory must not grow
// from cycle to cycle, and each new instance must work.
#include "image_conversions.h"
#include "nodelet_test_support.h"
#include "stereo_output_evaluation.h"

#include <geometry_msgs/TransformStamped.h>
#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <nodelet/NodeletLoad.h>
#include <nodelet/NodeletUnload.h>
#include <opencv2/core.hpp>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include <iostream>

namespace wbs = wide_baseline_stereo;
using wbs::testing_nodelet::DiagnosticValue;

TEST(Reload, UnloadAndLoadFiveTimesWithoutGrowth) {
  ros::NodeHandle node;
  const std::string manager = "/wide_baseline_stereo_manager";
  ASSERT_TRUE(ros::service::waitForService(manager + "/load_nodelet", ros::Duration(30)));
  ros::Publisher image_publisher = node.advertise<sensor_msgs::Image>("/mast_camera/image_raw", 5);
  ros::Publisher info_publisher = node.advertise<sensor_msgs::CameraInfo>("/mast_camera/camera_info", 5, true);
  ros::Publisher odom_publisher = node.advertise<nav_msgs::Odometry>("/odom", 50);
  tf2_ros::StaticTransformBroadcaster broadcaster;
  wbs::testing_nodelet::SendMastTransform(&broadcaster, false);
  sensor_msgs::CameraInfo info;
  info.header.frame_id = "mast_camera_optical_frame";
  info.width = 640;
  info.height = 480;
  info.K = {500, 0, 319.5, 0, 500, 239.5, 0, 0, 1};
  info_publisher.publish(info);
  wbs::OutputCollector collector(node, "/wide_baseline_stereo");
  ros::AsyncSpinner spinner(1);
  spinner.start();
  cv::Mat gray(480, 640, CV_8UC1);
  cv::randu(gray, 0, 255);

  std::vector<double> resident;
  for (int cycle = 0; cycle < 6; ++cycle) {
    if (cycle > 0) {
      nodelet::NodeletUnload unload;
      unload.request.name = "/wide_baseline_stereo";
      ASSERT_TRUE(ros::service::call(manager + "/unload_nodelet", unload)) << "cycle " << cycle;
      ASSERT_TRUE(unload.response.success);
      nodelet::NodeletLoad load;
      load.request.name = "/wide_baseline_stereo";
      load.request.type = "wide_baseline_stereo/WideBaselineStereoNodelet";
      load.request.remap_source_args = {"/image", "/camera_info", "/odom"};
      load.request.remap_target_args = {"/mast_camera/image_raw", "/mast_camera/camera_info", "/odom"};
      ASSERT_TRUE(ros::service::call(manager + "/load_nodelet", load)) << "cycle " << cycle;
      ASSERT_TRUE(load.response.success);
    }
    while (image_publisher.getNumSubscribers() == 0 && ros::ok()) ros::WallDuration(0.05).sleep();
    // Frames 2 cm apart: buffered (memory in use) without forming pairs.
    for (int i = 0; i < 40; ++i) {
      std_msgs::Header header;
      header.stamp = ros::Time::now();
      header.frame_id = "mast_camera_optical_frame";
      nav_msgs::Odometry odometry;
      odometry.header = header;
      odometry.header.frame_id = "odom";
      odometry.child_frame_id = "base_link";
      odometry.pose.pose.position.x = 0.02 * i;
      odometry.pose.pose.orientation.w = 1.0;
      odom_publisher.publish(odometry);
      image_publisher.publish(wbs::MatToImage(gray, header));
      ros::WallDuration(0.03).sleep();
    }
    // The new instance reports every frame it took.
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(10);
    std::map<std::string, std::string> diagnostics;
    while (ros::WallTime::now() < deadline) {
      diagnostics = collector.LatestDiagnostics();
      if (DiagnosticValue(diagnostics, "frames received") >= 40 && DiagnosticValue(diagnostics, "frames buffered") > 0) break;
      ros::WallDuration(0.2).sleep();
    }
    ASSERT_GE(DiagnosticValue(diagnostics, "frames received"), 35) << "cycle " << cycle << ": the instance took no frames";
    resident.push_back(DiagnosticValue(diagnostics, "resident MiB"));
    std::cout << "cycle " << cycle << ": resident " << resident.back() << " MiB, frames buffered "
              << DiagnosticValue(diagnostics, "frames buffered") << "\n";
  }
  spinner.stop();
  // Cycle 0 warms up allocators; afterwards the manager must stay flat.
  EXPECT_LT(resident.back() - resident[1], 20.0) << "the manager grew by reloading the nodelet";
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_nodelet_reload");
  return RUN_ALL_TESTS();
}
