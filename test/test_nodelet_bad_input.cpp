// rostest: bad input on the nodelet's topics (a missing camera_info, a wrong encoding, a zero
// K, a size mismatch, NaN odometry) each gives a clear diagnostic, and the nodelet keeps
// accepting good frames afterwards.
#include "image_conversions.h"
#include "stereo_output_evaluation.h"

#include <geometry_msgs/TransformStamped.h>
#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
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
    geometry_msgs::TransformStamped mount;
    mount.header.stamp = ros::Time::now();
    mount.header.frame_id = "base_link";
    mount.child_frame_id = "mast_camera_optical_frame";
    mount.transform.rotation.w = 1.0;
    broadcaster_.sendTransform(mount);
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

  sensor_msgs::Image Image(const std::string& encoding = "mono8") const {
    std_msgs::Header header;
    header.stamp = ros::Time::now();
    header.frame_id = "mast_camera_optical_frame";
    cv::Mat gray(240, 320, CV_8UC1);
    cv::randu(gray, 0, 255);
    sensor_msgs::Image image = wbs::MatToImage(gray, header);
    image.encoding = encoding;
    return image;
  }
  sensor_msgs::CameraInfo Info(double focal = 300, int width = 320) const {
    sensor_msgs::CameraInfo info;
    info.header.stamp = ros::Time::now();
    info.header.frame_id = "mast_camera_optical_frame";
    info.width = width;
    info.height = 240;
    info.distortion_model = "plumb_bob";
    info.D = {0, 0, 0, 0, 0};
    info.K = {focal, 0, 159.5, 0, focal, 119.5, 0, 0, 1};
    return info;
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
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_nodelet_bad_input");
  return RUN_ALL_TESTS();
}
