// rostest (test/nodelet_soak.test, and nodelet_soak_multithreaded.test with the input callbacks
// on the manager's worker threads and odometry at ten times the image rate): 1024x768 images
// and odometry at 30 Hz for `duration_s`, of a textured plane 20 m away seen by a camera moving
// sideways at 0.5 m/s. Asserts that no queue grows, that resident memory stays bounded after
// warm-up, that latency stays bounded, that every frame is accounted for (received, paired or
// dropped and counted), that no two callbacks ran on the nodelet's shared state at once, and
// that the matcher ran the best kernel this CPU has, with the guide narrowing every band of rows.
#include "image_conversions.h"
#include "nodelet_test_support.h"
#include "stereo_output_evaluation.h"
#include "wide_baseline_stereo/stereo/dense/dense_matching.h"

#include <geometry_msgs/TransformStamped.h>
#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <opencv2/imgproc.hpp>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include <algorithm>
#include <iostream>

namespace wbs = wide_baseline_stereo;
using wbs::testing_nodelet::DiagnosticValue;

TEST(Soak, ThirtyHertzForAMinuteHoldsQueuesMemoryAndLatency) {
  ros::NodeHandle node, private_node("~");
  const double duration_s = private_node.param("duration_s", 60.0);
  const double rate_hz = private_node.param("rate_hz", 30.0);
  // Odometry messages per image, the last at the image's stamp (more: more callbacks that race
  // the images' on a multi-threaded queue).
  const int odometry_per_frame = std::max(1, private_node.param("odometry_per_frame", 1));
  const double speed_mps = 0.5, depth_m = 20.0, focal_px = 800.0;
  const int width = 1024, height = 768;
  ros::Publisher image_publisher = node.advertise<sensor_msgs::Image>("/mast_camera/image_raw", 5);
  ros::Publisher info_publisher = node.advertise<sensor_msgs::CameraInfo>("/mast_camera/camera_info", 5);
  ros::Publisher odom_publisher = node.advertise<nav_msgs::Odometry>("/odom", 50);
  tf2_ros::StaticTransformBroadcaster broadcaster;
  wbs::testing_nodelet::SendMastTransform(&broadcaster, true);
  wbs::OutputCollector collector(node, "/wide_baseline_stereo");
  ros::AsyncSpinner spinner(1);
  spinner.start();
  while (image_publisher.getNumSubscribers() == 0 && ros::ok()) ros::WallDuration(0.1).sleep();

  // A plane of blurred noise, wide enough for the whole traverse: x moves f x / Z px.
  const int travel_px = static_cast<int>(focal_px * speed_mps * duration_s / depth_m) + 16;
  cv::Mat texture(height, width + travel_px, CV_8UC1);
  cv::randu(texture, 0, 255);
  cv::GaussianBlur(texture, texture, cv::Size(0, 0), 1.2);
  cv::normalize(texture, texture, 0, 255, cv::NORM_MINMAX);
  sensor_msgs::CameraInfo info;
  info.header.frame_id = "mast_camera_optical_frame";
  info.width = width;
  info.height = height;
  info.distortion_model = "plumb_bob";
  info.D = {0, 0, 0, 0, 0};
  info.K = {focal_px, 0, (width - 1) / 2.0, 0, focal_px, (height - 1) / 2.0, 0, 0, 1};

  const ros::WallTime start = ros::WallTime::now();
  ros::WallRate rate(rate_hz);
  long frames_sent = 0;
  double rss_after_warmup = -1, rss_max = 0, buffered_max = 0, waiting_max = 0;
  while (ros::ok()) {
    const double elapsed = (ros::WallTime::now() - start).toSec();
    if (elapsed > duration_s) break;
    const double x = speed_mps * elapsed;
    std_msgs::Header header;
    header.stamp = ros::Time::now();
    header.frame_id = "mast_camera_optical_frame";
    for (int i = odometry_per_frame - 1; i >= 0; --i) {
      const double before_s = i / (rate_hz * odometry_per_frame);
      nav_msgs::Odometry odometry;
      odometry.header.stamp = header.stamp - ros::Duration(before_s);
      odometry.header.frame_id = "odom";
      odometry.child_frame_id = "base_link";
      odometry.pose.pose.position.x = x - speed_mps * before_s;
      odometry.pose.pose.orientation.w = 1.0;
      odom_publisher.publish(odometry);
    }
    info.header.stamp = header.stamp;
    info_publisher.publish(info);
    const int offset = static_cast<int>(std::lround(focal_px * x / depth_m));
    image_publisher.publish(wbs::MatToImage(texture(cv::Rect(offset, 0, width, height)).clone(), header));
    ++frames_sent;
    const auto diagnostics = collector.LatestDiagnostics();
    buffered_max = std::max(buffered_max, DiagnosticValue(diagnostics, "frames buffered"));
    waiting_max = std::max(waiting_max, DiagnosticValue(diagnostics, "frames waiting for odometry"));
    const double rss = DiagnosticValue(diagnostics, "resident MiB");
    if (elapsed > 15.0 && rss_after_warmup < 0 && rss > 0) rss_after_warmup = rss;
    rss_max = std::max(rss_max, rss);
    rate.sleep();
  }
  // Let the worker finish and diagnostics catch up.
  std::map<std::string, std::string> diagnostics;
  for (int i = 0; i < 30; ++i) {
    ros::WallDuration(1.0).sleep();
    diagnostics = collector.LatestDiagnostics();
    const double formed = DiagnosticValue(diagnostics, "pairs formed");
    if (DiagnosticValue(diagnostics, "frames received") >= frames_sent &&
        DiagnosticValue(diagnostics, "pairs processed") + DiagnosticValue(diagnostics, "pairs dropped (worker busy)") >= formed) {
      break;
    }
  }
  spinner.stop();
  const double received = DiagnosticValue(diagnostics, "frames received");
  const double formed = DiagnosticValue(diagnostics, "pairs formed");
  const double processed = DiagnosticValue(diagnostics, "pairs processed");
  const double dropped = DiagnosticValue(diagnostics, "pairs dropped (worker busy)");
  const double succeeded = DiagnosticValue(diagnostics, "pairs succeeded");
  const double p99 = DiagnosticValue(diagnostics, "latency p99 s");
  const double rss_end = DiagnosticValue(diagnostics, "resident MiB");
  std::cout << "soak: " << frames_sent << " frames sent in " << duration_s << " s, " << received
            << " received; pairs formed " << formed << ", processed " << processed << " (" << succeeded
            << " succeeded), dropped " << dropped << " (" << 100.0 * dropped / std::max(1.0, formed)
            << " %); frames buffered at most " << buffered_max << ", waiting at most " << waiting_max
            << "; resident " << rss_after_warmup << " MiB after warm-up, " << rss_end << " MiB at the end, "
            << rss_max << " at most; latency p99 " << p99 << " s, median " << DiagnosticValue(diagnostics, "latency median s")
            << " s\n";
  // Which kernel the matcher ran and how much of the range the guide left it: a plane at one
  // depth holds a narrow span, so the guide narrows every band.
  const auto kernel = diagnostics.find("disparity kernel");
  ASSERT_NE(kernel, diagnostics.end()) << "no disparity kernel in the diagnostics";
  EXPECT_EQ(kernel->second, wbs::SemiGlobalKernelFor("auto")) << "rover.launch runs sgm_kernel auto";
  ASSERT_EQ(diagnostics.count("disparity sigma source"), 1u);
  EXPECT_EQ(diagnostics.at("disparity sigma source"), "cost_fit");
  const double searched = DiagnosticValue(diagnostics, "disparity searched fraction last");
  const double guided_bands = DiagnosticValue(diagnostics, "disparity guided bands last");
  std::cout << "soak: disparity kernel " << kernel->second << ", searched fraction " << searched
            << ", guided bands " << guided_bands << "\n";
  // 768 rows in bands of sgm_guide_band_rows 64: all 12 narrowed. The fraction measured 0.163;
  // the bounds are it /1.5 and x1.5.
  EXPECT_EQ(guided_bands, (height + 63) / 64);
  // ... so none is left unsearched (sgm_guide_skip_coverage), and the key is published.
  ASSERT_EQ(diagnostics.count("disparity bands skipped (guide found nothing) last"), 1u);
  EXPECT_EQ(DiagnosticValue(diagnostics, "disparity bands skipped (guide found nothing) last"), 0);
  EXPECT_GT(searched, 0.163 / 1.5);
  EXPECT_LT(searched, 0.163 * 1.5);
  EXPECT_GE(received, 0.95 * frames_sent) << "frames lost before the nodelet";
  EXPECT_GT(processed, 5);
  EXPECT_GT(succeeded, 0.8 * processed);
  EXPECT_EQ(processed + dropped, formed) << "every pair formed is processed or counted as dropped";
  // The callback state is one callback's at a time (the nodelet counts any overlap).
  const double overlaps = DiagnosticValue(diagnostics, "callbacks overlapping on shared state");
  std::cout << "soak: callbacks overlapping on shared state " << overlaps << "\n";
  EXPECT_EQ(overlaps, 0) << "two callbacks ran on the nodelet's shared state at once";
  EXPECT_LE(buffered_max, 60);  // max_frames
  EXPECT_LE(waiting_max, 3);
  ASSERT_GT(rss_after_warmup, 0);
  EXPECT_LT(rss_end - rss_after_warmup, 150.0) << "resident memory grew after warm-up";
  EXPECT_LT(p99, 10.0);
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_nodelet_soak");
  return RUN_ALL_TESTS();
}
