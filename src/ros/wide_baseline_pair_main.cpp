// wide_baseline_pair --left A.png --right B.png --camera K.yaml --prior PRIOR.yaml --out DIR
// Refines the relative motion of two images of one camera from an odometry prior and writes
// DIR/motion.json. K.yaml is a ROS camera_info YAML (camera_calibration_parsers); PRIOR.yaml
// holds rotation: [qx, qy, qz, qw] and translation: [tx, ty, tz] of T_cam0_cam1.
#include "wide_baseline_stereo/dataset_io.h"
#include "wide_baseline_stereo/dense_matching.h"
#include "wide_baseline_stereo/rectification.h"
#include "wide_baseline_stereo/triangulation.h"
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
  --section.key VALUE    override one, e.g. --matching.min_depth_m 5 --bundle.loss huber;
                         also --rectify.* (RectifyOptions), --dense.* (DenseMatchOptions) and
                         --dense.min_depth_m / --dense.max_depth_m (disparity search range)
Writes DIR/motion.json, and with the refined motion: left_rect.png, right_rect.png,
left_rect.yaml, right_rect.yaml (camera_info), disparity.pfm (Middlebury PFM, NaN undefined),
disparity.png (colour map), sigma.pfm (ml) and points.ply (x y z intensity range_sigma in
the left rectified optical frame). Exit status: 0 done, 1 refinement or
rectification refused (reason printed and in the JSON), 2 bad input.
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
  wbs::RectifyOptions rectify_options;
  wbs::DenseMatchOptions dense_options;
  double min_depth_m = 3.0, max_depth_m = 5000.0;  // dense search range
  std::vector<wbs::OptionField> fields = options.Fields();
  for (auto [prefix, more] : {std::make_pair(std::string("rectify."), rectify_options.Fields()),
                              std::make_pair(std::string("dense."), dense_options.Fields())}) {
    for (wbs::OptionField& field : more) {
      field.name = prefix + field.name;
      fields.push_back(field);
    }
  }
  fields.push_back({"dense.min_depth_m", &min_depth_m});
  fields.push_back({"dense.max_depth_m", &max_depth_m});
  if (error.empty()) {
    error = wbs::ApplyCommandLine(line, {"left", "right", "camera", "prior", "out", "config"}, fields);
  }
  if (error.empty()) error = options.Check();
  if (error.empty()) error = rectify_options.Check();
  if (error.empty() && !(min_depth_m > 0 && max_depth_m > min_depth_m)) {
    error = "dense.min_depth_m and dense.max_depth_m must satisfy 0 < min < max";
  }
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
  if (!result.ok) return 1;

  // Rectify with the refined motion (the images are undistorted already) and match densely.
  const wbs::Rectification rectification =
      wbs::Rectify(camera, {}, result.T_cam0_cam1, rectify_options);
  if (!rectification.ok) {
    std::cerr << "wide_baseline_pair: not rectified: " << rectification.refusal << "\n";
    return 1;
  }
  const cv::Mat left_rect = wbs::RemapView(rectification, 0, rectification.swapped ? right : left);
  const cv::Mat right_rect = wbs::RemapView(rectification, 1, rectification.swapped ? left : right);
  // d = f B / Z over the depth range, within the image width.
  const double fB = rectification.K_rectified(0, 0) * rectification.baseline_m;
  dense_options.min_disparity = std::max(0, static_cast<int>(std::floor(fB / max_depth_m)));
  const int max_disparity = std::min(camera.width / 2, static_cast<int>(std::ceil(fB / min_depth_m)));
  dense_options.num_disparities = std::max(2, max_disparity - dense_options.min_disparity + 1);
  const wbs::DisparityResult disparity = wbs::ComputeDisparity(left_rect, right_rect, dense_options);
  if (!disparity.error.empty()) {
    std::cerr << "wide_baseline_pair: no disparity: " << disparity.error << "\n";
    return 1;
  }
  const std::string out = line.options.at("out");
  cv::imwrite(out + "/left_rect.png", left_rect);
  cv::imwrite(out + "/right_rect.png", right_rect);
  const Eigen::Matrix3d& Kr = rectification.K_rectified;
  for (int i = 0; i < 2; ++i) {
    sensor_msgs::CameraInfo rectified;
    rectified.width = camera.width;
    rectified.height = camera.height;
    rectified.distortion_model = "plumb_bob";
    rectified.D = {0, 0, 0, 0, 0};
    rectified.K = {Kr(0, 0), 0, Kr(0, 2), 0, Kr(1, 1), Kr(1, 2), 0, 0, 1};
    rectified.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    // The right view's P carries Tx = -f B, as stereo_image_proc expects.
    rectified.P = {Kr(0, 0), 0, Kr(0, 2), i == 0 ? 0.0 : -fB, 0, Kr(1, 1), Kr(1, 2), 0, 0, 0, 1, 0};
    camera_calibration_parsers::writeCalibration(out + (i == 0 ? "/left_rect.yaml" : "/right_rect.yaml"),
                                                 i == 0 ? "left_rect" : "right_rect", rectified);
  }
  wbs::WritePfm(out + "/disparity.pfm", disparity.disparity);
  wbs::WritePfm(out + "/sigma.pfm", disparity.sigma);
  cv::Mat scaled, colour;
  disparity.disparity.convertTo(scaled, CV_8U, 255.0 / std::max(1, max_disparity));
  cv::applyColorMap(scaled, colour, cv::COLORMAP_TURBO);
  colour.setTo(cv::Scalar(0, 0, 0), ~(disparity.disparity == disparity.disparity));
  cv::imwrite(out + "/disparity.png", colour);
  // Points in the left rectified optical frame, with sigma_Z.
  const std::vector<wbs::TriangulatedPoint> points =
      wbs::Triangulate(disparity.disparity, disparity.sigma, left_rect, Kr(0, 0), Kr(0, 2), Kr(1, 2),
                       rectification.baseline_m, wbs::TriangulationOptions());
  if (!points.empty() && !wbs::WritePly(out + "/points.ply", points)) {
    std::cerr << "wide_baseline_pair: cannot write " << out << "/points.ply\n";
    return 1;
  }
  std::cout << "rectified (baseline " << rectification.baseline_m << " m, overlap "
            << rectification.overlap << (rectification.swapped ? ", views swapped" : "")
            << "); " << dense_options.algorithm << " disparity " << dense_options.min_disparity
            << ".." << max_disparity << " px: " << disparity.valid << " pixels in "
            << disparity.seconds << " s\n";
  return 0;
}
