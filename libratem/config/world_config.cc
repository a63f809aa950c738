#include "config/world_config.h"

#include <stdexcept>
#include <string>
#include <utility>

#include "common/options_error.h"

namespace ratem::config {
namespace {

// The problem `validate` finds with the field named `field` (as
// OptionsError::parameter), without the name, or "" if it finds none.
template <typename Options>
std::string ProblemOf(const Options& options, const std::string& field,
                      void (*validate)(const Options&)) {
  try {
    validate(options);
  } catch (const OptionsError& e) {
    if (e.parameter() == field)
      return std::string(e.what()).substr(field.size() + 2);
  }
  return "";
}

// Makes `validate` check `key`, bound to `options->*member`, after each
// assignment, reporting only the problems of the field `field`. If another
// field is bad (its own key or the program reports it), the value is checked
// beside the defaults of the others.
template <typename Options, typename T>
void CheckWith(Schema& s, const std::string& key, const std::string& field, const Options* options,
               T Options::*member, void (*validate)(const Options&)) {
  s.SetCheck(key, [options, member, validate, field] {
    std::string problem = ProblemOf(*options, field, validate);
    if (problem.empty()) {
      Options alone;
      alone.*member = options->*member;
      problem = ProblemOf(alone, field, validate);
    }
    if (!problem.empty())
      throw std::invalid_argument(problem);
  });
}

}  // namespace

void BindWorldOptions(Schema& s, world::WorldOptions* o) {
  const auto bind = [&s, o](const std::string& field, auto member, std::string help) {
    const std::string key = "world." + field;
    s.Bind(key, &(o->*member), std::move(help));
    CheckWith(s, key, field, o, member, &world::Validate);
  };
  bind("seed", &world::WorldOptions::seed, "random seed; the run is deterministic for a seed");
  bind("duration_s", &world::WorldOptions::duration_s, "virtual seconds to simulate, >= 0");
  bind("laser_hz", &world::WorldOptions::laser_hz,
       "on-board laser scans per second (each period jitters +-10 %)");
  bind("sonar_hz", &world::WorldOptions::sonar_hz, "sonar ring readings per second");
  bind("external_hz", &world::WorldOptions::external_hz, "external laser scans per second");
  bind("laser_beams", &world::WorldOptions::laser_beams,
       "on-board laser beams over 180 degrees, [1, 4096]");
  bind("sonar_count", &world::WorldOptions::sonar_count, "sonars in the ring, [1, 4096]");
  bind("external_beams", &world::WorldOptions::external_beams,
       "external laser beams over 180 degrees, [1, 4096]");
  bind("laser_range_m", &world::WorldOptions::laser_range_m,
       "on-board laser range, metres, (0, 100]");
  bind("sonar_range_m", &world::WorldOptions::sonar_range_m, "sonar range, metres, (0, 100]");
  bind("external_range_m", &world::WorldOptions::external_range_m,
       "external laser range, metres, (0, 100]");
  bind("laser_noise_m", &world::WorldOptions::laser_noise_m,
       "on-board laser Gaussian range noise, metres, [0, 1]");
  bind("sonar_noise_m", &world::WorldOptions::sonar_noise_m,
       "sonar Gaussian range noise, metres, [0, 1]");
  bind("speed_mps", &world::WorldOptions::speed_mps,
       "the robot's nominal forward speed, m/s, (0, 2]");
  bind("external", &world::WorldOptions::external, "false: the external laser produces no samples");
}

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
