// ratem-ros's ResultLink over real UDP on loopback: results are decoded and
// counted, garbage is refused, and the table of senders it keeps for the
// loss count stays bounded however many instances send.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "harness.h"
#include "link.h"
#include "net/codec.h"
#include "raw_peer.h"
#include "session_peers.h"

namespace ratem::testing {
namespace {

TEST(ResultLinkTest, ResultsAreCountedGarbageRefusedAndSendersBounded) {
  const int port = FreeUdpPort();
  rosbridge::ResultLink link("127.0.0.1:" + std::to_string(port), {});
  const std::size_t senders = rosbridge::ResultLink::kMaxSenders + 6;
  for (std::size_t i = 0; i < senders; ++i) {
    RawPeer daemon("laser", 1000 + i);  // another instance each time
    wire::Envelope e = daemon.Envelope();
    e.mutable_result()->set_event(static_cast<std::int64_t>(i));
    daemon.Send(port, e);
    const auto r = link.Receive(std::chrono::milliseconds(1000));
    ASSERT_TRUE(r) << i;
    EXPECT_EQ(r->event, static_cast<std::int64_t>(i));
  }
  RawPeer garbage("x", 1);
  garbage.SendBytes(port, {0x01, 0x02, 0x03});
  EXPECT_FALSE(link.Receive(std::chrono::milliseconds(1000)));
  const rosbridge::ResultLink::Counters c = link.counters();
  EXPECT_EQ(c.results, senders);
  EXPECT_EQ(c.refused, 1u);
  EXPECT_EQ(c.lost, 0u);
  EXPECT_EQ(c.senders_forgotten, senders - rosbridge::ResultLink::kMaxSenders);
}

// Identities written as `ratemctl keygen --identity` writes them.
struct Identities {
  TempDir dir;
  std::string Make(const std::string& name) {
    const std::string path = (dir.path() / (name + ".key")).string();
    net::WriteNewIdentity(path, name);
    return path;
  }
};

// With --identity the link is the responder of the daemon's results
// sessions: sealed results once each, plain ones and one under another
// name refused.
TEST(ResultLinkTest, InSessionsOnlySealedResultsUnderTheSessionsNameAreTaken) {
  Identities ids;
  const std::string daemon = ids.Make("laser"), bridge = ids.Make("bridge");
  const int port = FreeUdpPort();
  rosbridge::LinkKeys keys;
  keys.identity_file = bridge;
  keys.accept_files = {daemon + ".pub"};
  rosbridge::ResultLink link("127.0.0.1:" + std::to_string(port), keys);
  SessionPort out(net::LoadIdentityFile(daemon), {net::LoadPublicFile(bridge + ".pub")},
                  net::SessionRole::kResults);
  out.set_copies(2);  // every datagram twice
  const auto result = [](const std::string& sender, std::uint64_t sequence) {
    wire::Envelope e;
    e.set_sender(sender);
    e.set_instance(9);
    e.set_sequence(sequence);
    e.mutable_result()->set_event(static_cast<std::int64_t>(sequence));
    return e;
  };
  out.SendPlain(port, net::Encode(result("laser", 100), nullptr));
  out.Send(port, result("sonar", 101));
  for (std::uint64_t s = 1; s <= 10; ++s)
    out.Send(port, result("laser", s));
  std::vector<std::int64_t> events;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  while (events.size() < 10 && std::chrono::steady_clock::now() < until) {
    if (const auto r = link.Receive(std::chrono::milliseconds(50)))
      events.push_back(r->event);
  }
  // What is still on its way: nothing more is taken.
  for (int i = 0; i < 10; ++i) {
    if (const auto r = link.Receive(std::chrono::milliseconds(20)))
      events.push_back(r->event);
  }
  const rosbridge::ResultLink::Counters c = link.counters();
  std::printf("ResultLink in sessions: %zu results, %llu refused (%llu unsealed), %llu sessions\n",
              events.size(), static_cast<unsigned long long>(c.refused),
              static_cast<unsigned long long>(c.unsealed),
              static_cast<unsigned long long>(c.handshakes_completed));
  ASSERT_EQ(events.size(), 10u);
  for (std::size_t i = 0; i < events.size(); ++i)
    EXPECT_EQ(events[i], static_cast<std::int64_t>(i + 1));
  EXPECT_TRUE(c.sessions);
  EXPECT_EQ(c.results, 10u);
  EXPECT_EQ(c.unsealed, 1u);
  EXPECT_EQ(c.refused, 2u);  // the plain one, and "sonar" in a session of "laser"
  EXPECT_EQ(c.lost, 0u);
  EXPECT_EQ(link.SessionProblem(), "");
  EXPECT_NE(link.first_refusal().find("not sealed in a session"), std::string::npos);

  // A link without keys says that the results come in sessions.
  const int plain_port = FreeUdpPort();
  rosbridge::ResultLink plain("127.0.0.1:" + std::to_string(plain_port), {});
  out.Send(plain_port, result("laser", 1));
  EXPECT_FALSE(plain.Receive(std::chrono::milliseconds(1000)));
  EXPECT_NE(plain.first_refusal().find("the daemon's results come in sessions"), std::string::npos)
      << plain.first_refusal();
}

TEST(ResultLinkTest, SessionKeysThatCannotBeMeantAreRefused) {
  Identities ids;
  const std::string bridge = ids.Make("bridge");
  rosbridge::LinkKeys keys;
  keys.identity_file = bridge;
  const std::string at = "127.0.0.1:" + std::to_string(FreeUdpPort());
  EXPECT_THROW(rosbridge::ResultLink(at, keys), std::invalid_argument);  // no --accept
  keys.accept_files = {bridge + ".pub"};
  keys.key_file = bridge;
  keys.key_flag = "--output-key-file";
  try {
    rosbridge::ResultLink link(at, keys);
    ADD_FAILURE() << "--identity with --output-key-file taken";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--identity and --output-key-file"), std::string::npos)
        << e.what();
  }
  keys.key_file.clear();
  keys.identity_file = bridge + ".none";
  EXPECT_THROW(rosbridge::SensorLink(at, keys), std::runtime_error);
}

io::ros1::LaserScanFields Scan(double stamp, std::size_t beams) {
  io::ros1::LaserScanFields f;
  f.stamp_s = stamp;
  f.angle_min = -1.5F;
  f.angle_increment = 3.0F / static_cast<float>(beams);
  f.angle_max = f.angle_min + f.angle_increment * static_cast<float>(beams - 1);
  f.range_min = 0.1F;
  f.range_max = 10.0F;
  f.ranges.assign(beams, 2.5F);
  return f;
}

// With --identity the scans go sealed in a session with the daemon's sensor
// port, the large ones as fragments; with a key it does not take, none is
// opened and NoSession says what to check.
TEST(SensorLinkTest, InSessionsEveryScanGoesSealed) {
  Identities ids;
  const std::string daemon = ids.Make("laser"), bridge = ids.Make("bridge"),
                    other = ids.Make("other");
  SessionPort port(net::LoadIdentityFile(daemon), {net::LoadPublicFile(bridge + ".pub")},
                   net::SessionRole::kSensor);
  rosbridge::LinkKeys keys;
  keys.identity_file = bridge;
  keys.accept_files = {daemon + ".pub"};
  rosbridge::SensorLink link(port.address(), keys);
  for (int i = 0; i < 20; ++i) {
    EXPECT_EQ(link.Send(Scan(100.0 + i, i % 2 == 0 ? 360 : 1000)), std::nullopt);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  for (int i = 0; i < 20 && !port.WaitOpened(50, std::chrono::milliseconds(50)); ++i)
    link.PollRefused();
  const rosbridge::SensorLink::Counters c = link.counters();
  const std::vector<SessionPort::Opened> got = port.opened();
  std::printf("SensorLink in sessions: %llu scans, %llu datagrams, %llu sealed, %zu opened\n",
              static_cast<unsigned long long>(c.scans_sent),
              static_cast<unsigned long long>(c.datagrams),
              static_cast<unsigned long long>(c.sealed), got.size());
  // 360 beams: 2 fragments; 1000: 4.
  EXPECT_EQ(c.datagrams, 60u);
  EXPECT_EQ(c.sealed, 60u);
  ASSERT_EQ(got.size(), 60u);
  for (const SessionPort::Opened& o : got) {
    EXPECT_EQ(o.name, "bridge");
    EXPECT_EQ(o.envelope.sender(), "bridge");
    EXPECT_TRUE(o.envelope.has_sample_fragment());
  }
  EXPECT_EQ(link.NoSession(), std::nullopt);

  SessionPort refusing(net::LoadIdentityFile(daemon), {net::LoadPublicFile(other + ".pub")},
                       net::SessionRole::kSensor);
  rosbridge::SensorLink unknown(refusing.address(), keys);
  for (int i = 0; i < 5; ++i) {
    unknown.Send(Scan(200.0 + i, 100));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(refusing.opened().empty());
  const std::optional<std::string> why = unknown.NoSession();
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("no handshake answer from " + refusing.address() +
                      ": is this tool's key (the .pub of --identity, or --key-file) accepted "
                      "there (input.sensor_keys / input.key_file)?"),
            std::string::npos)
      << *why;
}

}  // namespace
}  // namespace ratem::testing
