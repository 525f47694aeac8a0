// Included first by a translation unit that CMakeLists.txt compiles alone with -msse4.1: as
// avx2_intrinsics.h, but for the 128-bit instruction sets up to SSE4.1 (SSSE3's byte shuffle
// among them), in cv::hal_SSE4_1 apart from the baseline's cv::hal_baseline.
#pragma once

#define CV_CPU_DISPATCH_MODE SSE4_1
#define CV_SSE3 1
#define CV_SSSE3 1
#define CV_SSE4_1 1
#include <smmintrin.h>
#include <tmmintrin.h>
