#include "config/algorithm_config.h"

#include "config/option_binding.h"

namespace ratem::config {

void BindClusteringOptions(Schema& s, clustering::ClusteringOptions* o) {
  BindOptions(s, clustering::ClusteringOptionTable(), o);
}

void BindMappingOptions(Schema& s, mapping::MappingOptions* m, mapping::FusionOptions* f) {
  BindOptions(s, mapping::MappingOptionTable(), m);
  BindOptions(s, mapping::FusionOptionTable(), f);
}

}  // namespace ratem::config
