// motion_benchmark [--pairs N] [--config-dir DIR] [--herzjesu DIR]
// Motion refinement against the OpenCV way (SIFT, ratio test 0.8, findEssentialMat with RANSAC
// 1 px, recoverPose) on the same pairs in the same run:
//   - simulated mars_yard (1 m) and desert_ridge (5 m) pairs with odometry drifting 3 % of
//     distance and 1 degree of heading, N seeds each;
//   - Strecha Herz-Jesu-P8 consecutive pairs at 1024 px with the ground truth perturbed by
//     2 degrees of rotation, 3 degrees of baseline direction and 5 % of length.
// Prints rotation and baseline-direction errors, convergence, epipolar error under prior and
// refined motion, and the time of every stage. Not a test: timings on shared machines vary.
#include "wide_baseline_stereo/evaluation/motion_opencv.h"
#include "wide_baseline_stereo/simulation/image_sequence.h"
#include "wide_baseline_stereo/simulation/terrain_simulator.h"
#include "wide_baseline_stereo/stereo/motion/motion_refinement.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <random>

namespace wbs = wide_baseline_stereo;

namespace {

struct Outcome {
  bool ok = false;
  double rotation_deg = 0, direction_deg = 0, seconds = 0;
};

struct Tally {
  std::vector<double> ours_rotation, ours_direction, cv_rotation, cv_direction, prior_rotation,
      prior_direction, epipolar_prior, epipolar_refined;
  int pairs = 0, ours_ok = 0, ours_converged = 0, cv_ok = 0;
  double seconds[6] = {0, 0, 0, 0, 0, 0};  // high-pass, features, matching, ransac, bundle, opencv
};

double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return std::nan("");
  const size_t k = static_cast<size_t>(q * (values.size() - 1));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[k];
}

double Mean(const std::vector<double>& values) {
  double sum = 0;
  for (double v : values) sum += v;
  return values.empty() ? std::nan("") : sum / values.size();
}

Outcome OpenCvWay(const cv::Mat& a, const cv::Mat& b, const wbs::PinholeCamera& camera,
                  const Eigen::Isometry3d& truth) {
  Outcome outcome;
  const auto start = std::chrono::steady_clock::now();
  Eigen::Isometry3d estimate;
  if (wbs::OpenCvTwoViewMotion(a, b, camera, &estimate)) {
    outcome.ok = true;
    outcome.rotation_deg = wbs::RotationErrorDeg(estimate, truth);
    outcome.direction_deg = wbs::DirectionErrorDeg(estimate, truth);
  }
  outcome.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return outcome;
}

void Score(const cv::Mat& a, const cv::Mat& b, const wbs::PinholeCamera& camera,
           const Eigen::Isometry3d& truth, const Eigen::Isometry3d& prior,
           const wbs::MotionOptions& options, const std::vector<cv::Point2f>& gt0,
           const std::vector<cv::Point2f>& gt1, Tally* tally) {
  ++tally->pairs;
  const wbs::MotionResult result = wbs::RefineMotion(a, b, camera, prior, options);
  const auto& d = result.diagnostics;
  tally->seconds[0] += d.seconds_high_pass;
  tally->seconds[1] += d.seconds_features;
  tally->seconds[2] += d.seconds_matching;
  tally->seconds[3] += d.seconds_ransac;
  tally->seconds[4] += d.seconds_bundle;
  tally->prior_rotation.push_back(wbs::RotationErrorDeg(prior, truth));
  tally->prior_direction.push_back(wbs::DirectionErrorDeg(prior, truth));
  // A failed refinement falls back on the prior: that is what the rover would use.
  const Eigen::Isometry3d estimate = result.ok ? result.T_cam0_cam1 : prior;
  tally->ours_ok += result.ok;
  tally->ours_converged += result.ok && d.converged;
  tally->ours_rotation.push_back(wbs::RotationErrorDeg(estimate, truth));
  tally->ours_direction.push_back(wbs::DirectionErrorDeg(estimate, truth));
  if (!gt0.empty()) {
    tally->epipolar_prior.push_back(wbs::MeanEpipolarErrorPx(gt0, gt1, camera, prior));
    tally->epipolar_refined.push_back(wbs::MeanEpipolarErrorPx(gt0, gt1, camera, estimate));
  }
  const Outcome cv = OpenCvWay(a, b, camera, truth);
  tally->seconds[5] += cv.seconds;
  tally->cv_ok += cv.ok;
  // A failed OpenCV estimate counts as 90 degrees: it gave nothing usable.
  tally->cv_rotation.push_back(cv.ok ? cv.rotation_deg : 90.0);
  tally->cv_direction.push_back(cv.ok ? cv.direction_deg : 90.0);
}

void Report(const std::string& name, const Tally& t) {
  const double n = std::max(1, t.pairs);
  std::printf("\n== %s: %d pairs\n", name.c_str(), t.pairs);
  std::printf("  refined: %d ok (%.0f %%), %d converged (%.0f %%); OpenCV: %d ok (%.0f %%)\n",
              t.ours_ok, 100.0 * t.ours_ok / n, t.ours_converged, 100.0 * t.ours_converged / n,
              t.cv_ok, 100.0 * t.cv_ok / n);
  std::printf("  %-22s %10s %10s %10s %10s\n", "error (deg)", "prior", "ours", "OpenCV",
              "ours/OpenCV");
  auto row = [&](const char* label, const std::vector<double>& prior, const std::vector<double>& ours,
                 const std::vector<double>& cv, double q) {
    const double o = Percentile(ours, q), c = Percentile(cv, q);
    std::printf("  %-22s %10.3f %10.3f %10.3f %10.2f\n", label, Percentile(prior, q), o, c, o / c);
  };
  row("rotation median", t.prior_rotation, t.ours_rotation, t.cv_rotation, 0.5);
  row("rotation 90th pct", t.prior_rotation, t.ours_rotation, t.cv_rotation, 0.9);
  row("direction median", t.prior_direction, t.ours_direction, t.cv_direction, 0.5);
  row("direction 90th pct", t.prior_direction, t.ours_direction, t.cv_direction, 0.9);
  if (!t.epipolar_prior.empty()) {
    std::printf("  epipolar error of true correspondences (mean px): prior %.2f, refined %.2f\n",
                Mean(t.epipolar_prior), Mean(t.epipolar_refined));
  }
  std::printf("  seconds per pair: high-pass %.3f, features %.3f, matching %.3f, RANSAC %.3f, "
              "bundle %.3f = %.3f ours; OpenCV way %.3f\n",
              t.seconds[0] / n, t.seconds[1] / n, t.seconds[2] / n, t.seconds[3] / n,
              t.seconds[4] / n, (t.seconds[0] + t.seconds[1] + t.seconds[2] + t.seconds[3] + t.seconds[4]) / n,
              t.seconds[5] / n);
}

wbs::MotionOptions g_options;  // the defaults, with any --section.key value of the command line

void Simulated(const std::string& yaml, int first_frame, int second_frame, int pairs, Tally* tally) {
  for (int seed = 1; seed <= pairs; ++seed) {
    wbs::ScenarioOptions scenario;
    const std::string error = scenario.LoadYaml(yaml);
    if (!error.empty()) {
      std::cerr << error << "\n";
      return;
    }
    scenario.terrain.seed = seed;
    const wbs::TerrainWorld world(scenario.terrain, wbs::PathPolyline(scenario.path, 0.5));
    const auto dense = wbs::DensePoses(scenario.path, world, scenario.odometry.rate_hz);
    const auto frames = wbs::FramePoses(scenario.path, world);
    // Odometry drifting 3 % of distance and 1 degree of heading over the pair.
    wbs::OdometryOptions odometry = scenario.odometry;
    const double distance = frames[second_frame].distance_m - frames[first_frame].distance_m;
    odometry.drift_percent = 3.0;
    odometry.heading_drift_deg_per_m = 1.0 / distance;
    const auto odom = wbs::SimulateOdometry(dense, odometry, 1000 + seed);
    auto find = [&](double time) {
      for (size_t i = 0; i < dense.size(); ++i) {
        if (std::abs(dense[i].time_s - time) < 1e-9) return i;
      }
      return size_t(0);
    };
    const size_t ia = find(frames[first_frame].time_s), ib = find(frames[second_frame].time_s);
    const Eigen::Isometry3d base_from_camera = wbs::BaseFromCamera(scenario.camera);
    const Eigen::Isometry3d wa = frames[first_frame].world_from_base() * base_from_camera;
    const Eigen::Isometry3d wb = frames[second_frame].world_from_base() * base_from_camera;
    const Eigen::Isometry3d truth = wa.inverse() * wb;
    // The odometry error accumulated between the two frames (odom = world at the start).
    const Eigen::Isometry3d odom_a = odom[ia].world_from_base() * base_from_camera;
    const Eigen::Isometry3d odom_b = odom[ib].world_from_base() * base_from_camera;
    const Eigen::Isometry3d prior = odom_a.inverse() * odom_b;
    const auto frame_a = wbs::RenderFrame(world, scenario.camera, wa, seed * 10 + 1);
    const auto frame_b = wbs::RenderFrame(world, scenario.camera, wb, seed * 10 + 2);
    const Eigen::Matrix3d K = scenario.camera.K();
    const wbs::PinholeCamera camera{K(0, 0), K(1, 1), K(0, 2), K(1, 2), scenario.camera.width,
                                    scenario.camera.height};
    // True correspondences from the depth, where frame b sees the same surface.
    std::vector<cv::Point2f> gt0, gt1;
    const Eigen::Isometry3d b_from_a = truth.inverse();
    for (int v = 8; v < frame_a.depth.rows - 8; v += 16) {
      for (int u = 8; u < frame_a.depth.cols - 8; u += 16) {
        const float z = frame_a.depth.at<float>(v, u);
        if (!std::isfinite(z)) continue;
        const Eigen::Vector3d p = b_from_a * (z * Eigen::Vector3d((u - K(0, 2)) / K(0, 0), (v - K(1, 2)) / K(1, 1), 1));
        if (p.z() <= 0) continue;
        const double x = K(0, 0) * p.x() / p.z() + K(0, 2), y = K(1, 1) * p.y() / p.z() + K(1, 2);
        if (x < 1 || y < 1 || x > camera.width - 2 || y > camera.height - 2) continue;
        const float zb = frame_b.depth.at<float>(cvRound(y), cvRound(x));
        if (!std::isfinite(zb) || std::abs(zb - p.z()) > 0.02 * p.z()) continue;
        gt0.emplace_back(static_cast<float>(u), static_cast<float>(v));
        gt1.emplace_back(static_cast<float>(x), static_cast<float>(y));
      }
    }
    Score(frame_a.mono, frame_b.mono, camera, truth, prior, g_options, gt0, gt1, tally);
    std::fprintf(stderr, "\r%s seed %d/%d", yaml.c_str(), seed, pairs);
  }
  std::fprintf(stderr, "\n");
}

void HerzJesu(const std::string& dir, Tally* tally) {
  std::mt19937_64 random(2026);
  std::normal_distribution<double> gaussian(0, 1);
  auto random_axis = [&]() { return Eigen::Vector3d(gaussian(random), gaussian(random), gaussian(random)).normalized(); };
  for (int i = 0; i + 1 < 8; ++i) {
    char a_name[64], b_name[64];
    std::snprintf(a_name, sizeof(a_name), "%04d", i);
    std::snprintf(b_name, sizeof(b_name), "%04d", i + 1);
    Eigen::Matrix3d K;
    Eigen::Isometry3d wa, wb;
    if (!wbs::ReadStrechaCamera(dir + "/gt_dense_cameras/" + a_name + ".jpg.camera", &K, &wa) ||
        !wbs::ReadStrechaCamera(dir + "/gt_dense_cameras/" + b_name + ".jpg.camera", &K, &wb)) {
      std::cerr << dir << ": cannot read the cameras of pair " << i << "\n";
      return;
    }
    cv::Mat a = cv::imread(dir + "/images/" + a_name + ".jpg", cv::IMREAD_GRAYSCALE);
    cv::Mat b = cv::imread(dir + "/images/" + b_name + ".jpg", cv::IMREAD_GRAYSCALE);
    if (a.empty() || b.empty()) {
      std::cerr << dir << ": cannot read the images of pair " << i << "\n";
      return;
    }
    const double scale = 1024.0 / a.cols;
    cv::resize(a, a, {}, scale, scale, cv::INTER_AREA);
    cv::resize(b, b, {}, scale, scale, cv::INTER_AREA);
    // Pixel centres: x' = (x + 0.5) s - 0.5.
    const wbs::PinholeCamera camera{K(0, 0) * scale, K(1, 1) * scale, (K(0, 2) + 0.5) * scale - 0.5,
                                    (K(1, 2) + 0.5) * scale - 0.5, a.cols, a.rows};
    const Eigen::Isometry3d truth = wa.inverse() * wb;
    // Prior: 2 degrees of rotation, 3 degrees of baseline direction, 5 % of length.
    Eigen::Isometry3d prior = truth;
    prior.linear() = Eigen::AngleAxisd(2.0 * M_PI / 180, random_axis()).toRotationMatrix() * truth.linear();
    Eigen::Vector3d axis = random_axis().cross(truth.translation()).normalized();
    prior.translation() = Eigen::AngleAxisd(3.0 * M_PI / 180, axis) * truth.translation() * 1.05;
    wbs::MotionOptions options = g_options;
    options.matching.min_depth_m = 2.0;  // a facade a few metres to tens of metres away
    options.matching.max_depth_m = 200.0;
    Score(a, b, camera, truth, prior, options, {}, {}, tally);
  }
}

}  // namespace

int main(int argc, char** argv) {
  const wbs::CommandLine line = wbs::ParseCommandLine(argc, argv, {});
  const int pairs = line.options.count("pairs") ? std::stoi(line.options.at("pairs")) : 50;
  const std::string problem =
      wbs::ApplyCommandLine(line, {"pairs", "config_dir", "herzjesu"}, g_options.Fields());
  if (!problem.empty() || !g_options.Check().empty()) {
    std::cerr << "motion_benchmark: " << problem << g_options.Check() << "\n";
    return 2;
  }
  const std::string config = line.options.count("config_dir") ? line.options.at("config_dir") : "config";
  std::printf("motion_benchmark: %d seeded pairs per scenario, OpenCV threads %d\n", pairs,
              cv::getNumThreads());
  Tally mars, desert, herz;
  Simulated(config + "/scenarios/mars_yard.yaml", 0, 5, pairs, &mars);    // 1 m baseline
  Simulated(config + "/scenarios/desert_ridge.yaml", 0, 2, pairs, &desert);  // 5 m baseline
  Report("mars_yard, frames 0-5 (1 m), 1024x768", mars);
  Report("desert_ridge, frames 0-2 (5 m), 1024x768", desert);
  if (line.options.count("herzjesu")) {
    HerzJesu(line.options.at("herzjesu"), &herz);
    Report("Herz-Jesu-P8 consecutive pairs, 1024 px wide", herz);
  }
  return 0;
}
