#include "sim/scenario_config.h"

#include "config/option_binding.h"

namespace ratem::config {

void BindScenarioOptions(Schema& s, sim::ScenarioOptions* o) {
  BindOptions(s, sim::ScenarioOptionTable(), o);
}

}  // namespace ratem::config
