// Partitions heal (issue 28): three PeerNodes over a MemoryNetwork in virtual
// time, with ratemd's shipped net.* defaults (heartbeat 200 ms, timeout
// 2 400 ms, forget after 600 s), lose the network of one of them for 10 s,
// 20 min or 2 h, both ways or one way, and must be alive to each other
// within two heartbeats of the network coming back, their activations
// flowing both ways and none of their datagrams dropped as replayed.
//
// Each test prints one line that starts with "partition " (the figures:
// the time to alive again in heartbeats, the datagrams dropped as replayed,
// the activations after healing, the losses counted against the network's).

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "cluster.h"

namespace ratem::net {
namespace {

using testing::Cluster;

constexpr Duration kHeartbeat = 0.2;  // net.heartbeat_ms = 200
constexpr Duration kTimeout = 2.4;    // net.peer_timeout_ms = 2400
constexpr Duration kLinkDelay = 0.001;
const std::vector<std::string> kNames = {"A", "B", "C"};

LinkFaults Delay() {
  LinkFaults f;
  f.delay = kLinkDelay;
  return f;
}

LinkFaults Lost() {
  LinkFaults f;
  f.loss = 1.0;
  return f;
}

enum class Shape {
  kBothWays,  // C's peer port cut: nothing reaches it or leaves it
  kOneWay,    // C hears nothing, A and B still hear C
};

bool AllAlive(Cluster& c) {
  for (const std::string& x : kNames) {
    for (const std::string& y : kNames) {
      if (x != y && !c.Alive(x, y))
        return false;
    }
  }
  return true;
}

std::uint64_t Replayed(Cluster& c) {
  std::uint64_t n = 0;
  for (const std::string& x : kNames)
    n += c.node(x).counters().replayed;
  return n;
}

std::uint64_t Refused(Cluster& c) {
  std::uint64_t n = 0;
  for (const std::string& x : kNames)
    n += c.node(x).counters().refused;
  return n;
}

std::uint64_t ActivationsAt(Cluster& c, const std::string& at, const std::string& from) {
  const Peer* p = c.PeerOf(at, from);
  return p != nullptr ? p->activations : 0;
}

// An event for every node every `interval`, in [from, to).
std::uint64_t FeedAll(Cluster& c, Time from, Time to, Duration interval = 0.05) {
  std::uint64_t n = 0;
  for (Time t = from; t < to; t += interval, ++n) {
    for (std::size_t i = 0; i < kNames.size(); ++i)
      c.FeedAt(t + 0.003 * static_cast<double>(i), kNames[i], static_cast<std::int64_t>(n % 4));
  }
  return n;
}

// `remember`: A's and B's net.forget_after_s (C's is the default).
void Partition(Duration length, Shape shape, const std::string& label, Duration remember = 600.0) {
  Cluster c(1, kHeartbeat, kTimeout);
  c.net().SetFaults(Delay());
  // A and B name each other, C names only A and learns of B from A.
  const auto forget = [remember](Cluster::Member& m) { m.options.limits.forget_after = remember; };
  c.Add("A", {"B"}, forget);
  c.Add("B", {"A"}, forget);
  c.Add("C", {"A"});
  for (const std::string& x : kNames)
    c.Start(x);
  ASSERT_TRUE(c.RunUntilTrue([&] { return AllAlive(c); }, 2.0));
  ASSERT_EQ(c["C"].options.limits.forget_after, 600.0);  // the shipped default

  // 30 s of traffic (some thousand datagrams each way), then the partition.
  const Time start = c.now();
  FeedAll(c, start, start + 30.0);
  // The nodes started at 0 and beat every 200 ms: the partition begins, and
  // ends, 1 ms after a heartbeat, the worst phase (the next greeting is a
  // whole period away).
  c.RunUntil(30.2 + 0.001);
  const Endpoint a = c["A"].peer_address(), b = c["B"].peer_address(), cc = c["C"].peer_address();
  if (shape == Shape::kBothWays) {
    c.net().Cut(cc, true);
  } else {
    c.net().SetFaults(a, cc, Lost());
    c.net().SetFaults(b, cc, Lost());
  }
  const Time cut = c.now();
  // Events go on for a while: A and B keep sending to C while it is alive
  // to them.
  FeedAll(c, cut, cut + std::min(60.0, length / 2));
  c.RunUntil(cut + length);
  if (length > 600.0) {  // the case of the audit: C forgot the others
    EXPECT_EQ(c.node("C").counters().peers_forgotten, 2u);
  }

  // The network comes back: all alive within two heartbeats.
  if (shape == Shape::kBothWays) {
    c.net().Cut(cc, false);
  } else {
    c.net().SetFaults(a, cc, Delay());
    c.net().SetFaults(b, cc, Delay());
  }
  const std::uint64_t replayed_before = Replayed(c);
  const std::uint64_t refused_before = Refused(c);
  const auto healed = c.RunUntilTrue([&] { return AllAlive(c); }, 60.0);
  std::vector<std::pair<std::string, std::string>> pairs;
  for (const std::string& x : kNames) {
    for (const std::string& y : kNames) {
      if (x != y)
        pairs.emplace_back(x, y);
    }
  }
  std::map<std::pair<std::string, std::string>, std::uint64_t> before;
  for (const auto& [x, y] : pairs)
    before[{x, y}] = ActivationsAt(c, x, y);

  // Ten seconds of events after healing: each makes one activation to each
  // of the others.
  const Time back = c.now();
  const std::uint64_t fed = FeedAll(c, back + 0.01, back + 10.0);
  c.RunUntil(back + 10.5);
  const std::uint64_t replayed = Replayed(c) - replayed_before;
  std::uint64_t fewest = fed;
  for (const auto& [x, y] : pairs)
    fewest = std::min(fewest, ActivationsAt(c, x, y) - before[{x, y}]);
  std::uint64_t lost_counted = 0;
  for (const std::string& x : kNames) {
    for (const Peer& p : c.node(x).membership().table().peers())
      lost_counted += p.lost();
  }
  std::printf(
      "partition %s: alive again after %s heartbeats (%.3f s), dropped as replayed %llu (%llu "
      "before healing), refused %llu; after healing %llu of %llu activations each way at "
      "least; lost by sequence gaps %llu, by the network %llu\n",
      label.c_str(), healed ? std::to_string(*healed / kHeartbeat).substr(0, 4).c_str() : "never",
      healed ? *healed : -1.0, static_cast<unsigned long long>(replayed),
      static_cast<unsigned long long>(replayed_before),
      static_cast<unsigned long long>(Refused(c) - refused_before),
      static_cast<unsigned long long>(fewest), static_cast<unsigned long long>(fed),
      static_cast<unsigned long long>(lost_counted),
      static_cast<unsigned long long>(c.net().stats().lost));
  for (const auto& [x, y] : pairs) {
    const std::uint64_t got = ActivationsAt(c, x, y) - before[{x, y}];
    EXPECT_EQ(got, fed) << label << ": " << x << " from " << y;
    // The gaps a receiver counts are datagrams the network lost.
    const Peer* p = c.PeerOf(x, y);
    ASSERT_NE(p, nullptr) << label << ": " << x << " knows " << y;
    EXPECT_LE(p->lost(), c.net().stats(c[y].peer_address(), c[x].peer_address()).lost)
        << label << ": " << x << " counts more lost from " << y << " than the network lost";
  }
  ASSERT_TRUE(healed) << label << ": not all alive 60 s after healing";
  EXPECT_LE(*healed, 2 * kHeartbeat) << label;
  EXPECT_EQ(replayed, 0u) << label;
  EXPECT_EQ(Replayed(c), 0u) << label << ": nothing in this network is ever a replay";
  EXPECT_EQ(Refused(c), 0u) << label;
  EXPECT_TRUE(AllAlive(c)) << label;
}

TEST(PartitionTest, TenSecondsBothWays) {
  Partition(10.0, Shape::kBothWays, "10 s both ways");
}
TEST(PartitionTest, TenSecondsOneWay) {
  Partition(10.0, Shape::kOneWay, "10 s one way");
}
TEST(PartitionTest, TwentyMinutesBothWays) {
  Partition(20 * 60.0, Shape::kBothWays, "20 min both ways");
}
TEST(PartitionTest, TwentyMinutesOneWay) {
  Partition(20 * 60.0, Shape::kOneWay, "20 min one way");
}
// The audit's case exactly: C forgot A and B, they still know C (a longer
// net.forget_after_s), and C's new datagrams to them must not be replays.
TEST(PartitionTest, TwentyMinutesBothWaysTheOthersRemember) {
  Partition(20 * 60.0, Shape::kBothWays, "20 min both ways, A and B forget after 1 h", 3600.0);
}
TEST(PartitionTest, TwoHoursBothWays) {
  Partition(2 * 3600.0, Shape::kBothWays, "2 h both ways");
}
TEST(PartitionTest, TwoHoursOneWay) {
  Partition(2 * 3600.0, Shape::kOneWay, "2 h one way");
}

}  // namespace
}  // namespace ratem::net
