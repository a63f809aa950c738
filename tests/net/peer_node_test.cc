// ratemd's logic (PeerNode: membership, the node, the sensor and status
// ports) over a MemoryNetwork in virtual time: joins, drop-outs, rejoins,
// loss, duplication and the paper's bifurcation, deterministic and in
// seconds of real time. Every figure is read from the status reply, as
// ratemctl reads it, or from the peer table.

#include "peer/peer_node.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <utility>

#include "cluster.h"
#include "sim/scenario.h"

namespace ratem::net {
namespace {

using testing::Cluster;

const wire::PeerStatus* PeerIn(const wire::StatusReply& s, const std::string& name) {
  for (const wire::PeerStatus& p : s.peers()) {
    if (p.name() == name)
      return &p;
  }
  return nullptr;
}

double HitRate(const wire::StatusReply& s) {
  return s.predictions() > 0 ? static_cast<double>(s.hits()) / s.predictions() : 0.0;
}

LinkFaults Delay(Duration delay, Duration jitter = 0.0) {
  LinkFaults f;
  f.delay = delay;
  f.jitter = jitter;
  return f;
}

// Feeds `stream` to the nodes named as its modalities, from `start` on:
// event times scaled by `speed` (1: as they are) and, with `with_time`,
// the file's own times as t_s (ratem-feed --with-time).
void Feed(Cluster& c, const sim::EventStream& stream, Time start, double speed = 1.0,
          bool with_time = false) {
  for (const sim::TimedEvent& e : stream.events) {
    const std::string& name = stream.modalities[e.modality];
    c.FeedAt(start + e.t / speed, name, e.event,
             with_time ? std::optional<Time>(e.t) : std::nullopt);
  }
}

sim::EventStream Scenario(const std::string& name, std::size_t events, Duration interval,
                          std::uint64_t seed = 1) {
  sim::ScenarioOptions o;
  o.scenario = name;
  o.events = events;
  o.interval = interval;
  o.seed = seed;
  return sim::MakeScenario(o);
}

TEST(InMemoryTest, JoinHotAddDropOutAndRejoin) {
  Cluster c;  // heartbeat 100 ms, timeout 400 ms
  c.net().SetFaults(Delay(0.001));
  c.Add("A", {"B"});
  c.Add("B", {"A"});
  c.Start("A");
  c.Start("B");
  const auto joined = c.RunUntilTrue([&] { return c.Alive("A", "B") && c.Alive("B", "A"); }, 1.0);
  ASSERT_TRUE(joined);
  EXPECT_LE(*joined, 0.005);  // the greetings of the start, answered at once
  const std::uint64_t a_instance = c.node("A").instance();
  const std::uint64_t b_instance = c.PeerOf("A", "B")->instance;

  // Hot-add: C names only A, and learns of B from A's answer.
  c.RunFor(1.0);
  c.Add("C", {"A"});
  c.Start("C");
  const auto all = c.RunUntilTrue(
      [&] {
        return c.Alive("A", "C") && c.Alive("B", "C") && c.Alive("C", "A") && c.Alive("C", "B");
      },
      2.0);
  ASSERT_TRUE(all);
  std::printf("in memory: C joined A and B in %.0f ms of virtual time\n", *all * 1000);
  EXPECT_LE(*all, 0.2 + 0.005);  // within two heartbeats, as ratemd_test's bound
  EXPECT_TRUE(c["C"].Logged("C: peer B alive at 127.0.0.2:7500"));
  EXPECT_EQ(c.node("A").instance(), a_instance);  // no other node restarted
  EXPECT_EQ(c.PeerOf("A", "B")->instance, b_instance);
  EXPECT_EQ(c.node("A").counters().replayed, 0u);

  // A and C see the same stream, C 0.3 intervals later: every activation of
  // C reaches A, and A learns cross edges from them.
  const double interval = 0.02;
  sim::EventStream both;
  both.modalities = {"A", "C"};
  for (const sim::TimedEvent& e : Scenario("predictable", 300, interval).events) {
    both.events.push_back({e.t, 0, e.event});
    both.events.push_back({e.t + 0.3 * interval, 1, e.event});
  }
  const auto before = c.Status("A");
  ASSERT_TRUE(before);
  Feed(c, both, c.now() + 0.01);
  c.RunFor(300 * interval + 0.5);
  const auto fed = c.Status("A");
  ASSERT_TRUE(fed);
  EXPECT_EQ(fed->events_in(), 300u);
  ASSERT_NE(PeerIn(*fed, "C"), nullptr);
  EXPECT_EQ(PeerIn(*fed, "C")->activations_received(), 300u);
  EXPECT_EQ(PeerIn(*fed, "C")->datagrams_lost(), 0u);
  EXPECT_GT(fed->cross_edges(), before->cross_edges());
  EXPECT_EQ(fed->remote_modalities(), 1u);

  // Drop-out: C killed (no Bye); A and B mark it not alive after the
  // timeout, at the first heartbeat past it, and keep its cross edges.
  c.Kill("C");
  const auto gone = c.RunUntilTrue([&] { return !c.Alive("A", "C") && !c.Alive("B", "C"); }, 2.0);
  ASSERT_TRUE(gone);
  std::printf("in memory: C (killed) marked not alive after %.0f ms of virtual time\n",
              *gone * 1000);
  EXPECT_GE(*gone, 0.4 - 0.1);  // C's last heartbeat came at most one period before
  EXPECT_LE(*gone, 0.4 + 0.1 + 0.005);
  EXPECT_TRUE(c["A"].Logged("A: peer C not heard for 400 ms: not alive"));
  EXPECT_TRUE(c.Alive("A", "B"));
  EXPECT_TRUE(c.Alive("B", "A"));
  const auto after = c.Status("A");
  ASSERT_TRUE(after);
  EXPECT_FALSE(PeerIn(*after, "C")->alive());
  EXPECT_EQ(after->cross_edges(), fed->cross_edges());
  EXPECT_EQ(after->edges_removed(), fed->edges_removed());

  // Restarted, C rejoins with a newer instance, and A and B take it.
  const std::uint64_t old_c = c.PeerOf("A", "C")->instance;
  c.Start("C");
  const auto back = c.RunUntilTrue(
      [&] { return c.Alive("A", "C") && c.Alive("B", "C") && c.Alive("C", "B"); }, 2.0);
  ASSERT_TRUE(back);
  EXPECT_LE(*back, 0.2 + 0.005);
  EXPECT_GT(c.PeerOf("A", "C")->instance, old_c);
  EXPECT_EQ(c.PeerOf("B", "C")->instance, c.node("C").instance());
  EXPECT_TRUE(c["A"].Logged("A: peer C alive at 127.0.0.3:7500 (a new instance)"));
  EXPECT_EQ(c.node("A").counters().refused, 0u);
}

TEST(InMemoryTest, CleanStopSaysByeAtOnceAndTheDeadAreForgotten) {
  Cluster c(1, 0.1, 5.0);  // a timeout the Bye must beat by far
  c.net().SetFaults(Delay(0.001));
  c.Add("A", {"B"}, [](Cluster::Member& m) { m.options.limits.forget_after = 30.0; });
  c.Add("B", {"A"});
  c.Start("A");
  c.Start("B");
  ASSERT_TRUE(c.RunUntilTrue([&] { return c.Alive("A", "B"); }, 1.0));
  c.RunFor(0.5);
  c.Stop("B");
  const auto gone = c.RunUntilTrue([&] { return !c.Alive("A", "B"); }, 6.0);
  ASSERT_TRUE(gone);
  EXPECT_LE(*gone, 0.002);  // one network delay
  EXPECT_TRUE(c["A"].Logged("A: peer B said bye"));
  // Listed not alive until forget_after, then forgotten and counted.
  c.RunFor(29.0);
  auto s = c.Status("A");
  ASSERT_TRUE(s);
  ASSERT_NE(PeerIn(*s, "B"), nullptr);
  EXPECT_EQ(s->peers_forgotten(), 0u);
  c.RunFor(1.2);
  s = c.Status("A");
  ASSERT_TRUE(s);
  EXPECT_EQ(PeerIn(*s, "B"), nullptr);
  EXPECT_EQ(s->peers_forgotten(), 1u);
  EXPECT_TRUE(c["A"].Logged("A: peer B not alive for 30 s: forgotten"));
}

// Discovery by multicast (net.multicast, as NetnsTest's daemons find each
// other): no peer configured; each node's group Hello is answered by the
// others, under a key; its own Hello, looped back, is ignored.
TEST(InMemoryTest, NodesFindEachOtherThroughTheGroup) {
  Cluster c;
  c.net().SetFaults(Delay(0.001));
  Key key;
  for (std::size_t i = 0; i < key.bytes.size(); ++i)
    key.bytes[i] = static_cast<std::uint8_t>(i * 7 + 1);
  const auto grouped = [&key](Cluster::Member& m) {
    m.options.group = Endpoint(Address::V4({239, 255, 0, 1}), 7600);
    m.options.peer_key = key;
  };
  for (const std::string name : {"A", "B", "C"})
    c.Add(name, {}, grouped);
  c.Start("A");
  c.Start("B");
  c.RunFor(0.05);
  c.Start("C");
  const auto found = c.RunUntilTrue(
      [&] {
        for (const std::string x : {"A", "B", "C"}) {
          for (const std::string y : {"A", "B", "C"}) {
            if (x != y && !c.Alive(x, y))
              return false;
          }
        }
        return true;
      },
      1.0);
  ASSERT_TRUE(found);
  EXPECT_LE(*found, 0.1 + 0.005);  // at the latest, A's and B's next group Hello
  for (const std::string x : {"A", "B", "C"}) {
    EXPECT_EQ(c.node(x).counters().refused, 0u) << x;
    EXPECT_EQ(c.node(x).counters().bad_mac, 0u) << x;
    EXPECT_FALSE(c[x].Logged("uses the same name")) << x;
  }
  // Without the key, a node hears the group but is let in by no one.
  c.Add("D", {}, [](Cluster::Member& m) {
    m.options.group = Endpoint(Address::V4({239, 255, 0, 1}), 7600);
  });
  c.Start("D");
  c.RunFor(1.0);
  EXPECT_EQ(c.PeerOf("A", "D"), nullptr);
  EXPECT_GT(c.node("A").counters().malformed + c.node("A").counters().bad_mac, 0u);
  EXPECT_EQ(c.PeerOf("D", "A"), nullptr);
}

// The loss soak of docs/reliability.md (30 % on every peer datagram, both
// ways, ratemd's default 200 ms heartbeat and 2400 ms timeout), 300 s of
// virtual time: never reported gone, and each peer's datagrams_lost is
// exactly what the network dropped on the way to it.
TEST(InMemoryTest, LossIsCountedExactlyAndNeverTakenForADeparture) {
  Cluster c(3, 0.2, 2.4);
  c.Add("A", {"B"});
  c.Add("B", {"A"});
  const Endpoint a = c["A"].peer_address(), b = c["B"].peer_address();
  c.net().SetFaults(Delay(0.001));
  c.Start("A");
  c.Start("B");
  ASSERT_TRUE(c.RunUntilTrue([&] { return c.Alive("A", "B") && c.Alive("B", "A"); }, 1.0));
  // Lossy from the first window on, so that every datagram lost is one the
  // receiver's window can see missing.
  c.RunFor(0.1);
  LinkFaults lossy = Delay(0.001, 0.0005);
  lossy.loss = 0.3;
  c.net().SetFaults(a, b, lossy);
  c.net().SetFaults(b, a, lossy);
  const double interval = 0.1;
  Feed(c, Scenario("bifurcation", 3000, interval), c.now() + 0.05);
  const Time end = c.now() + 3000 * interval + 1.0;
  bool always = true;
  while (c.now() < end) {
    c.RunFor(0.05);
    always = always && c.Alive("A", "B") && c.Alive("B", "A");
  }
  // A last lossless second: every datagram lost is behind one that came.
  c.net().SetFaults(a, b, Delay(0.001));
  c.net().SetFaults(b, a, Delay(0.001));
  c.RunFor(1.0);
  const auto sa = c.Status("A"), sb = c.Status("B");
  ASSERT_TRUE(sa && sb);
  const MemoryNetwork::Stats ab = c.net().stats(a, b), ba = c.net().stats(b, a);
  std::printf(
      "in memory, 30 %% loss both ways for 300 s: A->B sent %llu lost %llu, B->A sent %llu "
      "lost %llu; activations A<-B %llu, B<-A %llu of %llu / %llu events; hits/pred A %.4f "
      "B %.4f\n",
      static_cast<unsigned long long>(ab.sent), static_cast<unsigned long long>(ab.lost),
      static_cast<unsigned long long>(ba.sent), static_cast<unsigned long long>(ba.lost),
      static_cast<unsigned long long>(PeerIn(*sa, "B")->activations_received()),
      static_cast<unsigned long long>(PeerIn(*sb, "A")->activations_received()),
      static_cast<unsigned long long>(sa->events_in()),
      static_cast<unsigned long long>(sb->events_in()), HitRate(*sa), HitRate(*sb));
  EXPECT_TRUE(always);
  EXPECT_FALSE(c["A"].Logged("not heard"));
  EXPECT_FALSE(c["B"].Logged("not heard"));
  EXPECT_NEAR(static_cast<double>(ab.lost) / ab.sent, 0.3, 0.03);
  EXPECT_NEAR(static_cast<double>(ba.lost) / ba.sent, 0.3, 0.03);
  EXPECT_EQ(PeerIn(*sb, "A")->datagrams_lost(), ab.lost);
  EXPECT_EQ(PeerIn(*sa, "B")->datagrams_lost(), ba.lost);
  EXPECT_EQ(sa->events_in(), 3000u);
  EXPECT_EQ(sb->events_in(), 3000u);
  // Each event made one activation for the other: those lost are missing.
  EXPECT_LT(PeerIn(*sb, "A")->activations_received(), sa->events_in());
  EXPECT_GE(PeerIn(*sb, "A")->activations_received() + ab.lost, sa->events_in());
  EXPECT_EQ(sa->dropped_replayed(), 0u);
  EXPECT_EQ(sb->dropped_replayed(), 0u);
}

// RelayTest's figures in virtual time: every peer datagram delivered twice,
// in an order shuffled by a jitter of 1.5 event intervals; on the sensors'
// clock (1 s intervals sent every 10 ms).
TEST(InMemoryTest, DuplicatedAndReorderedDatagramsAreCountedOnceAndNotLost) {
  Cluster c(7);
  const auto sample_time = [](Cluster::Member& m) {
    m.options.use_sample_time = true;
    m.node_options.warmup = 200;
  };
  c.Add("A", {"B"}, sample_time);
  c.Add("B", {"A"}, sample_time);
  const Endpoint a = c["A"].peer_address(), b = c["B"].peer_address();
  LinkFaults twice = Delay(0.001, 0.015);
  twice.duplicate = 1.0;
  c.net().SetFaults(a, b, twice);
  c.net().SetFaults(b, a, twice);
  c.net().SetFaults(Delay(0.001));
  c.Start("A");
  c.Start("B");
  ASSERT_TRUE(c.RunUntilTrue([&] { return c.Alive("A", "B") && c.Alive("B", "A"); }, 2.0));
  const int events = 1000;
  Feed(c, Scenario("bifurcation", events, 1.0), c.now() + 0.05, 100.0, true);
  c.RunFor(events / 100.0 + 1.0);
  const auto sa = c.Status("A"), sb = c.Status("B");
  ASSERT_TRUE(sa && sb);
  const MemoryNetwork::Stats ab = c.net().stats(a, b), ba = c.net().stats(b, a);
  std::printf(
      "in memory, every datagram twice, jitter 15 ms: A dropped_replayed %llu (of %llu "
      "copies), B %llu (of %llu); hits/pred A %.4f B %.4f\n",
      static_cast<unsigned long long>(sa->dropped_replayed()),
      static_cast<unsigned long long>(ba.duplicated),
      static_cast<unsigned long long>(sb->dropped_replayed()),
      static_cast<unsigned long long>(ab.duplicated), HitRate(*sa), HitRate(*sb));
  EXPECT_EQ(ab.lost + ba.lost + ab.unreachable + ba.unreachable, 0u);
  EXPECT_EQ(ab.duplicated, ab.sent);
  EXPECT_EQ(sa->events_in(), static_cast<std::uint64_t>(events));
  EXPECT_EQ(sb->events_in(), static_cast<std::uint64_t>(events));
  // Each activation counted once: not twice for its duplicate, none lost.
  EXPECT_EQ(PeerIn(*sb, "A")->activations_received(), sa->events_in());
  EXPECT_EQ(PeerIn(*sa, "B")->activations_received(), sb->events_in());
  EXPECT_EQ(PeerIn(*sb, "A")->datagrams_lost(), 0u);
  EXPECT_EQ(PeerIn(*sa, "B")->datagrams_lost(), 0u);
  // Every copy after the first of a datagram is a replay, and only those.
  EXPECT_EQ(sb->dropped_replayed(), ab.duplicated);
  EXPECT_EQ(sa->dropped_replayed(), ba.duplicated);
  EXPECT_GE(sb->dropped_replayed(), PeerIn(*sb, "A")->activations_received());
  EXPECT_TRUE(c.Alive("A", "B") && c.Alive("B", "A"));
  EXPECT_FALSE(c["A"].Logged("not heard") || c["B"].Logged("not heard"));
  EXPECT_FALSE(c["A"].Logged("said bye") || c["B"].Logged("said bye"));
  // The hit rates are printed, not asserted (as RelayTest's): an activation
  // of A held back past B's own event, 3 ms later, comes too late for B's
  // prediction.
}

// RatemdTest.BifurcationOverUdp in virtual time: the same events, interval
// (100 ms), warm-up and precision floor (0.2 of an interval), the
// activations dated on arrival after a network delay of 0.5 to 1 ms.
TEST(InMemoryTest, BifurcationOverTheProtocol) {
  Cluster c(1);
  const double interval = 0.1;
  const auto options = [interval](Cluster::Member& m) {
    m.node_options.warmup = 300;
    m.node_options.mapping.t_pmax_s = 0.2 * interval;
  };
  c.Add("A", {"B"}, options);
  c.Add("B", {"A"}, options);
  c.net().SetFaults(Delay(0.0005, 0.0005));
  c.Start("A");
  c.Start("B");
  ASSERT_TRUE(c.RunUntilTrue([&] { return c.Alive("A", "B") && c.Alive("B", "A"); }, 1.0));
  Feed(c, Scenario("bifurcation", 1000, interval), c.now() + 0.05);
  c.RunFor(1000 * interval + 0.5);
  const auto sa = c.Status("A"), sb = c.Status("B");
  ASSERT_TRUE(sa && sb);
  std::printf(
      "in memory, bifurcation, interval 100 ms, 1000 events, warm-up 300:\n"
      "  A: hits/predictions %.4f (%llu/%llu) cross %llu   paper: 95 %%\n"
      "  B: hits/predictions %.4f (%llu/%llu) cross %llu   paper: 100 %%\n",
      HitRate(*sa), static_cast<unsigned long long>(sa->hits()),
      static_cast<unsigned long long>(sa->predictions()),
      static_cast<unsigned long long>(sa->cross_edges()), HitRate(*sb),
      static_cast<unsigned long long>(sb->hits()),
      static_cast<unsigned long long>(sb->predictions()),
      static_cast<unsigned long long>(sb->cross_edges()));
  EXPECT_EQ(sa->events_in(), 1000u);
  EXPECT_EQ(sb->events_in(), 1000u);
  EXPECT_GE(HitRate(*sa), 0.92);
  EXPECT_LE(HitRate(*sa), 0.97);
  EXPECT_GE(HitRate(*sb), 0.97);
  EXPECT_EQ(PeerIn(*sb, "A")->activations_received(), 1000u);
  EXPECT_EQ(PeerIn(*sa, "B")->activations_received(), 1000u);
  EXPECT_GT(sb->cross_edges(), 0u);
  // In virtual time nothing takes time: no input missed its deadline.
  EXPECT_EQ(sa->deadline_misses(), 0u);
  EXPECT_EQ(sa->latency_max_us(), 0.0);
}

// The bifurcation on the sensors' clock in virtual time: inputs and
// activations dated by the sensors' timestamps (1 s intervals, sent every
// 10 ms, seed 2; B's lag behind A is 3 ms at this speed). Every link delays
// 0.5 to 1 ms, A's link to B `a_to_b`. Returns the status of A and of B.
std::pair<wire::StatusReply, wire::StatusReply> BifurcationOnTheSampleClock(LinkFaults a_to_b) {
  Cluster c(2);
  const auto options = [](Cluster::Member& m) {
    m.options.use_sample_time = true;
    m.node_options.warmup = 300;
    m.node_options.mapping.t_pmax_s = 0.2;
  };
  c.Add("A", {"B"}, options);
  c.Add("B", {"A"}, options);
  c.net().SetFaults(Delay(0.0005, 0.0005));
  c.net().SetFaults(c["A"].peer_address(), c["B"].peer_address(), a_to_b);
  c.Start("A");
  c.Start("B");
  EXPECT_TRUE(c.RunUntilTrue([&] { return c.Alive("A", "B") && c.Alive("B", "A"); }, 1.0));
  Feed(c, Scenario("bifurcation", 1000, 1.0, 2), c.now() + 0.05, 100.0, true);
  c.RunFor(1000 / 100.0 + 0.5);
  const auto sa = c.Status("A"), sb = c.Status("B");
  EXPECT_TRUE(sa && sb);
  return {sa.value_or(wire::StatusReply{}), sb.value_or(wire::StatusReply{})};
}

// RatemdTest.BifurcationOnTheSensorsOwnClock in virtual time. The network's
// delay stays below B's lag: an activation of A that came after B's own
// event would come too late for B's prediction, sample time or not (the
// next test).
TEST(InMemoryTest, BifurcationOnTheSensorsOwnClock) {
  const auto [sa, sb] = BifurcationOnTheSampleClock(Delay(0.0005, 0.0005));
  std::printf("in memory, bifurcation on the sensors' clock: A %.4f, B %.4f\n", HitRate(sa),
              HitRate(sb));
  EXPECT_EQ(sb.events_in(), 1000u);
  EXPECT_GE(HitRate(sa), 0.92);
  EXPECT_LE(HitRate(sa), 0.97);
  EXPECT_GE(HitRate(sb), 0.97);
  ASSERT_NE(PeerIn(sb, "A"), nullptr);
  EXPECT_EQ(PeerIn(sb, "A")->activations_received(), sa.events_in());
  EXPECT_EQ(PeerIn(sb, "A")->activations_late(), 0u);
}

// The same run with A's link to B slower than B's lag (4 to 6 ms against
// 3 ms): each activation of A comes after B's own event, dated 0.3 s before
// it, so B counts it as late, and A no longer lifts B above A's own rate.
// B's activations, 7 to 9 ms after A's event, still come before A's next.
TEST(InMemoryTest, ActivationsSlowerThanTheLagAreCountedLateAndNoLongerHelp) {
  const auto [sa, sb] = BifurcationOnTheSampleClock(Delay(0.004, 0.002));
  const wire::PeerStatus* from_a = PeerIn(sb, "A");
  ASSERT_NE(from_a, nullptr);
  ASSERT_NE(PeerIn(sa, "B"), nullptr);
  std::printf("in memory, network 4-6 ms behind a 3 ms lag: B %.4f, late %llu of %llu\n",
              HitRate(sb), static_cast<unsigned long long>(from_a->activations_late()),
              static_cast<unsigned long long>(from_a->activations_received()));
  EXPECT_EQ(from_a->activations_received(), sa.events_in());
  EXPECT_EQ(from_a->activations_late(), from_a->activations_received());
  EXPECT_LT(HitRate(sb), 0.97);
  EXPECT_EQ(PeerIn(sa, "B")->activations_late(), 0u);
}

// B takes raw samples, and a sample that stays in the same cell makes no
// event. An activation dated after B's last event but before its last sample
// missed nothing and is not late; one dated before B's last event is.
TEST(InMemoryTest, AnActivationIsLateOnlyForAnEventItMissed) {
  Cluster c(3);
  const auto options = [](Cluster::Member& m) { m.options.use_sample_time = true; };
  c.Add("A", {"B"}, options);
  c.Add("B", {"A"}, options);
  c.net().SetFaults(Delay(0.001));
  c.Start("A");
  c.Start("B");
  ASSERT_TRUE(c.RunUntilTrue([&] { return c.Alive("A", "B") && c.Alive("B", "A"); }, 1.0));
  const Time at = c.now() + 0.01;
  c.FeedSampleAt(at, "B", {0.0F}, 10.0);         // an event
  c.FeedSampleAt(at + 0.01, "B", {0.0F}, 10.2);  // the same cell: no event
  c.FeedAt(at + 0.02, "A", 1, 10.1);             // after B's event: not late
  c.FeedSampleAt(at + 0.03, "B", {5.0F}, 10.4);  // an event
  c.FeedAt(at + 0.04, "A", 2, 10.3);             // before it: late
  c.RunFor(0.1);
  const auto sb = c.Status("B");
  ASSERT_TRUE(sb);
  EXPECT_EQ(sb->samples_in(), 3u);
  EXPECT_EQ(sb->events_in(), 2u);
  const wire::PeerStatus* from_a = PeerIn(*sb, "A");
  ASSERT_NE(from_a, nullptr);
  EXPECT_EQ(from_a->activations_received(), 2u);
  EXPECT_EQ(from_a->activations_late(), 1u);
}

// The same seed gives the same run, down to every counter.
// Scans of 1 081 beams (a Hokuyo UTM-30LX) travel as 4 fragments each. With
// reordering alone every scan is whole; with loss too, each scan is either
// whole or counted incomplete once, never lost in silence, and nothing
// incomplete reaches the node.
TEST(InMemoryTest, LargeScansAreReassembledThroughLossAndReordering) {
  for (const double loss : {0.0, 0.05}) {
    SCOPED_TRACE(loss);
    Cluster c(11);
    c.Add("laser", {});
    LinkFaults faults = Delay(0.001, 0.02);  // 20 ms of jitter: fragments overtake each other
    faults.loss = loss;
    c.net().SetFaults(Cluster::feeder_address(), c["laser"].input_address(), faults);
    c.Start("laser");
    const int scans = 300;
    std::vector<float> scan(1081);
    for (int i = 0; i < scans; ++i) {
      for (std::size_t b = 0; b < scan.size(); ++b)
        scan[b] = 1.0f + static_cast<float>((b * 7 + static_cast<std::size_t>(i)) % 50) * 0.1f;
      c.FeedSampleAt(c.now() + 0.1 + 0.025 * i, "laser", scan);  // 40 Hz
    }
    c.RunFor(0.1 + 0.025 * scans + 11.0);  // and past the heartbeat's wait (kFragmentIdleTimeout)
    const auto s = c.Status("laser");
    ASSERT_TRUE(s);
    const MemoryNetwork::Stats link =
        c.net().stats(Cluster::feeder_address(), c["laser"].input_address());
    EXPECT_EQ(link.sent, static_cast<std::uint64_t>(4 * scans));
    EXPECT_EQ(s->fragments_in(), link.sent - link.lost);
    EXPECT_EQ(s->samples_reassembled() + s->samples_incomplete(),
              static_cast<std::uint64_t>(scans));
    EXPECT_EQ(s->samples_in(), s->samples_reassembled());
    EXPECT_EQ(s->fragments_refused(), 0u);
    if (loss == 0.0) {
      EXPECT_EQ(s->samples_reassembled(), static_cast<std::uint64_t>(scans));
    } else {
      EXPECT_GT(link.lost, 0u);
      EXPECT_GT(s->samples_incomplete(), 0u);
      EXPECT_TRUE(c["laser"].Logged("dropped incomplete")) << "the loss is logged";
    }
    std::printf(
        "1081-beam scans, loss %.2f: %llu of %d whole, %llu incomplete (%llu of %llu "
        "fragments lost)\n",
        loss, static_cast<unsigned long long>(s->samples_reassembled()), scans,
        static_cast<unsigned long long>(s->samples_incomplete()),
        static_cast<unsigned long long>(link.lost), static_cast<unsigned long long>(link.sent));
  }
}

TEST(InMemoryTest, RunsAreDeterministic) {
  const auto run = [](std::uint64_t seed) {
    Cluster c(seed);
    c.Add("A", {"B"});
    c.Add("B", {"A"});
    LinkFaults f = Delay(0.001, 0.02);
    f.loss = 0.2;
    f.duplicate = 0.2;
    c.net().SetFaults(f);
    c.Start("A");
    c.Start("B");
    Feed(c, Scenario("bifurcation", 300, 0.05), 0.5);
    c.RunFor(20.0);
    return c.node("B").Status(c.now()).SerializeAsString();
  };
  const std::string first = run(11);
  EXPECT_FALSE(first.empty());
  EXPECT_EQ(run(11), first);
  EXPECT_NE(run(12), first);
}

// An attack on the time bound: one keyed input dated 3 000 s ahead, sent between
// the real sensor's (1 s apart on both clocks), with the shipped
// input.max_skew_s. When the bound was centred on the last accepted input
// (and 3 600 s wide), it was accepted and held the map 3 000 s ahead: the
// map refused the real sensor's next 50 inputs as before its last event.
// Now it is refused, counted and logged, and all 50 are accepted.
TEST(InMemoryTest, OneInputFarAheadDoesNotLockTheRealSensorOut) {
  Cluster c(5);
  c.Add("A", {}, [](Cluster::Member& m) { m.options.use_sample_time = true; });
  c.Start("A");
  const Time start = c.now() + 0.1;
  const double t0 = 1000.0;
  for (int k = 0; k < 40; ++k)
    c.FeedAt(start + k, "A", k % 4, t0 + k);
  c.FeedAt(start + 39.5, "A", 1, t0 + 39.5 + 3000.0);
  for (int k = 40; k < 90; ++k)
    c.FeedAt(start + k, "A", k % 4, t0 + k);
  c.RunFor(91.0);
  const auto s = c.Status("A");
  ASSERT_TRUE(s);
  std::printf(
      "times: in memory, 1 input 3000 s ahead between 90 real ones (max_skew %.0f s): %llu "
      "refused, real accepted %llu of 90, refused by the map %llu\n",
      c["A"].options.max_skew_s, static_cast<unsigned long long>(s->dropped_refused()),
      static_cast<unsigned long long>(s->events_in()),
      static_cast<unsigned long long>(s->inputs_rejected()));
  EXPECT_EQ(s->events_in(), 90u);
  EXPECT_EQ(s->dropped_refused(), 1u);
  EXPECT_EQ(s->inputs_rejected(), 0u);
  EXPECT_TRUE(c["A"].Logged("s ahead of where the last 32 inputs put the sample clock"));
}

// Inputs that each fit the bound from the one before cannot walk it: with
// max_skew_s 100, ten inputs at 90, 180, ... 900 s ahead of the real sensor.
// Centred on the last accepted input, each moved the bound for the next, and
// the map went 900 s ahead. Now only the first fits (its 90 s are the lock-out
// the bound allows: the map refuses the real inputs dated before it), and the
// nine others are refused.
TEST(InMemoryTest, InputsThatEachFitTheOneBeforeCannotWalkTheBound) {
  Cluster c(5);
  c.Add("A", {}, [](Cluster::Member& m) {
    m.options.use_sample_time = true;
    m.options.max_skew_s = 100.0;
  });
  c.Start("A");
  const Time start = c.now() + 0.1;
  const double t0 = 1000.0;
  for (int k = 0; k < 300; ++k)
    c.FeedAt(start + k, "A", k % 4, t0 + k);
  for (int j = 1; j <= 10; ++j)
    c.FeedAt(start + 40.5 + 0.01 * j, "A", 1, t0 + 40.5 + 90.0 * j);
  c.RunFor(301.0);
  const auto s = c.Status("A");
  ASSERT_TRUE(s);
  std::printf(
      "times: in memory, 10 inputs each 90 s beyond the one before (max_skew 100 s): %llu "
      "refused; of 300 real, %llu accepted, %llu refused by the map (dated before the one "
      "that fit)\n",
      static_cast<unsigned long long>(s->dropped_refused()),
      static_cast<unsigned long long>(s->events_in()) - 1,
      static_cast<unsigned long long>(s->inputs_rejected()));
  EXPECT_EQ(s->dropped_refused(), 9u);
  // Real inputs dated 1041 .. 1130 precede the accepted 1130.5: 90 refused.
  EXPECT_EQ(s->inputs_rejected(), 90u);
  EXPECT_EQ(s->events_in(), 300u - 90u + 1u);
}

// A third of the inputs far ahead and far behind (3 000 s, alternately),
// fewer than half of any window: each of them refused, every real one
// accepted. Then the real clock steps 5 000 s ahead for good (a gap in a
// log): refused until the new times are most of the window, then followed.
TEST(InMemoryTest, AMinorityFarOffIsRefusedAndALastingStepIsFollowed) {
  Cluster c(5);
  c.Add("A", {}, [](Cluster::Member& m) { m.options.use_sample_time = true; });
  c.Start("A");
  const Time start = c.now() + 0.1;
  const double t0 = 1000.0;
  int outliers = 0;
  for (int k = 0; k < 150; ++k) {
    c.FeedAt(start + k, "A", k % 4, t0 + k);
    if (k % 2 == 1) {
      const double off = (outliers++ % 2 == 0) ? 3000.0 : -3000.0;
      c.FeedAt(start + k + 0.5, "A", 1, t0 + k + 0.5 + off);
    }
  }
  c.RunFor(151.0);
  const auto s = c.Status("A");
  ASSERT_TRUE(s);
  EXPECT_EQ(s->events_in(), 150u);
  EXPECT_EQ(s->dropped_refused(), static_cast<std::uint64_t>(outliers));
  EXPECT_EQ(s->inputs_rejected(), 0u);
  const Time later = c.now() + 0.1;
  for (int k = 0; k < 60; ++k)
    c.FeedAt(later + k, "A", k % 4, t0 + 5150.0 + k);
  c.RunFor(61.0);
  const auto after = c.Status("A");
  ASSERT_TRUE(after);
  const std::uint64_t refused = after->dropped_refused() - s->dropped_refused();
  std::printf(
      "times: in memory, %d of 225 inputs 3000 s ahead or behind: %llu refused, real accepted "
      "%llu of 150; a lasting step of 5000 s: %llu of 60 refused, then followed\n",
      outliers, static_cast<unsigned long long>(s->dropped_refused()),
      static_cast<unsigned long long>(s->events_in()), static_cast<unsigned long long>(refused));
  // A window of 32 holds 11 of them and 21 real when the step comes.
  EXPECT_GE(refused, 1u);
  EXPECT_LE(refused, SampleClock::kWindow / 2 + 1);
  EXPECT_EQ(after->events_in(), 150u + 60u - refused);
  EXPECT_EQ(after->inputs_rejected(), 0u);
}

// A replay 100 times faster than the daemon's clock, of events 20 s apart:
// the window's median offset from the daemon's clock lags 16 inputs (320 s)
// behind, more than max_skew_s; its steady rate carries it forward, and
// every input fits. One 3 000 s ahead among them is refused.
TEST(InMemoryTest, AReplaySpedUpIsFollowedByItsRate) {
  Cluster c(5);
  c.Add("A", {}, [](Cluster::Member& m) { m.options.use_sample_time = true; });
  c.Start("A");
  const Time start = c.now() + 0.1;
  for (int k = 0; k < 200; ++k)
    c.FeedAt(start + k * 0.2, "A", k % 4, 1000.0 + 20.0 * k);
  c.FeedAt(start + 100 * 0.2 + 0.1, "A", 1, 1000.0 + 20.0 * 100.5 + 3000.0);
  c.RunFor(200 * 0.2 + 1.0);
  const auto s = c.Status("A");
  ASSERT_TRUE(s);
  std::printf(
      "times: in memory, a replay at 100x of events 20 s apart (max_skew 60 s): %llu of 200 "
      "accepted; 1 input 3000 s ahead among them: %llu refused\n",
      static_cast<unsigned long long>(s->events_in()),
      static_cast<unsigned long long>(s->dropped_refused()));
  EXPECT_EQ(s->events_in(), 200u);
  EXPECT_EQ(s->dropped_refused(), 1u);
}

// An activation is bounded by the receiver's own inputs' clock, which no
// datagram of a peer moves. A's first input is 3 000 s ahead of the shared
// sample clock (nothing to compare it with yet: accepted); B refuses the
// activation it makes, and takes A's later ones, on the clock.
TEST(InMemoryTest, AnActivationFarFromTheInputsClockIsRefused) {
  Cluster c(6);
  const auto options = [](Cluster::Member& m) { m.options.use_sample_time = true; };
  c.Add("A", {"B"}, options);
  c.Add("B", {"A"}, options);
  c.Start("A");
  c.Start("B");
  ASSERT_TRUE(c.RunUntilTrue([&] { return c.Alive("A", "B") && c.Alive("B", "A"); }, 1.0));
  const Time start = c.now() + 0.1;
  for (int k = 0; k < 10; ++k)
    c.FeedAt(start + k, "B", k % 3, 1000.0 + k);
  c.FeedAt(start + 9.5, "A", 7, 1000.0 + 9.5 + 3000.0);
  c.RunFor(11.0);
  const auto sb = c.Status("B");
  ASSERT_TRUE(sb);
  EXPECT_EQ(sb->dropped_refused(), 1u);
  EXPECT_TRUE(c["B"].Logged("an activation from A"));
  ASSERT_NE(PeerIn(*sb, "A"), nullptr);
  EXPECT_EQ(PeerIn(*sb, "A")->activations_received(), 0u);
}

// The status port's total budget (status.max_replies_hz, 200) against
// requests from 800 addresses, more than status.max_sources (256): each new
// address has a full bucket of its own, so without the total all 800 were
// answered. Every reply is no larger than its request.
TEST(InMemoryTest, StatusRequestsFromManySourcesGetNoMoreThanTheTotalBudget) {
  Cluster c(8);
  c.Add("A", {});
  c.Start("A");
  c.RunFor(1.0);
  std::vector<std::unique_ptr<MemoryTransport>> sources;
  std::size_t answered = 0;
  std::size_t larger = 0;
  const std::vector<std::uint8_t> request = EncodeStatusRequest("probe", 1, 1);
  for (int i = 0; i < 800; ++i) {
    sources.push_back(c.net().Bind({Address::V4({10, 0, static_cast<std::uint8_t>(i / 250),
                                                 static_cast<std::uint8_t>(i % 250 + 1)}),
                                    9100}));
    sources.back()->Receive([&](const Datagram& d) {
      ++answered;
      larger += d.bytes.size() > request.size();
    });
  }
  const Endpoint to = c["A"].status_address();
  for (auto& s : sources)
    s->Send(to, request);
  c.RunFor(0.1);
  const std::size_t at_once = answered;
  // Then the same 800 spread over 2 s: the budget refills at 200 a second.
  answered = 0;
  for (std::size_t i = 0; i < sources.size(); ++i) {
    c.net().At(c.now() + 2.0 * static_cast<double>(i) / 800.0,
               [&, i] { sources[i]->Send(to, request); });
  }
  c.RunFor(2.1);
  const std::size_t spread = answered;
  const auto s = c.node("A").Status(c.now());
  std::printf(
      "status: in memory, 800 sources (status.max_sources 256, status.max_replies_hz 200): at "
      "once %zu answered, over 2 s %zu answered; replies larger than the request %zu; refused "
      "%llu\n",
      at_once, spread, larger, static_cast<unsigned long long>(s.dropped_refused()));
  EXPECT_EQ(at_once, 200u);
  // 200 a second from the burst on (0.1 s before the first of them).
  EXPECT_LE(spread, 2u * 200u + 20u + 1u);
  EXPECT_GE(spread, 2u * 200u);
  EXPECT_EQ(larger, 0u);
  EXPECT_EQ(s.dropped_refused(), 1600u - at_once - spread);
  // The budget refills: a client's next request is answered.
  c.RunFor(1.0);
  EXPECT_TRUE(c.Status("A"));
}

}  // namespace
}  // namespace ratem::net
