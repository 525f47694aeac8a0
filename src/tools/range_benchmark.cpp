// range_benchmark [--pairs 20] [--config-dir config] [--scenarios desert_ridge_5m,...]
//                 [--modes refined,opencv,truth] [--heading-sign 1] [--json OUT.json]
//                 [--scale-std-percent S] [--sigma-model full|matching]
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
// the image-based error alone; and how well sigma_Z covers each (the fractions within 1, 2 and
// 3 sigma, beyond 5 sigma, the RMS of dZ / sigma), with how sigma_Z splits among its matching,
// motion and baseline terms. The rotation error is split on the rectified frame's axes (y is
// the yaw that shifts every disparity). Also the stage times, and the disparity's sub-pixel
// quality against the true disparity (RMS, error / sigma_d, fractional parts).
#include "wide_baseline_stereo/simulation/terrain_simulator.h"
#include "wide_baseline_stereo/statistics.h"
#include "wide_baseline_stereo/stereo/pair_pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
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

// Per band, over all pairs of one scenario and mode: the three sigma terms as fractions of Z.
struct BandTerms {
  std::vector<double> matching, motion, baseline;
};

struct ModeStats {
  int pairs = 0, ok = 0;
  std::vector<double> rotation_deg, axis_x, axis_y, axis_z, direction_deg, baseline_scale_error;
  // The motion's error / its stated sigma on RectifiedMotionError's five terms, per pair.
  std::vector<double> motion_z[5];
  std::map<std::string, std::vector<double>> seconds;
  // Every compared point of every pair: (a) with the odometry's length and the full sigma,
  // (b) with the true length and the image-based sigma (sigma_B = 0).
  std::vector<wbs::DepthError> odometry, true_length;
  std::vector<BandTerms> terms = std::vector<BandTerms>(wbs::DepthBandEdges().size() - 1);
  double disparity_squares = 0, normalised_squares = 0, normalised_inside_squares = 0;
  long disparity_count = 0, normalised_inside = 0,
       normalised_beyond = 0;  // |e / sigma_d| <= 5, > 5
  std::vector<long> fractions = std::vector<long>(10, 0);
};

// How sigma_Z splits, by estimated depth band (every 4th point).
void AddTerms(const std::vector<wbs::TriangulatedPoint>& points,
              const wbs::Rectification& rectification, const wbs::PairUncertainty& uncertainty,
              ModeStats* stats) {
  const std::vector<double>& edges = wbs::DepthBandEdges();
  const Eigen::Matrix3d& K = rectification.K_rectified;
  const double fB = K(0, 0) * rectification.baseline_m;
  wbs::PairUncertainty motion_only = uncertainty;
  motion_only.baseline_std_m = 0;
  for (size_t i = 0; i < points.size(); i += 4) {
    const wbs::TriangulatedPoint& point = points[i];
    const auto upper = std::upper_bound(edges.begin(), edges.end(), static_cast<double>(point.z));
    if (upper == edges.begin() || upper == edges.end()) continue;
    BandTerms& band = stats->terms[static_cast<size_t>(upper - edges.begin()) - 1];
    const double d = fB / point.z;
    const double x = K(0, 0) * point.x / point.z + K(0, 2),
                 y = K(1, 1) * point.y / point.z + K(1, 2);
    const double motion =
        wbs::DepthStandardDeviation(K, rectification.baseline_m, x, y, d, 0.0, motion_only).total;
    band.matching.push_back(point.range_sigma_matching / point.z);
    band.motion.push_back(motion / point.z);
    band.baseline.push_back(uncertainty.baseline_std_m / rectification.baseline_m);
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
      if (std::isfinite(sigma_d) && sigma_d > 0) {
        const double z = (d - d_true) / sigma_d;
        stats->normalised_squares += z * z;
        if (std::abs(z) <= 5) {
          stats->normalised_inside_squares += z * z;
          ++stats->normalised_inside;
        } else {
          ++stats->normalised_beyond;
        }
      }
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
  // The odometry's scale error: a fixed +3 %, or (> 0) drawn per pair from N(0, this %), which
  // is what a stated sigma_B (triangulation.baseline_std_fraction) promises.
  double scale_std_percent = 0.0;
  // full: sigma_Z from sigma_d, the motion and sigma_B; matching: from sigma_d alone (the model
  // before issue 13, for the before / after table).
  const std::string sigma_model = option("sigma_model", "full");
  if (sigma_model != "full" && sigma_model != "matching") {
    std::cerr << "--sigma-model: '" << sigma_model << "' is not one of full, matching\n";
    return 2;
  }
  for (const auto& [key, target] :
       {std::make_pair(std::string("pairs"), wbs::OptionField{"pairs", &pairs}),
        std::make_pair(std::string("heading_sign"),
                       wbs::OptionField{"heading_sign", &heading_sign}),
        std::make_pair(std::string("scale_std_percent"),
                       wbs::OptionField{"scale_std_percent", &scale_std_percent})}) {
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
      loaded.empty()
          ? wbs::ApplyCommandLine(line,
                                  {"pairs", "config_dir", "heading_sign", "modes", "scenarios",
                                   "json", "motion_only", "scale_std_percent", "sigma_model"},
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
      if (scale_std_percent > 0) {
        std::mt19937_64 random(4000 + seed);
        odometry.drift_percent =
            scale_std_percent * std::normal_distribution<double>(0.0, 1.0)(random);
      }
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
        Eigen::Matrix<double, 5, 5> motion_covariance = Eigen::Matrix<double, 5, 5>::Zero();
        std::vector<wbs::Match> matches;  // the bundle's inliers, which narrow the searched range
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
          motion_covariance = result.covariance;
          matches = result.matches;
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
        // The disparity range as ProcessPair sets it (the sparse matches only where refined).
        const wbs::DisparityRange range =
            wbs::SearchedDisparities(rectification, camera.width, matches, pipeline);
        if (!range.problem.empty()) continue;
        wbs::DenseMatchOptions dense = pipeline.dense;
        dense.min_disparity = range.min;
        dense.num_disparities = std::min(2048, range.max - range.min + 1);
        start = std::chrono::steady_clock::now();
        const wbs::DisparityResult disparity = wbs::ComputeDisparity(left, right, dense);
        stats.seconds["disparity"].push_back(SecondsSince(start));
        if (!disparity.error.empty()) continue;
        // The share of the (x, d) cells ml_sgm aggregated (dense.sgm_guide_level narrows it).
        stats.seconds["disparity_searched_fraction"].push_back(disparity.searched_fraction);
        start = std::chrono::steady_clock::now();
        // The stated uncertainty: the motion's covariance (none for opencv, truth and prior:
        // their sigma is the matcher's alone) and the odometry's sigma_B.
        wbs::PairUncertainty uncertainty = wbs::PairUncertaintyOf(
            rectification, T, motion_covariance, NAN, pipeline.triangulation.baseline_std_fraction);
        if (sigma_model == "matching") {
          uncertainty.baseline_std_m = 0;
          uncertainty.motion_covariance.setZero();
        }
        // The motion's actual error on the same five terms, against its stated sigma.
        const Eigen::Matrix<double, 5, 1> motion_error =
            wbs::RectifiedMotionError(rectification, truth);
        for (int k = 0; k < 5; ++k) {
          const double variance = uncertainty.motion_covariance(k, k);
          if (variance > 0) stats.motion_z[k].push_back(motion_error(k) / std::sqrt(variance));
        }
        const std::vector<wbs::TriangulatedPoint> points =
            wbs::Triangulate(disparity.disparity, disparity.sigma, left, rectification.K_rectified,
                             rectification.baseline_m, pipeline.triangulation, uncertainty);
        stats.seconds["triangulate"].push_back(SecondsSince(start));
        wbs::PairUncertainty image_only = uncertainty;
        image_only.baseline_std_m = 0;
        const std::vector<wbs::TriangulatedPoint> image_points =
            wbs::Triangulate(disparity.disparity, disparity.sigma, left, rectification.K_rectified,
                             rectification.baseline_m, pipeline.triangulation, image_only);
        // Camera 0's depth and frame, whichever view became left.
        const std::vector<wbs::DepthError> errors =
            wbs::TruthDepthErrors(points, rectification.T_cam0_left_rectified, camera, f0.depth);
        stats.odometry.insert(stats.odometry.end(), errors.begin(), errors.end());
        const std::vector<wbs::DepthError> true_errors =
            wbs::TruthDepthErrors(image_points, rectification.T_cam0_left_rectified, camera,
                                  f0.depth, truth.translation().norm() / T.translation().norm());
        stats.true_length.insert(stats.true_length.end(), true_errors.begin(), true_errors.end());
        AddTerms(points, rectification, uncertainty, &stats);
        AddDisparityQuality(rectification, disparity, camera, swapped ? f1.depth : f0.depth,
                            &stats);
        // Error axes on the rectified frame of camera 0: x along the baseline, y the yaw.
        record_motion(rectification.T_cam0_left_rectified.rotation().transpose());
      }
    }
    std::printf(
        "\n== %s (frames %d-%d, baseline %.2f m), %d pairs; odometry scale %s, %+.0f deg heading "
        "over the pair; stated sigma_B %.1f %%\n",
        scenario_entry.name.c_str(), scenario_entry.first, scenario_entry.second, baseline, pairs,
        scale_std_percent > 0 ? ("N(0, " + std::to_string(scale_std_percent) + " %)").c_str()
                              : "+3 %",
        heading_sign, 100 * pipeline.triangulation.baseline_std_fraction);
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
      auto rms = [](const std::vector<double>& values) {
        double squares = 0;
        for (double v : values) squares += v * v;
        return values.empty() ? NAN : std::sqrt(squares / values.size());
      };
      std::printf(
          "     motion error / its sigma, RMS over pairs: rotation x %.2f y(yaw) %.2f z %.2f, "
          "centre y %.2f z %.2f\n",
          rms(s.motion_z[0]), rms(s.motion_z[1]), rms(s.motion_z[2]), rms(s.motion_z[3]),
          rms(s.motion_z[4]));
      std::printf("     %-11s %8s | %-52s | %-52s | %s\n", "band m", "points",
                  "odometry length, full sigma: med|e| bias RMS m", "true length, image sigma",
                  "sigma_Z / Z median: matching motion baseline");
      std::printf(
          "     %-11s %8s | %7s %7s %8s %5s %5s %5s %5s %5s | %7s %7s %8s %5s %5s %5s %5s %5s |\n",
          "", "", "med|e|", "bias", "RMS m", "1s", "2s", "3s", ">5s", "zRMS", "med|e|", "bias",
          "RMS m", "1s", "2s", "3s", ">5s", "zRMS");
      json << (first_mode ? "" : ",") << "\n  \"" << mode << "\": {\"ok\": " << s.ok
           << ", \"pairs\": " << s.pairs
           << ", \"rotation_error_deg\": " << wbs::JsonNumber(Median(s.rotation_deg))
           << ", \"rotation_error_axes_deg\": [" << wbs::JsonNumber(Median(s.axis_x)) << ", "
           << wbs::JsonNumber(Median(abs_yaw)) << ", " << wbs::JsonNumber(Median(s.axis_z)) << "]"
           << ", \"yaw_signed_median_deg\": " << wbs::JsonNumber(Median(s.axis_y))
           << ", \"direction_error_deg\": " << wbs::JsonNumber(Median(s.direction_deg))
           << ", \"motion_z_rms\": [";
      for (int k = 0; k < 5; ++k) json << (k ? ", " : "") << wbs::JsonNumber(rms(s.motion_z[k]));
      json << "], \"bands\": [";
      first_mode = false;
      const wbs::DepthComparison odometry = wbs::SummariseDepthErrors(s.odometry);
      const wbs::DepthComparison image = wbs::SummariseDepthErrors(s.true_length);
      bool first_band = true;
      auto band_json = [](const wbs::DepthComparison::Band& band) {
        std::ostringstream out;
        out << "{\"median_abs_relative\": " << wbs::JsonNumber(band.median_abs_relative)
            << ", \"bias_relative\": " << wbs::JsonNumber(band.median_relative)
            << ", \"rms_m\": " << wbs::JsonNumber(band.rms_m)
            << ", \"within_1_sigma\": " << wbs::JsonNumber(band.within_1_sigma)
            << ", \"within_2_sigma\": " << wbs::JsonNumber(band.within_2_sigma)
            << ", \"within_3_sigma\": " << wbs::JsonNumber(band.within_3_sigma)
            << ", \"beyond_5_sigma\": " << wbs::JsonNumber(band.beyond_5_sigma)
            << ", \"z_rms\": " << wbs::JsonNumber(band.z_rms) << "}";
        return out.str();
      };
      if (std::getenv("WBS_VERBOSE")) {
        // Percentiles of |dZ| / Z and of |dZ| / sigma (image sigma, true length) per band.
        const std::vector<double>& edges = wbs::DepthBandEdges();
        for (size_t b = 0; b + 1 < edges.size(); ++b) {
          std::vector<double> relative, z, z_matching;
          for (const wbs::DepthError& e : s.true_length) {
            if (e.truth_m < edges[b] || e.truth_m >= edges[b + 1]) continue;
            relative.push_back(std::abs(e.error_m) / e.truth_m);
            z.push_back(std::abs(e.error_m) / e.sigma_m);
            z_matching.push_back(std::abs(e.error_m) / e.sigma_matching_m);
          }
          if (relative.size() < 200) continue;
          for (auto* values : {&relative, &z, &z_matching})
            std::sort(values->begin(), values->end());
          auto at = [](const std::vector<double>& v, double q) {
            return v[static_cast<size_t>(q * (v.size() - 1))];
          };
          std::fprintf(stderr,
                       "  %s %s %.0f-%.0f |e|/Z p50 %.4f p68 %.4f p90 %.4f p95 %.4f p99 %.4f; |z| "
                       "p50 %.2f p68 %.2f "
                       "p90 %.2f p95 %.2f; |z_matching| p50 %.2f p68 %.2f p90 %.2f\n",
                       scenario_entry.name.c_str(), mode.c_str(), edges[b], edges[b + 1],
                       at(relative, 0.5), at(relative, 0.68), at(relative, 0.9), at(relative, 0.95),
                       at(relative, 0.99), at(z, 0.5), at(z, 0.68), at(z, 0.9), at(z, 0.95),
                       at(z_matching, 0.5), at(z_matching, 0.68), at(z_matching, 0.9));
        }
      }
      for (size_t b = 0; b < odometry.bands.size(); ++b) {
        const wbs::DepthComparison::Band& o = odometry.bands[b];
        const wbs::DepthComparison::Band& t = image.bands[b];
        if (o.count < 200) continue;
        const BandTerms& terms = s.terms[b];
        std::printf(
            "     %4.0f-%-6.0f %8d | %6.2f%% %+6.2f%% %8.2f %5.3f %5.3f %5.3f %5.3f %5.2f | "
            "%6.2f%% %+6.2f%% "
            "%8.2f %5.3f %5.3f %5.3f %5.3f %5.2f | %.3f%% %.3f%% %.3f%%\n",
            o.min_depth_m, o.max_depth_m, o.count, 100 * o.median_abs_relative,
            100 * o.median_relative, o.rms_m, o.within_1_sigma, o.within_2_sigma, o.within_3_sigma,
            o.beyond_5_sigma, o.z_rms, 100 * t.median_abs_relative, 100 * t.median_relative,
            t.rms_m, t.within_1_sigma, t.within_2_sigma, t.within_3_sigma, t.beyond_5_sigma,
            t.z_rms, 100 * Median(terms.matching), 100 * Median(terms.motion),
            100 * Median(terms.baseline));
        json << (first_band ? "" : ", ") << "{\"min_m\": " << o.min_depth_m
             << ", \"max_m\": " << o.max_depth_m << ", \"points\": " << o.count
             << ", \"odometry_length\": " << band_json(o) << ", \"true_length\": " << band_json(t)
             << ", \"sigma_fraction_of_z_median\": {\"matching\": "
             << wbs::JsonNumber(Median(terms.matching))
             << ", \"motion\": " << wbs::JsonNumber(Median(terms.motion))
             << ", \"baseline\": " << wbs::JsonNumber(Median(terms.baseline)) << "}}";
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
          "\n     disparity vs truth (|e| < 3 px): RMS %.3f px over %ld px, RMS(e / sigma_d) %.2f, "
          "over "
          "|e / sigma_d| <= 5 %.2f (%.1f %% beyond); fractional parts:",
          std::sqrt(s.disparity_squares / n), s.disparity_count,
          std::sqrt(s.normalised_squares / n),
          std::sqrt(s.normalised_inside_squares / std::max(1L, s.normalised_inside)),
          100.0 * s.normalised_beyond / std::max(1L, s.normalised_inside + s.normalised_beyond));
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
