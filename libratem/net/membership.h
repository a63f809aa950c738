#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/time.h"
#include "net/codec.h"
#include "net/endpoint.h"
#include "net/peers.h"
#include "ratem.pb.h"

namespace ratem::net {

// Datagram counters of a node, over all its transports. Each datagram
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
  std::uint64_t send_errors = 0;  // datagrams a transport refused to send
};

enum class LogLevel { kDebug, kInfo, kWarn, kError };
// Where a node's log lines go (ratemd: spdlog; tests: a list).
using LogSink = std::function<void(LogLevel, const std::string&)>;

// The counters and the log of one node, shared by its parts. Every line is
// prefixed with the node's name; per-datagram problems are logged at most
// once a minute per kind (LogLimit), with a count of the lines held back.
class Reporter {
 public:
  Reporter(std::string name, LogSink sink) : name_(std::move(name)), sink_(std::move(sink)) {}

  void Log(LogLevel level, const std::string& text) const;
  // Counts a refusal and logs it as a warning, within `limit`.
  void Refuse(LogLimit& limit, Time now, const std::string& what);
  // Logs a datagram dropped for `reason` (bad_mac, replayed, skew,
  // oversized, ...; the caller counts it) from `source`, as a warning: the
  // first of each (reason, source) pair at once, then at most once a minute
  // per pair, with the count since the pair's last line. Keeps at most
  // kDropPairs pairs; a new pair beyond them takes the slot of the pair
  // logged longest ago (counted in cap_hits). All pairs together log at most
  // kDropPairs lines a minute; the next minute's first line says how many
  // were held back.
  void Dropped(std::string_view reason, const std::string& source, Time now,
               const std::string& detail);

  const std::string& name() const { return name_; }
  static constexpr std::size_t kDropPairs = 64;
  Counters counters;
  LogLimit drop;
  LogLimit refused;
  LogLimit cap;
  LogLimit error;

 private:
  struct DropPair {
    std::string reason;
    std::string source;
    Time last = 0.0;
    std::uint64_t held = 0;
  };
  std::string name_;
  LogSink sink_;
  std::vector<DropPair> drop_pairs_;
  Time drop_window_start_ = -1e300;  // the minute of the lines below
  std::uint64_t drop_window_lines_ = 0;
  std::uint64_t drop_window_held_ = 0;
};

// One datagram to send.
struct Outgoing {
  Endpoint to;
  std::vector<std::uint8_t> bytes;
};
using Outbox = std::vector<Outgoing>;

// Who a node is on the peer port.
struct MembershipOptions {
  std::string name;
  std::uint64_t instance = 0;
  std::string listen;  // where peers reach it, as sent in Hello and Heartbeat
  PeerLimits limits;
  std::optional<Key> key;         // net.key_file: every peer datagram carries a MAC
  std::optional<Endpoint> group;  // net.multicast
};

// The peer protocol of one node, pure: the time is a parameter, the
// datagrams to send are its result (an Outbox), so it runs over any
// Transport. It answers Hellos (with the peers it knows alive), greets the
// candidates until they answer (configured ones for ever, learned ones
// candidate_tries times), heartbeats every peer, marks peers not heard within
// the timeout not alive, forgets the long dead, and keeps each sender's
// replay window (loss and replays: PeerTable). Activations are the node's:
// it broadcasts them and counts those it received.
class Membership {
 public:
  Membership(const MembershipOptions& options, Reporter& reporter);

  // A configured address (net.peers), greeted for as long as nobody answers.
  void AddConfigured(const Endpoint& address);

  // What OnDatagram made of a datagram.
  enum class Verdict {
    kAccepted,  // its payload may be used (an Activation: by the node)
    kLeft,      // an accepted Bye: the peer is not alive now
    kDropped,   // our own multicast, another receiver, a replay, a refusal (counted)
  };
  // A decoded peer datagram (Hello, Heartbeat, Bye or Activation) from `from`
  // at `now`, on the multicast port or not. Answers and greetings go to `out`.
  Verdict OnDatagram(const wire::Envelope& e, const Endpoint& from, bool multicast, Time now,
                     Outbox& out);

  // The heartbeat period at `now`: marks peers not heard within the timeout
  // not alive (their names are returned), forgets the long dead, heartbeats
  // every peer, greets the due candidates and, with a group, Hellos it.
  std::vector<std::string> OnHeartbeat(Time now, Outbox& out);

  // Where Broadcast hands each datagram: valid only during the call.
  using Sink = std::function<void(const Endpoint& to, std::span<const std::uint8_t> bytes)>;
  // `activation` (receptor, activity, age, map id, time) to every alive peer,
  // each datagram handed to `send` at once. The hot path: it reuses one
  // envelope and one buffer, so that it allocates nothing.
  void Broadcast(const wire::Activation& activation, const Sink& send);

  // Bye to every alive peer and to the group: the clean stop.
  void Bye(Outbox& out);

  // Counts an activation the node took from `name`; `late`: dated before its
  // last local event.
  void CountActivation(std::string_view name, bool late) { table_.CountActivation(name, late); }

  const PeerTable& table() const { return table_; }
  const MembershipOptions& options() const { return options_; }

 private:
  // An envelope to `to`, with the next sequence for that address and the
  // receiver's name when known.
  wire::Envelope Envelope(const Endpoint& to, std::string_view receiver);
  // The next sequence towards `to` (the contract: sequences_).
  std::uint64_t NextSequence(const Endpoint& to);
  void SendHello(const Endpoint& to, std::string_view receiver, bool reply, Outbox& out);
  void GreetCandidates(Time now, Outbox& out);
  const Key* key() const { return options_.key ? &*options_.key : nullptr; }

  MembershipOptions options_;
  Reporter& reporter_;
  PeerTable table_;
  // The last sequence sent to each address: only peers, candidates and the
  // multicast group, pruned with them. The contract, within one instance:
  //  - a count runs per address, +1 per datagram, so that the gaps a
  //    receiver sees in it are its own losses;
  //  - no sequence is ever sent twice to one address, nor to any receiver
  //    that may still hold this instance's replay window: an address's
  //    count that starts afresh (the first datagram there, or the first after
  //    its peer was forgotten or its candidate given up) starts at 1 only
  //    for the instance's first count, and otherwise more than
  //    ReplayWindow::kRestartJump above every sequence the instance has sent
  //    (sequence_high_). A receiver that still knows this instance (it did
  //    not forget us while we forgot it, or it is reached at a new address)
  //    sees a restart of the count: fresh, no loss counted, and everything
  //    it took before now too old. It never sees a sequence it took already,
  //    so it has no reason to unlearn one: its window refuses every
  //    duplicate and every captured datagram of the instance for as long as
  //    it remembers the instance (PeerTable::Admit).
  // A receiver never resets its window on our word (no datagram of ours
  // could prove that it is not a replay): the window starts again only for a
  // new instance (a Hello with a larger id), or when it forgot us.
  std::map<Endpoint, std::uint64_t> sequences_;
  std::uint64_t sequence_high_ = 0;     // the largest sequence sent to anyone
  wire::Envelope activation_envelope_;  // Broadcast's, reused
  std::vector<std::uint8_t> activation_bytes_;
};

// A duration as the log writes it ("2.4", "600").
std::string DurationText(double seconds);

}  // namespace ratem::net
