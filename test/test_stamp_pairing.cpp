#include "wide_baseline_stereo/scoring/stamp_pairing.h"

#include <gtest/gtest.h>

namespace wbs = wide_baseline_stereo;

TEST(StampPairing, NearestWithinToleranceAndEachUsedOnce) {
  const std::vector<double> left = {1.000, 2.000, 3.000, 4.000};
  const std::vector<double> right = {1.002, 2.010, 2.998, 3.001};
  std::vector<int> lonely_left, lonely_right;
  const auto pairs = wbs::PairByStamp(left, right, 0.005, &lonely_left, &lonely_right);
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0].first, 0);
  EXPECT_EQ(pairs[0].second, 0);
  EXPECT_EQ(pairs[1].first, 2);
  EXPECT_EQ(pairs[1].second, 3);  // 3.001 is nearer to 3.000 than 2.998
  EXPECT_EQ(lonely_left, (std::vector<int>{1, 3}));
  EXPECT_EQ(lonely_right, (std::vector<int>{1, 2}));
}

TEST(StampPairing, OutOfOrderAndDuplicateStamps) {
  // Time that jumps backwards in the bag still pairs by value.
  const std::vector<double> left = {5.0, 1.0, 1.0};
  const std::vector<double> right = {1.0, 5.0};
  const auto pairs = wbs::PairByStamp(left, right, 0.0);
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0].first, 0);
  EXPECT_EQ(pairs[0].second, 1);
  EXPECT_EQ(pairs[1].first, 1);
  EXPECT_EQ(pairs[1].second, 0);
}

TEST(StampPairing, NearestStamp) {
  EXPECT_EQ(wbs::NearestStamp({1.0, 2.0, 3.0}, 2.004, 0.005), 1);
  EXPECT_EQ(wbs::NearestStamp({1.0, 2.0, 3.0}, 2.5, 0.005), -1);
  EXPECT_EQ(wbs::NearestStamp({}, 2.5, 1.0), -1);
}
