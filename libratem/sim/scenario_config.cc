#include "sim/scenario_config.h"

#include <string>
#include <utility>

#include "config/option_binding.h"

namespace ratem::config {

void BindScenarioOptions(Schema& s, sim::ScenarioOptions* o) {
  const auto bind = [&s, o](const std::string& field, const std::string& flag, auto member,
                            std::string help) {
    const std::string key = "scenario." + field;
    s.Bind(key, &(o->*member), std::move(help));
    CheckWith(s, key, flag, o, member, &sim::Validate);
  };
  bind("scenario", "--scenario", &sim::ScenarioOptions::scenario,
       "random, predictable or bifurcation");
  bind("seed", "--seed", &sim::ScenarioOptions::seed, "seed of the scenario's random numbers");
  bind("events", "--events", &sim::ScenarioOptions::events, "events per modality, >= 1");
  bind("interval", "--interval", &sim::ScenarioOptions::interval, "seconds between events, > 0");
  bind("jitter", "--jitter", &sim::ScenarioOptions::jitter,
       "each interval varies by +- this times it, [0, 1)");
  bind("lag", "--lag", &sim::ScenarioOptions::lag,
       "bifurcation: B sees the events this many intervals later");
  bind("perturb_from", "--perturb-from", &sim::ScenarioOptions::perturb_from,
       "event index from which tempo, superimposed and missing apply (stall: at)");
  bind("tempo", "--tempo", &sim::ScenarioOptions::tempo,
       "factor on the intervals (0.8: 20 % faster), > 0");
  bind("tempo_ramp", "--tempo-ramp", &sim::ScenarioOptions::tempo_ramp,
       "events over which tempo is reached");
  bind("superimposed", "--superimposed", &sim::ScenarioOptions::superimposed,
       "fraction of extra unknown events between the events, [0, 1)");
  bind("missing", "--missing", &sim::ScenarioOptions::missing,
       "fraction of events left out, [0, 1)");
  bind("stall", "--stall", &sim::ScenarioOptions::stall,
       "event perturb_from alone comes this many intervals late, in every modality");
}

}  // namespace ratem::config
