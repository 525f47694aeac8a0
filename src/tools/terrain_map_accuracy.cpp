// terrain_map_accuracy [--config-dir config] [--scenario mars_yard] [--seed 4] [--frames 15] [--step 5]
//                      [--steps 3,5,7 (pair i takes the (i mod 3)-th: baselines that differ)]
//                      [--spacing-m M (the scenario's)]
//                      [--drift scenario|zero] [--cell-size-m 0.25] [--cells 400] [--min-points 10]
//                      [--truth carried|world|mesh] [--motion refined|truth] [--json FILE]
//                      [--TERRAIN_MAP_KEY V ...]   (over config/terrain_map.yaml's, e.g.
//                      --shared-matching-fraction 0)
// The fused terrain map against the simulator's exact terrain, on the product path: a traverse
// of --frames frames is rendered, each pair (i, i + step) goes through ProcessPair with the
// odometry's prior (the scenario's drifting odometry, or --drift zero for exact odometry, which
// isolates the fusion), its cloud is placed through camera i's odometry pose (CloudFrameInOdom,
// as the nodelet publishes it) and fused. Per band of distance from the path:
//   - one pair alone, every pair's own map: median |dh|, within 1 and 3 sigma, z RMS;
//   - all pairs fused: the same;
//   - fusion pays: on the cells that both know, the fused map's median |dh| over the single
//     pair's, the median of that ratio over the pairs.
// The truth is a map built the same way from the same points at their true depth (camera 0's
// rendered depth at the pixel each point projects to), so that what a cell represents (the
// visible side of a rock, the points' spread in it) is the same in both:
//   carried  the true points placed through each pair's camera-0 odometry pose, as the pair
//            evaluation carries the truth: the drift is taken out (the default);
//   world    the true points placed through the true pose: what a rover sees in odom, drift in;
//   mesh     the mesh height averaged over the cell on a 5 x 5 grid, without the drift.
// --motion truth skips the refinement and takes the exact motion (no motion sigma): what the
// matching and the map alone add. With --drift zero the odometry's length is exact, so the stated sigma_B
// (triangulation.baseline_std_fraction) is set to 0 as well; the map's
// shared_baseline_std_fraction follows it.
#include "wide_baseline_stereo/evaluation/truth_comparison.h"
#include "wide_baseline_stereo/options_io.h"
#include "wide_baseline_stereo/mapping/pair_points.h"
#include "wide_baseline_stereo/mapping/terrain_map.h"
#include "wide_baseline_stereo/simulation/terrain_simulator.h"
#include "wide_baseline_stereo/statistics.h"
#include "wide_baseline_stereo/stereo/pipeline/pair_pipeline.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

namespace wbs = wide_baseline_stereo;

namespace {

const std::vector<double> kBandEdges = {0, 3, 10, 30, 100, 300, 1000, 3000};

struct BandStats {
  int cells = 0;
  double median_error_m = NAN, median_std_m = NAN, within_1 = NAN, within_3 = NAN, z_rms = NAN;
};

// Per band of distance from the path: the map's cells with at least `min_points` points against
// `truth_map`'s, or against the mesh where it is null. `only` (optional) keeps the cells where it
// is true.
std::vector<BandStats> CompareWithTruth(const wbs::TerrainMap& map, const wbs::TerrainMap* truth_map,
                                        const wbs::TerrainWorld& world, const std::vector<Eigen::Vector2d>& path,
                                        int min_points, const std::vector<char>* only = nullptr) {
  const size_t bands = kBandEdges.size() - 1;
  std::vector<std::vector<double>> errors(bands), stds(bands), zs(bands);
  for (int row = 0; row < map.cells(); ++row) {
    for (int column = 0; column < map.cells(); ++column) {
      const int index = row * map.cells() + column;
      const wbs::TerrainCell& cell = map.At(column, row);
      if (!cell.known() || cell.points < min_points || (only && !(*only)[index])) continue;
      const Eigen::Vector2d centre = map.CellCentre(column, row);
      double truth = 0;
      if (truth_map) {
        truth = truth_map->At(column, row).height;
      } else {
        const double step = map.cell_size_m() / 5;
        for (int i = -2; i <= 2; ++i)
          for (int j = -2; j <= 2; ++j) truth += world.MeshHeight(centre.x() + i * step, centre.y() + j * step) / 25;
      }
      if (!std::isfinite(truth)) continue;
      double distance = 1e9;
      for (const Eigen::Vector2d& on_path : path) distance = std::min(distance, (centre - on_path).norm());
      const auto upper = std::upper_bound(kBandEdges.begin(), kBandEdges.end(), distance);
      if (upper == kBandEdges.begin() || upper == kBandEdges.end()) continue;
      const size_t band = static_cast<size_t>(upper - kBandEdges.begin()) - 1;
      errors[band].push_back(std::abs(cell.height - truth));
      stds[band].push_back(cell.height_std);
      zs[band].push_back((cell.height - truth) / cell.height_std);
    }
  }
  std::vector<BandStats> out(bands);
  for (size_t b = 0; b < bands; ++b) {
    BandStats& s = out[b];
    s.cells = static_cast<int>(errors[b].size());
    if (s.cells == 0) continue;
    s.median_error_m = wbs::Median(errors[b]);
    s.median_std_m = wbs::Median(stds[b]);
    int in1 = 0, in3 = 0;
    double squares = 0;
    for (double z : zs[b]) {
      in1 += std::abs(z) <= 1;
      in3 += std::abs(z) <= 3;
      squares += z * z;
    }
    s.within_1 = static_cast<double>(in1) / s.cells;
    s.within_3 = static_cast<double>(in3) / s.cells;
    s.z_rms = std::sqrt(squares / s.cells);
  }
  return out;
}

std::string BandName(size_t b) {
  std::ostringstream name;
  name << kBandEdges[b] << "-" << kBandEdges[b + 1];
  return name.str();
}

std::string BandJson(const BandStats& s) {
  std::ostringstream out;
  out << "{\"cells\": " << s.cells << ", \"median_abs_error_m\": " << wbs::JsonNumber(s.median_error_m)
      << ", \"median_height_std_m\": " << wbs::JsonNumber(s.median_std_m)
      << ", \"within_1_sigma\": " << wbs::JsonNumber(s.within_1) << ", \"within_3_sigma\": " << wbs::JsonNumber(s.within_3)
      << ", \"z_rms\": " << wbs::JsonNumber(s.z_rms) << "}";
  return out.str();
}

}  // namespace

int main(int argc, char** argv) {
  const wbs::CommandLine line = wbs::ParseCommandLine(argc, argv, {});
  auto option = [&line](const std::string& key, const std::string& fallback) { return line.Option(key, fallback); };
  const std::string usage =
      "usage: terrain_map_accuracy [--config-dir config] [--scenario mars_yard] [--seed 4] [--frames 15] [--step 5]"
      " [--steps 3,5,7] [--spacing-m M]"
      " [--drift scenario|zero] [--cell-size-m 0.25] [--cells 400] [--min-points 10] [--TERRAIN_MAP_KEY V] [--truth carried|world|mesh] [--motion refined|truth] [--json FILE]\n";
  if (!line.error.empty() || !line.positional.empty()) {
    std::cerr << line.error << "\n" << usage;
    return 2;
  }
  const std::string config = option("config_dir", "config"), name = option("scenario", "mars_yard");
  const std::string drift = option("drift", "scenario"), truth_at = option("truth", "carried");
  const std::string motion = option("motion", "refined"), steps_text = option("steps", "");
  int seed = 4, frames = 15, step = 5, min_points = 10;
  std::vector<int> steps;  // --steps, else {--step}
  double spacing_m = 0;  // 0: the scenario's
  // The map as the nodelet and cloud_to_dem fuse it (config/terrain_map.yaml), with this tool's
  // finer default cell; any TerrainMapOptions key on the command line over both.
  wbs::TerrainMapOptions map_options;
  const std::string problem = [&]() -> std::string {
    const std::string loaded = wbs::LoadYamlSections(config + "/terrain_map.yaml", {{"terrain_map", map_options.Fields()}});
    if (!loaded.empty()) return loaded;
    map_options.cell_size_m = 0.25;
    std::vector<wbs::OptionField> fields = {{"seed", &seed},           {"frames", &frames},
                                            {"step", &step},           {"spacing_m", &spacing_m},
                                            {"min_points", &min_points}};
    for (const wbs::OptionField& field : map_options.Fields()) fields.push_back(field);
    const std::string wrong =
        wbs::ApplyCommandLine(line, {"config_dir", "scenario", "drift", "truth", "motion", "json", "steps"}, fields);
    if (!wrong.empty()) return "--" + wrong;
    if (drift != "scenario" && drift != "zero") return "--drift: '" + drift + "' is not one of scenario, zero";
    if (motion != "refined" && motion != "truth") return "--motion: '" + motion + "' is not one of refined, truth";
    if (truth_at != "carried" && truth_at != "world" && truth_at != "mesh")
      return "--truth: '" + truth_at + "' is not one of carried, world, mesh";
    if (step < 1 || frames < step + 1) return "--frames must exceed --step, and --step be >= 1";
    std::stringstream list(steps_text);
    for (std::string item; std::getline(list, item, ',');) {
      char* end = nullptr;
      const long value = std::strtol(item.c_str(), &end, 10);
      if (item.empty() || *end != '\0' || value < 1 || value >= frames)
        return "--steps: '" + item + "' is not a whole number of frames in [1, --frames)";
      steps.push_back(static_cast<int>(value));
    }
    if (steps.empty()) steps.push_back(step);
    return map_options.Check();
  }();
  if (!problem.empty()) {
    std::cerr << "terrain_map_accuracy: " << problem << "\n" << usage;
    return 2;
  }

  wbs::ScenarioOptions scenario;
  std::string error = scenario.LoadYaml(config + "/scenarios/" + name + ".yaml");
  wbs::PairPipelineOptions pipeline;
  if (error.empty()) error = wbs::LoadYamlSections(config + "/wide_baseline_stereo.yaml", pipeline.Sections());
  scenario.terrain.seed = seed;
  scenario.path.frames = frames;
  if (spacing_m > 0) scenario.path.spacing_m = spacing_m;
  if (drift == "zero") {
    scenario.odometry.drift_percent = 0;
    scenario.odometry.heading_drift_deg_per_m = 0;
    scenario.odometry.noise_xy_m = 0;
    scenario.odometry.noise_yaw_deg = 0;
    pipeline.triangulation.baseline_std_fraction = 0;
  }
  // The map's shared part is the odometry length's sigma that the pairs state.
  map_options.shared_baseline_std_fraction = pipeline.triangulation.baseline_std_fraction;
  if (error.empty()) error = scenario.Check();
  if (!error.empty()) {
    std::cerr << "terrain_map_accuracy: " << error << "\n";
    return 2;
  }
  // As terrain_simulator builds the bag: the world, the frames and the odometry.
  const wbs::TerrainWorld world(scenario.terrain, wbs::PathPolyline(scenario.path, 0.5));
  const auto truth = wbs::FramePoses(scenario.path, world);
  const auto dense = wbs::DensePoses(scenario.path, world, scenario.odometry.rate_hz);
  const auto odometry = wbs::SimulateOdometry(dense, scenario.odometry, static_cast<uint64_t>(seed));
  const Eigen::Isometry3d base_from_camera = wbs::BaseFromCamera(scenario.camera);
  std::vector<Eigen::Isometry3d> T_odom_cameras, T_world_cameras;
  error = wbs::OdometryCameraPoses(truth, dense, odometry, base_from_camera, &T_odom_cameras);
  if (!error.empty()) {
    std::cerr << "terrain_map_accuracy: " << error << "\n";
    return 1;
  }
  std::vector<Eigen::Vector2d> path;
  std::vector<wbs::RenderedFrame> rendered;
  for (size_t i = 0; i < truth.size(); ++i) {
    const Eigen::Isometry3d world_from_camera = truth[i].world_from_base() * base_from_camera;
    T_world_cameras.push_back(world_from_camera);
    path.push_back(world_from_camera.translation().head<2>());
    rendered.push_back(wbs::RenderFrame(world, scenario.camera, world_from_camera, static_cast<uint64_t>(seed) * 100003u + i));
  }
  const Eigen::Matrix3d K = scenario.camera.K();
  const wbs::PinholeCamera camera{K(0, 0), K(1, 1), K(0, 2), K(1, 2), scenario.camera.width, scenario.camera.height};
  const std::vector<double> distortion = {scenario.camera.k1, scenario.camera.k2, 0.0, 0.0, 0.0};

  const Eigen::Vector2d middle = 0.5 * (path.front() + path.back());
  wbs::TerrainMap fused(map_options, middle), fused_truth(map_options, middle);
  std::vector<wbs::TerrainMap> singles, single_truths;
  const bool mesh_truth = truth_at == "mesh";
  int attempted = 0;
  for (int i = 0; i + 1 < frames; ++i) {
    const int pair_step = steps[static_cast<size_t>(i) % steps.size()];
    if (i + pair_step >= frames) continue;
    ++attempted;
    const Eigen::Isometry3d prior = T_odom_cameras[i].inverse() * T_odom_cameras[i + pair_step];
    wbs::PairResult pair;
    if (motion == "truth") {  // the exact direction and rotation, the odometry's length
      wbs::MotionResult exact;
      exact.ok = true;
      exact.T_cam0_cam1 = T_world_cameras[i].inverse() * T_world_cameras[i + pair_step];
      exact.T_cam0_cam1.translation() *= prior.translation().norm() / exact.T_cam0_cam1.translation().norm();
      exact.covariance.setZero();
      pair = wbs::ProcessPairWithMotion(rendered[i].mono, rendered[i + pair_step].mono, camera, distortion, exact, pipeline);
    } else {
      pair = wbs::ProcessPair(rendered[i].mono, rendered[i + pair_step].mono, camera, distortion, prior, pipeline);
    }
    if (!pair.ok) {
      std::cerr << "pair " << i << "-" << i + pair_step << " failed in " << pair.failed_stage << ": " << pair.failure << "\n";
      continue;
    }
    const Eigen::Isometry3d odom_from_left = wbs::CloudFrameInOdom(T_odom_cameras[i], pair.rectification);
    const std::vector<wbs::MapPoint> points = wbs::MapPointsOfPair(pair.points, odom_from_left);
    singles.emplace_back(map_options, middle);
    singles.back().AddPair(points, odom_from_left.translation());
    fused.AddPair(points, odom_from_left.translation());
    // The same points at camera 0's true depth along its ray (the left ray: the simulator's
    // pairs are not swapped), with the same sigmas, placed as --truth says.
    const Eigen::Isometry3d cam0_from_left = pair.rectification.T_cam0_left_rectified;
    const Eigen::Isometry3d& truth_from_cam0 = truth_at == "world" ? T_world_cameras[i] : T_odom_cameras[i];
    std::vector<wbs::MapPoint> true_points;
    for (size_t k = 0; k < points.size(); ++k) {
      const wbs::TriangulatedPoint& p = pair.points[k];
      const Eigen::Vector3d q = cam0_from_left * Eigen::Vector3d(p.x, p.y, p.z);
      const double depth = wbs::SampleTruthDepth(rendered[i].depth, camera.fx * q.x() / q.z() + camera.cx,
                                                 camera.fy * q.y() / q.z() + camera.cy);
      if (!(q.z() > 0) || !std::isfinite(depth)) continue;
      wbs::MapPoint point = points[k];
      point.position = truth_from_cam0 * (q * (depth / q.z()));
      true_points.push_back(point);
    }
    single_truths.emplace_back(map_options, middle);
    single_truths.back().AddPair(true_points, truth_from_cam0.translation());
    fused_truth.AddPair(true_points, truth_from_cam0.translation());
    std::fprintf(stderr, "pair %d-%d: %zu points\n", i, i + pair_step, pair.points.size());
  }
  if (singles.empty()) {
    std::cerr << "terrain_map_accuracy: every pair failed\n";
    return 1;
  }

  const size_t bands = kBandEdges.size() - 1;
  // One pair alone: each band's figures, the median over the pairs' own maps.
  std::vector<std::vector<BandStats>> single_stats;
  std::vector<std::vector<double>> ratios(bands);
  const int total_cells = map_options.cells * map_options.cells;
  for (size_t k = 0; k < singles.size(); ++k) {
    const wbs::TerrainMap& single = singles[k];
    const wbs::TerrainMap* single_truth = mesh_truth ? nullptr : &single_truths[k];
    const wbs::TerrainMap* joined_truth = mesh_truth ? nullptr : &fused_truth;
    single_stats.push_back(CompareWithTruth(single, single_truth, world, path, min_points));
    std::vector<char> both(static_cast<size_t>(total_cells), 0);
    for (int index = 0; index < total_cells; ++index) {
      const int column = index % map_options.cells, row = index / map_options.cells;
      both[index] = single.At(column, row).known() && single.At(column, row).points >= min_points &&
                    fused.At(column, row).known() && fused.At(column, row).points >= min_points;
    }
    const auto alone = CompareWithTruth(single, single_truth, world, path, min_points, &both);
    const auto joined = CompareWithTruth(fused, joined_truth, world, path, min_points, &both);
    for (size_t b = 0; b < bands; ++b)
      if (alone[b].cells >= 20 && alone[b].median_error_m > 0) ratios[b].push_back(joined[b].median_error_m / alone[b].median_error_m);
  }
  const std::vector<BandStats> fused_stats = CompareWithTruth(fused, mesh_truth ? nullptr : &fused_truth, world, path, min_points);
  auto median_over_pairs = [&](size_t b, double BandStats::*field) {
    std::vector<double> values;
    for (const auto& stats : single_stats)
      if (stats[b].cells > 0) values.push_back(stats[b].*field);
    return values.empty() ? NAN : wbs::Median(values);
  };

  std::string steps_used;
  for (int s : steps) steps_used += (steps_used.empty() ? "" : ",") + std::to_string(s);
  std::printf("%s, seed %d: %d frames %.2f m apart, pairs of frames %s apart (%zu of %d fused), odometry drift %s; "
              "cells of %.2f m with >= %d points; truth: %s; motion: %s\n",
              name.c_str(), seed, frames, scenario.path.spacing_m, steps_used.c_str(), singles.size(), attempted, drift.c_str(),
              map_options.cell_size_m, min_points, truth_at.c_str(), motion.c_str());
  std::printf("  band m    | one pair (median over pairs): cells  med|dh| m   1s    3s  zRMS | fused: cells  med|dh| m  "
              " med sigma   1s    3s  zRMS | fused / one, same cells\n");
  std::ostringstream json;
  json << "{\"scenario\": " << wbs::JsonString(name) << ", \"seed\": " << seed << ", \"frames\": " << frames
       << ", \"step\": " << step << ", \"steps\": " << wbs::JsonString(steps_used) << ", \"pairs\": " << singles.size() << ", \"drift\": " << wbs::JsonString(drift) << ", \"truth\": " << wbs::JsonString(truth_at) << ", \"motion\": " << wbs::JsonString(motion)
       << ", \"cell_size_m\": " << map_options.cell_size_m << ", \"bands\": {";
  for (size_t b = 0; b < bands; ++b) {
    BandStats one;
    std::vector<double> cells;
    for (const auto& stats : single_stats) cells.push_back(stats[b].cells);
    one.cells = static_cast<int>(wbs::Median(cells));
    one.median_error_m = median_over_pairs(b, &BandStats::median_error_m);
    one.median_std_m = median_over_pairs(b, &BandStats::median_std_m);
    one.within_1 = median_over_pairs(b, &BandStats::within_1);
    one.within_3 = median_over_pairs(b, &BandStats::within_3);
    one.z_rms = median_over_pairs(b, &BandStats::z_rms);
    const BandStats& all = fused_stats[b];
    const double ratio = ratios[b].empty() ? NAN : wbs::Median(ratios[b]);
    std::printf("  %-9s | %35d %9.4f %5.2f %5.2f %5.2f | %12d %9.4f %11.4f %5.2f %5.2f %5.2f | %.2f over %zu pairs\n",
                BandName(b).c_str(), one.cells, one.median_error_m, one.within_1, one.within_3, one.z_rms, all.cells,
                all.median_error_m, all.median_std_m, all.within_1, all.within_3, all.z_rms, ratio, ratios[b].size());
    json << (b ? ", " : "") << wbs::JsonString(BandName(b)) << ": {\"one_pair\": " << BandJson(one)
         << ", \"fused\": " << BandJson(all) << ", \"fused_over_one_pair\": " << wbs::JsonNumber(ratio) << "}";
  }
  json << "}, \"fused_conflict_cells\": " << fused.conflict_cells() << "}\n";
  std::printf("  fused: %d known cells, %d flagged as conflicts between pairs\n", fused.known_cells(), fused.conflict_cells());
  const std::string json_path = option("json", "");
  if (!json_path.empty()) {
    std::ofstream(json_path) << json.str();
    std::printf("wrote %s\n", json_path.c_str());
  }
  return 0;
}
