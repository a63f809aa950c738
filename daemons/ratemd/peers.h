#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/time.h"

namespace ratem::daemon {

// What the daemon knows of one peer.
struct Peer {
  std::string name;
  std::string address;  // numeric host:port its datagrams come from
  std::uint64_t instance = 0;
  Time last_heard = 0.0;
  bool alive = false;
  std::uint64_t activations = 0;
  std::uint64_t lost = 0;  // datagrams missing by sequence gaps
  std::uint64_t last_sequence = 0;
};

// Membership: who is alive, by heartbeat timeout and Bye; addresses still to
// greet. Pure: the time is a parameter.
class PeerTable {
 public:
  explicit PeerTable(Duration timeout) : timeout_(timeout) {}

  // Adds an address to greet until some peer is heard from it.
  void AddCandidate(const std::string& address);

  // Records a datagram from `name` at `address`. Sequence 0 (multicast) is not
  // checked for gaps. Returns true when the peer is new, was not alive, or
  // restarted (another instance): then it should be greeted.
  bool Heard(const std::string& name, std::uint64_t instance, std::uint64_t sequence,
             const std::string& address, Time now);

  // Marks `name` gone at once (it said Bye).
  void Bye(const std::string& name);

  // Counts an activation received from `name`.
  void CountActivation(const std::string& name);

  // Marks peers not heard within the timeout as not alive; returns their names.
  std::vector<std::string> Expire(Time now);

  const std::vector<Peer>& peers() const { return peers_; }
  const std::vector<std::string>& candidates() const { return candidates_; }
  const Peer* Find(const std::string& name) const;

 private:
  Duration timeout_;
  std::vector<Peer> peers_;
  std::vector<std::string> candidates_;
};

// Processing latencies of the last inputs, with percentiles.
class LatencyStats {
 public:
  explicit LatencyStats(std::size_t capacity = 4096) : samples_(capacity, 0.0) {}
  void Add(double microseconds);
  // The q-quantile (0..1) of the kept samples, 0 with none.
  double Quantile(double q) const;
  double max() const { return max_; }
  std::uint64_t count() const { return count_; }

 private:
  std::vector<double> samples_;
  std::size_t next_ = 0;
  std::uint64_t count_ = 0;
  double max_ = 0.0;
};

}  // namespace ratem::daemon
