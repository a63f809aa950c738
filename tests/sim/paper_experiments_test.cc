// The paper's simulated experiments (section 5-1), over several seeds, in
// virtual time. Each test prints the paper's figure next to ours.

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "sim/scenario.h"
#include "sim/simulator.h"

namespace ratem::sim {
namespace {

std::vector<ModalityReport> RunScenario(const std::string& scenario, std::uint64_t seed,
                                        std::size_t warmup) {
  ScenarioOptions s;
  s.scenario = scenario;
  s.seed = seed;
  s.events = 3000;
  SimOptions o;
  o.node.warmup = warmup;
  return RunSimulation(o, MakeScenario(s));
}

void Print(const std::string& scenario, std::uint64_t seed, const ModalityReport& r,
           const char* paper) {
  std::printf(
      "%-12s seed %llu  %s: hits/predictions %.4f (%llu/%llu)  receptors %zu  "
      "cross %zu   paper: %s\n",
      scenario.c_str(), static_cast<unsigned long long>(seed), r.name.c_str(), r.hit_rate,
      static_cast<unsigned long long>(r.status.hits),
      static_cast<unsigned long long>(r.status.predictions), r.status.receptors,
      r.status.cross_edges, paper);
}

constexpr std::uint64_t kSeeds[] = {1, 2, 3, 4, 5};

TEST(PaperExperimentsTest, RandomSequencePredictsAtChanceLevel) {
  for (const std::uint64_t seed : kSeeds) {
    const auto reports = RunScenario("random", seed, 1000);
    ASSERT_EQ(reports.size(), 1u);
    const ModalityReport& a = reports[0];
    Print("random", seed, a, "about 10 %");
    EXPECT_GT(a.status.predictions, 1000u);
    EXPECT_GE(a.hit_rate, 0.05) << "seed " << seed;
    EXPECT_LE(a.hit_rate, 0.15) << "seed " << seed;
  }
}

TEST(PaperExperimentsTest, PredictableSequenceIsPredictedAlmostAlways) {
  for (const std::uint64_t seed : kSeeds) {
    const auto reports = RunScenario("predictable", seed, 30);
    ASSERT_EQ(reports.size(), 1u);
    const ModalityReport& a = reports[0];
    Print("predictable", seed, a, "approaching 100 % quickly");
    EXPECT_EQ(a.status.scored_events, 2970u);
    EXPECT_GE(a.hit_rate, 0.98) << "seed " << seed;
    EXPECT_LE(a.status.receptors, 15u) << "seed " << seed;
  }
}

TEST(PaperExperimentsTest, BifurcationLeadingGuessesLaggingKnows) {
  for (const std::uint64_t seed : kSeeds) {
    const auto reports = RunScenario("bifurcation", seed, 500);
    ASSERT_EQ(reports.size(), 2u);
    const ModalityReport& a = reports[0];
    const ModalityReport& b = reports[1];
    ASSERT_EQ(a.name, "A");
    ASSERT_EQ(b.name, "B");
    Print("bifurcation", seed, a, "95 % (leading)");
    Print("bifurcation", seed, b, "100 % (lagging)");
    EXPECT_GE(a.hit_rate, 0.92) << "seed " << seed;
    EXPECT_LE(a.hit_rate, 0.97) << "seed " << seed;
    EXPECT_GE(b.hit_rate, 0.98) << "seed " << seed;
    EXPECT_GT(b.status.cross_edges, 0u);
  }
}

TEST(PaperExperimentsTest, WithoutTheLeadingModalityTheLaggingOneGuessesToo) {
  // The control of the bifurcation experiment: B alone, no cross edges.
  ScenarioOptions s;
  s.scenario = "bifurcation";
  s.seed = 1;
  EventStream stream = MakeScenario(s);
  EventStream only_b;
  only_b.modalities = {"B"};
  for (const TimedEvent& e : stream.events) {
    if (e.modality == 1)
      only_b.events.push_back({e.t, 0, e.event});
  }
  SimOptions o;
  o.node.warmup = 500;
  const auto reports = RunSimulation(o, only_b);
  Print("bifurcation", 1, reports[0], "(B without A: must guess like A)");
  EXPECT_LE(reports[0].hit_rate, 0.97);
  EXPECT_EQ(reports[0].status.cross_edges, 0u);
}

TEST(PaperExperimentsTest, SimulationIsDeterministicForASeed) {
  const auto first = RunScenario("bifurcation", 7, 0);
  const auto second = RunScenario("bifurcation", 7, 0);
  const auto other = RunScenario("bifurcation", 8, 0);
  ASSERT_EQ(first.size(), second.size());
  for (std::size_t i = 0; i < first.size(); ++i) {
    EXPECT_EQ(first[i].status.hits, second[i].status.hits);
    EXPECT_EQ(first[i].status.receptors, second[i].status.receptors);
    EXPECT_DOUBLE_EQ(first[i].status.h, second[i].status.h);
  }
  EXPECT_NE(first[0].status.hits, other[0].status.hits);
}

}  // namespace
}  // namespace ratem::sim
