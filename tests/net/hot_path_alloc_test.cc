// No heap allocation per datagram on the hot path: an input
// datagram on the sensor port of a PeerNode over real UDP sockets on
// loopback, the node, and the Activation sent to a peer. The global operator
// new of this test program counts every allocation while a window is open;
// 10 000 datagrams after a warm-up must make none.

#include <execinfo.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <boost/asio.hpp>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <new>
#include <ostream>
#include <random>
#include <string>
#include <vector>

#include "net/codec.h"
#include "net/udp_transport.h"
#include "node/modality_node.h"
#include "peer/peer_node.h"

namespace {

std::atomic<bool> counting{false};
std::atomic<std::uint64_t> allocations{0};
// The call stacks of the first few counted allocations, for the failure
// message (backtrace(3) itself does not allocate once loaded).
constexpr int kStacks = 4;
constexpr int kDepth = 24;
void* stacks[kStacks][kDepth];
int depths[kStacks];

void* Allocate(std::size_t n) {
  if (counting.load(std::memory_order_relaxed)) {
    const std::uint64_t k = allocations.fetch_add(1, std::memory_order_relaxed);
    if (k < kStacks) {
      counting = false;
      depths[k] = ::backtrace(stacks[k], kDepth);
      counting = true;
    }
  }
  if (void* p = std::malloc(n == 0 ? 1 : n))
    return p;
  throw std::bad_alloc();
}

}  // namespace

void* operator new(std::size_t n) {
  return Allocate(n);
}
void* operator new[](std::size_t n) {
  return Allocate(n);
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return Allocate(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return Allocate(n);
  } catch (...) {
    return nullptr;
  }
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}

namespace ratem::net {
namespace {

// The peer and the sensor the test plays: plain sockets.
class Socket {
 public:
  Socket() : fd_(::socket(AF_INET, SOCK_DGRAM, 0)) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t len = sizeof a;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
  }
  ~Socket() { ::close(fd_); }
  Socket(const Socket&) = delete;
  Socket& operator=(const Socket&) = delete;
  int port() const { return port_; }
  void Send(const Endpoint& to, const std::vector<std::uint8_t>& bytes) const {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(to.port);
    ::sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
  }
  // A datagram that is there now, into `buffer`; its size or -1.
  ssize_t Poll(std::vector<std::uint8_t>& buffer) const {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, 0) <= 0)
      return -1;
    return ::recv(fd_, buffer.data(), buffer.size(), 0);
  }

 private:
  int fd_;
  int port_ = 0;
};

struct Input {
  std::string kind;
  std::size_t warmup;
};

void PrintTo(const Input& input, std::ostream* os) {
  *os << input.kind << " after " << input.warmup;
}

class HotPathAllocTest : public ::testing::TestWithParam<Input> {};

TEST_P(HotPathAllocTest, NoHeapAllocationPerDatagramAfterWarmUp) {
  const bool samples = GetParam().kind == "sample";
  boost::asio::io_context io;
  SteadyClock clock;
  // As ratemd sets them up: batches of 32, sends gathered to their end.
  SendBatching sends;
  const UdpTransport::Options receive{32, 2048, &sends, 32};
  UdpTransport peer(io, clock, receive);
  UdpTransport input(io, clock, receive);
  UdpTransport status(io, clock, receive);
  const Endpoint loopback{*MakeAddress("127.0.0.1"), 0};
  peer.Bind(loopback, "peer");
  input.Bind(loopback, "input");
  status.Bind(loopback, "status");

  node::NodeOptions node_options;
  node_options.name = "hot";
  if (samples) {
    node_options.clustering.precision = 1.0;
  }
  PeerNodeOptions options;
  options.listen = Text(peer.local());
  options.limits.timeout = 3600.0;  // the played peer never needs a heartbeat
  // Inputs dated by their t_s, 10 ms apart: the map learns the same every run,
  // whatever the machine's load does to arrival times.
  options.use_sample_time = true;
  PeerNodeTransports transports;
  transports.peer = &peer;
  transports.input = &input;
  transports.status = &status;
  PeerNode node(options, std::make_unique<node::ModalityNode>(node_options, 1), NewInstance(),
                transports, clock, [](LogLevel, const std::string&) {});
  node.Start();

  // The played peer joins.
  Socket remote;
  Socket sensor;
  {
    wire::Envelope hello = MakeEnvelope("remote", NewInstance(), 1);
    hello.mutable_hello()->set_listen("127.0.0.1:" + std::to_string(remote.port()));
    remote.Send(peer.local(), EncodeHello(hello));
  }
  std::vector<std::uint8_t> buffer(65536);
  for (int k = 0; k < 200 && node.membership().table().peers().empty(); ++k)
    io.run_for(std::chrono::milliseconds(5));
  ASSERT_EQ(node.membership().table().peers().size(), 1u);
  while (remote.Poll(buffer) > 0) {
  }

  // Every input, encoded before the window opens: events over 10 ids, or
  // 180-value samples at 50 places 3 p apart (each one an event).
  const std::size_t warmup = GetParam().warmup;
  const std::size_t measured = 10000;
  const std::uint64_t instance = NewInstance();
  std::vector<std::vector<std::uint8_t>> inputs;
  std::mt19937 random(3);
  std::normal_distribution<float> gauss(0.0f, 1.0f);
  std::vector<std::vector<float>> places(50, std::vector<float>(180));
  for (auto& p : places)
    for (float& v : p)
      v = 0.25f * gauss(random);
  for (std::size_t k = 0; k < warmup + measured; ++k) {
    wire::Envelope e = MakeEnvelope("sensor", instance, k + 1);
    if (samples) {
      for (const float v : places[k % places.size()])
        e.mutable_sensor_sample()->add_values(v);
      e.mutable_sensor_sample()->set_t_s(0.01 * static_cast<double>(k));
    } else {
      e.mutable_event_sample()->set_event(static_cast<std::int64_t>(k % 10));
      e.mutable_event_sample()->set_t_s(0.01 * static_cast<double>(k));
    }
    inputs.push_back(Encode(e));
  }

  std::size_t activations = 0;
  const auto round = [&](std::size_t k) {
    sensor.Send(input.local(), inputs[k]);
    // Until the activation is back at the played peer (1 s at most).
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(1);
    while (std::chrono::steady_clock::now() < until) {
      io.poll();
      if (remote.Poll(buffer) > 0) {
        ++activations;
        return;
      }
    }
  };
  for (std::size_t k = 0; k < warmup; ++k)
    round(k);
  // What the network learned in the window: a new cell, receptor or edge
  // (and the growth of the tables that hold them) may allocate; nothing else.
  const auto changes = [&] {
    const node::NodeStatus st = node.node().status();
    return st.cells_removed + st.map.receptors_removed + st.map.edges_removed + st.map.evictions +
           st.map.merges + st.map.splits;
  };
  const node::NodeStatus before = node.node().status();
  const std::uint64_t changes_before = changes();
  activations = 0;
  allocations = 0;
  counting = true;
  for (std::size_t k = warmup; k < warmup + measured; ++k)
    round(k);
  counting = false;
  const node::NodeStatus after = node.node().status();
  // Each removal, and each creation: as many as were removed, plus the
  // growth in cells, receptors and edges.
  const auto grown = [](std::size_t b, std::size_t a) { return a > b ? a - b : 0; };
  const std::uint64_t learned =
      2 * (changes() - changes_before) + grown(before.cells, after.cells) +
      grown(before.receptors, after.receptors) + grown(before.internal_edges, after.internal_edges);
  std::printf(
      "%s: %zu datagrams in, %zu activations out, %llu heap allocations; the network "
      "learned %llu changes (cells %zu -> %zu, receptors %zu -> %zu, edges %zu -> %zu)\n",
      GetParam().kind.c_str(), measured, activations,
      static_cast<unsigned long long>(allocations.load()), static_cast<unsigned long long>(learned),
      before.cells, after.cells, before.receptors, after.receptors, before.internal_edges,
      after.internal_edges);
  EXPECT_EQ(activations, measured);
  EXPECT_EQ(node.counters().malformed, 0u);
  EXPECT_EQ(node.counters().rejected, 0u);
  if (learned == 0) {
    EXPECT_EQ(allocations.load(), 0u);
  } else {
    // Only what learning needs: a few allocations per change, never one per
    // datagram.
    EXPECT_LE(allocations.load(), 4 * learned);
    EXPECT_LT(allocations.load(), measured / 100);
  }
  for (int s = 0; s < kStacks && static_cast<std::uint64_t>(s) < allocations.load(); ++s) {
    std::fprintf(stderr, "allocation %d:\n", s);
    backtrace_symbols_fd(stacks[s], depths[s], 2);
  }
}

INSTANTIATE_TEST_SUITE_P(Inputs, HotPathAllocTest,
                         ::testing::Values(Input{"event", 3000}, Input{"sample", 3000}),
                         [](const auto& p) { return p.param.kind; });

}  // namespace
}  // namespace ratem::net
