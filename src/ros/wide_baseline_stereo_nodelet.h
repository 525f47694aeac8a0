#pragma once
// WideBaselineStereoNodelet: buffers a mast camera's frames with their odometry poses until a
// pair's baseline is wide enough, then runs the core pair pipeline on a worker thread and
// publishes the rectified pair, the disparity, its standard deviation, the cloud in the
// odometry frame, the refined motion and diagnostics. Every algorithm is in the core library;
// this class only converts messages, keeps time and counts.
//
// Threads: the subscriptions, the diagnostics timer and dynamic_reconfigure run on the nodelet's
// callback queue, or with multithreaded_callbacks the input subscriptions on the manager's
// worker threads; the pair pipeline runs on worker_. The callback state (the buffer, the
// odometry, the waiting queues, the options, camera_info) is under callback_mutex_, which every
// callback entry takes (rostest nodelet_soak_multithreaded); the worker sees only its PairJob copy.
// The worker's results reach the callbacks and Diagnose through stats_mutex_; the gyro history
// is under gyro_mutex_.

#include "ros_parameters.h"
#include "wide_baseline_stereo/stereo/pipeline/frame_buffer.h"
#include "wide_baseline_stereo/stereo/motion/gyro_prior.h"
#include "wide_baseline_stereo/stereo/pipeline/pair_pipeline.h"

#include <diagnostic_updater/diagnostic_updater.h>
#include <dynamic_reconfigure/server.h>
#include <image_transport/image_transport.h>
#include <nav_msgs/Odometry.h>
#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>
#include <wide_baseline_stereo/WideBaselineMotion.h>
#include <wide_baseline_stereo/WideBaselineStereoConfig.h>

#include <boost/thread/recursive_mutex.hpp>

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

namespace wide_baseline_stereo {

class WideBaselineStereoNodelet : public nodelet::Nodelet {
 public:
  WideBaselineStereoNodelet() = default;
  ~WideBaselineStereoNodelet() override;

 private:
  struct PairJob {
    BufferedFrame earlier, later;
    PinholeCamera camera;
    std::vector<double> distortion;
    PairPipelineOptions options;
    ros::WallTime arrival;  // of the later image
    Eigen::Isometry3d prior = Eigen::Isometry3d::Identity();  // T_cam0_cam1 from odometry (and gyro)
    double gyro_sigma_deg = NAN;  // the gyro's rotation prior was used, with this sigma
    std::string gyro_problem;     // why the gyro gave no prior (imu.enabled only)
    double baseline_std_m = NAN;  // sigma_B from the odometry's covariance; NaN: the fraction
  };

  // A valid frame whose odometry pose is not known yet.
  struct WaitingFrame {
    BufferedFrame frame;
    std_msgs::Header header;
    PinholeCamera camera;
    std::vector<double> distortion;
    ros::WallTime arrival;
  };

  void onInit() override;
  void BufferFrame(WaitingFrame waiting, bool retried);
  void RetryWaitingFrames();
  void OnImage(const sensor_msgs::ImageConstPtr& image);
  void OnCompressedImage(const sensor_msgs::CompressedImageConstPtr& image);
  void OnDecoded(const std_msgs::Header& header, bool decoded, const std::string& error, const cv::Mat& gray,
                 ros::WallTime arrival);
  // count: false when a frame that waited for camera_info is replayed.
  void OnGrayFrame(const std_msgs::Header& header, cv::Mat gray, ros::WallTime arrival, bool count = true);
  void ExpireWaitingFrames();
  void OnCameraInfo(const sensor_msgs::CameraInfoConstPtr& info);
  void OnOdometry(const nav_msgs::OdometryConstPtr& odometry);
  void OnImu(const sensor_msgs::ImuConstPtr& imu);
  // With imu.enabled: the gyro's rotation between the pair's frames replaces odometry's in the
  // prior, weighted by its sigma; otherwise the job says why not.
  void ApplyGyroPrior(PairJob* job);
  void OnReconfigure(WideBaselineStereoConfig& config, uint32_t level);
  /// The optical frame's pose in odom at the image's stamp, and (topic odometry only; else
  /// zero) the odometry's position covariance there.
  bool CameraPose(const std_msgs::Header& header, Eigen::Isometry3d* T_odom_camera,
                  std::string* why, Eigen::Matrix3d* position_covariance = nullptr);
  void WorkerLoop();
  // A processed pair's outputs: each part below, then the motion message and the counters.
  void Publish(const PairJob& job, const PairResult& result);
  void PublishRectified(const PairJob& job, const PairResult& result, const std_msgs::Header& rectified_header,
                        const Eigen::Isometry3d& T_odom_rectified);
  void PublishDisparity(const PairResult& result, const std_msgs::Header& rectified_header);
  sensor_msgs::PointCloud2 CloudMessage(const std::vector<TriangulatedPoint>& points,
                                        const Eigen::Isometry3d& T_odom_rectified, const ros::Time& stamp) const;
  void PublishMatches(const PairJob& job, const PairResult& result);
  WideBaselineMotion MotionMessage(const PairJob& job, const PairResult& result) const;
  void RecordPair(const PairJob& job, const PairResult& result, double latency_s);
  void Reject(const std::string& key, const std::string& reason);
  // Runs in the diagnostics timer, under callback_mutex_; stats_mutex_ for what the worker writes.
  void Diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);
  // The stages someone listens to: heavy outputs are computed only while subscribed.
  PairStages StagesWanted() const;

  NodeInterfaceOptions interface_;  // set in onInit, read-only after
  // Held by every callback entry (OnDecoded, OnCameraInfo, OnOdometry, OnReconfigure, the
  // diagnostics timer, and so Diagnose): guards the members from pipeline_ to last_image_stamp_s_.
  std::mutex callback_mutex_;
  // A callback's hold on that state: callback_mutex_, and a check that no other callback is
  // inside at the same time. That count (diagnostics "callbacks overlapping on shared state")
  // is 0 while every entry holds the mutex; the soak rostests, one with the input callbacks on
  // the manager's worker threads, hold it at 0.
  class CallbackSection {
   public:
    explicit CallbackSection(WideBaselineStereoNodelet* nodelet);
    ~CallbackSection();
    CallbackSection(const CallbackSection&) = delete;
    CallbackSection& operator=(const CallbackSection&) = delete;

   private:
    std::lock_guard<std::mutex> lock_;
    WideBaselineStereoNodelet* nodelet_;
  };
  std::atomic<int> callbacks_inside_{0};
  std::atomic<long> callback_overlaps_{0};
  PairPipelineOptions pipeline_;
  FrameBufferOptions buffer_options_;
  std::unique_ptr<FrameBuffer> buffer_;
  PinholeCamera buffered_camera_;  // the camera buffer_ was made for
  bool warned_odometry_frame_ = false;
  PoseHistory odometry_;
  GyroOptions gyro_options_;
  std::mutex gyro_mutex_;
  GyroHistory gyro_;                 // angular velocity in the IMU frame
  std::string imu_frame_;
  std::string odometry_child_frame_;
  std::deque<WaitingFrame> waiting_for_odometry_;  // at most 3
  struct RawFrame {
    std_msgs::Header header;
    cv::Mat gray;
    ros::WallTime arrival;
  };
  std::deque<RawFrame> waiting_for_camera_info_;  // at most 3, before the first camera_info
  sensor_msgs::CameraInfoConstPtr camera_info_;
  double last_image_stamp_s_ = -1e300;

  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  std::unique_ptr<tf2_ros::TransformBroadcaster> tf_broadcaster_;  // <camera>_rectified per pair
  std::unique_ptr<image_transport::ImageTransport> transport_, private_transport_;
  std::unique_ptr<image_transport::ImageTransport> input_transport_;  // multithreaded_callbacks
  image_transport::Subscriber image_subscriber_;
  ros::Subscriber compressed_subscriber_, camera_info_subscriber_, odometry_subscriber_, imu_subscriber_;
  image_transport::CameraPublisher left_publisher_, right_publisher_;
  image_transport::Publisher matches_publisher_, disparity_color_publisher_;
  ros::Publisher disparity_publisher_, disparity_std_publisher_, points_publisher_, motion_publisher_;
  std::unique_ptr<diagnostic_updater::Updater> diagnostics_;
  ros::WallTimer diagnostics_timer_;
  boost::recursive_mutex reconfigure_mutex_;
  std::unique_ptr<dynamic_reconfigure::Server<WideBaselineStereoConfig>> reconfigure_;

  // Worker: one pending pair; a newer pair replaces it (the newest wins) and the drop is counted.
  std::thread worker_;
  std::mutex job_mutex_;
  std::condition_variable job_ready_;
  std::optional<PairJob> pending_;
  bool stopping_ = false;

  // Counters for diagnostics, under stats_mutex_.
  mutable std::mutex stats_mutex_;
  long frames_received_ = 0, odometry_received_ = 0, imu_received_ = 0, pairs_with_gyro_ = 0, pairs_formed_ = 0, pairs_dropped_ = 0,
       pairs_processed_ = 0, pairs_published_ok_ = 0;
  std::map<std::string, long> rejections_;        // bad input, by key
  std::map<std::string, long> decisions_;         // frame buffer outcomes, by key
  std::map<std::string, std::string> last_reason_;  // by key
  std::map<std::string, ros::WallTime> last_warned_;
  std::string last_problem_;
  ros::WallTime last_problem_time_;
  std::deque<double> latencies_s_;                // the last 200 pairs
  // What processed pairs achieved (yaw sigma deg, median sigma_d px), from the worker to the
  // buffer's accuracy policy on the callback thread; and that policy's last figures.
  std::deque<PairAccuracy> achieved_accuracy_;
  double policy_required_baseline_m_ = NAN, policy_yaw_std_deg_ = NAN, policy_disparity_std_px_ = NAN,
         policy_predicted_fraction_ = NAN;
  std::string policy_note_;
  // The last disparity stage: the kernel that ran (avx2, sse41, baseline, scalar; "" for the
  // OpenCV matchers) and the fraction of the range's cells the guide left it to search.
  std::string last_kernel_;
  std::string last_sigma_source_;  // cost_fit (ml, ml_sgm) or window_fit (sgbm, bm)
  double last_searched_fraction_ = NAN;
  int last_terrain_order_dropped_ = 0;
  int last_uncertain_dropped_ = 0;
  int last_view_border_dropped_ = 0;  // within dense.view_border_margin_px of a view's fill
  int last_centre_dropped_ = 0;       // by the centre test (dense.min_centre_correlation)
  int last_isolated_dropped_ = 0;     // by the isolation test (dense.min_surrounding_fraction)
  int last_occlusion_edge_dropped_ = 0;  // at the feet of runs above nearer ground (dense.occlusion_edge_rows)
  int last_occlusion_crest_dropped_ = 0;  // at the heads of runs below farther ground (dense.occlusion_crest_rows)
  int last_guided_bands_ = 0;
  int last_skipped_bands_ = 0;
};

}  // namespace wide_baseline_stereo
