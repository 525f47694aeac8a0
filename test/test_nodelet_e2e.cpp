// rostest: the nodelet on a simulator bag played through roslaunch (test/nodelet_*.test).
// Bounds on the motion error, the point count, the depth error against ground_truth/depth,
// the DCB of the published rectified pairs through the offline scorer, and the baseline policy.
#include "bag_scoring.h"
#include "image_conversions.h"
#include "stereo_output_evaluation.h"
#include "wide_baseline_stereo/simulation/terrain_simulator.h"
#include "wide_baseline_stereo/stereo/pipeline/frame_buffer.h"

#include <gtest/gtest.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <std_srvs/Trigger.h>
#include <ros/ros.h>
#include <rosbag/bag.h>

#include <algorithm>
#include <cmath>
#include <iostream>

namespace wbs = wide_baseline_stereo;

namespace {

struct NodeletRun {
  wbs::SimulatorTruth truth;
  std::vector<wbs::PairEvaluation> pairs;
  std::vector<wbs::PairEvaluation> band_pairs;  // depth compared in [band_min_depth_m, band_max_depth_m]
  std::map<double, wbs::PairOutputs> outputs;
  std::map<std::string, std::string> diagnostics;
};

double Param(const std::string& name, double fallback) {
  double value = fallback;
  ros::NodeHandle("~").param(name, value, fallback);
  return value;
}

// One bound per distance band of DepthBandEdges() (3-10 ... 1000-3000 m); a negative entry, or
// a missing list, checks nothing in that band.
std::vector<double> BandParam(const std::string& name) {
  std::vector<double> values;
  ros::NodeHandle("~").getParam(name, values);
  values.resize(wbs::DepthBandEdges().size() - 1, -1.0);
  return values;
}

void PrintBands(const wbs::PairEvaluation& e) {
  std::cout << "  rotation error on the rectified axes (x, y = yaw, z): " << e.rotation_error_axes_deg.transpose()
            << " deg; odometry baseline " << e.baseline_m << " m, true " << e.true_baseline_m << " m (scale error "
            << 100 * (e.baseline_m / e.true_baseline_m - 1) << " %)\n";
  for (size_t b = 0; b < e.depth.bands.size() && b < e.depth_true_length.bands.size(); ++b) {
    const auto& odometry = e.depth.bands[b];
    const auto& image = e.depth_true_length.bands[b];
    if (odometry.count == 0) continue;
    std::cout << "  band " << odometry.min_depth_m << "-" << odometry.max_depth_m
              << " m: " << odometry.count << " points; odometry length: median |e| "
              << 100 * odometry.median_abs_relative << " %, bias " << 100 * odometry.median_relative
              << " %, rms " << odometry.rms_m << " m; true length: median |e| "
              << 100 * image.median_abs_relative << " %, bias " << 100 * image.median_relative
              << " %, rms " << image.rms_m << " m; within 1/2/3 sigma " << odometry.within_1_sigma
              << " / " << odometry.within_2_sigma << " / " << odometry.within_3_sigma
              << ", beyond 5 sigma " << odometry.beyond_5_sigma << ", z rms " << odometry.z_rms
              << "\n";
  }
}

// Collects once, for every test in this process.
const NodeletRun& CollectedRun() {
  static NodeletRun* run = nullptr;
  if (run) return *run;
  run = new NodeletRun;
  std::string bag, ns;
  ros::NodeHandle private_node("~");
  private_node.param<std::string>("truth_bag", bag, "");
  private_node.param<std::string>("nodelet", ns, "/wide_baseline_stereo");
  const std::string error = run->truth.Load(bag);
  EXPECT_EQ(error, "");
  ros::NodeHandle node;
  wbs::OutputCollector collector(node, ns);
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(Param("wait_s", 240));
  int stable = 0;
  while (ros::ok() && stable < 3 && ros::WallTime::now() < deadline) {
    ros::WallDuration(1.0).sleep();
    stable = collector.Idle(static_cast<long>(run->truth.image_count())) ? stable + 1 : 0;
  }
  spinner.stop();
  EXPECT_EQ(stable, 3) << "the nodelet did not finish the bag in time";
  run->outputs = collector.Pairs();
  run->diagnostics = collector.LatestDiagnostics();
  for (const auto& [stamp, pair] : run->outputs) {
    run->pairs.push_back(wbs::EvaluatePair(pair, run->truth, wbs::ScdqemOptions()));
    run->band_pairs.push_back(wbs::EvaluatePair(pair, run->truth, wbs::ScdqemOptions(), Param("band_min_depth_m", 0),
                                                Param("band_max_depth_m", 1e9)));
    const wbs::PairEvaluation& e = run->pairs.back();
    const wbs::PairEvaluation& band = run->band_pairs.back();
    std::cout << "pair " << e.earlier_stamp_s << " -> " << e.later_stamp_s << " s, baseline "
              << e.baseline_m << " m: " << (e.ok ? "ok" : e.failure) << ", rotation error "
              << e.rotation_error_deg << " deg (odometry " << e.prior_rotation_error_deg
              << "), direction error " << e.direction_error_deg << " deg (odometry "
              << e.prior_direction_error_deg << "), " << e.points << " points, depth error median "
              << 100 * e.depth.median_abs_relative << " %, within 5 % " << e.depth.within_5_percent
              << "; in " << Param("band_min_depth_m", 0) << "-" << Param("band_max_depth_m", 1e9)
              << " m: median " << 100 * band.depth.median_abs_relative << " %, within 5 % "
              << band.depth.within_5_percent << "; range_std: within 3 sigma "
              << e.depth.within_3_sigma << ", beyond 5 sigma " << e.depth.beyond_5_sigma
              << "; latency " << e.latency_s
              << " s; the cloud in <camera>_rectified against the disparity: "
              << e.rectified_frame_disparity_error_px << " px\n";
    PrintBands(e);
    for (const auto& bin : e.depth.bins) {
      std::cout << "  true depth " << bin.min_depth_m << "-" << bin.max_depth_m << " m: " << bin.count
                << " points, rms " << bin.rms_m << " m, bias " << bin.bias_m << " m, predicted sigma "
                << bin.median_predicted_sigma_m << " m\n";
    }
  }
  return *run;
}

}  // namespace

TEST(EndToEnd, MotionPointsAndRangeWithinBounds) {
  const NodeletRun& run = CollectedRun();
  ASSERT_GE(static_cast<double>(run.pairs.size()), Param("min_pairs", 1));
  int failed = 0;
  for (size_t i = 0; i < run.pairs.size(); ++i) {
    const wbs::PairEvaluation& pair = run.pairs[i];
    const wbs::PairEvaluation& band = run.band_pairs[i];
    SCOPED_TRACE("pair ending at " + std::to_string(pair.later_stamp_s));
    // The motion is refined before rectification can refuse a pair: checked either way.
    EXPECT_LT(pair.rotation_error_deg, Param("max_rotation_error_deg", 0.3));
    EXPECT_LT(pair.direction_error_deg, Param("max_direction_error_deg", 2.0));
    // With imu.enabled the prior's rotation is the gyro's: it must be far better than odometry's.
    if (Param("max_prior_rotation_error_deg", -1) > 0) {
      EXPECT_LT(pair.prior_rotation_error_deg, Param("max_prior_rotation_error_deg", -1));
    }
    // A real sequence may hold pairs that cannot be rectified (motion along the view): they
    // must say why, and no more of them than max_failed_pairs.
    if (!pair.ok) {
      ++failed;
      EXPECT_FALSE(pair.failure.empty());
      std::cout << "pair ending at " << pair.later_stamp_s << " refused: " << pair.failure << "\n";
      continue;
    }
    EXPECT_GE(pair.points, Param("min_points", 50000));
    // Dense truth (the simulator) covers most points; surveyed truth (real sequences) a few.
    ASSERT_GT(pair.depth.compared, Param("min_compared_fraction", 0.5) * pair.points);
    EXPECT_LT(pair.depth.median_abs_relative, Param("max_depth_error_relative", 0.05));
    EXPECT_GT(pair.depth.within_5_percent, Param("min_within_5_percent", 0.8));
    // The broadcast <camera>_rectified frame places the cloud on the published disparity.
    EXPECT_LT(pair.rectified_frame_disparity_error_px,
              Param("max_rectified_frame_disparity_error_px", 0.05))
        << "no <camera>_rectified tf, camera_info or disparity for this pair, or they disagree";
    ASSERT_GT(band.depth.compared, Param("min_band_points", 1000));
    EXPECT_LT(band.depth.median_abs_relative, Param("max_band_depth_error_relative", 0.05));
    EXPECT_GT(band.depth.within_5_percent, Param("min_band_within_5_percent", 0.8));
  }
  EXPECT_LE(failed, Param("max_failed_pairs", 0)) << "pairs without a cloud";
}

// The image-based error per distance band: the cloud rescaled to the true baseline length, so
// the odometry's scale error (which no two-view method can see) is reported apart.
TEST(EndToEnd, RangePerDistanceBandWithinBounds) {
  const NodeletRun& run = CollectedRun();
  const std::vector<double> max_median = BandParam("band_max_median_abs_relative");
  const std::vector<double> max_bias = BandParam("band_max_abs_bias_relative");
  const double min_points = Param("band_min_points_checked", 2000);
  int checked = 0;
  for (const wbs::PairEvaluation& pair : run.pairs) {
    if (!pair.ok) continue;  // counted by MotionPointsAndRangeWithinBounds
    SCOPED_TRACE("pair ending at " + std::to_string(pair.later_stamp_s));
    ASSERT_EQ(pair.depth_true_length.bands.size(), max_median.size());
    for (size_t b = 0; b < max_median.size(); ++b) {
      const auto& band = pair.depth_true_length.bands[b];
      if (band.count < min_points) continue;
      SCOPED_TRACE("band " + std::to_string(band.min_depth_m) + "-" + std::to_string(band.max_depth_m) + " m");
      if (max_median[b] >= 0) {
        EXPECT_LT(band.median_abs_relative, max_median[b]);
        ++checked;
      }
      if (max_bias[b] >= 0) {
        EXPECT_LT(std::abs(band.median_relative), max_bias[b]);
      }
    }
  }
  EXPECT_GE(checked, Param("band_min_checked", 0));
}

// Every published range_std is a promise from both sides (odometry length, all three sources of
// sigma). Per pair the truth must fall within 3 sigma of most points and few may lie beyond
// 5 sigma (gross mismatches). Per distance band, the RMS of error / sigma (over the points within
// 5 sigma), pooled over the pairs with band_sigma_min_points there, must lie within
// band_min_z_rms..band_max_z_rms: below, sigma is inflated; above, it is too small. The motion
// and baseline terms are one draw per pair, so pooling over pairs is what tests them; where a
// test has one pair, its figure is one draw (range_benchmark pools 20 pairs per scenario).
TEST(EndToEnd, RangeStdCoversTheTruth) {
  const NodeletRun& run = CollectedRun();
  ASSERT_FALSE(run.pairs.empty());
  const std::vector<double> min_z_rms = BandParam("band_min_z_rms");
  const std::vector<double> max_z_rms = BandParam("band_max_z_rms");
  const double min_points = Param("band_sigma_min_points", 2000);
  std::vector<double> squares(min_z_rms.size(), 0.0);
  std::vector<int> pairs_in_band(min_z_rms.size(), 0);
  int checked = 0;
  for (const wbs::PairEvaluation& pair : run.pairs) {
    if (!pair.ok) continue;
    ++checked;
    SCOPED_TRACE("pair ending at " + std::to_string(pair.later_stamp_s));
    ASSERT_GT(pair.depth.compared, 0);
    EXPECT_GE(pair.depth.within_3_sigma, Param("min_within_3_sigma", 0.9));
    EXPECT_LE(pair.depth.beyond_5_sigma, Param("max_beyond_5_sigma", 0.02));
    ASSERT_EQ(pair.depth.bands.size(), min_z_rms.size());
    for (size_t b = 0; b < min_z_rms.size(); ++b) {
      const auto& band = pair.depth.bands[b];
      if (band.count < min_points || !std::isfinite(band.z_rms)) continue;
      squares[b] += band.z_rms * band.z_rms;
      ++pairs_in_band[b];
    }
  }
  EXPECT_GT(checked, 0);
  int bands_checked = 0;
  for (size_t b = 0; b < min_z_rms.size(); ++b) {
    if (pairs_in_band[b] == 0 || (min_z_rms[b] < 0 && max_z_rms[b] < 0)) continue;
    const double pooled = std::sqrt(squares[b] / pairs_in_band[b]);
    std::cout << "band " << wbs::DepthBandEdges()[b] << "-" << wbs::DepthBandEdges()[b + 1] << " m: z rms "
              << pooled << " pooled over " << pairs_in_band[b] << " pairs\n";
    SCOPED_TRACE("band " + std::to_string(wbs::DepthBandEdges()[b]) + " m");
    if (min_z_rms[b] >= 0) {
      EXPECT_GT(pooled, min_z_rms[b]) << "sigma inflated";
    }
    if (max_z_rms[b] >= 0) {
      EXPECT_LT(pooled, max_z_rms[b]) << "sigma too small";
    }
    ++bands_checked;
  }
  EXPECT_GE(bands_checked, Param("band_min_z_rms_checked", 0));
}

// The simulator's odometry states a constant position covariance, which does not grow between
// frames: sigma_B is then triangulation.baseline_std_fraction (3 %) of the baseline, and the
// motion message says so. The cloud carries both standard deviations.
TEST(EndToEnd, BaselineStdComesFromTheFractionWhereTheOdometryCovarianceDoesNotGrow) {
  const NodeletRun& run = CollectedRun();
  ASSERT_FALSE(run.outputs.empty());
  for (const auto& [stamp, pair] : run.outputs) {
    if (!pair.motion.ok) continue;
    SCOPED_TRACE("pair at " + std::to_string(stamp));
    EXPECT_FALSE(pair.motion.baseline_std_from_odometry);
    EXPECT_NEAR(pair.motion.baseline_std_m, 0.03 * pair.motion.baseline_m, 1e-9);
    ASSERT_TRUE(pair.cloud);
    std::vector<std::string> fields;
    for (const auto& field : pair.cloud->fields) fields.push_back(field.name);
    EXPECT_NE(std::find(fields.begin(), fields.end(), "range_std"), fields.end());
    EXPECT_NE(std::find(fields.begin(), fields.end(), "range_std_matching"), fields.end());
  }
}

// The motion message splits the disparity stage (ml_sgm, the rover's matcher): every part ran,
// and the parts fit within the stage's own time. No bound on any time: these machines are noisy.
TEST(EndToEnd, MotionMessageSplitsTheDisparityStage) {
  const NodeletRun& run = CollectedRun();
  int checked = 0;
  for (const auto& [stamp, pair] : run.outputs) {
    if (!pair.motion.ok) continue;
    SCOPED_TRACE("pair at " + std::to_string(stamp));
    const auto& m = pair.motion;
    const double parts[] = {m.seconds_disparity_guide,         m.seconds_disparity_matching,
                            m.seconds_disparity_subpixel_steps, m.seconds_disparity_centre_test,
                            m.seconds_disparity_filters,        m.seconds_disparity_sigma};
    double sum = 0;
    for (double part : parts) {
      EXPECT_GT(part, 0.0);
      sum += part;
    }
    EXPECT_LE(sum, m.seconds_disparity);
    if (m.dense_correspondences > 0) {
      EXPECT_GT(m.seconds_motion_dense, 0.0);
    }
    EXPECT_LE(m.seconds_motion_dense, m.seconds_motion);
    ++checked;
  }
  EXPECT_GT(checked, 0);
}

TEST(EndToEnd, PublishedRectifiedPairsScoreThroughTheOfflineScorer) {
  const NodeletRun& run = CollectedRun();
  // Record the rectified pairs as a rover bag would hold them, then score that bag.
  const std::string bag_path = ros::NodeHandle("~").param<std::string>("scored_bag", "/tmp/wbs_rectified.bag");
  {
    rosbag::Bag bag(bag_path, rosbag::bagmode::Write);
    for (const auto& [stamp, pair] : run.outputs) {
      if (pair.left_rect.empty() || pair.right_rect.empty()) continue;
      std_msgs::Header header;
      header.stamp = ros::Time(stamp);
      header.frame_id = "rectified";
      bag.write("/wide_baseline_stereo/left/image_rect", header.stamp, wbs::MatToImage(pair.left_rect, header));
      bag.write("/wide_baseline_stereo/right/image_rect", header.stamp, wbs::MatToImage(pair.right_rect, header));
    }
  }
  wbs::BagScoringOptions options;
  options.topics.left = "/wide_baseline_stereo/left/image_rect";
  options.topics.right = "/wide_baseline_stereo/right/image_rect";
  options.topics.disparity = "";
  options.topics.occlusion_mask = "";
  wbs::BagScoringRun scored;
  ASSERT_TRUE(wbs::ScoreBag(bag_path, options, wbs::ScdqemOptions(), &scored));
  const auto ok = std::count_if(run.pairs.begin(), run.pairs.end(),
                                [](const wbs::PairEvaluation& pair) { return pair.ok; });
  ASSERT_EQ(static_cast<long>(scored.records.size()), static_cast<long>(ok));
  std::vector<wbs::PairScore> scores;
  for (const wbs::PairRecord& record : scored.records) scores.push_back(record.score);
  const wbs::DatasetScore dataset = wbs::AggregateScores(scores, wbs::ScdqemOptions());
  std::cout << "rectified pairs through the scorer: DCB " << dataset.dcb << ", SDC " << dataset.sdc
            << ", mean AVDISC " << dataset.mean_avdisc << " px\n";
  EXPECT_GT(dataset.dcb, Param("min_dcb", 0.9));
}

TEST(BaselinePolicy, NoPairBelowTheMinimumAndOneOnceReached) {
  if (!ros::NodeHandle("~").param("check_policy", true)) GTEST_SKIP() << "frames are wider apart than the minimum";
  const NodeletRun& run = CollectedRun();
  const double min_baseline = Param("min_baseline_m", 1.0);
  const double frame_spacing = Param("frame_spacing_m", 0.2);
  ASSERT_FALSE(run.pairs.empty());
  for (const wbs::PairEvaluation& pair : run.pairs) EXPECT_GE(pair.baseline_m, min_baseline);
  // The first pair forms at the first frame that reaches the minimum (odometry drifts a few %).
  EXPECT_LT(run.pairs.front().baseline_m, min_baseline + 0.6 * frame_spacing);
  const auto waited = run.diagnostics.find("buffer baseline_short");
  ASSERT_NE(waited, run.diagnostics.end()) << "no frame was held back for a short baseline";
  EXPECT_GE(std::stol(waited->second), 1);
}

// The accuracy policy (config/far_terrain.yaml) forms the narrowest pair whose predicted sigma_Z
// at target_distance_m meets target_range_std_m: the first pair lies at the baseline the
// nodelet's own options ask for, within a frame's spacing, and diagnostics say what it used.
TEST(BaselinePolicy, AccuracyPolicyFormsTheNarrowestPairThatMeetsIt) {
  if (!ros::NodeHandle("~").param("check_accuracy_policy", false)) GTEST_SKIP() << "the fixed policy runs here";
  const NodeletRun& run = CollectedRun();
  ASSERT_FALSE(run.pairs.empty());
  // The options the nodelet was given, from its parameters (defaults where unset).
  const std::string ns = ros::NodeHandle("~").param<std::string>("nodelet", "/wide_baseline_stereo");
  wbs::FrameBufferOptions buffer;
  for (const wbs::OptionField& field : buffer.Fields()) {
    std::string text;
    XmlRpc::XmlRpcValue value;
    if (!ros::param::get(ns + "/buffer/" + field.name, value)) continue;
    if (value.getType() == XmlRpc::XmlRpcValue::TypeDouble) text = std::to_string(static_cast<double>(value));
    else if (value.getType() == XmlRpc::XmlRpcValue::TypeInt) text = std::to_string(static_cast<int>(value));
    else if (value.getType() == XmlRpc::XmlRpcValue::TypeString) text = static_cast<std::string>(value);
    else continue;
    ASSERT_EQ(wbs::SetOptionField(buffer.Fields(), field.name, text), "") << field.name;
  }
  ASSERT_EQ(buffer.policy, "accuracy");
  double fraction = wbs::TriangulationOptions().baseline_std_fraction;
  ros::param::get(ns + "/triangulation/baseline_std_fraction", fraction);
  // The first pair is formed before any pair has measured its yaw sigma: the configured one.
  const double required = wbs::RequiredBaselineM(buffer, run.truth.camera().fx, fraction);
  const double spacing = Param("frame_spacing_m", 2.5);
  const wbs::PairEvaluation& first = run.pairs.front();
  std::cout << "accuracy policy: required " << required << " m, first pair " << first.baseline_m << " m (odometry), "
            << first.true_baseline_m << " m (true)\n";
  EXPECT_GE(first.baseline_m, required);
  EXPECT_LT(first.baseline_m, required + 1.1 * spacing);
  for (const wbs::PairEvaluation& pair : run.pairs) EXPECT_LE(pair.baseline_m, buffer.max_baseline_m);
  EXPECT_NE(run.diagnostics.find("policy baseline required m"), run.diagnostics.end());
  EXPECT_NE(run.diagnostics.find("policy yaw std deg"), run.diagnostics.end());
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_nodelet_e2e");
  return RUN_ALL_TESTS();
}

// rover.launch terrain_map:=true: the map nodelet in the same manager has fused the pairs, its
// latched terrain_map cloud holds cells with a finite sigma, and ~save writes the GeoTIFF.
TEST(TerrainMapNodelet, FusesEveryPairAndSaves) {
  if (!ros::NodeHandle("~").param("check_terrain_map", false)) GTEST_SKIP() << "no terrain map in this launch";
  const NodeletRun& run = CollectedRun();
  ASSERT_FALSE(run.pairs.empty());
  ros::NodeHandle node;
  sensor_msgs::PointCloud2ConstPtr map;
  ros::Subscriber subscriber = node.subscribe<sensor_msgs::PointCloud2>(
      "/wide_baseline_stereo_terrain_map/terrain_map", 1,
      [&map](const sensor_msgs::PointCloud2ConstPtr& message) { map = message; });
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(20);
  while (!map && ros::WallTime::now() < deadline) {
    ros::spinOnce();
    ros::WallDuration(0.1).sleep();
  }
  ASSERT_TRUE(map) << "no latched terrain_map";
  std::vector<std::string> fields;
  for (const auto& field : map->fields) fields.push_back(field.name);
  EXPECT_EQ(fields, (std::vector<std::string>{"x", "y", "z", "z_std", "count"}));
  EXPECT_EQ(map->header.frame_id, "odom");
  const size_t cells = static_cast<size_t>(map->width) * map->height;
  size_t finite = 0;
  sensor_msgs::PointCloud2ConstIterator<float> z_std(*map, "z_std");
  for (; z_std != z_std.end(); ++z_std) finite += std::isfinite(*z_std) && *z_std > 0;
  std::cout << "terrain map: " << cells << " cells\n";
  EXPECT_GT(cells, 195u);  // measured 292 (two mars_yard pairs, 1 m cells)
  EXPECT_EQ(finite, cells);
  // Against the exact terrain, rebuilt from the scenario and seed the bag was simulated with: the
  // map is in odom, which is the world at the first pose, so the odometry's drift is in it.
  wbs::ScenarioOptions scenario;
  ASSERT_EQ(scenario.LoadYaml(ros::NodeHandle("~").param<std::string>("terrain_scenario", "")), "");
  scenario.terrain.seed = ros::NodeHandle("~").param("terrain_seed", 1);
  const wbs::TerrainWorld world(scenario.terrain, wbs::PathPolyline(scenario.path, 0.5));
  int compared = 0, within_1 = 0, within_3 = 0;
  sensor_msgs::PointCloud2ConstIterator<float> x(*map, "x"), y(*map, "y"), z(*map, "z"), sigma(*map, "z_std"),
      count(*map, "count");
  for (; x != x.end(); ++x, ++y, ++z, ++sigma, ++count) {
    const double truth = world.MeshHeight(*x, *y);
    if (*count < 10 || !std::isfinite(truth)) continue;
    const double normalised = std::abs(*z - truth) / *sigma;
    ++compared;
    within_1 += normalised <= 1;
    within_3 += normalised <= 3;
  }
  ASSERT_GT(compared, 100);
  const double f1 = static_cast<double>(within_1) / compared, f3 = static_cast<double>(within_3) / compared;
  std::cout << "terrain map against the exact terrain, with the odometry's drift: " << compared
            << " cells, within 1 sigma " << f1 << ", within 3 sigma " << f3 << "\n";
  EXPECT_GT(f3, Param("terrain_map_min_within_3_sigma", 0.9));
  EXPECT_GT(f1, Param("terrain_map_min_within_1_sigma", 0.5));
  EXPECT_LT(f1, Param("terrain_map_max_within_1_sigma", 0.9));
  std_srvs::Trigger save;
  ASSERT_TRUE(ros::service::call("/wide_baseline_stereo_terrain_map/save", save));
  EXPECT_TRUE(save.response.success) << save.response.message;
}
