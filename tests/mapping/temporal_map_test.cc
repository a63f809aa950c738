#include "mapping/temporal_map.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <utility>
#include <vector>

namespace ratem::mapping {
namespace {

// Plays `cycle` `passes` times, one event every `interval` seconds from `t`.
// Returns the time after the last event.
Time Play(TemporalMap& map, const std::vector<EventId>& cycle, int passes, Duration interval,
          Time t = 0.0) {
  for (int p = 0; p < passes; ++p) {
    for (const EventId e : cycle) {
      map.OnEvent(e, t);
      t += interval;
    }
  }
  return t;
}

const std::vector<EventId> kCycle = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9};

// Plays kCycle for `events` events, one a second, each announced 0.3 s before
// by the remote modality "A"'s receptor 100 + event. Returns the time after.
Time PlayLeading(TemporalMap& map, int events) {
  Time t = 0.0;
  for (int k = 0; k < events; ++k) {
    const EventId e = kCycle[static_cast<std::size_t>(k) % 10];
    map.OnRemoteActivation("A", 0, static_cast<ReceptorId>(100 + e), 0.95, t);
    map.OnEvent(e, t + 0.3);
    t += 1.0;
  }
  return t;
}

// The k-th position of a cycle of 10 whose position 5 is event 5 or 10 at
// random (a bifurcation), drawn from `state`.
EventId BranchAt(int k, std::uint64_t& state) {
  const EventId e = k % 10;
  if (e != 5)
    return e;
  state = state * 6364136223846793005ULL + 1442695040888963407ULL;
  return ((state >> 33) & 1) ? 10 : 5;
}

TEST(WindowTest, IsFlatToppedAndBounded) {
  EXPECT_DOUBLE_EQ(Window(1.0, 1.0, 0.1), 1.0);
  EXPECT_GT(Window(1.05, 1.0, 0.1), 0.9);  // flat top: 0.5 sigma off costs little
  EXPECT_NEAR(Window(1.1, 1.0, 0.1), std::exp(-1.0), 1e-12);
  EXPECT_LT(Window(1.2, 1.0, 0.1), 1e-6);
  EXPECT_NEAR(Window(0.9, 1.0, 0.1), Window(1.1, 1.0, 0.1), 1e-12);
}

TEST(TemporalMapTest, FirstEventCreatesAReceptorWithoutEdges) {
  TemporalMap map({}, {});
  const EventResult r = map.OnEvent(7, 0.0);
  EXPECT_TRUE(r.created);
  EXPECT_FALSE(r.recognised);
  EXPECT_FALSE(r.predicted);
  EXPECT_EQ(map.receptor_count(), 1u);
  EXPECT_EQ(map.internal_edge_count(), 0u);
  EXPECT_EQ(map.receptor(r.winner).event, 7);
  // Self-activation only: phi(c_a * epsilon).
  EXPECT_NEAR(r.activity, Phi(3.0 * 0.01), 1e-12);
}

TEST(TemporalMapTest, NewReceptorEdgesCarryTheObservedDelay) {
  MappingOptions o;
  TemporalMap map(o, {});
  const EventResult a = map.OnEvent(0, 10.0);
  const EventResult b = map.OnEvent(1, 11.3);
  ASSERT_TRUE(b.created);
  const InternalEdge* e = map.FindEdge(a.winner, b.winner);
  ASSERT_NE(e, nullptr);
  EXPECT_NEAR(e->line.delay, 1.3, 1e-12);
  EXPECT_NEAR(e->line.sigma, std::max(o.t_pmax_s, o.sigma0_factor * 1.3), 1e-12);
  EXPECT_DOUBLE_EQ(e->line.weight, 1.0);
  EXPECT_DOUBLE_EQ(e->line.rate, o.lambda0);
}

TEST(TemporalMapTest, APredictableCycleClosesWithElevenReceptors) {
  // The paper's first-order reading (no context depth): ten for the first
  // pass and one more for event 0, whose first receptor had no input;
  // acquisition (E11 b) then links it into the chain.
  MappingOptions paper;
  paper.context_depth = 0;
  TemporalMap first_order(paper, {});
  Play(first_order, kCycle, 5, 1.0);
  EXPECT_EQ(first_order.receptor_count(), 11u);
  EXPECT_EQ(first_order.internal_edge_count(), 11u);
  // With a context depth, event 0 comes back after a receptor that knows no
  // successor yet: the receptor it has takes it (docs/design.md 3b).
  TemporalMap map({}, {});
  Play(map, kCycle, 5, 1.0);
  EXPECT_EQ(map.receptor_count(), 10u);
  EXPECT_EQ(map.internal_edge_count(), 10u);
}

TEST(TemporalMapTest, AKnownCycleIsRecognisedAndPredicted) {
  TemporalMap map({}, {});
  Time t = Play(map, kCycle, 3, 1.0);
  for (const EventId e : kCycle) {
    ASSERT_TRUE(map.prediction().has_value());
    EXPECT_EQ(map.prediction()->event, e);
    EXPECT_NEAR(map.prediction()->expected, t, 1e-9);
    const EventResult r = map.OnEvent(e, t);
    EXPECT_TRUE(r.recognised) << "event " << e;
    EXPECT_TRUE(r.hit) << "event " << e;
    EXPECT_GE(r.activity, 0.8);
    t += 1.0;
  }
}

TEST(TemporalMapTest, WrongTimingIsNotRecognised) {
  // Practised: (21) narrows sigma from the new edge's 2 s to about 0.12 s
  // in ten passes (an unpractised edge would accept this, docs/design.md 3g).
  TemporalMap map({}, {});
  Time t = Play(map, kCycle, 10, 1.0);
  ASSERT_LT(map.FindEdge(*map.ReceptorsOf(0).begin(), *map.ReceptorsOf(1).begin())->line.sigma,
            0.15);
  map.OnEvent(0, t);
  const EventResult late = map.OnEvent(1, t + 1.5);  // far outside sigma
  EXPECT_FALSE(late.recognised);
  EXPECT_TRUE(late.created);
  EXPECT_FALSE(late.hit);
}

// An unpractised edge is tolerant (docs/design.md 3g): its window
// exp(-((t - delay) / sigma)^4), sigma = 2 x its first delay, keeps half its
// height up to 0.91 sigma past the delay, so the second time round a
// transition is recognised at up to about 2.8 times its first delay. The
// reading's 0.5 took it only within 0.54-1.46 times.
TEST(TemporalMapTest, AnUnpractisedEdgeToleratesTheDelaysOfARealStream) {
  for (const double factor : {2.5, 3.5}) {
    for (const double sigma0 : {2.0, 0.5}) {
      MappingOptions o;
      o.sigma0_factor = sigma0;
      TemporalMap map(o, {});
      // The cycle 0 1 2 3, and once 1 5 3 instead of 1 2 3: the edge from
      // 1 to the new receptor of 5 is learned once, with 1 s.
      Time t = Play(map, {0, 1, 2, 3}, 10, 1.0);
      t = Play(map, {0, 1, 5, 3}, 1, 1.0, t);
      t = Play(map, {0, 1, 2, 3}, 3, 1.0, t);
      // Again, 5 comes `factor` times its first delay after 1.
      map.OnEvent(0, t);
      ASSERT_TRUE(map.OnEvent(1, t + 1.0).recognised);
      const EventResult second = map.OnEvent(5, t + 1.0 + factor);
      EXPECT_EQ(second.recognised, sigma0 == 2.0 && factor == 2.5)
          << "sigma0_factor " << sigma0 << ", " << factor << " x the first delay";
      EXPECT_EQ(second.created, !second.recognised);
    }
  }
  EXPECT_EQ(MappingOptions{}.sigma0_factor, 2.0);
}

TEST(TemporalMapTest, RecognisedTransitionRaisesWeightAndNarrowsSigma) {
  MappingOptions o;
  TemporalMap map(o, {});
  Time t = Play(map, kCycle, 2, 1.0);
  map.OnEvent(0, t);
  const ReceptorId source = *map.winner();
  const ReceptorId target = map.prediction()->receptor;
  const DelayLine before = map.FindEdge(source, target)->line;
  const double elapsed = 1.04;
  map.OnEvent(1, t + elapsed);
  const DelayLine after = map.FindEdge(source, target)->line;
  // (24) first, on every output edge of the source, then (20)-(23).
  const double decayed = before.weight - before.rate * o.c_d * before.weight;
  const double error = elapsed - before.delay;
  EXPECT_NEAR(after.weight, decayed + before.rate * (1.0 - decayed), 1e-12);
  EXPECT_GT(after.weight, decayed);
  EXPECT_NEAR(after.delay, before.delay + before.rate * error, 1e-12);
  EXPECT_NEAR(after.sigma,
              before.sigma + before.rate * (std::abs(error) + o.t_pmax_s - before.sigma), 1e-12);
  EXPECT_LT(after.sigma, before.sigma);
  EXPECT_NEAR(after.rate, o.c_lambda * before.rate, 1e-12);
}

TEST(TemporalMapTest, SigmaConvergesTowardsErrorPlusPrecisionFloor) {
  MappingOptions o;
  TemporalMap map(o, {});
  Play(map, kCycle, 200, 1.0);
  const InternalEdge* e = map.FindEdge(*map.winner(), map.prediction()->receptor);
  ASSERT_NE(e, nullptr);
  // No jitter: the error is zero, so sigma settles at t_pmax.
  EXPECT_NEAR(e->line.sigma, o.t_pmax_s, 0.01);
  EXPECT_NEAR(e->line.delay, 1.0, 1e-6);
  // The learning rate never falls below its floor (E12).
  EXPECT_DOUBLE_EQ(e->line.rate, o.lambda_min);
}

TEST(TemporalMapTest, SiblingOutputEdgesDecay) {
  MappingOptions o;
  // The alternation below is context: a context depth would split it.
  o.context_depth = 0;
  TemporalMap map(o, {});
  // Learn 0 -> 1 and 0 -> 3 (a bifurcation in the cycle 0, 1|3, 2).
  Time t = 0.0;
  for (int pass = 0; pass < 10; ++pass) {
    map.OnEvent(0, t);
    map.OnEvent(pass % 2 == 0 ? 1 : 3, t + 1.0);
    map.OnEvent(2, t + 2.0);
    t += 3.0;
  }
  const EventResult zero = map.OnEvent(0, t);
  ASSERT_TRUE(zero.recognised);
  const ReceptorId source = zero.winner;
  std::vector<const InternalEdge*> outputs;
  for (const std::uint32_t i : map.receptor(source).out)
    outputs.push_back(&map.edge(i));
  ASSERT_GE(outputs.size(), 2u);
  std::vector<DelayLine> before;
  for (const InternalEdge* e : outputs)
    before.push_back(e->line);
  const EventResult one = map.OnEvent(1, t + 1.0);
  ASSERT_TRUE(one.recognised);
  for (std::size_t k = 0; k < outputs.size(); ++k) {
    const InternalEdge& e = map.edge(map.receptor(source).out[k]);
    if (e.target == one.winner)
      continue;
    EXPECT_NEAR(e.line.weight, before[k].weight - before[k].rate * o.c_d * before[k].weight, 1e-12)
        << "sibling edge to receptor " << e.target;
    EXPECT_LT(e.line.weight, before[k].weight);
  }
}

TEST(TemporalMapTest, TimeWarpFollowsATempoChange) {
  MappingOptions o;
  TemporalMap map(o, {});
  Time t = Play(map, kCycle, 20, 1.0);
  const std::size_t receptors = map.receptor_count();
  // Speed up gradually to 0.8 s per event, then hold it.
  Duration interval = 1.0;
  for (int k = 0; k < 300; ++k) {
    interval = std::max(0.8, interval - 0.01);
    const EventResult r = map.OnEvent(kCycle[static_cast<std::size_t>(k) % 10], t);
    EXPECT_TRUE(r.recognised) << "event " << k;
    t += interval;
  }
  // The warp factor carries the change: tau * 0.8 = delay (about 1).
  const Receptor& w = map.receptor(*map.winner());
  EXPECT_NEAR(w.warp, 1.0 / 0.8, 0.05);
  EXPECT_EQ(map.receptor_count(), receptors);
}

// A cycle learned over 50 passes, then one pass in which event 3 comes 0.3 s
// late: the duplicate receptor it creates for event 3 takes over event 3
// while the original receptor of event 4 keeps winning event 4.
struct StalledCycle {
  explicit StalledCycle(bool repair, bool consolidate = false)
      : map(Options(repair, consolidate), {}) {
    t = Play(map, kCycle, 50, 1.0);
    for (const EventId e : kCycle) {
      const EventResult r = map.OnEvent(e, t + (e == 3 ? 0.3 : 0.0));
      if (e == 3)
        duplicate3 = r.winner;
      t += 1.0;
    }
  }
  static MappingOptions Options(bool repair, bool consolidate) {
    MappingOptions o;
    o.context_depth = 0;  // the repairs of the first-order map
    // New edges as narrow as the paper's reading made them (0.5 of the
    // delay): the duplicate's own edges then miss the next pass on time,
    // which is what the repairs are for. With the default's broad new
    // edges (docs/design.md 3g) the duplicate's edge to 4 takes the next
    // pass, and the paper's reading heals alone (300 hits of 300).
    o.sigma0_factor = 0.5;
    o.repair_chains = repair;
    o.consolidate = consolidate;
    return o;
  }
  TemporalMap map;
  Time t = 0.0;
  ReceptorId duplicate3 = 0;
};

TEST(TemporalMapTest, AStalledEventHealsOnlyWithRepairedChains) {
  int hits[2] = {0, 0};
  for (const bool repair : {false, true}) {
    StalledCycle c(repair);
    const Time t = Play(c.map, kCycle, 10, 1.0, c.t);  // a few passes to heal
    for (int pass = 0; pass < 30; ++pass) {
      for (std::size_t k = 0; k < kCycle.size(); ++k)
        hits[repair] += c.map.OnEvent(kCycle[k], t + 10.0 * pass + static_cast<double>(k)).hit;
    }
  }
  // The paper's reading: the duplicate of 3 keeps predicting its own
  // successor, which never comes again; one miss in every pass, for good.
  EXPECT_EQ(hits[false], 270);
  EXPECT_EQ(hits[true], 300);
}

TEST(TemporalMapTest, AStalledEventsDuplicateIsMergedIntoTheOriginal) {
  // Consolidation alone, without repair_chains: at the next pass on time the
  // original receptor of 3 and the duplicate reach alpha_high through the
  // same source; the duplicate goes, its edges combined into the original.
  MappingOptions o;
  o.repair_chains = false;
  TemporalMap map(o, {});
  Time t = Play(map, kCycle, 50, 1.0);
  const ReceptorId original3 = map.ReceptorsOf(3).front();
  ReceptorId duplicate3 = 0;
  for (const EventId e : kCycle) {
    const EventResult r = map.OnEvent(e, t + (e == 3 ? 0.3 : 0.0));
    if (e == 3) {
      ASSERT_TRUE(r.created);
      duplicate3 = r.winner;
    }
    t += 1.0;
  }
  ASSERT_TRUE(map.HasReceptor(duplicate3));
  const std::size_t receptors = map.receptor_count();
  std::size_t merged = 0;
  int hits = 0;
  for (int pass = 0; pass < 30; ++pass) {
    for (const EventId e : kCycle) {
      const EventResult r = map.OnEvent(e, t);
      merged += r.receptors_merged;
      hits += pass >= 2 && r.hit ? 1 : 0;
      t += 1.0;
    }
  }
  EXPECT_FALSE(map.HasReceptor(duplicate3));
  EXPECT_TRUE(map.HasReceptor(original3));
  EXPECT_EQ(map.ReceptorsOf(3), std::vector<ReceptorId>{original3});
  EXPECT_GE(merged, 1u);
  EXPECT_EQ(map.counters().merges, merged);
  EXPECT_LT(map.receptor_count(), receptors);
  EXPECT_EQ(hits, 280);  // every event from the third pass on
}

TEST(TemporalMapTest, RepairLinksThePreviousWinnerIntoTheChainThatRecognised) {
  for (const bool repair : {false, true}) {
    StalledCycle c(repair);
    // The next pass, on time.
    c.map.OnEvent(0, c.t);
    c.map.OnEvent(1, c.t + 1.0);
    c.map.OnEvent(2, c.t + 2.0);
    const EventResult three = c.map.OnEvent(3, c.t + 3.0);
    const EventResult four = c.map.OnEvent(4, c.t + 4.0);
    ASSERT_EQ(three.winner, c.duplicate3);
    ASSERT_TRUE(four.recognised);
    ASSERT_FALSE(four.created);
    const InternalEdge* link = c.map.FindEdge(c.duplicate3, four.winner);
    if (!repair) {
      EXPECT_EQ(link, nullptr);
      EXPECT_EQ(four.edges_created, 0u);
      continue;
    }
    ASSERT_NE(link, nullptr) << "no edge from the previous winner to the winner";
    EXPECT_EQ(four.edges_created, 1u);
    // The observed delay, on the source's time warp, as every new edge (E11).
    EXPECT_NEAR(link->line.delay, c.map.receptor(c.duplicate3).warp * 1.0, 1e-9);
    EXPECT_DOUBLE_EQ(link->line.rate, MappingOptions{}.lambda0);
  }
}

TEST(TemporalMapTest, RepairDecaysTheOutputsOfTheWholeWaveFront) {
  const MappingOptions o;
  for (const bool repair : {false, true}) {
    StalledCycle c(repair);
    c.map.OnEvent(0, c.t);
    c.map.OnEvent(1, c.t + 1.0);
    c.map.OnEvent(2, c.t + 2.0);
    c.map.OnEvent(3, c.t + 3.0);
    // The wave front of event 3: the duplicate (winner) and the original.
    const Receptor& duplicate = c.map.receptor(c.duplicate3);
    ASSERT_GE(duplicate.activity, o.alpha_high);
    ASSERT_EQ(duplicate.out.size(), 1u);
    const DelayLine before = c.map.edge(duplicate.out[0]).line;
    const EventResult four = c.map.OnEvent(4, c.t + 4.0);
    ASSERT_TRUE(four.recognised);
    ASSERT_NE(c.map.edge(duplicate.out[0]).target, four.winner);
    const DelayLine after = c.map.edge(duplicate.out[0]).line;
    if (repair) {
      EXPECT_NEAR(after.weight, before.weight - before.rate * o.c_d * before.weight, 1e-12);
    } else {
      EXPECT_DOUBLE_EQ(after.weight, before.weight);  // not the best edge's source: untouched
    }
  }
}

TEST(TemporalMapTest, GammaAloneNeverReachesAlphaHigh) {
  MappingOptions m;
  FusionOptions f;
  f.c_l = 0.999 * (PhiInverse(m.alpha_high) / m.c_a - m.epsilon);  // the largest valid c_l
  // A receptor with no internal input and many fully active cross edges.
  MapState state;
  state.receptors.resize(1);
  state.receptors[0].event = 3;
  MapState::ModalityState& remote = state.modalities.emplace_back();
  remote.name = "other";
  for (ReceptorId r = 0; r < 20; ++r) {
    remote.receptors.push_back({r, 1.0, 10.0});
    state.cross_edges.push_back({0, r, 0, DelayLine{0.5, 0.1, 0.5, 1.0}});
  }
  for (const int depth : {0, 8}) {
    m.context_depth = depth;
    TemporalMap map(m, f, state);
    EXPECT_NEAR(map.Gamma(0, 10.5), f.c_l * std::tanh(20.0 / f.c_m), 1e-12);
    const EventResult r = map.OnEvent(3, 10.5);
    EXPECT_LT(map.Evaluate(0, 10.5), m.alpha_high);
    EXPECT_FALSE(r.recognised);
    // First-order, the event gets a new receptor; with a context depth, the
    // one it has takes it, as no context tells them apart.
    EXPECT_EQ(r.created, depth == 0);
    EXPECT_EQ(r.consolidated, depth != 0);
  }
}

TEST(TemporalMapTest, CrossEdgesFormFromTheMostActiveRemoteReceptor) {
  TemporalMap map({}, {});
  // A remote modality "A" leads by 0.3 s; learn until the local stream is recognised.
  PlayLeading(map, 40);
  ASSERT_GT(map.cross_edge_count(), 0u);
  EXPECT_EQ(map.modality_names(), std::vector<std::string>{"A"});
  for (std::uint32_t i = 0; i < map.cross_edge_count(); ++i) {
    const CrossEdge& e = map.cross_edge(i);
    // The source is the remote receptor of the same position, 0.3 s earlier.
    EXPECT_EQ(static_cast<EventId>(e.source) - 100, map.receptor(e.target).event);
    EXPECT_NEAR(e.line.delay, 0.3, 1e-6);
  }
  // A cross edge is created once per pair, however often the pair recurs.
  EXPECT_LE(map.cross_edge_count(), map.receptor_count());
}

TEST(TemporalMapTest, ALateActivationStillInformsTheNextEvent) {
  // The remote modality sees each position 1.3 s before the local one, and
  // its activations come 0.5 s late (here: by the order of the calls), each
  // after the local event that followed its date and before the local event
  // it announces. Dated (E16), it is still the most active remote receptor
  // (R_lma) for that event, so the cross edges learn the branch across the
  // network's delay. Taking only activations dated after the last local
  // event would lose it (tried: B's hits at the branch fall to chance,
  // ratem-sim --scenario bifurcation --lag 1.3 --latency 0.5, 0.950 against
  // 0.999).
  TemporalMap map({}, {});
  std::uint64_t state = 12345;
  int hits = 0;
  int predictions = 0;
  EventId previous = -1;
  for (int k = 0; k < 2000; ++k) {
    const auto t = static_cast<Time>(k);
    if (previous >= 0) {
      const EventResult r = map.OnEvent(previous, t + 0.3);
      if (k - 1 >= 500 && ((k - 1) % 10) == 5) {
        predictions += r.predicted ? 1 : 0;
        hits += r.hit ? 1 : 0;
      }
    }
    const EventId e = BranchAt(k, state);
    map.OnRemoteActivation("A", 0, static_cast<ReceptorId>(100 + e), 0.95, t);
    previous = e;
  }
  EXPECT_EQ(predictions, 150);
  EXPECT_GE(hits, 147);
}

TEST(TemporalMapTest, AnOlderActivationLeavesARemoteReceptorAsItIs) {
  TemporalMap map({}, {});
  const Time t = PlayLeading(map, 40);
  ASSERT_GT(map.cross_edge_count(), 0u);
  const ReceptorId source = map.cross_edge(0).source;
  const auto remote_state = [&]() {
    const MapState state = map.ExportState();
    for (const auto& r : state.modalities.at(0).receptors) {
      if (r.id == source)
        return r;
    }
    ADD_FAILURE() << "receptor " << source << " is not exported";
    return MapState::RemoteReceptorState{};
  };
  map.OnRemoteActivation("A", 0, source, 0.9, t);
  // Reordered on the way: an activation sent before the one above comes after it.
  map.OnRemoteActivation("A", 0, source, 0.2, t - 0.2);
  const MapState::RemoteReceptorState kept = remote_state();
  EXPECT_DOUBLE_EQ(kept.last, t);
  EXPECT_DOUBLE_EQ(kept.activity, 0.9);
  // A newer one is news, even one that comes after a later local event: it
  // is dated, and the next events' gamma reads it at its own time.
  map.OnEvent(kCycle[0], t + 0.3);
  map.OnRemoteActivation("A", 0, source, 0.4, t + 0.2);
  EXPECT_DOUBLE_EQ(remote_state().last, t + 0.2);
  EXPECT_DOUBLE_EQ(remote_state().activity, 0.4);
}

TEST(TemporalMapTest, ReorderedDatagramsLeaveTheSameMap) {
  // Two equally active remote receptors in one interval, heard in either
  // order: the later dated is R_lma both times, and the cross edge it makes
  // to the next recognised event is the same.
  TemporalMap in_order({}, {});
  TemporalMap reordered({}, {});
  const Time t = PlayLeading(in_order, 40);
  PlayLeading(reordered, 40);
  in_order.OnRemoteActivation("A", 0, 200, 0.95, t);
  in_order.OnRemoteActivation("A", 0, 201, 0.95, t + 0.1);
  reordered.OnRemoteActivation("A", 0, 201, 0.95, t + 0.1);
  reordered.OnRemoteActivation("A", 0, 200, 0.95, t);
  const std::size_t before = in_order.cross_edge_count();
  ASSERT_TRUE(in_order.OnEvent(kCycle[0], t + 0.3).recognised);
  ASSERT_TRUE(reordered.OnEvent(kCycle[0], t + 0.3).recognised);
  ASSERT_EQ(in_order.cross_edge_count(), before + 1);
  ASSERT_EQ(reordered.cross_edge_count(), in_order.cross_edge_count());
  for (std::uint32_t i = 0; i < in_order.cross_edge_count(); ++i) {
    const CrossEdge& a = in_order.cross_edge(i);
    const CrossEdge& b = reordered.cross_edge(i);
    EXPECT_EQ(a.source, b.source);
    EXPECT_EQ(a.target, b.target);
    EXPECT_DOUBLE_EQ(a.line.delay, b.line.delay);
  }
  EXPECT_EQ(in_order.cross_edge(in_order.cross_edge_count() - 1).source, 201u);
}

TEST(TemporalMapTest, InactiveRemoteReceptorsCreateNoCrossEdges) {
  TemporalMap map({}, {});
  Time t = 0.0;
  for (int k = 0; k < 40; ++k) {
    map.OnRemoteActivation("A", 0, 5, 0.5, t);  // below alpha_high
    map.OnEvent(kCycle[static_cast<std::size_t>(k) % 10], t + 0.3);
    t += 1.0;
  }
  EXPECT_EQ(map.cross_edge_count(), 0u);
}

TEST(TemporalMapTest, CrossSupportDecidesTheBranchOfABifurcation) {
  // Locally 4 -> 5 and 4 -> 10 are equally likely; the remote modality
  // announces the branch 0.3 s before it happens locally.
  TemporalMap map({}, {});
  Time t = 0.0;
  std::uint64_t state = 12345;
  int hits = 0;
  int predictions = 0;
  for (int k = 0; k < 2000; ++k) {
    const EventId e = BranchAt(k, state);
    map.OnRemoteActivation("A", 0, static_cast<ReceptorId>(100 + e), 0.95, t);
    const EventResult r = map.OnEvent(e, t + 0.3);
    if (k >= 500 && (k % 10) == 5) {
      predictions += r.predicted ? 1 : 0;
      hits += r.hit ? 1 : 0;
    }
    t += 1.0;
  }
  EXPECT_EQ(predictions, 150);
  EXPECT_GE(hits, 147);  // the branch is known from the remote modality
}

TEST(TemporalMapTest, RejectsTimeGoingBackwardsAndChangesNothing) {
  TemporalMap map({}, {});
  map.OnEvent(0, 5.0);
  const std::size_t receptors = map.receptor_count();
  EXPECT_THROW(map.OnEvent(1, 4.0), std::invalid_argument);
  EXPECT_THROW(map.OnEvent(1, NAN), std::invalid_argument);
  EXPECT_EQ(map.receptor_count(), receptors);
  EXPECT_THROW(map.OnRemoteActivation("", 0, 1, 0.5, 1.0), std::invalid_argument);
  EXPECT_THROW(map.OnRemoteActivation("A", 0, 1, 1.5, 1.0), std::invalid_argument);
  EXPECT_THROW(map.OnRemoteActivation("A", 0, 1, 0.5, INFINITY), std::invalid_argument);
  EXPECT_TRUE(map.modality_names().empty());
}

TEST(TemporalMapTest, ExportedStateContinuesIdentically) {
  TemporalMap a({}, {});
  Time t = 0.0;
  for (int k = 0; k < 300; ++k) {
    const EventId e = (k * 7 + k / 13) % 10;
    a.OnRemoteActivation("X", 0, static_cast<ReceptorId>(k % 4), 0.9, t);
    a.OnEvent(e, t + 0.2);
    t += 1.0;
  }
  // A pending most active remote receptor (R_lma) must survive the export.
  a.OnRemoteActivation("X", 0, 3, 0.95, t - 0.5);
  TemporalMap b(a.mapping_options(), a.fusion_options(), a.ExportState());
  EXPECT_EQ(b.receptor_count(), a.receptor_count());
  EXPECT_EQ(b.internal_edge_count(), a.internal_edge_count());
  EXPECT_EQ(b.cross_edge_count(), a.cross_edge_count());
  ASSERT_EQ(a.prediction().has_value(), b.prediction().has_value());
  for (int k = 0; k < 100; ++k) {
    a.OnRemoteActivation("X", 0, static_cast<ReceptorId>(k % 4), 0.9, t);
    b.OnRemoteActivation("X", 0, static_cast<ReceptorId>(k % 4), 0.9, t);
    const EventResult ra = a.OnEvent((k * 3) % 10, t + 0.2);
    const EventResult rb = b.OnEvent((k * 3) % 10, t + 0.2);
    EXPECT_EQ(ra.winner, rb.winner);
    EXPECT_EQ(ra.created, rb.created);
    EXPECT_EQ(ra.hit, rb.hit);
    EXPECT_DOUBLE_EQ(ra.activity, rb.activity);
    t += 1.0;
  }
  EXPECT_EQ(b.receptor_count(), a.receptor_count());
  EXPECT_EQ(b.cross_edge_count(), a.cross_edge_count());
}

TEST(TemporalMapTest, InconsistentStateIsRejected) {
  MapState state;
  state.receptors.resize(2);
  state.receptors[1].id = 1;
  state.edges.push_back({0, 5, DelayLine{1.0, 0.1, 0.5, 1.0}});
  EXPECT_THROW(TemporalMap({}, {}, state), std::invalid_argument);
  state.edges[0].target = 1;
  state.edges[0].line.weight = 2.0;
  EXPECT_THROW(TemporalMap({}, {}, state), std::invalid_argument);
  state.edges[0].line.weight = 1.0;
  state.winner = 9;
  EXPECT_THROW(TemporalMap({}, {}, state), std::invalid_argument);
  state.winner = 1;
  EXPECT_NO_THROW(TemporalMap({}, {}, state));
  // A carried prediction's evidence: 0 <= support <= total (3i).
  state.carried = Prediction{1, 0, 2.0, 1.0, 0.1, PredictionSource::kCarried, 3.0, 2.0};
  EXPECT_THROW(TemporalMap({}, {}, state), std::invalid_argument);
  state.carried->total = std::nan("");
  EXPECT_THROW(TemporalMap({}, {}, state), std::invalid_argument);
  state.carried->support = -1.0;
  state.carried->total = 2.0;
  EXPECT_THROW(TemporalMap({}, {}, state), std::invalid_argument);
  state.carried->support = 1.0;
  EXPECT_NO_THROW(TemporalMap({}, {}, state));
}

// Shares of right next events over a noisy first-order stream: 6 events, from
// i to i+1 (0.7), i+2 (0.2) or i+3 (0.1), intervals log-uniform over
// [0.3, 10] s, so that an event's receptors split by timing and each learns
// from few passes, as on the recorded logs (docs/design.md 3e).
struct ForecastShares {
  double forecast = 0.0;    // the standing forecast named the event
  double prediction = 0.0;  // E15's predicted receptor was of the event
  double markov = 0.0;      // the most frequent successor so far, counted per event
  std::size_t receptors = 0;
  bool forecast_is_prediction_event = true;  // at every event
};

ForecastShares NoisyMarkovStream(const MappingOptions& o, unsigned seed) {
  TemporalMap map(o, {});
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<std::vector<int>> counts(6, std::vector<int>(6, 0));
  ForecastShares s;
  int forecast = 0, prediction = 0, markov = 0, scored = 0;
  EventId previous = 0;
  Time t = 0.0;
  for (int i = 0; i < 3000; ++i) {
    EventId event = 0;
    if (i > 0) {
      const double x = u(rng);
      event = (previous + (x < 0.7 ? 1 : x < 0.9 ? 2 : 3)) % 6;
      t += 0.3 * std::pow(10.0 / 0.3, u(rng));
    }
    const EventResult r = map.OnEvent(event, t);
    const EventId expected_forecast = map.prediction() ? map.prediction()->event : -1;
    if (map.forecast().value_or(-1) != expected_forecast)
      s.forecast_is_prediction_event = false;
    if (i >= 1000) {
      ++scored;
      forecast += r.forecast_event == event ? 1 : 0;
      prediction += r.predicted && r.predicted_event == event ? 1 : 0;
      const std::vector<int>& row = counts[static_cast<std::size_t>(previous)];
      markov += std::max_element(row.begin(), row.end()) - row.begin() == event ? 1 : 0;
    }
    if (i > 0)
      ++counts[static_cast<std::size_t>(previous)][static_cast<std::size_t>(event)];
    previous = event;
  }
  s.forecast = static_cast<double>(forecast) / scored;
  s.prediction = static_cast<double>(prediction) / scored;
  s.markov = static_cast<double>(markov) / scored;
  s.receptors = map.receptor_count();
  return s;
}

TEST(ForecastTest, PoolsTheEventsReceptorsWhereTheWinnerHasLittlePractice) {
  // New edges as narrow as the paper's reading made them, so that the
  // intervals (0.3-10 s) split each event's receptors. At the default's broad
  // new edges (docs/design.md 3g) this stream makes 18-29 receptors, E15's
  // prediction names the event as often as the forecast (within 0.011),
  // and there is little left to pool.
  MappingOptions o;
  o.sigma0_factor = 0.5;
  for (const unsigned seed : {1u, 2u, 3u}) {
    const ForecastShares s = NoisyMarkovStream(o, seed);
    std::printf(
        "noisy first-order stream, seed %u: %zu receptors for 6 events; next event right: "
        "forecast %.3f, E15's prediction %.3f, Markov %.3f\n",
        seed, s.receptors, s.forecast, s.prediction, s.markov);
    EXPECT_GT(s.receptors, 12u);  // the events' receptors are split
    EXPECT_GE(s.forecast, s.prediction + 0.02);
    EXPECT_GE(s.forecast, 0.7 * s.markov);
    EXPECT_FALSE(s.forecast_is_prediction_event);
  }
}

TEST(ForecastTest, PracticeZeroIsThePredictedReceptorsEvent) {
  MappingOptions o;
  o.forecast_practice = 0;
  const ForecastShares s = NoisyMarkovStream(o, 1);
  EXPECT_TRUE(s.forecast_is_prediction_event);
  EXPECT_DOUBLE_EQ(s.forecast, s.prediction);
}

TEST(ForecastTest, PracticeIsValidated) {
  for (const int bad : {-1, 65}) {
    MappingOptions o;
    o.forecast_practice = bad;
    EXPECT_THROW(TemporalMap(o, {}), std::exception) << bad;
  }
}

// Every prediction says where it came from (docs/design.md 3f): on a known
// cycle the winner's own output edge names the next receptor.
TEST(PredictionSourceTest, AKnownCycleIsPredictedByTheWinner) {
  TemporalMap map({}, {});
  Time t = Play(map, kCycle, 3, 1.0);
  for (const EventId e : kCycle) {
    ASSERT_TRUE(map.prediction().has_value());
    EXPECT_EQ(map.prediction()->source, PredictionSource::kWinner);
    const EventResult r = map.OnEvent(e, t);
    EXPECT_TRUE(r.predicted);
    EXPECT_EQ(r.predicted_source, PredictionSource::kWinner) << "event " << e;
    t += 1.0;
  }
  EXPECT_EQ(PredictionSourceName(PredictionSource::kWinner), "winner");
  EXPECT_EQ(PredictionSourceName(PredictionSource::kCarried), "carried");
}

// An unexpected event in between makes a receptor that names no successor:
// the earlier prediction, still in time, is carried, and says so; it is
// fulfilled when its event comes on time.
TEST(PredictionSourceTest, AnUnexpectedEventCarriesThePredictionAndSaysSo) {
  TemporalMap map({}, {});
  const Time t = Play(map, kCycle, 5, 1.0);
  ASSERT_TRUE(map.prediction().has_value());
  const Prediction before = *map.prediction();
  EXPECT_EQ(before.event, 0);
  EXPECT_EQ(before.source, PredictionSource::kWinner);

  const EventResult novel = map.OnEvent(42, t - 0.5);
  EXPECT_TRUE(novel.created);
  EXPECT_FALSE(novel.hit);
  EXPECT_EQ(novel.predicted_source, PredictionSource::kWinner);
  ASSERT_TRUE(map.prediction().has_value());
  EXPECT_EQ(map.prediction()->source, PredictionSource::kCarried);
  EXPECT_EQ(map.prediction()->receptor, before.receptor);
  EXPECT_NEAR(map.prediction()->expected, before.expected, 1e-12);
  // The unexpected event counts against it (docs/design.md 3i).
  EXPECT_EQ(map.prediction()->support, before.support);
  EXPECT_EQ(map.prediction()->total, before.total + 1.0);
  EXPECT_LT(EvidenceShare(*map.prediction()), EvidenceShare(before));
  EXPECT_GT(EvidenceShare(*map.prediction()), 0.0);

  const EventResult on_time = map.OnEvent(0, t);
  EXPECT_TRUE(on_time.predicted);
  EXPECT_EQ(on_time.predicted_source, PredictionSource::kCarried);
  EXPECT_EQ(on_time.predicted_event, 0);
  EXPECT_TRUE(on_time.hit);
  ASSERT_TRUE(map.prediction().has_value());
  EXPECT_EQ(map.prediction()->source, PredictionSource::kWinner);
}

// An unexpected event after the standing prediction's expected time carries
// nothing, even within the edge's tolerance: that prediction is already
// late, and on ratem-world the tolerance of an unpractised edge (2 x its
// delay, docs/design.md 3g) would carry guesses that are right 7-10 % of the
// time for seconds.
TEST(PredictionSourceTest, AnUnexpectedEventAfterThePredictedTimeCarriesNothing) {
  TemporalMap map({}, {});
  const Time t = Play(map, kCycle, 5, 1.0);
  ASSERT_TRUE(map.prediction().has_value());
  const Prediction before = *map.prediction();
  ASSERT_NEAR(before.expected, t, 1e-9);
  ASSERT_GT(before.tolerance, 0.05);
  const EventResult late = map.OnEvent(42, t + 0.05);
  EXPECT_TRUE(late.created);
  EXPECT_EQ(late.predicted_source, PredictionSource::kWinner);
  EXPECT_FALSE(map.prediction().has_value());
}

// A prediction's confidence is the share of its source's transitions that
// went where it says (docs/design.md 3i): E12's count on the predicting edge
// + 1, over the same on all the source's output edges + 1 for a successor
// not seen yet.
TEST(ConfidenceTest, AKnownTransitionGainsConfidenceWithPractice) {
  TemporalMap map({}, {});
  Time t = Play(map, kCycle, 2, 1.0);
  std::vector<double> seen;
  for (int pass = 0; pass < 12; ++pass) {
    ASSERT_TRUE(map.prediction().has_value());
    const Prediction& p = *map.prediction();
    // One successor: support = n + 1 of total = n + 2, for a whole count n.
    EXPECT_EQ(p.total, p.support + 1.0);
    EXPECT_EQ(p.support, std::round(p.support));
    EXPECT_DOUBLE_EQ(EvidenceShare(p), p.support / p.total);
    // Every prediction of the cycle came true: the record lifts the share.
    EXPECT_GT(p.confidence, EvidenceShare(p));
    EXPECT_LE(p.confidence, 1.0);
    seen.push_back(EvidenceShare(p));
    t = Play(map, kCycle, 1, 1.0, t);
  }
  for (std::size_t i = 1; i < seen.size(); ++i)
    EXPECT_GT(seen[i], seen[i - 1]) << "pass " << i;
  EXPECT_GE(seen.back(), 0.9);
  EXPECT_EQ(EvidenceShare(Prediction{}), 0.0);
}

// Where the stream branches at random, the confidence says so, and it is
// about as often right as it says, while the rest of the cycle is sure.
TEST(ConfidenceTest, ARandomBranchIsAsSureAsItIsRight) {
  TemporalMap map({}, {});
  std::mt19937 rng(3);
  std::bernoulli_distribution coin(0.5);
  Time t = 0.0;
  double branch_confidence = 0.0, rest_confidence = 0.0;
  int branch_predictions = 0, branch_hits = 0, rest_predictions = 0, rest_hits = 0;
  for (int pass = 0; pass < 300; ++pass) {
    for (EventId e : kCycle) {
      if (e == 5 && coin(rng))
        e = 10;
      const EventResult r = map.OnEvent(e, t);
      t += 1.0;
      if (pass < 100 || !r.predicted)
        continue;
      const bool branch = e == 5 || e == 10;
      (branch ? branch_confidence : rest_confidence) += r.predicted_confidence;
      (branch ? branch_predictions : rest_predictions) += 1;
      (branch ? branch_hits : rest_hits) += r.hit ? 1 : 0;
    }
  }
  ASSERT_GT(branch_predictions, 150);
  ASSERT_GT(rest_predictions, 1500);
  const double branch_share = static_cast<double>(branch_hits) / branch_predictions;
  const double rest_share = static_cast<double>(rest_hits) / rest_predictions;
  branch_confidence /= branch_predictions;
  rest_confidence /= rest_predictions;
  std::printf("branch: confidence %.3f, right %.3f; rest: confidence %.3f, right %.3f\n",
              branch_confidence, branch_share, rest_confidence, rest_share);
  EXPECT_LT(branch_confidence, 0.6);
  EXPECT_GT(rest_confidence, 0.8);
  EXPECT_NEAR(branch_confidence, branch_share, 0.15);
  EXPECT_NEAR(rest_confidence, rest_share, 0.15);
}

// The published confidence learns how often predictions of each evidence
// share come true (docs/design.md 3i). Two maps see 400 new events once; then
// one sees them again in order, the other every second one. Each prediction
// rests on an edge seen once (share 1/2): the first map's all come true, the
// second's never.
TEST(CalibrationTest, ThePublishedConfidenceLearnsHowOftenAShareComesTrue) {
  TemporalMap again({}, {}), skipping({}, {});
  Time t = 0.0;
  for (EventId e = 0; e < 400; ++e, t += 1.0) {
    again.OnEvent(e, t);
    skipping.OnEvent(e, t);
  }
  int again_hits = 0, again_predictions = 0, skipping_hits = 0, skipping_predictions = 0;
  for (EventId e = 0; e < 400; ++e, t += 1.0) {
    const EventResult a = again.OnEvent(e, t);
    again_predictions += a.predicted ? 1 : 0;
    again_hits += a.hit ? 1 : 0;
    if (e % 2 == 0) {
      const EventResult s = skipping.OnEvent(e, t);
      skipping_predictions += s.predicted ? 1 : 0;
      skipping_hits += s.hit ? 1 : 0;
    }
  }
  ASSERT_GT(again_predictions, 300);
  EXPECT_GE(again_hits, again_predictions - 5);
  ASSERT_GT(skipping_predictions, 150);
  EXPECT_LE(skipping_hits, 5);
  ASSERT_TRUE(again.prediction().has_value());
  ASSERT_TRUE(skipping.prediction().has_value());
  EXPECT_DOUBLE_EQ(EvidenceShare(*again.prediction()), 0.5);
  EXPECT_DOUBLE_EQ(EvidenceShare(*skipping.prediction()), 0.5);
  EXPECT_GT(again.prediction()->confidence, 0.9);
  EXPECT_LT(skipping.prediction()->confidence, 0.1);
}

// The record is ten bins whose counts halve at kCalibrationCap; it is part of
// the exported state, and a state that breaks its bounds is refused.
TEST(CalibrationTest, TheRecordIsBoundedAndExported) {
  TemporalMap map({}, {});
  const Time t = Play(map, kCycle, 400, 1.0);
  MapState state = map.ExportState();
  ASSERT_EQ(state.calibration.size(), kCalibrationBins);
  double predictions = 0.0;
  for (const CalibrationBin& b : state.calibration) {
    EXPECT_LT(b.predictions, kCalibrationCap);
    EXPECT_LE(b.hits, b.predictions);
    predictions += b.predictions;
  }
  // 4 000 events, every one after the first pass predicted: the counts were halved.
  EXPECT_GT(predictions, 0.0);
  EXPECT_LT(predictions, 3900.0);
  TemporalMap restored(map.mapping_options(), map.fusion_options(), state);
  ASSERT_TRUE(restored.prediction().has_value());
  EXPECT_EQ(restored.prediction()->confidence, map.prediction()->confidence);
  const EventResult a = map.OnEvent(0, t);
  const EventResult b = restored.OnEvent(0, t);
  EXPECT_EQ(a.predicted_confidence, b.predicted_confidence);

  for (const auto& bad :
       {CalibrationBin{-1.0, 0.0}, CalibrationBin{2.0, 3.0}, CalibrationBin{kCalibrationCap, 1.0},
        CalibrationBin{std::nan(""), 0.0}}) {
    MapState broken = state;
    broken.calibration[2] = bad;
    EXPECT_THROW(TemporalMap({}, {}, broken), std::invalid_argument);
  }
  MapState short_record = state;
  short_record.calibration.resize(3);
  EXPECT_THROW(TemporalMap({}, {}, short_record), std::invalid_argument);
  MapState no_record = state;
  no_record.calibration.clear();
  EXPECT_NO_THROW(TemporalMap({}, {}, no_record));
}

TEST(MapStateTest, ClearWavesDropsTheWavesAndKeepsTheStructure) {
  TemporalMap map({}, {});
  PlayLeading(map, 40);
  const MapState learned = map.ExportState();
  ASSERT_FALSE(learned.receptors.empty());
  ASSERT_FALSE(learned.modalities.empty());
  ASSERT_TRUE(learned.winner.has_value());
  ASSERT_TRUE(learned.last_event_time.has_value());
  MapState state = learned;
  state.ClearWaves();
  ASSERT_EQ(state.receptors.size(), learned.receptors.size());
  for (std::size_t i = 0; i < state.receptors.size(); ++i) {
    EXPECT_EQ(state.receptors[i].id, learned.receptors[i].id);
    EXPECT_EQ(state.receptors[i].warp, learned.receptors[i].warp);
    EXPECT_EQ(state.receptors[i].used, learned.receptors[i].used);
    EXPECT_FALSE(state.receptors[i].last.has_value());
    EXPECT_EQ(state.receptors[i].activity, 0.0);
  }
  ASSERT_EQ(state.modalities.size(), learned.modalities.size());
  for (const MapState::ModalityState& m : state.modalities) {
    EXPECT_TRUE(m.receptors.empty());
    EXPECT_FALSE(m.most_active.has_value());
  }
  EXPECT_FALSE(state.winner.has_value());
  EXPECT_FALSE(state.last_created.has_value());
  EXPECT_TRUE(state.previous_high.empty());
  EXPECT_FALSE(state.last_event_time.has_value());
  EXPECT_FALSE(state.carried.has_value());
  EXPECT_EQ(state.edges.size(), learned.edges.size());
  EXPECT_EQ(state.cross_edges.size(), learned.cross_edges.size());
  EXPECT_EQ(state.history, learned.history);
  EXPECT_EQ(state.next_id, learned.next_id);
  EXPECT_EQ(state.clock, learned.clock);
  // The cleared state restores, with its structure and no prediction.
  const TemporalMap restored({}, {}, state);
  EXPECT_EQ(restored.receptor_count(), map.receptor_count());
  EXPECT_EQ(restored.internal_edge_count(), map.internal_edge_count());
  EXPECT_EQ(restored.cross_edge_count(), map.cross_edge_count());
  EXPECT_FALSE(restored.winner().has_value());
  EXPECT_FALSE(restored.prediction().has_value());
}

TEST(TemporalMapTest, ACopyAndAMoveContinueAsTheOriginal) {
  TemporalMap map({}, {});
  const Time t = PlayLeading(map, 30);
  TemporalMap copy = map;
  TemporalMap moved_from = map;
  TemporalMap moved = std::move(moved_from);
  for (TemporalMap* m : {&map, &copy, &moved})
    Play(*m, kCycle, 2, 1.0, t);
  const MapState a = map.ExportState();
  for (const TemporalMap* m : {&copy, &moved}) {
    const MapState b = m->ExportState();
    EXPECT_EQ(b.receptors.size(), a.receptors.size());
    EXPECT_EQ(b.edges.size(), a.edges.size());
    EXPECT_EQ(b.history, a.history);
    EXPECT_EQ(b.clock, a.clock);
  }
}

}  // namespace
}  // namespace ratem::mapping
