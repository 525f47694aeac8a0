// Brute-force L2 matching of float descriptors (features.h), on the nearest-two kernel.
#include "descriptor_match_kernel.h"
#include "wide_baseline_stereo/scoring/features.h"

#include <opencv2/core.hpp>

#include <cmath>
#include <limits>

namespace wide_baseline_stereo {

bool KnnMatchL2Supported(const cv::Mat& query, const cv::Mat& train) {
  return query.type() == CV_32FC1 && train.type() == CV_32FC1 && query.cols == train.cols &&
         query.cols > 0 && query.cols % descriptor_match::kColumnMultiple == 0;
}

std::vector<std::vector<cv::DMatch>> KnnMatchL2(const cv::Mat& query, const cv::Mat& train, int k,
                                                bool baseline_kernel) {
  CV_Assert(KnnMatchL2Supported(query, train) && (k == 1 || k == 2));
  const cv::Mat q = query.isContinuous() ? query : query.clone();
  const cv::Mat t = train.isContinuous() ? train : train.clone();
  descriptor_match::Descriptors queries{q.ptr<float>(), q.rows, q.cols,
                                        static_cast<size_t>(q.cols)};
  descriptor_match::Descriptors trains{t.ptr<float>(), t.rows, t.cols, static_cast<size_t>(t.cols)};
  const bool avx2 = !baseline_kernel && descriptor_match::Avx2KernelBuilt() &&
                    cv::checkHardwareSupport(CV_CPU_AVX2) && cv::checkHardwareSupport(CV_CPU_FMA3);
  const descriptor_match::NearestTwoKernel kernel =
      avx2 ? descriptor_match::NearestTwoAvx2 : descriptor_match::NearestTwoBaseline;
  std::vector<int> index(q.rows, -1);
  std::vector<float> best(q.rows), second(q.rows);
  // Blocks of 64 query rows (multiples of the kernel's four), one task each.
  constexpr int kBlock = 64;
  cv::parallel_for_(cv::Range(0, (q.rows + kBlock - 1) / kBlock), [&](const cv::Range& range) {
    for (int block = range.start; block < range.end; ++block) {
      kernel(queries, trains, block * kBlock, std::min(q.rows, (block + 1) * kBlock), index.data(),
             best.data(), second.data());
    }
  });
  std::vector<std::vector<cv::DMatch>> matches(q.rows);
  for (int i = 0; i < q.rows; ++i) {
    if (index[i] < 0) continue;
    matches[i].emplace_back(i, index[i], std::sqrt(best[i]));
    if (k == 2 && t.rows >= 2) {
      // The runner-up's index is not kept: the ratio test needs only its distance.
      matches[i].emplace_back(i, -1, std::sqrt(second[i]));
    }
  }
  return matches;
}

}  // namespace wide_baseline_stereo

#define WBS_MATCH_ENTRY NearestTwoBaseline
#include "descriptor_match_kernel.inl.h"
