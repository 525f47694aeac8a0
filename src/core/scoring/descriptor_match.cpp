// Brute-force L2 matching of float descriptors (features.h), on the nearest-two kernel.
#include "descriptor_match_kernel.h"
#include "wide_baseline_stereo/scoring/features.h"

#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>

namespace wide_baseline_stereo {

bool KnnMatchL2Supported(const cv::Mat& query, const cv::Mat& train) {
  return query.type() == CV_32FC1 && train.type() == CV_32FC1 && query.cols == train.cols &&
         query.cols > 0 && query.cols % descriptor_match::kColumnMultiple == 0;
}

std::vector<std::vector<cv::DMatch>> KnnMatchL2(const cv::Mat& query, const cv::Mat& train, int k,
                                                bool baseline_kernel) {
  CV_Assert(KnnMatchL2Supported(query, train) && (k == 1 || k == 2));
  // Rows by their step, so a view into a larger matrix needs no copy.
  const descriptor_match::Descriptors queries{query.ptr<float>(), query.rows, query.cols,
                                              query.step1()};
  const descriptor_match::Descriptors trains{train.ptr<float>(), train.rows, train.cols,
                                             train.step1()};
  const bool avx2 = !baseline_kernel && descriptor_match::Avx2KernelBuilt() &&
                    cv::checkHardwareSupport(CV_CPU_AVX2) && cv::checkHardwareSupport(CV_CPU_FMA3);
  const descriptor_match::NearestTwoKernel kernel =
      avx2 ? descriptor_match::NearestTwoAvx2 : descriptor_match::NearestTwoBaseline;
  std::vector<int> index(query.rows, -1);
  std::vector<float> best(query.rows), second(query.rows);
  // Blocks of 64 query rows (multiples of the kernel's four), one task each.
  constexpr int kBlock = 64;
  cv::parallel_for_(cv::Range(0, (query.rows + kBlock - 1) / kBlock), [&](const cv::Range& range) {
    for (int block = range.start; block < range.end; ++block) {
      kernel(queries, trains, block * kBlock, std::min(query.rows, (block + 1) * kBlock),
             index.data(), best.data(), second.data());
    }
  });
  std::vector<std::vector<cv::DMatch>> matches(query.rows);
  for (int i = 0; i < query.rows; ++i) {
    if (index[i] < 0) continue;
    matches[i].emplace_back(i, index[i], std::sqrt(best[i]));
    if (k == 2 && train.rows >= 2) {
      // The runner-up's index is not kept: the ratio test needs only its distance.
      matches[i].emplace_back(i, -1, std::sqrt(second[i]));
    }
  }
  return matches;
}

}  // namespace wide_baseline_stereo

#define WBS_MATCH_ENTRY NearestTwoBaseline
#include "descriptor_match_kernel.inl.h"
