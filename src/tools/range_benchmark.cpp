// range_benchmark [--pairs N] [--config-dir DIR] [--motion refined|truth|prior]
// The whole wide-baseline chain on simulated pairs, against the simulator's exact depth:
// odometry prior -> motion refinement -> rectification -> ml disparity -> triangulation.
// Reports per distance bin the observed range error (RMS, bias) next to the sigma_Z the
// disparity's sigma_d predicts, and the sub-pixel quality of the disparity: RMS against the
// true disparity, the histogram of fractional parts (pixel-locking), and observed error over
// predicted sigma_d.
#include "wide_baseline_stereo/dense_matching.h"
#include "wide_baseline_stereo/motion_refinement.h"
#include "wide_baseline_stereo/rectification.h"
#include "wide_baseline_stereo/terrain_simulator.h"

#include <cmath>
#include <cstdio>
#include <iostream>

namespace wbs = wide_baseline_stereo;

namespace {

struct Bin {
  double low, high;
  double squares = 0, sum = 0, predicted = 0;
  int count = 0;
};

}  // namespace

int main(int argc, char** argv) {
  const wbs::CommandLine line = wbs::ParseCommandLine(argc, argv, {});
  const int pairs = line.options.count("pairs") ? std::stoi(line.options.at("pairs")) : 5;
  const std::string config = line.options.count("config_dir") ? line.options.at("config_dir") : "config";
  // Which motion rectifies: the refined one (the product), or the truth (the matcher alone).
  const std::string which = line.options.count("motion") ? line.options.at("motion") : "refined";
  if (which != "refined" && which != "truth" && which != "prior") {
    std::cerr << "--motion must be refined, truth or prior\n";
    return 2;
  }
  for (const auto& [name, first, second] :
       {std::make_tuple(std::string("desert_ridge"), 0, 2), std::make_tuple(std::string("crater"), 0, 5)}) {
    std::vector<Bin> bins;
    for (double edge = 2; edge < 2000; edge *= 2) bins.push_back({edge, edge * 2});
    double disparity_squares = 0, normalised_squares = 0;
    int disparity_count = 0, refined = 0;
    std::vector<int> fractions(10, 0);
    double baseline = 0, rotation_error_sum = 0;
    for (int seed = 1; seed <= pairs; ++seed) {
      wbs::ScenarioOptions scenario;
      std::string error = scenario.LoadYaml(config + "/scenarios/" + name + ".yaml");
      if (!error.empty()) {
        std::cerr << error << "\n";
        return 2;
      }
      scenario.terrain.seed = seed;
      const wbs::TerrainWorld world(scenario.terrain, wbs::PathPolyline(scenario.path, 0.5));
      const auto frames = wbs::FramePoses(scenario.path, world);
      const auto dense = wbs::DensePoses(scenario.path, world, scenario.odometry.rate_hz);
      wbs::OdometryOptions odometry = scenario.odometry;
      odometry.drift_percent = 3.0;
      odometry.heading_drift_deg_per_m = 1.0 / (frames[second].distance_m - frames[first].distance_m);
      const auto odom = wbs::SimulateOdometry(dense, odometry, 2000 + seed);
      auto index_of = [&](double time) {
        for (size_t i = 0; i < dense.size(); ++i) {
          if (std::abs(dense[i].time_s - time) < 1e-9) return i;
        }
        return size_t(0);
      };
      const Eigen::Isometry3d base_from_camera = wbs::BaseFromCamera(scenario.camera);
      const Eigen::Isometry3d w0 = frames[first].world_from_base() * base_from_camera;
      const Eigen::Isometry3d w1 = frames[second].world_from_base() * base_from_camera;
      const Eigen::Isometry3d prior =
          (odom[index_of(frames[first].time_s)].world_from_base() * base_from_camera).inverse() *
          (odom[index_of(frames[second].time_s)].world_from_base() * base_from_camera);
      const auto f0 = wbs::RenderFrame(world, scenario.camera, w0, seed * 10 + 1);
      const auto f1 = wbs::RenderFrame(world, scenario.camera, w1, seed * 10 + 2);
      const Eigen::Matrix3d K = scenario.camera.K();
      const wbs::PinholeCamera camera{K(0, 0), K(1, 1), K(0, 2), K(1, 2), scenario.camera.width,
                                      scenario.camera.height};
      const wbs::MotionResult motion = wbs::RefineMotion(f0.mono, f1.mono, camera, prior, wbs::MotionOptions());
      const Eigen::Isometry3d truth = w0.inverse() * w1;
      const Eigen::Isometry3d T = which == "truth" ? truth : which == "prior" ? prior
                                  : motion.ok ? motion.T_cam0_cam1 : prior;
      rotation_error_sum += wbs::RotationErrorDeg(T, truth);
      refined += motion.ok;
      const wbs::Rectification rectification = wbs::Rectify(camera, {}, T, wbs::RectifyOptions());
      if (!rectification.ok) {
        std::cerr << name << " seed " << seed << ": not rectified: " << rectification.refusal << "\n";
        continue;
      }
      const cv::Mat left = wbs::RemapView(rectification, 0, rectification.swapped ? f1.mono : f0.mono);
      const cv::Mat right = wbs::RemapView(rectification, 1, rectification.swapped ? f0.mono : f1.mono);
      const cv::Mat& left_depth = rectification.swapped ? f1.depth : f0.depth;
      const double fB = rectification.K_rectified(0, 0) * rectification.baseline_m;
      baseline = rectification.baseline_m;
      wbs::DenseMatchOptions options;
      options.min_disparity = std::max(0, static_cast<int>(fB / 5000.0));
      options.num_disparities = std::min(camera.width / 2, static_cast<int>(std::ceil(fB / 3.0))) -
                                options.min_disparity + 1;
      const wbs::DisparityResult disparity = wbs::ComputeDisparity(left, right, options);
      // Truth at each rectified left pixel: the original pixel's depth, moved into the
      // rectified frame with the TRUE rotation (the estimate's own errors count against it).
      const Eigen::Matrix3d K_inverse = K.inverse();
      const Eigen::Matrix3d rect_from_camera = rectification.rectified_from_camera[0];
      for (int v = 0; v < left.rows; v += 2) {
        for (int u = 0; u < left.cols; u += 2) {
          const float d = disparity.disparity.at<float>(v, u);
          if (!std::isfinite(d) || d < 0.5f) continue;
          const float ox = rectification.map_x[0].at<float>(v, u), oy = rectification.map_y[0].at<float>(v, u);
          const int px = static_cast<int>(std::lround(ox)), py = static_cast<int>(std::lround(oy));
          if (px < 0 || py < 0 || px >= camera.width || py >= camera.height) continue;
          const float depth = left_depth.at<float>(py, px);
          if (!std::isfinite(depth)) continue;
          const Eigen::Vector3d point = rect_from_camera * (depth * K_inverse * Eigen::Vector3d(ox, oy, 1.0));
          const double z_true = point.z(), z = fB / d;
          const double sigma_d = disparity.sigma.at<float>(v, u);
          const double d_true = fB / z_true;
          // Compare disparities where the surface is smooth (not at depth edges).
          if (std::abs(d - d_true) < 3.0) {
            disparity_squares += (d - d_true) * (d - d_true);
            normalised_squares += std::pow((d - d_true) / sigma_d, 2);
            ++disparity_count;
            const double fraction = d - std::floor(d);
            ++fractions[std::min(9, static_cast<int>(fraction * 10))];
          } else {
            continue;  // gross errors are counted by the density figures, not here
          }
          for (Bin& bin : bins) {
            if (z_true >= bin.low && z_true < bin.high) {
              bin.squares += (z - z_true) * (z - z_true);
              bin.sum += z - z_true;
              bin.predicted += std::pow(z_true * z_true * sigma_d / fB, 2);
              ++bin.count;
            }
          }
        }
      }
    }
    std::printf("\n== %s, frames %d-%d (baseline %.1f m), %d pairs, %d refined; rectified with the "
                "%s motion, mean rotation error %.4f deg\n",
                name.c_str(), first, second, baseline, pairs, refined, which.c_str(),
                rotation_error_sum / pairs);
    std::printf("  disparity RMS against the truth (|error| < 3 px): %.3f px over %d pixels; "
                "RMS of error / sigma_d: %.2f\n",
                std::sqrt(disparity_squares / std::max(1, disparity_count)), disparity_count,
                std::sqrt(normalised_squares / std::max(1, disparity_count)));
    std::printf("  fractional parts (tenths):");
    for (int f : fractions) std::printf(" %.3f", static_cast<double>(f) / std::max(1, disparity_count));
    std::printf("\n  %-14s %8s %12s %12s %14s\n", "range m", "points", "RMS err m", "bias m",
                "predicted sZ m");
    for (const Bin& bin : bins) {
      if (bin.count < 50) continue;
      std::printf("  %5.0f-%-8.0f %8d %12.3f %12.3f %14.3f\n", bin.low, bin.high, bin.count,
                  std::sqrt(bin.squares / bin.count), bin.sum / bin.count,
                  std::sqrt(bin.predicted / bin.count));
    }
  }
  return 0;
}
