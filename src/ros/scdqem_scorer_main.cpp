// scdqem_scorer BAG... [options]: SCDQEM scores of recorded stereo bags. No roscore needed,
// except with --publish. Run with --help for the options.
#include "bag_scoring.h"
#include "score_messages.h"
#include "wide_baseline_stereo/scoring/scdqem_options.h"

#include <ros/ros.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>
#include <tuple>

namespace wbs = wide_baseline_stereo;

namespace {

const char kUsage[] = R"(usage: rosrun wide_baseline_stereo scdqem_scorer BAG... [options]

Scores stereo pairs in bags with the SCDQEM metrics (DCB, SDC, POA, CPL).
Input:
  --left-topic T  --right-topic T          images (default /stereo/{left,right}/image_rect)
  --disparity-topic T                       ground truth, DisparityImage or 32FC1 ("" = none)
  --occlusion-mask-topic T                  mono8 mask ("" = none)
  --stamp-tolerance-s S                     pairing tolerance (default 0.005 s)
  --pairs-at-once N                         score N pairs at once, one thread each (default 1;
                                            2 uses both hyperthreads where one pair cannot)
  --config FILE.yaml                        defaults to override (sections scdqem:, bag:)
Metrics (defaults in config/scorer.yaml):
  --detector surf|sift|akaze|orb  --hessian-threshold 400  --H / --h-threshold-px 5
  --ratio-test 0  --cross-check  --max-features 0  --surf-octaves 4  --surf-octave-layers 3
  --robust             the ratio test at 0.8 and cross-checking: the way to measure calibration
                       (the plain best match, the default, is the paper's)
  --occlusion-rule ordering|equality  --occlusion-tolerance-px 0  --occlusion-min-fraction 0  --gt-undefined-at-or-below 0
  --mask-occluded-value 128  --cpl-reading intersect|literal  --sdc-formula stddev|printed
Output:
  --csv FILE  --json FILE  --plot FILE.png  --occlusion-map-dir DIR  --quiet
  --shard I/N          score only the pairs whose index i (stamp order across all the bags
                       given) has i mod N = I; the JSON's "partial" lets scdqem_merge add the
                       shards up (docs/scdqem.md)
  --publish            publish ~pair_score and ~dataset_score (latched; needs a roscore)
  --wait-for-subscribers S  with --publish, wait up to S s for subscribers (default 2)
  --linger S           with --publish, keep the node up S s after the last message
                       (default 2; negative = until shutdown)
Exit status: 0 when at least one pair was scored, 1 when none, 2 on bad options.
)";

// "I/N" with 0 <= I < N.
bool ParseShard(const std::string& text, wbs::ShardInfo* shard) {
  const size_t slash = text.find('/');
  if (slash == std::string::npos) return false;
  try {
    size_t used_index = 0, used_count = 0;
    shard->index = std::stoi(text.substr(0, slash), &used_index);
    shard->count = std::stoi(text.substr(slash + 1), &used_count);
    if (used_index != slash || used_count != text.size() - slash - 1) return false;
  } catch (const std::exception&) {
    return false;
  }
  return shard->count >= 1 && shard->index >= 0 && shard->index < shard->count;
}

void PrintProgress(int done, int total, const std::string& bag) {
  const int width = 30;
  const int filled = total > 0 ? done * width / total : width;
  std::printf("\r[%s%s] %d/%d %s", std::string(filled, '#').c_str(),
              std::string(width - filled, ' ').c_str(), done, total, bag.c_str());
  if (done == total) std::printf("\r%s\r", std::string(width + 20 + bag.size(), ' ').c_str());
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  // Strips ROS remapping arguments (__name:=, topic:=) that roslaunch adds; contacts no master.
  ros::init(argc, argv, "scdqem_scorer", ros::init_options::NoSigintHandler);
  const wbs::CommandLine line = wbs::ParseCommandLine(
      argc, argv, {"publish", "quiet", "help", "cross_check", "surf_upright", "robust"});
  if (line.options.count("help")) {
    std::cout << kUsage;
    return 0;
  }
  if (!line.error.empty()) {
    std::cerr << "scdqem_scorer: " << line.error << "\n" << kUsage;
    return 2;
  }
  wbs::ScdqemOptions scdqem;
  wbs::BagScoringOptions bag_options;
  std::map<std::string, std::string> settings;
  if (line.options.count("config")) {
    const std::string path = line.options.at("config");
    std::map<std::string, std::string> section;
    std::string error = wbs::ReadYamlSection(path, "scdqem", &section);
    for (const auto& [key, value] : section) {
      if (error.empty()) error = wbs::SetScdqemOption(key, value, &scdqem);
    }
    section.clear();
    if (error.empty()) error = wbs::ReadYamlSection(path, "bag", &section);
    for (const auto& [key, value] : section) {
      if (error.empty()) error = wbs::SetBagOption(key, value, &bag_options);
    }
    if (!error.empty()) {
      std::cerr << "scdqem_scorer: --config " << error << "\n";
      return 2;
    }
  }
  const std::vector<std::string> own = {"config", "csv",     "json",
                                        "plot",   "publish", "quiet",
                                        "help",   "linger",  "wait_for_subscribers",
                                        "shard",  "robust"};
  // --robust first, so that an explicit --ratio-test or --cross-check still decides.
  if (line.options.count("robust")) wbs::UseRobustMatching(&scdqem);
  for (const auto& [raw_key, value] : line.options) {
    if (std::find(own.begin(), own.end(), raw_key) != own.end()) continue;
    const std::string key = raw_key == "H" ? "h_threshold_px" : raw_key;
    std::string error = wbs::SetScdqemOption(key, value, &scdqem);
    if (error.rfind("unknown option", 0) == 0) error = wbs::SetBagOption(key, value, &bag_options);
    if (!error.empty()) {
      std::cerr << "scdqem_scorer: --" << raw_key << ": " << error << " (see --help)\n";
      return 2;
    }
  }
  for (const std::string& problem : {scdqem.Check(), bag_options.Check()}) {
    if (!problem.empty()) {
      std::cerr << "scdqem_scorer: invalid options: " << problem << "\n";
      return 2;
    }
  }
  if (line.positional.empty()) {
    std::cerr << "scdqem_scorer: no bag given\n" << kUsage;
    return 2;
  }
  wbs::ShardInfo shard;
  const bool sharded = line.options.count("shard") > 0;
  if (sharded && !ParseShard(line.options.at("shard"), &shard)) {
    std::cerr << "scdqem_scorer: --shard takes I/N with 0 <= I < N, not '"
              << line.options.at("shard") << "'\n";
    return 2;
  }
  double linger_s = 2.0;
  double wait_s = 2.0;
  try {
    if (line.options.count("linger")) linger_s = std::stod(line.options.at("linger"));
    if (line.options.count("wait_for_subscribers")) {
      wait_s = std::stod(line.options.at("wait_for_subscribers"));
    }
  } catch (const std::exception&) {
    std::cerr << "scdqem_scorer: --linger and --wait-for-subscribers take seconds\n";
    return 2;
  }

  const bool publish = line.options.count("publish") > 0;
  std::unique_ptr<ros::NodeHandle> node;
  ros::Publisher pair_publisher, dataset_publisher;
  if (publish) {
    if (!ros::master::check()) {
      std::cerr << "scdqem_scorer: --publish needs a ROS master at " << ros::master::getURI()
                << " (start roscore, or drop --publish)\n";
      return 2;
    }
    node = std::make_unique<ros::NodeHandle>("~");
    pair_publisher = node->advertise<wbs::ScdqemPairScore>("pair_score", 100, true);
    dataset_publisher = node->advertise<wbs::ScdqemDatasetScore>("dataset_score", 1, true);
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(wait_s);
    while (ros::ok() && ros::WallTime::now() < deadline &&
           (pair_publisher.getNumSubscribers() == 0 ||
            dataset_publisher.getNumSubscribers() == 0)) {
      ros::WallDuration(0.05).sleep();
    }
  }

  const bool quiet = line.options.count("quiet") > 0;
  const bool show_progress = !quiet && isatty(STDOUT_FILENO);
  // With --shard: every pair of every bag gets its index in stamp order (ties: bag order, then
  // pair order), and this process scores those with index mod N = I.
  std::vector<std::map<double, int>> global_index(line.positional.size());
  if (sharded) {
    std::vector<std::tuple<double, size_t, size_t>> all;  // stamp, bag, pair in the bag
    for (size_t b = 0; b < line.positional.size(); ++b) {
      const std::vector<double> stamps = wbs::ListPairStamps(line.positional[b], bag_options);
      for (size_t p = 0; p < stamps.size(); ++p) all.emplace_back(stamps[p], b, p);
    }
    std::sort(all.begin(), all.end());
    for (size_t i = 0; i < all.size(); ++i)
      global_index[std::get<1>(all[i])][std::get<0>(all[i])] = static_cast<int>(i);
  }
  wbs::BagScoringRun run;
  const auto scoring_start = std::chrono::steady_clock::now();
  for (size_t b = 0; b < line.positional.size(); ++b) {
    const std::string& bag = line.positional[b];
    const std::map<double, int>& indices = global_index[b];
    std::function<bool(double)> include;
    if (sharded) {
      include = [&indices, &shard](double stamp_s) {
        const auto found = indices.find(stamp_s);
        return found != indices.end() && found->second % shard.count == shard.index;
      };
    }
    const size_t first = run.records.size();
    wbs::ScoreBag(
        bag, bag_options, scdqem, &run,
        [&](const wbs::PairRecord& record, int done, int total) {
          if (show_progress) PrintProgress(done, total, bag);
          if (publish) {
            pair_publisher.publish(
                wbs::ToPairScoreMsg(record, static_cast<int>(run.records.size()) - 1));
          }
        },
        include);
    if (sharded) {
      for (size_t r = first; r < run.records.size(); ++r)
        run.records[r].index = indices.at(run.records[r].stamp_s);
    }
  }
  if (sharded) {
    std::sort(run.records.begin(), run.records.end(),
              [](const wbs::PairRecord& a, const wbs::PairRecord& b) { return a.index < b.index; });
  }
  for (const std::string& issue : run.issues) std::cerr << "warning: " << issue << "\n";

  std::vector<wbs::PairScore> scores;
  for (const wbs::PairRecord& record : run.records) scores.push_back(record.score);
  const wbs::DatasetScore dataset = wbs::AggregateScores(scores, scdqem);
  if (!quiet) {
    std::cout << wbs::FormatTable(run.records, dataset);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - scoring_start).count();
    std::printf("%zu pairs in %.2f s (%.2f pairs/s, %d at once)\n", run.records.size(), seconds,
                seconds > 0 ? run.records.size() / seconds : 0.0, bag_options.pairs_at_once);
  }

  // An empty shard is a normal part of a sharded run: it still writes its (empty) outputs.
  int status = dataset.pairs > 0 || (sharded && run.records.empty()) ? 0 : 1;
  if (line.options.count("csv") && !wbs::WriteCsv(line.options.at("csv"), run.records)) {
    std::cerr << "scdqem_scorer: cannot write " << line.options.at("csv") << "\n";
    status = 1;
  }
  if (line.options.count("json") &&
      !wbs::WriteJson(line.options.at("json"), run.records, dataset, scdqem, shard)) {
    std::cerr << "scdqem_scorer: cannot write " << line.options.at("json") << "\n";
    status = 1;
  }
  if (line.options.count("plot") &&
      !wbs::WriteAvdiscPlot(line.options.at("plot"), run.records, dataset, scdqem.h_threshold_px)) {
    std::cerr << "scdqem_scorer: cannot write " << line.options.at("plot") << "\n";
    status = 1;
  }
  if (publish) {
    dataset_publisher.publish(wbs::ToDatasetScoreMsg(run.records, dataset, scdqem));
    const ros::WallTime until = ros::WallTime::now() + ros::WallDuration(std::max(0.0, linger_s));
    while (ros::ok() && (linger_s < 0 || ros::WallTime::now() < until)) {
      ros::WallDuration(0.05).sleep();
    }
  }
  if (dataset.pairs == 0 && !(sharded && run.records.empty()))
    std::cerr << "scdqem_scorer: no pair could be scored\n";
  return status;
}
