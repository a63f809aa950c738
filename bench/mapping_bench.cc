// Mapping cost per event at 1 000 and 100 000 receptors.
//
// cycle:  a learned cycle of N distinct events (N receptors in one chain) is
//         replayed; every event is recognised and adapts its edge.
// random: a map grown by a random stream over N/10 event ids until it holds N
//         receptors; random events continue on a copy that is renewed every
//         1024 events, so that the size stays near N.
// The second argument is mapping.repair_chains (1, the default) or the
// paper's plain reading (0), the baseline of that rule's cost.

#include <benchmark/benchmark.h>

#include <cstdint>
#include <random>

#include "mapping/temporal_map.h"

namespace {

using ratem::mapping::EventId;
using ratem::mapping::MappingOptions;
using ratem::mapping::TemporalMap;

MappingOptions Options(const benchmark::State& state) {
  MappingOptions o;
  o.repair_chains = state.range(1) != 0;
  return o;
}

void BM_MapEventCycle(benchmark::State& state) {
  const auto n = static_cast<EventId>(state.range(0));
  TemporalMap map(Options(state), {});
  double t = 0.0;
  for (int pass = 0; pass < 3; ++pass) {
    for (EventId e = 0; e < n; ++e) {
      map.OnEvent(e, t);
      t += 1.0;
    }
  }
  EventId e = 0;
  std::size_t recognised = 0;
  for (auto _ : state) {
    recognised += map.OnEvent(e, t).recognised ? 1 : 0;
    t += 1.0;
    e = (e + 1) % n;
  }
  state.counters["receptors"] = static_cast<double>(map.receptor_count());
  state.counters["recognised"] =
      static_cast<double>(recognised) / static_cast<double>(state.iterations());
}

void BM_MapEventRandom(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const auto ids = static_cast<std::uint64_t>(std::max<std::size_t>(10, n / 10));
  std::mt19937_64 rng(1);
  TemporalMap grown(Options(state), {});
  double t = 0.0;
  while (grown.receptor_count() < n) {
    grown.OnEvent(static_cast<EventId>(rng() % ids), t);
    t += 1.0;
  }
  const double t0 = t;
  TemporalMap map = grown;
  std::size_t since_copy = 0;
  std::size_t recognised = 0;
  for (auto _ : state) {
    if (since_copy == 1024) {
      state.PauseTiming();
      map = grown;
      t = t0;
      since_copy = 0;
      state.ResumeTiming();
    }
    recognised += map.OnEvent(static_cast<EventId>(rng() % ids), t).recognised ? 1 : 0;
    t += 1.0;
    ++since_copy;
  }
  state.counters["receptors"] = static_cast<double>(map.receptor_count());
  state.counters["recognised"] =
      static_cast<double>(recognised) / static_cast<double>(state.iterations());
}

BENCHMARK(BM_MapEventCycle)
    ->Name("BM_MapEvent/cycle")
    ->ArgNames({"receptors", "repair"})
    ->ArgsProduct({{1000, 100000}, {1, 0}});
BENCHMARK(BM_MapEventRandom)
    ->Name("BM_MapEvent/random")
    ->ArgNames({"receptors", "repair"})
    ->ArgsProduct({{1000, 100000}, {1, 0}});

}  // namespace
