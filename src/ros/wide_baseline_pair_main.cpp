// wide_baseline_pair --left A.png --right B.png --camera K.yaml --prior PRIOR.yaml --out DIR
// Refines the relative motion of two images of one camera from an odometry prior and writes
// DIR/motion.json. K.yaml is a ROS camera_info YAML (camera_calibration_parsers); PRIOR.yaml
// holds rotation: [qx, qy, qz, qw] and translation: [tx, ty, tz] of T_cam0_cam1.
#include "wide_baseline_stereo/scoring/dataset_io.h"
#include "wide_baseline_stereo/options_io.h"
#include "wide_baseline_stereo/stereo/pipeline/pair_pipeline.h"
#include "image_conversions.h"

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

const char kUsage[] =
    R"(usage: rosrun wide_baseline_stereo wide_baseline_pair --left A.png --right B.png --camera K.yaml --prior PRIOR.yaml --out DIR [options]
  K.yaml      ROS camera_info YAML (as camera_calibration_parsers reads and writes); a distorted
              camera is undistorted first with its K
  PRIOR.yaml  rotation: [qx, qy, qz, qw]  translation: [tx, ty, tz]   (T_cam0_cam1, metres:
              camera 1 in camera 0's optical frame); the baseline length is taken from it;
              optional baseline_std_m: S, its standard deviation (default: the length times
              triangulation.baseline_std_fraction), which every range_sigma holds
  --config FILE.yaml     pipeline options (default config/wide_baseline_stereo.yaml; its
                         buffer: and ROS keys are the nodelet's and are ignored here)
  --section.key VALUE    override one, e.g. --matching.min_depth_m 5 --bundle.loss huber
                         --rectify.min_overlap 0.3 --dense.algorithm sgbm
                         --range.min_depth_m 10 (the disparity search range)
Writes DIR/motion.json, and with the refined motion: left_rect.png, right_rect.png,
left_rect.yaml, right_rect.yaml (camera_info), disparity.pfm (Middlebury PFM, NaN undefined),
disparity.png (colour map), sigma.pfm (ml, sigma_d in px), range_std.pfm (range_sigma per
left rectified pixel, m) and points.ply (x y z intensity range_sigma
range_sigma_matching in the left rectified optical frame; range standard deviations, m: all
sources, and sigma_d's alone). Exit status: 0 done, 1 refinement or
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
  wbs::PairPipelineOptions options;
  const std::string config = line.options.count("config")
                                 ? line.options.at("config")
                                 : ros::package::getPath("wide_baseline_stereo") + "/config/wide_baseline_stereo.yaml";
  std::string error = wbs::LoadYamlSections(config, options.Sections());
  if (error.empty()) {
    error = wbs::ApplyCommandLine(line, {"left", "right", "camera", "prior", "out", "config"}, options.Fields());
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
  wbs::PinholeCamera camera;
  std::vector<double> distortion;
  error = wbs::ReadCameraInfoYaml(line.options.at("camera"), &info, &camera, &distortion);
  if (!error.empty()) {
    std::cerr << "wide_baseline_pair: " << error << "\n";
    return 2;
  }
  if (info.width != static_cast<uint32_t>(left.cols) || info.height != static_cast<uint32_t>(left.rows)) {
    std::cerr << "wide_baseline_pair: " << line.options.at("camera") << " is " << info.width << "x"
              << info.height << " but " << line.options.at("left") << " is " << left.cols << "x"
              << left.rows << "\n";
    return 2;
  }
  Eigen::Isometry3d prior;
  double baseline_std_m = NAN;
  error = wbs::ReadPoseYaml(line.options.at("prior"), &prior, &baseline_std_m);
  if (!error.empty()) {
    std::cerr << "wide_baseline_pair: " << error << "\n";
    return 2;
  }
  const wbs::PairResult pair = wbs::ProcessPair(left, right, camera, distortion, prior, options,
                                                wbs::PairStages::kAll, baseline_std_m);
  std::filesystem::create_directories(line.options.at("out"));
  const std::string out = line.options.at("out");
  const std::string path = out + "/motion.json";
  const wbs::MotionResult& result = pair.motion;
  std::ofstream(path) << wbs::MotionJson(
      prior, result, &pair.rectification,
      pair.rectification.ok ? pair.uncertainty.baseline_std_m : NAN);
  const auto& d = result.diagnostics;
  std::cout << (result.ok ? "refined" : "not refined: " + d.failure) << "; " << d.matching.features
            << " features, " << d.matching.after_neighbours << " matches, " << d.ransac_inliers
            << " RANSAC inliers, " << d.bundle_inliers << " bundle inliers, rms " << d.rms_residual_px
            << " px; wrote " << path << "\n";
  if (pair.failed_stage == "input") {
    std::cerr << "wide_baseline_pair: " << pair.failure << "\n";
    return 2;
  }
  if (!pair.ok) {
    if (pair.failed_stage != "motion") {
      std::cerr << "wide_baseline_pair: no " << pair.failed_stage << ": " << pair.failure << "\n";
    }
    return 1;
  }
  const wbs::Rectification& rectification = pair.rectification;
  cv::imwrite(out + "/left_rect.png", pair.left_rect);
  cv::imwrite(out + "/right_rect.png", pair.right_rect);
  for (int i = 0; i < 2; ++i) {
    camera_calibration_parsers::writeCalibration(
        out + (i == 0 ? "/left_rect.yaml" : "/right_rect.yaml"), i == 0 ? "left_rect" : "right_rect",
        wbs::RectifiedCameraInfo(rectification.K_rectified, camera.width, camera.height,
                                 rectification.baseline_m, i == 1, std_msgs::Header()));
  }
  const wbs::DisparityResult& disparity = pair.disparity;
  wbs::WritePfm(out + "/disparity.pfm", disparity.disparity);
  wbs::WritePfm(out + "/sigma.pfm", disparity.sigma);
  wbs::WritePfm(out + "/range_std.pfm",
                wbs::RangeStdImage(disparity.disparity, disparity.sigma, rectification.K_rectified,
                                   rectification.baseline_m, pair.uncertainty));
  cv::imwrite(out + "/disparity.png", wbs::ColourDisparity(disparity.disparity, pair.max_disparity));
  if (!pair.points.empty() && !wbs::WritePly(out + "/points.ply", pair.points)) {
    std::cerr << "wide_baseline_pair: cannot write " << out << "/points.ply\n";
    return 1;
  }
  std::cout << "rectified (baseline " << rectification.baseline_m << " m, overlap "
            << rectification.overlap << (rectification.swapped ? ", views swapped" : "")
            << "); " << options.dense.algorithm << " disparity " << pair.min_disparity
            << ".." << pair.max_disparity << " px: " << disparity.valid << " pixels in "
            << disparity.seconds << " s (" << disparity.pruned_view_border
            << " dropped at a view's fill edge, " << disparity.pruned_centre
            << " whose neighbourhood does not match, " << disparity.pruned_isolated
            << " in lone islands, " << disparity.pruned_occlusion_edge
            << " above occlusion edges, " << disparity.pruned_occlusion_crest
            << " below occlusion crests, " << pair.terrain_order_dropped
            << " as farther than the terrain above); " << pair.points.size() << " points\n";
  return 0;
}
