// High-order context (docs/design.md 3b): sequences that share a
// subsequence are kept apart by splitting the shared receptors, so that the
// prediction after the shared part depends on what led to it.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>
#include <set>
#include <vector>

#include "mapping/temporal_map.h"

namespace ratem::mapping {
namespace {

struct Score {
  double right = 0.0;     // share of right predictions of the scored element
  double forecast = 0.0;  // share of right forecasts of it (TemporalMap::forecast)
  std::size_t receptors = 0;
  std::uint64_t splits = 0;
};

MappingOptions WithDepth(int depth) {
  MappingOptions o;
  o.context_depth = depth;
  return o;
}

// A B C D E | X B C Y Z, one event a second; contexts at random (seeded) or
// alternating. Scores the prediction of the element after C over the second
// half of the presentations.
Score TwoContexts(const MappingOptions& o, bool alternating, unsigned seed, int presentations) {
  const std::vector<std::vector<EventId>> seqs = {{0, 1, 2, 3, 4}, {5, 1, 2, 6, 7}};
  TemporalMap map(o, {});
  std::mt19937 rng(seed);
  Time t = 0.0;
  int right = 0;
  int forecast = 0;
  int scored = 0;
  for (int p = 0; p < presentations; ++p) {
    const std::size_t s = alternating ? static_cast<std::size_t>(p % 2) : rng() % 2;
    for (std::size_t i = 0; i < seqs[s].size(); ++i) {
      const EventResult r = map.OnEvent(seqs[s][i], t);
      if (i == 3 && p >= presentations / 2) {
        ++scored;
        right += r.predicted_event == seqs[s][i] ? 1 : 0;
        forecast += r.forecast_event == seqs[s][i] ? 1 : 0;
      }
      t += 1.0;
    }
  }
  return {static_cast<double>(right) / scored, static_cast<double>(forecast) / scored,
          map.receptor_count(), map.counters().splits};
}

// `sequences` sequences p_k m_1 .. m_length q_k, chosen at random, each after
// a separator event that never repeats. Scores the prediction of q_k.
Score SharedMiddle(const MappingOptions& o, int length, int sequences, unsigned seed,
                   int presentations) {
  TemporalMap map(o, {});
  std::mt19937 rng(seed);
  Time t = 0.0;
  EventId separator = 1000;
  int right = 0;
  int forecast = 0;
  int scored = 0;
  for (int p = 0; p < presentations; ++p) {
    const auto k = static_cast<EventId>(rng() % static_cast<unsigned>(sequences));
    std::vector<EventId> seq = {100 + k};
    for (EventId m = 0; m < length; ++m)
      seq.push_back(m);
    seq.push_back(200 + k);
    map.OnEvent(separator++, t);
    t += 1.0;
    for (std::size_t i = 0; i < seq.size(); ++i) {
      const EventResult r = map.OnEvent(seq[i], t);
      if (i + 1 == seq.size() && p >= presentations / 2) {
        ++scored;
        right += r.predicted_event == seq[i] ? 1 : 0;
        forecast += r.forecast_event == seq[i] ? 1 : 0;
      }
      t += 1.0;
    }
  }
  return {static_cast<double>(right) / scored, static_cast<double>(forecast) / scored,
          map.receptor_count(), map.counters().splits};
}

TEST(ContextTest, TwoContextsOfASharedPairArePredicted) {
  for (const unsigned seed : {1u, 2u, 3u}) {
    for (const bool alternating : {false, true}) {
      const Score high = TwoContexts(MappingOptions{}, alternating, seed, 400);
      const Score first = TwoContexts(WithDepth(0), alternating, seed, 400);
      std::printf(
          "A B C D E | X B C Y Z, contexts %s, seed %u: after C right %.3f (receptors %zu, "
          "splits %llu); first-order %.3f   target >= 0.95\n",
          alternating ? "alternating" : "at random", seed, high.right, high.receptors,
          static_cast<unsigned long long>(high.splits), first.right);
      EXPECT_GE(high.right, 0.95);
      // The forecast keeps the context: a practised winner names its own.
      EXPECT_GE(high.forecast, 0.95);
      EXPECT_GT(high.splits, 0u);
      // First-order it is chance, or worse when the contexts alternate.
      EXPECT_LE(first.right, 0.6);
    }
  }
}

TEST(ContextTest, SharedMiddlesOfTwoToSixAreKeptApart) {
  for (const int length : {2, 3, 4, 5, 6}) {
    for (const int sequences : {2, 3, 4}) {
      for (const unsigned seed : {1u, 2u}) {
        const Score s = SharedMiddle(MappingOptions{}, length, sequences, seed, 1000);
        const Score first = SharedMiddle(WithDepth(0), length, sequences, seed, 1000);
        std::printf(
            "shared middle %d, %d sequences, seed %u: last element right %.3f (splits %llu); "
            "first-order %.3f   target >= 0.95\n",
            length, sequences, seed, s.right, static_cast<unsigned long long>(s.splits),
            first.right);
        EXPECT_GE(s.right, 0.95);
        EXPECT_GE(s.forecast, 0.95);
        EXPECT_LT(first.right, 0.7);
      }
    }
  }
}

TEST(ContextTest, TheSharedReceptorIsSplitByItsPredecessor) {
  // Alternating contexts: after warm-up B and C each have one receptor per
  // context, each entered from one predecessor event and leading to one
  // successor event.
  const std::vector<std::vector<EventId>> seqs = {{0, 1, 2, 3, 4}, {5, 1, 2, 6, 7}};
  TemporalMap map({}, {});
  Time t = 0.0;
  for (int p = 0; p < 60; ++p) {
    for (const EventId e : seqs[static_cast<std::size_t>(p % 2)]) {
      map.OnEvent(e, t);
      t += 1.0;
    }
  }
  const std::vector<ReceptorId> cs = map.ReceptorsOf(2);
  ASSERT_EQ(cs.size(), 2u);
  std::set<EventId> successors;
  std::set<EventId> sources;
  for (const ReceptorId c : cs) {
    const Receptor& r = map.receptor(c);
    ASSERT_EQ(r.out.size(), 1u) << "receptor " << c;
    successors.insert(map.receptor(map.edge(r.out[0]).target).event);
    ASSERT_EQ(r.in.size(), 1u) << "receptor " << c;
    // The B receptor before it is entered from A or X only.
    const Receptor& b = map.receptor(map.edge(r.in[0]).source);
    ASSERT_EQ(b.event, 1);
    ASSERT_EQ(b.in.size(), 1u);
    sources.insert(map.receptor(map.edge(b.in[0]).source).event);
  }
  EXPECT_EQ(successors, (std::set<EventId>{3, 6}));
  EXPECT_EQ(sources, (std::set<EventId>{0, 5}));
  EXPECT_GE(map.counters().splits, 1u);
  // First-order, both contexts share one C.
  TemporalMap first(WithDepth(0), {});
  t = 0.0;
  for (int p = 0; p < 60; ++p) {
    for (const EventId e : seqs[static_cast<std::size_t>(p % 2)]) {
      first.OnEvent(e, t);
      t += 1.0;
    }
  }
  EXPECT_EQ(first.ReceptorsOf(2).size(), 1u);
  EXPECT_EQ(first.counters().splits, 0u);
}

TEST(ContextTest, ARareSlipCostsLittle) {
  // A cycle of ten where one event is skipped once every 40 passes: the skip
  // is noise, not context. It may split duplicate chains the slip made, but a
  // few per slip at most, and the cycle stays predicted.
  TemporalMap map({}, {});
  Time t = 0.0;
  int slips = 0;
  int hits = 0;
  int predictions = 0;
  for (int pass = 0; pass < 200; ++pass) {
    for (EventId e = 0; e < 10; ++e) {
      if (pass % 40 == 39 && e == 5) {
        ++slips;
        continue;
      }
      const EventResult r = map.OnEvent(e, t);
      if (pass >= 150) {
        predictions += r.predicted ? 1 : 0;
        hits += r.hit ? 1 : 0;
      }
      t += 1.0;
    }
  }
  const double rate = static_cast<double>(hits) / predictions;
  std::printf("slip once every 40 passes: %d slips, %llu splits, %zu receptors, hits/pred %.3f\n",
              slips, static_cast<unsigned long long>(map.counters().splits), map.receptor_count(),
              rate);
  EXPECT_LE(map.counters().splits, 2u * static_cast<std::uint64_t>(slips));
  EXPECT_LE(map.receptor_count(), 40u);
  EXPECT_GE(rate, 0.95);
}

TEST(ContextTest, DepthIsValidated) {
  for (const int bad : {-1, 65}) {
    MappingOptions o;
    o.context_depth = bad;
    EXPECT_THROW(TemporalMap(o, {}), std::exception) << bad;
  }
}

}  // namespace
}  // namespace ratem::mapping
