// Included first by a translation unit that CMakeLists.txt compiles alone with -mavx2 (and
// -mfma): OpenCV's headers outside OpenCV's own build enable only the SSE2 universal
// intrinsics, so the instruction sets are declared before any include. CV_CPU_DISPATCH_MODE
// puts the intrinsics in cv::hal_AVX2, apart from the baseline's cv::hal_baseline.
#pragma once

#define CV_CPU_DISPATCH_MODE AVX2
#define CV_SSE3 1
#define CV_SSSE3 1
#define CV_SSE4_1 1
#define CV_SSE4_2 1
#define CV_AVX 1
#define CV_AVX2 1
#if defined(__FMA__)
#define CV_FMA3 1
#endif
#include <immintrin.h>
