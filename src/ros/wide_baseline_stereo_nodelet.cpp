#include "wide_baseline_stereo_nodelet.h"

#include "image_conversions.h"
#include "wide_baseline_stereo/process_memory.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <pluginlib/class_list_macros.hpp>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <stereo_msgs/DisparityImage.h>
#include <tf2_eigen/tf2_eigen.h>
#include <wide_baseline_stereo/WideBaselineMotion.h>

#include <algorithm>
#include <cmath>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace wide_baseline_stereo {
namespace {

geometry_msgs::Pose ToPoseMessage(const Eigen::Isometry3d& transform) { return tf2::toMsg(transform); }

std::vector<YamlSection> BufferSections(FrameBufferOptions* buffer) { return {{"buffer", buffer->Fields()}}; }

// The flat table dynamic_reconfigure writes into: the pipeline's fields and the buffer's.
std::vector<OptionField> ReconfigurableFields(PairPipelineOptions* pipeline, FrameBufferOptions* buffer) {
  std::vector<OptionField> fields = pipeline->Fields();
  for (const OptionField& field : FlattenSections(BufferSections(buffer))) fields.push_back(field);
  return fields;
}

// Keeps the pair's large buffers in the heap between pairs (retained_heap_mib). glibc caps
// M_MMAP_THRESHOLD at 32 MiB on 64-bit; larger blocks are still mapped per allocation.
// "" or why the setting was not applied.
std::string RetainFreedHeap(int retained_mib) {
  if (retained_mib <= 0) return "";
#if defined(__GLIBC__)
  if (mallopt(M_MMAP_THRESHOLD, 32 << 20) != 1) return "mallopt(M_MMAP_THRESHOLD) refused";
  if (mallopt(M_TRIM_THRESHOLD, retained_mib << 20) != 1) return "mallopt(M_TRIM_THRESHOLD) refused";
  return "";
#else
  return "not glibc";
#endif
}

}  // namespace

WideBaselineStereoNodelet::~WideBaselineStereoNodelet() {
  {
    std::lock_guard<std::mutex> lock(job_mutex_);
    stopping_ = true;
  }
  job_ready_.notify_all();
  if (worker_.joinable()) worker_.join();
}

WideBaselineStereoNodelet::CallbackSection::CallbackSection(WideBaselineStereoNodelet* nodelet)
    : lock_(nodelet->callback_mutex_), nodelet_(nodelet) {
  if (nodelet_->callbacks_inside_.fetch_add(1) != 0) ++nodelet_->callback_overlaps_;
}

WideBaselineStereoNodelet::CallbackSection::~CallbackSection() { --nodelet_->callbacks_inside_; }

void WideBaselineStereoNodelet::onInit() {
  ros::NodeHandle& node = getNodeHandle();
  ros::NodeHandle& private_node = getPrivateNodeHandle();
  std::vector<YamlSection> sections = pipeline_.Sections();
  sections.push_back({"buffer", buffer_options_.Fields()});
  sections.push_back({"imu", gyro_options_.Fields()});
  sections.push_back({"", interface_.Fields()});
  std::string problem = LoadRosParameters(private_node, sections);
  if (problem.empty()) problem = interface_.Check();
  if (problem.empty()) problem = pipeline_.Check();
  if (problem.empty()) problem = buffer_options_.Check();
  if (problem.empty() && gyro_options_.enabled) problem = gyro_options_.Check();
  if (!problem.empty()) {
    // A wrong parameter is a set-up error: say it once, loudly, and do not run half-configured.
    NODELET_FATAL("bad parameter: %s; the nodelet does not start", problem.c_str());
    throw std::runtime_error("wide_baseline_stereo: bad parameter: " + problem);
  }
  const std::string heap_problem = RetainFreedHeap(interface_.retained_heap_mib);
  if (!heap_problem.empty()) NODELET_WARN("retained_heap_mib not applied: %s", heap_problem.c_str());
  odometry_ = PoseHistory(interface_.odom_history_s, 100000, interface_.max_odom_speed_mps);
  gyro_ = GyroHistory(gyro_options_);

  tf_buffer_ = std::make_unique<tf2_ros::Buffer>(ros::Duration(std::max(30.0, interface_.odom_history_s)));
  tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_, node);
  tf_broadcaster_ = std::make_unique<tf2_ros::TransformBroadcaster>();
  transport_ = std::make_unique<image_transport::ImageTransport>(node);
  private_transport_ = std::make_unique<image_transport::ImageTransport>(private_node);

  left_publisher_ = private_transport_->advertiseCamera("left/image_rect", 1);
  right_publisher_ = private_transport_->advertiseCamera("right/image_rect", 1);
  matches_publisher_ = private_transport_->advertise("matches", 1);
  disparity_color_publisher_ = private_transport_->advertise("disparity_color", 1);  // for people and rviz
  disparity_publisher_ = private_node.advertise<stereo_msgs::DisparityImage>("disparity", 1);
  disparity_std_publisher_ = private_node.advertise<sensor_msgs::Image>("disparity_std", 1);
  points_publisher_ = private_node.advertise<sensor_msgs::PointCloud2>("points2", 1);
  motion_publisher_ = private_node.advertise<WideBaselineMotion>("motion", 10);

  diagnostics_ = std::make_unique<diagnostic_updater::Updater>(node, private_node, getName());
  diagnostics_->setHardwareID("mast_camera");
  diagnostics_->add("wide-baseline stereo", this, &WideBaselineStereoNodelet::Diagnose);
  // Wall time: with use_sim_time the clock stops when a bag ends, and diagnostics must not.
  diagnostics_timer_ = private_node.createWallTimer(ros::WallDuration(interface_.diagnostics_period_s),
                                                    [this](const ros::WallTimerEvent&) {
                                                      const CallbackSection section(this);
                                                      ExpireWaitingFrames();
                                                      diagnostics_->force_update();
                                                    });

  reconfigure_ = std::make_unique<dynamic_reconfigure::Server<WideBaselineStereoConfig>>(reconfigure_mutex_,
                                                                                      private_node);
  // Start from the loaded YAML, not from the .cfg's nominal defaults.
  WideBaselineStereoConfig initial;
  dynamic_reconfigure::Config message;
  initial.__toMessage__(message);
  FillReconfigure(ReconfigurableFields(&pipeline_, &buffer_options_), &message);
  initial.__fromMessage__(message);
  reconfigure_->updateConfig(initial);
  reconfigure_->setCallback(
      [this](WideBaselineStereoConfig& config, uint32_t level) { OnReconfigure(config, level); });

  worker_ = std::thread(&WideBaselineStereoNodelet::WorkerLoop, this);

  const int queue = interface_.queue_size;
  // The inputs' callbacks: the nodelet's single-threaded queue, or the manager's worker threads.
  ros::NodeHandle& input = interface_.multithreaded_callbacks ? getMTNodeHandle() : node;
  if (interface_.multithreaded_callbacks) {
    input_transport_ = std::make_unique<image_transport::ImageTransport>(input);
  }
  image_transport::ImageTransport& input_images =
      interface_.multithreaded_callbacks ? *input_transport_ : *transport_;
  if (interface_.compressed_input) {
    compressed_subscriber_ = input.subscribe("image/compressed", queue, &WideBaselineStereoNodelet::OnCompressedImage, this);
  } else {
    image_subscriber_ = input_images.subscribe("image", queue, &WideBaselineStereoNodelet::OnImage, this,
                                               image_transport::TransportHints(interface_.image_transport));
  }
  camera_info_subscriber_ = input.subscribe("camera_info", queue, &WideBaselineStereoNodelet::OnCameraInfo, this);
  if (interface_.odom_source == "topic") {
    odometry_subscriber_ = input.subscribe("odom", 200, &WideBaselineStereoNodelet::OnOdometry, this);
  }
  if (gyro_options_.enabled) {
    imu_subscriber_ = input.subscribe("imu", 1000, &WideBaselineStereoNodelet::OnImu, this);
  }
  NODELET_INFO("wide-baseline stereo on %s (%s), camera_info %s, odometry from %s; %s policy, "
               "baseline %.2f..%.2f m; %s matcher",
               interface_.compressed_input ? compressed_subscriber_.getTopic().c_str()
                                           : image_subscriber_.getTopic().c_str(),
               interface_.compressed_input ? "compressed" : interface_.image_transport.c_str(),
               camera_info_subscriber_.getTopic().c_str(),
               interface_.odom_source == "topic" ? odometry_subscriber_.getTopic().c_str()
                                                 : ("tf " + interface_.odom_frame).c_str(),
               buffer_options_.policy.c_str(), buffer_options_.min_baseline_m, buffer_options_.max_baseline_m, pipeline_.dense.algorithm.c_str());
}

void WideBaselineStereoNodelet::Reject(const std::string& key, const std::string& reason) {
  bool warn = false;
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++rejections_[key];
    last_reason_[key] = reason;
    last_problem_ = reason;
    last_problem_time_ = ros::WallTime::now();
    ros::WallTime& last = last_warned_[key];
    if (last.isZero() || (last_problem_time_ - last).toSec() >= interface_.warn_throttle_s) {
      last = last_problem_time_;
      warn = true;
    }
  }
  // Throttled per reason, so one noisy fault does not hide another.
  if (warn) NODELET_WARN("%s", reason.c_str());
}

void WideBaselineStereoNodelet::OnCameraInfo(const sensor_msgs::CameraInfoConstPtr& info) {
  const CallbackSection section(this);
  camera_info_ = info;
  // Frames that came before the first camera_info (topics race at start-up) go on now.
  std::deque<RawFrame> waiting;
  waiting.swap(waiting_for_camera_info_);
  for (RawFrame& frame : waiting) OnGrayFrame(frame.header, frame.gray, frame.arrival, false);
}

void WideBaselineStereoNodelet::ExpireWaitingFrames() {
  const ros::WallTime now = ros::WallTime::now();
  while (!waiting_for_camera_info_.empty() &&
         (now - waiting_for_camera_info_.front().arrival).toSec() >= interface_.max_odom_wait_s) {
    Reject("no_camera_info", "image at " + std::to_string(waiting_for_camera_info_.front().header.stamp.toSec()) +
                                 " s: no camera_info received on " + camera_info_subscriber_.getTopic() +
                                 " yet: frame dropped");
    waiting_for_camera_info_.pop_front();
  }
  while (!waiting_for_odometry_.empty() &&
         (now - waiting_for_odometry_.front().arrival).toSec() >= interface_.max_odom_wait_s) {
    Reject("no_pose", "image at " + std::to_string(waiting_for_odometry_.front().frame.stamp_s) +
                          " s: no odometry or mast transform for it within max_odom_wait_s: frame dropped");
    waiting_for_odometry_.pop_front();
  }
}

void WideBaselineStereoNodelet::OnOdometry(const nav_msgs::OdometryConstPtr& odometry) {
  const CallbackSection section(this);
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++odometry_received_;
  }
  Eigen::Isometry3d pose;
  tf2::fromMsg(odometry->pose.pose, pose);
  const Eigen::Quaterniond q(odometry->pose.pose.orientation.w, odometry->pose.pose.orientation.x,
                             odometry->pose.pose.orientation.y, odometry->pose.pose.orientation.z);
  if (!std::isfinite(q.norm()) || std::abs(q.norm() - 1.0) > 1e-3) {
    Reject("bad_odometry", "odometry at " + std::to_string(odometry->header.stamp.toSec()) +
                               " s: orientation is not a finite unit quaternion (norm " +
                               std::to_string(q.norm()) + "): ignored");
    return;
  }
  // The position block of the pose covariance (row-major 6x6: x y z, then rotation).
  Eigen::Matrix3d position_covariance;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) position_covariance(i, j) = odometry->pose.covariance[6 * i + j];
  }
  const std::string problem =
      odometry_.Add(odometry->header.stamp.toSec(), pose, position_covariance);
  odometry_child_frame_ = odometry->child_frame_id;
  if (!waiting_for_odometry_.empty()) RetryWaitingFrames();
  if (!problem.empty()) {
    const bool kept = problem.find("cleared") != std::string::npos;
    if (kept && buffer_) buffer_->Clear();  // buffered poses are on the other side of the jump
    const bool jumped = problem.find("jumped") != std::string::npos;
    Reject(kept ? (jumped ? "odometry_jump" : "odometry_time_backwards") : "bad_odometry",
           "odometry at " + std::to_string(odometry->header.stamp.toSec()) + " s: " + problem +
               (kept ? "" : ": ignored"));
  }
  if (odometry->header.frame_id != interface_.odom_frame && !odometry->header.frame_id.empty() &&
      !warned_odometry_frame_) {
    warned_odometry_frame_ = true;
    Reject("odometry_frame", "odometry is in frame '" + odometry->header.frame_id + "' but odom_frame is '" +
                                 interface_.odom_frame + "': the cloud is published in '" + interface_.odom_frame +
                                 "' regardless");
  }
}

void WideBaselineStereoNodelet::OnImu(const sensor_msgs::ImuConstPtr& imu) {
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++imu_received_;
  }
  GyroSample sample;
  sample.stamp_s = imu->header.stamp.toSec();
  const auto& w = imu->angular_velocity;
  sample.angular_velocity = Eigen::Vector3d(w.x, w.y, w.z);
  std::string problem;
  {
    std::lock_guard<std::mutex> lock(gyro_mutex_);
    imu_frame_ = imu->header.frame_id;
    problem = gyro_.Add(sample);
    if (problem.find("backwards") != std::string::npos) {
      gyro_.Clear();  // a bag loop or a clock reset: start again
      gyro_.Add(sample);
    }
  }
  if (!problem.empty()) Reject("bad_imu", "imu at " + std::to_string(sample.stamp_s) + " s: " + problem);
}

void WideBaselineStereoNodelet::ApplyGyroPrior(PairJob* job) {
  if (!gyro_options_.enabled) return;
  std::string imu_frame;
  {
    std::lock_guard<std::mutex> lock(gyro_mutex_);
    imu_frame = imu_frame_;
  }
  std::string problem = imu_frame.empty() ? "no imu sample received yet" : "";
  Eigen::Matrix3d R_camera_imu;
  if (problem.empty()) {
    try {
      // The IMU is fixed on the rover: the latest camera -> IMU transform holds.
      R_camera_imu = tf2::transformToEigen(tf_buffer_->lookupTransform(job->earlier.frame_id, imu_frame, ros::Time(0),
                                                                       ros::Duration(interface_.tf_timeout_s)))
                         .rotation();
    } catch (const tf2::TransformException& exception) {
      problem = "no transform from the imu frame '" + imu_frame + "' to '" + job->earlier.frame_id + "': " +
                exception.what();
    }
  }
  if (problem.empty()) {
    std::lock_guard<std::mutex> lock(gyro_mutex_);
    problem = gyro_.PairPrior(job->earlier.stamp_s, job->later.stamp_s, job->earlier.T_odom_camera.linear(),
                              R_camera_imu, &job->prior, &job->gyro_sigma_deg);
  }
  if (!problem.empty()) {
    job->gyro_problem = problem;
    Reject("imu_prior", "pair ending at " + std::to_string(job->later.stamp_s) + " s: " + problem +
                            ": odometry's rotation is the prior");
    return;
  }
  job->options.motion.bundle.prior_rotation_sigma_deg = job->gyro_sigma_deg;
}

bool WideBaselineStereoNodelet::CameraPose(const std_msgs::Header& header,
                                           Eigen::Isometry3d* T_odom_camera, std::string* why,
                                           Eigen::Matrix3d* position_covariance) {
  if (position_covariance != nullptr) position_covariance->setZero();
  const std::string camera_frame = interface_.camera_frame.empty() ? header.frame_id : interface_.camera_frame;
  if (camera_frame.empty()) {
    *why = "the image has no frame_id and camera_frame is not set";
    return false;
  }
  try {
    if (interface_.odom_source == "tf") {
      const auto transform = tf_buffer_->lookupTransform(interface_.odom_frame, camera_frame, header.stamp,
                                                         ros::Duration(interface_.tf_timeout_s));
      *T_odom_camera = tf2::transformToEigen(transform);
      return true;
    }
    Eigen::Isometry3d T_odom_base;
    if (!odometry_.Interpolate(header.stamp.toSec(), &T_odom_base,
                               interface_.max_odom_extrapolation_s, position_covariance)) {
      *why = odometry_.size() == 0 ? "no odometry received yet"
                                   : "no odometry within " + std::to_string(interface_.max_odom_extrapolation_s) +
                                         " s of the image stamp " + std::to_string(header.stamp.toSec());
      return false;
    }
    const std::string base_frame = interface_.base_frame.empty() ? odometry_child_frame_ : interface_.base_frame;
    // The mast is fixed on the rover: the latest base -> camera transform holds.
    const auto mount = tf_buffer_->lookupTransform(base_frame, camera_frame, ros::Time(0),
                                                   ros::Duration(interface_.tf_timeout_s));
    *T_odom_camera = T_odom_base * tf2::transformToEigen(mount);
    return true;
  } catch (const tf2::TransformException& exception) {
    *why = std::string("no transform to ") + camera_frame + ": " + exception.what();
    return false;
  }
}

void WideBaselineStereoNodelet::OnImage(const sensor_msgs::ImageConstPtr& image) {
  const ros::WallTime arrival = ros::WallTime::now();
  cv::Mat gray;
  std::string error;
  OnDecoded(image->header, ImageToGray8(*image, &gray, &error), error, gray, arrival);
}

void WideBaselineStereoNodelet::OnCompressedImage(const sensor_msgs::CompressedImageConstPtr& image) {
  const ros::WallTime arrival = ros::WallTime::now();
  cv::Mat gray;
  std::string error;
  OnDecoded(image->header, CompressedToGray8(*image, &gray, &error), error, gray, arrival);
}

void WideBaselineStereoNodelet::OnDecoded(const std_msgs::Header& header, bool decoded, const std::string& error,
                                          const cv::Mat& gray, ros::WallTime arrival) {
  const CallbackSection section(this);  // decoding above runs outside it
  if (decoded) {
    OnGrayFrame(header, gray, arrival);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++frames_received_;
  }
  Reject("encoding", "image at " + std::to_string(header.stamp.toSec()) + " s: " + error + ": frame dropped");
}

void WideBaselineStereoNodelet::OnGrayFrame(const std_msgs::Header& header, cv::Mat gray, ros::WallTime arrival,
                                            bool count) {
  if (count) {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++frames_received_;
  }
  const std::string at = "image at " + std::to_string(header.stamp.toSec()) + " s: ";
  if (!camera_info_) {
    // Wait for it briefly (at most 3 frames); ExpireWaitingFrames gives the reason after that.
    waiting_for_camera_info_.push_back({header, gray, arrival});
    while (waiting_for_camera_info_.size() > 3) {
      Reject("no_camera_info", "image at " + std::to_string(waiting_for_camera_info_.front().header.stamp.toSec()) +
                                   " s: no camera_info received on " + camera_info_subscriber_.getTopic() +
                                   " yet: frame dropped");
      waiting_for_camera_info_.pop_front();
    }
    return;
  }
  PinholeCamera camera;
  std::vector<double> distortion;
  std::string error;
  if (!CameraFromInfo(*camera_info_, &camera, &distortion, &error)) {
    Reject("bad_camera_info", at + error + ": frame dropped");
    return;
  }
  if (camera.width != gray.cols || camera.height != gray.rows) {
    Reject("size_mismatch", at + std::to_string(gray.cols) + "x" + std::to_string(gray.rows) +
                                " but camera_info says " + std::to_string(camera.width) + "x" +
                                std::to_string(camera.height) + ": frame dropped");
    return;
  }
  // Huge frames: refuse, or halve until they fit (the camera model with them; the distortion
  // coefficients do not depend on the scale).
  if (static_cast<double>(gray.cols) * gray.rows > interface_.max_image_pixels) {
    if (!interface_.scale_down_large_images) {
      Reject("image_too_large", at + std::to_string(gray.cols) + "x" + std::to_string(gray.rows) +
                                    " exceeds max_image_pixels " + std::to_string(interface_.max_image_pixels) +
                                    " (set scale_down_large_images): frame dropped");
      return;
    }
    HalveToFit(&gray, &camera, interface_.max_image_pixels);
  }
  const double stamp = header.stamp.toSec();
  if (stamp < last_image_stamp_s_) tf_buffer_->clear();  // a bag loop: old transforms are wrong now
  last_image_stamp_s_ = stamp;

  WaitingFrame waiting;
  waiting.frame.stamp_s = stamp;
  waiting.frame.image = gray;
  waiting.frame.frame_id = interface_.camera_frame.empty() ? header.frame_id : interface_.camera_frame;
  waiting.header = header;
  waiting.camera = camera;
  waiting.distortion = distortion;
  waiting.arrival = arrival;
  BufferFrame(waiting, false);
}

void WideBaselineStereoNodelet::RetryWaitingFrames() {
  std::deque<WaitingFrame> retry;
  retry.swap(waiting_for_odometry_);
  for (WaitingFrame& waiting : retry) BufferFrame(waiting, true);
}

void WideBaselineStereoNodelet::BufferFrame(WaitingFrame waiting, bool retried) {
  const std::string at = "image at " + std::to_string(waiting.frame.stamp_s) + " s: ";
  std::string error;
  BufferedFrame& frame = waiting.frame;
  const PinholeCamera& camera = waiting.camera;
  if (!CameraPose(waiting.header, &frame.T_odom_camera, &error, &frame.position_covariance)) {
    // The image often arrives before the odometry that covers its stamp, or before the mast's
    // static transform: wait for them briefly, retrying on each odometry message. (With
    // odom_source tf, the lookup's own timeout waits.)
    const double waited_s = (ros::WallTime::now() - waiting.arrival).toSec();
    if (interface_.odom_source == "topic" && waited_s < interface_.max_odom_wait_s) {
      waiting_for_odometry_.push_back(std::move(waiting));
      while (waiting_for_odometry_.size() > 3) {
        Reject("no_pose", "image at " + std::to_string(waiting_for_odometry_.front().frame.stamp_s) +
                              " s: still no odometry for it, and newer frames wait: frame dropped");
        waiting_for_odometry_.pop_front();
      }
      return;
    }
    Reject("no_pose", at + error + (retried ? " (after waiting for odometry)" : "") + ": frame dropped");
    return;
  }
  const std::vector<double>& distortion = waiting.distortion;
  const ros::WallTime arrival = waiting.arrival;
  // A new image size (or calibration) mid-stream: the buffered frames cannot pair with it.
  const PinholeCamera& old = buffered_camera_;
  if (!buffer_ || old.width != camera.width || old.height != camera.height || old.fx != camera.fx ||
      old.fy != camera.fy || old.cx != camera.cx || old.cy != camera.cy) {
    if (buffer_ && buffer_->size() > 0) {
      Reject("camera_changed", at + "the image size or calibration changed to " + std::to_string(camera.width) +
                                   "x" + std::to_string(camera.height) + ": frame buffer cleared");
    }
    buffer_ = std::make_unique<FrameBuffer>(buffer_options_, camera, pipeline_.triangulation.baseline_std_fraction);
    buffered_camera_ = camera;
  }
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    for (const PairAccuracy& accuracy : achieved_accuracy_)
      buffer_->RecordPairAccuracy(accuracy.yaw_std_deg, accuracy.disparity_std_px);
    achieved_accuracy_.clear();
  }
  const PairDecision decision = buffer_->Add(frame);
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++decisions_[decision.reason_key];
    last_reason_["buffer " + decision.reason_key] = decision.reason;
    policy_required_baseline_m_ = buffer_->RequiredBaselineNowM();
    policy_yaw_std_deg_ = buffer_->YawStdDeg();
    policy_disparity_std_px_ = buffer_->DisparityStdPx();
    if (decision.formed) {
      policy_predicted_fraction_ = decision.predicted_range_std_fraction;
      policy_note_ = decision.policy_note;
    }
  }
  if (decision.target_unreachable) Reject("policy_target_unreachable", at + decision.policy_note);
  if (decision.reason_key == "duplicate_stamp" || decision.reason_key == "time_backwards" ||
      decision.reason_key == "bad_pose") {
    Reject(decision.reason_key, at + decision.reason);
  }
  if (!decision.formed) {
    NODELET_DEBUG("%s%s", at.c_str(), decision.reason.c_str());
    return;
  }
  PairJob job;
  job.earlier = decision.earlier;
  job.later = decision.later;
  job.camera = camera;
  job.distortion = distortion;
  job.options = pipeline_;
  job.arrival = arrival;
  job.prior = job.earlier.T_odom_camera.inverse() * job.later.T_odom_camera;
  job.baseline_std_m = BaselineStdFromOdometry(
      job.later.T_odom_camera.translation() - job.earlier.T_odom_camera.translation(),
      job.earlier.position_covariance, job.later.position_covariance);
  ApplyGyroPrior(&job);
  bool dropped = false;
  {
    std::lock_guard<std::mutex> lock(job_mutex_);
    dropped = pending_.has_value();
    pending_ = std::move(job);
  }
  job_ready_.notify_one();
  std::lock_guard<std::mutex> lock(stats_mutex_);
  ++pairs_formed_;
  if (dropped) ++pairs_dropped_;
}

void WideBaselineStereoNodelet::OnReconfigure(WideBaselineStereoConfig& config, uint32_t /*level*/) {
  const CallbackSection section(this);
  PairPipelineOptions pipeline = pipeline_;
  FrameBufferOptions buffer = buffer_options_;
  dynamic_reconfigure::Config message;
  config.__toMessage__(message);
  std::string problem = ApplyReconfigure(message, ReconfigurableFields(&pipeline, &buffer));
  if (problem.empty()) problem = pipeline.Check();
  if (problem.empty()) problem = buffer.Check();
  if (!problem.empty()) {
    NODELET_ERROR("dynamic_reconfigure refused: %s; the previous values stay", problem.c_str());
    FillReconfigure(ReconfigurableFields(&pipeline_, &buffer_options_), &message);
    config.__fromMessage__(message);
    return;
  }
  pipeline_ = pipeline;
  buffer_options_ = buffer;
  if (buffer_) buffer_->SetOptions(buffer_options_);
}

PairStages WideBaselineStereoNodelet::StagesWanted() const {
  if (points_publisher_.getNumSubscribers() > 0) return PairStages::kAll;
  if (disparity_publisher_.getNumSubscribers() > 0 || disparity_std_publisher_.getNumSubscribers() > 0 ||
      disparity_color_publisher_.getNumSubscribers() > 0) {
    return PairStages::kDisparity;
  }
  if (left_publisher_.getNumSubscribers() > 0 || right_publisher_.getNumSubscribers() > 0) {
    return PairStages::kRectify;
  }
  return PairStages::kMotionOnly;
}

void WideBaselineStereoNodelet::WorkerLoop() {
  while (true) {
    PairJob job;
    {
      std::unique_lock<std::mutex> lock(job_mutex_);
      job_ready_.wait(lock, [this] { return stopping_ || pending_.has_value(); });
      if (stopping_) return;
      job = std::move(*pending_);
      pending_.reset();
    }
    const PairStages stages = StagesWanted();
    PairResult result;
    try {
      result = ProcessPair(job.earlier.image, job.later.image, job.camera, job.distortion,
                           job.prior, job.options, stages, job.baseline_std_m);
    } catch (const std::exception& exception) {
      // The core checks its input; this is the last line, so one bad pair never ends the traverse.
      result.failed_stage = "exception";
      result.failure = exception.what();
    }
    Publish(job, result);
  }
}

void WideBaselineStereoNodelet::Publish(const PairJob& job, const PairResult& result) {
  const ros::Time stamp(job.later.stamp_s);
  std_msgs::Header rectified_header;
  rectified_header.stamp = stamp;
  rectified_header.frame_id = job.later.frame_id + "_rectified";
  // The left rectified optical frame in odom, through camera 0's pose: where the rectified
  // images, the disparity and the cloud's points come from.
  const Eigen::Isometry3d T_odom_rectified = CloudFrameInOdom(job.earlier.T_odom_camera, result.rectification);
  if (!result.left_rect.empty()) PublishRectified(job, result, rectified_header, T_odom_rectified);
  if (!result.disparity.disparity.empty()) PublishDisparity(result, rectified_header);
  if (result.ok && !result.left_rect.empty() && !result.disparity.disparity.empty() &&
      points_publisher_.getNumSubscribers() > 0) {
    points_publisher_.publish(CloudMessage(result.points, T_odom_rectified, stamp));
  }
  if (result.motion.ok && matches_publisher_.getNumSubscribers() > 0) PublishMatches(job, result);
  const WideBaselineMotion motion = MotionMessage(job, result);
  motion_publisher_.publish(motion);
  RecordPair(job, result, motion.latency_s);
}

void WideBaselineStereoNodelet::PublishRectified(const PairJob& job, const PairResult& result,
                                                 const std_msgs::Header& rectified_header,
                                                 const Eigen::Isometry3d& T_odom_rectified) {
  if (interface_.publish_rectified_tf) {
    geometry_msgs::TransformStamped transform = tf2::eigenToTransform(T_odom_rectified);
    transform.header.stamp = rectified_header.stamp;
    transform.header.frame_id = interface_.odom_frame;
    transform.child_frame_id = rectified_header.frame_id;
    tf_broadcaster_->sendTransform(transform);
  }
  const Rectification& r = result.rectification;
  if (left_publisher_.getNumSubscribers() > 0 || right_publisher_.getNumSubscribers() > 0) {
    left_publisher_.publish(MatToImage(result.left_rect, rectified_header),
                            RectifiedCameraInfo(r.K_rectified, job.camera.width, job.camera.height, r.baseline_m,
                                                false, rectified_header));
    right_publisher_.publish(MatToImage(result.right_rect, rectified_header),
                             RectifiedCameraInfo(r.K_rectified, job.camera.width, job.camera.height, r.baseline_m,
                                                 true, rectified_header));
  }
}

void WideBaselineStereoNodelet::PublishDisparity(const PairResult& result, const std_msgs::Header& rectified_header) {
  const cv::Mat& disparity = result.disparity.disparity;
  if (disparity_publisher_.getNumSubscribers() > 0) {
    stereo_msgs::DisparityImage message;
    message.header = rectified_header;
    cv::Mat marked = disparity.clone();
    // stereo_msgs convention: values below min_disparity are invalid.
    marked.setTo(static_cast<float>(result.min_disparity - 1), ~(disparity == disparity));
    message.image = MatToImage(marked, rectified_header);
    message.f = static_cast<float>(result.rectification.K_rectified(0, 0));
    message.T = static_cast<float>(result.rectification.baseline_m);
    message.valid_window.width = static_cast<uint32_t>(disparity.cols);
    message.valid_window.height = static_cast<uint32_t>(disparity.rows);
    message.min_disparity = static_cast<float>(result.min_disparity);
    message.max_disparity = static_cast<float>(result.max_disparity);
    message.delta_d = 1.0f / 16;
    disparity_publisher_.publish(message);
  }
  if (disparity_color_publisher_.getNumSubscribers() > 0) {
    disparity_color_publisher_.publish(MatToImage(ColourDisparity(disparity, result.max_disparity), rectified_header));
  }
  if (disparity_std_publisher_.getNumSubscribers() > 0 && !result.disparity.sigma.empty()) {
    disparity_std_publisher_.publish(MatToImage(result.disparity.sigma, rectified_header));
  }
}

sensor_msgs::PointCloud2 WideBaselineStereoNodelet::CloudMessage(const std::vector<TriangulatedPoint>& points,
                                                                 const Eigen::Isometry3d& T_odom_rectified,
                                                                 const ros::Time& stamp) const {
  sensor_msgs::PointCloud2 cloud;
  cloud.header.stamp = stamp;
  cloud.header.frame_id = interface_.odom_frame;
  sensor_msgs::PointCloud2Modifier modifier(cloud);
  // range (from the left camera) lets rviz colour the cloud by distance.
  // range_std: all three sources; range_std_matching: sigma_d's alone (docs/uncertainty.md).
  modifier.setPointCloud2Fields(
      7, "x", 1, sensor_msgs::PointField::FLOAT32, "y", 1, sensor_msgs::PointField::FLOAT32, "z",
      1, sensor_msgs::PointField::FLOAT32, "intensity", 1, sensor_msgs::PointField::FLOAT32,
      "range", 1, sensor_msgs::PointField::FLOAT32, "range_std", 1,
      sensor_msgs::PointField::FLOAT32, "range_std_matching", 1,
      sensor_msgs::PointField::FLOAT32);
  modifier.resize(points.size());
  sensor_msgs::PointCloud2Iterator<float> x(cloud, "x"), y(cloud, "y"), z(cloud, "z"),
      intensity(cloud, "intensity"), range(cloud, "range"), range_std(cloud, "range_std"),
      range_std_matching(cloud, "range_std_matching");
  for (const TriangulatedPoint& point : points) {
    const Eigen::Vector3d p = T_odom_rectified * Eigen::Vector3d(point.x, point.y, point.z);
    *x = static_cast<float>(p.x());
    *y = static_cast<float>(p.y());
    *z = static_cast<float>(p.z());
    *intensity = point.intensity;
    *range = std::sqrt(point.x * point.x + point.y * point.y + point.z * point.z);
    *range_std = point.range_sigma;
    *range_std_matching = point.range_sigma_matching;
    ++x, ++y, ++z, ++intensity, ++range, ++range_std, ++range_std_matching;
  }
  cloud.is_dense = false;
  return cloud;
}

void WideBaselineStereoNodelet::PublishMatches(const PairJob& job, const PairResult& result) {
  cv::Mat side_by_side;
  cv::hconcat(job.earlier.image, job.later.image, side_by_side);
  cv::cvtColor(side_by_side, side_by_side, cv::COLOR_GRAY2BGR);
  const float offset = static_cast<float>(job.earlier.image.cols);
  for (const Match& match : result.motion.matches) {
    cv::line(side_by_side, match.position0, match.position1 + cv::Point2f(offset, 0), cv::Scalar(0, 255, 0), 1,
             cv::LINE_AA);
    cv::circle(side_by_side, match.position0, 3, cv::Scalar(0, 0, 255), 1, cv::LINE_AA);
    cv::circle(side_by_side, match.position1 + cv::Point2f(offset, 0), 3, cv::Scalar(0, 0, 255), 1, cv::LINE_AA);
  }
  std_msgs::Header header;
  header.stamp = ros::Time(job.later.stamp_s);
  header.frame_id = job.later.frame_id;
  matches_publisher_.publish(MatToImage(side_by_side, header));
}

WideBaselineMotion WideBaselineStereoNodelet::MotionMessage(const PairJob& job, const PairResult& result) const {
  const ros::Time stamp(job.later.stamp_s);
  const Eigen::Isometry3d& prior = job.prior;
  const Eigen::Isometry3d refined = result.motion.ok ? result.motion.T_cam0_cam1 : prior;
  const bool rectified = !result.left_rect.empty();
  WideBaselineMotion motion;
  motion.header.stamp = stamp;
  motion.header.frame_id = interface_.odom_frame;
  motion.earlier_stamp = ros::Time(job.earlier.stamp_s);
  motion.later_stamp = stamp;
  motion.camera_frame = job.later.frame_id;
  motion.ok = result.ok;
  motion.failed_stage = result.failed_stage;
  motion.failure = result.failure;
  motion.prior = ToPoseMessage(prior);
  motion.refined = ToPoseMessage(refined);
  const MotionDiagnostics& d = result.motion.diagnostics;
  motion.converged = d.converged;
  motion.covariance_valid = d.covariance_valid;
  // An unknown covariance is NaN: zeros would read as a perfectly known motion.
  for (int i = 0; i < 25; ++i) {
    motion.covariance[i] = d.covariance_valid ? result.motion.covariance(i / 5, i % 5) : NAN;
  }
  motion.camera0_in_odom = ToPoseMessage(job.earlier.T_odom_camera);
  motion.camera1_in_odom = ToPoseMessage(job.later.T_odom_camera);
  motion.views_swapped = rectified && result.rectification.swapped;
  motion.range_std_has_motion_term = result.uncertainty_note.empty();
  motion.uncertainty_note = result.uncertainty_note;
  motion.baseline_m = prior.translation().norm();
  // The sigma_B the pipeline used (PairUncertaintyOf); none before rectification.
  motion.baseline_std_from_odometry = std::isfinite(job.baseline_std_m);
  motion.baseline_std_m = rectified ? result.uncertainty.baseline_std_m : NAN;
  motion.rotation_change_deg = RotationErrorDeg(prior, refined);
  motion.direction_change_deg = DirectionErrorDeg(prior, refined);
  motion.features = d.matching.features;
  motion.matches = d.matching.after_neighbours;
  motion.ransac_inliers = d.ransac_inliers;
  motion.bundle_inliers = d.bundle_inliers;
  motion.rms_residual_px = d.rms_residual_px;
  motion.dense_correspondences = d.dense_correspondences;
  motion.dense_iterations = d.dense_iterations;
  motion.imu_used = std::isfinite(job.gyro_sigma_deg);
  motion.imu_rotation_sigma_deg = motion.imu_used ? job.gyro_sigma_deg : 0.0;
  motion.imu_problem = job.gyro_problem;
  motion.seconds_motion_dense = d.seconds_dense_features + d.seconds_dense_seed + d.seconds_dense_matching + d.seconds_dense_bundle;
  motion.min_disparity_px = result.min_disparity;
  motion.max_disparity_px = result.max_disparity;
  motion.valid_disparities = result.disparity.valid;
  motion.points = static_cast<int>(result.points.size());
  motion.seconds_motion = result.seconds_motion;
  motion.seconds_rectify = result.seconds_rectify;
  motion.seconds_disparity = result.seconds_disparity;
  const DisparityResult::StageSeconds& parts = result.disparity.stage_seconds;
  motion.seconds_disparity_guide = parts.guide;
  motion.seconds_disparity_matching = parts.matching;
  motion.seconds_disparity_subpixel_steps = parts.subpixel_steps;
  motion.seconds_disparity_centre_test = parts.centre_test;
  motion.seconds_disparity_filters = parts.filters;
  motion.seconds_disparity_sigma = parts.sigma;
  motion.seconds_triangulate = result.seconds_triangulate;
  motion.latency_s = (ros::WallTime::now() - job.arrival).toSec();
  return motion;
}

void WideBaselineStereoNodelet::RecordPair(const PairJob& job, const PairResult& result, double latency_s) {
  const bool rectified = !result.left_rect.empty();
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++pairs_processed_;
    if (result.ok) ++pairs_published_ok_;
    if (std::isfinite(job.gyro_sigma_deg)) ++pairs_with_gyro_;
    latencies_s_.push_back(latency_s);
    if (latencies_s_.size() > 200) latencies_s_.pop_front();
    if (result.ok) achieved_accuracy_.push_back(AchievedAccuracy(result));
    while (achieved_accuracy_.size() > 20) achieved_accuracy_.pop_front();
    if (rectified && result.failed_stage != "disparity") {
      last_kernel_ = result.disparity.kernel;
      last_sigma_source_ = result.disparity.sigma_source;
      last_searched_fraction_ = result.disparity.searched_fraction;
      last_guided_bands_ = result.disparity.guided_bands;
      last_skipped_bands_ = result.disparity.skipped_bands;
      last_terrain_order_dropped_ = result.terrain_order_dropped;
      last_uncertain_dropped_ = result.uncertain_dropped;
      last_view_border_dropped_ = result.disparity.pruned_view_border;
      last_centre_dropped_ = result.disparity.pruned_centre;
      last_isolated_dropped_ = result.disparity.pruned_isolated;
      last_occlusion_edge_dropped_ = result.disparity.pruned_occlusion_edge;
      last_occlusion_crest_dropped_ = result.disparity.pruned_occlusion_crest;
    }
  }
  if (!result.uncertainty_note.empty()) {
    Reject("range_std_without_motion", "pair " + std::to_string(job.earlier.stamp_s) + " -> " +
                                           std::to_string(job.later.stamp_s) + " s: " + result.uncertainty_note);
  }
  if (!result.ok) {
    // Counted and logged as "rejected pair_<stage>", with the reason as "last pair_<stage>".
    Reject("pair_" + result.failed_stage, "pair " + std::to_string(job.earlier.stamp_s) + " -> " +
                                              std::to_string(job.later.stamp_s) + " s failed in " +
                                              result.failed_stage + ": " + result.failure);
  }
}

void WideBaselineStereoNodelet::Diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  std::lock_guard<std::mutex> lock(stats_mutex_);
  const bool recent_problem = !last_problem_time_.isZero() && (ros::WallTime::now() - last_problem_time_).toSec() < 10.0;
  if (frames_received_ > 0 && !camera_info_) {
    status.summary(diagnostic_msgs::DiagnosticStatus::ERROR, "images arrive but no camera_info");
  } else if (recent_problem) {
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, last_problem_);
  } else if (frames_received_ == 0) {
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "no images received yet");
  } else {
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "running");
  }
  status.add("frames received", frames_received_);
  status.add("odometry received", odometry_received_);
  status.add("callbacks overlapping on shared state", callback_overlaps_.load());
  if (gyro_options_.enabled) {
    status.add("imu received", imu_received_);
    status.add("pairs with the gyro prior", pairs_with_gyro_);
  }
  status.add("frames buffered", buffer_ ? static_cast<long>(buffer_->size()) : 0L);
  if (buffer_options_.policy == "accuracy" && std::isfinite(policy_required_baseline_m_)) {
    status.add("policy baseline required m", policy_required_baseline_m_);
    status.add("policy yaw std deg", policy_yaw_std_deg_);
    status.add("policy disparity std px", policy_disparity_std_px_);
    if (std::isfinite(policy_predicted_fraction_))
      status.add("policy predicted range std fraction last pair", policy_predicted_fraction_);
    status.add("policy note last pair", policy_note_.empty() ? "target met" : policy_note_);
  }
  status.add("frames waiting for odometry", static_cast<long>(waiting_for_odometry_.size()));
  status.add("frames waiting for camera_info", static_cast<long>(waiting_for_camera_info_.size()));
  status.add("resident MiB", ResidentMiB());
  status.add("pairs formed", pairs_formed_);
  status.add("pairs dropped (worker busy)", pairs_dropped_);
  status.add("pairs processed", pairs_processed_);
  status.add("pairs succeeded", pairs_published_ok_);
  for (const auto& [key, count] : rejections_) status.add("rejected " + key, count);
  for (const auto& [key, count] : decisions_) status.add("buffer " + key, count);
  for (const auto& [key, reason] : last_reason_) status.add("last " + key, reason);
  if (!latencies_s_.empty()) {
    std::vector<double> sorted(latencies_s_.begin(), latencies_s_.end());
    std::sort(sorted.begin(), sorted.end());
    status.add("latency last s", latencies_s_.back());
    status.add("latency median s", sorted[sorted.size() / 2]);
    status.add("latency p99 s", sorted[std::min(sorted.size() - 1, sorted.size() * 99 / 100)]);
    status.add("latency max s", sorted.back());
  }
  if (std::isfinite(last_searched_fraction_)) {
    if (!last_kernel_.empty()) status.add("disparity kernel", last_kernel_);
    status.add("disparity sigma source", last_sigma_source_);
    status.add("disparity searched fraction last", last_searched_fraction_);
    status.add("disparity guided bands last", last_guided_bands_);
    status.add("disparity bands skipped (guide found nothing) last", last_skipped_bands_);
    status.add("disparities farther than the terrain above, dropped last", last_terrain_order_dropped_);
    status.add("disparities too uncertain for a Gaussian range, dropped last", last_uncertain_dropped_);
    status.add("disparities at a rectified view's fill edge, dropped last", last_view_border_dropped_);
    status.add("disparities whose neighbourhood does not match, dropped last", last_centre_dropped_);
    status.add("disparities in lone islands, dropped last", last_isolated_dropped_);
    status.add("disparities above occlusion edges, dropped last", last_occlusion_edge_dropped_);
    status.add("disparities below occlusion crests, dropped last", last_occlusion_crest_dropped_);
  }
}

}  // namespace wide_baseline_stereo

PLUGINLIB_EXPORT_CLASS(wide_baseline_stereo::WideBaselineStereoNodelet, nodelet::Nodelet)
