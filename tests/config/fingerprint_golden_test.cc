// The snapshot fingerprint of many option sets, every format, against a
// golden file written by the build before the fingerprint was made from the
// option tables: a snapshot written then must still load, so the parameter
// lists and hashes must stay exactly these.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "config/algorithm_config.h"
#include "config/schema.h"
#include "node/modality_node.h"
#include "persist/snapshot.h"

namespace ratem::persist {
namespace {

using clustering::Features;

const std::string kGolden = std::string(RATEM_SOURCE_DIR) + "/tests/data/fingerprints.txt";

// One option set per line of the golden file, named.
std::vector<std::pair<std::string, node::NodeOptions>> Cases() {
  std::vector<std::pair<std::string, node::NodeOptions>> cases;
  const auto add = [&cases](std::string name, const std::function<void(node::NodeOptions&)>& f) {
    node::NodeOptions o;
    f(o);
    cases.emplace_back(std::move(name), o);
  };
  add("defaults", [](auto&) {});
  const Features all[] = {Features::kRaw,       Features::kSorted,    Features::kHistogram,
                          Features::kFft,       Features::kPairs,     Features::kSignedPairs,
                          Features::kScanMatch, Features::kForeground};
  for (const Features f : all) {
    for (int variant = 0; variant < 8; ++variant) {
      add(std::string(clustering::FeaturesName(f)) + "/" + std::to_string(variant),
          [f, variant](node::NodeOptions& o) {
            auto& c = o.clustering;
            c.features = f;
            c.precision_auto = (variant & 1) != 0;
            c.match_inliers_auto = (variant & 2) == 0;
            if ((variant & 4) != 0) {
              c.scan_first_angle_deg = -90.0;
              c.scan_increment_deg = 0.5;
              c.scan_max_range_m = 30.0;
              c.scan_fov_deg = 270.0;
            }
          });
    }
  }
  add("every value changed", [](node::NodeOptions& o) {
    auto& c = o.clustering;
    c.alpha0 = 0.2;
    c.lambda = 0.3;
    c.precision = 0.5000000001;
    c.epsilon = 2.0;
    c.neighbours = 4;
    c.h_alpha = 50.0;
    c.h_edge = 10.0;
    c.t_edge = 0.1;
    c.search = clustering::Search::kExact;
    c.hysteresis = 0.9;
    c.alpha_min = 0.01;
    c.max_cells = 99;
    c.feature_bins = 8;
    c.feature_range = 3.5;
    c.auto_samples = 40;
    c.auto_factor = 1.5;
    c.place_radius_m = 0.75;
    c.match_window_m = 2.0;
    c.match_window_deg = 30.0;
    c.match_inliers = 0.6;
    c.match_auto_scans = 20;
    c.match_auto_factor = 0.7;
    c.match_free_space = 0.8;
    c.match_ambiguity = 0.9;
    c.match_candidates = 5;
    c.match_cache = 64;
    c.foreground_margin_m = 0.25;
    c.foreground_adopt_samples = 50;
    auto& m = o.mapping;
    m.c_a = 3.5;
    m.epsilon = 0.02;
    m.alpha_high = 0.85;
    m.alpha_low = 0.06;
    m.lambda0 = 0.4;
    m.c_lambda = 0.9;
    m.lambda_min = 0.03;
    m.c_d = 0.2;
    m.t_pmax_s = 0.2;
    m.sigma0_factor = 0.3;
    m.c_t = 0.25;
    m.tau_min = 0.4;
    m.tau_max = 3.0;
    m.predict_strongest_wave = false;
    m.predict_fallback = false;
    m.repair_chains = false;
    m.edge_min_weight = 0.1;
    m.max_receptors = 99;
    m.max_edges = 999;
    m.consolidate = false;
    m.context_depth = 4;
    m.forecast_practice = 3;
    o.fusion.c_l = 0.2;
    o.fusion.c_m = 2.0;
    o.fusion.max_modalities = 3;
    o.name = "sonar";
    o.h_window = 7;
    o.warmup = 30;
  });
  return cases;
}

// The hash of every case at every format, and its parameter list at the
// current format, as the golden file holds them.
std::string Render() {
  std::ostringstream out;
  for (const auto& [name, options] : Cases()) {
    for (std::uint32_t format = 1; format <= kSnapshotFormat; ++format) {
      const Fingerprint f = ParametersFingerprint(options, format);
      char hash[32];
      std::snprintf(hash, sizeof hash, "%016llx", static_cast<unsigned long long>(f.hash));
      out << name << " format " << format << " " << hash << "\n";
      if (format != kSnapshotFormat)
        continue;
      for (const Parameter& p : f.parameters)
        out << "  " << p.key << "=" << p.value << (p.implied ? " (implied)" : "") << "\n";
    }
  }
  return out.str();
}

TEST(SnapshotFingerprintGolden, EqualsTheFingerprintsOfTheBuildBeforeTheTables) {
  if (const char* path = std::getenv("RATEM_WRITE_FINGERPRINTS")) {
    std::ofstream(path) << Render();
    GTEST_SKIP() << "wrote " << path;
  }
  std::ifstream in(kGolden);
  ASSERT_TRUE(in) << kGolden;
  std::stringstream golden;
  golden << in.rdbuf();
  EXPECT_EQ(Render(), golden.str());
}

// Options from the algorithm keys of a config file, as ratemd binds them.
node::NodeOptions FromConfig(const std::string& path) {
  node::NodeOptions options;
  options.name = "laser";
  config::Schema schema;
  config::BindClusteringOptions(schema, &options.clustering);
  config::BindMappingOptions(schema, &options.mapping, &options.fusion);
  schema.ApplyFile(path);
  return options;
}

TEST(SnapshotFingerprintGolden, ASnapshotRatemdWroteBeforeTheTablesLoads) {
  const std::string base = std::string(RATEM_SOURCE_DIR) + "/tests/data/snapshot-v5-pairs-auto";
  const node::NodeOptions options = FromConfig(base + ".toml");
  const SnapshotFile file = ReadSnapshot(base + ".snp");
  EXPECT_EQ(file.format, 5u);
  EXPECT_EQ(file.fingerprint.hash, ParametersFingerprint(options, file.format).hash);
  EXPECT_EQ(file.fingerprint.parameters, ParametersFingerprint(options, file.format).parameters);
  const SnapshotData data = LoadSnapshot(base + ".snp", options);
  EXPECT_EQ(data.modality, "laser");

  // One parameter changed: refused, naming it.
  node::NodeOptions other = options;
  other.clustering.scan_fov_deg = 180.0;
  try {
    LoadSnapshot(base + ".snp", other);
    ADD_FAILURE() << "loaded under other options";
  } catch (const SnapshotError& e) {
    EXPECT_EQ(e.kind(), SnapshotError::Kind::kFingerprint);
    EXPECT_NE(std::string(e.what()).find("clustering.scan_fov_deg 270 (snapshot) vs 180 (now)"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace ratem::persist
