// ratemd against an attacker on the network (issue "Safe on a real network";
// docs/reliability.md): real processes, real UDP sockets on loopback. The
// test plays the peers and the attacker itself, with raw sockets, so that it
// can forge, replay and flood exactly.

#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <optional>
#include <thread>
#include <vector>

#include "harness.h"
#include "net/codec.h"
#include "raw_peer.h"

namespace ratem::testing {
namespace {

using std::chrono::milliseconds;

constexpr int kHeartbeatMs = 100;
constexpr int kTimeoutMs = 600;

std::vector<std::string> Quick(std::vector<std::string> extra = {}) {
  std::vector<std::string> flags = {"--net.heartbeat_ms=" + std::to_string(kHeartbeatMs),
                                    "--net.peer_timeout_ms=" + std::to_string(kTimeoutMs)};
  flags.insert(flags.end(), extra.begin(), extra.end());
  return flags;
}

fs::path MakeKey(const fs::path& dir, const std::string& name) {
  const fs::path key = dir / name;
  const CommandResult r = RunCommand({Binary("ratemctl").string(), "keygen", key.string()}, dir);
  EXPECT_EQ(r.code, 0) << r.out;
  return key;
}

Json Ready(const DaemonPorts& ports, const fs::path& dir) {
  return WaitFor(ports, dir, milliseconds(3000), [](const Json&) { return true; });
}

TEST(SecurityTest, WithAKeyForgedDatagramsAreDroppedCountedAndNeverAnswered) {
  TempDir dir;
  const fs::path key = MakeKey(dir.path(), "ratem.key");
  const DaemonPorts a = FreePorts();
  const DaemonPorts b = FreePorts();
  const std::vector<std::string> keyed =
      Quick({"--net.key_file=" + key.string(), "--input.key_file=" + key.string()});
  auto pa = StartDaemon("A", a, {b.peer_address()}, dir.path(), keyed);
  auto pb = StartDaemon("B", b, {}, dir.path(), keyed);
  const Json joined =
      WaitFor(a, dir.path(), milliseconds(3000), [](const Json& s) { return PeerAlive(s, "B"); });
  ASSERT_TRUE(PeerAlive(joined, "B")) << pa->Log() << pb->Log();

  // The attacker has no key: Byes, Hellos and heartbeats under B's name, and
  // activations, as plain Envelopes, as Envelopes with the MAC of builds
  // before sessions under the right key (captured from one, say), and in
  // sessions under another key (whose handshakes are refused).
  RawPeer attacker("B", 0xFFFFFFFFFFFFFFFFull);
  RawPeer mac("B", 0xFFFFFFFFFFFFFFFFull);
  mac.set_mac_key(net::LoadKeyFile(key.string()));
  RawPeer wrong("B", 0xFFFFFFFFFFFFFFFFull);
  net::Key other;
  other.bytes.fill(7);
  wrong.set_key(other);
  const Json before = Status(a, dir.path());
  int sent = 0;
  for (int round = 0; round < 40; ++round) {
    for (RawPeer* p : {&attacker, &mac, &wrong}) {
      wire::Envelope bye = p->Envelope("A");
      bye.mutable_bye();
      p->Send(a.peer, bye);
      p->Hello(a.peer);
      wire::Envelope act = p->Envelope("A");
      act.mutable_activation()->set_receptor(static_cast<std::uint64_t>(round));
      act.mutable_activation()->set_activity(1.0);
      p->Send(a.peer, act);
      if (p != &wrong)
        sent += 3;  // the wrong key's are held: its handshakes are refused
    }
    std::this_thread::sleep_for(milliseconds(10));
  }
  // Forged inputs to the sensor port too.
  wire::Envelope sample = attacker.Envelope();
  sample.mutable_event_sample()->set_event(1);
  attacker.Send(a.input, sample);
  mac.Send(a.input, sample);
  wrong.Send(a.input, sample);
  sent += 2;
  wrong.Pump(milliseconds(500));  // its handshakes again, refused again
  const std::size_t answers = attacker.Drain(milliseconds(300)).size() +
                              mac.Drain(milliseconds(10)).size() +
                              wrong.Drain(milliseconds(10)).size();
  const Json after = Status(a, dir.path());
  const double refused = Num(after, "handshakes_refused") - Num(before, "handshakes_refused");
  std::printf(
      "forged with no key, an old MAC or the wrong key: %d datagrams without a session, %g "
      "dropped by the session layer; %g handshakes under the wrong key refused; %zu answered; "
      "B alive %d, its activations %g -> %g\n",
      sent, Num(after, "sealed_dropped") - Num(before, "sealed_dropped"), refused, answers,
      PeerAlive(after, "B"), Num(*PeerIn(before, "B"), "activations_received"),
      Num(*PeerIn(after, "B"), "activations_received"));
  EXPECT_EQ(Num(after, "sealed_dropped") - Num(before, "sealed_dropped"), sent);
  EXPECT_GE(refused, 2);
  EXPECT_EQ(answers, 0u);
  EXPECT_TRUE(PeerAlive(after, "B"));
  EXPECT_EQ(Num(after, "events_in"), Num(before, "events_in"));
  EXPECT_EQ(Num(*PeerIn(after, "B"), "activations_received"),
            Num(*PeerIn(before, "B"), "activations_received"));
  EXPECT_EQ(Num(after, "cross_edges"), 0);

  // A daemon with another key never joins.
  const fs::path other_key = MakeKey(dir.path(), "other.key");
  const DaemonPorts c = FreePorts();
  auto pc = StartDaemon("C", c, {a.peer_address()}, dir.path(),
                        Quick({"--net.key_file=" + other_key.string()}));
  std::this_thread::sleep_for(milliseconds(1000));
  const Json last = Status(a, dir.path());
  EXPECT_EQ(PeerIn(last, "C"), nullptr);
  EXPECT_TRUE(PeerAlive(last, "B"));
}

TEST(SecurityTest, ReplaysAreDroppedAndNeverCountedTwice) {
  TempDir dir;
  const fs::path key = MakeKey(dir.path(), "ratem.key");
  const DaemonPorts a = FreePorts();
  auto pa = StartDaemon("A", a, {}, dir.path(), Quick({"--net.key_file=" + key.string()}));
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  RawPeer p("P", net::NewInstance());
  net::Key k;
  {
    std::ifstream in(key, std::ios::binary);
    in.read(reinterpret_cast<char*>(k.bytes.data()), static_cast<std::streamsize>(k.bytes.size()));
  }
  p.set_key(k);
  p.Hello(a.peer);
  std::vector<std::vector<std::uint8_t>> captured;
  for (int i = 0; i < 20; ++i) {
    wire::Envelope e = p.Envelope("A");
    e.mutable_activation()->set_receptor(static_cast<std::uint64_t>(i % 3));
    e.mutable_activation()->set_activity(0.9);
    captured.push_back(p.Send(a.peer, e));
    std::this_thread::sleep_for(milliseconds(5));
  }
  // Each datagram three more times, as a duplicating network or an attacker would.
  for (int copy = 0; copy < 3; ++copy) {
    for (const auto& c : captured)
      p.SendBytes(a.peer, c);
  }
  std::this_thread::sleep_for(milliseconds(300));
  const Json s = Status(a, dir.path());
  const Json* peer = PeerIn(s, "P");
  ASSERT_NE(peer, nullptr) << pa->Log();
  std::printf(
      "replays: 20 activations each sent 4 times: %g counted, %g dropped as replayed by their "
      "session, %g lost\n",
      Num(*peer, "activations_received"), Num(s, "sealed_dropped"), Num(*peer, "datagrams_lost"));
  EXPECT_EQ(Num(*peer, "activations_received"), 20);
  EXPECT_EQ(Num(s, "sealed_dropped"), 60);
  EXPECT_EQ(Num(*peer, "datagrams_lost"), 0);
}

TEST(SecurityTest, IdentityRulesWithoutAKey) {
  TempDir dir;
  const DaemonPorts a = FreePorts();
  auto pa = StartDaemon("A", a, {}, dir.path(), Quick());
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  RawPeer p("P", net::NewInstance());
  p.Hello(a.peer);
  ASSERT_TRUE(PeerAlive(
      WaitFor(a, dir.path(), milliseconds(1000), [](const Json& s) { return PeerAlive(s, "P"); }),
      "P"));
  // Forged Byes and heartbeats under P's name from another instance and
  // address, every 20 ms while P keeps up its heartbeats.
  RawPeer forger("P", 1);
  for (int i = 0; i < 50; ++i) {
    wire::Envelope bye = forger.Envelope("A");
    bye.mutable_bye();
    forger.Send(a.peer, bye);
    forger.Heartbeat(a.peer, "A");
    if (i % 5 == 0)
      p.Heartbeat(a.peer, "A");
    std::this_thread::sleep_for(milliseconds(20));
  }
  const Json s = Status(a, dir.path());
  std::printf(
      "identity: 100 forged Byes and heartbeats under a live peer's name: %g refused, "
      "the peer alive %d at %s\n",
      Num(s, "dropped_refused"), PeerAlive(s, "P"), Str(*PeerIn(s, "P"), "address").c_str());
  EXPECT_TRUE(PeerAlive(s, "P"));
  EXPECT_EQ(Str(*PeerIn(s, "P"), "address"), p.listen());
  EXPECT_GE(Num(s, "dropped_refused"), 100);
  // Forged replies do not redirect A's activations either: they still go to P.
  std::size_t to_forger = forger.Drain(milliseconds(200)).size();
  EXPECT_EQ(to_forger, 0u);
}

TEST(SecurityTest, SequenceNumbersFarAheadAreARestartNotLoss) {
  TempDir dir;
  const DaemonPorts a = FreePorts();
  auto pa = StartDaemon("A", a, {}, dir.path(), Quick());
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  RawPeer p("P", net::NewInstance());
  p.Hello(a.peer);
  p.Heartbeat(a.peer, "A");
  wire::Envelope far = p.Envelope("A");
  far.set_sequence(~std::uint64_t{0});
  far.mutable_heartbeat()->set_listen(p.listen());
  p.Send(a.peer, far);
  std::this_thread::sleep_for(milliseconds(200));
  const Json s = Status(a, dir.path());
  ASSERT_NE(PeerIn(s, "P"), nullptr) << pa->Log();
  EXPECT_EQ(Num(*PeerIn(s, "P"), "datagrams_lost"), 0);
  EXPECT_TRUE(PeerAlive(s, "P"));
}

TEST(SecurityTest, TablesAreBoundedAndLearnedAddressesAreGivenUp) {
  TempDir dir;
  const DaemonPorts a = FreePorts();
  auto pa = StartDaemon(
      "A", a, {}, dir.path(),
      Quick({"--net.max_peers=8", "--net.forget_after_s=1", "--net.candidate_tries=3"}));
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  // 200 Hellos with new names from one attacker.
  RawPeer attacker("x", 1);
  for (int i = 0; i < 200; ++i) {
    wire::Envelope e = net::MakeEnvelope("n" + std::to_string(i), 1, 1);
    e.mutable_hello()->set_listen(attacker.listen());
    attacker.Send(a.peer, e);
  }
  std::this_thread::sleep_for(milliseconds(300));
  const Json s = Status(a, dir.path());
  std::printf("200 Hellos with new names: %zu peers kept (net.max_peers 8), %g caps hit\n",
              s.at("peers").size(), Num(s, "cap_hits"));
  EXPECT_LE(s.at("peers").size() + static_cast<std::size_t>(Num(s, "peers_omitted")), 8u);
  EXPECT_GE(Num(s, "cap_hits"), 192);
  // They die and are forgotten.
  const Json later = WaitFor(a, dir.path(), milliseconds(4000),
                             [](const Json& j) { return j.at("peers").empty(); });
  EXPECT_TRUE(later.at("peers").empty());
  EXPECT_GE(Num(later, "peers_forgotten"), 8);

  // A Hello whose known list names listening loopback addresses (greeted
  // candidate_tries times each, then given up) and third-party addresses off
  // loopback (never greeted without a key).
  std::vector<std::unique_ptr<RawPeer>> victims;
  RawPeer liar("liar", 1);
  wire::Envelope hello = liar.Envelope();
  hello.mutable_hello()->set_listen(liar.listen());
  for (int i = 0; i < 4; ++i) {
    victims.push_back(std::make_unique<RawPeer>("v", 1));
    wire::PeerAddress* k = hello.mutable_hello()->add_known();
    k->set_name("v" + std::to_string(i));
    k->set_address(victims.back()->listen());
  }
  for (int i = 0; i < 20; ++i) {
    wire::PeerAddress* k = hello.mutable_hello()->add_known();
    k->set_name("w" + std::to_string(i));
    k->set_address("192.0.2." + std::to_string(i + 1) + ":7500");
  }
  liar.Send(a.peer, hello);
  // Three tries a heartbeat (100 ms) apart, then nothing: wait well past that.
  std::this_thread::sleep_for(milliseconds(1000));
  std::size_t greetings = 0;
  for (const auto& v : victims)
    greetings += v->Drain(milliseconds(10)).size();
  std::printf("a Hello naming 4 loopback addresses: %zu greetings in all (3 tries each at most)\n",
              greetings);
  EXPECT_GE(greetings, 4u);
  EXPECT_LE(greetings, 4u * 3u);
  EXPECT_TRUE(pa->Running());
}

TEST(SecurityTest, StatusRepliesAreNeverLargerThanTheRequestAndRateLimited) {
  TempDir dir;
  const DaemonPorts a = FreePorts();
  auto pa = StartDaemon("A", a, {}, dir.path(), Quick({"--status.rate_hz=20"}));
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  std::this_thread::sleep_for(milliseconds(1100));  // the bucket refills
  RawPeer probe("probe", 1);
  // An unpadded request (a few bytes): no answer.
  wire::Envelope small = probe.Envelope();
  small.mutable_status_request()->set_nonce(1);
  const std::vector<std::uint8_t> short_request = probe.Send(a.status, small);
  std::size_t in = 0;
  EXPECT_TRUE(probe.Drain(milliseconds(300), &in).empty());
  // Padded: answered, never with more bytes.
  const std::vector<std::uint8_t> padded = net::EncodeStatusRequest("probe", 1, 2);
  probe.SendBytes(a.status, padded);
  in = 0;
  const auto replies = probe.Drain(milliseconds(300), &in);
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_LE(in, padded.size());
  std::printf("status: a %zu-byte request got no reply; a %zu-byte one got %zu bytes\n",
              short_request.size(), padded.size(), in);
  // 200 requests at once: at most a burst of rate_hz answered.
  std::this_thread::sleep_for(milliseconds(1100));
  for (int i = 0; i < 200; ++i)
    probe.SendBytes(a.status, padded);
  const std::size_t answered = probe.Drain(milliseconds(500)).size();
  std::printf("status: 200 padded requests at once, %zu answered (status.rate_hz 20)\n", answered);
  EXPECT_GE(answered, 15u);
  EXPECT_LE(answered, 25u);
}

TEST(SecurityTest, Ipv6ListenWithIpv4Peers) {
  TempDir dir;
  const fs::path key = MakeKey(dir.path(), "ratem.key");
  DaemonPorts a = FreePorts();
  const DaemonPorts b = FreePorts();
  // A on every address of both families, B on IPv4 loopback, greeting A there.
  const std::vector<std::string> keyed = Quick({"--net.key_file=" + key.string()});
  std::vector<std::string> a_flags = keyed;
  a_flags.push_back("--net.listen=[::]:" + std::to_string(a.peer));
  auto pa = StartDaemon("A", a, {}, dir.path(), a_flags);
  auto pb = StartDaemon("B", b, {"127.0.0.1:" + std::to_string(a.peer)}, dir.path(), keyed);
  const Json s =
      WaitFor(a, dir.path(), milliseconds(3000), [](const Json& j) { return PeerAlive(j, "B"); });
  EXPECT_TRUE(PeerAlive(s, "B")) << pa->Log() << pb->Log();
  const Json t =
      WaitFor(b, dir.path(), milliseconds(3000), [](const Json& j) { return PeerAlive(j, "A"); });
  EXPECT_TRUE(PeerAlive(t, "A")) << pa->Log() << pb->Log();
  if (PeerIn(s, "B") != nullptr) {
    EXPECT_EQ(Str(*PeerIn(s, "B"), "address"), b.peer_address());
  }
  // A daemon on [::1] only, with an IPv6 peer.
  DaemonPorts c = FreePorts();
  DaemonPorts d = FreePorts();
  auto pc =
      StartDaemon("C", c, {}, dir.path(), Quick({"--net.listen=[::1]:" + std::to_string(c.peer)}));
  auto pd = StartDaemon("D", d, {"[::1]:" + std::to_string(c.peer)}, dir.path(),
                        Quick({"--net.listen=[::1]:" + std::to_string(d.peer)}));
  const Json u =
      WaitFor(c, dir.path(), milliseconds(3000), [](const Json& j) { return PeerAlive(j, "D"); });
  EXPECT_TRUE(PeerAlive(u, "D")) << pc->Log() << pd->Log();
  if (PeerIn(u, "D") != nullptr) {
    EXPECT_EQ(Str(*PeerIn(u, "D"), "address"), "[::1]:" + std::to_string(d.peer));
  }
  EXPECT_TRUE(pc->Running());
  EXPECT_TRUE(pd->Running());
}

TEST(SecurityTest, SighupKeepsTheDaemonAndLeftoverTemporariesAreRemoved) {
  TempDir dir;
  const DaemonPorts a = FreePorts();
  const fs::path snapshot = dir.path() / "A.snp";
  std::ofstream(dir.path() / "A.snp.tmp-4242") << std::string(1000, 'x');
  std::ofstream(dir.path() / "A.snp.tmp-notapid") << "kept";
  auto pa = StartDaemon("A", a, {}, dir.path(), Quick({"--snapshot.path=" + snapshot.string()}));
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  EXPECT_FALSE(fs::exists(dir.path() / "A.snp.tmp-4242"));
  EXPECT_TRUE(fs::exists(dir.path() / "A.snp.tmp-notapid"));
  pa->Signal(SIGHUP);
  std::this_thread::sleep_for(milliseconds(300));
  EXPECT_TRUE(pa->Running()) << pa->Log();
  EXPECT_FALSE(Status(a, dir.path()).is_null());
  pa->Signal(SIGTERM);
  EXPECT_EQ(pa->Wait(milliseconds(3000)), 0) << pa->Log();
  EXPECT_TRUE(fs::exists(snapshot));
  EXPECT_NE(pa->Log().find("SIGHUP: ignored"), std::string::npos) << pa->Log();
}

TEST(SecurityTest, TimesFarFromTheClockAreRefusedAndTheSnapshotStaysLoadable) {
  TempDir dir;
  const DaemonPorts a = FreePorts();
  const fs::path snapshot = dir.path() / "A.snp";
  const std::vector<std::string> flags =
      Quick({"--snapshot.path=" + snapshot.string(), "--input.use_sample_time=true",
             "--input.max_skew_s=100"});
  auto pa = StartDaemon("A", a, {}, dir.path(), flags);
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  RawPeer feed("feed", net::NewInstance());
  double t = 1000.0;
  const auto event = [&](std::int64_t ev, double at) {
    wire::Envelope e = feed.Envelope();
    e.mutable_event_sample()->set_event(ev);
    e.mutable_event_sample()->set_t_s(at);
    feed.Send(a.input, e);
  };
  for (int i = 0; i < 60; ++i) {
    event(i % 4, t);
    t += 1.0;
  }
  event(1, -1.7e308);
  event(2, 1.7e308);
  event(3, t + 5000.0);
  for (int i = 0; i < 20; ++i) {
    event(i % 4, t);
    t += 1.0;
  }
  std::this_thread::sleep_for(milliseconds(300));
  const Json s = Status(a, dir.path());
  std::printf(
      "times: 3 inputs at -1.7e308, +1.7e308 and 5000 s ahead (max_skew 100 s): %g "
      "refused; events %g\n",
      Num(s, "dropped_refused") + Num(s, "inputs_rejected"), Num(s, "events_in"));
  EXPECT_EQ(Num(s, "events_in"), 80);
  EXPECT_EQ(Num(s, "dropped_refused"), 3);
  pa->Signal(SIGTERM);
  ASSERT_EQ(pa->Wait(milliseconds(3000)), 0) << pa->Log();
  pa = StartDaemon("A", a, {}, dir.path(), flags);
  const Json r = Ready(a, dir.path());
  EXPECT_EQ(Num(r, "receptors"), Num(s, "receptors")) << pa->Log();
  EXPECT_EQ(pa->Log().find("snapshot unusable"), std::string::npos) << pa->Log();
}

// An attack on the time bound: one input dated 3 000 s ahead (and one 3 000 s
// behind) between the real sensor's, with the shipped input.max_skew_s, from
// a sender the sensor port authenticates (here: on loopback without a key;
// with a key, one that holds it). When the bound was centred on the last
// accepted input, the one ahead was accepted and held the map there: the
// real sensor's next 50 inputs were refused. Now both are refused, and every
// real one accepted.
TEST(SecurityTest, OneInputFarAheadDoesNotLockTheRealSensorOut) {
  TempDir dir;
  const DaemonPorts a = FreePorts();
  auto pa = StartDaemon("A", a, {}, dir.path(), Quick({"--input.use_sample_time=true"}));
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  RawPeer sensor("feed", net::NewInstance());
  const auto event = [&](std::int64_t ev, double t) {
    wire::Envelope e = sensor.Envelope();
    e.mutable_event_sample()->set_event(ev);
    e.mutable_event_sample()->set_t_s(t);
    sensor.Send(a.input, e);
  };
  // The sensor's clock 50 times faster than the daemon's: 1 s apart, sent
  // every 20 ms.
  const double t0 = 1000.0;
  for (int k = 0; k < 90; ++k) {
    event(k % 4, t0 + k);
    if (k == 39) {
      event(1, t0 + 39.5 + 3000.0);
      event(2, t0 + 39.5 - 3000.0);
    }
    std::this_thread::sleep_for(milliseconds(20));
  }
  std::this_thread::sleep_for(milliseconds(200));
  const Json s = Status(a, dir.path());
  std::printf(
      "times: 1 input 3000 s ahead and 1 3000 s behind between 90 real ones (input.max_skew_s "
      "60, sample time): %g refused; real accepted %g of 90, refused by the map %g\n",
      Num(s, "dropped_refused"), Num(s, "events_in"), Num(s, "inputs_rejected"));
  EXPECT_EQ(Num(s, "events_in"), 90);
  EXPECT_EQ(Num(s, "dropped_refused"), 2);
  EXPECT_EQ(Num(s, "inputs_rejected"), 0);
  EXPECT_NE(pa->Log().find("s ahead of where the last 32 inputs put the sample clock"),
            std::string::npos)
      << pa->Log();
}

// A UDP socket on a loopback address of its own (127.x.y.z).
class SourceSocket {
 public:
  explicit SourceSocket(std::uint32_t address) : fd_(::socket(AF_INET, SOCK_DGRAM, 0)) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(address);
    bound_ = ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~SourceSocket() { ::close(fd_); }
  SourceSocket(const SourceSocket&) = delete;
  SourceSocket& operator=(const SourceSocket&) = delete;
  bool bound() const { return bound_; }
  void SendTo(int port, const std::vector<std::uint8_t>& bytes) const {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    ::sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
  }
  // The sizes of the datagrams waiting, without blocking.
  std::vector<std::size_t> Received() const {
    std::vector<std::size_t> sizes;
    std::vector<std::uint8_t> buffer(65536);
    for (;;) {
      const ssize_t n = ::recv(fd_, buffer.data(), buffer.size(), MSG_DONTWAIT);
      if (n < 0)
        return sizes;
      sizes.push_back(static_cast<std::size_t>(n));
    }
  }

 private:
  int fd_;
  bool bound_ = false;
};

// The status port's total budget against requests spread over 800 source
// addresses, more than status.max_sources (256): a new address has a full
// bucket of its own, so without the total every one was answered (the
// audit: 800 of 800). 800 padded requests over about 1 s, one per address,
// with status.max_replies_hz 100: at most its burst and its rate over the
// time they took are answered, each no larger than its request. A status
// port off loopback is warned about at start.
TEST(SecurityTest, StatusRequestsFromManySourcesStayWithinTheTotalBudget) {
  TempDir dir;
  const DaemonPorts a = FreePorts();
  auto pa = StartDaemon("A", a, {}, dir.path(),
                        Quick({"--status.max_replies_hz=100",
                               "--status.listen=0.0.0.0:" + std::to_string(a.status)}));
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  EXPECT_NE(pa->Log().find("is not a loopback address: the status port carries no MAC"),
            std::string::npos)
      << pa->Log();
  std::this_thread::sleep_for(milliseconds(1100));  // the buckets refill
  std::vector<std::unique_ptr<SourceSocket>> sources;
  for (std::uint32_t i = 0; i < 800; ++i) {
    // 127.1.0.1 .. 127.1.3.200
    sources.push_back(std::make_unique<SourceSocket>((127u << 24) | (1u << 16) | ((i / 200) << 8) |
                                                     (i % 200 + 1)));
    ASSERT_TRUE(sources.back()->bound()) << i;
  }
  const std::vector<std::uint8_t> request = net::EncodeStatusRequest("probe", 1, 1);
  const auto begin = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < sources.size(); ++i) {
    std::this_thread::sleep_until(begin + std::chrono::microseconds(1250 * i));
    sources[i]->SendTo(a.status, request);
  }
  const double took =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  std::this_thread::sleep_for(milliseconds(300));
  std::size_t answered = 0;
  std::size_t larger = 0;
  for (const auto& s : sources) {
    for (const std::size_t n : s->Received()) {
      ++answered;
      larger += n > request.size();
    }
  }
  std::this_thread::sleep_for(milliseconds(1100));
  const Json st = Status(a, dir.path());
  const double budget = 100.0 + 100.0 * took;
  std::printf(
      "status: 800 padded requests from 800 addresses in %.2f s (status.max_sources 256, "
      "status.max_replies_hz 100): %zu answered (budget %.0f), %zu larger than the request; "
      "refused %g\n",
      took, answered, budget, larger, Num(st, "dropped_refused"));
  EXPECT_LE(static_cast<double>(answered), budget + 2.0);
  EXPECT_GE(answered, 100u);
  EXPECT_EQ(larger, 0u);
  EXPECT_GE(Num(st, "dropped_refused"), 800.0 - static_cast<double>(answered));
  EXPECT_TRUE(pa->Running());
}

}  // namespace
}  // namespace ratem::testing
