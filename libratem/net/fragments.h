#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/time.h"
#include "ratem.pb.h"

namespace ratem::net {

// The most values a sensor sample may have in all: a SensorSample holds at
// most kMaxSampleValues (one datagram), a larger sample travels as
// SampleFragments (proto/ratem.proto) and is reassembled by the sensor port.
inline constexpr std::size_t kMaxScanValues = 4096;
// The most fragments of one sample.
inline constexpr std::size_t kMaxFragments = 16;
// The values a splitter puts in each fragment: with a fragment's header
// fields (at most 21 bytes more than a SensorSample's), t_s and a geometry,
// a fragment of 300 values stays below kMaxEnvelope; 4096 values take 14.
inline constexpr std::size_t kFragmentValues = 300;
// The samples the sensor port reassembles at once; a newer sample pushes out
// the oldest incomplete one.
inline constexpr std::size_t kMaxReassembling = 8;
// How long the sensor port waits for the rest of a sample after its first
// fragment, in the fragments' arrival times (a scanner at 1 Hz sends a whole
// scan well within it).
inline constexpr Duration kFragmentTimeout = 1.0;
// The longer wait of the daemon's heartbeat, on its loop's clock: a sample
// whose fragments stop coming is dropped (and counted) this long after its
// first, while a stall of the loop shorter than it never drops a sample whose
// last fragments still wait in the socket.
inline constexpr Duration kFragmentIdleTimeout = 10.0;

// A sensor sample, whole: what the sensor port hands the node.
struct WholeSample {
  std::vector<float> values;
  std::optional<double> t_s;
  std::optional<wire::ScanGeometry> geometry;
};

// The payloads of one sample: a single SensorSample when it has at most
// kMaxSampleValues values, else SampleFragments of kFragmentValues values
// (the last fewer), numbered `sample`. Each envelope gets only its payload:
// the caller sets sender, instance and a sequence number per datagram, then
// encodes. Throws std::invalid_argument for no values or more than
// kMaxScanValues.
std::vector<wire::Envelope> SplitSample(std::span<const float> values, std::optional<double> t_s,
                                        const wire::ScanGeometry* geometry, std::uint64_t sample);

// The sensor port's reassembly of fragmented samples. Pure: the time is a
// parameter. Bounded: at most kMaxReassembling samples of at most
// kMaxScanValues values each, their buffers kept from one sample to the next.
// Every fragment it takes is counted, and every one that does not end in a
// whole sample is counted once as refused, or with its sample as incomplete.
class FragmentAssembler {
 public:
  struct Counters {
    std::uint64_t fragments_in = 0;         // fragments handed to Add
    std::uint64_t samples_reassembled = 0;  // samples completed
    std::uint64_t samples_incomplete = 0;   // dropped incomplete: expired or pushed out
    std::uint64_t fragments_refused = 0;    // inconsistent with their sample, or a duplicate
  };
  enum class Verdict { kPending, kComplete, kRefused };

  FragmentAssembler();

  // One fragment that passed Decode, of `sender`'s instance `instance`.
  // kComplete: `out` holds the whole sample. kRefused: `why` says why. Drops
  // the samples older than kFragmentTimeout first.
  Verdict Add(std::string_view sender, std::uint64_t instance, const wire::SampleFragment& f,
              Time now, WholeSample& out, std::string& why);
  // Drops (and counts) the samples whose first fragment came more than
  // `timeout` before `now`; returns how many.
  std::size_t Expire(Time now, Duration timeout = kFragmentTimeout);

  std::size_t reassembling() const;
  const Counters& counters() const { return counters_; }

 private:
  struct Partial {
    bool used = false;
    std::string sender;
    std::uint64_t instance = 0;
    std::uint64_t sample = 0;
    std::uint32_t count = 0;
    std::uint32_t total = 0;
    std::uint32_t received = 0;
    Time first = 0.0;
    std::vector<float> values;           // total values, filled as fragments come
    std::vector<std::uint32_t> offsets;  // per index
    std::vector<std::uint32_t> sizes;    // per index; 0: not yet received
    std::optional<double> t_s;
    std::optional<wire::ScanGeometry> geometry;
  };

  Partial& Slot(std::string_view sender, std::uint64_t instance, const wire::SampleFragment& f,
                Time now);

  std::vector<Partial> slots_;  // kMaxReassembling
  Counters counters_;
};

}  // namespace ratem::net
