#include "metrics/evaluation.h"

#include <gtest/gtest.h>

#include <cmath>

namespace ratem::metrics {
namespace {

TEST(MarkovBaselineTest, PredictsTheMostFrequentSuccessor) {
  MarkovBaseline m;
  EXPECT_FALSE(m.Observe(1));  // nothing learned yet
  EXPECT_FALSE(m.Observe(2));
  EXPECT_EQ(m.predictions(), 0u);
  m.Observe(1);                // learns 2 -> 1; predicts 1 -> 2
  EXPECT_TRUE(m.Observe(2));   // hit
  EXPECT_TRUE(m.Observe(1));   // 2 -> 1
  EXPECT_FALSE(m.Observe(3));  // 1 -> 2 predicted
  EXPECT_FALSE(m.Observe(1));  // nothing learned after 3 yet: no prediction
  EXPECT_TRUE(m.Observe(2));   // 1 -> 2 twice, 1 -> 3 once
  EXPECT_EQ(m.hits(), 3u);
  EXPECT_EQ(m.predictions(), 4u);
  EXPECT_DOUBLE_EQ(m.hit_rate(), 0.75);
}

TEST(MarkovBaselineTest, LearnsAPredictableCycle) {
  MarkovBaseline m;
  for (int k = 0; k < 100; ++k)
    m.Observe(k % 10);
  // From the 12th event on: 9 -> 0 is first seen at the 11th.
  EXPECT_EQ(m.predictions(), 89u);
  EXPECT_EQ(m.hits(), 89u);
}

TEST(LocalisationScoreTest, DistancesToEarlierActivationsOfTheSameReceptor) {
  LocalisationScore s(2);
  s.Record(7, false, 0.0, 0.0);
  s.Record(8, false, 5.0, 5.0);
  s.Record(7, true, 0.5, 0.0);  // 0.5 m from the first activation of 7
  s.Record(7, true, 3.0, 4.0);  // from (0, 0): 5 m; from (0.5, 0): hypot(2.5, 4)
  EXPECT_EQ(s.distances(), 3u);
  EXPECT_NEAR(s.median(), std::hypot(2.5, 4.0), 1e-12);
  EXPECT_NEAR(s.share_within(1.0), 1.0 / 3.0, 1e-12);
  s.Record(7, true, 3.0, 4.0);  // keeps only the last 2: (0.5, 0) and (3, 4)
  EXPECT_EQ(s.distances(), 5u);
  EXPECT_NEAR(s.share_within(1.0), 2.0 / 5.0, 1e-12);
}

}  // namespace
}  // namespace ratem::metrics
