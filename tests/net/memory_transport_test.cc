#include "net/memory_transport.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

namespace ratem::net {
namespace {

Endpoint At(std::uint8_t host, std::uint16_t port) {
  return {Address::V4({127, 0, 0, host}), port};
}

struct Received {
  std::uint32_t n = 0;
  Time at = 0.0;
  Endpoint from;
};

// `count` numbered datagrams from a to b, one every `period`; what b got.
std::vector<Received> SendAll(std::uint64_t seed, const LinkFaults& faults, int count,
                              MemoryNetwork::Stats* stats = nullptr, Duration period = 0.001) {
  MemoryNetwork net(seed);
  auto a = net.Bind(At(1, 7000));
  auto b = net.Bind(At(2, 7000));
  net.SetFaults(faults);
  std::vector<Received> got;
  b->Receive([&](const Datagram& d) {
    Received r;
    for (int i = 0; i < 4; ++i)
      r.n |= static_cast<std::uint32_t>(d.bytes[i]) << (8 * i);
    r.at = d.arrival;
    r.from = d.from;
    got.push_back(r);
  });
  for (int i = 0; i < count; ++i) {
    net.At(i * period, [&, i] {
      const std::vector<std::uint8_t> bytes = {
          static_cast<std::uint8_t>(i), static_cast<std::uint8_t>(i >> 8),
          static_cast<std::uint8_t>(i >> 16), static_cast<std::uint8_t>(i >> 24)};
      EXPECT_TRUE(a->Send(At(2, 7000), bytes));
    });
  }
  net.RunUntil(count * period + 10.0);
  if (stats != nullptr)
    *stats = net.stats();
  return got;
}

TEST(MemoryNetworkTest, DeliversAfterTheDelayFromTheSendersAddress) {
  LinkFaults f;
  f.delay = 0.005;
  const std::vector<Received> got = SendAll(1, f, 100);
  ASSERT_EQ(got.size(), 100u);
  for (std::uint32_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].n, i);  // no jitter: in order
    EXPECT_DOUBLE_EQ(got[i].at, i * 0.001 + 0.005);
    EXPECT_EQ(got[i].from, At(1, 7000));
  }
}

TEST(MemoryNetworkTest, LossDuplicationAndJitterAtTheirRatesAndTheSameForTheSameSeed) {
  LinkFaults f;
  f.loss = 0.3;
  f.duplicate = 0.2;
  f.delay = 0.002;
  f.jitter = 0.004;  // four periods: datagrams overtake each other
  MemoryNetwork::Stats s;
  const int n = 20000;
  const std::vector<Received> got = SendAll(7, f, n, &s);
  EXPECT_EQ(s.sent, static_cast<std::uint64_t>(n));
  EXPECT_NEAR(static_cast<double>(s.lost) / n, 0.3, 0.015);
  EXPECT_NEAR(static_cast<double>(s.duplicated) / (n - s.lost), 0.2, 0.015);
  EXPECT_EQ(s.delivered, s.sent - s.lost + s.duplicated);
  EXPECT_EQ(got.size(), s.delivered);
  int reordered = 0;
  for (std::size_t i = 1; i < got.size(); ++i)
    reordered += got[i].n < got[i - 1].n;
  EXPECT_GT(reordered, 1000);
  for (const Received& r : got) {
    EXPECT_GE(r.at, r.n * 0.001 + 0.002 - 1e-12);
    EXPECT_LE(r.at, r.n * 0.001 + 0.006 + 1e-12);
  }
  // Deterministic: the same seed, the same run; another seed, another.
  const std::vector<Received> again = SendAll(7, f, n);
  ASSERT_EQ(again.size(), got.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(again[i].n, got[i].n);
    EXPECT_EQ(again[i].at, got[i].at);
  }
  const std::vector<Received> other = SendAll(8, f, n);
  bool differs = other.size() != got.size();
  for (std::size_t i = 0; !differs && i < got.size(); ++i)
    differs = other[i].n != got[i].n || other[i].at != got[i].at;
  EXPECT_TRUE(differs);
}

TEST(MemoryNetworkTest, PortsCutsGroupsAndTimers) {
  MemoryNetwork net;
  auto a = net.Bind(At(1, 7000));
  EXPECT_THROW(net.Bind(At(1, 7000)), std::invalid_argument);
  auto any = net.Bind(At(1, 0));  // a free port
  EXPECT_NE(any->local().port, 0);
  // Nobody there: sent, and counted unreachable on arrival.
  EXPECT_TRUE(a->Send(At(9, 1), std::vector<std::uint8_t>{1}));
  net.RunFor(0.1);
  EXPECT_EQ(net.stats().unreachable, 1u);
  // A group reaches every member; a cut endpoint nothing.
  const Endpoint group{Address::V4({239, 255, 0, 1}), 7600};
  auto m1 = net.Bind(group);
  auto m2 = net.Bind(group);
  int heard = 0;
  m1->Receive([&](const Datagram&) { ++heard; });
  m2->Receive([&](const Datagram&) { ++heard; });
  a->Send(group, std::vector<std::uint8_t>{1});
  net.RunFor(0.1);
  EXPECT_EQ(heard, 2);
  net.Cut(At(1, 7000), true);
  a->Send(group, std::vector<std::uint8_t>{1});
  net.RunFor(0.1);
  EXPECT_EQ(heard, 2);
  net.Cut(At(1, 7000), false);
  m2->Close();
  a->Send(group, std::vector<std::uint8_t>{1});
  net.RunFor(0.1);
  EXPECT_EQ(heard, 3);
  // Timers run in time order, and the clock stands at each.
  std::vector<double> times;
  net.At(net.Now() + 0.2, [&] { times.push_back(net.Now()); });
  net.At(net.Now() + 0.1, [&] { times.push_back(net.Now()); });
  const Time t0 = net.Now();
  net.RunFor(1.0);
  ASSERT_EQ(times.size(), 2u);
  EXPECT_DOUBLE_EQ(times[0], t0 + 0.1);
  EXPECT_DOUBLE_EQ(times[1], t0 + 0.2);
  EXPECT_DOUBLE_EQ(net.Now(), t0 + 1.0);
  // A closed transport sends nothing.
  a->Close();
  EXPECT_FALSE(a->Send(At(1, 0), std::vector<std::uint8_t>{1}));
}

}  // namespace
}  // namespace ratem::net
