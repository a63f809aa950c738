// tools::Feeder (ratem-feed's core) sending to a sensor port of the test's
// own on 127.0.0.1.

#include "feeder.h"

#include <gtest/gtest.h>

#include <array>
#include <boost/asio.hpp>
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "net/codec.h"
#include "net/fragments.h"
#include "tool_main.h"

namespace {

namespace asio = boost::asio;
using udp = asio::ip::udp;
using ratem::tools::Feeder;
using ratem::tools::FeedItems;
using ratem::tools::FeedRoute;

// A sensor port on 127.0.0.1: what arrived, decoded.
class SensorPort {
 public:
  explicit SensorPort(asio::io_context& io)
      : socket_(io, udp::endpoint(asio::ip::address_v4::loopback(), 0)) {
    socket_.non_blocking(true);
  }
  std::string address() const {
    return "127.0.0.1:" + std::to_string(socket_.local_endpoint().port());
  }
  // Every datagram waiting, decoded.
  std::vector<ratem::wire::Envelope> Take() {
    std::vector<ratem::wire::Envelope> out;
    std::array<std::uint8_t, ratem::net::kMaxDatagram + 1> buffer{};
    for (;;) {
      udp::endpoint from;
      boost::system::error_code ec;
      const std::size_t n = socket_.receive_from(asio::buffer(buffer), from, 0, ec);
      if (ec)
        return out;
      ratem::net::Decoded d = ratem::net::Decode(buffer.data(), n);
      EXPECT_TRUE(d.ok());
      out.push_back(d.envelope);
    }
  }

 private:
  udp::socket socket_;
};

// Events of modality "a" at t = 0, 1, 2 with events 10, 11, 12, and one of
// "b" at t = 1.5.
FeedItems ThreeEventsOfA() {
  ratem::EventStream s;
  s.modalities = {"a", "b"};
  s.events = {{0.0, 0, 10}, {1.0, 0, 11}, {1.5, 1, 99}, {2.0, 0, 12}};
  return ratem::tools::FromEvents(s);
}

const auto kNever = [] { return false; };

TEST(FeederTest, SendsEachEventOfItsRoutesInOrderEachPass) {
  asio::io_context io;
  SensorPort port(io);
  std::vector<FeedRoute> routes{ratem::tools::ParseFeedRoute(io, "a=" + port.address())};
  Feeder feeder(io, ThreeEventsOfA(), routes, /*skip_unrouted=*/true);
  const auto start = std::chrono::steady_clock::now();
  ASSERT_TRUE(feeder.Run(/*speed=*/20.0, /*with_time=*/true, /*passes=*/2, kNever));
  const auto took = std::chrono::steady_clock::now() - start;
  feeder.Finish();
  EXPECT_TRUE(feeder.CheckReached());
  // Two passes of 2 s of file time, the second 2 s + 2/3 s after the first
  // (one mean interval of the stream's four events after its last), at 20
  // times the speed.
  EXPECT_GE(took, std::chrono::milliseconds(230));
  const std::vector<ratem::wire::Envelope> got = port.Take();
  ASSERT_EQ(got.size(), 6u);
  const std::vector<std::int64_t> events{10, 11, 12, 10, 11, 12};
  const double period = 2.0 + 2.0 / 3.0;
  const std::vector<double> times{0, 1, 2, period, period + 1, period + 2};
  for (std::size_t i = 0; i < got.size(); ++i) {
    ASSERT_TRUE(got[i].has_event_sample()) << i;
    EXPECT_EQ(got[i].event_sample().event(), events[i]) << i;
    EXPECT_NEAR(got[i].event_sample().t_s(), times[i], 1e-9) << i;
    EXPECT_EQ(got[i].sender(), "ratem-feed");
    if (i > 0) {
      EXPECT_GT(got[i].sequence(), got[i - 1].sequence());
    }
  }
  EXPECT_EQ(feeder.routes().at(0).sent, 6u);
  const std::string summary = feeder.Summary("sent");
  EXPECT_NE(summary.find("ratem-feed: sent a 6 events, skipped 2 unrouted"), std::string::npos)
      << summary;
}

TEST(FeederTest, WithoutTimeNoTimeStampGoes) {
  asio::io_context io;
  SensorPort port(io);
  Feeder feeder(io, ThreeEventsOfA(), {ratem::tools::ParseFeedRoute(io, "a=" + port.address())},
                true);
  ASSERT_TRUE(feeder.Run(100.0, /*with_time=*/false, 1, kNever));
  feeder.Finish();
  const std::vector<ratem::wire::Envelope> got = port.Take();
  ASSERT_EQ(got.size(), 3u);
  for (const auto& e : got)
    EXPECT_FALSE(e.event_sample().has_t_s());
}

TEST(FeederTest, AnUnroutedOrTwiceRoutedModalityIsAUsageError) {
  asio::io_context io;
  SensorPort port(io);
  const FeedRoute a = ratem::tools::ParseFeedRoute(io, "a=" + port.address());
  EXPECT_THROW(Feeder(io, ThreeEventsOfA(), {a}, /*skip_unrouted=*/false),
               ratem::tools::UsageError);
  EXPECT_THROW(Feeder(io, ThreeEventsOfA(), {a, a}, true), ratem::tools::UsageError);
  EXPECT_THROW(ratem::tools::ParseFeedRoute(io, "a=nowhere"), ratem::tools::UsageError);
}

TEST(FeederTest, InterruptedItStopsBeforeTheNextEvent) {
  asio::io_context io;
  SensorPort port(io);
  Feeder feeder(io, ThreeEventsOfA(), {ratem::tools::ParseFeedRoute(io, "a=" + port.address())},
                true);
  int asked = 0;
  // Until interrupted, at file speed: the first event goes, then it is stopped.
  const auto start = std::chrono::steady_clock::now();
  EXPECT_FALSE(feeder.Run(1.0, false, /*passes=*/0, [&] { return ++asked > 2; }));
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::milliseconds(900));
  feeder.Finish();
  EXPECT_EQ(port.Take().size(), 1u);
  EXPECT_NE(feeder.Summary("interrupted after").find("interrupted after a 1 events"),
            std::string::npos);
}

TEST(FeederTest, SamplesTooLargeForASensorPortAreAUsageError) {
  ratem::SampleStream s;
  s.modalities = {"laser"};
  ratem::TimedSample x;
  x.values = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(ratem::net::kMaxScanValues) + 1);
  s.samples.push_back(x);
  EXPECT_THROW(ratem::tools::FromSamples(s), ratem::tools::UsageError);
  s.samples[0].values = Eigen::VectorXd::Constant(3, 1.5);
  const FeedItems items = ratem::tools::FromSamples(s);
  ASSERT_EQ(items.events.size(), 1u);
  EXPECT_EQ(items.events[0].values, (std::vector<float>{1.5f, 1.5f, 1.5f}));
}

}  // namespace
