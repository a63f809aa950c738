// The paper's robustness claims (section 7) on a learned cycle: tempo
// changes, superimposed unknown events and missing events.

#include <gtest/gtest.h>

#include <cstdio>
#include <vector>

#include "sim/scenario.h"
#include "sim/simulator.h"

namespace ratem::sim {
namespace {

constexpr std::size_t kLearned = 500;  // events of the plain cycle before the perturbation

struct PerturbedRun {
  std::vector<ModalityReport> reports;
  std::vector<TraceRow> trace;
};

PerturbedRun Perturbed(std::uint64_t seed, double tempo, std::size_t ramp, double superimposed,
                       double missing) {
  ScenarioOptions s;
  s.scenario = "predictable";
  s.seed = seed;
  s.events = 3000;
  s.perturb_from = kLearned;
  s.tempo = tempo;
  s.tempo_ramp = ramp;
  s.superimposed = superimposed;
  s.missing = missing;
  const EventStream stream = MakeScenario(s);
  SimOptions o;
  // Only what happens from the perturbation on is scored.
  std::size_t before = 0;
  while (before < stream.events.size() && stream.events[before].t < stream.events[kLearned - 1].t) {
    ++before;
  }
  o.node.warmup = before + 1;
  PerturbedRun run;
  run.reports = RunSimulation(o, stream, [&](const TraceRow& r) { run.trace.push_back(r); });
  return run;
}

std::size_t ReceptorsAt(const std::vector<TraceRow>& trace, std::size_t index) {
  std::size_t created = 0;
  for (std::size_t i = 0; i < index && i < trace.size(); ++i)
    created += trace[i].created ? 1 : 0;
  return created;
}

TEST(RobustnessTest, TempoChangeOfTwentyPercentStaysPredicted) {
  for (const double tempo : {0.8, 1.2}) {
    for (const std::uint64_t seed : {1, 2, 3}) {
      const PerturbedRun sudden = Perturbed(seed, tempo, 0, 0.0, 0.0);
      const PerturbedRun gradual = Perturbed(seed, tempo, 50, 0.0, 0.0);
      const ModalityReport& s = sudden.reports[0];
      const ModalityReport& g = gradual.reports[0];
      const std::size_t learned = ReceptorsAt(sudden.trace, kLearned);
      std::printf(
          "tempo x%.1f seed %llu: sudden change %.4f (receptors %zu -> %zu), 50-event "
          "ramp %.4f (receptors %zu -> %zu)   paper: sequence stays recognised\n",
          tempo, static_cast<unsigned long long>(seed), s.hit_rate, learned, s.status.receptors,
          g.hit_rate, ReceptorsAt(gradual.trace, kLearned), g.status.receptors);
      EXPECT_GE(s.hit_rate, 0.9);
      EXPECT_GE(g.hit_rate, 0.9);
      // On a gradual change the time warp carries the wave: nothing is relearned.
      EXPECT_EQ(g.status.receptors, ReceptorsAt(gradual.trace, kLearned));
    }
  }
}

TEST(RobustnessTest, SuperimposedUnknownEventsDoNotStopRecognition) {
  for (const std::uint64_t seed : {1, 2, 3}) {
    const PerturbedRun run = Perturbed(seed, 1.0, 0, 0.1, 0.0);
    std::size_t cycle = 0;
    std::size_t recognised = 0;
    std::size_t unknown = 0;
    for (std::size_t i = kLearned; i < run.trace.size(); ++i) {
      const TraceRow& r = run.trace[i];
      if (r.event >= kFirstUnknownEvent) {
        ++unknown;
        continue;
      }
      ++cycle;
      recognised += r.recognised ? 1 : 0;
    }
    const double share = static_cast<double>(recognised) / static_cast<double>(cycle);
    std::printf(
        "superimposed 10 %% seed %llu: %zu unknown events, cycle events recognised "
        "%.4f (%zu/%zu)   paper: the wave continues\n",
        static_cast<unsigned long long>(seed), unknown, share, recognised, cycle);
    EXPECT_GT(unknown, 200u);
    EXPECT_GE(share, 0.95);
  }
}

TEST(RobustnessTest, RecognitionResumesWithinTwoEventsOfEachGap) {
  for (const std::uint64_t seed : {1, 2, 3}) {
    const PerturbedRun run = Perturbed(seed, 1.0, 0, 0.0, 0.1);
    // A gap is a place where events are missing. Recognition must resume at
    // the first or second event after it. A gap followed by another gap before
    // its second event is counted apart: its window was cut short.
    std::vector<std::size_t> gap_at;
    for (std::size_t i = kLearned; i < run.trace.size(); ++i) {
      if (run.trace[i].event != (run.trace[i - 1].event + 1) % 10)
        gap_at.push_back(i);
    }
    std::size_t late = 0;
    std::size_t interrupted = 0;
    for (std::size_t g = 0; g < gap_at.size(); ++g) {
      const std::size_t i = gap_at[g];
      if (g + 1 < gap_at.size() && gap_at[g + 1] <= i + 1) {
        ++interrupted;
        continue;
      }
      const bool resumed =
          run.trace[i].recognised || (i + 1 < run.trace.size() && run.trace[i + 1].recognised);
      late += resumed ? 0 : 1;
    }
    const std::size_t gaps = gap_at.size();
    std::printf(
        "missing 10 %% seed %llu: %zu gaps (%zu cut short by the next gap), recognition "
        "resumed within 2 events after %zu of %zu, hits/predictions %.4f   paper: "
        "still recognised\n",
        static_cast<unsigned long long>(seed), gaps, interrupted, gaps - interrupted - late,
        gaps - interrupted, run.reports[0].hit_rate);
    EXPECT_GT(gaps, 150u);
    EXPECT_EQ(late, 0u);
  }
}

}  // namespace
}  // namespace ratem::sim
