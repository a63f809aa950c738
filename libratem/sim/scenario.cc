#include "sim/scenario.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <random>
#include <string>
#include <string_view>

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

using S = ScenarioOptions;

constexpr EnumName<int> kScenarioNames[] = {
    {0, "random"},
    {1, "predictable"},
    {2, "bifurcation"},
};

// The scenario is a string: any value spells itself, and only the names of
// kScenarioNames parse.
const char* ScenarioOf(const S& o) {
  return o.scenario.c_str();
}
bool SetScenario(S& o, std::string_view name) {
  if (!ParseIn(kScenarioNames, name))
    return false;
  o.scenario = std::string(name);
  return true;
}
std::string ScenarioChoices() {
  return ChoicesIn(kScenarioNames);
}

constexpr Range kShare = Range::ClosedOpen(0, 1);

// In the order of the key listing and of Validate. None enters a snapshot
// fingerprint.
const OptionSpec<S> kTable[] = {
    {"scenario.scenario", ChoiceField<S>{&ScenarioOf, &SetScenario, &ScenarioChoices}, Range::Any(),
     "random, predictable or bifurcation"},
    {"scenario.seed", Uint64Field<S>{&S::seed}, Range::Any(),
     "seed of the scenario's random numbers"},
    {"scenario.events", Uint64Field<S>{&S::events}, Range::AtLeast(1), "events per modality"},
    {"scenario.interval", FloatField<S>{&S::interval}, Range::Above(0, "seconds"),
     "time between events"},
    {"scenario.jitter", FloatField<S>{&S::jitter}, kShare,
     "each interval varies by +- this times it"},
    {"scenario.lag", FloatField<S>{&S::lag}, Range::AtLeast(0, "intervals"),
     "bifurcation: B sees the events this much later"},
    {"scenario.perturb_from", Uint64Field<S>{&S::perturb_from}, Range::Any(),
     "event index from which tempo, superimposed and missing apply (stall: at)"},
    {"scenario.tempo", FloatField<S>{&S::tempo}, Range::Above(0),
     "factor on the intervals (0.8: 20 % faster)"},
    {"scenario.tempo_ramp", Uint64Field<S>{&S::tempo_ramp}, Range::Any(),
     "events over which tempo is reached"},
    {"scenario.superimposed", FloatField<S>{&S::superimposed}, kShare,
     "fraction of extra unknown events between the events"},
    {"scenario.missing", FloatField<S>{&S::missing}, kShare, "fraction of events left out"},
    {"scenario.stall", FloatField<S>{&S::stall}, Range::AtLeast(0, "intervals"),
     "event perturb_from alone comes this late in every modality (below 1 - jitter)"},
};

// Names every member of ScenarioOptions, so that a new one fails to compile
// here until the table above (and this list) has it.
[[maybe_unused]] void EveryMemberIsInTheTable(const S& o) {
  [[maybe_unused]] const auto& [scenario, seed, events, interval, jitter, lag, perturb_from, tempo,
                                tempo_ramp, superimposed, missing, stall] = o;
  static_assert(std::size(kTable) == 12);
}

// The ratem-sim flag of a key, as Validate's messages name it ("--perturb-from").
std::string FlagOf(std::string_view key) {
  std::string flag = "--" + std::string(key.substr(key.find('.') + 1));
  std::replace(flag.begin(), flag.end(), '_', '-');
  return flag;
}

}  // namespace

OptionTable<ScenarioOptions> ScenarioOptionTable() {
  return kTable;
}

void Validate(const ScenarioOptions& o) {
  ValidateRanges(ScenarioOptionTable(), o, &FlagOf);
  // Below 1 - jitter the stalled event never passes the next one.
  Require(o.stall < 1.0 - o.jitter, "--stall", "must be in [0, 1 - jitter) intervals", o.stall);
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
