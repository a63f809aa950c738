// libFuzzer target: the session layer (libratem/net/session.h) between a
// responder and an initiator kept across inputs, as a daemon keeps its
// ports' Sessions. Each input is a program (tests/fuzz/fuzz_session.h): raw
// datagrams to either side from a few source addresses, plaintexts sent
// either way, the datagrams the sides emitted delivered again (mutated,
// replayed, reflected, from another address), Inits and Responses made here
// and signed with the parties' own secrets (so that the fuzzer reaches past
// the signature checks), ticks, restarts and wall clock skews, with the
// virtual time advancing as the input says. Traps when, for any input:
//   - a plaintext is delivered that its sender's side did not Send, or that
//     was delivered before (a replay), or under another name or key;
//   - a datagram ends a working session (HasSession): its sender's (a
//     replayed Init included), or another address's unless it made a
//     session at a new address (the idle longest makes room);
//   - a counter decreases; remotes() exceeds max_remotes;
//   - a side emits a datagram that is not one of the session layer's sizes.
// libsodium's random numbers are a fixed stream here, so that a run repeats.
// With RATEM_FUZZ_SESSION_TRACE set, each operation and its outcome goes to
// stderr (to read a finding: fuzz_session -runs=1 FILE).
#include "fuzz_session.h"

#include <sodium.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include "net/identity.h"
#include "net/session.h"

namespace {

using ratem::Time;
using ratem::net::Address;
using ratem::net::Endpoint;
using ratem::net::Identity;
using ratem::net::PublicIdentity;
using ratem::net::SessionCounters;
using ratem::net::SessionOptions;
using ratem::net::Sessions;
namespace fz = ratem::fuzz_session;

// The session layer's layout (libratem/net/session.cc); Check() at start-up
// traps when it no longer matches what the initiator and responder make.
constexpr std::uint8_t kInitType = 0xF1, kResponseType = 0xF2, kCookieType = 0xF3, kDataType = 0xF4,
                       kUnknownType = 0xF5;
constexpr std::size_t kInitIndex = 4, kInitKey = 8, kInitEphemeral = 40, kInitTime = 72,
                      kInitName = 80, kInitRole = 113, kInitSigned = 114, kInitMac = 178;
constexpr std::size_t kRespIndex = 4, kRespTheirs = 8, kRespKey = 12, kRespEphemeral = 44,
                      kRespName = 76, kRespSigned = 109;
static_assert(kInitMac + 16 == ratem::net::kInitBytes);
static_assert(kRespSigned + 64 == ratem::net::kResponseBytes);
constexpr std::string_view kInitContext = "ratem init 1";
constexpr std::string_view kResponseContext = "ratem response 1";
constexpr double kWallBase = 1.8e9;  // the wall clock at virtual time 0: a date in 2027
constexpr std::size_t kOutbox = 32;  // datagrams kept per side for kDeliver
constexpr std::size_t kMaxRecords = std::size_t{1} << 15;

[[noreturn]] void Fail(const std::string& what) {
  std::fprintf(stderr, "fuzz_session: %s\n", what.c_str());
  std::abort();
}

// A fixed stream of "random" bytes for libsodium (splitmix64).
std::uint64_t rng_state = 0x5e55105f0220ULL;
std::uint64_t Next64() {
  std::uint64_t z = (rng_state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
const char* RandomName() {
  return "fuzz_session";
}
std::uint32_t Random32() {
  return static_cast<std::uint32_t>(Next64());
}
void RandomBuf(void* const out, const std::size_t size) {
  auto* b = static_cast<std::uint8_t*>(out);
  for (std::size_t i = 0; i < size; i += 8) {
    const std::uint64_t v = Next64();
    std::memcpy(b + i, &v, std::min<std::size_t>(8, size - i));
  }
}
randombytes_implementation fixed_random = {RandomName, Random32,  nullptr,
                                           nullptr,    RandomBuf, nullptr};

Identity FixedIdentity(const std::string& name, std::uint8_t seed_byte) {
  Identity id;
  id.name = name;
  std::array<std::uint8_t, 32> seed{};
  seed.fill(seed_byte);
  crypto_sign_seed_keypair(id.public_key.data(), id.secret.data(), seed.data());
  return id;
}

void Put32(std::uint8_t* out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i)
    out[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void Put64(std::uint8_t* out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i)
    out[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint64_t Get64(const std::uint8_t* in) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i)
    v = (v << 8) | in[i];
  return v;
}
std::uint64_t Fnv(std::span<const std::uint8_t> b) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (const std::uint8_t x : b)
    h = (h ^ x) * 0x100000001b3ULL;
  return h;
}

void Sign(std::uint8_t* signature, std::string_view context, std::span<const std::uint8_t> prefix,
          std::span<const std::uint8_t> bytes, const std::array<std::uint8_t, 64>& secret) {
  crypto_sign_state state;
  crypto_sign_init(&state);
  crypto_sign_update(&state, reinterpret_cast<const unsigned char*>(context.data()),
                     context.size());
  crypto_sign_update(&state, prefix.data(), prefix.size());
  crypto_sign_update(&state, bytes.data(), bytes.size());
  crypto_sign_final_create(&state, signature, nullptr, secret.data());
}

// Curve25519 points of small order, and the edges of the field.
const std::array<std::array<std::uint8_t, 32>, 7> kLowOrder = {{
    {},
    {1},
    {0xe0, 0xeb, 0x7a, 0x7c, 0x3b, 0x41, 0xb8, 0xae, 0x16, 0x56, 0xe3,
     0xfa, 0xf1, 0x9f, 0xc4, 0x6a, 0xda, 0x09, 0x8d, 0xeb, 0x9c, 0x32,
     0xb1, 0xfd, 0x86, 0x62, 0x05, 0x16, 0x5f, 0x49, 0xb8, 0x00},
    {0x5f, 0x9c, 0x95, 0xbc, 0xa3, 0x50, 0x8c, 0x24, 0xb1, 0xd0, 0xb1,
     0x55, 0x9c, 0x83, 0xef, 0x5b, 0x04, 0x44, 0x5c, 0xc4, 0x58, 0x1c,
     0x8e, 0x86, 0xd8, 0x22, 0x4e, 0xdd, 0xd0, 0x9f, 0x11, 0x57},
    {0xec, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff,
     0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff,
     0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x7f},
    {0xed, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff,
     0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff,
     0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x7f},
    {0xee, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff,
     0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff,
     0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x7f},
}};

class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  bool empty() const { return at_ >= size_; }
  std::uint8_t Byte() { return at_ < size_ ? data_[at_++] : 0; }
  std::uint32_t U32() {
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i)
      v |= std::uint32_t{Byte()} << (8 * i);
    return v;
  }
  // `n` bytes, zero-filled past the end.
  void Fill(std::uint8_t* out, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i)
      out[i] = Byte();
  }
  std::span<const std::uint8_t> Take(std::size_t n) {
    n = std::min(n, size_ - std::min(at_, size_));
    std::span<const std::uint8_t> s(data_ + at_, n);
    at_ += n;
    return s;
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t at_ = 0;
};

enum { kResponder = 0, kInitiator = 1 };

SessionOptions Options() {
  SessionOptions o;
  // Small, so that inputs reach rotation, expiry, the caps and the limits.
  o.rekey_after_s = 20.0;
  o.reject_after_s = 30.0;
  o.rekey_after_messages = 2;
  o.handshake_retry_s = 1.0;
  o.max_remotes = 2;
  o.max_queued = 4;
  o.handshake_rate_hz = 4.0;
  o.source_rate_hz = 2.0;
  o.max_sources = 2;
  return o;
}

class World {
 public:
  World()
      : ids_{FixedIdentity("laser", 0x11), FixedIdentity("sonar", 0x22)},
        anyone_(FixedIdentity("external", 0x33)),
        at_{Endpoint{Address::V4({127, 0, 0, 2}), 7500},
            Endpoint{Address::V4({127, 0, 0, 1}), 7500}},
        options_(Options()) {
    Restart(kResponder);
    Restart(kInitiator);
    SelfCheck();
  }

  void Run(const std::uint8_t* data, std::size_t size) {
    Reader in(data, size);
    for (int op = 0; op < fz::kMaxOps && !in.empty(); ++op) {
      const std::uint8_t head = in.Byte();
      const int flags = head >> 4;
      now_ += fz::StepSeconds(in.Byte());
      switch ((head & 0x0F) % fz::kOps) {
        case fz::kRaw: {
          const int to = flags & 1 ? kInitiator : kResponder;
          const Endpoint from = SourceOf(at_[1 - to], (flags >> 1) & 3);
          const std::size_t n = in.Byte();
          const std::span<const std::uint8_t> bytes = in.Take(n);
          Receive(to, from, std::vector<std::uint8_t>(bytes.begin(), bytes.end()));
          break;
        }
        case fz::kSend:
        case fz::kReply: {
          const int side = (head & 0x0F) % fz::kOps == fz::kSend ? kInitiator : kResponder;
          const Endpoint to = (flags & 3) == 3 ? Nobody(side) : at_[1 - side];
          const std::size_t n = in.Byte();
          const std::span<const std::uint8_t> payload = in.Take(n);
          std::vector<std::uint8_t> p(payload.begin(), payload.end());
          if (flags & 4) {
            p.resize(5 * n);
            for (std::size_t i = payload.size(); i < p.size(); ++i)
              p[i] = static_cast<std::uint8_t>(i);
          }
          Send(side, to, p);
          break;
        }
        case fz::kDeliver: {
          const int box = flags & 1 ? kResponder : kInitiator;
          const std::size_t age = in.Byte();
          std::vector<std::uint8_t> bytes;
          if (!outbox_[box].empty())
            bytes = outbox_[box][outbox_[box].size() - 1 - age % outbox_[box].size()].bytes;
          const int mutations = in.Byte() & 7;
          for (int m = 0; m < mutations; ++m) {
            const std::uint8_t a = in.Byte();
            const std::uint8_t b = in.Byte();
            const std::uint8_t v = in.Byte();
            const std::size_t pos = bytes.empty() ? 0 : (((a & 0x3Fu) << 8) | b) % bytes.size();
            switch (a >> 6) {
              case 0:
                if (!bytes.empty())
                  bytes[pos] ^= v;
                break;
              case 1:
                if (!bytes.empty())
                  bytes[pos] = v;
                break;
              case 2:
                bytes.resize(pos);
                break;
              default:
                bytes.push_back(v);
            }
          }
          const int to = flags & 8 ? box : 1 - box;
          Receive(to, SourceOf(at_[box], (flags >> 1) & 3), bytes);
          break;
        }
        case fz::kTick:
          if ((flags & 3) != 2)
            Tick(kResponder);
          if ((flags & 3) != 1)
            Tick(kInitiator);
          break;
        case fz::kCraftInit:
          CraftInit(SourceOf(at_[kInitiator], flags & 3), in);
          break;
        case fz::kCraftResp:
          CraftResponse(SourceOf(at_[kResponder], flags & 3), in);
          break;
        case fz::kRestart:
          if ((flags & 3) == 0) {
            const std::uint8_t b = in.Byte();
            const int side = b & 1;
            const Endpoint addresses[4] = {at_[0], at_[1], Nobody(kInitiator), Nobody(kResponder)};
            sessions_[side]->Drop(addresses[(b >> 1) & 3]);
            Check(side);
          } else if ((flags & 3) == 3) {
            RestartBoth();
          } else {
            Restart((flags & 3) == 1 ? kResponder : kInitiator);
          }
          break;
        case fz::kSkew:
          wall_offset_[flags & 1 ? kInitiator : kResponder] =
              4.0 * static_cast<std::int8_t>(in.Byte());
          break;
      }
      if (trace_)
        Trace(head);
      if (sent_[0].size() + sent_[1].size() > kMaxRecords)
        RestartBoth();
    }
  }

 private:
  struct Emitted {
    Endpoint to;
    std::vector<std::uint8_t> bytes;
  };
  struct Sent {
    std::uint64_t hash = 0;
    std::size_t size = 0;
    bool delivered = false;
  };

  void Trace(std::uint8_t head) const {
    static const char* const kNames[fz::kOps] = {
        "raw", "send", "reply", "deliver", "tick", "craft-init", "craft-resp", "restart", "skew"};
    std::fprintf(stderr, "t=%.2f %-10s flags %x", now_, kNames[(head & 0x0F) % fz::kOps],
                 head >> 4);
    for (int side : {kResponder, kInitiator}) {
      const SessionCounters& c = sessions_[side]->counters();
      std::fprintf(stderr,
                   " | %s: init %llu ans %llu done %llu ref %llu lim %llu cookie %llu unk %llu "
                   "bad %llu repl %llu exp %llu mal %llu, remotes %zu, out %02x",
                   side == kResponder ? "R" : "I",
                   static_cast<unsigned long long>(c.handshakes_initiated),
                   static_cast<unsigned long long>(c.handshakes_answered),
                   static_cast<unsigned long long>(c.handshakes_completed),
                   static_cast<unsigned long long>(c.handshakes_refused),
                   static_cast<unsigned long long>(c.handshakes_limited),
                   static_cast<unsigned long long>(c.cookies_sent),
                   static_cast<unsigned long long>(c.sealed_unknown),
                   static_cast<unsigned long long>(c.sealed_bad),
                   static_cast<unsigned long long>(c.sealed_replayed),
                   static_cast<unsigned long long>(c.sealed_expired),
                   static_cast<unsigned long long>(c.malformed), sessions_[side]->remotes(),
                   outbox_[side].empty() ? 0 : outbox_[side].back().bytes[0]);
    }
    std::fprintf(stderr, " | delivered %llu\n", static_cast<unsigned long long>(delivered_));
  }

  double Wall(int side) const { return kWallBase + now_ + wall_offset_[side]; }

  // A host that never answers, that `side` may send to.
  static Endpoint Nobody(int side) {
    return side == kInitiator ? Endpoint{Address::V4({10, 0, 0, 9}), 7500}
                              : Endpoint{*ratem::net::MakeAddress("fe80::9%2"), 7500};
  }
  static Endpoint SourceOf(const Endpoint& sender, int source) {
    switch (source) {
      case fz::kMapped: {
        std::array<std::uint8_t, 16> b{};
        b[10] = b[11] = 0xFF;
        std::memcpy(b.data() + 12, sender.address.bytes.data(), 4);
        return sender.address.is_v4() ? Endpoint{Address::V6(b), sender.port} : sender;
      }
      case fz::kOtherHost:
        return {Address::V4({10, 0, 0, 3}), 7600};
      case fz::kLinkLocal:
        return {*ratem::net::MakeAddress("fe80::1%2"), 7600};
      default:
        return sender;
    }
  }

  void Restart(int side) {
    const int other = 1 - side;
    std::vector<PublicIdentity> accepted = {{ids_[other].name, ids_[other].public_key}};
    // The responder also takes a key under any name (as the shared-key mode
    // does), which only Inits made here use.
    if (side == kResponder)
      accepted.push_back({"", anyone_.public_key});
    sessions_[side] = std::make_unique<Sessions>(
        ids_[side], std::move(accepted), options_,
        [this, side](const Endpoint& to, std::span<const std::uint8_t> b) { Emit(side, to, b); },
        [](const std::string& line) {
          if (line.empty())
            Fail("an empty log line");
        });
    last_[side] = SessionCounters{};
  }
  // Both sides anew: no session of theirs can open what was sealed before,
  // so the records of what was sent go too (the outboxes stay, to replay).
  void RestartBoth() {
    Restart(kResponder);
    Restart(kInitiator);
    sent_[0].clear();
    sent_[1].clear();
  }

  void Emit(int side, const Endpoint& to, std::span<const std::uint8_t> b) {
    const bool sized =
        b.size() >= 4 && ((b[0] == kInitType && b.size() == ratem::net::kInitBytes) ||
                          (b[0] == kResponseType && b.size() == ratem::net::kResponseBytes) ||
                          (b[0] == kCookieType && b.size() == ratem::net::kCookieBytes) ||
                          (b[0] == kUnknownType && b.size() == ratem::net::kUnknownBytes) ||
                          (b[0] == kDataType && b.size() >= ratem::net::kSealOverhead));
    if (!sized || !ratem::net::IsSessionDatagram(b))
      Fail("emitted a datagram of type " + std::to_string(b.empty() ? -1 : b[0]) + " and " +
           std::to_string(b.size()) + " bytes");
    if (side == kResponder && b[0] == kCookieType)
      std::memcpy(cookies_[ratem::net::Normalise(to)].data(), b.data() + 8, 16);
    if (side == kInitiator && b[0] == kInitType)
      init_time_ = std::max(init_time_, Get64(b.data() + kInitTime));
    outbox_[side].push_back({to, {b.begin(), b.end()}});
    if (outbox_[side].size() > kOutbox)
      outbox_[side].pop_front();
  }

  void Send(int side, const Endpoint& to, std::span<const std::uint8_t> payload) {
    std::vector<std::uint8_t> plaintext(8 + payload.size());
    Put64(plaintext.data(), ++serial_);
    std::copy(payload.begin(), payload.end(), plaintext.begin() + 8);
    sent_[side][serial_] = {Fnv(plaintext), plaintext.size(), false};
    sessions_[side]->Send(to, plaintext, now_, Wall(side));
    Check(side);
  }

  // The addresses a side may hold sessions with.
  std::array<Endpoint, 6> Addresses() const {
    return {at_[0],
            at_[1],
            Nobody(kInitiator),
            Nobody(kResponder),
            SourceOf(at_[0], fz::kOtherHost),
            SourceOf(at_[0], fz::kLinkLocal)};
  }
  // Which of Addresses() `side` has a working session with.
  unsigned Working(int side) const {
    unsigned with = 0;
    const std::array<Endpoint, 6> addresses = Addresses();
    for (std::size_t i = 0; i < addresses.size(); ++i)
      with |= sessions_[side]->HasSession(addresses[i], now_) ? 1u << i : 0u;
    return with;
  }

  void Receive(int side, const Endpoint& from, const std::vector<std::uint8_t>& bytes) {
    Sessions& s = *sessions_[side];
    const unsigned working = Working(side);
    const std::size_t remotes = s.remotes();
    const std::uint64_t answered = s.counters().handshakes_answered;
    sent_in_delivery_ = false;
    const bool taken = s.Receive(from, bytes, now_, Wall(side),
                                 [&](const Sessions::Opened& o) { Delivered(side, o); });
    if (taken != ratem::net::IsSessionDatagram(bytes))
      Fail("Receive said " + std::to_string(taken) + " for a datagram that is " +
           (taken ? "not " : "") + "the session layer's");
    Check(side);
    // No datagram displaces a working session: not its sender's (a replayed
    // Init included), and another address's only when it made a session at
    // a new address (the idle longest makes room). A delivery that sends may.
    if (sent_in_delivery_)
      return;
    const bool made = s.counters().handshakes_answered > answered;
    if (!made && s.remotes() > remotes)
      Fail("a datagram from " + ratem::net::Text(from) + " that made no session added a remote");
    const unsigned lost = working & ~Working(side);
    const std::array<Endpoint, 6> addresses = Addresses();
    for (std::size_t i = 0; i < addresses.size(); ++i) {
      if (!(lost & (1u << i)))
        continue;
      if (ratem::net::Normalise(addresses[i]) == ratem::net::Normalise(from) || !made)
        Fail("a datagram (type " + std::to_string(bytes.empty() ? -1 : bytes[0]) + ", " +
             std::to_string(bytes.size()) + " bytes) from " + ratem::net::Text(from) +
             " ended the working session with " + ratem::net::Text(addresses[i]));
    }
  }

  void Delivered(int side, const Sessions::Opened& o) {
    const Identity& sender = ids_[1 - side];
    if (o.name != sender.name || o.key != sender.public_key)
      Fail("delivered under the name \"" + o.name + "\" and key " + ratem::net::ShortKey(o.key));
    if (o.plaintext.size() < 8)
      Fail("delivered " + std::to_string(o.plaintext.size()) + " bytes nobody sent");
    const std::uint64_t serial = Get64(o.plaintext.data());
    auto it = sent_[1 - side].find(serial);
    if (it == sent_[1 - side].end() || it->second.size != o.plaintext.size() ||
        it->second.hash != Fnv(o.plaintext))
      Fail("delivered a plaintext (serial " + std::to_string(serial) + ", " +
           std::to_string(o.plaintext.size()) + " bytes) the " +
           (side == kResponder ? "initiator" : "responder") + " did not send");
    if (it->second.delivered)
      Fail("delivered plaintext " + std::to_string(serial) + " twice");
    it->second.delivered = true;
    ++delivered_;
    // A delivery that sends (a daemon answers a peer from its handler): to
    // the sender, or (bit 6) to a new address, which may evict the sender's.
    if (o.plaintext.size() > 8 && (o.plaintext[8] & 0x80)) {
      const std::uint8_t answer[3] = {1, 2, 3};
      const Endpoint to = o.plaintext[8] & 0x40 ? Nobody(side) : o.from;
      sent_in_delivery_ = true;
      Send(side, to, answer);
    }
  }

  void Tick(int side) {
    sessions_[side]->Tick(now_, Wall(side));
    Check(side);
  }

  void Check(int side) {
    const Sessions& s = *sessions_[side];
    const SessionCounters& c = s.counters();
    static_assert(sizeof(SessionCounters) % sizeof(std::uint64_t) == 0);
    constexpr std::size_t kFields = sizeof(SessionCounters) / sizeof(std::uint64_t);
    std::array<std::uint64_t, kFields> now_fields{}, last_fields{};
    std::memcpy(now_fields.data(), &c, sizeof c);
    std::memcpy(last_fields.data(), &last_[side], sizeof c);
    for (std::size_t i = 0; i < kFields; ++i) {
      if (now_fields[i] < last_fields[i])
        Fail("counter " + std::to_string(i) + " of SessionCounters went from " +
             std::to_string(last_fields[i]) + " to " + std::to_string(now_fields[i]));
    }
    last_[side] = c;
    if (s.remotes() > options_.max_remotes)
      Fail(std::to_string(s.remotes()) + " remotes, more than max_remotes");
    if (s.sessions_active(now_) > s.remotes())
      Fail("more active sessions than remotes");
    if (static_cast<std::size_t>(__builtin_popcount(Working(side))) > s.sessions_active(now_))
      Fail("HasSession for more addresses than sessions_active counts");
  }

  // The initiator's newest Init, or none.
  const std::vector<std::uint8_t>* NewestInit() const {
    for (auto it = outbox_[kInitiator].rbegin(); it != outbox_[kInitiator].rend(); ++it) {
      if (it->bytes[0] == kInitType)
        return &it->bytes;
    }
    return nullptr;
  }

  // An ephemeral key, by the choice `how`: 0 `keep`, 1 the public key of a
  // scalar (one input byte, repeated), 2 a point of small order, 3 32 input
  // bytes.
  static void Ephemeral(std::uint8_t* out, int how, Reader& in) {
    switch (how) {
      case 1: {
        std::array<std::uint8_t, 32> scalar{};
        scalar.fill(static_cast<std::uint8_t>(in.Byte() | 1));
        crypto_scalarmult_base(out, scalar.data());
        break;
      }
      case 2:
        std::memcpy(out, kLowOrder[in.Byte() % kLowOrder.size()].data(), 32);
        break;
      case 3:
        in.Fill(out, 32);
        break;
      default:
        break;
    }
  }

  // An Init signed here. Choices, first byte:
  //   bit 0     start from the initiator's newest Init (else from scratch)
  //   bit 1     the index: 4 input bytes (else the start's)
  //   bits 2-3  the ephemeral key (Ephemeral; 0: the start's)
  //   bits 4-5  the time: 0 later than any Init yet, near the responder's
  //             wall clock; 1 the start's; 2 the responder's wall clock +
  //             int8 x 4 s; 3 8 input bytes
  //   bit 6     the name: an input byte n, then for n < 192 "n" and n % 32
  //             in decimal, else 33 input bytes (else the initiator's name)
  //   bit 7     the MAC: 16 input bytes (else the MAC of the cookie the
  //             responder last sent to the source, or zeros)
  // second byte:
  //   bits 0-1  the key field and the signer: 0 the initiator; 1 the key the
  //             responder takes under any name; 2 the initiator's key, signed
  //             by the responder; 3 the responder (whose key it refuses)
  //   bit 2     the role: an input byte (else peer)
  //   bit 3     a byte of the signature flipped (an input byte: where)
  void CraftInit(const Endpoint& from, Reader& in) {
    const std::uint8_t c = in.Byte();
    const std::uint8_t d = in.Byte();
    std::array<std::uint8_t, ratem::net::kInitBytes> b{};
    const std::vector<std::uint8_t>* newest = NewestInit();
    if ((c & 1) && newest != nullptr) {
      std::memcpy(b.data(), newest->data(), b.size());
    } else {
      b[0] = kInitType;
      b[1] = 'R';
      b[2] = 'T';
      b[3] = 1;
      Put32(b.data() + kInitIndex, 1);
      std::array<std::uint8_t, 32> scalar{};
      scalar.fill(0x33);
      crypto_scalarmult_base(b.data() + kInitEphemeral, scalar.data());
      b[kInitName] = static_cast<std::uint8_t>(ids_[kInitiator].name.size());
      std::memcpy(b.data() + kInitName + 1, ids_[kInitiator].name.data(),
                  ids_[kInitiator].name.size());
    }
    if (c & 2)
      Put32(b.data() + kInitIndex, in.U32());
    Ephemeral(b.data() + kInitEphemeral, (c >> 2) & 3, in);
    switch ((c >> 4) & 3) {
      case 0:
        init_time_ = std::max(init_time_ + 1, static_cast<std::uint64_t>(Wall(kResponder) * 1e9));
        Put64(b.data() + kInitTime, init_time_);
        break;
      case 1:
        if (newest == nullptr || !(c & 1))
          Put64(b.data() + kInitTime, static_cast<std::uint64_t>(Wall(kResponder) * 1e9));
        break;
      case 2:
        Put64(b.data() + kInitTime,
              static_cast<std::uint64_t>(
                  (Wall(kResponder) + 4.0 * static_cast<std::int8_t>(in.Byte())) * 1e9));
        break;
      default:
        in.Fill(b.data() + kInitTime, 8);
    }
    if (c & 64) {
      const std::uint8_t n = in.Byte();
      if (n < 192) {
        const std::string name = "n" + std::to_string(n % 32);
        std::memset(b.data() + kInitName, 0, 33);
        b[kInitName] = static_cast<std::uint8_t>(name.size());
        std::memcpy(b.data() + kInitName + 1, name.data(), name.size());
      } else {
        in.Fill(b.data() + kInitName, 33);
      }
    }
    const Identity& key = (d & 3) == 1 ? anyone_ : ids_[(d & 3) == 3 ? kResponder : kInitiator];
    const Identity& signer = (d & 3) == 1 ? anyone_ : ids_[d & 2 ? kResponder : kInitiator];
    std::memcpy(b.data() + kInitKey, key.public_key.data(), 32);
    b[kInitRole] = d & 4 ? in.Byte() : static_cast<std::uint8_t>(ratem::net::SessionRole::kPeer);
    Sign(b.data() + kInitSigned, kInitContext, {},
         std::span<const std::uint8_t>(b.data(), kInitSigned), signer.secret);
    if (d & 8)
      b[kInitSigned + in.Byte() % 64] ^= 0x40;
    if (c & 128) {
      in.Fill(b.data() + kInitMac, 16);
    } else if (auto it = cookies_.find(ratem::net::Normalise(from)); it != cookies_.end()) {
      crypto_generichash(b.data() + kInitMac, 16, b.data(), kInitMac, it->second.data(), 16);
    } else {
      std::memset(b.data() + kInitMac, 0, 16);
    }
    Receive(kResponder, from, {b.begin(), b.end()});
  }

  // A Response signed here with the responder's secret, over the
  // initiator's newest Init (zeros when it made none). Choices, one byte:
  //   bit 0     the responder's index: 4 input bytes (else a count)
  //   bit 1     the initiator's index: 4 input bytes (else the Init's)
  //   bits 2-3  the ephemeral key (Ephemeral; 0: of a fixed scalar)
  //   bit 4     the name: 33 input bytes (else the responder's)
  //   bit 5     the key field: the initiator's key (else the responder's)
  //   bit 6     signed over another Init (the newest, a byte flipped)
  //   bit 7     a byte of the signature flipped (an input byte: where)
  void CraftResponse(const Endpoint& from, Reader& in) {
    const std::uint8_t c = in.Byte();
    std::array<std::uint8_t, ratem::net::kInitBytes> init{};
    if (const std::vector<std::uint8_t>* newest = NewestInit())
      std::memcpy(init.data(), newest->data(), init.size());
    std::array<std::uint8_t, ratem::net::kResponseBytes> b{};
    b[0] = kResponseType;
    b[1] = 'R';
    b[2] = 'T';
    b[3] = 1;
    Put32(b.data() + kRespIndex, c & 1 ? in.U32() : ++crafted_index_);
    if (c & 2)
      Put32(b.data() + kRespTheirs, in.U32());
    else
      std::memcpy(b.data() + kRespTheirs, init.data() + kInitIndex, 4);
    std::memcpy(b.data() + kRespKey, ids_[c & 32 ? kInitiator : kResponder].public_key.data(), 32);
    std::array<std::uint8_t, 32> scalar{};
    scalar.fill(0x44);
    crypto_scalarmult_base(b.data() + kRespEphemeral, scalar.data());
    Ephemeral(b.data() + kRespEphemeral, (c >> 2) & 3, in);
    if (c & 16) {
      in.Fill(b.data() + kRespName, 33);
    } else {
      b[kRespName] = static_cast<std::uint8_t>(ids_[kResponder].name.size());
      std::memcpy(b.data() + kRespName + 1, ids_[kResponder].name.data(),
                  ids_[kResponder].name.size());
    }
    if (c & 64)
      init[kInitTime] ^= 1;
    std::array<std::uint8_t, 32> hash{};
    crypto_generichash(hash.data(), hash.size(), init.data(), kInitSigned, nullptr, 0);
    Sign(b.data() + kRespSigned, kResponseContext, hash,
         std::span<const std::uint8_t>(b.data(), kRespSigned), ids_[kResponder].secret);
    if (c & 128)
      b[kRespSigned + in.Byte() % 64] ^= 0x40;
    Receive(kInitiator, from, {b.begin(), b.end()});
  }

  // The layout above against what the sides make: an Init made here from
  // the initiator's own fields is the initiator's Init, byte for byte
  // (Ed25519 signatures are deterministic), and the responder answers it.
  void SelfCheck() {
    const std::uint8_t hello[1] = {0};
    Send(kInitiator, at_[kResponder], hello);
    const std::vector<std::uint8_t>* init = NewestInit();
    if (init == nullptr || init->size() != ratem::net::kInitBytes)
      Fail("self-check: the initiator made no Init");
    std::array<std::uint8_t, ratem::net::kInitBytes> again{};
    std::memcpy(again.data(), init->data(), again.size());
    Sign(again.data() + kInitSigned, kInitContext, {},
         std::span<const std::uint8_t>(again.data(), kInitSigned), ids_[kInitiator].secret);
    if (std::memcmp(again.data(), init->data(), again.size()) != 0 ||
        std::memcmp(init->data() + kInitKey, ids_[kInitiator].public_key.data(), 32) != 0 ||
        (*init)[kInitName] != ids_[kInitiator].name.size())
      Fail("self-check: the Init layout of session.cc changed; update fuzz_session.cc");
    Receive(kResponder, at_[kInitiator], *init);
    const Emitted& answer = outbox_[kResponder].back();
    if (answer.bytes[0] != kResponseType ||
        std::memcmp(answer.bytes.data() + kRespTheirs, init->data() + kInitIndex, 4) != 0 ||
        std::memcmp(answer.bytes.data() + kRespKey, ids_[kResponder].public_key.data(), 32) != 0)
      Fail("self-check: the Response layout of session.cc changed; update fuzz_session.cc");
    std::array<std::uint8_t, 32> hash{};
    crypto_generichash(hash.data(), hash.size(), init->data(), kInitSigned, nullptr, 0);
    std::array<std::uint8_t, 64> signature{};
    Sign(signature.data(), kResponseContext, hash,
         std::span<const std::uint8_t>(answer.bytes.data(), kRespSigned), ids_[kResponder].secret);
    if (std::memcmp(signature.data(), answer.bytes.data() + kRespSigned, 64) != 0)
      Fail("self-check: the Response signature of session.cc changed; update fuzz_session.cc");
    RestartBoth();
    outbox_[0].clear();
    outbox_[1].clear();
    cookies_.clear();
    init_time_ = 0;
  }

  Identity ids_[2];
  Identity anyone_;  // the responder takes its key under any name
  Endpoint at_[2];
  SessionOptions options_;
  std::unique_ptr<Sessions> sessions_[2];
  SessionCounters last_[2];
  std::deque<Emitted> outbox_[2];
  std::unordered_map<std::uint64_t, Sent> sent_[2];           // by serial: what each side sent
  std::map<Endpoint, std::array<std::uint8_t, 16>> cookies_;  // the responder's last, per address
  double wall_offset_[2] = {0.0, 0.0};
  Time now_ = 1.0;
  std::uint64_t serial_ = 0;
  std::uint64_t init_time_ = 0;  // the greatest Init time yet, the initiator's or made here
  std::uint32_t crafted_index_ = 0x5e550000;
  std::uint64_t delivered_ = 0;
  bool sent_in_delivery_ = false;
  const bool trace_ = std::getenv("RATEM_FUZZ_SESSION_TRACE") != nullptr;
};

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  // Before sodium_init (the first Sessions calls it).
  randombytes_set_implementation(&fixed_random);
  if (sodium_init() < 0)
    Fail("libsodium cannot be initialised");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // One pair for the whole run, as a daemon keeps its ports' Sessions:
  // datagrams from the fuzzer meet the state earlier ones left.
  static World world;
  world.Run(data, size);
  return 0;
}
