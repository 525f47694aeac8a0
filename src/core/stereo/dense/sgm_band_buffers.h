#pragma once
// The ml_sgm kernel's buffers for one band (internal to the stereo library, and the kernel's
// cross-build check): std only, so that the check builds for any target without OpenCV's
// libraries.

#include "sgm_kernel.h"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace wide_baseline_stereo {
namespace sgm {

// The kernel's buffers for one band (sgm_kernel.h); path vectors start as sentinels. One set per
// thread, kept between calls: fresh pages for every pair cost more than the fills.
struct BandStorage {
  std::vector<uint8_t> reversed, ring;
  std::vector<uint16_t> vertical;
  std::vector<int16_t> window_cost, forward_sum, paths, minima, horizontal, total, path_p2;
  std::vector<int16_t> winner, best, second, below, above;  // the band's output
  BandBuffers view;
  void Prepare(const BandInput& in) {
    const int W = in.width, Dp = in.padded_disparities, window = 2 * in.radius + 1;
    const size_t cells = static_cast<size_t>(W) * Dp;
    const int stride = Dp + 2 * kPathGuard;
    view.reversed_length = W + in.min_disparity + Dp + 2 + kDisparityAlign;
    reversed.assign(3 * static_cast<size_t>(view.reversed_length), 0);
    ring.resize(window * cells);
    vertical.resize(cells);
    window_cost.resize(cells);
    forward_sum.resize(cells);
    paths.assign(6 * static_cast<size_t>(W) * stride, kNoCost);
    minima.resize(6 * static_cast<size_t>(W));
    horizontal.assign(4 * static_cast<size_t>(stride), kNoCost);
    total.resize(Dp);
    path_p2.resize(kPathPenalties * static_cast<size_t>(W));
    const size_t pixels = static_cast<size_t>(in.row1 - in.row0) * W;
    winner.resize(pixels);
    best.resize(pixels);
    second.resize(pixels);
    below.resize(pixels);
    above.resize(pixels);
    view.reversed_rows = reversed.data();
    view.pixel_cost_ring = ring.data();
    view.vertical = vertical.data();
    view.window_cost = window_cost.data();
    view.forward_sum = forward_sum.data();
    for (int i = 0; i < 2; ++i) {
      view.up[i] = paths.data() + static_cast<size_t>(0 + i) * W * stride;
      view.up_left[i] = paths.data() + static_cast<size_t>(2 + i) * W * stride;
      view.up_right[i] = paths.data() + static_cast<size_t>(4 + i) * W * stride;
      view.min_up[i] = minima.data() + static_cast<size_t>(0 + i) * W;
      view.min_up_left[i] = minima.data() + static_cast<size_t>(2 + i) * W;
      view.min_up_right[i] = minima.data() + static_cast<size_t>(4 + i) * W;
    }
    view.horizontal_paths = horizontal.data();
    view.total = total.data();
    view.path_p2 = path_p2.data();
    view.path_stride = stride;
  }
  // The output from pixel `skip` of the band on.
  BandOutput Output(size_t skip) {
    return {winner.data() + skip, best.data() + skip, second.data() + skip, below.data() + skip,
            above.data() + skip};
  }
};

}  // namespace sgm
}  // namespace wide_baseline_stereo
