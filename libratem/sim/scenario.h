#pragma once

#include <cstdint>
#include <string>
#include <type_traits>
#include <vector>

#include "common/option_table.h"
#include "common/samples.h"
#include "common/time.h"
#include "mapping/temporal_map.h"

namespace ratem::sim {

// The event types are common (common/samples.h), read and written by io/.
using ratem::EventStream;
using ratem::TimedEvent;
static_assert(std::is_same_v<decltype(TimedEvent::event), mapping::EventId>);

// Event ids at and above this are the superimposed unknown events.
inline constexpr mapping::EventId kFirstUnknownEvent = 1'000'000;

// The paper's simulated experiments (5-1), with the perturbations of its
// robustness claims (7): the keys of section [scenario] (ScenarioOptionTable).
// Field names are the ratem-sim flags.
struct ScenarioOptions {
  std::string scenario = "predictable";  // random | predictable | bifurcation
  std::uint64_t seed = 1;
  std::size_t events = 3000;  // per modality, before perturbation
  Duration interval = 1.0;    // seconds between events
  double jitter = 0.05;       // each interval varies uniformly by +- jitter * interval
  double lag = 0.3;           // bifurcation: B sees A's events lag intervals later
  // Perturbations, applied from event `perturb_from` (index per modality) on:
  std::size_t perturb_from = 0;
  double tempo = 1.0;          // intervals are multiplied by this factor...
  std::size_t tempo_ramp = 0;  // ...reached linearly over this many events (0: at once)
  double superimposed = 0.0;   // fraction of extra unknown events between the events
  double missing = 0.0;        // fraction of events left out
  // Event `perturb_from` alone, in every modality, comes this many intervals
  // late (a host or feeder that stalls once); the events after it are on time.
  double stall = 0.0;
};

// The [scenario] keys, one per field (common/option_table.h): their binding
// (sim/scenario_config.h), ranges, help and listing.
OptionTable<ScenarioOptions> ScenarioOptionTable();

// Checks the ranges of ScenarioOptionTable() and that stall < 1 - jitter;
// throws OptionsError naming the flag ("--jitter: must be in [0, 1) (got 2)").
void Validate(const ScenarioOptions& options);

// Generates the stream, deterministically for a seed.
EventStream MakeScenario(const ScenarioOptions& options);

}  // namespace ratem::sim
