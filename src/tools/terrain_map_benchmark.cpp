// terrain_map_benchmark [--config-dir config] [--repeat 5] [--pairs 41] [--spacing-m 2.5]
//                       [--cell-size-m 0.25] [--cells 400]
// The terrain map's cost on a real cloud: a mars_yard pair (1 m, 1024x768) through ProcessPair,
// placed with its true pose, then
//   - the seconds that TerrainMap::AddPair takes for that cloud into an empty map, best of
//     --repeat (each into a fresh map);
//   - a traverse of --pairs pairs: the same cloud moved on by --spacing-m along the path per
//     pair, the window following the rover (Follow, as the nodelet does), with the peak resident
//     memory before and after and the window's own size.
#include "wide_baseline_stereo/options_io.h"
#include "wide_baseline_stereo/process_memory.h"
#include "wide_baseline_stereo/mapping/pair_points.h"
#include "wide_baseline_stereo/mapping/terrain_map.h"
#include "wide_baseline_stereo/simulation/terrain_simulator.h"
#include "wide_baseline_stereo/stereo/pipeline/pair_pipeline.h"


#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>

namespace wbs = wide_baseline_stereo;

int main(int argc, char** argv) {
  const wbs::CommandLine line = wbs::ParseCommandLine(argc, argv, {});
  auto option = [&line](const std::string& key, const std::string& fallback) { return line.Option(key, fallback); };
  if (!line.error.empty() || !line.positional.empty()) {
    std::cerr << "usage: terrain_map_benchmark [--config-dir config] [--repeat 5] [--pairs 41] [--spacing-m 2.5]"
                 " [--cell-size-m 0.25] [--cells 400]\n";
    return 2;
  }
  const std::string config = option("config_dir", "config");
  const int repeat = std::max(1, std::stoi(option("repeat", "5")));
  const int pairs = std::max(1, std::stoi(option("pairs", "41")));
  const double spacing = std::stod(option("spacing_m", "2.5"));
  wbs::TerrainMapOptions map_options;
  map_options.cell_size_m = std::stod(option("cell_size_m", "0.25"));
  map_options.cells = std::stoi(option("cells", "400"));
  if (!map_options.Check().empty()) {
    std::cerr << "terrain_map_benchmark: " << map_options.Check() << "\n";
    return 2;
  }

  wbs::ScenarioOptions scenario;
  const std::string loaded = scenario.LoadYaml(config + "/scenarios/mars_yard.yaml");
  if (!loaded.empty()) {
    std::cerr << "terrain_map_benchmark: " << loaded << "\n";
    return 2;
  }
  const wbs::TerrainWorld world(scenario.terrain, wbs::PathPolyline(scenario.path, 0.5));
  const auto poses = wbs::FramePoses(scenario.path, world);
  const Eigen::Isometry3d base_from_camera = wbs::BaseFromCamera(scenario.camera);
  const Eigen::Isometry3d w0 = poses[0].world_from_base() * base_from_camera;
  const Eigen::Isometry3d w1 = poses[5].world_from_base() * base_from_camera;
  const wbs::RenderedFrame frame0 = wbs::RenderFrame(world, scenario.camera, w0, 1);
  const wbs::RenderedFrame frame1 = wbs::RenderFrame(world, scenario.camera, w1, 2);
  const Eigen::Matrix3d K = scenario.camera.K();
  const wbs::PinholeCamera camera{K(0, 0), K(1, 1), K(0, 2), K(1, 2), scenario.camera.width, scenario.camera.height};
  const wbs::PairResult pair = wbs::ProcessPair(frame0.mono, frame1.mono, camera, {}, w0.inverse() * w1,
                                                wbs::PairPipelineOptions(), wbs::PairStages::kAll, 0.001);
  if (!pair.ok) {
    std::cerr << "terrain_map_benchmark: the pair failed in " << pair.failed_stage << ": " << pair.failure << "\n";
    return 1;
  }
  const Eigen::Isometry3d world_from_left = w0 * pair.rectification.T_cam0_left_rectified;
  const std::vector<wbs::MapPoint> cloud = wbs::MapPointsOfPair(pair.points, world_from_left);
  const Eigen::Vector3d centre = world_from_left.translation();

  double best = 1e9;
  int used = 0;
  for (int i = 0; i < repeat; ++i) {
    wbs::TerrainMap map(map_options, centre.head<2>());
    const auto start = std::chrono::steady_clock::now();
    used = map.AddPair(cloud, centre);
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  std::printf("one cloud: %zu points (%d into the map), AddPair best of %d: %.1f ms (%.0f ns a point)\n",
              cloud.size(), used, repeat, 1e3 * best, 1e9 * best / cloud.size());

  // The traverse: the rover drives along the path's heading, the same cloud seen each time.
  const Eigen::Vector3d heading = (w1.translation() - w0.translation()).normalized();
  const double before = wbs::PeakResidentMiB();
  wbs::TerrainMap map(map_options, centre.head<2>());
  int moves = 0;
  double seconds = 0;
  for (int k = 0; k < pairs; ++k) {
    const Eigen::Vector3d offset = k * spacing * Eigen::Vector3d(heading.x(), heading.y(), 0.0);
    std::vector<wbs::MapPoint> moved = cloud;
    for (wbs::MapPoint& point : moved) point.position += offset;
    const auto start = std::chrono::steady_clock::now();
    moves += map.Follow((centre + offset).head<2>());
    map.AddPair(moved, centre + offset);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  const double window_mib = static_cast<double>(map_options.cells) * map_options.cells *
                            static_cast<double>(wbs::TerrainMap::BytesPerCell()) / (1024.0 * 1024.0);
  std::printf("traverse: %d pairs %.1f m apart, %.0f m; the window (%d x %d cells of %.2f m, %.1f MiB) moved %d "
              "times, %d known cells now, %d left behind; %.1f ms a pair with Follow; peak RSS %.0f MiB before the "
              "traverse, %.0f MiB after\n",
              pairs, spacing, (pairs - 1) * spacing, map_options.cells, map_options.cells, map_options.cell_size_m,
              window_mib, moves, map.known_cells(), map.dropped_cells(), 1e3 * seconds / pairs, before,
              wbs::PeakResidentMiB());
  return 0;
}
