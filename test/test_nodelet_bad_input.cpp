// rostest: bad input on the nodelet's topics (a missing camera_info, a wrong encoding, a zero
// K, a size mismatch, NaN odometry) each gives a clear diagnostic, and the nodelet keeps
// accepting good frames afterwards.
#include "image_conversions.h"
#include "nodelet_test_support.h"
#include "stereo_output_evaluation.h"

#include <geometry_msgs/TransformStamped.h>
#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <opencv2/imgproc.hpp>
#include <tf2_ros/static_transform_broadcaster.h>

#include <cmath>
#include <functional>

namespace wbs = wide_baseline_stereo;

namespace {

class BadInputTest : public ::testing::Test {
 protected:
  void SetUp() override {
    image_ = node_.advertise<sensor_msgs::Image>("/mast_camera/image_raw", 5);
    info_ = node_.advertise<sensor_msgs::CameraInfo>("/mast_camera/camera_info", 5);
    odom_ = node_.advertise<nav_msgs::Odometry>("/odom", 50);
    wbs::testing_nodelet::SendMastTransform(&broadcaster_, false);
    collector_ = std::make_unique<wbs::OutputCollector>(node_, "/wide_baseline_stereo");
    spinner_.start();
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(30);
    while ((image_.getNumSubscribers() == 0 || odom_.getNumSubscribers() == 0 || info_.getNumSubscribers() == 0) &&
           ros::WallTime::now() < deadline) {
      ros::WallDuration(0.1).sleep();
    }
    ASSERT_GT(image_.getNumSubscribers(), 0u) << "the nodelet never subscribed";
  }

  // Waits up to 10 s for the nodelet's diagnostics to satisfy `condition`.
  bool WaitFor(const std::function<bool(const std::map<std::string, std::string>&)>& condition) {
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(10);
    while (ros::WallTime::now() < deadline) {
      if (condition(collector_->LatestDiagnostics())) return true;
      ros::WallDuration(0.1).sleep();
    }
    return false;
  }
  static long Count(const std::map<std::string, std::string>& diagnostics, const std::string& key) {
    const auto found = diagnostics.find(key);
    return found == diagnostics.end() ? 0 : std::stol(found->second);
  }
  static std::string Text(const std::map<std::string, std::string>& diagnostics, const std::string& key) {
    const auto found = diagnostics.find(key);
    return found == diagnostics.end() ? "" : found->second;
  }

  // A random image in `encoding`; its payload is laid out for that encoding.
  sensor_msgs::Image Image(const std::string& encoding = "mono8", int width = 320, int height = 240) const {
    std_msgs::Header header;
    header.stamp = ros::Time::now();
    header.frame_id = "mast_camera_optical_frame";
    cv::Mat gray(height, width, CV_8UC1);
    cv::randu(gray, 0, 255);
    cv::Mat payload = gray;
    if (encoding == "rgb8" || encoding == "bgr8") cv::cvtColor(gray, payload, cv::COLOR_GRAY2BGR);
    if (encoding == "mono16") gray.convertTo(payload, CV_16U, 256.0);
    if (encoding == "32FC1") gray.convertTo(payload, CV_32F, 1.0 / 255.0);
    sensor_msgs::Image image;
    image.header = header;
    image.width = width;
    image.height = height;
    image.encoding = encoding;
    image.step = static_cast<uint32_t>(width * payload.elemSize());
    image.data.assign(payload.datastart, payload.dataend);
    return image;
  }
  sensor_msgs::CameraInfo Info(double focal = 300, int width = 320, int height = 240) const {
    sensor_msgs::CameraInfo info;
    info.header.stamp = ros::Time::now();
    info.header.frame_id = "mast_camera_optical_frame";
    info.width = width;
    info.height = height;
    info.distortion_model = "plumb_bob";
    info.D = {0, 0, 0, 0, 0};
    info.K = {focal, 0, 159.5, 0, focal, 119.5, 0, 0, 1};
    return info;
  }
  static long BufferDecisions(const std::map<std::string, std::string>& diagnostics) {
    long total = 0;
    for (const auto& [key, value] : diagnostics) {
      if (key.rfind("buffer ", 0) == 0) total += std::stol(value);
    }
    return total;
  }
  nav_msgs::Odometry Odometry(double x) const {
    nav_msgs::Odometry odometry;
    odometry.header.stamp = ros::Time::now();
    odometry.header.frame_id = "odom";
    odometry.child_frame_id = "base_link";
    odometry.pose.pose.position.x = x;
    odometry.pose.pose.orientation.w = 1.0;
    return odometry;
  }
  void Pause() const { ros::WallDuration(0.2).sleep(); }

  ros::NodeHandle node_;
  ros::Publisher image_, info_, odom_;
  tf2_ros::StaticTransformBroadcaster broadcaster_;
  std::unique_ptr<wbs::OutputCollector> collector_;
  ros::AsyncSpinner spinner_{2};
};

}  // namespace

TEST_F(BadInputTest, EachFaultIsNamedInDiagnosticsAndTheNodeletKeepsRunning) {
  // No camera_info yet.
  odom_.publish(Odometry(0.0));
  image_.publish(Image());
  ASSERT_TRUE(WaitFor([](const auto& d) { return Count(d, "rejected no_camera_info") >= 1; }))
      << "no diagnostic for a missing camera_info";
  EXPECT_NE(Text(collector_->LatestDiagnostics(), "last no_camera_info").find("no camera_info received"),
            std::string::npos);
  EXPECT_EQ(Text(collector_->LatestDiagnostics(), "level"), "2") << "images without camera_info are an error";

  // A wrong encoding.
  info_.publish(Info());
  Pause();
  image_.publish(Image("32SC1"));
  ASSERT_TRUE(WaitFor([](const auto& d) { return Count(d, "rejected encoding") >= 1; }));
  EXPECT_NE(Text(collector_->LatestDiagnostics(), "last encoding").find("unsupported encoding '32SC1'"),
            std::string::npos);

  // NaN odometry.
  nav_msgs::Odometry nan_odometry = Odometry(0.0);
  nan_odometry.pose.pose.position.y = std::nan("");
  odom_.publish(nan_odometry);
  ASSERT_TRUE(WaitFor([](const auto& d) { return Count(d, "rejected bad_odometry") >= 1; }));
  EXPECT_NE(Text(collector_->LatestDiagnostics(), "last bad_odometry").find("not finite"), std::string::npos);

  // An uncalibrated camera_info (zero K), then one of the wrong size.
  info_.publish(Info(0.0));
  Pause();
  image_.publish(Image());
  ASSERT_TRUE(WaitFor([](const auto& d) { return Count(d, "rejected bad_camera_info") >= 1; }));
  EXPECT_NE(Text(collector_->LatestDiagnostics(), "last bad_camera_info").find("not calibrated"), std::string::npos);
  info_.publish(Info(300, 640));
  Pause();
  image_.publish(Image());
  ASSERT_TRUE(WaitFor([](const auto& d) { return Count(d, "rejected size_mismatch") >= 1; }));

  // Good input again: the frame is accepted into the buffer.
  info_.publish(Info());
  Pause();
  odom_.publish(Odometry(0.0));
  image_.publish(Image());  // stamped within milliseconds of the odometry
  odom_.publish(Odometry(0.01));
  const bool accepted = WaitFor([](const auto& d) { return Count(d, "buffer first_frame") >= 1; });
  std::string all;
  for (const auto& [key, value] : collector_->LatestDiagnostics()) all += key + ": " + value + "\n";
  ASSERT_TRUE(accepted) << "the nodelet did not accept a good frame after the faults; diagnostics:\n" << all;
  EXPECT_GE(Count(collector_->LatestDiagnostics(), "frames received"), 5);

  // Every encoding the nodelet accepts reaches the buffer (5 cm apart: no pair forms).
  const long decisions = BufferDecisions(collector_->LatestDiagnostics());
  double x = 0.01;
  for (const char* encoding : {"rgb8", "bgr8", "mono16", "32FC1", "bayer_rggb8"}) {
    x += 0.05;
    odom_.publish(Odometry(x));
    image_.publish(Image(encoding));
    odom_.publish(Odometry(x + 0.001));
    Pause();
  }
  ASSERT_TRUE(WaitFor([decisions](const auto& d) { return BufferDecisions(d) >= decisions + 5; }))
      << "not every accepted encoding reached the buffer";
  EXPECT_EQ(Count(collector_->LatestDiagnostics(), "rejected encoding"), 1);

  // A huge image (max_image_pixels is 200000 in this test), then a size change mid-stream.
  info_.publish(Info(600, 640, 480));
  Pause();
  odom_.publish(Odometry(x));
  image_.publish(Image("mono8", 640, 480));
  ASSERT_TRUE(WaitFor([](const auto& d) { return Count(d, "rejected image_too_large") >= 1; }));
  EXPECT_NE(Text(collector_->LatestDiagnostics(), "last image_too_large").find("max_image_pixels"), std::string::npos);
  info_.publish(Info(150, 160, 120));
  Pause();
  odom_.publish(Odometry(x));
  image_.publish(Image("mono8", 160, 120));
  odom_.publish(Odometry(x + 0.001));
  ASSERT_TRUE(WaitFor([](const auto& d) { return Count(d, "rejected camera_changed") >= 1; }));

  // Odometry that jumps 1 km: a reset, named, and the buffer starts again.
  odom_.publish(Odometry(1000.0));
  ASSERT_TRUE(WaitFor([](const auto& d) { return Count(d, "rejected odometry_jump") >= 1; }));
  EXPECT_NE(Text(collector_->LatestDiagnostics(), "last odometry_jump").find("jumped"), std::string::npos);
  EXPECT_EQ(Count(collector_->LatestDiagnostics(), "frames buffered"), 0);
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_nodelet_bad_input");
  return RUN_ALL_TESTS();
}
