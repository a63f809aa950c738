#include "sim/scenario.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "common/options_error.h"

namespace ratem::sim {
namespace {

// A uniform double in [0, 1) from the generator, identical on every platform.
double Uniform(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

// A uniform integer in [0, n).
std::uint64_t Below(std::mt19937_64& rng, std::uint64_t n) {
  return static_cast<std::uint64_t>(Uniform(rng) * static_cast<double>(n));
}

std::vector<mapping::EventId> Symbols(const ScenarioOptions& o, std::mt19937_64& rng) {
  std::vector<mapping::EventId> symbols(o.events);
  mapping::EventId previous = -1;
  for (std::size_t k = 0; k < o.events; ++k) {
    if (o.scenario == "random") {
      // 10 events, consecutive events differ.
      mapping::EventId next = static_cast<mapping::EventId>(Below(rng, 10));
      if (previous >= 0) {
        next = (previous + 1 + static_cast<mapping::EventId>(Below(rng, 9))) % 10;
      }
      symbols[k] = next;
    } else {
      const auto position = static_cast<mapping::EventId>(k % 10);
      symbols[k] = position;
      if (o.scenario == "bifurcation" && position == 5 && Below(rng, 2) == 1)
        symbols[k] = 10;
    }
    previous = symbols[k];
  }
  return symbols;
}

double TempoAt(const ScenarioOptions& o, std::size_t k) {
  if (k < o.perturb_from)
    return 1.0;
  if (o.tempo_ramp == 0)
    return o.tempo;
  const double f =
      std::min(1.0, static_cast<double>(k - o.perturb_from) / static_cast<double>(o.tempo_ramp));
  return 1.0 + f * (o.tempo - 1.0);
}

}  // namespace

void Validate(const ScenarioOptions& o) {
  Require(o.scenario == "random" || o.scenario == "predictable" || o.scenario == "bifurcation",
          "--scenario", "must be random, predictable or bifurcation", o.scenario);
  Require(o.events >= 1, "--events", "must be >= 1", o.events);
  Require(std::isfinite(o.interval) && o.interval > 0.0, "--interval", "must be > 0 seconds",
          o.interval);
  Require(o.jitter >= 0.0 && o.jitter < 1.0, "--jitter", "must lie in [0, 1)", o.jitter);
  Require(std::isfinite(o.lag) && o.lag >= 0.0, "--lag", "must be >= 0 intervals", o.lag);
  Require(std::isfinite(o.tempo) && o.tempo > 0.0, "--tempo", "must be > 0", o.tempo);
  Require(o.superimposed >= 0.0 && o.superimposed < 1.0, "--superimposed", "must lie in [0, 1)",
          o.superimposed);
  Require(o.missing >= 0.0 && o.missing < 1.0, "--missing", "must lie in [0, 1)", o.missing);
  // Below 1 - jitter the stalled event never passes the next one.
  Require(std::isfinite(o.stall) && o.stall >= 0.0 && o.stall < 1.0 - o.jitter, "--stall",
          "must lie in [0, 1 - jitter) intervals", o.stall);
}

EventStream MakeScenario(const ScenarioOptions& o) {
  Validate(o);
  std::mt19937_64 rng(o.seed);
  const std::vector<mapping::EventId> symbols = Symbols(o, rng);
  EventStream stream;
  stream.modalities = {"A"};
  const bool two = o.scenario == "bifurcation";
  if (two)
    stream.modalities.push_back("B");

  std::vector<TimedEvent> a;
  Time t = 0.0;
  mapping::EventId unknown = kFirstUnknownEvent;
  for (std::size_t k = 0; k < symbols.size(); ++k) {
    const Duration step =
        o.interval * TempoAt(o, k) * (1.0 + o.jitter * (2.0 * Uniform(rng) - 1.0));
    const bool perturbed = k >= o.perturb_from;
    if (k > 0 && perturbed && Uniform(rng) < o.superimposed) {
      a.push_back({t + step * (0.2 + 0.6 * Uniform(rng)), 0, unknown++});
    }
    if (k > 0)
      t += step;
    if (perturbed && Uniform(rng) < o.missing)
      continue;
    const Duration stall = k == o.perturb_from ? o.stall * o.interval * TempoAt(o, k) : 0.0;
    a.push_back({t + stall, 0, symbols[k]});
  }
  stream.events = a;
  if (two) {
    for (const TimedEvent& e : a)
      stream.events.push_back({e.t + o.lag * o.interval, 1, e.event});
    std::stable_sort(stream.events.begin(), stream.events.end(),
                     [](const TimedEvent& x, const TimedEvent& y) { return x.t < y.t; });
  }
  return stream;
}

}  // namespace ratem::sim
