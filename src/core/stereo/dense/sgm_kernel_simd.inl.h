// The ml_sgm kernel in OpenCV's universal intrinsics (sgm_kernel.h has the arithmetic). Included
// once per instruction set: sgm_kernel.cpp (the compiler's baseline) and sgm_kernel_avx2.cpp,
// each with WBS_SGM_ENTRY naming the entry point. Everything else here has internal linkage, so
// the builds never share an inline function compiled for another instruction set.
#include "sgm_kernel.h"

#include <opencv2/core/hal/intrin.hpp>

#include <cstring>
#include <type_traits>

#ifndef WBS_SGM_ENTRY
#error "define WBS_SGM_ENTRY before including sgm_kernel_simd.inl.h"
#endif

namespace wide_baseline_stereo {
namespace sgm {
namespace {

#if CV_SIMD
using U8 = cv::v_uint8;
using U16 = cv::v_uint16;
using S16 = cv::v_int16;
constexpr int kLanes8 = U8::nlanes;
constexpr int kLanes16 = S16::nlanes;
static_assert(kDisparityAlign % kLanes8 == 0, "the padded disparities must hold whole vectors");

inline int ClampInt(int v, int lo, int hi) { return v < lo ? lo : (v > hi ? hi : v); }
inline int MaxInt(int a, int b) { return a > b ? a : b; }
inline int MinInt(int a, int b) { return a < b ? a : b; }

// The elements of column x the paths compute: its active disparities and the two above them,
// whose kNoCost the next column's steps read, in whole vectors.
inline int ComputedEnd(const BandInput& in, int x) {
  return MinInt(in.padded_disparities,
                (ActiveDisparities(in, x) + 2 + kLanes16 - 1) / kLanes16 * kLanes16);
}

inline S16 Iota16() {
  alignas(64) int16_t values[kLanes16];
  for (int i = 0; i < kLanes16; ++i) values[i] = static_cast<int16_t>(i);
  return cv::vx_load(values);
}

// table[index] for the 16-entry cost table: one byte shuffle where the instruction set has one.
// `table` holds the 16 entries twice (both 128-bit halves of an AVX2 register). Without a
// shuffle (SSE2), the table is its first entry plus each step table[j] - table[j - 1] where
// index >= j, in wrapping bytes; `steps` lists the steps that are not zero. The index and the
// thresholds lie in 0..15, so a signed byte compare (one instruction on SSE2, where the unsigned
// one takes three) says the same.
struct CostSteps {
  int count = 0;
  cv::v_int8 at_least[kCostLevels - 1];  // index > j - 1
  U8 step[kCostLevels - 1];              // and its step
};
inline CostSteps MakeCostSteps(const uint8_t* table) {
  CostSteps steps;
  for (int j = 1; j < kCostLevels; ++j) {
    if (table[j] == table[j - 1]) continue;
    steps.at_least[steps.count] = cv::vx_setall_s8(static_cast<int8_t>(j - 1));
    steps.step[steps.count] = cv::vx_setall_u8(static_cast<uint8_t>(table[j] - table[j - 1]));
    ++steps.count;
  }
  return steps;
}
// Whether this build looks the table up with a byte shuffle (else with CostSteps).
#if (CV_SIMD256 && CV_AVX2) || CV_SSSE3 || (CV_NEON && defined(__aarch64__))
constexpr bool kShuffleLookup = true;
#else
constexpr bool kShuffleLookup = false;
#endif
// Whether the right-to-left pass finds the winner's k by a scan of the row's sums after it, or
// keeps each lane's first k of its minimum with a select per vector. Measured: on x86 the scan
// was faster in every build (the select is three instructions on SSE2, and on the loop's
// critical chain in all); NEON, whose bit select is one instruction, executes 6 % more
// instructions with it (scripts/kernel_instruction_count).
#if CV_NEON
constexpr bool kWinnerByScan = false;
#else
constexpr bool kWinnerByScan = true;
#endif
// kSteps: steps.count, known when the caller is compiled for it, so that the steps unroll
// without a branch each (the SSE2 build's hot loop).
template <int kSteps>
inline U8 Lookup16(const uint8_t* table, const CostSteps& steps, const U8& index) {
#if CV_SIMD256 && CV_AVX2
  (void)steps;
  return U8(
      _mm256_shuffle_epi8(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(table)), index.val));
#elif CV_SSSE3
  (void)steps;
  return U8(_mm_shuffle_epi8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(table)), index.val));
#elif CV_NEON && defined(__aarch64__)
  (void)steps;
  return U8(vqtbl1q_u8(vld1q_u8(table), index.val));
#else
  U8 value = cv::vx_setall_u8(table[0]);
  const cv::v_int8 signed_index = cv::v_reinterpret_as_s8(index);
  for (int i = 0; i < kSteps; ++i)
    value = cv::v_add_wrap(value, cv::v_reinterpret_as_u8(signed_index > steps.at_least[i]) & steps.step[i]);
  return value;
#endif
}

// Folds one x's new pixel costs into the slot they replace and the window's column sums:
// vertical += fresh - slot, slot = fresh (one pass instead of a subtract and an add pass). With
// `window`, the column these sums complete in the window's horizontal sums too, while they are
// in registers: window = previous + vertical - drop (WindowCostRow's step, same arithmetic).
inline void SlideColumn(const uint8_t* fresh, uint8_t* slot, uint16_t* vertical, int count,
                        const uint16_t* drop = nullptr, const uint16_t* previous = nullptr,
                        uint16_t* window = nullptr) {
  for (int k = 0; k < count; k += kLanes8) {
    const U8 now = cv::vx_load(fresh + k), before = cv::vx_load(slot + k);
    cv::v_store(slot + k, now);
    U16 now_low, now_high, before_low, before_high;
    cv::v_expand(now, now_low, now_high);
    cv::v_expand(before, before_low, before_high);
    const U16 low = cv::vx_load(vertical + k) + now_low - before_low,
              high = cv::vx_load(vertical + k + kLanes16) + now_high - before_high;
    cv::v_store(vertical + k, low);
    cv::v_store(vertical + k + kLanes16, high);
    if (window != nullptr) {
      cv::v_store(window + k, cv::vx_load(previous + k) + low - cv::vx_load(drop + k));
      cv::v_store(window + k + kLanes16, cv::vx_load(previous + k + kLanes16) + high -
                                             cv::vx_load(drop + k + kLanes16));
    }
  }
}

// The window cost of column c from the column sums, replicated border, when the previous
// column's is not at hand (c = 0) or the column right of the window lies beyond the image.
inline void WindowColumn(const BandInput& in, const uint16_t* v, uint16_t* h, int c) {
  const int W = in.width, Dp = in.padded_disparities, r = in.radius;
  auto column = [&](int x) { return v + static_cast<size_t>(ClampInt(x, 0, W - 1)) * Dp; };
  uint16_t* out = h + static_cast<size_t>(c) * Dp;
  if (c == 0) {
    for (int k = 0; k < Dp; k += kLanes16) {
      U16 sum = cv::vx_load(column(0) + k);
      for (int dx = 1; dx <= r; ++dx)
        sum = sum + cv::vx_load(column(-dx) + k) + cv::vx_load(column(dx) + k);
      cv::v_store(out + k, sum);
    }
    return;
  }
  const uint16_t *add = column(c + r), *drop = column(c - r - 1), *previous = out - Dp;
  for (int k = 0; k < Dp; k += kLanes16) {
    cv::v_store(out + k, cv::vx_load(previous + k) + cv::vx_load(add + k) - cv::vx_load(drop + k));
  }
}

// Pixel costs of image row y (clamped) for all x and all padded disparities, into `out`; with
// `vertical`, `out` holds the row that leaves the window, the sums slide (SlideColumn) and the
// window costs of the row follow them into buffers.window_cost (WindowCostRow's, in the same
// pass). kSteps is the cost table's CostSteps count (0 where the build shuffles).
template <int kSteps>
void PixelCostRowSteps(const BandInput& in, const BandBuffers& buffers, const CostSteps& steps, int y,
                       uint8_t* out, uint16_t* vertical) {
  const int W = in.width, Dp = in.padded_disparities, d0 = in.min_disparity;
  y = ClampInt(y, 0, in.height - 1);
  const uint8_t* mirrored[3];
  for (int i = 0; i < 3; ++i) {  // mirrored[W - x] = R(x): disparities run forwards in memory
    uint8_t* row = buffers.reversed_rows + static_cast<size_t>(i) * buffers.reversed_length;
    const uint8_t* r =
        in.right + static_cast<size_t>(ClampInt(y - 1 + i, 0, in.height - 1)) * in.right_step;
    for (int x = 0; x < W; ++x) row[W - x] = r[x];
    mirrored[i] = row;
  }
  const uint8_t* l = in.left + static_cast<size_t>(y) * in.left_step;
  alignas(32) uint8_t table[32];
  std::memcpy(table, in.cost_table, kCostLevels);
  std::memcpy(table + kCostLevels, in.cost_table, kCostLevels);
  const uint8_t floor_cost = in.cost_table[kCostLevels - 1];
  const U8 shift = cv::vx_setall_u8(in.neighbour_shift), top = cv::vx_setall_u8(kCostLevels - 1);
  alignas(64) uint8_t fresh[kMaxPaddedDisparities];
  const int r = in.radius;
  uint16_t* window = reinterpret_cast<uint16_t*>(buffers.window_cost);
  // Column x's new sums complete the window of column x - r: window(x - r) = window(x - r - 1)
  // + vertical(x) - vertical(max(x - 2r - 1, 0)).
  auto slide = [&](int x, uint8_t* slot) {
    uint16_t* v = vertical + static_cast<size_t>(x) * Dp;
    const int c = x - r;
    if (c < 1) {
      SlideColumn(fresh, slot, v, Dp);
      if (c == 0) WindowColumn(in, vertical, window, 0);
      return;
    }
    SlideColumn(fresh, slot, v, Dp, vertical + static_cast<size_t>(MaxInt(c - r - 1, 0)) * Dp,
                window + static_cast<size_t>(c - 1) * Dp, window + static_cast<size_t>(c) * Dp);
  };
  for (int x = 0; x < W; ++x) {
    uint8_t* slot = out + static_cast<size_t>(x) * Dp;
    uint8_t* o = vertical != nullptr ? fresh : slot;
    // The right pixel x - d0 - k and its neighbours lie inside the image for k in [begin, end).
    const int begin = MaxInt(0, x - d0 - W + 2), end = MinInt(Dp, x - d0);
    if (end <= begin) {
      std::memset(o, floor_cost, Dp);
      if (vertical != nullptr) slide(x, slot);
      continue;
    }
    const int base = W - x + d0;
    const uint8_t *centre = mirrored[1] + base, *above = mirrored[0] + base,
                  *below = mirrored[2] + base;
    const U8 a = cv::vx_setall_u8(l[x]);
    for (int k = begin / kLanes8 * kLanes8; k < end; k += kLanes8) {
      const U8 c = cv::v_absdiff(a, cv::vx_load(centre + k));
      const U8 n = cv::v_min(cv::v_min(cv::v_absdiff(a, cv::vx_load(centre + k + 1)),
                                       cv::v_absdiff(a, cv::vx_load(centre + k - 1))),
                             cv::v_min(cv::v_absdiff(a, cv::vx_load(above + k)),
                                       cv::v_absdiff(a, cv::vx_load(below + k))));
      cv::v_store(o + k, Lookup16<kSteps>(table, steps, cv::v_min(cv::v_min(c, n + shift), top)));
    }
    if (begin > 0) std::memset(o, floor_cost, begin);  // rare: a call costs more than a check
    if (end < Dp) std::memset(o + end, floor_cost, Dp - end);
    if (vertical != nullptr) slide(x, slot);
  }
  if (vertical != nullptr) {  // the last r columns' windows reach past the image: clamped
    for (int c = MaxInt(W - r, 0); c < W; ++c) WindowColumn(in, vertical, window, c);
  }
}

// PixelCostRowSteps for this table's step count.
template <int kSteps = 0>
void PixelCostRowFor(const BandInput& in, const BandBuffers& buffers, const CostSteps& steps, int y, uint8_t* out,
                     uint16_t* vertical) {
  if constexpr (kSteps + 1 < kCostLevels) {
    if (steps.count != kSteps) return PixelCostRowFor<kSteps + 1>(in, buffers, steps, y, out, vertical);
  }
  PixelCostRowSteps<kSteps>(in, buffers, steps, y, out, vertical);
}
void PixelCostRow(const BandInput& in, const BandBuffers& buffers, const CostSteps& steps, int y, uint8_t* out,
                  uint16_t* vertical = nullptr) {
  if constexpr (kShuffleLookup) {
    PixelCostRowSteps<0>(in, buffers, steps, y, out, vertical);
  } else {
    PixelCostRowFor(in, buffers, steps, y, out, vertical);
  }
}

void AddRow(uint16_t* sums, const uint8_t* row, size_t count) {
  for (size_t i = 0; i < count; i += kLanes8) {
    U16 low, high;
    cv::v_expand(cv::vx_load(row + i), low, high);
    cv::v_store(sums + i, cv::vx_load(sums + i) + low);
    cv::v_store(sums + i + kLanes16, cv::vx_load(sums + i + kLanes16) + high);
  }
}

// Horizontal box sums of the column sums, replicated border (the band's first row; the others
// get theirs as PixelCostRow slides the sums).
void WindowCostRow(const BandInput& in, const BandBuffers& buffers) {
  for (int x = 0; x < in.width; ++x) {
    WindowColumn(in, buffers.vertical, reinterpret_cast<uint16_t*>(buffers.window_cost), x);
  }
}

// One path step: c + min(L'(k), min(L'(k - 1), L'(k + 1)) + P1, min L' + P2) - min L'.
inline S16 Step(const int16_t* previous, const S16& cost, const S16& p1, const S16& previous_min,
                const S16& previous_min_p2) {
  const S16 m =
      cv::v_min(cv::v_min(cv::vx_load(previous),
                          cv::v_min(cv::vx_load(previous - 1), cv::vx_load(previous + 1)) + p1),
                previous_min_p2);
  return cost + (m - previous_min);
}

// P2 of `path` at column x: the row's table (PathP2Row) with an edge image, else the constant.
inline int16_t PathP2At(const BandInput& in, const BandBuffers& buffers, PathPenalty path, int x) {
  return in.edge != nullptr ? buffers.path_p2[path * in.width + x] : in.p2;
}

inline S16 WindowCost(const BandBuffers& buffers, size_t offset, int k) {
  return cv::vx_load(buffers.window_cost + offset + k);
}

// The causal paths of row y: left-to-right, up and, with kDiagonals, up-left and up-right,
// summed into forward_sum.
template <bool kDiagonals>
void ForwardRow(const BandInput& in, const BandBuffers& buffers, bool first_row, int parity) {
  const int W = in.width, Dp = in.padded_disparities, stride = buffers.path_stride;
  const S16 p1 = cv::vx_setall_s16(in.p1), no_cost = cv::vx_setall_s16(kNoCost);
  const int16_t *up_before = buffers.up[1 - parity], *up_left_before = buffers.up_left[1 - parity],
                *up_right_before = buffers.up_right[1 - parity];
  const int16_t *min_up_before = buffers.min_up[1 - parity],
                *min_up_left_before = buffers.min_up_left[1 - parity],
                *min_up_right_before = buffers.min_up_right[1 - parity];
  int16_t *up_now = buffers.up[parity], *up_left_now = buffers.up_left[parity],
          *up_right_now = buffers.up_right[parity];
  const S16 iota = Iota16(), lanes = cv::vx_setall_s16(static_cast<int16_t>(kLanes16));
  auto p2_at = [&](PathPenalty path, int x) { return PathP2At(in, buffers, path, x); };
  int16_t min_left = 0;
  for (int x = 0; x < W; ++x) {
    const size_t c_offset = static_cast<size_t>(x) * Dp;
    const size_t p_offset = static_cast<size_t>(x) * stride + kPathGuard;
    const int end = ComputedEnd(in, x);
    const S16 active = cv::vx_setall_s16(static_cast<int16_t>(ActiveDisparities(in, x)));
    const int16_t* left_before =
        buffers.horizontal_paths + static_cast<size_t>((x + 1) & 1) * stride + kPathGuard;
    int16_t* left_now = buffers.horizontal_paths + static_cast<size_t>(x & 1) * stride + kPathGuard;
    const bool left_start = x == 0, up_left_start = kDiagonals && (first_row || x == 0),
               up_right_start = kDiagonals && (first_row || x == W - 1);
    const S16 m_left = cv::vx_setall_s16(min_left),
              m_left_p2 = cv::vx_setall_s16(static_cast<int16_t>(min_left + p2_at(kFromLeft, x)));
    const int16_t mu = first_row ? 0 : min_up_before[x];
    const int16_t mul = !kDiagonals || up_left_start ? 0 : min_up_left_before[x - 1];
    const int16_t mur = !kDiagonals || up_right_start ? 0 : min_up_right_before[x + 1];
    const S16 m_up = cv::vx_setall_s16(mu),
              m_up_p2 = cv::vx_setall_s16(static_cast<int16_t>(mu + p2_at(kFromUp, x)));
    const S16 m_ul = cv::vx_setall_s16(mul),
              m_ul_p2 = cv::vx_setall_s16(static_cast<int16_t>(mul + p2_at(kFromUpLeft, x)));
    const S16 m_ur = cv::vx_setall_s16(mur),
              m_ur_p2 = cv::vx_setall_s16(static_cast<int16_t>(mur + p2_at(kFromUpRight, x)));
    S16 low_left = no_cost, low_up = no_cost, low_up_left = no_cost, low_up_right = no_cost;
    const int16_t* cost = buffers.window_cost + c_offset;
    int16_t* sum = buffers.forward_sum + c_offset;
    if (!left_start && !first_row && !up_left_start && !up_right_start) {  // the common case
      const int16_t *up_previous = up_before + p_offset,
                    *up_left_previous = up_left_before + p_offset - stride,
                    *up_right_previous = up_right_before + p_offset + stride;
      // Whole vectors of active disparities need no mask; the last one or two do.
      auto body = [&](int k, const S16& keep, auto masked) {
        const S16 c = cv::vx_load(cost + k);
        S16 l = Step(left_before + k, c, p1, m_left, m_left_p2);
        S16 u = Step(up_previous + k, c, p1, m_up, m_up_p2);
        if constexpr (decltype(masked)::value) {
          l = cv::v_select(keep, l, no_cost);
          u = cv::v_select(keep, u, no_cost);
        }
        cv::v_store(left_now + k, l);
        cv::v_store(up_now + p_offset + k, u);
        low_left = cv::v_min(low_left, l);
        low_up = cv::v_min(low_up, u);
        if constexpr (kDiagonals) {
          S16 ul = Step(up_left_previous + k, c, p1, m_ul, m_ul_p2);
          S16 ur = Step(up_right_previous + k, c, p1, m_ur, m_ur_p2);
          if constexpr (decltype(masked)::value) {
            ul = cv::v_select(keep, ul, no_cost);
            ur = cv::v_select(keep, ur, no_cost);
          }
          cv::v_store(up_left_now + p_offset + k, ul);
          cv::v_store(up_right_now + p_offset + k, ur);
          low_up_left = cv::v_min(low_up_left, ul);
          low_up_right = cv::v_min(low_up_right, ur);
          cv::v_store(sum + k, ((l + u) + ul) + ur);
        } else {
          cv::v_store(sum + k, l + u);
        }
      };
      const int whole = ActiveDisparities(in, x) / kLanes16 * kLanes16;
      int k = 0;
      for (; k < whole; k += kLanes16) body(k, no_cost, std::false_type());
      for (S16 at = iota + cv::vx_setall_s16(static_cast<int16_t>(k)); k < end;
           k += kLanes16, at = at + lanes) {
        body(k, at < active, std::true_type());
      }
    } else {  // a path starts here: every vector masked, as this is one column in many
      S16 index = iota;
      for (int k = 0; k < end; k += kLanes16) {
        const S16 keep = index < active;
        index = index + lanes;
        const S16 c = WindowCost(buffers, c_offset, k);
        S16 l = left_start ? c : Step(left_before + k, c, p1, m_left, m_left_p2);
        S16 u = first_row ? c : Step(up_before + p_offset + k, c, p1, m_up, m_up_p2);
        l = cv::v_select(keep, l, no_cost);
        u = cv::v_select(keep, u, no_cost);
        cv::v_store(left_now + k, l);
        cv::v_store(up_now + p_offset + k, u);
        low_left = cv::v_min(low_left, l);
        low_up = cv::v_min(low_up, u);
        if constexpr (kDiagonals) {
          S16 ul = up_left_start
                       ? c
                       : Step(up_left_before + p_offset - stride + k, c, p1, m_ul, m_ul_p2);
          S16 ur = up_right_start
                       ? c
                       : Step(up_right_before + p_offset + stride + k, c, p1, m_ur, m_ur_p2);
          ul = cv::v_select(keep, ul, no_cost);
          ur = cv::v_select(keep, ur, no_cost);
          cv::v_store(up_left_now + p_offset + k, ul);
          cv::v_store(up_right_now + p_offset + k, ur);
          cv::v_store(sum + k, ((l + u) + ul) + ur);
          low_up_left = cv::v_min(low_up_left, ul);
          low_up_right = cv::v_min(low_up_right, ur);
        } else {
          cv::v_store(sum + k, l + u);
        }
      }
    }
    min_left = cv::v_reduce_min(low_left);
    buffers.min_up[parity][x] = cv::v_reduce_min(low_up);
    if constexpr (kDiagonals) {
      buffers.min_up_left[parity][x] = cv::v_reduce_min(low_up_left);
      buffers.min_up_right[parity][x] = cv::v_reduce_min(low_up_right);
    }
  }
}

// The right-to-left path, the five-path sum, its winner and the runner-up away from it.
void BackwardRow(const BandInput& in, const BandBuffers& buffers, const BandOutput& out,
                 size_t row_offset) {
  const int W = in.width, Dp = in.padded_disparities, stride = buffers.path_stride;
  const S16 p1 = cv::vx_setall_s16(in.p1), no_cost = cv::vx_setall_s16(kNoCost);
  const S16 iota = Iota16(), lanes = cv::vx_setall_s16(static_cast<int16_t>(kLanes16));
  int16_t min_right = 0;
  for (int x = W - 1; x >= 0; --x) {
    const size_t c_offset = static_cast<size_t>(x) * Dp;
    const int end = ComputedEnd(in, x);
    const S16 active = cv::vx_setall_s16(static_cast<int16_t>(ActiveDisparities(in, x)));
    const int16_t* right_before =
        buffers.horizontal_paths + static_cast<size_t>(2 + ((x + 1) & 1)) * stride + kPathGuard;
    int16_t* right_now =
        buffers.horizontal_paths + static_cast<size_t>(2 + (x & 1)) * stride + kPathGuard;
    const bool start = x == W - 1;
    const S16 m_right = cv::vx_setall_s16(min_right),
              m_right_p2 = cv::vx_setall_s16(
                  static_cast<int16_t>(min_right + PathP2At(in, buffers, kFromRight, x)));
    // Per lane (the disparities k = lane mod kLanes16): the smallest sum, the smallest of the
    // lane's other sums, so that the runner-up needs no second pass, and (kWinnerByScan false)
    // the first k of the lane's smallest sum.
    S16 low_right = no_cost, low_total = no_cost, low_other = no_cost, low_index = no_cost,
        index = iota;
    const int whole = ActiveDisparities(in, x) / kLanes16 * kLanes16;
    // Locals, not the buffers' members: the vector stores may alias those, and the compiler
    // would load them again after every store.
    const int16_t *forward = buffers.forward_sum + c_offset,
                  *window = buffers.window_cost + c_offset;
    int16_t* total = buffers.total;
    // Whole vectors of active disparities need no mask; the last one or two do.
    auto accumulate = [&](int k, const S16& computed, auto masked) {
      S16 r = computed, t;
      if constexpr (decltype(masked)::value) {
        const S16 keep = iota + cv::vx_setall_s16(static_cast<int16_t>(k)) < active;
        r = cv::v_select(keep, r, no_cost);
        t = cv::v_select(keep, cv::vx_load(forward + k) + r, no_cost);
      } else {
        t = cv::vx_load(forward + k) + r;
      }
      cv::v_store(right_now + k, r);
      low_right = cv::v_min(low_right, r);
      cv::v_store(total + k, t);
      if constexpr (!kWinnerByScan) {
        const S16 lower = t < low_total;  // strict: each lane keeps its first k of the minimum
        low_index = cv::v_select(lower, index, low_index);
        index = index + lanes;
      }
      // The smallest of the lane's other sums: the larger of t and the old minimum is the one
      // that is not the minimum now (a max and a min: no select, which SSE2 spends three on).
      low_other = cv::v_min(low_other, cv::v_max(low_total, t));
      low_total = cv::v_min(low_total, t);
    };
    if (start) {
      for (int k = 0; k < end; k += kLanes16) {
        accumulate(k, cv::vx_load(window + k), std::true_type());
      }
    } else {
      auto path = [&](int k) {
        return Step(right_before + k, cv::vx_load(window + k), p1, m_right, m_right_p2);
      };
      int k = 0;
      for (; k < whole; k += kLanes16) accumulate(k, path(k), std::false_type());
      for (; k < end; k += kLanes16) accumulate(k, path(k), std::true_type());
    }
    min_right = cv::v_reduce_min(low_right);
    const int16_t smallest = cv::v_reduce_min(low_total);
    int k_best = 0;
    int16_t second = kNoCost;
    if constexpr (kWinnerByScan) {
      // The first k of the smallest sum.
      const S16 target = cv::vx_setall_s16(smallest);
      for (int k = 0; k < end; k += kLanes16) {
        const S16 equal = cv::vx_load(total + k) == target;
        if (cv::v_check_any(equal)) {
          k_best = k + cv::v_scan_forward(equal);
          break;
        }
      }
      // The smallest sum at |k - k_best| > 1: k_best - 1, k_best and k_best + 1 lie in three
      // lanes; a lane whose smallest sum is the one at its excluded k gives its other sums'
      // smallest instead (equal sums elsewhere in the lane leave that the same).
      alignas(64) int16_t lane_low[kLanes16], lane_other[kLanes16];
      cv::v_store_aligned(lane_low, low_total);
      cv::v_store_aligned(lane_other, low_other);
      for (int e = MaxInt(k_best - 1, 0); e <= k_best + 1; ++e) {
        const int lane = e % kLanes16;
        if (total[e] == lane_low[lane]) lane_low[lane] = lane_other[lane];
      }
      second = cv::v_reduce_min(cv::vx_load_aligned(lane_low));
    } else {
      k_best = cv::v_reduce_min(
          cv::v_select(low_total == cv::vx_setall_s16(smallest), low_index, no_cost));
      // The smallest sum at |k - k_best| > 1: a lane whose smallest sum sits at k_best - 1,
      // k_best or k_best + 1 gives its other sums' smallest.
      const S16 near = (low_index >= cv::vx_setall_s16(static_cast<int16_t>(k_best - 1))) &
                       (low_index <= cv::vx_setall_s16(static_cast<int16_t>(k_best + 1)));
      second = cv::v_reduce_min(cv::v_select(near, low_other, low_total));
    }
    const size_t o = row_offset + x;
    out.winner[o] = static_cast<int16_t>(k_best);
    out.best[o] = smallest;
    out.second[o] = second;
    out.below[o] = k_best > 0 ? total[k_best - 1] : kNoCost;
    out.above[o] = k_best + 1 < Dp ? total[k_best + 1] : kNoCost;
  }
}

#endif  // CV_SIMD

}  // namespace

void WBS_SGM_ENTRY(const BandInput& in, const BandBuffers& buffers, const BandOutput& out) {
#if CV_SIMD
  if (in.padded_disparities > kMaxPaddedDisparities) {  // beyond PixelCostRow's buffer
    AggregateBandScalar(in, buffers, out);
    return;
  }
  const int W = in.width, Dp = in.padded_disparities, r = in.radius, window = 2 * r + 1;
  const size_t row_cells = static_cast<size_t>(W) * Dp;
  auto slot = [&](int i) {
    return buffers.pixel_cost_ring + static_cast<size_t>(i % window) * row_cells;
  };
  const CostSteps steps = MakeCostSteps(in.cost_table);  // once per band (the SSE2 build's lookup)
  std::memset(buffers.vertical, 0, row_cells * sizeof(uint16_t));
  for (int dy = -r; dy <= r; ++dy) {
    PixelCostRow(in, buffers, steps, in.row0 + dy, slot(dy + r));
    AddRow(buffers.vertical, slot(dy + r), row_cells);
  }
  for (int y = in.row0; y < in.row1; ++y) {
    if (y > in.row0) {  // slide the window: row y - r - 1 leaves, row y + r enters the same slot
      PixelCostRow(in, buffers, steps, y + r, slot(y - in.row0 + 2 * r), buffers.vertical);
    } else {
      WindowCostRow(in, buffers);
    }
    if (in.edge != nullptr) PathP2Row(in, y, buffers.path_p2);
    const int parity = (y - in.row0) & 1;
    if (in.diagonal_paths) {
      ForwardRow<true>(in, buffers, y == in.row0, parity);
    } else {
      ForwardRow<false>(in, buffers, y == in.row0, parity);
    }
    BackwardRow(in, buffers, out, static_cast<size_t>(y - in.row0) * W);
  }
#else
  AggregateBandScalar(in, buffers, out);
#endif
}

}  // namespace sgm
}  // namespace wide_baseline_stereo
