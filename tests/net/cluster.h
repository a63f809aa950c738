#pragma once

// PeerNodes on a MemoryNetwork: what ratemd does, in virtual time. Each node
// has the three ports of a daemon on its own loopback address, a heartbeat
// timer on the network's clock, and its log kept for the test; a feeder
// sends sensor events as ratem-feed does, and a client asks for the status
// reply as ratemctl does, both through the codec.

#include <gtest/gtest.h>

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "net/codec.h"
#include "net/fragments.h"
#include "net/memory_transport.h"
#include "net/peer_node.h"
#include "node/modality_node.h"

namespace ratem::net::testing {

inline Endpoint At(std::uint8_t host, std::uint16_t port) {
  return {Address::V4({127, 0, 0, host}), port};
}

class Cluster {
 public:
  struct Member {
    std::string name;
    std::uint8_t host = 0;
    PeerNodeOptions options;
    node::NodeOptions node_options;
    std::unique_ptr<MemoryTransport> peer, input, status, multicast;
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
    m.peer = net_.Bind(m.peer_address());
    m.input = net_.Bind(m.input_address());
    m.status = net_.Bind(m.status_address());
    m.options.listen = Text(m.peer_address());
    PeerNodeTransports t;
    t.peer = m.peer.get();
    t.input = m.input.get();
    t.status = m.status.get();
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
      wire::Envelope e = MakeEnvelope("ratem-feed", 1, ++m.feed_sequence);
      fill(e);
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
    net_.At(net_.Now() + heartbeat_, [this, name, start] { Beat(name, start); });
  }

  MemoryNetwork net_;
  Duration heartbeat_;
  Duration timeout_;
  std::unique_ptr<MemoryTransport> feeder_;
  std::unique_ptr<MemoryTransport> client_;
  std::map<std::string, Member> members_;
  std::vector<wire::StatusReply> replies_;
  std::uint64_t status_nonce_ = 0;
  std::uint64_t samples_split_ = 0;
  std::map<std::string, std::uint8_t> hosts_;
};

}  // namespace ratem::net::testing
