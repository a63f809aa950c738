// The keys of [clustering], [mapping] and [fusion] reach their fields. (Every
// shipped config is loaded by tests/daemons/peers_test.cc, which knows the
// daemon's sections too.)

#include <gtest/gtest.h>

#include "clustering/clustering_options.h"
#include "config/algorithm_config.h"
#include "config/toml.h"
#include "mapping/mapping_options.h"

namespace ratem::config {
namespace {

TEST(AlgorithmConfigTest, KeysReachTheirFields) {
  clustering::ClusteringOptions c;
  mapping::MappingOptions m;
  mapping::FusionOptions f;
  Schema schema;
  BindClusteringOptions(schema, &c);
  BindMappingOptions(schema, &m, &f);
  schema.Apply(
      ParseToml("[clustering]\nprecision = 2.5\nneighbours = 4\nsearch = \"exact\"\n"
                "[mapping]\nc_a = 4\nt_pmax_s = 0.2\n[fusion]\nc_l = 0.1\n",
                "x.toml"));
  EXPECT_DOUBLE_EQ(c.precision, 2.5);
  EXPECT_EQ(c.neighbours, 4);
  EXPECT_EQ(c.search, clustering::Search::kExact);
  EXPECT_DOUBLE_EQ(m.c_a, 4.0);
  EXPECT_DOUBLE_EQ(m.t_pmax_s, 0.2);
  EXPECT_DOUBLE_EQ(f.c_l, 0.1);
  EXPECT_THROW(schema.Apply(ParseToml("[clustering]\nsearch = \"fast\"\n", "x.toml")), ConfigError);
  EXPECT_THROW(schema.Apply(ParseToml("[mapping]\nc_b = 1\n", "x.toml")), ConfigError);
}

}  // namespace
}  // namespace ratem::config
