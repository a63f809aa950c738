#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <queue>
#include <random>
#include <vector>

#include "net/transport.h"

namespace ratem::net {

// What a simulated link does to each datagram, drawn from the network's
// seeded generator: lost with probability `loss`, else delivered after
// `delay` plus a uniform share of `jitter` (so datagrams may overtake each
// other), and with probability `duplicate` delivered twice (the copy with a
// delay of its own).
struct LinkFaults {
  double loss = 0.0;
  double duplicate = 0.0;
  Duration delay = 0.0;
  Duration jitter = 0.0;
};

class MemoryNetwork;

// An address on a MemoryNetwork. Bound at a multicast address, it is one of
// the group's members: a datagram sent there reaches every member.
class MemoryTransport final : public Transport {
 public:
  ~MemoryTransport() override;
  MemoryTransport(const MemoryTransport&) = delete;
  MemoryTransport& operator=(const MemoryTransport&) = delete;

  Endpoint local() const override { return local_; }
  bool Send(const Endpoint& to, std::span<const std::uint8_t> bytes,
            std::string* error = nullptr) override;
  void Receive(Handler handler) override { handler_ = std::move(handler); }
  void Close() override;
  bool closed() const { return closed_; }

 private:
  friend class MemoryNetwork;
  MemoryTransport(MemoryNetwork& network, const Endpoint& local)
      : network_(&network), local_(local) {}

  MemoryNetwork* network_;
  Endpoint local_;
  Handler handler_;
  bool closed_ = false;
};

// A deterministic network in one process: transports bound at endpoints,
// datagrams and timers run in virtual time, in the order of their times (and
// of their scheduling at equal times). Nothing happens between calls of
// RunUntil. The same seed and the same calls give the same run.
class MemoryNetwork final : public Clock {
 public:
  explicit MemoryNetwork(std::uint64_t seed = 1, Time start = 0.0) : rng_(seed), now_(start) {}
  ~MemoryNetwork() override;
  MemoryNetwork(const MemoryNetwork&) = delete;
  MemoryNetwork& operator=(const MemoryNetwork&) = delete;

  Time Now() const override { return now_; }
  double WallNow() const override { return now_; }

  // A transport at `at`; throws std::invalid_argument when a transport is
  // bound there already (unless `at` is a multicast group). Port 0 takes a
  // free one.
  std::unique_ptr<MemoryTransport> Bind(const Endpoint& at);

  // The faults of every link, and of the link from `from` to `to`
  // (a datagram to a group uses the link to the group's address).
  void SetFaults(const LinkFaults& faults) { default_ = faults; }
  void SetFaults(const Endpoint& from, const Endpoint& to, const LinkFaults& faults);
  // Every datagram from or to `e` is lost while cut (a partition, a pulled cable).
  void Cut(const Endpoint& e, bool cut);

  // Runs `f` at `at` (not before Now()).
  void At(Time at, std::function<void()> f);
  // Runs every delivery and timer due up to `until`, then sets the clock there.
  void RunUntil(Time until);
  void RunFor(Duration d) { RunUntil(now_ + d); }

  struct Stats {
    std::uint64_t sent = 0;
    std::uint64_t delivered = 0;
    std::uint64_t lost = 0;         // by LinkFaults::loss or a cut
    std::uint64_t duplicated = 0;   // copies made
    std::uint64_t unreachable = 0;  // nobody bound at the destination on arrival
  };
  const Stats& stats() const { return stats_; }
  // Of the datagrams from `from` to `to` alone.
  Stats stats(const Endpoint& from, const Endpoint& to) const;

 private:
  friend class MemoryTransport;
  struct Event {
    Time at = 0.0;
    std::uint64_t order = 0;
    std::function<void()> run;
  };
  struct Later {
    bool operator()(const Event& x, const Event& y) const {
      return x.at != y.at ? x.at > y.at : x.order > y.order;
    }
  };

  void Send(const Endpoint& from, const Endpoint& to, std::span<const std::uint8_t> bytes);
  void Deliver(const Endpoint& from, const Endpoint& to, const std::vector<std::uint8_t>& bytes);
  void Unbind(MemoryTransport* t);
  const LinkFaults& FaultsOf(const Endpoint& from, const Endpoint& to) const;
  double Uniform() { return std::uniform_real_distribution<double>(0.0, 1.0)(rng_); }

  std::mt19937_64 rng_;
  Time now_ = 0.0;
  std::uint64_t order_ = 0;
  std::priority_queue<Event, std::vector<Event>, Later> events_;
  std::multimap<Endpoint, MemoryTransport*> bound_;
  LinkFaults default_;
  std::map<std::pair<Endpoint, Endpoint>, LinkFaults> faults_;
  std::vector<Endpoint> cut_;
  std::uint16_t next_port_ = 40000;
  Stats stats_;
  std::map<std::pair<Endpoint, Endpoint>, Stats> link_stats_;
};

}  // namespace ratem::net
