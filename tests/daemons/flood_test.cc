// A flood of one port does not starve the others: while
// garbage floods ratemd's sensor port, a peer's Hellos and status requests are
// still answered, and not much later than on a quiet daemon. Real processes,
// real UDP sockets on loopback. The bounds are generous: the benchmark
// (bench/wire_probe flood, docs/benchmarks.md) gives the figures.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <random>
#include <thread>
#include <vector>

#include "harness.h"
#include "net/codec.h"
#include "raw_peer.h"

namespace ratem::testing {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

// Garbage datagrams a second, sent in bursts of 1 ms. The sanitized daemon
// (tier 2: -O1 and ASan) takes several times longer per datagram, and with
// the flooder, itself sanitized, 75 000/s saturate both cores of the CI
// machine: the round trips then measure the scheduler (p99 41 ms in CI at
// -O1), not the transport's fairness. A third of the rate loads them as the
// plain rate loads the plain build.
#ifdef RATEM_SANITIZED
constexpr int kFloodPerMs = 25;
#else
constexpr int kFloodPerMs = 75;
#endif

double P99(std::vector<double> us) {
  std::sort(us.begin(), us.end());
  return us.empty() ? 0.0 : us[std::min(us.size() - 1, us.size() * 99 / 100)];
}

TEST(FloodTest, AGarbageFloodOfTheSensorPortLeavesThePeerAndStatusPortsServed) {
  TempDir dir;
  const DaemonPorts ports = FreePorts();
  auto daemon = StartDaemon("A", ports, {}, dir.path(), {"--status.rate_hz=1000"});
  ASSERT_FALSE(
      WaitFor(ports, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << "ratemd did not answer its status port";

  RawPeer peer("P", net::NewInstance());
  RawPeer status("S", 1);
  const std::vector<std::uint8_t> request = net::EncodeStatusRequest("S", 1, 7);
  // 100 Hellos (each answered by a Hello) and 100 status requests, 5 ms
  // apart; the round trips in microseconds, and how many went unanswered.
  const auto measure = [&](std::vector<double>& us, int& lost) {
    for (int r = 0; r < 200; ++r) {
      std::this_thread::sleep_for(milliseconds(5));
      const auto t0 = Clock::now();
      bool ok = false;
      if (r % 2 == 0) {
        peer.Hello(ports.peer);
        const auto until = t0 + milliseconds(500);
        while (!ok && Clock::now() < until) {
          const auto e = peer.ReceiveOne(milliseconds(500));
          ok = e && e->has_hello();
        }
      } else {
        status.SendBytes(ports.status, request);
        ok = !status.ReceiveBytes(milliseconds(500)).empty();
      }
      if (ok)
        us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
      else
        ++lost;
    }
  };
  std::vector<double> quiet;
  int quiet_lost = 0;
  measure(quiet, quiet_lost);

  // kFloodPerMs * 1 000 garbage datagrams a second at the sensor port.
  std::atomic<bool> stop{false};
  std::atomic<long> sent{0};
  std::thread flooder([&] {
    RawPeer attacker("X", 2);
    std::mt19937 random(9);
    std::vector<std::uint8_t> garbage(64);
    const auto start = Clock::now();
    long k = 0;
    while (!stop) {
      std::this_thread::sleep_until(start + std::chrono::microseconds(k * 1000 / kFloodPerMs));
      for (int b = 0; b < kFloodPerMs; ++b, ++k) {
        for (auto& byte : garbage)
          byte = static_cast<std::uint8_t>(random());
        attacker.SendBytes(ports.input, garbage);
      }
    }
    sent = k;
  });
  std::this_thread::sleep_for(milliseconds(200));
  std::vector<double> flooded;
  int flooded_lost = 0;
  measure(flooded, flooded_lost);
  stop = true;
  flooder.join();

  const Json s = Status(ports, dir.path());
  ASSERT_FALSE(s.is_null());
  const double malformed = Num(s, "datagrams_malformed");
  std::printf(
      "quiet p99 %.0f us (%d lost); under %ld garbage datagrams p99 %.0f us (%d lost); "
      "the daemon counted %.0f malformed\n",
      P99(quiet), quiet_lost, sent.load(), P99(flooded), flooded_lost, malformed);
  EXPECT_EQ(quiet_lost, 0);
  EXPECT_EQ(flooded_lost, 0) << "a flood of the sensor port starved the peer or status port";
  // Generous: within 10x the quiet p99, or 20 ms, whichever is larger.
  EXPECT_LT(P99(flooded), std::max(10.0 * P99(quiet), 20000.0));
  // The flood reached the daemon and was counted, not silently lost in it.
  EXPECT_GT(malformed, 0.2 * static_cast<double>(sent.load()));
}

}  // namespace
}  // namespace ratem::testing
