// The option tables of clustering, mapping and fusion: the binding, the range
// checks and Validate made from them agree, and bad keys and values get
// clear errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "clustering/clustering_options.h"
#include "common/option_table.h"
#include "common/options_error.h"
#include "config/algorithm_config.h"
#include "config/schema.h"
#include "mapping/mapping_options.h"

namespace ratem::config {
namespace {

struct Options {
  clustering::ClusteringOptions clustering;
  mapping::MappingOptions mapping;
  mapping::FusionOptions fusion;
};

struct Bound {
  Options options;
  Schema schema;
  Bound() {
    BindClusteringOptions(schema, &options.clustering);
    BindMappingOptions(schema, &options.mapping, &options.fusion);
  }
};

// The ConfigError message of `text` as a file, or "" if it loads.
std::string FileError(const std::string& text) {
  Bound b;
  try {
    b.schema.ApplyToml(text, "f.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

template <class O>
std::vector<std::string> KeysOf(OptionTable<O> table) {
  std::vector<std::string> keys;
  for (const OptionSpec<O>& spec : table)
    keys.emplace_back(spec.key);
  return keys;
}

TEST(OptionTables, TheSchemaListsTheTablesKeysInTheirOrder) {
  std::vector<std::string> expected = KeysOf(clustering::ClusteringOptionTable());
  for (const std::string& k : KeysOf(mapping::MappingOptionTable()))
    expected.push_back(k);
  for (const std::string& k : KeysOf(mapping::FusionOptionTable()))
    expected.push_back(k);
  Bound b;
  std::vector<std::string> listed;
  for (const Schema::KeyInfo& info : b.schema.Keys()) {
    listed.push_back(info.key);
    EXPECT_FALSE(info.help.empty()) << info.key;
  }
  EXPECT_EQ(listed, expected);
  EXPECT_EQ(std::set<std::string>(listed.begin(), listed.end()).size(), listed.size());
}

TEST(OptionTables, TheKeyListingShowsDefaultTypeAndRange) {
  Bound b;
  std::map<std::string, Schema::KeyInfo> keys;
  for (const Schema::KeyInfo& info : b.schema.Keys())
    keys[info.key] = info;
  EXPECT_EQ(keys["clustering.alpha0"].default_text, "0.1");
  EXPECT_EQ(keys["clustering.alpha0"].type, "float");
  EXPECT_EQ(keys["clustering.alpha0"].help,
            "adaptation parameter of a new cell, alpha_0 (2)(8), (0, 1]");
  EXPECT_EQ(keys["clustering.precision"].type, "float or \"auto\"");
  EXPECT_EQ(keys["clustering.precision"].default_text, "1.0");
  EXPECT_EQ(keys["clustering.match_inliers"].default_text, "\"auto\"");
  EXPECT_EQ(keys["clustering.features"].default_text, "\"raw\"");
  EXPECT_EQ(keys["clustering.scan_max_range_m"].default_text, "unset");
  EXPECT_NE(keys["clustering.scan_max_range_m"].help.find("(0.01, 1000] metres"),
            std::string::npos);
  EXPECT_EQ(keys["mapping.max_edges"].type, "integer");
  EXPECT_EQ(keys["mapping.max_edges"].default_text, "200000");
  EXPECT_EQ(keys["mapping.predict_fallback"].type, "bool");
  EXPECT_EQ(
      keys["fusion.max_modalities"].help.substr(keys["fusion.max_modalities"].help.size() - 11),
      ", [1, 1024]");
}

TEST(OptionTables, AnUnknownKeyOfEachSectionIsNamedWithTheClosestKey) {
  EXPECT_EQ(FileError("[clustering]\nalpah0 = 0.2\n"),
            "f.toml:2: unknown key 'clustering.alpah0' (did you mean 'clustering.alpha0'?)");
  EXPECT_EQ(FileError("[mapping]\n\nc_aa = 2\n"),
            "f.toml:3: unknown key 'mapping.c_aa' (did you mean 'mapping.c_a'?)");
  EXPECT_EQ(FileError("fusion.max_modality = 4\n"),
            "f.toml:1: unknown key 'fusion.max_modality' (did you mean 'fusion.max_modalities'?)");
}

TEST(OptionTables, AValueOutOfItsRangeIsRefusedAtItsLine) {
  EXPECT_EQ(FileError("[clustering]\nalpha0 = 2\n"),
            "f.toml:2: key 'clustering.alpha0': must be in (0, 1] (got 2)");
  EXPECT_EQ(FileError("[clustering]\nneighbours = 0\n"),
            "f.toml:2: key 'clustering.neighbours': must be >= 1 (got 0)");
  EXPECT_EQ(FileError("[clustering]\nplace_radius_m = 20\n"),
            "f.toml:2: key 'clustering.place_radius_m': must be in (0, 10] metres (got 20)");
  EXPECT_EQ(FileError("[clustering]\nprecision = -1\n"),
            "f.toml:2: key 'clustering.precision': must be > 0 or \"auto\" (got -1)");
  EXPECT_EQ(FileError("[clustering]\nprecision = \"manual\"\n"),
            "f.toml:2: key 'clustering.precision': must be a number or \"auto\" (got string "
            "\"manual\")");
  EXPECT_EQ(FileError("[clustering]\nfeatures = \"cosine\"\n"),
            "f.toml:2: key 'clustering.features': must be " + clustering::FeaturesChoices() +
                " (got string \"cosine\")");
  EXPECT_EQ(FileError("[clustering]\nscan_max_range_m = 0\n"),
            "f.toml:2: key 'clustering.scan_max_range_m': must be in (0.01, 1000] metres (got 0)");
  EXPECT_EQ(FileError("[mapping]\nc_a = 0.5\n"),
            "f.toml:2: key 'mapping.c_a': must be > 1 (got 0.5)");
  EXPECT_EQ(FileError("[mapping]\nt_pmax_s = 0\n"),
            "f.toml:2: key 'mapping.t_pmax_s': must be > 0 seconds (got 0)");
  EXPECT_EQ(FileError("[mapping]\nedge_min_weight = 1\n"),
            "f.toml:2: key 'mapping.edge_min_weight': must be in [0, 1) (got 1)");
  EXPECT_EQ(FileError("[fusion]\nmax_modalities = 0\n"),
            "f.toml:2: key 'fusion.max_modalities': must be in [1, 1024] (got 0)");
  // A command-line override likewise.
  Bound b;
  try {
    b.schema.ApplyOverride("mapping.context_depth", "65");
    ADD_FAILURE() << "accepted";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(),
                 "command line: key 'mapping.context_depth': must be in [0, 64] (got 65)");
  }
}

TEST(OptionTables, TheShippedDefaultsLoadAndValidate) {
  Bound b;
  std::string file;
  for (const Schema::KeyInfo& info : b.schema.Keys()) {
    if (info.default_text != "unset")
      file += info.key + " = " + info.default_text + "\n";
  }
  EXPECT_EQ(FileError(file), "");
  b.schema.ApplyToml(file, "defaults.toml");
  EXPECT_NO_THROW(clustering::Validate(b.options.clustering));
  EXPECT_NO_THROW(mapping::Validate(b.options.mapping, b.options.fusion));
}

// Each numeric key just outside each finite bound of its range: Validate
// names the key, as the binding does.
template <class O>
void ExpectEachBoundChecked(OptionTable<O> table, const O& defaults,
                            const std::function<void(const O&)>& validate) {
  for (const OptionSpec<O>& spec : table) {
    double O::*member = nullptr;
    if (const auto* f = std::get_if<FloatField<O>>(&spec.field))
      member = f->member;
    else if (const auto* a = std::get_if<FloatOrAutoField<O>>(&spec.field))
      member = a->number;
    else if (const auto* u = std::get_if<OptionalFloatField<O>>(&spec.field))
      member = u->member;
    const auto* integer = std::get_if<IntField<O>>(&spec.field);
    if (member == nullptr && integer == nullptr)
      continue;
    std::vector<double> outside;
    const double step = integer != nullptr ? 1.0 : 1e-9 * std::max(1.0, std::abs(spec.range.lo));
    if (std::isfinite(spec.range.lo))
      outside.push_back(spec.range.lo_open ? spec.range.lo : spec.range.lo - step);
    if (std::isfinite(spec.range.hi))
      outside.push_back(spec.range.hi_open ? spec.range.hi : spec.range.hi + step);
    if (member != nullptr)
      outside.push_back(std::numeric_limits<double>::infinity());
    ASSERT_FALSE(outside.empty()) << spec.key << " has no range";
    for (const double v : outside) {
      O o = defaults;
      if (member != nullptr) {
        o.*member = v;
        if (std::get_if<OptionalFloatField<O>>(&spec.field) != nullptr)
          continue;  // checked with the whole geometry below
      } else {
        o.*(integer->member) = static_cast<int>(v);
      }
      EXPECT_FALSE(RangeProblem(spec, o).empty()) << spec.key << " = " << v;
      try {
        validate(o);
        ADD_FAILURE() << spec.key << " = " << v << " passes Validate";
      } catch (const OptionsError& e) {
        EXPECT_EQ(e.parameter(), spec.key) << e.what();
      }
    }
  }
}

TEST(OptionTables, ValidateChecksEveryBoundOfEveryTable) {
  ExpectEachBoundChecked<clustering::ClusteringOptions>(
      clustering::ClusteringOptionTable(), {}, [](const auto& o) { clustering::Validate(o); });
  ExpectEachBoundChecked<mapping::MappingOptions>(
      mapping::MappingOptionTable(), {},
      [](const auto& o) { mapping::Validate(o, mapping::FusionOptions{}); });
  ExpectEachBoundChecked<mapping::FusionOptions>(
      mapping::FusionOptionTable(), {},
      [](const auto& o) { mapping::Validate(mapping::MappingOptions{}, o); });
}

TEST(OptionTables, TheBeamGeometryIsCheckedWhole) {
  clustering::ClusteringOptions o;
  o.scan_first_angle_deg = -90.0;
  o.scan_increment_deg = 1.0;
  o.scan_max_range_m = 2000.0;
  try {
    clustering::Validate(o);
    ADD_FAILURE() << "accepted";
  } catch (const OptionsError& e) {
    EXPECT_EQ(e.parameter(), "clustering.scan_max_range_m");
  }
  o.scan_max_range_m = 30.0;
  EXPECT_NO_THROW(clustering::Validate(o));
  o.scan_increment_deg = 0.0;
  EXPECT_THROW(clustering::Validate(o), OptionsError);
}

TEST(OptionTables, CrossKeyRangesStayInValidate) {
  clustering::ClusteringOptions c;
  c.alpha_min = 0.5;  // in [0, 1] but above alpha0
  try {
    clustering::Validate(c);
    ADD_FAILURE() << "accepted";
  } catch (const OptionsError& e) {
    EXPECT_STREQ(e.what(), "clustering.alpha_min: must be in [0, clustering.alpha0] (got 0.5)");
  }
  mapping::FusionOptions f;
  f.c_l = 0.6;  // >= 0, but above phi^-1(alpha_high) / c_a - epsilon
  EXPECT_THROW(mapping::Validate(mapping::MappingOptions{}, f), OptionsError);
}

}  // namespace
}  // namespace ratem::config
