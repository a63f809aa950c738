#include "net/codec.h"

#include <fcntl.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <random>
#include <stdexcept>

#include "common/enum_names.h"
#include "common/names.h"
#include "net/endpoint.h"
#include "net/fragments.h"

namespace ratem::net {
namespace {

constexpr double kMaxActivationAge = 3600.0;

bool IsPrintable(std::string_view text) {
  for (const char c : text) {
    if (c < 0x20 || c > 0x7E)
      return false;
  }
  return true;
}

// Validation failures carry the reason; an empty string means valid.
using Problem = std::string;

Problem CheckFinite(double value, const char* field) {
  if (!std::isfinite(value))
    return std::string(field) + " is not finite";
  return {};
}

// The first of `values` that is not finite, as CheckFinite says it.
Problem CheckAllFinite(std::initializer_list<std::pair<double, const char*>> values) {
  for (const auto& [value, field] : values) {
    if (Problem p = CheckFinite(value, field); !p.empty())
      return p;
  }
  return {};
}

Problem CheckField(const std::string& value, const char* field) {
  if (value.size() > kMaxFieldString) {
    return std::string(field) + " longer than " + std::to_string(kMaxFieldString) + " bytes";
  }
  if (!IsPrintable(value))
    return std::string(field) + " holds a byte outside printable ASCII";
  return {};
}

Problem CheckListen(const std::string& listen, const char* field) {
  if (listen.empty())
    return {};
  if (listen.size() > kMaxFieldString || !ParseHostPort(listen))
    return std::string(field) + " is not a valid host:port";
  return {};
}

Problem CheckHello(const wire::Hello& hello) {
  if (Problem p = CheckListen(hello.listen(), "hello.listen"); !p.empty())
    return p;
  if (static_cast<std::size_t>(hello.known_size()) > kMaxKnownPeers) {
    return "hello lists " + std::to_string(hello.known_size()) + " known peers, more than " +
           std::to_string(kMaxKnownPeers);
  }
  for (const wire::PeerAddress& peer : hello.known()) {
    if (Problem p = CheckField(peer.name(), "hello.known.name"); !p.empty())
      return p;
    if (Problem p = CheckField(peer.address(), "hello.known.address"); !p.empty())
      return p;
  }
  return {};
}

Problem CheckActivation(const wire::Activation& a) {
  if (Problem p =
          CheckAllFinite({{a.activity(), "activation.activity"}, {a.age_s(), "activation.age_s"}});
      !p.empty())
    return p;
  if (a.activity() < 0.0 || a.activity() > 1.0)
    return "activation.activity outside [0, 1]";
  if (a.age_s() < 0.0 || a.age_s() > kMaxActivationAge)
    return "activation.age_s outside [0, 3600]";
  if (a.has_t_s())
    return CheckFinite(a.t_s(), "activation.t_s");
  return {};
}

Problem CheckStatusReply(const wire::StatusReply& s) {
  if (Problem p = CheckField(s.name(), "status_reply.name"); !p.empty())
    return p;
  if (Problem p = CheckAllFinite({{s.uptime_s(), "status_reply.uptime_s"},
                                  {s.h(), "status_reply.h"},
                                  {s.latency_p50_us(), "status_reply.latency_p50_us"},
                                  {s.latency_p99_us(), "status_reply.latency_p99_us"},
                                  {s.latency_max_us(), "status_reply.latency_max_us"}});
      !p.empty())
    return p;
  for (const wire::PeerStatus& peer : s.peers()) {
    if (Problem p = CheckField(peer.name(), "status_reply.peers.name"); !p.empty())
      return p;
    if (Problem p = CheckField(peer.address(), "status_reply.peers.address"); !p.empty())
      return p;
    if (Problem p = CheckFinite(peer.last_heard_s(), "status_reply.peers.last_heard_s"); !p.empty())
      return p;
  }
  const int sources = s.predictions_by_source_size();
  if ((sources != 0 && sources != kStatusSources) || s.hits_by_source_size() != sources)
    return "status_reply: predictions_by_source and hits_by_source need " +
           std::to_string(kStatusSources) + " counts each, or none";
  for (int i = 0; i < sources; ++i) {
    if (s.hits_by_source(i) > s.predictions_by_source(i))
      return "status_reply: more hits than predictions of a source";
  }
  return {};
}

// The optional geometry and t_s of a sample or of its fragment 0 are finite;
// a problem names the field after `message` ("sensor_sample.t_s").
template <class Message>
Problem CheckGeometryAndTime(const Message& m, const char* message) {
  const auto check = [message](double value, const char* field) -> Problem {
    if (std::isfinite(value))
      return {};
    return CheckFinite(value, (std::string(message) + field).c_str());
  };
  if (m.has_geometry()) {
    const wire::ScanGeometry& g = m.geometry();
    for (const Problem& p : {check(g.first_angle_rad(), ".geometry.first_angle_rad"),
                             check(g.increment_rad(), ".geometry.increment_rad"),
                             check(g.max_range_m(), ".geometry.max_range_m")}) {
      if (!p.empty())
        return p;
    }
  }
  if (m.has_t_s())
    return check(m.t_s(), ".t_s");
  return {};
}

Problem CheckSensorSample(const wire::SensorSample& s) {
  if (s.values_size() == 0)
    return "sensor_sample has no values";
  if (static_cast<std::size_t>(s.values_size()) > kMaxSampleValues) {
    return "sensor_sample has " + std::to_string(s.values_size()) + " values, more than " +
           std::to_string(kMaxSampleValues);
  }
  for (const float v : s.values()) {
    if (Problem p = CheckFinite(v, "sensor_sample.values"); !p.empty())
      return p;
  }
  return CheckGeometryAndTime(s, "sensor_sample");
}

Problem CheckSampleFragment(const wire::SampleFragment& f) {
  if (f.sample() == 0)
    return "sample_fragment.sample is 0";
  if (f.count() < 2 || f.count() > kMaxFragments)
    return "sample_fragment.count is " + std::to_string(f.count()) + ", not in [2, " +
           std::to_string(kMaxFragments) + "]";
  if (f.index() >= f.count())
    return "sample_fragment.index is not below its count";
  if (f.total() <= kMaxSampleValues || f.total() > kMaxScanValues)
    return "sample_fragment.total is " + std::to_string(f.total()) + ", not in [" +
           std::to_string(kMaxSampleValues + 1) + ", " + std::to_string(kMaxScanValues) + "]";
  const std::size_t n = static_cast<std::size_t>(f.values_size());
  if (n == 0 || n > kMaxSampleValues)
    return "sample_fragment has " + std::to_string(n) + " values, not in [1, " +
           std::to_string(kMaxSampleValues) + "]";
  if (static_cast<std::size_t>(f.offset()) + n > f.total())
    return "sample_fragment's values run past its total";
  for (const float v : f.values()) {
    if (Problem p = CheckFinite(v, "sample_fragment.values"); !p.empty())
      return p;
  }
  if (f.index() != 0 && (f.has_t_s() || f.has_geometry()))
    return "sample_fragment: only fragment 0 carries t_s and the geometry";
  return CheckGeometryAndTime(f, "sample_fragment");
}

Problem CheckEventSample(const wire::EventSample& s) {
  if (s.event() < 0)
    return "event_sample.event is negative";
  if (s.has_t_s())
    return CheckFinite(s.t_s(), "event_sample.t_s");
  return {};
}

Problem CheckResult(const wire::Result& r) {
  if (Problem p = CheckAllFinite({{r.activity(), "result.activity"},
                                  {r.t_s(), "result.t_s"},
                                  {r.predicted_t_s(), "result.predicted_t_s"},
                                  {r.predicted_tolerance_s(), "result.predicted_tolerance_s"},
                                  {r.confidence(), "result.confidence"},
                                  {r.h(), "result.h"}});
      !p.empty())
    return p;
  if (r.has_alignment()) {
    const wire::Alignment& a = r.alignment();
    if (Problem p = CheckAllFinite({{a.dx_m(), "result.alignment.dx_m"},
                                    {a.dy_m(), "result.alignment.dy_m"},
                                    {a.dtheta_rad(), "result.alignment.dtheta_rad"},
                                    {a.quality(), "result.alignment.quality"}});
        !p.empty())
      return p;
    if (!(a.quality() >= 0.0 && a.quality() <= 1.0))
      return "result.alignment.quality is outside [0, 1]";
  }
  if (r.event() < 0 || r.predicted_event() < 0 ||
      (r.has_forecast_event() && r.forecast_event() < 0))
    return "result: a negative event";
  if (r.activity() < 0.0 || r.activity() > 1.0)
    return "result.activity outside [0, 1]";
  if (r.confidence() < 0.0 || r.confidence() > 1.0)
    return "result.confidence outside [0, 1]";
  if (r.h() < 0.0 || r.h() > 1.0)
    return "result.h outside [0, 1]";
  if (r.predicted_tolerance_s() < 0.0)
    return "result.predicted_tolerance_s is negative";
  if (Problem p = CheckFinite(r.wall_time_s(), "result.wall_time_s"); !p.empty())
    return p;
  if (!wire::PredictionSource_IsValid(r.prediction_source()))
    return "result.prediction_source unknown";
  // A prediction without a source is a sender from before the field (NONE is
  // proto3's default); a source without a prediction is never valid.
  if (!r.predicted() && r.prediction_source() != wire::PREDICTION_SOURCE_NONE)
    return "result.prediction_source given without a prediction";
  return {};
}

// Everything Decode checks after the magic and the version.
Problem CheckContent(const wire::Envelope& e) {
  if (!e.mac().empty())
    return "a MAC field inside the envelope (only the codec writes one, after it)";
  if (!IsValidModalityName(e.sender()))
    return "sender is not a valid modality name";
  if (!e.receiver().empty() && !IsValidModalityName(e.receiver()))
    return "receiver is not a valid modality name";
  switch (e.payload_case()) {
    case wire::Envelope::kHello:
      return CheckHello(e.hello());
    case wire::Envelope::kHeartbeat:
      return CheckListen(e.heartbeat().listen(), "heartbeat.listen");
    case wire::Envelope::kBye:
    case wire::Envelope::kStatusRequest:
      return {};
    case wire::Envelope::kActivation:
      return CheckActivation(e.activation());
    case wire::Envelope::kStatusReply:
      return CheckStatusReply(e.status_reply());
    case wire::Envelope::kSensorSample:
      return CheckSensorSample(e.sensor_sample());
    case wire::Envelope::kEventSample:
      return CheckEventSample(e.event_sample());
    case wire::Envelope::kSampleFragment:
      return CheckSampleFragment(e.sample_fragment());
    case wire::Envelope::kResult:
      return CheckResult(e.result());
    case wire::Envelope::PAYLOAD_NOT_SET:
      break;
  }
  return "no payload";
}

std::size_t EncodedSize(const wire::Envelope& envelope) {
  return envelope.ByteSizeLong();
}

static_assert(kMacBytes == crypto_auth_BYTES);
static_assert(kKeyBytes == crypto_auth_KEYBYTES);

}  // namespace

void EnsureSodium() {
  static const int ok = sodium_init();
  if (ok < 0)
    throw std::runtime_error("libsodium cannot be initialised");
}

const char* DecodeErrorName(DecodeError error) {
  using enum DecodeError;
  static constexpr EnumName<DecodeError> kNames[] = {
      {kNone, "none"},           {kOversized, "oversized"},    {kBadMac, "bad_mac"},
      {kMalformed, "malformed"}, {kWrongMagic, "wrong_magic"}, {kUnknownVersion, "unknown_version"},
      {kInvalid, "invalid"}};
  return NameIn(kNames, error);
}

DecodeError DecodeInto(const std::uint8_t* data, std::size_t size, const Key* key,
                       wire::Envelope& envelope, std::string* detail) {
  const auto fail = [&](DecodeError error, std::string text) {
    envelope.Clear();
    if (detail != nullptr)
      *detail = std::move(text);
    return error;
  };
  if (size > kMaxDatagram) {
    return fail(DecodeError::kOversized, "datagram of " + std::to_string(size) +
                                             " bytes, more than " + std::to_string(kMaxDatagram));
  }
  if (size > 0 && data == nullptr)
    return fail(DecodeError::kMalformed, "no data");
  if (key != nullptr) {
    if (size < kMacTrailerBytes)
      return fail(DecodeError::kBadMac, "shorter than a MAC");
    size -= kMacTrailerBytes;
    if (data[size] != kMacTag || data[size + 1] != kMacBytes)
      return fail(DecodeError::kBadMac, "no MAC at the end");
    if (crypto_auth_verify(data + size + 2, data, size, key->bytes.data()) != 0)
      return fail(DecodeError::kBadMac, "MAC does not match");
  }
  try {
    if (!envelope.ParseFromArray(data, static_cast<int>(size)))
      return fail(DecodeError::kMalformed, "not a protobuf Envelope");
  } catch (const std::exception& e) {
    return fail(DecodeError::kMalformed, std::string("not a protobuf Envelope: ") + e.what());
  }
  if (key == nullptr && !envelope.mac().empty())
    return fail(DecodeError::kBadMac, "a keyed datagram, and no key to check it with");
  if (envelope.magic() != kMagic)
    return fail(DecodeError::kWrongMagic, "wrong magic number");
  if (envelope.version() != kVersion) {
    return fail(DecodeError::kUnknownVersion,
                "protocol version " + std::to_string(envelope.version()));
  }
  if (Problem p = CheckContent(envelope); !p.empty())
    return fail(DecodeError::kInvalid, std::move(p));
  return DecodeError::kNone;
}

Decoded Decode(const std::uint8_t* data, std::size_t size, const Key* key) {
  Decoded out;
  out.error = DecodeInto(data, size, key, out.envelope, &out.detail);
  return out;
}

void EncodeInto(wire::Envelope& envelope, const Key* key, std::vector<std::uint8_t>& bytes) {
  envelope.set_magic(kMagic);
  envelope.set_version(kVersion);
  if (Problem p = CheckContent(envelope); !p.empty())
    throw std::invalid_argument("cannot encode envelope: " + p);
  const std::size_t size = EncodedSize(envelope);
  if (size > kMaxEnvelope) {
    throw std::length_error("envelope of " + std::to_string(size) + " bytes, more than " +
                            std::to_string(kMaxEnvelope));
  }
  bytes.resize(size + (key != nullptr ? kMacTrailerBytes : 0));
  if (!envelope.SerializeToArray(bytes.data(), static_cast<int>(size)))
    throw std::invalid_argument("cannot encode envelope: serialisation failed");
  if (key != nullptr) {
    EnsureSodium();
    bytes[size] = kMacTag;
    bytes[size + 1] = kMacBytes;
    crypto_auth(bytes.data() + size + 2, bytes.data(), size, key->bytes.data());
  }
}

std::vector<std::uint8_t> Encode(wire::Envelope envelope, const Key* key) {
  std::vector<std::uint8_t> bytes;
  EncodeInto(envelope, key, bytes);
  return bytes;
}

std::optional<std::vector<std::uint8_t>> EncodeStatusReply(wire::Envelope envelope,
                                                           std::size_t max_size) {
  if (!envelope.has_status_reply())
    throw std::invalid_argument("EncodeStatusReply: the payload is not a StatusReply");
  envelope.set_magic(kMagic);
  envelope.set_version(kVersion);
  max_size = std::min(max_size, kMaxEnvelope);
  wire::StatusReply& reply = *envelope.mutable_status_reply();
  // Peers are dropped by their own sizes (a tag byte, a length varint, the
  // peer), not by measuring the whole message again for each.
  std::size_t size = EncodedSize(envelope);
  while (reply.peers_size() > 0 && size > max_size) {
    const std::size_t peer = reply.peers(reply.peers_size() - 1).ByteSizeLong();
    reply.mutable_peers()->RemoveLast();
    reply.set_peers_omitted(reply.peers_omitted() + 1);
    const std::size_t cost = 1 + (peer < 128 ? 1 : 2) + peer;
    size = size > cost ? size - cost : 0;
  }
  // peers_omitted grew by a byte or two: settle it exactly.
  while (reply.peers_size() > 0 && EncodedSize(envelope) > max_size) {
    reply.mutable_peers()->RemoveLast();
    reply.set_peers_omitted(reply.peers_omitted() + 1);
  }
  if (EncodedSize(envelope) > max_size)
    return std::nullopt;
  return Encode(std::move(envelope));
}

std::size_t LargestStatusReplyWithoutPeers() {
  wire::Envelope e = MakeEnvelope(std::string(32, 'x'), ~0ULL, ~0ULL);
  e.set_receiver(std::string(32, 'x'));
  wire::StatusReply& r = *e.mutable_status_reply();
  const auto& descriptor = *wire::StatusReply::descriptor();
  const auto& reflection = *wire::StatusReply::GetReflection();
  for (int i = 0; i < descriptor.field_count(); ++i) {
    const auto* f = descriptor.field(i);
    if (f->is_repeated()) {
      // The peers are counted apart; the counts by source are full.
      if (f->cpp_type() == google::protobuf::FieldDescriptor::CPPTYPE_UINT64) {
        for (int k = 0; k < kStatusSources; ++k)
          reflection.AddUInt64(&r, f, ~0ULL);
      }
      continue;
    }
    switch (f->cpp_type()) {
      case google::protobuf::FieldDescriptor::CPPTYPE_UINT64:
        reflection.SetUInt64(&r, f, ~0ULL);
        break;
      case google::protobuf::FieldDescriptor::CPPTYPE_DOUBLE:
        reflection.SetDouble(&r, f, 1.0);
        break;
      case google::protobuf::FieldDescriptor::CPPTYPE_BOOL:
        reflection.SetBool(&r, f, true);
        break;
      case google::protobuf::FieldDescriptor::CPPTYPE_STRING:
        reflection.SetString(&r, f, std::string(32, 'x'));
        break;
      default:
        throw std::logic_error("LargestStatusReplyWithoutPeers: a field of an unexpected type");
    }
  }
  r.set_peers_omitted(~0ULL);
  e.set_magic(kMagic);
  e.set_version(kVersion);
  return EncodedSize(e);
}

std::vector<std::uint8_t> EncodeHello(wire::Envelope envelope, const Key* key) {
  if (!envelope.has_hello())
    throw std::invalid_argument("EncodeHello: the payload is not a Hello");
  envelope.set_magic(kMagic);
  envelope.set_version(kVersion);
  wire::Hello& hello = *envelope.mutable_hello();
  while (static_cast<std::size_t>(hello.known_size()) > kMaxKnownPeers)
    hello.mutable_known()->RemoveLast();
  while (hello.known_size() > 0 && EncodedSize(envelope) > kMaxEnvelope)
    hello.mutable_known()->RemoveLast();
  return Encode(std::move(envelope), key);
}

std::vector<std::uint8_t> EncodeStatusRequest(std::string_view sender, std::uint64_t instance,
                                              std::uint64_t nonce) {
  wire::Envelope e = MakeEnvelope(sender, instance, 1);
  e.mutable_status_request()->set_nonce(nonce);
  e.set_magic(kMagic);
  e.set_version(kVersion);
  // Padding of n bytes costs n + 1 + the length's varint (2 bytes from 128).
  const std::size_t bare = EncodedSize(e);
  std::size_t n = kStatusRequestSize > bare + 3 ? kStatusRequestSize - bare - 3 : 0;
  e.mutable_status_request()->set_padding(std::string(n, '\0'));
  while (EncodedSize(e) < kStatusRequestSize)
    e.mutable_status_request()->mutable_padding()->push_back('\0');
  while (EncodedSize(e) > kStatusRequestSize && n > 0)
    e.mutable_status_request()->mutable_padding()->resize(--n);
  return Encode(std::move(e));
}

std::uint64_t NewInstance() {
  const auto us = std::chrono::duration_cast<std::chrono::microseconds>(
                      std::chrono::system_clock::now().time_since_epoch())
                      .count();
  std::random_device random;
  const std::uint64_t low = random() & 0xFFFu;
  const std::uint64_t id = (static_cast<std::uint64_t>(us) << 12) | low;
  return id != 0 ? id : 1;
}

wire::Envelope MakeEnvelope(std::string_view sender, std::uint64_t instance,
                            std::uint64_t sequence) {
  wire::Envelope envelope;
  envelope.set_sender(std::string(sender));
  envelope.set_instance(instance);
  envelope.set_sequence(sequence);
  return envelope;
}

std::optional<ResultMessage> DecodeResult(const std::uint8_t* data, std::size_t size,
                                          const Key* key, std::string* error) {
  Decoded d = Decode(data, size, key);
  if (d.ok() && !d.envelope.has_result()) {
    d.error = DecodeError::kInvalid;
    d.detail = "not a Result";
  }
  if (!d.ok()) {
    if (error != nullptr)
      *error = std::string(DecodeErrorName(d.error)) + ": " + d.detail;
    return std::nullopt;
  }
  ResultMessage m;
  m.modality = d.envelope.sender();
  m.instance = d.envelope.instance();
  m.sequence = d.envelope.sequence();
  m.result = std::move(*d.envelope.mutable_result());
  return m;
}

int OpenForReading(const std::string& path, bool secret, const char* what) {
  const auto fail = [&](const std::string& why) {
    throw std::runtime_error(std::string(what) + " " + path + ": " + why);
  };
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0)
    fail(std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int error = errno;
    ::close(fd);
    fail(std::strerror(error));
  }
  if (secret && (st.st_mode & 077) != 0) {
    ::close(fd);
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    fail(std::string("mode ") + mode + " lets group or others read or write it: chmod 600");
  }
  return fd;
}

Key LoadKeyFile(const std::string& path) {
  const int fd = OpenForReading(path, true, "key file");
  Key key;
  std::uint8_t extra = 0;
  const ssize_t n = ::read(fd, key.bytes.data(), key.bytes.size());
  const ssize_t more = n == static_cast<ssize_t>(key.bytes.size()) ? ::read(fd, &extra, 1) : 0;
  ::close(fd);
  if (n != static_cast<ssize_t>(key.bytes.size()) || more != 0) {
    sodium_memzero(key.bytes.data(), key.bytes.size());
    throw std::runtime_error("key file " + path + ": must hold exactly " +
                             std::to_string(kKeyBytes) +
                             " bytes (ratemctl keygen writes one), holds " +
                             (more > 0 ? std::string("more") : std::to_string(n < 0 ? 0 : n)));
  }
  return key;
}

void WriteNewKeyFile(const std::string& path) {
  EnsureSodium();
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0)
    throw std::runtime_error("key file " + path + ": " + std::strerror(errno));
  Key key;
  randombytes_buf(key.bytes.data(), key.bytes.size());
  const ssize_t n = ::write(fd, key.bytes.data(), key.bytes.size());
  sodium_memzero(key.bytes.data(), key.bytes.size());
  const bool synced = ::fsync(fd) == 0;
  ::close(fd);
  if (n != static_cast<ssize_t>(key.bytes.size()) || !synced) {
    ::unlink(path.c_str());
    throw std::runtime_error("key file " + path + ": cannot write it");
  }
}

}  // namespace ratem::net
