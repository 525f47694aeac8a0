#pragma once
// Exhaustive nearest neighbours of float descriptors under L2 (internal to the scoring
// library): for each query row, the train row at the least squared distance (the first on
// ties, as OpenCV's BFMatcher) and the next least, in OpenCV's universal intrinsics at the
// compiler's baseline and, on x86, the same source built for AVX2 and chosen at run time.
// The squared distances are summed in another order than BFMatcher's, so they agree with its
// to rounding, not bit for bit.

#include <cstddef>

namespace wide_baseline_stereo {
namespace descriptor_match {

struct Descriptors {
  const float* data = nullptr;
  int rows = 0;
  int cols = 0;     // a multiple of kColumnMultiple
  size_t step = 0;  // floats between rows
};

constexpr int kColumnMultiple = 8;

// best_index[i] (-1 without train rows), best[i] and second[i] (squared; +inf when absent) for
// the query rows [row0, row1).
using NearestTwoKernel = void (*)(const Descriptors& query, const Descriptors& train, int row0,
                                  int row1, int* best_index, float* best, float* second);

void NearestTwoBaseline(const Descriptors& query, const Descriptors& train, int row0, int row1,
                        int* best_index, float* best, float* second);
bool Avx2KernelBuilt();
void NearestTwoAvx2(const Descriptors& query, const Descriptors& train, int row0, int row1,
                    int* best_index, float* best, float* second);

}  // namespace descriptor_match
}  // namespace wide_baseline_stereo
