#include "node/modality_node.h"

#include <gtest/gtest.h>

#include <stdexcept>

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
        const auto out = n.OnSample(place + Eigen::Vector2d(0.01 * k, 0.0), t);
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

}  // namespace
}  // namespace ratem::node
