// UdpTransport on real sockets on loopback: kernel receive time stamps, the
// bounded batch per turn of the loop, datagrams longer than the slot.

#include "net/udp_transport.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <boost/asio.hpp>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

namespace ratem::net {
namespace {

// A plain sending socket.
class Sender {
 public:
  Sender() : fd_(::socket(AF_INET, SOCK_DGRAM, 0)) {}
  ~Sender() { ::close(fd_); }
  Sender(const Sender&) = delete;
  Sender& operator=(const Sender&) = delete;
  void Send(const Endpoint& to, const std::vector<std::uint8_t>& bytes) const {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(to.port);
    ASSERT_EQ(
        ::sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<sockaddr*>(&a), sizeof a),
        static_cast<ssize_t>(bytes.size()));
  }

 private:
  int fd_;
};

Endpoint Loopback() {
  return Endpoint{*MakeAddress("127.0.0.1"), 0};
}

// Runs `io` until `done()` or 2 s.
template <typename Done>
void RunUntil(boost::asio::io_context& io, Done done) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (!done() && std::chrono::steady_clock::now() < until) {
    io.run_for(std::chrono::milliseconds(5));
    io.restart();
  }
}

TEST(UdpTransportTest, ArrivalsAreDatedByTheKernelThroughALoopStall) {
  boost::asio::io_context io;
  SteadyClock clock;
  UdpTransport t(io, clock);
  t.Bind(Loopback(), "test");
  struct Seen {
    Time arrival;
    Time handled;
  };
  std::vector<Seen> seen;
  t.Receive([&](const Datagram& d) { seen.push_back({d.arrival, clock.Now()}); });
  // The loop is busy for 20 ms while ten datagrams arrive, 2 ms apart.
  std::vector<Time> sent;
  Sender sender;
  boost::asio::post(io, [&] {
    for (int k = 0; k < 10; ++k) {
      sent.push_back(clock.Now());
      sender.Send(t.local(), std::vector<std::uint8_t>(8, static_cast<std::uint8_t>(k)));
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  });
  RunUntil(io, [&] { return seen.size() == 10; });
  ASSERT_EQ(seen.size(), 10u);
  EXPECT_EQ(t.stamps().kernel, 10u);
  EXPECT_EQ(t.stamps().fallback, 0u);
  // Handled after the stall: the first one 18 ms or more after it was sent.
  EXPECT_GT(seen.front().handled - sent.front(), 0.018);
  for (std::size_t k = 0; k < seen.size(); ++k) {
    // Dated when it came, within 1 ms, not when the stalled loop took it.
    EXPECT_NEAR(seen[k].arrival, sent[k], 0.001) << "datagram " << k;
    EXPECT_GE(seen[k].arrival, sent[k] - 1e-4) << "datagram " << k;
  }
}

TEST(UdpTransportTest, AFloodOfOneSocketCostsAnotherAtMostOneBatch) {
  boost::asio::io_context io;
  SteadyClock clock;
  UdpTransport flooded(io, clock, {8, 2048});
  UdpTransport quiet(io, clock, {8, 2048});
  flooded.Bind(Loopback(), "flooded");
  quiet.Bind(Loopback(), "quiet");
  std::vector<char> order;
  flooded.Receive([&](const Datagram&) { order.push_back('f'); });
  quiet.Receive([&](const Datagram&) { order.push_back('q'); });
  Sender sender;
  // 100 datagrams wait on the flooded socket, then one on the quiet one.
  for (int k = 0; k < 100; ++k)
    sender.Send(flooded.local(), std::vector<std::uint8_t>(16, 1));
  sender.Send(quiet.local(), std::vector<std::uint8_t>(16, 2));
  RunUntil(io, [&] { return order.size() == 101; });
  ASSERT_EQ(order.size(), 101u);
  std::size_t before = 0;
  while (order[before] != 'q')
    ++before;
  // At most one batch of the flood (8), plus the one the first turn of the
  // loop may have taken before the quiet socket was known to be ready.
  EXPECT_LE(before, 16u) << "the quiet socket waited for " << before << " flood datagrams";
  EXPECT_EQ(flooded.full_batches(), 12u);  // 100 datagrams in batches of 8, none lost
  EXPECT_EQ(flooded.batches(), 13u);
}

TEST(UdpTransportTest, ADatagramLongerThanTheSlotIsCutAndSaysSo) {
  boost::asio::io_context io;
  SteadyClock clock;
  UdpTransport t(io, clock, {4, 64});
  t.Bind(Loopback(), "test");
  std::vector<std::pair<std::size_t, std::size_t>> seen;  // bytes, size
  t.Receive([&](const Datagram& d) {
    seen.emplace_back(d.bytes.size(), d.size);
    EXPECT_EQ(d.truncated(), d.size > 64);
  });
  Sender sender;
  sender.Send(t.local(), std::vector<std::uint8_t>(100, 3));
  sender.Send(t.local(), std::vector<std::uint8_t>(64, 4));
  RunUntil(io, [&] { return seen.size() == 2; });
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_EQ(seen[0], std::make_pair(std::size_t{64}, std::size_t{100}));
  EXPECT_EQ(seen[1], std::make_pair(std::size_t{64}, std::size_t{64}));
}

// Two transports that gather their sends while a batch is handled (`in`
// receives, `out` sends, at most four held), and a plain `sink` whose
// datagrams' first bytes are collected in `got`.
struct GatheringPair {
  boost::asio::io_context io;
  SteadyClock clock;
  SendBatching sends;
  UdpTransport in{io, clock, {8, 2048, &sends, 4}};
  UdpTransport out{io, clock, {8, 2048, &sends, 4}};
  UdpTransport sink{io, clock};
  std::vector<std::uint8_t> got;
  GatheringPair() {
    in.Bind(Loopback(), "in");
    out.Bind(Loopback(), "out");
    sink.Bind(Loopback(), "sink");
    sink.Receive([this](const Datagram& d) { got.push_back(d.bytes[0]); });
  }
};

TEST(UdpTransportTest, SendsMadeWhileABatchIsHandledGoOutTogetherAtItsEnd) {
  GatheringPair pair;
  auto& [io, clock, sends, in, out, sink, got] = pair;
  // Each datagram in makes three out, by the other transport.
  in.Receive([&](const Datagram& d) {
    for (std::uint8_t k = 0; k < 3; ++k)
      EXPECT_TRUE(out.Send(
          sink.local(), std::vector<std::uint8_t>{static_cast<std::uint8_t>(d.bytes[0] * 10 + k)}));
  });
  Sender sender;
  sender.Send(in.local(), {1});
  sender.Send(in.local(), {2});
  RunUntil(io, [&] { return got.size() == 6; });
  ASSERT_EQ(got.size(), 6u);
  EXPECT_EQ(got, (std::vector<std::uint8_t>{10, 11, 12, 20, 21, 22}));
  // One batch of two in, six out: held at most four at a time, so two calls.
  EXPECT_EQ(in.batches(), 1u);
  EXPECT_EQ(out.gathered_sent(), 6u);
  EXPECT_EQ(out.send_calls(), 2u);
  EXPECT_EQ(out.gathered_failed(), 0u);
  EXPECT_EQ(out.deferred_send_failures(), 0u);
  // Outside a batch a send goes at once.
  EXPECT_FALSE(sends.active());
  EXPECT_TRUE(out.Send(sink.local(), std::vector<std::uint8_t>{7}));
  EXPECT_EQ(out.gathered_sent(), 6u);
  RunUntil(io, [&] { return got.size() == 7; });
  EXPECT_EQ(got.back(), 7);
}

// A gathered send the kernel refuses (port 0: EINVAL, on loopback) is known
// only at the batch's end: it is counted, and the others still go out.
TEST(UdpTransportTest, AGatheredSendTheKernelRefusesIsCounted) {
  GatheringPair pair;
  auto& [io, clock, sends, in, out, sink, got] = pair;
  Endpoint nowhere = sink.local();
  nowhere.port = 0;
  in.Receive([&](const Datagram& d) {
    EXPECT_TRUE(out.Send(sink.local(), std::vector<std::uint8_t>{d.bytes[0]}));
    EXPECT_TRUE(out.Send(nowhere, std::vector<std::uint8_t>{99}));  // taken, refused later
    EXPECT_TRUE(out.Send(sink.local(),
                         std::vector<std::uint8_t>{static_cast<std::uint8_t>(d.bytes[0] + 1)}));
  });
  Sender sender;
  sender.Send(in.local(), {1});
  RunUntil(io, [&] { return got.size() == 2; });
  EXPECT_EQ(got, (std::vector<std::uint8_t>{1, 2}));
  EXPECT_EQ(out.gathered_sent(), 2u);
  EXPECT_EQ(out.deferred_send_failures(), 1u);
  // Outside a batch the refusal is at once, and Send says so.
  std::string error;
  EXPECT_FALSE(out.Send(nowhere, std::vector<std::uint8_t>{98}, &error));
  EXPECT_FALSE(error.empty());
  EXPECT_EQ(out.deferred_send_failures(), 1u);
}

TEST(UdpTransportTest, OptionsMustBePositive) {
  boost::asio::io_context io;
  SteadyClock clock;
  EXPECT_THROW(UdpTransport(io, clock, {0, 2048}), std::invalid_argument);
  EXPECT_THROW(UdpTransport(io, clock, {8, 0}), std::invalid_argument);
  SendBatching sends;
  EXPECT_THROW(UdpTransport(io, clock, {8, 2048, &sends, 0}), std::invalid_argument);
}

}  // namespace
}  // namespace ratem::net
