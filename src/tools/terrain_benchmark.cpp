// terrain_benchmark SCENARIO.yaml... [--threads N] [--sheet-dir DIR] [--width W --height H]
// Seconds per rendered frame (on N threads, default 1), peak memory, the depths in view and
// the disparities that 2 m and 5 m baselines give; optionally a contact sheet per scenario.
#include "wide_baseline_stereo/process_memory.h"
#include "wide_baseline_stereo/simulation/terrain_simulator.h"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>

namespace wbs = wide_baseline_stereo;

namespace {

double Percentile(std::vector<float> values, double q) {
  if (values.empty()) return std::nan("");
  const size_t k = static_cast<size_t>(q * (values.size() - 1));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[k];
}

}  // namespace

int main(int argc, char** argv) {
  const wbs::CommandLine line = wbs::ParseCommandLine(argc, argv, {});
  if (!line.error.empty() || line.positional.empty()) {
    std::cerr << "usage: terrain_benchmark SCENARIO.yaml... [--threads N] [--sheet-dir DIR]\n";
    return 2;
  }
  const int threads = line.options.count("threads") ? std::stoi(line.options.at("threads")) : 1;
  cv::setNumThreads(threads);
  std::printf("%-13s %6s %9s %10s %8s %12s %12s %12s\n", "scenario", "frames", "triangles",
              "build s", "s/frame", "depth m", "disp 2 m px", "disp 5 m px");
  for (const std::string& path : line.positional) {
    wbs::ScenarioOptions scenario;
    std::string error = scenario.LoadYaml(path);
    for (const char* key : {"width", "height"}) {
      if (error.empty() && line.options.count(key)) {
        error = wbs::SetOptionField(scenario.camera.Fields(), key, line.options.at(key));
      }
    }
    if (error.empty()) error = scenario.Check();
    if (!error.empty()) {
      std::cerr << error << "\n";
      return 2;
    }
    const auto build_start = std::chrono::steady_clock::now();
    const wbs::TerrainWorld world(scenario.terrain, wbs::PathPolyline(scenario.path, 0.5));
    const double build_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - build_start).count();
    const auto poses = wbs::FramePoses(scenario.path, world);
    const Eigen::Isometry3d base_from_camera = wbs::BaseFromCamera(scenario.camera);
    std::vector<size_t> chosen = {0, poses.size() / 2, poses.size() - 1};
    chosen.erase(std::unique(chosen.begin(), chosen.end()), chosen.end());
    std::vector<wbs::RenderedFrame> frames;
    std::vector<float> depths;
    double render_s = 0.0;
    for (size_t i : chosen) {
      const auto start = std::chrono::steady_clock::now();
      frames.push_back(wbs::RenderFrame(world, scenario.camera,
                                        poses[i].world_from_base() * base_from_camera, i));
      render_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const cv::Mat& depth = frames.back().depth;
      for (int r = 0; r < depth.rows; r += 2) {
        for (int c = 0; c < depth.cols; c += 2) {
          if (std::isfinite(depth.at<float>(r, c))) depths.push_back(depth.at<float>(r, c));
        }
      }
    }
    const double f = scenario.camera.K()(0, 0);
    const double near = Percentile(depths, 0.01), far = Percentile(depths, 0.99);
    char depth_range[32], disparity2[32], disparity5[32];
    std::snprintf(depth_range, sizeof(depth_range), "%.1f-%.0f", near, far);
    // d = f B / Z: the far end is what a wide baseline is for.
    std::snprintf(disparity2, sizeof(disparity2), "%.1f-%.0f", f * 2 / far, f * 2 / near);
    std::snprintf(disparity5, sizeof(disparity5), "%.1f-%.0f", f * 5 / far, f * 5 / near);
    std::printf("%-13s %6zu %9zu %10.2f %8.3f %12s %12s %12s\n", scenario.name.c_str(),
                frames.size(), world.triangle_count(), build_s, render_s / frames.size(),
                depth_range, disparity2, disparity5);
    if (line.options.count("sheet_dir")) {
      const std::string file = line.options.at("sheet_dir") + "/scenario_" + scenario.name + ".png";
      char title[160];
      std::snprintf(title, sizeof(title), "%s: frames %zu, %zu, %zu of %zu; depth (log, 1 m blue .. 2 km red)",
                    scenario.name.c_str(), chosen.front(), chosen[chosen.size() / 2], chosen.back(),
                    poses.size());
      cv::imwrite(file, wbs::ContactSheet(frames, title, 960), {cv::IMWRITE_PNG_COMPRESSION, 9});
    }
  }
  std::printf("depth: 1st-99th percentile over the rendered frames; %d thread(s); peak memory %.0f MiB\n",
              threads, wbs::PeakResidentMiB());
  return 0;
}
