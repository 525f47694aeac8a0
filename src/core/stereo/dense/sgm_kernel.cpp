// The scalar reference of the ml_sgm kernel (sgm_kernel.h), written for clarity: the SIMD builds
// must agree with it bit for bit. The baseline SIMD build follows at the end of this file.
#include "sgm_kernel.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <vector>

namespace wide_baseline_stereo {
namespace sgm {
namespace {

int16_t SaturatingAdd(int a, int b) {
  return static_cast<int16_t>(std::clamp(a + b, -32768, 32767));
}

// Cost of left pixel (x, y) against the right pixel x - d, per sgm_kernel.h.
uint8_t PixelCost(const BandInput& in, int x, int y, int d) {
  y = std::clamp(y, 0, in.height - 1);
  const int xr = x - d;
  if (xr < 1 || xr > in.width - 2) return in.cost_table[kCostLevels - 1];
  auto right = [&](int column, int row) {
    return static_cast<int>(
        in.right[static_cast<size_t>(std::clamp(row, 0, in.height - 1)) * in.right_step + column]);
  };
  const int a = in.left[static_cast<size_t>(y) * in.left_step + x];
  const int centre = std::abs(a - right(xr, y));
  const int neighbour = std::min({std::abs(a - right(xr - 1, y)), std::abs(a - right(xr + 1, y)),
                                  std::abs(a - right(xr, y - 1)), std::abs(a - right(xr, y + 1))});
  const int index =
      std::min({centre, std::min(255, neighbour + in.neighbour_shift), kCostLevels - 1});
  return in.cost_table[index];
}

// One path step at k for the path vector `previous` (Dp values) with minimum `previous_min`.
int16_t Step(const int16_t* previous, int k, int D, int cost, const BandInput& in, int previous_min,
             int p2) {
  const int before = k > 0 ? previous[k - 1] : kNoCost,
            after = k + 1 < D ? previous[k + 1] : kNoCost;
  const int m = std::min({static_cast<int>(previous[k]),
                          static_cast<int>(SaturatingAdd(std::min(before, after), in.p1)),
                          previous_min + p2});
  return SaturatingAdd(cost, m - previous_min);
}

}  // namespace

void AggregateBandScalar(const BandInput& in, const BandBuffers&, const BandOutput& out) {
  const int W = in.width, Dp = in.padded_disparities, r = in.radius;
  const size_t cells = static_cast<size_t>(W) * Dp;
  std::vector<int16_t> cost(cells), left(cells), right(cells), sum(cells);
  std::vector<int16_t> up[2] = {std::vector<int16_t>(cells), std::vector<int16_t>(cells)};
  std::vector<int16_t> up_left[2] = {up[0], up[0]}, up_right[2] = {up[0], up[0]};
  auto minimum = [&](const int16_t* v) { return static_cast<int>(*std::min_element(v, v + Dp)); };
  for (int y = in.row0; y < in.row1; ++y) {
    // The window cost, straight from the definition.
    for (int x = 0; x < W; ++x) {
      for (int k = 0; k < Dp; ++k) {
        int total = 0;
        for (int dy = -r; dy <= r; ++dy) {
          for (int dx = -r; dx <= r; ++dx) {
            total += PixelCost(in, std::clamp(x + dx, 0, W - 1), y + dy, in.min_disparity + k);
          }
        }
        cost[x * Dp + k] = static_cast<int16_t>(total);
      }
    }
    const bool first = y == in.row0;
    const int now = (y - in.row0) & 1, before = 1 - now;
    for (int x = 0; x < W; ++x) {
      const size_t o = static_cast<size_t>(x) * Dp;
      const int active = ActiveDisparities(in, x);
      for (int k = 0; k < Dp; ++k) {
        if (k >= active) {
          left[o + k] = up[now][o + k] = up_left[now][o + k] = up_right[now][o + k] = kNoCost;
          continue;
        }
        const int c = cost[o + k];
        left[o + k] = x == 0 ? c
                             : Step(&left[o - Dp], k, Dp, c, in, minimum(&left[o - Dp]),
                                    PathP2(in, x, y, -1, 0));
        up[now][o + k] = first ? c
                               : Step(&up[before][o], k, Dp, c, in, minimum(&up[before][o]),
                                      PathP2(in, x, y, 0, -1));
        sum[o + k] = SaturatingAdd(left[o + k], up[now][o + k]);
        if (!in.diagonal_paths) continue;
        up_left[now][o + k] =
            first || x == 0 ? c
                            : Step(&up_left[before][o - Dp], k, Dp, c, in,
                                   minimum(&up_left[before][o - Dp]), PathP2(in, x, y, -1, -1));
        up_right[now][o + k] =
            first || x == W - 1 ? c
                                : Step(&up_right[before][o + Dp], k, Dp, c, in,
                                       minimum(&up_right[before][o + Dp]), PathP2(in, x, y, 1, -1));
        sum[o + k] =
            SaturatingAdd(SaturatingAdd(sum[o + k], up_left[now][o + k]), up_right[now][o + k]);
      }
    }
    for (int x = W - 1; x >= 0; --x) {
      const size_t o = static_cast<size_t>(x) * Dp;
      int best = kNoCost + 1, winner = 0;
      std::vector<int> total(Dp, kNoCost);
      const int active = ActiveDisparities(in, x);
      for (int k = 0; k < Dp; ++k) {
        if (k >= active) {
          right[o + k] = kNoCost;
          continue;
        }
        const int c = cost[o + k];
        right[o + k] = x == W - 1 ? c
                                  : Step(&right[o + Dp], k, Dp, c, in, minimum(&right[o + Dp]),
                                         PathP2(in, x, y, 1, 0));
        total[k] = SaturatingAdd(sum[o + k], right[o + k]);
        if (total[k] < best) {
          best = total[k];
          winner = k;
        }
      }
      int second = kNoCost;
      for (int k = 0; k < Dp; ++k) {
        if (std::abs(k - winner) > 1) second = std::min(second, total[k]);
      }
      const size_t p = static_cast<size_t>(y - in.row0) * W + x;
      out.winner[p] = static_cast<int16_t>(winner);
      out.best[p] = static_cast<int16_t>(best);
      out.second[p] = static_cast<int16_t>(second);
      out.below[p] = static_cast<int16_t>(winner > 0 ? total[winner - 1] : kNoCost);
      out.above[p] = static_cast<int16_t>(winner + 1 < Dp ? total[winner + 1] : kNoCost);
    }
  }
}

}  // namespace sgm
}  // namespace wide_baseline_stereo

#define WBS_SGM_ENTRY AggregateBandBaseline
#include "sgm_kernel_simd.inl.h"
