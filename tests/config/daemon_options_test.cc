// ratemd's keys: bound from the option tables of daemon_options.cc beside the
// algorithm's; bad keys and values of each section get clear errors.
#include "daemon_options.h"

#include <gtest/gtest.h>

#include <string>

#include "config/schema.h"

namespace ratem::daemon {
namespace {

std::string FileError(const std::string& text) {
  DaemonOptions o;
  config::Schema schema;
  BindDaemonOptions(schema, &o);
  try {
    schema.ApplyToml(text, "d.toml");
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(DaemonOptionTables, AnUnknownKeyIsNamedWithTheClosestKey) {
  EXPECT_EQ(FileError("[net]\nheartbeat_m = 100\n"),
            "d.toml:2: unknown key 'net.heartbeat_m' (did you mean 'net.heartbeat_ms'?)");
  EXPECT_EQ(FileError("[sesion]\nrekey_after_s = 10\n"),
            "d.toml:2: unknown key 'sesion.rekey_after_s' (did you mean "
            "'session.rekey_after_s'?)");
}

TEST(DaemonOptionTables, AValueOutOfItsRangeIsRefusedAtItsLine) {
  EXPECT_EQ(FileError("[net]\nheartbeat_ms = 5\n"),
            "d.toml:2: key 'net.heartbeat_ms': must be in [10, 60000] (got 5)");
  EXPECT_EQ(FileError("status.max_sources = 0\n"),
            "d.toml:1: key 'status.max_sources': must be in [1, 65536] (got 0)");
  EXPECT_EQ(FileError("input.max_skew_s = 0\n"),
            "d.toml:1: key 'input.max_skew_s': must be > 0 (got 0)");
  EXPECT_EQ(FileError("output.ttl = 33\n"),
            "d.toml:1: key 'output.ttl': must be in [0, 32] (got 33)");
  EXPECT_EQ(FileError("session.rekey_after_s = 0.5\n"),
            "d.toml:1: key 'session.rekey_after_s': must be in [1, 86400] seconds (got 0.5)");
  EXPECT_EQ(FileError("snapshot.interval_s = -1\n"),
            "d.toml:1: key 'snapshot.interval_s': must be >= 0 seconds (got -1)");
  EXPECT_EQ(FileError("realtime.priority = 100\n"),
            "d.toml:1: key 'realtime.priority': must be in [0, 99] (got 100)");
  EXPECT_EQ(FileError("clustering.t_edge = 1\n"),
            "d.toml:1: key 'clustering.t_edge': must be in (0, 1) (got 1)");
  EXPECT_EQ(FileError("net.max_peers = \"many\"\n"),
            "d.toml:1: key 'net.max_peers': expected an integer, got string \"many\"");
}

TEST(DaemonOptionTables, RangesAcrossKeysStayInValidate) {
  DaemonOptions o;
  o.node.name = "a";
  o.session.reject_after_s = 100.0;  // in its range, below rekey_after_s
  try {
    Validate(o);
    ADD_FAILURE() << "accepted";
  } catch (const OptionsError& e) {
    EXPECT_EQ(e.parameter(), "session.reject_after_s");
  }
}

}  // namespace
}  // namespace ratem::daemon
