#pragma once

#include "config/schema.h"
#include "world/world.h"

namespace ratem::config {

// Binds the keys of section [world] (world::WorldOptionTable) to the fields
// of `options`. Each value is checked against its range as it is assigned,
// so that a bad one names its key (and the file and line).
void BindWorldOptions(Schema& schema, world::WorldOptions* options);

}  // namespace ratem::config
