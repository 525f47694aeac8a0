// The ml_sgm kernel built for SSE4.1 (CMakeLists.txt compiles this file alone with -msse4.1 and
// WBS_SGM_SSE41; the library chooses it at run time where the CPU has SSE4.1 but not AVX2).
// 128-bit vectors as the baseline's, with SSSE3's byte shuffle for the cost table and SSE4.1's
// blends. sse41_intrinsics.h says why it comes before any include.
#if defined(WBS_SGM_SSE41)
#include "../../sse41_intrinsics.h"

#define WBS_SGM_ENTRY AggregateBandSse41
#include "sgm_kernel_simd.inl.h"

namespace wide_baseline_stereo {
namespace sgm {
bool Sse41KernelBuilt() { return true; }
}  // namespace sgm
}  // namespace wide_baseline_stereo

#else
#include "sgm_kernel.h"

namespace wide_baseline_stereo {
namespace sgm {
bool Sse41KernelBuilt() { return false; }
void AggregateBandSse41(const BandInput& input, const BandBuffers& buffers,
                        const BandOutput& output) {
  AggregateBandBaseline(input, buffers, output);
}
}  // namespace sgm
}  // namespace wide_baseline_stereo
#endif
