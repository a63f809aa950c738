// Partitions heal: three PeerNodes over a MemoryNetwork in virtual
// time, with ratemd's shipped net.* defaults (heartbeat 200 ms, timeout
// 2 400 ms, forget after 600 s), lose the network of one of them for 10 s,
// 20 min or 2 h, both ways or one way, and must be alive to each other
// within two heartbeats of the network coming back, their activations
// flowing both ways and none of their datagrams dropped as replayed.
//
// Each test prints one line that starts with "partition " (the figures:
// the time to alive again in heartbeats, the datagrams dropped as replayed,
// the activations after healing, the losses counted against the network's).
//
// The same in sessions (PartitionSessionsTest), as the shipped configs run:
// every peer and sensor port a SecureTransport, with an identity per node or
// under a shared key. A partition longer than session.reject_after_s (180 s)
// outlives every session, so the network's return needs fresh handshakes;
// those tests print "partition sessions ..." with the handshakes completed
// and the datagrams the session layer dropped. Two more: C restarts during
// the partition (a new instance, new sessions), and a sealed datagram
// captured before the partition is replayed after it (refused, counted).

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "cluster.h"

namespace ratem::net {
namespace {

using testing::Cluster;
using testing::ClusterSessions;

constexpr Duration kHeartbeat = 0.2;  // net.heartbeat_ms = 200
constexpr Duration kTimeout = 2.4;    // net.peer_timeout_ms = 2400
constexpr Duration kLinkDelay = 0.001;
constexpr std::uint8_t kSealedData = 0xF4;  // the first byte of a session's Data datagram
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

// The session layers' counters of every node's peer and input ports, and
// their datagrams dropped for not being sealed.
struct SessionFigures {
  SessionCounters peer, input;
  std::uint64_t plain_dropped = 0;
  std::uint64_t drops() const {
    std::uint64_t n = plain_dropped;
    for (const SessionCounters* k : {&peer, &input})
      n += k->sealed_unknown + k->sealed_bad + k->sealed_replayed + k->sealed_expired +
           k->queue_dropped + k->malformed;
    return n;
  }
};

void Add(SessionCounters& to, const SessionCounters& k) {
  to.handshakes_initiated += k.handshakes_initiated;
  to.handshakes_answered += k.handshakes_answered;
  to.handshakes_completed += k.handshakes_completed;
  to.handshakes_refused += k.handshakes_refused;
  to.handshakes_limited += k.handshakes_limited;
  to.cookies_sent += k.cookies_sent;
  to.signatures_checked += k.signatures_checked;
  to.sealed_unknown += k.sealed_unknown;
  to.sealed_bad += k.sealed_bad;
  to.sealed_replayed += k.sealed_replayed;
  to.sealed_expired += k.sealed_expired;
  to.queue_dropped += k.queue_dropped;
  to.remotes_evicted += k.remotes_evicted;
  to.malformed += k.malformed;
}

// Of the nodes as they run now (a restarted node's count anew).
SessionFigures SessionFiguresOf(Cluster& c) {
  SessionFigures f;
  for (const std::string& x : kNames) {
    if (c[x].secure_peer == nullptr)
      continue;
    Add(f.peer, c[x].secure_peer->counters());
    Add(f.input, c[x].secure_input->counters());
    f.plain_dropped += c[x].secure_peer->plain_dropped() + c[x].secure_input->plain_dropped();
  }
  return f;
}

struct Case {
  Duration length = 10.0;
  Shape shape = Shape::kBothWays;
  std::string label;
  Duration remember = 600.0;  // A's and B's net.forget_after_s (C's is the default)
  ClusterSessions sessions = ClusterSessions::kNone;
  bool restart = false;  // C is killed and started again halfway through the partition
  bool replay = false;   // a sealed datagram C sent A before the partition comes again after
};

void Partition(const Case& k);

void Partition(Duration length, Shape shape, const std::string& label, Duration remember = 600.0) {
  Case k;
  k.length = length;
  k.shape = shape;
  k.label = label;
  k.remember = remember;
  Partition(k);
}

void Partition(const Case& k) {
  const Duration length = k.length;
  const Shape shape = k.shape;
  const std::string& label = k.label;
  const Duration remember = k.remember;
  const bool sessions = k.sessions != ClusterSessions::kNone;
  Cluster c(1, kHeartbeat, kTimeout);
  if (sessions)
    c.UseSessions(k.sessions);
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
  if (sessions) {
    // A session with each of the others on the peer port, and the
    // feeder's to come on the sensor port.
    for (const std::string& x : kNames)
      EXPECT_EQ(c[x].secure_peer->sessions_active(), 2u) << label << ": " << x;
  }
  // The last sealed datagram C's session with A carried before the
  // partition, as it was on the wire (what an attacker would keep).
  std::vector<std::uint8_t> captured;
  if (k.replay) {
    const Endpoint from_c = c["C"].peer_address();
    c["A"].peer_wire = [&captured, from_c](const Datagram& d) {
      if (d.from == from_c && IsSessionDatagram(d.bytes) && d.bytes[0] == kSealedData)
        captured.assign(d.bytes.begin(), d.bytes.end());
    };
  }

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
  if (k.replay) {  // nothing of C reaches A from now on
    c["A"].peer_wire = {};
    ASSERT_FALSE(captured.empty()) << label;
  }
  const std::uint64_t instance_before = c.node("C").instance();
  if (k.restart) {
    // kill -9 halfway, and a new instance at once: new sessions, which
    // nobody on the other side of the partition hears of. 1 ms early, so
    // that the new instance's beats keep the worst phase: the network
    // comes back 1 ms after one.
    c.RunUntil(cut + length / 2 - 0.001);
    c.Kill("C");
    c.Start("C");
    ASSERT_EQ(c["C"].starts, 2) << label;
  }
  c.RunUntil(cut + length);
  if (length > 600.0 && !k.restart) {  // the case of the audit: C forgot the others
    EXPECT_EQ(c.node("C").counters().peers_forgotten, 2u);
  }
  const SessionFigures sessions_before = SessionFiguresOf(c);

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
  // The captured datagram again, from C's address (sent past C's session
  // layer, as from the wire): A must refuse it, and count it.
  std::optional<SessionCounters> replay_before;
  std::uint64_t replay_refused = 0;
  if (k.replay) {
    replay_before = c["A"].secure_peer->counters();
    c["C"].peer->Send(c["A"].peer_address(), captured);
    c.RunFor(0.01);
    const SessionCounters& after = c["A"].secure_peer->counters();
    replay_refused = (after.sealed_unknown - replay_before->sealed_unknown) +
                     (after.sealed_replayed - replay_before->sealed_replayed) +
                     (after.sealed_expired - replay_before->sealed_expired) +
                     (after.sealed_bad - replay_before->sealed_bad);
  }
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
  const SessionFigures sessions_after = SessionFiguresOf(c);
  std::string session_text;
  if (sessions) {
    const SessionCounters& p = sessions_after.peer;
    const SessionCounters& h = sessions_before.peer;
    char line[512];
    std::snprintf(
        line, sizeof line,
        "; handshakes completed after the network came back %llu (on the peer ports; %llu "
        "in all, %llu initiated), session drops after it %llu (unknown %llu, replayed %llu, "
        "expired %llu, held and dropped %llu), during the partition %llu; replay refused %llu",
        static_cast<unsigned long long>(p.handshakes_completed - h.handshakes_completed),
        static_cast<unsigned long long>(p.handshakes_completed +
                                        sessions_after.input.handshakes_completed),
        static_cast<unsigned long long>(p.handshakes_initiated),
        static_cast<unsigned long long>(sessions_after.drops() - sessions_before.drops()),
        static_cast<unsigned long long>(p.sealed_unknown - h.sealed_unknown),
        static_cast<unsigned long long>(p.sealed_replayed - h.sealed_replayed),
        static_cast<unsigned long long>(p.sealed_expired - h.sealed_expired),
        static_cast<unsigned long long>(p.queue_dropped - h.queue_dropped),
        static_cast<unsigned long long>(sessions_before.drops()),
        static_cast<unsigned long long>(replay_refused));
    session_text = line;
  }
  std::printf(
      "partition %s: alive again after %s heartbeats (%.3f s), dropped as replayed %llu (%llu "
      "before healing), refused %llu; after healing %llu of %llu activations each way at "
      "least; lost by sequence gaps %llu, by the network %llu%s\n",
      label.c_str(), healed ? std::to_string(*healed / kHeartbeat).substr(0, 4).c_str() : "never",
      healed ? *healed : -1.0, static_cast<unsigned long long>(replayed),
      static_cast<unsigned long long>(replayed_before),
      static_cast<unsigned long long>(Refused(c) - refused_before),
      static_cast<unsigned long long>(fewest), static_cast<unsigned long long>(fed),
      static_cast<unsigned long long>(lost_counted),
      static_cast<unsigned long long>(c.net().stats().lost), session_text.c_str());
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
  if (k.restart) {
    EXPECT_NE(c.node("C").instance(), instance_before) << label;
    for (const char* x : {"A", "B"}) {
      const Peer* p = c.PeerOf(x, "C");
      ASSERT_NE(p, nullptr) << label << ": " << x;
      EXPECT_EQ(p->instance, c.node("C").instance()) << label << ": " << x << " knows the new C";
    }
  }
  if (!sessions)
    return;
  const SessionCounters& p = sessions_after.peer;
  // Nothing forged, nothing malformed, no handshake refused or held back
  // (a partition is not an attack).
  EXPECT_EQ(p.sealed_bad, 0u) << label;
  EXPECT_EQ(p.malformed + sessions_after.input.malformed, 0u) << label;
  EXPECT_EQ(p.handshakes_refused + sessions_after.input.handshakes_refused, 0u) << label;
  EXPECT_EQ(p.handshakes_limited + sessions_after.input.handshakes_limited, 0u) << label;
  EXPECT_EQ(sessions_after.plain_dropped, 0u) << label;
  if (length > 180.0 || k.restart) {
    // No session outlived the partition: the peers met again in new ones.
    EXPECT_GE(p.handshakes_completed - sessions_before.peer.handshakes_completed, 2u) << label;
  }
  for (const std::string& x : kNames)
    EXPECT_EQ(c[x].secure_peer->sessions_active(), 2u) << label << ": " << x;
  if (k.replay) {
    EXPECT_EQ(replay_refused, 1u) << label << ": the replayed datagram refused once";
    const SessionCounters& after = c["A"].secure_peer->counters();
    if (length < 180.0) {  // its session lives on: the window refuses it
      EXPECT_GE(after.sealed_replayed, replay_before->sealed_replayed + 1) << label;
    } else {  // its session is gone
      EXPECT_GE(after.sealed_unknown, replay_before->sealed_unknown + 1) << label;
    }
  }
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

Case InSessions(ClusterSessions mode, Duration length, Shape shape, const std::string& what) {
  Case k;
  k.length = length;
  k.shape = shape;
  k.sessions = mode;
  k.label = std::string("sessions (") +
            (mode == ClusterSessions::kSharedKey ? "shared key" : "identities") + ") " + what;
  return k;
}

TEST(PartitionSessionsTest, TenSecondsBothWays) {
  Partition(InSessions(ClusterSessions::kIdentities, 10.0, Shape::kBothWays, "10 s both ways"));
}
TEST(PartitionSessionsTest, TenSecondsOneWay) {
  Partition(InSessions(ClusterSessions::kIdentities, 10.0, Shape::kOneWay, "10 s one way"));
}
TEST(PartitionSessionsTest, TwentyMinutesBothWays) {
  Partition(
      InSessions(ClusterSessions::kIdentities, 20 * 60.0, Shape::kBothWays, "20 min both ways"));
}
TEST(PartitionSessionsTest, TwentyMinutesOneWay) {
  Partition(InSessions(ClusterSessions::kIdentities, 20 * 60.0, Shape::kOneWay, "20 min one way"));
}
TEST(PartitionSessionsTest, TwentyMinutesBothWaysTheOthersRemember) {
  Case k = InSessions(ClusterSessions::kIdentities, 20 * 60.0, Shape::kBothWays,
                      "20 min both ways, A and B forget after 1 h");
  k.remember = 3600.0;
  Partition(k);
}
TEST(PartitionSessionsTest, TwoHoursBothWays) {
  Partition(
      InSessions(ClusterSessions::kIdentities, 2 * 3600.0, Shape::kBothWays, "2 h both ways"));
}
TEST(PartitionSessionsTest, TwoHoursOneWay) {
  Partition(InSessions(ClusterSessions::kIdentities, 2 * 3600.0, Shape::kOneWay, "2 h one way"));
}
// net.key_file: every node the same key pair, each under its own name.
TEST(PartitionSessionsTest, SharedKeyTenSecondsBothWays) {
  Partition(InSessions(ClusterSessions::kSharedKey, 10.0, Shape::kBothWays, "10 s both ways"));
}
TEST(PartitionSessionsTest, SharedKeyTwentyMinutesBothWays) {
  Partition(
      InSessions(ClusterSessions::kSharedKey, 20 * 60.0, Shape::kBothWays, "20 min both ways"));
}
TEST(PartitionSessionsTest, SharedKeyTwoHoursBothWays) {
  Partition(InSessions(ClusterSessions::kSharedKey, 2 * 3600.0, Shape::kBothWays, "2 h both ways"));
}
// C restarts in the middle of the partition: A and B still hold (10 s) or
// have let go of (20 min) their sessions with the instance before.
TEST(PartitionSessionsTest, TenSecondsRestartDuring) {
  Case k = InSessions(ClusterSessions::kIdentities, 10.0, Shape::kBothWays,
                      "10 s both ways, C restarted during it");
  k.restart = true;
  Partition(k);
}
TEST(PartitionSessionsTest, TwentyMinutesRestartDuring) {
  Case k = InSessions(ClusterSessions::kIdentities, 20 * 60.0, Shape::kBothWays,
                      "20 min both ways, C restarted during it");
  k.restart = true;
  Partition(k);
}
// A datagram of C's session with A from before the partition, replayed
// after healing: within the same session (10 s: the replay window refuses
// it) and after it ended (20 min: no such session).
TEST(PartitionSessionsTest, TenSecondsReplayAfter) {
  Case k = InSessions(ClusterSessions::kIdentities, 10.0, Shape::kBothWays,
                      "10 s both ways, a datagram of before replayed after");
  k.replay = true;
  Partition(k);
}
TEST(PartitionSessionsTest, TwentyMinutesReplayAfter) {
  Case k = InSessions(ClusterSessions::kIdentities, 20 * 60.0, Shape::kBothWays,
                      "20 min both ways, a datagram of before replayed after");
  k.replay = true;
  Partition(k);
}

}  // namespace
}  // namespace ratem::net
