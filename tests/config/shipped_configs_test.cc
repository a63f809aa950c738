// The keys of [clustering], [mapping] and [fusion] reach their fields. (Every
// shipped config is loaded by tests/daemons/peers_test.cc, which knows the
// daemon's sections too.)

#include <gtest/gtest.h>

#include "clustering/clustering_options.h"
#include "config/algorithm_config.h"
#include "config/schema.h"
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
  schema.ApplyToml(
      "[clustering]\nprecision = 2.5\nneighbours = 4\nsearch = \"exact\"\n"
      "[mapping]\nc_a = 4\nt_pmax_s = 0.2\n[fusion]\nc_l = 0.1\n",
      "x.toml");
  EXPECT_DOUBLE_EQ(c.precision, 2.5);
  EXPECT_EQ(c.neighbours, 4);
  EXPECT_EQ(c.search, clustering::Search::kExact);
  EXPECT_DOUBLE_EQ(m.c_a, 4.0);
  EXPECT_DOUBLE_EQ(m.t_pmax_s, 0.2);
  EXPECT_DOUBLE_EQ(f.c_l, 0.1);
  EXPECT_THROW(schema.ApplyToml("[clustering]\nsearch = \"fast\"\n", "x.toml"), ConfigError);
  EXPECT_THROW(schema.ApplyToml("[mapping]\nc_b = 1\n", "x.toml"), ConfigError);
}

TEST(AlgorithmConfigTest, PrecisionIsADistanceOrAutoAndFeaturesAreNamed) {
  clustering::ClusteringOptions c;
  Schema schema;
  BindClusteringOptions(schema, &c);
  schema.ApplyToml(
      "[clustering]\nprecision = \"auto\"\nfeatures = \"histogram\"\n"
      "feature_bins = 24\nfeature_range = 8\nauto_samples = 50\n"
      "auto_factor = 1.5\n",
      "x.toml");
  EXPECT_TRUE(c.precision_auto);
  EXPECT_EQ(c.features, clustering::Features::kHistogram);
  EXPECT_EQ(c.feature_bins, 24);
  EXPECT_DOUBLE_EQ(c.feature_range, 8.0);
  EXPECT_EQ(c.auto_samples, 50);
  EXPECT_DOUBLE_EQ(c.auto_factor, 1.5);
  // A number again fixes p; an integer is a distance too.
  schema.ApplyToml("[clustering]\nprecision = 3\n", "x.toml");
  EXPECT_FALSE(c.precision_auto);
  EXPECT_DOUBLE_EQ(c.precision, 3.0);
  // On the command line, too.
  schema.ApplyOverride("clustering.precision", "auto");
  EXPECT_TRUE(c.precision_auto);
  for (const char* bad :
       {"precision = \"Auto\"", "precision = true", "features = \"polar\"", "features = 3"}) {
    try {
      schema.ApplyToml(std::string("[clustering]\n") + bad + "\n", "x.toml");
      ADD_FAILURE() << "accepted " << bad;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("x.toml:2"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("clustering."), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace ratem::config
