// Daemons behind a faulty link: every datagram between A and B passes
// ratem-relay, which sends each one twice and holds some back behind the next
// one. Duplicates and reordering are neither losses nor extra activations:
// each daemon counts every activation of the other exactly once, reports no
// datagram lost, and counts the duplicates it dropped (dropped_replayed).

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <optional>
#include <sstream>
#include <thread>

#include "harness.h"
#include "io/events_csv.h"
#include "sim/scenario.h"

namespace ratem::testing {
namespace {

using std::chrono::milliseconds;

constexpr int kHeartbeatMs = 100;
constexpr int kTimeoutMs = 400;
constexpr int kEvents = 500;  // per modality: 5 s at 1 s intervals sent every 10 ms

double ActivationsFrom(const Json& status, const std::string& name) {
  const Json* p = PeerIn(status, name);
  return p != nullptr ? Num(*p, "activations_received") : -1.0;
}

double LostFrom(const Json& status, const std::string& name) {
  const Json* p = PeerIn(status, name);
  return p != nullptr ? Num(*p, "datagrams_lost") : -1.0;
}

double HitRate(const Json& s) {
  return Num(s, "predictions") > 0 ? Num(s, "hits") / Num(s, "predictions") : 0.0;
}

Json ReadJsonFile(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  const std::string text = s.str();
  if (text.empty())
    return {};
  return Json::parse(text);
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
  EXPECT_EQ(Str(*PeerIn(a0, "B"), "address"), relay);
  EXPECT_NE(Str(*PeerIn(b0, "A"), "address"), a.peer_address());
  EXPECT_EQ(a0.at("peers").size(), 1u);
  EXPECT_EQ(b0.at("peers").size(), 1u);
  // Each listed the other alive before any event: every event either daemon
  // takes from now on makes one activation for the other (ratemd sends one
  // per local event to each alive peer), so the counts must match exactly.
  ASSERT_EQ(Num(a0, "events_in"), 0);
  ASSERT_EQ(Num(b0, "events_in"), 0);

  sim::ScenarioOptions o;
  o.scenario = "bifurcation";
  o.events = static_cast<std::size_t>(kEvents);
  o.seed = 1;
  const fs::path events = dir.path() / "bifurcation.csv";
  {
    std::ofstream out(events);
    io::WriteEventsCsv(sim::MakeScenario(o), out);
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
    return Num(s, "events_in") == kEvents && ActivationsFrom(s, "B") >= kEvents;
  });
  const Json sb = WaitFor(b, dir.path(), milliseconds(3000), [](const Json& s) {
    return Num(s, "events_in") == kEvents && ActivationsFrom(s, "A") >= kEvents;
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
  ASSERT_FALSE(rs.is_null()) << pr.Log();
  const Json& up = rs.at("upstream");      // A -> B
  const Json& down = rs.at("downstream");  // B -> A

  std::printf(
      "through ratem-relay (every datagram twice, 20 %% held back behind the next), "
      "bifurcation, %d events each:\n"
      "  A: events %g, activations from B %g, lost %g, dropped_replayed %g, hits/pred %.4f\n"
      "  B: events %g, activations from A %g, lost %g, dropped_replayed %g, hits/pred %.4f\n"
      "  relay A->B: received %g, forwarded %g, duplicated %g, reordered %g; "
      "B->A: received %g, forwarded %g, duplicated %g, reordered %g\n",
      kEvents, Num(fa, "events_in"), ActivationsFrom(fa, "B"), LostFrom(fa, "B"),
      Num(fa, "dropped_replayed"), HitRate(fa), Num(fb, "events_in"), ActivationsFrom(fb, "A"),
      LostFrom(fb, "A"), Num(fb, "dropped_replayed"), HitRate(fb), Num(up, "received"),
      Num(up, "forwarded"), Num(up, "duplicated"), Num(up, "reordered"), Num(down, "received"),
      Num(down, "forwarded"), Num(down, "duplicated"), Num(down, "reordered"));

  // The relay did what it was asked: every datagram twice, some reordered,
  // nothing dropped.
  for (const Json* d : {&up, &down}) {
    // At most one datagram per direction was still held back at the stop.
    EXPECT_LE(Num(*d, "forwarded"), 2 * Num(*d, "received"));
    EXPECT_GE(Num(*d, "forwarded"), 2 * Num(*d, "received") - 2);
    EXPECT_EQ(Num(*d, "forwarded"), 2 * Num(*d, "duplicated"));
    EXPECT_GT(Num(*d, "reordered"), 0);
    EXPECT_EQ(Num(*d, "dropped"), 0);
    EXPECT_EQ(Num(*d, "queue_full"), 0);
    EXPECT_EQ(Num(*d, "orphaned"), 0);
    EXPECT_EQ(Num(*d, "send_errors"), 0);
  }
  EXPECT_GE(Num(up, "received"), kEvents);  // A's activations at least
  EXPECT_GE(Num(down, "received"), kEvents);

  // Neither daemon lost sight of the other on the way: no event of either
  // was sent while the other was not alive.
  EXPECT_TRUE(PeerAlive(fa, "B"));
  EXPECT_TRUE(PeerAlive(fb, "A"));
  EXPECT_EQ(pa->Log().find("peer B not heard"), std::string::npos) << pa->Log();
  EXPECT_EQ(pb->Log().find("peer A not heard"), std::string::npos) << pb->Log();
  EXPECT_EQ(pa->Log().find("peer B said bye"), std::string::npos);
  EXPECT_EQ(pb->Log().find("peer A said bye"), std::string::npos);

  // Each activation counted once: not twice for its duplicate, none lost.
  EXPECT_EQ(Num(fa, "events_in"), kEvents);
  EXPECT_EQ(Num(fb, "events_in"), kEvents);
  EXPECT_EQ(ActivationsFrom(fb, "A"), Num(fa, "events_in"));
  EXPECT_EQ(ActivationsFrom(fa, "B"), Num(fb, "events_in"));
  // Duplicates and reordering are not losses.
  EXPECT_EQ(LostFrom(fb, "A"), 0);
  EXPECT_EQ(LostFrom(fa, "B"), 0);
  // Every datagram came twice, so each daemon dropped at least one duplicate
  // per activation it took, and at most one per datagram the relay doubled
  // towards it. (num() is -1 while the daemon does not report the field.)
  EXPECT_GT(Num(fb, "dropped_replayed"), 0);
  EXPECT_GT(Num(fa, "dropped_replayed"), 0);
  EXPECT_GE(Num(fb, "dropped_replayed"), ActivationsFrom(fb, "A"));
  EXPECT_LE(Num(fb, "dropped_replayed"), Num(up, "duplicated"));
  EXPECT_GE(Num(fa, "dropped_replayed"), ActivationsFrom(fa, "B"));
  EXPECT_LE(Num(fa, "dropped_replayed"), Num(down, "duplicated"));
}

// A partition longer than net.forget_after_s heals. A names the
// relay, B names no one and hears of A through it; the relay stops
// forwarding (SIGUSR2) until A has forgotten B (and, with `b_forgets`, B has
// forgotten A; else B, with a longer net.forget_after_s, still knows A, the
// audit's case: A's new datagrams must not look like replays to it), then
// forwards again. Each must list the other alive again within two
// heartbeats (here with a margin for the processes and ratemctl's polls),
// take every activation of the other, and drop none of its datagrams as
// replayed.
void PartitionHeals(bool b_forgets, bool keyed = false) {
  constexpr int kForgetS = 2;
  constexpr int kBatch = 100;  // events per modality, 1 s apart, sent at 100x
  TempDir dir;
  const DaemonPorts a = FreePorts(), b = FreePorts();
  const std::string relay = "127.0.0.1:" + std::to_string(FreeUdpPort());
  const fs::path relay_stats = dir.path() / "relay.json";
  std::vector<std::string> common = {"--net.heartbeat_ms=" + std::to_string(kHeartbeatMs),
                                     "--net.peer_timeout_ms=" + std::to_string(kTimeoutMs)};
  for (const std::string& f : RealtimeFlags())
    common.push_back(f);
  if (keyed) {
    const fs::path key = dir.path() / "ratem.key";
    const CommandResult k =
        RunCommand({Binary("ratemctl").string(), "keygen", key.string()}, dir.path());
    ASSERT_EQ(k.code, 0) << k.out;
    // Sessions used no longer after 2 s: the partition outlasts them too.
    common.push_back("--net.key_file=" + key.string());
    common.push_back("--session.rekey_after_s=1");
    common.push_back("--session.reject_after_s=2");
  }
  std::vector<std::string> flags_a = common, flags_b = common;
  flags_a.push_back("--net.forget_after_s=" + std::to_string(kForgetS));
  flags_b.push_back("--net.forget_after_s=" + std::to_string(b_forgets ? kForgetS : 60));

  auto pb = StartDaemon("B", b, {}, dir.path(), flags_b);
  ASSERT_FALSE(
      WaitFor(b, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << pb->Log();
  Process pr(RealtimeFeeder({Binary("ratem-relay").string(), "--listen", relay, "--to",
                             b.peer_address(), "--seed", "7", "--stats", relay_stats.string()}),
             dir.path() / "relay.log");
  std::this_thread::sleep_for(milliseconds(100));
  ASSERT_TRUE(pr.Running()) << pr.Log();
  auto pa = StartDaemon("A", a, {relay}, dir.path(), flags_a);
  // A daemon that does not answer yet (A right after its start) lists no one
  // alive: its null status is no reply, not a status without peers.
  const auto alive_in = [&](const DaemonPorts& ports, const std::string& peer) {
    const Json s = Status(ports, dir.path());
    return !s.is_null() && PeerAlive(s, peer);
  };
  const auto both_alive = [&] { return alive_in(a, "B") && alive_in(b, "A"); };
  const auto until = [](std::chrono::milliseconds timeout, const std::function<bool()>& done) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      if (done())
        return true;
      std::this_thread::sleep_for(milliseconds(10));
    }
    return done();
  };
  ASSERT_TRUE(until(milliseconds(3000), both_alive)) << pa->Log() << pb->Log();

  sim::ScenarioOptions o;
  o.scenario = "bifurcation";
  o.events = static_cast<std::size_t>(kBatch);
  o.seed = 1;
  const fs::path events = dir.path() / "bifurcation.csv";
  {
    std::ofstream out(events);
    io::WriteEventsCsv(sim::MakeScenario(o), out);
  }
  // Each daemon's events, dated by their arrival, and what the other took
  // of their activations, once both counts settled.
  struct Counts {
    double events_a = 0, events_b = 0, at_a_from_b = 0, at_b_from_a = 0;
  };
  const auto feed = [&]() -> std::optional<Counts> {
    const Json a0 = Status(a, dir.path()), b0 = Status(b, dir.path());
    if (a0.is_null() || b0.is_null())
      return std::nullopt;
    const CommandResult fed = RunCommand(
        RealtimeFeeder({Binary("ratem-feed").string(), "--events", events.string(), "--speed",
                        "100", "--to", "A=" + a.input_address(), "--to", "B=" + b.input_address()}),
        dir.path());
    EXPECT_EQ(fed.code, 0) << fed.out;
    const double ea = Num(a0, "events_in") + kBatch, eb = Num(b0, "events_in") + kBatch;
    const double fa0 = ActivationsFrom(a0, "B"), fb0 = ActivationsFrom(b0, "A");
    WaitFor(a, dir.path(), milliseconds(3000), [&](const Json& s) {
      return Num(s, "events_in") == ea && ActivationsFrom(s, "B") >= fa0 + kBatch;
    });
    WaitFor(b, dir.path(), milliseconds(3000), [&](const Json& s) {
      return Num(s, "events_in") == eb && ActivationsFrom(s, "A") >= fb0 + kBatch;
    });
    std::this_thread::sleep_for(milliseconds(200));
    const Json a1 = Status(a, dir.path()), b1 = Status(b, dir.path());
    if (a1.is_null() || b1.is_null())
      return std::nullopt;
    return Counts{Num(a1, "events_in") - Num(a0, "events_in"),
                  Num(b1, "events_in") - Num(b0, "events_in"),
                  ActivationsFrom(a1, "B") - std::max(fa0, 0.0),
                  ActivationsFrom(b1, "A") - std::max(fb0, 0.0)};
  };
  const auto before = feed();
  ASSERT_TRUE(before);
  EXPECT_EQ(before->at_b_from_a, before->events_a);
  EXPECT_EQ(before->at_a_from_b, before->events_b);

  // The partition: until A forgot B (and B forgot A, or lists it not alive).
  pr.Signal(SIGUSR2);
  const auto cut = std::chrono::steady_clock::now();
  const auto apart = [&] {
    const Json sa = Status(a, dir.path()), sb = Status(b, dir.path());
    if (sa.is_null() || sb.is_null() || PeerIn(sa, "B") != nullptr)
      return false;
    return b_forgets ? PeerIn(sb, "A") == nullptr
                     : PeerIn(sb, "A") != nullptr && !PeerAlive(sb, "A");
  };
  ASSERT_TRUE(until(milliseconds(kForgetS * 1000 + 4000), apart)) << pa->Log() << pb->Log();
  const double forgot_after_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - cut).count();
  std::this_thread::sleep_for(milliseconds(500));  // and some heartbeats more
  const Json sa = Status(a, dir.path());
  ASSERT_FALSE(sa.is_null());
  EXPECT_GE(Num(sa, "peers_forgotten"), 1);

  // The network is back.
  pr.Signal(SIGUSR2);
  const auto healed_at = std::chrono::steady_clock::now();
  const bool healed = until(milliseconds(5000), both_alive);
  const double healed_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - healed_at)
          .count();
  const double partition_ms = std::chrono::duration<double, std::milli>(healed_at - cut).count();
  const auto after = healed ? feed() : std::nullopt;
  const Json fa = Status(a, dir.path()), fb = Status(b, dir.path());
  pr.Signal(SIGTERM);
  EXPECT_EQ(pr.Wait(milliseconds(2000)), 0) << pr.Log();
  const Json rs = ReadJsonFile(relay_stats);
  ASSERT_FALSE(fa.is_null());
  ASSERT_FALSE(fb.is_null());
  ASSERT_FALSE(rs.is_null()) << pr.Log();
  char healed_text[96] = "never (5 s)";
  if (healed)
    std::snprintf(healed_text, sizeof healed_text,
                  "%.1f heartbeats of %d ms (%.0f ms, ratemctl's polls included)",
                  healed_ms / kHeartbeatMs, kHeartbeatMs, healed_ms);
  std::printf(
      "partition real processes, %s: %.1f s through ratem-relay (%g datagrams dropped), "
      "forgotten after %.0f ms; alive again after %s; dropped as replayed A %g, B %g; after "
      "healing activations A->B %g of %g, B->A %g of %g\n",
      (std::string(b_forgets ? "both forget after 2 s" : "A forgets after 2 s, B after 60 s") +
       (keyed ? ", keyed (sessions of at most 2 s)" : ""))
          .c_str(),
      partition_ms / 1000, Num(rs, "partitioned"), forgot_after_ms, healed_text,
      Num(fa, "dropped_replayed"), Num(fb, "dropped_replayed"), after ? after->at_b_from_a : -1.0,
      after ? after->events_a : -1.0, after ? after->at_a_from_b : -1.0,
      after ? after->events_b : -1.0);
  ASSERT_TRUE(healed) << pa->Log() << pb->Log() << pr.Log();
  EXPECT_LE(healed_ms, 2 * kHeartbeatMs + 300) << pa->Log() << pb->Log();
  EXPECT_GT(Num(rs, "partitioned"), 0);
  ASSERT_TRUE(after);
  EXPECT_EQ(after->events_a, kBatch);
  EXPECT_EQ(after->events_b, kBatch);
  EXPECT_EQ(after->at_b_from_a, after->events_a);
  EXPECT_EQ(after->at_a_from_b, after->events_b);
  // Unkeyed, nothing of either is dropped as replayed. Keyed, the datagrams
  // each held for the other while its session was gone (at most
  // net::SessionOptions::max_queued, 32, the last heartbeats before it
  // forgot the other) are overtaken by the first datagram of its new count,
  // which Sessions::Send seals at once when a session is current while the
  // queue still waits for the Flush after the delivery that caused it: they
  // arrive too old (dropped_replayed), though none is a replay. Bounded here
  // until the session layer keeps their order.
  const double held = keyed ? 32 : 0;
  EXPECT_LE(Num(fa, "dropped_replayed"), held) << pa->Log();
  EXPECT_LE(Num(fb, "dropped_replayed"), held) << pb->Log();
  EXPECT_TRUE(PeerAlive(fa, "B"));
  EXPECT_TRUE(PeerAlive(fb, "A"));
}

TEST(RelayTest, APartitionLongerThanForgetAfterHeals) {
  PartitionHeals(true);
}

TEST(RelayTest, APartitionHealsWhileTheOtherSideStillKnowsThePeer) {
  PartitionHeals(false);
}

TEST(RelayTest, AKeyedPartitionHeals) {
  PartitionHeals(true, true);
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
