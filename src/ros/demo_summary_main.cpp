// demo_summary --truth-bag SIM.bag --out DIR [--nodelet /wide_baseline_stereo] [--timeout 900]
// Listens to the nodelet while the simulator bag plays (launch/demo.launch), then scores what
// it published against the bag's ground truth and writes DIR/summary.json, DIR/points.ply,
// DIR/disparity.png, DIR/left_rect.png and DIR/right_rect.png (of the pair with most points).
#include "stereo_output_evaluation.h"
#include "wide_baseline_stereo/options_io.h"
#include "wide_baseline_stereo/stereo/geometry/triangulation.h"

#include <opencv2/imgcodecs.hpp>
#include <ros/ros.h>

#include <filesystem>
#include <fstream>
#include <iostream>

namespace wbs = wide_baseline_stereo;

int main(int argc, char** argv) {
  ros::init(argc, argv, "demo_summary");
  const wbs::CommandLine line = wbs::ParseCommandLine(argc, argv, {});
  if (!line.error.empty() || !line.options.count("truth_bag") || !line.options.count("out")) {
    std::cerr << "usage: demo_summary --truth-bag SIM.bag --out DIR [--nodelet NS] [--timeout S]\n";
    return 2;
  }
  const std::string out = line.options.at("out");
  const std::string ns = line.options.count("nodelet") ? line.options.at("nodelet") : "/wide_baseline_stereo";
  const double timeout_s = line.options.count("timeout") ? std::stod(line.options.at("timeout")) : 900.0;
  wbs::SimulatorTruth truth;
  const std::string error = truth.Load(line.options.at("truth_bag"));
  if (!error.empty()) {
    std::cerr << "demo_summary: " << error << "\n";
    return 2;
  }
  ros::NodeHandle node;
  wbs::OutputCollector collector(node, ns);
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const ros::WallTime start = ros::WallTime::now();
  int stable = 0;
  // Done once the nodelet has seen every image of the bag and has stayed idle for 3 s.
  while (ros::ok() && stable < 3) {
    ros::WallDuration(1.0).sleep();
    if ((ros::WallTime::now() - start).toSec() > timeout_s) {
      std::cerr << "demo_summary: timed out after " << timeout_s << " s waiting for the nodelet\n";
      break;
    }
    stable = collector.Idle(static_cast<long>(truth.image_count())) ? stable + 1 : 0;
  }
  spinner.stop();
  std::filesystem::create_directories(out);
  std::vector<wbs::PairEvaluation> evaluations;
  std::vector<wbs::PairScore> scores;
  const wbs::ScdqemOptions scdqem;
  const auto pairs = collector.Pairs();
  const wbs::PairOutputs* richest = nullptr;
  for (const auto& [stamp, pair] : pairs) {
    evaluations.push_back(wbs::EvaluatePair(pair, truth, scdqem));
    if (evaluations.back().scdqem.error.empty()) scores.push_back(evaluations.back().scdqem);
    if (pair.cloud && (!richest || pair.cloud->width * pair.cloud->height > richest->cloud->width * richest->cloud->height)) {
      richest = &pair;
    }
  }
  const std::string summary = out + "/summary.json";
  std::ofstream(summary) << wbs::SummaryJson(line.options.at("truth_bag"), evaluations,
                                             wbs::AggregateScores(scores, scdqem), collector.LatestDiagnostics());
  std::cout << "demo_summary: " << evaluations.size() << " pairs; wrote " << summary << "\n";
  if (richest) {
    wbs::WritePly(out + "/points.ply", wbs::CloudPoints(*richest->cloud));
    if (!richest->disparity.empty()) {
      cv::imwrite(out + "/disparity.png",
                  wbs::ColourDisparity(richest->disparity, richest->motion.max_disparity_px));
    }
    if (!richest->left_rect.empty()) cv::imwrite(out + "/left_rect.png", richest->left_rect);
    if (!richest->right_rect.empty()) cv::imwrite(out + "/right_rect.png", richest->right_rect);
    std::cout << "demo_summary: the pair " << richest->motion.earlier_stamp.toSec() << " -> "
              << richest->motion.later_stamp.toSec() << " s (" << richest->cloud->width * richest->cloud->height
              << " points): " << out << "/points.ply, disparity.png, left_rect.png, right_rect.png\n";
  }
  for (const wbs::PairEvaluation& e : evaluations) {
    std::cout << "  pair " << e.earlier_stamp_s << " -> " << e.later_stamp_s << " s, baseline " << e.baseline_m
              << " m: " << (e.ok ? "ok" : "failed: " + e.failure) << "; rotation error " << e.rotation_error_deg
              << " deg (odometry " << e.prior_rotation_error_deg << "), direction error " << e.direction_error_deg
              << " deg (odometry " << e.prior_direction_error_deg << "), " << e.points << " points, depth error median "
              << 100 * e.depth.median_abs_relative << " %, latency " << e.latency_s << " s\n";
  }
  return evaluations.empty() ? 1 : 0;
}
