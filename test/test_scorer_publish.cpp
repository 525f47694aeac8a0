// rostest: scdqem_scorer --publish delivers ~dataset_score and ~pair_score with the values the
// core library computes for the same bag.
#include "bag_scoring.h"
#include "wide_baseline_stereo/ScdqemDatasetScore.h"
#include "wide_baseline_stereo/ScdqemPairScore.h"

#include <gtest/gtest.h>
#include <ros/ros.h>

#include <cmath>

namespace wbs = wide_baseline_stereo;

namespace {

wbs::ScdqemDatasetScore::ConstPtr g_dataset;
std::vector<wbs::ScdqemPairScore::ConstPtr> g_pairs;

void OnDataset(const wbs::ScdqemDatasetScore::ConstPtr& msg) { g_dataset = msg; }
void OnPair(const wbs::ScdqemPairScore::ConstPtr& msg) { g_pairs.push_back(msg); }

}  // namespace

TEST(ScorerPublish, MessagesCarryTheCoreScores) {
  ros::NodeHandle node;
  ros::NodeHandle private_node("~");
  std::string bag;
  ASSERT_TRUE(private_node.getParam("bag", bag));
  ros::Subscriber dataset_sub = node.subscribe("/scdqem_scorer/dataset_score", 1, OnDataset);
  ros::Subscriber pair_sub = node.subscribe("/scdqem_scorer/pair_score", 100, OnPair);
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(100.0);
  while (ros::ok() && !g_dataset && ros::WallTime::now() < deadline) {
    ros::spinOnce();
    ros::WallDuration(0.05).sleep();
  }
  ASSERT_TRUE(g_dataset) << "no message on /scdqem_scorer/dataset_score";

  // What the core computes for the same bag with the same (default) options.
  wbs::BagScoringRun run;
  ASSERT_TRUE(wbs::ScoreBag(bag, wbs::BagScoringOptions(), wbs::ScdqemOptions(), &run));
  std::vector<wbs::PairScore> scores;
  for (const auto& record : run.records) scores.push_back(record.score);
  const wbs::DatasetScore expected = wbs::AggregateScores(scores, wbs::ScdqemOptions());

  EXPECT_EQ(g_dataset->detector, "surf");
  EXPECT_DOUBLE_EQ(g_dataset->h_threshold, 5.0);
  EXPECT_EQ(g_dataset->pairs, 2u);
  EXPECT_EQ(static_cast<int>(g_dataset->pairs), expected.pairs);
  EXPECT_DOUBLE_EQ(g_dataset->mean_avdisc, expected.mean_avdisc);
  EXPECT_DOUBLE_EQ(g_dataset->dcb, expected.dcb);
  EXPECT_DOUBLE_EQ(g_dataset->sdc, expected.sdc);
  EXPECT_TRUE(g_dataset->has_ground_truth);
  EXPECT_DOUBLE_EQ(g_dataset->poa, expected.poa);
  EXPECT_DOUBLE_EQ(g_dataset->cpl, expected.cpl);
  EXPECT_GT(g_dataset->dcb, 0.8);  // Middlebury 2001 is well rectified
  ASSERT_EQ(g_dataset->pair_scores.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const wbs::ScdqemPairScore& pair = g_dataset->pair_scores[i];
    EXPECT_EQ(pair.index, i);
    EXPECT_EQ(static_cast<int>(pair.matches_kept), scores[i].calibration.matches_kept);
    EXPECT_DOUBLE_EQ(pair.avdisc, scores[i].calibration.avdisc);
    EXPECT_DOUBLE_EQ(pair.poa, scores[i].ground_truth.poa);
    EXPECT_DOUBLE_EQ(pair.cpl, scores[i].ground_truth.cpl);
    EXPECT_EQ(pair.bag, bag);
  }
  // The per-pair topic: the scorer waited for us, so both pairs arrived.
  const ros::WallTime pairs_deadline = ros::WallTime::now() + ros::WallDuration(5.0);
  while (ros::ok() && g_pairs.size() < 2 && ros::WallTime::now() < pairs_deadline) {
    ros::spinOnce();
    ros::WallDuration(0.05).sleep();
  }
  ASSERT_EQ(g_pairs.size(), 2u);
  EXPECT_DOUBLE_EQ(g_pairs[1]->avdisc, scores[1].calibration.avdisc);
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_scorer_publish");
  return RUN_ALL_TESTS();
}
