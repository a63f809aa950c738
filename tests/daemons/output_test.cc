// Results out (issue "What a robot uses"): each ratemd publishes one Result
// datagram per local event on output.to; a client decodes it with
// net::DecodeResult, and `ratemctl listen` prints it. Real processes, real
// UDP sockets on loopback.

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <thread>
#include <vector>

#include "harness.h"
#include "net/codec.h"
#include "raw_peer.h"
#include "world/world.h"

namespace ratem::testing {
namespace {

using std::chrono::milliseconds;

// Receives the results at its own port, with DecodeResult (the client call).
struct Consumer {
  RawPeer socket{"consumer", 1};
  std::vector<net::ResultMessage> results;
  std::size_t refused = 0;
  std::string last_error;

  void Collect(milliseconds quiet, const net::Key* key = nullptr) {
    for (;;) {
      std::vector<std::uint8_t> bytes = socket.ReceiveBytes(quiet);
      if (bytes.empty())
        return;
      std::string error;
      auto m = net::DecodeResult(bytes.data(), bytes.size(), key, &error);
      if (m) {
        results.push_back(std::move(*m));
      } else {
        ++refused;
        last_error = error;
      }
    }
  }
};

void SendEvents(RawPeer& sensor, int port, const std::vector<std::int64_t>& events,
                milliseconds gap) {
  for (const std::int64_t e : events) {
    wire::Envelope env = sensor.Envelope();
    env.mutable_event_sample()->set_event(e);
    sensor.Send(port, env);
    std::this_thread::sleep_for(gap);
  }
}

std::vector<std::int64_t> Cycle(int n) {
  std::vector<std::int64_t> events;
  for (int i = 0; i < n; ++i)
    events.push_back(i % 4);
  return events;
}

TEST(OutputTest, OneResultPerEventWithTheStandingPrediction) {
  TempDir dir;
  const DaemonPorts a = FreePorts();
  Consumer consumer;
  auto pa = StartDaemon("A", a, {}, dir.path(),
                        {"--output.to=" + consumer.socket.listen(), "--mapping.t_pmax_s=0.01"});
  ASSERT_FALSE(
      WaitFor(a, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << pa->Log();
  RawPeer sensor("feed", net::NewInstance());
  const std::vector<std::int64_t> events = Cycle(200);
  SendEvents(sensor, a.input, events, milliseconds(10));
  consumer.Collect(milliseconds(300));
  ASSERT_EQ(consumer.results.size(), events.size()) << pa->Log();
  int right = 0;
  int scored = 0;
  int recognised = 0;
  for (std::size_t i = 0; i < consumer.results.size(); ++i) {
    const net::ResultMessage& m = consumer.results[i];
    EXPECT_EQ(m.modality, "A");
    EXPECT_EQ(m.sequence, i + 1);  // one count over all results: a gap is a loss
    EXPECT_EQ(m.result.event(), events[i]);
    EXPECT_GE(m.result.confidence(), 0.0);
    EXPECT_LE(m.result.confidence(), 1.0);
    if (i >= 100 && i + 1 < events.size()) {
      ++scored;
      right += m.result.predicted() && m.result.predicted_event() == events[i + 1];
      recognised += m.result.recognised();
      // The prediction is dated on the same clock, one interval ahead.
      if (m.result.predicted()) {
        EXPECT_GT(m.result.predicted_t_s(), m.result.t_s());
        EXPECT_LT(m.result.predicted_t_s() - m.result.t_s(), 0.2);
      }
    }
  }
  std::printf(
      "results: %zu for %zu events; after 100: next event predicted right %d of %d, "
      "recognised %d; last H %.3f\n",
      consumer.results.size(), events.size(), right, scored, recognised,
      consumer.results.back().result.h());
  EXPECT_GE(right, scored * 95 / 100);
  EXPECT_GE(recognised, scored * 9 / 10);
  EXPECT_GT(consumer.results.back().result.h(), 0.5);
}

// scan_match: each result carries where its sample lies relative to the
// keyframe of the place it recognised. A scan without its beam geometry is
// refused, counted and logged by name.
TEST(OutputTest, ResultsOfScanMatchCarryTheAlignment) {
  TempDir dir;
  const DaemonPorts a = FreePorts();
  Consumer consumer;
  auto pa = StartDaemon("laser", a, {}, dir.path(),
                        {"--output.to=" + consumer.socket.listen(), "--input.use_sample_time=true",
                         "--clustering.features=scan_match", "--clustering.match_auto_scans=20"});
  ASSERT_FALSE(
      WaitFor(a, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << pa->Log();
  world::WorldOptions o;
  o.duration_s = 120;
  o.external = false;
  world::World sim(o);
  const scan::Geometry g = *sim.ScanGeometry(world::kLaser);
  RawPeer sensor("world", net::NewInstance());
  int sent = 0;
  while (const auto sample = sim.Next()) {
    if (sample->modality != world::kLaser)
      continue;
    wire::Envelope env = sensor.Envelope();
    wire::SensorSample* s = env.mutable_sensor_sample();
    for (Eigen::Index i = 0; i < sample->values.size(); ++i)
      s->add_values(static_cast<float>(sample->values[i]));
    s->set_t_s(sample->t);
    s->mutable_geometry()->set_first_angle_rad(g.first_angle_rad);
    s->mutable_geometry()->set_increment_rad(g.increment_rad);
    s->mutable_geometry()->set_max_range_m(g.max_range_m);
    sensor.Send(a.input, env);
    ++sent;
    if (sent % 20 == 0)
      std::this_thread::sleep_for(milliseconds(5));
  }
  consumer.Collect(milliseconds(500));
  ASSERT_GT(consumer.results.size(), 20u) << pa->Log();
  std::size_t founded = 0;
  for (const net::ResultMessage& m : consumer.results) {
    ASSERT_TRUE(m.result.has_alignment()) << m.sequence;
    const wire::Alignment& al = m.result.alignment();
    EXPECT_LE(std::hypot(al.dx_m(), al.dy_m()), 1.0 + 1e-9);
    EXPECT_GT(al.quality(), 0.0);
    EXPECT_LE(al.quality(), 1.0);
    founded += al.quality() == 1.0 && al.dx_m() == 0.0 ? 1 : 0;
  }
  // Some results are revisits of a place founded before, not its founding scan.
  EXPECT_LT(founded, consumer.results.size());
  const Json s = Status(a, dir.path());
  ASSERT_FALSE(s.is_null());
  EXPECT_EQ(Num(s, "inputs_rejected"), 0) << pa->Log();
  EXPECT_EQ(Num(s, "samples_in"), sent);
  // The places' own figures, and the floor "auto" chose, also in the log.
  EXPECT_EQ(Num(s, "precision"), 1.0);  // the place radius
  EXPECT_GT(Num(s, "match_inliers"), 0.5);
  EXPECT_LT(Num(s, "match_inliers"), 1.0);
  EXPECT_GT(Num(s, "matches"), sent / 2);
  EXPECT_GT(Num(s, "matches_accepted"), 0);
  EXPECT_LE(Num(s, "matches_accepted"), Num(s, "matches"));
  EXPECT_GT(Num(s, "keyframes_cached"), 0);
  EXPECT_LE(Num(s, "keyframes_cached"), 128);
  EXPECT_NE(pa->Log().find("clustering.match_inliers = \"auto\" chose "), std::string::npos)
      << pa->Log();

  // Without a geometry the scan cannot be aligned: refused and said so.
  wire::Envelope bare = sensor.Envelope();
  for (int i = 0; i < 90; ++i)
    bare.mutable_sensor_sample()->add_values(3.0F);
  bare.mutable_sensor_sample()->set_t_s(121.0);
  sensor.Send(a.input, bare);
  const Json after = WaitFor(a, dir.path(), milliseconds(2000),
                             [](const Json& j) { return Num(j, "inputs_rejected") >= 1; });
  ASSERT_FALSE(after.is_null()) << pa->Log();
  EXPECT_NE(pa->Log().find("needs the beam geometry"), std::string::npos) << pa->Log();
}

// Results under output.key_file travel in sessions: `ratemctl listen
// --key-file` with the key takes every one, a listener without it none and
// says why.
TEST(OutputTest, ResultsUnderAKeyOpenOnlyWithIt) {
  TempDir dir;
  const fs::path key = dir.path() / "out.key";
  ASSERT_EQ(RunCommand({Binary("ratemctl").string(), "keygen", key.string()}, dir.path()).code, 0);
  const DaemonPorts a = FreePorts();
  const int keyed_port = FreeUdpPort(), plain_port = FreeUdpPort();
  auto pa = StartDaemon(
      "A", a, {}, dir.path(),
      {"--output.to=127.0.0.1:" + std::to_string(keyed_port),
       "--output.to=127.0.0.1:" + std::to_string(plain_port), "--output.key_file=" + key.string()});
  ASSERT_FALSE(
      WaitFor(a, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << pa->Log();
  Process keyed({Binary("ratemctl").string(), "listen", "127.0.0.1:" + std::to_string(keyed_port),
                 "--json", "--count", "20", "--timeout-ms", "5000", "--key-file", key.string()},
                dir.path() / "keyed.jsonl");
  Process plain({Binary("ratemctl").string(), "listen", "127.0.0.1:" + std::to_string(plain_port),
                 "--json", "--count", "1", "--timeout-ms", "2000"},
                dir.path() / "plain.jsonl");
  std::this_thread::sleep_for(milliseconds(200));  // both bound
  RawPeer sensor("feed", net::NewInstance());
  SendEvents(sensor, a.input, Cycle(20), milliseconds(5));
  EXPECT_EQ(keyed.Wait(milliseconds(5000)), 0) << keyed.Log() << pa->Log();
  EXPECT_EQ(plain.Wait(milliseconds(5000)), 1) << plain.Log();
  const std::string printed = keyed.Log();
  EXPECT_EQ(std::count(printed.begin(), printed.end(), '\n'), 20) << printed;
  EXPECT_EQ(plain.Log().find("{"), std::string::npos) << plain.Log();
  EXPECT_NE(plain.Log().find("the daemon's results come in sessions"), std::string::npos)
      << plain.Log();
}

TEST(OutputTest, RatemctlListenPrintsALineOrAJsonObjectPerResult) {
  TempDir dir;
  const DaemonPorts a = FreePorts();
  const int text_port = FreeUdpPort();
  const int json_port = FreeUdpPort();
  auto pa = StartDaemon("A", a, {}, dir.path(),
                        {"--output.to=127.0.0.1:" + std::to_string(text_port),
                         "--output.to=127.0.0.1:" + std::to_string(json_port)});
  ASSERT_FALSE(
      WaitFor(a, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << pa->Log();
  Process text({Binary("ratemctl").string(), "listen", "127.0.0.1:" + std::to_string(text_port),
                "--count", "12", "--timeout-ms", "5000"},
               dir.path() / "listen.txt");
  Process json({Binary("ratemctl").string(), "listen", "127.0.0.1:" + std::to_string(json_port),
                "--json", "--count", "12", "--timeout-ms", "5000"},
               dir.path() / "listen.json");
  std::this_thread::sleep_for(milliseconds(200));  // both bound
  RawPeer sensor("feed", net::NewInstance());
  SendEvents(sensor, a.input, Cycle(12), milliseconds(10));
  EXPECT_EQ(text.Wait(milliseconds(5000)), 0) << text.Log();
  EXPECT_EQ(json.Wait(milliseconds(5000)), 0) << json.Log();
  std::istringstream lines(json.Log());
  std::string line;
  int n = 0, predicted = 0;
  std::vector<double> confidence;
  while (std::getline(lines, line)) {
    const Json j = Json::parse(line);
    EXPECT_EQ(Str(j, "modality"), "A");
    EXPECT_EQ(Num(j, "sequence"), n + 1);
    EXPECT_EQ(Num(j, "event"), n % 4);
    EXPECT_TRUE(j.at("h").is_number());
    // The README's keys in its order; the prediction's only with one.
    std::vector<std::string> keys = {"modality",    "instance", "sequence",   "event",
                                     "receptor",    "activity", "recognised", "t_s",
                                     "wall_time_s", "map_id",   "predicted"};
    // The daemon's wall clock when it handled the event: Unix time, now.
    const double now =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    EXPECT_GT(Num(j, "wall_time_s"), now - 60) << line;
    EXPECT_LE(Num(j, "wall_time_s"), now + 1) << line;
    if (j.at("predicted").get<bool>()) {
      predicted += 1;
      keys.insert(keys.end(), {"predicted_receptor", "predicted_event", "predicted_t_s",
                               "predicted_tolerance_s", "confidence", "prediction_source"});
      // A cycle's receptor names its successor by its own edge.
      EXPECT_EQ(Str(j, "prediction_source"), "winner") << line;
      confidence.push_back(Num(j, "confidence"));
      // One receptor per event: the forecast is the predicted receptor's event.
      keys.push_back("forecast_event");
      EXPECT_EQ(Num(j, "forecast_event"), Num(j, "predicted_event")) << line;
    }
    keys.push_back("h");
    EXPECT_EQ(Keys(nlohmann::ordered_json::parse(line)), keys) << line;
    ++n;
  }
  EXPECT_EQ(n, 12);
  EXPECT_GT(predicted, 0);  // the cycle of 4 is learned within 12 events
  // The confidence (docs/design.md 3i): an edge seen once is an even bet;
  // practised, and every prediction so far right, it climbs.
  ASSERT_GE(confidence.size(), 3u);
  for (const double c : confidence)
    std::printf("published confidence %.3f\n", c);
  EXPECT_LE(confidence.front(), 0.55);
  EXPECT_GT(confidence.back(), confidence.front());
  EXPECT_GT(confidence.back(), 0.6);
  const std::string t = text.Log();
  EXPECT_NE(t.find("A  #12  "), std::string::npos) << t;
  EXPECT_NE(t.find("-> event "), std::string::npos) << t;
  EXPECT_NE(t.find("  next event "), std::string::npos) << t;
  EXPECT_NE(t.find(", from winner"), std::string::npos) << t;
  // Nothing to listen to: a clear error and exit 1.
  const CommandResult silent = RunCommand(
      {Binary("ratemctl").string(), "listen", "127.0.0.1:" + std::to_string(FreeUdpPort()),
       "--count", "1", "--timeout-ms", "200"},
      dir.path());
  EXPECT_EQ(silent.code, 1);
  EXPECT_NE(silent.out.find("no result"), std::string::npos) << silent.out;
}

// `ratemctl listen` stopped by SIGINT or SIGTERM prints every result that
// had reached its socket first: stopped (SIGSTOP) while 100 results arrive,
// then signalled and continued, it still writes all 100 lines.
TEST(OutputTest, ListenStoppedBySignalLosesNothing) {
  for (const int signal : {SIGINT, SIGTERM}) {
    SCOPED_TRACE(signal);
    TempDir dir;
    const DaemonPorts a = FreePorts();
    const int port = FreeUdpPort();
    auto pa =
        StartDaemon("A", a, {}, dir.path(), {"--output.to=127.0.0.1:" + std::to_string(port)});
    ASSERT_FALSE(
        WaitFor(a, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
        << pa->Log();
    Process listen(
        {Binary("ratemctl").string(), "listen", "127.0.0.1:" + std::to_string(port), "--json"},
        dir.path() / "listen.json");
    std::this_thread::sleep_for(milliseconds(200));  // bound
    listen.Signal(SIGSTOP);
    RawPeer sensor("feed", net::NewInstance());
    SendEvents(sensor, a.input, Cycle(100), milliseconds(1));
    const Json s = WaitFor(a, dir.path(), milliseconds(3000),
                           [](const Json& j) { return Num(j, "events_in") == 100; });
    ASSERT_EQ(Num(s, "events_in"), 100) << pa->Log();
    std::this_thread::sleep_for(milliseconds(100));  // the last results in its socket
    listen.Signal(signal);
    listen.Signal(SIGCONT);
    EXPECT_EQ(listen.Wait(milliseconds(3000)), 0) << listen.Log();
    std::istringstream lines(listen.Log());
    std::string line;
    int n = 0;
    while (std::getline(lines, line)) {
      if (line.empty() || line.front() != '{')
        continue;  // its closing line on standard error
      EXPECT_EQ(Num(Json::parse(line), "sequence"), n + 1) << line;
      ++n;
    }
    EXPECT_EQ(n, 100) << listen.Log();
  }
}

}  // namespace
}  // namespace ratem::testing
