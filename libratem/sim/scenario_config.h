#pragma once

#include "config/schema.h"
#include "sim/scenario.h"

namespace ratem::config {

// Binds the keys of section [scenario] (sim::ScenarioOptionTable) to the
// fields of `options`, each checked against its range as it is assigned.
void BindScenarioOptions(Schema& schema, sim::ScenarioOptions* options);

}  // namespace ratem::config
