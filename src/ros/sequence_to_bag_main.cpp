// sequence_to_bag --format strecha|colmap|tum IMAGES_DIR POSES OUT.bag [options]
// A real image sequence with known camera poses, as a rover bag: the images on the mast
// camera's topics, odometry drifted from the poses (or read from a file) at 50 Hz, and the poses
// as ground truth, on the terrain simulator's topics, so that the nodelet, its rostests and the
// scorer run on it unchanged.
#include "image_conversions.h"
#include "rover_bag_writer.h"

#include "wide_baseline_stereo/options_io.h"
#include "wide_baseline_stereo/simulation/image_sequence.h"

#include <cv_bridge/cv_bridge.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

namespace wbs = wide_baseline_stereo;

namespace {

const char kUsage[] =
    R"(usage: rosrun wide_baseline_stereo sequence_to_bag --format strecha|colmap|tum IMAGES_DIR POSES OUT.bag [options]
  strecha  POSES: the folder of <image file name>.camera files (K, distortion, R, C)
  colmap   POSES: a text model's folder (images.txt, cameras.txt) or its images.txt; one camera
  tum      POSES: `stamp tx ty tz qx qy qz qw` lines, camera-to-world; needs --camera. Images
           named by stamp take their pose interpolated; otherwise image i takes line i
  --camera K.yaml       ROS camera_info YAML (camera_calibration_parsers): the intrinsics, over
                        the format's own; scaled if its size differs from the images'
  --width PX            resize to this width, keeping the aspect (default 1024; 0 = keep)
  --rate-hz R           strecha, colmap: frame i at start + i / R s (default 1)
  --start-time S        strecha, colmap: the first frame's stamp (default 1000 s)
  --odometry-drift S,H,N[,Y]  odometry from the poses with the simulator's model: scale error
                        S %, heading drift H deg/m, white noise N m on each axis and Y deg of yaw
                        (default 2,0.3,0.002,0.02, the simulator's)
  --odometry FILE       odometry from FILE instead (TUM lines: base_link in odom, optical axes
                        not assumed: REP-103 body, x ahead, z up)
  --odometry-rate-hz R  odometry and tf rate (default 50)
  --encoding E          mono8 (default) or rgb8
  --seed N              the odometry noise's seed (default 1)
Topics (as terrain_simulator writes them): mast_camera/image_raw, mast_camera/camera_info, odom,
/tf (odom -> base_link), /tf_static (base_link -> mast_camera_optical_frame, the camera at base_link's
origin looking along x), ground_truth/camera_pose (PoseStamped, the poses' world frame).
)";

std::string ParseDrift(const std::string& text, wbs::OdometryOptions* options) {
  std::vector<double> values;
  std::stringstream stream(text);
  for (std::string item; std::getline(stream, item, ',');) {
    char* end = nullptr;
    const double value = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0' || !std::isfinite(value))
      return "--odometry-drift: '" + item + "' is not a number";
    values.push_back(value);
  }
  if (values.size() != 3 && values.size() != 4)
    return "--odometry-drift takes three or four numbers: scale %, deg/m, noise m[, yaw noise deg]";
  options->drift_percent = values[0];
  options->heading_drift_deg_per_m = values[1];
  options->noise_xy_m = values[2];
  if (values.size() == 4) options->noise_yaw_deg = values[3];
  if (options->noise_xy_m < 0 || options->noise_yaw_deg < 0)
    return "--odometry-drift: noise must be >= 0";
  return "";
}

// "" or why the option `key` (if given) is not a number.
std::string ParseNumber(const wbs::CommandLine& line, const std::string& key, double* value) {
  const auto found = line.options.find(key);
  if (found == line.options.end()) return "";
  char* end = nullptr;
  *value = std::strtod(found->second.c_str(), &end);
  if (found->second.empty() || *end != '\0' || !std::isfinite(*value))
    return "--" + found->first + ": '" + found->second + "' is not a number";
  return "";
}

// A bad image midway: no half-written bag is left behind; exit status 1.
int Abandon(wbs::RoverBagWriter* writer, const std::string& out) {
  writer->Close();
  std::filesystem::remove(out);
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  ros::Time::init();
  const wbs::CommandLine line = wbs::ParseCommandLine(argc, argv, {"help"});
  if (line.options.count("help")) {
    std::cout << kUsage;
    return 0;
  }
  std::string error = line.error;
  if (error.empty() && (!line.options.count("format") || line.positional.size() != 3))
    error = "need --format and IMAGES_DIR POSES OUT.bag";
  for (const auto& [key, value] : line.options) {
    static const std::vector<std::string> known = {
        "format",   "camera",           "width",    "rate_hz", "start_time", "odometry_drift",
        "odometry", "odometry_rate_hz", "encoding", "seed"};
    if (error.empty() && std::find(known.begin(), known.end(), key) == known.end())
      error = "unknown option --" + key;
  }
  wbs::SequenceTiming timing;
  double width = 1024, odometry_rate_hz = 50, seed = 1;
  wbs::OdometryOptions drift;
  for (const auto& [key, value] :
       std::vector<std::pair<std::string, double*>>{{"width", &width},
                                                    {"rate_hz", &timing.rate_hz},
                                                    {"start_time", &timing.start_s},
                                                    {"odometry_rate_hz", &odometry_rate_hz},
                                                    {"seed", &seed}}) {
    if (error.empty()) error = ParseNumber(line, key, value);
  }
  if (error.empty() && line.options.count("odometry_drift"))
    error = ParseDrift(line.options.at("odometry_drift"), &drift);
  const std::string encoding =
      line.options.count("encoding") ? line.options.at("encoding") : "mono8";
  if (error.empty() && encoding != "mono8" && encoding != "rgb8")
    error = "--encoding must be mono8 or rgb8";
  if (error.empty() && (width < 0 || width != std::floor(width)))
    error = "--width must be a whole number >= 0";
  if (error.empty() && !(odometry_rate_hz > 0)) error = "--odometry-rate-hz must be > 0";
  if (!error.empty()) {
    std::cerr << "sequence_to_bag: " << error << "\n" << kUsage;
    return 2;
  }
  const std::string& images_dir = line.positional[0];
  const std::string& poses = line.positional[1];
  const std::string& out = line.positional[2];

  wbs::ImageSequence sequence;
  error = wbs::ReadImageSequence(line.options.at("format"), images_dir, poses, timing, &sequence);
  if (!error.empty()) {
    std::cerr << "sequence_to_bag: " << error << "\n";
    return 2;
  }
  if (line.options.count("camera")) {
    sensor_msgs::CameraInfo info;
    wbs::PinholeCamera pinhole;
    error = wbs::ReadCameraInfoYaml(line.options.at("camera"), &info, &pinhole,
                                    &sequence.camera.distortion);
    if (!error.empty()) {
      std::cerr << "sequence_to_bag: " << error << "\n";
      return 2;
    }
    sequence.camera.K =
        Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(info.K.data());
    sequence.camera.width = static_cast<int>(info.width);
    sequence.camera.height = static_cast<int>(info.height);
  }
  if (!sequence.camera.valid()) {
    std::cerr << "sequence_to_bag: " << poses << " carries no intrinsics; give --camera K.yaml\n";
    return 2;
  }

  // The frames' base_link poses (the camera at base_link's origin) and the odometry.
  const Eigen::Isometry3d camera_from_base = wbs::OpticalFromBody();
  std::vector<wbs::StampedPose> frame_bases;
  for (const wbs::SequenceFrame& frame : sequence.frames)
    frame_bases.push_back({frame.stamp_s, frame.world_from_camera * camera_from_base});
  std::vector<wbs::StampedPose> odometry;
  if (line.options.count("odometry")) {
    std::vector<wbs::StampedPose> recorded;
    error = wbs::ReadTumTrajectory(line.options.at("odometry"), &recorded);
    if (error.empty() && (recorded.front().stamp_s > sequence.frames.front().stamp_s ||
                          recorded.back().stamp_s < sequence.frames.back().stamp_s))
      error = line.options.at("odometry") + ": does not span the frames' stamps";
    if (!error.empty()) {
      std::cerr << "sequence_to_bag: " << error << "\n";
      return 2;
    }
    odometry = wbs::ResamplePoses(recorded, odometry_rate_hz);
  } else {
    odometry = wbs::DriftingOdometry(wbs::ResamplePoses(frame_bases, odometry_rate_hz), drift,
                                     static_cast<uint64_t>(seed));
  }

  double max_speed = 0;
  try {
    wbs::RoverBagWriter writer(out);
    writer.WriteCameraMount(ros::Time(odometry.front().stamp_s), camera_from_base.inverse());
    for (size_t i = 0; i < odometry.size(); ++i) {
      double speed = 0;
      if (i > 0) {
        speed = (odometry[i].pose.translation() - odometry[i - 1].pose.translation()).norm() /
                (odometry[i].stamp_s - odometry[i - 1].stamp_s);
      }
      max_speed = std::max(max_speed, speed);
      writer.WriteOdometry(ros::Time(odometry[i].stamp_s), odometry[i].pose, speed,
                           drift.noise_xy_m, drift.noise_yaw_deg * M_PI / 180);
    }
    cv::Size first_size;
    for (size_t i = 0; i < sequence.frames.size(); ++i) {
      const wbs::SequenceFrame& frame = sequence.frames[i];
      cv::Mat image = cv::imread(frame.image_path,
                                 encoding == "rgb8" ? cv::IMREAD_COLOR : cv::IMREAD_GRAYSCALE);
      if (image.empty()) {
        std::cerr << "sequence_to_bag: " << frame.image_path << ": cannot read the image\n";
        return Abandon(&writer, out);
      }
      if (i == 0) first_size = image.size();
      if (image.size() != first_size) {
        std::cerr << "sequence_to_bag: " << frame.image_path << " is " << image.cols << "x"
                  << image.rows << ", the first image " << first_size.width << "x"
                  << first_size.height << " (one camera)\n";
        return Abandon(&writer, out);
      }
      // The intrinsics for the image as read, then as resized.
      Eigen::Matrix3d K = sequence.camera.K;
      if (sequence.camera.width > 0 && sequence.camera.height > 0)
        K = wbs::ScaledIntrinsics(K, sequence.camera.width, sequence.camera.height, image.cols,
                                  image.rows);
      if (width > 0 && static_cast<int>(width) != image.cols) {
        const cv::Size size(static_cast<int>(width),
                            static_cast<int>(std::lround(image.rows * width / image.cols)));
        K = wbs::ScaledIntrinsics(K, image.cols, image.rows, size.width, size.height);
        cv::resize(image, image, size, 0, 0,
                   size.width < image.cols ? cv::INTER_AREA : cv::INTER_LINEAR);
      }
      std_msgs::Header header;
      sensor_msgs::Image message;
      if (encoding == "rgb8") {
        cv::cvtColor(image, image, cv::COLOR_BGR2RGB);
        cv_bridge::CvImage(header, "rgb8", image).toImageMsg(message);
      } else {
        message = wbs::MatToImage(image, header);
      }
      writer.WriteFrame(ros::Time(frame.stamp_s), static_cast<uint32_t>(i), message, K,
                        sequence.camera.distortion, frame.world_from_camera);
      const double step = i > 0 ? (frame.world_from_camera.translation() -
                                   sequence.frames[i - 1].world_from_camera.translation())
                                      .norm()
                                : 0.0;
      std::cout << "frame " << i << " t=" << std::fixed << std::setprecision(3) << frame.stamp_s
                << " s " << image.cols << "x" << image.rows << " f=" << std::setprecision(1)
                << K(0, 0) << " px, " << std::setprecision(2) << step
                << " m from the previous: " << frame.image_path << "\n";
    }
    writer.Close();
  } catch (const std::exception& exception) {
    std::cerr << "sequence_to_bag: cannot write " << out << ": " << exception.what() << "\n";
    std::filesystem::remove(out);
    return 1;
  }
  std::cout << "wrote " << sequence.frames.size() << " frames and " << odometry.size()
            << " odometry messages to " << out << "\n";
  if (max_speed > 5.0) {
    std::cout
        << "note: the odometry reaches " << max_speed
        << " m/s; the nodelet treats more than max_odom_speed_mps (5) as a jump: lower --rate-hz "
           "or raise that parameter\n";
  }
  return 0;
}
