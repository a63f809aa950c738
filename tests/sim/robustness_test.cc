// The paper's robustness claims (section 7) on a learned cycle: tempo
// changes, superimposed unknown events and missing events; and one stalled
// event, the disturbance a loaded host produces.

#include <gtest/gtest.h>

#include <cstdio>
#include <vector>

#include "common/options_error.h"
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
      // Taken by a known receptor: recognised, or consolidated through an
      // edge that the gap made weak.
      const auto known = [&](std::size_t k) {
        return k < run.trace.size() && (run.trace[k].recognised || run.trace[k].consolidated);
      };
      const bool resumed = known(i) || known(i + 1);
      late += resumed ? 0 : 1;
    }
    const std::size_t gaps = gap_at.size();
    std::printf(
        "missing 10 %% seed %llu: %zu gaps (%zu cut short by the next gap), a known "
        "receptor won within 2 events after %zu of %zu, hits/predictions %.4f   paper: "
        "still recognised\n",
        static_cast<unsigned long long>(seed), gaps, interrupted, gaps - interrupted - late,
        gaps - interrupted, run.reports[0].hit_rate);
    EXPECT_GT(gaps, 150u);
    EXPECT_EQ(late, 0u);
    // Consolidation and mapping.repair_chains together hold it above 0.8.
    EXPECT_GE(run.reports[0].hit_rate, 0.8);
  }
}

// Hits over predictions of one modality from time `from` on.
double HitRateFrom(const std::vector<TraceRow>& trace, std::uint32_t modality, Time from) {
  std::size_t hits = 0;
  std::size_t predictions = 0;
  for (const TraceRow& r : trace) {
    if (r.modality != modality || r.t < from || !r.predicted)
      continue;
    ++predictions;
    hits += r.hit ? 1 : 0;
  }
  return predictions > 0 ? static_cast<double>(hits) / static_cast<double>(predictions) : 0.0;
}

TEST(RobustnessTest, OneStalledEventCostsAFewPredictionsNotTheRest) {
  // A learned bifurcation; at event 503 both modalities' event comes 0.3
  // intervals late, once. In the paper's reading of E12/E15 the duplicate
  // receptors this creates take over part of the cycle and keep predicting
  // what never comes, for good: this is what a stalled feeder did to ratemd
  // in CI. With mapping.repair_chains, or with consolidation, which merges
  // the duplicates into the receptors they duplicate, the map heals within a
  // few cycles.
  constexpr std::size_t kStallAt = 503;
  constexpr std::size_t kHealed = 600;  // score from this event on
  for (const std::uint64_t seed : {1, 2, 3}) {
    ScenarioOptions s;
    s.scenario = "bifurcation";
    s.seed = seed;
    s.events = 1000;
    s.perturb_from = kStallAt;
    s.stall = 0.3;
    const EventStream stream = MakeScenario(s);
    Time from = 0.0;
    for (std::size_t i = 0, a = 0; i < stream.events.size(); ++i) {
      if (stream.events[i].modality == 0 && a++ == kHealed) {
        from = stream.events[i].t;
        break;
      }
    }
    // 0: the paper's reading; 1: repair_chains alone; 2: consolidation alone;
    // 3: the defaults (both).
    double rate[4][2] = {};  // [variant][modality]
    std::size_t receptors[4][2] = {};
    for (int variant = 0; variant < 4; ++variant) {
      SimOptions o;
      o.node.mapping.repair_chains = variant == 1 || variant == 3;
      o.node.mapping.consolidate = variant >= 2;
      o.node.mapping.predict_fallback = variant == 3;
      // The variants with new edges as narrow as the paper's reading made
      // them (0.5 of the delay), where a stall of 0.3 intervals breaks the
      // chain; at the default's broad new edges (docs/design.md 3g) the
      // paper's reading gets B 0.94-0.96 on its own.
      if (variant != 3) {
        o.node.mapping.context_depth = 0;
        o.node.mapping.sigma0_factor = 0.5;
      }
      std::vector<TraceRow> trace;
      const auto reports = RunSimulation(o, stream, [&](const TraceRow& r) { trace.push_back(r); });
      for (std::uint32_t m = 0; m < 2; ++m) {
        rate[variant][m] = HitRateFrom(trace, m, from);
        receptors[variant][m] = reports[m].status.receptors;
      }
    }
    std::printf(
        "stall 0.3 intervals at event %zu, seed %llu, hits/pred from event %zu on: defaults A "
        "%.4f, B %.4f (receptors %zu/%zu); repair_chains alone A %.4f B %.4f; consolidation "
        "alone A %.4f B %.4f; the paper's reading A %.4f B %.4f (receptors %zu/%zu)   paper: 95 "
        "%% / 100 %%\n",
        kStallAt, static_cast<unsigned long long>(seed), kHealed, rate[3][0], rate[3][1],
        receptors[3][0], receptors[3][1], rate[1][0], rate[1][1], rate[2][0], rate[2][1],
        rate[0][0], rate[0][1], receptors[0][0], receptors[0][1]);
    for (int variant = 1; variant < 4; ++variant) {
      EXPECT_GE(rate[variant][0], 0.92) << variant;
      EXPECT_GE(rate[variant][1], 0.99) << variant;
    }
    // The paper's reading does not heal: B keeps missing.
    EXPECT_LT(rate[0][1], 0.95);
  }
}

TEST(RobustnessTest, AStallMustNotPassTheNextEvent) {
  ScenarioOptions s;
  s.stall = 0.96;  // 1 - jitter = 0.95
  try {
    MakeScenario(s);
    ADD_FAILURE() << "a stall past the next event was accepted";
  } catch (const OptionsError& e) {
    EXPECT_EQ(e.parameter(), "--stall");
  }
}

}  // namespace
}  // namespace ratem::sim
