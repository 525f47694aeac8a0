// range_benchmark [--pairs 20] [--first-seed 1] [--config-dir config]
//                 [--scenarios desert_ridge_5m,...] [--modes refined,opencv,truth]
//                 [--imu none|mems|tactical|navigation] [--heading-sign 1] [--json OUT.json]
//                 [--scale-std-percent S] [--sigma-model full|matching] [--motion-only] [--noise-free]
//                 [--dump-dir DIR] [--policy-pair N]
//                 [--<section>.<key> VALUE ...]   (any key of config/wide_baseline_stereo.yaml)
// The product's chain, ProcessPair itself, on simulated pairs against the simulator's exact
// depth. Each pair is what terrain_simulator writes into a bag for the nodelet: the scenario's
// odometry model (scale error, heading drift, noise) and seed, the frames rendered with the
// bag's frame seeds, and with --imu the scenario's gyro of that grade, Earth's rotation in it,
// integrated and taken out as the nodelet does (GyroHistory::PairPrior). Seed N here is the bag
// of `terrain_simulator --seed N`. Each pair runs through every mode:
//   refined        the product: ProcessPair (sparse, then dense motion refinement)
//   sparse         ProcessPair with dense_refinement.enabled false
//   refined_truth  ProcessPair started at the true rotation (convergence test)
//   opencv         SIFT (4000, ratio 0.8) + findEssentialMat (RANSAC, 1 px) + recoverPose, then
//                  ProcessPair's stages after the motion (ProcessPairWithMotion)
//   truth, prior   the true or the odometry (or gyro) motion, not refined, then the same stages
// For each distance band it reports the median |dZ|/Z, the signed bias (median dZ/Z) and the
// RMS, twice: (a) with the baseline length from odometry, (b) with the true length, which leaves
// the image-based error alone; and how well sigma_Z covers each (the fractions within 1, 2 and
// 3 sigma, beyond 5 sigma, the RMS of dZ / sigma), with how sigma_Z splits among its matching,
// motion and baseline terms; and the same for 0.5-2 km. The rotation error is split on the
// rectified frame's axes (y is the yaw that shifts every disparity), with its distribution over
// the pairs and the yaw error against the yaw sigma the pair stated; and where that error comes
// from: the final bundle re-run on its own correspondences as they are, with those beyond 300 m
// moved to the truth, and with the nearer ones moved (rerun_, exact_far_, exact_near_rotation_
// error_deg). The JSON holds these per
// mode and one row per pair ("rows"), so that two runs compare pair by pair. With a policy overlay
// (desert_ridge_far) --policy-pair N scores the policy's pair N instead of its first: the earlier
// pairs run through ProcessPair with every stage, and what each achieved (its yaw sigma, its
// median sigma_d) goes back to the policy, as the nodelet feeds it, before it forms the next. --dump-dir writes,
// per pair and mode, where its points lie against the truth: SCENARIO_SEED_MODE.png (the left
// rectified view, points within 5 sigma green, beyond it red) and SCENARIO_SEED_MODE.csv (each
// point beyond 5 sigma: rectified pixel, disparity, true and estimated depth, sigma, and its
// distance to either view's fill, px), the probe that found the fill edge's mismatches.
#include "wide_baseline_stereo/evaluation/truth_comparison.h"
#include "wide_baseline_stereo/evaluation/motion_opencv.h"
#include "wide_baseline_stereo/simulation/terrain_simulator.h"
#include "wide_baseline_stereo/statistics.h"
#include "wide_baseline_stereo/stereo/pipeline/frame_buffer.h"
#include "wide_baseline_stereo/stereo/motion/gyro_prior.h"
#include "wide_baseline_stereo/stereo/pipeline/pair_pipeline.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <random>
#include <sstream>

namespace wbs = wide_baseline_stereo;
using wbs::Median;

namespace {

struct Scenario {
  std::string name, file;
  int first, second;
  // With an overlay (config/): its buffer section's policy picks the pair among `frames` frames
  // as the nodelet's FrameBuffer does (first, second unused), and its pipeline keys apply.
  std::string overlay = "";
  int frames = 0;
};

const std::vector<Scenario>& Scenarios() {
  static const std::vector<Scenario> all = {{"desert_ridge_5m", "desert_ridge", 0, 0, "desert_ridge_5m.yaml", 3},
                                            {"desert_ridge_2.5m", "desert_ridge", 0, 1},
                                            {"crater", "crater", 0, 5},
                                            {"mars_yard_1m", "mars_yard", 0, 5},
                                            {"desert_ridge_10m", "desert_ridge", 0, 4},
                                            {"desert_ridge_20m", "desert_ridge", 0, 8},
                                            {"desert_ridge_30m", "desert_ridge", 0, 12},
                                            {"desert_ridge_far", "desert_ridge", 0, 0, "far_terrain.yaml", 19},
                                            {"crater_10m", "crater", 0, 10}};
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
  // The errors by the true disparity's sub-pixel phase (tenths): a matcher biased towards
  // whole pixels shows an odd curve of their medians about 0.5.
  std::vector<std::vector<double>> phase_errors = std::vector<std::vector<double>>(10);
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

// Disparity against the true disparity at each rectified left pixel (smooth surfaces only);
// baseline_scale is the true baseline's length over the rectification's.
void AddDisparityQuality(const wbs::Rectification& rectification,
                         const wbs::DisparityResult& disparity, const wbs::PinholeCamera& camera,
                         const cv::Mat& left_depth, double baseline_scale, ModeStats* stats) {
  const Eigen::Matrix3d K_inverse = camera.K().inverse();
  // The images' disparity is the true baseline's, not the odometry's length.
  const double fB = rectification.K_rectified(0, 0) * rectification.baseline_m * baseline_scale;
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
      const int phase = std::min(9, static_cast<int>((d_true - std::floor(d_true)) * 10));
      stats->phase_errors[phase].push_back(d - d_true);
    }
  }
}

// One mode's pooled figures, and the stated yaw sigma beside the yaw error, per pair.
struct ModeRecord {
  ModeStats stats;
  std::vector<double> yaw_over_sigma;  // |yaw error| / stated yaw sigma
  // The bundle's far correspondences against the truth, per pair: the fitted yaw term (deg)
  // and the vertical MAD (px).
  std::vector<double> correspondence_yaw_deg, correspondence_mad_vertical_px, correspondence_mad_horizontal_px;
  // The final bundle re-run on its own correspondences: as they are, and with those beyond and
  // within kFarCorrespondenceM moved to the truth (rotation error, deg, per pair).
  std::vector<double> rerun_deg, exact_far_deg, exact_near_deg;
  // The baseline policy's pairs: the baseline it picked, the sigma_Z / Z it predicted at its
  // target distance, and the RMS of dZ / Z measured within 25 % of that distance (true length).
  std::vector<double> policy_baseline_m, policy_predicted, policy_measured_rms;
  double target_distance_m = NAN;
};

struct BenchmarkOptions {
  int pairs = 20, first_seed = 1;
  int policy_pair = 0;  // with a policy overlay: which of the pairs it forms in turn is scored
  double heading_sign = 1.0;
  // > 0: the odometry's scale error drawn per pair from N(0, this %), what a stated sigma_B
  // (triangulation.baseline_std_fraction) promises; 0: the scenario's drift_percent.
  double scale_std_percent = 0.0;
  std::string sigma_model = "full";  // full | matching (sigma_Z from sigma_d alone)
  std::string imu = "none";          // none | a simulator gyro grade
  bool motion_only = false;
  bool noise_free = false;  // renders without sensor noise and exposure change
  std::string dump_dir;     // non-empty: each pair's points against the truth, as PNG and CSV
  std::string config = "config";
  std::vector<std::string> modes, scenarios;
};

// A pair as the nodelet gets it from a simulator bag, and its truth.
struct SimulatedPair {
  wbs::RenderedFrame frame0, frame1;
  wbs::PinholeCamera camera;
  std::vector<double> distortion;
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity(), prior = Eigen::Isometry3d::Identity();
  double gyro_sigma_deg = NAN;  // --imu: the prior's rotation is the gyro's, with this sigma
  std::string gyro_problem;
  int first = 0, second = 0;    // the frames paired
  // With a policy overlay: the sigma_Z / Z at the target distance it predicted for the pair.
  double predicted_range_std_fraction = NAN, target_distance_m = NAN;
  std::string policy_note;
  double policy_yaw_std_deg = NAN;           // the yaw sigma the policy used for this pair
  std::vector<double> earlier_yaw_std_deg;   // what the earlier pairs stated, fed back to it
};

wbs::PairResult RunMode(const std::string& mode, const SimulatedPair& pair, wbs::PairPipelineOptions pipeline,
                        wbs::PairStages stages, double* seconds_motion);

// The frames the overlay's baseline policy pairs in turn, fed as the nodelet feeds its
// FrameBuffer: the pair `options.policy_pair` (0 = the first), each earlier pair run through
// `process` and what it achieved taken back by the policy, as the nodelet does before the next
// frame.
std::string PolicyPair(const Scenario& entry, const BenchmarkOptions& options, const wbs::PinholeCamera& camera,
                       const std::vector<wbs::RoverPose>& frames, const std::vector<Eigen::Isometry3d>& T_odom_cameras,
                       double baseline_std_fraction,
                       const std::function<wbs::PairAccuracy(int first, int second)>& process, SimulatedPair* pair) {
  wbs::FrameBufferOptions buffer;
  for (const std::string& file : {options.config + "/wide_baseline_stereo.yaml", options.config + "/" + entry.overlay}) {
    const std::string error = wbs::LoadYamlSections(file, {{"buffer", buffer.Fields()}});
    if (!error.empty()) return error;
  }
  if (!buffer.Check().empty()) return entry.overlay + ": buffer." + buffer.Check();
  wbs::FrameBuffer frame_buffer(buffer, camera, baseline_std_fraction);
  int formed = 0;
  std::string last_reason;
  for (size_t i = 0; i < frames.size(); ++i) {
    wbs::BufferedFrame frame;
    frame.stamp_s = frames[i].time_s;
    frame.T_odom_camera = T_odom_cameras[i];
    const wbs::PairDecision decision = frame_buffer.Add(frame);
    last_reason = decision.reason;
    if (!decision.formed) continue;
    int first = 0;
    for (size_t k = 0; k < frames.size(); ++k)
      if (frames[k].time_s == decision.earlier.stamp_s) first = static_cast<int>(k);
    if (formed++ < options.policy_pair) {
      const wbs::PairAccuracy achieved = process(first, static_cast<int>(i));
      frame_buffer.RecordPairAccuracy(achieved.yaw_std_deg, achieved.disparity_std_px);
      pair->earlier_yaw_std_deg.push_back(achieved.yaw_std_deg);
      continue;
    }
    pair->first = first;
    pair->second = static_cast<int>(i);
    pair->policy_yaw_std_deg = frame_buffer.YawStdDeg();
    pair->predicted_range_std_fraction = decision.predicted_range_std_fraction;
    pair->target_distance_m = buffer.target_distance_m;
    pair->policy_note = decision.policy_note;
    return "";
  }
  return "the policy formed " + std::to_string(formed) + " pairs in " + std::to_string(frames.size()) +
         " frames, not the " + std::to_string(options.policy_pair + 1) + " asked for; at the last: " + last_reason;
}

std::string SimulatePair(const Scenario& entry, const BenchmarkOptions& options, int seed,
                         const wbs::PairPipelineOptions& pipeline, SimulatedPair* pair) {
  wbs::ScenarioOptions scenario;
  std::string error = scenario.LoadYaml(options.config + "/scenarios/" + entry.file + ".yaml");
  if (!error.empty()) return error;
  scenario.terrain.seed = seed;
  if (scenario.path.frames <= entry.second) scenario.path.frames = entry.second + 1;
  // A later policy pair needs a longer traverse: each pair is at most `frames` frames long.
  if (entry.frames > 0) scenario.path.frames = entry.frames * (options.policy_pair + 1);
  if (options.scale_std_percent > 0) {
    std::mt19937_64 random(4000 + seed);
    scenario.odometry.drift_percent = options.scale_std_percent * std::normal_distribution<double>(0.0, 1.0)(random);
  }
  scenario.odometry.heading_drift_deg_per_m *= options.heading_sign;
  if (options.imu != "none") scenario.odometry.gyro_grade = options.imu;
  if (options.noise_free) {
    scenario.camera.noise_sigma_dn = 0;
    scenario.camera.exposure_sigma = 0;
  }
  error = scenario.Check();
  if (!error.empty()) return error;
  const uint64_t world_seed = static_cast<uint64_t>(scenario.terrain.seed);
  // As terrain_simulator builds the bag: the world, the frames, the odometry and the gyro.
  const wbs::TerrainWorld world(scenario.terrain, wbs::PathPolyline(scenario.path, 0.5));
  const auto frames = wbs::FramePoses(scenario.path, world);
  const auto dense = wbs::DensePoses(scenario.path, world, scenario.odometry.rate_hz);
  const auto odometry = wbs::SimulateOdometry(dense, scenario.odometry, world_seed);
  const Eigen::Isometry3d base_from_camera = wbs::BaseFromCamera(scenario.camera);
  std::vector<Eigen::Isometry3d> T_odom_cameras;
  error = wbs::OdometryCameraPoses(frames, dense, odometry, base_from_camera, &T_odom_cameras);
  if (!error.empty()) return error;
  std::unique_ptr<wbs::GyroHistory> history;
  if (options.imu != "none") {
    // The nodelet's gyro options for this grade, at the scenario's latitude; the IMU is base_link.
    wbs::GyroOptions gyro;
    gyro.enabled = true;
    gyro.noise_deg_per_sqrt_s = scenario.odometry.GyroNoiseDegPerSqrtS();
    gyro.bias_deg_per_s = scenario.odometry.GyroBiasDegPerS();
    gyro.planet_rate_deg_per_h = scenario.odometry.planet_rate_deg_per_h;
    gyro.latitude_deg = scenario.odometry.latitude_deg;
    gyro.history_s = 1e6;
    history = std::make_unique<wbs::GyroHistory>(gyro);
    for (const wbs::GyroReading& reading : wbs::SimulateGyro(dense, scenario.odometry, world_seed)) {
      wbs::GyroSample sample;
      sample.stamp_s = reading.time_s;
      sample.angular_velocity = reading.angular_velocity;
      history->Add(sample);
    }
  }
  const Eigen::Matrix3d K = scenario.camera.K();
  const wbs::PinholeCamera camera{K(0, 0), K(1, 1), K(0, 2), K(1, 2), scenario.camera.width, scenario.camera.height};
  // Frames `first` and `second` as the bag holds them, with their truth and prior.
  auto fill = [&](int first, int second, SimulatedPair* out) {
    out->camera = camera;
    out->first = first;
    out->second = second;
    const Eigen::Isometry3d w0 = frames[first].world_from_base() * base_from_camera;
    const Eigen::Isometry3d w1 = frames[second].world_from_base() * base_from_camera;
    const Eigen::Isometry3d& T_odom_cam0 = T_odom_cameras[first];
    out->truth = w0.inverse() * w1;
    out->prior = T_odom_cam0.inverse() * T_odom_cameras[second];
    out->frame0 = wbs::RenderFrame(world, scenario.camera, w0, world_seed * 100003u + first);
    out->frame1 = wbs::RenderFrame(world, scenario.camera, w1, world_seed * 100003u + second);
    out->distortion = {scenario.camera.k1, scenario.camera.k2, 0.0, 0.0, 0.0};
    if (history) {
      out->gyro_problem = history->PairPrior(frames[first].time_s, frames[second].time_s, T_odom_cam0.linear(),
                                             base_from_camera.linear().transpose(), &out->prior, &out->gyro_sigma_deg);
    }
  };
  int first = entry.first, second = entry.second;
  if (!entry.overlay.empty()) {
    // Each earlier pair as the nodelet runs it: the product's refinement and every stage.
    auto process = [&](int a, int b) {
      SimulatedPair earlier;
      fill(a, b, &earlier);
      double seconds_motion = NAN;
      return wbs::AchievedAccuracy(RunMode("refined", earlier, pipeline, wbs::PairStages::kAll, &seconds_motion));
    };
    error = PolicyPair(entry, options, camera, frames, T_odom_cameras,
                       pipeline.triangulation.baseline_std_fraction, process, pair);
    if (!error.empty()) return error;
    first = pair->first;
    second = pair->second;
  }
  fill(first, second, pair);
  return "";
}

// A motion that is not refined (truth, prior, OpenCV): no covariance, so sigma_Z is the matcher's.
wbs::MotionResult FixedMotion(const Eigen::Isometry3d& T_cam0_cam1) {
  wbs::MotionResult motion;
  motion.ok = true;
  motion.T_cam0_cam1 = T_cam0_cam1;
  motion.covariance.setZero();
  return motion;
}

// The mode's PairResult: ProcessPair itself where the motion is refined.
wbs::PairResult RunMode(const std::string& mode, const SimulatedPair& pair, wbs::PairPipelineOptions pipeline,
                        wbs::PairStages stages, double* seconds_motion) {
  const auto start = std::chrono::steady_clock::now();
  *seconds_motion = NAN;
  if (std::isfinite(pair.gyro_sigma_deg)) pipeline.motion.bundle.prior_rotation_sigma_deg = pair.gyro_sigma_deg;
  const double length = pair.prior.translation().norm();
  if (mode == "refined" || mode == "sparse" || mode == "refined_truth") {
    if (mode == "sparse") pipeline.motion.dense_refinement.enabled = false;
    Eigen::Isometry3d from = pair.prior;
    if (mode == "refined_truth") {
      from.linear() = pair.truth.linear();
      from.translation() = pair.truth.translation().normalized() * length;
    }
    wbs::PairResult result =
        wbs::ProcessPair(pair.frame0.mono, pair.frame1.mono, pair.camera, pair.distortion, from, pipeline, stages);
    *seconds_motion = result.seconds_motion;
    return result;
  }
  Eigen::Isometry3d T = pair.prior;
  if (mode == "opencv") {
    if (!wbs::OpenCvTwoViewMotion(pair.frame0.mono, pair.frame1.mono, pair.camera, &T)) {
      wbs::PairResult failed;
      failed.failed_stage = "motion";
      failed.failure = "OpenCV found no motion";
      return failed;
    }
    T.translation() *= length;  // the length from odometry
    *seconds_motion = SecondsSince(start);
  } else if (mode == "truth") {
    T.linear() = pair.truth.linear();
    T.translation() = pair.truth.translation().normalized() * length;
  }
  return wbs::ProcessPairWithMotion(pair.frame0.mono, pair.frame1.mono, pair.camera, pair.distortion, FixedMotion(T),
                                    pipeline, stages);
}

std::string BandJson(const wbs::DepthBandFigures& band) {
  std::ostringstream out;
  out << "{\"points\": " << band.count << ", \"median_abs_relative\": " << wbs::JsonNumber(band.median_abs_relative)
      << ", \"bias_relative\": " << wbs::JsonNumber(band.bias_relative)
      << ", \"within_1_sigma\": " << wbs::JsonNumber(band.within_1_sigma)
      << ", \"within_3_sigma\": " << wbs::JsonNumber(band.within_3_sigma)
      << ", \"beyond_5_sigma\": " << wbs::JsonNumber(band.beyond_5_sigma) << "}";
  return out.str();
}

std::string CorrespondenceJson(const wbs::CorrespondenceErrors& errors) {
  std::ostringstream out;
  out << "{\"count\": " << errors.count << ", \"mad_horizontal_px\": " << wbs::JsonNumber(errors.mad_horizontal_px)
      << ", \"mad_vertical_px\": " << wbs::JsonNumber(errors.mad_vertical_px)
      << ", \"yaw_term_deg\": " << wbs::JsonNumber(errors.yaw_term_deg)
      << ", \"yaw_term_std_deg\": " << wbs::JsonNumber(errors.yaw_term_std_deg)
      << ", \"pitch_term_deg\": " << wbs::JsonNumber(errors.pitch_term_deg) << "}";
  return out.str();
}

constexpr double kFarCorrespondenceM = 300;  // correspondences beyond this are the far ones

constexpr double kFarMin = wbs::kFarBandMinM, kFarMax = wbs::kFarBandMaxM;

// --dump-dir: the pair's points on its left rectified view, green within 5 sigma of the truth and
// red beyond (`errors`: TruthDepthErrors of `points`), and a CSV of those beyond. Returns "" or
// why a file could not be written.
std::string DumpPointsAgainstTruth(const std::string& dir, const std::string& name, const wbs::PairResult& result,
                                   const std::vector<wbs::TriangulatedPoint>& points,
                                   const std::vector<wbs::DepthError>& errors, const cv::Size& source) {
  const wbs::Rectification& rectification = result.rectification;
  const Eigen::Matrix3d& K = rectification.K_rectified;
  cv::Mat view, fill_distance[2];
  cv::cvtColor(result.left_rect, view, cv::COLOR_GRAY2BGR);
  for (int i = 0; i < 2; ++i)
    cv::distanceTransform(wbs::RectifiedViewCoverage(rectification, i, source), fill_distance[i], cv::DIST_L2, 3);
  std::ofstream csv(dir + "/" + name + ".csv");
  if (!csv) return "cannot write " + dir + "/" + name + ".csv";
  csv << "u,v,disparity_px,true_depth_m,depth_m,sigma_m,left_fill_distance_px,right_fill_distance_px\n";
  for (const wbs::DepthError& e : errors) {
    const wbs::TriangulatedPoint& point = points[e.point];
    const int u = static_cast<int>(std::lround(K(0, 0) * point.x / point.z + K(0, 2)));
    const int v = static_cast<int>(std::lround(K(1, 1) * point.y / point.z + K(1, 2)));
    if (u < 0 || v < 0 || u >= view.cols || v >= view.rows) continue;
    const bool beyond = std::abs(e.error_m) > 5 * e.sigma_m;
    view.at<cv::Vec3b>(v, u) = beyond ? cv::Vec3b(0, 0, 255) : cv::Vec3b(0, 200, 0);
    if (!beyond) continue;
    const double disparity = K(0, 0) * rectification.baseline_m / point.z;
    const int u_right = std::clamp(static_cast<int>(std::lround(u - disparity)), 0, view.cols - 1);
    csv << u << "," << v << "," << disparity << "," << e.truth_m << "," << e.truth_m + e.error_m << "," << e.sigma_m
        << "," << fill_distance[0].at<float>(v, u) << "," << fill_distance[1].at<float>(v, u_right) << "\n";
  }
  try {
    if (!cv::imwrite(dir + "/" + name + ".png", view)) return "cannot write " + dir + "/" + name + ".png";
  } catch (const cv::Exception& e) {
    return "cannot write " + dir + "/" + name + ".png: " + e.what();
  }
  return "";
}

// Scores one pair's result against the truth into `record`; returns its JSON row.
std::string RecordPair(const std::string& scenario, int seed, const std::string& mode, const SimulatedPair& pair,
                       const wbs::PairResult& result, double seconds_motion, const BenchmarkOptions& options,
                       const wbs::PairPipelineOptions& pipeline, ModeRecord* record) {
  ModeStats& stats = record->stats;
  ++stats.pairs;
  std::ostringstream row;
  row << "{\"scenario\": " << wbs::JsonString(scenario) << ", \"seed\": " << seed << ", \"mode\": "
      << wbs::JsonString(mode) << ", \"ok\": " << (result.ok ? "true" : "false") << ", \"frames\": [" << pair.first
      << ", " << pair.second << "], \"true_baseline_m\": " << wbs::JsonNumber(pair.truth.translation().norm());
  const Eigen::Vector3d true_direction = pair.truth.translation().normalized();
  row << ", \"true_direction_cam0\": [" << wbs::JsonNumber(true_direction.x()) << ", "
      << wbs::JsonNumber(true_direction.y()) << ", " << wbs::JsonNumber(true_direction.z()) << "]";
  if (std::isfinite(pair.predicted_range_std_fraction)) {
    // What the policy promised at its target distance, beside what the pair measured there
    // (+-25 %, true length).
    record->policy_predicted.push_back(pair.predicted_range_std_fraction);
    record->policy_baseline_m.push_back(pair.truth.translation().norm());
    row << ", \"policy_predicted_range_std_fraction\": " << wbs::JsonNumber(pair.predicted_range_std_fraction)
        << ", \"policy_note\": " << wbs::JsonString(pair.policy_note) << ", \"policy_pair\": " << options.policy_pair
        << ", \"policy_yaw_std_deg\": " << wbs::JsonNumber(pair.policy_yaw_std_deg) << ", \"earlier_yaw_std_deg\": [";
    for (size_t i = 0; i < pair.earlier_yaw_std_deg.size(); ++i)
      row << (i ? ", " : "") << wbs::JsonNumber(pair.earlier_yaw_std_deg[i]);
    row << "]";
  }
  if (!result.ok) {
    std::cerr << scenario << " seed " << seed << " " << mode << ": " << result.failed_stage << ": " << result.failure
              << "\n";
    row << ", \"failure\": " << wbs::JsonString(result.failed_stage + ": " + result.failure) << "}";
    return row.str();
  }
  const Eigen::Isometry3d& T = result.motion.T_cam0_cam1;
  const wbs::MotionDiagnostics& d = result.motion.diagnostics;
  if (std::isfinite(seconds_motion)) stats.seconds["motion"].push_back(seconds_motion);
  if (mode == "refined" || mode == "sparse" || mode == "refined_truth") {
    stats.seconds["sparse_features"].push_back(d.seconds_high_pass + d.seconds_features);
    stats.seconds["sparse_matching"].push_back(d.seconds_matching);
    stats.seconds["sparse_ransac_bundle"].push_back(d.seconds_ransac + d.seconds_bundle);
    stats.seconds["dense_features"].push_back(d.seconds_dense_features);
    stats.seconds["dense_seed"].push_back(d.seconds_dense_seed);
    stats.seconds["dense_matching"].push_back(d.seconds_dense_matching);
    stats.seconds["dense_bundle"].push_back(d.seconds_dense_bundle);
    stats.seconds["dense_iterations"].push_back(d.dense_iterations);
    stats.seconds["dense_correspondences"].push_back(d.dense_correspondences);
    stats.seconds["dense_bundle_inliers"].push_back(d.dense_iterations ? d.bundle_inliers : 0);
    stats.seconds["sparse_features_found"].push_back(d.matching.features);
  }
  // Error axes on the rectified frame of camera 0 (x along the baseline, y the yaw); camera 0's
  // own axes with --motion-only.
  const Eigen::Matrix3d frame_from_cam0 =
      options.motion_only ? Eigen::Matrix3d::Identity() : wbs::RectifiedFromCamera0(T);
  const Eigen::Vector3d axes = wbs::RotationErrorAxesDeg(T, pair.truth, frame_from_cam0);
  ++stats.ok;
  stats.rotation_deg.push_back(wbs::RotationErrorDeg(T, pair.truth));
  stats.axis_x.push_back(std::abs(axes.x()));
  stats.axis_y.push_back(axes.y());
  stats.axis_z.push_back(std::abs(axes.z()));
  stats.direction_deg.push_back(wbs::DirectionErrorDeg(T, pair.truth));
  stats.baseline_scale_error.push_back(T.translation().norm() / pair.truth.translation().norm() - 1);
  row << ", \"rotation_error_deg\": " << wbs::JsonNumber(stats.rotation_deg.back()) << ", \"rotation_error_axes_deg\": ["
      << wbs::JsonNumber(axes.x()) << ", " << wbs::JsonNumber(axes.y()) << ", " << wbs::JsonNumber(axes.z()) << "]"
      << ", \"prior_rotation_error_deg\": " << wbs::JsonNumber(wbs::RotationErrorDeg(pair.prior, pair.truth))
      << ", \"gyro_sigma_deg\": " << wbs::JsonNumber(pair.gyro_sigma_deg)
      << ", \"direction_error_deg\": " << wbs::JsonNumber(stats.direction_deg.back())
      << ", \"baseline_scale_error\": " << wbs::JsonNumber(stats.baseline_scale_error.back())
      << ", \"sparse_features\": " << d.matching.features << ", \"bundle_inliers\": " << d.bundle_inliers << ", \"bundle_rms_residual_px\": " << wbs::JsonNumber(d.rms_residual_px)
      << ", \"dense_correspondences\": " << d.dense_correspondences;
  if (!result.motion.matches.empty()) {
    const wbs::CorrespondenceErrors far = wbs::MeasureCorrespondences(result.motion.matches, pair.camera, pair.frame0.depth, pair.truth, kFarCorrespondenceM);
    if (far.count >= 10) {
      record->correspondence_yaw_deg.push_back(far.yaw_term_deg);
      record->correspondence_mad_vertical_px.push_back(far.mad_vertical_px);
      record->correspondence_mad_horizontal_px.push_back(far.mad_horizontal_px);
    }
    row << ", \"far_correspondences\": " << CorrespondenceJson(far);
    // Which correspondences the rotation's error comes from: the bundle that gave the motion,
    // re-run from the result.
    wbs::MotionOptions motion = pipeline.motion;
    if (std::isfinite(pair.gyro_sigma_deg)) motion.bundle.prior_rotation_sigma_deg = pair.gyro_sigma_deg;
    const wbs::MotionOptions bundle = wbs::DenseBundleOptions(motion, d.dense_matcher);
    // Each re-run's error on RectifiedMotionError's five terms too (as rectified_motion_error:
    // deg, then over B), in the frame rectified with the result: E(truth) - E(re-run) to first
    // order, as E(result) = 0.
    const wbs::Rectification rectified_with_result = wbs::Rectify(pair.camera, {}, T, wbs::RectifyOptions());
    Eigen::Matrix<double, 5, 1> rerun_errors[3];
    auto rerun = [&](double exact_from_m, double exact_to_m, Eigen::Matrix<double, 5, 1>* axes_error) {
      axes_error->setConstant(NAN);
      const std::vector<wbs::Match> matches = wbs::WithExactCorrespondences(
          result.motion.matches, pair.camera, pair.frame0.depth, pair.truth, exact_from_m, exact_to_m);
      const wbs::MotionResult again =
          d.dense_matcher == "lucas_kanade"
              ? wbs::RefineFromTrackedMatches(matches, pair.camera, pair.prior, motion, T)
              : wbs::RefineFromMatches(matches, pair.camera, pair.prior, bundle, &T);
      if (!again.ok) return static_cast<double>(NAN);
      if (rectified_with_result.ok) {
        *axes_error = wbs::RectifiedMotionError(rectified_with_result, pair.truth) -
                      wbs::RectifiedMotionError(rectified_with_result, again.T_cam0_cam1);
      }
      return wbs::RotationErrorDeg(again.T_cam0_cam1, pair.truth);
    };
    const double as_is = rerun(0, 0, &rerun_errors[0]),
                 exact_far = rerun(kFarCorrespondenceM, INFINITY, &rerun_errors[1]),
                 exact_near = rerun(0, kFarCorrespondenceM, &rerun_errors[2]);
    if (std::isfinite(as_is + exact_far + exact_near)) {
      record->rerun_deg.push_back(as_is);
      record->exact_far_deg.push_back(exact_far);
      record->exact_near_deg.push_back(exact_near);
    }
    row << ", \"rerun_rotation_error_deg\": " << wbs::JsonNumber(as_is)
        << ", \"exact_far_rotation_error_deg\": " << wbs::JsonNumber(exact_far)
        << ", \"exact_near_rotation_error_deg\": " << wbs::JsonNumber(exact_near);
    const char* names[3] = {"rerun", "exact_far", "exact_near"};
    for (int k = 0; k < 3; ++k) {
      row << ", \"" << names[k] << "_motion_error\": [";
      for (int i = 0; i < 5; ++i) row << (i ? ", " : "") << wbs::JsonNumber(rerun_errors[k](i) * (i < 3 ? 180 / M_PI : 1.0));
      row << "]";
    }
  }
  if (options.motion_only) {
    row << "}";
    return row.str();
  }
  stats.seconds["rectify"].push_back(result.seconds_rectify);
  stats.seconds["disparity"].push_back(result.seconds_disparity);
  stats.seconds["triangulate"].push_back(result.seconds_triangulate);
  stats.seconds["disparity_searched_fraction"].push_back(result.disparity.searched_fraction);
  stats.seconds["disparity_skipped_bands"].push_back(result.disparity.skipped_bands);
  const wbs::DisparityResult::StageSeconds& stage = result.disparity.stage_seconds;
  stats.seconds["disparity_guide"].push_back(stage.guide);
  stats.seconds["disparity_matching"].push_back(stage.matching);
  stats.seconds["disparity_subpixel_steps"].push_back(stage.subpixel_steps);
  stats.seconds["disparity_centre_test"].push_back(stage.centre_test);
  stats.seconds["disparity_filters"].push_back(stage.filters);
  stats.seconds["disparity_sigma"].push_back(stage.sigma);
  stats.seconds["terrain_order_dropped"].push_back(result.terrain_order_dropped);
  stats.seconds["uncertain_dropped"].push_back(result.uncertain_dropped);
  stats.seconds["view_border_dropped"].push_back(result.disparity.pruned_view_border);
  stats.seconds["centre_dropped"].push_back(result.disparity.pruned_centre);
  stats.seconds["isolated_dropped"].push_back(result.disparity.pruned_isolated);
  stats.seconds["occlusion_edge_dropped"].push_back(result.disparity.pruned_occlusion_edge);
  stats.seconds["occlusion_crest_dropped"].push_back(result.disparity.pruned_occlusion_crest);
  wbs::PairUncertainty uncertainty = result.uncertainty;
  std::vector<wbs::TriangulatedPoint> points = result.points;
  const wbs::Rectification& rectification = result.rectification;
  auto triangulate = [&](const wbs::PairUncertainty& with) {
    return wbs::Triangulate(result.disparity.disparity, result.disparity.sigma, result.left_rect,
                            rectification.K_rectified, rectification.baseline_m, pipeline.triangulation, with);
  };
  if (options.sigma_model == "matching") {
    uncertainty.baseline_std_m = 0;
    uncertainty.motion_covariance.setZero();
    points = triangulate(uncertainty);
  }
  // The motion's actual error on RectifiedMotionError's five terms, against its stated sigma.
  const Eigen::Matrix<double, 5, 1> motion_error = wbs::RectifiedMotionError(rectification, pair.truth);
  for (int k = 0; k < 5; ++k) {
    const double variance = uncertainty.motion_covariance(k, k);
    if (variance > 0) stats.motion_z[k].push_back(motion_error(k) / std::sqrt(variance));
  }
  const double yaw_sigma_deg = std::sqrt(uncertainty.motion_covariance(1, 1)) * 180 / M_PI;
  if (yaw_sigma_deg > 0) record->yaw_over_sigma.push_back(std::abs(axes.y()) / yaw_sigma_deg);
  // (a) odometry's length and the full sigma; (b) the true length and the image-based sigma.
  wbs::PairUncertainty image_only = uncertainty;
  image_only.baseline_std_m = 0;
  const std::vector<wbs::DepthError> errors =
      wbs::TruthDepthErrors(points, rectification.T_cam0_left_rectified, pair.camera, pair.frame0.depth);
  const double true_length_scale = pair.truth.translation().norm() / T.translation().norm();
  const std::vector<wbs::DepthError> true_errors =
      wbs::TruthDepthErrors(triangulate(image_only), rectification.T_cam0_left_rectified, pair.camera,
                            pair.frame0.depth, true_length_scale);
  if (!options.dump_dir.empty()) {
    const std::string problem =
        DumpPointsAgainstTruth(options.dump_dir, scenario + "_" + std::to_string(seed) + "_" + mode, result, points,
                               errors, cv::Size(pair.camera.width, pair.camera.height));
    if (!problem.empty()) std::cerr << "--dump-dir: " << problem << "\n";
  }
  stats.odometry.insert(stats.odometry.end(), errors.begin(), errors.end());
  stats.true_length.insert(stats.true_length.end(), true_errors.begin(), true_errors.end());
  AddTerms(points, rectification, uncertainty, &stats);
  AddDisparityQuality(rectification, result.disparity, pair.camera,
                      rectification.swapped ? pair.frame1.depth : pair.frame0.depth,
                      true_length_scale, &stats);
  if (std::isfinite(pair.target_distance_m)) {
    record->target_distance_m = pair.target_distance_m;
    double squares = 0;
    int count = 0;
    for (const wbs::DepthError& e : true_errors) {
      if (std::abs(e.truth_m / pair.target_distance_m - 1) > 0.25) continue;
      squares += std::pow(e.error_m / e.truth_m, 2);
      ++count;
    }
    const double measured = count > 0 ? std::sqrt(squares / count) : NAN;
    record->policy_measured_rms.push_back(measured);
    row << ", \"policy_measured_rms_relative\": " << wbs::JsonNumber(measured);
  }
  // The five rectified motion terms (rotation x, y, z in deg; centre y, z over B): the actual
  // error and its stated sigma, so that a covariance model can be judged pair by pair.
  row << ", \"rectified_motion_error\": [";
  for (int k = 0; k < 5; ++k) row << (k ? ", " : "") << wbs::JsonNumber(motion_error(k) * (k < 3 ? 180 / M_PI : 1.0));
  row << "], \"rectified_motion_sigma\": [";
  for (int k = 0; k < 5; ++k) {
    const double variance = uncertainty.motion_covariance(k, k);
    row << (k ? ", " : "") << wbs::JsonNumber(variance > 0 ? std::sqrt(variance) * (k < 3 ? 180 / M_PI : 1.0) : NAN);
  }
  // Their correlations, row by row: a yaw tied to the roll or the centre says which view
  // geometry leaves it weak (far points in a narrow strip: the x y / f pattern looks like roll).
  row << "], \"rectified_motion_correlation\": [";
  for (int k = 0; k < 25; ++k) {
    const int i = k / 5, j = k % 5;
    const double scale = std::sqrt(uncertainty.motion_covariance(i, i) * uncertainty.motion_covariance(j, j));
    row << (k ? ", " : "") << wbs::JsonNumber(scale > 0 ? uncertainty.motion_covariance(i, j) / scale : NAN);
  }
  row << "]";
  row << ", \"stated_yaw_sigma_deg\": " << wbs::JsonNumber(yaw_sigma_deg) << ", \"points\": " << points.size()
      << ", \"far_true_length\": " << BandJson(wbs::SummariseDepthBand(true_errors, kFarMin, kFarMax))
      << ", \"far_odometry_length\": " << BandJson(wbs::SummariseDepthBand(errors, kFarMin, kFarMax)) << ", \"bands\": [";
  const std::vector<double>& edges = wbs::DepthBandEdges();
  for (size_t b = 0; b + 1 < edges.size(); ++b) {
    row << (b ? ", " : "") << "{\"min_m\": " << edges[b] << ", \"max_m\": " << edges[b + 1]
        << ", \"true_length\": " << BandJson(wbs::SummariseDepthBand(true_errors, edges[b], edges[b + 1]))
        << ", \"odometry_length\": " << BandJson(wbs::SummariseDepthBand(errors, edges[b], edges[b + 1])) << "}";
  }
  row << "], \"seconds\": {\"motion\": " << wbs::JsonNumber(seconds_motion)
      << ", \"rectify\": " << wbs::JsonNumber(result.seconds_rectify)
      << ", \"disparity\": " << wbs::JsonNumber(result.seconds_disparity)
      << ", \"triangulate\": " << wbs::JsonNumber(result.seconds_triangulate) << "}}";
  return row.str();
}

double Percentile(std::vector<double> values, double q) {
  values.erase(std::remove_if(values.begin(), values.end(), [](double v) { return !std::isfinite(v); }), values.end());
  if (values.empty()) return NAN;
  std::sort(values.begin(), values.end());
  return values[static_cast<size_t>(std::lround(q * (values.size() - 1)))];
}

double Rms(const std::vector<double>& values) {
  double squares = 0;
  for (double v : values) squares += v * v;
  return values.empty() ? NAN : std::sqrt(squares / values.size());
}
// The summary of one scenario and mode: printed, and its JSON object.
std::string SummariseMode(const std::string& mode, ModeRecord& record) {
  ModeStats& s = record.stats;
  std::vector<double> abs_yaw;
  for (double y : s.axis_y) abs_yaw.push_back(std::abs(y));
  std::printf(
      "  -- %s: %d/%d pairs; rotation error median %.4f deg, p90 %.4f, max %.4f (axes: x %.4f, y(yaw) %.4f "
      "[p90 %.4f, signed median %+.4f], z %.4f), direction %.3f deg, baseline-length error median %+.2f %%\n",
      mode.c_str(), s.ok, s.pairs, Median(s.rotation_deg), Percentile(s.rotation_deg, 0.9),
      Percentile(s.rotation_deg, 1.0), Median(s.axis_x), Median(abs_yaw), Percentile(abs_yaw, 0.9), Median(s.axis_y),
      Median(s.axis_z), Median(s.direction_deg), 100 * Median(s.baseline_scale_error));
  int beyond_3 = 0;
  for (double r : record.yaw_over_sigma) beyond_3 += r > 3;
  std::printf(
      "     motion error / its sigma, RMS over pairs: rotation x %.2f y(yaw) %.2f z %.2f, centre y %.2f z %.2f; "
      "pairs with |yaw error| > 3 stated sigma: %d of %zu\n",
      Rms(s.motion_z[0]), Rms(s.motion_z[1]), Rms(s.motion_z[2]), Rms(s.motion_z[3]), Rms(s.motion_z[4]), beyond_3,
      record.yaw_over_sigma.size());
  if (!record.correspondence_yaw_deg.empty()) {
    std::vector<double> abs_yaw_term;
    for (double y : record.correspondence_yaw_deg) abs_yaw_term.push_back(std::abs(y));
    std::printf(
        "     the bundle's correspondences beyond %.0f m against the truth, over %zu pairs: the vertical error's "
        "fitted yaw term |median| %.4f deg (p90 %.4f, signed median %+.4f), vertical MAD %.4f px, horizontal MAD "
        "%.4f px\n",
        kFarCorrespondenceM, abs_yaw_term.size(), Median(abs_yaw_term), Percentile(abs_yaw_term, 0.9),
        Median(record.correspondence_yaw_deg), Median(record.correspondence_mad_vertical_px),
        Median(record.correspondence_mad_horizontal_px));
  }
  if (!record.rerun_deg.empty()) {
    std::printf(
        "     the final bundle re-run on its correspondences, over %zu pairs: rotation error median %.4f deg "
        "(p90 %.4f); with those beyond %.0f m exact %.4f (p90 %.4f); with those nearer exact %.4f (p90 %.4f)\n",
        record.rerun_deg.size(), Median(record.rerun_deg), Percentile(record.rerun_deg, 0.9), kFarCorrespondenceM,
        Median(record.exact_far_deg), Percentile(record.exact_far_deg, 0.9), Median(record.exact_near_deg),
        Percentile(record.exact_near_deg, 0.9));
  }
  if (!record.policy_predicted.empty()) {
    std::printf(
        "     baseline policy: baselines %.1f-%.1f m (median %.1f), predicted sigma_Z/Z at %.0f m median %.2f %%; "
        "measured RMS of dZ/Z within 25 %% of it (true length) median %.2f %%\n",
        Percentile(record.policy_baseline_m, 0), Percentile(record.policy_baseline_m, 1), Median(record.policy_baseline_m),
        record.target_distance_m, 100 * Median(record.policy_predicted), 100 * Median(record.policy_measured_rms));
  }
  std::ostringstream json;
  json << "{\"ok\": " << s.ok << ", \"pairs\": " << s.pairs
       << ", \"rotation_error_deg\": " << wbs::JsonNumber(Median(s.rotation_deg))
       << ", \"rotation_error_p90_deg\": " << wbs::JsonNumber(Percentile(s.rotation_deg, 0.9))
       << ", \"rotation_error_max_deg\": " << wbs::JsonNumber(Percentile(s.rotation_deg, 1.0))
       << ", \"rotation_error_axes_deg\": [" << wbs::JsonNumber(Median(s.axis_x)) << ", "
       << wbs::JsonNumber(Median(abs_yaw)) << ", " << wbs::JsonNumber(Median(s.axis_z)) << "]"
       << ", \"yaw_error_p90_deg\": " << wbs::JsonNumber(Percentile(abs_yaw, 0.9))
       << ", \"yaw_signed_median_deg\": " << wbs::JsonNumber(Median(s.axis_y))
       << ", \"yaw_beyond_3_sigma_pairs\": " << beyond_3
       << ", \"direction_error_deg\": " << wbs::JsonNumber(Median(s.direction_deg))
       << ", \"far_correspondence_yaw_term_deg_median\": " << wbs::JsonNumber(Median(record.correspondence_yaw_deg))
       << ", \"far_correspondence_mad_vertical_px_median\": "
       << wbs::JsonNumber(Median(record.correspondence_mad_vertical_px))
       << ", \"rerun_rotation_error_deg_median\": " << wbs::JsonNumber(Median(record.rerun_deg))
       << ", \"exact_far_rotation_error_deg_median\": " << wbs::JsonNumber(Median(record.exact_far_deg))
       << ", \"exact_near_rotation_error_deg_median\": " << wbs::JsonNumber(Median(record.exact_near_deg))
       << ", \"motion_z_rms\": [";
  for (int k = 0; k < 5; ++k) json << (k ? ", " : "") << wbs::JsonNumber(Rms(s.motion_z[k]));
  json << "]";
  if (!s.true_length.empty()) {
    const wbs::DepthBandFigures far = wbs::SummariseDepthBand(s.true_length, kFarMin, kFarMax);
    const wbs::DepthBandFigures far_odometry = wbs::SummariseDepthBand(s.odometry, kFarMin, kFarMax);
    std::printf(
        "     0.5-2 km, all pairs: %d points; true length: median |e| %.2f %%, bias %+.2f %%, within 1/3 sigma "
        "%.3f / %.3f, beyond 5 sigma %.4f; odometry length: median |e| %.2f %%, bias %+.2f %%\n",
        far.count, 100 * far.median_abs_relative, 100 * far.bias_relative, far.within_1_sigma, far.within_3_sigma,
        far.beyond_5_sigma, 100 * far_odometry.median_abs_relative, 100 * far_odometry.bias_relative);
    json << ", \"far_true_length\": " << BandJson(far) << ", \"far_odometry_length\": " << BandJson(far_odometry);
  }
  std::printf("     %-11s %8s | %-52s | %-52s | %s\n", "band m", "points",
              "odometry length, full sigma: med|e| bias RMS m", "true length, image sigma",
              "sigma_Z / Z median: matching motion baseline");
  std::printf("     %-11s %8s | %7s %7s %8s %5s %5s %5s %5s %5s | %7s %7s %8s %5s %5s %5s %5s %5s |\n", "", "",
              "med|e|", "bias", "RMS m", "1s", "2s", "3s", ">5s", "zRMS", "med|e|", "bias", "RMS m", "1s", "2s", "3s",
              ">5s", "zRMS");
  json << ", \"bands\": [";
  const wbs::DepthComparison odometry = wbs::SummariseDepthErrors(s.odometry);
  const wbs::DepthComparison image = wbs::SummariseDepthErrors(s.true_length);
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
  bool first_band = true;
  for (size_t b = 0; b < odometry.bands.size() && b < image.bands.size(); ++b) {
    const wbs::DepthComparison::Band& o = odometry.bands[b];
    const wbs::DepthComparison::Band& t = image.bands[b];
    if (o.count < 200) continue;
    const BandTerms& terms = s.terms[b];
    std::printf(
        "     %4.0f-%-6.0f %8d | %6.2f%% %+6.2f%% %8.2f %5.3f %5.3f %5.3f %5.3f %5.2f | %6.2f%% %+6.2f%% "
        "%8.2f %5.3f %5.3f %5.3f %5.3f %5.2f | %.3f%% %.3f%% %.3f%%\n",
        o.min_depth_m, o.max_depth_m, o.count, 100 * o.median_abs_relative, 100 * o.median_relative, o.rms_m,
        o.within_1_sigma, o.within_2_sigma, o.within_3_sigma, o.beyond_5_sigma, o.z_rms, 100 * t.median_abs_relative,
        100 * t.median_relative, t.rms_m, t.within_1_sigma, t.within_2_sigma, t.within_3_sigma, t.beyond_5_sigma,
        t.z_rms, 100 * Median(terms.matching), 100 * Median(terms.motion), 100 * Median(terms.baseline));
    json << (first_band ? "" : ", ") << "{\"min_m\": " << o.min_depth_m << ", \"max_m\": " << o.max_depth_m
         << ", \"points\": " << o.count << ", \"odometry_length\": " << band_json(o)
         << ", \"true_length\": " << band_json(t) << ", \"sigma_fraction_of_z_median\": {\"matching\": "
         << wbs::JsonNumber(Median(terms.matching)) << ", \"motion\": " << wbs::JsonNumber(Median(terms.motion))
         << ", \"baseline\": " << wbs::JsonNumber(Median(terms.baseline)) << "}}";
    first_band = false;
  }
  json << "], \"seconds_median\": {";
  std::printf("     seconds (median):");
  bool first_stage = true;
  for (const auto& [stage, values] : s.seconds) {
    std::printf(" %s %.3g", stage.c_str(), Median(values));
    json << (first_stage ? "" : ", ") << wbs::JsonString(stage) << ": " << wbs::JsonNumber(Median(values));
    first_stage = false;
  }
  json << "}, \"disparity_error_by_true_phase_px\": [";
  for (int k = 0; k < 10; ++k)
    json << (k ? ", " : "") << wbs::JsonNumber(Median(s.phase_errors[k]));
  json << "]}";
  const long n = std::max(1L, s.disparity_count);
  std::printf(
      "\n     disparity vs truth (|e| < 3 px): RMS %.3f px over %ld px, RMS(e / sigma_d) %.2f, over "
      "|e / sigma_d| <= 5 %.2f (%.1f %% beyond); fractional parts:",
      std::sqrt(s.disparity_squares / n), s.disparity_count, std::sqrt(s.normalised_squares / n),
      std::sqrt(s.normalised_inside_squares / std::max(1L, s.normalised_inside)),
      100.0 * s.normalised_beyond / std::max(1L, s.normalised_inside + s.normalised_beyond));
  for (long f : s.fractions) std::printf(" %.3f", static_cast<double>(f) / n);
  std::printf("\n     median error (px) by the true disparity's phase, 0.0-0.1 ... 0.9-1.0:");
  for (int k = 0; k < 10; ++k) std::printf(" %+.4f", Median(s.phase_errors[k]));
  std::printf("\n");
  return json.str();
}

// "" or what is wrong with the command line; fills `options` and the pipeline's overrides.
std::string ParseOptions(const wbs::CommandLine& line, BenchmarkOptions* options, wbs::PairPipelineOptions* pipeline) {
  if (!line.error.empty()) return line.error;
  auto option = [&line](const std::string& key, const std::string& fallback) { return line.Option(key, fallback); };
  for (const wbs::OptionField& field :
       {wbs::OptionField{"pairs", &options->pairs}, wbs::OptionField{"first_seed", &options->first_seed},
        wbs::OptionField{"heading_sign", &options->heading_sign}, wbs::OptionField{"policy_pair", &options->policy_pair},
        wbs::OptionField{"scale_std_percent", &options->scale_std_percent}}) {
    if (!line.options.count(field.name)) continue;
    const std::string problem = wbs::SetOptionField({field}, field.name, line.options.at(field.name));
    if (!problem.empty()) return "--" + problem;
  }
  if (options->pairs < 1) return "--pairs must be >= 1";
  if (options->policy_pair < 0 || options->policy_pair > 20) return "--policy_pair must be in 0..20";
  options->sigma_model = option("sigma_model", "full");
  if (options->sigma_model != "full" && options->sigma_model != "matching")
    return "--sigma-model: '" + options->sigma_model + "' is not one of full, matching";
  options->imu = option("imu", "none");
  if (options->imu != "none") {
    wbs::OdometryOptions grade;
    grade.gyro_grade = options->imu;
    if (!grade.Check().empty() || options->imu == "custom")
      return "--imu: '" + options->imu + "' is not one of none, mems, tactical, navigation";
  }
  options->config = option("config_dir", "config");
  options->motion_only = option("motion_only", "false") == "true";
  options->noise_free = option("noise_free", "false") == "true";
  options->dump_dir = option("dump_dir", "");
  for (auto [text, list] : {std::make_pair(option("modes", "refined,opencv,truth"), &options->modes),
                            std::make_pair(option("scenarios", "desert_ridge_5m,desert_ridge_2.5m,crater,mars_yard_1m"),
                                           &options->scenarios)}) {
    std::stringstream stream(text);
    std::string item;
    while (std::getline(stream, item, ',')) list->push_back(item);
  }
  for (const std::string& mode : options->modes) {
    if (mode != "refined" && mode != "sparse" && mode != "refined_truth" && mode != "opencv" && mode != "truth" &&
        mode != "prior") {
      return "--modes: '" + mode + "' is not one of refined, sparse, refined_truth, opencv, truth, prior";
    }
  }
  for (const std::string& wanted : options->scenarios) {
    const auto known = std::find_if(Scenarios().begin(), Scenarios().end(),
                                    [&](const Scenario& scenario) { return scenario.name == wanted; });
    if (known != Scenarios().end() && known->overlay.empty() && options->policy_pair > 0)
      return "--policy_pair: '" + wanted + "' pairs fixed frames, not a baseline policy's";
    if (known == Scenarios().end()) {
      std::string names;
      for (const Scenario& scenario : Scenarios()) names += (names.empty() ? "" : ", ") + scenario.name;
      return "--scenarios: '" + wanted + "' is not one of " + names;
    }
  }
  const std::string loaded = wbs::LoadYamlSections(options->config + "/wide_baseline_stereo.yaml", pipeline->Sections());
  if (!loaded.empty()) return loaded;
  // Any pipeline key overrides the YAML, e.g. --dense_refinement.enabled false.
  return wbs::ApplyCommandLine(line,
                               {"pairs", "first_seed", "policy_pair", "config_dir", "heading_sign", "modes", "scenarios", "json",
                                "motion_only", "noise_free", "dump_dir", "scale_std_percent", "sigma_model", "imu"},
                               pipeline->Fields());
}

}  // namespace

int main(int argc, char** argv) {
  const wbs::CommandLine line = wbs::ParseCommandLine(argc, argv, {"motion_only", "noise_free"});
  BenchmarkOptions options;
  wbs::PairPipelineOptions base_pipeline;
  const std::string problem = ParseOptions(line, &options, &base_pipeline);
  if (!problem.empty()) {
    std::cerr << problem << "\n";
    return 2;
  }
  const wbs::PairStages stages = options.motion_only ? wbs::PairStages::kMotionOnly : wbs::PairStages::kAll;
  std::ostringstream json, rows;
  json << "{\"pairs_per_scenario\": " << options.pairs << ", \"first_seed\": " << options.first_seed
       << ", \"heading_sign\": " << options.heading_sign << ", \"imu\": " << wbs::JsonString(options.imu)
       << ", \"scenarios\": {";
  bool first_scenario = true, first_row = true;
  for (const Scenario& entry : Scenarios()) {
    if (std::find(options.scenarios.begin(), options.scenarios.end(), entry.name) == options.scenarios.end()) continue;
    std::map<std::string, ModeRecord> by_mode;
    double baseline = 0;
    // The overlay's pipeline keys for this scenario, over the command line's.
    wbs::PairPipelineOptions pipeline = base_pipeline;
    if (!entry.overlay.empty()) {
      const std::string error = wbs::LoadYamlSections(options.config + "/" + entry.overlay, pipeline.Sections());
      if (!error.empty()) {
        std::cerr << error << "\n";
        return 2;
      }
    }
    for (int seed = options.first_seed; seed < options.first_seed + options.pairs; ++seed) {
      SimulatedPair pair;
      const std::string error =
          SimulatePair(entry, options, seed, pipeline, &pair);
      if (!error.empty()) {
        std::cerr << entry.name << " seed " << seed << ": " << error << "\n";
        return 2;
      }
      if (!pair.gyro_problem.empty()) std::cerr << entry.name << " seed " << seed << ": gyro: " << pair.gyro_problem << "\n";
      baseline = pair.truth.translation().norm();
      for (const std::string& mode : options.modes) {
        double seconds_motion = NAN;
        const wbs::PairResult result = RunMode(mode, pair, pipeline, stages, &seconds_motion);
        if (result.ok && !result.motion.diagnostics.dense_failure.empty())
          std::cerr << entry.name << " seed " << seed << " " << mode << ": dense: " << result.motion.diagnostics.dense_failure << "\n";
        rows << (first_row ? "" : ",") << "\n  "
             << RecordPair(entry.name, seed, mode, pair, result, seconds_motion, options, pipeline, &by_mode[mode]);
        first_row = false;
      }
    }
    std::printf("\n== %s (frames %d-%d, baseline %.2f m), seeds %d-%d; odometry: the scenario's model%s; gyro: %s; "
                "stated sigma_B %.1f %%\n",
                entry.name.c_str(), entry.first, entry.second, baseline, options.first_seed,
                options.first_seed + options.pairs - 1,
                options.scale_std_percent > 0 ? (", scale N(0, " + std::to_string(options.scale_std_percent) + " %)").c_str() : "",
                options.imu.c_str(), 100 * pipeline.triangulation.baseline_std_fraction);
    if (!entry.overlay.empty()) {
      std::printf("   pairs formed by config/%s's baseline policy: its pair %d (0 = the first), after the earlier ones"
                  " ran and their yaw sigma went back to it\n", entry.overlay.c_str(), options.policy_pair);
    }
    json << (first_scenario ? "" : ",") << "\n \"" << entry.name << "\": {\"baseline_m\": " << wbs::JsonNumber(baseline)
         << ", \"modes\": {";
    first_scenario = false;
    bool first_mode = true;
    for (const std::string& mode : options.modes) {
      json << (first_mode ? "" : ",") << "\n  \"" << mode << "\": " << SummariseMode(mode, by_mode[mode]);
      first_mode = false;
    }
    json << "}}";
    std::fflush(stdout);
  }
  json << "\n}, \"rows\": [" << rows.str() << "\n]}\n";
  if (line.options.count("json")) std::ofstream(line.options.at("json")) << json.str();
  return 0;
}
