// The terrain map: one pair's common sigma is not averaged away, conflicting pairs are flagged,
// and on a simulated pair each cell's height lies within its sigma of the exact terrain as
// often as the sigma says.
#include "test_scenes.h"
#include "wide_baseline_stereo/mapping/dem_files.h"
#include "wide_baseline_stereo/mapping/pair_points.h"
#include "wide_baseline_stereo/mapping/terrain_map.h"
#include "wide_baseline_stereo/stereo/pipeline/pair_pipeline.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <random>

namespace wbs = wide_baseline_stereo;

namespace {

// A flat patch at height `height` seen from 20 m up and 60 m away, `count` points in one cell, each
// with independent sigma `matching` and total `total` along its ray.
std::vector<wbs::MapPoint> Patch(double height, int count, double matching, double total, uint64_t seed) {
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> inside(-0.45, 0.45);
  std::vector<wbs::MapPoint> points;
  for (int i = 0; i < count; ++i) {
    wbs::MapPoint point;
    point.position = Eigen::Vector3d(0.5 + inside(random), 0.5 + inside(random), height);
    point.range_std = total;
    point.range_std_matching = matching;
    points.push_back(point);
  }
  return points;
}

}  // namespace

TEST(TerrainMap, APairsCommonSigmaIsCountedOnceHoweverManyPoints) {
  wbs::TerrainMapOptions options;
  options.cells = 10;
  ASSERT_EQ(options.Check(), "");
  const Eigen::Vector3d camera(-60, 0.5, 20);  // 18 m above the patch: |u_z| = 0.285
  const double to_height = 18 / std::hypot(60.5, 18.0);
  for (const int count : {10, 10000}) {
    wbs::TerrainMap map(options, Eigen::Vector2d(0, 0));
    EXPECT_EQ(map.AddPair(Patch(2.0, count, 0.1, 1.0, 5), camera), count);
    int column, row;
    ASSERT_TRUE(map.CellOf(0.5, 0.5, &column, &row));
    const wbs::TerrainCell& cell = map.At(column, row);
    ASSERT_TRUE(cell.known());
    EXPECT_NEAR(cell.height, 2.0, 1e-9);
    // The common part: sqrt(1 - 0.01) m along the ray, whatever the count.
    const double common = std::sqrt(1.0 - 0.01) * to_height;
    EXPECT_GT(cell.height_std, common * 0.99) << count << " points";
    EXPECT_LT(cell.height_std, std::hypot(common, 0.1 * to_height / std::sqrt(count)) * 1.01) << count << " points";
  }
}

namespace {

// Patch()'s camera, 18 m above the patch, and what carries a sigma along its ray into height.
const Eigen::Vector3d kPatchCamera(-60, 0.5, 20);
const double kPatchToHeight = 18 / std::hypot(60.5, 18.0);

// A 10 x 10 map with no shared odometry length, and the sigma of Patch()'s cell in it.
wbs::TerrainMapOptions PatchMapOptions() {
  wbs::TerrainMapOptions options;
  options.cells = 10;
  options.shared_baseline_std_fraction = 0;
  return options;
}
double PatchCellStd(const wbs::TerrainMap& map) {
  int column, row;
  if (!map.CellOf(0.5, 0.5, &column, &row) || !map.At(column, row).known()) return NAN;
  return map.At(column, row).height_std;
}

}  // namespace

TEST(TerrainMap, APairsMatchingErrorsCountOncePerMatchingWindow) {
  // Neighbouring pixels share their matching window: N points of one pair in one cell carry
  // N / k independent matching errors, not N (k = points_per_independent_error).
  wbs::TerrainMapOptions options = PatchMapOptions();
  const double matching = 0.1 * kPatchToHeight;  // one point's height sigma (no common part)
  for (const double k : {1.0, 225.0}) {
    options.points_per_independent_error = k;
    ASSERT_EQ(options.Check(), "");
    for (const int count : {100, 900}) {
      wbs::TerrainMap map(options, Eigen::Vector2d(0, 0));
      map.AddPair(Patch(2.0, count, 0.1, 0.1, 7), kPatchCamera);
      const double expected = matching * std::sqrt(std::min<double>(count, k) / count);
      EXPECT_NEAR(PatchCellStd(map), expected, 0.01 * expected) << count << " points, k " << k;
    }
  }
  options.points_per_independent_error = 0.5;
  EXPECT_NE(options.Check().find("points_per_independent_error"), std::string::npos);
}

TEST(TerrainMap, PairsRepeatTheSharedPartOfTheirMatchingAndMotionErrors) {
  // Two pairs of one cell: the shared fraction rho of the variance stays, the rest halves. First
  // matching alone (100 points within one matching window: one error), then 0.3 m along the ray
  // of which 0.05 matching, with the motion's share.
  const double matching_only = 0.1 * kPatchToHeight;
  const double matching = 0.05 * kPatchToHeight, motion = std::sqrt(0.3 * 0.3 - 0.05 * 0.05) * kPatchToHeight;
  for (const bool motion_share : {false, true}) {
    for (const double rho : {0.0, 0.6}) {
      wbs::TerrainMapOptions options = PatchMapOptions();
      options.points_per_independent_error = 225;  // the 100 points share one matching error
      options.shared_matching_fraction = motion_share ? 0.0 : rho;
      options.shared_motion_fraction = motion_share ? rho : 0.0;
      ASSERT_EQ(options.Check(), "");
      wbs::TerrainMap map(options, Eigen::Vector2d(0, 0));
      const double total = motion_share ? 0.3 : 0.1, along = motion_share ? 0.05 : 0.1;
      map.AddPair(Patch(2.0, 100, along, total, 8), kPatchCamera);
      const double one = motion_share ? std::hypot(matching, motion) : matching_only;
      EXPECT_NEAR(PatchCellStd(map), one, 0.01 * one) << "motion share " << motion_share << ", rho " << rho;
      map.AddPair(Patch(2.0, 100, along, total, 9), kPatchCamera);
      const double two = motion_share ? std::sqrt(matching * matching / 2 + motion * motion * (rho + (1 - rho) / 2))
                                      : matching_only * std::sqrt(rho + (1 - rho) / 2);
      EXPECT_NEAR(PatchCellStd(map), two, 0.01 * two) << "motion share " << motion_share << ", rho " << rho;
    }
  }
  wbs::TerrainMapOptions wrong = PatchMapOptions();
  wrong.shared_motion_fraction = 1.0;
  EXPECT_NE(wrong.Check().find("shared_motion_fraction"), std::string::npos);
  wrong.shared_motion_fraction = 0;
  wrong.shared_matching_fraction = 1.0;
  EXPECT_NE(wrong.Check().find("shared_matching_fraction"), std::string::npos);
}

TEST(TerrainMap, PairsFuseAndAConflictIsFlaggedNotAveraged) {
  wbs::TerrainMapOptions options;
  options.cells = 10;
  options.shared_matching_fraction = 0;  // the pairs' matching and motion independent
  options.shared_motion_fraction = 0;
  options.shared_baseline_std_fraction = 0;  // the pairs' common parts independent
  const Eigen::Vector3d camera(-60, 0.5, 20);
  wbs::TerrainMap map(options, Eigen::Vector2d(0, 0));
  map.AddPair(Patch(2.00, 200, 0.05, 0.3, 1), camera);
  int column, row;
  ASSERT_TRUE(map.CellOf(0.5, 0.5, &column, &row));
  const double alone = map.At(column, row).height_std;
  map.AddPair(Patch(2.02, 200, 0.05, 0.3, 2), camera);  // agrees: fused, sigma / sqrt(2)
  EXPECT_EQ(map.At(column, row).pairs, 2);
  EXPECT_NEAR(map.At(column, row).height, 2.01, 1e-4);
  EXPECT_NEAR(map.At(column, row).height_std, alone / std::sqrt(2.0), 1e-2 * alone);
  EXPECT_FALSE(map.At(column, row).conflict);
  map.AddPair(Patch(4.0, 200, 0.05, 0.3, 3), camera);  // 2 m off, about 20 sigma: flagged
  EXPECT_TRUE(map.At(column, row).conflict);
  EXPECT_EQ(map.At(column, row).pairs, 2);
  EXPECT_NEAR(map.At(column, row).height, 2.01, 1e-4);
  EXPECT_EQ(map.conflict_cells(), 1);
  options.cells = 1;
  EXPECT_NE(options.Check().find("cells"), std::string::npos);
}

// The odometry length's error is one scale error for the whole traverse: its share of each pair's
// common sigma is added once to the fused cell, while the rest fuses as independent.
TEST(TerrainMap, TheOdometrysLengthErrorIsOneDrawForEveryPair) {
  const Eigen::Vector3d camera(-60, 0.5, 20);
  const double range = std::hypot(60.0, 18.0), to_height = 18 / range;  // to the patch's centre
  const double fraction = 0.002, matching = 0.05, total = 0.3;  // m along the ray
  const double shared = range * fraction * to_height;
  const double rest = std::sqrt(total * total - matching * matching - std::pow(range * fraction, 2)) * to_height;
  double alone = 0, independent = 0, fused = 0;
  for (const double shared_fraction : {fraction, 0.0}) {
    wbs::TerrainMapOptions options;
    options.cells = 10;
    options.shared_matching_fraction = 0;  // the pairs' matching and motion independent
    options.shared_motion_fraction = 0;
    options.shared_baseline_std_fraction = shared_fraction;
    ASSERT_EQ(options.Check(), "");
    wbs::TerrainMap map(options, Eigen::Vector2d(0, 0));
    map.AddPair(Patch(2.00, 200, matching, total, 1), camera);
    int column, row;
    ASSERT_TRUE(map.CellOf(0.5, 0.5, &column, &row));
    const double one = map.At(column, row).height_std;
    map.AddPair(Patch(2.02, 200, matching, total, 2), camera);
    EXPECT_EQ(map.At(column, row).pairs, 2);
    EXPECT_NEAR(map.At(column, row).height, 2.01, 1e-4);
    if (shared_fraction > 0) {
      alone = one;
      fused = map.At(column, row).height_std;
    } else {
      independent = map.At(column, row).height_std;
      EXPECT_NEAR(one, alone, 1e-5 * alone);  // one pair: the same sigma either way (to rounding)
    }
  }
  // Two pairs: the independent rest (and the matching part) shrinks by sqrt(2), the shared part
  // stays.
  const double per_pair_rest_squared = alone * alone - shared * shared;
  EXPECT_NEAR(fused, std::sqrt(per_pair_rest_squared / 2 + shared * shared), 0.01 * fused);
  EXPECT_NEAR(independent, alone / std::sqrt(2.0), 0.01 * alone);
  EXPECT_GT(fused, 1.05 * independent);
  EXPECT_GT(per_pair_rest_squared, 0.95 * rest * rest);  // the rest is what it should be
  wbs::TerrainMapOptions wrong;
  wrong.shared_baseline_std_fraction = 1.5;
  EXPECT_NE(wrong.Check().find("shared_baseline_std_fraction"), std::string::npos);
}

// A mars_yard pair (1 m, 640x480) through ProcessPair, its cloud placed with the true camera pose
// (no odometry drift: the fusion alone), against the exact mesh height at each cell centre. The
// prior's length is the true one, and says so (sigma_B 1 mm): a stated 3 % that this pair does not
// have would inflate every cell's sigma.
// The known cells with 10 or more points against the mesh height at their centres.
struct MeshComparison {
  int compared = 0;
  double within_1 = 0, within_3 = 0;
};
MeshComparison CompareWithMesh(const wbs::TerrainMap& map, const wbs::TerrainWorld& world) {
  MeshComparison result;
  int within_1 = 0, within_3 = 0;
  for (int row = 0; row < map.cells(); ++row) {
    for (int column = 0; column < map.cells(); ++column) {
      const wbs::TerrainCell& cell = map.At(column, row);
      if (!cell.known() || cell.points < 10) continue;
      const Eigen::Vector2d centre = map.CellCentre(column, row);
      const double truth = world.MeshHeight(centre.x(), centre.y());
      if (!std::isfinite(truth)) continue;
      const double z = (cell.height - truth) / cell.height_std;
      ++result.compared;
      within_1 += std::abs(z) <= 1;
      within_3 += std::abs(z) <= 3;
    }
  }
  if (result.compared > 0) {
    result.within_1 = static_cast<double>(within_1) / result.compared;
    result.within_3 = static_cast<double>(within_3) / result.compared;
  }
  return result;
}

TEST(TerrainMap, CellsOfASimulatedPairLieWithinTheirSigmaOfTheTruth) {
  const auto scene = wbs::testing_scenes::MarsYardPair(WBS_CONFIG_DIR, 5);
  const Eigen::Isometry3d prior = wbs::testing_scenes::WithHeadingError(scene.truth, 1.0);
  const wbs::PairResult pair =
      wbs::ProcessPair(scene.frame0.mono, scene.frame1.mono, scene.camera, {}, prior, wbs::PairPipelineOptions(),
                       wbs::PairStages::kAll, 0.001);
  ASSERT_TRUE(pair.ok) << pair.failed_stage << ": " << pair.failure;
  const Eigen::Isometry3d world_from_left = scene.world_from_camera0 * pair.rectification.T_cam0_left_rectified;
  const std::vector<wbs::MapPoint> points = wbs::MapPointsOfPair(pair.points, world_from_left);
  wbs::TerrainMapOptions options;
  options.cell_size_m = 0.5;
  options.cells = 160;
  wbs::TerrainMap map(options, world_from_left.translation().head<2>());
  EXPECT_GT(map.AddPair(points, world_from_left.translation()), static_cast<int>(0.9 * points.size()));
  const MeshComparison comparison = CompareWithMesh(map, *scene.world);
  ASSERT_GT(comparison.compared, 300);
  std::cout << "terrain map of one mars_yard pair: " << comparison.compared << " cells (" << map.known_cells()
            << " known), within 1 sigma " << comparison.within_1 << ", within 3 sigma " << comparison.within_3 << "\n";
  EXPECT_GT(comparison.within_3, 0.9);
  EXPECT_GT(comparison.within_1, 0.5);
  EXPECT_LT(comparison.within_1, 0.9);
}

// Six overlapping 1 m pairs of one traverse at 1024x768, placed through their true poses with
// the exact baseline length (so that only the matching and the motion remain in sigma): the pairs
// share most of their matching error, and the fused cells must say so. Counting every point's
// matching error as independent and every pair's as its own, the fused cells lay within 1 sigma
// 0.20 and within 3 sigma 0.46 of the truth; now 0.64 and 0.96. (At 640x480 the same six pairs
// give 0.44 and 0.95: a smaller image puts fewer pixels in a matching window's worth of ground.)
TEST(TerrainMap, FusedCellsOfATraverseLieWithinTheirSigmaOfTheTruth) {
  wbs::PairPipelineOptions pipeline;
  pipeline.triangulation.baseline_std_fraction = 0;
  wbs::TerrainMapOptions options;
  options.cell_size_m = 0.5;
  options.cells = 160;
  options.shared_baseline_std_fraction = 0;
  std::unique_ptr<wbs::TerrainMap> map;
  std::shared_ptr<const wbs::TerrainWorld> world;
  for (int first = 0; first < 6; ++first) {
    const auto scene = wbs::testing_scenes::ScenarioPair(WBS_CONFIG_DIR, "mars_yard", first, first + 5, 4, false);
    const Eigen::Isometry3d prior = wbs::testing_scenes::WithHeadingError(scene.truth, 1.0);
    const wbs::PairResult pair =
        wbs::ProcessPair(scene.frame0.mono, scene.frame1.mono, scene.camera, {}, prior, pipeline);
    ASSERT_TRUE(pair.ok) << "pair " << first << ": " << pair.failed_stage << ": " << pair.failure;
    const Eigen::Isometry3d world_from_left = scene.world_from_camera0 * pair.rectification.T_cam0_left_rectified;
    if (!map) map = std::make_unique<wbs::TerrainMap>(options, world_from_left.translation().head<2>());
    map->AddPair(wbs::MapPointsOfPair(pair.points, world_from_left), world_from_left.translation());
    world = scene.world;
  }
  const MeshComparison comparison = CompareWithMesh(*map, *world);
  ASSERT_GT(comparison.compared, 300);
  std::cout << "terrain map of six mars_yard pairs: " << comparison.compared << " cells, within 1 sigma "
            << comparison.within_1 << ", within 3 sigma " << comparison.within_3 << "\n";
  EXPECT_GT(comparison.within_3, 0.9);
  EXPECT_GT(comparison.within_1, 0.5);
  EXPECT_LT(comparison.within_1, 0.9);
}

// The GeoTIFF holds height and sigma north-up, NaN where unknown, with the map's corner and cell
// size as its geotransform and the local frame named; the PNGs are black where unknown.
TEST(TerrainMap, GeoTiffAndPicturesHoldTheMapNorthUp) {
  wbs::TerrainMapOptions options;
  options.cells = 8;
  options.cell_size_m = 2.0;
  wbs::TerrainMap map(options, Eigen::Vector2d(100, 50));  // x 92..108, y 42..58
  std::vector<wbs::MapPoint> points;
  for (int i = 0; i < 40; ++i) {
    for (int j = 0; j < 20; ++j) {  // a plane rising 0.1 m per m northward, on the southern half
      wbs::MapPoint point;
      point.position = Eigen::Vector3d(92.1 + 0.4 * i, 42.1 + 0.4 * j, 3 + 0.1 * (42.1 + 0.4 * j - 42));
      point.range_std = 0.2;
      point.range_std_matching = 0.05;
      points.push_back(point);
    }
  }
  map.AddPair(points, Eigen::Vector3d(100, 20, 10));
  const std::string path = std::string(WBS_TEST_OUT) + "/terrain_map_test.tif";
  ASSERT_EQ(wbs::WriteGeoTiff(path, map, "odom"), "");
  cv::Mat height, height_std;
  double geotransform[6];
  std::string wkt;
  ASSERT_EQ(wbs::ReadGeoTiff(path, &height, &height_std, geotransform, &wkt), "");
  ASSERT_EQ(height.size(), cv::Size(8, 8));
  EXPECT_DOUBLE_EQ(geotransform[0], 92.0);  // west edge
  EXPECT_DOUBLE_EQ(geotransform[3], 58.0);  // north edge
  EXPECT_DOUBLE_EQ(geotransform[1], 2.0);
  EXPECT_DOUBLE_EQ(geotransform[5], -2.0);
  EXPECT_NE(wkt.find("LOCAL_CS"), std::string::npos) << wkt;
  EXPECT_NE(wkt.find("odom"), std::string::npos) << wkt;
  // Row 7 is the southernmost (y 42..44, centre 43): 3 + 0.1 * 1 = 3.1 at the cell centre.
  EXPECT_NEAR(height.at<float>(7, 0), 3.1f, 0.02);
  EXPECT_NEAR(height.at<float>(4, 3), 3.7f, 0.02);  // y 48..50, centre 49
  EXPECT_TRUE(std::isnan(height.at<float>(0, 0)));  // the north: unknown
  // What gdalinfo prints: two Float32 bands, 8 x 8 cells, the corners of x 92..108, y 42..58.
  const std::string info = wbs::GdalInfoText(path);
  EXPECT_NE(info.find("Driver: GTiff"), std::string::npos) << info;
  EXPECT_NE(info.find("Size is 8, 8"), std::string::npos) << info;
  EXPECT_NE(info.find("Band 2 Block="), std::string::npos) << info;
  EXPECT_EQ(info.find("Band 3"), std::string::npos) << info;
  EXPECT_NE(info.find("Type=Float32"), std::string::npos) << info;
  double west = 0, north = 0, east = 0, south = 0;
  const size_t upper_left = info.find("Upper Left"), lower_right = info.find("Lower Right");
  ASSERT_NE(upper_left, std::string::npos) << info;
  ASSERT_NE(lower_right, std::string::npos) << info;
  EXPECT_EQ(std::sscanf(info.c_str() + upper_left, "Upper Left ( %lf , %lf )", &west, &north), 2) << info;
  EXPECT_EQ(std::sscanf(info.c_str() + lower_right, "Lower Right ( %lf , %lf )", &east, &south), 2) << info;
  EXPECT_DOUBLE_EQ(west, 92.0);
  EXPECT_DOUBLE_EQ(north, 58.0);
  EXPECT_DOUBLE_EQ(east, 108.0);
  EXPECT_DOUBLE_EQ(south, 42.0);
  EXPECT_EQ(wbs::GdalInfoText(std::string(WBS_TEST_OUT) + "/no_such_map.tif"), "");
  EXPECT_TRUE(std::isnan(height_std.at<float>(0, 0)));
  EXPECT_GT(height_std.at<float>(7, 0), 0.0f);
  const cv::Mat shade = wbs::HillshadeImage(height, 2.0);
  EXPECT_EQ(shade.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
  EXPECT_NE(shade.at<cv::Vec3b>(7, 0), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(wbs::StdImage(height_std, 1.0).at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
  // The known cells are the southern half (rows 4-7): the pictures are cropped to them.
  EXPECT_EQ(wbs::KnownBounds(height, 0), cv::Rect(0, 4, 8, 4));
  EXPECT_EQ(wbs::KnownBounds(height, 2), cv::Rect(0, 2, 8, 6));
}

TEST(TerrainMap, ConfigYamlMirrorsTheStructDefaults) {
  EXPECT_EQ(wbs::TerrainMap::BytesPerCell(), 56u);  // what Check() and terrain_map.yaml say a cell takes
  wbs::TerrainMapOptions from_yaml, defaults;
  from_yaml.cells = 7;
  ASSERT_EQ(wbs::LoadYamlSections(std::string(WBS_CONFIG_DIR) + "/terrain_map.yaml", {{"terrain_map", from_yaml.Fields()}}),
            "");
  EXPECT_EQ(wbs::OptionFieldValues(from_yaml.Fields()), wbs::OptionFieldValues(defaults.Fields()));
}

// The rolling window: recentred by whole cells once the rover nears an edge, the cells that stay
// keep their estimates at the same place, the ones left behind are dropped and counted, and the
// window's size (its memory) does not change.
TEST(TerrainMap, TheWindowFollowsTheRoverAndKeepsWhatStaysInIt) {
  wbs::TerrainMapOptions options;
  options.cell_size_m = 1.0;
  options.cells = 10;  // x and y in [-5, 5) around the start
  options.follow_margin_fraction = 0.25;
  wbs::TerrainMap map(options, Eigen::Vector2d::Zero());
  auto patch = [](double x, double y, double z) {
    std::vector<wbs::MapPoint> points;
    for (int i = 0; i < 5; ++i) {
      wbs::MapPoint p;
      p.position = Eigen::Vector3d(x + 0.05 * i, y, z);
      p.range_std = 0.02;
      p.range_std_matching = 0.01;
      points.push_back(p);
    }
    return points;
  };
  ASSERT_EQ(map.AddPair(patch(1.2, 0.3, 2.0), Eigen::Vector3d(0, 0, 10)), 5);
  ASSERT_EQ(map.AddPair(patch(-4.5, 0.5, 1.0), Eigen::Vector3d(0, 0, 10)), 5);
  ASSERT_EQ(map.known_cells(), 2);
  EXPECT_FALSE(map.Follow(Eigen::Vector2d(0.5, 0.5)));  // 5.5 m from the edges, margin 2.5 m
  EXPECT_TRUE(map.Follow(Eigen::Vector2d(3.9, 0.5)));   // 1.1 m from the east edge
  int column = -1, row = -1;
  ASSERT_TRUE(map.CellOf(1.2, 0.3, &column, &row));
  EXPECT_NEAR(map.At(column, row).height, 2.0, 1e-9);
  EXPECT_NEAR(map.CellCentre(column, row).x(), 1.5, 1e-9);  // the cell kept its bounds
  EXPECT_FALSE(map.CellOf(-4.5, 0.5, &column, &row));      // left behind
  EXPECT_EQ(map.dropped_cells(), 1);
  EXPECT_EQ(map.known_cells(), 1);
  EXPECT_TRUE(map.CellOf(7.9, 0.5, &column, &row));  // the window now reaches x = 8
  EXPECT_EQ(map.cells(), 10);
  // A fixed window (0) never moves.
  options.follow_margin_fraction = 0;
  wbs::TerrainMap fixed(options, Eigen::Vector2d::Zero());
  EXPECT_FALSE(fixed.Follow(Eigen::Vector2d(4.9, 4.9)));
  options.follow_margin_fraction = 0.5;
  EXPECT_NE(options.Check(), "");
}
