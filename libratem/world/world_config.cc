#include "world/world_config.h"

#include "config/option_binding.h"

namespace ratem::config {

void BindWorldOptions(Schema& s, world::WorldOptions* o) {
  BindOptions(s, world::WorldOptionTable(), o);
}

}  // namespace ratem::config
