// dataset_to_bag --format middlebury2014|middlebury2003|kitti|folder INPUT_DIR OUT.bag
// Converts a stereo dataset folder into a bag on the scorer's default topics.
#include "dataset_bag_writer.h"
#include "wide_baseline_stereo/options_io.h"

#include <ros/ros.h>

#include <algorithm>
#include <iostream>

namespace wbs = wide_baseline_stereo;

namespace {

const char kUsage[] = R"(usage: rosrun wide_baseline_stereo dataset_to_bag --format FORMAT INPUT_DIR OUT.bag
  FORMAT: middlebury2014 | middlebury2003 | kitti | folder
  folder: --left-glob G --right-glob G [--gt-glob G] [--gt-scale S]  (globs relative to INPUT_DIR,
          paired in sorted order; ground truth = pixel value / S, 0 = undefined)
  --color            keep colour images (bgr8) instead of mono8
  --start-time S     stamp of the first pair in seconds (default 1000); pairs are 1 s apart
Topics: /stereo/{left,right}/image_rect, /stereo/{left,right}/camera_info (when calibrated),
        /stereo/left/disparity_gt (stereo_msgs/DisparityImage), /stereo/left/occlusion_mask
        (mono8: 255 visible, 128 occluded, 0 unknown).
Exit status: 0 all pairs written, 1 some or all files could not be read, 2 bad arguments.
)";

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "dataset_to_bag", ros::init_options::NoSigintHandler);
  ros::Time::init();
  const wbs::CommandLine line = wbs::ParseCommandLine(argc, argv, {"color", "help"});
  if (line.options.count("help")) {
    std::cout << kUsage;
    return 0;
  }
  wbs::DatasetFormat format;
  if (!line.error.empty() || !line.options.count("format") ||
      !wbs::ParseDatasetFormat(line.options.at("format"), &format) || line.positional.size() != 2) {
    std::cerr << "dataset_to_bag: "
              << (line.error.empty() ? "need --format FORMAT INPUT_DIR OUT.bag" : line.error)
              << "\n" << kUsage;
    return 2;
  }
  static const std::vector<std::string> known = {"format",   "left_glob", "right_glob", "gt_glob",
                                                 "gt_scale", "color",     "start_time"};
  for (const auto& entry : line.options) {
    if (std::find(known.begin(), known.end(), entry.first) == known.end()) {
      std::cerr << "dataset_to_bag: unknown option --" << entry.first << "\n" << kUsage;
      return 2;
    }
  }
  wbs::FolderOptions folder;
  wbs::DatasetBagOptions bag_options;
  bag_options.color = line.options.count("color") > 0;
  try {
    if (line.options.count("left_glob")) folder.left_glob = line.options.at("left_glob");
    if (line.options.count("right_glob")) folder.right_glob = line.options.at("right_glob");
    if (line.options.count("gt_glob")) folder.gt_glob = line.options.at("gt_glob");
    if (line.options.count("gt_scale")) folder.gt_scale = std::stod(line.options.at("gt_scale"));
    if (line.options.count("start_time")) {
      bag_options.start_time_s = std::stod(line.options.at("start_time"));
    }
  } catch (const std::exception&) {
    std::cerr << "dataset_to_bag: --gt-scale and --start-time take numbers\n";
    return 2;
  }
  if (!(bag_options.start_time_s > 0)) {
    std::cerr << "dataset_to_bag: --start-time must be > 0 s\n";
    return 2;
  }
  const std::string& input_dir = line.positional[0];
  const std::string& out_path = line.positional[1];

  const wbs::DatasetLoad load = wbs::LoadDataset(format, input_dir, folder);
  for (const std::string& error : load.errors) std::cerr << "error: " << error << "\n";
  if (load.samples.empty()) {
    std::cerr << "dataset_to_bag: no pair could be read from " << input_dir << "\n";
    return 1;
  }
  try {
    wbs::WriteDatasetBag(load.samples, out_path, bag_options);
  } catch (const std::exception& error) {
    std::cerr << "dataset_to_bag: cannot write " << out_path << ": " << error.what() << "\n";
    return 1;
  }
  for (size_t i = 0; i < load.samples.size(); ++i) {
    const wbs::StereoSample& sample = load.samples[i];
    std::cout << "pair " << i << ": " << sample.name << " " << sample.left.cols << "x"
              << sample.left.rows << (sample.disparity.empty() ? "" : " +gt")
              << (sample.occlusion_mask.empty() ? "" : " +mask")
              << (sample.calibration.valid ? " +calib" : "") << "\n";
  }
  std::cout << "wrote " << load.samples.size() << " pairs to " << out_path << "\n";
  return load.errors.empty() ? 0 : 1;
}
