#pragma once
// The option tables of the core (OptionField) read from the ROS parameter server and exchanged
// with dynamic_reconfigure, so no parameter is named twice in C++.

#include "wide_baseline_stereo/options_io.h"

#include <dynamic_reconfigure/Config.h>
#include <ros/node_handle.h>

#include <string>
#include <vector>

namespace wide_baseline_stereo {

/// Options of the ROS interface itself (top-level keys of config/wide_baseline_stereo.yaml).
struct NodeInterfaceOptions {
  std::string odom_source = "topic";     // topic | tf
  std::string odom_frame = "odom";
  std::string camera_frame;              // "" = the image's frame_id
  std::string base_frame;                // "" = the Odometry's child_frame_id
  std::string image_transport = "raw";
  bool compressed_input = false;         // subscribe sensor_msgs/CompressedImage on image/compressed
  int queue_size = 5;
  double odom_history_s = 60.0;
  double max_odom_extrapolation_s = 0.2;
  double max_odom_wait_s = 1.0;          // a frame waits this long (wall) for its odometry
  double max_odom_speed_mps = 5.0;       // faster odometry is a jump: history and buffer cleared
  double tf_timeout_s = 0.1;
  int max_image_pixels = 16777216;
  bool scale_down_large_images = false;
  double diagnostics_period_s = 1.0;
  double warn_throttle_s = 5.0;
  bool publish_rectified_tf = true;  // broadcast odom_frame -> <camera>_rectified per pair
  // The input callbacks (image, camera_info, odometry, imu) on the manager's multi-threaded
  // queue: images decode while odometry arrives; the state they share is under one mutex.
  bool multithreaded_callbacks = false;
  // glibc gives a freed block above its mmap threshold straight back to the kernel, so every
  // pair faults its buffers in again. 0 keeps glibc's default; N > 0 allocates blocks up to
  // 32 MiB from the heap and keeps up to N MiB freed there (process-wide: the whole manager).
  int retained_heap_mib = 512;

  std::vector<OptionField> Fields();
  std::string Check() const;
};

/// Reads every field of `sections` that is set under `node` ("<section>/<field>", or "<field>"
/// for a section named ""). Unset fields keep their values. "" or the first problem.
std::string LoadRosParameters(const ros::NodeHandle& node, const std::vector<YamlSection>& sections);

/// dynamic_reconfigure names are "<section>_<field>": the first '_' stands for the '.' of the
/// flat option table. Applies a Config message to `fields`; "" or the first problem.
std::string ApplyReconfigure(const dynamic_reconfigure::Config& config, const std::vector<OptionField>& fields);
/// Fills the values of the names already in `config` (from a Config's __toMessage__) from `fields`.
void FillReconfigure(const std::vector<OptionField>& fields, dynamic_reconfigure::Config* config);

}  // namespace wide_baseline_stereo
