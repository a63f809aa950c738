// The [world] and [scenario] keys: a file and the command line reach the
// options, a bad value names its key, and the defaults are the options'.
#include "world/world_config.h"

#include <gtest/gtest.h>

#include <string>

#include "common/options_error.h"
#include "sim/scenario_config.h"

namespace ratem::config {
namespace {

// The message of the ConfigError `apply` throws, or "" if it throws none.
template <typename Apply>
std::string ErrorOf(Apply apply) {
  try {
    apply();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

std::string DefaultOf(const Schema& schema, const std::string& key) {
  for (const Schema::KeyInfo& k : schema.Keys()) {
    if (k.key == key)
      return k.default_text;
  }
  return "(no key " + key + ")";
}

TEST(WorldConfig, FileAndFlagReachTheOptions) {
  world::WorldOptions o;
  Schema schema;
  BindWorldOptions(schema, &o);
  schema.ApplyToml("[world]\nseed = 7\nlaser_hz = 10\nsonar_count = 8\nexternal = false\n",
                   "w.toml");
  EXPECT_EQ(o.seed, 7u);
  EXPECT_DOUBLE_EQ(o.laser_hz, 10.0);
  EXPECT_EQ(o.sonar_count, 8);
  EXPECT_FALSE(o.external);
  schema.ApplyOverride("world.laser_hz", "12.5");
  schema.ApplyOverride("world.speed_mps", "1");
  EXPECT_DOUBLE_EQ(o.laser_hz, 12.5);
  EXPECT_DOUBLE_EQ(o.speed_mps, 1.0);
  EXPECT_NO_THROW(world::Validate(o));
}

TEST(WorldConfig, BadValueNamesTheKeyAndLine) {
  world::WorldOptions o;
  Schema schema;
  BindWorldOptions(schema, &o);
  EXPECT_EQ(ErrorOf([&] { schema.ApplyToml("[world]\nseed = 2\n\nlaser_hz = 0\n", "w.toml"); }),
            "w.toml:4: key 'world.laser_hz': must be in (0, 1000] Hz (got 0)");
  EXPECT_EQ(ErrorOf([&] { schema.ApplyOverride("world.sonar_count", "5000"); }),
            "command line: key 'world.sonar_count': must be in [1, 4096] (got 5000)");
  EXPECT_EQ(ErrorOf([&] { schema.ApplyToml("world.seed = -1\n", "w.toml"); }),
            "w.toml:1: key 'world.seed': integer -1 out of range (must be >= 0)");
  EXPECT_EQ(ErrorOf([&] { schema.ApplyToml("world.duration_s = \"long\"\n", "w.toml"); }),
            "w.toml:1: key 'world.duration_s': expected a float, got string \"long\"");
}

TEST(WorldConfig, DefaultsAreTheOptions) {
  const world::WorldOptions defaults;
  world::WorldOptions o;
  Schema schema;
  BindWorldOptions(schema, &o);
  EXPECT_EQ(schema.Keys().size(), 15u);
  EXPECT_EQ(DefaultOf(schema, "world.seed"), "1");
  EXPECT_EQ(DefaultOf(schema, "world.duration_s"), "600.0");
  EXPECT_EQ(DefaultOf(schema, "world.laser_beams"), "90");
  EXPECT_EQ(DefaultOf(schema, "world.external"), "true");
  schema.ApplyToml("", "empty.toml");
  EXPECT_EQ(o.seed, defaults.seed);
  EXPECT_EQ(o.duration_s, defaults.duration_s);
  EXPECT_EQ(o.laser_hz, defaults.laser_hz);
  EXPECT_EQ(o.external_beams, defaults.external_beams);
  EXPECT_EQ(o.laser_noise_m, defaults.laser_noise_m);
}

TEST(ScenarioConfig, FileAndFlagReachTheOptionsAndBadValuesNameTheKey) {
  sim::ScenarioOptions o;
  Schema schema;
  BindScenarioOptions(schema, &o);
  EXPECT_EQ(DefaultOf(schema, "scenario.scenario"), "\"predictable\"");
  EXPECT_EQ(DefaultOf(schema, "scenario.events"), "3000");
  schema.ApplyToml("[scenario]\nscenario = \"bifurcation\"\nevents = 200\nlag = 0.5\n", "s.toml");
  schema.ApplyOverride("scenario.missing", "0.1");
  EXPECT_EQ(o.scenario, "bifurcation");
  EXPECT_EQ(o.events, 200u);
  EXPECT_DOUBLE_EQ(o.lag, 0.5);
  EXPECT_DOUBLE_EQ(o.missing, 0.1);
  EXPECT_EQ(ErrorOf([&] { schema.ApplyToml("[scenario]\n\nscenario = \"zigzag\"\n", "s.toml"); }),
            "s.toml:3: key 'scenario.scenario': must be \"random\", \"predictable\" or "
            "\"bifurcation\" (got string \"zigzag\")");
  EXPECT_EQ(ErrorOf([&] { schema.ApplyOverride("scenario.jitter", "1.5"); }),
            "command line: key 'scenario.jitter': must be in [0, 1) (got 1.5)");
}

// Validate, for options set outside a config (the programs' short flags),
// names the field as the options struct spells it: ratem-world's field, and
// ratem-sim's flag.
TEST(ScenarioConfig, ValidateNamesTheFieldOrFlag) {
  const auto message = [](const auto& options) -> std::string {
    try {
      Validate(options);
    } catch (const OptionsError& e) {
      return e.what();
    }
    return "";
  };
  world::WorldOptions w;
  w.duration_s = -1;
  EXPECT_EQ(message(w), "duration_s: must be >= 0 seconds (got -1)");
  w = {};
  w.sonar_range_m = 1000;
  EXPECT_EQ(message(w), "sonar_range_m: must be in (0, 100] m (got 1000)");
  sim::ScenarioOptions s;
  s.scenario = "chaotic";
  EXPECT_EQ(message(s),
            "--scenario: must be \"random\", \"predictable\" or \"bifurcation\" (got \"chaotic\")");
  s = {};
  s.superimposed = 1;
  EXPECT_EQ(message(s), "--superimposed: must be in [0, 1) (got 1)");
  s = {};
  s.stall = 0.96;  // 1 - jitter = 0.95
  EXPECT_EQ(message(s), "--stall: must be in [0, 1 - jitter) intervals (got 0.96)");
  s.stall = -1;
  EXPECT_EQ(message(s), "--stall: must be >= 0 intervals (got -1)");
}

}  // namespace
}  // namespace ratem::config
