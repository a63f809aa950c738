// The peer protocol as a pure function of time and datagrams: what
// Membership answers, greets, heartbeats, expires and forgets, read back
// through the codec.

#include "net/membership.h"

#include <gtest/gtest.h>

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
  EXPECT_EQ(sent[1].second.sequence(), 2u);  // after the answer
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
