#pragma once
// The best score over a stream of disparities and the best score not adjacent to it (the margin
// ml prunes on), one disparity at a time. A peak that drifts across adjacent disparities must
// not lose the earlier values that end up two or more away from it: `below_two` keeps the
// maximum over every disparity <= d - 2, which is what "second" becomes when the best moves.

#include <algorithm>
#include <limits>

namespace wide_baseline_stereo {

struct RunnerUp {
  float best = -std::numeric_limits<float>::infinity();
  int best_d = -1;
  float second = -std::numeric_limits<float>::infinity();     // max over |d - best_d| > 1
  float below_two = -std::numeric_limits<float>::infinity();  // max over disparities <= d - 2

  /// `score` at disparity d (called for d = d0, d0 + 1, ...); `score_two_back` is the score at
  /// d - 2 (-inf for the first two).
  void Update(int d, float score, float score_two_back) {
    below_two = std::max(below_two, score_two_back);
    if (score > best) {
      second = below_two;  // everything at <= d - 2; d - 1 is adjacent to the new best
      best = score;
      best_d = d;
    } else if (d - best_d > 1) {
      second = std::max(second, score);
    }
  }
};

}  // namespace wide_baseline_stereo
