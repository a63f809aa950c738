#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "common/time.h"
#include "net/endpoint.h"
#include "net/identity.h"
#include "net/peers.h"

namespace ratem::net {

// Sessions between two parties that hold identities (identity.h), over any
// datagram transport (docs/design.md section 4, "Sessions"). Pure: no
// sockets; the time is a parameter, and what is to be sent is handed to an
// emitter.
//
// The handshake (SIGMA, signed ephemeral Diffie-Hellman, two messages):
//   Init      I -> R: I's index, I's Ed25519 key, a fresh X25519 key e_i, I's
//                     wall clock in ns (must grow per key and name at R, and
//                     lie within max_clock_skew_s of R's), I's name, the port's
//                     role; signed by I. A cookie MAC when R asked for one.
//   Response  R -> I: R's index, I's index, R's key, a fresh e_r, R's name;
//                     signed by R over the Init too.
// Both derive two keys (one per direction) from X25519(e_i, e_r) and the two
// messages. R holds its session unconfirmed until the first datagram sealed
// under it arrives, so a replayed Init (of any earlier session, before or
// after a restart) gets at most a Response nobody can use, and never displaces
// a working session.
//   Data      either way: the receiver's index, a counter (from 1), the
//             datagram sealed with ChaCha20-Poly1305-IETF (nonce: the counter;
//             the 16-byte header as associated data). A replay window of 2048
//             counters per session.
//   Cookie    R -> I, under load: a MAC of I's address that I must add to its
//             next Init (WireGuard's mac2), so that a flood from forged
//             addresses costs R a BLAKE2b each, not a signature check.
//   Unknown   R -> I: the index of a Data datagram R has no session for (R
//             restarted): I starts a new handshake (at most once a retry
//             period). Not authenticated: at worst it costs a handshake.
// Sessions rotate: the side that initiated starts a new handshake after
// rekey_after_s or rekey_after_messages, and no session is used after
// reject_after_s. Every datagram is at most 32 bytes longer than what it
// seals (kSealOverhead), as the MAC of the shared-key codec.

// Bytes a sealed datagram adds to its plaintext: a 16-byte header and a
// 16-byte tag.
inline constexpr std::size_t kSealOverhead = 32;
// The handshake datagrams' sizes.
inline constexpr std::size_t kInitBytes = 194;
inline constexpr std::size_t kResponseBytes = 173;
inline constexpr std::size_t kCookieBytes = 24;
inline constexpr std::size_t kUnknownBytes = 8;

// True when the datagram is one of the session layer's (by its 4-byte header).
bool IsSessionDatagram(std::span<const std::uint8_t> bytes);

// What a port carries; an Init names it, and a port takes only its own.
enum class SessionRole : std::uint8_t { kPeer = 1, kSensor = 2, kResults = 3 };
const char* SessionRoleName(SessionRole role);

struct SessionOptions {
  SessionRole role = SessionRole::kPeer;
  Duration rekey_after_s = 120.0;   // the initiator starts a new handshake
  Duration reject_after_s = 180.0;  // a session is used no longer
  std::uint64_t rekey_after_messages = std::uint64_t{1} << 60;
  Duration handshake_retry_s = 1.0;   // an unanswered Init is sent again
  Duration max_clock_skew_s = 300.0;  // an Init's time this far from our wall clock is refused
  std::size_t max_remotes = 128;      // addresses with session state; the idle longest makes room
  std::size_t max_queued = 32;        // datagrams held per address while a handshake runs
  double handshake_rate_hz = 50.0;    // Inits checked (a signature each) per second, all sources
  double source_rate_hz = 5.0;        // Inits checked per second per source address
  std::size_t max_sources = 256;      // source addresses that rate is tracked for
  // Throws std::invalid_argument naming the bad field.
  void Validate() const;
};

// The options of a daemon's port of `role`: `base` (rekey, reject, budget,
// clock skew, as its [session] config has them) with handshakes paced to its
// heartbeat: an unanswered one goes again every heartbeat (at most every
// second), so that a peer is reached again within two heartbeats of the
// network coming back, and a source may retry that often.
SessionOptions PortSessionOptions(SessionOptions base, SessionRole role, Duration heartbeat,
                                  std::size_t max_remotes);

// Counted by Sessions (and shown in the status).
struct SessionCounters {
  std::uint64_t handshakes_initiated = 0;  // Inits sent, retries included
  std::uint64_t handshakes_answered = 0;   // Responses sent
  std::uint64_t handshakes_completed = 0;  // sessions confirmed, either side
  std::uint64_t handshakes_refused = 0;    // unknown key, bad signature, stale time, wrong role
  std::uint64_t handshakes_limited = 0;    // over the rate limits, or without a needed cookie
  std::uint64_t cookies_sent = 0;
  std::uint64_t signatures_checked = 0;  // Inits that got past every cheap check
  std::uint64_t sealed_unknown = 0;      // Data for no session we have
  std::uint64_t sealed_bad = 0;          // Data that does not open (forged, or not for us)
  std::uint64_t sealed_replayed = 0;
  std::uint64_t sealed_expired = 0;  // Data of a session older than reject_after_s
  std::uint64_t queue_dropped = 0;   // held datagrams dropped: queue full or never sent
  std::uint64_t remotes_evicted = 0;
  std::uint64_t init_times_evicted = 0;  // Init times forgotten to make room (4 per address)
  std::uint64_t malformed = 0;           // session datagrams of the wrong size
};

// Sessions of one port: with every address it talks to.
class Sessions {
 public:
  // `to`, the bytes; the bytes are valid during the call only.
  using Emit = std::function<void(const Endpoint& to, std::span<const std::uint8_t> bytes)>;
  // A datagram opened: who sent it (its bound name, from the handshake) and
  // the plaintext (valid during the call).
  struct Opened {
    Endpoint from;
    const std::string& name;
    const PublicKey& key;
    std::span<const std::uint8_t> plaintext;
  };
  using Deliver = std::function<void(const Opened&)>;
  using Log = std::function<void(const std::string&)>;

  // `accepted`: whom this port takes, as initiator or responder (none yet:
  // Accept adds them). Throws std::invalid_argument for bad options.
  Sessions(Identity self, std::vector<PublicIdentity> accepted, const SessionOptions& options,
           Emit emit, Log log = {});

  // Seals `plaintext` for `to` under the newest confirmed session, or holds
  // it (at most max_queued, the oldest dropped) and starts a handshake.
  void Send(const Endpoint& to, std::span<const std::uint8_t> plaintext, Time now, double wall);
  // One datagram from the wire: a handshake message is answered, a Data
  // datagram opened and delivered. Anything else is counted and dropped.
  // False when it was not a session datagram at all.
  bool Receive(const Endpoint& from, std::span<const std::uint8_t> bytes, Time now, double wall,
               const Deliver& deliver);
  // Retries, rotation, expiry: call every heartbeat or so.
  void Tick(Time now, double wall);
  // Forget every session with `to` (a peer said Bye, a test's restart).
  void Drop(const Endpoint& to);
  // Accepts `id` from now on, beside the others.
  void Accept(const PublicIdentity& id);
  // Told of every sealed datagram dropped (reason, source, time, why), so
  // that its owner logs it as it logs its other drops.
  using Dropped =
      std::function<void(const char* reason, const Endpoint& from, Time now, const char* detail)>;
  void SetDropped(Dropped dropped) { dropped_ = std::move(dropped); }

  const SessionCounters& counters() const { return counters_; }
  // Addresses with a confirmed, unexpired session.
  std::size_t sessions_active(Time now) const;
  std::size_t remotes() const { return remotes_.size(); }
  bool HasSession(const Endpoint& to, Time now) const;
  const Identity& self() const { return self_; }

 private:
  struct Session {
    std::uint32_t local_index = 0;
    std::uint32_t remote_index = 0;
    std::array<std::uint8_t, 32> send_key{};
    std::array<std::uint8_t, 32> receive_key{};
    std::uint64_t sent = 0;  // the last counter sent
    ReplayWindow window;
    Time created = 0.0;
    bool confirmed = false;
    bool initiator = false;
    std::string name;  // the other side's bound name
    PublicKey key{};   // the other side's key
  };
  struct Pending {  // our Init, waiting for its Response
    std::uint32_t local_index = 0;
    std::array<std::uint8_t, 32> ephemeral_secret{};
    std::array<std::uint8_t, kInitBytes> init{};
    Time sent = 0.0;
  };
  struct Remote {
    std::vector<Session> sessions;  // at most kSessionsPerRemote
    std::optional<Pending> pending;
    std::optional<std::array<std::uint8_t, 16>> cookie;
    Time cookie_time = 0.0;
    struct Queued {
      std::vector<std::uint8_t> bytes;
      Time at = 0.0;
    };
    std::deque<Queued> queue;
    Time last_active = 0.0;
    Time last_unknown = -1e300;  // when an Unknown for our session last started a handshake
  };
  static constexpr std::size_t kSessionsPerRemote = 4;

  Remote& RemoteFor(const Endpoint& at, Time now);
  void StartHandshake(const Endpoint& to, Remote& r, Time now, double wall);
  // The handshake datagrams, each handed over at its size (Receive checks it).
  void OnInit(const Endpoint& from, std::span<const std::uint8_t> b, Time now, double wall);
  void OnResponse(const Endpoint& from, std::span<const std::uint8_t> b, Time now, double wall);
  void OnCookie(const Endpoint& from, std::span<const std::uint8_t> b, Time now, double wall);
  void OnUnknown(const Endpoint& from, std::span<const std::uint8_t> b, Time now, double wall);
  void OnData(const Endpoint& from, std::span<const std::uint8_t> b, Time now,
              const Deliver& deliver);
  // The newest confirmed, unexpired session, or null.
  Session* Current(Remote& r, Time now);
  void Seal(const Endpoint& to, Session& s, std::span<const std::uint8_t> plaintext);
  void AddSession(Remote& r, Session s);
  void Flush(const Endpoint& to, Remote& r, Time now);
  std::uint32_t NewIndex();
  // True when a handshake retry period has passed since `since`.
  bool RetryDue(Time since, Time now) const;
  const PublicIdentity* Accepts(const PublicKey& key, std::string_view name) const;
  bool TakeHandshakeToken(Time now);
  // The cookie of `from` under the current secret (rotated every
  // kCookiePeriod) or, with `previous`, the one before.
  std::array<std::uint8_t, 16> CookieFor(const Endpoint& from, Time now, bool previous = false);
  // Logs `line`, at most once per 10 s per `reason`.
  void Note(const char* reason, const std::string& line, Time now);
  void Discard(const char* reason, const Endpoint& from, Time now, const char* detail);

  Identity self_;
  std::vector<PublicIdentity> accepted_;
  SessionOptions options_;
  Emit emit_;
  Log log_;
  Dropped dropped_;
  std::map<Endpoint, Remote> remotes_;
  std::unordered_map<std::uint32_t, Endpoint> indices_;  // our local index -> remote
  // The greatest Init time taken per (key, name): a replayed Init is refused.
  std::map<std::pair<PublicKey, std::string>, std::uint64_t> init_times_;
  RateLimiter source_limit_;
  double tokens_ = 0.0;
  Time tokens_time_ = 0.0;
  std::array<std::uint8_t, 32> cookie_secret_{};
  std::array<std::uint8_t, 32> previous_cookie_secret_{};
  Time cookie_secret_time_ = -1e300;
  std::map<std::string, LogLimit> log_limits_;  // per reason: a fixed, small set
  SessionCounters counters_;
  std::vector<std::uint8_t> buffer_;  // what Seal writes
  std::vector<std::uint8_t> plain_;   // what OnData opens into
  std::string delivered_name_;
};

}  // namespace ratem::net
