#pragma once
// Pairs two streams of time stamps (seconds) by nearest stamp within a tolerance.

#include <vector>

namespace wide_baseline_stereo {

struct StampPair {
  int first = -1;   // index into the first stream
  int second = -1;  // index into the second stream
  double gap_s = 0.0;
};

/// Each element of `first` gets the nearest unused element of `second` within `tolerance_s`;
/// closer pairs win when two candidates compete. The result is sorted by `first`.
/// Elements left out appear in `unpaired_first` / `unpaired_second` when those are given.
std::vector<StampPair> PairByStamp(const std::vector<double>& first,
                                   const std::vector<double>& second, double tolerance_s,
                                   std::vector<int>* unpaired_first = nullptr,
                                   std::vector<int>* unpaired_second = nullptr);

/// Index of the stamp in `stamps` nearest to `target` within `tolerance_s`, or -1.
int NearestStamp(const std::vector<double>& stamps, double target, double tolerance_s);

}  // namespace wide_baseline_stereo
