#include "net/fragments.h"

#include <algorithm>
#include <stdexcept>

#include "net/codec.h"

namespace ratem::net {

std::vector<wire::Envelope> SplitSample(std::span<const float> values, std::optional<double> t_s,
                                        const wire::ScanGeometry* geometry, std::uint64_t sample) {
  if (values.empty() || values.size() > kMaxScanValues)
    throw std::invalid_argument("a sample of " + std::to_string(values.size()) +
                                " values: a sample has 1 to " + std::to_string(kMaxScanValues));
  std::vector<wire::Envelope> out;
  if (values.size() <= kMaxSampleValues) {
    wire::SensorSample* s = out.emplace_back().mutable_sensor_sample();
    s->mutable_values()->Add(values.begin(), values.end());
    if (t_s)
      s->set_t_s(*t_s);
    if (geometry != nullptr)
      *s->mutable_geometry() = *geometry;
    return out;
  }
  const std::size_t count = (values.size() + kFragmentValues - 1) / kFragmentValues;
  for (std::size_t i = 0; i < count; ++i) {
    wire::SampleFragment* f = out.emplace_back().mutable_sample_fragment();
    const std::size_t begin = i * kFragmentValues;
    const std::size_t end = std::min(values.size(), begin + kFragmentValues);
    f->set_sample(sample);
    f->set_index(static_cast<std::uint32_t>(i));
    f->set_count(static_cast<std::uint32_t>(count));
    f->set_offset(static_cast<std::uint32_t>(begin));
    f->set_total(static_cast<std::uint32_t>(values.size()));
    f->mutable_values()->Add(values.begin() + static_cast<std::ptrdiff_t>(begin),
                             values.begin() + static_cast<std::ptrdiff_t>(end));
    if (i == 0 && t_s)
      f->set_t_s(*t_s);
    if (i == 0 && geometry != nullptr)
      *f->mutable_geometry() = *geometry;
  }
  return out;
}

FragmentAssembler::FragmentAssembler() : slots_(kMaxReassembling) {}

std::size_t FragmentAssembler::reassembling() const {
  return static_cast<std::size_t>(
      std::count_if(slots_.begin(), slots_.end(), [](const Partial& p) { return p.used; }));
}

std::size_t FragmentAssembler::Expire(Time now, Duration timeout) {
  std::size_t expired = 0;
  for (Partial& p : slots_) {
    if (p.used && !(now - p.first <= timeout)) {
      p.used = false;
      ++expired;
    }
  }
  counters_.samples_incomplete += expired;
  return expired;
}

FragmentAssembler::Partial& FragmentAssembler::Slot(std::string_view sender, std::uint64_t instance,
                                                    const wire::SampleFragment& f, Time now) {
  Partial* free = nullptr;
  Partial* oldest = nullptr;
  for (Partial& p : slots_) {
    if (p.used && p.sample == f.sample() && p.instance == instance && p.sender == sender)
      return p;
    if (!p.used && free == nullptr)
      free = &p;
    if (p.used && (oldest == nullptr || p.first < oldest->first))
      oldest = &p;
  }
  Partial& p = free != nullptr ? *free : *oldest;
  if (free == nullptr)
    ++counters_.samples_incomplete;  // pushed out by a newer sample
  p.used = true;
  p.sender.assign(sender);
  p.instance = instance;
  p.sample = f.sample();
  p.count = f.count();
  p.total = f.total();
  p.received = 0;
  p.first = now;
  p.values.assign(f.total(), 0.0f);
  p.offsets.assign(f.count(), 0);
  p.sizes.assign(f.count(), 0);
  p.t_s.reset();
  p.geometry.reset();
  return p;
}

FragmentAssembler::Verdict FragmentAssembler::Add(std::string_view sender, std::uint64_t instance,
                                                  const wire::SampleFragment& f, Time now,
                                                  WholeSample& out, std::string& why) {
  ++counters_.fragments_in;
  Expire(now);
  Partial& p = Slot(sender, instance, f, now);
  if (f.count() != p.count || f.total() != p.total) {
    ++counters_.fragments_refused;
    why = "a fragment of sample " + std::to_string(f.sample()) + " says " +
          std::to_string(f.count()) + " fragments of " + std::to_string(f.total()) +
          " values, its first said " + std::to_string(p.count) + " of " + std::to_string(p.total);
    return Verdict::kRefused;
  }
  if (p.sizes[f.index()] != 0) {
    ++counters_.fragments_refused;
    why = "fragment " + std::to_string(f.index()) + " of sample " + std::to_string(f.sample()) +
          " came twice";
    return Verdict::kRefused;
  }
  // Decode checked offset + values <= total, so the copy stays in the buffer.
  std::copy(f.values().begin(), f.values().end(), p.values.begin() + f.offset());
  p.offsets[f.index()] = f.offset();
  p.sizes[f.index()] = static_cast<std::uint32_t>(f.values_size());
  if (f.index() == 0) {
    if (f.has_t_s())
      p.t_s = f.t_s();
    if (f.has_geometry())
      p.geometry = f.geometry();
  }
  if (++p.received < p.count)
    return Verdict::kPending;
  p.used = false;
  std::uint32_t end = 0;
  for (std::uint32_t i = 0; i < p.count; ++i) {
    if (p.offsets[i] != end) {
      ++counters_.samples_incomplete;
      why = "the fragments of sample " + std::to_string(f.sample()) +
            " do not tile its values (fragment " + std::to_string(i) + " starts at " +
            std::to_string(p.offsets[i]) + ", not " + std::to_string(end) + ")";
      return Verdict::kRefused;
    }
    end += p.sizes[i];
  }
  if (end != p.total) {
    ++counters_.samples_incomplete;
    why = "the fragments of sample " + std::to_string(f.sample()) + " hold " + std::to_string(end) +
          " of its " + std::to_string(p.total) + " values";
    return Verdict::kRefused;
  }
  ++counters_.samples_reassembled;
  out.values.swap(p.values);  // the caller's buffer becomes the slot's next one
  out.t_s = p.t_s;
  out.geometry = p.geometry;
  return Verdict::kComplete;
}

}  // namespace ratem::net
