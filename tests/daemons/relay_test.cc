// Daemons behind a faulty link: every datagram between A and B passes
// ratem-relay, which sends each one twice and holds some back behind the next
// one. Duplicates and reordering are neither losses nor extra activations:
// each daemon counts every activation of the other exactly once, reports no
// datagram lost, and counts the duplicates it dropped (dropped_replayed).

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <thread>

#include "harness.h"
#include "sim/events_csv.h"
#include "sim/scenario.h"

namespace ratem::testing {
namespace {

using std::chrono::milliseconds;

constexpr int kHeartbeatMs = 100;
constexpr int kTimeoutMs = 400;
constexpr int kEvents = 500;  // per modality: 5 s at 1 s intervals sent every 10 ms

double ActivationsFrom(const Json& status, const std::string& name) {
  const Json* p = PeerIn(status, name);
  return p != nullptr ? (*p)["activations_received"].num() : -1.0;
}

double LostFrom(const Json& status, const std::string& name) {
  const Json* p = PeerIn(status, name);
  return p != nullptr ? (*p)["datagrams_lost"].num() : -1.0;
}

double HitRate(const Json& s) {
  return s["predictions"].num() > 0 ? s["hits"].num() / s["predictions"].num() : 0.0;
}

Json ReadJsonFile(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  const std::string text = s.str();
  if (text.empty())
    return {};
  return JsonParser(text).Parse();
}

TEST(RelayTest, DuplicatedAndReorderedDatagramsAreCountedOnceAndNotLost) {
  TempDir dir;
  const DaemonPorts a = FreePorts(), b = FreePorts();
  const int relay_port = FreeUdpPort();
  const std::string relay = "127.0.0.1:" + std::to_string(relay_port);
  const fs::path relay_stats = dir.path() / "relay.json";

  // On the sensors' clock, so that what the maps learn does not hang on this
  // machine's scheduling (the relay's holding back shifts arrivals by
  // milliseconds). The figures asserted are counts anyway.
  std::vector<std::string> extra = {"--net.heartbeat_ms=" + std::to_string(kHeartbeatMs),
                                    "--net.peer_timeout_ms=" + std::to_string(kTimeoutMs),
                                    "--input.use_sample_time=true", "--node.warmup=200"};
  for (const std::string& f : RealtimeFlags())
    extra.push_back(f);

  // B first, so that the relay never sends into a closed port; B names no
  // peer: it hears of A only through the relay, and answers where A's
  // datagrams come from, the relay's socket for A.
  auto pb = StartDaemon("B", b, {}, dir.path(), extra);
  ASSERT_FALSE(
      WaitFor(b, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << pb->Log();
  Process pr(RealtimeFeeder({Binary("ratem-relay").string(), "--listen", relay, "--to",
                             b.peer_address(), "--duplicate", "1.0", "--reorder", "0.2", "--seed",
                             "7", "--stats", relay_stats.string()}),
             dir.path() / "relay.log");
  std::this_thread::sleep_for(milliseconds(100));
  ASSERT_TRUE(pr.Running()) << pr.Log();
  auto pa = StartDaemon("A", a, {relay}, dir.path(), extra);

  const Json a0 =
      WaitFor(a, dir.path(), milliseconds(3000), [](const Json& s) { return PeerAlive(s, "B"); });
  const Json b0 =
      WaitFor(b, dir.path(), milliseconds(3000), [](const Json& s) { return PeerAlive(s, "A"); });
  ASSERT_TRUE(PeerAlive(a0, "B")) << pa->Log() << pr.Log();
  ASSERT_TRUE(PeerAlive(b0, "A")) << pb->Log() << pr.Log();
  // All their traffic goes through the relay: A knows B at the relay's
  // address, B knows A at the relay's socket for A, not at A's own.
  EXPECT_EQ((*PeerIn(a0, "B"))["address"].str(), relay);
  EXPECT_NE((*PeerIn(b0, "A"))["address"].str(), a.peer_address());
  EXPECT_EQ(a0["peers"].array().size(), 1u);
  EXPECT_EQ(b0["peers"].array().size(), 1u);
  // Each listed the other alive before any event: every event either daemon
  // takes from now on makes one activation for the other (ratemd sends one
  // per local event to each alive peer), so the counts must match exactly.
  ASSERT_EQ(a0["events_in"].num(), 0);
  ASSERT_EQ(b0["events_in"].num(), 0);

  sim::ScenarioOptions o;
  o.scenario = "bifurcation";
  o.events = static_cast<std::size_t>(kEvents);
  o.seed = 1;
  const fs::path events = dir.path() / "bifurcation.csv";
  {
    std::ofstream out(events);
    sim::WriteEventsCsv(sim::MakeScenario(o), out);
  }
  const CommandResult fed =
      RunCommand(RealtimeFeeder({Binary("ratem-feed").string(), "--events", events.string(),
                                 "--speed", "100", "--with-time", "--to", "A=" + a.input_address(),
                                 "--to", "B=" + b.input_address()}),
                 dir.path());
  ASSERT_EQ(fed.code, 0) << fed.out;

  // The last activations may still be held back in the relay (at most its
  // hold time, 100 ms): wait until both counts settle on the events.
  const Json sa = WaitFor(a, dir.path(), milliseconds(3000), [](const Json& s) {
    return s["events_in"].num() == kEvents && ActivationsFrom(s, "B") >= kEvents;
  });
  const Json sb = WaitFor(b, dir.path(), milliseconds(3000), [](const Json& s) {
    return s["events_in"].num() == kEvents && ActivationsFrom(s, "A") >= kEvents;
  });
  ASSERT_FALSE(sa.is_null());
  ASSERT_FALSE(sb.is_null());
  std::this_thread::sleep_for(milliseconds(300));  // anything more would come now
  const Json fa = Status(a, dir.path()), fb = Status(b, dir.path());
  ASSERT_FALSE(fa.is_null());
  ASSERT_FALSE(fb.is_null());

  pr.Signal(SIGTERM);
  EXPECT_EQ(pr.Wait(milliseconds(2000)), 0) << pr.Log();
  const Json rs = ReadJsonFile(relay_stats);
  const Json& up = rs["upstream"];      // A -> B
  const Json& down = rs["downstream"];  // B -> A

  std::printf(
      "through ratem-relay (every datagram twice, 20 %% held back behind the next), "
      "bifurcation, %d events each:\n"
      "  A: events %g, activations from B %g, lost %g, dropped_replayed %g, hits/pred %.4f\n"
      "  B: events %g, activations from A %g, lost %g, dropped_replayed %g, hits/pred %.4f\n"
      "  relay A->B: received %g, forwarded %g, duplicated %g, reordered %g; "
      "B->A: received %g, forwarded %g, duplicated %g, reordered %g\n",
      kEvents, fa["events_in"].num(), ActivationsFrom(fa, "B"), LostFrom(fa, "B"),
      fa["dropped_replayed"].num(), HitRate(fa), fb["events_in"].num(), ActivationsFrom(fb, "A"),
      LostFrom(fb, "A"), fb["dropped_replayed"].num(), HitRate(fb), up["received"].num(),
      up["forwarded"].num(), up["duplicated"].num(), up["reordered"].num(), down["received"].num(),
      down["forwarded"].num(), down["duplicated"].num(), down["reordered"].num());

  // The relay did what it was asked: every datagram twice, some reordered,
  // nothing dropped.
  ASSERT_FALSE(rs.is_null()) << pr.Log();
  for (const Json* d : {&up, &down}) {
    // At most one datagram per direction was still held back at the stop.
    EXPECT_LE((*d)["forwarded"].num(), 2 * (*d)["received"].num());
    EXPECT_GE((*d)["forwarded"].num(), 2 * (*d)["received"].num() - 2);
    EXPECT_EQ((*d)["forwarded"].num(), 2 * (*d)["duplicated"].num());
    EXPECT_GT((*d)["reordered"].num(), 0);
    EXPECT_EQ((*d)["dropped"].num(), 0);
    EXPECT_EQ((*d)["queue_full"].num(), 0);
    EXPECT_EQ((*d)["orphaned"].num(), 0);
    EXPECT_EQ((*d)["send_errors"].num(), 0);
  }
  EXPECT_GE(up["received"].num(), kEvents);  // A's activations at least
  EXPECT_GE(down["received"].num(), kEvents);

  // Neither daemon lost sight of the other on the way: no event of either
  // was sent while the other was not alive.
  EXPECT_TRUE(PeerAlive(fa, "B"));
  EXPECT_TRUE(PeerAlive(fb, "A"));
  EXPECT_EQ(pa->Log().find("peer B not heard"), std::string::npos) << pa->Log();
  EXPECT_EQ(pb->Log().find("peer A not heard"), std::string::npos) << pb->Log();
  EXPECT_EQ(pa->Log().find("peer B said bye"), std::string::npos);
  EXPECT_EQ(pb->Log().find("peer A said bye"), std::string::npos);

  // Each activation counted once: not twice for its duplicate, none lost.
  EXPECT_EQ(fa["events_in"].num(), kEvents);
  EXPECT_EQ(fb["events_in"].num(), kEvents);
  EXPECT_EQ(ActivationsFrom(fb, "A"), fa["events_in"].num());
  EXPECT_EQ(ActivationsFrom(fa, "B"), fb["events_in"].num());
  // Duplicates and reordering are not losses.
  EXPECT_EQ(LostFrom(fb, "A"), 0);
  EXPECT_EQ(LostFrom(fa, "B"), 0);
  // Every datagram came twice, so each daemon dropped at least one duplicate
  // per activation it took, and at most one per datagram the relay doubled
  // towards it. (num() is -1 while the daemon does not report the field.)
  EXPECT_GT(fb["dropped_replayed"].num(), 0);
  EXPECT_GT(fa["dropped_replayed"].num(), 0);
  EXPECT_GE(fb["dropped_replayed"].num(), ActivationsFrom(fb, "A"));
  EXPECT_LE(fb["dropped_replayed"].num(), up["duplicated"].num());
  EXPECT_GE(fa["dropped_replayed"].num(), ActivationsFrom(fa, "B"));
  EXPECT_LE(fa["dropped_replayed"].num(), down["duplicated"].num());
}

TEST(RelayTest, BadArgumentsExitTwo) {
  TempDir dir;
  const std::string relay = Binary("ratem-relay").string();
  const std::string to = "127.0.0.1:" + std::to_string(FreeUdpPort());
  const std::string listen = "127.0.0.1:" + std::to_string(FreeUdpPort());
  for (const std::vector<std::string>& argv : std::vector<std::vector<std::string>>{
           {relay, "--to", to},
           {relay, "--listen", listen, "--to", "127.0.0.1"},
           {relay, "--listen", "nowhere:1", "--to", to},
           {relay, "--listen", listen, "--to", to, "--drop", "1.5"},
           {relay, "--listen", listen, "--to", to, "--duplicate", "-0.1"},
           {relay, "--listen", listen, "--to", to, "--delay-ms", "-1"},
           {relay, "--listen", listen, "--to", to, "--unknown"}}) {
    const CommandResult r = RunCommand(argv, dir.path());
    EXPECT_EQ(r.code, 2) << argv.back() << ": " << r.out;
    EXPECT_FALSE(r.out.empty()) << argv.back();
  }
}

}  // namespace
}  // namespace ratem::testing
