#pragma once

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
// Envelope.magic: "RATM".
inline constexpr std::uint32_t kMagic = 0x5241544D;
// Envelope.version of this protocol.
inline constexpr std::uint32_t kVersion = 1;
// The most values a SensorSample may carry. With the largest envelope header
// (magic 5, version 2, a 32-byte sender 34, instance 9, a 10-byte sequence 11:
// 61 bytes), the payload tag and length (4) and, inside the sample, the packed
// field's tag and length (3) and t_s (9), n float values take 77 + 4 n bytes:
// n = 330 is the largest with 77 + 4 n <= 1400.
inline constexpr std::size_t kMaxSampleValues = 330;
// The longest string in a PeerAddress, a PeerStatus, StatusReply.name or a
// Hello/Heartbeat listen address.
inline constexpr std::size_t kMaxFieldString = 64;
// The most known peers in a Hello.
inline constexpr std::size_t kMaxKnownPeers = 32;

// Why a datagram was refused.
enum class DecodeError { kNone, kOversized, kMalformed, kWrongMagic, kUnknownVersion, kInvalid };

// "none", "oversized", "malformed", "wrong_magic", "unknown_version" or "invalid".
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
// parsing); protobuf parse (kMalformed); magic (kWrongMagic); version
// (kUnknownVersion); then kInvalid for: a sender that is not a valid modality
// name (1..32 of [A-Za-z0-9_.-]); no payload; any non-finite double; an
// Activation with activity outside [0, 1] or age_s outside [0, 3600]; a
// SensorSample with no values or more than kMaxSampleValues; an EventSample
// with event < 0; a Hello/Heartbeat listen that is neither empty nor a valid
// "host:port" (ParseHostPort) of at most kMaxFieldString bytes; a string in a
// PeerAddress, a PeerStatus or StatusReply.name longer than kMaxFieldString
// bytes or holding a byte outside printable ASCII (0x20..0x7E); more than
// kMaxKnownPeers known peers in a Hello.
Decoded Decode(const std::uint8_t* data, std::size_t size);

// Sets magic and version, then serialises. Throws std::invalid_argument if the
// envelope would not pass Decode's validation, and std::length_error if the
// datagram would exceed kMaxDatagram.
std::vector<std::uint8_t> Encode(wire::Envelope envelope);

// Encodes an envelope holding a StatusReply: drops trailing peers, adding
// each to peers_omitted, until the datagram fits, then Encode. Throws
// std::invalid_argument if the payload is not a StatusReply, and as Encode.
std::vector<std::uint8_t> EncodeStatusReply(wire::Envelope envelope);

// Encodes an envelope holding a Hello: drops trailing known peers until there
// are at most kMaxKnownPeers and the datagram fits, then Encode. Throws
// std::invalid_argument if the payload is not a Hello, and as Encode.
std::vector<std::uint8_t> EncodeHello(wire::Envelope envelope);

// An envelope with sender, instance and sequence set and no payload
// (magic and version are set by Encode).
wire::Envelope MakeEnvelope(std::string_view sender, std::uint64_t instance,
                            std::uint64_t sequence);

// A host and port parsed from "host:port".
struct HostPort {
  std::string host;
  std::uint16_t port = 0;
};

// Splits "host:port" at its last colon; nullopt if malformed. The port is 1 to
// 5 decimal digits with a value in 1..65535; the host is non-empty, holds only
// printable ASCII other than space, and holds no colon unless it is an IPv6
// address in brackets ("[::1]:7000" gives host "::1").
std::optional<HostPort> ParseHostPort(std::string_view text);

}  // namespace ratem::net
