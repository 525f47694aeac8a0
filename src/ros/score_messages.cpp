#include "score_messages.h"

#include <cmath>
#include <limits>

namespace wide_baseline_stereo {

ScdqemPairScore ToPairScoreMsg(const PairRecord& record, int index) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const PairScore& score = record.score;
  ScdqemPairScore msg;
  msg.header.stamp.fromSec(record.stamp_s);
  msg.bag = record.source;
  msg.index = static_cast<uint32_t>(index);
  msg.keypoints_left = score.calibration.keypoints_left;
  msg.keypoints_right = score.calibration.keypoints_right;
  msg.matches = score.calibration.matches;
  msg.matches_kept = score.calibration.matches_kept;
  msg.avdisc = score.error.empty() ? score.calibration.avdisc : nan;
  msg.has_ground_truth = score.has_ground_truth;
  msg.poa = score.has_ground_truth ? score.ground_truth.poa : nan;
  msg.cpl = score.has_ground_truth ? score.ground_truth.cpl : nan;
  msg.occluded_pixels = score.ground_truth.occluded_pixels;
  return msg;
}

ScdqemDatasetScore ToDatasetScoreMsg(const std::vector<PairRecord>& records,
                                     const DatasetScore& dataset, const ScdqemOptions& options) {
  ScdqemDatasetScore msg;
  msg.detector = DetectorName(options.features.detector);
  msg.h_threshold = options.h_threshold_px;
  msg.pairs = dataset.pairs;
  msg.pairs_with_matches = dataset.pairs_with_matches;
  msg.mean_avdisc = dataset.mean_avdisc;
  msg.std_avdisc = dataset.std_avdisc;
  msg.dcb = dataset.dcb;
  msg.sdc = dataset.sdc;
  msg.has_ground_truth = dataset.pairs_with_ground_truth > 0;
  msg.poa = dataset.poa;
  msg.cpl = dataset.cpl;
  for (size_t i = 0; i < records.size(); ++i) {
    if (records[i].score.error.empty()) {
      msg.pair_scores.push_back(ToPairScoreMsg(records[i], static_cast<int>(i)));
    }
  }
  return msg;
}

}  // namespace wide_baseline_stereo
