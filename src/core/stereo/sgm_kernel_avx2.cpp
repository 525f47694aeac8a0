// The ml_sgm kernel built for AVX2 (CMakeLists.txt compiles this file alone with -mavx2 and
// WBS_SGM_AVX2; the library chooses it at run time where the CPU has AVX2).
//
// OpenCV's headers outside OpenCV's own build enable only SSE2 universal intrinsics, so the
// instruction sets are declared here before any include. CV_CPU_DISPATCH_MODE puts the
// intrinsics in cv::hal_AVX2, apart from the baseline's cv::hal_baseline.
#if defined(WBS_SGM_AVX2)
#define CV_CPU_DISPATCH_MODE AVX2
#define CV_SSE3 1
#define CV_SSSE3 1
#define CV_SSE4_1 1
#define CV_SSE4_2 1
#define CV_AVX 1
#define CV_AVX2 1
#include <immintrin.h>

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
