// tools::QueryStatus against a status port of the test's own on 127.0.0.1,
// and tools::StatusJson, the object of `ratemctl status --json`.

#include "status_client.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <boost/asio.hpp>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "net/codec.h"
#include "tool_main.h"

namespace {

namespace asio = boost::asio;
using udp = asio::ip::udp;
using ratem::tools::JsonObject;
using ratem::tools::StatusJson;

// A status port on 127.0.0.1 that answers each StatusRequest with a reply
// named `name`: with the request's nonce, or with another one when `wrong_nonce`;
// it ignores the first `ignore` requests.
class FakeStatusPort {
 public:
  FakeStatusPort(std::string name, int ignore, bool wrong_nonce)
      : socket_(io_, udp::endpoint(asio::ip::address_v4::loopback(), 0)),
        name_(std::move(name)),
        ignore_(ignore),
        wrong_nonce_(wrong_nonce) {
    socket_.non_blocking(true);
    thread_ = std::thread([this] { Serve(); });
  }
  ~FakeStatusPort() {
    stop_ = true;
    thread_.join();
  }
  std::string address() const {
    return "127.0.0.1:" + std::to_string(socket_.local_endpoint().port());
  }
  int requests() const { return requests_; }

 private:
  void Serve() {
    std::array<std::uint8_t, ratem::net::kMaxDatagram + 1> buffer{};
    while (!stop_) {
      udp::endpoint from;
      boost::system::error_code ec;
      const std::size_t n = socket_.receive_from(asio::buffer(buffer), from, 0, ec);
      if (ec) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
        continue;
      }
      const ratem::net::Decoded d = ratem::net::Decode(buffer.data(), n);
      if (!d.ok() || !d.envelope.has_status_request())
        continue;
      if (requests_++ < ignore_)
        continue;
      ratem::wire::Envelope e = ratem::net::MakeEnvelope(name_, 7, 1);
      ratem::wire::StatusReply* r = e.mutable_status_reply();
      r->set_nonce(d.envelope.status_request().nonce() + (wrong_nonce_ ? 1 : 0));
      r->set_name(name_);
      r->set_events_in(42);
      const auto bytes = ratem::net::EncodeStatusReply(e, n);
      if (bytes)
        socket_.send_to(asio::buffer(*bytes), from, 0, ec);
    }
  }

  asio::io_context io_;
  udp::socket socket_;
  std::string name_;
  int ignore_;
  bool wrong_nonce_;
  std::atomic<int> requests_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

TEST(StatusClientTest, QueriesSeveralTargetsAtOnceAndAsksAgainOnce) {
  FakeStatusPort a("a", 0, false);
  FakeStatusPort b("b", 1, false);  // answers the second request only
  asio::io_context io;
  std::vector<ratem::tools::StatusTarget> targets;
  targets.push_back(ratem::tools::OpenStatusTarget(io, a.address()));
  targets.push_back(ratem::tools::OpenStatusTarget(io, b.address()));
  const auto replies = ratem::tools::QueryStatus(targets, std::chrono::milliseconds(300));
  ASSERT_EQ(replies.size(), 2u);
  ASSERT_TRUE(replies[0].has_value());
  ASSERT_TRUE(replies[1].has_value());
  EXPECT_EQ(replies[0]->name(), "a");
  EXPECT_EQ(replies[1]->name(), "b");
  EXPECT_EQ(replies[1]->events_in(), 42u);
  EXPECT_EQ(a.requests(), 1);
  EXPECT_EQ(b.requests(), 2);
}

TEST(StatusClientTest, AReplyToAnotherNonceIsNoAnswer) {
  FakeStatusPort a("a", 0, true);
  asio::io_context io;
  std::vector<ratem::tools::StatusTarget> targets;
  targets.push_back(ratem::tools::OpenStatusTarget(io, a.address()));
  const auto start = std::chrono::steady_clock::now();
  const auto replies = ratem::tools::QueryStatus(targets, std::chrono::milliseconds(100));
  const auto took = std::chrono::steady_clock::now() - start;
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_FALSE(replies[0].has_value());
  EXPECT_EQ(a.requests(), 2);  // asked twice
  EXPECT_GE(took, std::chrono::milliseconds(200));
}

TEST(StatusClientTest, ABadTargetIsAUsageError) {
  asio::io_context io;
  EXPECT_THROW(ratem::tools::OpenStatusTarget(io, "nowhere"), ratem::tools::UsageError);
  EXPECT_THROW(ratem::tools::OpenStatusTarget(io, "127.0.0.1:0"), ratem::tools::UsageError);
}

TEST(StatusJsonTest, ProtoNamesInFieldOrderWithNumbersIdsAndText) {
  ratem::wire::StatusReply r;
  r.set_nonce(99);
  r.set_name("laser");
  r.set_instance(0x00ab000000000001ULL);
  r.set_map_id(0xfedcba9876543210ULL);
  r.set_events_in(std::numeric_limits<std::uint64_t>::max());
  r.set_scored_events(4);
  r.set_predictions(3);
  r.set_event_hits(2);
  r.set_hits(1);
  r.set_recognised(true);
  r.set_latency_p99_us(std::numeric_limits<double>::quiet_NaN());
  r.set_uptime_s(1.5);
  for (int i = 0; i < 4; ++i) {
    r.add_predictions_by_source(static_cast<std::uint64_t>(i + 1));
    r.add_hits_by_source(static_cast<std::uint64_t>(i));
  }
  ratem::wire::PeerStatus* p = r.add_peers();
  p->set_name("sonar");
  p->set_address("127.0.0.1:7000");
  p->set_alive(true);
  p->set_activations_received(5);

  const JsonObject j = StatusJson(r);
  EXPECT_FALSE(j.contains("nonce"));
  EXPECT_FALSE(j.contains("predictions_by_source"));
  EXPECT_FALSE(j.contains("hits_by_source"));
  EXPECT_EQ(j.at("name"), "laser");
  EXPECT_EQ(j.at("instance"), "00ab000000000001");
  EXPECT_EQ(j.at("map_id"), "fedcba9876543210");
  EXPECT_TRUE(j.at("events_in").is_number_unsigned());
  EXPECT_EQ(j.at("events_in").get<std::uint64_t>(), std::numeric_limits<std::uint64_t>::max());
  EXPECT_EQ(j.at("samples_in"), 0u);  // a default value is printed too
  EXPECT_EQ(j.at("recognised"), true);
  EXPECT_DOUBLE_EQ(j.at("uptime_s").get<double>(), 1.5);
  EXPECT_DOUBLE_EQ(j.at("coverage").get<double>(), 0.75);
  EXPECT_DOUBLE_EQ(j.at("event_accuracy").get<double>(), 0.5);
  EXPECT_EQ(j.at("by_source").at("winner").at("predictions"), 1u);
  EXPECT_EQ(j.at("by_source").at("carried").at("hits"), 3u);
  ASSERT_EQ(j.at("peers").size(), 1u);
  EXPECT_EQ(j.at("peers").at(0).at("name"), "sonar");
  EXPECT_EQ(j.at("peers").at(0).at("address"), "127.0.0.1:7000");
  EXPECT_EQ(j.at("peers").at(0).at("activations_received"), 5u);
  EXPECT_EQ(j.at("peers").at(0).at("datagrams_lost"), 0u);

  // The derived keys follow event_hits; the rest keep the field order.
  std::vector<std::string> keys;
  for (const auto& [key, value] : j.items())
    keys.push_back(key);
  const auto at = [&](const std::string& k) {
    return std::find(keys.begin(), keys.end(), k) - keys.begin();
  };
  EXPECT_EQ(keys.front(), "name");
  EXPECT_EQ(at("coverage"), at("event_hits") + 1);
  EXPECT_EQ(at("event_accuracy"), at("event_hits") + 2);
  EXPECT_EQ(at("by_source"), at("event_hits") + 3);
  EXPECT_LT(at("uptime_s"), at("samples_in"));
  EXPECT_EQ(keys.back(), "session_queue_dropped");

  // One line; the NaN is null.
  const std::string line = ratem::tools::JsonLine(j);
  EXPECT_EQ(line.find('\n'), std::string::npos);
  EXPECT_NE(line.find("\"latency_p99_us\":null"), std::string::npos) << line;
}

TEST(StatusJsonTest, BytesThatAreNotUtf8PrintAsReplacementCharacters) {
  ratem::wire::StatusReply r;
  r.set_name(std::string("a\xff", 2));
  const std::string line = ratem::tools::JsonLine(StatusJson(r));
  EXPECT_NE(line.find("\"name\":\"a\xef\xbf\xbd\""), std::string::npos) << line;
}

}  // namespace
