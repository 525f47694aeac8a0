// The nearest-two kernel (descriptor_match_kernel.h) in OpenCV's universal intrinsics. Included
// once per instruction set, with WBS_MATCH_ENTRY naming the entry point; everything else here
// has internal linkage, so the builds never share an inline function of another instruction set.
#include "descriptor_match_kernel.h"

#include <opencv2/core/hal/intrin.hpp>

#include <algorithm>
#include <limits>

#ifndef WBS_MATCH_ENTRY
#error "define WBS_MATCH_ENTRY before including descriptor_match_kernel.inl.h"
#endif

namespace wide_baseline_stereo {
namespace descriptor_match {
namespace {

// Squared distances of four query rows to one train row, in lanes 0..3.
inline cv::v_float32x4 FourDistances(const float* const* query, const float* train, int cols) {
#if CV_SIMD
  cv::v_float32 s0 = cv::vx_setzero_f32(), s1 = s0, s2 = s0, s3 = s0;
  for (int k = 0; k < cols; k += cv::v_float32::nlanes) {
    const cv::v_float32 t = cv::vx_load(train + k);
    cv::v_float32 d = cv::vx_load(query[0] + k) - t;
    s0 = cv::v_muladd(d, d, s0);
    d = cv::vx_load(query[1] + k) - t;
    s1 = cv::v_muladd(d, d, s1);
    d = cv::vx_load(query[2] + k) - t;
    s2 = cv::v_muladd(d, d, s2);
    d = cv::vx_load(query[3] + k) - t;
    s3 = cv::v_muladd(d, d, s3);
  }
#if CV_SIMD256 && CV_AVX2
  // Lanes 0..3 hold the low halves' sums, 4..7 the high halves'.
  const cv::v_float32x8 sums = cv::v_reduce_sum4(s0, s1, s2, s3);
  return cv::v_float32x4(
      _mm_add_ps(_mm256_castps256_ps128(sums.val), _mm256_extractf128_ps(sums.val, 1)));
#else
  return cv::v_reduce_sum4(s0, s1, s2, s3);
#endif
#else
  float sums[4] = {0, 0, 0, 0};
  for (int a = 0; a < 4; ++a) {
    for (int k = 0; k < cols; ++k) {
      const float d = query[a][k] - train[k];
      sums[a] += d * d;
    }
  }
  return cv::v_float32x4(sums[0], sums[1], sums[2], sums[3]);
#endif
}

}  // namespace

void WBS_MATCH_ENTRY(const Descriptors& query, const Descriptors& train, int row0, int row1,
                     int* best_index, float* best, float* second) {
  const float infinity = std::numeric_limits<float>::infinity();
  for (int i0 = row0; i0 < row1; i0 += 4) {
    const int count = std::min(4, row1 - i0);
    const float* rows[4];
    for (int a = 0; a < 4; ++a) {
      rows[a] = query.data + static_cast<size_t>(i0 + std::min(a, count - 1)) * query.step;
    }
    cv::v_float32x4 low = cv::v_setall_f32(infinity), next = low;
    cv::v_int32x4 index = cv::v_setall_s32(-1);
    for (int j = 0; j < train.rows; ++j) {
      const cv::v_float32x4 d =
          FourDistances(rows, train.data + static_cast<size_t>(j) * train.step, query.cols);
      // Strictly lower: the first train row keeps a tie, as BFMatcher's.
      const cv::v_float32x4 lower = d < low;
      next = cv::v_select(lower, low, cv::v_min(next, d));
      low = cv::v_select(lower, d, low);
      index = cv::v_select(cv::v_reinterpret_as_s32(lower), cv::v_setall_s32(j), index);
    }
    float low_values[4], next_values[4];
    int index_values[4];
    cv::v_store(low_values, low);
    cv::v_store(next_values, next);
    cv::v_store(index_values, index);
    for (int a = 0; a < count; ++a) {
      best_index[i0 + a] = index_values[a];
      best[i0 + a] = low_values[a];
      second[i0 + a] = next_values[a];
    }
  }
}

}  // namespace descriptor_match
}  // namespace wide_baseline_stereo
