#pragma once

#include <array>
#include <boost/asio.hpp>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "daemon_options.h"
#include "net/codec.h"
#include "node/modality_node.h"
#include "peers.h"
#include "ratem.pb.h"

namespace ratem::daemon {

// Datagram counters of the daemon, over all its sockets. Each datagram
// dropped is counted once, under one reason.
struct Counters {
  std::uint64_t rx = 0;
  std::uint64_t tx = 0;
  std::uint64_t malformed = 0;  // not an Envelope, wrong magic or version, invalid content
  std::uint64_t rejected = 0;   // well-formed inputs the node refused
  std::uint64_t deadline_misses = 0;
  std::uint64_t bad_mac = 0;
  std::uint64_t replayed = 0;
  std::uint64_t oversized = 0;
  std::uint64_t wrong_port = 0;
  std::uint64_t refused = 0;  // identity, a cap, time skew, short status request, rate limit
  std::uint64_t handler_errors = 0;
  std::uint64_t cap_hits = 0;
  std::uint64_t peers_forgotten = 0;
};

// One ratemd: a single Boost.Asio loop drives the sensor port, the node of
// libratem, the peers, the timers and the status port. Signals only ask the
// loop to stop; the stop sends Bye, saves the snapshot and says STOPPING.
class Daemon {
 public:
  // Binds every socket and restores the snapshot; throws std::runtime_error
  // naming the address when a socket cannot be bound.
  Daemon(boost::asio::io_context& io, const DaemonOptions& options);

  // Greets the peers, starts the timers and notifies READY. Then the caller
  // runs the io_context until Stop() has finished.
  void Start();

  // Clean stop: Bye to every peer, snapshot, STOPPING; closes the sockets.
  void Stop();

  // True when the snapshot of the clean stop could not be written: the
  // daemon then exits non-zero, so that the loss of the map is not silent.
  bool final_save_failed() const { return final_save_failed_; }

 private:
  using udp = boost::asio::ip::udp;
  using Clock = std::chrono::steady_clock;

  struct Socket {
    udp::socket socket;
    udp::endpoint from;
    std::array<std::uint8_t, 65536> buffer{};
    bool v6 = false;  // an IPv6 (dual-stack) socket: IPv4 destinations are sent mapped
    explicit Socket(boost::asio::io_context& io) : socket(io) {}
  };
  enum class Port { kPeer, kMulticast, kInput, kStatus };

  Time Now() const;
  void OpenOutput();
  void Receive(Socket& s, Port port);
  void OnDatagram(Port port, std::size_t size, const udp::endpoint& from, Time arrival);
  void HandleDatagram(Port port, std::size_t size, const udp::endpoint& from, Time arrival);
  void OnPeerDatagram(const wire::Envelope& e, const udp::endpoint& from, bool multicast,
                      Time arrival);
  void OnInput(const wire::Envelope& e, Time arrival);
  void OnStatusRequest(const wire::Envelope& e, std::size_t size, const udp::endpoint& from);
  void Broadcast(const node::Activation& activation, Time now);
  // One Result datagram for a local event, to every output destination.
  void Publish(const node::StepOutput& step);
  void SendHello(const udp::endpoint& to, std::string_view receiver, bool reply);
  void GreetCandidates(Time now);
  void SendTo(Socket& s, const udp::endpoint& to, const std::vector<std::uint8_t>& bytes);
  // An envelope to `to`, with the next sequence for that address and the
  // receiver's name when known.
  wire::Envelope Envelope(const udp::endpoint& to, std::string_view receiver);
  // The log limit of one reason for refusing an input.
  LogLimit& RejectionLimit(const std::string& kind);
  // Counts a refusal and logs it, at most once a minute per kind.
  void Refuse(LogLimit& limit, const std::string& what);
  const net::Key* peer_key() const { return peer_key_ ? &*peer_key_ : nullptr; }
  void OnHeartbeatTimer();
  void OnSnapshotTimer();
  void OnWatchdogTimer();
  // False when the snapshot could not be written (logged).
  bool SaveSnapshot();
  void RestoreSnapshot();

  DaemonOptions options_;
  std::unique_ptr<node::ModalityNode> node_;
  std::uint64_t instance_ = 0;
  std::string listen_text_;  // where peers reach us, as sent in Hello
  Socket peer_;
  Socket multicast_;
  Socket input_;
  Socket status_;
  Socket output_;  // sends only: the results (output.to, output.multicast)
  std::optional<udp::endpoint> group_;
  boost::asio::steady_timer heartbeat_timer_;
  boost::asio::steady_timer snapshot_timer_;
  boost::asio::steady_timer watchdog_timer_;
  std::chrono::microseconds watchdog_interval_{0};
  std::optional<net::Key> peer_key_;
  std::optional<net::Key> input_key_;
  std::optional<net::Key> output_key_;
  std::vector<udp::endpoint> outputs_;
  std::uint64_t output_sequence_ = 0;
  PeerTable peers_;
  InputSenders inputs_;
  RateLimiter status_limit_;
  // The last sequence sent to each address: only peers, candidates and the
  // multicast group, pruned with them.
  std::map<udp::endpoint, std::uint64_t> sequences_;
  std::optional<Time> last_input_time_;  // with use_sample_time: of the last accepted input
  LogLimit log_drop_;
  LogLimit log_refused_;
  LogLimit log_cap_;
  LogLimit log_error_;
  std::map<std::string, LogLimit> log_rejected_;  // per reason an input was refused; at most 32
  LatencyStats latency_;
  Counters counters_;
  Clock::time_point started_;
  bool stopped_ = false;
  bool final_save_failed_ = false;
};

}  // namespace ratem::daemon
