#pragma once
// A 2.5-D elevation map of a traverse, fused from every pair's cloud with an honest sigma per cell.
//
// Each point's range sigma lies along its ray from the left camera. Carried into height it is
// sigma_r |u_z| for the error along the vertical, plus sigma_r |u_xy| |grad h| for the horizontal
// shift on a slope (at grazing incidence most of a range error moves a point sideways). A pair's
// sigma splits into the independent matching part (range_std_matching) and the part common to
// the whole pair (motion and baseline: one draw per pair). Per cell, each pair's points are
// averaged with the independent part alone, and the common part is added once to that pair's
// estimate; pairs then fuse as independent estimates. So a million points of one pair never
// shrink its common part. Neighbouring points share their matching window, so a pair's cell
// counts one independent matching error per window's worth of points. What every pair of the
// traverse repeats is added once to the fused cell, as the pairs' weighted mean: the odometry
// length's share of the common part, and fixed shares of each pair's matching and motion
// variance (nearby views of one surface err alike).
//
// A pair's estimate that disagrees with what the cell holds by more than `conflict_sigma` is
// not averaged in: the cell is flagged (conflict) and keeps the estimate with the smaller sigma.
//
// The grid is a square window of `cells` x `cells` around `centre_xy` in the odometry frame
// (x east, y north, z up), one resolution; memory is fixed by the window. Follow() rolls the
// window with the rover by whole cells: what it leaves behind is dropped.

#include "wide_baseline_stereo/options_io.h"

#include <Eigen/Core>

#include <cstddef>
#include <limits>
#include <string>
#include <vector>

namespace wide_baseline_stereo {

struct TerrainMapOptions {
  double cell_size_m = 1.0;          // m, the side of a cell
  int cells = 400;                   // cells per side of the square window (3..2000)
  double max_height_std_m = 5.0;     // m: points whose height sigma is larger are left out
  int min_points_per_pair = 3;       // a pair enters a cell with at least this many points
  double conflict_sigma = 4.0;       // pairs disagreeing beyond this many sigma flag the cell
  // Follow(): the window is recentred on the rover once it comes nearer an edge than this
  // fraction of the window's side; 0 keeps the window where it started.
  double follow_margin_fraction = 0.25;
  // The odometry length's sigma / length (the stereo nodelet's triangulation.baseline_std_fraction):
  // that share of each point's common sigma is the same relative error for every pair of the
  // traverse (one scale error of the odometry), so fusing pairs does not shrink it. 0: every
  // pair's common part is independent of the next pair's.
  double shared_baseline_std_fraction = 0.03;
  // Neighbouring points of one pair share their matching window (ml_sgm's sub-pixel fit: 15 x 15
  // px), so their matching errors are not independent: a pair's cell averages at most
  // points / this many independent errors. 1 = every point independent. 20 from mars_yard's
  // ten 1 m pairs (seeds 4, 7) and eleven over 11 m, with the rover's sub-pixel steps and
  // support term (one pair's 3-10 m cells: z RMS 0.70-1.14).
  double points_per_independent_error = 20;
  // Of a pair's matching variance in a cell, the share that every pair seeing the cell has too:
  // the error tied to the surface (its texture and slope under the window), which the next
  // pair's view repeats. Fusing pairs does not shrink it. 0 = the pairs' matching independent.
  // 0.75 from mars_yard's ten 1 m pairs (exact odometry: fused / one 0.76-0.82 is what 0.6-0.8
  // of the variance shared gives); checked on other traverses in docs/terrain_map.md.
  double shared_matching_fraction = 0.75;
  // The same for the pair's motion part (range_std beyond the matching and the odometry length):
  // nearby pairs of one traverse refine their motion on the same terrain, so their rotation
  // errors are alike. 0 = each pair's motion error its own draw. 0.5: desert_ridge's far terrain,
  // five traverses (docs/terrain_map.md).
  double shared_motion_fraction = 0.5;
  std::vector<OptionField> Fields();
  std::string Check() const;
};

/// One point of a pair's cloud in the odometry frame, with its range sigmas (m): all sources and
/// the matching part alone (PointCloud2 fields range_std and range_std_matching).
struct MapPoint {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double range_std = 0, range_std_matching = 0;
};

struct TerrainCell {
  double height = std::numeric_limits<double>::quiet_NaN();  // m, at the cell centre
  double height_std = std::numeric_limits<double>::quiet_NaN();
  int points = 0;       // points fused in, over all pairs
  int pairs = 0;        // pairs fused in
  bool conflict = false;  // a pair disagreed beyond conflict_sigma and was not averaged in
  bool known() const { return pairs > 0; }
};

class TerrainMap {
 public:
  TerrainMap(const TerrainMapOptions& options, const Eigen::Vector2d& centre_xy);

  /// Fuses one pair's cloud seen from `camera_centre` (odometry frame, m). Returns how many
  /// points entered the map.
  int AddPair(const std::vector<MapPoint>& points, const Eigen::Vector3d& camera_centre);

  /// Moves the window by whole cells (cells keep their bounds) so that `centre_xy` lies in its
  /// middle cell; cells that leave the window are dropped. Returns the known cells dropped.
  int Recentre(const Eigen::Vector2d& centre_xy);
  /// Recentres on `rover_xy` when it is nearer an edge than follow_margin_fraction of the side.
  /// Returns true when the window moved.
  bool Follow(const Eigen::Vector2d& rover_xy);
  int dropped_cells() const { return dropped_cells_; }  // known cells dropped by Recentre, in all

  int cells() const { return options_.cells; }
  double cell_size_m() const { return options_.cell_size_m; }
  /// The centre of cell (column, row): column along x, row along y.
  Eigen::Vector2d CellCentre(int column, int row) const;
  /// The cell holding (x, y), or false outside the window.
  bool CellOf(double x, double y, int* column, int* row) const;
  const TerrainCell& At(int column, int row) const { return cells_[row * options_.cells + column]; }
  int pairs_added() const { return pairs_added_; }
  int known_cells() const;
  int conflict_cells() const;
  /// Memory of one cell of the window (its estimate and its fused sums), bytes.
  static size_t BytesPerCell() { return sizeof(TerrainCell) + sizeof(Fused); }

 private:
  struct Fused {
    // Sums over pairs of h / var, 1 / var and shared / var (var without the shared part).
    double weighted_height = 0, weight = 0, weighted_shared = 0;
  };
  void UpdateCell(int index);  // the cell's height and sigma from its fused sums

  TerrainMapOptions options_;
  Eigen::Vector2d origin_;  // the window's corner (min x, min y)
  std::vector<TerrainCell> cells_;
  std::vector<Fused> fused_;
  int pairs_added_ = 0;
  int dropped_cells_ = 0;
};

}  // namespace wide_baseline_stereo
