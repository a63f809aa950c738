// ratem-attacks: the attacks of issue "Safe on a real network" (the table
// measured against main at 381332b), rerun against today's ratemd. Not a
// ctest test: ./scripts/attacks.sh runs it and writes docs/reliability.md
// from the lines it prints, "ROW|attack|before|now|verdict". Each attack
// also asserts its verdict, so a regression fails the run.
//
// The rows of that issue run the daemons in the shared-key mode (peers and
// sensor port under one key, in sessions) unless a row says otherwise; the
// rows of issue "Identities and sessions" (ROW28, at the end) with
// identities. The attacker has no key, unless a row says it is a peer or a
// sensor that has one (a buggy or compromised insider).

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdarg>
#include <cstdio>
#include <fstream>
#include <random>
#include <thread>

#include "harness.h"
#include "net/codec.h"
#include "net/identity.h"
#include "raw_peer.h"

namespace ratem::testing {
namespace {

using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;

void Row(const std::string& attack, const std::string& before, const std::string& now,
         bool harmless) {
  std::printf("ROW|%s|%s|%s|%s\n", attack.c_str(), before.c_str(), now.c_str(),
              harmless ? "refused, counted, harmless" : "**NOT harmless**");
  std::fflush(stdout);
  EXPECT_TRUE(harmless) << attack << ": " << now;
}

std::string Format(const char* format, ...) __attribute__((format(printf, 1, 2)));
std::string Format(const char* format, ...) {
  char buffer[512];
  va_list args;
  va_start(args, format);
  std::vsnprintf(buffer, sizeof buffer, format, args);
  va_end(args);
  return buffer;
}

std::vector<std::string> Quick(std::vector<std::string> extra = {}) {
  std::vector<std::string> flags = {"--net.heartbeat_ms=100", "--net.peer_timeout_ms=600"};
  flags.insert(flags.end(), extra.begin(), extra.end());
  return flags;
}

fs::path MakeKey(const fs::path& dir) {
  const fs::path key = dir / "ratem.key";
  if (!fs::exists(key))
    RunCommand({Binary("ratemctl").string(), "keygen", key.string()}, dir);
  return key;
}

std::vector<std::string> Keyed(const fs::path& key, std::vector<std::string> extra = {}) {
  extra.push_back("--net.key_file=" + key.string());
  extra.push_back("--input.key_file=" + key.string());
  return Quick(extra);
}

double RssKb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0)
      return std::stod(line.substr(6));
  }
  return 0.0;
}

Json Ready(const DaemonPorts& p, const fs::path& dir) {
  return WaitFor(p, dir, milliseconds(3000), [](const Json&) { return true; });
}

// Two keyed daemons A and B that see each other, and a keyed sensor for A.
struct Pair {
  TempDir dir;
  fs::path key = MakeKey(dir.path());
  DaemonPorts a = FreePorts();
  DaemonPorts b = FreePorts();
  std::unique_ptr<Process> pa;
  std::unique_ptr<Process> pb;
  RawPeer sensor{"feed", net::NewInstance()};

  explicit Pair(std::vector<std::string> extra = {}) {
    pa = StartDaemon("A", a, {b.peer_address()}, dir.path(), Keyed(key, extra));
    pb = StartDaemon("B", b, {}, dir.path(), Keyed(key, extra));
    sensor.set_key(net::LoadKeyFile(key.string()));
    WaitFor(a, dir.path(), milliseconds(3000), [](const Json& s) { return PeerAlive(s, "B"); });
    WaitFor(b, dir.path(), milliseconds(3000), [](const Json& s) { return PeerAlive(s, "A"); });
  }
  void Event(std::int64_t e) {
    wire::Envelope env = sensor.Envelope();
    env.mutable_event_sample()->set_event(e);
    sensor.Send(a.input, env);
  }
};

// Peers the daemon keeps: those listed and those left out of the reply to
// keep it within its request.
std::size_t PeersKept(const Json& s) {
  return s.at("peers").size() + static_cast<std::size_t>(Num(s, "peers_omitted"));
}

double Activations(const Json& status, const std::string& from) {
  const Json* p = PeerIn(status, from);
  return p == nullptr ? 0.0 : Num(*p, "activations_received");
}

TEST(Attack, ForgedByeForALivePeer) {
  Pair p;
  RawPeer attacker("A", 1);
  const Json b0 = Status(p.b, p.dir.path());
  const Json a0 = Status(p.a, p.dir.path());
  for (int i = 0; i < 200; ++i) {  // 4 s: an event every 20 ms, a Bye every 50 ms
    p.Event(i % 5);
    if (i % 5 < 2) {
      wire::Envelope bye = attacker.Envelope("B");
      bye.mutable_bye();
      attacker.Send(p.b.peer, bye);
    }
    std::this_thread::sleep_for(milliseconds(20));
  }
  std::this_thread::sleep_for(milliseconds(200));
  const Json b1 = Status(p.b, p.dir.path());
  const Json a1 = Status(p.a, p.dir.path());
  const double sent = Num(a1, "events_in") - Num(a0, "events_in");
  const double got = Activations(b1, "A") - Activations(b0, "A");
  Row("forged Bye for a live peer, every 50 ms", "that peer got 17 of 159 activations (11 %)",
      Format("B got %.0f of %.0f activations of A; %.0f Byes dropped without a session; A alive "
             "throughout",
             got, sent, Num(b1, "sealed_dropped") - Num(b0, "sealed_dropped")),
      got == sent && PeerAlive(b1, "A"));
}

TEST(Attack, ForgedHeartbeatUnderAPeersName) {
  Pair p;
  RawPeer attacker("A", 1);
  for (int i = 0; i < 100; ++i) {
    attacker.Heartbeat(p.b.peer, "B");
    p.Event(i % 5);
    std::this_thread::sleep_for(milliseconds(20));
  }
  const std::size_t stolen = attacker.Drain(milliseconds(300)).size();
  const Json b = Status(p.b, p.dir.path());
  const std::string address = PeerIn(b, "A") ? Str(*PeerIn(b, "A"), "address") : "";
  Row("forged Heartbeat under a peer's name",
      "its address is replaced by the attacker's; the attacker receives the activations",
      Format("A's address at B stays %s; the attacker received %zu datagrams", address.c_str(),
             stolen),
      address == p.a.peer_address() && stolen == 0);
}

TEST(Attack, ActivationsFromInventedModalities) {
  Pair p;
  for (int i = 0; i < 200; ++i) {
    p.Event(i % 5);
    std::this_thread::sleep_for(milliseconds(2));
  }
  const Json a0 = Status(p.a, p.dir.path());
  std::vector<std::unique_ptr<RawPeer>> fakes;
  for (int m = 0; m < 40; ++m)
    fakes.push_back(std::make_unique<RawPeer>("fake" + std::to_string(m), 1));
  const auto until = Clock::now() + std::chrono::seconds(5);
  std::uint64_t sent = 0;
  int event = 0;
  while (Clock::now() < until) {
    for (auto& f : fakes) {
      wire::Envelope e = f->Envelope("A");
      e.mutable_activation()->set_receptor(sent % 50);
      e.mutable_activation()->set_activity(0.95);
      f->Send(p.a.peer, e);
      ++sent;
    }
    p.Event(event++ % 5);
    std::this_thread::sleep_for(milliseconds(5));
  }
  std::this_thread::sleep_for(milliseconds(200));
  const Json a1 = Status(p.a, p.dir.path());
  Row("activations from 40 invented modality names",
      "cross edges 0 -> 15 560 in 20 s; they survive a restart; worst input latency 55 us -> 5.2 "
      "ms",
      Format("%llu activations in 5 s: cross edges %.0f -> %.0f, remote modalities %.0f, %.0f "
             "dropped without a session; input latency max %.0f us -> %.0f us",
             static_cast<unsigned long long>(sent), Num(a0, "cross_edges"), Num(a1, "cross_edges"),
             Num(a1, "remote_modalities"), Num(a1, "sealed_dropped") - Num(a0, "sealed_dropped"),
             Num(a0, "latency_max_us"), Num(a1, "latency_max_us")),
      Num(a1, "cross_edges") == Num(a0, "cross_edges") && Num(a1, "remote_modalities") <= 1 &&
          Num(a1, "sealed_dropped") - Num(a0, "sealed_dropped") == static_cast<double>(sent));
}

TEST(Attack, RandomReceptorIdsFromAPeerWithTheKey) {
  TempDir dir;
  const fs::path key = MakeKey(dir.path());
  const DaemonPorts a = FreePorts();
  auto pa = StartDaemon("A", a, {}, dir.path(),
                        Keyed(key, {"--snapshot.path=" + (dir.path() / "A.snp").string()}));
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  // An insider: a peer with the key, sending ids nobody else has.
  RawPeer insider("rogue", net::NewInstance());
  insider.set_key(net::LoadKeyFile(key.string()));
  insider.Hello(a.peer);
  RawPeer sensor("feed", net::NewInstance());
  sensor.set_key(net::LoadKeyFile(key.string()));
  std::mt19937_64 rng(7);
  const double rss0 = RssKb(pa->pid());
  for (int i = 0; i < 300000; ++i) {
    wire::Envelope e = insider.Envelope("A");
    e.mutable_activation()->set_receptor(rng());
    e.mutable_activation()->set_activity(0.95);
    insider.Send(a.peer, e);
    if (i % 1000 == 0) {
      wire::Envelope s = sensor.Envelope();
      s.mutable_event_sample()->set_event((i / 1000) % 7);
      sensor.Send(a.input, s);
      insider.Heartbeat(a.peer, "A");
      std::this_thread::sleep_for(milliseconds(1));
    }
  }
  std::this_thread::sleep_for(milliseconds(300));
  const double rss1 = RssKb(pa->pid());
  const Json s = Status(a, dir.path());
  pa->Signal(SIGTERM);
  pa->Wait(milliseconds(3000));
  const double snapshot_kb =
      fs::exists(dir.path() / "A.snp") ? fs::file_size(dir.path() / "A.snp") / 1024.0 : 0.0;
  Row("300 000 activations with random receptor ids (from a peer that has the key)",
      "RSS 10.4 -> 19.8 MB, snapshot 2.5 MB",
      Format("RSS %.1f -> %.1f MB; cross edges %.0f, remote modalities %.0f; snapshot %.0f kB",
             rss0 / 1024, rss1 / 1024, Num(s, "cross_edges"), Num(s, "remote_modalities"),
             snapshot_kb),
      rss1 - rss0 < 4096 && snapshot_kb < 512);
}

TEST(Attack, TenThousandHellosWithNewNames) {
  // Without a key (loopback): the caps are what holds.
  TempDir dir;
  const DaemonPorts a = FreePorts();
  auto pa = StartDaemon("A", a, {}, dir.path(), Quick({"--net.forget_after_s=2"}));
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  RawPeer attacker("x", 1);
  for (int i = 0; i < 10000; ++i) {
    wire::Envelope e = net::MakeEnvelope("n" + std::to_string(i), 1, 1);
    e.mutable_hello()->set_listen(attacker.listen());
    attacker.Send(a.peer, e);
    if (i % 50 == 0)
      std::this_thread::sleep_for(milliseconds(1));  // within the socket's buffer
  }
  std::this_thread::sleep_for(milliseconds(200));
  const Json s0 = Status(a, dir.path());
  std::this_thread::sleep_for(milliseconds(4000));
  const Json s1 = Status(a, dir.path());
  std::this_thread::sleep_for(milliseconds(2000));
  const Json s2 = Status(a, dir.path());
  const double rate = (Num(s2, "datagrams_tx") - Num(s1, "datagrams_tx")) / 2.0;
  // The keyed daemon drops them all unanswered.
  Pair p;
  RawPeer outsider("x", 1);
  const Json k0 = Status(p.a, p.dir.path());
  for (int i = 0; i < 10000; ++i) {
    wire::Envelope e = net::MakeEnvelope("n" + std::to_string(i), 1, 1);
    e.mutable_hello()->set_listen(outsider.listen());
    outsider.Send(p.a.peer, e);
  }
  const std::size_t answered = outsider.Drain(milliseconds(500)).size();
  const Json k1 = Status(p.a, p.dir.path());
  Row("10 000 Hellos with new names",
      "all stored for good; the daemon then sends 14 415 datagrams/s to the dead names (18 % CPU)",
      Format("no key (loopback): %zu peers kept (net.max_peers 64), %.0f caps hit, all forgotten "
             "after net.forget_after_s (%zu left, %.0f forgotten), then %.0f datagrams/s; with a "
             "key: %.0f of the 10 000 reached the daemon (the rest overflowed its socket buffer) "
             "and were dropped without a session, %zu answered",
             PeersKept(s0), Num(s0, "cap_hits"), PeersKept(s2), Num(s2, "peers_forgotten"), rate,
             Num(k1, "sealed_dropped") - Num(k0, "sealed_dropped"), answered),
      PeersKept(s0) <= 64 && PeersKept(s2) == 0 && rate < 20 && answered == 0);
}

TEST(Attack, HellosWhoseKnownListNamesThirdParties) {
  TempDir dir;
  const DaemonPorts a = FreePorts();
  auto pa = StartDaemon("A", a, {}, dir.path(), Quick());
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  RawPeer attacker("x", 1);
  const Json s0 = Status(a, dir.path());
  for (int h = 0; h < 100; ++h) {
    wire::Envelope e = net::MakeEnvelope("liar" + std::to_string(h % 10), 1, 1 + h / 10);
    e.mutable_hello()->set_listen(attacker.listen());
    for (int k = 0; k < 32; ++k) {
      wire::PeerAddress* p = e.mutable_hello()->add_known();
      p->set_name("v" + std::to_string(h * 32 + k));
      p->set_address("192.0.2." + std::to_string(1 + (h * 32 + k) % 250) + ":" +
                     std::to_string(7000 + h));
    }
    attacker.Send(a.peer, e);
  }
  std::this_thread::sleep_for(milliseconds(2000));
  const Json s1 = Status(a, dir.path());
  const double rate = (Num(s1, "datagrams_tx") - Num(s0, "datagrams_tx")) / 2.0;
  // Loopback addresses in the list: greeted a few times, then given up.
  std::vector<std::unique_ptr<RawPeer>> victims;
  wire::Envelope e = net::MakeEnvelope("liar", 2, 1);
  e.mutable_hello()->set_listen(attacker.listen());
  for (int k = 0; k < 32; ++k) {
    victims.push_back(std::make_unique<RawPeer>("v", 1));
    wire::PeerAddress* p = e.mutable_hello()->add_known();
    p->set_name("w" + std::to_string(k));
    p->set_address(victims.back()->listen());
  }
  attacker.Send(a.peer, e);
  std::this_thread::sleep_for(milliseconds(2000));
  std::size_t greetings = 0;
  for (const auto& v : victims)
    greetings += v->Drain(milliseconds(5)).size();
  Row("100 Hellos whose `known` list names 3 200 third-party addresses",
      "each address is greeted every heartbeat, for ever: about 7 MB/s of reflected traffic",
      Format("no key: addresses off loopback never greeted (%.0f datagrams/s out in all, to the "
             "10 senders); 32 loopback addresses greeted %zu times in all (net.candidate_tries "
             "5 each); with a key the Hellos have no session",
             rate, greetings),
      rate < 200 && greetings <= 32 * 5);
}

TEST(Attack, StatusAndHelloAmplification) {
  Pair p;
  RawPeer probe("probe", 1);
  wire::Envelope small = probe.Envelope();
  small.mutable_status_request()->set_nonce(1);
  const std::vector<std::uint8_t> request = probe.Send(p.a.status, small);
  std::size_t back = 0;
  probe.Drain(milliseconds(300), &back);
  const std::vector<std::uint8_t> padded = net::EncodeStatusRequest("probe", 1, 2);
  probe.SendBytes(p.a.status, padded);
  std::size_t padded_back = 0;
  probe.Drain(milliseconds(300), &padded_back);
  // A Hello without the key to the peer port.
  RawPeer hello("newcomer", 1);
  hello.Hello(p.a.peer);
  std::size_t hello_back = 0;
  hello.Drain(milliseconds(300), &hello_back);
  Row("status request, 12 B; a Hello",
      "reply 1 370 B (114x); a Hello is reflected at the same ratio",
      Format("a %zu-byte request: %zu B back; a padded %zu-byte one: %zu B back (%.2fx); a Hello "
             "without the key: %zu B back",
             request.size(), back, padded.size(), padded_back,
             static_cast<double>(padded_back) / static_cast<double>(padded.size()), hello_back),
      back == 0 && padded_back <= padded.size() && padded_back > 0 && hello_back == 0);
}

TEST(Attack, StatusRequestWithManyPeersKnown) {
  TempDir dir;
  const DaemonPorts a = FreePorts();
  auto pa = StartDaemon("A", a, {}, dir.path(), Quick({"--status.rate_hz=1000"}));
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  RawPeer attacker("x", 1);
  for (int i = 0; i < 10000; ++i) {
    wire::Envelope e = net::MakeEnvelope(std::string(24, 'p') + std::to_string(i), 1, 1);
    e.mutable_hello()->set_listen(attacker.listen());
    attacker.Send(a.peer, e);
    if (i % 50 == 0)
      std::this_thread::sleep_for(milliseconds(1));  // within the socket's buffer
  }
  std::this_thread::sleep_for(milliseconds(300));
  RawPeer probe("probe", 1);
  const std::vector<std::uint8_t> padded = net::EncodeStatusRequest("probe", 1, 2);
  std::vector<double> us;
  for (int i = 0; i < 200; ++i) {
    const auto t0 = Clock::now();
    probe.SendBytes(a.status, padded);
    if (probe.ReceiveOne(milliseconds(200)))
      us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
  }
  std::sort(us.begin(), us.end());
  const double p50 = us.empty() ? 0 : us[us.size() / 2];
  const double worst = us.empty() ? 0 : us.back();
  const Json s = Status(a, dir.path());
  Row("status request with 10 000 peers known",
      "the loop stalls 0.27-0.53 s per request (codec.cc:232 re-measures the whole message)",
      Format("10 000 Hellos leave %zu peers (net.max_peers); 200 status requests answered %zu, "
             "round trip p50 %.0f us, max %.0f us",
             PeersKept(s), us.size(), p50, worst),
      PeersKept(s) <= 64 && us.size() >= 190 && p50 < 20000);
}

TEST(Attack, Ipv6ListenAndOneHeartbeat) {
  TempDir dir;
  DaemonPorts a = FreePorts();
  auto pa =
      StartDaemon("A", a, {}, dir.path(), Quick({"--net.listen=[::1]:" + std::to_string(a.peer)}));
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  RawPeer p("P", net::NewInstance(), true);
  p.Hello(a.peer);
  p.Heartbeat(a.peer, "A");
  std::this_thread::sleep_for(milliseconds(300));
  const Json s = Status(a, dir.path());
  Row("`net.listen = [::1]:...`, one heartbeat",
      "the daemon exits at once, without saving (`::1:7500` without brackets)",
      Format("running %s; peer P alive at %s", pa->Running() ? "yes" : "no",
             PeerIn(s, "P") ? Str(*PeerIn(s, "P"), "address").c_str() : "(none)"),
      pa->Running() && PeerAlive(s, "P"));
}

TEST(Attack, EventsAtMinusAndPlusTheLargestDouble) {
  TempDir dir;
  const fs::path key = MakeKey(dir.path());
  const DaemonPorts a = FreePorts();
  const std::vector<std::string> flags = Keyed(
      key, {"--snapshot.path=" + (dir.path() / "A.snp").string(), "--input.use_sample_time=true"});
  auto pa = StartDaemon("A", a, {}, dir.path(), flags);
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  RawPeer sensor("feed", net::NewInstance());  // a sensor with the key and a broken clock
  sensor.set_key(net::LoadKeyFile(key.string()));
  const auto event = [&](std::int64_t e, double t) {
    wire::Envelope env = sensor.Envelope();
    env.mutable_event_sample()->set_event(e);
    env.mutable_event_sample()->set_t_s(t);
    sensor.Send(a.input, env);
  };
  event(1, -1.7e308);
  event(2, 1.7e308);
  for (int i = 0; i < 50; ++i)
    event(i % 3, 100.0 + i);
  event(1, -1.7e308);
  event(2, 1.7e308);
  std::this_thread::sleep_for(milliseconds(300));
  const Json s = Status(a, dir.path());
  pa->Signal(SIGTERM);
  pa->Wait(milliseconds(3000));
  pa = StartDaemon("A", a, {}, dir.path(), flags);
  const Json r = Ready(a, dir.path());
  const bool set_aside = pa->Log().find("snapshot unusable") != std::string::npos;
  Row("events at t = -1.7e308 then +1.7e308 (sample time; a sensor with the key)",
      "an edge with infinite delay is saved, rejected at load, and the whole map is set aside",
      Format("%.0f of 4 refused (%.0f by the map's time bound, %.0f by input.max_skew_s); "
             "restart: %.0f of %.0f receptors back, set aside: %s",
             Num(s, "inputs_rejected") + Num(s, "dropped_refused"), Num(s, "inputs_rejected"),
             Num(s, "dropped_refused"), Num(r, "receptors"), Num(s, "receptors"),
             set_aside ? "yes" : "no"),
      Num(s, "events_in") == 50 && !set_aside && Num(r, "receptors") == Num(s, "receptors"));
}

TEST(Attack, HeartbeatWithTheLargestSequence) {
  Pair p;
  RawPeer peer("P", net::NewInstance());
  peer.set_key(net::LoadKeyFile(p.key.string()));
  peer.Hello(p.a.peer);
  wire::Envelope far = peer.Envelope("A");
  far.set_sequence(~std::uint64_t{0});
  far.mutable_heartbeat()->set_listen(peer.listen());
  peer.Send(p.a.peer, far);
  wire::Envelope next = peer.Envelope("A");  // the count goes on from 2: far behind
  next.mutable_heartbeat()->set_listen(peer.listen());
  peer.Send(p.a.peer, next);
  std::this_thread::sleep_for(milliseconds(300));
  const Json s = Status(p.a, p.dir.path());
  const double lost = PeerIn(s, "P") ? Num(*PeerIn(s, "P"), "datagrams_lost") : -1;
  Row("heartbeat with sequence 2^64-1 (a peer with the key)",
      "\"datagrams lost\" 1.8e19, then wraps",
      Format("datagrams lost %.0f (a jump beyond 65 536 is a restart of the count); the next, "
             "far behind it, dropped as too old (%.0f replayed)",
             lost, Num(s, "dropped_replayed")),
      lost == 0);
}

TEST(Attack, Sighup) {
  TempDir dir;
  const DaemonPorts a = FreePorts();
  auto pa = StartDaemon("A", a, {}, dir.path(),
                        Quick({"--snapshot.path=" + (dir.path() / "A.snp").string()}));
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  pa->Signal(SIGHUP);
  std::this_thread::sleep_for(milliseconds(300));
  const bool running = pa->Running() && !Status(a, dir.path()).is_null();
  pa->Signal(SIGTERM);
  const int code = pa->Wait(milliseconds(3000));
  Row("SIGHUP", "the daemon dies without a snapshot",
      Format("still running and answering: %s; SIGTERM then exits %d with its snapshot: %s",
             running ? "yes" : "no", code, fs::exists(dir.path() / "A.snp") ? "yes" : "no"),
      running && code == 0 && fs::exists(dir.path() / "A.snp"));
}

TEST(Attack, KillDuringSnapshots) {
  TempDir dir;
  const DaemonPorts a = FreePorts();
  const std::vector<std::string> flags =
      Quick({"--snapshot.path=" + (dir.path() / "A.snp").string(), "--snapshot.interval_s=0.001"});
  RawPeer sensor("feed", net::NewInstance());
  std::mt19937 rng(11);
  int loaded = 0;
  int leftovers_after_start = 0;
  int leftovers_seen = 0;
  const int kills = 10;
  for (int k = 0; k < kills; ++k) {
    auto pa = StartDaemon("A", a, {}, dir.path(), flags);
    const Json s = Ready(a, dir.path());
    // Its own temporaries (it writes one every millisecond) are not leftovers.
    const std::string own = ".tmp-" + std::to_string(pa->pid());
    for (const auto& e : fs::directory_iterator(dir.path())) {
      const std::string name = e.path().filename().string();
      leftovers_after_start +=
          name.find(".tmp-") != std::string::npos && name.find(own) == std::string::npos;
    }
    if (k > 0 && Num(s, "receptors") > 0)
      ++loaded;
    for (int i = 0; i < 300; ++i) {
      wire::Envelope env = sensor.Envelope();
      env.mutable_event_sample()->set_event(i % 6);
      sensor.Send(a.input, env);
      std::this_thread::sleep_for(std::chrono::microseconds(300));
    }
    std::this_thread::sleep_for(milliseconds(rng() % 20));
    pa->Signal(SIGKILL);
    pa->Wait(milliseconds(2000));
    for (const auto& e : fs::directory_iterator(dir.path()))
      leftovers_seen += e.path().filename().string().find(".tmp-") != std::string::npos;
  }
  Row("kill -9 during snapshots (every 1 ms)",
      "`.tmp-PID` files of about 1 MB each are left behind",
      Format("%d kills: %d temporaries left by a kill, %d still there after the next start; the "
             "map loaded %d of %d times",
             kills, leftovers_seen, leftovers_after_start, loaded, kills - 1),
      leftovers_after_start == 0 && loaded == kills - 1);
}

// The attacks of issue "Identities and sessions" (the audit of main at
// 22baccb), printed as "ROW28|...": daemons with identities, peers and
// feeders played by RawPeers holding theirs, an attacker replaying what they
// put on the wire.

void Row28(const std::string& attack, const std::string& before, const std::string& now,
           bool harmless) {
  std::printf("ROW28|%s|%s|%s|%s\n", attack.c_str(), before.c_str(), now.c_str(),
              harmless ? "refused, counted, harmless" : "**NOT harmless**");
  std::fflush(stdout);
  EXPECT_TRUE(harmless) << attack << ": " << now;
}

// Identities in `dir`: NAME.id and NAME.id.pub for each name.
void MakeIdentities(const fs::path& dir, const std::vector<std::string>& names) {
  for (const std::string& n : names) {
    if (!fs::exists(dir / (n + ".id")))
      net::WriteNewIdentity((dir / (n + ".id")).string(), n);
  }
}
net::Identity IdentityOf(const fs::path& dir, const std::string& name) {
  return net::LoadIdentityFile((dir / (name + ".id")).string());
}
net::PublicIdentity PublicOf(const fs::path& dir, const std::string& name) {
  return net::LoadPublicFile((dir / (name + ".id.pub")).string());
}

// Daemon A with an identity, taking peer P and feeder F.
std::unique_ptr<Process> StartIdentified(const DaemonPorts& a, const fs::path& dir,
                                         std::vector<std::string> extra = {}) {
  extra.push_back("--identity.key_file=" + (dir / "A.id").string());
  extra.push_back("--net.peer_keys=" + (dir / "P.id.pub").string());
  extra.push_back("--input.sensor_keys=" + (dir / "F.id.pub").string());
  return StartDaemon("A", a, {}, dir, Quick(extra));
}

// What arrives at `who` within `wait`: bytes on the wire.
std::size_t BytesIn(RawPeer& who, milliseconds wait) {
  std::size_t bytes = 0;
  who.Drain(wait, &bytes);
  return bytes;
}

TEST(Attack28, AReplayedHelloOfAnEarlierInstanceAfterThePeersSilence) {
  TempDir dir;
  MakeIdentities(dir.path(), {"A", "P", "F"});
  const DaemonPorts a = FreePorts();
  auto pa = StartIdentified(a, dir.path());
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  const auto accepted = std::vector<net::PublicIdentity>{PublicOf(dir.path(), "A")};
  // P's earlier instance: its Hello and heartbeats, all captured.
  std::vector<RawPeer::Captured> old;
  {
    RawPeer p1("P", net::NewInstance());
    p1.set_identity(IdentityOf(dir.path(), "P"), accepted);
    p1.Hello(a.peer, "A");
    for (int i = 0; i < 5; ++i) {
      p1.Heartbeat(a.peer, "A");
      p1.Pump(milliseconds(100));
    }
    old = p1.captured();
  }
  // P runs again, then falls silent for longer than the timeout (600 ms).
  RawPeer p2("P", net::NewInstance());
  p2.set_identity(IdentityOf(dir.path(), "P"), accepted);
  p2.Hello(a.peer, "A");
  for (int i = 0; i < 5; ++i) {
    p2.Heartbeat(a.peer, "A");
    p2.Pump(milliseconds(100));
  }
  const Json live = Status(a, dir.path());
  ASSERT_TRUE(PeerAlive(live, "P")) << pa->Log();
  const std::string p2_address = Str(*PeerIn(live, "P"), "address");
  p2.Pump(milliseconds(900));
  // The attacker replays the earlier instance's datagrams, once.
  RawPeer attacker("x", 1);
  for (const auto& c : old)
    attacker.SendBytes(c.port, c.bytes);
  const std::size_t to_attacker = BytesIn(attacker, milliseconds(1000));
  const Json during = Status(a, dir.path());
  // P comes back: alive again at its own address, nothing of it refused.
  for (int i = 0; i < 5; ++i) {
    p2.Heartbeat(a.peer, "A");
    p2.Pump(milliseconds(100));
  }
  const Json after = Status(a, dir.path());
  const bool back = PeerAlive(after, "P") && Str(*PeerIn(after, "P"), "address") == p2_address;
  // The daemon restarts; the replay again.
  pa->Signal(SIGTERM);
  pa->Wait(milliseconds(3000));
  pa = StartIdentified(a, dir.path());
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  for (const auto& c : old)
    attacker.SendBytes(c.port, c.bytes);
  const std::size_t to_attacker_after_restart = BytesIn(attacker, milliseconds(1000));
  const Json restarted = Status(a, dir.path());
  const bool none_after_restart =
      PeerIn(restarted, "P") == nullptr && Num(restarted, "sessions_active") == 0;
  Row28(
      "a replayed Hello (and heartbeats) of a peer's earlier instance, sent after 0.9 s of the "
      "peer's silence, then again after the daemon restarted",
      "accepted: the running peer is refused for net.forget_after_s (600 s; 230 refused in "
      "35 s) and the victim sends heartbeats to the attacker's address (4 784 B in 2 s, then 5 "
      "a second)",
      Format("%zu datagrams replayed: handshake refused (%.0f), %.0f sealed dropped; the "
             "attacker got %zu B back (Unknown notes of 8 B); P alive again at its own address: "
             "%s. After a restart of the daemon: %zu B back (a Response nobody can use), P not "
             "known, %.0f sessions",
             old.size(), Num(during, "handshakes_refused"), Num(during, "sealed_dropped"),
             to_attacker, back ? "yes" : "no", to_attacker_after_restart,
             Num(restarted, "sessions_active")),
      back && none_after_restart && to_attacker <= 8 * old.size() &&
          to_attacker_after_restart <= 200 + 8 * old.size() &&
          Num(during, "handshakes_refused") >= 1);
}

// With identities, or (`shared`) with the shared key of one trusted network.
void CapturedInputsAndActivations(bool shared) {
  TempDir dir;
  MakeIdentities(dir.path(), {"A", "P", "F"});
  const fs::path key = MakeKey(dir.path());
  const DaemonPorts a = FreePorts();
  const auto start = [&] {
    return shared ? StartDaemon("A", a, {}, dir.path(), Keyed(key))
                  : StartIdentified(a, dir.path());
  };
  auto pa = start();
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  const auto accepted = std::vector<net::PublicIdentity>{PublicOf(dir.path(), "A")};
  const auto give = [&](RawPeer& r, const std::string& name) {
    if (shared)
      r.set_key(net::LoadKeyFile(key.string()));
    else
      r.set_identity(IdentityOf(dir.path(), name), accepted);
  };
  // An earlier feeder instance: 600 events, captured.
  std::vector<RawPeer::Captured> inputs;
  {
    RawPeer f1("F", net::NewInstance());
    give(f1, "F");
    for (int i = 0; i < 600; ++i) {
      wire::Envelope e = f1.Envelope();
      e.mutable_event_sample()->set_event(i % 6);
      f1.Send(a.input, e);
      if (i % 50 == 0)
        f1.Pump(milliseconds(2));
    }
    f1.Pump(milliseconds(200));
    inputs = f1.captured();
  }
  const Json s0 = Status(a, dir.path());
  std::this_thread::sleep_for(milliseconds(3000));
  RawPeer attacker("x", 1);
  for (const auto& c : inputs) {
    attacker.SendBytes(c.port, c.bytes);
    std::this_thread::sleep_for(std::chrono::microseconds(50));
  }
  std::this_thread::sleep_for(milliseconds(300));
  const Json s1 = Status(a, dir.path());
  const double inputs_taken = Num(s1, "events_in") - Num(s0, "events_in");
  // Activations of peer P, captured; then the daemon restarts and they are replayed.
  std::vector<RawPeer::Captured> activations;
  {
    RawPeer p("P", net::NewInstance());
    give(p, "P");
    p.Hello(a.peer, "A");
    for (int i = 0; i < 60; ++i) {
      wire::Envelope e = p.Envelope("A");
      e.mutable_activation()->set_receptor(static_cast<std::uint64_t>(i % 3 + 1));
      e.mutable_activation()->set_activity(0.9);
      e.mutable_activation()->set_map_id(77);
      p.Send(a.peer, e);
      p.Pump(milliseconds(2));
    }
    activations = p.captured();
  }
  pa->Signal(SIGTERM);
  pa->Wait(milliseconds(3000));
  pa = start();
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  for (const auto& c : activations)
    attacker.SendBytes(c.port, c.bytes);
  std::this_thread::sleep_for(milliseconds(300));
  const Json s2 = Status(a, dir.path());
  const Json* p_after = PeerIn(s2, "P");
  const double activations_taken = p_after == nullptr ? 0.0 : Num(*p_after, "activations_received");
  Row28(shared ? "the same, in the shared-key mode (net.key_file, input.key_file)"
               : "captured sensor datagrams of an earlier feeder instance replayed after 3 s of "
                 "quiet; captured activations replayed after a restart of the receiver",
        "600 of 600 inputs accepted again; 60 of 60 activations accepted",
        Format("%zu datagrams of the feeder replayed: %.0f inputs taken, %.0f sealed dropped; "
               "%zu of the peer replayed after the restart: %.0f activations taken, %.0f sealed "
               "dropped, %.0f handshakes completed",
               inputs.size(), inputs_taken, Num(s1, "sealed_dropped") - Num(s0, "sealed_dropped"),
               activations.size(), activations_taken, Num(s2, "sealed_dropped"),
               Num(s2, "handshakes_completed")),
        inputs_taken == 0 && activations_taken == 0 && Num(s2, "handshakes_completed") == 0);
}

TEST(Attack28, CapturedInputsAndActivationsAfterQuietOrARestart) {
  CapturedInputsAndActivations(false);
}

TEST(Attack28, CapturedInputsAndActivationsInTheSharedKeyMode) {
  CapturedInputsAndActivations(true);
}

TEST(Attack28, AFeedersKeySpeaksNoPeerProtocolAndNoOtherName) {
  TempDir dir;
  MakeIdentities(dir.path(), {"A", "P", "F"});
  const DaemonPorts a = FreePorts();
  auto pa = StartIdentified(a, dir.path(), {"--input.use_sample_time=true"});
  ASSERT_FALSE(Ready(a, dir.path()).is_null()) << pa->Log();
  const auto accepted = std::vector<net::PublicIdentity>{PublicOf(dir.path(), "A")};
  RawPeer p("P", net::NewInstance());
  p.set_identity(IdentityOf(dir.path(), "P"), accepted);
  p.Hello(a.peer, "A");
  p.Pump(milliseconds(200));
  const Json s0 = Status(a, dir.path());
  ASSERT_TRUE(PeerAlive(s0, "P")) << pa->Log();
  const std::string p_address = Str(*PeerIn(s0, "P"), "address");
  // The feeder's key: a Hello as "P" with the largest instance, on the peer
  // port; and the feeder's key under the name "P" on both ports.
  RawPeer insider("P", ~0ULL);
  insider.set_identity(IdentityOf(dir.path(), "F"), accepted);
  insider.Hello(a.peer, "A");
  net::Identity posing = IdentityOf(dir.path(), "F");
  posing.name = "P";
  RawPeer poser("P", ~0ULL);
  poser.set_identity(posing, accepted);
  poser.Hello(a.peer, "A");
  wire::Envelope e = poser.Envelope();
  e.mutable_event_sample()->set_event(1);
  e.mutable_event_sample()->set_t_s(1000.0);
  poser.Send(a.input, e);
  // The feeder itself: one sample far ahead, then 50 real ones.
  RawPeer f("F", net::NewInstance());
  f.set_identity(IdentityOf(dir.path(), "F"), accepted);
  const double t0 = 100.0;
  for (int i = 0; i < 60; ++i) {
    wire::Envelope in = f.Envelope();
    in.mutable_event_sample()->set_event(i % 6);
    in.mutable_event_sample()->set_t_s(i == 10 ? t0 + 3000.0 : t0 + 0.05 * i);
    f.Send(a.input, in);
    f.Pump(milliseconds(5));
  }
  for (int i = 0; i < 5; ++i) {
    p.Heartbeat(a.peer, "A");
    p.Pump(milliseconds(100));
  }
  const Json s1 = Status(a, dir.path());
  const bool p_kept = PeerAlive(s1, "P") && Str(*PeerIn(s1, "P"), "address") == p_address;
  const double events = Num(s1, "events_in");
  Row28(
      "a feeder's key on the peer port (a Hello as a live peer, instance 2^64-1), and under "
      "another name on both ports; then one of its samples dated +3 000 s",
      "the live peer's name is taken; the real sensor is locked out (50 of 50 refused) until "
      "a restart",
      Format("%.0f handshakes refused (its key is not in net.peer_keys; its name is bound to "
             "it); peer P kept at its address: %s; of the feeder's 60 samples %.0f taken, the "
             "one at +3 000 s refused (%.0f refused in all)",
             Num(s1, "handshakes_refused"), p_kept ? "yes" : "no", events,
             Num(s1, "dropped_refused")),
      p_kept && Num(s1, "handshakes_refused") >= 3 && events == 59);
}

// ratemctl listen as the issue ran it: forged results (no key), and
// captured sealed results replayed at once and after a restart of listen.
TEST(Attack28, ForgedAndReplayedResultsAtAListener) {
  TempDir dir;
  MakeIdentities(dir.path(), {"A", "L"});
  const int port = FreeUdpPort();
  const auto listen = [&] {
    return std::make_unique<Process>(
        std::vector<std::string>{Binary("ratemctl").string(), "listen",
                                 "127.0.0.1:" + std::to_string(port), "--identity",
                                 (dir.path() / "L.id").string(), "--accept",
                                 (dir.path() / "A.id.pub").string()},
        dir.path() / "listen.out");
  };
  auto pl = listen();
  std::this_thread::sleep_for(milliseconds(300));
  const auto result = [](RawPeer& from, int i) {
    wire::Envelope e = from.Envelope();
    wire::Result& r = *e.mutable_result();
    r.set_event(i);
    r.set_receptor(static_cast<std::uint64_t>(i + 1));
    r.set_activity(0.9);
    r.set_t_s(10.0 + i);
    r.set_map_id(7);
    return e;
  };
  // 20 forged results, no session.
  RawPeer forger("A", net::NewInstance());
  for (int i = 0; i < 20; ++i)
    forger.Send(port, result(forger, i));
  // The daemon A (played by the test with A's identity): 20 real results,
  // each replayed at once by an attacker who captured them.
  RawPeer daemon("A", net::NewInstance());
  daemon.set_identity(IdentityOf(dir.path(), "A"), {PublicOf(dir.path(), "L")});
  for (int i = 100; i < 120; ++i)
    daemon.Send(port, result(daemon, i));
  daemon.Pump(milliseconds(200));
  RawPeer attacker("x", 1);
  const std::vector<RawPeer::Captured> captured = daemon.captured();
  for (const auto& c : captured)
    attacker.SendBytes(c.port, c.bytes);
  std::this_thread::sleep_for(milliseconds(300));
  pl->Signal(SIGTERM);
  pl->Wait(milliseconds(3000));
  const std::string first = pl->Log();
  // listen restarts; the captures again.
  fs::remove(dir.path() / "listen.out");
  pl = listen();
  std::this_thread::sleep_for(milliseconds(300));
  for (const auto& c : captured)
    attacker.SendBytes(c.port, c.bytes);
  std::this_thread::sleep_for(milliseconds(500));
  pl->Signal(SIGTERM);
  pl->Wait(milliseconds(3000));
  const std::string second = pl->Log();
  const auto lines = [](const std::string& out, const std::string& what) {
    std::size_t n = 0;
    for (std::size_t at = out.find(what); at != std::string::npos; at = out.find(what, at + 1))
      ++n;
    return n;
  };
  const std::size_t forged = lines(first, "event 1 ") + lines(first, "event 19 ");
  const std::size_t real = lines(first, "A  #");
  const std::size_t after = lines(second, "A  #");
  Row28(
      "results: forged ones to ratemctl listen; captured ones replayed at once and after listen "
      "restarted",
      "forged results printed (20 of 20, output.key_file = \"\" shipped); with a key, replayed "
      "results printed (100 of 100)",
      Format("20 forged: %zu printed; 20 real in a session, %zu captured datagrams replayed at "
             "once: %zu lines printed (each result once); after listen restarted, the captures "
             "again: %zu printed",
             forged, captured.size(), real, after),
      forged == 0 && real == 20 && after == 0);
}

}  // namespace
}  // namespace ratem::testing
