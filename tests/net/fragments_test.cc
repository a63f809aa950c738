#include "net/fragments.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "net/codec.h"

namespace ratem::net {
namespace {

std::vector<float> Ramp(std::size_t n) {
  std::vector<float> v(n);
  for (std::size_t i = 0; i < n; ++i)
    v[i] = 0.25f + 0.001f * static_cast<float>(i);
  return v;
}

wire::ScanGeometry Geometry() {
  wire::ScanGeometry g;
  g.set_first_angle_rad(-2.356);
  g.set_increment_rad(0.004363);
  g.set_max_range_m(30.0);
  return g;
}

// The fragments of a sample as a receiver gets them: encoded with the
// largest header (a 32-byte sender, the largest instance and sequence) under
// a key, then decoded.
std::vector<wire::SampleFragment> OverTheWire(const std::vector<float>& values) {
  const wire::ScanGeometry g = Geometry();
  Key key;
  key.bytes.fill(7);
  std::vector<wire::SampleFragment> out;
  std::uint64_t sequence = std::numeric_limits<std::uint64_t>::max() - 100;
  for (wire::Envelope& e :
       SplitSample(values, 1.7e9, &g, std::numeric_limits<std::uint64_t>::max())) {
    e.set_sender(std::string(32, 'x'));
    e.set_instance(std::numeric_limits<std::uint64_t>::max());
    e.set_sequence(++sequence);
    const std::vector<std::uint8_t> bytes = Encode(e, &key);
    EXPECT_LE(bytes.size(), kMaxDatagram);
    const Decoded d = Decode(bytes.data(), bytes.size(), &key);
    EXPECT_TRUE(d.ok()) << d.detail;
    EXPECT_TRUE(d.envelope.has_sample_fragment());
    out.push_back(d.envelope.sample_fragment());
  }
  return out;
}

TEST(SplitSampleTest, OneDatagramUpTo315ValuesThenFragments) {
  const std::vector<float> small = Ramp(kMaxSampleValues);
  const auto one = SplitSample(small, std::nullopt, nullptr, 1);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_TRUE(one[0].has_sensor_sample());
  EXPECT_EQ(one[0].sensor_sample().values_size(), static_cast<int>(kMaxSampleValues));

  const auto two = SplitSample(Ramp(kMaxSampleValues + 1), std::nullopt, nullptr, 1);
  ASSERT_EQ(two.size(), 2u);
  EXPECT_TRUE(two[0].has_sample_fragment());

  EXPECT_THROW(SplitSample({}, std::nullopt, nullptr, 1), std::invalid_argument);
  EXPECT_THROW(SplitSample(Ramp(kMaxScanValues + 1), std::nullopt, nullptr, 1),
               std::invalid_argument);
}

TEST(SplitSampleTest, The4096BeamScanFitsFourteenDatagramsWithTheLargestHeader) {
  const std::vector<wire::SampleFragment> f = OverTheWire(Ramp(kMaxScanValues));
  EXPECT_EQ(f.size(), 14u);
  EXPECT_TRUE(f[0].has_geometry());
  EXPECT_TRUE(f[0].has_t_s());
  EXPECT_FALSE(f[1].has_geometry());
}

TEST(FragmentAssemblerTest, ReassemblesInAnyOrder) {
  const std::vector<float> values = Ramp(1081);
  std::vector<wire::SampleFragment> f = OverTheWire(values);
  ASSERT_EQ(f.size(), 4u);
  std::mt19937 rng(3);
  FragmentAssembler a;
  for (int round = 0; round < 5; ++round) {
    std::shuffle(f.begin(), f.end(), rng);
    WholeSample out;
    std::string why;
    for (std::size_t i = 0; i < f.size(); ++i) {
      const auto v = a.Add("laser", 1, f[i], 10.0 + round, out, why);
      ASSERT_EQ(v, i + 1 < f.size() ? FragmentAssembler::Verdict::kPending
                                    : FragmentAssembler::Verdict::kComplete)
          << why;
    }
    EXPECT_EQ(out.values, values);
    ASSERT_TRUE(out.t_s);
    EXPECT_EQ(*out.t_s, 1.7e9);
    ASSERT_TRUE(out.geometry);
    EXPECT_EQ(out.geometry->increment_rad(), Geometry().increment_rad());
  }
  EXPECT_EQ(a.counters().samples_reassembled, 5u);
  EXPECT_EQ(a.counters().fragments_in, 20u);
  EXPECT_EQ(a.counters().samples_incomplete, 0u);
  EXPECT_EQ(a.reassembling(), 0u);
}

TEST(FragmentAssemblerTest, ALostFragmentExpiresTheSampleAndIsCounted) {
  const std::vector<wire::SampleFragment> f = OverTheWire(Ramp(700));
  ASSERT_EQ(f.size(), 3u);
  FragmentAssembler a;
  WholeSample out;
  std::string why;
  EXPECT_EQ(a.Add("laser", 1, f[0], 0.0, out, why), FragmentAssembler::Verdict::kPending);
  EXPECT_EQ(a.Add("laser", 1, f[2], 0.1, out, why), FragmentAssembler::Verdict::kPending);
  EXPECT_EQ(a.Expire(0.9), 0u);
  EXPECT_EQ(a.reassembling(), 1u);
  EXPECT_EQ(a.Expire(1.2), 1u);
  EXPECT_EQ(a.counters().samples_incomplete, 1u);
  // The missing fragment, too late: it starts a sample of its own, which
  // never completes either.
  EXPECT_EQ(a.Add("laser", 1, f[1], 1.3, out, why), FragmentAssembler::Verdict::kPending);
  EXPECT_EQ(a.Expire(5.0), 1u);
  EXPECT_EQ(a.counters().samples_incomplete, 2u);
  EXPECT_EQ(a.counters().samples_reassembled, 0u);
}

// The heartbeat's longer wait: a sample survives a stall of the loop that
// is shorter than it, whatever the arrival times say.
TEST(FragmentAssemblerTest, TheIdleWaitIsLongerThanTheArrivalWait) {
  const std::vector<wire::SampleFragment> f = OverTheWire(Ramp(700));
  FragmentAssembler a;
  WholeSample out;
  std::string why;
  EXPECT_EQ(a.Add("laser", 1, f[0], 0.0, out, why), FragmentAssembler::Verdict::kPending);
  EXPECT_EQ(a.Expire(5.0, kFragmentIdleTimeout), 0u);  // a 5 s stall
  EXPECT_EQ(a.Add("laser", 1, f[1], 0.01, out, why), FragmentAssembler::Verdict::kPending);
  EXPECT_EQ(a.Add("laser", 1, f[2], 0.02, out, why), FragmentAssembler::Verdict::kComplete);
  EXPECT_EQ(a.Add("laser", 1, f[0], 20.0, out, why), FragmentAssembler::Verdict::kPending);
  EXPECT_EQ(a.Expire(30.5, kFragmentIdleTimeout), 1u);
  EXPECT_EQ(a.counters().samples_incomplete, 1u);
}

TEST(FragmentAssemblerTest, RefusesDuplicatesAndInconsistentFragments) {
  std::vector<wire::SampleFragment> f = OverTheWire(Ramp(700));
  FragmentAssembler a;
  WholeSample out;
  std::string why;
  EXPECT_EQ(a.Add("laser", 1, f[0], 0.0, out, why), FragmentAssembler::Verdict::kPending);
  EXPECT_EQ(a.Add("laser", 1, f[0], 0.0, out, why), FragmentAssembler::Verdict::kRefused);
  EXPECT_NE(why.find("came twice"), std::string::npos) << why;
  wire::SampleFragment other = f[1];
  other.set_total(701);
  EXPECT_EQ(a.Add("laser", 1, other, 0.0, out, why), FragmentAssembler::Verdict::kRefused);
  EXPECT_NE(why.find("its first said"), std::string::npos) << why;
  // The same sample number of another sender or instance is another sample.
  EXPECT_EQ(a.Add("sonar", 1, f[1], 0.0, out, why), FragmentAssembler::Verdict::kPending);
  EXPECT_EQ(a.Add("laser", 2, f[1], 0.0, out, why), FragmentAssembler::Verdict::kPending);
  EXPECT_EQ(a.counters().fragments_refused, 2u);
  EXPECT_EQ(a.reassembling(), 3u);

  // Fragments that overlap: all present, but they do not tile the sample.
  FragmentAssembler b;
  wire::SampleFragment shifted = f[1];
  shifted.set_offset(f[1].offset() - 1);
  EXPECT_EQ(b.Add("laser", 1, f[0], 0.0, out, why), FragmentAssembler::Verdict::kPending);
  EXPECT_EQ(b.Add("laser", 1, shifted, 0.0, out, why), FragmentAssembler::Verdict::kPending);
  EXPECT_EQ(b.Add("laser", 1, f[2], 0.0, out, why), FragmentAssembler::Verdict::kRefused);
  EXPECT_NE(why.find("do not tile"), std::string::npos) << why;
  EXPECT_EQ(b.counters().samples_incomplete, 1u);
  EXPECT_EQ(b.reassembling(), 0u);
}

TEST(FragmentAssemblerTest, ANewerSamplePushesOutTheOldestWhenAllSlotsAreTaken) {
  FragmentAssembler a;
  WholeSample out;
  std::string why;
  std::vector<std::vector<wire::SampleFragment>> samples;
  for (std::uint64_t s = 1; s <= kMaxReassembling + 1; ++s) {
    auto envelopes = SplitSample(Ramp(400), std::nullopt, nullptr, s);
    std::vector<wire::SampleFragment> f;
    for (const wire::Envelope& e : envelopes)
      f.push_back(e.sample_fragment());
    EXPECT_EQ(a.Add("laser", 1, f[0], 0.01 * static_cast<double>(s), out, why),
              FragmentAssembler::Verdict::kPending);
    samples.push_back(f);
  }
  EXPECT_EQ(a.reassembling(), kMaxReassembling);
  EXPECT_EQ(a.counters().samples_incomplete, 1u);
  // Sample 1 was pushed out: its second fragment starts it again.
  EXPECT_EQ(a.Add("laser", 1, samples[0][1], 0.2, out, why), FragmentAssembler::Verdict::kPending);
  // The newest completes.
  EXPECT_EQ(a.Add("laser", 1, samples.back()[1], 0.2, out, why),
            FragmentAssembler::Verdict::kComplete);
  EXPECT_EQ(out.values.size(), 400u);
}

TEST(FragmentCodecTest, RefusesFragmentsOutsideTheLimits) {
  const wire::ScanGeometry g = Geometry();
  const wire::Envelope good = [&] {
    wire::Envelope e = SplitSample(Ramp(700), 3.0, &g, 5)[1];
    e.set_sender("laser");
    e.set_instance(1);
    e.set_sequence(1);
    return e;
  }();
  ASSERT_NO_THROW(Encode(good));
  const auto refused = [&](const std::function<void(wire::SampleFragment&)>& damage) {
    wire::Envelope e = good;
    damage(*e.mutable_sample_fragment());
    e.set_magic(kMagic);
    e.set_version(kVersion);
    std::string bytes;
    e.SerializeToString(&bytes);
    const Decoded d = Decode(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    return d.error == DecodeError::kInvalid;
  };
  EXPECT_TRUE(refused([](wire::SampleFragment& f) { f.set_sample(0); }));
  EXPECT_TRUE(refused([](wire::SampleFragment& f) { f.set_count(1); }));
  EXPECT_TRUE(refused([](wire::SampleFragment& f) { f.set_count(kMaxFragments + 1); }));
  EXPECT_TRUE(refused([](wire::SampleFragment& f) { f.set_index(f.count()); }));
  EXPECT_TRUE(refused([](wire::SampleFragment& f) { f.set_total(kMaxSampleValues); }));
  EXPECT_TRUE(refused([](wire::SampleFragment& f) { f.set_total(kMaxScanValues + 1); }));
  EXPECT_TRUE(refused([](wire::SampleFragment& f) { f.set_offset(f.total()); }));
  EXPECT_TRUE(refused([](wire::SampleFragment& f) { f.clear_values(); }));
  EXPECT_TRUE(refused([](wire::SampleFragment& f) { f.set_values(0, std::nanf("")); }));
  EXPECT_TRUE(refused([](wire::SampleFragment& f) { f.set_t_s(1.0); }));  // not fragment 0
  EXPECT_TRUE(refused([&](wire::SampleFragment& f) { *f.mutable_geometry() = g; }));
  EXPECT_FALSE(refused([](wire::SampleFragment&) {}));
}

}  // namespace
}  // namespace ratem::net
