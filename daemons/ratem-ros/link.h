#pragma once

// ratem-ros's side of the ratem wire: scans to a daemon's sensor port and
// results from its output. C++20 code (the codec, the fragments) behind plain
// types, because the ROS side of ratem-ros is C++17 (ROS 1's message headers
// do not compile as C++20; libratem/io/rosbag_reader.h).

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "io/rosbag_reader.h"
#include "session_flags.h"

namespace ratem::rosbridge {

// How a link's datagrams are keyed. With `identity_file` (and the daemons'
// public identity files, `accept_files`), or with the shared `key_file`
// (--key-file, --output-key-file, named by `key_flag`), they travel sealed in
// sessions (libratem/net/session.h). All empty: plain.
using LinkKeys = tools::SessionFlags;

// Sends LaserScans to a daemon's sensor port as ratem-feed sends samples: one
// SensorSample per scan, or SampleFragments above 315 ranges (at most 4096),
// from one sender instance (a new one per start) with a sequence number +1
// per datagram and a fragmented-sample number +1 per fragmented scan; each
// carries t_s = header.stamp and the scan's geometry. With keys each travels
// sealed in a session with the daemon
// (role sensor, this side the initiator: the handshake starts at once, and
// the datagrams of a scan that comes before its answer wait for it, at most
// 32 for at most 2 s); the answers are read on every Send and PollRefused.
// Its socket is connected, so that the kernel reports a port where nothing
// listens (an ICMP port unreachable) as ECONNREFUSED.
class SensorLink {
 public:
  struct Counters {
    std::uint64_t scans = 0;               // handed to Send
    std::uint64_t scans_sent = 0;          // sent whole (every datagram taken by the kernel)
    std::uint64_t scans_invalid = 0;       // not a sample (io::LaserScanProblem): not sent
    std::uint64_t scans_fragmented = 0;    // of scans_sent, as fragments
    std::uint64_t datagrams = 0;           // sent (with sessions: handed to them)
    std::uint64_t ranges_replaced = 0;     // NaN, infinite or outside [range_min, range_max]
    std::uint64_t refused = 0;             // sends refused: nothing listened on --to
    std::uint64_t send_errors = 0;         // other send errors
    bool sessions = false;                 // the datagrams travel in sessions
    std::uint64_t sealed = 0;              // of datagrams, sent sealed
    std::uint64_t handshakes_refused = 0;  // answers refused: the daemon's key not accepted
  };

  // `to` is HOST:PORT (a name is resolved, IPv4 preferred); `keys` the
  // daemon's input keys (LinkKeys). Throws std::invalid_argument for a bad
  // address or a bad combination of keys, std::runtime_error for a key or
  // identity file that cannot be used.
  SensorLink(const std::string& to, const LinkKeys& keys);
  ~SensorLink();
  SensorLink(const SensorLink&) = delete;
  SensorLink& operator=(const SensorLink&) = delete;

  // Sends one scan; nullopt when it went, else why not (a scan that is no
  // sample, or a refused or failed send).
  std::optional<std::string> Send(const io::ros1::LaserScanFields& scan);
  // Whether a datagram sent since the last call was refused (an ICMP error
  // pending on the socket), counted in `refused`. With sessions it also
  // reads the handshakes' answers and runs their retries.
  bool PollRefused();
  // With sessions, while no handshake has been answered: what to check
  // (which key the daemon must accept, where), else nullopt.
  std::optional<std::string> NoSession() const;
  // Whether the last send or poll found the port refusing.
  bool refusing() const;
  Counters counters() const;
  const std::string& address() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// One decoded Result (proto/ratem.proto), in the fields of ratem_msgs/Result.
struct ResultFields {
  std::string modality;
  std::uint64_t instance = 0;
  std::uint64_t sequence = 0;
  std::uint64_t map_id = 0;
  std::int64_t event = 0;
  std::uint64_t receptor = 0;
  double activity = 0.0;
  bool recognised = false;
  double t_s = 0.0;
  double wall_time_s = 0.0;
  double h = 0.0;
  bool predicted = false;
  std::uint64_t predicted_receptor = 0;
  std::int64_t predicted_event = 0;
  double predicted_t_s = 0.0;
  double predicted_tolerance_s = 0.0;
  double confidence = 0.0;
  std::uint8_t prediction_source = 0;  // wire::PredictionSource
  bool has_forecast = false;
  std::int64_t forecast_event = 0;
  bool has_alignment = false;
  double dx_m = 0.0;
  double dy_m = 0.0;
  double dtheta_rad = 0.0;
  double match_quality = 0.0;
};

// Receives a daemon's Result datagrams on a UDP port (the daemon's
// output.to names it) and decodes them with net::DecodeResult. With an
// identity it is the responder of the daemons' sessions (role results): it
// takes only results sealed in a session with a daemon it accepts, sent
// under the name the session is bound to; the session's window drops
// duplicates.
class ResultLink {
 public:
  struct Counters {
    std::uint64_t datagrams = 0;          // received
    std::uint64_t results = 0;            // decoded
    std::uint64_t refused = 0;            // not a valid Result (a bad MAC among them)
    std::uint64_t lost = 0;               // by sequence gaps within a daemon's instance
    std::uint64_t senders_forgotten = 0;  // (modality, instance) pairs past kMaxSenders
    bool sessions = false;                // results come in sessions
    std::uint64_t unsealed = 0;           // of refused: not sealed in a session
    std::uint64_t handshakes_answered = 0;
    std::uint64_t handshakes_completed = 0;
    std::uint64_t handshakes_refused = 0;  // the daemon's key not accepted, or another port's
  };
  // The (modality, instance) pairs whose last sequence is kept for the loss
  // count; a new one beyond them takes the place of one kept (anyone may send
  // results to the port when it has no key).
  static constexpr std::size_t kMaxSenders = 64;

  // Binds `listen` (HOST:PORT, a numeric address); `keys` the daemons'
  // output keys (LinkKeys). Throws std::invalid_argument for a bad address or
  // a bad combination of keys, std::runtime_error for a port that cannot be
  // bound or a key or identity file that cannot be used.
  ResultLink(const std::string& listen, const LinkKeys& keys);
  ~ResultLink();
  ResultLink(const ResultLink&) = delete;
  ResultLink& operator=(const ResultLink&) = delete;

  // Waits up to `timeout` for a datagram: the result it held, or nullopt
  // (nothing came, or it was refused: counted, the first reason kept).
  std::optional<ResultFields> Receive(std::chrono::milliseconds timeout);
  Counters counters() const;
  // Why the first refused datagram was refused ("" before one), e.g.
  // "...: the daemon's results come in sessions ..." for a link without keys.
  std::string first_refusal() const;
  // With sessions, while none is confirmed: what the handshakes say (none
  // came, or they were refused here or there), else "".
  std::string SessionProblem() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace ratem::rosbridge
