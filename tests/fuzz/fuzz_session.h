// The input format of fuzz_session (tests/fuzz/fuzz_session.cc), shared with
// make_session_seeds, which writes its seeds in it.
//
// An input is a program: up to kMaxOps operations, each two bytes
//   [op | flags << 4] [time step]
// and then the operation's own bytes. The virtual time advances by
// StepSeconds(time step) before the operation. A program that ends early
// reads zeros.
//
//   kRaw        flags: bit 0 to the initiator (else the responder), bits 1-2
//               the source (Source). Then a length byte and that many bytes,
//               handed to Receive as they are.
//   kSend       the initiator Sends a plaintext: flags bits 0-1 the address
//               (3: a host nobody answers at, else the responder), bit 2 the
//               payload repeated to 5x its length. Then a length byte and the
//               payload. The plaintext is an 8-byte serial then the payload;
//               a payload whose first byte has bit 7 set makes its receiver
//               Send an answer from within the delivery: to the sender, or
//               with bit 6 also set to a new address (which may evict the
//               sender's).
//   kReply      the same from the responder (3: a host nobody answers at,
//               else the initiator).
//   kDeliver    a datagram a side emitted, to the other side: flags bit 0 the
//               responder's (else the initiator's), bits 1-2 the source
//               (Source, from the emitter's address), bit 3 back to the
//               emitter itself. Then the age (0: the newest emitted), a
//               mutation count (& 7) and that many mutations of 3 bytes:
//               [kind << 6 | position high] [position low] [value], kind 0
//               xor, 1 set, 2 truncate at the position, 3 append the value.
//   kTick       Tick: flags bits 0-1 the responder (1), the initiator (2),
//               both (0, 3).
//   kCraftInit  an Init made here, signed with the initiator's secret, to the
//               responder from Source(flags bits 0-1). Then two bytes of
//               choices (fuzz_session.cc, CraftInit) and the fields chosen.
//   kCraftResp  a Response made here, signed with the responder's secret over
//               the initiator's newest Init, to the initiator. As kCraftInit.
//   kRestart    flags bits 0-1: 1 the responder, 2 the initiator, 3 both (a
//               new Sessions: its sessions are lost), 0 a Drop: then a byte,
//               bit 0 the side, bits 1-2 the address (Address).
//   kSkew       the wall clock of a side (flags bit 0: the initiator) is
//               moved from the virtual time by the next byte (int8) x 4 s.
#pragma once

#include <cstdint>
#include <string_view>
#include <vector>

namespace ratem::fuzz_session {

enum Op : std::uint8_t {
  kRaw = 0,
  kSend = 1,
  kReply = 2,
  kDeliver = 3,
  kTick = 4,
  kCraftInit = 5,
  kCraftResp = 6,
  kRestart = 7,
  kSkew = 8,
  kOps = 9,  // an op byte's low nibble is taken modulo kOps
};

inline constexpr int kMaxOps = 48;

// Up to 2.54 s in steps of 20 ms, then up to 64 s in steps of 0.5 s.
inline double StepSeconds(std::uint8_t b) {
  return b < 128 ? 0.02 * b : 0.5 * (b - 127);
}

// kDeliver's and kCraft*'s source choices, from the sender's address: itself,
// itself as an IPv4-mapped IPv6 address, another host, an IPv6 link-local
// host.
enum Source : std::uint8_t { kItself = 0, kMapped = 1, kOtherHost = 2, kLinkLocal = 3 };

// Writes a program (make_session_seeds).
class Program {
 public:
  Program& Raw(bool to_initiator, Source source, const std::vector<std::uint8_t>& bytes,
               std::uint8_t step = 1) {
    Head(kRaw, (to_initiator ? 1 : 0) | source << 1, step);
    Length(bytes.size());
    bytes_.insert(bytes_.end(), bytes.begin(), bytes.end());
    return *this;
  }
  Program& Send(std::string_view payload, std::uint8_t step = 1, std::uint8_t flags = 0) {
    return Plain(kSend, payload, step, flags);
  }
  Program& Reply(std::string_view payload, std::uint8_t step = 1, std::uint8_t flags = 0) {
    return Plain(kReply, payload, step, flags);
  }
  // The datagram the side emitted `age` datagrams before its newest.
  Program& Deliver(bool responders, std::uint8_t age = 0, Source source = kItself,
                   std::uint8_t step = 1) {
    Head(kDeliver, (responders ? 1 : 0) | source << 1, step);
    bytes_.push_back(age);
    bytes_.push_back(0);  // no mutation
    return *this;
  }
  Program& Tick(std::uint8_t step) {
    Head(kTick, 0, step);
    return *this;
  }
  // An Init with every field as the initiator makes it, but for a fresh
  // time and the index given (CraftInit's choices 0x02, 0x00), with the MAC
  // of the cookie the responder last sent to the source.
  Program& CraftInit(Source source, std::uint32_t index, std::uint8_t step = 1) {
    Head(kCraftInit, source, step);
    bytes_.push_back(0x02);
    bytes_.push_back(0x00);
    for (int i = 0; i < 4; ++i)
      bytes_.push_back(static_cast<std::uint8_t>(index >> (8 * i)));
    return *this;
  }
  // An Init of the key the responder takes under any name, named "n" and
  // `name` % 32 (CraftInit's choices 0x42, 0x01).
  Program& CraftNamedInit(Source source, std::uint32_t index, std::uint8_t name,
                          std::uint8_t step = 1) {
    Head(kCraftInit, source, step);
    bytes_.push_back(0x42);
    bytes_.push_back(0x01);
    for (int i = 0; i < 4; ++i)
      bytes_.push_back(static_cast<std::uint8_t>(index >> (8 * i)));
    bytes_.push_back(name);
    return *this;
  }
  Program& Restart(std::uint8_t which, std::uint8_t step = 1) {
    Head(kRestart, which, step);
    if (which == 0)
      bytes_.push_back(0);
    return *this;
  }
  const std::vector<std::uint8_t>& bytes() const { return bytes_; }

 private:
  void Head(Op op, int flags, std::uint8_t step) {
    bytes_.push_back(static_cast<std::uint8_t>(op | flags << 4));
    bytes_.push_back(step);
  }
  void Length(std::size_t n) { bytes_.push_back(static_cast<std::uint8_t>(n < 255 ? n : 255)); }
  Program& Plain(Op op, std::string_view payload, std::uint8_t step, std::uint8_t flags) {
    Head(op, flags, step);
    Length(payload.size());
    bytes_.insert(bytes_.end(), payload.begin(),
                  payload.begin() + (payload.size() < 255 ? payload.size() : 255));
    return *this;
  }
  std::vector<std::uint8_t> bytes_;
};

}  // namespace ratem::fuzz_session
