// wide_baseline_pair --left A.png --right B.png --camera K.yaml --prior PRIOR.yaml --out DIR
// Refines the relative motion of two images of one camera from an odometry prior and writes
// DIR/motion.json. K.yaml is a ROS camera_info YAML (camera_calibration_parsers); PRIOR.yaml
// holds rotation: [qx, qy, qz, qw] and translation: [tx, ty, tz] of T_cam0_cam1.
#include "wide_baseline_stereo/dataset_io.h"
#include "wide_baseline_stereo/motion_refinement.h"
#include "wide_baseline_stereo/options_io.h"

#include <camera_calibration_parsers/parse.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <ros/package.h>
#include <ros/ros.h>

#include <filesystem>
#include <fstream>
#include <iostream>

namespace wbs = wide_baseline_stereo;

namespace {

const char kUsage[] = R"(usage: rosrun wide_baseline_stereo wide_baseline_pair --left A.png --right B.png --camera K.yaml --prior PRIOR.yaml --out DIR [options]
  K.yaml      ROS camera_info YAML (as camera_calibration_parsers reads and writes); a distorted
              camera is undistorted first with its K
  PRIOR.yaml  rotation: [qx, qy, qz, qw]  translation: [tx, ty, tz]   (T_cam0_cam1, metres:
              camera 1 in camera 0's optical frame); the baseline length is taken from it
  --config FILE.yaml     motion options (default config/motion.yaml)
  --section.key VALUE    override one, e.g. --matching.min_depth_m 5 --bundle.loss huber
Writes DIR/motion.json. Exit status: 0 refined, 1 refinement failed (reason in the JSON), 2 bad input.
)";

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "wide_baseline_pair", ros::init_options::NoSigintHandler);
  const wbs::CommandLine line = wbs::ParseCommandLine(argc, argv, {"help"});
  if (line.options.count("help")) {
    std::cout << kUsage;
    return 0;
  }
  for (const char* key : {"left", "right", "camera", "prior", "out"}) {
    if (!line.error.empty() || !line.options.count(key)) {
      std::cerr << "wide_baseline_pair: " << (line.error.empty() ? std::string("need --") + key : line.error)
                << "\n" << kUsage;
      return 2;
    }
  }
  wbs::MotionOptions options;
  std::string config = line.options.count("config")
                           ? line.options.at("config")
                           : ros::package::getPath("wide_baseline_stereo") + "/config/motion.yaml";
  std::string error = std::filesystem::exists(config) ? wbs::LoadMotionOptions(config, &options) : "";
  if (error.empty()) {
    error = wbs::ApplyCommandLine(line, {"left", "right", "camera", "prior", "out", "config"},
                                  options.Fields());
  }
  if (error.empty()) error = options.Check();
  if (!error.empty()) {
    std::cerr << "wide_baseline_pair: " << error << "\n";
    return 2;
  }
  cv::Mat left, right;
  error = wbs::ReadGrayPair(line.options.at("left"), line.options.at("right"), &left, &right);
  if (!error.empty()) {
    std::cerr << "wide_baseline_pair: " << error << "\n";
    return 2;
  }
  sensor_msgs::CameraInfo info;
  std::string camera_name;
  if (!camera_calibration_parsers::readCalibration(line.options.at("camera"), camera_name, info)) {
    std::cerr << "wide_baseline_pair: " << line.options.at("camera")
              << ": not a camera_info YAML that camera_calibration_parsers can read\n";
    return 2;
  }
  if (info.width != static_cast<uint32_t>(left.cols) || info.height != static_cast<uint32_t>(left.rows)) {
    std::cerr << "wide_baseline_pair: " << line.options.at("camera") << " is " << info.width << "x"
              << info.height << " but " << line.options.at("left") << " is " << left.cols << "x"
              << left.rows << "\n";
    return 2;
  }
  Eigen::Isometry3d prior;
  error = wbs::ReadPoseYaml(line.options.at("prior"), &prior);
  if (!error.empty()) {
    std::cerr << "wide_baseline_pair: " << error << "\n";
    return 2;
  }
  wbs::PinholeCamera camera;
  camera.fx = info.K[0];
  camera.fy = info.K[4];
  camera.cx = info.K[2];
  camera.cy = info.K[5];
  camera.width = left.cols;
  camera.height = left.rows;
  const bool distorted = std::any_of(info.D.begin(), info.D.end(), [](double d) { return d != 0.0; });
  if (distorted) {
    const cv::Mat K = (cv::Mat_<double>(3, 3) << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
    cv::Mat undistorted;
    cv::undistort(left, undistorted, K, info.D);
    left = undistorted.clone();
    cv::undistort(right, undistorted, K, info.D);
    right = undistorted.clone();
  }
  const wbs::MotionResult result = wbs::RefineMotion(left, right, camera, prior, options);
  std::filesystem::create_directories(line.options.at("out"));
  const std::string path = line.options.at("out") + "/motion.json";
  std::ofstream(path) << wbs::MotionJson(prior, result);
  const auto& d = result.diagnostics;
  std::cout << (result.ok ? "refined" : "not refined: " + d.failure) << "; " << d.matching.features
            << " features, " << d.matching.after_neighbours << " matches, " << d.ransac_inliers
            << " RANSAC inliers, " << d.bundle_inliers << " bundle inliers, rms " << d.rms_residual_px
            << " px; wrote " << path << "\n";
  return result.ok ? 0 : 1;
}
