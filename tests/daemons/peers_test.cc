#include <gtest/gtest.h>

#include <filesystem>

#include "common/options_error.h"
#include "config/algorithm_config.h"
#include "config/schema.h"
#include "daemon_options.h"

namespace ratem::daemon {
namespace {

TEST(DaemonOptionsTest, EveryShippedConfigLoadsAndValidates) {
  int daemons = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(RATEM_SOURCE_DIR) + "/config")) {
    if (entry.path().extension() != ".toml")
      continue;
    const std::string name = entry.path().filename().string();
    SCOPED_TRACE(name);
    DaemonOptions o;
    config::Schema s;
    if (name.rfind("sim-", 0) == 0) {
      // ratem-sim parameters: the algorithm sections only.
      config::BindClusteringOptions(s, &o.node.clustering);
      config::BindMappingOptions(s, &o.node.mapping, &o.node.fusion);
      o.node.name = "sim";
    } else {
      BindDaemonOptions(s, &o);
      ++daemons;
    }
    EXPECT_NO_THROW(s.ApplyFile(entry.path().string()));
    EXPECT_NO_THROW(Validate(o));
  }
  EXPECT_GE(daemons, 3);
}

TEST(DaemonOptionsTest, InvalidValuesNameTheKey) {
  const auto rejected = [](auto change) {
    DaemonOptions o;
    o.node.name = "a";
    change(o);
    try {
      Validate(o);
    } catch (const OptionsError& e) {
      return e.parameter();
    }
    return std::string("accepted");
  };
  EXPECT_EQ(rejected([](DaemonOptions& o) { o.net.listen = "127.0.0.1"; }), "net.listen");
  EXPECT_EQ(rejected([](DaemonOptions& o) { o.net.peers = {"x:0"}; }), "net.peers");
  EXPECT_EQ(rejected([](DaemonOptions& o) { o.net.peer_timeout_ms = 10; }), "net.peer_timeout_ms");
  EXPECT_EQ(rejected([](DaemonOptions& o) { o.net.heartbeat_ms = 0; }), "net.heartbeat_ms");
  EXPECT_EQ(rejected([](DaemonOptions& o) { o.status.listen = ""; }), "status.listen");
  EXPECT_EQ(rejected([](DaemonOptions& o) { o.realtime.priority = 100; }), "realtime.priority");
  EXPECT_EQ(rejected([](DaemonOptions& o) { o.node.name = ""; }), "node.name");
  EXPECT_EQ(rejected([](DaemonOptions& o) { o.snapshot.interval_s = -1; }), "snapshot.interval_s");
  EXPECT_EQ(rejected([](DaemonOptions& o) { o.net.max_peers = 0; }), "net.max_peers");
  EXPECT_EQ(rejected([](DaemonOptions& o) { o.net.forget_after_s = 1; }), "net.forget_after_s");
  EXPECT_EQ(rejected([](DaemonOptions& o) { o.input.max_skew_s = 0; }), "input.max_skew_s");
  EXPECT_EQ(rejected([](DaemonOptions& o) { o.status.rate_hz = 0; }), "status.rate_hz");
  EXPECT_EQ(rejected([](DaemonOptions& o) { o.status.max_replies_hz = 0; }),
            "status.max_replies_hz");
  // Without a key: loopback only, unless allowed.
  EXPECT_EQ(rejected([](DaemonOptions& o) { o.net.listen = "0.0.0.0:7500"; }), "net.listen");
  EXPECT_EQ(rejected([](DaemonOptions& o) { o.input.listen = "[::]:7502"; }), "input.listen");
  EXPECT_EQ(rejected([](DaemonOptions& o) {
              o.net.multicast = "239.255.0.1:7600";
              o.net.interface = "10.0.0.1";
            }),
            "net.interface");
  EXPECT_EQ(rejected([](DaemonOptions& o) {
              o.net.listen = "0.0.0.0:7500";
              o.net.allow_unauthenticated = true;
            }),
            "accepted");
  EXPECT_EQ(rejected([](DaemonOptions& o) {
              o.net.listen = "0.0.0.0:7500";
              o.net.key_file = "/etc/ratem/ratem.key";
            }),
            "accepted");
  EXPECT_EQ(rejected([](DaemonOptions& o) { o.net.listen = "[::1]:7500"; }), "accepted");
  EXPECT_EQ(rejected([](DaemonOptions&) {}), "accepted");
}

}  // namespace
}  // namespace ratem::daemon
