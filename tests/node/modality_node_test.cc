#include "node/modality_node.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "common/options_error.h"

namespace ratem::node {
namespace {

NodeOptions Options(const std::string& name) {
  NodeOptions o;
  o.name = name;
  o.clustering.precision = 0.5;
  // Rank-based adaptation (10) drags the second-ranked cell towards the
  // sample by exp(-1/lambda) * alpha; the places here are 5 apart, so keep
  // that small.
  o.clustering.lambda = 0.2;
  return o;
}

TEST(ModalityNodeTest, InvalidNamesAndOptionsAreRejectedByName) {
  for (const std::string& bad :
       std::vector<std::string>{"", "has space", "a/b", std::string(33, 'x')}) {
    try {
      ModalityNode n(Options(bad));
      ADD_FAILURE() << "accepted name '" << bad << "'";
    } catch (const OptionsError& e) {
      EXPECT_EQ(e.parameter(), "node.name");
    }
  }
  NodeOptions o = Options("laser");
  o.h_window = 0;
  EXPECT_THROW(ModalityNode{o}, OptionsError);
  o = Options("laser");
  o.mapping.c_a = 0.5;
  try {
    ModalityNode n(o);
    FAIL();
  } catch (const OptionsError& e) {
    EXPECT_EQ(e.parameter(), "mapping.c_a");
  }
  o = Options("laser");
  o.clustering.precision = -1.0;
  try {
    ModalityNode n(o);
    FAIL();
  } catch (const OptionsError& e) {
    EXPECT_EQ(e.parameter(), "clustering.precision");
  }
}

TEST(ModalityNodeTest, SamplesBecomeEventsOnlyOnClusterTransitions) {
  ModalityNode n(Options("sonar"));
  const Eigen::Vector2d a(0.0, 0.0), b(5.0, 0.0), c(0.0, 5.0);
  Time t = 0.0;
  std::size_t events = 0;
  // Dwell a few samples at each of three places, in a cycle.
  for (int pass = 0; pass < 30; ++pass) {
    for (const Eigen::Vector2d& place : {a, b, c}) {
      for (int k = 0; k < 4; ++k) {
        const auto out = n.OnSample(place + Eigen::Vector2d(0.01 * k, 0.0), t).step;
        if (out) {
          ++events;
          EXPECT_EQ(k, 0) << "an event without a transition";
          EXPECT_EQ(out->activation.time, t);
          EXPECT_EQ(out->activation.receptor, out->result.winner);
        }
        t += 0.25;
      }
    }
  }
  EXPECT_EQ(events, 90u);
  const NodeStatus s = n.status();
  EXPECT_EQ(s.samples, 360u);
  EXPECT_EQ(s.events, 90u);
  EXPECT_EQ(s.cells, 3u);
  EXPECT_LE(s.receptors, 5u);
  EXPECT_TRUE(s.recognised_now);
  EXPECT_GT(s.h, 0.9);
}

TEST(ModalityNodeTest, BadSamplesChangeNothing) {
  ModalityNode n(Options("laser"));
  n.OnSample(Eigen::Vector3d(1, 2, 3), 1.0);
  EXPECT_THROW(n.OnSample(Eigen::Vector2d(1, 2), 2.0), std::invalid_argument);
  EXPECT_THROW(n.OnSample(Eigen::Vector3d(1, NAN, 3), 2.0), std::invalid_argument);
  EXPECT_THROW(n.OnSample(Eigen::Vector3d(9, 9, 9), 0.5), std::invalid_argument);
  EXPECT_THROW(n.OnEvent(-1, 3.0), std::invalid_argument);
  EXPECT_EQ(n.status().samples, 1u);
  EXPECT_EQ(n.status().cells, 1u);
  EXPECT_EQ(n.status().events, 1u);
}

TEST(ModalityNodeTest, RemoteActivationsFromItselfAreRejected) {
  ModalityNode n(Options("laser"));
  EXPECT_THROW(n.OnRemoteActivation("laser", 0, 1, 0.9, 1.0), std::invalid_argument);
  n.OnRemoteActivation("sonar", 0, 1, 0.9, 1.0);
  EXPECT_EQ(n.status().remote_activations, 1u);
  EXPECT_EQ(n.map().modality_names(), std::vector<std::string>{"sonar"});
}

TEST(ModalityNodeTest, WarmupIsNotScored) {
  NodeOptions o = Options("ext");
  o.warmup = 25;
  ModalityNode n(o);
  for (int k = 0; k < 100; ++k)
    n.OnEvent(k % 5, k * 1.0);
  const NodeStatus s = n.status();
  EXPECT_EQ(s.events, 100u);
  EXPECT_EQ(s.scored_events, 75u);
  EXPECT_EQ(s.predictions, 75u);
  EXPECT_EQ(s.hits, 75u);
}

TEST(ModalityNodeTest, ReceptorsOfDeletedCellsGoWithThem) {
  NodeOptions o = Options("laser");
  o.clustering.max_cells = 16;
  ModalityNode n(o);
  // A walk through ever new places, with returns to a few old ones: the
  // budget evicts cells, and their receptors must leave the map.
  Time t = 0.0;
  std::uint64_t state = 7;
  for (int k = 0; k < 2000; ++k) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    const int place = (state >> 33) % 4 == 0 ? static_cast<int>((state >> 40) % 4) : k;
    n.OnSample(Eigen::Vector2d(5.0 * place, 0.0), t);
    t += 0.5;
    for (const mapping::ReceptorId id : n.map().ReceptorIds()) {
      const auto event = static_cast<clustering::CellId>(n.map().receptor(id).event);
      ASSERT_TRUE(n.clustering().HasCell(event))
          << "receptor " << id << " of deleted cell " << event << " at sample " << k;
    }
  }
  const NodeStatus s = n.status();
  EXPECT_GT(s.cells_removed, 100u);
  EXPECT_LE(s.cells, 16u);
  EXPECT_GT(s.map.receptors_removed, 100u);
}

TEST(ModalityNodeTest, StatusCountsCoverageAndEventAccuracy) {
  NodeOptions o = Options("laser");
  o.warmup = 10;
  ModalityNode n(o);
  Time t = 0.0;
  for (int k = 0; k < 200; ++k) {
    n.OnEvent(k % 5, t);
    t += 1.0;
  }
  const NodeStatus s = n.status();
  EXPECT_EQ(s.scored_events, 190u);
  EXPECT_EQ(s.predictions, 190u);
  EXPECT_EQ(s.event_hits, 190u);
  // On a cycle every scored prediction is the winner's own edge, and hits.
  const auto winner = static_cast<std::size_t>(mapping::PredictionSource::kWinner);
  EXPECT_EQ(s.by_source[winner].predictions, 190u);
  EXPECT_EQ(s.by_source[winner].hits, s.hits);
  for (std::size_t i = 0; i < s.by_source.size(); ++i) {
    if (i != winner) {
      EXPECT_EQ(s.by_source[i].predictions, 0u) << i;
    }
  }
  EXPECT_DOUBLE_EQ(s.coverage(), 1.0);
  EXPECT_DOUBLE_EQ(s.event_accuracy(), 1.0);
  EXPECT_DOUBLE_EQ(s.hit_rate(), 1.0);
  // A stream of new events: nothing can be predicted.
  ModalityNode fresh(o);
  for (int k = 0; k < 100; ++k)
    fresh.OnEvent(1000 + k, 100.0 + k);
  EXPECT_EQ(fresh.status().scored_events, 90u);
  EXPECT_DOUBLE_EQ(fresh.status().coverage(), 0.0);
  EXPECT_DOUBLE_EQ(fresh.status().event_accuracy(), 0.0);
}

TEST(ModalityNodeTest, APeerThatLeftKeepsItsCrossEdgesWithoutWaves) {
  ModalityNode n(Options("laser"));
  Time t = 0.0;
  for (int k = 0; k < 100; ++k) {
    n.OnRemoteActivation("sonar", 42, static_cast<mapping::ReceptorId>(k % 5), 0.95, t);
    n.OnEvent(k % 5, t + 0.3);
    t += 1.0;
  }
  const std::size_t cross = n.map().cross_edge_count();
  ASSERT_GT(cross, 0u);
  n.OnPeerLeft("sonar");
  EXPECT_EQ(n.map().cross_edge_count(), cross);
  // No wave from it any more: no cross support anywhere.
  for (const mapping::ReceptorId id : n.map().ReceptorIds())
    EXPECT_DOUBLE_EQ(n.map().Gamma(id, t + 0.3), 0.0) << id;
  // The same peer with a new map: the cross edges from its old map go.
  n.OnRemoteActivation("sonar", 43, 0, 0.95, t);
  EXPECT_EQ(n.map().cross_edge_count(), 0u);
  EXPECT_GE(n.status().map.edges_removed, cross);
}

// Under clustering.precision = "auto" the samples that choose p make their
// events when it is chosen, dated as they came: the node then holds the map
// a node at that fixed p would hold.
TEST(ModalityNodeTest, TheSamplesThatChooseThePrecisionMakeTheirEventsWhenItIsChosen) {
  NodeOptions automatic = Options("laser");
  automatic.clustering.precision_auto = true;
  automatic.clustering.auto_samples = 31;
  const Eigen::Vector2d places[] = {{0, 0}, {5, 0}, {5, 5}, {0, 5}};
  std::vector<Eigen::VectorXd> samples;
  std::vector<Time> times;
  for (int i = 0; i < 240; ++i) {
    // Three samples per place, 0.1 apart: steps of 0.1 and about 5.
    samples.push_back(places[(i / 3) % 4] + Eigen::Vector2d(0.1 * (i % 3), 0.0));
    times.push_back(0.5 * i);
  }
  ModalityNode n(automatic);
  std::size_t replayed = 0;
  for (int i = 0; i < 30; ++i) {
    const SampleOutput out = n.OnSample(samples[i], times[i]);
    EXPECT_TRUE(out.calibrating);
    EXPECT_FALSE(out.step.has_value());
  }
  EXPECT_EQ(n.calibrating_samples(), 30u);
  EXPECT_EQ(n.status().precision, 0.0);
  EXPECT_EQ(n.status().events, 0u);
  const SampleOutput chosen = n.OnSample(samples[30], times[30]);
  ASSERT_TRUE(chosen.precision_chosen);
  EXPECT_EQ(n.calibrating_samples(), 0u);
  // The mean of the larger half of the 30 steps: the 10 between places
  // (4.8 to 5.2) and 5 of 0.1.
  std::vector<double> steps;
  for (int i = 1; i <= 30; ++i)
    steps.push_back((samples[i] - samples[i - 1]).norm());
  std::sort(steps.begin(), steps.end());
  EXPECT_NEAR(n.status().precision, std::accumulate(steps.begin() + 15, steps.end(), 0.0) / 15,
              1e-12);
  EXPECT_NEAR(n.status().precision, 3.35, 0.1);
  for (const auto& [index, step] : chosen.replayed) {
    EXPECT_EQ(step.activation.time, times[index]) << index;
    EXPECT_EQ(index % 3, 0u) << "an event without a transition";
    ++replayed;
  }
  EXPECT_EQ(replayed, 10u);  // the first cell at sample 0, then a place at 3, 6, ..., 27
  EXPECT_TRUE(chosen.step.has_value());  // sample 30 comes to a place

  NodeOptions fixed = Options("laser");
  fixed.clustering.precision = n.status().precision;
  ModalityNode reference(fixed);
  for (int i = 0; i < 31; ++i)
    reference.OnSample(samples[i], times[i]);
  EXPECT_EQ(n.status().events, reference.status().events);
  for (int i = 31; i < 240; ++i) {
    const auto a = n.OnSample(samples[i], times[i]).step;
    const auto b = reference.OnSample(samples[i], times[i]).step;
    ASSERT_EQ(a.has_value(), b.has_value()) << i;
    if (a) {
      EXPECT_EQ(a->result.winner, b->result.winner) << i;
      EXPECT_EQ(a->result.hit, b->result.hit) << i;
    }
  }
  EXPECT_EQ(n.status().receptors, reference.status().receptors);
  EXPECT_GT(n.status().hits, 0u);
  // A calibration sample dated before the last one is refused.
  ModalityNode late(automatic);
  late.OnSample(samples[0], 10.0);
  EXPECT_THROW(late.OnSample(samples[1], 9.0), std::invalid_argument);
  EXPECT_EQ(late.calibrating_samples(), 1u);
}

// A stream that ends before auto_samples samples came (a short log):
// FinishCalibration chooses p from what came and makes their events, dated as
// they came, exactly as a node whose auto_samples is that count would have at
// its last sample; then the node goes on as that one does.
TEST(ModalityNodeTest, AStreamThatEndsWhileChoosingThePrecisionChoosesItFromWhatCame) {
  NodeOptions automatic = Options("laser");
  automatic.clustering.precision_auto = true;
  automatic.clustering.auto_samples = 300;
  NodeOptions exactly = automatic;
  exactly.clustering.auto_samples = 40;
  const Eigen::Vector2d places[] = {{0, 0}, {5, 0}, {5, 5}, {0, 5}};
  std::vector<Eigen::VectorXd> samples;
  for (int i = 0; i < 100; ++i)
    samples.push_back(places[(i / 3) % 4] + Eigen::Vector2d(0.1 * (i % 3), 0.0));
  ModalityNode n(automatic);
  ModalityNode reference(exactly);
  // Nothing to choose from yet: nothing happens.
  EXPECT_TRUE(n.FinishCalibration().calibrating);
  SampleOutput at_40;
  for (int i = 0; i < 40; ++i) {
    EXPECT_TRUE(n.OnSample(samples[i], 0.5 * i).calibrating);
    at_40 = reference.OnSample(samples[i], 0.5 * i);
  }
  ASSERT_TRUE(at_40.precision_chosen);
  const SampleOutput finished = n.FinishCalibration();
  ASSERT_TRUE(finished.precision_chosen);
  EXPECT_FALSE(finished.calibrating);
  EXPECT_EQ(n.calibrating_samples(), 0u);
  EXPECT_EQ(n.status().precision, reference.status().precision);
  ASSERT_EQ(finished.replayed.size(), at_40.replayed.size());
  for (std::size_t k = 0; k < finished.replayed.size(); ++k) {
    EXPECT_EQ(finished.replayed[k].first, at_40.replayed[k].first);
    EXPECT_EQ(finished.replayed[k].second.activation.time, 0.5 * finished.replayed[k].first);
    EXPECT_EQ(finished.replayed[k].second.result.winner, at_40.replayed[k].second.result.winner);
  }
  ASSERT_EQ(finished.step.has_value(), at_40.step.has_value());
  EXPECT_EQ(n.status().events, reference.status().events);
  EXPECT_GT(n.status().events, 10u);
  // Chosen once: a second call does nothing, and the node goes on.
  const SampleOutput again = n.FinishCalibration();
  EXPECT_FALSE(again.calibrating);
  EXPECT_FALSE(again.precision_chosen);
  EXPECT_TRUE(again.replayed.empty());
  for (int i = 40; i < 100; ++i) {
    const auto a = n.OnSample(samples[i], 0.5 * i).step;
    const auto b = reference.OnSample(samples[i], 0.5 * i).step;
    ASSERT_EQ(a.has_value(), b.has_value()) << i;
    if (a) {
      EXPECT_EQ(a->result.winner, b->result.winner) << i;
    }
  }
  // One sample, or samples all alike, choose nothing.
  ModalityNode one(automatic);
  one.OnSample(samples[0], 0.0);
  EXPECT_TRUE(one.FinishCalibration().calibrating);
  EXPECT_EQ(one.status().precision, 0.0);
  ModalityNode standing(automatic);
  for (int i = 0; i < 5; ++i)
    standing.OnSample(samples[0], 0.5 * i);
  EXPECT_TRUE(standing.FinishCalibration().calibrating);
  EXPECT_EQ(standing.status().events, 0u);
}

}  // namespace
}  // namespace ratem::node
