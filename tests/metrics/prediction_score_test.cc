#include "metrics/prediction_score.h"

#include <gtest/gtest.h>

#include <cstddef>
#include <deque>
#include <random>
#include <stdexcept>
#include <utility>

namespace ratem::metrics {
namespace {

TEST(PredictionScoreTest, WarmupEventsAreNotScored) {
  PredictionScore s(100, 3);
  for (int i = 0; i < 3; ++i)
    s.Record(true, true, true, true);
  EXPECT_EQ(s.events(), 3u);
  EXPECT_EQ(s.scored_events(), 0u);
  EXPECT_EQ(s.predictions(), 0u);
  s.Record(true, false, true, false);
  s.Record(false, false, false, false);
  EXPECT_EQ(s.scored_events(), 2u);
  EXPECT_EQ(s.predictions(), 1u);
  EXPECT_EQ(s.hits(), 0u);
  EXPECT_EQ(s.recognised(), 1u);
  EXPECT_DOUBLE_EQ(s.hit_rate(), 0.0);
}

TEST(PredictionScoreTest, WindowedHCountsOnlyTheLastEvents) {
  PredictionScore s(4, 0);
  EXPECT_DOUBLE_EQ(s.windowed_h(), 0.0);
  s.Record(true, false, false, false);
  s.Record(true, false, false, false);
  s.Record(true, true, true, true);
  s.Record(false, false, false, false);  // no prediction: not in the ratio
  EXPECT_DOUBLE_EQ(s.windowed_h(), 1.0 / 3.0);
  s.Record(true, true, true, true);  // pushes out the first miss
  s.Record(true, true, true, true);  // and the second
  EXPECT_DOUBLE_EQ(s.windowed_h(), 1.0);
  EXPECT_DOUBLE_EQ(s.hit_rate(), 3.0 / 5.0);
}

TEST(PredictionScoreTest, AHitWithoutPredictionIsNoHit) {
  PredictionScore s(10, 0);
  s.Record(false, true, true, true);
  EXPECT_EQ(s.hits(), 0u);
  EXPECT_EQ(s.event_hits(), 0u);
}

TEST(PredictionScoreTest, EventHitsCountTheRightEventOverEveryScoredEvent) {
  PredictionScore s(10, 1);
  s.Record(true, true, true, true);     // warm-up
  s.Record(true, false, true, true);    // right event, other receptor
  s.Record(true, true, true, true);     // right receptor
  s.Record(true, false, false, false);  // wrong event
  s.Record(false, false, false, false);
  EXPECT_EQ(s.scored_events(), 4u);
  EXPECT_EQ(s.predictions(), 3u);
  EXPECT_EQ(s.hits(), 1u);
  EXPECT_EQ(s.event_hits(), 2u);
}

TEST(PredictionScoreTest, WindowedHIsThatOfTheLastWindowEventsOverManyTurns) {
  for (const std::size_t window : {std::size_t{1}, std::size_t{3}, std::size_t{64}}) {
    PredictionScore s(window, 5);
    std::deque<std::pair<bool, bool>> last;  // (predicted, hit), oldest first
    std::mt19937 random(7);
    for (int i = 0; i < 1000; ++i) {
      const bool predicted = random() % 3 != 0;
      const bool hit = random() % 2 == 0;
      s.Record(predicted, hit, false, false);
      last.emplace_back(predicted, hit && predicted);
      if (last.size() > window)
        last.pop_front();
      std::size_t predictions = 0;
      std::size_t hits = 0;
      for (const auto& [p, h] : last) {
        predictions += p ? 1 : 0;
        hits += h ? 1 : 0;
      }
      const double expected =
          predictions == 0 ? 0.0 : static_cast<double>(hits) / static_cast<double>(predictions);
      ASSERT_DOUBLE_EQ(s.windowed_h(), expected) << "window " << window << ", event " << i;
    }
  }
}

TEST(PredictionScoreTest, ZeroWindowIsRejected) {
  EXPECT_THROW(PredictionScore(0, 0), std::invalid_argument);
}

}  // namespace
}  // namespace ratem::metrics
