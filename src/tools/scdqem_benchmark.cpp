// scdqem_benchmark [KITTI_DIR] [--repeat N]: speed of SCDQEM scoring, our SURF against OpenCV's
// SIFT on the same images in the same run. Without KITTI_DIR it uses seeded synthetic
// 1242x375 pairs. Prints seconds and ratios; not a test (timings on shared machines are noisy).
#include "wide_baseline_stereo/scoring/dataset_io.h"
#include "wide_baseline_stereo/scoring/scdqem.h"

#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>

namespace wbs = wide_baseline_stereo;

namespace {

double Seconds(const std::function<void()>& work, int repeat) {
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < repeat; ++i) work();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / repeat;
}

}  // namespace

int main(int argc, char** argv) {
  std::string kitti_dir;
  int repeat = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string argument = argv[i];
    if (argument == "--repeat" && i + 1 < argc) repeat = std::max(1, std::atoi(argv[++i]));
    else kitti_dir = argument;
  }
  std::vector<std::pair<cv::Mat, cv::Mat>> pairs;
  if (!kitti_dir.empty()) {
    const wbs::DatasetLoad load = wbs::LoadDataset(wbs::DatasetFormat::kKitti, kitti_dir);
    for (const auto& error : load.errors) std::cerr << "error: " << error << "\n";
    for (const auto& sample : load.samples) pairs.emplace_back(wbs::ToGray(sample.left), wbs::ToGray(sample.right));
  }
  if (pairs.empty()) {
    std::cout << "(synthetic 1242x375 pairs, seed 1)\n";
    cv::RNG rng(1);
    for (int i = 0; i < 4; ++i) {
      cv::Mat small(47, 156, CV_8U), left;
      rng.fill(small, cv::RNG::UNIFORM, 0, 255);
      cv::resize(small, left, {1242, 375}, 0, 0, cv::INTER_CUBIC);
      cv::Mat right;
      cv::warpAffine(left, right, cv::Mat(cv::Matx23d(1, 0, -20, 0, 1, 0)), left.size());
      pairs.emplace_back(left, right);
    }
  }
  std::printf("%zu pairs of %dx%d, %d repeat(s), OpenCV threads %d\n", pairs.size(),
              pairs[0].first.cols, pairs[0].first.rows, repeat, cv::getNumThreads());

  auto score_all = [&](wbs::DetectorKind kind) {
    wbs::ScdqemOptions options;
    options.features.detector = kind;
    int kept = 0;
    const double seconds = Seconds([&] {
      kept = 0;
      for (const auto& [left, right] : pairs) {
        kept += wbs::ScoreCalibration(left, right, options).matches_kept;
      }
    }, repeat);
    return std::make_pair(seconds, kept);
  };
  auto detect_all = [&](wbs::DetectorKind kind) {
    wbs::FeatureOptions options;
    options.detector = kind;
    size_t keypoints = 0;
    const double seconds = Seconds([&] {
      keypoints = 0;
      for (const auto& pair : pairs) keypoints += wbs::DetectAndDescribe(pair.first, options).keypoints.size();
    }, repeat);
    return std::make_pair(seconds, keypoints);
  };

  const auto [surf_detect, surf_points] = detect_all(wbs::DetectorKind::kSurf);
  const auto [sift_detect, sift_points] = detect_all(wbs::DetectorKind::kSift);
  std::printf("detect+describe per image: ours SURF %.3f s (%zu kp), OpenCV SIFT %.3f s (%zu kp);"
              " SURF/SIFT time ratio %.2f\n",
              surf_detect / pairs.size(), surf_points / pairs.size(), sift_detect / pairs.size(),
              sift_points / pairs.size(), surf_detect / sift_detect);
  std::printf("%-6s %10s %12s %12s\n", "det", "s/pair", "pairs/s", "kept/pair");
  double sift_pair_s = 0;
  for (wbs::DetectorKind kind : {wbs::DetectorKind::kSurf, wbs::DetectorKind::kSift,
                                 wbs::DetectorKind::kAkaze, wbs::DetectorKind::kOrb}) {
    const auto [seconds, kept] = score_all(kind);
    const double per_pair = seconds / pairs.size();
    if (kind == wbs::DetectorKind::kSift) sift_pair_s = per_pair;
    std::printf("%-6s %10.3f %12.2f %12.1f\n", wbs::DetectorName(kind).c_str(), per_pair,
                1.0 / per_pair, static_cast<double>(kept) / pairs.size());
  }
  std::printf("(full SCDQEM pair = detect both images + brute-force match; SIFT s/pair %.3f)\n",
              sift_pair_s);
  return 0;
}
