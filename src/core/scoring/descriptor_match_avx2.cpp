// The nearest-two descriptor kernel built for AVX2 (CMakeLists.txt compiles this file alone
// with -mavx2 -mfma and WBS_MATCH_AVX2; the library chooses it at run time where the CPU has
// AVX2 and FMA). avx2_intrinsics.h says why it comes before any include.
#if defined(WBS_MATCH_AVX2)
#include "../avx2_intrinsics.h"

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
