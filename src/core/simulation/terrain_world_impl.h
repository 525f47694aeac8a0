#pragma once
// Private to the core: the mesh levels and the world's internals, shared by the world and the
// renderer.

#include "wide_baseline_stereo/simulation/terrain_simulator.h"

#include <unordered_map>

namespace wide_baseline_stereo {

/// One regular grid of the multi-resolution mesh. Cells [hole_c0, hole_c1) x [hole_r0, hole_r1)
/// belong to the next finer level and are not rendered here.
struct TerrainWorld::Level {
  double cell = 1.0;  // m
  double x0 = 0.0;    // world position of vertex (0, 0)
  double y0 = 0.0;
  int nx = 0;         // cells along x and y
  int ny = 0;
  int hole_c0 = 0, hole_c1 = 0, hole_r0 = 0, hole_r1 = 0;
  std::vector<float> height;      // (ny + 1) x (nx + 1), row-major by r (y)
  std::vector<cv::Vec3f> normal;  // same layout, unit

  double H(int r, int c) const { return height[static_cast<size_t>(r) * (nx + 1) + c]; }
  bool InHole(int r, int c) const {
    return c >= hole_c0 && c < hole_c1 && r >= hole_r0 && r < hole_r1;
  }
};

struct Rock {
  Eigen::Vector2d centre;
  Eigen::Vector2d axis;  // unit, major axis
  double radius_major = 0.0;
  double radius_minor = 0.0;
  double height = 0.0;
};

struct TerrainWorld::Impl {
  static constexpr double kRockGrid = 2.0;  // m, hash-grid cell for rock lookup
  static int64_t RockKey(int gx, int gy) {
    return (static_cast<int64_t>(gx) << 32) ^ static_cast<uint32_t>(gy);
  }

  TerrainOptions options;
  std::vector<Eigen::Vector2d> path;
  Eigen::Vector2d far_direction;
  Eigen::Vector2d crater_centre;
  std::vector<Rock> rocks;
  std::vector<std::vector<int>> rock_grid;  // rock indices per kRockGrid cell
  int rock_grid_x0 = 0, rock_grid_y0 = 0, rock_grid_nx = 0, rock_grid_ny = 0;
  std::vector<Level> levels;  // finest first

  void PlaceRocks();
  void BuildLevels();
  double RockHeight(double x, double y) const;
  double Height(double x, double y) const;
  double MeshHeight(double x, double y) const;
  cv::Vec3f Albedo(double x, double y, double z, double footprint) const;
};

}  // namespace wide_baseline_stereo
