#pragma once

// PeerNodes on a MemoryNetwork: what ratemd does, in virtual time. Each node
// has the three ports of a daemon on its own loopback address, a heartbeat
// timer on the network's clock, and its log kept for the test; a feeder
// sends sensor events as ratem-feed does, and a client asks for the status
// reply as ratemctl does, both through the codec.
//
// With UseSessions, every member's peer and input ports are SecureTransports
// over their MemoryTransports (as ratemd's with net.peer_keys and
// input.sensor_keys, or with net.key_file and input.key_file), and the feeder
// sends in sessions too (as ratem-feed with --identity or --key-file). The
// network's clock is every party's wall clock (virtual time), so the
// handshakes' clock check holds. Without it, nothing of this is there.

#include <gtest/gtest.h>
#include <sodium.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "net/codec.h"
#include "net/fragments.h"
#include "net/identity.h"
#include "net/memory_transport.h"
#include "net/secure_transport.h"
#include "net/session.h"
#include "node/modality_node.h"
#include "peer/peer_node.h"

namespace ratem::net::testing {

inline Endpoint At(std::uint8_t host, std::uint16_t port) {
  return {Address::V4({127, 0, 0, host}), port};
}

// How the members' peer and input ports carry their datagrams.
enum class ClusterSessions {
  kNone,        // plain datagrams (no net.peer_keys, no net.key_file)
  kIdentities,  // sessions, an identity per member (net.peer_keys, input.sensor_keys)
  kSharedKey,   // sessions in the shared-key mode (net.key_file, input.key_file)
};

// A Transport that shows every datagram it receives, as it came off the
// wire, to `observe` before its handler: what a test captures to replay.
class TapTransport final : public Transport {
 public:
  using Observer = std::function<void(const Datagram&)>;
  TapTransport(Transport& inner, Observer observe) : inner_(inner), observe_(std::move(observe)) {}

  Endpoint local() const override { return inner_.local(); }
  bool Send(const Endpoint& to, std::span<const std::uint8_t> bytes,
            std::string* error = nullptr) override {
    return inner_.Send(to, bytes, error);
  }
  void Receive(Handler handler) override {
    inner_.Receive([this, handler = std::move(handler)](const Datagram& d) {
      if (observe_)
        observe_(d);
      if (handler)
        handler(d);
    });
  }
  void Close() override { inner_.Close(); }
  void Tick(Time now) override { inner_.Tick(now); }
  std::uint64_t deferred_send_failures() const override { return inner_.deferred_send_failures(); }

 private:
  Transport& inner_;
  Observer observe_;
};

class Cluster {
 public:
  struct Member {
    std::string name;
    std::uint8_t host = 0;
    PeerNodeOptions options;
    node::NodeOptions node_options;
    std::unique_ptr<MemoryTransport> peer, input, status, multicast;
    // With sessions: its identity (kept across restarts, as its identity
    // file is), the tap on its peer port and the session layers of its peer
    // and input ports (new ones at every start: a restart starts new
    // sessions). Declared before `node`, which uses them, so destroyed after.
    Identity identity;
    std::unique_ptr<TapTransport> peer_tap;
    std::unique_ptr<SecureTransport> secure_peer, secure_input;
    // With sessions: told of every datagram that reaches the peer port, as
    // it was on the wire (sealed), before the session layer opens it.
    std::function<void(const Datagram&)> peer_wire;
    std::unique_ptr<PeerNode> node;
    std::vector<std::string> log;
    int starts = 0;
    bool running = false;
    std::uint64_t feed_sequence = 0;

    Endpoint peer_address() const { return At(host, 7500); }
    Endpoint input_address() const { return At(host, 7502); }
    Endpoint status_address() const { return At(host, 7501); }
    // True when a line of the log holds `text`.
    bool Logged(const std::string& text) const {
      for (const std::string& l : log) {
        if (l.find(text) != std::string::npos)
          return true;
      }
      return false;
    }
  };

  // Heartbeat and timeout as ratemd_test's (100 and 400 ms) unless given.
  explicit Cluster(std::uint64_t seed = 1, Duration heartbeat = 0.1, Duration timeout = 0.4)
      : net_(seed),
        heartbeat_(heartbeat),
        timeout_(timeout),
        feeder_(net_.Bind(feeder_address())),
        client_(net_.Bind(At(101, 9001))) {
    client_->Receive([this](const Datagram& d) {
      const Decoded r = Decode(d.bytes.data(), d.bytes.size());
      if (r.ok() && r.envelope.has_status_reply())
        replies_.push_back(r.envelope.status_reply());
    });
  }

  // Sessions on every member's peer and input port, and on the feeder, from
  // the next Start on; the SessionOptions as ratemd sets them (its
  // session.* defaults, handshake_retry_s from the heartbeat). Call before
  // the first Start.
  void UseSessions(ClusterSessions mode) {
    if (sodium_init() < 0)
      throw std::runtime_error("libsodium cannot be initialised");
    sessions_ = mode;
    if (mode == ClusterSessions::kNone) {
      feeder_secure_.reset();
      return;
    }
    Identity feeder;
    std::vector<PublicIdentity> feeder_accepts;
    if (mode == ClusterSessions::kSharedKey) {
      randombytes_buf(peer_key_.bytes.data(), peer_key_.bytes.size());
      randombytes_buf(input_key_.bytes.data(), input_key_.bytes.size());
      feeder = SharedIdentity(input_key_, kFeederName);
      feeder_accepts = SharedAccepted(input_key_);
    } else {
      feeder = NewIdentity(kFeederName);
      for (auto& [name, m] : members_) {
        m.identity = NewIdentity(name);
        feeder_accepts.push_back(Public(m.identity));
      }
    }
    feeder_identity_ = Public(feeder);
    // ratem-feed's sessions: the defaults, the sensor port's role.
    SessionOptions so;
    so.role = SessionRole::kSensor;
    feeder_secure_ = std::make_unique<SecureTransport>(*feeder_, net_, std::move(feeder),
                                                       std::move(feeder_accepts), so);
    TickFeeder(++feeder_ticks_);
  }
  ClusterSessions sessions() const { return sessions_; }
  // The feeder's session layer (with sessions), or null.
  SecureTransport* feeder_sessions() { return feeder_secure_.get(); }
  // The SessionOptions of `m`'s port of `role`, as ratemd sets them.
  SessionOptions SessionOptionsOf(const Member& m, SessionRole role) const {
    // ratemd's [session] defaults are SessionOptions'.
    return PortSessionOptions(
        SessionOptions{}, role, heartbeat_,
        role == SessionRole::kPeer
            ? m.options.limits.max_peers + m.options.limits.max_candidates + m.options.peers.size()
            : 2 * m.options.max_senders);
  }

  MemoryNetwork& net() { return net_; }
  Time now() const { return net_.Now(); }
  void RunFor(Duration d) { net_.RunFor(d); }
  void RunUntil(Time t) { net_.RunUntil(t); }

  // Adds a node `name` greeting the peer ports of `peers` (added before or
  // after); `tweak` may change its options. Not started.
  Member& Add(const std::string& name, const std::vector<std::string>& peers,
              const std::function<void(Member&)>& tweak = {}) {
    const std::uint8_t host = HostOf(name);
    Member& m = members_[name];
    m.name = name;
    m.host = host;
    m.node_options.name = name;
    m.options.limits.timeout = timeout_;
    m.options.limits.greet_interval = heartbeat_;
    for (const std::string& p : peers)
      m.options.peers.push_back(At(HostOf(p), 7500));
    if (sessions_ == ClusterSessions::kIdentities) {
      m.identity = NewIdentity(name);
      // Those that run already, and the feeder, take it from now on (as a
      // daemon takes a public file that appears).
      for (auto& [other, o] : members_) {
        if (other != name && o.secure_peer)
          o.secure_peer->Accept(Public(m.identity));
      }
      feeder_secure_->Accept(Public(m.identity));
    }
    if (tweak)
      tweak(m);
    return m;
  }

  // Starts (or restarts, with a newer instance) `name`: binds its ports,
  // greets its peers and runs its heartbeat from now on.
  void Start(const std::string& name) {
    Member& m = members_.at(name);
    ASSERT_FALSE(m.running) << name;
    ++m.starts;
    if (sessions_ != ClusterSessions::kNone) {
      // The earlier instance goes first: its node, then its session layers,
      // then the transports they wrap.
      m.node.reset();
      m.secure_peer.reset();
      m.secure_input.reset();
      m.peer_tap.reset();
    }
    m.peer = net_.Bind(m.peer_address());
    m.input = net_.Bind(m.input_address());
    m.status = net_.Bind(m.status_address());
    m.options.listen = Text(m.peer_address());
    PeerNodeTransports t;
    t.peer = m.peer.get();
    t.input = m.input.get();
    t.status = m.status.get();
    if (sessions_ != ClusterSessions::kNone) {
      m.peer_tap = std::make_unique<TapTransport>(*m.peer, [&m](const Datagram& d) {
        if (m.peer_wire)
          m.peer_wire(d);
      });
      m.secure_peer = NewSecure(m, *m.peer_tap, SessionRole::kPeer);
      m.secure_input = NewSecure(m, *m.input, SessionRole::kSensor);
      t.peer = m.secure_peer.get();
      t.input = m.secure_input.get();
    }
    if (m.options.group) {
      m.multicast = net_.Bind(*m.options.group);
      t.multicast = m.multicast.get();
    }
    // A later start has a larger id, as NewInstance gives.
    const std::uint64_t instance = (static_cast<std::uint64_t>(m.starts) << 32) | m.host;
    m.node = std::make_unique<PeerNode>(
        m.options, std::make_unique<node::ModalityNode>(m.node_options, instance), instance, t,
        net_, [&m](LogLevel, const std::string& line) { m.log.push_back(line); });
    m.node->Start();
    m.running = true;
    Beat(name, m.starts);
  }

  // kill -9: the ports close, nothing more is sent.
  void Kill(const std::string& name) {
    Member& m = members_.at(name);
    m.running = false;
    m.peer->Close();
    m.input->Close();
    m.status->Close();
    if (m.multicast)
      m.multicast->Close();
  }

  // The clean stop: Bye, then the ports close.
  void Stop(const std::string& name) {
    members_.at(name).node->Stop();
    Kill(name);
  }

  Member& operator[](const std::string& name) { return members_.at(name); }
  PeerNode& node(const std::string& name) { return *members_.at(name).node; }
  const Peer* PeerOf(const std::string& name, const std::string& other) {
    return node(name).membership().table().Find(other);
  }
  bool Alive(const std::string& name, const std::string& other) {
    const Peer* p = PeerOf(name, other);
    return p != nullptr && p->alive;
  }

  // Runs in steps of `step` until `done` or `timeout`; the time it took, or
  // nullopt.
  std::optional<Duration> RunUntilTrue(const std::function<bool()>& done, Duration timeout,
                                       Duration step = 0.001) {
    const Time begin = now();
    while (now() - begin <= timeout) {
      if (done())
        return now() - begin;
      RunFor(step);
    }
    return std::nullopt;
  }

  // A sensor event for `name` at virtual time `at`, as ratem-feed sends it
  // (with --with-time: the sample's own time `t_s`).
  void FeedAt(Time at, const std::string& name, std::int64_t event,
              std::optional<Time> t_s = std::nullopt) {
    FeedEnvelopeAt(at, name, [event, t_s](wire::Envelope& e) {
      wire::EventSample* s = e.mutable_event_sample();
      s->set_event(event);
      if (t_s)
        s->set_t_s(*t_s);
    });
  }

  // A raw sensor sample for `name` at virtual time `at`, as ratem-feed
  // sends a scan (with --with-time: its own time `t_s`).
  // A scan of more than kMaxSampleValues goes as fragments, one datagram
  // each, in order (net::SplitSample, as ratem-feed splits it).
  void FeedSampleAt(Time at, const std::string& name, const std::vector<float>& values,
                    std::optional<Time> t_s = std::nullopt) {
    const std::uint64_t sample = ++samples_split_;
    for (const wire::Envelope& part : SplitSample(values, t_s, nullptr, sample))
      FeedEnvelopeAt(at, name, [part](wire::Envelope& e) { e.MergeFrom(part); });
  }
  // Where the feeder sends from (for faults on its links).
  static Endpoint feeder_address() { return At(100, 9000); }

  // ratem-feed's next datagram to `name`'s input at virtual time `at`, its
  // payload filled in by `fill`.
  void FeedEnvelopeAt(Time at, const std::string& name, std::function<void(wire::Envelope&)> fill) {
    net_.At(at, [this, name, fill = std::move(fill)] {
      Member& m = members_.at(name);
      wire::Envelope e = MakeEnvelope(kFeederName, 1, ++m.feed_sequence);
      fill(e);
      if (feeder_secure_)
        feeder_secure_->Send(m.input_address(), Encode(e));
      else
        feeder_->Send(m.input_address(), Encode(e));
    });
  }

  // ratemctl status: a padded request from the client's address; the reply
  // as it came back, or nullopt.
  std::optional<wire::StatusReply> Status(const std::string& name) {
    replies_.clear();
    client_->Send(members_.at(name).status_address(),
                  EncodeStatusRequest("ratemctl", 1, ++status_nonce_));
    for (int i = 0; i < 100 && replies_.empty(); ++i)
      RunFor(0.001);
    if (replies_.empty())
      return std::nullopt;
    return replies_.back();
  }

 private:
  static constexpr const char* kFeederName = "ratem-feed";

  static Identity NewIdentity(const std::string& name) {
    Identity id;
    id.name = name;
    crypto_sign_keypair(id.public_key.data(), id.secret.data());
    return id;
  }
  static PublicIdentity Public(const Identity& id) { return {id.name, id.public_key}; }

  // `m`'s session layer of `role` over `inner`: as ratemd's `secure`.
  std::unique_ptr<SecureTransport> NewSecure(Member& m, Transport& inner, SessionRole role) {
    Identity self;
    std::vector<PublicIdentity> accepted;
    if (sessions_ == ClusterSessions::kSharedKey) {
      const Key& key = role == SessionRole::kPeer ? peer_key_ : input_key_;
      self = SharedIdentity(key, m.name);
      accepted = SharedAccepted(key);
    } else {
      self = m.identity;
      if (role == SessionRole::kPeer) {
        for (const auto& [name, o] : members_) {
          if (name != m.name)
            accepted.push_back(Public(o.identity));
        }
      } else {
        accepted.push_back(feeder_identity_);
      }
    }
    return std::make_unique<SecureTransport>(
        inner, net_, std::move(self), std::move(accepted), SessionOptionsOf(m, role),
        [&m](LogLevel, const std::string& line) { m.log.push_back("session: " + line); });
  }

  // The feeder's retries and expiry, every heartbeat (as ratem-feed's loop).
  void TickFeeder(int generation) {
    if (!feeder_secure_ || generation != feeder_ticks_)
      return;
    feeder_secure_->Tick(net_.Now());
    net_.At(NextBeat(), [this, generation] { TickFeeder(generation); });
  }

  // 127.0.0.N, N in the order names are first mentioned (as a node or a peer).
  std::uint8_t HostOf(const std::string& name) {
    const auto it = hosts_.find(name);
    if (it != hosts_.end())
      return it->second;
    const auto host = static_cast<std::uint8_t>(hosts_.size() + 1);
    hosts_[name] = host;
    return host;
  }

  void Beat(const std::string& name, int start) {
    Member& m = members_.at(name);
    if (!m.running || m.starts != start)
      return;
    m.node->OnHeartbeat(net_.Now());
    net_.At(NextBeat(), [this, name, start] { Beat(name, start); });
  }

  // A heartbeat period from now. With sessions, never less, as ratemd's
  // timer (expires_after the period, once the beat is done): Now() + 0.2
  // rounds to a step a hair shorter at some times (0.1999999999998 s at
  // 2 h), and a retry due handshake_retry_s (the heartbeat) after the last
  // would then wait for the next beat.
  Time NextBeat() const {
    const Time now = net_.Now();
    Time next = now + heartbeat_;
    if (sessions_ != ClusterSessions::kNone) {
      while (next - now < heartbeat_)
        next = std::nextafter(next, std::numeric_limits<Time>::infinity());
    }
    return next;
  }

  MemoryNetwork net_;
  Duration heartbeat_;
  Duration timeout_;
  std::unique_ptr<MemoryTransport> feeder_;
  std::unique_ptr<MemoryTransport> client_;
  ClusterSessions sessions_ = ClusterSessions::kNone;
  Key peer_key_, input_key_;  // kSharedKey: net.key_file's and input.key_file's
  PublicIdentity feeder_identity_;
  std::unique_ptr<SecureTransport> feeder_secure_;
  int feeder_ticks_ = 0;
  std::map<std::string, Member> members_;
  std::vector<wire::StatusReply> replies_;
  std::uint64_t status_nonce_ = 0;
  std::uint64_t samples_split_ = 0;
  std::map<std::string, std::uint8_t> hosts_;
};

}  // namespace ratem::net::testing
