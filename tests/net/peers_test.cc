#include "net/peers.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "net/endpoint.h"

namespace ratem::net {
namespace {

Endpoint At(const std::string& host, unsigned short port) {
  return {*MakeAddress(host), port};
}

// A datagram from `name` (instance, sequence) at `from`.
Arrival From(const std::string& name, std::uint64_t instance, std::uint64_t sequence,
             const Endpoint& from, Time now) {
  static std::string keep[8];
  static int next = 0;
  std::string& n = keep[next++ % 8];
  n = name;
  Arrival a;
  a.name = n;
  a.instance = instance;
  a.sequence = sequence;
  a.from = from;
  a.now = now;
  a.named = true;
  return a;
}

PeerLimits Limits() {
  PeerLimits l;
  l.timeout = 2.0;
  l.forget_after = 60.0;
  l.max_peers = 4;
  l.max_candidates = 2;
  l.candidate_tries = 3;
  l.greet_interval = 0.5;
  return l;
}

TEST(ReplayWindowTest, FreshOnceThenReplayed) {
  ReplayWindow w;
  EXPECT_EQ(w.Accept(0), ReplayWindow::Verdict::kTooOld);  // sequences start at 1
  EXPECT_EQ(w.Accept(1), ReplayWindow::Verdict::kFresh);
  EXPECT_EQ(w.Accept(1), ReplayWindow::Verdict::kReplayed);
  EXPECT_EQ(w.Accept(5), ReplayWindow::Verdict::kFresh);
  EXPECT_EQ(w.lost(), 3u);                                // 2, 3, 4
  EXPECT_EQ(w.Accept(3), ReplayWindow::Verdict::kFresh);  // late, not lost after all
  EXPECT_EQ(w.lost(), 2u);
  EXPECT_EQ(w.Accept(3), ReplayWindow::Verdict::kReplayed);  // a duplicate is not counted twice
  EXPECT_EQ(w.lost(), 2u);
  // Far behind the window: too old, whether seen or not.
  EXPECT_EQ(w.Accept(5 + ReplayWindow::kSize), ReplayWindow::Verdict::kFresh);
  EXPECT_EQ(w.Accept(5), ReplayWindow::Verdict::kTooOld);
  EXPECT_EQ(w.Accept(6), ReplayWindow::Verdict::kFresh);  // the oldest slot, unseen
  EXPECT_EQ(w.Accept(6), ReplayWindow::Verdict::kReplayed);
}

TEST(ReplayWindowTest, EverySequenceOfALongShuffledStreamIsTakenOnce) {
  ReplayWindow w;
  std::vector<std::uint64_t> order;
  for (std::uint64_t s = 1; s <= 20000; ++s)
    order.push_back(s);
  std::mt19937 rng(3);
  // Reorder within blocks of 1000 (well inside the window), and repeat each.
  for (std::size_t i = 0; i < order.size(); i += 1000)
    std::shuffle(order.begin() + static_cast<std::ptrdiff_t>(i),
                 order.begin() + static_cast<std::ptrdiff_t>(i + 1000), rng);
  int fresh = 0;
  int replayed = 0;
  for (const std::uint64_t s : order) {
    fresh += w.Accept(s) == ReplayWindow::Verdict::kFresh;
    replayed += w.Accept(s) != ReplayWindow::Verdict::kFresh;
  }
  EXPECT_EQ(fresh, 20000);
  EXPECT_EQ(replayed, 20000);
  EXPECT_EQ(w.lost(), 0u);
}

TEST(ReplayWindowTest, AFarJumpIsARestartNotLoss) {
  ReplayWindow w;
  w.Accept(10);
  EXPECT_EQ(w.Accept(~std::uint64_t{0}), ReplayWindow::Verdict::kRestart);
  EXPECT_EQ(w.lost(), 0u);
  EXPECT_EQ(w.Accept(~std::uint64_t{0}), ReplayWindow::Verdict::kReplayed);
  // A jump within kRestartJump is loss.
  ReplayWindow v;
  v.Accept(1);
  v.Accept(1 + 5000);
  EXPECT_EQ(v.lost(), 4999u);
}

TEST(PeerTableTest, AliveWhileHeardWithinTheTimeout) {
  PeerTable t(Limits());
  t.AddCandidate(At("127.0.0.1", 7000), true);
  EXPECT_EQ(t.candidates().size(), 1u);
  EXPECT_TRUE(t.Admit(From("laser", 1, 1, At("127.0.0.1", 7000), 10.0)).greet);
  EXPECT_TRUE(t.candidates().empty());
  const Admission again = t.Admit(From("laser", 1, 2, At("127.0.0.1", 7000), 11.0));
  EXPECT_TRUE(again.accepted());
  EXPECT_FALSE(again.greet);
  EXPECT_TRUE(t.Expire(12.9).empty());
  EXPECT_EQ(t.Expire(13.1), std::vector<std::string>{"laser"});
  EXPECT_FALSE(t.Find("laser")->alive);
  EXPECT_TRUE(t.Admit(From("laser", 1, 3, At("127.0.0.1", 7000), 14.0)).greet);  // back
}

TEST(PeerTableTest, ReplayedDatagramsAreRefusedAndNotCounted) {
  PeerTable t(Limits());
  t.Admit(From("ext", 1, 1, At("127.0.0.1", 1), 0.0));
  t.Admit(From("ext", 1, 2, At("127.0.0.1", 1), 0.1));
  EXPECT_EQ(t.Admit(From("ext", 1, 2, At("127.0.0.1", 1), 0.2)).verdict,
            Admission::Verdict::kReplayed);
  EXPECT_TRUE(t.Admit(From("ext", 1, 6, At("127.0.0.1", 1), 0.3)).accepted());  // 3, 4, 5
  EXPECT_TRUE(t.Admit(From("ext", 1, 4, At("127.0.0.1", 1), 0.4)).accepted());  // late
  EXPECT_EQ(t.Find("ext")->lost(), 2u);
  // Multicast has a window of its own.
  Arrival m = From("ext", 1, 1, At("127.0.0.1", 1), 0.5);
  m.multicast = true;
  m.named = false;
  EXPECT_TRUE(t.Admit(m).accepted());
  EXPECT_EQ(t.Admit(m).verdict, Admission::Verdict::kReplayed);
}

TEST(PeerTableTest, AnotherInstanceTakesOverOnlyWithANewerHello) {
  PeerTable t(Limits());
  t.Admit(From("sonar", 100, 1, At("127.0.0.1", 7001), 0.0));
  // A heartbeat or a Bye of another instance: refused, the peer stays.
  EXPECT_EQ(t.Admit(From("sonar", 200, 1, At("127.0.0.1", 9999), 0.1)).verdict,
            Admission::Verdict::kRefused);
  Arrival bye = From("sonar", 200, 2, At("127.0.0.1", 7001), 0.1);
  bye.bye = true;
  EXPECT_EQ(t.Admit(bye).verdict, Admission::Verdict::kRefused);
  EXPECT_TRUE(t.Find("sonar")->alive);
  // An older instance's Hello (a replay of yesterday's) while this one is alive.
  Arrival old = From("sonar", 50, 1, At("127.0.0.1", 9999), 0.2);
  old.hello = true;
  EXPECT_EQ(t.Admit(old).verdict, Admission::Verdict::kRefused);
  EXPECT_EQ(t.Find("sonar")->instance, 100u);
  // A newer instance's Hello: a restart.
  Arrival hello = From("sonar", 200, 1, At("127.0.0.1", 7002), 0.3);
  hello.hello = true;
  const Admission r = t.Admit(hello);
  EXPECT_TRUE(r.accepted());
  EXPECT_TRUE(r.restarted);
  EXPECT_EQ(t.Find("sonar")->instance, 200u);
  EXPECT_EQ(t.Find("sonar")->address, At("127.0.0.1", 7002));
  // Once it is not alive, any instance's Hello takes over (a clock set back).
  t.Expire(10.0);
  old.now = 10.1;
  EXPECT_TRUE(t.Admit(old).accepted());
  EXPECT_EQ(t.Find("sonar")->instance, 50u);
}

TEST(PeerTableTest, ByeOnlyFromTheKnownInstance) {
  PeerTable t(Limits());
  Arrival stranger = From("x", 1, 1, At("127.0.0.1", 1), 0.0);
  stranger.bye = true;
  EXPECT_EQ(t.Admit(stranger).verdict, Admission::Verdict::kRefused);
  EXPECT_EQ(t.Find("x"), nullptr);
  t.Admit(From("sonar", 1, 1, At("127.0.0.1", 7001), 0.0));
  Arrival bye = From("sonar", 1, 2, At("127.0.0.1", 7001), 0.1);
  bye.bye = true;
  EXPECT_TRUE(t.Admit(bye).accepted());
  EXPECT_FALSE(t.Find("sonar")->alive);
  // The same Bye again (a replay) is refused.
  t.Admit(From("sonar", 1, 3, At("127.0.0.1", 7001), 0.2));
  EXPECT_EQ(t.Admit(bye).verdict, Admission::Verdict::kReplayed);
  EXPECT_TRUE(t.Find("sonar")->alive);
}

TEST(PeerTableTest, AddressMovesOnlyWhenTheDatagramNamesUs) {
  PeerTable t(Limits());
  t.Admit(From("laser", 1, 1, At("127.0.0.1", 7000), 0.0));  // named: confirmed
  EXPECT_TRUE(t.Find("laser")->confirmed);
  Arrival unnamed = From("laser", 1, 2, At("127.0.0.9", 6666), 0.1);
  unnamed.named = false;
  EXPECT_EQ(t.Admit(unnamed).verdict, Admission::Verdict::kRefused);
  EXPECT_EQ(t.Find("laser")->address, At("127.0.0.1", 7000));
  const Admission moved = t.Admit(From("laser", 1, 3, At("127.0.0.2", 7000), 0.2));
  EXPECT_TRUE(moved.moved);
  EXPECT_EQ(t.Find("laser")->address, At("127.0.0.2", 7000));
}

TEST(PeerTableTest, TablesAreCappedAndDeadPeersForgotten) {
  PeerTable t(Limits());  // 4 peers
  for (int i = 0; i < 4; ++i)
    t.Admit(From("p" + std::to_string(i), 1, 1, At("127.0.0.1", 7000 + i), 0.0));
  const Admission full = t.Admit(From("p4", 1, 1, At("127.0.0.1", 7004), 0.1));
  EXPECT_EQ(full.verdict, Admission::Verdict::kFull);
  EXPECT_EQ(t.peers().size(), 4u);
  // A dead peer makes room.
  for (int i = 1; i < 4; ++i)
    t.Admit(From("p" + std::to_string(i), 1, 2, At("127.0.0.1", 7000 + i), 2.0));
  t.Expire(3.0);  // p0 not heard since 0.0
  EXPECT_TRUE(t.Admit(From("p4", 1, 1, At("127.0.0.1", 7004), 3.1)).accepted());
  EXPECT_EQ(t.Find("p0"), nullptr);
  // Dead for forget_after: forgotten.
  t.Expire(10.0);
  EXPECT_TRUE(t.Forget(30.0).empty());
  EXPECT_EQ(t.Forget(70.0).size(), 4u);
  EXPECT_TRUE(t.peers().empty());
}

TEST(PeerTableTest, LearnedCandidatesAreCappedGreetedAtMostOncePerPeriodAndGivenUp) {
  PeerTable t(Limits());  // 2 learned candidates, 3 tries, every 0.5 s
  EXPECT_TRUE(t.AddCandidate(At("127.0.0.1", 9000), true));
  EXPECT_TRUE(t.AddCandidate(At("127.0.0.1", 9001), false));
  EXPECT_TRUE(t.AddCandidate(At("127.0.0.1", 9002), false));
  EXPECT_FALSE(t.AddCandidate(At("127.0.0.1", 9003), false));  // cap
  EXPECT_TRUE(t.AddCandidate(At("127.0.0.1", 9001), false));   // already there
  EXPECT_EQ(t.DueForGreeting(0.0, nullptr).size(), 3u);
  EXPECT_TRUE(t.DueForGreeting(0.1, nullptr).empty());  // not twice in a period
  int greetings = 3;
  std::vector<Endpoint> given_up;
  for (int k = 1; k <= 10; ++k)
    greetings += static_cast<int>(t.DueForGreeting(0.5 * k, &given_up).size());
  // The configured one every period, each learned one three times in all.
  EXPECT_EQ(greetings, 11 + 2 * 3);
  EXPECT_EQ(given_up.size(), 2u);
  ASSERT_EQ(t.candidates().size(), 1u);
  EXPECT_TRUE(t.candidates()[0].configured);
}

TEST(PeerTableTest, Ipv4MappedAddressesAreTheIpv4Peer) {
  PeerTable t(Limits());
  t.AddCandidate(At("127.0.0.1", 7000), true);
  t.Admit(From("laser", 1, 1, At("::ffff:127.0.0.1", 7000), 0.0));
  EXPECT_TRUE(t.candidates().empty());
  EXPECT_EQ(t.Find("laser")->address, At("127.0.0.1", 7000));
  EXPECT_EQ(Text(At("::1", 7500)), "[::1]:7500");
  EXPECT_EQ(Text(At("127.0.0.1", 7500)), "127.0.0.1:7500");
}

TEST(InputSendersTest, ReplayedAndOlderInputsAreRefusedAndTheTableIsCapped) {
  InputSenders in(2, 5.0);
  EXPECT_EQ(in.Admit("feed", 10, 1, 0.0), InputSenders::Verdict::kAccepted);
  EXPECT_EQ(in.Admit("feed", 10, 1, 0.1), InputSenders::Verdict::kReplayed);
  EXPECT_EQ(in.Admit("feed", 9, 2, 0.2), InputSenders::Verdict::kRefused);    // older
  EXPECT_EQ(in.Admit("feed", 11, 1, 0.3), InputSenders::Verdict::kAccepted);  // newer
  EXPECT_EQ(in.Admit("world", 1, 1, 0.4), InputSenders::Verdict::kAccepted);
  EXPECT_EQ(in.Admit("third", 1, 1, 0.5), InputSenders::Verdict::kFull);
  EXPECT_EQ(in.Admit("third", 1, 1, 6.0), InputSenders::Verdict::kAccepted);  // a stale one left
  EXPECT_EQ(in.size(), 2u);
}

TEST(RateLimiterTest, BurstThenRateAndBoundedSources) {
  RateLimiter r(10.0, 3);
  const auto a = *MakeAddress("10.0.0.1");
  int allowed = 0;
  for (int i = 0; i < 100; ++i)
    allowed += r.Allow(a, 0.0);
  EXPECT_EQ(allowed, 10);
  EXPECT_FALSE(r.Allow(a, 0.05));
  EXPECT_TRUE(r.Allow(a, 0.2));  // two tokens back
  for (int i = 2; i < 10; ++i)
    r.Allow(*MakeAddress("10.0.0." + std::to_string(i)), 1.0);
  EXPECT_EQ(r.size(), 3u);
}

TEST(RateLimiterTest, TheTotalBoundsManySources) {
  RateLimiter r(10.0, 4, 25.0);
  int allowed = 0;
  int total_refused = 0;
  for (int i = 1; i <= 100; ++i) {
    const auto v = r.Check(*MakeAddress("10.0.1." + std::to_string(i)), 0.0);
    allowed += v == RateLimiter::Verdict::kAllowed;
    total_refused += v == RateLimiter::Verdict::kTotalLimit;
  }
  EXPECT_EQ(allowed, 25);
  EXPECT_EQ(total_refused, 75);
  EXPECT_EQ(r.size(), 4u);
  // A source's own limit first: it spends nothing of the total.
  const auto a = *MakeAddress("10.0.2.1");
  for (int i = 0; i < 10; ++i)
    EXPECT_EQ(r.Check(a, 1.0), RateLimiter::Verdict::kAllowed);
  EXPECT_EQ(r.Check(a, 1.0), RateLimiter::Verdict::kSourceLimit);
  EXPECT_EQ(r.Check(*MakeAddress("10.0.2.2"), 1.0), RateLimiter::Verdict::kAllowed);
}

TEST(SampleClockTest, OneInputDoesNotMoveItAndAStepIsFollowed) {
  SampleClock c;
  EXPECT_FALSE(c.Skew(0.0, 5.0));  // nothing to compare with
  for (int k = 0; k < 40; ++k)
    c.Observe(10.0 + k, 1000.0 + k);
  EXPECT_NEAR(*c.Skew(50.0, 1040.0), 0.0, 1e-9);
  EXPECT_NEAR(*c.Skew(50.0, 4040.0), 3000.0, 1e-9);
  c.Observe(50.0, 4040.0);
  EXPECT_NEAR(*c.Skew(51.0, 1041.0), 0.0, 1e-9);
  EXPECT_NEAR(*c.Skew(51.0, -1959.0), -3000.0, 1e-9);
  // 15 of 32 far off (that one and 14 more): still where the real ones put it.
  for (int k = 0; k < 14; ++k)
    c.Observe(51.0 + k * 0.01, 9000.0);
  EXPECT_NEAR(*c.Skew(52.0, 1042.0), 0.0, 1e-9);
  // A lasting step: followed once it is most of the window.
  for (int k = 0; k < 17; ++k)
    c.Observe(60.0 + k, 6000.0 + k);
  EXPECT_NEAR(*c.Skew(77.0, 6017.0), 0.0, 1e-9);
}

TEST(SampleClockTest, ASteadyRateIsFollowedWithinTheWindowsSpan) {
  SampleClock c;
  // 100 times faster than the daemon's clock: the median offset lags by 16
  // inputs (158 s), the rate carries the clock forward exactly.
  for (int k = 0; k < 32; ++k)
    c.Observe(0.1 * k, 10.0 * k);
  EXPECT_NEAR(*c.Skew(3.2, 320.0), 0.0, 1e-6);
  EXPECT_NEAR(*c.Skew(3.2, 3320.0), 3000.0, 1e-6);
  // No extrapolation beyond the window's span (3.1 s): after a pause, the
  // daemon's clock plus the median offset (9.9 * 15) alone.
  EXPECT_NEAR(*c.Skew(100.0, 100.0 + 9.9 * 15), 0.0, 1e-6);
}

TEST(LogLimitTest, OncePerPeriodWithACountOfTheRest) {
  LogLimit l(60.0);
  std::uint64_t held = 99;
  EXPECT_TRUE(l.Allow(0.0, &held));
  EXPECT_EQ(held, 0u);
  for (int i = 0; i < 5; ++i)
    EXPECT_FALSE(l.Allow(1.0 + i, &held));
  EXPECT_TRUE(l.Allow(61.0, &held));
  EXPECT_EQ(held, 5u);
}

TEST(LatencyStatsTest, Quantiles) {
  LatencyStats s(100);
  EXPECT_EQ(s.Quantile(0.5), 0.0);
  for (int i = 1; i <= 100; ++i)
    s.Add(i);
  EXPECT_NEAR(s.Quantile(0.5), 50.5, 1.0);
  EXPECT_NEAR(s.Quantile(0.99), 99, 1.0);
  EXPECT_EQ(s.max(), 100);
  for (int i = 0; i < 100; ++i)
    s.Add(1);  // the window moves on
  EXPECT_EQ(s.Quantile(0.99), 1);
  EXPECT_EQ(s.max(), 100);
}

TEST(LatencyStatsTest, KeepsTheLastCapacitySamples) {
  LatencyStats s(3);
  for (int i = 1; i <= 5; ++i)
    s.Add(i);
  EXPECT_EQ(s.count(), 5u);
  EXPECT_EQ(s.Quantile(0.0), 3);  // 1 and 2 were pushed out
  EXPECT_EQ(s.Quantile(0.5), 4);
  EXPECT_EQ(s.Quantile(1.0), 5);
  EXPECT_EQ(s.max(), 5);
  LatencyStats none(0);
  none.Add(7);
  EXPECT_EQ(none.count(), 1u);
  EXPECT_EQ(none.Quantile(0.5), 0);
  EXPECT_EQ(none.max(), 7);
}

TEST(SampleClockTest, TheWindowHoldsTheLastInputs) {
  SampleClock c;
  EXPECT_FALSE(c.Skew(0.0, 0.0).has_value());
  for (std::size_t i = 0; i < 3 * SampleClock::kWindow; ++i) {
    c.Observe(static_cast<double>(i), i < 2 * SampleClock::kWindow ? 1000.0 : 5000.0 + i);
    EXPECT_EQ(c.size(), std::min(i + 1, SampleClock::kWindow));
  }
  // Only the last kWindow inputs (t = arrival + 5000) are left: the clock
  // stands 5000 ahead of the daemon's.
  const double now = 3.0 * SampleClock::kWindow;
  EXPECT_NEAR(*c.Skew(now, now + 5000.0), 0.0, 1e-9);
}

}  // namespace
}  // namespace ratem::net
