#include "peers.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "common/options_error.h"
#include "config/algorithm_config.h"
#include "config/schema.h"
#include "config/toml.h"
#include "daemon_options.h"

namespace ratem::daemon {
namespace {

TEST(PeerTableTest, AliveWhileHeardWithinTheTimeout) {
  PeerTable t(2.0);
  t.AddCandidate("127.0.0.1:7000");
  EXPECT_EQ(t.candidates().size(), 1u);
  EXPECT_TRUE(t.Heard("laser", 1, 1, "127.0.0.1:7000", 10.0));
  EXPECT_TRUE(t.candidates().empty());
  EXPECT_FALSE(t.Heard("laser", 1, 2, "127.0.0.1:7000", 11.0));
  EXPECT_TRUE(t.Expire(12.9).empty());
  EXPECT_EQ(t.Expire(13.1), std::vector<std::string>{"laser"});
  EXPECT_FALSE(t.Find("laser")->alive);
  EXPECT_TRUE(t.Heard("laser", 1, 3, "127.0.0.1:7000", 14.0));  // back: greet again
}

TEST(PeerTableTest, ByeMarksGoneAtOnceAndRestartIsNoticed) {
  PeerTable t(2.0);
  t.Heard("sonar", 1, 1, "127.0.0.1:7001", 0.0);
  t.Bye("sonar");
  EXPECT_FALSE(t.Find("sonar")->alive);
  EXPECT_TRUE(t.Heard("sonar", 2, 1, "127.0.0.1:7001", 1.0));  // a new instance
  EXPECT_EQ(t.Find("sonar")->instance, 2u);
}

TEST(PeerTableTest, SequenceGapsCountLostDatagrams) {
  PeerTable t(2.0);
  t.Heard("ext", 1, 1, "a:1", 0.0);
  t.Heard("ext", 1, 2, "a:1", 0.1);
  t.Heard("ext", 1, 6, "a:1", 0.2);  // 3, 4, 5 lost
  t.Heard("ext", 1, 4, "a:1", 0.3);  // late: not counted again
  t.Heard("ext", 1, 0, "a:1", 0.4);  // multicast: not checked
  t.Heard("ext", 1, 7, "a:1", 0.5);
  EXPECT_EQ(t.Find("ext")->lost, 3u);
  t.Heard("ext", 9, 1, "a:1", 0.6);  // restarted: sequences start again
  t.Heard("ext", 9, 2, "a:1", 0.7);
  EXPECT_EQ(t.Find("ext")->lost, 3u);
}

TEST(LatencyStatsTest, Quantiles) {
  LatencyStats s(100);
  EXPECT_EQ(s.Quantile(0.5), 0.0);
  for (int i = 1; i <= 100; ++i)
    s.Add(i);
  EXPECT_NEAR(s.Quantile(0.5), 50.5, 1.0);
  EXPECT_NEAR(s.Quantile(0.99), 99, 1.0);
  EXPECT_EQ(s.max(), 100);
  for (int i = 0; i < 100; ++i)
    s.Add(1);  // the window moves on
  EXPECT_EQ(s.Quantile(0.99), 1);
  EXPECT_EQ(s.max(), 100);
}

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
    EXPECT_NO_THROW(s.Apply(config::LoadTomlFile(entry.path().string())));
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
  EXPECT_EQ(rejected([](DaemonOptions&) {}), "accepted");
}

}  // namespace
}  // namespace ratem::daemon
