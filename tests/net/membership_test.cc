// The peer protocol as a pure function of time and datagrams: what
// Membership answers, greets, heartbeats, expires and forgets, read back
// through the codec.

#include "net/membership.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

namespace ratem::net {
namespace {

Endpoint At(std::uint8_t host) {
  return {Address::V4({127, 0, 0, host}), 7500};
}

struct Fixture {
  std::vector<std::string> log;
  Reporter reporter{"A", [this](LogLevel, const std::string& l) { log.push_back(l); }};
  Membership m{Options(), reporter};

  static MembershipOptions Options() {
    MembershipOptions o;
    o.name = "A";
    o.instance = 10;
    o.listen = "127.0.0.1:7500";
    o.limits.timeout = 0.4;
    o.limits.greet_interval = 0.1;
    o.limits.forget_after = 5.0;
    o.limits.candidate_tries = 3;
    return o;
  }
  bool Logged(const std::string& text) const {
    for (const std::string& l : log) {
      if (l.find(text) != std::string::npos)
        return true;
    }
    return false;
  }
};

// Each datagram of `out`, decoded, with where it goes.
std::vector<std::pair<Endpoint, wire::Envelope>> Sent(const Outbox& out) {
  std::vector<std::pair<Endpoint, wire::Envelope>> sent;
  for (const Outgoing& o : out) {
    const Decoded d = Decode(o.bytes.data(), o.bytes.size());
    EXPECT_TRUE(d.ok()) << d.detail;
    sent.emplace_back(o.to, d.envelope);
  }
  return sent;
}

wire::Envelope From(const std::string& name, std::uint64_t sequence, const std::string& receiver) {
  wire::Envelope e = MakeEnvelope(name, 20, sequence);
  e.set_receiver(receiver);
  return e;
}

TEST(MembershipTest, GreetsAnswersLearnsAndHeartbeats) {
  Fixture f;
  f.m.AddConfigured(At(2));
  Outbox out;
  EXPECT_TRUE(f.m.OnHeartbeat(0.0, out).empty());
  auto sent = Sent(out);
  ASSERT_EQ(sent.size(), 1u);  // a greeting to the configured peer
  EXPECT_EQ(sent[0].first, At(2));
  ASSERT_TRUE(sent[0].second.has_hello());
  EXPECT_FALSE(sent[0].second.hello().reply());
  EXPECT_EQ(sent[0].second.hello().listen(), "127.0.0.1:7500");
  EXPECT_EQ(sent[0].second.sequence(), 1u);

  // B answers and names C, whom A greets at once; an answer is not answered.
  wire::Envelope answer = From("B", 1, "A");
  answer.mutable_hello()->set_reply(true);
  answer.mutable_hello()->set_listen("127.0.0.2:7500");
  wire::PeerAddress* c = answer.mutable_hello()->add_known();
  c->set_name("C");
  c->set_address("127.0.0.3:7500");
  out.clear();
  EXPECT_EQ(f.m.OnDatagram(answer, At(2), false, 0.05, out), Membership::Verdict::kAccepted);
  sent = Sent(out);
  ASSERT_EQ(sent.size(), 1u);
  EXPECT_EQ(sent[0].first, At(3));
  EXPECT_TRUE(sent[0].second.has_hello());
  EXPECT_TRUE(f.m.table().Find("B")->alive);
  EXPECT_TRUE(f.Logged("A: peer B alive at 127.0.0.2:7500"));

  // D greets A: the answer names D and lists the peers alive.
  wire::Envelope hello = From("D", 1, "");
  hello.mutable_hello()->set_listen("127.0.0.4:7500");
  out.clear();
  EXPECT_EQ(f.m.OnDatagram(hello, At(4), false, 0.06, out), Membership::Verdict::kAccepted);
  sent = Sent(out);
  ASSERT_EQ(sent.size(), 1u);
  EXPECT_EQ(sent[0].first, At(4));
  EXPECT_EQ(sent[0].second.receiver(), "D");
  EXPECT_TRUE(sent[0].second.hello().reply());
  ASSERT_EQ(sent[0].second.hello().known_size(), 2);
  EXPECT_EQ(sent[0].second.hello().known(0).name(), "B");
  EXPECT_EQ(sent[0].second.hello().known(0).address(), "127.0.0.2:7500");

  // The same Hello again is a replay: dropped, counted, not answered.
  out.clear();
  EXPECT_EQ(f.m.OnDatagram(hello, At(4), false, 0.07, out), Membership::Verdict::kDropped);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(f.reporter.counters.replayed, 1u);

  // The next period: a heartbeat to each peer, each with its own sequence,
  // and C greeted again.
  out.clear();
  EXPECT_TRUE(f.m.OnHeartbeat(0.2, out).empty());
  sent = Sent(out);
  ASSERT_EQ(sent.size(), 3u);
  EXPECT_EQ(sent[0].first, At(2));
  EXPECT_TRUE(sent[0].second.has_heartbeat());
  EXPECT_EQ(sent[0].second.receiver(), "B");
  EXPECT_EQ(sent[0].second.sequence(), 2u);  // after the greeting
  EXPECT_EQ(sent[1].first, At(4));
  // After the answer. Each count after A's first begins more than
  // kRestartJump above every sequence A sent (C's began at 65 538).
  EXPECT_EQ(sent[1].second.sequence(), 1 + 2 * (ReplayWindow::kRestartJump + 1) + 1);
  EXPECT_EQ(sent[2].first, At(3));
  EXPECT_TRUE(sent[2].second.has_hello());
}

TEST(MembershipTest, ByeExpiryForgettingAndGivingUp) {
  Fixture f;
  Outbox out;
  wire::Envelope b = From("B", 1, "A");
  b.mutable_heartbeat();
  EXPECT_EQ(f.m.OnDatagram(b, At(2), false, 0.0, out), Membership::Verdict::kAccepted);
  // A heartbeat from a peer not known yet is greeted: it may not know us.
  ASSERT_EQ(Sent(out).size(), 1u);
  EXPECT_TRUE(Sent(out)[0].second.has_hello());
  wire::Envelope d = From("D", 1, "A");
  d.mutable_heartbeat();
  f.m.OnDatagram(d, At(4), false, 0.0, out);
  d.set_sequence(2);
  EXPECT_EQ(f.m.OnDatagram(d, At(4), false, 0.3, out), Membership::Verdict::kAccepted);

  wire::Envelope bye = From("B", 2, "A");
  bye.mutable_bye();
  EXPECT_EQ(f.m.OnDatagram(bye, At(2), false, 0.2, out), Membership::Verdict::kLeft);
  EXPECT_FALSE(f.m.table().Find("B")->alive);
  EXPECT_TRUE(f.Logged("A: peer B said bye"));
  // A Bye from someone not known is refused.
  wire::Envelope stranger = From("E", 1, "A");
  stranger.mutable_bye();
  EXPECT_EQ(f.m.OnDatagram(stranger, At(5), false, 0.2, out), Membership::Verdict::kDropped);
  EXPECT_EQ(f.reporter.counters.refused, 1u);

  out.clear();
  EXPECT_TRUE(f.m.OnHeartbeat(0.65, out).empty());
  EXPECT_EQ(f.m.OnHeartbeat(0.75, out), std::vector<std::string>{"D"});  // 0.4 s unheard
  EXPECT_TRUE(f.Logged("A: peer D not heard for 400 ms: not alive"));
  EXPECT_TRUE(f.m.OnHeartbeat(5.1, out).empty());
  EXPECT_EQ(f.reporter.counters.peers_forgotten, 1u);  // B, dead since 0.0
  EXPECT_TRUE(f.Logged("A: peer B not alive for 5 s: forgotten"));
  f.m.OnHeartbeat(5.5, out);
  EXPECT_EQ(f.reporter.counters.peers_forgotten, 2u);
  EXPECT_TRUE(f.m.table().peers().empty());

  // A learned address is greeted candidate_tries times, then given up.
  wire::Envelope g = From("G", 1, "");
  g.mutable_hello()->set_reply(true);
  wire::PeerAddress* h = g.mutable_hello()->add_known();
  h->set_name("H");
  h->set_address("127.0.0.8:7500");
  f.m.OnDatagram(g, At(7), false, 6.0, out);
  int greetings = 0;
  for (int k = 0; k < 10; ++k) {
    out.clear();
    f.m.OnHeartbeat(6.0 + 0.2 * k, out);
    for (const auto& [to, e] : Sent(out))
      greetings += to == At(8) && e.has_hello();
  }
  EXPECT_EQ(greetings, 2);  // and the first when it was learned: 3
  EXPECT_TRUE(f.Logged("A: no answer from 127.0.0.8:7500 after 3 greetings: given up"));
  EXPECT_TRUE(f.m.table().candidates().empty());
}

// A partition longer than forget_after. A forgets B and greets
// B's configured address for as long as nobody answers there; its new count
// towards B never repeats a sequence, so B, which still remembers A, takes
// the greeting and what follows as a restart of A's count, not as replays,
// and still refuses every datagram of A it took before.
TEST(MembershipTest, AForgottenConfiguredPeerIsGreetedForeverWithSequencesNeverReused) {
  Fixture f;
  f.m.AddConfigured(At(2));
  PeerTable b(PeerLimits{});  // B's view of A: B never forgets it here
  Outbox out;
  std::vector<wire::Envelope> captured;  // everything A sent B, as an attacker keeps it
  std::uint64_t highest = 0;
  const auto deliver = [&](Time now) {
    int n = 0;
    for (const auto& [to, e] : Sent(out)) {
      if (to != At(2))
        continue;
      captured.push_back(e);
      highest = std::max(highest, e.sequence());
      Arrival a;
      a.name = e.sender();
      a.instance = e.instance();
      a.sequence = e.sequence();
      a.named = e.receiver() == "B";
      a.hello = e.has_hello();
      a.from = At(1);
      a.now = now;
      const Admission admitted = b.Admit(a);
      EXPECT_TRUE(admitted.accepted()) << "sequence " << e.sequence() << " at " << now;
      ++n;
    }
    out.clear();
    return n;
  };
  // Joined: B answers A's greeting; A heartbeats B for a while.
  f.m.OnHeartbeat(0.0, out);
  EXPECT_EQ(deliver(0.0), 1);
  wire::Envelope answer = From("B", 1, "A");
  answer.mutable_hello()->set_reply(true);
  f.m.OnDatagram(answer, At(2), false, 0.01, out);
  for (int k = 1; k <= 20; ++k) {
    wire::Envelope beat = From("B", 1 + static_cast<std::uint64_t>(k), "A");
    beat.mutable_heartbeat();
    f.m.OnDatagram(beat, At(2), false, 0.1 * k, out);
    f.m.OnHeartbeat(0.1 * k + 0.05, out);
    EXPECT_EQ(deliver(0.1 * k + 0.05), 1);
  }
  ASSERT_TRUE(f.m.table().candidates().empty());

  // B falls silent: not alive, then forgotten (forget_after 5 s), and its
  // configured address greeted again, once per greet_interval (0.1 s), for
  // an hour; none of it reaches B.
  int greetings = 0;
  Time t = 2.1;
  for (; t < 3600.0; t += 0.1) {
    f.m.OnHeartbeat(t, out);
    for (const auto& [to, e] : Sent(out)) {
      if (to == At(2) && e.has_hello() && e.receiver().empty())
        ++greetings;
    }
    out.clear();
  }
  EXPECT_EQ(f.reporter.counters.peers_forgotten, 1u);
  EXPECT_TRUE(f.Logged("A: peer B not alive for 5 s: forgotten"));
  ASSERT_EQ(f.m.table().candidates().size(), 1u);
  EXPECT_TRUE(f.m.table().candidates()[0].configured);
  EXPECT_GE(greetings, 35000);  // (3600 - 7.5) / 0.1 and a few rounding steps
  EXPECT_LE(greetings, 36000);
  EXPECT_FALSE(f.Logged("given up"));

  // The network is back: A's next greeting, B's answer, A's heartbeat.
  f.m.OnHeartbeat(t, out);
  const auto sent = Sent(out);
  ASSERT_EQ(sent.size(), 1u);
  EXPECT_GT(sent[0].second.sequence(), highest + ReplayWindow::kRestartJump);
  EXPECT_EQ(deliver(t), 1);
  wire::Envelope back = From("B", 100, "A");
  back.mutable_hello()->set_reply(true);
  EXPECT_EQ(f.m.OnDatagram(back, At(2), false, t + 0.01, out), Membership::Verdict::kAccepted);
  EXPECT_TRUE(f.m.table().Find("B")->alive);
  f.m.OnHeartbeat(t + 0.1, out);
  EXPECT_EQ(deliver(t + 0.1), 1);
  EXPECT_EQ(b.Find("A")->lost(), 0u);  // a restart of the count, not loss

  // Every datagram of A that B took is still refused.
  for (const wire::Envelope& e : captured) {
    Arrival a;
    a.name = e.sender();
    a.instance = e.instance();
    a.sequence = e.sequence();
    a.named = e.receiver() == "B";
    a.hello = e.has_hello();
    a.from = At(1);
    a.now = t + 0.2;
    EXPECT_EQ(b.Admit(a).verdict, Admission::Verdict::kReplayed) << e.sequence();
  }
}

Arrival Datagram(std::string_view name, std::uint64_t sequence, bool named, Time now) {
  Arrival a;
  a.name = name;
  a.instance = 7;
  a.sequence = sequence;
  a.named = named;
  a.from = At(2);
  a.now = now;
  return a;
}

// The windows of one instance: a greeting (a datagram that names no
// receiver) captured on its way to another address, sent on to us, cannot
// move the window of the datagrams that name us, so it cannot make the
// peer's own count towards us look old; and it is taken once only.
TEST(PeerTableTest, AGreetingCapturedElsewhereCannotPushTheNamedWindowAhead) {
  PeerTable t(PeerLimits{});
  for (std::uint64_t s = 1; s <= 50; ++s)
    ASSERT_TRUE(t.Admit(Datagram("B", s, true, 0.01 * s)).accepted());
  Arrival greeting = Datagram("B", 1'000'000, false, 1.0);
  greeting.hello = true;
  EXPECT_TRUE(t.Admit(greeting).accepted());
  EXPECT_EQ(t.Admit(greeting).verdict, Admission::Verdict::kReplayed);
  for (std::uint64_t s = 51; s <= 60; ++s)
    EXPECT_TRUE(t.Admit(Datagram("B", s, true, 1.0 + 0.01 * s)).accepted()) << s;
  EXPECT_EQ(t.Find("B")->lost(), 0u);
  EXPECT_EQ(t.Admit(Datagram("B", 55, true, 2.0)).verdict, Admission::Verdict::kReplayed);
  // A count far ahead that names us is a restart: nothing lost, and all
  // that came before too old.
  const Admission restart = t.Admit(Datagram("B", 60 + ReplayWindow::kRestartJump + 1, true, 3.0));
  EXPECT_TRUE(restart.accepted());
  EXPECT_TRUE(restart.count_restart);
  EXPECT_EQ(t.Find("B")->lost(), 0u);
  EXPECT_EQ(t.Admit(Datagram("B", 60, true, 3.1)).verdict, Admission::Verdict::kReplayed);
}

// A configured address is greeted again whenever no peer is known there:
// after its peer is forgotten, and after it is pushed out to make room.
TEST(PeerTableTest, AConfiguredAddressIsACandidateAgainOnceItsPeerIsGone) {
  PeerLimits limits;
  limits.max_peers = 1;
  limits.forget_after = 60.0;
  PeerTable t(limits);
  t.AddCandidate(At(2), true);
  ASSERT_TRUE(t.Admit(Datagram("B", 1, true, 0.0)).accepted());
  EXPECT_TRUE(t.candidates().empty());
  t.Expire(10.0);
  EXPECT_EQ(t.Forget(70.0).size(), 1u);
  ASSERT_EQ(t.candidates().size(), 1u);
  EXPECT_EQ(t.candidates()[0].address, At(2));
  EXPECT_TRUE(t.candidates()[0].configured);
  // Greeted once per greet_interval, never given up.
  int greetings = 0;
  for (int k = 0; k < 1000; ++k)
    greetings +=
        static_cast<int>(t.DueForGreeting(70.0 + k * limits.greet_interval, nullptr).size());
  EXPECT_EQ(greetings, 1000);
  // Back, then dead and pushed out by a newcomer (max_peers 1).
  ASSERT_TRUE(t.Admit(Datagram("B", 2, true, 600.0)).accepted());
  EXPECT_TRUE(t.candidates().empty());
  t.Expire(610.0);
  Arrival d = Datagram("D", 1, true, 611.0);
  d.from = At(4);
  ASSERT_TRUE(t.Admit(d).accepted());
  EXPECT_EQ(t.Find("B"), nullptr);
  ASSERT_EQ(t.candidates().size(), 1u);
  EXPECT_EQ(t.candidates()[0].address, At(2));
  // A learned address is not kept: given up after candidate_tries.
  t.AddCandidate(At(5), false);
  std::vector<Endpoint> given_up;
  for (int k = 0; k <= limits.candidate_tries; ++k)
    t.DueForGreeting(620.0 + k, &given_up);
  EXPECT_EQ(given_up, std::vector<Endpoint>{At(5)});
  EXPECT_EQ(t.candidates().size(), 1u);
}

}  // namespace
}  // namespace ratem::net

namespace ratem::net {
namespace {

// Drops are logged per (reason, source): the first at once, then once a
// minute with the count; all pairs together at most kDropPairs lines a
// minute, so that a sender rotating its source port cannot flood the log.
TEST(ReporterTest, DropsAreLoggedOncePerPairAndBoundedOverall) {
  std::vector<std::string> lines;
  Reporter r("A", [&](LogLevel, const std::string& line) { lines.push_back(line); });
  r.Dropped("bad_mac", "127.0.0.1:1000", 0.0, "x");
  r.Dropped("bad_mac", "127.0.0.1:1000", 1.0, "x");
  r.Dropped("replayed", "127.0.0.1:1000", 2.0, "x");
  r.Dropped("bad_mac", "127.0.0.1:1001", 3.0, "x");
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_NE(lines[0].find("A: dropped a datagram from 127.0.0.1:1000: bad_mac, x"),
            std::string::npos)
      << lines[0];
  r.Dropped("bad_mac", "127.0.0.1:1000", 61.0, "x");
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_NE(lines[3].find("(1 more of this kind from there since the last such line)"),
            std::string::npos)
      << lines[3];
  // 500 sources in one minute: at most kDropPairs lines.
  lines.clear();
  for (int port = 0; port < 500; ++port)
    r.Dropped("malformed", "127.0.0.1:" + std::to_string(2000 + port), 62.0 + 0.01 * port, "x");
  EXPECT_EQ(lines.size(), Reporter::kDropPairs - 1);  // one went to the pair at 61 s
  EXPECT_GT(r.counters.cap_hits, 0u);
  lines.clear();
  r.Dropped("malformed", "127.0.0.1:9999", 200.0, "x");
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_NE(lines[0].find("more dropped datagrams were not logged in the last minute"),
            std::string::npos)
      << lines[0];
}

}  // namespace
}  // namespace ratem::net
