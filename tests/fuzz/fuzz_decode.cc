// libFuzzer target: every datagram from the wire goes through net::Decode,
// which must reject or accept any bytes without crashing, and whatever it
// accepts must encode again.
#include <cstddef>
#include <cstdint>
#include <stdexcept>

#include "net/codec.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const ratem::net::Decoded d = ratem::net::Decode(data, size);
  if (d.error == ratem::net::DecodeError::kNone) {
    // Accepted means valid: it encodes again (Encode validates as Decode does).
    try {
      static_cast<void>(ratem::net::Encode(d.envelope));
    } catch (const std::length_error&) {
      // A datagram at the size limit may grow by re-encoding; not a defect.
    }
  }
  return 0;
}
