#include "metrics/evaluation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <stdexcept>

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

TEST(MarkovBaselineTest, AHigherOrderKeepsTwoContextsApart) {
  // 1 2 3 4 and 5 2 3 6, alternating: after 3 the first order is right half
  // the time at best; order 3 sees 1 2 3 or 5 2 3 and is always right once
  // both have been seen, backing off to shorter contexts before.
  MarkovBaseline first;
  MarkovBaseline third(3);
  std::uint64_t first_after_3 = 0;
  std::uint64_t third_after_3 = 0;
  for (int k = 0; k < 50; ++k) {
    const bool a = k % 2 == 0;
    for (const std::int64_t e : {a ? 1 : 5, 2, 3, a ? 4 : 6}) {
      const bool f = first.Observe(e);
      const bool t = third.Observe(e);
      if (k >= 4 && (e == 4 || e == 6)) {
        first_after_3 += f ? 1 : 0;
        third_after_3 += t ? 1 : 0;
      }
    }
  }
  EXPECT_EQ(third_after_3, 46u);
  EXPECT_LE(first_after_3, 23u);
  // Backing off: the third order predicts from the first event it has a
  // successor for, as the first order does.
  EXPECT_EQ(third.predictions(), first.predictions());
  EXPECT_THROW(MarkovBaseline(0), std::invalid_argument);
  EXPECT_THROW(MarkovBaseline(9), std::invalid_argument);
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

// A robot goes round a 10 m loop twice, one event a metre every 4 s. On the
// second lap every event is a revisit; the map recognises half of them, and of
// those one is named by a receptor that fired on the other side of the loop.
TEST(LocalisationScoreTest, PrecisionAndRecallOfRecognisedRevisits) {
  LocalisationScore s;
  double t = 0.0;
  for (int lap = 0; lap < 2; ++lap) {
    for (int k = 0; k < 10; ++k) {
      const bool recognised = lap == 1 && k % 2 == 0;
      // Receptor k names place k, except that on the second lap place 4 is
      // recognised as the receptor of place 9 (5 m away).
      const std::uint64_t receptor = lap == 1 && k == 4 ? 9 : static_cast<std::uint64_t>(k);
      s.Record(receptor, recognised, static_cast<double>(k), 0.0, t, true);
      t += 4.0;
    }
  }
  EXPECT_EQ(s.revisits(), 10u);  // within a lap, places 1 m apart are 4 s apart
  EXPECT_EQ(s.revisits_recognised(), 5u);
  EXPECT_EQ(s.recognised(), 5u);
  EXPECT_EQ(s.recognised_right(), 4u);
  EXPECT_DOUBLE_EQ(s.precision(), 0.8);
  EXPECT_DOUBLE_EQ(s.recall(), 0.5);
  EXPECT_EQ(s.revisits_known(), 0u);  // no event was given
  // Unscored events count for neither.
  s.Record(0, true, 0.0, 0.0, t + 100.0, false);
  EXPECT_EQ(s.revisits(), 10u);
  EXPECT_EQ(s.recognised(), 5u);
}

// A revisit is known when its event came within 1 m of it before: on the
// second lap of the loop, places 0-4 show their events again, places 5-8 new
// ones (the map cannot name those right), and place 9 shows place 3's event,
// which came 6 m away: not known either.
TEST(LocalisationScoreTest, RevisitsOfAKnownPlaceBoundWhatCanBeRecognisedRight) {
  LocalisationScore s;
  double t = 0.0;
  for (int lap = 0; lap < 2; ++lap) {
    for (int k = 0; k < 10; ++k) {
      std::int64_t event = k;
      if (lap == 1 && k >= 5)
        event = k == 9 ? 3 : 100 + k;
      s.Record(static_cast<std::uint64_t>(k), false, static_cast<double>(k), 0.0, t, true, event);
      t += 4.0;
    }
  }
  EXPECT_EQ(s.revisits(), 10u);
  EXPECT_EQ(s.revisits_known(), 5u);
  EXPECT_DOUBLE_EQ(s.known_share(), 0.5);
  // Within kRevisitGap the same event at the same place is the same pass.
  LocalisationScore soon;
  soon.Record(1, false, 0.0, 0.0, 0.0, true, 7);
  soon.Record(1, false, 0.0, 0.0, 10.0, true, 7);
  EXPECT_EQ(soon.revisits(), 0u);
  EXPECT_EQ(soon.revisits_known(), 0u);
  EXPECT_DOUBLE_EQ(soon.known_share(), 0.0);
}

}  // namespace
}  // namespace ratem::metrics
