// dense_benchmark DATA_DIR [--algorithms ml,ml_sgm,sgbm,bm] [--repeats 5] [--speed-only]
//                 [--memory] [--throughput [--pairs 8]] [--per-pair] [--save-dir DIR]
//                 [--pairs-at-once 1] [--OPTION VALUE ...]   (any DenseMatchOptions key, e.g.
//                 --sgm_cost intensity)
// Accuracy and speed of the dense matchers on the real data in DATA_DIR (../shared/data), all
// algorithms in one run, on non-occluded ground-truth pixels. An algorithm may name an ml_sgm
// kernel (ml_sgm:baseline, ml_sgm:scalar) and options of its own (ml_sgm@sgm_p2_edge_dn=0). Speed:
// seeded random texture at 1024x768 with 128, 256 and 512 disparities, the algorithms interleaved
// in each of --repeats rounds, best and median, and each as a ratio to sgbm's (SGBM_3WAY) in the
// same rounds. --throughput instead times --pairs such pairs (seeds 1..N) one at a time (each on
// both of OpenCV's threads) and two at once (ComputeDisparities: each pair on one thread), best
// of the interleaved rounds, in pairs per second, sgbm always among them. --memory instead runs
// ml_sgm once at 2048x1536 with 512 disparities and prints the peak resident memory.
//   Middlebury 2014 trainingQ and Middlebury 2001/2003: bad-1 %, bad-2 % (on estimates),
//   bad-2 with missing counted bad, mean |error|, density; KITTI 2012: > 3 px %, density. Then
//   a held-out pair that chose no setting: KITTI 2015 000046 (the same figures).
// The disparity range is the dataset's own (calib.txt ndisp, info.txt), 128 for KITTI.
// --pairs-at-once 2 matches a set's pairs two at once (ComputeDisparities), each on one thread,
// with the figures of one at a time (ml_sgm's bands of rows do not follow the thread count).
// --per-pair adds a row per pair; --save-dir writes each disparity as DIR/SET_PAIR_ALGO.pfm
// (NaN where undefined), for looking at where the errors lie.
#include "wide_baseline_stereo/scoring/dataset_io.h"
#include "wide_baseline_stereo/stereo/dense/dense_matching.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <sys/resource.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <sstream>

namespace wbs = wide_baseline_stereo;

namespace {

// "ml_sgm:baseline" -> algorithm ml_sgm, kernel baseline; "ml_sgm@sgm_p2_edge_dn=0" also sets
// that option, so that two settings of one matcher are timed in the same rounds. "" or the error.
std::string ApplyAlgorithm(const std::string& name, wbs::DenseMatchOptions* options) {
  const size_t at = name.find('@');
  const std::string matcher = name.substr(0, at);
  const size_t colon = matcher.find(':');
  options->algorithm = matcher.substr(0, colon);
  if (colon != std::string::npos) options->sgm_kernel = matcher.substr(colon + 1);
  for (size_t begin = at; begin != std::string::npos;) {
    const size_t end = name.find('@', begin + 1);
    const std::string setting =
        name.substr(begin + 1, end == std::string::npos ? end : end - begin - 1);
    const size_t equals = setting.find('=');
    if (equals == std::string::npos) return name + ": '" + setting + "' is not KEY=VALUE";
    const std::string problem = wbs::SetOptionField(options->Fields(), setting.substr(0, equals),
                                                    setting.substr(equals + 1));
    if (!problem.empty()) return name + ": " + problem;
    begin = end;
  }
  return "";
}

// A whole-number option of this tool, at least `minimum`; exits 2 naming it when it is not one.
int IntOption(const wbs::CommandLine& line, const std::string& key, int fallback, int minimum) {
  int value = fallback;
  if (line.options.count(key)) {
    const std::string problem = wbs::SetOptionField({{key, &value}}, key, line.options.at(key));
    if (!problem.empty() || value < minimum) {
      std::string flag = key;
      std::replace(flag.begin(), flag.end(), '_', '-');
      std::cerr << "--" << flag << ": '" << line.options.at(key) << "' is not a whole number >= "
                << minimum << "\n";
      std::exit(2);
    }
  }
  return value;
}

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n == 0 ? NAN : (n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]));
}

void RandomTexturePair(cv::Size size, int shift, cv::Mat* left, cv::Mat* right, uint64_t seed = 1) {
  cv::Mat small(size.height / 8, size.width / 8, CV_8U);
  cv::RNG(seed).fill(small, cv::RNG::UNIFORM, 0, 255);
  cv::resize(small, *left, size, 0, 0, cv::INTER_CUBIC);
  cv::warpAffine(*left, *right, cv::Mat(cv::Matx23d(1, 0, -shift, 0, 1, 0)), left->size());
}

struct Totals {
  double evaluated = 0, estimated = 0, bad1 = 0, bad2 = 0, bad3 = 0, absolute = 0, seconds = 0;
  int pairs = 0;
  void Add(const Totals& other) {
    evaluated += other.evaluated;
    estimated += other.estimated;
    bad1 += other.bad1;
    bad2 += other.bad2;
    bad3 += other.bad3;
    absolute += other.absolute;
    seconds += other.seconds;
    pairs += other.pairs;
  }
};

// One table row: KITTI's > 3 px figures or Middlebury's bad-1 / bad-2.
void PrintRow(const std::string& label, bool kitti, const Totals& t) {
  const double e = std::max(1.0, t.estimated), n = std::max(1.0, t.evaluated);
  if (kitti) {
    std::printf("%-6s %9.1f %12.1f %9.1f %9.3f\n", label.c_str(), 100 * t.bad3 / e,
                100 * (t.bad3 + t.evaluated - t.estimated) / n, 100 * t.estimated / n,
                t.seconds / std::max(1, t.pairs));
  } else {
    std::printf("%-6s %8.1f %8.1f %11.1f %9.2f %9.1f %9.3f\n", label.c_str(), 100 * t.bad1 / e,
                100 * t.bad2 / e, 100 * (t.bad2 + t.evaluated - t.estimated) / n, t.absolute / e,
                100 * t.estimated / n, t.seconds / std::max(1, t.pairs));
  }
}

}  // namespace

int main(int argc, char** argv) {
  const wbs::CommandLine line =
      wbs::ParseCommandLine(argc, argv, {"speed_only", "memory", "per_pair", "throughput"});
  if (!line.error.empty() || line.positional.size() != 1) {
    if (!line.error.empty()) std::cerr << line.error << "\n";
    std::cerr << "usage: dense_benchmark DATA_DIR [--algorithms ml,ml_sgm,sgbm,bm] [--repeats 5] "
                 "[--speed-only]"
                 " [--memory] [--throughput [--pairs 8]] [--per-pair] [--save-dir DIR]"
                 " [--pairs-at-once 1] [--OPTION VALUE ...]"
                 " (DenseMatchOptions keys)\n";
    return 2;
  }
  std::vector<std::string> algorithms = {"ml", "ml_sgm", "sgbm", "bm"};
  if (line.options.count("algorithms")) {
    algorithms.clear();
    std::stringstream list(line.options.at("algorithms"));
    std::string name;
    while (std::getline(list, name, ',')) algorithms.push_back(name);
  }
  const std::vector<std::string> own = {"algorithms", "repeats",    "speed_only",
                                        "memory",     "per_pair",   "save_dir",
                                        "throughput", "pairs",      "pairs_at_once"};
  const bool per_pair = line.options.count("per_pair") > 0;
  const std::string save_dir = line.options.count("save_dir") ? line.options.at("save_dir") : "";
  if (!save_dir.empty()) {
    std::error_code failed;
    std::filesystem::create_directories(save_dir, failed);
    if (failed) {
      std::cerr << "--save-dir " << save_dir << ": " << failed.message() << "\n";
      return 2;
    }
  }
  auto options_for = [&](const std::string& algorithm, wbs::DenseMatchOptions* options) {
    const std::string problem = wbs::ApplyCommandLine(line, own, options->Fields());
    if (!problem.empty()) {
      std::cerr << problem << "\n";
      std::exit(2);
    }
    const std::string setting = ApplyAlgorithm(algorithm, options);
    if (!setting.empty()) {
      std::cerr << setting << "\n";
      std::exit(2);
    }
  };
  if (line.options.count("memory")) {
    cv::Mat left, right;
    RandomTexturePair({2048, 1536}, 200, &left, &right);
    wbs::DenseMatchOptions options;
    options_for("ml_sgm", &options);
    options.num_disparities = 512;
    const wbs::DisparityResult result = wbs::ComputeDisparity(left, right, options);
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    std::printf(
        "ml_sgm (%s) 2048x1536, 512 disparities: %.3f s, %d estimates, peak memory %.0f MiB %s\n",
        result.kernel.c_str(), result.seconds, result.valid, usage.ru_maxrss / 1024.0,
        result.error.c_str());
    return result.error.empty() ? 0 : 1;
  }
  const int repeats = IntOption(line, "repeats", 5, 1);
  const int pairs_at_once = IntOption(line, "pairs_at_once", 1, 1);
  if (line.options.count("throughput")) {
    const int pairs = IntOption(line, "pairs", 8, 2);
    std::vector<cv::Mat> lefts(pairs), rights(pairs);
    for (int i = 0; i < pairs; ++i) {
      RandomTexturePair({1024, 768}, 40, &lefts[i], &rights[i], 1 + i);
    }
    std::printf("OpenCV threads %d\n\n== throughput, %d pairs of 1024x768 random texture, %d "
                "interleaved rounds, best\n", cv::getNumThreads(), pairs, repeats);
    std::printf("%-24s %6s %14s %14s %8s %16s\n", "algo", "disp", "1 at once p/s",
                "2 at once p/s", "gain", "2 at once vs sgbm");
    std::vector<std::string> timed = algorithms;
    if (std::find(timed.begin(), timed.end(), "sgbm") == timed.end()) timed.push_back("sgbm");
    for (int disparities : {128, 256, 512}) {
      // best[a][m]: the fastest round of algorithm a, m + 1 pairs at once.
      std::vector<std::array<double, 2>> best(timed.size(), {1e30, 1e30});
      for (int round = 0; round < repeats; ++round) {
        for (size_t a = 0; a < timed.size(); ++a) {
          wbs::DenseMatchOptions options;
          options_for(timed[a], &options);
          options.num_disparities = disparities;
          for (int at_once = 1; at_once <= 2; ++at_once) {
            const auto start = std::chrono::steady_clock::now();
            const std::vector<wbs::DisparityResult> results =
                wbs::ComputeDisparities(lefts, rights, options, at_once);
            const double seconds =
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            for (const wbs::DisparityResult& result : results) {
              if (!result.error.empty()) {
                std::cerr << timed[a] << ": " << result.error << "\n";
                return 1;
              }
            }
            best[a][at_once - 1] = std::min(best[a][at_once - 1], seconds);
          }
        }
      }
      const size_t sgbm =
          std::find(timed.begin(), timed.end(), "sgbm") - timed.begin();
      for (size_t a = 0; a < timed.size(); ++a) {
        const double one = pairs / best[a][0], two = pairs / best[a][1];
        std::printf("%-24s %6d %14.2f %14.2f %7.2fx %15.2fx\n", timed[a].c_str(), disparities,
                    one, two, two / one, two / (pairs / best[sgbm][1]));
      }
    }
    return 0;
  }
  const bool speed_only = line.options.count("speed_only") > 0;
  const std::filesystem::path data(line.positional[0]);
  const struct {
    const char* folder;
    wbs::DatasetFormat format;
    bool kitti;
  } sets[] = {{"middlebury2014-MiddEval3-trainingQ", wbs::DatasetFormat::kMiddlebury2014, false},
              {"middlebury-v2-localexp", wbs::DatasetFormat::kMiddlebury2003, false},
              {"kitti2012-stereo-m3n", wbs::DatasetFormat::kKitti, true},
              // Held out: no setting was chosen on it. Its truth includes occluded pixels, so
              // the missing-counted figure counts them too.
              {"kitti2015-stereo-sttr", wbs::DatasetFormat::kKitti, true}};
  std::printf("OpenCV threads %d\n", cv::getNumThreads());
  // The wall time of each algorithm's matching over all sets (--pairs-at-once's throughput).
  std::map<std::string, double> matching_seconds;
  std::map<std::string, int> matched_pairs;
  for (const auto& set : sets) {
    if (speed_only) break;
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
      std::vector<cv::Mat> lefts, rights;
      std::vector<wbs::DenseMatchOptions> options(load.samples.size());
      for (size_t i = 0; i < load.samples.size(); ++i) {
        const wbs::StereoSample& sample = load.samples[i];
        options_for(algorithm, &options[i]);
        options[i].num_disparities = sample.disparity_range > 0 ? sample.disparity_range : 128;
        lefts.push_back(wbs::ToGray(sample.left));
        rights.push_back(wbs::ToGray(sample.right));
      }
      const auto matching_start = std::chrono::steady_clock::now();
      const std::vector<wbs::DisparityResult> results =
          wbs::ComputeDisparities(lefts, rights, options, pairs_at_once);
      matching_seconds[algorithm] +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - matching_start).count();
      matched_pairs[algorithm] += static_cast<int>(load.samples.size());
      for (size_t i = 0; i < load.samples.size(); ++i) {
        const wbs::StereoSample& sample = load.samples[i];
        const wbs::DisparityResult& result = results[i];
        if (!result.error.empty()) {
          std::cerr << sample.name << ": " << result.error << "\n";
          continue;
        }
        if (!save_dir.empty()) {
          std::string file = std::string(set.folder) + "_" + sample.name + "_" + algorithm;
          std::replace(file.begin(), file.end(), '/', '_');
          std::replace(file.begin(), file.end(), ':', '_');
          const std::string path = (std::filesystem::path(save_dir) / (file + ".pfm")).string();
          if (!cv::imwrite(path, result.disparity)) std::cerr << path << ": not written\n";
        }
        Totals pair;  // this pair's counts, then added to the set's
        pair.pairs = 1;
        pair.seconds = result.seconds;
        for (int y = 0; y < sample.disparity.rows; ++y) {
          for (int x = 0; x < sample.disparity.cols; ++x) {
            const float truth = sample.disparity.at<float>(y, x);
            if (!std::isfinite(truth) || truth <= 0) continue;
            if (!sample.occlusion_mask.empty() &&
                sample.occlusion_mask.at<uint8_t>(y, x) != wbs::kMaskVisible) {
              continue;
            }
            ++pair.evaluated;
            const float estimate = result.disparity.at<float>(y, x);
            if (!std::isfinite(estimate)) continue;
            ++pair.estimated;
            const double error = std::abs(estimate - truth);
            pair.absolute += error;
            pair.bad1 += error > 1.0;
            pair.bad2 += error > 2.0;
            pair.bad3 += error > 3.0;
          }
        }
        if (per_pair) PrintRow("  " + sample.name, set.kitti, pair);
        t.Add(pair);
      }
      PrintRow(algorithm, set.kitti, t);
    }
  }
  if (!matched_pairs.empty()) {
    std::printf("\n== matching wall time over the sets, %d pair(s) at once\n", pairs_at_once);
    for (const auto& [algorithm, pairs] : matched_pairs) {
      std::printf("%-24s %4d pairs %8.2f s %8.2f pairs/s\n", algorithm.c_str(), pairs,
                  matching_seconds[algorithm], pairs / std::max(1e-9, matching_seconds[algorithm]));
    }
  }
  // Speed: the algorithms interleaved in every round, so that the machine's drift hits all alike.
  cv::Mat left, right;
  RandomTexturePair({1024, 768}, 40, &left, &right);
  std::printf("\n== speed, 1024x768 random texture (seed 1), %d interleaved rounds\n", repeats);
  std::printf("%-24s %6s %9s %9s %11s %13s\n", "algo", "disp", "best s", "median s", "best/sgbm",
              "median/sgbm");
  for (int disparities : {128, 256, 512}) {  // 512: what the nodelet searches on desert_ridge
    std::vector<std::vector<double>> seconds(algorithms.size());
    std::vector<double> sgbm;
    for (int round = 0; round < repeats; ++round) {
      for (size_t a = 0; a <= algorithms.size(); ++a) {
        wbs::DenseMatchOptions options;
        options_for(a < algorithms.size() ? algorithms[a] : "sgbm", &options);
        options.num_disparities = disparities;
        const wbs::DisparityResult result = wbs::ComputeDisparity(left, right, options);
        if (!result.error.empty()) {
          std::cerr << options.algorithm << ": " << result.error << "\n";
          return 1;
        }
        (a < algorithms.size() ? seconds[a] : sgbm).push_back(result.seconds);
      }
    }
    const double sgbm_best = *std::min_element(sgbm.begin(), sgbm.end()),
                 sgbm_median = Median(sgbm);
    for (size_t a = 0; a < algorithms.size(); ++a) {
      const double best = *std::min_element(seconds[a].begin(), seconds[a].end()),
                   median = Median(seconds[a]);
      std::printf("%-24s %6d %9.4f %9.4f %10.2fx %12.2fx\n", algorithms[a].c_str(), disparities,
                  best, median, best / sgbm_best, median / sgbm_median);
    }
  }
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  std::printf("\npeak memory %.0f MiB\n", usage.ru_maxrss / 1024.0);
  return 0;
}
