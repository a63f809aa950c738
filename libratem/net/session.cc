#include "net/session.h"

#include <sodium.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "common/enum_names.h"
#include "common/names.h"

namespace ratem::net {
namespace {

constexpr std::uint8_t kInit = 0xF1;
constexpr std::uint8_t kResponse = 0xF2;
constexpr std::uint8_t kCookie = 0xF3;
constexpr std::uint8_t kData = 0xF4;
constexpr std::uint8_t kUnknown = 0xF5;
constexpr std::uint8_t kSessionVersion = 1;
constexpr std::size_t kHeader = 16;  // a Data datagram's: type, "RT", version, index, counter
constexpr std::size_t kTag = crypto_aead_chacha20poly1305_ietf_ABYTES;
static_assert(kSealOverhead == kHeader + kTag);

// Init layout.
constexpr std::size_t kInitIndex = 4, kInitKey = 8, kInitEphemeral = 40, kInitTime = 72,
                      kInitName = 80, kInitRole = 113, kInitSigned = 114, kInitMac = 178;
// Response layout.
constexpr std::size_t kRespIndex = 4, kRespTheirs = 8, kRespKey = 12, kRespEphemeral = 44,
                      kRespName = 76, kRespSigned = 109;
static_assert(kInitMac + 16 == kInitBytes);
static_assert(kRespSigned + crypto_sign_BYTES == kResponseBytes);

constexpr Duration kCookiePeriod = 120.0;
constexpr Duration kQueueAge = 2.0;  // a held datagram older than this is dropped, not sent late

constexpr std::string_view kInitContext = "ratem init 1";
constexpr std::string_view kResponseContext = "ratem response 1";
constexpr std::string_view kKeysContext = "ratem session 1";

void Header(std::uint8_t* out, std::uint8_t type) {
  out[0] = type;
  out[1] = 'R';
  out[2] = 'T';
  out[3] = kSessionVersion;
}

void Put32(std::uint8_t* out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i)
    out[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void Put64(std::uint8_t* out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i)
    out[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint32_t Get32(const std::uint8_t* in) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i)
    v = (v << 8) | in[i];
  return v;
}
std::uint64_t Get64(const std::uint8_t* in) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i)
    v = (v << 8) | in[i];
  return v;
}

// A name field: a length byte, then 32 bytes (zero padded).
void PutName(std::uint8_t* out, std::string_view name) {
  out[0] = static_cast<std::uint8_t>(name.size());
  std::memset(out + 1, 0, 32);
  std::memcpy(out + 1, name.data(), name.size());
}
std::optional<std::string> GetName(const std::uint8_t* in) {
  const std::size_t n = in[0];
  if (n == 0 || n > 32)
    return std::nullopt;
  std::string name(reinterpret_cast<const char*>(in + 1), n);
  if (!IsValidModalityName(name))
    return std::nullopt;
  for (std::size_t i = n; i < 32; ++i) {
    if (in[1 + i] != 0)
      return std::nullopt;
  }
  return name;
}

// The signing state over context || prefix || bytes, what Sign signs and
// Verify checks.
crypto_sign_state Signed(std::string_view context, std::span<const std::uint8_t> prefix,
                         std::span<const std::uint8_t> bytes) {
  crypto_sign_state state;
  crypto_sign_init(&state);
  crypto_sign_update(&state, reinterpret_cast<const unsigned char*>(context.data()),
                     context.size());
  crypto_sign_update(&state, prefix.data(), prefix.size());
  crypto_sign_update(&state, bytes.data(), bytes.size());
  return state;
}
void Sign(std::uint8_t* signature, std::string_view context, std::span<const std::uint8_t> prefix,
          std::span<const std::uint8_t> bytes, const std::array<std::uint8_t, 64>& secret) {
  crypto_sign_state state = Signed(context, prefix, bytes);
  crypto_sign_final_create(&state, signature, nullptr, secret.data());
}
bool Verify(const std::uint8_t* signature, std::string_view context,
            std::span<const std::uint8_t> prefix, std::span<const std::uint8_t> bytes,
            const PublicKey& key) {
  crypto_sign_state state = Signed(context, prefix, bytes);
  return crypto_sign_final_verify(&state, const_cast<std::uint8_t*>(signature), key.data()) == 0;
}

// The hash of an Init's signed part: what a Response signs and the keys mix.
std::array<std::uint8_t, 32> InitHash(const std::uint8_t* init) {
  std::array<std::uint8_t, 32> h{};
  crypto_generichash(h.data(), h.size(), init, kInitSigned, nullptr, 0);
  return h;
}

// The two direction keys: initiator to responder, then back.
bool DeriveKeys(const std::uint8_t* our_secret, const std::uint8_t* their_public,
                const std::uint8_t* init, const std::uint8_t* response,
                std::array<std::uint8_t, 32>& to_responder,
                std::array<std::uint8_t, 32>& to_initiator) {
  std::array<std::uint8_t, 32> shared{};
  if (crypto_scalarmult(shared.data(), our_secret, their_public) != 0)
    return false;  // a low-order point
  crypto_generichash_state state;
  std::array<std::uint8_t, 64> out{};
  crypto_generichash_init(&state, shared.data(), shared.size(), out.size());
  crypto_generichash_update(&state, reinterpret_cast<const unsigned char*>(kKeysContext.data()),
                            kKeysContext.size());
  crypto_generichash_update(&state, init, kInitSigned);
  crypto_generichash_update(&state, response, kRespSigned);
  crypto_generichash_final(&state, out.data(), out.size());
  std::memcpy(to_responder.data(), out.data(), 32);
  std::memcpy(to_initiator.data(), out.data() + 32, 32);
  sodium_memzero(shared.data(), shared.size());
  sodium_memzero(out.data(), out.size());
  return true;
}

std::array<std::uint8_t, 16> Mac16(const std::uint8_t* key, std::size_t key_size,
                                   const std::uint8_t* data, std::size_t size) {
  std::array<std::uint8_t, 16> mac{};
  crypto_generichash(mac.data(), mac.size(), data, size, key, key_size);
  return mac;
}

}  // namespace

bool IsSessionDatagram(std::span<const std::uint8_t> bytes) {
  return bytes.size() >= 4 && bytes[0] >= kInit && bytes[0] <= kUnknown && bytes[1] == 'R' &&
         bytes[2] == 'T';
}

const char* SessionRoleName(SessionRole role) {
  using enum SessionRole;
  static constexpr EnumName<SessionRole> kNames[] = {
      {kPeer, "peer"}, {kSensor, "sensor"}, {kResults, "results"}};
  return NameIn(kNames, role);
}

SessionOptions PortSessionOptions(SessionOptions base, SessionRole role, Duration heartbeat,
                                  std::size_t max_remotes) {
  base.role = role;
  base.handshake_retry_s = std::min(1.0, heartbeat);
  base.source_rate_hz = std::max(5.0, 3.0 / base.handshake_retry_s);
  base.max_remotes = max_remotes;
  return base;
}

void SessionOptions::Validate() const {
  const auto positive = [](double v, const char* what) {
    if (!(v > 0.0) || !std::isfinite(v))
      throw std::invalid_argument(std::string("session ") + what + " must be positive");
  };
  positive(rekey_after_s, "rekey_after_s");
  positive(reject_after_s, "reject_after_s");
  positive(handshake_retry_s, "handshake_retry_s");
  positive(max_clock_skew_s, "max_clock_skew_s");
  positive(handshake_rate_hz, "handshake_rate_hz");
  positive(source_rate_hz, "source_rate_hz");
  if (!(reject_after_s > rekey_after_s))
    throw std::invalid_argument("session reject_after_s must exceed rekey_after_s");
  if (rekey_after_messages < 1)
    throw std::invalid_argument("session rekey_after_messages must be at least 1");
  if (max_remotes < 1 || max_queued < 1 || max_sources < 1)
    throw std::invalid_argument("session caps must be at least 1");
}

Sessions::Sessions(Identity self, std::vector<PublicIdentity> accepted,
                   const SessionOptions& options, Emit emit, Log log)
    : self_(std::move(self)),
      accepted_(std::move(accepted)),
      options_(options),
      emit_(std::move(emit)),
      log_(std::move(log)),
      source_limit_(options.source_rate_hz, options.max_sources) {
  EnsureSodium();
  options_.Validate();
  if (!IsValidModalityName(self_.name))
    throw std::invalid_argument("identity name \"" + self_.name + "\" is not a modality name");
  tokens_ = options_.handshake_rate_hz;
  randombytes_buf(cookie_secret_.data(), cookie_secret_.size());
  randombytes_buf(previous_cookie_secret_.data(), previous_cookie_secret_.size());
  buffer_.reserve(1500);
  plain_.reserve(1500);
}

const PublicIdentity* Sessions::Accepts(const PublicKey& key, std::string_view name) const {
  for (const PublicIdentity& a : accepted_) {
    if (sodium_memcmp(a.public_key.data(), key.data(), key.size()) == 0 &&
        (a.name.empty() || a.name == name))
      return &a;
  }
  return nullptr;
}

void Sessions::Note(const char* reason, const std::string& line, Time now) {
  if (!log_)
    return;
  LogLimit& limit = log_limits_.try_emplace(reason, 10.0).first->second;
  std::uint64_t held = 0;
  if (!limit.Allow(now, &held))
    return;
  log_(held > 0 ? line + " (and " + std::to_string(held) + " more like it)" : line);
}

bool Sessions::RetryDue(Time since, Time now) const {
  // A tick a hair early (a timer re-armed at a fixed rate, rounding) still
  // counts: else a retry every heartbeat would go every other one.
  const Duration slack = std::min(1e-3, options_.handshake_retry_s / 10);
  return now - since >= options_.handshake_retry_s - slack;
}

std::uint32_t Sessions::NewIndex() {
  for (;;) {
    const std::uint32_t i = randombytes_random();
    if (i != 0 && indices_.find(i) == indices_.end())
      return i;
  }
}

Sessions::Remote& Sessions::RemoteFor(const Endpoint& at, Time now) {
  auto it = remotes_.find(at);
  if (it == remotes_.end()) {
    if (remotes_.size() >= options_.max_remotes) {
      auto idle = std::min_element(
          remotes_.begin(), remotes_.end(),
          [](const auto& x, const auto& y) { return x.second.last_active < y.second.last_active; });
      for (const Session& s : idle->second.sessions)
        indices_.erase(s.local_index);
      if (idle->second.pending)
        indices_.erase(idle->second.pending->local_index);
      counters_.queue_dropped += idle->second.queue.size();
      remotes_.erase(idle);
      ++counters_.remotes_evicted;
    }
    it = remotes_.emplace(at, Remote{}).first;
  }
  it->second.last_active = now;
  return it->second;
}

bool Sessions::TakeHandshakeToken(Time now) {
  tokens_ = std::min(options_.handshake_rate_hz,
                     tokens_ + std::max(0.0, now - tokens_time_) * options_.handshake_rate_hz);
  tokens_time_ = now;
  if (tokens_ < 1.0)
    return false;
  tokens_ -= 1.0;
  return true;
}

std::array<std::uint8_t, 16> Sessions::CookieFor(const Endpoint& from, Time now, bool previous) {
  if (cookie_secret_time_ == -1e300) {
    cookie_secret_time_ = now;
  } else if (now - cookie_secret_time_ >= kCookiePeriod) {
    previous_cookie_secret_ = cookie_secret_;
    randombytes_buf(cookie_secret_.data(), cookie_secret_.size());
    cookie_secret_time_ = now;
  }
  std::array<std::uint8_t, 19> who{};
  std::memcpy(who.data(), from.address.bytes.data(), 16);
  who[16] = static_cast<std::uint8_t>(from.port);
  who[17] = static_cast<std::uint8_t>(from.port >> 8);
  who[18] = from.address.v6 ? 1 : 0;
  const auto& secret = previous ? previous_cookie_secret_ : cookie_secret_;
  return Mac16(secret.data(), secret.size(), who.data(), who.size());
}

Sessions::Session* Sessions::Current(Remote& r, Time now) {
  Session* best = nullptr;
  for (Session& s : r.sessions) {
    if (!s.confirmed || now - s.created >= options_.reject_after_s ||
        s.sent >= std::numeric_limits<std::uint64_t>::max() - 1)
      continue;
    if (best == nullptr || s.created > best->created)
      best = &s;
  }
  return best;
}

void Sessions::AddSession(Remote& r, Session s) {
  if (r.sessions.size() >= kSessionsPerRemote) {
    // Make room: the oldest unconfirmed first; never the newest confirmed.
    auto victim = r.sessions.end();
    for (auto it = r.sessions.begin(); it != r.sessions.end(); ++it) {
      if (!it->confirmed && (victim == r.sessions.end() || it->created < victim->created))
        victim = it;
    }
    if (victim == r.sessions.end()) {
      auto newest = r.sessions.begin();
      for (auto it = r.sessions.begin(); it != r.sessions.end(); ++it) {
        if (it->created > newest->created)
          newest = it;
      }
      for (auto it = r.sessions.begin(); it != r.sessions.end(); ++it) {
        if (it != newest && (victim == r.sessions.end() || it->created < victim->created))
          victim = it;
      }
    }
    indices_.erase(victim->local_index);
    sodium_memzero(victim->send_key.data(), 32);
    sodium_memzero(victim->receive_key.data(), 32);
    r.sessions.erase(victim);
  }
  r.sessions.push_back(std::move(s));
}

void Sessions::Send(const Endpoint& to_given, std::span<const std::uint8_t> plaintext, Time now,
                    double wall) {
  const Endpoint to = Normalise(to_given);
  Remote& r = RemoteFor(to, now);
  Session* s = Current(r, now);
  if (s != nullptr && !r.queue.empty()) {
    // What waited goes first, in order.
    Flush(to, r, now);
    s = Current(r, now);
  }
  if (s != nullptr) {
    Seal(to, *s, plaintext);
    const Duration age = now - s->created;
    const bool due =
        s->initiator ? (age >= options_.rekey_after_s || s->sent >= options_.rekey_after_messages)
                     : age >= options_.rekey_after_s + 2 * options_.handshake_retry_s;
    if (due && (!r.pending || RetryDue(r.pending->sent, now)))
      StartHandshake(to, r, now, wall);
    return;
  }
  if (r.queue.size() >= options_.max_queued) {
    r.queue.pop_front();
    ++counters_.queue_dropped;
  }
  r.queue.push_back({std::vector<std::uint8_t>(plaintext.begin(), plaintext.end()), now});
  if (!r.pending || RetryDue(r.pending->sent, now))
    StartHandshake(to, r, now, wall);
}

void Sessions::Seal(const Endpoint& to, Session& s, std::span<const std::uint8_t> plaintext) {
  buffer_.resize(kHeader + plaintext.size() + kTag);
  std::uint8_t* b = buffer_.data();
  Header(b, kData);
  Put32(b + 4, s.remote_index);
  const std::uint64_t counter = ++s.sent;
  Put64(b + 8, counter);
  std::array<std::uint8_t, 12> nonce{};
  Put64(nonce.data() + 4, counter);
  unsigned long long n = 0;
  crypto_aead_chacha20poly1305_ietf_encrypt(b + kHeader, &n, plaintext.data(), plaintext.size(), b,
                                            kHeader, nullptr, nonce.data(), s.send_key.data());
  emit_(to, std::span<const std::uint8_t>(b, kHeader + n));
}

void Sessions::StartHandshake(const Endpoint& to, Remote& r, Time now, double wall) {
  if (r.pending) {
    indices_.erase(r.pending->local_index);
    sodium_memzero(r.pending->ephemeral_secret.data(), 32);
  }
  Pending p;
  p.local_index = NewIndex();
  p.sent = now;
  randombytes_buf(p.ephemeral_secret.data(), p.ephemeral_secret.size());
  std::uint8_t* b = p.init.data();
  Header(b, kInit);
  Put32(b + kInitIndex, p.local_index);
  std::memcpy(b + kInitKey, self_.public_key.data(), 32);
  crypto_scalarmult_base(b + kInitEphemeral, p.ephemeral_secret.data());
  const double ns = std::max(0.0, wall) * 1e9;
  Put64(b + kInitTime, ns >= 1.8e19 ? std::uint64_t{0} : static_cast<std::uint64_t>(ns));
  PutName(b + kInitName, self_.name);
  b[kInitRole] = static_cast<std::uint8_t>(options_.role);
  Sign(b + kInitSigned, kInitContext, {}, std::span<const std::uint8_t>(b, kInitSigned),
       self_.secret);
  if (r.cookie && now - r.cookie_time < kCookiePeriod) {
    const auto mac = Mac16(r.cookie->data(), r.cookie->size(), b, kInitMac);
    std::memcpy(b + kInitMac, mac.data(), mac.size());
  } else {
    std::memset(b + kInitMac, 0, 16);
  }
  indices_[p.local_index] = to;
  ++counters_.handshakes_initiated;
  emit_(to, std::span<const std::uint8_t>(p.init.data(), p.init.size()));
  r.pending = p;
}

bool Sessions::Receive(const Endpoint& from_given, std::span<const std::uint8_t> bytes, Time now,
                       double wall, const Deliver& deliver) {
  if (!IsSessionDatagram(bytes))
    return false;
  const Endpoint from = Normalise(from_given);
  if (bytes[3] != kSessionVersion) {
    ++counters_.malformed;
    return true;
  }
  if (bytes[0] == kData) {
    OnData(from, bytes, now, deliver);
    return true;
  }
  // The handshake types by their number less kInit (IsSessionDatagram bounds
  // it), each with the one size it has.
  struct Handshake {
    void (Sessions::*on)(const Endpoint&, std::span<const std::uint8_t>, Time, double);
    std::size_t bytes;
  };
  static constexpr std::array<Handshake, kUnknown - kInit + 1> kHandshakes = {{
      {&Sessions::OnInit, kInitBytes},
      {&Sessions::OnResponse, kResponseBytes},
      {&Sessions::OnCookie, kCookieBytes},
      {nullptr, 0},  // kData
      {&Sessions::OnUnknown, kUnknownBytes},
  }};
  static_assert(kResponse == kInit + 1 && kCookie == kInit + 2 && kData == kInit + 3);
  const Handshake& handshake = kHandshakes[bytes[0] - kInit];
  if (bytes.size() != handshake.bytes) {
    ++counters_.malformed;
    return true;
  }
  (this->*handshake.on)(from, bytes, now, wall);
  return true;
}

void Sessions::OnInit(const Endpoint& from, std::span<const std::uint8_t> bytes, Time now,
                      double wall) {
  const std::uint8_t* b = bytes.data();
  const std::string who = Text(from);
  if (b[kInitRole] != static_cast<std::uint8_t>(options_.role)) {
    ++counters_.handshakes_refused;
    Note("role",
         "handshake from " + who + " refused: it is for another port than the " +
             SessionRoleName(options_.role) + " port",
         now);
    return;
  }
  const std::optional<std::string> name = GetName(b + kInitName);
  PublicKey key{};
  std::memcpy(key.data(), b + kInitKey, 32);
  const PublicIdentity* accepted = name ? Accepts(key, *name) : nullptr;
  if (accepted == nullptr) {
    ++counters_.handshakes_refused;
    Note("key",
         "handshake from " + who + " refused: key " + ShortKey(key) + " as \"" +
             name.value_or("?") + "\" is not accepted on the " + SessionRoleName(options_.role) +
             " port",
         now);
    return;
  }
  // The time first, before anything costly: a replayed or stale Init (its
  // signature not yet checked) spends neither a token nor a signature check.
  const std::uint64_t t = Get64(b + kInitTime);
  const double skew = static_cast<double>(t) / 1e9 - wall;
  if (!(std::abs(skew) <= options_.max_clock_skew_s)) {
    ++counters_.handshakes_refused;
    Note("clock",
         "handshake from " + who + " (\"" + *name + "\") refused: its clock is " +
             std::to_string(static_cast<long long>(skew)) + " s from ours (more than " +
             std::to_string(static_cast<long long>(options_.max_clock_skew_s)) + " s)",
         now);
    return;
  }
  const auto seen = init_times_.find({key, *name});
  if (seen != init_times_.end() && t <= seen->second) {
    ++counters_.handshakes_refused;
    Note("replayed", "handshake from " + who + " (\"" + *name + "\") refused: replayed or older",
         now);
    return;
  }
  // Under load (half the handshake budget spent), only an Init that carries
  // the cookie of its source address is checked; others get the cookie.
  tokens_ = std::min(options_.handshake_rate_hz,
                     tokens_ + std::max(0.0, now - tokens_time_) * options_.handshake_rate_hz);
  tokens_time_ = now;
  if (tokens_ < options_.handshake_rate_hz / 2) {
    const auto expect = CookieFor(from, now);
    const auto expect_old = CookieFor(from, now, true);
    const auto mac = Mac16(expect.data(), expect.size(), b, kInitMac);
    const auto mac_old = Mac16(expect_old.data(), expect_old.size(), b, kInitMac);
    if (sodium_memcmp(mac.data(), b + kInitMac, 16) != 0 &&
        sodium_memcmp(mac_old.data(), b + kInitMac, 16) != 0) {
      ++counters_.handshakes_limited;
      std::array<std::uint8_t, kCookieBytes> reply{};
      Header(reply.data(), kCookie);
      std::memcpy(reply.data() + 4, b + kInitIndex, 4);
      std::memcpy(reply.data() + 8, expect.data(), 16);
      ++counters_.cookies_sent;
      emit_(from, reply);
      return;
    }
  }
  if (!source_limit_.Allow(from.address, now) || !TakeHandshakeToken(now)) {
    ++counters_.handshakes_limited;
    Note("limit", "handshakes from " + who + " over the rate limit: dropped", now);
    return;
  }
  ++counters_.signatures_checked;
  if (!Verify(b + kInitSigned, kInitContext, {}, std::span<const std::uint8_t>(b, kInitSigned),
              key)) {
    ++counters_.handshakes_refused;
    Note("signature", "handshake from " + who + " refused: bad signature", now);
    return;
  }
  init_times_[{key, *name}] = t;
  if (init_times_.size() > 4 * options_.max_remotes) {
    auto oldest =
        std::min_element(init_times_.begin(), init_times_.end(),
                         [](const auto& x, const auto& y) { return x.second < y.second; });
    init_times_.erase(oldest);
    ++counters_.init_times_evicted;
  }

  std::array<std::uint8_t, kResponseBytes> reply{};
  std::uint8_t* out = reply.data();
  std::array<std::uint8_t, 32> ephemeral{};
  randombytes_buf(ephemeral.data(), ephemeral.size());
  Session s;
  s.local_index = NewIndex();
  s.remote_index = Get32(b + kInitIndex);
  Header(out, kResponse);
  Put32(out + kRespIndex, s.local_index);
  Put32(out + kRespTheirs, s.remote_index);
  std::memcpy(out + kRespKey, self_.public_key.data(), 32);
  crypto_scalarmult_base(out + kRespEphemeral, ephemeral.data());
  PutName(out + kRespName, self_.name);
  const auto hash = InitHash(b);
  Sign(out + kRespSigned, kResponseContext, hash, std::span<const std::uint8_t>(out, kRespSigned),
       self_.secret);
  const bool ok =
      DeriveKeys(ephemeral.data(), b + kInitEphemeral, b, out, s.receive_key, s.send_key);
  sodium_memzero(ephemeral.data(), ephemeral.size());
  if (!ok) {
    ++counters_.handshakes_refused;
    return;
  }
  s.created = now;
  s.name = *name;
  s.key = key;
  Remote& r = RemoteFor(from, now);
  indices_[s.local_index] = from;
  AddSession(r, std::move(s));
  ++counters_.handshakes_answered;
  emit_(from, reply);
}

void Sessions::OnResponse(const Endpoint& from, std::span<const std::uint8_t> bytes, Time now,
                          double) {
  const std::uint8_t* b = bytes.data();
  const auto where = indices_.find(Get32(b + kRespTheirs));
  auto remote = where == indices_.end() ? remotes_.end() : remotes_.find(where->second);
  if (remote == remotes_.end() || remote->first != from || !remote->second.pending ||
      remote->second.pending->local_index != where->first) {
    ++counters_.sealed_unknown;
    return;
  }
  Remote& r = remote->second;
  const std::optional<std::string> name = GetName(b + kRespName);
  PublicKey key{};
  std::memcpy(key.data(), b + kRespKey, 32);
  if (!name || Accepts(key, *name) == nullptr) {
    ++counters_.handshakes_refused;
    Note("key",
         "handshake answer from " + Text(from) + " refused: key " + ShortKey(key) + " as \"" +
             name.value_or("?") + "\" is not accepted for the " + SessionRoleName(options_.role) +
             " port",
         now);
    return;
  }
  const auto hash = InitHash(r.pending->init.data());
  if (!Verify(b + kRespSigned, kResponseContext, hash,
              std::span<const std::uint8_t>(b, kRespSigned), key)) {
    ++counters_.handshakes_refused;
    Note("signature", "handshake answer from " + Text(from) + " refused: bad signature", now);
    return;
  }
  Session s;
  s.local_index = r.pending->local_index;
  s.remote_index = Get32(b + kRespIndex);
  if (!DeriveKeys(r.pending->ephemeral_secret.data(), b + kRespEphemeral, r.pending->init.data(), b,
                  s.send_key, s.receive_key)) {
    ++counters_.handshakes_refused;
    return;
  }
  sodium_memzero(r.pending->ephemeral_secret.data(), 32);
  r.pending.reset();
  s.created = now;
  s.confirmed = true;
  s.initiator = true;
  s.name = *name;
  s.key = key;
  AddSession(r, std::move(s));
  ++counters_.handshakes_completed;
  Session* current = Current(r, now);
  if (r.queue.empty() && current != nullptr)
    Seal(from, *current, {});  // confirms the session at the responder
  Flush(from, r, now);
}

void Sessions::OnCookie(const Endpoint& from, std::span<const std::uint8_t> bytes, Time now,
                        double wall) {
  auto it = remotes_.find(from);
  if (it == remotes_.end() || !it->second.pending ||
      it->second.pending->local_index != Get32(bytes.data() + 4)) {
    ++counters_.sealed_unknown;
    return;
  }
  Remote& r = it->second;
  std::array<std::uint8_t, 16> cookie{};
  std::memcpy(cookie.data(), bytes.data() + 8, 16);
  const bool first = !r.cookie || now - r.cookie_time >= 1.0;
  r.cookie = cookie;
  r.cookie_time = now;
  // Once per cookie: the Init again, now with its MAC.
  if (first)
    StartHandshake(from, r, now, wall);
}

void Sessions::OnUnknown(const Endpoint& from, std::span<const std::uint8_t> bytes, Time now,
                         double wall) {
  auto it = remotes_.find(from);
  if (it == remotes_.end())
    return;
  Remote& r = it->second;
  const std::uint32_t index = Get32(bytes.data() + 4);
  const bool ours = std::any_of(r.sessions.begin(), r.sessions.end(),
                                [&](const Session& s) { return s.remote_index == index; });
  if (!ours || !RetryDue(r.last_unknown, now) || (r.pending && !RetryDue(r.pending->sent, now)))
    return;
  r.last_unknown = now;
  Note("unknown", "session with " + Text(from) + " unknown there (it restarted?): new handshake",
       now);
  StartHandshake(from, r, now, wall);
}

void Sessions::OnData(const Endpoint& from, std::span<const std::uint8_t> bytes, Time now,
                      const Deliver& deliver) {
  if (bytes.size() < kSealOverhead) {
    ++counters_.malformed;
    Discard("malformed", from, now, "a sealed datagram shorter than its header and tag");
    return;
  }
  const std::uint8_t* b = bytes.data();
  const std::uint32_t index = Get32(b + 4);
  const auto where = indices_.find(index);
  auto remote = where == indices_.end() ? remotes_.end() : remotes_.find(where->second);
  Session* s = nullptr;
  if (remote != remotes_.end() && remote->first == from) {
    for (Session& candidate : remote->second.sessions) {
      if (candidate.local_index == index)
        s = &candidate;
    }
  }
  if (s == nullptr) {
    ++counters_.sealed_unknown;
    Discard("unknown_session", from, now,
            "sealed for a session this port does not have (an earlier one, or one from before "
            "a restart)");
    // Tell the sender, within the per-source limit: an 8-byte answer to a
    // datagram of at least 32.
    if (source_limit_.Allow(from.address, now)) {
      std::array<std::uint8_t, kUnknownBytes> reply{};
      Header(reply.data(), kUnknown);
      Put32(reply.data() + 4, index);
      emit_(from, reply);
    }
    return;
  }
  if (now - s->created >= options_.reject_after_s) {
    ++counters_.sealed_expired;
    Discard("expired", from, now, "sealed in a session older than session.reject_after_s");
    return;
  }
  const std::uint64_t counter = Get64(b + 8);
  std::array<std::uint8_t, 12> nonce{};
  Put64(nonce.data() + 4, counter);
  plain_.resize(bytes.size() - kSealOverhead);
  unsigned long long n = 0;
  if (crypto_aead_chacha20poly1305_ietf_decrypt(plain_.data(), &n, nullptr, b + kHeader,
                                                bytes.size() - kHeader, b, kHeader, nonce.data(),
                                                s->receive_key.data()) != 0) {
    ++counters_.sealed_bad;
    Discard("bad_seal", from, now, "a sealed datagram that does not open (altered, or not ours)");
    return;
  }
  const ReplayWindow::Verdict v = s->window.Accept(counter);
  if (v == ReplayWindow::Verdict::kReplayed || v == ReplayWindow::Verdict::kTooOld) {
    ++counters_.sealed_replayed;
    Discard("replayed", from, now, "a sealed datagram already taken, or older than its window");
    return;
  }
  Remote& r = remote->second;
  r.last_active = now;
  if (!s->confirmed) {
    s->confirmed = true;
    ++counters_.handshakes_completed;
    // What waited for this session goes before anything the delivery sends.
    Flush(from, r, now);
  }
  // Copied: a delivery that sends may make room among the remotes.
  delivered_name_.assign(s->name);
  const PublicKey key = s->key;
  // The plaintext is in plain_, which a delivery that sends does not touch
  // (sealing uses buffer_).
  if (n > 0 && deliver)
    deliver(Opened{from, delivered_name_, key, std::span<const std::uint8_t>(plain_.data(), n)});
  auto again = remotes_.find(from);
  if (again != remotes_.end())
    Flush(from, again->second, now);
}

void Sessions::Flush(const Endpoint& to, Remote& r, Time now) {
  if (r.queue.empty())
    return;
  Session* s = Current(r, now);
  if (s == nullptr)
    return;
  while (!r.queue.empty()) {
    Remote::Queued q = std::move(r.queue.front());
    r.queue.pop_front();
    if (now - q.at > kQueueAge) {
      ++counters_.queue_dropped;
      continue;
    }
    Seal(to, *s, q.bytes);
  }
}

void Sessions::Tick(Time now, double wall) {
  for (auto it = remotes_.begin(); it != remotes_.end();) {
    Remote& r = it->second;
    for (auto s = r.sessions.begin(); s != r.sessions.end();) {
      if (now - s->created >= options_.reject_after_s) {
        indices_.erase(s->local_index);
        sodium_memzero(s->send_key.data(), 32);
        sodium_memzero(s->receive_key.data(), 32);
        s = r.sessions.erase(s);
      } else {
        ++s;
      }
    }
    while (!r.queue.empty() && now - r.queue.front().at > kQueueAge) {
      r.queue.pop_front();
      ++counters_.queue_dropped;
    }
    if (r.pending && RetryDue(r.pending->sent, now)) {
      if (!r.queue.empty()) {
        StartHandshake(it->first, r, now, wall);
      } else if (now - r.pending->sent >= 3 * options_.handshake_retry_s) {
        indices_.erase(r.pending->local_index);
        sodium_memzero(r.pending->ephemeral_secret.data(), 32);
        r.pending.reset();
      }
    }
    if (r.sessions.empty() && !r.pending && r.queue.empty() &&
        now - r.last_active >= options_.reject_after_s) {
      it = remotes_.erase(it);
    } else {
      ++it;
    }
  }
}

void Sessions::Discard(const char* reason, const Endpoint& from, Time now, const char* detail) {
  if (dropped_)
    dropped_(reason, from, now, detail);
}

void Sessions::Accept(const PublicIdentity& id) {
  accepted_.push_back(id);
}

void Sessions::Drop(const Endpoint& to_given) {
  const Endpoint to = Normalise(to_given);
  auto it = remotes_.find(to);
  if (it == remotes_.end())
    return;
  for (const Session& s : it->second.sessions)
    indices_.erase(s.local_index);
  if (it->second.pending)
    indices_.erase(it->second.pending->local_index);
  remotes_.erase(it);
}

std::size_t Sessions::sessions_active(Time now) const {
  std::size_t n = 0;
  for (const auto& [at, r] : remotes_) {
    if (std::any_of(r.sessions.begin(), r.sessions.end(), [&](const Session& s) {
          return s.confirmed && now - s.created < options_.reject_after_s;
        }))
      ++n;
  }
  return n;
}

bool Sessions::HasSession(const Endpoint& to, Time now) const {
  auto it = remotes_.find(Normalise(to));
  if (it == remotes_.end())
    return false;
  return std::any_of(it->second.sessions.begin(), it->second.sessions.end(), [&](const Session& s) {
    return s.confirmed && now - s.created < options_.reject_after_s;
  });
}

}  // namespace ratem::net
