// ratemd as users run it: real processes, real UDP sockets on loopback, fed
// by ratem-feed and read through ratemctl status --json.

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include "by_source_check.h"
#include "harness.h"
#include "io/events_csv.h"
#include "net/codec.h"
#include "net/identity.h"
#include "ratem.pb.h"
#include "raw_peer.h"
#include "sim/scenario.h"

namespace ratem::testing {
namespace {

using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;

constexpr int kHeartbeatMs = 100;
constexpr int kTimeoutMs = 400;
// Under the sanitizers (tier 2 of scripts/test.sh) every process runs a few
// times slower: the allowances for status polling and scheduling grow, the
// protocol's own periods do not.
#ifdef RATEM_SANITIZED
constexpr int kSlackMs = 300;
#else
constexpr int kSlackMs = 0;
#endif

std::vector<std::string> Timing(double interval_s) {
  return {"--net.heartbeat_ms=" + std::to_string(kHeartbeatMs),
          "--net.peer_timeout_ms=" + std::to_string(kTimeoutMs),
          "--mapping.t_pmax_s=" + std::to_string(kPrecisionFloor * interval_s),
          "--input.deadline_us=20000"};
}

// Timing() for the tests whose figures hang on milliseconds: realtime too.
std::vector<std::string> RealtimeTiming(double interval_s) {
  std::vector<std::string> flags = Timing(interval_s);
  for (const std::string& f : RealtimeFlags())
    flags.push_back(f);
  return flags;
}

fs::path WriteScenario(const fs::path& dir, const std::string& scenario, std::size_t events,
                       std::uint64_t seed = 1) {
  sim::ScenarioOptions o;
  o.scenario = scenario;
  o.events = events;
  o.seed = seed;
  const fs::path path = dir / (scenario + ".csv");
  std::ofstream out(path);
  io::WriteEventsCsv(sim::MakeScenario(o), out);
  return path;
}

CommandResult Feed(const fs::path& file, const std::vector<std::string>& routes, double speed,
                   const fs::path& dir) {
  std::vector<std::string> argv = RealtimeFeeder(
      {Binary("ratem-feed").string(), "--events", file.string(), "--speed", std::to_string(speed)});
  for (const std::string& r : routes) {
    argv.push_back("--to");
    argv.push_back(r);
  }
  return RunCommand(argv, dir);
}

double HitRate(const Json& s) {
  return Num(s, "predictions") > 0 ? Num(s, "hits") / Num(s, "predictions") : 0.0;
}

double Ms(Clock::duration d) {
  return std::chrono::duration<double, std::milli>(d).count();
}

TEST(RatemdTest, BifurcationOverUdp) {
  TempDir dir;
  const double interval = kBifurcationInterval;
  const DaemonPorts a = FreePorts(), b = FreePorts();
  std::vector<std::string> extra = RealtimeTiming(interval);
  extra.push_back("--node.warmup=300");
  auto pa = StartDaemon("A", a, {b.peer_address()}, dir.path(), extra);
  auto pb = StartDaemon("B", b, {a.peer_address()}, dir.path(), extra);
  ASSERT_TRUE(PeerAlive(
      WaitFor(a, dir.path(), milliseconds(3000), [](const Json& s) { return PeerAlive(s, "B"); }),
      "B"))
      << pa->Log();
  const fs::path events = WriteScenario(dir.path(), "bifurcation", 1000);
  const CommandResult fed = Feed(events, {"A=" + a.input_address(), "B=" + b.input_address()},
                                 1.0 / interval, dir.path());
  ASSERT_EQ(fed.code, 0) << fed.out;
  std::this_thread::sleep_for(milliseconds(200));
  const Json sa = Status(a, dir.path()), sb = Status(b, dir.path());
  ASSERT_FALSE(sa.is_null());
  ASSERT_FALSE(sb.is_null());
  std::printf(
      "bifurcation over UDP, interval %.0f ms, 1000 events, warm-up 300, SCHED_FIFO %s:\n"
      "  A: hits/predictions %.4f (%g/%g)  H %.3f  receptors %g  cross %g   paper: 95 %%\n"
      "  B: hits/predictions %.4f (%g/%g)  H %.3f  receptors %g  cross %g   paper: 100 %%\n"
      "  loop latency p50/p99/max: A %.0f/%.0f/%.0f us, B %.0f/%.0f/%.0f us\n",
      interval * 1000, RealtimeAllowed() ? "on" : "off", HitRate(sa), Num(sa, "hits"),
      Num(sa, "predictions"), Num(sa, "h"), Num(sa, "receptors"), Num(sa, "cross_edges"),
      HitRate(sb), Num(sb, "hits"), Num(sb, "predictions"), Num(sb, "h"), Num(sb, "receptors"),
      Num(sb, "cross_edges"), Num(sa, "latency_p50_us"), Num(sa, "latency_p99_us"),
      Num(sa, "latency_max_us"), Num(sb, "latency_p50_us"), Num(sb, "latency_p99_us"),
      Num(sb, "latency_max_us"));
  EXPECT_EQ(Num(sa, "events_in"), 1000);
  EXPECT_EQ(Num(sb, "events_in"), 1000);
  EXPECT_GE(HitRate(sa), 0.92);
  EXPECT_LE(HitRate(sa), 0.97);
  EXPECT_GE(HitRate(sb), 0.97);
  EXPECT_GT(PeerIn(sb, "A") ? Num(*PeerIn(sb, "A"), "activations_received") : 0, 900);
}

// B's lag behind A, 0.3 of the file's 1 s intervals, is 3 ms at the speed of
// 100 the plain daemons are fed at: A's activation of the fork must reach B
// within it, or B's prediction is scored without it (B counts such an
// activation as late). The sanitized daemons are several times slower, and
// on CI's shared machine they missed 3 ms (B 0.963): they are fed at 25.
#ifdef RATEM_SANITIZED
constexpr int kSampleClockSpeed = 25;
#else
constexpr int kSampleClockSpeed = 100;
#endif

TEST(RatemdTest, BifurcationOnTheSensorsOwnClock) {
  // With input.use_sample_time the daemons date inputs, and each other's
  // activations, by the sensors' timestamps: the file's 1 s intervals, sent
  // kSampleClockSpeed times faster, keep their timing whatever the
  // machine's jitter, as long as A's activations reach B within B's lag.
  TempDir dir;
  const DaemonPorts a = FreePorts(), b = FreePorts();
  std::vector<std::string> extra = RealtimeTiming(1.0);
  extra.push_back("--input.use_sample_time=true");
  extra.push_back("--node.warmup=300");
  auto pa = StartDaemon("A", a, {b.peer_address()}, dir.path(), extra);
  auto pb = StartDaemon("B", b, {a.peer_address()}, dir.path(), extra);
  ASSERT_TRUE(PeerAlive(
      WaitFor(b, dir.path(), milliseconds(3000), [](const Json& s) { return PeerAlive(s, "A"); }),
      "A"))
      << pb->Log();
  const fs::path events = WriteScenario(dir.path(), "bifurcation", 1000, 2);
  const CommandResult fed = RunCommand(
      RealtimeFeeder({Binary("ratem-feed").string(), "--events", events.string(), "--speed",
                      std::to_string(kSampleClockSpeed), "--with-time", "--to",
                      "A=" + a.input_address(), "--to", "B=" + b.input_address()}),
      dir.path());
  ASSERT_EQ(fed.code, 0) << fed.out;
  std::this_thread::sleep_for(milliseconds(200));
  const Json sa = Status(a, dir.path()), sb = Status(b, dir.path());
  const Json* from_a = PeerIn(sb, "A");
  ASSERT_NE(from_a, nullptr) << sb.dump();
  const double received = Num(*from_a, "activations_received");
  const double late = Num(*from_a, "activations_late");
  std::printf(
      "bifurcation on the sensors' clock (1 s intervals sent every %d ms): A %.4f, B %.4f"
      "   paper: 95 %% / 100 %%\n"
      "  A's activations at B: %g, late (after B's later event) %g\n",
      1000 / kSampleClockSpeed, HitRate(sa), HitRate(sb), received, late);
  EXPECT_EQ(Num(sb, "events_in"), 1000);
  EXPECT_EQ(received, Num(sa, "events_in"));
  EXPECT_GE(HitRate(sa), 0.92);
  EXPECT_LE(HitRate(sa), 0.97);
  // The premise: the machine carried A's activations within B's lag.
  EXPECT_LE(late, 0.05 * received)
      << "A's activations took longer than B's lag of " << 300 / kSampleClockSpeed << " ms";
  // A late activation costs B at most the prediction it came too late for.
  EXPECT_GE(Num(sb, "hits"), 0.97 * Num(sb, "predictions") - late);
}

// coverage and event_accuracy of a ratemctl status are predictions and event
// hits over the scored events; the removal counters and the map id are there.
void ExpectScoreFigures(const Json& s) {
  const double scored = Num(s, "scored_events"), predictions = Num(s, "predictions");
  const double hits = Num(s, "hits"), event_hits = Num(s, "event_hits");
  ASSERT_GT(scored, 0) << Str(s, "name");
  EXPECT_DOUBLE_EQ(Num(s, "coverage"), predictions / scored);
  EXPECT_DOUBLE_EQ(Num(s, "event_accuracy"), event_hits / scored);
  EXPECT_LE(predictions, scored);
  EXPECT_LE(event_hits, predictions);  // a forecast stands only where a prediction does
  EXPECT_LE(hits, predictions);        // not <= event_hits: those are the forecast's
  // The counts by source (all four; this parser sorts the keys) sum to the totals.
  ratem::testing::ExpectBySourceSums(s);
  for (const char* key : {"receptors_removed", "edges_removed", "evictions", "merges",
                          "cells_removed", "cell_edges", "remote_modalities"}) {
    EXPECT_GE(Num(s, key), 0) << key;  // Num throws for a missing key
  }
  const std::string id = Str(s, "map_id");
  EXPECT_EQ(id.size(), 16u) << id;
  EXPECT_EQ(id.find_first_not_of("0123456789abcdef"), std::string::npos) << id;
}

TEST(RatemdTest, StatusShowsCoverageEventAccuracyAndRemovals) {
  // On the sensors' clock (1 s intervals sent every 10 ms), so that the
  // figures do not depend on this machine's scheduling.
  TempDir dir;
  const DaemonPorts a = FreePorts(), b = FreePorts();
  std::vector<std::string> extra = RealtimeTiming(1.0);
  extra.push_back("--input.use_sample_time=true");
  extra.push_back("--node.warmup=100");
  auto pa = StartDaemon("A", a, {b.peer_address()}, dir.path(), extra);
  auto pb = StartDaemon("B", b, {a.peer_address()}, dir.path(), extra);
  const Json before =
      WaitFor(b, dir.path(), milliseconds(3000), [](const Json& s) { return PeerAlive(s, "A"); });
  ASSERT_TRUE(PeerAlive(before, "A")) << pb->Log();
  // No scored event yet: both figures are 0, not NaN.
  EXPECT_EQ(Num(before, "scored_events"), 0);
  EXPECT_EQ(Num(before, "coverage"), 0);
  EXPECT_EQ(Num(before, "event_accuracy"), 0);
  const fs::path events = WriteScenario(dir.path(), "bifurcation", 600, 3);
  const CommandResult fed =
      RunCommand(RealtimeFeeder({Binary("ratem-feed").string(), "--events", events.string(),
                                 "--speed", "100", "--with-time", "--to", "A=" + a.input_address(),
                                 "--to", "B=" + b.input_address()}),
                 dir.path());
  ASSERT_EQ(fed.code, 0) << fed.out;
  std::this_thread::sleep_for(milliseconds(200));
  const Json sa = Status(a, dir.path()), sb = Status(b, dir.path());
  ASSERT_FALSE(sa.is_null());
  ASSERT_FALSE(sb.is_null());
  std::printf(
      "status figures, bifurcation on the sensors' clock, warm-up 100 of 600:\n"
      "  A: hits/pred %.4f  coverage %.4f  event accuracy %.4f  (%g predictions, %g event hits, "
      "%g scored)  removed %g receptors, %g edges, %g merges, %g evictions\n"
      "  B: hits/pred %.4f  coverage %.4f  event accuracy %.4f  (%g predictions, %g event hits, "
      "%g scored)  removed %g receptors, %g edges, %g merges, %g evictions\n",
      HitRate(sa), Num(sa, "coverage"), Num(sa, "event_accuracy"), Num(sa, "predictions"),
      Num(sa, "event_hits"), Num(sa, "scored_events"), Num(sa, "receptors_removed"),
      Num(sa, "edges_removed"), Num(sa, "merges"), Num(sa, "evictions"), HitRate(sb),
      Num(sb, "coverage"), Num(sb, "event_accuracy"), Num(sb, "predictions"), Num(sb, "event_hits"),
      Num(sb, "scored_events"), Num(sb, "receptors_removed"), Num(sb, "edges_removed"),
      Num(sb, "merges"), Num(sb, "evictions"));
  for (const Json* s : {&sa, &sb}) {
    ExpectScoreFigures(*s);
    EXPECT_EQ(Num(*s, "events_in"), 600);
    EXPECT_EQ(Num(*s, "scored_events"), 500);
    EXPECT_EQ(Num(*s, "remote_modalities"), 1);  // each maps the other's activations
    EXPECT_GE(Num(*s, "coverage"), 0.97);        // a learned cycle: a prediction stands
  }
  EXPECT_NE(Str(sa, "map_id"), Str(sb, "map_id"));
  EXPECT_GE(Num(sb, "event_accuracy"), 0.97);  // B follows A's lead
  EXPECT_GE(Num(sa, "event_accuracy"), 0.85);  // A cannot know the bifurcation's branch

  // The human-readable status and the watch table show the same figures.
  const CommandResult text = RunCommand(
      {Binary("ratemctl").string(), "status", "--target", b.status_address()}, dir.path());
  ASSERT_EQ(text.code, 0) << text.out;
  char expected[96];
  std::snprintf(expected, sizeof expected, "coverage %.3f", Num(sb, "coverage"));
  EXPECT_NE(text.out.find(expected), std::string::npos) << text.out;
  std::snprintf(expected, sizeof expected, "event accuracy %.3f", Num(sb, "event_accuracy"));
  EXPECT_NE(text.out.find(expected), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("evictions"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find(Str(sb, "map_id")), std::string::npos) << text.out;
  // Every line fits 100 columns (characters: "µs" is one byte more).
  {
    std::istringstream lines(text.out);
    std::string line;
    while (std::getline(lines, line)) {
      const auto columns =
          std::count_if(line.begin(), line.end(), [](char c) { return (c & 0xC0) != 0x80; });
      EXPECT_LE(columns, 100) << line;
    }
  }
  // --json: one line, the README's keys in its order.
  const CommandResult json =
      RunCommand({Binary("ratemctl").string(), "status", "--target", b.status_address(), "--json"},
                 dir.path());
  ASSERT_EQ(json.code, 0) << json.out;
  EXPECT_EQ(std::count(json.out.begin(), json.out.end(), '\n'), 1) << json.out;
  const auto ordered = nlohmann::ordered_json::parse(json.out);
  // Every field of StatusReply by its proto name, in field order, but the
  // nonce; the by-source arrays become by_source, which with coverage and
  // event_accuracy follows event_hits (README).
  std::vector<std::string> keys;
  const google::protobuf::Descriptor* reply = ratem::wire::StatusReply::descriptor();
  for (int i = 0; i < reply->field_count(); ++i) {
    const std::string name = reply->field(i)->name();
    if (name == "nonce" || name == "predictions_by_source" || name == "hits_by_source")
      continue;
    keys.push_back(name);
    if (name == "event_hits")
      keys.insert(keys.end(), {"coverage", "event_accuracy", "by_source"});
  }
  EXPECT_EQ(Keys(ordered), keys);
  ASSERT_EQ(ordered.at("peers").size(), 1u);
  std::vector<std::string> peer_keys;
  const google::protobuf::Descriptor* peer = ratem::wire::PeerStatus::descriptor();
  for (int i = 0; i < peer->field_count(); ++i)
    peer_keys.push_back(peer->field(i)->name());
  EXPECT_EQ(Keys(ordered.at("peers").at(0)), peer_keys);
  // Counters are numbers, ids 16 hex digits, names text.
  EXPECT_TRUE(ordered.at("events_in").is_number_unsigned()) << json.out;
  EXPECT_TRUE(ordered.at("uptime_s").is_number()) << json.out;
  EXPECT_EQ(ordered.at("instance").get<std::string>().size(), 16u) << json.out;
  EXPECT_EQ(ordered.at("map_id").get<std::string>().find_first_not_of("0123456789abcdef"),
            std::string::npos)
      << json.out;
  EXPECT_EQ(ordered.at("name").get<std::string>(), "B") << json.out;
  EXPECT_EQ(ordered.at("peers").at(0).at("name").get<std::string>(), "A") << json.out;
  EXPECT_EQ(ordered.at("peers").at(0).at("address").get<std::string>(), a.peer_address())
      << json.out;
  EXPECT_TRUE(ordered.at("recognised").is_boolean());
  EXPECT_TRUE(ordered.at("peers").at(0).at("alive").is_boolean());
  const CommandResult table =
      RunCommand({Binary("ratemctl").string(), "watch", "--count", "1", "--target",
                  a.status_address(), "--target", b.status_address()},
                 dir.path());
  ASSERT_EQ(table.code, 0) << table.out;
  EXPECT_NE(table.out.find("cover"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("ev-acc"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find(Str(sa, "map_id")), std::string::npos) << table.out;
}

TEST(RatemdTest, HotAddDropOutAndRejoin) {
  TempDir dir;
  const double interval = 0.02;
  const DaemonPorts a = FreePorts(), b = FreePorts(), c = FreePorts();
  const std::vector<std::string> extra = RealtimeTiming(interval);
  auto pa = StartDaemon("A", a, {b.peer_address()}, dir.path(), extra);
  auto pb = StartDaemon("B", b, {a.peer_address()}, dir.path(), extra);
  const Json a0 =
      WaitFor(a, dir.path(), milliseconds(3000), [](const Json& s) { return PeerAlive(s, "B"); });
  ASSERT_TRUE(PeerAlive(a0, "B")) << pa->Log();
  const Json b0 = Status(b, dir.path());
  const fs::path cycle = WriteScenario(dir.path(), "predictable", 200);
  ASSERT_EQ(Feed(cycle, {"A=" + a.input_address()}, 1.0 / interval, dir.path()).code, 0);

  // Hot-add: C names only A, and learns of B from A's answer.
  auto pc = StartDaemon("C", c, {a.peer_address()}, dir.path(), extra);
  const Json c0 = WaitFor(c, dir.path(), milliseconds(3000), [](const Json&) { return true; });
  ASSERT_FALSE(c0.is_null()) << pc->Log();
  const auto ready = Clock::now();
  const Json a1 =
      WaitFor(a, dir.path(), milliseconds(2000), [](const Json& s) { return PeerAlive(s, "C"); });
  const Json b1 =
      WaitFor(b, dir.path(), milliseconds(2000), [](const Json& s) { return PeerAlive(s, "C"); });
  const Json c1 = WaitFor(c, dir.path(), milliseconds(2000),
                          [](const Json& s) { return PeerAlive(s, "A") && PeerAlive(s, "B"); });
  const double join_ms = Ms(Clock::now() - ready);
  std::printf(
      "hot-add: C listed alive by A and B, and C sees both, %.0f ms after C answered "
      "(heartbeat %d ms)\n",
      join_ms, kHeartbeatMs);
  EXPECT_TRUE(PeerAlive(a1, "C"));
  EXPECT_TRUE(PeerAlive(b1, "C"));
  EXPECT_TRUE(PeerAlive(c1, "A"));
  EXPECT_TRUE(PeerAlive(c1, "B"));
  EXPECT_LE(join_ms, 2 * kHeartbeatMs + 100 + kSlackMs);  // status polling adds a little
  // No other daemon restarted.
  EXPECT_EQ(Str(a1, "instance"), Str(a0, "instance"));
  EXPECT_EQ(Str(b1, "instance"), Str(b0, "instance"));

  // Cross edges from C appear in A once both see the same stream.
  std::string both;
  {
    sim::ScenarioOptions o;
    o.scenario = "predictable";
    o.events = 300;
    sim::EventStream s = sim::MakeScenario(o);
    sim::EventStream two;
    two.modalities = {"A", "C"};
    for (const sim::TimedEvent& e : s.events) {
      two.events.push_back({e.t, 0, e.event});
      two.events.push_back({e.t + 0.3, 1, e.event});
    }
    const fs::path path = dir.path() / "both.csv";
    std::ofstream out(path);
    io::WriteEventsCsv(two, out);
    both = path.string();
  }
  const double cross_before = Num(Status(a, dir.path()), "cross_edges");
  ASSERT_EQ(
      Feed(both, {"A=" + a.input_address(), "C=" + c.input_address()}, 1.0 / interval, dir.path())
          .code,
      0);
  const Json a2 = Status(a, dir.path());
  const Json* c_at_a = PeerIn(a2, "C");
  ASSERT_NE(c_at_a, nullptr);
  std::printf("hot-add: A received %g activations from C; cross edges in A %g -> %g\n",
              Num(*c_at_a, "activations_received"), cross_before, Num(a2, "cross_edges"));
  EXPECT_GE(Num(*c_at_a, "activations_received"), 290);
  EXPECT_GT(Num(a2, "cross_edges"), cross_before);

  // Drop-out: kill -9 C; A and B notice within the timeout and go on.
  const double p99_before = Num(a2, "latency_p99_us");
  pc->Signal(SIGKILL);
  pc->Wait(milliseconds(1000));
  const auto killed = Clock::now();
  const Json a3 =
      WaitFor(a, dir.path(), milliseconds(3000), [](const Json& s) { return !PeerAlive(s, "C"); });
  const Json b3 =
      WaitFor(b, dir.path(), milliseconds(3000), [](const Json& s) { return !PeerAlive(s, "C"); });
  const double leave_ms = Ms(Clock::now() - killed);
  EXPECT_FALSE(PeerAlive(a3, "C"));
  EXPECT_FALSE(PeerAlive(b3, "C"));
  EXPECT_LE(leave_ms, kTimeoutMs + kHeartbeatMs + 200 + kSlackMs);
  const double events_before = Num(a3, "events_in");
  ASSERT_EQ(Feed(cycle, {"A=" + a.input_address()}, 1.0 / interval, dir.path()).code, 0);
  const Json a4 = Status(a, dir.path());
  std::printf(
      "drop-out: C (kill -9) marked not alive by A and B after %.0f ms (timeout %d ms); "
      "A's loop latency p99 %.0f us before, %.0f us after\n",
      leave_ms, kTimeoutMs, p99_before, Num(a4, "latency_p99_us"));
  EXPECT_EQ(Num(a4, "events_in"), events_before + 200);
  // The loop goes on unhindered: no input of A took longer than the 20 ms
  // deadline after C died. (Latencies themselves are reported, not asserted:
  // this machine is shared.)
  EXPECT_LE(Num(a4, "deadline_misses") - Num(a3, "deadline_misses"), 2);
  EXPECT_TRUE(PeerAlive(a4, "B"));

  // Restarted, C rejoins with a new instance.
  pc = StartDaemon("C", c, {a.peer_address()}, dir.path(), extra);
  const Json a5 =
      WaitFor(a, dir.path(), milliseconds(3000), [](const Json& s) { return PeerAlive(s, "C"); });
  const Json b5 =
      WaitFor(b, dir.path(), milliseconds(3000), [](const Json& s) { return PeerAlive(s, "C"); });
  EXPECT_TRUE(PeerAlive(a5, "C"));
  EXPECT_TRUE(PeerAlive(b5, "C"));
  EXPECT_TRUE(pa->Running());
  EXPECT_TRUE(pb->Running());
}

TEST(RatemdTest, CleanStopSaysByeAtOnce) {
  TempDir dir;
  const DaemonPorts a = FreePorts(), b = FreePorts();
  std::vector<std::string> extra = RealtimeTiming(1.0);
  extra[1] = "--net.peer_timeout_ms=5000";  // Bye must beat this by far
  auto pa = StartDaemon("A", a, {b.peer_address()}, dir.path(), extra);
  auto pb = StartDaemon("B", b, {a.peer_address()}, dir.path(), extra);
  ASSERT_TRUE(PeerAlive(
      WaitFor(a, dir.path(), milliseconds(3000), [](const Json& s) { return PeerAlive(s, "B"); }),
      "B"));
  pb->Signal(SIGTERM);
  EXPECT_EQ(pb->Wait(milliseconds(3000)), 0) << pb->Log();
  const auto stopped = Clock::now();
  const Json s =
      WaitFor(a, dir.path(), milliseconds(2000), [](const Json& j) { return !PeerAlive(j, "B"); });
  const double ms = Ms(Clock::now() - stopped);
  std::printf("clean stop: B marked gone by A %.0f ms after it exited (timeout 5000 ms)\n", ms);
  EXPECT_FALSE(PeerAlive(s, "B"));
  EXPECT_LT(ms, 1000);
}

// Peer restarts and cross edges. On the sensors' clock (1 s intervals of the
// bifurcation, B lagging, sent every 10 ms), so that what the maps learn does
// not depend on this machine's scheduling; the stream is fed in pieces whose
// times go on from one to the next, so that a daemon restarted between two
// pieces sees its stream continue.
class PeerRestart {
 public:
  static constexpr std::size_t kEvents = 700;  // per modality
  static constexpr std::size_t kLearn = 300;   // fed before B stops
  static constexpr std::size_t kFirst = 5;     // fed first after B is back

  PeerRestart(const fs::path& dir, std::vector<std::string> b_extra) : dir_(dir) {
    sim::ScenarioOptions o;
    o.scenario = "bifurcation";
    o.events = kEvents;
    o.seed = 1;
    stream_ = sim::MakeScenario(o);
    extra_ = RealtimeTiming(1.0);
    extra_.push_back("--input.use_sample_time=true");
    b_extra_ = extra_;
    b_extra_.insert(b_extra_.end(), b_extra.begin(), b_extra.end());
    pa_ = StartDaemon("A", a_, {b_.peer_address()}, dir_, extra_);
    started_ = StartB();
  }

  // Whether A and B listed each other alive after the first start.
  bool started() const { return started_; }

  const DaemonPorts& a() const { return a_; }
  const DaemonPorts& b() const { return b_; }
  Process& pa() { return *pa_; }
  Process& pb() { return *pb_; }

  // Starts B (again); true once A and B list each other alive, so that B's
  // activations reach A from its first event on.
  bool StartB() {
    pb_ = StartDaemon("B", b_, {a_.peer_address()}, dir_, b_extra_);
    return PeerAlive(WaitFor(a_, dir_, milliseconds(3000),
                             [](const Json& s) { return PeerAlive(s, "B"); }),
                     "B") &&
           PeerAlive(WaitFor(b_, dir_, milliseconds(3000),
                             [](const Json& s) { return PeerAlive(s, "A"); }),
                     "A");
  }

  // SIGTERM to B: it says Bye, saves its snapshot if it has a path, exits 0.
  int StopB() {
    pb_->Signal(SIGTERM);
    return pb_->Wait(milliseconds(3000));
  }

  // Feeds A's events [from, to) and the B events that follow each of them;
  // returns A's status once A has taken all A's events fed so far and
  // `ready` holds, or the last status after 5 s.
  template <typename Ready>
  Json Feed(std::size_t from, std::size_t to, Ready ready) {
    sim::EventStream piece;
    piece.modalities = stream_.modalities;
    std::size_t a_index = 0;
    bool in = false;
    for (const sim::TimedEvent& e : stream_.events) {
      if (e.modality == 0) {
        in = a_index >= from && a_index < to;
        ++a_index;
      }
      if (in)
        piece.events.push_back(e);
    }
    const fs::path path = dir_ / ("piece-" + std::to_string(from) + ".csv");
    {
      std::ofstream out(path);
      io::WriteEventsCsv(piece, out);
    }
    const CommandResult fed =
        RunCommand(RealtimeFeeder({Binary("ratem-feed").string(), "--events", path.string(),
                                   "--speed", "100", "--with-time", "--to",
                                   "A=" + a_.input_address(), "--to", "B=" + b_.input_address()}),
                   dir_);
    EXPECT_EQ(fed.code, 0) << fed.out;
    return WaitFor(a_, dir_, milliseconds(5000), [&](const Json& s) {
      return Num(s, "events_in") == static_cast<double>(to) && ready(s);
    });
  }

 private:
  fs::path dir_;
  sim::EventStream stream_;
  DaemonPorts a_ = FreePorts(), b_ = FreePorts();
  std::vector<std::string> extra_, b_extra_;
  std::unique_ptr<Process> pa_, pb_;
  bool started_ = false;
};

// Activations A received from B so far.
double FromB(const Json& a) {
  const Json* p = PeerIn(a, "B");
  return p != nullptr ? Num(*p, "activations_received") : 0.0;
}

TEST(RatemdTest, PeerRestartedWithoutItsSnapshotLosesItsOldCrossEdges) {
  TempDir dir;
  PeerRestart r(dir.path(), {});
  ASSERT_TRUE(r.started()) << r.pa().Log() << r.pb().Log();
  const Json learned =
      r.Feed(0, PeerRestart::kLearn, [](const Json& s) { return Num(s, "cross_edges") > 0; });
  const Json b_before = Status(r.b(), dir.path());
  ASSERT_GT(Num(learned, "cross_edges"), 0) << r.pa().Log();
  ASSERT_EQ(Num(learned, "remote_modalities"), 1);
  const double cross = Num(learned, "cross_edges"), removed = Num(learned, "edges_removed");

  ASSERT_EQ(r.StopB(), 0) << r.pb().Log();
  const Json gone = WaitFor(r.a(), dir.path(), milliseconds(2000),
                            [](const Json& s) { return !PeerAlive(s, "B"); });
  EXPECT_FALSE(PeerAlive(gone, "B"));
  EXPECT_EQ(Num(gone, "cross_edges"), cross);  // Bye keeps them

  // B comes back without a snapshot: a new, empty map under a new id, whose
  // receptor ids mean other things than the old ones.
  ASSERT_TRUE(r.StartB()) << r.pb().Log();
  const Json b_after = Status(r.b(), dir.path());
  EXPECT_EQ(Num(b_after, "receptors"), 0);
  EXPECT_EQ(Str(b_after, "map_id").size(), 16u);
  EXPECT_NE(Str(b_after, "map_id"), Str(b_before, "map_id"));

  // Its first activations carry the new id: A drops every cross edge of the
  // old map. At most one cross edge from B can form per event of A since.
  const double heard = FromB(gone);
  const Json first =
      r.Feed(PeerRestart::kLearn, PeerRestart::kLearn + PeerRestart::kFirst, [&](const Json& s) {
        return FromB(s) >= heard + PeerRestart::kFirst &&
               Num(s, "edges_removed") >= removed + cross;
      });
  // Then the new map's cross edges grow again.
  const Json relearned = r.Feed(PeerRestart::kLearn + PeerRestart::kFirst, PeerRestart::kEvents,
                                [](const Json&) { return true; });
  std::printf(
      "B restarted without its snapshot (map %s -> %s): A's cross edges %g before, %g after %zu "
      "events of the new B, %g after %zu; edges removed %g -> %g\n",
      Str(b_before, "map_id").c_str(), Str(b_after, "map_id").c_str(), cross,
      Num(first, "cross_edges"), PeerRestart::kFirst, Num(relearned, "cross_edges"),
      PeerRestart::kEvents - PeerRestart::kLearn, removed, Num(first, "edges_removed"));
  EXPECT_GE(FromB(first), heard + PeerRestart::kFirst);
  EXPECT_GE(Num(first, "edges_removed") - removed, cross);
  EXPECT_LE(Num(first, "cross_edges"), static_cast<double>(PeerRestart::kFirst));
  EXPECT_LT(Num(first, "cross_edges"), cross);
  EXPECT_GT(Num(relearned, "cross_edges"), Num(first, "cross_edges"));
  EXPECT_EQ(Num(relearned, "events_in"), static_cast<double>(PeerRestart::kEvents));
  for (const Json* s : {&gone, &first, &relearned})
    EXPECT_EQ(Num(*s, "remote_modalities"), 1);
  EXPECT_EQ(Str(Status(r.b(), dir.path()), "map_id"), Str(b_after, "map_id"));
}

TEST(RatemdTest, PeerRestartedFromItsSnapshotKeepsItsMapIdAndCrossEdges) {
  TempDir dir;
  const fs::path snapshot = dir.path() / "B.snp";
  PeerRestart r(dir.path(), {"--snapshot.path=" + snapshot.string()});
  ASSERT_TRUE(r.started()) << r.pa().Log() << r.pb().Log();
  const Json learned =
      r.Feed(0, PeerRestart::kLearn, [](const Json& s) { return Num(s, "cross_edges") > 0; });
  const Json b_before = Status(r.b(), dir.path());
  ASSERT_GT(Num(learned, "cross_edges"), 0) << r.pa().Log();
  const double cross = Num(learned, "cross_edges"), removed = Num(learned, "edges_removed");

  ASSERT_EQ(r.StopB(), 0) << r.pb().Log();
  ASSERT_TRUE(fs::exists(snapshot));
  ASSERT_TRUE(r.StartB()) << r.pb().Log();
  const Json b_after = Status(r.b(), dir.path());
  EXPECT_EQ(Str(b_after, "map_id"), Str(b_before, "map_id"));
  EXPECT_EQ(Num(b_after, "receptors"), Num(b_before, "receptors"));
  EXPECT_NE(Str(b_after, "instance"), Str(b_before, "instance"));

  // Its activations carry the same id: A keeps the cross edges from it.
  const Json gone = Status(r.a(), dir.path());
  const double heard = FromB(gone);
  const Json first = r.Feed(PeerRestart::kLearn, PeerRestart::kLearn + PeerRestart::kFirst,
                            [&](const Json& s) { return FromB(s) >= heard + PeerRestart::kFirst; });
  const Json rest = r.Feed(PeerRestart::kLearn + PeerRestart::kFirst, PeerRestart::kEvents,
                           [](const Json&) { return true; });
  std::printf(
      "B restarted from its snapshot (map %s, kept): A's cross edges %g before, %g after %zu "
      "events, %g after %zu; edges removed %g -> %g -> %g\n",
      Str(b_after, "map_id").c_str(), cross, Num(first, "cross_edges"), PeerRestart::kFirst,
      Num(rest, "cross_edges"), PeerRestart::kEvents - PeerRestart::kLearn, removed,
      Num(first, "edges_removed"), Num(rest, "edges_removed"));
  EXPECT_GE(FromB(first), heard + PeerRestart::kFirst);
  EXPECT_LT(Num(first, "edges_removed") - removed, cross);
  EXPECT_GT(Num(first, "cross_edges"), static_cast<double>(PeerRestart::kFirst));
  EXPECT_GE(Num(first, "cross_edges"), cross / 2);
  EXPECT_GE(Num(rest, "cross_edges"), cross / 2);
  for (const Json* s : {&gone, &first, &rest})
    EXPECT_EQ(Num(*s, "remote_modalities"), 1);
}

TEST(RatemdTest, ByeAndTimeoutKeepTheCrossEdges) {
  TempDir dir;
  PeerRestart r(dir.path(), {});
  ASSERT_TRUE(r.started()) << r.pa().Log() << r.pb().Log();
  const Json learned =
      r.Feed(0, PeerRestart::kLearn, [](const Json& s) { return Num(s, "cross_edges") > 0; });
  ASSERT_GT(Num(learned, "cross_edges"), 0) << r.pa().Log();

  // Bye: B is listed gone at once, its cross edges stay (without input).
  ASSERT_EQ(r.StopB(), 0) << r.pb().Log();
  const Json bye = WaitFor(r.a(), dir.path(), milliseconds(1000),
                           [](const Json& s) { return !PeerAlive(s, "B"); });
  EXPECT_FALSE(PeerAlive(bye, "B"));
  EXPECT_NE(r.pa().Log().find("peer B said bye"), std::string::npos) << r.pa().Log();
  EXPECT_EQ(Num(bye, "cross_edges"), Num(learned, "cross_edges"));
  EXPECT_EQ(Num(bye, "edges_removed"), Num(learned, "edges_removed"));
  EXPECT_EQ(Num(bye, "remote_modalities"), 1);

  // Timeout: B back (no activation sent, so A learns nothing of its new map),
  // then killed; A marks it not alive after the timeout and keeps the edges.
  ASSERT_TRUE(r.StartB()) << r.pb().Log();
  r.pb().Signal(SIGKILL);
  r.pb().Wait(milliseconds(1000));
  const Json timeout = WaitFor(r.a(), dir.path(), milliseconds(3000),
                               [](const Json& s) { return !PeerAlive(s, "B"); });
  std::printf(
      "bye and timeout: A's cross edges %g before B's clean stop, %g after it, %g after B "
      "timed out\n",
      Num(learned, "cross_edges"), Num(bye, "cross_edges"), Num(timeout, "cross_edges"));
  EXPECT_FALSE(PeerAlive(timeout, "B"));
  EXPECT_EQ(Num(timeout, "cross_edges"), Num(learned, "cross_edges"));
  EXPECT_EQ(Num(timeout, "edges_removed"), Num(learned, "edges_removed"));
  EXPECT_EQ(Num(timeout, "remote_modalities"), 1);
}

TEST(RatemdTest, GarbageIsDroppedCountedAndNeverAnswered) {
  TempDir dir;
  const DaemonPorts a = FreePorts();
  auto pa = StartDaemon("A", a, {}, dir.path(), Timing(1.0));
  const Json s0 = WaitFor(a, dir.path(), milliseconds(3000), [](const Json&) { return true; });
  ASSERT_FALSE(s0.is_null()) << pa->Log();

  const std::vector<std::uint8_t> valid = net::EncodeStatusRequest("probe", 1, 7);
  std::vector<std::vector<std::uint8_t>> garbage;
  std::mt19937 rng(5);
  for (int i = 0; i < 30; ++i) {
    std::vector<std::uint8_t> g(1 + rng() % 300);
    for (auto& byte : g)
      byte = static_cast<std::uint8_t>(rng());
    garbage.push_back(g);
  }
  for (std::size_t n = 1; n < valid.size(); n += valid.size() / 40) {
    garbage.emplace_back(valid.begin(), valid.begin() + static_cast<std::ptrdiff_t>(n));
  }
  garbage.emplace_back(2000, 0x08);   // oversized
  garbage.emplace_back(3000, 0x08);   // longer than ratemd's 2 KiB receive slot: cut
  garbage.emplace_back(60000, 0x08);  // and far longer
  std::vector<std::uint8_t> wrong_magic = valid;
  wrong_magic[1] ^= 0xff;  // inside the fixed32 magic
  garbage.push_back(wrong_magic);

  std::size_t replies = 0;
  for (const int port : {a.peer, a.input, a.status}) {
    for (const auto& g : garbage)
      replies += SendRawGetsReply(port, g, milliseconds(5)) ? 1 : 0;
  }
  std::this_thread::sleep_for(milliseconds(300));
  EXPECT_EQ(replies, 0u);
  EXPECT_TRUE(pa->Running()) << pa->Log();
  const Json s1 = Status(a, dir.path());
  ASSERT_FALSE(s1.is_null()) << "the status port no longer answers";
  const auto all_dropped = [](const Json& s) {
    return Num(s, "datagrams_malformed") + Num(s, "dropped_oversized") +
           Num(s, "dropped_wrong_port") + Num(s, "dropped_refused") + Num(s, "dropped_bad_mac") +
           Num(s, "dropped_replayed");
  };
  const double dropped = all_dropped(s1) - all_dropped(s0);
  std::printf(
      "garbage: %zu datagrams at each of 3 ports, %g counted dropped (malformed %g), 0 "
      "answered\n",
      garbage.size(), dropped, Num(s1, "datagrams_malformed") - Num(s0, "datagrams_malformed"));
  // A few truncations may still parse as a valid, harmless datagram; every
  // one that did not is counted.
  EXPECT_GE(dropped, 3.0 * static_cast<double>(garbage.size()) * 0.8);
  // Each of the three over kMaxDatagram, at each port, by its real size: the
  // two cut to the receive slot as well.
  EXPECT_GE(Num(s1, "dropped_oversized") - Num(s0, "dropped_oversized"), 9.0);
  // The valid request itself is answered.
  EXPECT_TRUE(SendRawGetsReply(a.status, valid, milliseconds(500)));
}

TEST(RatemdTest, RestartKeepsTheMap) {
  TempDir dir;
  const double interval = 0.01;
  const DaemonPorts a = FreePorts();
  std::vector<std::string> extra = RealtimeTiming(interval);
  extra.push_back("--snapshot.path=" + (dir.path() / "A.snp").string());
  auto pa = StartDaemon("A", a, {}, dir.path(), extra);
  ASSERT_FALSE(
      WaitFor(a, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null());
  ASSERT_EQ(Feed(WriteScenario(dir.path(), "random", 300), {"A=" + a.input_address()},
                 1.0 / interval, dir.path())
                .code,
            0);
  const Json before = Status(a, dir.path());
  ASSERT_GT(Num(before, "receptors"), 50);
  pa->Signal(SIGTERM);
  ASSERT_EQ(pa->Wait(milliseconds(3000)), 0) << pa->Log();
  ASSERT_TRUE(fs::exists(dir.path() / "A.snp"));
  pa = StartDaemon("A", a, {}, dir.path(), extra);
  const Json after = WaitFor(a, dir.path(), milliseconds(3000), [](const Json&) { return true; });
  ASSERT_FALSE(after.is_null()) << pa->Log();
  std::printf("restart: receptors %g before the clean stop, %g after the restart\n",
              Num(before, "receptors"), Num(after, "receptors"));
  EXPECT_EQ(Num(after, "receptors"), Num(before, "receptors"));
  EXPECT_EQ(Num(after, "internal_edges"), Num(before, "internal_edges"));
  EXPECT_NE(Str(after, "instance"), Str(before, "instance"));

  // A corrupt snapshot stops nothing: it is kept aside and the daemon starts empty.
  pa->Signal(SIGTERM);
  ASSERT_EQ(pa->Wait(milliseconds(3000)), 0) << pa->Log();
  {
    // Flip the bits of one payload byte (writing a fixed value would leave the
    // file intact whenever the byte already held it: 1 run in 256).
    std::fstream f(dir.path() / "A.snp", std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(40);
    const int byte = f.get();
    f.seekp(40);
    f.put(static_cast<char>(byte ^ 0xFF));
  }
  pa = StartDaemon("A", a, {}, dir.path(), extra);
  const Json empty = WaitFor(a, dir.path(), milliseconds(3000), [](const Json&) { return true; });
  ASSERT_FALSE(empty.is_null()) << pa->Log();
  EXPECT_EQ(Num(empty, "receptors"), 0);
  int aside = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) {
    aside += e.path().filename().string().rfind("A.snp.bad-", 0) == 0 ? 1 : 0;
  }
  EXPECT_EQ(aside, 1);
  EXPECT_NE(pa->Log().find("snapshot unusable"), std::string::npos) << pa->Log();
}

TEST(RatemdTest, BadConfigurationStopsStartUpNamingTheKey) {
  TempDir dir;
  const fs::path typo = dir.path() / "typo.toml";
  std::ofstream(typo) << "[node]\nname = \"a\"\n[net]\nlisen = \"127.0.0.1:1\"\n";
  CommandResult r = RunCommand({Binary("ratemd").string(), "--config", typo.string()}, dir.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("typo.toml:4"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("net.lisen"), std::string::npos) << r.out;
  r = RunCommand({Binary("ratemd").string(), "--node.name=a", "--net.heartbeat_ms=fast"},
                 dir.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("net.heartbeat_ms"), std::string::npos) << r.out;
  r = RunCommand({Binary("ratemd").string(), "--node.name=a", "--net.listen=nowhere"}, dir.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("net.listen"), std::string::npos) << r.out;
  r = RunCommand({Binary("ratemd").string(), "--config", (dir.path() / "none.toml").string()},
                 dir.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("none.toml"), std::string::npos) << r.out;
}

// ratem-world's laser as a Hokuyo UTM-30LX: 1 081 beams, 4 fragments a scan,
// reassembled by the daemon and clustered into places by scan_match.
TEST(RatemdTest, AWorldLidarOf1081BeamsArrivesWhole) {
  TempDir dir;
  const DaemonPorts laser = FreePorts();
  auto lp = StartDaemon("laser", laser, {}, dir.path(),
                        {"--clustering.features=scan_match", "--input.use_sample_time=true"});
  ASSERT_FALSE(
      WaitFor(laser, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << lp->Log();
  const CommandResult world =
      RunCommand({Binary("ratem-world").string(), "--duration", "60", "--speed", "10",
                  "--no-external", "--world.laser_beams=1081", "--to",
                  "laser=" + laser.input_address(), "--csv", (dir.path() / "world").string()},
                 dir.path());
  ASSERT_EQ(world.code, 0) << world.out;
  std::size_t rows = 0;
  {
    std::ifstream in(dir.path() / "world" / "samples.csv");
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line))
      rows += line.find(",laser,") != std::string::npos ? 1 : 0;
  }
  const Json s = WaitFor(laser, dir.path(), milliseconds(3000), [&](const Json& j) {
    return Num(j, "samples_in") == static_cast<double>(rows);
  });
  std::printf(
      "1081-beam world laser: %zu scans sent, %g fragments, %g whole, %g incomplete, "
      "%g cells\n",
      rows, Num(s, "fragments_in"), Num(s, "samples_reassembled"), Num(s, "samples_incomplete"),
      Num(s, "cells"));
  ASSERT_GT(rows, 100u);
  EXPECT_EQ(Num(s, "samples_in"), static_cast<double>(rows)) << lp->Log();
  EXPECT_EQ(Num(s, "samples_reassembled"), static_cast<double>(rows));
  EXPECT_EQ(Num(s, "fragments_in"), 4.0 * static_cast<double>(rows));
  EXPECT_EQ(Num(s, "samples_incomplete"), 0);
  EXPECT_EQ(Num(s, "inputs_rejected"), 0) << lp->Log();
  EXPECT_GT(Num(s, "cells"), 2);
}

TEST(RatemdTest, RawSamplesEndToEnd) {
  TempDir dir;
  const double speed = 20.0;
  const DaemonPorts laser = FreePorts(), sonar = FreePorts();
  std::vector<std::string> extra = RealtimeTiming(1.0 / speed);
  auto lp = StartDaemon("laser", laser, {sonar.peer_address()}, dir.path(), [&] {
    auto e = extra;
    e.push_back("--clustering.precision=10");
    return e;
  }());
  auto sp = StartDaemon("sonar", sonar, {laser.peer_address()}, dir.path(), [&] {
    auto e = extra;
    e.push_back("--clustering.precision=1");
    return e;
  }());
  ASSERT_TRUE(PeerAlive(WaitFor(laser, dir.path(), milliseconds(3000),
                                [](const Json& s) { return PeerAlive(s, "sonar"); }),
                        "sonar"))
      << lp->Log();
  // ratem-world's robot, 240 virtual seconds at 20x, straight to the daemons.
  const CommandResult world = RunCommand(
      RealtimeFeeder({Binary("ratem-world").string(), "--duration", "240", "--speed",
                      std::to_string(speed), "--no-external", "--to",
                      "laser=" + laser.input_address(), "--to", "sonar=" + sonar.input_address(),
                      "--csv", (dir.path() / "world").string()}),
      dir.path());
  ASSERT_EQ(world.code, 0) << world.out;
  std::this_thread::sleep_for(milliseconds(200));
  const Json l = Status(laser, dir.path()), s = Status(sonar, dir.path());
  std::size_t laser_rows = 0, sonar_rows = 0;
  {
    std::ifstream in(dir.path() / "world" / "samples.csv");
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) {
      laser_rows += line.find(",laser,") != std::string::npos ? 1 : 0;
      sonar_rows += line.find(",sonar,") != std::string::npos ? 1 : 0;
    }
  }
  std::printf(
      "raw samples through daemons: laser %g samples -> %g cells, %g events, %g receptors, "
      "hits/pred %.3f; sonar %g samples -> %g cells, %g events, %g receptors, hits/pred "
      "%.3f; cross edges %g / %g\n",
      Num(l, "samples_in"), Num(l, "cells"), Num(l, "events_in"), Num(l, "receptors"), HitRate(l),
      Num(s, "samples_in"), Num(s, "cells"), Num(s, "events_in"), Num(s, "receptors"), HitRate(s),
      Num(l, "cross_edges"), Num(s, "cross_edges"));
  EXPECT_EQ(Num(l, "samples_in"), static_cast<double>(laser_rows));
  EXPECT_EQ(Num(s, "samples_in"), static_cast<double>(sonar_rows));
  EXPECT_GT(Num(l, "cells"), 10);
  EXPECT_GT(Num(l, "events_in"), 50);
  EXPECT_LT(Num(l, "events_in"), Num(l, "samples_in"));  // events only on cluster transitions
  EXPECT_GT(Num(s, "receptors"), 10);
  EXPECT_GT(Num(*PeerIn(l, "sonar"), "activations_received"), 50);
  EXPECT_EQ(Num(l, "inputs_rejected"), 0);

  // The same samples replayed by ratem-feed reach a fresh daemon just as well,
  // one that chooses its own precision on the histogram front end
  // (config/laser.toml's setting) and logs the value it chose.
  const DaemonPorts again = FreePorts();
  auto ap = StartDaemon("laser", again, {}, dir.path(), [&] {
    auto e = extra;
    e.push_back("--clustering.precision=auto");
    e.push_back("--clustering.features=histogram");
    return e;
  }());
  ASSERT_FALSE(
      WaitFor(again, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null());
  const CommandResult fed =
      RunCommand(RealtimeFeeder({Binary("ratem-feed").string(), "--samples",
                                 (dir.path() / "world" / "samples.csv").string(), "--to",
                                 "laser=" + again.input_address(), "--skip-unrouted", "--speed",
                                 std::to_string(4 * speed)}),
                 dir.path());
  ASSERT_EQ(fed.code, 0) << fed.out;
  std::this_thread::sleep_for(milliseconds(200));
  const Json a = Status(again, dir.path());
  EXPECT_EQ(Num(a, "samples_in"), static_cast<double>(laser_rows));
  // The first 300 samples choose p and then make their events.
  EXPECT_GT(Num(a, "events_in"), 50) << ap->Log();
  EXPECT_LT(Num(a, "events_in"), Num(a, "samples_in"));
  const std::string log = ap->Log();
  const std::size_t chose = log.find("clustering.precision = \"auto\" chose p = ");
  ASSERT_NE(chose, std::string::npos) << log;
  const double p = std::strtod(log.c_str() + chose + 40, nullptr);
  std::printf("replayed into a daemon at precision \"auto\", histogram: p = %g, %g events\n", p,
              Num(a, "events_in"));
  EXPECT_GT(p, 0.0);
  EXPECT_LT(p, 1.0);  // a distance between shares of beams, at most sqrt(2)
  EXPECT_NE(log.find("from the first 300 samples"), std::string::npos) << log;
  // The status shows the chosen value (the log rounds it to 6 digits), and the
  // fixed one of the first daemon.
  EXPECT_NEAR(Num(a, "precision"), p, 1e-5 * p);
  EXPECT_EQ(Num(l, "precision"), 10.0);
  EXPECT_TRUE(a.at("splits").is_number_unsigned());
}

TEST(RatemdTest, TellsSystemdReadyWatchdogAndStopping) {
  TempDir dir;
  const fs::path path = dir.path() / "notify.sock";
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", path.c_str());
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  ::setenv("NOTIFY_SOCKET", path.c_str(), 1);
  ::setenv("WATCHDOG_USEC", "200000", 1);
  auto p = StartDaemon("A", FreePorts(), {}, dir.path(), Timing(1.0));
  ::unsetenv("NOTIFY_SOCKET");
  ::unsetenv("WATCHDOG_USEC");
  std::string received;
  const auto read_for = [&](milliseconds ms) {
    const auto until = Clock::now() + ms;
    while (Clock::now() < until) {
      pollfd pf{fd, POLLIN, 0};
      if (::poll(&pf, 1, 50) > 0) {
        char buf[256];
        const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
        if (n > 0)
          received += std::string(buf, static_cast<std::size_t>(n)) + "\n";
      }
    }
  };
  read_for(milliseconds(1000));
  EXPECT_NE(received.find("READY=1"), std::string::npos) << received << p->Log();
  EXPECT_NE(received.find("WATCHDOG=1"), std::string::npos) << received;
  p->Signal(SIGTERM);
  read_for(milliseconds(500));
  EXPECT_EQ(p->Wait(milliseconds(2000)), 0) << p->Log();
  EXPECT_NE(received.find("STOPPING=1"), std::string::npos) << received;
  ::close(fd);
}

TEST(RatemdTest, RealtimeSettingsAreAppliedOrTheRefusalLogged) {
  TempDir dir;
  std::vector<std::string> extra = Timing(1.0);
  extra.push_back("--realtime.priority=10");
  extra.push_back("--realtime.cpu=0");
  const DaemonPorts ports = FreePorts();
  auto p = StartDaemon("A", ports, {}, dir.path(), extra);
  ASSERT_FALSE(
      WaitFor(ports, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << p->Log();
  const std::string log = p->Log();
  // Either it runs SCHED_FIFO (root) or it says why not; either way it runs.
  const bool applied = log.find("realtime: SCHED_FIFO priority 10") != std::string::npos;
  const bool refused = log.find("SCHED_FIFO priority 10 refused") != std::string::npos;
  EXPECT_TRUE(applied || refused) << log;
  if (applied) {
    const CommandResult chrt = RunCommand({"chrt", "-p", std::to_string(p->pid())}, dir.path());
    EXPECT_NE(chrt.out.find("SCHED_FIFO"), std::string::npos) << chrt.out;
  }
  std::printf("realtime: SCHED_FIFO %s\n", applied ? "applied" : "refused (logged)");
}

TEST(RatemctlTest, SilentDaemonIsAClearError) {
  TempDir dir;
  const CommandResult r =
      RunCommand({Binary("ratemctl").string(), "status", "--target",
                  "127.0.0.1:" + std::to_string(FreeUdpPort()), "--timeout-ms", "200"},
                 dir.path());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("no answer"), std::string::npos) << r.out;
}

// `ratemctl keygen --identity NAME FILE`: the secret FILE (0600) and FILE.pub
// (0644), which net loads back as one key pair; never over an existing file,
// never under a name that is no modality name. `keygen FILE` is the shared key.
TEST(RatemctlTest, KeygenWritesAnIdentityAndItsPublicHalf) {
  TempDir dir;
  const fs::path file = dir.path() / "laser.key";
  const auto keygen = [&](std::vector<std::string> args) {
    args.insert(args.begin(), {Binary("ratemctl").string(), "keygen"});
    return RunCommand(args, dir.path());
  };
  CommandResult r = keygen({"--identity", "laser", file.string()});
  ASSERT_EQ(r.code, 0) << r.out;
  std::printf("%s", r.out.c_str());
  EXPECT_NE(r.out.find("wrote the identity laser to " + file.string() + " (secret, mode 0600"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find(file.string() + ".pub (public: copy it to each host that is to accept "
                                       "laser, into its net.peer_keys, input.sensor_keys or "
                                       "output.listener_keys, or a tool's --accept)"),
            std::string::npos)
      << r.out;
  struct stat secret {};
  struct stat pub {};
  ASSERT_EQ(::stat(file.c_str(), &secret), 0);
  ASSERT_EQ(::stat((file.string() + ".pub").c_str(), &pub), 0);
  EXPECT_EQ(secret.st_mode & 0777, 0600u);
  EXPECT_EQ(pub.st_mode & 0777, 0644u);
  const net::Identity id = net::LoadIdentityFile(file.string());
  const net::PublicIdentity p = net::LoadPublicFile(file.string() + ".pub");
  EXPECT_EQ(id.name, "laser");
  EXPECT_EQ(p.name, "laser");
  EXPECT_EQ(p.public_key, id.public_key);
  std::ifstream in(file.string() + ".pub");
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("ratem-public 1 laser ", 0), 0u) << line;

  // Never over an existing file, secret or public: a run-time failure.
  r = keygen({"--identity", "laser", file.string()});
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("File exists"), std::string::npos) << r.out;
  fs::remove(file);
  r = keygen({"--identity", "laser", file.string()});
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find(file.string() + ".pub: File exists"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(file));
  // A name that is no modality name: a usage error, nothing written.
  const fs::path bad = dir.path() / "bad.key";
  r = keygen({"--identity", "two words", bad.string()});
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("identity name 'two words' is not 1 to 32 of [A-Za-z0-9_.-]"),
            std::string::npos)
      << r.out;
  r = keygen({"--identity", std::string(33, 'a'), bad.string()});
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_FALSE(fs::exists(bad));
  EXPECT_FALSE(fs::exists(bad.string() + ".pub"));
  // The shared key as before: 32 bytes, 0600, no .pub.
  const fs::path shared = dir.path() / "shared.key";
  r = keygen({shared.string()});
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(fs::file_size(shared), 32u);
  EXPECT_FALSE(fs::exists(shared.string() + ".pub"));
  EXPECT_NO_THROW(net::LoadKeyFile(shared.string()));
}

}  // namespace
}  // namespace ratem::testing

namespace ratem::testing {
namespace {

TEST(RatemdTest, ASnapshotThatCannotBeSavedIsNeverSilent) {
  TempDir dir;
  const DaemonPorts a = FreePorts();
  // A directory that does not exist: the start stops, naming it.
  auto missing = StartDaemon("A", a, {}, dir.path(),
                             {"--snapshot.path=" + (dir.path() / "nowhere" / "A.snp").string()});
  EXPECT_EQ(missing->Wait(milliseconds(3000)), 1) << missing->Log();
  EXPECT_NE(missing->Log().find("does not exist"), std::string::npos) << missing->Log();
  // The directory goes away while the daemon runs: the final save fails and
  // the exit code says so.
  const fs::path state = dir.path() / "state";
  fs::create_directories(state);
  auto pa = StartDaemon("A", a, {}, dir.path(), {"--snapshot.path=" + (state / "A.snp").string()});
  ASSERT_FALSE(
      WaitFor(a, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << pa->Log();
  fs::remove_all(state);
  pa->Signal(SIGTERM);
  EXPECT_EQ(pa->Wait(milliseconds(3000)), 1) << pa->Log();
  EXPECT_NE(pa->Log().find("snapshot not saved"), std::string::npos) << pa->Log();
}

TEST(RatemdTest, RefusedInputsAreLoggedOncePerKind) {
  TempDir dir;
  const DaemonPorts a = FreePorts();
  auto pa = StartDaemon("A", a, {}, dir.path(), {"--clustering.precision=1"});
  ASSERT_FALSE(
      WaitFor(a, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << pa->Log();
  // 90-value samples, then 180-value ones: the latter are refused.
  RawPeer sensor("feed", net::NewInstance());
  for (int k = 0; k < 40; ++k) {
    wire::Envelope e = sensor.Envelope();
    for (int i = 0; i < (k < 10 ? 90 : 180); ++i)
      e.mutable_sensor_sample()->add_values(static_cast<float>(k % 3));
    sensor.Send(a.input, e);
    std::this_thread::sleep_for(milliseconds(2));
  }
  std::this_thread::sleep_for(milliseconds(200));
  const Json s = Status(a, dir.path());
  const std::string log = pa->Log();
  std::size_t lines = 0;
  for (std::size_t at = log.find("input refused"); at != std::string::npos;
       at = log.find("input refused", at + 1))
    ++lines;
  std::printf("refused inputs: %g counted, %zu warning line(s)\n", Num(s, "inputs_rejected"),
              lines);
  EXPECT_EQ(Num(s, "inputs_rejected"), 30);
  EXPECT_EQ(lines, 1u) << log;
  EXPECT_NE(log.find("warning A: input refused"), std::string::npos) << log;
}

TEST(RatemdTest, ExitCodesFollowOneRule) {
  // 2 for usage and configuration, 1 at run time (README, "Exit codes").
  TempDir dir;
  const auto code = [&](const std::vector<std::string>& argv) {
    return RunCommand(argv, dir.path()).code;
  };
  EXPECT_EQ(code({Binary("ratemd").string(), "--no-such-flag"}), 2);
  EXPECT_EQ(code({Binary("ratemd").string(), "--node.name=a", "--net.heartbeat_ms=0"}), 2);
  EXPECT_EQ(code({Binary("ratem-feed").string(), "--events", "/dev/null"}), 2);
  EXPECT_EQ(code({Binary("ratemctl").string(), "listen", "not-an-address"}), 2);
  EXPECT_EQ(code({Binary("ratemctl").string(), "status", "--target",
                  "127.0.0.1:" + std::to_string(FreeUdpPort()), "--timeout-ms", "100"}),
            1);
  EXPECT_EQ(code({Binary("ratemd").string(), "--node.name=a", "--net.key_file=/nonexistent"}), 1);
}

// ratem-feed sends a CARMEN log's scans to a daemon that takes its front end's
// geometry from its own config: where ROBOTLASER1 says the scans span other
// than 180 degrees, it says what the daemon needs.
TEST(RatemFeedTest, SaysWhichScanGeometryTheDaemonNeeds) {
  TempDir dir;
  const auto line = [](const std::string& fov, int t) {
    return "ROBOTLASER1 0 -2.356194 " + fov +
           " 0.785398 81.9 0.01 0 5 1.1 1.2 1.3 1.4 1.5 0 2.0 3.0 0.5 1.9 3.0 0.5 0.1 0.02 100 "
           "100 0.55 " +
           std::to_string(t) + " host " + std::to_string(t) + "\n";
  };
  const fs::path wide = dir.path() / "wide.log", narrow = dir.path() / "narrow.log";
  std::ofstream(wide) << line("4.712389", 1) << line("4.712389", 2);
  std::ofstream(narrow) << line("3.141593", 1) << line("3.141593", 2);
  // Nothing listens there: the feeder says so and fails (FeedersSayWhenNothingListens).
  const std::string to = "127.0.0.1:" + std::to_string(FreeUdpPort());
  const CommandResult w = RunCommand({Binary("ratem-feed").string(), "--carmen", wide.string(),
                                      "--laser-to", to, "--speed", "100"},
                                     dir.path());
  EXPECT_EQ(w.code, 1) << w.out;
  EXPECT_NE(
      w.out.find("laser scans span 270 degrees: give that daemon clustering.scan_fov_deg = 270"),
      std::string::npos)
      << w.out;
  const CommandResult n = RunCommand({Binary("ratem-feed").string(), "--carmen", narrow.string(),
                                      "--laser-to", to, "--speed", "100"},
                                     dir.path());
  EXPECT_EQ(n.code, 1) << n.out;
  EXPECT_EQ(n.out.find("scan_fov_deg"), std::string::npos) << n.out;
}

// A feed to a port where nothing listens is an error, named; to a daemon, not.
TEST(RatemFeedTest, FeedersSayWhenNothingListens) {
  TempDir dir;
  const fs::path events = dir.path() / "events.csv";
  std::ofstream(events) << "t,modality,event\n0,A,1\n0.1,B,2\n0.2,A,3\n0.3,B,1\n";
  const int nowhere = FreeUdpPort();
  const CommandResult lost = Feed(
      events, {"A=127.0.0.1:" + std::to_string(nowhere), "B=127.0.0.1:" + std::to_string(nowhere)},
      4.0, dir.path());
  EXPECT_EQ(lost.code, 1) << lost.out;
  EXPECT_NE(lost.out.find("nothing listens on 127.0.0.1:" + std::to_string(nowhere)),
            std::string::npos)
      << lost.out;
  // ratem-world too.
  const CommandResult world =
      RunCommand({Binary("ratem-world").string(), "--duration", "5", "--speed", "50", "--to",
                  "laser=127.0.0.1:" + std::to_string(nowhere)},
                 dir.path());
  EXPECT_EQ(world.code, 1) << world.out;
  EXPECT_NE(
      world.out.find("ratem-world: error: nothing listens on 127.0.0.1:" + std::to_string(nowhere)),
      std::string::npos)
      << world.out;
  const DaemonPorts a = FreePorts();
  auto pa = StartDaemon("A", a, {}, dir.path());
  ASSERT_FALSE(
      WaitFor(a, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << pa->Log();
  const CommandResult fed =
      Feed(events, {"A=" + a.input_address(), "B=" + a.input_address()}, 1.0, dir.path());
  EXPECT_EQ(fed.code, 0) << fed.out;
  EXPECT_EQ(fed.out.find("nothing listens"), std::string::npos) << fed.out;
}

// Every dropped datagram is logged by reason and source, once a minute per
// pair with its count: a feeder without a session, a second one, replays;
// and the handshakes of a peer under another key are refused, and said so.
TEST(RatemdTest, DropsAreLoggedByReasonAndSource) {
  TempDir dir;
  const fs::path key = dir.path() / "ratem.key", other = dir.path() / "other.key";
  ASSERT_EQ(RunCommand({Binary("ratemctl").string(), "keygen", key.string()}, dir.path()).code, 0);
  ASSERT_EQ(RunCommand({Binary("ratemctl").string(), "keygen", other.string()}, dir.path()).code,
            0);
  const DaemonPorts a = FreePorts(), b = FreePorts();
  auto pa = StartDaemon("A", a, {b.peer_address()}, dir.path(),
                        {"--input.key_file=" + key.string(), "--net.key_file=" + key.string()});
  auto pb = StartDaemon("B", b, {a.peer_address()}, dir.path(),
                        {"--input.key_file=" + key.string(), "--net.key_file=" + other.string()});
  ASSERT_FALSE(
      WaitFor(a, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << pa->Log();
  RawPeer keyless("feed", net::NewInstance()), second("feed2", net::NewInstance());
  for (int k = 0; k < 30; ++k) {
    for (RawPeer* p : {&keyless, &second}) {
      wire::Envelope e = p->Envelope();
      e.mutable_event_sample()->set_event(k % 3);
      p->Send(a.input, e);
    }
  }
  RawPeer keyed("feed3", net::NewInstance());
  keyed.set_key(net::LoadKeyFile(key.string()));
  wire::Envelope e = keyed.Envelope();
  e.mutable_event_sample()->set_event(1);
  const std::vector<std::uint8_t> bytes = keyed.Send(a.input, e);
  for (int k = 0; k < 5; ++k)
    keyed.SendBytes(a.input, bytes);                // replays
  std::this_thread::sleep_for(milliseconds(1500));  // a few heartbeats of B under its other key
  const Json s = Status(a, dir.path());
  EXPECT_EQ(Num(s, "sealed_dropped") >= 65, true) << s.dump();
  const std::string log = pa->Log();
  const auto count = [&](const std::string& text) {
    std::size_t n = 0;
    for (std::size_t at = log.find(text); at != std::string::npos; at = log.find(text, at + 1))
      ++n;
    return n;
  };
  EXPECT_EQ(count("dropped a datagram from " + keyless.listen() +
                  ": no_session, not sealed in a session on the sensor port"),
            1u)
      << log;
  EXPECT_EQ(count("dropped a datagram from " + second.listen() +
                  ": no_session, not sealed in a session on the sensor port"),
            1u)
      << log;
  EXPECT_NE(log.find("is the sender's key in input.sensor_keys (or input.key_file)?"),
            std::string::npos)
      << log;
  EXPECT_EQ(count("dropped a datagram from " + keyed.listen() + ": replayed"), 1u) << log;
  // B's handshakes under its other key: refused, and said so.
  EXPECT_NE(log.find("is not accepted on the peer port"), std::string::npos) << log;
  // B hears A under the other key just the same.
  EXPECT_NE(pb->Log().find("is not accepted on the peer port"), std::string::npos) << pb->Log();
}

// The shipped configs start as written for a user who is not root: the
// identities and the snapshots go under ~/.local/state/ratem, each daemon
// writing its own identity (mode 0600) and its .pub, which the others take
// as it appears. Run as nobody when the test runs as root. The ports are the test's own, so
// that parallel tests do not collide; every other key is the file's.
TEST(RatemdTest, ShippedConfigsStartAsAUser) {
  TempDir dir;
  const fs::path home = dir.path() / "home";
  fs::create_directories(home);
  std::vector<std::string> as_user;
  if (::geteuid() == 0) {
    ::chmod(dir.path().c_str(), 0711);  // nobody may pass through to its home
    ASSERT_EQ(::chown(home.c_str(), 65534, 65534), 0);
    as_user = {"setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"};
  }
  as_user.insert(as_user.end(),
                 {"env", "-u", "XDG_STATE_HOME", "-u", "STATE_DIRECTORY", "HOME=" + home.string()});
  std::vector<DaemonPorts> ports;
  std::vector<std::unique_ptr<Process>> daemons;
  const std::vector<std::string> modalities = {"laser", "sonar", "external"};
  for (std::size_t i = 0; i < modalities.size(); ++i) {
    DaemonPorts p = FreePorts();
    p.prefix = as_user;
    ports.push_back(p);
  }
  for (std::size_t i = 0; i < modalities.size(); ++i) {
    std::vector<std::string> argv = as_user;
    argv.insert(argv.end(), {Binary("ratemd").string(), "--config",
                             std::string(RATEM_SOURCE_DIR) + "/config/" + modalities[i] + ".toml",
                             "--net.listen=" + ports[i].peer_address(),
                             "--status.listen=" + ports[i].status_address(),
                             "--input.listen=" + ports[i].input_address(),
                             "--net.peers=" + ports[(i + 1) % 3].peer_address()});
    daemons.push_back(std::make_unique<Process>(argv, dir.path() / (modalities[i] + ".log")));
  }
  for (std::size_t i = 0; i < modalities.size(); ++i) {
    const Json s = WaitFor(ports[i], dir.path(), milliseconds(5000),
                           [&](const Json& j) { return PeerAlive(j, modalities[(i + 1) % 3]); });
    ASSERT_FALSE(s.is_null()) << daemons[i]->Log();
    EXPECT_TRUE(PeerAlive(s, modalities[(i + 1) % 3])) << daemons[i]->Log();
  }
  const fs::path state = home / ".local/state/ratem";
  struct stat st {};
  for (const std::string& m : modalities) {
    ASSERT_EQ(::stat((state / (m + ".id")).c_str(), &st), 0) << m;
    EXPECT_EQ(st.st_mode & 0777, 0600u) << m;
    EXPECT_EQ(net::LoadPublicFile((state / (m + ".id.pub")).string()).name, m);
  }
  ASSERT_EQ(::stat(state.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0700u);
  for (std::size_t i = 0; i < modalities.size(); ++i) {
    auto& d = daemons[i];
    d->Signal(SIGTERM);
    EXPECT_EQ(d->Wait(milliseconds(5000)), 0) << d->Log();
    EXPECT_NE(d->Log().find("wrote a new identity \"" + modalities[i] + "\" to " +
                            (state / (modalities[i] + ".id")).string()),
              std::string::npos)
        << d->Log();
    EXPECT_NE(d->Log().find("peer port: sessions with identities (2 keys)"), std::string::npos)
        << d->Log();
    EXPECT_NE(d->Log().find("relative paths are under the state directory " + state.string()),
              std::string::npos)
        << d->Log();
  }
  for (const std::string& m : modalities)
    EXPECT_TRUE(fs::exists(state / (m + ".snp"))) << m;
}

}  // namespace
}  // namespace ratem::testing
