// Mapping cost per event at 1 000 and 100 000 receptors, and after 1 000 and
// 100 000 events of a stream over few event ids.
//
// cycle:  a learned cycle of N distinct events (N receptors in one chain) is
//         replayed; every event is recognised and adapts its edge.
// random: a map grown by a random stream over N/10 event ids until it holds N
//         receptors; random events continue on a copy that is renewed every
//         1024 events, so that the size stays near N.
// For these two, mapping.max_receptors and max_edges are raised above N (the
// defaults, 20 000 and 200 000, would not hold 100 000 receptors).
// few:    a random stream over 10 event ids (consecutive events differ), one
//         event a second +-5 %, default budgets: a map grown by N events of
//         it; the stream continues on a copy renewed every min(1024, N/4)
//         events, so that the map's age stays near N. `random` has about 10
//         receptors per event id, which hides a pile-up of receptors on few
//         ids; the cost here after 100 000 events over that after 1 000
//         shows one.
// The second argument is mapping.repair_chains (1, the default) or the
// paper's plain reading (0), the baseline of that rule's cost.
// BM_Forecast runs `few` and `random` with mapping.forecast_practice 10 (the
// default) and 0 (E15's event only, the forecast's baseline): the cost of
// pooling the winner's event's receptors (docs/design.md 3e).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <random>

#include "mapping/temporal_map.h"

namespace {

using ratem::mapping::EventId;
using ratem::mapping::MappingOptions;
using ratem::mapping::TemporalMap;

// The second argument: mapping.repair_chains for BM_MapEvent, and
// mapping.forecast_practice for BM_Forecast (repair_chains at its default).
enum class Second { kRepair, kPractice };

MappingOptions Options(const benchmark::State& state, Second second = Second::kRepair) {
  MappingOptions o;
  if (second == Second::kPractice)
    o.forecast_practice = static_cast<int>(state.range(1));
  else
    o.repair_chains = state.range(1) != 0;
  return o;
}

// Budgets that hold `receptors` receptors and their edges.
MappingOptions OptionsFor(const benchmark::State& state, std::size_t receptors, Second second) {
  MappingOptions o = Options(state, second);
  o.max_receptors = std::max(o.max_receptors, static_cast<int>(2 * receptors));
  o.max_edges = std::max(o.max_edges, static_cast<int>(20 * receptors));
  return o;
}

double Uniform(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

void BM_MapEventCycle(benchmark::State& state) {
  const auto n = static_cast<EventId>(state.range(0));
  TemporalMap map(OptionsFor(state, static_cast<std::size_t>(n), Second::kRepair), {});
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

void RunRandom(benchmark::State& state, Second second) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const auto ids = static_cast<std::uint64_t>(std::max<std::size_t>(10, n / 10));
  std::mt19937_64 rng(1);
  TemporalMap grown(OptionsFor(state, n, second), {});
  double t = 0.0;
  // Bounded, should the map's own removals keep it below n.
  for (std::size_t k = 0; grown.receptor_count() < n && k < 100 * n; ++k) {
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

void RunFew(benchmark::State& state, Second second) {
  const auto n = static_cast<std::size_t>(state.range(0));
  constexpr EventId kIds = 10;
  std::mt19937_64 rng(1);
  EventId e = 0;
  double t = 0.0;
  // A random id other than the last one, one a second +-5 %.
  const auto next = [&] {
    e = (e + 1 + static_cast<EventId>(rng() % (kIds - 1))) % kIds;
    t += 1.0 + 0.05 * (2.0 * Uniform(rng) - 1.0);
  };
  TemporalMap grown(Options(state, second), {});
  for (std::size_t k = 0; k < n; ++k) {
    next();
    grown.OnEvent(e, t);
  }
  // The copies continue the same stream from the grown map's last event; a
  // copy lives for at most a quarter of the map's age.
  const std::size_t renew = std::min<std::size_t>(1024, n / 4);
  const EventId e0 = e;
  const double t0 = t;
  const std::mt19937_64 rng0 = rng;
  TemporalMap map = grown;
  std::size_t since_copy = 0;
  std::size_t recognised = 0;
  for (auto _ : state) {
    if (since_copy == renew) {
      state.PauseTiming();
      map = grown;
      e = e0;
      t = t0;
      rng = rng0;
      since_copy = 0;
      state.ResumeTiming();
    }
    next();
    recognised += map.OnEvent(e, t).recognised ? 1 : 0;
    ++since_copy;
  }
  // The map at age N.
  state.counters["receptors"] = static_cast<double>(grown.receptor_count());
  state.counters["recognised"] =
      static_cast<double>(recognised) / static_cast<double>(state.iterations());
}

void BM_MapEventRandom(benchmark::State& state) {
  RunRandom(state, Second::kRepair);
}
void BM_MapEventFew(benchmark::State& state) {
  RunFew(state, Second::kRepair);
}
void BM_ForecastRandom(benchmark::State& state) {
  RunRandom(state, Second::kPractice);
}
void BM_ForecastFew(benchmark::State& state) {
  RunFew(state, Second::kPractice);
}

// Each benchmark over 1 000 and 100 000 receptors or events (`size`), with
// its second argument (`second`) at `on` and at 0.
struct Registration {
  const char* name;
  void (*run)(benchmark::State&);
  const char* size;
  const char* second;
  int on;
};
constexpr Registration kRegistrations[] = {
    {"BM_MapEvent/cycle", BM_MapEventCycle, "receptors", "repair", 1},
    {"BM_MapEvent/random", BM_MapEventRandom, "receptors", "repair", 1},
    {"BM_MapEvent/few", BM_MapEventFew, "events", "repair", 1},
    {"BM_Forecast/few", BM_ForecastFew, "events", "practice", 10},
    {"BM_Forecast/random", BM_ForecastRandom, "receptors", "practice", 10},
};

const bool kRegistered = [] {
  for (const Registration& r : kRegistrations) {
    benchmark::RegisterBenchmark(r.name, r.run)
        ->ArgNames({r.size, r.second})
        ->ArgsProduct({{1000, 100000}, {r.on, 0}});
  }
  return true;
}();

}  // namespace
