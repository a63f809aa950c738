#pragma once

#include "clustering/clustering_options.h"
#include "config/schema.h"
#include "mapping/mapping_options.h"

namespace ratem::config {

// Binds the keys of section [clustering] to the fields of `options`, as
// clustering::ClusteringOptionTable declares them (BindOptions).
void BindClusteringOptions(Schema& schema, clustering::ClusteringOptions* options);

// Binds the keys of sections [mapping] and [fusion], as
// mapping::MappingOptionTable and FusionOptionTable declare them.
void BindMappingOptions(Schema& schema, mapping::MappingOptions* mapping,
                        mapping::FusionOptions* fusion);

}  // namespace ratem::config
