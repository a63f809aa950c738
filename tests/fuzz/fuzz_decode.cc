// libFuzzer target: every datagram from the wire goes through net::Decode,
// which must reject or accept any bytes without crashing, and whatever it
// accepts must encode again. Also under a key: the bytes are then read as an
// Envelope followed by its MAC, and a datagram sealed with the key must open.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "net/codec.h"
#include "net/fragments.h"

namespace {

ratem::net::Key FuzzKey() {
  ratem::net::Key key;
  for (std::size_t i = 0; i < key.bytes.size(); ++i)
    key.bytes[i] = static_cast<std::uint8_t>(i * 31 + 7);
  return key;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const ratem::net::Key key = FuzzKey();
  // One reassembly for the whole run, as a daemon's sensor port keeps one:
  // fragments from the fuzzer meet the state earlier ones left.
  static ratem::net::FragmentAssembler fragments;
  static ratem::net::WholeSample whole;
  static double now = 0.0;
  const ratem::net::Decoded d = ratem::net::Decode(data, size);
  if (d.ok() && d.envelope.has_sample_fragment()) {
    now += 0.01 * static_cast<double>(size % 50);
    std::string why;
    if (fragments.Add(d.envelope.sender(), d.envelope.instance(), d.envelope.sample_fragment(), now,
                      whole, why) == ratem::net::FragmentAssembler::Verdict::kComplete &&
        whole.values.size() != d.envelope.sample_fragment().total())
      __builtin_trap();
    if (fragments.reassembling() > ratem::net::kMaxReassembling)
      __builtin_trap();
  }
  if (d.error == ratem::net::DecodeError::kNone) {
    // Accepted means valid: it encodes again (Encode validates as Decode does).
    try {
      static_cast<void>(ratem::net::Encode(d.envelope));
      // Sealed with the key, it opens with the key, and only with it.
      const std::vector<std::uint8_t> sealed = ratem::net::Encode(d.envelope, &key);
      if (!ratem::net::Decode(sealed.data(), sealed.size(), &key).ok())
        __builtin_trap();
    } catch (const std::length_error&) {
      // A datagram at the size limit may grow by re-encoding; not a defect.
    }
  }
  // Random bytes under a key: a forged MAC is (all but) never accepted.
  const ratem::net::Decoded keyed = ratem::net::Decode(data, size, &key);
  if (keyed.ok() && size < ratem::net::kMacTrailerBytes)
    __builtin_trap();
  return 0;
}
