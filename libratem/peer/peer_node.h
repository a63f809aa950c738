#pragma once

#include <google/protobuf/arena.h>

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "common/time.h"
#include "net/codec.h"
#include "net/fragments.h"
#include "net/membership.h"
#include "net/peers.h"
#include "net/transport.h"
#include "node/modality_node.h"
#include "ratem.pb.h"

namespace ratem::net {

// What a PeerNode is configured with (ratemd maps its DaemonOptions here).
struct PeerNodeOptions {
  std::string listen;  // where peers reach it, as sent in Hello and Heartbeat
  PeerLimits limits;
  std::vector<Endpoint> peers;    // net.peers: greeted until they answer
  std::optional<Endpoint> group;  // net.multicast
  std::optional<Key> peer_key;    // net.key_file
  std::optional<Key> input_key;   // input.key_file
  std::optional<Key> output_key;  // output.key_file
  std::vector<Endpoint> outputs;  // output.to and output.multicast
  bool use_sample_time = false;   // input.use_sample_time
  double max_skew_s = 60;         // input.max_skew_s
  double deadline_us = 5000;      // input.deadline_us
  std::size_t max_senders = 16;   // input.max_senders
  double status_rate_hz = 50;     // status.rate_hz
  std::size_t status_max_sources = 256;
  double status_max_replies_hz = 200;  // status.max_replies_hz: all sources together
};

// The transports of one node; multicast and output may be absent.
struct PeerNodeTransports {
  Transport* peer = nullptr;       // peer datagrams, both ways
  Transport* multicast = nullptr;  // the group's datagrams, received only
  Transport* input = nullptr;      // the sensor port, received only
  Transport* status = nullptr;     // status requests and their replies
  Transport* output = nullptr;     // results, sent only
};

// One modality node on the network: the ModalityNode of libratem, its
// membership (Membership), its sensor port (a replay window per sender), its
// status port (rate-limited, never a reply larger than the request) and its
// results. Everything ratemd does between its sockets and its timers, so that
// the same code runs over UDP in ratemd and over a MemoryNetwork in virtual
// time. Single-threaded; no sockets, timers or signals of its own: the
// adapter calls OnHeartbeat every heartbeat period and Stop at the end. The
// clock only dates what happens while a datagram is handled (the age of the
// activations it sends, its processing latency, the status reply).
class PeerNode {
 public:
  PeerNode(const PeerNodeOptions& options, std::unique_ptr<node::ModalityNode> node,
           std::uint64_t instance, const PeerNodeTransports& transports, const Clock& clock,
           LogSink log);

  // Starts receiving on every transport.
  void Start();
  // The heartbeat period: expiry, forgetting, heartbeats, greetings.
  void OnHeartbeat(Time now);
  // The clean stop: Bye to every alive peer and to the group.
  void Stop();

  enum class Port { kPeer, kMulticast, kInput, kStatus };
  // One datagram on `port`: what the transports' handlers call. Nothing
  // from the wire throws out of here: a handler's exception is counted and
  // logged.
  void OnDatagram(Port port, const Datagram& d);

  const node::ModalityNode& node() const { return *node_; }
  const Membership& membership() const { return membership_; }
  const Counters& counters() const { return reporter_.counters; }
  const LatencyStats& latency() const { return latency_; }
  std::uint64_t instance() const { return instance_; }
  // The status reply this node would send now (without the rate limit).
  wire::StatusReply Status(Time now) const;

 private:
  void HandleDatagram(Port port, const Datagram& d);
  void OnPeerDatagram(const wire::Envelope& e, const Endpoint& from, bool multicast, Time arrival);
  // One input, whole: a sensor sample (from one datagram or reassembled) or
  // an event.
  struct InputView {
    bool sensor = false;
    std::span<const float> values;
    std::optional<double> t_s;
    const wire::ScanGeometry* geometry = nullptr;
    std::int64_t event = 0;
    const std::string& sender;
  };
  // `from` only names the sender in a log line (no string per datagram).
  void OnInput(const InputView& in, const Endpoint& from, Time arrival);
  void OnStatusRequest(const wire::Envelope& e, std::size_t size, const Endpoint& from,
                       Time arrival);
  void Broadcast(const node::Activation& activation, Time activated);
  // One Result datagram for a local event, to every output destination.
  void Publish(const node::StepOutput& step);
  void SendTo(Transport& t, const Endpoint& to, std::span<const std::uint8_t> bytes);
  void Flush(Outbox& out);
  // The log limit of one reason for refusing an input.
  LogLimit& RejectionLimit(const std::string& kind);

  PeerNodeOptions options_;
  std::unique_ptr<node::ModalityNode> node_;
  std::uint64_t instance_ = 0;
  PeerNodeTransports transports_;
  const Clock& clock_;
  Reporter reporter_;
  Membership membership_;
  InputSenders inputs_;
  FragmentAssembler fragments_;
  WholeSample whole_;                    // the last reassembled sample; its buffer is reused
  std::uint64_t incomplete_logged_ = 0;  // samples_incomplete when last logged
  double wall_time_ = 0.0;               // the wall clock when the input being handled came
  RateLimiter status_limit_;
  std::uint64_t output_sequence_ = 0;
  SampleClock sample_clock_;  // with use_sample_time: where the inputs' clock stands
  std::map<std::string, LogLimit> log_rejected_;  // per reason an input was refused; at most 32
  LatencyStats latency_;
  // The hot path's own memory, reused from one datagram to the next: the
  // decoding arena (its first block), a sample, the results' envelope.
  std::unique_ptr<char[]> arena_block_;
  google::protobuf::Arena arena_;
  Eigen::VectorXd sample_;
  wire::Envelope result_envelope_;
  std::vector<std::uint8_t> result_bytes_;
  Time started_ = 0.0;
};

}  // namespace ratem::net
