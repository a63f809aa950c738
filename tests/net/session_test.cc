// Sessions (libratem/net/session.h) between parties on a wire of the test's
// own, in virtual time: every datagram emitted is kept, so that a test can
// drop, replay or alter it.

#include "net/session.h"

#include <gtest/gtest.h>
#include <sodium.h>

#include <cstdio>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "net/identity.h"

namespace ratem::net {
namespace {

Endpoint At(std::uint8_t host, std::uint16_t port = 7500) {
  return {Address::V4({127, 0, 0, host}), port};
}

std::vector<std::uint8_t> Bytes(const std::string& text) {
  return {text.begin(), text.end()};
}

Identity MakeIdentity(const std::string& name) {
  Identity id;
  id.name = name;
  crypto_sign_keypair(id.public_key.data(), id.secret.data());
  return id;
}

PublicIdentity Public(const Identity& id) {
  return {id.name, id.public_key};
}

struct Packet {
  Endpoint from, to;
  std::vector<std::uint8_t> bytes;
};

// Parties and the datagrams between them. Run() delivers until nothing is in
// flight; every datagram delivered is also kept in `seen`.
class Wire {
 public:
  struct Party {
    Endpoint at;
    std::unique_ptr<Sessions> sessions;
    std::vector<std::string> got;  // plaintexts delivered, as "name:text"
    std::vector<std::string> log;
  };

  Party& Add(const Endpoint& at, Identity self, std::vector<PublicIdentity> accepted,
             SessionOptions options = {}) {
    auto& p = parties_[at];
    p = std::make_unique<Party>();
    p->at = at;
    Party* party = p.get();
    p->sessions = std::make_unique<Sessions>(
        std::move(self), std::move(accepted), options,
        [this, at](const Endpoint& to, std::span<const std::uint8_t> b) {
          in_flight_.push_back({at, to, {b.begin(), b.end()}});
        },
        [party](const std::string& line) { party->log.push_back(line); });
    return *p;
  }

  // Delivers everything in flight (and what that makes), at `now`.
  void Run() {
    while (!in_flight_.empty()) {
      Packet p = std::move(in_flight_.front());
      in_flight_.pop_front();
      seen.push_back(p);
      Inject(p);
    }
  }
  // Hands one datagram to its destination, as if it came from p.from.
  void Inject(const Packet& p) {
    auto it = parties_.find(p.to);
    if (it == parties_.end() || blocked)
      return;
    Party& dest = *it->second;
    dest.sessions->Receive(p.from, p.bytes, now, now + wall_offset, [&](const Sessions::Opened& o) {
      dest.got.push_back(o.name + ":" + std::string(o.plaintext.begin(), o.plaintext.end()));
    });
  }
  void Send(Party& from, const Endpoint& to, const std::string& text) {
    from.sessions->Send(to, Bytes(text), now, now + wall_offset);
  }
  void Advance(Duration d) {
    now += d;
    for (auto& [at, p] : parties_)
      p->sessions->Tick(now, now + wall_offset);
  }
  Party& operator[](const Endpoint& at) { return *parties_.at(at); }
  std::vector<Packet> SeenOfType(std::uint8_t type) const {
    std::vector<Packet> out;
    for (const Packet& p : seen) {
      if (!p.bytes.empty() && p.bytes[0] == type)
        out.push_back(p);
    }
    return out;
  }

  Time now = 1.0;
  double wall_offset = 1.8e9;  // the wall clock: a date in 2027
  bool blocked = false;
  std::vector<Packet> seen;
  std::deque<Packet> in_flight_;

 private:
  std::map<Endpoint, std::unique_ptr<Party>> parties_;
};

constexpr std::uint8_t kInitType = 0xF1;
constexpr std::uint8_t kDataType = 0xF4;

class SessionTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_GE(sodium_init(), 0);
    laser_id = MakeIdentity("laser");
    sonar_id = MakeIdentity("sonar");
  }
  Identity laser_id, sonar_id;
  Wire wire;
};

TEST_F(SessionTest, AHandshakeThenDatagramsBothWaysUnderTheBoundNames) {
  auto& a = wire.Add(At(1), laser_id, {Public(sonar_id)});
  auto& b = wire.Add(At(2), sonar_id, {Public(laser_id)});
  wire.Send(a, b.at, "hello");
  wire.Run();
  ASSERT_EQ(b.got, std::vector<std::string>{"laser:hello"});
  wire.Send(b, a.at, "reply");
  wire.Run();
  EXPECT_EQ(a.got, std::vector<std::string>{"sonar:reply"});
  EXPECT_EQ(a.sessions->counters().handshakes_initiated, 1u);
  EXPECT_EQ(b.sessions->counters().handshakes_answered, 1u);
  EXPECT_EQ(a.sessions->counters().handshakes_completed, 1u);
  EXPECT_EQ(b.sessions->counters().handshakes_completed, 1u);
  EXPECT_TRUE(a.sessions->HasSession(b.at, wire.now));
  EXPECT_TRUE(b.sessions->HasSession(a.at, wire.now));
  // A sealed datagram is its plaintext and kSealOverhead bytes.
  const auto data = wire.SeenOfType(kDataType);
  ASSERT_FALSE(data.empty());
  EXPECT_EQ(data.back().bytes.size(), 5 + kSealOverhead);
}

// Hands every captured datagram addressed to `to` to it again.
void Replay(Wire& wire, const std::vector<Packet>& captured, const Endpoint& to) {
  for (const Packet& p : captured) {
    if (p.to == to)
      wire.Inject(p);
  }
  wire.Run();
}

TEST_F(SessionTest, ReplayedDatagramsAndHandshakesAreRefusedBeforeAndAfterEitherSideRestarts) {
  const SessionOptions options;
  wire.Add(At(1), laser_id, {Public(sonar_id)}, options);
  wire.Add(At(2), sonar_id, {Public(laser_id)}, options);
  for (int i = 0; i < 20; ++i)
    wire.Send(wire[At(1)], At(2), "d" + std::to_string(i));
  wire.Run();
  ASSERT_EQ(wire[At(2)].got.size(), 20u);
  ASSERT_EQ(wire.seen.size(), 1u + 1u + 20u);  // Init, Response, 20 sealed
  const std::vector<Packet> captured = wire.seen;

  // Replayed at once: the Init is refused (its time does not grow), the 20
  // sealed datagrams as replays.
  Replay(wire, captured, At(2));
  EXPECT_EQ(wire[At(2)].got.size(), 20u);
  EXPECT_EQ(wire[At(2)].sessions->counters().handshakes_refused, 1u);
  EXPECT_EQ(wire[At(2)].sessions->counters().sealed_replayed, 20u);
  EXPECT_EQ(wire[At(2)].sessions->counters().handshakes_answered, 1u);

  // The receiver restarts: the Init is answered (its Response useless to
  // whoever replayed it), no session is confirmed, the sealed datagrams
  // belong to no session of the new instance, and nothing is delivered.
  wire.Advance(5.0);
  wire.Add(At(2), sonar_id, {Public(laser_id)}, options);
  wire.seen.clear();
  Replay(wire, captured, At(2));
  const SessionCounters& after = wire[At(2)].sessions->counters();
  EXPECT_TRUE(wire[At(2)].got.empty());
  EXPECT_EQ(after.handshakes_answered, 1u);
  EXPECT_EQ(after.handshakes_completed, 0u);
  EXPECT_EQ(after.sealed_unknown, 20u);
  EXPECT_FALSE(wire[At(2)].sessions->HasSession(At(1), wire.now));
  // The sender's old session answers the new Response it never asked for:
  // refused as unknown. The Unknown notes make it start a new handshake.
  EXPECT_GE(wire[At(1)].sessions->counters().handshakes_initiated, 2u);

  // The sender restarts too, and speaks again: a new session, and the old
  // captures still open nothing.
  wire.Advance(5.0);
  wire.Add(At(1), laser_id, {Public(sonar_id)}, options);
  wire.Send(wire[At(1)], At(2), "new");
  wire.Run();
  EXPECT_EQ(wire[At(2)].got, std::vector<std::string>{"laser:new"});
  Replay(wire, captured, At(2));
  EXPECT_EQ(wire[At(2)].got, std::vector<std::string>{"laser:new"});
}

TEST_F(SessionTest, AKeyIsBoundToItsNameAndItsPort) {
  const Identity feeder = MakeIdentity("feeder");
  SessionOptions peer_port;
  peer_port.role = SessionRole::kPeer;
  SessionOptions sensor_port;
  sensor_port.role = SessionRole::kSensor;
  // The daemon's peer port takes sonar; its sensor port takes the feeder.
  wire.Add(At(1, 7500), laser_id, {Public(sonar_id)}, peer_port);
  wire.Add(At(1, 7502), laser_id, {Public(feeder)}, sensor_port);
  // The feeder, speaking the peer protocol to the peer port: refused.
  wire.Add(At(9, 7500), feeder, {Public(laser_id)}, peer_port);
  wire.Send(wire[At(9, 7500)], At(1, 7500), "hello");
  wire.Run();
  EXPECT_TRUE(wire[At(1, 7500)].got.empty());
  EXPECT_EQ(wire[At(1, 7500)].sessions->counters().handshakes_refused, 1u);
  // The feeder's key under another name ("sonar"): refused on both ports.
  Identity posing = feeder;
  posing.name = "sonar";
  wire.Add(At(9, 7600), posing, {Public(laser_id)}, peer_port);
  wire.Send(wire[At(9, 7600)], At(1, 7500), "hello");
  wire.Add(At(9, 7601), posing, {Public(laser_id)}, sensor_port);
  wire.Send(wire[At(9, 7601)], At(1, 7502), "sample");
  wire.Run();
  EXPECT_TRUE(wire[At(1, 7500)].got.empty());
  EXPECT_TRUE(wire[At(1, 7502)].got.empty());
  // A sensor-port Init sent to the peer port (a port that takes its key):
  wire.Add(At(8, 7500), sonar_id, {Public(laser_id)}, sensor_port);
  wire.Send(wire[At(8, 7500)], At(1, 7500), "x");
  wire.Run();
  EXPECT_TRUE(wire[At(1, 7500)].got.empty());
  EXPECT_EQ(wire[At(1, 7500)].sessions->counters().handshakes_refused, 3u);
  // The feeder on its own port, under its own name: taken.
  wire.Add(At(9, 7700), feeder, {Public(laser_id)}, sensor_port);
  wire.Send(wire[At(9, 7700)], At(1, 7502), "sample");
  wire.Run();
  EXPECT_EQ(wire[At(1, 7502)].got, std::vector<std::string>{"feeder:sample"});
  // An initiator refuses a responder whose key it does not list.
  const Identity stranger = MakeIdentity("laser");
  wire.Add(At(7, 7502), stranger, {Public(feeder)}, sensor_port);
  wire.Send(wire[At(9, 7700)], At(7, 7502), "sample");
  wire.Run();
  EXPECT_TRUE(wire[At(7, 7502)].got.empty());
  EXPECT_EQ(wire[At(9, 7700)].sessions->counters().handshakes_refused, 1u);
}

TEST_F(SessionTest, SessionsRotateByTimeAndByCountAndOldOnesStopWorking) {
  SessionOptions options;
  options.rekey_after_s = 10.0;
  options.reject_after_s = 15.0;
  options.rekey_after_messages = 50;
  wire.Add(At(1), laser_id, {Public(sonar_id)}, options);
  wire.Add(At(2), sonar_id, {Public(laser_id)}, options);
  // 200 datagrams at 10 Hz: 20 s, so both limits come into play.
  for (int i = 0; i < 200; ++i) {
    wire.Send(wire[At(1)], At(2), std::to_string(i));
    wire.Run();
    wire.Advance(0.1);
  }
  EXPECT_EQ(wire[At(2)].got.size(), 200u);
  EXPECT_GE(wire[At(1)].sessions->counters().handshakes_completed, 4u);  // by count: every 50
  // The datagrams of the first session, replayed once it is over.
  std::vector<Packet> first;
  std::uint32_t index = 0;
  for (const Packet& p : wire.seen) {
    if (p.to == At(2) && p.bytes[0] == kDataType) {
      const std::uint32_t i = p.bytes[4] | p.bytes[5] << 8 | p.bytes[6] << 16 |
                              static_cast<std::uint32_t>(p.bytes[7]) << 24;
      if (index == 0)
        index = i;
      if (i == index)
        first.push_back(p);
    }
  }
  ASSERT_FALSE(first.empty());
  const std::size_t got = wire[At(2)].got.size();
  Replay(wire, first, At(2));
  EXPECT_EQ(wire[At(2)].got.size(), got);
  const SessionCounters& c = wire[At(2)].sessions->counters();
  EXPECT_EQ(c.sealed_unknown + c.sealed_expired + c.sealed_replayed, first.size());
  // By time alone: a quiet minute, then the sender rekeys before it seals.
  wire.Advance(60.0);
  const std::uint64_t before = wire[At(1)].sessions->counters().handshakes_completed;
  wire.Send(wire[At(1)], At(2), "late");
  wire.Run();
  EXPECT_EQ(wire[At(2)].got.back(), "laser:late");
  EXPECT_EQ(wire[At(1)].sessions->counters().handshakes_completed, before + 1);
}

TEST_F(SessionTest, UnderLoadOnlyInitsWithTheSourcesCookieCostASignatureCheck) {
  SessionOptions options;
  options.handshake_rate_hz = 20.0;
  auto& b = wire.Add(At(2), sonar_id, {Public(laser_id)}, options);
  // 1000 Inits in one second from 1000 forged addresses, all with laser's
  // key (so that only their signature could refuse them): copies of one
  // real Init, each from another address.
  wire.Add(At(1), laser_id, {Public(sonar_id)}, options);
  wire.Send(wire[At(1)], At(2), "x");
  Packet init = wire.in_flight_.front();
  wire.in_flight_.clear();
  for (int i = 0; i < 1000; ++i) {
    Packet p = init;
    p.from = Endpoint(Address::V4({10, 0, static_cast<std::uint8_t>(i / 250),
                                   static_cast<std::uint8_t>(i % 250)}),
                      40000);
    p.bytes[72] ^= static_cast<std::uint8_t>(i);  // another time: its signature fails
    wire.Inject(p);
    wire.now += 0.001;
  }
  const SessionCounters& c = b.sessions->counters();
  // Signatures checked: at most half the budget before the cookie is asked
  // for, plus what the budget refills within the second.
  // (One of the copies is the real Init unchanged: it is answered; three
  // more have its time, and are refused before their signature.)
  const std::uint64_t checked = c.signatures_checked;
  EXPECT_LE(checked, 31u);
  EXPECT_GE(c.cookies_sent, 900u);
  EXPECT_EQ(c.handshakes_refused + c.handshakes_answered + c.handshakes_limited, 1000u);
  // Each cookie is 24 bytes for an Init of 194: no amplification.
  std::size_t out = 0;
  for (const Packet& p : wire.in_flight_)
    out += p.bytes.size();
  EXPECT_LE(out, 1000u * kCookieBytes);
  wire.in_flight_.clear();
  // The real initiator, still under load, gets a cookie and then its session.
  wire.Send(wire[At(1)], At(2), "real");
  wire.Run();
  wire.Advance(1.1);
  wire.Run();
  // (What it held since its first Init, "x", comes first when still young.)
  ASSERT_FALSE(b.got.empty());
  EXPECT_EQ(b.got.back(), "laser:real");
  EXPECT_LE(b.got.size(), 2u);
  std::printf(
      "handshake flood: 1000 forged Inits in 1 s: %llu signatures checked, %llu cookies "
      "sent (%zu B out for %zu B in); the real initiator got its session\n",
      static_cast<unsigned long long>(checked), static_cast<unsigned long long>(c.cookies_sent),
      out, 1000 * kInitBytes);
}

TEST_F(SessionTest, AResponderThatRestartedIsReachedAgainWithinARetry) {
  wire.Add(At(1), laser_id, {Public(sonar_id)});
  wire.Add(At(2), sonar_id, {Public(laser_id)});
  wire.Send(wire[At(1)], At(2), "a");
  wire.Run();
  wire.Add(At(2), sonar_id, {Public(laser_id)});  // restarted
  wire.Advance(0.2);
  wire.Send(wire[At(1)], At(2), "lost");  // sealed under the old session: unknown there
  wire.Run();
  EXPECT_TRUE(wire[At(2)].got.empty());
  wire.Advance(0.2);
  wire.Send(wire[At(1)], At(2), "b");
  wire.Run();
  EXPECT_EQ(wire[At(2)].got, std::vector<std::string>{"laser:b"});
}

TEST_F(SessionTest, HandshakesOfAWrongSizeAreCountedMalformedAndChangeNothing) {
  wire.Add(At(1), laser_id, {Public(sonar_id)});
  wire.Add(At(2), sonar_id, {Public(laser_id)});
  wire.Send(wire[At(1)], At(2), "payload");
  wire.Run();
  const Packet init = wire.SeenOfType(kInitType).back();
  const SessionCounters before = wire[At(2)].sessions->counters();
  // Each handshake type (Init, Response, Cookie, Unknown) one byte short and
  // one byte long of its size, with the bytes of a real Init behind it.
  const std::pair<std::uint8_t, std::size_t> sizes[] = {
      {0xF1, kInitBytes}, {0xF2, kResponseBytes}, {0xF3, kCookieBytes}, {0xF5, kUnknownBytes}};
  for (const auto& [type, size] : sizes) {
    for (const std::size_t wrong : {size - 1, size + 1}) {
      Packet p = init;
      p.bytes.resize(wrong, 0);
      p.bytes[0] = type;
      wire.Inject(p);
    }
  }
  wire.Run();
  const SessionCounters& c = wire[At(2)].sessions->counters();
  EXPECT_EQ(c.malformed, before.malformed + 8);
  EXPECT_EQ(c.handshakes_answered, before.handshakes_answered);
  EXPECT_EQ(c.handshakes_completed, before.handshakes_completed);
  EXPECT_EQ(c.handshakes_refused, before.handshakes_refused);
  EXPECT_EQ(c.signatures_checked, before.signatures_checked);
  EXPECT_EQ(c.cookies_sent, before.cookies_sent);
  EXPECT_EQ(wire[At(2)].got, std::vector<std::string>{"laser:payload"});
}

TEST_F(SessionTest, AlteredTruncatedOrForeignDatagramsAreCountedAndNeverDelivered) {
  wire.Add(At(1), laser_id, {Public(sonar_id)});
  wire.Add(At(2), sonar_id, {Public(laser_id)});
  wire.Send(wire[At(1)], At(2), "payload");
  wire.Run();
  Packet data = wire.SeenOfType(kDataType).back();
  Packet flipped = data;
  flipped.bytes[20] ^= 1;
  wire.Inject(flipped);
  Packet cut = data;
  cut.bytes.resize(20);
  wire.Inject(cut);
  Packet elsewhere = data;
  elsewhere.from = At(5);  // the right bytes from another address
  wire.Inject(elsewhere);
  const SessionCounters& c = wire[At(2)].sessions->counters();
  EXPECT_EQ(c.sealed_bad, 1u);
  EXPECT_EQ(c.malformed, 1u);
  EXPECT_EQ(c.sealed_unknown, 1u);
  EXPECT_EQ(wire[At(2)].got.size(), 1u);
  // Not a session datagram at all: Receive says so.
  const std::vector<std::uint8_t> plain = Bytes("plain bytes");
  EXPECT_FALSE(wire[At(2)].sessions->Receive(At(1), plain, wire.now, 0.0, {}));
}

TEST_F(SessionTest, AClockFarFromOursIsRefusedAndSaidSo) {
  wire.Add(At(2), sonar_id, {Public(laser_id)});
  wire.Add(At(1), laser_id, {Public(sonar_id)});
  wire.wall_offset += 0.0;
  wire.Send(wire[At(1)], At(2), "x");
  Packet init = wire.in_flight_.front();
  wire.in_flight_.clear();
  // Deliver it as if our wall clock were 1000 s later.
  wire.wall_offset += 1000.0;
  wire.Inject(init);
  EXPECT_EQ(wire[At(2)].sessions->counters().handshakes_refused, 1u);
  ASSERT_FALSE(wire[At(2)].log.empty());
  EXPECT_NE(wire[At(2)].log.back().find("its clock is -1000 s from ours"), std::string::npos)
      << wire[At(2)].log.back();
}

TEST_F(SessionTest, TheSharedKeyModeRunsTheSameSessionsAndRefusesOtherKeys) {
  Key key, other;
  randombytes_buf(key.bytes.data(), key.bytes.size());
  randombytes_buf(other.bytes.data(), other.bytes.size());
  wire.Add(At(1), SharedIdentity(key, "laser"), SharedAccepted(key));
  wire.Add(At(2), SharedIdentity(key, "sonar"), SharedAccepted(key));
  wire.Add(At(3), SharedIdentity(other, "intruder"), SharedAccepted(other));
  wire.Send(wire[At(1)], At(2), "psk");
  wire.Send(wire[At(3)], At(2), "forged");
  wire.Run();
  EXPECT_EQ(wire[At(2)].got, std::vector<std::string>{"laser:psk"});
  const std::vector<Packet> captured = wire.seen;
  wire.Add(At(2), SharedIdentity(key, "sonar"), SharedAccepted(key));  // restarted
  Replay(wire, captured, At(2));
  EXPECT_TRUE(wire[At(2)].got.empty());
}

TEST_F(SessionTest, TablesAreBounded) {
  SessionOptions options;
  options.max_remotes = 8;
  options.max_queued = 4;
  wire.Add(At(1), laser_id, {Public(sonar_id)}, options);
  // 20 destinations that never answer, 10 datagrams each.
  for (int i = 0; i < 20; ++i) {
    for (int k = 0; k < 10; ++k)
      wire.Send(wire[At(1)], At(static_cast<std::uint8_t>(100 + i)), "q");
  }
  wire.in_flight_.clear();
  const SessionCounters& c = wire[At(1)].sessions->counters();
  EXPECT_EQ(wire[At(1)].sessions->remotes(), 8u);
  EXPECT_EQ(c.remotes_evicted, 12u);
  EXPECT_EQ(c.queue_dropped, 20u * 6u + 12u * 4u);
  // What is held is dropped, not sent late, once the handshake fails.
  wire.Advance(3.0);
  wire.in_flight_.clear();
  EXPECT_EQ(c.queue_dropped, 20u * 10u);
}

TEST(IdentityFiles, KeygenWritesBothHalvesAndLoadingChecksThem) {
  const std::string dir = ::testing::TempDir() + "/identity_files";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/laser.id";
  WriteNewIdentity(path, "laser");
  EXPECT_THROW(WriteNewIdentity(path, "laser"), std::runtime_error);  // never overwrites
  const Identity id = LoadIdentityFile(path);
  const PublicIdentity pub = LoadPublicFile(path + ".pub");
  EXPECT_EQ(id.name, "laser");
  EXPECT_EQ(pub.name, "laser");
  EXPECT_EQ(id.public_key, pub.public_key);
  EXPECT_EQ(std::filesystem::status(path).permissions() & std::filesystem::perms::all,
            std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
  std::filesystem::permissions(path, std::filesystem::perms::group_read,
                               std::filesystem::perm_options::add);
  try {
    LoadIdentityFile(path);
    ADD_FAILURE() << "a group-readable identity was loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("chmod 600"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ParsePublic("ratem-public 1 laser AAAA\n"), std::invalid_argument);
  EXPECT_THROW(ParsePublic("ratem-public 2 laser " + FormatPublic(pub).substr(21)),
               std::invalid_argument);
  EXPECT_THROW(WriteNewIdentity(dir + "/bad.id", "no spaces"), std::runtime_error);
  EXPECT_EQ(ParsePublic(FormatPublic(pub)).public_key, pub.public_key);
}

}  // namespace
}  // namespace ratem::net
