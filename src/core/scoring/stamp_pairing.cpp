#include "wide_baseline_stereo/scoring/stamp_pairing.h"

#include <algorithm>
#include <cmath>

namespace wide_baseline_stereo {

std::vector<StampPair> PairByStamp(const std::vector<double>& first,
                                   const std::vector<double>& second, double tolerance_s,
                                   std::vector<int>* unpaired_first,
                                   std::vector<int>* unpaired_second) {
  // All candidate pairs within tolerance, then greedy by gap: O(n m) is fine for bag sizes of
  // a few thousand frames and keeps the rule obvious.
  std::vector<StampPair> candidates;
  for (int i = 0; i < static_cast<int>(first.size()); ++i) {
    for (int j = 0; j < static_cast<int>(second.size()); ++j) {
      const double gap = std::abs(first[i] - second[j]);
      if (gap <= tolerance_s) candidates.push_back({i, j, gap});
    }
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const StampPair& a, const StampPair& b) { return a.gap_s < b.gap_s; });
  std::vector<bool> first_used(first.size(), false);
  std::vector<bool> second_used(second.size(), false);
  std::vector<StampPair> pairs;
  for (const StampPair& candidate : candidates) {
    if (first_used[candidate.first] || second_used[candidate.second]) continue;
    first_used[candidate.first] = second_used[candidate.second] = true;
    pairs.push_back(candidate);
  }
  std::sort(pairs.begin(), pairs.end(),
            [](const StampPair& a, const StampPair& b) { return a.first < b.first; });
  if (unpaired_first != nullptr) {
    unpaired_first->clear();
    for (int i = 0; i < static_cast<int>(first.size()); ++i) {
      if (!first_used[i]) unpaired_first->push_back(i);
    }
  }
  if (unpaired_second != nullptr) {
    unpaired_second->clear();
    for (int j = 0; j < static_cast<int>(second.size()); ++j) {
      if (!second_used[j]) unpaired_second->push_back(j);
    }
  }
  return pairs;
}

int NearestStamp(const std::vector<double>& stamps, double target, double tolerance_s) {
  int best = -1;
  double best_gap = tolerance_s;
  for (int i = 0; i < static_cast<int>(stamps.size()); ++i) {
    const double gap = std::abs(stamps[i] - target);
    if (gap <= best_gap) {
      best_gap = gap;
      best = i;
    }
  }
  return best;
}

}  // namespace wide_baseline_stereo
