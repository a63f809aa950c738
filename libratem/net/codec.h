#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ratem.pb.h"

namespace ratem::net {

// The largest datagram ever sent or accepted, in bytes: below any path MTU, so
// a datagram is never fragmented.
inline constexpr std::size_t kMaxDatagram = 1400;
// A shared key (net.key_file, input.key_file): 32 random bytes.
inline constexpr std::size_t kKeyBytes = 32;
// The MAC that follows the Envelope in an authenticated datagram:
// crypto_auth (HMAC-SHA-512-256) over the serialised Envelope.
inline constexpr std::size_t kMacBytes = 32;
// The MAC travels as the Envelope's last field, `mac` (7): a tag byte, a
// length byte, the MAC. So a receiver without a key parses it as a field and
// refuses the datagram for it, always, instead of reading the MAC's random
// bytes as more fields (which they would pass for now and then).
inline constexpr std::uint8_t kMacTag = (7 << 3) | 2;
inline constexpr std::size_t kMacTrailerBytes = 2 + kMacBytes;
// The largest serialised Envelope Encode writes, so that the datagram with its
// MAC stays within kMaxDatagram, with a key or without.
inline constexpr std::size_t kMaxEnvelope = kMaxDatagram - kMacTrailerBytes;
// The size ratemctl pads a status request to. A reply is never larger than
// its request (no amplification), so requests shorter than the largest reply
// without peers get none (chrony's rule).
inline constexpr std::size_t kStatusRequestSize = kMaxEnvelope;
// Envelope.magic: "RATM".
inline constexpr std::uint32_t kMagic = 0x5241544D;
// Envelope.version of this protocol.
inline constexpr std::uint32_t kVersion = 1;
// The most values a SensorSample may carry. With the largest envelope header
// (magic 5, version 2, a 32-byte sender 34, instance 9, a 10-byte sequence 11:
// 61 bytes), the payload tag and length (4) and, inside the sample, the packed
// field's tag and length (3), t_s (9) and a geometry (tag and length 2, three
// doubles 27), n float values take 106 + 4 n bytes: n = 315 is the largest
// with 106 + 4 n <= kMaxEnvelope (1366).
inline constexpr std::size_t kMaxSampleValues = 315;
// A status reply's predictions_by_source and hits_by_source hold one count
// per PredictionSource other than NONE (mapping::kPredictionSources), or none.
inline constexpr int kStatusSources = 4;
// The longest string in a PeerAddress, a PeerStatus, StatusReply.name or a
// Hello/Heartbeat listen address.
inline constexpr std::size_t kMaxFieldString = 64;
// The most known peers in a Hello.
inline constexpr std::size_t kMaxKnownPeers = 32;

// A shared key. Datagrams under a key carry a MAC; without one they carry none.
struct Key {
  std::array<std::uint8_t, kKeyBytes> bytes{};
};

// Why a datagram was refused.
enum class DecodeError {
  kNone,
  kOversized,
  kBadMac,
  kMalformed,
  kWrongMagic,
  kUnknownVersion,
  kInvalid
};

// "none", "oversized", "bad_mac", "malformed", "wrong_magic", "unknown_version" or
// "invalid".
const char* DecodeErrorName(DecodeError error);

// The outcome of Decode: the envelope when ok(), else the error and a
// human-readable detail.
struct Decoded {
  wire::Envelope envelope;
  DecodeError error = DecodeError::kNone;
  std::string detail;
  bool ok() const { return error == DecodeError::kNone; }
};

// Parses and validates one datagram. Never throws and never crashes, for any
// bytes. Checks, in order: size <= kMaxDatagram (else kOversized, without
// parsing); with a key, the MAC field in the last kMacTrailerBytes over the
// bytes before them (kBadMac: absent or wrong, checked in constant time,
// before any parsing); protobuf parse (kMalformed); without a key, a MAC
// field (kBadMac: a keyed datagram); magic (kWrongMagic); version
// (kUnknownVersion); then kInvalid for: a MAC field inside the authenticated
// bytes; a sender, or a non-empty receiver, that
// is not a valid modality name (1..32 of [A-Za-z0-9_.-]); no payload; any non-finite double; an
// Activation with activity outside [0, 1] or age_s outside [0, 3600]; a
// SensorSample with no values or more than kMaxSampleValues; a Result whose
// alignment quality is outside [0, 1]; an EventSample
// with event < 0; a Hello/Heartbeat listen that is neither empty nor a valid
// "host:port" (ParseHostPort) of at most kMaxFieldString bytes; a string in a
// PeerAddress, a PeerStatus or StatusReply.name longer than kMaxFieldString
// bytes or holding a byte outside printable ASCII (0x20..0x7E); more than
// kMaxKnownPeers known peers in a Hello; a SampleFragment outside the limits
// of proto/ratem.proto (count, index, total, values, offset + values <= total,
// t_s and geometry on fragment 0 only).
Decoded Decode(const std::uint8_t* data, std::size_t size, const Key* key = nullptr);

// Decode into an envelope the caller keeps (on a protobuf Arena, so that the
// hot path allocates nothing): the error, and in `detail` (when not null and
// not kNone) why. The envelope is cleared on an error.
DecodeError DecodeInto(const std::uint8_t* data, std::size_t size, const Key* key,
                       wire::Envelope& envelope, std::string* detail = nullptr);

// Sets magic and version, then serialises, and with a key appends the MAC
// field.
// Throws std::invalid_argument if the envelope would not pass Decode's
// validation, and std::length_error if the envelope would exceed kMaxEnvelope.
std::vector<std::uint8_t> Encode(wire::Envelope envelope, const Key* key = nullptr);

// Encode into `bytes` (resized; no allocation once its capacity suffices).
// Sets magic and version on `envelope` itself. Throws as Encode.
void EncodeInto(wire::Envelope& envelope, const Key* key, std::vector<std::uint8_t>& bytes);

// Encodes an envelope holding a StatusReply in at most `max_size` bytes (the
// size of the request it answers): drops trailing peers, adding each to
// peers_omitted, until it fits. nullopt when even no peers do not fit. Throws
// std::invalid_argument if the payload is not a StatusReply, and as Encode.
std::optional<std::vector<std::uint8_t>> EncodeStatusReply(wire::Envelope envelope,
                                                           std::size_t max_size = kMaxEnvelope);

// The size of the largest StatusReply without peers: every counter at its
// largest varint, a 32-byte name. A status server checks at start that it fits
// in kStatusRequestSize, so a padded request always gets its answer.
std::size_t LargestStatusReplyWithoutPeers();

// Encodes an envelope holding a Hello: drops trailing known peers until there
// are at most kMaxKnownPeers and the datagram fits, then Encode. Throws
// std::invalid_argument if the payload is not a Hello, and as Encode.
std::vector<std::uint8_t> EncodeHello(wire::Envelope envelope, const Key* key = nullptr);

// A StatusRequest padded to kStatusRequestSize bytes.
std::vector<std::uint8_t> EncodeStatusRequest(std::string_view sender, std::uint64_t instance,
                                              std::uint64_t nonce);

// A new instance id: the wall clock in microseconds since 1970 shifted left by
// 12, with 12 random bits below, so that a later start has a larger id (what
// "a newer instance" means in the peer rules). Never 0.
std::uint64_t NewInstance();

// An envelope with sender, instance and sequence set and no payload
// (magic and version are set by Encode).
wire::Envelope MakeEnvelope(std::string_view sender, std::uint64_t instance,
                            std::uint64_t sequence);

// A daemon's result (output.to), as a client sees it.
struct ResultMessage {
  std::string modality;  // the sender
  std::uint64_t instance = 0;
  std::uint64_t sequence = 0;  // +1 per result: a gap is a lost datagram
  wire::Result result;
};

// The client call: decodes one datagram from a daemon's output (with the key
// of output.key_file, or none). nullopt, with the reason in `error`, for
// anything that is not a valid Result.
std::optional<ResultMessage> DecodeResult(const std::uint8_t* data, std::size_t size,
                                          const Key* key = nullptr, std::string* error = nullptr);

// Initialises libsodium once (the first call; thread-safe); throws
// std::runtime_error if it cannot be. Every user of libsodium in net/ calls it.
void EnsureSodium();

// Opens `path` read-only and returns its descriptor, which the caller closes;
// `secret`: refuses a file that group or others may read or write. Throws
// std::runtime_error "<what> <path>: <why>".
int OpenForReading(const std::string& path, bool secret, const char* what);

// Reads a key file: exactly kKeyBytes bytes, not readable or writable by group
// or others. Throws std::runtime_error naming the file and what is wrong.
Key LoadKeyFile(const std::string& path);

// Writes a new random key to `path` with mode 0600; refuses to overwrite.
// Throws std::runtime_error naming the file.
void WriteNewKeyFile(const std::string& path);

}  // namespace ratem::net
