#include "wide_baseline_stereo/simulation/terrain_simulator.h"

#include "terrain_world_impl.h"

#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <unordered_map>

namespace wide_baseline_stereo {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

inline double SmoothStep(double edge0, double edge1, double x) {
  const double t = std::clamp((x - edge0) / (edge1 - edge0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

inline uint32_t Hash(int64_t x, int64_t y, uint32_t seed) {
  uint64_t h = static_cast<uint64_t>(x) * 0x9E3779B97F4A7C15ull ^
               static_cast<uint64_t>(y) * 0xC2B2AE3D27D4EB4Full ^ (seed * 0x165667B19E3779F9ull);
  h ^= h >> 31;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 29;
  return static_cast<uint32_t>(h >> 32);
}

// Value noise in [-1, 1] on a unit lattice, quintic interpolation (C2, so shading is smooth).
inline double ValueNoise(double x, double y, uint32_t seed) {
  const double fx = std::floor(x);
  const double fy = std::floor(y);
  const int64_t ix = static_cast<int64_t>(fx);
  const int64_t iy = static_cast<int64_t>(fy);
  const double tx = x - fx;
  const double ty = y - fy;
  const double sx = tx * tx * tx * (tx * (tx * 6 - 15) + 10);
  const double sy = ty * ty * ty * (ty * (ty * 6 - 15) + 10);
  constexpr double kScale = 2.0 / 4294967295.0;
  const double a = Hash(ix, iy, seed) * kScale - 1.0;
  const double b = Hash(ix + 1, iy, seed) * kScale - 1.0;
  const double c = Hash(ix, iy + 1, seed) * kScale - 1.0;
  const double d = Hash(ix + 1, iy + 1, seed) * kScale - 1.0;
  return a + (b - a) * sx + (c - a) * sy + (a - b - c + d) * sx * sy;
}

// Fractal sum from `wavelength` down by octaves, normalised to about [-1, 1]. Octaves shorter
// than twice `footprint` are faded out: they would alias, and their mean is zero.
struct OctaveRotations {
  double cos[16], sin[16];
  OctaveRotations() {
    for (int k = 0; k < 16; ++k) {
      cos[k] = std::cos(0.5 + k * 1.1);
      sin[k] = std::sin(0.5 + k * 1.1);
    }
  }
};
const OctaveRotations kRotations;

double Fbm(double x, double y, uint32_t seed, double wavelength, int octaves,
           double footprint = 0.0, double persistence = 0.5) {
  double sum = 0.0;
  double amplitude = 1.0;
  double norm = 0.0;
  for (int k = 0; k < octaves; ++k) {
    double weight = 1.0;
    if (footprint > 0.0) {
      weight = std::clamp(wavelength / (2.0 * footprint) - 1.0, 0.0, 1.0);
      if (weight <= 0.0) break;
    }
    // Each octave is rotated and offset so that lattice artefacts do not line up.
    const double c = kRotations.cos[k];
    const double s = kRotations.sin[k];
    const double inverse = 1.0 / wavelength;
    const double u = (c * x - s * y) * inverse + 17.3 * k;
    const double v = (s * x + c * y) * inverse - 9.1 * k;
    sum += weight * amplitude * ValueNoise(u, v, seed + 101u * k);
    norm += amplitude;
    amplitude *= persistence;
    wavelength *= 0.5;
  }
  return norm > 0 ? sum / (0.6 * norm) : 0.0;
}

double DistanceToPolyline(const std::vector<Eigen::Vector2d>& path, const Eigen::Vector2d& p) {
  if (path.size() == 1) return (p - path[0]).norm();
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    const Eigen::Vector2d segment = path[i + 1] - path[i];
    const double length_sq = segment.squaredNorm();
    const double t =
        length_sq > 0 ? std::clamp((p - path[i]).dot(segment) / length_sq, 0.0, 1.0) : 0.0;
    best = std::min(best, (p - (path[i] + t * segment)).norm());
  }
  return best;
}

}  // namespace

// ---- options ----

std::vector<OptionField> TerrainOptions::Fields() {
  return {{"seed", &seed},
          {"rolling_amplitude_m", &rolling_amplitude_m},
          {"rolling_wavelength_m", &rolling_wavelength_m},
          {"relief_amplitude_m", &relief_amplitude_m},
          {"relief_wavelength_m", &relief_wavelength_m},
          {"rock_density_per_m2", &rock_density_per_m2},
          {"rock_radius_min_m", &rock_radius_min_m},
          {"rock_radius_max_m", &rock_radius_max_m},
          {"rock_height_ratio", &rock_height_ratio},
          {"rock_zone_min_m", &rock_zone_min_m},
          {"rock_zone_max_m", &rock_zone_max_m},
          {"far_feature", &far_feature},
          {"far_distance_m", &far_distance_m},
          {"far_azimuth_deg", &far_azimuth_deg},
          {"far_height_m", &far_height_m},
          {"far_width_m", &far_width_m},
          {"crater_radius_m", &crater_radius_m},
          {"crater_depth_m", &crater_depth_m},
          {"fine_cell_m", &fine_cell_m},
          {"fine_margin_m", &fine_margin_m},
          {"mid_cell_m", &mid_cell_m},
          {"mid_margin_m", &mid_margin_m},
          {"far_cell_m", &far_cell_m},
          {"far_margin_m", &far_margin_m}};
}

std::string TerrainOptions::Check() const {
  if (far_feature != "none" && far_feature != "ridge" && far_feature != "wall" &&
      far_feature != "crater") {
    return "far_feature must be none, ridge, wall or crater, not '" + far_feature + "'";
  }
  if (!(rolling_wavelength_m > 0 && relief_wavelength_m > 0)) return "wavelengths must be > 0 m";
  if (!(rock_density_per_m2 >= 0 && rock_density_per_m2 <= 5)) {
    return "rock_density_per_m2 must be in [0, 5]";
  }
  if (!(rock_radius_min_m > 0 && rock_radius_max_m >= rock_radius_min_m)) {
    return "rock radii must satisfy 0 < rock_radius_min_m <= rock_radius_max_m";
  }
  if (!(rock_zone_max_m >= rock_zone_min_m && rock_zone_min_m >= 0)) {
    return "rock zone must satisfy 0 <= rock_zone_min_m <= rock_zone_max_m";
  }
  if (!(fine_cell_m >= 0.01 && mid_cell_m >= fine_cell_m && far_cell_m >= mid_cell_m)) {
    return "cells must satisfy 0.01 <= fine_cell_m <= mid_cell_m <= far_cell_m";
  }
  const double fine_per_mid = mid_cell_m / fine_cell_m;
  const double mid_per_far = far_cell_m / mid_cell_m;
  if (std::abs(fine_per_mid - std::round(fine_per_mid)) > 1e-6 ||
      std::abs(mid_per_far - std::round(mid_per_far)) > 1e-6) {
    return "mid_cell_m must be a whole multiple of fine_cell_m, far_cell_m of mid_cell_m";
  }
  if (!(fine_margin_m > 0 && mid_margin_m > fine_margin_m + 2 * far_cell_m &&
        far_margin_m > mid_margin_m + 2 * far_cell_m)) {
    return "margins must grow: 0 < fine_margin_m < mid_margin_m < far_margin_m (by 2 far cells)";
  }
  if (rock_zone_max_m > fine_margin_m) return "rock_zone_max_m must be <= fine_margin_m";
  if (far_feature == "crater" && !(crater_radius_m > far_width_m && crater_depth_m >= 0)) {
    return "crater_radius_m must exceed far_width_m, crater_depth_m must be >= 0";
  }
  return "";
}

// ---- the world ----

TerrainWorld::TerrainWorld(const TerrainOptions& options,
                           const std::vector<Eigen::Vector2d>& path_xy)
    : impl_(std::make_unique<Impl>()) {
  CV_Assert(!path_xy.empty());
  impl_->options = options;
  impl_->path = path_xy;
  impl_->far_direction = Eigen::Vector2d(std::cos(options.far_azimuth_deg * kDegToRad),
                                         std::sin(options.far_azimuth_deg * kDegToRad));
  impl_->crater_centre = options.far_distance_m * impl_->far_direction;
  impl_->PlaceRocks();
  impl_->BuildLevels();
}

TerrainWorld::~TerrainWorld() = default;

const std::vector<TerrainWorld::Level>& TerrainWorld::levels() const { return impl_->levels; }

size_t TerrainWorld::triangle_count() const {
  size_t count = 0;
  for (const Level& level : impl_->levels) {
    const size_t hole = static_cast<size_t>(std::max(0, level.hole_c1 - level.hole_c0)) *
                        std::max(0, level.hole_r1 - level.hole_r0);
    count += 2 * (static_cast<size_t>(level.nx) * level.ny - hole);
  }
  return count;
}

double TerrainWorld::Height(double x, double y) const { return impl_->Height(x, y); }
double TerrainWorld::MeshHeight(double x, double y) const { return impl_->MeshHeight(x, y); }
cv::Vec3f TerrainWorld::Albedo(const Eigen::Vector3d& point, double footprint_m) const {
  return impl_->Albedo(point.x(), point.y(), point.z(), footprint_m);
}

void TerrainWorld::Impl::PlaceRocks() {
  const TerrainOptions& o = options;
  Eigen::Vector2d low = path[0], high = path[0];
  for (const auto& p : path) {
    low = low.cwiseMin(p);
    high = high.cwiseMax(p);
  }
  low.array() -= o.rock_zone_max_m + o.rock_radius_max_m;
  high.array() += o.rock_zone_max_m + o.rock_radius_max_m;
  const double area = (high - low).prod();
  std::mt19937_64 random(static_cast<uint64_t>(o.seed) * 7919u + 3u);
  std::poisson_distribution<int> count_distribution(o.rock_density_per_m2 * area);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const int count = count_distribution(random);
  std::unordered_map<int64_t, std::vector<int>> sparse;
  for (int i = 0; i < count; ++i) {
    Rock rock;
    rock.centre = low + Eigen::Vector2d(unit(random), unit(random)).cwiseProduct(high - low);
    // Small rocks are far more common than large ones: radius ~ 1/r^2 between the bounds.
    const double u = unit(random);
    const double r0 = o.rock_radius_min_m, r1 = o.rock_radius_max_m;
    const double radius = 1.0 / (1.0 / r0 - u * (1.0 / r0 - 1.0 / r1));
    const double aspect = 0.6 + 0.4 * unit(random);
    const double angle = M_PI * unit(random);
    rock.axis = Eigen::Vector2d(std::cos(angle), std::sin(angle));
    rock.radius_major = radius;
    rock.radius_minor = radius * aspect;
    rock.height = o.rock_height_ratio * radius * (0.6 + 0.8 * unit(random));
    const double distance = DistanceToPolyline(path, rock.centre);
    if (distance < o.rock_zone_min_m || distance > o.rock_zone_max_m) continue;
    const int index = static_cast<int>(rocks.size());
    rocks.push_back(rock);
    const int gx0 = static_cast<int>(std::floor((rock.centre.x() - radius) / kRockGrid));
    const int gx1 = static_cast<int>(std::floor((rock.centre.x() + radius) / kRockGrid));
    const int gy0 = static_cast<int>(std::floor((rock.centre.y() - radius) / kRockGrid));
    const int gy1 = static_cast<int>(std::floor((rock.centre.y() + radius) / kRockGrid));
    for (int gx = gx0; gx <= gx1; ++gx) {
      for (int gy = gy0; gy <= gy1; ++gy) sparse[RockKey(gx, gy)].push_back(index);
    }
  }
  // A dense grid over the rocks' bounding box: lookups are on the hot path of shading.
  rock_grid_x0 = static_cast<int>(std::floor(low.x() / kRockGrid));
  rock_grid_y0 = static_cast<int>(std::floor(low.y() / kRockGrid));
  rock_grid_nx = static_cast<int>(std::floor(high.x() / kRockGrid)) - rock_grid_x0 + 1;
  rock_grid_ny = static_cast<int>(std::floor(high.y() / kRockGrid)) - rock_grid_y0 + 1;
  rock_grid.assign(static_cast<size_t>(rock_grid_nx) * rock_grid_ny, {});
  for (auto& [key, indices] : sparse) {
    const int gx = static_cast<int>(key >> 32) - rock_grid_x0;
    const int gy = static_cast<int32_t>(key & 0xffffffff) - rock_grid_y0;
    if (gx >= 0 && gy >= 0 && gx < rock_grid_nx && gy < rock_grid_ny) {
      rock_grid[static_cast<size_t>(gy) * rock_grid_nx + gx] = std::move(indices);
    }
  }
}

double TerrainWorld::Impl::RockHeight(double x, double y) const {
  if (rocks.empty()) return 0.0;
  const int gx = static_cast<int>(std::floor(x / kRockGrid)) - rock_grid_x0;
  const int gy = static_cast<int>(std::floor(y / kRockGrid)) - rock_grid_y0;
  if (gx < 0 || gy < 0 || gx >= rock_grid_nx || gy >= rock_grid_ny) return 0.0;
  double height = 0.0;
  for (int index : rock_grid[static_cast<size_t>(gy) * rock_grid_nx + gx]) {
    const Rock& rock = rocks[index];
    const Eigen::Vector2d d(x - rock.centre.x(), y - rock.centre.y());
    const double a = d.dot(rock.axis) / rock.radius_major;
    const double b = (d.x() * -rock.axis.y() + d.y() * rock.axis.x()) / rock.radius_minor;
    const double q = a * a + b * b;
    if (q < 1.0) height = std::max(height, rock.height * std::pow(1.0 - q, 0.45));
  }
  return height;
}

double TerrainWorld::Impl::Height(double x, double y) const {
  const TerrainOptions& o = options;
  const uint32_t seed = static_cast<uint32_t>(o.seed) * 1000u;
  double z = o.rolling_amplitude_m * Fbm(x, y, seed + 1, o.rolling_wavelength_m, 4) +
             o.relief_amplitude_m * Fbm(x, y, seed + 2, o.relief_wavelength_m, 3);
  z += RockHeight(x, y);
  const Eigen::Vector2d p(x, y);
  const double along = p.dot(far_direction);
  const double across = p.x() * -far_direction.y() + p.y() * far_direction.x();
  if (o.far_feature == "ridge") {
    // A crest that wanders and varies in height, over a broad base.
    const double crest = o.far_distance_m + 0.15 * o.far_width_m * Fbm(across, 0, seed + 3, 400, 2);
    const double profile = std::exp(-std::pow((along - crest) / o.far_width_m, 2));
    z += o.far_height_m * profile * (0.8 + 0.3 * Fbm(across, along, seed + 4, 150, 3));
  } else if (o.far_feature == "wall") {
    const double rise = SmoothStep(o.far_distance_m, o.far_distance_m + o.far_width_m, along);
    z += o.far_height_m * rise * (0.9 + 0.2 * Fbm(across, along, seed + 5, 6, 3));
  } else if (o.far_feature == "crater") {
    const double r = (p - crater_centre).norm();
    const double rim = o.far_height_m * std::exp(-std::pow((r - o.crater_radius_m) / o.far_width_m, 2));
    const double floor =
        -o.crater_depth_m * (1.0 - SmoothStep(0.75 * o.crater_radius_m, o.crater_radius_m, r));
    z += (rim + floor) * (0.85 + 0.3 * Fbm(x, y, seed + 6, 120, 3));
  }
  return z;
}

cv::Vec3f TerrainWorld::Impl::Albedo(double x, double y, double z, double footprint) const {
  const uint32_t seed = static_cast<uint32_t>(options.seed) * 1000u + 500u;
  // Rocks first (their test needs the ground position); then the texture coordinates take z
  // in, so that steep faces are not streaked along the fall line.
  const bool on_rock = RockHeight(x, y) > 0.01;
  x += 0.7 * z;
  y -= 0.6 * z;
  const double gravel = SmoothStep(-0.15, 0.35, Fbm(x, y, seed + 1, 14.0, 2));
  const double rock = on_rock ? 1.0 : SmoothStep(0.45, 0.65, Fbm(x, y, seed + 2, 35.0, 2));
  const double sand = (1.0 - gravel) * (1.0 - rock);
  const double gravel_weight = gravel * (1.0 - rock);
  // Shared multi-scale detail from 4 m down to 1 cm, minus what the footprint cannot resolve.
  // Persistence 0.75: natural ground keeps contrast at fine scales.
  const double detail = Fbm(x, y, seed + 3, 4.0, 9, footprint, 0.75);
  const double fine = Fbm(x, y, seed + 4, 0.25, 4, footprint, 0.8);  // gravel grains
  const double large = 0.08 * Fbm(x, y, seed + 5, 300.0, 2);
  const double base = 0.55 * sand + 0.42 * gravel_weight + 0.30 * rock + large;
  const double texture = (0.22 * sand + 0.25 * gravel_weight + 0.25 * rock) * detail +
                         0.30 * gravel_weight * fine;
  const double reflectance = std::clamp(base + texture, 0.02, 1.0);
  const cv::Vec3f tint = sand * cv::Vec3f(1.0f, 0.80f, 0.62f) +
                         gravel_weight * cv::Vec3f(0.92f, 0.80f, 0.70f) +
                         rock * cv::Vec3f(0.78f, 0.72f, 0.68f);
  return static_cast<float>(reflectance) * tint;
}

void TerrainWorld::Impl::BuildLevels() {
  const TerrainOptions& o = options;
  Eigen::Vector2d low = path[0], high = path[0];
  for (const auto& p : path) {
    low = low.cwiseMin(p);
    high = high.cwiseMax(p);
  }
  const double cells[3] = {o.fine_cell_m, o.mid_cell_m, o.far_cell_m};
  const double margins[3] = {o.fine_margin_m, o.mid_margin_m, o.far_margin_m};
  // Each level's box is snapped to the next coarser cell so that the levels nest exactly.
  levels.resize(3);
  for (int l = 0; l < 3; ++l) {
    const double snap = l < 2 ? cells[l + 1] : cells[l];
    Level& level = levels[l];
    level.cell = cells[l];
    level.x0 = std::floor((low.x() - margins[l]) / snap) * snap;
    level.y0 = std::floor((low.y() - margins[l]) / snap) * snap;
    const double x1 = std::ceil((high.x() + margins[l]) / snap) * snap;
    const double y1 = std::ceil((high.y() + margins[l]) / snap) * snap;
    level.nx = static_cast<int>(std::lround((x1 - level.x0) / level.cell));
    level.ny = static_cast<int>(std::lround((y1 - level.y0) / level.cell));
  }
  for (int l = 0; l < 3; ++l) {
    Level& level = levels[l];
    if (l > 0) {
      const Level& finer = levels[l - 1];
      level.hole_c0 = static_cast<int>(std::lround((finer.x0 - level.x0) / level.cell));
      level.hole_r0 = static_cast<int>(std::lround((finer.y0 - level.y0) / level.cell));
      level.hole_c1 = level.hole_c0 + static_cast<int>(std::lround(finer.nx * finer.cell / level.cell));
      level.hole_r1 = level.hole_r0 + static_cast<int>(std::lround(finer.ny * finer.cell / level.cell));
    }
    const int stride = level.nx + 1;
    level.height.assign(static_cast<size_t>(stride) * (level.ny + 1), 0.0f);
    cv::parallel_for_(cv::Range(0, level.ny + 1), [&](const cv::Range& rows) {
      for (int r = rows.start; r < rows.end; ++r) {
        for (int c = 0; c <= level.nx; ++c) {
          level.height[static_cast<size_t>(r) * stride + c] =
              static_cast<float>(Height(level.x0 + c * level.cell, level.y0 + r * level.cell));
        }
      }
    });
  }
  // Boundary vertices of a finer level lie on edges of the coarser one: give them the coarse
  // edge's linear height so the two meshes meet without cracks.
  for (int l = 0; l < 2; ++l) {
    Level& fine = levels[l];
    const Level& coarse = levels[l + 1];
    const int stride = fine.nx + 1;
    auto coarse_height = [&](int cr, int cc) {
      return static_cast<double>(coarse.height[static_cast<size_t>(cr) * (coarse.nx + 1) + cc]);
    };
    const int ratio = static_cast<int>(std::lround(coarse.cell / fine.cell));
    auto set_on_edge = [&](int r, int c) {
      const double x = (fine.x0 + c * fine.cell - coarse.x0) / coarse.cell;
      const double y = (fine.y0 + r * fine.cell - coarse.y0) / coarse.cell;
      const int cc = static_cast<int>(std::floor(x + 1e-9));
      const int cr = static_cast<int>(std::floor(y + 1e-9));
      const double tx = x - cc;
      const double ty = y - cr;
      double h;
      if (c % ratio == 0 && r % ratio == 0) h = coarse_height(cr, cc);
      else if (r == 0 || r == fine.ny) h = (1 - tx) * coarse_height(cr, cc) + tx * coarse_height(cr, cc + 1);
      else h = (1 - ty) * coarse_height(cr, cc) + ty * coarse_height(cr + 1, cc);
      fine.height[static_cast<size_t>(r) * stride + c] = static_cast<float>(h);
    };
    for (int c = 0; c <= fine.nx; ++c) {
      set_on_edge(0, c);
      set_on_edge(fine.ny, c);
    }
    for (int r = 0; r <= fine.ny; ++r) {
      set_on_edge(r, 0);
      set_on_edge(r, fine.nx);
    }
  }
  for (Level& level : levels) {
    const int stride = level.nx + 1;
    level.normal.assign(level.height.size(), cv::Vec3f(0, 0, 1));
    for (int r = 0; r <= level.ny; ++r) {
      for (int c = 0; c <= level.nx; ++c) {
        const int c0 = std::max(c - 1, 0), c1 = std::min(c + 1, level.nx);
        const int r0 = std::max(r - 1, 0), r1 = std::min(r + 1, level.ny);
        const double dzdx = (level.height[static_cast<size_t>(r) * stride + c1] -
                             level.height[static_cast<size_t>(r) * stride + c0]) /
                            ((c1 - c0) * level.cell);
        const double dzdy = (level.height[static_cast<size_t>(r1) * stride + c] -
                             level.height[static_cast<size_t>(r0) * stride + c]) /
                            ((r1 - r0) * level.cell);
        cv::Vec3f n(static_cast<float>(-dzdx), static_cast<float>(-dzdy), 1.0f);
        level.normal[static_cast<size_t>(r) * stride + c] = n / cv::norm(n);
      }
    }
  }
}

// The mesh splits every cell along the diagonal from (c, r) to (c + 1, r + 1).
double TerrainWorld::Impl::MeshHeight(double x, double y) const {
  for (const Level& level : levels) {
    const double u = (x - level.x0) / level.cell;
    const double v = (y - level.y0) / level.cell;
    if (u < 0 || v < 0 || u > level.nx || v > level.ny) continue;
    const int c = std::min(static_cast<int>(u), level.nx - 1);
    const int r = std::min(static_cast<int>(v), level.ny - 1);
    if (c >= level.hole_c0 && c < level.hole_c1 && r >= level.hole_r0 && r < level.hole_r1) {
      continue;  // a finer level covers it; it was visited first
    }
    const double tu = u - c;
    const double tv = v - r;
    const double h00 = level.H(r, c), h10 = level.H(r, c + 1), h01 = level.H(r + 1, c),
                 h11 = level.H(r + 1, c + 1);
    if (tu >= tv) return h00 + tu * (h10 - h00) + tv * (h11 - h10);  // lower-right triangle
    return h00 + tv * (h01 - h00) + tu * (h11 - h01);                // upper-left triangle
  }
  return std::numeric_limits<double>::quiet_NaN();
}

}  // namespace wide_baseline_stereo
