// dense_benchmark DATA_DIR [--algorithms ml,sgbm,bm]
// Accuracy and speed of the dense matchers on the real data in DATA_DIR (../shared/data), all
// algorithms in one run, on non-occluded ground-truth pixels:
//   Middlebury 2014 trainingQ and Middlebury 2001/2003: bad-1 %, bad-2 % (on estimates),
//   bad-2 with missing counted bad, mean |error|, density; KITTI 2012: > 3 px %, density.
// The disparity range is the dataset's own (calib.txt ndisp, info.txt), 128 for KITTI.
#include "wide_baseline_stereo/scoring/dataset_io.h"
#include "wide_baseline_stereo/stereo/dense_matching.h"

#include <opencv2/imgproc.hpp>

#include <sys/resource.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>

namespace wbs = wide_baseline_stereo;

namespace {

struct Totals {
  double evaluated = 0, estimated = 0, bad1 = 0, bad2 = 0, bad3 = 0, absolute = 0, seconds = 0;
  int pairs = 0;
};

}  // namespace

int main(int argc, char** argv) {
  const wbs::CommandLine line = wbs::ParseCommandLine(argc, argv, {});
  if (line.positional.size() != 1) {
    std::cerr << "usage: dense_benchmark DATA_DIR [--algorithms ml,sgbm,bm]\n";
    return 2;
  }
  std::vector<std::string> algorithms = {"ml", "sgbm", "bm"};
  if (line.options.count("algorithms")) {
    algorithms.clear();
    std::stringstream list(line.options.at("algorithms"));
    std::string name;
    while (std::getline(list, name, ',')) algorithms.push_back(name);
  }
  const std::filesystem::path data(line.positional[0]);
  const struct {
    const char* folder;
    wbs::DatasetFormat format;
    bool kitti;
  } sets[] = {{"middlebury2014-MiddEval3-trainingQ", wbs::DatasetFormat::kMiddlebury2014, false},
              {"middlebury-v2-localexp", wbs::DatasetFormat::kMiddlebury2003, false},
              {"kitti2012-stereo-m3n", wbs::DatasetFormat::kKitti, true}};
  std::printf("OpenCV threads %d\n", cv::getNumThreads());
  for (const auto& set : sets) {
    const wbs::DatasetLoad load = wbs::LoadDataset(set.format, (data / set.folder).string());
    if (load.samples.empty()) {
      std::printf("\n%s: absent or unreadable, skipped\n", set.folder);
      continue;
    }
    std::printf("\n== %s (%zu pairs)\n", set.folder, load.samples.size());
    if (set.kitti) {
      std::printf("%-6s %9s %12s %9s %9s\n", "algo", ">3px %", ">3px inv %", "density%", "s/pair");
    } else {
      std::printf("%-6s %8s %8s %11s %9s %9s %9s\n", "algo", "bad-1 %", "bad-2 %", "bad-2 inv %",
                  "mean err", "density%", "s/pair");
    }
    for (const std::string& algorithm : algorithms) {
      Totals t;
      for (const wbs::StereoSample& sample : load.samples) {
        wbs::DenseMatchOptions options;
        options.algorithm = algorithm;
        const std::string problem = wbs::ApplyCommandLine(line, {"algorithms"}, options.Fields());
        if (!problem.empty()) {
          std::cerr << problem << "\n";
          return 2;
        }
        options.num_disparities = sample.disparity_range > 0 ? sample.disparity_range : 128;
        const wbs::DisparityResult result =
            wbs::ComputeDisparity(wbs::ToGray(sample.left), wbs::ToGray(sample.right), options);
        if (!result.error.empty()) {
          std::cerr << sample.name << ": " << result.error << "\n";
          continue;
        }
        ++t.pairs;
        t.seconds += result.seconds;
        for (int y = 0; y < sample.disparity.rows; ++y) {
          for (int x = 0; x < sample.disparity.cols; ++x) {
            const float truth = sample.disparity.at<float>(y, x);
            if (!std::isfinite(truth) || truth <= 0) continue;
            if (!sample.occlusion_mask.empty() &&
                sample.occlusion_mask.at<uint8_t>(y, x) != wbs::kMaskVisible) {
              continue;
            }
            ++t.evaluated;
            const float estimate = result.disparity.at<float>(y, x);
            if (!std::isfinite(estimate)) continue;
            ++t.estimated;
            const double error = std::abs(estimate - truth);
            t.absolute += error;
            t.bad1 += error > 1.0;
            t.bad2 += error > 2.0;
            t.bad3 += error > 3.0;
          }
        }
      }
      const double e = std::max(1.0, t.estimated), n = std::max(1.0, t.evaluated);
      if (set.kitti) {
        std::printf("%-6s %9.1f %12.1f %9.1f %9.3f\n", algorithm.c_str(), 100 * t.bad3 / e,
                    100 * (t.bad3 + t.evaluated - t.estimated) / n, 100 * t.estimated / n,
                    t.seconds / std::max(1, t.pairs));
      } else {
        std::printf("%-6s %8.1f %8.1f %11.1f %9.2f %9.1f %9.3f\n", algorithm.c_str(),
                    100 * t.bad1 / e, 100 * t.bad2 / e, 100 * (t.bad2 + t.evaluated - t.estimated) / n,
                    t.absolute / e, 100 * t.estimated / n, t.seconds / std::max(1, t.pairs));
      }
    }
  }
  // Speed on seeded random texture at 1024x768 with 128 and 256 disparities, same run.
  std::printf("\n== speed, 1024x768 random texture (seed 1)\n%-6s %10s %10s\n", "algo", "128 d s",
              "256 d s");
  cv::Mat small(96, 128, CV_8U), left, right;
  cv::RNG(1).fill(small, cv::RNG::UNIFORM, 0, 255);
  cv::resize(small, left, {1024, 768}, 0, 0, cv::INTER_CUBIC);
  cv::warpAffine(left, right, cv::Mat(cv::Matx23d(1, 0, -40, 0, 1, 0)), left.size());
  for (const std::string& algorithm : algorithms) {
    double seconds[2];
    for (int k = 0; k < 2; ++k) {
      wbs::DenseMatchOptions options;
      options.algorithm = algorithm;
      options.num_disparities = k == 0 ? 128 : 256;
      seconds[k] = wbs::ComputeDisparity(left, right, options).seconds;
    }
    std::printf("%-6s %10.3f %10.3f\n", algorithm.c_str(), seconds[0], seconds[1]);
  }
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  std::printf("\npeak memory %.0f MiB\n", usage.ru_maxrss / 1024.0);
  return 0;
}
