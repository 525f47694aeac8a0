// The ml_sgm kernel's baseline SIMD build against its scalar reference, bit for bit, with no
// library but the C++ runtime: the same source builds for the host (SSE2 on x86-64) and, cross-
// compiled, for ARM (NEON, run under qemu; scripts/check_kernel_cross_builds). The gtest
// SemiGlobalMlKernelsAreBitIdentical covers the x86 builds through ComputeDisparity.
//   sgm_kernel_cross_check        exit 0 when every configuration agrees
//   sgm_kernel_cross_check --count WIDTH ROWS DISPARITIES RUNS   the kernel alone, for counting
#include "../src/core/stereo/dense/sgm_band_buffers.h"
#include "../src/core/stereo/dense/sgm_kernel.h"

#include <opencv2/core/hal/intrin.hpp>  // headers only: which SIMD the baseline build has

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace sgm = wide_baseline_stereo::sgm;

namespace {

// xorshift64*: the same images on every target.
struct Random {
  uint64_t state;
  uint32_t Next() {
    state ^= state >> 12;
    state ^= state << 25;
    state ^= state >> 27;
    return static_cast<uint32_t>((state * 2685821657736338717ull) >> 32);
  }
  int Uniform(int low, int high) { return low + static_cast<int>(Next() % (high - low + 1)); }
};

// A textured left image, and a right one that sees it at a disparity that slopes and steps
// (so that winners vary along rows and between them), with noise and a flat patch.
void MakePair(int width, int height, int min_disparity, int disparities, uint64_t seed,
              std::vector<uint8_t>* left, std::vector<uint8_t>* right) {
  Random random{seed};
  std::vector<int> texture(static_cast<size_t>(width + min_disparity + disparities + 8) * height);
  const int texture_width = width + min_disparity + disparities + 8;
  for (int& value : texture) value = random.Uniform(0, 255);
  // Smooth along x a little so that neighbour costs matter.
  for (int y = 0; y < height; ++y) {
    for (int x = texture_width - 1; x > 0; --x) {
      int& value = texture[static_cast<size_t>(y) * texture_width + x];
      value = (value + texture[static_cast<size_t>(y) * texture_width + x - 1]) / 2;
    }
  }
  left->assign(static_cast<size_t>(width) * height, 0);
  right->assign(static_cast<size_t>(width) * height, 0);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const int slope = std::max(0, disparities / 3 + (x * disparities) / (3 * width));
      const int disparity = min_disparity + (x > width / 2 ? slope + disparities / 4 : slope);
      const int source = x + std::max(0, disparities + min_disparity + 4);
      int value = texture[static_cast<size_t>(y) * texture_width + source];
      if (x > width / 3 && x < width / 3 + 9 && y > height / 4 && y < height / 2) value = 90;
      (*left)[static_cast<size_t>(y) * width + x] = static_cast<uint8_t>(value);
      const int xr = x - disparity;
      if (xr >= 0 && xr < width) {
        const int noisy = std::clamp(value + random.Uniform(-3, 3), 0, 255);
        (*right)[static_cast<size_t>(y) * width + xr] = static_cast<uint8_t>(noisy);
      }
    }
  }
}

struct Configuration {
  int width, height, min_disparity, disparities, radius, p1, p2, edge_dn;
  bool five_paths;
  int row0, row1;
};

// The kernel's input for configuration c on MakePair's images (kept in left and right).
sgm::BandInput MakeInput(const Configuration& c, uint64_t seed, std::vector<uint8_t>* left_image,
                         std::vector<uint8_t>* right_image) {
  std::vector<uint8_t>& left = *left_image;
  std::vector<uint8_t>& right = *right_image;
  MakePair(c.width, c.height, c.min_disparity, c.disparities, seed, &left, &right);
  sgm::BandInput in;
  sgm::SetImages(left.data(), c.width, right.data(), c.width, c.width, c.height, &in);
  in.row0 = c.row0;
  in.row1 = c.row1;
  sgm::SetDisparities(c.min_disparity, c.disparities, &in);
  in.radius = c.radius;
  const int area = (2 * c.radius + 1) * (2 * c.radius + 1);
  in.p1 = static_cast<int16_t>(c.p1 * area);
  in.p2 = static_cast<int16_t>(c.p2 * area);
  // An ML-like table: quadratic near zero, flat beyond (the outlier floor), scaled as
  // PlanSemiGlobal does so that a path stays below 6000 (C + P2) and five below int16's limit.
  const int most = std::min(40, (6000 - in.p2) / area);
  for (int a = 0; a < sgm::kCostLevels; ++a)
    in.cost_table[a] = static_cast<uint8_t>(std::min(most, a * a / 2));
  in.neighbour_shift = 4;
  in.diagonal_paths = c.five_paths;
  if (c.edge_dn > 0) {
    for (int g = 0; g < 256; ++g) {
      in.p2_by_difference[g] = static_cast<int16_t>(
          std::max<int>(in.p1, g <= c.edge_dn ? in.p2 : in.p2 * c.edge_dn / g));
    }
    in.edge = left.data();
    in.edge_step = c.width;
  }
  return in;
}

// The first difference between the two builds' outputs, or "".
std::string Compare(const Configuration& c, uint64_t seed) {
  std::vector<uint8_t> left, right;
  const sgm::BandInput in = MakeInput(c, seed, &left, &right);
  sgm::BandStorage reference, simd;
  reference.Prepare(in);
  simd.Prepare(in);
  sgm::AggregateBandScalar(in, reference.view, reference.Output(0));
  sgm::AggregateBandBaseline(in, simd.view, simd.Output(0));
  const std::vector<int16_t>* outputs[5][2] = {{&reference.winner, &simd.winner},
                                               {&reference.best, &simd.best},
                                               {&reference.second, &simd.second},
                                               {&reference.below, &simd.below},
                                               {&reference.above, &simd.above}};
  // A scene where every pixel wins at one disparity would check little.
  std::vector<int16_t> winners = reference.winner;
  std::sort(winners.begin(), winners.end());
  const long distinct = std::unique(winners.begin(), winners.end()) - winners.begin();
  if (distinct < 4) return "the scene gives only " + std::to_string(distinct) + " winners";
  const char* names[5] = {"winner", "best", "second", "below", "above"};
  for (int o = 0; o < 5; ++o) {
    const std::vector<int16_t>& a = *outputs[o][0];
    const std::vector<int16_t>& b = *outputs[o][1];
    for (size_t i = 0; i < a.size(); ++i) {
      if (a[i] != b[i]) {
        return std::string(names[o]) + " at x " + std::to_string(i % c.width) + ", band row " +
               std::to_string(i / c.width) + ": scalar " + std::to_string(a[i]) + ", simd " +
               std::to_string(b[i]);
      }
    }
  }
  return "";
}

}  // namespace

// --count WIDTH ROWS DISPARITIES RUNS: the baseline build alone, RUNS times over one band, on the
// DenseMatchOptions' defaults (radius 3, three paths, edge-aware P2), for scripts/kernel_instruction_count,
// which counts what it executes under qemu.
int CountRuns(int width, int rows, int disparities, int runs) {
  const Configuration c{width, rows, 0, disparities, 3, 1, 6, 8, false, 0, rows};
  std::vector<uint8_t> left, right;
  const sgm::BandInput in = MakeInput(c, 1, &left, &right);
  sgm::BandStorage simd;
  simd.Prepare(in);
  long checksum = 0;  // so that the runs are not optimised away
  for (int run = 0; run < runs; ++run) {
    sgm::AggregateBandBaseline(in, simd.view, simd.Output(0));
    for (int16_t w : simd.winner) checksum += w;
  }
  std::printf("%dx%d, %d disparities, %d runs: winner sum %ld\n", width, rows, disparities, runs,
              checksum);
  return 0;
}

int main(int argc, char** argv) {
  if (argc == 6 && std::string(argv[1]) == "--count") {
    return CountRuns(std::atoi(argv[2]), std::atoi(argv[3]), std::atoi(argv[4]),
                     std::atoi(argv[5]));
  }
  if (argc != 1) {
    std::fprintf(stderr, "usage: sgm_kernel_cross_check [--count WIDTH ROWS DISPARITIES RUNS]\n");
    return 2;
  }
  // Odd widths, ranges that are and are not whole vectors, negative and positive minima, three
  // and five paths, a constant and an edge-aware P2, whole images and bands that start inside.
  const std::vector<Configuration> configurations = {
      {97, 23, 0, 16, 2, 1, 6, 0, true, 0, 23},     {97, 23, 0, 16, 2, 1, 6, 0, false, 0, 23},
      {131, 29, 3, 45, 3, 2, 9, 0, true, 0, 29},    {131, 29, 3, 45, 3, 2, 9, 8, true, 4, 29},
      {131, 29, 3, 45, 3, 2, 9, 8, false, 4, 29},   {200, 19, -5, 64, 1, 1, 3, 0, true, 0, 19},
      {200, 19, -5, 64, 1, 1, 3, 12, false, 0, 19}, {257, 17, 10, 100, 7, 1, 3, 8, true, 2, 17},
      {257, 17, 10, 100, 7, 1, 3, 0, false, 2, 17}, {180, 40, 0, 128, 2, 0, 20, 0, true, 0, 40},
      {300, 13, 0, 200, 2, 3, 12, 6, true, 0, 13},
  };
  int failures = 0;
  for (size_t i = 0; i < configurations.size(); ++i) {
    const Configuration& c = configurations[i];
    for (uint64_t seed : {1ull, 2ull}) {
      const std::string difference = Compare(c, 0x9E3779B97F4A7C15ull * (seed + i));
      if (!difference.empty()) {
        ++failures;
        std::printf(
            "MISMATCH %dx%d, disparities %d from %d, radius %d, P1 %d, P2 %d, edge %d, %d paths, "
            "rows %d-%d: %s\n",
            c.width, c.height, c.disparities, c.min_disparity, c.radius, c.p1, c.p2, c.edge_dn,
            c.five_paths ? 5 : 3, c.row0, c.row1, difference.c_str());
      }
    }
  }
  const int runs = static_cast<int>(2 * configurations.size());
#if CV_NEON
  const char* simd = "NEON";
#elif CV_SSE2
  const char* simd = "SSE2";
#elif CV_SIMD128
  const char* simd = "128-bit SIMD";
#else
  const char* simd = "no SIMD (the baseline build is scalar code)";
#endif
  std::printf(
      "%s: %d of %d runs bit-identical (the baseline build, %s, against the scalar reference)\n",
      failures == 0 ? "ok" : "FAILED", runs - failures, runs, simd);
  return failures == 0 ? 0 : 1;
}
