// range_benchmark [--pairs 20] [--config-dir config] [--scenarios desert_ridge_5m,...]
//                 [--modes refined,opencv,truth] [--heading-sign 1] [--json OUT.json]
//                 [--motion-only] [--<section>.<key> VALUE ...]   (any key of
//                 config/wide_baseline_stereo.yaml)
// The whole wide-baseline chain on simulated pairs against the simulator's exact depth:
// odometry prior (3 % scale, 1 deg heading drift over the pair) -> motion -> rectification ->
// dense disparity -> triangulation, each pair rendered once and run through every mode:
//   refined        the product (sparse, then dense motion refinement)
//   sparse         the sparse refinement alone (dense_refinement.enabled false)
//   refined_truth  the product's refinement started at the true motion (convergence test)
//   opencv         SIFT (4000, ratio 0.8) + findEssentialMat (RANSAC, 1 px) + recoverPose
//   truth, prior   the true or the odometry motion, not refined (the matcher alone / no refinement)
// For each distance band it reports the median |dZ|/Z, the signed bias (median dZ/Z) and the
// RMS, twice: (a) with the baseline length from odometry, (b) with the true length, which leaves
// the image-based error alone. The rotation error is split on the rectified frame's axes (y is
// the yaw that shifts every disparity). Also the stage times, and the disparity's sub-pixel
// quality against the true disparity (RMS, error / sigma_d, fractional parts).
#include "wide_baseline_stereo/simulation/terrain_simulator.h"
#include "wide_baseline_stereo/statistics.h"
#include "wide_baseline_stereo/stereo/pair_pipeline.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

namespace wbs = wide_baseline_stereo;
using wbs::Median;

namespace {

struct Scenario {
  std::string name, file;
  int first, second;
};

const std::vector<Scenario>& Scenarios() {
  static const std::vector<Scenario> all = {{"desert_ridge_5m", "desert_ridge", 0, 2},
                                            {"desert_ridge_2.5m", "desert_ridge", 0, 1},
                                            {"crater", "crater", 0, 5},
                                            {"mars_yard_1m", "mars_yard", 0, 5}};
  return all;
}

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Per band, over all pairs of one scenario and mode.
struct BandErrors {
  std::vector<double> odometry, true_length;  // signed dZ / Z of every compared point
  double squares_odometry_m = 0, squares_true_m = 0;
};

struct ModeStats {
  int pairs = 0, ok = 0;
  std::vector<double> rotation_deg, axis_x, axis_y, axis_z, direction_deg, baseline_scale_error;
  std::map<std::string, std::vector<double>> seconds;
  std::vector<BandErrors> bands = std::vector<BandErrors>(wbs::DepthBandEdges().size() - 1);
  double disparity_squares = 0, normalised_squares = 0;
  long disparity_count = 0;
  std::vector<long> fractions = std::vector<long>(10, 0);
};

void AddBands(const std::vector<wbs::TriangulatedPoint>& points,
              const Eigen::Isometry3d& T_cam0_points, const wbs::PinholeCamera& camera,
              const cv::Mat& depth0, double scale_to_truth, ModeStats* stats) {
  // The comparison is per point; collect the signed relative errors per band, both ways.
  const std::vector<double>& edges = wbs::DepthBandEdges();
  for (int way = 0; way < 2; ++way) {
    const double scale = way == 0 ? 1.0 : scale_to_truth;
    for (const wbs::TriangulatedPoint& point : points) {
      const Eigen::Vector3d p =
          scale * (T_cam0_points * Eigen::Vector3d(point.x, point.y, point.z));
      if (!(p.z() > 0)) continue;
      const double truth = wbs::SampleTruthDepth(depth0, camera.fx * p.x() / p.z() + camera.cx,
                                                 camera.fy * p.y() / p.z() + camera.cy);
      if (!std::isfinite(truth)) continue;
      const auto upper = std::upper_bound(edges.begin(), edges.end(), truth);
      if (upper == edges.begin() || upper == edges.end()) continue;
      BandErrors& band = stats->bands[static_cast<size_t>(upper - edges.begin()) - 1];
      const double error = p.z() - truth;
      (way == 0 ? band.odometry : band.true_length).push_back(error / truth);
      (way == 0 ? band.squares_odometry_m : band.squares_true_m) += error * error;
    }
  }
}

// Disparity against the true disparity at each rectified left pixel (smooth surfaces only).
void AddDisparityQuality(const wbs::Rectification& rectification,
                         const wbs::DisparityResult& disparity, const wbs::PinholeCamera& camera,
                         const cv::Mat& left_depth, ModeStats* stats) {
  const Eigen::Matrix3d K_inverse = camera.K().inverse();
  const double fB = rectification.K_rectified(0, 0) * rectification.baseline_m;
  for (int v = 0; v < disparity.disparity.rows; v += 2) {
    for (int u = 0; u < disparity.disparity.cols; u += 2) {
      const float d = disparity.disparity.at<float>(v, u);
      if (!std::isfinite(d) || d < 0.5f) continue;
      const float ox = rectification.map_x[0].at<float>(v, u),
                  oy = rectification.map_y[0].at<float>(v, u);
      const double depth = wbs::SampleTruthDepth(left_depth, ox, oy);
      if (!std::isfinite(depth)) continue;
      const Eigen::Vector3d point = rectification.rectified_from_camera[0] *
                                    (depth * K_inverse * Eigen::Vector3d(ox, oy, 1.0));
      const double d_true = fB / point.z();
      if (std::abs(d - d_true) >= 3.0) continue;  // gross errors belong to the density figures
      const double sigma_d = disparity.sigma.at<float>(v, u);
      stats->disparity_squares += (d - d_true) * (d - d_true);
      if (std::isfinite(sigma_d) && sigma_d > 0)
        stats->normalised_squares += std::pow((d - d_true) / sigma_d, 2);
      ++stats->disparity_count;
      ++stats->fractions[std::min(9, static_cast<int>((d - std::floor(d)) * 10))];
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  const wbs::CommandLine line = wbs::ParseCommandLine(argc, argv, {"motion_only"});
  auto option = [&line](const std::string& key, const std::string& fallback) {
    return line.options.count(key) ? line.options.at(key) : fallback;
  };
  if (!line.error.empty()) {
    std::cerr << line.error << "\n";
    return 2;
  }
  int pairs = 20;
  double heading_sign = 1.0;
  for (const auto& [key, target] :
       {std::make_pair(std::string("pairs"), wbs::OptionField{"pairs", &pairs}),
        std::make_pair(std::string("heading_sign"),
                       wbs::OptionField{"heading_sign", &heading_sign})}) {
    const std::string problem =
        line.options.count(key) ? wbs::SetOptionField({target}, key, line.options.at(key)) : "";
    if (!problem.empty()) {
      std::cerr << "--" << problem << "\n";
      return 2;
    }
  }
  if (pairs < 1) {
    std::cerr << "--pairs must be >= 1\n";
    return 2;
  }
  const std::string config = option("config_dir", "config");
  // Motion only: no rectification, disparity or range (the rotation axes are then camera 0's).
  const bool motion_only = option("motion_only", "false") == "true";
  std::vector<std::string> modes, wanted_scenarios;
  for (auto [text, list] :
       {std::make_pair(option("modes", "refined,opencv,truth"), &modes),
        std::make_pair(option("scenarios", "desert_ridge_5m,desert_ridge_2.5m,crater,mars_yard_1m"),
                       &wanted_scenarios)}) {
    std::stringstream stream(text);
    std::string item;
    while (std::getline(stream, item, ',')) list->push_back(item);
  }
  for (const std::string& mode : modes) {
    if (mode != "refined" && mode != "sparse" && mode != "refined_truth" && mode != "opencv" &&
        mode != "truth" && mode != "prior") {
      std::cerr << "--modes: '" << mode
                << "' is not one of refined, sparse, refined_truth, opencv, truth, prior\n";
      return 2;
    }
  }
  for (const std::string& wanted : wanted_scenarios) {
    if (std::none_of(Scenarios().begin(), Scenarios().end(),
                     [&](const Scenario& known) { return known.name == wanted; })) {
      std::cerr << "--scenarios: '" << wanted
                << "' is not one of desert_ridge_5m, desert_ridge_2.5m, crater, mars_yard_1m\n";
      return 2;
    }
  }
  wbs::PairPipelineOptions pipeline;
  const std::string loaded =
      wbs::LoadYamlSections(config + "/wide_baseline_stereo.yaml", pipeline.Sections());
  // Any pipeline key overrides the YAML, e.g. --dense_refinement.enabled false.
  const std::string applied =
      loaded.empty() ? wbs::ApplyCommandLine(line,
                                             {"pairs", "config_dir", "heading_sign", "modes",
                                              "scenarios", "json", "motion_only"},
                                             pipeline.Fields())
                     : loaded;
  if (!applied.empty()) {
    std::cerr << applied << "\n";
    return 2;
  }
  std::ostringstream json;
  json << "{\"pairs_per_scenario\": " << pairs << ", \"heading_sign\": " << heading_sign
       << ", \"scenarios\": {";
  bool first_scenario = true;
  for (const Scenario& scenario_entry : Scenarios()) {
    if (std::find(wanted_scenarios.begin(), wanted_scenarios.end(), scenario_entry.name) ==
        wanted_scenarios.end()) {
      continue;
    }
    std::map<std::string, ModeStats> by_mode;
    double baseline = 0;
    for (int seed = 1; seed <= pairs; ++seed) {
      wbs::ScenarioOptions scenario;
      const std::string error =
          scenario.LoadYaml(config + "/scenarios/" + scenario_entry.file + ".yaml");
      if (!error.empty()) {
        std::cerr << error << "\n";
        return 2;
      }
      scenario.terrain.seed = seed;
      const int first = scenario_entry.first, second = scenario_entry.second;
      if (scenario.path.frames <= second) scenario.path.frames = second + 1;
      const wbs::TerrainWorld world(scenario.terrain, wbs::PathPolyline(scenario.path, 0.5));
      const auto frames = wbs::FramePoses(scenario.path, world);
      const auto dense_poses = wbs::DensePoses(scenario.path, world, scenario.odometry.rate_hz);
      wbs::OdometryOptions odometry = scenario.odometry;
      odometry.drift_percent = 3.0;
      odometry.heading_drift_deg_per_m =
          heading_sign * 1.0 / (frames[second].distance_m - frames[first].distance_m);
      const auto odom = wbs::SimulateOdometry(dense_poses, odometry, 2000 + seed);
      auto index_of = [&](double time) {
        for (size_t i = 0; i < dense_poses.size(); ++i) {
          if (std::abs(dense_poses[i].time_s - time) < 1e-9) return i;
        }
        return size_t(0);
      };
      const Eigen::Isometry3d base_from_camera = wbs::BaseFromCamera(scenario.camera);
      const Eigen::Isometry3d w0 = frames[first].world_from_base() * base_from_camera;
      const Eigen::Isometry3d w1 = frames[second].world_from_base() * base_from_camera;
      const Eigen::Isometry3d prior =
          (odom[index_of(frames[first].time_s)].world_from_base() * base_from_camera).inverse() *
          (odom[index_of(frames[second].time_s)].world_from_base() * base_from_camera);
      const Eigen::Isometry3d truth = w0.inverse() * w1;
      const auto f0 = wbs::RenderFrame(world, scenario.camera, w0, seed * 10 + 1);
      const auto f1 = wbs::RenderFrame(world, scenario.camera, w1, seed * 10 + 2);
      const Eigen::Matrix3d K = scenario.camera.K();
      const wbs::PinholeCamera camera{
          K(0, 0), K(1, 1), K(0, 2), K(1, 2), scenario.camera.width, scenario.camera.height};
      baseline = truth.translation().norm();
      for (const std::string& mode : modes) {
        ModeStats& stats = by_mode[mode];
        ++stats.pairs;
        Eigen::Isometry3d T = prior;
        auto start = std::chrono::steady_clock::now();
        if (mode == "refined" || mode == "sparse" || mode == "refined_truth") {
          wbs::MotionOptions motion = pipeline.motion;
          if (mode == "sparse") motion.dense_refinement.enabled = false;
          Eigen::Isometry3d from = prior;
          if (mode == "refined_truth") {
            from.linear() = truth.linear();
            from.translation() = truth.translation().normalized() * prior.translation().norm();
          }
          const wbs::MotionResult result =
              wbs::RefineMotion(f0.mono, f1.mono, camera, from, motion);
          const wbs::MotionDiagnostics& d = result.diagnostics;
          stats.seconds["motion"].push_back(SecondsSince(start));
          stats.seconds["sparse_features"].push_back(d.seconds_high_pass + d.seconds_features);
          stats.seconds["sparse_matching"].push_back(d.seconds_matching);
          stats.seconds["sparse_ransac_bundle"].push_back(d.seconds_ransac + d.seconds_bundle);
          stats.seconds["dense_features"].push_back(d.seconds_dense_features);
          stats.seconds["dense_seed"].push_back(d.seconds_dense_seed);
          stats.seconds["dense_matching"].push_back(d.seconds_dense_matching);
          stats.seconds["dense_bundle"].push_back(d.seconds_dense_bundle);
          stats.seconds["dense_iterations"].push_back(d.dense_iterations);
          stats.seconds["dense_correspondences"].push_back(d.dense_correspondences);
          stats.seconds["dense_bundle_inliers"].push_back(d.dense_iterations ? d.bundle_inliers
                                                                             : 0);
          if (std::getenv("WBS_VERBOSE")) {
            const wbs::MatchingStats& m = d.dense_matching;
            std::fprintf(
                stderr,
                "%s seed %d %s: dense pixels %d searched %d matched %d unambiguous %d precise %d "
                "coherent %d, bundle inliers %d, rms %.3f px, rotation error %.4f deg "
                "%s\n",
                scenario_entry.name.c_str(), seed, mode.c_str(), m.features, m.searched, m.matched,
                m.after_ambiguity, m.after_position_std, m.after_neighbours, d.bundle_inliers,
                d.rms_residual_px, wbs::RotationErrorDeg(result.T_cam0_cam1, truth),
                d.dense_failure.c_str());
          }
          if (!result.ok) {
            std::cerr << scenario_entry.name << " seed " << seed << " " << mode << ": " << d.failure
                      << "\n";
            continue;
          }
          if (!d.dense_failure.empty()) {
            std::cerr << scenario_entry.name << " seed " << seed << " " << mode
                      << ": dense: " << d.dense_failure << "\n";
          }
          T = result.T_cam0_cam1;
        } else if (mode == "opencv") {
          if (!wbs::OpenCvTwoViewMotion(f0.mono, f1.mono, camera, &T)) {
            std::cerr << scenario_entry.name << " seed " << seed << " opencv: no motion\n";
            continue;
          }
          T.translation() *= prior.translation().norm();  // the length from odometry
          stats.seconds["motion"].push_back(SecondsSince(start));
        } else if (mode == "truth") {
          T.linear() = truth.linear();
          T.translation() = truth.translation().normalized() * prior.translation().norm();
        }
        // The motion's errors, the rotation split on the axes of `frame_from_cam0`.
        auto record_motion = [&](const Eigen::Matrix3d& frame_from_cam0) {
          ++stats.ok;
          const Eigen::Vector3d axes = wbs::RotationErrorAxesDeg(T, truth, frame_from_cam0);
          stats.rotation_deg.push_back(wbs::RotationErrorDeg(T, truth));
          stats.axis_x.push_back(std::abs(axes.x()));
          stats.axis_y.push_back(axes.y());
          stats.axis_z.push_back(std::abs(axes.z()));
          stats.direction_deg.push_back(wbs::DirectionErrorDeg(T, truth));
          stats.baseline_scale_error.push_back(T.translation().norm() / truth.translation().norm() -
                                               1);
        };
        if (motion_only) {
          record_motion(Eigen::Matrix3d::Identity());
          continue;
        }
        start = std::chrono::steady_clock::now();
        const wbs::Rectification rectification = wbs::Rectify(camera, {}, T, pipeline.rectify);
        if (!rectification.ok) {
          std::cerr << scenario_entry.name << " seed " << seed << " " << mode << ": "
                    << rectification.refusal << "\n";
          continue;
        }
        const bool swapped = rectification.swapped;
        const cv::Mat left = wbs::RemapView(rectification, 0, swapped ? f1.mono : f0.mono);
        const cv::Mat right = wbs::RemapView(rectification, 1, swapped ? f0.mono : f1.mono);
        stats.seconds["rectify"].push_back(SecondsSince(start));
        // The disparity range as ProcessPair sets it.
        const double fB = rectification.K_rectified(0, 0) * rectification.baseline_m;
        wbs::DenseMatchOptions dense = pipeline.dense;
        dense.min_disparity = std::max(0, static_cast<int>(std::floor(fB / pipeline.max_depth_m)));
        const int widest = static_cast<int>(camera.width * pipeline.max_disparity_fraction);
        dense.num_disparities =
            std::min(widest, static_cast<int>(std::ceil(fB / pipeline.min_depth_m))) -
            dense.min_disparity + 1;
        start = std::chrono::steady_clock::now();
        const wbs::DisparityResult disparity = wbs::ComputeDisparity(left, right, dense);
        stats.seconds["disparity"].push_back(SecondsSince(start));
        if (!disparity.error.empty()) continue;
        const Eigen::Matrix3d& Kr = rectification.K_rectified;
        start = std::chrono::steady_clock::now();
        const std::vector<wbs::TriangulatedPoint> points =
            wbs::Triangulate(disparity.disparity, disparity.sigma, left, Kr(0, 0), Kr(0, 2),
                             Kr(1, 2), rectification.baseline_m, pipeline.triangulation);
        stats.seconds["triangulate"].push_back(SecondsSince(start));
        // Camera 0's depth and frame, whichever view became left.
        AddBands(points, rectification.T_cam0_left_rectified, camera, f0.depth,
                 truth.translation().norm() / T.translation().norm(), &stats);
        AddDisparityQuality(rectification, disparity, camera, swapped ? f1.depth : f0.depth,
                            &stats);
        // Error axes on the rectified frame of camera 0: x along the baseline, y the yaw.
        record_motion(rectification.T_cam0_left_rectified.rotation().transpose());
      }
    }
    std::printf(
        "\n== %s (frames %d-%d, baseline %.2f m), %d pairs; odometry 3 %% scale, %+.0f deg heading "
        "over the pair\n",
        scenario_entry.name.c_str(), scenario_entry.first, scenario_entry.second, baseline, pairs,
        heading_sign);
    json << (first_scenario ? "" : ",") << "\n \"" << scenario_entry.name
         << "\": {\"baseline_m\": " << wbs::JsonNumber(baseline) << ", \"modes\": {";
    first_scenario = false;
    bool first_mode = true;
    for (const std::string& mode : modes) {
      ModeStats& s = by_mode[mode];
      std::vector<double> abs_yaw;
      for (double y : s.axis_y) abs_yaw.push_back(std::abs(y));
      std::printf(
          "  -- %s: %d/%d pairs; rotation error median %.4f deg (axes x %.4f, y(yaw) %.4f [signed "
          "median %+.4f], "
          "z %.4f), direction %.3f deg, baseline-length error median %+.2f %%\n",
          mode.c_str(), s.ok, s.pairs, Median(s.rotation_deg), Median(s.axis_x), Median(abs_yaw),
          Median(s.axis_y), Median(s.axis_z), Median(s.direction_deg),
          100 * Median(s.baseline_scale_error));
      std::printf("     %-12s %9s | %28s | %28s\n", "band m", "points",
                  "odometry length: med|e| bias RMS m", "true length: med|e| bias RMS m");
      json << (first_mode ? "" : ",") << "\n  \"" << mode << "\": {\"ok\": " << s.ok
           << ", \"pairs\": " << s.pairs
           << ", \"rotation_error_deg\": " << wbs::JsonNumber(Median(s.rotation_deg))
           << ", \"rotation_error_axes_deg\": [" << wbs::JsonNumber(Median(s.axis_x)) << ", "
           << wbs::JsonNumber(Median(abs_yaw)) << ", " << wbs::JsonNumber(Median(s.axis_z)) << "]"
           << ", \"yaw_signed_median_deg\": " << wbs::JsonNumber(Median(s.axis_y))
           << ", \"direction_error_deg\": " << wbs::JsonNumber(Median(s.direction_deg))
           << ", \"bands\": [";
      first_mode = false;
      const std::vector<double>& edges = wbs::DepthBandEdges();
      bool first_band = true;
      for (size_t b = 0; b < s.bands.size(); ++b) {
        const BandErrors& band = s.bands[b];
        if (band.odometry.size() < 200) continue;
        auto abs_median = [](const std::vector<double>& values) {
          std::vector<double> magnitudes;
          for (double v : values) magnitudes.push_back(std::abs(v));
          return Median(magnitudes);
        };
        const double rms_odometry = std::sqrt(band.squares_odometry_m / band.odometry.size());
        const double rms_true =
            std::sqrt(band.squares_true_m / std::max<size_t>(1, band.true_length.size()));
        std::printf(
            "     %5.0f-%-6.0f %9zu | %8.2f %% %+8.2f %% %9.2f | %8.2f %% %+8.2f %% %9.2f\n",
            edges[b], edges[b + 1], band.odometry.size(), 100 * abs_median(band.odometry),
            100 * Median(band.odometry), rms_odometry, 100 * abs_median(band.true_length),
            100 * Median(band.true_length), rms_true);
        json << (first_band ? "" : ", ") << "{\"min_m\": " << edges[b]
             << ", \"max_m\": " << edges[b + 1] << ", \"points\": " << band.odometry.size()
             << ", \"odometry_length\": {\"median_abs_relative\": "
             << wbs::JsonNumber(abs_median(band.odometry))
             << ", \"bias_relative\": " << wbs::JsonNumber(Median(band.odometry))
             << ", \"rms_m\": " << wbs::JsonNumber(rms_odometry)
             << "}, \"true_length\": {\"median_abs_relative\": "
             << wbs::JsonNumber(abs_median(band.true_length))
             << ", \"bias_relative\": " << wbs::JsonNumber(Median(band.true_length))
             << ", \"rms_m\": " << wbs::JsonNumber(rms_true) << "}}";
        first_band = false;
      }
      json << "], \"seconds_median\": {";
      std::printf("     seconds (median):");
      bool first_stage = true;
      for (const auto& [stage, values] : s.seconds) {
        std::printf(" %s %.3g", stage.c_str(), Median(values));
        json << (first_stage ? "" : ", ") << wbs::JsonString(stage) << ": "
             << wbs::JsonNumber(Median(values));
        first_stage = false;
      }
      json << "}}";
      const long n = std::max(1L, s.disparity_count);
      std::printf(
          "\n     disparity vs truth (|e| < 3 px): RMS %.3f px over %ld px, RMS(e / sigma_d) %.2f; "
          "fractional parts:",
          std::sqrt(s.disparity_squares / n), s.disparity_count,
          std::sqrt(s.normalised_squares / n));
      for (long f : s.fractions) std::printf(" %.3f", static_cast<double>(f) / n);
      std::printf("\n");
    }
    json << "}}";
    std::fflush(stdout);
  }
  json << "\n}}\n";
  if (line.options.count("json")) {
    std::ofstream(line.options.at("json")) << json.str();
  }
  return 0;
}
