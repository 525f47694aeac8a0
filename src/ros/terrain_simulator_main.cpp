// terrain_simulator --scenario NAME|FILE.yaml --seed N --out OUT.bag [--png-dir DIR]
// Renders a mast-camera sequence of procedural terrain with exact ground truth into a bag.
#include "image_conversions.h"
#include "rover_bag_writer.h"

#include <cv_bridge/cv_bridge.h>
#include "wide_baseline_stereo/scoring/dataset_io.h"
#include "wide_baseline_stereo/options_io.h"
#include "wide_baseline_stereo/simulation/terrain_simulator.h"

#include <ros/package.h>
#include <ros/ros.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/image_encodings.h>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <random>
#include <iostream>

namespace wbs = wide_baseline_stereo;
namespace fs = std::filesystem;

namespace {

const char kUsage[] = R"(usage: rosrun wide_baseline_stereo terrain_simulator --scenario NAME|FILE.yaml --seed N --out OUT.bag [options]
  NAME: mars_yard | desert_ridge | crater (config/scenarios/NAME.yaml)
  --png-dir DIR      also write frame_NNN.png, depth_NNN.pfm (metres, NaN sky), depth_NNN.png
                     (16-bit mm, 0 = sky or beyond 65.534 m), poses.txt and camera.txt
  --encoding E       mono8 (default) or rgb8 for mast_camera/image_raw
  --frames N         override the scenario's frame count
  --section.key V    override any scenario option, e.g. --camera.width 512 --terrain.seed 3
Topics: mast_camera/image_raw, mast_camera/camera_info, odom (nav_msgs/Odometry), /tf
        (odom -> base_link), /tf_static (base_link -> mast_camera_optical_frame),
        ground_truth/camera_pose (PoseStamped, world frame), ground_truth/depth (32FC1, m).
)";

std::string ResolveScenario(const std::string& name) {
  if (fs::exists(name)) return name;
  const std::string package = ros::package::getPath("wide_baseline_stereo");
  const std::string path = package + "/config/scenarios/" + name + ".yaml";
  return fs::exists(path) ? path : "";
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "terrain_simulator", ros::init_options::NoSigintHandler);
  ros::Time::init();
  const wbs::CommandLine line = wbs::ParseCommandLine(argc, argv, {"help"});
  if (line.options.count("help")) {
    std::cout << kUsage;
    return 0;
  }
  if (!line.error.empty() || !line.options.count("scenario") || !line.options.count("out") ||
      !line.positional.empty()) {
    std::cerr << "terrain_simulator: "
              << (line.error.empty() ? "need --scenario and --out" : line.error) << "\n" << kUsage;
    return 2;
  }
  const std::string scenario_path = ResolveScenario(line.options.at("scenario"));
  if (scenario_path.empty()) {
    std::cerr << "terrain_simulator: no scenario '" << line.options.at("scenario")
              << "' (a YAML file, or one of mars_yard, desert_ridge, crater)\n";
    return 2;
  }
  wbs::ScenarioOptions scenario;
  std::string error = scenario.LoadYaml(scenario_path);
  std::string encoding = sensor_msgs::image_encodings::MONO8;
  std::string png_dir;
  for (const auto& [key, value] : line.options) {
    if (!error.empty()) break;
    if (key == "scenario" || key == "out") continue;
    if (key == "seed") error = wbs::SetOptionField(scenario.terrain.Fields(), "seed", value);
    else if (key == "frames") error = wbs::SetOptionField(scenario.path.Fields(), "frames", value);
    else if (key == "png_dir") png_dir = value;
    else if (key == "encoding") {
      encoding = value;
      if (value != "mono8" && value != "rgb8") error = "--encoding must be mono8 or rgb8";
    } else {
      // --section.key value
      const size_t dot = key.find('.');
      const std::string section = key.substr(0, dot);
      const std::string field = dot == std::string::npos ? "" : key.substr(dot + 1);
      if (section == "terrain") error = wbs::SetOptionField(scenario.terrain.Fields(), field, value);
      else if (section == "camera") error = wbs::SetOptionField(scenario.camera.Fields(), field, value);
      else if (section == "path") error = wbs::SetOptionField(scenario.path.Fields(), field, value);
      else if (section == "odometry") error = wbs::SetOptionField(scenario.odometry.Fields(), field, value);
      else error = "unknown option --" + key;
    }
  }
  if (error.empty()) error = scenario.Check();
  if (!error.empty()) {
    std::cerr << "terrain_simulator: " << error << "\n";
    return 2;
  }
  const uint64_t seed = static_cast<uint64_t>(scenario.terrain.seed);

  // The fine mesh follows the path.
  const std::vector<Eigen::Vector2d> path_xy = wbs::PathPolyline(scenario.path, 0.5);
  const auto build_start = std::chrono::steady_clock::now();
  const wbs::TerrainWorld world(scenario.terrain, path_xy);
  const double build_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - build_start).count();
  const std::vector<wbs::RoverPose> frames = wbs::FramePoses(scenario.path, world);
  const std::vector<wbs::RoverPose> dense = wbs::DensePoses(scenario.path, world,
                                                            scenario.odometry.rate_hz);
  const std::vector<wbs::RoverPose> odometry =
      wbs::SimulateOdometry(dense, scenario.odometry, seed);
  const Eigen::Isometry3d base_from_camera = wbs::BaseFromCamera(scenario.camera);
  const Eigen::Matrix3d K = scenario.camera.K();
  std::cout << "scenario " << scenario.name << " (" << scenario_path << "), seed " << seed << ": "
            << world.triangle_count() << " triangles built in " << std::fixed
            << std::setprecision(2) << build_s << " s\n";

  if (!png_dir.empty()) fs::create_directories(png_dir);
  std::ofstream poses_file;
  if (!png_dir.empty()) {
    std::ofstream camera_file(png_dir + "/camera.txt");
    camera_file << "# K (px), width height, k1 k2\n" << K << "\n"
                << scenario.camera.width << " " << scenario.camera.height << "\n"
                << scenario.camera.k1 << " " << scenario.camera.k2 << "\n";
    poses_file.open(png_dir + "/poses.txt");
    poses_file << "# index stamp_s world_from_camera: tx ty tz qx qy qz qw (optical frame, REP-103)\n"
               << std::setprecision(9);
  }
  try {
    wbs::RoverBagWriter writer(line.options.at("out"));
    rosbag::Bag& bag = writer.bag();
    const ros::Time first(frames.front().time_s);
    writer.WriteCameraMount(first, base_from_camera);
    const std::vector<wbs::GyroReading> gyro = wbs::SimulateGyro(dense, scenario.odometry, seed);
    for (size_t i = 0; i < dense.size(); ++i) {
      const ros::Time stamp(dense[i].time_s);
      const double speed = i > 0 ? (dense[i].distance_m - dense[i - 1].distance_m) /
                                       (dense[i].time_s - dense[i - 1].time_s)
                                 : 0.0;
      writer.WriteOdometry(stamp, odometry[i].world_from_base(), speed,
                           scenario.odometry.noise_xy_m,
                           scenario.odometry.noise_yaw_deg * M_PI / 180);
      if (i < gyro.size()) {
        const wbs::GyroReading& reading = gyro[i];
        sensor_msgs::Imu imu;
        imu.header.stamp = stamp;
        imu.header.frame_id = writer.frames().base;
        imu.orientation_covariance[0] = -1;  // no orientation estimate
        imu.angular_velocity.x = reading.angular_velocity.x();
        imu.angular_velocity.y = reading.angular_velocity.y();
        imu.angular_velocity.z = reading.angular_velocity.z();
        for (int k : {0, 4, 8}) imu.angular_velocity_covariance[k] = reading.noise_rad_per_s * reading.noise_rad_per_s;
        imu.linear_acceleration_covariance[0] = -1;  // no accelerometer
        bag.write("/imu", stamp, imu);
      }
    }
    for (size_t i = 0; i < frames.size(); ++i) {
      const ros::Time stamp(frames[i].time_s);
      const Eigen::Isometry3d world_from_camera = frames[i].world_from_base() * base_from_camera;
      const auto start = std::chrono::steady_clock::now();
      const wbs::RenderedFrame frame =
          wbs::RenderFrame(world, scenario.camera, world_from_camera, seed * 100003u + i);
      const double render_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std_msgs::Header header;
      header.stamp = stamp;
      header.seq = static_cast<uint32_t>(i);
      header.frame_id = writer.frames().camera;
      sensor_msgs::Image image;
      if (encoding == "rgb8") {
        cv_bridge::CvImage(header, "rgb8", frame.rgb).toImageMsg(image);
      } else {
        image = wbs::MatToImage(frame.mono, header);
      }
      writer.WriteFrame(stamp, static_cast<uint32_t>(i), image, K,
                        {scenario.camera.k1, scenario.camera.k2, 0.0, 0.0, 0.0}, world_from_camera);
      bag.write("/ground_truth/depth", stamp, wbs::MatToImage(frame.depth, header));
      if (!png_dir.empty()) {
        char name[64];
        std::snprintf(name, sizeof(name), "%03zu", i);
        cv::imwrite(png_dir + "/frame_" + name + ".png", frame.mono);
        wbs::WritePfm(png_dir + "/depth_" + name + ".pfm", frame.depth);
        cv::Mat millimetres;
        frame.depth.convertTo(millimetres, CV_16U, 1000.0);  // NaN -> 0, > 65.535 m saturates
        millimetres.setTo(0, ~(frame.depth == frame.depth) | (frame.depth > 65.534f));
        cv::imwrite(png_dir + "/depth_" + name + ".png", millimetres);
        const Eigen::Quaterniond q(world_from_camera.rotation());
        const Eigen::Vector3d& t = world_from_camera.translation();
        poses_file << i << " " << frames[i].time_s << " " << t.x() << " " << t.y() << " " << t.z()
                   << " " << q.x() << " " << q.y() << " " << q.z() << " " << q.w() << "\n";
      }
      double low = 0, high = 0;
      cv::minMaxLoc(frame.depth, &low, &high, nullptr, nullptr, frame.depth == frame.depth);
      std::cout << "frame " << i << " t=" << std::setprecision(2) << frames[i].time_s
                << " s: depth " << low << "-" << high << " m, rendered in " << render_s << " s\n";
    }
    bag.close();
  } catch (const std::exception& exception) {
    std::cerr << "terrain_simulator: cannot write " << line.options.at("out") << ": "
              << exception.what() << "\n";
    return 1;
  }
  std::cout << "wrote " << frames.size() << " frames to " << line.options.at("out") << "\n";
  return 0;
}
