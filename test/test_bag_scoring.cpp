// The ROS adapter on bags, without a roscore: message conversion, bad input named and skipped,
// corrupt bags, and the regression figures on the real datasets in ../shared/data.
#include "bag_scoring.h"
#include "dataset_bag_writer.h"
#include "image_conversions.h"
#include "wide_baseline_stereo/evaluation/surveyed_depth.h"
#include "wide_baseline_stereo/mapping/dem_files.h"
#include "wide_baseline_stereo/options_io.h"
#include "wide_baseline_stereo/process_memory.h"

#include "test_images.h"

#include <gtest/gtest.h>
#include "wide_baseline_stereo/simulation/image_sequence.h"
#include "wide_baseline_stereo/simulation/terrain_simulator.h"
#include "wide_baseline_stereo/stereo/motion/motion_refinement.h"
#include "wide_baseline_stereo/stereo/pipeline/pair_pipeline.h"

#include <camera_calibration_parsers/parse.h>
#include <geometry_msgs/PoseStamped.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/image_encodings.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <wide_baseline_stereo/WideBaselineMotion.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_msgs/TFMessage.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <random>
#include <regex>
#include <sstream>

namespace wbs = wide_baseline_stereo;
namespace fs = std::filesystem;

namespace {

constexpr uint64_t kSeed = 42;

// A real-data test whose folder is absent skips, or fails naming it with WBS_REQUIRE_DATA=1 (CI).
bool DataRequired() {
  const char* value = std::getenv("WBS_REQUIRE_DATA");
  return value != nullptr && std::string(value) == "1";
}
#define WBS_SKIP_OR_FAIL_WITHOUT(folder)                                                              \
  do {                                                                                               \
    if (!fs::is_directory(folder)) {                                                                 \
      if (DataRequired()) FAIL() << (folder) << " is absent and WBS_REQUIRE_DATA=1 requires it";     \
      GTEST_SKIP() << (folder) << " is absent (set WBS_DATA_DIR to the folder holding the datasets)"; \
    }                                                                                                \
  } while (false)

std::string OutPath(const std::string& name) {
  fs::create_directories(fs::path(WBS_TEST_OUT) / "bags");
  return (fs::path(WBS_TEST_OUT) / "bags" / name).string();
}

sensor_msgs::Image Image(const cv::Mat& mat, double stamp) {
  std_msgs::Header header;
  header.stamp = ros::Time(stamp);
  return wbs::MatToImage(mat, header);
}

bool AnyIssueContains(const wbs::BagScoringRun& run, const std::string& text) {
  for (const std::string& issue : run.issues) {
    if (issue.find(text) != std::string::npos) return true;
  }
  return false;
}

std::string Issues(const wbs::BagScoringRun& run) {
  std::string all;
  for (const std::string& issue : run.issues) all += issue + "\n";
  return all;
}

// A distortion-free ROS camera_info YAML of K for a width x height camera.
bool WritePinholeCameraYaml(const std::string& path, const std::string& name,
                            const Eigen::Matrix3d& K, int width, int height) {
  sensor_msgs::CameraInfo info;
  info.width = width;
  info.height = height;
  info.distortion_model = "plumb_bob";
  info.D = {0, 0, 0, 0, 0};
  info.K = {K(0, 0), 0, K(0, 2), 0, K(1, 1), K(1, 2), 0, 0, 1};
  info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  info.P = {K(0, 0), 0, K(0, 2), 0, 0, K(1, 1), K(1, 2), 0, 0, 0, 1, 0};
  return camera_calibration_parsers::writeCalibration(path, name, info);
}

// wide_baseline_pair on DIR/LEFT and DIR/RIGHT with DIR/K.yaml and DIR/prior.yaml into DIR/out,
// as a user runs it: the motion.json it wrote, or "" if it failed.
std::string RunPairTool(const std::string& dir, const std::string& left, const std::string& right) {
  const std::string command = std::string(WBS_PAIR_TOOL) + " --left " + dir + "/" + left + " --right " + dir + "/" +
                              right + " --camera " + dir + "/K.yaml --prior " + dir + "/prior.yaml --out " + dir +
                              "/out --config " + WBS_CONFIG_DIR + "/wide_baseline_stereo.yaml > /dev/null";
  if (std::system(command.c_str()) != 0) return "";
  std::ifstream file(dir + "/out/motion.json");
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

// PRIOR.yaml as wide_baseline_pair reads it; baseline_std_m only where finite.
void WritePriorYaml(const std::string& path, const Eigen::Isometry3d& prior,
                    double baseline_std_m = NAN) {
  const Eigen::Quaterniond q(prior.rotation());
  std::ofstream out(path);
  out << std::setprecision(12) << "rotation: [" << q.x() << ", " << q.y() << ", " << q.z() << ", "
      << q.w() << "]\ntranslation: [" << prior.translation().x() << ", " << prior.translation().y()
      << ", " << prior.translation().z() << "]\n";
  if (std::isfinite(baseline_std_m)) out << "baseline_std_m: " << baseline_std_m << "\n";
}

}  // namespace

TEST(BagScoring, ConfigYamlMirrorsBagDefaults) {
  std::map<std::string, std::string> yaml;
  ASSERT_EQ(wbs::ReadYamlSection(std::string(WBS_CONFIG_DIR) + "/scorer.yaml", "bag", &yaml), "");
  wbs::BagScoringOptions from_yaml;
  for (const auto& [key, value] : yaml) EXPECT_EQ(wbs::SetBagOption(key, value, &from_yaml), "");
  EXPECT_EQ(wbs::BagOptionValues(from_yaml), wbs::BagOptionValues(wbs::BagScoringOptions()));
  EXPECT_EQ(yaml.size(), wbs::BagOptionValues(wbs::BagScoringOptions()).size());
}

TEST(BagScoring, BadMessagesAreNamedAndTheGoodPairIsScored) {
  ros::Time::init();
  const std::string path = OutPath("bad_messages.bag");
  const wbs::BagTopics topics;
  const cv::Mat left = wbs::testing_images::TexturedImage(320, 240, kSeed);
  const cv::Mat right = wbs::testing_images::Warp(
      left, wbs::testing_images::Translation(-8, -1.0));
  {
    rosbag::Bag bag(path, rosbag::bagmode::Write);
    // t=1: a good pair with ground truth.
    bag.write(topics.left, ros::Time(1.0), Image(left, 1.0));
    bag.write(topics.right, ros::Time(1.0), Image(right, 1.0));
    cv::Mat gt(240, 320, CV_32F, cv::Scalar(8.0f));
    bag.write(topics.disparity, ros::Time(1.0), Image(gt, 1.0));
    // t=2: wrong encoding on the right.
    bag.write(topics.left, ros::Time(2.0), Image(left, 2.0));
    sensor_msgs::Image odd = Image(left, 2.0);
    odd.encoding = "yuv422";
    bag.write(topics.right, ros::Time(2.0), odd);
    // t=3: size mismatch.
    bag.write(topics.left, ros::Time(3.0), Image(left, 3.0));
    bag.write(topics.right, ros::Time(3.0), Image(left(cv::Rect(0, 0, 300, 240)).clone(), 3.0));
    // t=4: truncated payload.
    bag.write(topics.left, ros::Time(4.0), Image(left, 4.0));
    sensor_msgs::Image truncated = Image(left, 4.0);
    truncated.data.resize(truncated.data.size() / 2);
    bag.write(topics.right, ros::Time(4.0), truncated);
    // t=5: no right image at all; and time that jumps back to t=0.5 for a textureless pair.
    bag.write(topics.left, ros::Time(5.0), Image(left, 5.0));
    const cv::Mat flat(240, 320, CV_8UC1, cv::Scalar(77));
    bag.write(topics.left, ros::Time(5.5), Image(flat, 0.5));
    bag.write(topics.right, ros::Time(5.5), Image(flat, 0.5));
  }
  wbs::BagScoringRun run;
  EXPECT_TRUE(wbs::ScoreBag(path, wbs::BagScoringOptions(), wbs::ScdqemOptions(), &run));
  EXPECT_TRUE(AnyIssueContains(run, "/stereo/right/image_rect #1 at 2.000000: unsupported encoding"))
      << Issues(run);
  EXPECT_TRUE(AnyIssueContains(run, "pair not scored: left is 320x240 but right is 300x240"))
      << Issues(run);
  EXPECT_TRUE(AnyIssueContains(run, "#3 at 4.000000: payload is")) << Issues(run);
  EXPECT_TRUE(AnyIssueContains(run, "at 5.000000: no right image within tolerance")) << Issues(run);
  // Every pair read is reported, in bag order: t=1 (good), t=2, t=3 and t=4 (records with the
  // reason), t=0.5 (textureless: no matches).
  ASSERT_EQ(run.records.size(), 5u) << Issues(run);
  const wbs::PairScore& good = run.records[0].score;
  EXPECT_EQ(good.error, "");
  EXPECT_NEAR(good.calibration.avdisc, 1.0, 0.1);
  EXPECT_TRUE(good.has_ground_truth);
  EXPECT_NE(run.records[1].score.error.find("right image: unsupported encoding"), std::string::npos);
  EXPECT_NE(run.records[2].score.error.find("300x240"), std::string::npos);
  EXPECT_NE(run.records[3].score.error.find("payload"), std::string::npos);
  EXPECT_EQ(run.records[4].score.error, "");
  EXPECT_EQ(run.records[4].score.calibration.matches_kept, 0);
  EXPECT_DOUBLE_EQ(run.records[4].stamp_s, 0.5);
}

// The throughput mode: pairs scored two and three at once give every record that one at a time
// gives, in the pairs' order, and the same issues.
TEST(BagScoring, PairsScoredAtOnceGiveTheRecordsOfOneAtATime) {
  ros::Time::init();
  const std::string path = OutPath("pairs_at_once.bag");
  const wbs::BagTopics topics;
  const cv::Mat left = wbs::testing_images::TexturedImage(320, 240, kSeed + 3);
  {
    rosbag::Bag bag(path, rosbag::bagmode::Write);
    for (int i = 0; i < 10; ++i) {
      const double stamp = 1.0 + i;
      // Each pair its own misalignment, so that every record differs.
      const cv::Mat right =
          wbs::testing_images::Warp(left, wbs::testing_images::Translation(-4 - i, 0.3 * i));
      bag.write(topics.left, ros::Time(stamp), Image(left, stamp));
      sensor_msgs::Image right_message = Image(right, stamp);
      if (i == 4) right_message.encoding = "yuv422";
      if (i == 7) right_message = Image(right(cv::Rect(0, 0, 300, 240)).clone(), stamp);
      bag.write(topics.right, ros::Time(stamp), right_message);
    }
  }
  auto score = [&](int at_once) {
    wbs::BagScoringOptions options;
    options.pairs_at_once = at_once;
    wbs::BagScoringRun run;
    int calls = 0;
    EXPECT_TRUE(wbs::ScoreBag(path, options, wbs::ScdqemOptions(), &run,
                              [&calls](const wbs::PairRecord&, int, int) { ++calls; }));
    EXPECT_EQ(calls, 10) << at_once << " at once";
    std::sort(run.issues.begin(), run.issues.end());
    return run;
  };
  const wbs::BagScoringRun one = score(1);
  ASSERT_EQ(one.records.size(), 10u);
  EXPECT_NE(one.records[4].score.error, "");
  EXPECT_NE(one.records[7].score.error, "");
  EXPECT_EQ(one.records[0].score.error, "");
  EXPECT_NE(one.records[0].score.calibration.avdisc, one.records[9].score.calibration.avdisc);
  for (int at_once : {2, 3}) {
    const wbs::BagScoringRun many = score(at_once);
    ASSERT_EQ(many.records.size(), one.records.size());
    for (size_t i = 0; i < one.records.size(); ++i) {
      const wbs::PairRecord &a = one.records[i], &b = many.records[i];
      EXPECT_EQ(a.label, b.label) << at_once << " at once, pair " << i;
      EXPECT_EQ(a.stamp_s, b.stamp_s);
      EXPECT_EQ(a.score.error, b.score.error);
      EXPECT_EQ(a.score.calibration.matches_kept, b.score.calibration.matches_kept);
      const double x = a.score.calibration.avdisc, y = b.score.calibration.avdisc;
      EXPECT_TRUE(x == y || (std::isnan(x) && std::isnan(y))) << x << " against " << y;
    }
    EXPECT_EQ(many.issues, one.issues) << at_once << " at once";
  }
  wbs::BagScoringOptions bad;
  bad.pairs_at_once = 0;
  EXPECT_EQ(bad.Check(), "pairs_at_once must be 1 to 64");
  std::filesystem::remove(path);
}

TEST(BagScoring, AThousandPairsAreAllReportedWithBoundedMemory) {
  ros::Time::init();
  const std::string path = OutPath("thousand_pairs.bag");
  const wbs::BagTopics topics;
  const cv::Mat left = wbs::testing_images::TexturedImage(200, 150, kSeed);
  const cv::Mat right = wbs::testing_images::Warp(left, wbs::testing_images::Translation(-6, 0.0));
  constexpr int kPairs = 1000;
  {
    rosbag::Bag bag(path, rosbag::bagmode::Write);
    for (int i = 0; i < kPairs; ++i) {
      const double stamp = 1.0 + 0.1 * i;
      bag.write(topics.left, ros::Time(stamp), Image(left, stamp));
      bag.write(topics.right, ros::Time(stamp), Image(right, stamp));
    }
  }
  // Decoded, the bag's images are 1000 x 2 x 30 kB = 60 MB; streaming holds about one pair.
  const double before = wbs::ResidentMiB();
  double peak = before;
  wbs::BagScoringRun run;
  ASSERT_TRUE(wbs::ScoreBag(path, wbs::BagScoringOptions(), wbs::ScdqemOptions(), &run,
                            [&peak](const wbs::PairRecord&, int, int) { peak = std::max(peak, wbs::ResidentMiB()); }));
  std::cout << "1000 pairs: resident " << before << " MiB before, peak " << peak << " MiB while scoring\n";
  ASSERT_EQ(run.records.size(), static_cast<size_t>(kPairs));
  for (const wbs::PairRecord& record : run.records) ASSERT_EQ(record.score.error, "") << record.label;
  EXPECT_LT(peak - before, 30.0);
  std::filesystem::remove(path);
}

TEST(BagScoring, CorruptAndMissingBagsAreReportedNotFatal) {
  const std::string garbage = OutPath("garbage.bag");
  std::ofstream(garbage) << "#ROSBAG V2.0\nthis is not a bag";
  wbs::BagScoringRun run;
  EXPECT_FALSE(wbs::ScoreBag(garbage, wbs::BagScoringOptions(), wbs::ScdqemOptions(), &run));
  EXPECT_TRUE(AnyIssueContains(run, "garbage.bag")) << Issues(run);
  EXPECT_FALSE(wbs::ScoreBag("/nonexistent.bag", wbs::BagScoringOptions(), wbs::ScdqemOptions(),
                             &run));
  EXPECT_TRUE(AnyIssueContains(run, "/nonexistent.bag: cannot open bag"));

  // A good bag cut in half: whatever can be read is read, and nothing crashes.
  const wbs::DatasetLoad load = wbs::LoadDataset(
      wbs::DatasetFormat::kMiddlebury2003, std::string(WBS_FIXTURES) + "/middlebury2003");
  const std::string whole = OutPath("whole.bag");
  wbs::WriteDatasetBag(load.samples, whole, wbs::DatasetBagOptions());
  const std::string cut = OutPath("cut.bag");
  fs::copy_file(whole, cut, fs::copy_options::overwrite_existing);
  fs::resize_file(cut, fs::file_size(whole) * 2 / 3);
  wbs::BagScoringRun cut_run;
  wbs::ScoreBag(cut, wbs::BagScoringOptions(), wbs::ScdqemOptions(), &cut_run);
  EXPECT_FALSE(cut_run.issues.empty());
  EXPECT_TRUE(AnyIssueContains(cut_run, "cut.bag")) << Issues(cut_run);
}

TEST(BagScoring, DatasetBagRoundTripKeepsGroundTruthAndMask) {
  const wbs::DatasetLoad load = wbs::LoadDataset(
      wbs::DatasetFormat::kMiddlebury2003, std::string(WBS_FIXTURES) + "/middlebury2003");
  ASSERT_EQ(load.samples.size(), 2u);
  const std::string path = OutPath("fixture.bag");
  wbs::WriteDatasetBag(load.samples, path, wbs::DatasetBagOptions());
  wbs::BagScoringRun run;
  ASSERT_TRUE(wbs::ScoreBag(path, wbs::BagScoringOptions(), wbs::ScdqemOptions(), &run));
  EXPECT_TRUE(run.issues.empty()) << Issues(run);
  ASSERT_EQ(run.records.size(), 2u);
  // Scoring the bag gives what scoring the files directly gives.
  for (size_t i = 0; i < 2; ++i) {
    const wbs::StereoSample& sample = load.samples[i];
    cv::Mat left, right;
    cv::cvtColor(sample.left, left, cv::COLOR_BGR2GRAY);
    cv::cvtColor(sample.right, right, cv::COLOR_BGR2GRAY);
    const wbs::PairScore direct = wbs::ScorePair(left, right, sample.disparity,
                                                 sample.occlusion_mask, wbs::ScdqemOptions());
    const wbs::PairScore& via_bag = run.records[i].score;
    EXPECT_EQ(via_bag.calibration.matches_kept, direct.calibration.matches_kept) << sample.name;
    EXPECT_DOUBLE_EQ(via_bag.calibration.avdisc, direct.calibration.avdisc) << sample.name;
    EXPECT_EQ(via_bag.ground_truth.occluded_pixels, direct.ground_truth.occluded_pixels);
    EXPECT_DOUBLE_EQ(via_bag.ground_truth.poa, direct.ground_truth.poa);
    EXPECT_DOUBLE_EQ(via_bag.ground_truth.cpl, direct.ground_truth.cpl);
  }
}

// ---- Regression on real data (skips where ../shared/data is absent) ----

struct RegressionCase {
  const char* folder;
  wbs::DatasetFormat format;
  int pairs;
  double mean_avdisc, dcb, sdc, poa, cpl;  // expected
  double tolerance;                        // on DCB, SDC, POA, CPL
};

class RealDataRegression : public ::testing::TestWithParam<RegressionCase> {};

TEST_P(RealDataRegression, ScoresThroughABag) {
  const RegressionCase& expected = GetParam();
  const fs::path folder = fs::path(WBS_SHARED_DATA) / expected.folder;
  WBS_SKIP_OR_FAIL_WITHOUT(folder);
  const wbs::DatasetLoad load = wbs::LoadDataset(expected.format, folder.string());
  ASSERT_TRUE(load.errors.empty()) << load.errors.front();
  const std::string path = OutPath(std::string(expected.folder) + ".bag");
  wbs::WriteDatasetBag(load.samples, path, wbs::DatasetBagOptions());
  wbs::BagScoringRun run;
  ASSERT_TRUE(wbs::ScoreBag(path, wbs::BagScoringOptions(), wbs::ScdqemOptions(), &run));
  EXPECT_TRUE(run.issues.empty()) << Issues(run);
  std::vector<wbs::PairScore> scores;
  for (const auto& record : run.records) scores.push_back(record.score);
  const wbs::DatasetScore dataset = wbs::AggregateScores(scores, wbs::ScdqemOptions());
  std::cout << wbs::FormatTable(run.records, dataset);
  EXPECT_EQ(dataset.pairs, expected.pairs);
  EXPECT_NEAR(dataset.mean_avdisc, expected.mean_avdisc, 0.05);
  EXPECT_NEAR(dataset.dcb, expected.dcb, expected.tolerance);
  EXPECT_NEAR(dataset.sdc, expected.sdc, expected.tolerance);
  EXPECT_NEAR(dataset.poa, expected.poa, expected.tolerance);
  EXPECT_NEAR(dataset.cpl, expected.cpl, expected.tolerance);
}

INSTANTIATE_TEST_SUITE_P(
    SharedData, RealDataRegression,
    ::testing::Values(
        // Measured with SURF (Hessian 400), H = 5 px, ordering rule with tolerance 0, on
        // 2026-12-13; docs/scdqem.md compares them with the paper's Table 5.
        RegressionCase{"middlebury2014-MiddEval3-trainingQ", wbs::DatasetFormat::kMiddlebury2014,
                       15, 0.000, 1.000, 0.880, 0.861, 0.964, 0.02},
        RegressionCase{"kitti2012-stereo-m3n", wbs::DatasetFormat::kKitti, 6, 0.273, 0.786,
                       0.868, 0.000, 0.235, 0.02}),
    [](const ::testing::TestParamInfo<RegressionCase>& info) {
      return info.param.format == wbs::DatasetFormat::kKitti ? "kitti2012" : "middlebury2014";
    });

TEST(RealDataKnownAnswer, MotorcycleAvdiscMatchesItsYDisparityGroundTruth) {
  // Middlebury ships Motorcycle's residual vertical disparity: disp0GTy = y_right - y_left per
  // pixel (mean -0.23 px). AVDISC measures y_left - y_right from keypoints: it must be +0.23.
  const fs::path folder = fs::path(WBS_SHARED_DATA) /
                          "middlebury2014-MiddEval3-trainingQ-Motorcycle-extraGT";
  WBS_SKIP_OR_FAIL_WITHOUT(folder);
  const cv::Mat y_truth = wbs::ReadPfm((folder / "trainingQ/Motorcycle/disp0GTy.pfm").string());
  const cv::Mat finite = (y_truth == y_truth) & (y_truth < 1e30f);
  const double mean_y_truth = cv::mean(y_truth, finite)[0];
  EXPECT_NEAR(mean_y_truth, -0.229, 0.005);
  const wbs::DatasetLoad load = wbs::LoadDataset(wbs::DatasetFormat::kMiddlebury2014, folder.string());
  ASSERT_EQ(load.samples.size(), 1u);
  const std::string path = OutPath("motorcycle.bag");
  wbs::WriteDatasetBag(load.samples, path, wbs::DatasetBagOptions());
  for (const char* detector : {"surf", "sift"}) {
    wbs::ScdqemOptions options;
    ASSERT_TRUE(wbs::ParseDetectorKind(detector, &options.features.detector));
    wbs::BagScoringRun run;
    ASSERT_TRUE(wbs::ScoreBag(path, wbs::BagScoringOptions(), options, &run));
    ASSERT_EQ(run.records.size(), 1u);
    const double avdisc = run.records[0].score.calibration.avdisc;
    std::cout << detector << " AVDISC " << avdisc << " px, y-GT mean " << mean_y_truth << " px\n";
    EXPECT_NEAR(avdisc, -mean_y_truth, 0.06) << detector;
  }
}

TEST(TerrainSimulatorBag, WritesEveryTopicWithMatchingStamps) {
  const std::string bag_path = OutPath("sim_small.bag");
  const std::string png_dir = OutPath("sim_small_png");
  const std::string command = std::string(WBS_SIMULATOR) + " --scenario " + WBS_CONFIG_DIR +
                              "/scenarios/mars_yard.yaml --seed 3 --out " + bag_path +
                              " --png-dir " + png_dir +
                              " --frames 3 --camera.width 160 --camera.height 120 > /dev/null";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  rosbag::Bag bag(bag_path, rosbag::bagmode::Read);
  std::map<std::string, int> counts;
  std::map<std::string, std::vector<double>> stamps;
  for (const rosbag::MessageInstance& message : rosbag::View(bag)) {
    ++counts[message.getTopic()];
    if (auto image = message.instantiate<sensor_msgs::Image>()) {
      stamps[message.getTopic()].push_back(image->header.stamp.toSec());
      if (message.getTopic() == "/ground_truth/depth") {
        EXPECT_EQ(image->encoding, "32FC1");
        EXPECT_EQ(image->header.frame_id, "mast_camera_optical_frame");
      } else {
        EXPECT_EQ(image->encoding, "mono8");
        EXPECT_EQ(image->width, 160u);
      }
    }
    if (auto pose = message.instantiate<geometry_msgs::PoseStamped>()) {
      stamps[message.getTopic()].push_back(pose->header.stamp.toSec());
      EXPECT_EQ(pose->header.frame_id, "world");
    }
    if (auto odom = message.instantiate<nav_msgs::Odometry>()) {
      EXPECT_EQ(odom->header.frame_id, "odom");
      EXPECT_EQ(odom->child_frame_id, "base_link");
      EXPECT_TRUE(std::isfinite(odom->pose.pose.position.x));
    }
    if (auto info = message.instantiate<sensor_msgs::CameraInfo>()) {
      EXPECT_EQ(info->width, 160u);
      EXPECT_GT(info->K[0], 100.0);
    }
  }
  EXPECT_EQ(counts["/mast_camera/image_raw"], 3);
  EXPECT_EQ(counts["/mast_camera/camera_info"], 3);
  EXPECT_EQ(counts["/ground_truth/camera_pose"], 3);
  EXPECT_EQ(counts["/ground_truth/depth"], 3);
  EXPECT_EQ(counts["/tf_static"], 1);
  EXPECT_GE(counts["/odom"], 3);
  EXPECT_EQ(counts["/tf"], counts["/odom"]);
  EXPECT_EQ(stamps["/mast_camera/image_raw"], stamps["/ground_truth/depth"]);
  EXPECT_EQ(stamps["/mast_camera/image_raw"], stamps["/ground_truth/camera_pose"]);
  for (const char* file : {"/frame_002.png", "/depth_002.pfm", "/depth_002.png", "/poses.txt",
                           "/camera.txt"}) {
    EXPECT_TRUE(fs::exists(png_dir + file)) << file;
  }
  const cv::Mat depth = wbs::ReadPfm(png_dir + "/depth_000.pfm");
  EXPECT_EQ(depth.size(), cv::Size(160, 120));
  // A bad option is refused with exit status 2.
  EXPECT_NE(std::system((std::string(WBS_SIMULATOR) + " --scenario mars_yard --out /tmp/x.bag "
                         "--camera.supersampling 9 2> /dev/null").c_str()), 0);
}

// sequence_to_bag on a small Strecha-format folder: the simulator's topics, the intrinsics
// scaled to --width, odometry at 50 Hz that (without drift) places the camera on its truth.
TEST(SequenceToBag, ImportsAStrechaFolderOnTheSimulatorsTopics) {
  const std::string dir = OutPath("sequence_strecha");
  fs::remove_all(dir);
  fs::create_directories(dir + "/images");
  fs::create_directories(dir + "/cameras");
  std::vector<Eigen::Isometry3d> truth;
  for (int i = 0; i < 3; ++i) {
    cv::Mat image(100, 200, CV_8UC3);
    cv::randu(image, 0, 255);
    const std::string name = "img" + std::to_string(i) + ".png";
    cv::imwrite(dir + "/images/" + name, image);
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = Eigen::AngleAxisd(0.05 * i, Eigen::Vector3d::UnitY()).toRotationMatrix();
    pose.translation() = Eigen::Vector3d(0.8 * i, 0.1 * i, 0.0);
    truth.push_back(pose);
    // Intrinsics for 400x200 images: the tool scales them to the 200x100 files, then to --width.
    std::ofstream(dir + "/cameras/" + name + ".camera")
        << std::setprecision(17) << "400 0 199.5\n0 400 99.5\n0 0 1\n0 0 0\n"
        << pose.rotation() << "\n"
        << pose.translation().transpose() << "\n400 200\n";
  }
  const std::string tool = std::string(WBS_SEQUENCE_TOOL);
  const std::string command =
      tool + " --format strecha " + dir + "/images " + dir + "/cameras " + dir +
      "/out.bag --width 100 --rate-hz 2 --odometry-drift 0,0,0,0 > /dev/null";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  rosbag::Bag bag(dir + "/out.bag", rosbag::bagmode::Read);
  std::map<std::string, int> counts;
  std::vector<nav_msgs::Odometry> odometry;
  std::vector<geometry_msgs::PoseStamped> poses;
  Eigen::Isometry3d base_from_camera = Eigen::Isometry3d::Identity();
  for (const rosbag::MessageInstance& message : rosbag::View(bag)) {
    ++counts[message.getTopic()];
    if (auto image = message.instantiate<sensor_msgs::Image>()) {
      EXPECT_EQ(image->encoding, "mono8");
      EXPECT_EQ(image->width, 100u);
      EXPECT_EQ(image->height, 50u);
      EXPECT_EQ(image->header.frame_id, "mast_camera_optical_frame");
    }
    if (auto info = message.instantiate<sensor_msgs::CameraInfo>()) {
      EXPECT_DOUBLE_EQ(info->K[0], 100.0);  // 400 px at 400 wide, 100 px at 100 wide
      EXPECT_DOUBLE_EQ(info->K[2], 49.5);
      EXPECT_DOUBLE_EQ(info->K[5], 24.5);
    }
    if (auto odom = message.instantiate<nav_msgs::Odometry>()) odometry.push_back(*odom);
    if (auto pose = message.instantiate<geometry_msgs::PoseStamped>()) poses.push_back(*pose);
    if (auto tf = message.instantiate<tf2_msgs::TFMessage>();
        tf && message.getTopic() == "/tf_static") {
      base_from_camera = tf2::transformToEigen(tf->transforms.at(0));
      EXPECT_EQ(tf->transforms[0].child_frame_id, "mast_camera_optical_frame");
    }
  }
  EXPECT_EQ(counts["/mast_camera/image_raw"], 3);
  EXPECT_EQ(counts["/mast_camera/camera_info"], 3);
  EXPECT_EQ(counts["/tf_static"], 1);
  EXPECT_EQ(counts["/odom"], 51);  // 1000 to 1001 s at 50 Hz
  EXPECT_EQ(counts["/tf"], counts["/odom"]);
  ASSERT_EQ(poses.size(), 3u);
  for (size_t i = 0; i < poses.size(); ++i) {
    EXPECT_DOUBLE_EQ(poses[i].header.stamp.toSec(), 1000.0 + 0.5 * i);
    Eigen::Isometry3d world_from_camera;
    tf2::fromMsg(poses[i].pose, world_from_camera);
    EXPECT_TRUE(world_from_camera.isApprox(truth[i], 1e-9));
    // The odometry at the frame's stamp, through the mount, is the camera (odom = world at the
    // start).
    const auto at =
        std::find_if(odometry.begin(), odometry.end(), [&](const nav_msgs::Odometry& odom) {
          return std::abs(odom.header.stamp.toSec() - poses[i].header.stamp.toSec()) < 1e-6;
        });
    ASSERT_NE(at, odometry.end());
    Eigen::Isometry3d odom_from_base;
    tf2::fromMsg(at->pose.pose, odom_from_base);
    EXPECT_TRUE((odom_from_base * base_from_camera).isApprox(truth[i], 1e-6));
  }
  // The same images as a TUM trajectory with --camera, and the odometry from a file: odom then
  // carries the file's poses, resampled at --odometry-rate-hz.
  {
    std::ofstream trajectory(dir + "/trajectory.txt");
    std::ofstream odometry_file(dir + "/odometry.txt");
    trajectory << std::setprecision(17);
    odometry_file << std::setprecision(17);
    for (int i = 0; i < 3; ++i) {
      const Eigen::Quaterniond q(truth[i].rotation());
      const Eigen::Vector3d& t = truth[i].translation();
      trajectory << 20.0 + i << " " << t.x() << " " << t.y() << " " << t.z() << " " << q.x() << " "
                 << q.y() << " " << q.z() << " " << q.w() << "\n";
      odometry_file << 20.0 + i << " " << 2.0 * i << " 0 0 0 0 0 1\n";
    }
  }
  Eigen::Matrix3d K_tum;
  K_tum << 200, 0, 99.5, 0, 200, 49.5, 0, 0, 1;
  ASSERT_TRUE(WritePinholeCameraYaml(dir + "/K.yaml", "mast_camera", K_tum, 200, 100));
  const std::string tum = tool + " --format tum " + dir + "/images " + dir + "/trajectory.txt " +
                          dir + "/tum.bag --camera " + dir + "/K.yaml --width 0 --odometry " + dir +
                          "/odometry.txt --odometry-rate-hz 10 > /dev/null";
  ASSERT_EQ(std::system(tum.c_str()), 0) << tum;
  {
    rosbag::Bag tum_bag(dir + "/tum.bag", rosbag::bagmode::Read);
    int odom_count = 0, info_count = 0;
    for (const rosbag::MessageInstance& message : rosbag::View(tum_bag)) {
      if (auto odom = message.instantiate<nav_msgs::Odometry>()) {
        ++odom_count;
        // The file's poses: x = 2 m/s from 20 s, interpolated.
        EXPECT_NEAR(odom->pose.pose.position.x, 2.0 * (odom->header.stamp.toSec() - 20.0), 1e-6);
      }
      if (auto info = message.instantiate<sensor_msgs::CameraInfo>()) {
        ++info_count;
        EXPECT_DOUBLE_EQ(info->K[0], 200.0);  // the YAML's K at the images' own size
        EXPECT_EQ(info->width, 200u);
      }
    }
    EXPECT_EQ(odom_count, 21);  // 20 to 22 s at 10 Hz
    EXPECT_EQ(info_count, 3);
  }
  // TUM without --camera has no intrinsics: refused.
  EXPECT_EQ(WEXITSTATUS(std::system((tool + " --format tum " + dir + "/images " + dir +
                                     "/trajectory.txt " + dir + "/x.bag 2> /dev/null")
                                        .c_str())),
            2);
  // An image that does not decode: named, exit status 1, and no half-written bag left.
  fs::copy_file(dir + "/cameras/img2.png.camera", dir + "/cameras/img3.png.camera");
  std::ofstream(dir + "/images/img3.png") << "not a PNG";
  const std::string corrupt = tool + " --format strecha " + dir + "/images " + dir + "/cameras " +
                              dir + "/corrupt.bag > /dev/null 2> " + dir + "/corrupt.txt";
  EXPECT_EQ(WEXITSTATUS(std::system(corrupt.c_str())), 1);
  std::stringstream corrupt_text;
  corrupt_text << std::ifstream(dir + "/corrupt.txt").rdbuf();
  EXPECT_NE(corrupt_text.str().find("img3.png: cannot read the image"), std::string::npos)
      << corrupt_text.str();
  EXPECT_FALSE(fs::exists(dir + "/corrupt.bag"));
  fs::remove(dir + "/images/img3.png");
  // Bad input: a missing pose file is named, and the exit status is 2.
  fs::remove(dir + "/cameras/img1.png.camera");
  const std::string bad = tool + " --format strecha " + dir + "/images " + dir + "/cameras " + dir +
                          "/bad.bag 2> " + dir + "/stderr.txt";
  EXPECT_EQ(WEXITSTATUS(std::system(bad.c_str())), 2);
  std::stringstream stderr_text;
  stderr_text << std::ifstream(dir + "/stderr.txt").rdbuf();
  EXPECT_NE(stderr_text.str().find("img1.png.camera"), std::string::npos) << stderr_text.str();
  EXPECT_EQ(WEXITSTATUS(std::system(
                (tool + " --format tum a b c.bag --odometry-drift 1,2 2> /dev/null").c_str())),
            2);
}

TEST(WideBaselinePairTool, RefinesASimulatedPairFromFiles) {
  // Two mars_yard frames 0.8 m apart, written by the simulator as PNG with their true poses.
  const std::string dir = OutPath("pair_tool");
  const std::string render = std::string(WBS_SIMULATOR) + " --scenario " + WBS_CONFIG_DIR +
                             "/scenarios/mars_yard.yaml --seed 4 --out " + dir + "/sim.bag" +
                             " --png-dir " + dir + " --frames 5 --camera.width 640" +
                             " --camera.height 480 > /dev/null";
  ASSERT_EQ(std::system(render.c_str()), 0);
  wbs::CameraOptions camera_options;
  camera_options.width = 640;
  camera_options.height = 480;
  camera_options.hfov_deg = 45;  // as in mars_yard.yaml
  const Eigen::Matrix3d K = camera_options.K();
  ASSERT_TRUE(WritePinholeCameraYaml(dir + "/K.yaml", "mast_camera", K, 640, 480));
  // True poses from poses.txt: index stamp tx ty tz qx qy qz qw.
  std::ifstream poses(dir + "/poses.txt");
  std::string header;
  std::getline(poses, header);
  std::vector<Eigen::Isometry3d> world_from_camera;
  double index, stamp, tx, ty, tz, qx, qy, qz, qw;
  while (poses >> index >> stamp >> tx >> ty >> tz >> qx >> qy >> qz >> qw) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = Eigen::Quaterniond(qw, qx, qy, qz).toRotationMatrix();
    pose.translation() = Eigen::Vector3d(tx, ty, tz);
    world_from_camera.push_back(pose);
  }
  ASSERT_EQ(world_from_camera.size(), 5u);
  const Eigen::Isometry3d truth = world_from_camera[0].inverse() * world_from_camera[4];
  Eigen::Isometry3d prior = truth;
  prior.linear() = Eigen::AngleAxisd(M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix() * truth.linear();
  WritePriorYaml(dir + "/prior.yaml", prior);
  const std::string text = RunPairTool(dir, "frame_000.png", "frame_004.png");
  ASSERT_FALSE(text.empty()) << "wide_baseline_pair failed in " << dir;
  const std::regex refined(R"("refined": \{"rotation": \[([-0-9.e]+), ([-0-9.e]+), ([-0-9.e]+), ([-0-9.e]+)\])");
  std::smatch found;
  ASSERT_TRUE(std::regex_search(text, found, refined)) << text;
  Eigen::Isometry3d estimate = Eigen::Isometry3d::Identity();
  estimate.linear() = Eigen::Quaterniond(std::stod(found[4]), std::stod(found[1]), std::stod(found[2]),
                                         std::stod(found[3])).toRotationMatrix();
  EXPECT_LT(wbs::RotationErrorDeg(estimate, truth), 0.3) << text;
  EXPECT_NE(text.find("\"ok\": true"), std::string::npos);
  // The rectified pair, its camera_info and the disparity, which must mostly exist and be
  // positive (the wall at about 20 m, 0.8 m baseline: about 30 px).
  for (const char* file : {"/left_rect.png", "/right_rect.png", "/left_rect.yaml", "/right_rect.yaml",
                           "/disparity.pfm", "/disparity.png", "/sigma.pfm", "/points.ply"}) {
    EXPECT_TRUE(fs::exists(dir + "/out" + file)) << file;
  }
  std::string name;
  sensor_msgs::CameraInfo rectified;
  ASSERT_TRUE(camera_calibration_parsers::readCalibration(dir + "/out/right_rect.yaml", name, rectified));
  EXPECT_LT(rectified.P[3], 0.0);  // Tx = -f B
  const cv::Mat disparity = wbs::ReadPfm(dir + "/out/disparity.pfm");
  const cv::Mat valid = disparity == disparity;
  EXPECT_GT(cv::countNonZero(valid), 0.2 * disparity.total());
  double low = 0, high = 0;
  cv::minMaxLoc(disparity, &low, &high, nullptr, nullptr, valid);
  EXPECT_GE(low, 0.0);
  // A camera file of the wrong size is refused.
  ASSERT_TRUE(WritePinholeCameraYaml(dir + "/small.yaml", "mast_camera", K, 320, 480));
  const std::string bad = std::string(WBS_PAIR_TOOL) + " --left " + dir + "/frame_000.png --right " +
                          dir + "/frame_004.png --camera " + dir + "/small.yaml --prior " + dir +
                          "/prior.yaml --out " + dir + "/bad 2> /dev/null";
  EXPECT_EQ(WEXITSTATUS(std::system(bad.c_str())), 2);
}

// ---- Real images with surveyed cameras: does range_sigma cover the truth? ----

namespace {

// A pose block {"rotation": [qx, qy, qz, qw], "translation": [x, y, z]} after `key` in `text`.
bool PoseAfter(const std::string& text, const std::string& key, Eigen::Isometry3d* pose) {
  const std::regex block(
      "\"" + key +
      R"(": \{"rotation": \[([-0-9.e]+), ([-0-9.e]+), ([-0-9.e]+), ([-0-9.e]+)\], "translation": \[([-0-9.e]+), ([-0-9.e]+), ([-0-9.e]+)\])");
  std::smatch found;
  if (!std::regex_search(text, found, block)) return false;
  *pose = Eigen::Isometry3d::Identity();
  pose->linear() = Eigen::Quaterniond(std::stod(found[4]), std::stod(found[1]), std::stod(found[2]),
                                      std::stod(found[3]))
                       .normalized()
                       .toRotationMatrix();
  pose->translation() =
      Eigen::Vector3d(std::stod(found[5]), std::stod(found[6]), std::stod(found[7]));
  return true;
}

}  // namespace

// wide_baseline_pair on three Herz-Jesu pairs at 1024 px (2-3, 4-5, 6-7: 2-3.2 m sideways; 0-1
// moves along the view and does not rectify), as a user runs it: a prior whose
// baseline length is off by a seeded draw of its stated baseline_std_m (3 %) and whose
// rotation and direction are off by 1 and 2 degrees. At least 90 % of the surveyed points must
// lie within 3 range_sigma of the depth the tool measured at their pixel.
TEST(RealDataUncertainty, HerzJesuRangeStdCoversTheSurveyedDepth) {
  const fs::path folder = fs::path(WBS_SHARED_DATA) / "strecha-herzjesu-P8";
  WBS_SKIP_OR_FAIL_WITHOUT(folder);
  std::mt19937_64 random(13);
  std::normal_distribution<double> gaussian(0, 1);
  auto random_axis = [&]() {
    return Eigen::Vector3d(gaussian(random), gaussian(random), gaussian(random)).normalized();
  };
  int total = 0, within_1 = 0, within_3 = 0;
  double pair_z_squares = 0;  // each pair's RMS of error / sigma, squared
  for (const auto& [first, second] :
       {std::make_pair(2, 3), std::make_pair(4, 5), std::make_pair(6, 7)}) {
    SCOPED_TRACE("pair " + std::to_string(first) + "-" + std::to_string(second));
    char a_name[16], b_name[16];
    std::snprintf(a_name, sizeof(a_name), "%04d", first);
    std::snprintf(b_name, sizeof(b_name), "%04d", second);
    Eigen::Matrix3d K_full;
    Eigen::Isometry3d wa, wb;
    ASSERT_TRUE(wbs::ReadStrechaCamera(
        (folder / "gt_dense_cameras" / (std::string(a_name) + ".jpg.camera")).string(), &K_full,
        &wa));
    ASSERT_TRUE(wbs::ReadStrechaCamera(
        (folder / "gt_dense_cameras" / (std::string(b_name) + ".jpg.camera")).string(), &K_full,
        &wb));
    cv::Mat a = cv::imread((folder / "images" / (std::string(a_name) + ".jpg")).string(),
                           cv::IMREAD_GRAYSCALE);
    cv::Mat b = cv::imread((folder / "images" / (std::string(b_name) + ".jpg")).string(),
                           cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(a.empty() || b.empty());
    const double scale = 1024.0 / a.cols;
    cv::resize(a, a, {}, scale, scale, cv::INTER_AREA);
    cv::resize(b, b, {}, scale, scale, cv::INTER_AREA);
    Eigen::Matrix3d K = K_full;
    K.row(0) *= scale;
    K.row(1) *= scale;
    K(0, 2) = (K_full(0, 2) + 0.5) * scale - 0.5;  // pixel centres
    K(1, 2) = (K_full(1, 2) + 0.5) * scale - 0.5;
    const std::string dir =
        OutPath("herzjesu_" + std::to_string(first) + "_" + std::to_string(second));
    fs::create_directories(dir);
    cv::imwrite(dir + "/a.png", a);
    cv::imwrite(dir + "/b.png", b);
    ASSERT_TRUE(WritePinholeCameraYaml(dir + "/K.yaml", "camera", K, a.cols, a.rows));
    const Eigen::Isometry3d truth = wa.inverse() * wb;
    Eigen::Isometry3d prior = truth;
    prior.linear() =
        Eigen::AngleAxisd(M_PI / 180, random_axis()).toRotationMatrix() * truth.linear();
    const Eigen::Vector3d axis = random_axis().cross(truth.translation()).normalized();
    const double stated = 0.03;  // sigma_B / B
    prior.translation() = Eigen::AngleAxisd(2 * M_PI / 180, axis) * truth.translation() *
                          (1 + stated * gaussian(random));
    WritePriorYaml(dir + "/prior.yaml", prior, stated * prior.translation().norm());
    const std::string text = RunPairTool(dir, "a.png", "b.png");
    ASSERT_FALSE(text.empty()) << "wide_baseline_pair failed in " << dir;
    Eigen::Isometry3d refined, T_cam0_left_rectified;
    ASSERT_TRUE(PoseAfter(text, "refined", &refined)) << text;
    ASSERT_TRUE(PoseAfter(text, "T_cam0_left_rectified", &T_cam0_left_rectified)) << text;
    std::smatch found;
    ASSERT_TRUE(std::regex_search(
        text, found,
        std::regex(
            R"("K_rectified": \[([-0-9.e]+), [-0-9.e]+, ([-0-9.e]+), [-0-9.e]+, [-0-9.e]+, ([-0-9.e]+),)")));
    const double f = std::stod(found[1]), cx = std::stod(found[2]), cy = std::stod(found[3]);
    ASSERT_TRUE(std::regex_search(text, found, std::regex(R"("baseline_m": ([-0-9.e]+)\})")));
    const double baseline = std::stod(found[1]);
    const cv::Mat disparity = wbs::ReadPfm(dir + "/out/disparity.pfm");
    const cv::Mat range_std = wbs::ReadPfm(dir + "/out/range_std.pfm");
    ASSERT_FALSE(disparity.empty() || range_std.empty());
    int pair_total = 0, pair_within_1 = 0, pair_within_3 = 0, pair_inside_5 = 0;
    double z_squares = 0;
    std::vector<double> relative;
    for (const wbs::SurveyedPoint& surveyed : wbs::SurveyedPoints(a, b, K, truth)) {
      const Eigen::Vector3d p =
          T_cam0_left_rectified.inverse() * surveyed.position;  // the left rectified frame
      if (p.z() <= 0) continue;
      const int u = static_cast<int>(std::lround(f * p.x() / p.z() + cx)),
                v = static_cast<int>(std::lround(f * p.y() / p.z() + cy));
      if (u < 0 || v < 0 || u >= disparity.cols || v >= disparity.rows) continue;
      const float d = disparity.at<float>(v, u), std_m = range_std.at<float>(v, u);
      if (!std::isfinite(d) || !std::isfinite(std_m) || d <= 0) continue;
      const double z = f * baseline / d;
      // range_sigma lies along the ray: its z part.
      const double along = std::sqrt(1.0 + std::pow((u - cx) / f, 2) + std::pow((v - cy) / f, 2));
      const double sigma_z = std_m / along, error = z - p.z();
      ++pair_total;
      pair_within_1 += std::abs(error) <= sigma_z;
      pair_within_3 += std::abs(error) <= 3 * sigma_z;
      if (std::abs(error) <= 5 * sigma_z) {
        z_squares += error * error / (sigma_z * sigma_z);
        ++pair_inside_5;
      }
      relative.push_back(std::abs(error) / p.z());
    }
    ASSERT_GT(pair_total, 100) << "surveyed points with a measured depth";
    std::sort(relative.begin(), relative.end());
    std::cout << "Herz-Jesu " << first << "-" << second << ": rotation error "
              << wbs::RotationErrorDeg(refined, truth) << " deg, prior length "
              << prior.translation().norm() << " m (true " << truth.translation().norm() << "), "
              << pair_total << " surveyed points; median |dZ|/Z " << relative[relative.size() / 2]
              << "; within 1 sigma " << static_cast<double>(pair_within_1) / pair_total
              << ", within 3 sigma " << static_cast<double>(pair_within_3) / pair_total << ", z rms "
              << std::sqrt(z_squares / std::max(1, pair_inside_5)) << "\n";
    pair_z_squares += z_squares / std::max(1, pair_inside_5);
    total += pair_total;
    within_1 += pair_within_1;
    within_3 += pair_within_3;
  }
  EXPECT_GE(static_cast<double>(within_3) / total, 0.9);
  // From the other side: the baseline term (3 %) dominates and is one draw per pair (seeded:
  // +1.4, -1.2 and -0.1 sigma), so each pair's points lie together, 0.02-0.03 or 0.99 within
  // 1 sigma. The pairs' z RMS pooled tests it: measured 0.99; 0.7-1.3.
  const double pooled_z_rms = std::sqrt(pair_z_squares / 3);
  std::cout << "Herz-Jesu: error / range_std RMS pooled over the 3 pairs " << pooled_z_rms << "\n";
  EXPECT_GT(pooled_z_rms, 0.7);
  EXPECT_LT(pooled_z_rms, 1.3);
}

// cloud_to_dem on a bag of the nodelet's outputs: two pairs' clouds of a plane at 1.5 m with their
// motion messages, and a third cloud without one, which is named and skipped.
TEST(CloudToDem, FusesARecordedBagsCloudsIntoAGeoTiff) {
  const std::string bag_path = OutPath("cloud_to_dem.bag"), prefix = OutPath("cloud_to_dem_map");
  {
    rosbag::Bag bag(bag_path, rosbag::bagmode::Write);
    for (int pair = 0; pair < 3; ++pair) {
      const ros::Time stamp(100 + 10 * pair);
      sensor_msgs::PointCloud2 cloud;
      cloud.header.stamp = stamp;
      cloud.header.frame_id = "odom";
      sensor_msgs::PointCloud2Modifier modifier(cloud);
      modifier.setPointCloud2Fields(5, "x", 1, sensor_msgs::PointField::FLOAT32, "y", 1,
                                    sensor_msgs::PointField::FLOAT32, "z", 1, sensor_msgs::PointField::FLOAT32,
                                    "range_std", 1, sensor_msgs::PointField::FLOAT32, "range_std_matching", 1,
                                    sensor_msgs::PointField::FLOAT32);
      modifier.resize(400);
      sensor_msgs::PointCloud2Iterator<float> x(cloud, "x"), y(cloud, "y"), z(cloud, "z"), all(cloud, "range_std"),
          matching(cloud, "range_std_matching");
      for (int i = 0; i < 400; ++i, ++x, ++y, ++z, ++all, ++matching) {
        *x = 10.0f + 0.25f * (i % 20);
        *y = 0.25f * (i / 20);
        *z = 1.5f;
        *all = 0.3f;
        *matching = 0.05f;
      }
      bag.write("/wide_baseline_stereo/points2", stamp, cloud);
      if (pair == 2) continue;  // no motion message for the third
      wide_baseline_stereo::WideBaselineMotion motion;
      motion.header.stamp = stamp;
      motion.ok = true;
      motion.camera0_in_odom.position.x = 0;
      motion.camera0_in_odom.position.z = 3;
      motion.camera0_in_odom.orientation.w = 1;
      motion.refined.orientation.w = 1;
      motion.refined.position.x = 2;
      bag.write("/wide_baseline_stereo/motion", stamp, motion);
    }
  }
  const std::string log = OutPath("cloud_to_dem.log");
  const std::string command = std::string(WBS_CLOUD_TO_DEM) + " " + bag_path + " " + prefix +
                              " --cell-size-m 1 --cells 40 > " + log + " 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  std::ifstream file(log);
  std::stringstream text;
  text << file.rdbuf();
  EXPECT_NE(text.str().find("cloud at 120 s has no successful motion message; skipped"), std::string::npos) << text.str();
  EXPECT_NE(text.str().find("2 clouds, 800 points"), std::string::npos) << text.str();
  cv::Mat height, height_std;
  double geotransform[6];
  std::string wkt;
  ASSERT_EQ(wbs::ReadGeoTiff(prefix + ".tif", &height, &height_std, geotransform, &wkt), "");
  int known = 0;
  for (int row = 0; row < height.rows; ++row) {
    for (int column = 0; column < height.cols; ++column) {
      if (!std::isfinite(height.at<float>(row, column))) continue;
      ++known;
      EXPECT_NEAR(height.at<float>(row, column), 1.5f, 1e-4);
    }
  }
  EXPECT_EQ(known, 25);  // 5 x 5 m of plane in 1 m cells
  EXPECT_TRUE(fs::exists(prefix + ".png"));
  EXPECT_TRUE(fs::exists(prefix + "_std.png"));
  // A bag that is not there: named, exit 1.
  EXPECT_NE(std::system((std::string(WBS_CLOUD_TO_DEM) + " /nonexistent.bag " + prefix + " > /dev/null 2>&1").c_str()), 0);
}
