#include "wide_baseline_stereo/mapping/terrain_map.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

namespace wide_baseline_stereo {

std::vector<OptionField> TerrainMapOptions::Fields() {
  return {{"cell_size_m", &cell_size_m},
          {"cells", &cells},
          {"max_height_std_m", &max_height_std_m},
          {"min_points_per_pair", &min_points_per_pair},
          {"conflict_sigma", &conflict_sigma},
          {"follow_margin_fraction", &follow_margin_fraction},
          {"shared_baseline_std_fraction", &shared_baseline_std_fraction},
          {"points_per_independent_error", &points_per_independent_error},
          {"shared_matching_fraction", &shared_matching_fraction},
          {"shared_motion_fraction", &shared_motion_fraction}};
}

std::string TerrainMapOptions::Check() const {
  if (!(cell_size_m > 0)) return "cell_size_m must be > 0";
  // 56 bytes a cell: 2000 x 2000 is 214 MiB.
  if (cells < 3 || cells > 2000) return "cells must be in 3..2000 (the window is cells^2 x 56 bytes)";
  if (!(max_height_std_m > 0)) return "max_height_std_m must be > 0";
  if (min_points_per_pair < 1) return "min_points_per_pair must be >= 1";
  if (!(conflict_sigma > 0)) return "conflict_sigma must be > 0";
  if (!(follow_margin_fraction >= 0 && follow_margin_fraction < 0.5))
    return "follow_margin_fraction must be in [0, 0.5) (0 = a fixed window)";
  if (!(shared_matching_fraction >= 0 && shared_matching_fraction < 1))
    return "shared_matching_fraction must be in [0, 1) (the share of a pair's matching variance that other pairs repeat)";
  if (!(shared_motion_fraction >= 0 && shared_motion_fraction < 1))
    return "shared_motion_fraction must be in [0, 1) (the share of a pair's motion variance that other pairs repeat)";
  if (!(points_per_independent_error >= 1))
    return "points_per_independent_error must be >= 1 (1 = every point's matching error independent)";
  if (!(shared_baseline_std_fraction >= 0 && shared_baseline_std_fraction < 1))
    return "shared_baseline_std_fraction must be in [0, 1) (the odometry length's sigma / length; 0 = none shared)";
  return "";
}

TerrainMap::TerrainMap(const TerrainMapOptions& options, const Eigen::Vector2d& centre_xy)
    : options_(options),
      origin_(centre_xy - Eigen::Vector2d::Constant(0.5 * options.cells * options.cell_size_m)),
      cells_(static_cast<size_t>(options.cells) * options.cells),
      fused_(cells_.size()) {}

Eigen::Vector2d TerrainMap::CellCentre(int column, int row) const {
  return origin_ + options_.cell_size_m * Eigen::Vector2d(column + 0.5, row + 0.5);
}

bool TerrainMap::CellOf(double x, double y, int* column, int* row) const {
  const double u = (x - origin_.x()) / options_.cell_size_m, v = (y - origin_.y()) / options_.cell_size_m;
  if (!(u >= 0 && v >= 0 && u < options_.cells && v < options_.cells)) return false;
  *column = static_cast<int>(u);
  *row = static_cast<int>(v);
  return true;
}

int TerrainMap::known_cells() const {
  return static_cast<int>(std::count_if(cells_.begin(), cells_.end(), [](const TerrainCell& c) { return c.known(); }));
}

int TerrainMap::conflict_cells() const {
  return static_cast<int>(std::count_if(cells_.begin(), cells_.end(), [](const TerrainCell& c) { return c.conflict; }));
}

int TerrainMap::Recentre(const Eigen::Vector2d& centre_xy) {
  const int n = options_.cells;
  int column, row;
  // The shift in whole cells that brings centre_xy into the middle cell (n / 2).
  const Eigen::Vector2d u = (centre_xy - origin_) / options_.cell_size_m;
  if (!u.allFinite()) return 0;
  const long shift_x = static_cast<long>(std::floor(u.x())) - n / 2;
  const long shift_y = static_cast<long>(std::floor(u.y())) - n / 2;
  if (shift_x == 0 && shift_y == 0) return 0;
  std::vector<TerrainCell> cells(cells_.size());
  std::vector<Fused> fused(fused_.size());
  int dropped = 0;
  for (row = 0; row < n; ++row) {
    for (column = 0; column < n; ++column) {
      const int k = row * n + column;
      const long new_column = column - shift_x, new_row = row - shift_y;
      if (new_column < 0 || new_row < 0 || new_column >= n || new_row >= n) {
        dropped += cells_[k].known();
        continue;
      }
      cells[new_row * n + new_column] = cells_[k];
      fused[new_row * n + new_column] = fused_[k];
    }
  }
  cells_.swap(cells);
  fused_.swap(fused);
  origin_ += options_.cell_size_m * Eigen::Vector2d(static_cast<double>(shift_x), static_cast<double>(shift_y));
  dropped_cells_ += dropped;
  return dropped;
}

bool TerrainMap::Follow(const Eigen::Vector2d& rover_xy) {
  if (options_.follow_margin_fraction <= 0 || !rover_xy.allFinite()) return false;
  const double side = options_.cells * options_.cell_size_m;
  const Eigen::Vector2d from_corner = rover_xy - origin_;
  const double margin = options_.follow_margin_fraction * side;
  if (from_corner.minCoeff() >= margin && from_corner.maxCoeff() <= side - margin) return false;
  const Eigen::Vector2d before = origin_;
  Recentre(rover_xy);
  return origin_ != before;
}

void TerrainMap::UpdateCell(int index) {
  const Fused& f = fused_[index];
  TerrainCell& cell = cells_[index];
  cell.height = f.weighted_height / f.weight;
  // The shared part: one draw for every pair, so their weighted mean, not averaged down.
  const double shared = f.weighted_shared / f.weight;
  cell.height_std = std::sqrt(1.0 / f.weight + shared * shared);
}

int TerrainMap::AddPair(const std::vector<MapPoint>& points, const Eigen::Vector3d& camera_centre) {
  const int n = options_.cells;
  // Pass 1: the pair's own mean height per cell, for the slope that a horizontal error meets.
  // The pair touches few of the window's cells: its sums are kept for those alone.
  struct PairCell {
    double height_sum = 0;  // pass 1
    int count = 0;
    Eigen::Vector2d gradient = Eigen::Vector2d::Constant(NAN);
    double weighted = 0, weight = 0, weighted_squares = 0, common_std_sum = 0, shared_std_sum = 0;  // pass 2
    int points = 0;
  };
  std::unordered_map<int, PairCell> pair_cells;
  std::vector<int> cell_of(points.size(), -1);
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d& p = points[i].position;
    int column, row;
    if (!p.allFinite() || !CellOf(p.x(), p.y(), &column, &row)) continue;
    cell_of[i] = row * n + column;
    PairCell& c = pair_cells[cell_of[i]];
    c.height_sum += p.z();
    ++c.count;
  }
  auto mean_height = [&](int column, int row, double* h) {
    if (column < 0 || row < 0 || column >= n || row >= n) return false;
    const auto found = pair_cells.find(row * n + column);
    if (found == pair_cells.end()) return false;
    *h = found->second.height_sum / found->second.count;
    return true;
  };
  // d h / d x along one axis: central where both neighbours are known, else one-sided, else 0.
  auto slope = [&](int column, int row, int dc, int dr) {
    double centre = 0, plus = 0, minus = 0;
    mean_height(column, row, &centre);
    const bool has_plus = mean_height(column + dc, row + dr, &plus);
    const bool has_minus = mean_height(column - dc, row - dr, &minus);
    if (has_plus && has_minus) return (plus - minus) / (2 * options_.cell_size_m);
    if (has_plus) return (plus - centre) / options_.cell_size_m;
    if (has_minus) return (centre - minus) / options_.cell_size_m;
    return 0.0;
  };

  // Pass 2: each point's height carried to its cell centre along the slope, weighted by its
  // independent sigma; the common sigma averaged, to be added once. Of the common part, the
  // odometry length's share (range x shared_baseline_std_fraction, the same relative error for
  // every pair of the traverse) is kept apart: pairs do not average it down.
  int used = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    const int k = cell_of[i];
    if (k < 0) continue;
    const MapPoint& point = points[i];
    if (!(std::isfinite(point.range_std) && std::isfinite(point.range_std_matching) && point.range_std > 0)) continue;
    const int column = k % n, row = k / n;
    PairCell& c = pair_cells.at(k);
    if (!c.gradient.allFinite()) c.gradient = Eigen::Vector2d(slope(column, row, 1, 0), slope(column, row, 0, 1));
    const Eigen::Vector3d ray = (point.position - camera_centre).normalized();
    const double along_slope = c.gradient.norm() * ray.head<2>().norm();
    const double to_height = std::sqrt(ray.z() * ray.z() + along_slope * along_slope);
    const double matching = std::max(1e-4, point.range_std_matching * to_height);
    const double common_all =
        std::sqrt(std::max(0.0, point.range_std * point.range_std - point.range_std_matching * point.range_std_matching)) *
        to_height;
    if (std::hypot(matching, common_all) > options_.max_height_std_m) continue;
    const double range = (point.position - camera_centre).norm();
    const double shared = std::min(common_all, range * options_.shared_baseline_std_fraction * to_height);
    const double common = std::sqrt(std::max(0.0, common_all * common_all - shared * shared));
    const Eigen::Vector2d offset = point.position.head<2>() - CellCentre(column, row);
    const double height = point.position.z() - c.gradient.dot(offset);
    const double w = 1.0 / (matching * matching);
    c.weighted += w * height;
    c.weighted_squares += w * height * height;
    c.weight += w;
    c.common_std_sum += common;
    c.shared_std_sum += shared;
    ++c.points;
    ++used;
  }

  // Each cell's estimate of this pair, fused with the others.
  for (const auto& [k, c] : pair_cells) {
    if (c.points < options_.min_points_per_pair) continue;
    const double height = c.weighted / c.weight;
    // The points' scatter beyond what their sigma says (rocks inside the cell, a slope that is
    // not a plane) widens the estimate: the reduced chi-square, where it exceeds 1.
    const double chi_square = std::max(0.0, c.weighted_squares - c.weight * height * height);
    const double scatter = c.points > 1 ? std::max(1.0, chi_square / (c.points - 1)) : 1.0;
    const double common = c.common_std_sum / c.points;
    // Correlated matching errors: the weighted mean of N points holds N / k independent ones.
    const double correlated = std::min(static_cast<double>(c.points), options_.points_per_independent_error);
    const double matching = scatter * correlated / c.weight;
    // Apart, added once to the fused cell: the odometry length's share and the matching's share
    // that the other pairs repeat.
    const double shared_baseline = c.shared_std_sum / c.points;
    const double shared = std::sqrt(shared_baseline * shared_baseline + options_.shared_matching_fraction * matching +
                                    options_.shared_motion_fraction * common * common);
    const double variance = (1 - options_.shared_matching_fraction) * matching +
                            (1 - options_.shared_motion_fraction) * common * common;
    Fused& f = fused_[k];
    TerrainCell& cell = cells_[k];
    if (cell.known()) {
      // The shared part moves both alike: it does not make them disagree.
      const double cell_variance = 1.0 / f.weight;
      const double disagreement = std::abs(height - cell.height) / std::sqrt(variance + cell_variance);
      if (disagreement > options_.conflict_sigma) {
        cell.conflict = true;
        if (variance + shared * shared < cell.height_std * cell.height_std) {
          f = Fused{height / variance, 1.0 / variance, shared / variance};
          cell.pairs = 1;
          cell.points = c.points;
          UpdateCell(k);
        }
        continue;
      }
    }
    f.weighted_height += height / variance;
    f.weight += 1.0 / variance;
    f.weighted_shared += shared / variance;
    ++cell.pairs;
    cell.points += c.points;
    UpdateCell(k);
  }
  ++pairs_added_;
  return used;
}

}  // namespace wide_baseline_stereo
