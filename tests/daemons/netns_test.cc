// Several hosts on one machine: each ratemd in its own network namespace,
// created by this test and linked by a bridge in another namespace; the
// daemons find each other by multicast only. Needs root (CI runs as root);
// skipped with a message where namespaces cannot be created.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <thread>

#include "harness.h"
#include "io/events_csv.h"
#include "sim/scenario.h"

namespace ratem::testing {
namespace {

using std::chrono::milliseconds;

// Namespaces ratem-<pid>-{br,a,b}, removed on destruction.
class Hosts {
 public:
  explicit Hosts(const fs::path& dir) : dir_(dir), prefix_("ratem-" + std::to_string(getpid())) {
    subnet_ = "10.213." + std::to_string(getpid() % 200 + 20);
  }
  ~Hosts() {
    for (const std::string& ns : made_)
      Run({"ip", "netns", "delete", ns});
  }
  std::string ns(const std::string& host) const { return prefix_ + "-" + host; }
  std::string address(int host) const { return subnet_ + "." + std::to_string(host); }

  // Creates the bridge namespace and one namespace per host; false (with the
  // reason in `why`) when this machine does not allow it.
  bool Create(int hosts, std::string* why) {
    if (geteuid() != 0) {
      *why = "not root: network namespaces need CAP_SYS_ADMIN";
      return false;
    }
    if (!Make(ns("br"), why))
      return false;
    if (!Ok({"ip", "-n", ns("br"), "link", "add", "br0", "type", "bridge"}, why) ||
        !Ok({"ip", "-n", ns("br"), "link", "set", "br0", "type", "bridge", "mcast_snooping", "0"},
            why) ||
        !Ok({"ip", "-n", ns("br"), "link", "set", "br0", "up"}, why) ||
        !Ok({"ip", "-n", ns("br"), "addr", "add", address(254) + "/24", "dev", "br0"}, why)) {
      return false;
    }
    for (int h = 1; h <= hosts; ++h) {
      const std::string host = ns(std::to_string(h));
      const std::string inner = "eth" + std::to_string(h), outer = "port" + std::to_string(h);
      if (!Make(host, why) ||
          !Ok({"ip", "-n", ns("br"), "link", "add", outer, "type", "veth", "peer", "name", inner},
              why) ||
          !Ok({"ip", "-n", ns("br"), "link", "set", inner, "netns", host}, why) ||
          !Ok({"ip", "-n", ns("br"), "link", "set", outer, "master", "br0", "up"}, why) ||
          !Ok({"ip", "-n", host, "addr", "add", address(h) + "/24", "dev", inner}, why) ||
          !Ok({"ip", "-n", host, "link", "set", inner, "up"}, why) ||
          !Ok({"ip", "-n", host, "link", "set", "lo", "up"}, why) ||
          !Ok({"ip", "-n", host, "route", "add", "224.0.0.0/4", "dev", inner}, why)) {
        return false;
      }
    }
    return true;
  }

 private:
  int Run(const std::vector<std::string>& argv) { return RunCommand(argv, dir_).code; }
  bool Ok(const std::vector<std::string>& argv, std::string* why) {
    const CommandResult r = RunCommand(argv, dir_);
    if (r.code == 0)
      return true;
    *why = argv[0] + " " + argv[1] + " " + argv[2] + " ...: " + r.out;
    return false;
  }
  bool Make(const std::string& name, std::string* why) {
    if (!Ok({"ip", "netns", "add", name}, why))
      return false;
    made_.push_back(name);
    return true;
  }
  fs::path dir_;
  std::string prefix_;
  std::string subnet_;
  std::vector<std::string> made_;
};

TEST(NetnsTest, BifurcationAcrossHostsFoundByMulticast) {
  TempDir dir;
  Hosts hosts(dir.path());
  std::string why;
  if (!hosts.Create(2, &why))
    GTEST_SKIP() << "network namespaces unavailable here: " << why;

  const double interval = kBifurcationInterval;
  const std::string group = "239.255.77.1:7600";
  std::vector<DaemonPorts> ports(2);
  // Off loopback a port needs a key or identities. Multicast carries no
  // sessions, so the peers go unauthenticated (allowed: the namespaces are
  // this test's own network); the sensor ports take sessions under a key,
  // across the bridge.
  const fs::path key = dir.path() / "ratem.key";
  ASSERT_EQ(RunCommand({Binary("ratemctl").string(), "keygen", key.string()}, dir.path()).code, 0);
  std::vector<std::unique_ptr<Process>> daemons;
  const char* names[] = {"A", "B"};
  for (int h = 0; h < 2; ++h) {
    ports[h].peer = 7500;
    ports[h].input = 7502;
    ports[h].status = 7501;
    ports[h].host = hosts.address(h + 1);
    ports[h].prefix = {"ip", "netns", "exec", hosts.ns(std::to_string(h + 1))};
    std::vector<std::string> flags = {
        "--net.multicast=" + group,
        "--net.interface=" + hosts.address(h + 1),
        "--net.heartbeat_ms=100",
        "--net.peer_timeout_ms=400",
        "--net.allow_unauthenticated=true",
        "--input.key_file=" + key.string(),
        "--mapping.t_pmax_s=" + std::to_string(kPrecisionFloor * interval),
        "--node.warmup=300"};
    for (const std::string& f : RealtimeFlags())
      flags.push_back(f);
    daemons.push_back(StartDaemon(names[h], ports[h], {}, dir.path(), flags));
  }
  for (int h = 0; h < 2; ++h) {
    const Json s = WaitFor(ports[h], dir.path(), milliseconds(5000),
                           [&](const Json& j) { return PeerAlive(j, names[1 - h]); });
    ASSERT_TRUE(PeerAlive(s, names[1 - h]))
        << names[h] << " never heard " << names[1 - h] << " by multicast:\n"
        << daemons[h]->Log();
    const Json* p = PeerIn(s, names[1 - h]);
    EXPECT_EQ(Str(*p, "address"), ports[1 - h].peer_address());
  }

  // One feeder on the bridge's own address reaches both hosts' sensor ports.
  sim::ScenarioOptions o;
  o.scenario = "bifurcation";
  o.events = 1000;
  const fs::path events = dir.path() / "bifurcation.csv";
  {
    std::ofstream out(events);
    io::WriteEventsCsv(sim::MakeScenario(o), out);
  }
  std::vector<std::string> feed = {"ip", "netns", "exec", hosts.ns("br")};
  for (const std::string& a :
       RealtimeFeeder({Binary("ratem-feed").string(), "--events", events.string(), "--speed",
                       std::to_string(1.0 / interval), "--key-file", key.string(), "--to",
                       "A=" + ports[0].input_address(), "--to", "B=" + ports[1].input_address()}))
    feed.push_back(a);
  const CommandResult fed = RunCommand(feed, dir.path());
  ASSERT_EQ(fed.code, 0) << fed.out;
  std::this_thread::sleep_for(milliseconds(200));
  const Json a = Status(ports[0], dir.path()), b = Status(ports[1], dir.path());
  const auto rate = [](const Json& s) { return Num(s, "hits") / Num(s, "predictions"); };
  std::printf(
      "netns bifurcation (multicast discovery, interval %.0f ms, 1000 events, warm-up "
      "300, SCHED_FIFO %s):\n  A: hits/predictions %.4f   paper: 95 %%\n  B: hits/predictions %.4f "
      "  "
      "paper: 100 %%\n",
      interval * 1000, RealtimeAllowed() ? "on" : "off", rate(a), rate(b));
  EXPECT_EQ(Num(a, "events_in"), 1000);
  EXPECT_EQ(Num(b, "events_in"), 1000);
  EXPECT_GE(rate(a), 0.92);
  EXPECT_LE(rate(a), 0.97);
  EXPECT_GE(rate(b), 0.97);
}

}  // namespace
}  // namespace ratem::testing
