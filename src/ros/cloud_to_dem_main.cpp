// cloud_to_dem OUTPUTS.bag OUT_PREFIX [--config terrain_map.yaml] [--points-topic T]
//              [--motion-topic T] [--frame odom] [--cell-size-m 1] [--cells 400] [--<key> value]
// Fuses every points2 cloud of a recorded bag of the nodelet's outputs into one elevation map
// (TerrainMap), as Ames Stereo Pipeline's point2dem does for point clouds, and writes
// OUT_PREFIX.tif (GeoTIFF: band 1 height, band 2 its sigma, m, NaN unknown, in the odometry
// frame's metres), OUT_PREFIX.png (hillshade coloured by height) and OUT_PREFIX_std.png. Each
// cloud needs the motion message of its pair (same stamp) for the camera it was seen from; a
// cloud without one, or a bad message, is named and skipped. Exit status: 0 when a map was
// written, 1 when no cloud could be used, 2 on bad options.
#include "cloud_conversions.h"
#include "wide_baseline_stereo/mapping/dem_files.h"
#include "wide_baseline_stereo/options_io.h"

#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <iostream>
#include <map>

namespace wbs = wide_baseline_stereo;

namespace {

bool EndsWith(const std::string& text, const std::string& end) {
  return text.size() >= end.size() && text.compare(text.size() - end.size(), end.size(), end) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  const wbs::CommandLine line = wbs::ParseCommandLine(argc, argv, {});
  wbs::TerrainMapOptions options;
  std::string problem = line.error;
  if (problem.empty() && line.positional.size() != 2) problem = "needs OUTPUTS.bag and OUT_PREFIX";
  if (problem.empty() && line.options.count("config")) {
    problem = wbs::LoadYamlSections(line.options.at("config"), {{"terrain_map", options.Fields()}});
  }
  if (problem.empty()) {
    problem = wbs::ApplyCommandLine(line, {"points_topic", "motion_topic", "frame", "config"}, options.Fields());
  }
  if (problem.empty()) problem = options.Check();
  if (!problem.empty()) {
    std::cerr << "cloud_to_dem: " << problem
              << "\nusage: cloud_to_dem OUTPUTS.bag OUT_PREFIX [--points-topic T] [--motion-topic T] "
                 "[--frame odom] [--cell-size-m 1] [--cells 400]\n";
    return 2;
  }
  const std::string bag_path = line.positional[0], prefix = line.positional[1];
  const std::string points_topic = line.options.count("points_topic") ? line.options.at("points_topic") : "";
  const std::string motion_topic = line.options.count("motion_topic") ? line.options.at("motion_topic") : "";
  const std::string frame = line.options.count("frame") ? line.options.at("frame") : "odom";
  auto is_points = [&](const std::string& topic) {
    return points_topic.empty() ? EndsWith(topic, "/points2") : topic == points_topic;
  };
  auto is_motion = [&](const std::string& topic) {
    return motion_topic.empty() ? EndsWith(topic, "/motion") : topic == motion_topic;
  };

  // The pairs' cameras (by the later frame's stamp), then the clouds, in two reads.
  std::map<double, Eigen::Vector3d> cameras;
  std::vector<std::pair<double, sensor_msgs::PointCloud2ConstPtr>> clouds;
  int bad = 0;
  try {
    rosbag::Bag bag(bag_path, rosbag::bagmode::Read);
    rosbag::View view(bag);
    std::map<std::string, int> index;
    try {
      for (const rosbag::MessageInstance& message : view) {
        const std::string& topic = message.getTopic();
        const int i = index[topic]++;
        if (!is_points(topic) && !is_motion(topic)) continue;
        const std::string where = bag_path + " " + topic + " #" + std::to_string(i);
        if (is_motion(topic)) {
          const auto motion = message.instantiate<wbs::WideBaselineMotion>();
          if (!motion) {
            std::cerr << where << ": not a WideBaselineMotion; skipped\n";
            ++bad;
          } else if (motion->ok) {
            cameras[motion->header.stamp.toSec()] = wbs::LeftCameraCentre(*motion);
          }
          continue;
        }
        const auto cloud = message.instantiate<sensor_msgs::PointCloud2>();
        if (!cloud) {
          std::cerr << where << ": not a PointCloud2; skipped\n";
          ++bad;
          continue;
        }
        clouds.emplace_back(cloud->header.stamp.toSec(), cloud);
      }
    } catch (const std::exception& exception) {
      std::cerr << bag_path << ": read stopped by a corrupt record (" << exception.what() << "); using what came before\n";
    }
  } catch (const std::exception& exception) {
    std::cerr << bag_path << ": cannot open bag (" << exception.what() << ")\n";
    return 1;
  }
  if (cameras.empty() || clouds.empty()) {
    std::cerr << bag_path << ": " << clouds.size() << " clouds and " << cameras.size()
              << " successful motion messages: nothing to map\n";
    return 1;
  }
  // The window is centred on the cameras' mean position.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& [stamp, centre] : cameras) mean += centre;
  mean /= static_cast<double>(cameras.size());
  wbs::TerrainMap map(options, mean.head<2>());
  int used_clouds = 0;
  long used_points = 0;
  for (const auto& [stamp, cloud] : clouds) {
    const auto camera = cameras.find(stamp);
    if (camera == cameras.end()) {
      std::cerr << bag_path << ": cloud at " << stamp << " s has no successful motion message; skipped\n";
      ++bad;
      continue;
    }
    std::vector<wbs::MapPoint> points;
    std::string error;
    if (!wbs::MapPointsFromCloud(*cloud, &points, &error)) {
      std::cerr << bag_path << ": cloud at " << stamp << " s: " << error << "; skipped\n";
      ++bad;
      continue;
    }
    used_points += map.AddPair(points, camera->second);
    ++used_clouds;
  }
  if (used_clouds == 0) return 1;
  const std::string written = wbs::WriteDemFiles(prefix, map, frame);
  if (!written.empty()) {
    std::cerr << "cloud_to_dem: " << written << "\n";
    return 1;
  }
  std::cout << "cloud_to_dem: " << used_clouds << " clouds, " << used_points << " points into " << map.known_cells()
            << " cells of " << map.cell_size_m() << " m (" << map.conflict_cells() << " with conflicting pairs"
            << (bad ? ", " + std::to_string(bad) + " messages skipped" : std::string()) << "): " << prefix
            << ".tif, " << prefix << ".png, " << prefix << "_std.png\n";
  return 0;
}
