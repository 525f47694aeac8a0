// The nearest-two descriptor kernel built for AVX2 (CMakeLists.txt compiles this file alone
// with -mavx2 -mfma and WBS_MATCH_AVX2; the library chooses it at run time where the CPU has
// AVX2 and FMA). As sgm_kernel_avx2.cpp: OpenCV's headers outside OpenCV's own build enable
// only SSE2 universal intrinsics, so the instruction sets are declared before any include.
#if defined(WBS_MATCH_AVX2)
#define CV_CPU_DISPATCH_MODE AVX2
#define CV_SSE3 1
#define CV_SSSE3 1
#define CV_SSE4_1 1
#define CV_SSE4_2 1
#define CV_AVX 1
#define CV_AVX2 1
#define CV_FMA3 1
#include <immintrin.h>

#define WBS_MATCH_ENTRY NearestTwoAvx2
#include "descriptor_match_kernel.inl.h"

namespace wide_baseline_stereo {
namespace descriptor_match {
bool Avx2KernelBuilt() { return true; }
}  // namespace descriptor_match
}  // namespace wide_baseline_stereo

#else
#include "descriptor_match_kernel.h"

namespace wide_baseline_stereo {
namespace descriptor_match {
bool Avx2KernelBuilt() { return false; }
void NearestTwoAvx2(const Descriptors& query, const Descriptors& train, int row0, int row1,
                    int* best_index, float* best, float* second) {
  NearestTwoBaseline(query, train, row0, row1, best_index, best, second);
}
}  // namespace descriptor_match
}  // namespace wide_baseline_stereo
#endif
