#pragma once
// Human- and machine-readable reports of SCDQEM scores: table, CSV, JSON and an AVDISC plot.

#include "wide_baseline_stereo/scoring/scdqem.h"

#include <string>
#include <vector>

namespace wide_baseline_stereo {

struct PairRecord {
  std::string source;  // bag file the pair came from
  std::string label;   // e.g. the left topic and stamp, or the dataset sample name
  double stamp_s = 0.0;
  PairScore score;
  int index = -1;  // the pair's place in the whole run (stamp order across bags); -1: its position
};

/// Which part of a run a report holds (scdqem_scorer --shard I/N): pairs whose index i has
/// i mod count == index.
struct ShardInfo {
  int index = 0, count = 1;
};

std::string FormatTable(const std::vector<PairRecord>& records, const DatasetScore& dataset);

/// One row per pair; NaN is written as an empty field. Returns false if the file cannot be written.
bool WriteCsv(const std::string& path, const std::vector<PairRecord>& records);

/// {"dataset": {"pairs", "mean_avdisc", "DCB", "SDC", "POA", "CPL", ...}, "shard": {"index",
/// "count"}, "partial": {ScorePartial's sums}, "pairs": [...]}, with null for NaN (POA and CPL
/// without ground truth). "partial" is what scdqem_merge adds up.
std::string FormatJson(const std::vector<PairRecord>& records, const DatasetScore& dataset,
                       const ScdqemOptions& options, const ShardInfo& shard = {});
bool WriteJson(const std::string& path, const std::vector<PairRecord>& records,
               const DatasetScore& dataset, const ScdqemOptions& options,
               const ShardInfo& shard = {});

/// PNG line plot of AVDISC per pair with the mean and the +-H band.
bool WriteAvdiscPlot(const std::string& path, const std::vector<PairRecord>& records,
                     const DatasetScore& dataset, double h_threshold_px);

}  // namespace wide_baseline_stereo
