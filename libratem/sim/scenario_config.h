#pragma once

#include "config/schema.h"
#include "sim/scenario.h"

namespace ratem::config {

// Binds the keys of section [scenario] to the fields of `options`, checked by
// sim::Validate as they are assigned.
void BindScenarioOptions(Schema& schema, sim::ScenarioOptions* options);

}  // namespace ratem::config
