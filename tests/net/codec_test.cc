#include "net/codec.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace ratem::net {
namespace {

using wire::Envelope;

Envelope Base() {
  return MakeEnvelope("laser", 0x1234567890ABCDEFull, 42);
}

Envelope WithHello() {
  Envelope e = Base();
  wire::Hello* h = e.mutable_hello();
  h->set_listen("127.0.0.1:7100");
  h->set_reply(true);
  wire::PeerAddress* p = h->add_known();
  p->set_name("sonar");
  p->set_address("10.0.0.2:7100");
  return e;
}

Envelope WithHeartbeat() {
  Envelope e = Base();
  e.mutable_heartbeat()->set_listen("host-a:7100");
  return e;
}

Envelope WithBye() {
  Envelope e = Base();
  e.mutable_bye();
  return e;
}

Envelope WithActivation() {
  Envelope e = Base();
  wire::Activation* a = e.mutable_activation();
  a->set_receptor(17);
  a->set_activity(0.93);
  a->set_age_s(0.0021);
  return e;
}

Envelope WithStatusRequest() {
  Envelope e = Base();
  e.mutable_status_request()->set_nonce(99);
  return e;
}

wire::PeerStatus Peer(int i) {
  wire::PeerStatus p;
  p.set_name("peer" + std::to_string(i));
  p.set_address("192.168.100." + std::to_string(i % 250) + ":71" + std::to_string(i % 100));
  p.set_alive(i % 2 == 0);
  p.set_last_heard_s(0.5 * i);
  p.set_activations_received(1000u + static_cast<unsigned>(i));
  p.set_datagrams_lost(static_cast<unsigned>(i));
  return p;
}

Envelope WithStatusReply(int peers) {
  Envelope e = Base();
  wire::StatusReply* s = e.mutable_status_reply();
  s->set_nonce(99);
  s->set_name("laser");
  s->set_instance(7);
  s->set_uptime_s(12.5);
  s->set_samples_in(1000);
  s->set_events_in(100);
  s->set_cells(12);
  s->set_receptors(20);
  s->set_internal_edges(30);
  s->set_cross_edges(4);
  s->set_h(0.75);
  s->set_hits(60);
  s->set_predictions(80);
  s->set_recognised(true);
  s->set_datagrams_rx(500);
  s->set_datagrams_tx(400);
  s->set_datagrams_malformed(3);
  s->set_latency_p50_us(12.0);
  s->set_latency_p99_us(40.0);
  s->set_latency_max_us(90.0);
  s->set_deadline_misses(1);
  s->set_inputs_rejected(2);
  for (int i = 0; i < peers; ++i)
    *s->add_peers() = Peer(i);
  return e;
}

Envelope WithSensorSample(std::size_t n) {
  Envelope e = Base();
  wire::SensorSample* s = e.mutable_sensor_sample();
  for (std::size_t i = 0; i < n; ++i)
    s->add_values(0.25 * static_cast<double>(i) - 3.0);
  s->set_t_s(1234.5);
  return e;
}

Envelope WithEventSample() {
  Envelope e = Base();
  e.mutable_event_sample()->set_event(5);
  e.mutable_event_sample()->set_t_s(3.25);
  return e;
}

std::vector<Envelope> EveryPayload() {
  return {WithHello(),         WithHeartbeat(),    WithBye(),           WithActivation(),
          WithStatusRequest(), WithStatusReply(3), WithSensorSample(4), WithEventSample()};
}

Decoded DecodeBytes(const std::vector<std::uint8_t>& bytes) {
  return Decode(bytes.data(), bytes.size());
}

// Serialises without Encode's checks, to build bad datagrams.
std::vector<std::uint8_t> Raw(const Envelope& e) {
  std::string s = e.SerializeAsString();
  return {s.begin(), s.end()};
}

Envelope Stamped(Envelope e) {
  e.set_magic(kMagic);
  e.set_version(kVersion);
  return e;
}

DecodeError ErrorOf(const Envelope& e) {
  return DecodeBytes(Raw(Stamped(e))).error;
}

TEST(CodecTest, EveryPayloadRoundTrips) {
  for (const Envelope& e : EveryPayload()) {
    SCOPED_TRACE(e.ShortDebugString());
    const std::vector<std::uint8_t> bytes = Encode(e);
    EXPECT_LE(bytes.size(), kMaxDatagram);
    const Decoded d = DecodeBytes(bytes);
    ASSERT_TRUE(d.ok()) << d.detail;
    EXPECT_EQ(d.error, DecodeError::kNone);
    EXPECT_EQ(d.envelope.magic(), kMagic);
    EXPECT_EQ(d.envelope.version(), kVersion);
    EXPECT_EQ(d.envelope.payload_case(), e.payload_case());
    EXPECT_EQ(d.envelope.SerializeAsString(), Stamped(e).SerializeAsString());
    EXPECT_EQ(d.envelope.sender(), "laser");
    EXPECT_EQ(d.envelope.instance(), 0x1234567890ABCDEFull);
    EXPECT_EQ(d.envelope.sequence(), 42u);
  }
  const Decoded a = DecodeBytes(Encode(WithActivation()));
  EXPECT_EQ(a.envelope.activation().receptor(), 17u);
  EXPECT_EQ(a.envelope.activation().activity(), 0.93);
  EXPECT_EQ(a.envelope.activation().age_s(), 0.0021);
  const Decoded s = DecodeBytes(Encode(WithSensorSample(4)));
  ASSERT_EQ(s.envelope.sensor_sample().values_size(), 4);
  EXPECT_EQ(s.envelope.sensor_sample().values(3), -2.25);
  EXPECT_TRUE(s.envelope.sensor_sample().has_t_s());
  Envelope no_time = WithEventSample();
  no_time.mutable_event_sample()->clear_t_s();
  EXPECT_FALSE(DecodeBytes(Encode(no_time)).envelope.event_sample().has_t_s());
}

TEST(CodecTest, ErrorNames) {
  EXPECT_STREQ(DecodeErrorName(DecodeError::kNone), "none");
  EXPECT_STREQ(DecodeErrorName(DecodeError::kOversized), "oversized");
  EXPECT_STREQ(DecodeErrorName(DecodeError::kMalformed), "malformed");
  EXPECT_STREQ(DecodeErrorName(DecodeError::kWrongMagic), "wrong_magic");
  EXPECT_STREQ(DecodeErrorName(DecodeError::kUnknownVersion), "unknown_version");
  EXPECT_STREQ(DecodeErrorName(DecodeError::kInvalid), "invalid");
}

TEST(CodecTest, OversizedIsRejectedWithoutParsing) {
  // A valid envelope padded with an unknown field to 1401 bytes.
  Envelope e = Stamped(WithBye());
  std::vector<std::uint8_t> bytes = Raw(e);
  const std::size_t pad = kMaxDatagram + 1 - bytes.size() - 4;
  bytes.push_back(static_cast<std::uint8_t>((100 << 3) | 2) | 0x80);  // field 100, bytes
  bytes.push_back(static_cast<std::uint8_t>(100 >> 4));
  ASSERT_LT(pad, 16384u);
  bytes.push_back(static_cast<std::uint8_t>(pad & 0x7F) | 0x80);
  bytes.push_back(static_cast<std::uint8_t>(pad >> 7));
  bytes.resize(kMaxDatagram + 1, 0);
  ASSERT_EQ(bytes.size(), 1401u);
  EXPECT_EQ(DecodeBytes(bytes).error, DecodeError::kOversized);
  // Random bytes too: the size check comes first.
  std::vector<std::uint8_t> junk(1401, 0xFF);
  EXPECT_EQ(DecodeBytes(junk).error, DecodeError::kOversized);
  // The same bytes at 1400 are parsed.
  junk.resize(kMaxDatagram);
  EXPECT_NE(DecodeBytes(junk).error, DecodeError::kOversized);
  // A 1400-byte valid datagram is accepted.
  std::vector<std::uint8_t> exact = Raw(e);
  const std::size_t pad2 = kMaxDatagram - exact.size() - 4;
  exact.push_back(static_cast<std::uint8_t>((100 << 3) | 2) | 0x80);
  exact.push_back(static_cast<std::uint8_t>(100 >> 4));
  exact.push_back(static_cast<std::uint8_t>(pad2 & 0x7F) | 0x80);
  exact.push_back(static_cast<std::uint8_t>(pad2 >> 7));
  exact.resize(kMaxDatagram, 0);
  EXPECT_TRUE(DecodeBytes(exact).ok()) << DecodeBytes(exact).detail;
}

TEST(CodecTest, NonProtobufBytesAreMalformed) {
  const std::vector<std::uint8_t> junk = {0xFF, 0xFF, 0xFF, 0xFF, 0xFF};
  const Decoded d = DecodeBytes(junk);
  EXPECT_EQ(d.error, DecodeError::kMalformed);
  EXPECT_FALSE(d.ok());
  EXPECT_FALSE(d.detail.empty());
  // A length-delimited field running past the end.
  const std::vector<std::uint8_t> cut = {0x1A, 0x10, 'a', 'b'};
  EXPECT_EQ(DecodeBytes(cut).error, DecodeError::kMalformed);
}

TEST(CodecTest, WrongMagicAndVersion) {
  Envelope e = Stamped(WithBye());
  e.set_magic(0x5241544E);
  EXPECT_EQ(DecodeBytes(Raw(e)).error, DecodeError::kWrongMagic);
  e.clear_magic();
  EXPECT_EQ(DecodeBytes(Raw(e)).error, DecodeError::kWrongMagic);
  EXPECT_EQ(Decode(nullptr, 0).error, DecodeError::kWrongMagic);
  e = Stamped(WithBye());
  e.set_version(2);
  const Decoded d = DecodeBytes(Raw(e));
  EXPECT_EQ(d.error, DecodeError::kUnknownVersion);
  EXPECT_NE(d.detail.find('2'), std::string::npos);
  e.set_version(0);
  EXPECT_EQ(DecodeBytes(Raw(e)).error, DecodeError::kUnknownVersion);
  // Magic is checked before version.
  e.set_magic(1);
  EXPECT_EQ(DecodeBytes(Raw(e)).error, DecodeError::kWrongMagic);
}

TEST(CodecTest, SenderMustBeAModalityName) {
  for (const std::string& bad :
       {std::string(), std::string("has space"), std::string("a/b"), std::string(33, 'x'),
        std::string("caf\xC3\xA9"), std::string("\xFF"), std::string("a\0b", 3)}) {
    Envelope e = WithBye();
    e.set_sender(bad);
    EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid) << "'" << bad << "'";
    EXPECT_THROW(Encode(e), std::invalid_argument);
  }
  Envelope e = WithBye();
  e.set_sender(std::string(32, 'x'));
  EXPECT_EQ(ErrorOf(e), DecodeError::kNone);
  e.set_sender("Az09_.-");
  EXPECT_EQ(ErrorOf(e), DecodeError::kNone);
}

TEST(CodecTest, PayloadIsRequired) {
  const Envelope e = Base();
  const Decoded d = DecodeBytes(Raw(Stamped(e)));
  EXPECT_EQ(d.error, DecodeError::kInvalid);
  EXPECT_EQ(d.detail, "no payload");
  EXPECT_THROW(Encode(e), std::invalid_argument);
}

TEST(CodecTest, NonFiniteDoublesAreInvalid) {
  for (const double bad :
       {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
        -std::numeric_limits<double>::infinity()}) {
    std::vector<Envelope> cases;
    cases.push_back(WithActivation());
    cases.back().mutable_activation()->set_activity(bad);
    cases.push_back(WithActivation());
    cases.back().mutable_activation()->set_age_s(bad);
    cases.push_back(WithSensorSample(4));
    cases.back().mutable_sensor_sample()->set_values(2, bad);
    cases.push_back(WithSensorSample(4));
    cases.back().mutable_sensor_sample()->set_t_s(bad);
    cases.push_back(WithEventSample());
    cases.back().mutable_event_sample()->set_t_s(bad);
    cases.push_back(WithStatusReply(2));
    cases.back().mutable_status_reply()->set_uptime_s(bad);
    cases.push_back(WithStatusReply(2));
    cases.back().mutable_status_reply()->set_h(bad);
    cases.push_back(WithStatusReply(2));
    cases.back().mutable_status_reply()->set_latency_p50_us(bad);
    cases.push_back(WithStatusReply(2));
    cases.back().mutable_status_reply()->set_latency_p99_us(bad);
    cases.push_back(WithStatusReply(2));
    cases.back().mutable_status_reply()->set_latency_max_us(bad);
    cases.push_back(WithStatusReply(2));
    cases.back().mutable_status_reply()->mutable_peers(1)->set_last_heard_s(bad);
    for (const Envelope& e : cases) {
      EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid) << e.ShortDebugString();
      EXPECT_THROW(Encode(e), std::invalid_argument);
    }
  }
}

TEST(CodecTest, ActivationRanges) {
  const auto with = [](double activity, double age) {
    Envelope e = WithActivation();
    e.mutable_activation()->set_activity(activity);
    e.mutable_activation()->set_age_s(age);
    return ErrorOf(e);
  };
  EXPECT_EQ(with(0.0, 0.0), DecodeError::kNone);
  EXPECT_EQ(with(1.0, 3600.0), DecodeError::kNone);
  EXPECT_EQ(with(-0.001, 0.0), DecodeError::kInvalid);
  EXPECT_EQ(with(1.001, 0.0), DecodeError::kInvalid);
  EXPECT_EQ(with(0.5, -0.001), DecodeError::kInvalid);
  EXPECT_EQ(with(0.5, 3600.001), DecodeError::kInvalid);
  Envelope timed = WithActivation();
  timed.mutable_activation()->set_t_s(1234.5);
  EXPECT_EQ(ErrorOf(timed), DecodeError::kNone);
  timed.mutable_activation()->set_t_s(std::numeric_limits<double>::infinity());
  EXPECT_EQ(ErrorOf(timed), DecodeError::kInvalid);
}

TEST(CodecTest, SensorSampleSize) {
  EXPECT_EQ(ErrorOf(WithSensorSample(0)), DecodeError::kInvalid);
  EXPECT_THROW(Encode(WithSensorSample(0)), std::invalid_argument);
  EXPECT_EQ(ErrorOf(WithSensorSample(1)), DecodeError::kNone);

  // The largest envelope header: a 32-byte sender and the largest instance and
  // sequence, and a beam geometry.
  Envelope e = WithSensorSample(kMaxSampleValues);
  wire::ScanGeometry* g = e.mutable_sensor_sample()->mutable_geometry();
  g->set_first_angle_rad(-1.5707963267948966);
  g->set_increment_rad(0.017453292519943295);
  g->set_max_range_m(81.83);
  e.set_sender(std::string(32, 's'));
  e.set_instance(std::numeric_limits<std::uint64_t>::max());
  e.set_sequence(std::numeric_limits<std::uint64_t>::max());
  const std::vector<std::uint8_t> bytes = Encode(e);
  EXPECT_LE(bytes.size(), kMaxEnvelope);
  EXPECT_GT(bytes.size(), kMaxEnvelope - 8);  // one more value would not fit
  EXPECT_TRUE(DecodeBytes(bytes).ok());

  e.mutable_sensor_sample()->add_values(1.0);
  EXPECT_GT(Stamped(e).ByteSizeLong(), kMaxEnvelope);
  EXPECT_THROW(Encode(e), std::invalid_argument);
  // With a short header one more value would fit in bytes, and is still refused.
  Envelope small = WithSensorSample(kMaxSampleValues + 1);
  EXPECT_LE(Stamped(small).ByteSizeLong(), kMaxEnvelope);
  EXPECT_EQ(ErrorOf(small), DecodeError::kInvalid);
  EXPECT_THROW(Encode(small), std::invalid_argument);
}

TEST(CodecTest, SampleGeometryAndResultAlignmentMustBeFinite) {
  Envelope e = WithSensorSample(3);
  e.mutable_sensor_sample()->mutable_geometry()->set_increment_rad(0.01);
  e.mutable_sensor_sample()->mutable_geometry()->set_max_range_m(8.0);
  EXPECT_EQ(ErrorOf(e), DecodeError::kNone);
  e.mutable_sensor_sample()->mutable_geometry()->set_first_angle_rad(
      std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);
  EXPECT_THROW(Encode(e), std::invalid_argument);

  Envelope r = Base();
  wire::Alignment* a = r.mutable_result()->mutable_alignment();
  a->set_dx_m(0.3);
  a->set_dtheta_rad(-0.1);
  a->set_quality(1.0);
  EXPECT_EQ(ErrorOf(r), DecodeError::kNone);
  a->set_quality(1.01);
  EXPECT_EQ(ErrorOf(r), DecodeError::kInvalid);
  a->set_quality(0.5);
  a->set_dy_m(std::numeric_limits<double>::infinity());
  EXPECT_EQ(ErrorOf(r), DecodeError::kInvalid);
}

TEST(CodecTest, EventSampleMustNotBeNegative) {
  Envelope e = WithEventSample();
  e.mutable_event_sample()->set_event(-1);
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);
  EXPECT_THROW(Encode(e), std::invalid_argument);
  e.mutable_event_sample()->set_event(0);
  EXPECT_EQ(ErrorOf(e), DecodeError::kNone);
  e.mutable_event_sample()->set_event(std::numeric_limits<std::int64_t>::max());
  EXPECT_EQ(ErrorOf(e), DecodeError::kNone);
}

TEST(CodecTest, AResultsEventsMustNotBeNegative) {
  Envelope e = Base();
  wire::Result* r = e.mutable_result();
  r->set_event(3);
  r->set_activity(0.9);
  r->set_predicted(true);
  r->set_predicted_event(4);
  r->set_prediction_source(wire::PREDICTION_SOURCE_WINNER);
  EXPECT_EQ(ErrorOf(e), DecodeError::kNone);  // no forecast: the field is absent
  r->set_forecast_event(0);
  EXPECT_EQ(ErrorOf(e), DecodeError::kNone);
  r->set_forecast_event(-1);
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);
  EXPECT_THROW(Encode(e), std::invalid_argument);
  r->set_forecast_event(5);
  r->set_predicted_event(-2);
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);
}

// A result names a source only with a prediction, and only a source the
// protocol knows; a prediction without one comes from an older sender.
TEST(CodecTest, AResultsPredictionSourceIsCheckedAgainstItsPrediction) {
  Envelope e = Base();
  wire::Result* r = e.mutable_result();
  r->set_event(3);
  r->set_activity(0.9);
  EXPECT_EQ(ErrorOf(e), DecodeError::kNone);  // no prediction, no source
  r->set_prediction_source(wire::PREDICTION_SOURCE_CARRIED);
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);  // a source without a prediction
  EXPECT_THROW(Encode(e), std::invalid_argument);
  r->set_predicted(true);
  for (const wire::PredictionSource source :
       {wire::PREDICTION_SOURCE_WINNER, wire::PREDICTION_SOURCE_FRONT,
        wire::PREDICTION_SOURCE_SIBLING, wire::PREDICTION_SOURCE_CARRIED}) {
    r->set_prediction_source(source);
    EXPECT_EQ(ErrorOf(e), DecodeError::kNone) << source;
  }
  // A prediction without a source: a sender from before the field, still read.
  r->set_prediction_source(wire::PREDICTION_SOURCE_NONE);
  EXPECT_EQ(ErrorOf(e), DecodeError::kNone);
  r->set_prediction_source(static_cast<wire::PredictionSource>(5));  // unknown, kept by proto3
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);
  r->set_prediction_source(static_cast<wire::PredictionSource>(-1));
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);
}

// A status reply's counts by source come four each, or not at all, and no
// source has more hits than predictions.
TEST(CodecTest, AStatusReplysCountsBySourceAreChecked) {
  Envelope e = WithStatusReply(1);
  wire::StatusReply* s = e.mutable_status_reply();
  EXPECT_EQ(ErrorOf(e), DecodeError::kNone);  // none
  for (int i = 0; i < kStatusSources; ++i) {
    s->add_predictions_by_source(10);
    s->add_hits_by_source(3);
  }
  EXPECT_EQ(ErrorOf(e), DecodeError::kNone);
  s->set_hits_by_source(2, 11);
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);
  EXPECT_THROW(Encode(e), std::invalid_argument);
  s->set_hits_by_source(2, 10);
  EXPECT_EQ(ErrorOf(e), DecodeError::kNone);
  s->add_predictions_by_source(1);
  s->add_hits_by_source(0);
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);  // five
  s->mutable_predictions_by_source()->RemoveLast();
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);  // four and five
  s->mutable_hits_by_source()->RemoveLast();
  s->mutable_hits_by_source()->RemoveLast();
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);  // four and three
}

// The fuzzer's seeds (tests/fuzz/corpus/decode, written by fuzz_seeds) are
// valid datagrams of every payload kind, so that it starts inside the codec.
TEST(CodecTest, TheFuzzSeedsAreValidDatagrams) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(RATEM_SOURCE_DIR) / "tests/fuzz/corpus/decode";
  int seeds = 0;
  for (const fs::directory_entry& f : fs::directory_iterator(dir)) {
    std::ifstream in(f.path(), std::ios::binary);
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                          std::istreambuf_iterator<char>());
    const Decoded d = DecodeBytes(bytes);
    EXPECT_EQ(d.error, DecodeError::kNone) << f.path() << ": " << d.detail;
    ++seeds;
  }
  EXPECT_GE(seeds, 9);
}

TEST(CodecTest, ListenAddresses) {
  const auto hello = [](const std::string& listen) {
    Envelope e = WithHello();
    e.mutable_hello()->set_listen(listen);
    return ErrorOf(e);
  };
  const auto heartbeat = [](const std::string& listen) {
    Envelope e = WithHeartbeat();
    e.mutable_heartbeat()->set_listen(listen);
    return ErrorOf(e);
  };
  for (const auto& check : {std::function<DecodeError(const std::string&)>(hello),
                            std::function<DecodeError(const std::string&)>(heartbeat)}) {
    EXPECT_EQ(check(""), DecodeError::kNone);
    EXPECT_EQ(check("127.0.0.1:1"), DecodeError::kNone);
    EXPECT_EQ(check("localhost:65535"), DecodeError::kNone);
    EXPECT_EQ(check("[::1]:7100"), DecodeError::kNone);
    EXPECT_EQ(check("localhost"), DecodeError::kInvalid);
    EXPECT_EQ(check("localhost:0"), DecodeError::kInvalid);
    EXPECT_EQ(check("localhost:65536"), DecodeError::kInvalid);
    EXPECT_EQ(check(":7100"), DecodeError::kInvalid);
    EXPECT_EQ(check("local host:7100"), DecodeError::kInvalid);
    EXPECT_EQ(check(std::string(60, 'h') + ":7100"), DecodeError::kInvalid);  // 65 bytes
    EXPECT_EQ(check(std::string(59, 'h') + ":7100"), DecodeError::kNone);     // 64 bytes
  }
}

TEST(CodecTest, PeerStrings) {
  const std::string longest(kMaxFieldString, 'n');
  const std::string too_long(kMaxFieldString + 1, 'n');
  Envelope e = WithHello();
  e.mutable_hello()->mutable_known(0)->set_name(longest);
  e.mutable_hello()->mutable_known(0)->set_address(longest);
  EXPECT_EQ(ErrorOf(e), DecodeError::kNone);
  e.mutable_hello()->mutable_known(0)->set_name(too_long);
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);
  e = WithHello();
  e.mutable_hello()->mutable_known(0)->set_address(too_long);
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);
  e = WithHello();
  e.mutable_hello()->mutable_known(0)->set_name("bell\a");
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);

  e = WithStatusReply(2);
  e.mutable_status_reply()->mutable_peers(1)->set_name(longest);
  e.mutable_status_reply()->mutable_peers(1)->set_address(longest);
  EXPECT_EQ(ErrorOf(e), DecodeError::kNone);
  e.mutable_status_reply()->mutable_peers(1)->set_name(too_long);
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);
  EXPECT_THROW(Encode(e), std::invalid_argument);
  e = WithStatusReply(2);
  e.mutable_status_reply()->mutable_peers(0)->set_address(too_long);
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);
  e = WithStatusReply(2);
  e.mutable_status_reply()->mutable_peers(0)->set_address("\xFF\xFE");
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);
  e = WithStatusReply(0);
  e.mutable_status_reply()->set_name(too_long);
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);
}

TEST(CodecTest, AtMost32KnownPeers) {
  Envelope e = Base();
  for (int i = 0; i < 33; ++i) {
    wire::PeerAddress* p = e.mutable_hello()->add_known();
    p->set_name("p" + std::to_string(i));
    p->set_address("h:" + std::to_string(7000 + i));
  }
  ASSERT_LE(Stamped(e).ByteSizeLong(), kMaxDatagram);
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);
  EXPECT_THROW(Encode(e), std::invalid_argument);
  e.mutable_hello()->mutable_known()->RemoveLast();
  EXPECT_EQ(ErrorOf(e), DecodeError::kNone);
}

TEST(CodecTest, EncodeRefusesOversizedEnvelopes) {
  Envelope e = WithStatusReply(100);
  ASSERT_GT(Stamped(e).ByteSizeLong(), kMaxDatagram);
  EXPECT_THROW(Encode(e), std::length_error);
}

TEST(CodecTest, StatusReplyDropsTrailingPeersToFit) {
  const Envelope e = WithStatusReply(100);
  const std::vector<std::uint8_t> bytes = EncodeStatusReply(e).value();
  EXPECT_LE(bytes.size(), kMaxEnvelope);
  const Decoded d = DecodeBytes(bytes);
  ASSERT_TRUE(d.ok()) << d.detail;
  const wire::StatusReply& s = d.envelope.status_reply();
  ASSERT_GT(s.peers_size(), 0);
  ASSERT_LT(s.peers_size(), 100);
  EXPECT_EQ(s.peers_size() + static_cast<int>(s.peers_omitted()), 100);
  for (int i = 0; i < s.peers_size(); ++i)
    EXPECT_EQ(s.peers(i).name(), "peer" + std::to_string(i));
  // Maximal: one more peer would not fit.
  Envelope more = Stamped(e);
  more.mutable_status_reply()->mutable_peers()->DeleteSubrange(s.peers_size() + 1,
                                                               100 - s.peers_size() - 1);
  more.mutable_status_reply()->set_peers_omitted(s.peers_omitted() - 1);
  EXPECT_GT(more.ByteSizeLong(), kMaxEnvelope);
  // A reply that fits is unchanged; a previous count of omitted peers is kept.
  Envelope few = WithStatusReply(3);
  few.mutable_status_reply()->set_peers_omitted(5);
  const Decoded f = DecodeBytes(EncodeStatusReply(few).value());
  EXPECT_EQ(f.envelope.status_reply().peers_size(), 3);
  EXPECT_EQ(f.envelope.status_reply().peers_omitted(), 5u);
  EXPECT_THROW(EncodeStatusReply(WithBye()), std::invalid_argument);
}

TEST(CodecTest, StatusReplyIsNeverLargerThanItsRequest) {
  // The padded request of ratemctl has room for the largest reply without peers.
  EXPECT_LE(LargestStatusReplyWithoutPeers(), kStatusRequestSize);
  const std::vector<std::uint8_t> request = EncodeStatusRequest("ratemctl", 7, 99);
  EXPECT_EQ(request.size(), kStatusRequestSize);
  const Decoded r = DecodeBytes(request);
  ASSERT_TRUE(r.ok()) << r.detail;
  EXPECT_EQ(r.envelope.status_request().nonce(), 99u);
  for (const std::size_t limit : {kMaxEnvelope, std::size_t{700}, std::size_t{300}}) {
    const auto bytes = EncodeStatusReply(WithStatusReply(40), limit);
    ASSERT_TRUE(bytes.has_value()) << limit;
    EXPECT_LE(bytes->size(), limit);
    const Decoded d = DecodeBytes(*bytes);
    ASSERT_TRUE(d.ok());
    EXPECT_EQ(d.envelope.status_reply().peers_size() +
                  static_cast<int>(d.envelope.status_reply().peers_omitted()),
              40);
  }
  // A short request gets no reply at all.
  EXPECT_FALSE(EncodeStatusReply(WithStatusReply(0), 12).has_value());
}

TEST(CodecTest, MacAuthenticatesTheWholeDatagram) {
  Key key;
  for (std::size_t i = 0; i < key.bytes.size(); ++i)
    key.bytes[i] = static_cast<std::uint8_t>(i * 7 + 1);
  Key other = key;
  other.bytes[5] ^= 1;
  const std::vector<std::uint8_t> plain = Encode(WithHello());
  const std::vector<std::uint8_t> sealed = Encode(WithHello(), &key);
  ASSERT_EQ(sealed.size(), plain.size() + kMacTrailerBytes);
  EXPECT_TRUE(Decode(sealed.data(), sealed.size(), &key).ok());
  EXPECT_EQ(Decode(sealed.data(), sealed.size(), &other).error, DecodeError::kBadMac);
  // No MAC, a short datagram, or any one byte changed: refused before parsing.
  EXPECT_EQ(Decode(plain.data(), plain.size(), &key).error, DecodeError::kBadMac);
  EXPECT_EQ(Decode(sealed.data(), 10, &key).error, DecodeError::kBadMac);
  for (std::size_t i = 0; i < sealed.size(); ++i) {
    std::vector<std::uint8_t> bad = sealed;
    bad[i] ^= 0x40;
    EXPECT_EQ(Decode(bad.data(), bad.size(), &key).error, DecodeError::kBadMac) << i;
  }
  // A keyed datagram read without a key is refused for its MAC field.
  EXPECT_EQ(Decode(sealed.data(), sealed.size()).error, DecodeError::kBadMac);
  // The largest envelope with its MAC is still one datagram.
  Envelope big = WithSensorSample(kMaxSampleValues);
  big.set_sender(std::string(32, 's'));
  big.set_sequence(std::numeric_limits<std::uint64_t>::max());
  EXPECT_LE(Encode(big, &key).size(), kMaxDatagram);
}

// Without a key a receiver refuses every keyed datagram, whatever the MAC's
// bytes happen to be. (When the MAC was bare bytes after the Envelope, about
// one in twenty of them parsed as more fields: a keyed result was accepted by a
// client without the key.)
TEST(CodecTest, AKeyedDatagramIsAlwaysRefusedWithoutTheKey) {
  std::mt19937 random(17);
  int refused = 0;
  const int n = 5000;
  for (int i = 0; i < n; ++i) {
    Key key;
    for (std::uint8_t& b : key.bytes)
      b = static_cast<std::uint8_t>(random());
    Envelope e = WithHello();
    e.set_sequence(random());
    const std::vector<std::uint8_t> sealed = Encode(e, &key);
    const Decoded d = Decode(sealed.data(), sealed.size());
    refused += d.error == DecodeError::kBadMac;
    ASSERT_TRUE(Decode(sealed.data(), sealed.size(), &key).ok());
  }
  EXPECT_EQ(refused, n);
  // Only the codec writes the MAC field: inside the authenticated bytes it is
  // refused, and an envelope that carries one does not encode.
  Envelope e = WithHello();
  e.set_mac(std::string(kMacBytes, 'm'));
  EXPECT_THROW(Encode(e), std::invalid_argument);
}

TEST(CodecTest, ReceiverMustBeAModalityNameWhenSet) {
  Envelope e = WithHello();
  e.set_receiver("sonar");
  EXPECT_EQ(ErrorOf(e), DecodeError::kNone);
  e.set_receiver("no spaces");
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);
  e.set_receiver(std::string(33, 'a'));
  EXPECT_EQ(ErrorOf(e), DecodeError::kInvalid);
}

TEST(CodecTest, LaterInstancesHaveLargerIds) {
  const std::uint64_t a = NewInstance();
  std::this_thread::sleep_for(std::chrono::milliseconds(2));
  const std::uint64_t b = NewInstance();
  EXPECT_NE(a, 0u);
  EXPECT_GT(b, a);
}

TEST(CodecTest, KeyFilesAreCheckedAndWrittenPrivate) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("ratem-key-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "k").string();
  WriteNewKeyFile(path);
  EXPECT_EQ(std::filesystem::file_size(path), kKeyBytes);
  EXPECT_EQ(std::filesystem::status(path).permissions() & std::filesystem::perms::all,
            std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
  const Key k = LoadKeyFile(path);
  EXPECT_THROW(WriteNewKeyFile(path), std::runtime_error);  // never replaced
  EXPECT_EQ(LoadKeyFile(path).bytes, k.bytes);
  const auto message = [](const std::string& p) {
    try {
      LoadKeyFile(p);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  std::filesystem::permissions(path, std::filesystem::perms::group_read,
                               std::filesystem::perm_options::add);
  EXPECT_NE(message(path).find("chmod 600"), std::string::npos) << message(path);
  const std::string short_key = (dir / "short").string();
  { std::ofstream(short_key) << "0123456789"; }
  std::filesystem::permissions(
      short_key, std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
  EXPECT_NE(message(short_key).find("exactly 32 bytes"), std::string::npos) << message(short_key);
  EXPECT_NE(message((dir / "none").string()).find("No such file"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(CodecTest, HelloDropsTrailingKnownPeersToFit) {
  Envelope e = Base();
  e.mutable_hello()->set_listen("127.0.0.1:7100");
  for (int i = 0; i < 40; ++i) {
    wire::PeerAddress* p = e.mutable_hello()->add_known();
    p->set_name(std::string(30, 'a') + std::to_string(i));
    p->set_address("some-rather-long-host-name-" + std::to_string(i) + ".example.org:7100");
  }
  const Decoded d = DecodeBytes(EncodeHello(e));
  ASSERT_TRUE(d.ok()) << d.detail;
  const int kept = d.envelope.hello().known_size();
  EXPECT_GT(kept, 0);
  EXPECT_LT(kept, 32);
  for (int i = 0; i < kept; ++i)
    EXPECT_EQ(d.envelope.hello().known(i).name(), std::string(30, 'a') + std::to_string(i));
  // Short entries: the count limit alone applies.
  Envelope many = Base();
  for (int i = 0; i < 40; ++i) {
    wire::PeerAddress* p = many.mutable_hello()->add_known();
    p->set_name("p" + std::to_string(i));
    p->set_address("h:" + std::to_string(7000 + i));
  }
  EXPECT_EQ(DecodeBytes(EncodeHello(many)).envelope.hello().known_size(), 32);
  EXPECT_THROW(EncodeHello(WithBye()), std::invalid_argument);
}

TEST(CodecTest, RandomBytesNeverCrashAndAreNeverAcceptedWhenInvalid) {
  std::mt19937_64 rng(12345);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_int_distribution<std::size_t> length(0, kMaxDatagram + 50);
  std::size_t accepted = 0;
  for (int i = 0; i < 5000; ++i) {
    std::vector<std::uint8_t> junk(length(rng));
    for (auto& b : junk)
      b = static_cast<std::uint8_t>(byte(rng));
    const Decoded d = DecodeBytes(junk);
    if (d.ok()) {
      ++accepted;
      EXPECT_NO_THROW(Encode(d.envelope));
    } else {
      EXPECT_FALSE(d.detail.empty());
    }
  }
  EXPECT_EQ(accepted, 0u);
  // Valid datagrams with random bytes overwritten, and every truncation.
  for (const Envelope& e : EveryPayload()) {
    const std::vector<std::uint8_t> valid = Encode(e);
    for (std::size_t cut = 0; cut < valid.size(); ++cut) {
      const std::vector<std::uint8_t> prefix(valid.begin(), valid.begin() + cut);
      const Decoded d = DecodeBytes(prefix);
      if (d.ok()) {
        EXPECT_NO_THROW(Encode(d.envelope)) << "truncation to " << cut;
      }
    }
    for (int i = 0; i < 500; ++i) {
      std::vector<std::uint8_t> mutated = valid;
      const int flips = 1 + i % 4;
      for (int f = 0; f < flips; ++f)
        mutated[rng() % mutated.size()] = static_cast<std::uint8_t>(byte(rng));
      const Decoded d = DecodeBytes(mutated);
      if (d.ok()) {
        EXPECT_NO_THROW(Encode(d.envelope));
      }
    }
  }
}

TEST(CodecTest, MakeEnvelopeSetsHeader) {
  const Envelope e = MakeEnvelope("sonar", 5, 6);
  EXPECT_EQ(e.sender(), "sonar");
  EXPECT_EQ(e.instance(), 5u);
  EXPECT_EQ(e.sequence(), 6u);
  EXPECT_EQ(e.payload_case(), Envelope::PAYLOAD_NOT_SET);
}

}  // namespace
}  // namespace ratem::net
