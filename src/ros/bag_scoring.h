#pragma once
// Reads stereo pairs (and optional ground truth and occlusion masks) from rosbags and scores
// them with the core's SCDQEM metrics. No roscore is needed. Bad messages and bags are reported
// by name in `issues`, and scoring goes on with the rest.

#include "wide_baseline_stereo/options_io.h"
#include "wide_baseline_stereo/scoring/score_report.h"

#include <functional>
#include <map>
#include <string>
#include <vector>

namespace wide_baseline_stereo {

struct BagTopics {
  std::string left = "/stereo/left/image_rect";     // sensor_msgs/Image
  std::string right = "/stereo/right/image_rect";   // sensor_msgs/Image
  std::string disparity = "/stereo/left/disparity_gt";   // DisparityImage or 32FC1 Image; "" = none
  std::string occlusion_mask = "/stereo/left/occlusion_mask";  // mono8; "" = none
  std::string left_camera_info = "/stereo/left/camera_info";    // written by dataset_to_bag
  std::string right_camera_info = "/stereo/right/camera_info";
  // std_msgs/String at the pair's stamp (bag time): the sample's name, which the reports show
  // instead of the stamp; written by dataset_to_bag. "" = none.
  std::string pair_label = "/stereo/pair_label";
};

struct BagScoringOptions {
  BagTopics topics;
  double stamp_tolerance_s = 0.005;   // max |t_left - t_other| for pairing, s
  std::string occlusion_map_dir;      // "" = off; else writes <dir>/<index>_occlusion.png
  // Pairs scored at once, each on its own thread, while the bag is read on (the throughput
  // mode: a pair's serial stages leave a core idle). The records and each pair's issues are the
  // same as one at a time; issues of different pairs may come in another order.
  int pairs_at_once = 1;

  std::vector<OptionField> Fields();  // the keys of config/scorer.yaml's bag section
  std::string Check() const;
};

/// Sets one BagScoringOptions field from text (keys as in config/scorer.yaml, section "bag").
std::string SetBagOption(const std::string& key, const std::string& value,
                         BagScoringOptions* options);
std::map<std::string, std::string> BagOptionValues(const BagScoringOptions& options);

struct BagScoringRun {
  std::vector<PairRecord> records;
  std::vector<std::string> issues;  // "<bag>: <topic> #<n> at <stamp>: <reason>"
};

/// Called after each pair with the number of pairs done and the number found in this bag.
using PairProgress = std::function<void(const PairRecord& record, int done, int total)>;

/// Scores every pair of one bag and appends to `run`. Returns false if the bag itself could not
/// be read (the reason is in run->issues); pairs read before a corrupt chunk are still scored.
/// `include` (optional) picks the pairs to score by their left stamp; the others are not read.
bool ScoreBag(const std::string& bag_path, const BagScoringOptions& options,
              const ScdqemOptions& scdqem, BagScoringRun* run, const PairProgress& progress = {},
              const std::function<bool(double stamp_s)>& include = {});

/// The left stamps of the pairs ScoreBag would score in one bag (stamps only: no image is decoded).
std::vector<double> ListPairStamps(const std::string& bag_path, const BagScoringOptions& options);

}  // namespace wide_baseline_stereo
