#include "dataset_bag_writer.h"

#include "image_conversions.h"

#include <rosbag/bag.h>
#include <sensor_msgs/CameraInfo.h>
#include <std_msgs/String.h>
#include <stereo_msgs/DisparityImage.h>
#include <opencv2/imgproc.hpp>

namespace wide_baseline_stereo {
namespace {

sensor_msgs::CameraInfo MakeCameraInfo(const StereoCalibration& calibration, double cx,
                                       double tx, const cv::Size& size,
                                       const std_msgs::Header& header) {
  sensor_msgs::CameraInfo info;
  info.header = header;
  info.width = size.width;
  info.height = size.height;
  info.distortion_model = "plumb_bob";
  info.D = {0, 0, 0, 0, 0};
  const double f = calibration.focal_px;
  info.K = {f, 0, cx, 0, f, calibration.cy, 0, 0, 1};
  info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  info.P = {f, 0, cx, tx, 0, f, calibration.cy, 0, 0, 0, 1, 0};  // Tx = -f * baseline (right)
  return info;
}

}  // namespace

void WriteDatasetBag(const std::vector<StereoSample>& samples, const std::string& path,
                     const DatasetBagOptions& options) {
  const BagTopics& topics = options.topics;
  rosbag::Bag bag(path, rosbag::bagmode::Write);
  for (size_t i = 0; i < samples.size(); ++i) {
    const StereoSample& sample = samples[i];
    std_msgs::Header header;
    header.stamp = ros::Time(options.start_time_s + static_cast<double>(i));
    header.seq = static_cast<uint32_t>(i);
    header.frame_id = "stereo_left_optical_frame";
    const cv::Mat left = options.color ? sample.left : ToGray(sample.left);
    const cv::Mat right = options.color ? sample.right : ToGray(sample.right);
    bag.write(topics.left, header.stamp, MatToImage(left, header));
    std_msgs::Header right_header = header;
    right_header.frame_id = "stereo_right_optical_frame";
    bag.write(topics.right, header.stamp, MatToImage(right, right_header));
    if (sample.calibration.valid) {
      const StereoCalibration& c = sample.calibration;
      bag.write(topics.left_camera_info, header.stamp,
                MakeCameraInfo(c, c.cx_left, 0.0, left.size(), header));
      bag.write(topics.right_camera_info, header.stamp,
                MakeCameraInfo(c, c.cx_right, -c.focal_px * c.baseline_m, right.size(),
                               right_header));
    }
    if (!sample.disparity.empty()) {
      stereo_msgs::DisparityImage disparity;
      disparity.header = header;
      disparity.image = MatToImage(sample.disparity, header);
      disparity.f = sample.calibration.valid ? sample.calibration.focal_px : 0.0f;
      disparity.T = sample.calibration.valid ? sample.calibration.baseline_m : 0.0f;
      double min_value = 0, max_value = 0;
      const cv::Mat finite = (sample.disparity == sample.disparity) & (sample.disparity < 1e30f);
      cv::minMaxLoc(sample.disparity, &min_value, &max_value, nullptr, nullptr, finite);
      disparity.min_disparity = static_cast<float>(min_value);
      disparity.max_disparity = static_cast<float>(max_value);
      disparity.delta_d = 1.0f / 256.0f;
      disparity.valid_window.width = sample.disparity.cols;
      disparity.valid_window.height = sample.disparity.rows;
      bag.write(topics.disparity, header.stamp, disparity);
    }
    if (!sample.occlusion_mask.empty()) {
      bag.write(topics.occlusion_mask, header.stamp, MatToImage(sample.occlusion_mask, header));
    }
    if (!topics.pair_label.empty() && !sample.name.empty()) {
      std_msgs::String label;
      label.data = sample.name;
      bag.write(topics.pair_label, header.stamp, label);
    }
  }
  bag.close();
}

}  // namespace wide_baseline_stereo
