#pragma once
// Core score structs -> package messages.

#include "wide_baseline_stereo/ScdqemDatasetScore.h"
#include "wide_baseline_stereo/ScdqemPairScore.h"
#include "wide_baseline_stereo/scoring/score_report.h"

#include <string>
#include <vector>

namespace wide_baseline_stereo {

ScdqemPairScore ToPairScoreMsg(const PairRecord& record, int index);
ScdqemDatasetScore ToDatasetScoreMsg(const std::vector<PairRecord>& records,
                                     const DatasetScore& dataset, const ScdqemOptions& options);

}  // namespace wide_baseline_stereo
