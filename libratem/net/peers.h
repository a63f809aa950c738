#pragma once

#include <array>
#include <boost/circular_buffer.hpp>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/time.h"
#include "net/endpoint.h"

namespace ratem::net {

// The sliding replay window of WireGuard (RFC 6479) over the sequence numbers
// of one sender instance: kSize slots behind the greatest sequence seen.
// Pure and fixed in size.
class ReplayWindow {
 public:
  static constexpr std::uint64_t kSize = 2048;
  // A sequence further ahead than this is a restart of the sender's count,
  // not that many lost datagrams.
  static constexpr std::uint64_t kRestartJump = 1u << 16;

  enum class Verdict { kFresh, kRestart, kReplayed, kTooOld };

  // Checks `sequence` and records it when fresh. kFresh: never seen and
  // within or ahead of the window; kRestart: fresh, but so far ahead that the
  // window starts again there; kReplayed: seen already; kTooOld: kSize or more
  // behind the greatest, or 0 (sequences start at 1).
  Verdict Accept(std::uint64_t sequence);

  // Sequences skipped and not seen since (a late arrival within the window is
  // taken back). Skips across a restart are not counted.
  std::uint64_t lost() const { return lost_; }
  std::uint64_t greatest() const { return greatest_; }

 private:
  bool Test(std::uint64_t s) const { return (bits_[(s / 64) % kWords] >> (s % 64)) & 1u; }
  void Set(std::uint64_t s) { bits_[(s / 64) % kWords] |= std::uint64_t{1} << (s % 64); }
  void Clear(std::uint64_t s) { bits_[(s / 64) % kWords] &= ~(std::uint64_t{1} << (s % 64)); }
  void StartAt(std::uint64_t s);

  static constexpr std::size_t kWords = kSize / 64;
  std::array<std::uint64_t, kWords> bits_{};
  std::uint64_t greatest_ = 0;  // 0: nothing seen
  std::uint64_t first_ = 0;     // the first sequence since the start or a restart
  std::uint64_t lost_ = 0;
};

// The caps and periods of membership (net.*).
struct PeerLimits {
  Duration timeout = 2.0;           // not heard for this long: not alive
  Duration forget_after = 600.0;    // not alive for this long: forgotten
  std::size_t max_peers = 64;       // peers kept, alive or not
  std::size_t max_candidates = 64;  // learned addresses still to greet (configured ones apart)
  int candidate_tries = 5;          // greetings of a learned address before giving up
  Duration greet_interval = 0.5;    // at most one greeting per address per this period
};

// What a node knows of one peer.
struct Peer {
  std::string name;
  Endpoint address;        // where its datagrams come from and ours go
  bool confirmed = false;  // a datagram naming us as its receiver came from `address`
  std::uint64_t instance = 0;
  Time last_heard = 0.0;
  bool alive = false;
  std::uint64_t activations = 0;
  // Of those, dated before this node's last local event: they came after an
  // event of ours that they should have preceded, too late for its
  // prediction (docs/design.md 3d).
  std::uint64_t activations_late = 0;
  // Its sequences, one window per stream that reaches us (Admit): the
  // unicast datagrams that name us as their receiver; those that name no
  // one (greetings, sent to an address before the peer knew who is there);
  // its multicast ones. Only datagrams that name us (the MAC covers the
  // name) move `unicast`, so a greeting captured on its way to another
  // address cannot push it ahead of the peer's count towards us.
  ReplayWindow unicast;
  ReplayWindow greetings;
  ReplayWindow multicast;
  // Gaps in the datagrams that name us: they all went to our address.
  std::uint64_t lost() const { return unicast.lost(); }
};

// An address to greet until a peer is heard from it.
struct Candidate {
  Endpoint address;
  bool configured = false;  // from net.peers: greeted for as long as nobody answers there
  int tries = 0;
  Time last_greeted = -std::numeric_limits<double>::infinity();
};

// One authenticated (or, without a key, well-formed) peer datagram, as Admit
// needs it.
struct Arrival {
  std::string_view name;
  std::uint64_t instance = 0;
  std::uint64_t sequence = 0;
  bool named = false;      // its receiver is our name
  bool multicast = false;  // it came on the multicast socket
  bool hello = false;
  bool bye = false;
  Endpoint from;
  Time now = 0.0;
};

struct Admission {
  enum class Verdict { kAccepted, kReplayed, kRefused, kFull };
  Verdict verdict = Verdict::kAccepted;
  bool greet = false;          // new, alive again, or restarted: greet it
  bool restarted = false;      // a newer instance took over the name
  bool moved = false;          // its address changed
  bool count_restart = false;  // its sequence jumped ahead: a restart of its count
  std::string why;             // for kRefused and kFull
  bool accepted() const { return verdict == Verdict::kAccepted; }
};

// Membership: who is alive, by heartbeat timeout and Bye; addresses still to
// greet; the replay windows. Every table is capped (PeerLimits). Pure: the
// time is a parameter.
class PeerTable {
 public:
  explicit PeerTable(const PeerLimits& limits) : limits_(limits) {}

  // The rules, in order (docs/reliability.md):
  //  - a name not known is added (a Bye from it is refused); when the table is
  //    full a peer dead for longest makes room, else kFull;
  //  - another instance under a known name takes it over only with a Hello,
  //    and only when it is newer (a larger id) or the known one is not alive;
  //  - a known instance from another address moves there only when the
  //    datagram names us as its receiver or the old address never did;
  //  - then the replay window of the instance (Peer: one for unicast
  //    datagrams that name us, one for those that name no one, one for
  //    multicast): a replayed or too old sequence is kReplayed;
  //  - a Bye marks the peer not alive.
  // Nothing changes unless the verdict is kAccepted.
  Admission Admit(const Arrival& a);

  // Adds an address to greet. Configured addresses are always kept; learned
  // ones only below max_candidates (false when that cap refused it). An
  // address a peer is known at, or already a candidate, is not added again.
  // A configured address is remembered for good: whenever no peer is known
  // there any more (forgotten, or pushed out by MakeRoom), it is a
  // candidate again, greeted once per greet_interval for as long as nobody
  // answers there, so that a partition of any length heals.
  bool AddCandidate(const Endpoint& address, bool configured);

  // The candidates due for a greeting at `now` (at most one per
  // greet_interval each); counts the try. Learned candidates greeted
  // candidate_tries times are given up and listed in `given_up`.
  std::vector<Endpoint> DueForGreeting(Time now, std::vector<Endpoint>* given_up);

  // Counts an activation received from `name`; `late`: dated before the
  // node's last local event.
  void CountActivation(std::string_view name, bool late);

  // Marks peers not heard within the timeout as not alive; returns their names.
  std::vector<std::string> Expire(Time now);

  // Removes peers not alive for forget_after; returns them. A configured
  // address no peer is known at any more is greeted again (AddCandidate).
  std::vector<Peer> Forget(Time now);

  const std::vector<Peer>& peers() const { return peers_; }
  const std::vector<Candidate>& candidates() const { return candidates_; }
  const Peer* Find(std::string_view name) const;
  const PeerLimits& limits() const { return limits_; }

 private:
  Peer* FindMutable(std::string_view name);
  void RemoveCandidate(const Endpoint& address);
  bool MakeRoom();
  // Every configured address is a candidate or a known peer's address.
  void RestoreConfigured();

  PeerLimits limits_;
  std::vector<Peer> peers_;
  std::vector<Candidate> candidates_;
  std::vector<Endpoint> configured_;  // net.peers, for good
};

// The senders on the sensor port (ratem-feed, a driver): one replay window per
// sender name, for its newest instance. Capped: a new name beyond max_senders
// takes the place of one not heard for `stale`, else it is refused.
class InputSenders {
 public:
  InputSenders(std::size_t max_senders, Duration stale) : max_(max_senders), stale_(stale) {}

  enum class Verdict { kAccepted, kReplayed, kRefused, kFull };
  // An older instance is refused while the newer one is heard within `stale`.
  Verdict Admit(std::string_view name, std::uint64_t instance, std::uint64_t sequence, Time now);
  std::size_t size() const { return senders_.size(); }

 private:
  struct Sender {
    std::string name;
    std::uint64_t instance = 0;
    Time last = 0.0;
    ReplayWindow window;
  };
  std::size_t max_;
  Duration stale_;
  std::vector<Sender> senders_;
};

// Where the sample clock of the sensor port stands (input.use_sample_time),
// from the times of the last kWindow inputs and the daemon's clock when each
// came, so that no one input, nor any few of them (fewer than half of the
// window), moves the bound on the next. Two models; a time fits when either
// puts it within the bound:
//  - a sensor on real time: its clock runs with the daemon's, and stands at
//    `now` plus the median of the window's offsets (t - arrival);
//  - a replay at a steady speed (ratem-feed --speed, a bag played faster):
//    the rate is the repeated median (Siegel's) of the slopes between the
//    window's inputs, and the clock stands at the median of
//    t_j + rate * (now - arrival_j); only within the window's own span of
//    arrivals (no extrapolation over a pause).
// Every valid time goes into the window, refused or not, so that a lasting
// step of the sample clock (a gap in a log, a sensor restarted) is followed
// once it fills half the window. Pure and fixed in size.
class SampleClock {
 public:
  static constexpr std::size_t kWindow = 32;
  // Slopes only between inputs that came at least this far apart.
  static constexpr Duration kMinSlopeSpan = 1e-3;

  SampleClock() : window_(kWindow) {}

  // An input dated `t` (a valid time) that came at `arrival`.
  void Observe(Time arrival, Time t);
  // `t` minus where the window puts the sample clock at `now`, by the model
  // that puts it nearer; nullopt while the window is empty.
  std::optional<Duration> Skew(Time now, Time t);
  std::size_t size() const { return window_.size(); }

 private:
  struct Input {
    Time arrival = 0.0;
    Time t = 0.0;
  };
  // The repeated median of the slopes; nullopt without one.
  std::optional<double> Rate() const;

  // The last kWindow inputs, oldest first; the newest takes the oldest's place.
  boost::circular_buffer<Input> window_;
  std::uint64_t observed_ = 0;
  // The rate, computed again after every kRateEvery observations (and
  // while there is none).
  static constexpr std::uint64_t kRateEvery = 4;
  std::uint64_t rate_at_ = 0;  // observed_ when it was computed
  std::optional<double> rate_;
};

// A token bucket per source address: at most `rate` requests a second, in
// bursts of `rate`, and one over all sources together: at most `total_rate`
// a second, in bursts of as many, so that spreading requests over many
// addresses gains nothing beyond it. At most max_sources addresses are
// tracked; a new one beyond that takes the place of the one idle longest.
class RateLimiter {
 public:
  RateLimiter(double rate, std::size_t max_sources,
              double total_rate = std::numeric_limits<double>::infinity())
      : rate_(rate), max_(max_sources), total_rate_(total_rate), total_tokens_(total_rate) {}
  enum class Verdict { kAllowed, kSourceLimit, kTotalLimit };
  // Whether a request from `source` at `now` is allowed; when it is, it
  // spends a token of its source and one of the total.
  Verdict Check(const Address& source, Time now);
  bool Allow(const Address& source, Time now) { return Check(source, now) == Verdict::kAllowed; }
  std::size_t size() const { return sources_.size(); }

 private:
  struct Source {
    Address address;
    double tokens = 0.0;
    Time last = 0.0;
  };
  double rate_;
  std::size_t max_;
  std::vector<Source> sources_;
  double total_rate_;
  double total_tokens_;
  std::optional<Time> total_last_;
};

// Lets a log line through at most once per `period` (per-datagram problems
// must not flood the log); counts what it held back.
class LogLimit {
 public:
  explicit LogLimit(Duration period = 60.0) : period_(period) {}
  // True when a line may be logged now; then `suppressed` is how many were
  // held back since the last one.
  bool Allow(Time now, std::uint64_t* suppressed);

 private:
  Duration period_;
  Time last_ = -std::numeric_limits<double>::infinity();
  std::uint64_t held_ = 0;
};

// Processing latencies of the last inputs, with percentiles.
class LatencyStats {
 public:
  // Keeps the last `capacity` samples (none with 0).
  explicit LatencyStats(std::size_t capacity = 4096) : samples_(capacity) {}
  void Add(double microseconds);
  // The q-quantile (0..1) of the kept samples, 0 with none.
  double Quantile(double q) const;
  double max() const { return max_; }
  std::uint64_t count() const { return count_; }

 private:
  boost::circular_buffer<double> samples_;  // the newest takes the oldest's place
  std::uint64_t count_ = 0;
  double max_ = 0.0;
};

}  // namespace ratem::net
