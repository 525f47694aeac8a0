// The ml_sgm kernel built for AVX2 (CMakeLists.txt compiles this file alone with -mavx2 and
// WBS_SGM_AVX2; the library chooses it at run time where the CPU has AVX2). avx2_intrinsics.h
// says why it comes before any include.
#if defined(WBS_SGM_AVX2)
#include "../../avx2_intrinsics.h"

#define WBS_SGM_ENTRY AggregateBandAvx2
#include "sgm_kernel_simd.inl.h"

namespace wide_baseline_stereo {
namespace sgm {
bool Avx2KernelBuilt() { return true; }
}  // namespace sgm
}  // namespace wide_baseline_stereo

#else
#include "sgm_kernel.h"

namespace wide_baseline_stereo {
namespace sgm {
bool Avx2KernelBuilt() { return false; }
void AggregateBandAvx2(const BandInput& input, const BandBuffers& buffers,
                       const BandOutput& output) {
  AggregateBandBaseline(input, buffers, output);
}
}  // namespace sgm
}  // namespace wide_baseline_stereo
#endif
