#pragma once
// The ml_sgm aggregation kernel (internal to the stereo library): one streamed top-to-bottom
// pass over a band of rows, integer arithmetic only, O(W D) memory.
//
// Per cell (x, k), k = d - min_disparity, the pixel cost is
//   cost_table[min(a0, min_q a_q + neighbour_shift, 15)]
// with a0 = |L(x, y) - R(x - d, y)| and a_q the same against R's four neighbours of (x - d, y):
// the ML mixture's best of centre and neighbour (a neighbour is 1 px = neighbour_shift DN of
// distance further), as a table of the clamped index. Cells whose right pixel or a neighbour
// falls outside the image get cost_table[15]. The window cost is the (2r+1)^2 box sum (replicated
// border), the five causal and anti-causal paths (left, right, up, up-left, up-right), or the
// first three alone (diagonal_paths false, as SGBM_3WAY), are
//   L(x, k) = C(x, k) + min(L'(k), min(L'(k - 1), L'(k + 1)) + P1, min L' + P2) - min L'
// in saturating int16, where P2 is constant or, with an edge image E, p2_by_difference[|E(p) -
// E(p - r)|] for the step from p - r to p (a jump is cheaper across an intensity edge), and per
// pixel the kernel returns the winner (first k of the smallest sum), the sum there, the sums either
// side of it and the smallest sum at |k - winner| > 1. Column x has only the disparities whose
// right pixel lies right of the image's first column, k < ActiveDisparities(x) (at least one): the
// paths hold kNoCost at the others, and the minima, the winner and the sums count only these. The
// columns left of the range thus cost less, as in OpenCV's SGBM, which leaves them without a
// disparity.
//
// Three builds of the same arithmetic give bit-identical results: a scalar reference, OpenCV's
// universal intrinsics at the compiler's baseline (SSE2, NEON) and, on x86, the same source
// built for AVX2 and for SSE4.1 and chosen at run time.

#include <cstddef>
#include <cstdint>

namespace wide_baseline_stereo {
namespace sgm {

constexpr int kCostLevels = 16;         // the cost index is clamped to 0..15
constexpr int kDisparityAlign = 32;     // padded disparities: whole 32-byte vectors
constexpr int kMaxPaddedDisparities = 2048;  // DenseMatchOptions allows up to 2048 disparities
constexpr int kPathGuard = 16;          // int16 slots before each path vector (a sentinel at -1)
constexpr int16_t kNoCost = 32767;      // saturated int16: "none"

struct BandInput {
  const uint8_t* left = nullptr;
  size_t left_step = 0;
  const uint8_t* right = nullptr;
  size_t right_step = 0;
  int width = 0, height = 0;
  int row0 = 0, row1 = 0;  // the band, rows [row0, row1)
  int min_disparity = 0, disparities = 0, padded_disparities = 0;
  int radius = 2;  // window (2r+1)^2
  uint8_t cost_table[kCostLevels] = {};
  uint8_t neighbour_shift = 4;
  int16_t p1 = 0, p2 = 0;
  bool diagonal_paths = true;  // the up-left and up-right paths too (five in all, else three)
  // Optional (nullptr: P2 everywhere): the left intensities whose differences along a path
  // choose its P2 from the table.
  const uint8_t* edge = nullptr;
  size_t edge_step = 0;
  int16_t p2_by_difference[256] = {};
};

// Buffers the caller allocates (BandLayout gives the sizes), so that the kernels allocate nothing.
struct BandBuffers {
  uint8_t* reversed_rows = nullptr;  // 3 x reversed_length: R's rows y - 1, y, y + 1, mirrored
  int reversed_length = 0;
  uint8_t* pixel_cost_ring = nullptr;  // (2r+1) x W x Dp
  uint16_t* vertical = nullptr;        // W x Dp: column sums over the window's rows
  int16_t* window_cost = nullptr;      // W x Dp
  int16_t* forward_sum = nullptr;      // W x Dp: left, up, up-left and up-right paths
  // The vertical paths of the previous and the current row, W x path_stride each, and their
  // minima per x; [row parity].
  int16_t* up[2] = {};
  int16_t* up_left[2] = {};
  int16_t* up_right[2] = {};
  int16_t* min_up[2] = {};
  int16_t* min_up_left[2] = {};
  int16_t* min_up_right[2] = {};
  int16_t* horizontal_paths =
      nullptr;                     // 4 x path_stride: left-to-right and right-to-left, x parity
  int16_t* total = nullptr;        // Dp
  int16_t* path_p2 = nullptr;      // kPathPenalties x W: the row's P2 per path (with an edge image)
  int path_stride = 0;             // Dp + 2 kPathGuard
};

struct BandOutput {           // (row1 - row0) x W each
  int16_t* winner = nullptr;  // k of the smallest sum
  int16_t* best = nullptr;    // the sum there
  int16_t* second = nullptr;  // the smallest sum at |k - winner| > 1 (kNoCost if none)
  int16_t* below = nullptr;   // the sums at winner - 1 and winner + 1 (kNoCost where inactive)
  int16_t* above = nullptr;
};

// The pair a band reads: 8-bit rows of `width` pixels, `height` rows, steps in bytes.
inline void SetImages(const uint8_t* left, size_t left_step, const uint8_t* right,
                      size_t right_step, int width, int height, BandInput* in) {
  in->left = left;
  in->left_step = left_step;
  in->right = right;
  in->right_step = right_step;
  in->width = width;
  in->height = height;
}

// Searches disparities [min_disparity, min_disparity + count), padded to whole vectors.
inline void SetDisparities(int min_disparity, int count, BandInput* in) {
  in->min_disparity = min_disparity;
  in->disparities = count;
  in->padded_disparities = (count + kDisparityAlign - 1) / kDisparityAlign * kDisparityAlign;
}

// The disparities column x can have: the right pixel x - min_disparity - k >= 1 (cost_table[15]
// beyond it), at least one, at most `disparities`.
inline int ActiveDisparities(const BandInput& in, int x) {
  const int count = x - in.min_disparity;
  return count < 1 ? 1 : (count > in.disparities ? in.disparities : count);
}

namespace {  // internal linkage: each instruction set's build keeps its own copy
// P2 for the path step from (x + dx, y + dy) to (x, y), both clamped into the image.
inline int16_t PathP2(const BandInput& in, int x, int y, int dx, int dy) {
  if (in.edge == nullptr) return in.p2;
  auto at = [&](int column, int row) {
    column = column < 0 ? 0 : (column >= in.width ? in.width - 1 : column);
    row = row < 0 ? 0 : (row >= in.height ? in.height - 1 : row);
    return static_cast<int>(in.edge[static_cast<size_t>(row) * in.edge_step + column]);
  };
  const int difference = at(x, y) - at(x + dx, y + dy);
  return in.p2_by_difference[difference < 0 ? -difference : difference];
}

// PathP2 for all x of row y, one array of W per path (kPathPenalties x W): what the SIMD builds
// read, so that the per-pixel lookups run in one tight loop per row.
enum PathPenalty { kFromLeft, kFromUp, kFromUpLeft, kFromUpRight, kFromRight, kPathPenalties };
inline void PathP2Row(const BandInput& in, int y, int16_t* out) {
  const int W = in.width;
  const uint8_t* now = in.edge + static_cast<size_t>(y) * in.edge_step;
  const uint8_t* above = in.edge + static_cast<size_t>(y > 0 ? y - 1 : 0) * in.edge_step;
  auto p2 = [&](int a, int b) { return in.p2_by_difference[a > b ? a - b : b - a]; };
  for (int x = 0; x < W; ++x) {
    const int left = x > 0 ? x - 1 : 0, right = x + 1 < W ? x + 1 : W - 1, e = now[x];
    out[kFromLeft * W + x] = p2(e, now[left]);
    out[kFromUp * W + x] = p2(e, above[x]);
    out[kFromUpLeft * W + x] = p2(e, above[left]);
    out[kFromUpRight * W + x] = p2(e, above[right]);
    out[kFromRight * W + x] = p2(e, now[right]);
  }
}
}  // namespace

void AggregateBandScalar(const BandInput& input, const BandBuffers& buffers,
                         const BandOutput& output);
// Universal intrinsics at the compiler's baseline.
void AggregateBandBaseline(const BandInput& input, const BandBuffers& buffers,
                           const BandOutput& output);
// The same source built for AVX2; false when this build has none (not x86, or no compiler support).
bool Avx2KernelBuilt();
void AggregateBandAvx2(const BandInput& input, const BandBuffers& buffers,
                       const BandOutput& output);
// And for SSE4.1 (128-bit, with SSSE3's byte shuffle), for x86 CPUs without AVX2.
bool Sse41KernelBuilt();
void AggregateBandSse41(const BandInput& input, const BandBuffers& buffers,
                        const BandOutput& output);

}  // namespace sgm
}  // namespace wide_baseline_stereo
