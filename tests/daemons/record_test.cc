// Record and replay (issue "What a robot uses"): ratem-record stands in front
// of a daemon's sensor port and records every input and result; ratem-feed
// --replay sends the inputs again, and a fresh daemon learns the same map.
// Real processes, real UDP sockets on loopback.

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <fstream>
#include <thread>

#include "harness.h"
#include "net/codec.h"
#include "net/datagram_log.h"
#include "net/fragments.h"
#include "raw_peer.h"

namespace ratem::testing {
namespace {

using std::chrono::milliseconds;

constexpr int kSamples = 400;

// A robot passing five places in turn, 10 samples a second in its own time
// (t_s), with a little deterministic noise: the daemon clusters the samples
// into events and maps their timing. Each sample has `width` values (a
// multiple of 3: the place's three repeated); above 315 it travels as
// fragments, one datagram each, as ratem-feed sends it.
std::vector<wire::Envelope> Sample(RawPeer& sensor, int i, int width) {
  static const float kPlaces[5][3] = {{1.0F, 2.0F, 3.0F},
                                      {3.0F, 1.0F, 0.5F},
                                      {0.2F, 0.4F, 2.5F},
                                      {2.5F, 2.5F, 2.5F},
                                      {0.5F, 3.0F, 1.0F}};
  const int place = (i / 3) % 5;  // three samples at each place
  std::vector<float> values;
  for (int k = 0; k < width; ++k)
    values.push_back(kPlaces[place][k % 3] + 0.01F * static_cast<float>((i * 7 + k * 3) % 5));
  std::vector<wire::Envelope> out =
      net::SplitSample(values, 1000.0 + 0.1 * i, nullptr, static_cast<std::uint64_t>(i) + 1);
  for (wire::Envelope& part : out) {
    wire::Envelope e = sensor.Envelope();
    e.MergeFrom(part);
    part = e;
  }
  return out;
}

// With `key` the sensor port takes sessions under it; without, plain
// datagrams on loopback.
std::vector<std::string> Options(const fs::path& key, const fs::path& snapshot) {
  std::vector<std::string> o = {"--input.use_sample_time=true", "--clustering.precision=0.5",
                                "--mapping.t_pmax_s=0.01", "--snapshot.path=" + snapshot.string()};
  if (!key.empty())
    o.push_back("--input.key_file=" + key.string());
  return o;
}

// `ratemctl map SNAPSHOT --dot -`.
CommandResult MapDot(const fs::path& snapshot, const fs::path& dir,
                     const std::vector<std::string>& extra = {}) {
  std::vector<std::string> argv = {Binary("ratemctl").string(), "map", snapshot.string(), "--dot",
                                   "-"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  return RunCommand(argv, dir);
}

std::size_t Count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1))
    ++n;
  return n;
}

Json Settled(const DaemonPorts& ports, const fs::path& dir) {
  return WaitFor(ports, dir, milliseconds(10000),
                 [](const Json& s) { return Num(s, "samples_in") == kSamples; });
}

// Records a daemon fed samples of `width` values, replays the log into a
// fresh daemon, and compares the two maps. The tap stands in front of a
// sensor port without a key: sessions are end to end, and what is sealed in
// them can be neither recorded for a replay nor replayed. The replay goes
// into a daemon that takes sessions under a key.
void RecordAndReplay(int width) {
  TempDir dir;
  const fs::path key = dir.path() / "ratem.key";
  ASSERT_EQ(RunCommand({Binary("ratemctl").string(), "keygen", key.string()}, dir.path()).code, 0);
  const fs::path log = dir.path() / "run.ratemlog";

  // A: the daemon whose run is recorded; its sensor sends to the tap, its
  // results go to the recorder.
  const DaemonPorts a = FreePorts();
  const int tap = FreeUdpPort();
  const int out = FreeUdpPort();
  std::vector<std::string> options = Options({}, dir.path() / "a.snp");
  options.push_back("--output.to=127.0.0.1:" + std::to_string(out));
  auto pa = StartDaemon("A", a, {}, dir.path(), options);
  ASSERT_FALSE(
      WaitFor(a, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << pa->Log();
  Process recorder({Binary("ratem-record").string(), "--out", log.string(), "--tap",
                    "A=127.0.0.1:" + std::to_string(tap) + "," + a.input_address(), "--output",
                    "A=127.0.0.1:" + std::to_string(out)},
                   dir.path() / "record.log");
  std::this_thread::sleep_for(milliseconds(300));  // until it listens
  ASSERT_TRUE(recorder.Running()) << recorder.Log();

  RawPeer sensor("sensor", net::NewInstance());
  int datagrams = 0;
  for (int i = 0; i < kSamples; ++i) {
    for (const wire::Envelope& e : Sample(sensor, i, width)) {
      sensor.Send(tap, e);
      ++datagrams;
    }
    std::this_thread::sleep_for(milliseconds(2));
  }
  const Json first = Settled(a, dir.path());
  ASSERT_EQ(Num(first, "samples_in"), kSamples) << pa->Log() << recorder.Log();
  std::this_thread::sleep_for(milliseconds(200));  // the last results reach the recorder
  recorder.Signal(SIGINT);
  ASSERT_EQ(recorder.Wait(milliseconds(5000)), 0) << recorder.Log();
  EXPECT_NE(recorder.Log().find(std::to_string(datagrams) + " inputs"), std::string::npos)
      << recorder.Log();

  // The log holds every input, in order, and one result per event.
  {
    net::LogReader reader(log.string());
    ASSERT_EQ(reader.header().taps_size(), 1);
    EXPECT_EQ(reader.header().taps(0).forward(), a.input_address());
    int inputs = 0;
    int outputs = 0;
    double last = 0;
    while (std::optional<wire::LogRecord> r = reader.Next()) {
      EXPECT_GE(r->arrival_s(), last);
      last = r->arrival_s();
      EXPECT_EQ(r->modality(), "A");
      (r->direction() == wire::LOG_INPUT ? inputs : outputs) += 1;
    }
    EXPECT_EQ(reader.problem(), "");
    EXPECT_EQ(inputs, datagrams);
    EXPECT_EQ(outputs, Num(first, "events_in"));
  }
  const double receptors = Num(first, "receptors");
  EXPECT_GE(receptors, 5);  // the five places were learned

  // Into a daemon that takes sessions, a replay without its key reaches
  // nothing (the daemon drops and logs it: no_session).
  const DaemonPorts b = FreePorts();

  // B: a fresh daemon, fed the replay four times as fast.
  TempDir dir_b;
  auto pb = StartDaemon("A", b, {}, dir_b.path(), Options(key, dir_b.path() / "b.snp"));
  ASSERT_FALSE(
      WaitFor(b, dir_b.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << pb->Log();
  const CommandResult keyless = RunCommand(
      {Binary("ratem-feed").string(), "--replay", log.string(), "--to", "A=" + b.input_address()},
      dir.path());
  EXPECT_EQ(Num(Status(b, dir_b.path()), "samples_in"), 0) << keyless.out;
  const CommandResult replay =
      RunCommand({Binary("ratem-feed").string(), "--replay", log.string(), "--to",
                  "A=" + b.input_address(), "--key-file", key.string(), "--speed", "4"},
                 dir_b.path());
  ASSERT_EQ(replay.code, 0) << replay.out;
  const Json second = Settled(b, dir_b.path());
  std::printf("recorded: %d samples, %g events, %g cells, %g receptors, %g edges, H %.6f\n",
              kSamples, Num(first, "events_in"), Num(first, "cells"), receptors,
              Num(first, "internal_edges"), Num(first, "h"));
  std::printf("replayed: %g samples, %g events, %g cells, %g receptors, %g edges, H %.6f\n",
              Num(second, "samples_in"), Num(second, "events_in"), Num(second, "cells"),
              Num(second, "receptors"), Num(second, "internal_edges"), Num(second, "h"));
  for (const char* field : {"samples_in", "events_in", "cells", "receptors", "internal_edges",
                            "hits", "predictions", "h"}) {
    EXPECT_EQ(Num(second, field), Num(first, field)) << field;
  }
  // The maps themselves: every receptor, edge, delay and weight (ratemctl map).
  pa->Signal(SIGTERM);
  pb->Signal(SIGTERM);
  ASSERT_EQ(pa->Wait(milliseconds(5000)), 0) << pa->Log();
  ASSERT_EQ(pb->Wait(milliseconds(5000)), 0) << pb->Log();
  const CommandResult dot_a = MapDot(dir.path() / "a.snp", dir.path());
  const CommandResult dot_b = MapDot(dir_b.path() / "b.snp", dir_b.path());
  ASSERT_EQ(dot_a.code, 0) << dot_a.out;
  EXPECT_EQ(dot_a.out, dot_b.out);
  EXPECT_EQ(Count(dot_a.out, " -> r"), static_cast<std::size_t>(Num(first, "internal_edges")));
  if (width > static_cast<int>(net::kMaxSampleValues)) {
    EXPECT_EQ(Num(first, "samples_reassembled"), kSamples);
    EXPECT_EQ(Num(second, "samples_reassembled"), kSamples);
    EXPECT_EQ(Num(second, "samples_incomplete"), 0);
  }
}

TEST(RecordTest, ReplayIntoAFreshDaemonGivesTheSameMap) {
  RecordAndReplay(3);
}

// Scans of 1 080 values, 4 fragments each: recorded as datagrams,
// reassembled by the replay and split again.
TEST(RecordTest, LargeScansReplayToTheSameMap) {
  RecordAndReplay(1080);
}

// ratemctl map: the DOT text holds every receptor and edge of the snapshot,
// --png renders it, and with poses and results each receptor sits at the
// mean pose where it won.
TEST(MapTest, DrawsEveryReceptorAndEdgeAndLaysThemByPose) {
  TempDir dir;
  const fs::path key = dir.path() / "ratem.key";
  ASSERT_EQ(RunCommand({Binary("ratemctl").string(), "keygen", key.string()}, dir.path()).code, 0);
  const fs::path snapshot = dir.path() / "a.snp";
  const DaemonPorts a = FreePorts();
  const int out = FreeUdpPort();
  std::vector<std::string> options = Options(key, snapshot);
  options.push_back("--output.to=127.0.0.1:" + std::to_string(out));
  auto pa = StartDaemon("A", a, {}, dir.path(), options);
  ASSERT_FALSE(
      WaitFor(a, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << pa->Log();
  Process listen(
      {Binary("ratemctl").string(), "listen", "--json", "127.0.0.1:" + std::to_string(out)},
      dir.path() / "results.jsonl");
  std::this_thread::sleep_for(milliseconds(300));
  RawPeer sensor("sensor", net::NewInstance());
  sensor.set_key(net::LoadKeyFile(key.string()));
  for (int i = 0; i < kSamples; ++i) {
    sensor.Send(a.input, Sample(sensor, i, 3).front());
    std::this_thread::sleep_for(milliseconds(2));
  }
  const Json status = Settled(a, dir.path());
  std::this_thread::sleep_for(milliseconds(200));
  listen.Signal(SIGTERM);
  listen.Wait(milliseconds(2000));
  pa->Signal(SIGTERM);
  ASSERT_EQ(pa->Wait(milliseconds(5000)), 0) << pa->Log();

  const CommandResult dot = MapDot(snapshot, dir.path());
  ASSERT_EQ(dot.code, 0) << dot.out;
  const auto receptors = static_cast<std::size_t>(Num(status, "receptors"));
  EXPECT_NE(dot.out.find("A: " + std::to_string(receptors) + " receptors"), std::string::npos)
      << dot.out;
  EXPECT_EQ(Count(dot.out, "[label=\"r"), receptors);
  EXPECT_EQ(Count(dot.out, " -> r"), static_cast<std::size_t>(Num(status, "internal_edges")));

  const fs::path png = dir.path() / "map.png";
  ASSERT_EQ(
      RunCommand({Binary("ratemctl").string(), "map", snapshot.string(), "--png", png.string()},
                 dir.path())
          .code,
      0);
  std::ifstream in(png, std::ios::binary);
  std::string magic(8, '\0');
  in.read(magic.data(), 8);
  EXPECT_EQ(magic, "\x89PNG\r\n\x1a\n");

  // Poses: the robot is at place (i / 3) % 5 at t = 1000 + 0.1 i, so every
  // receptor's mean pose is one of the five places.
  const fs::path poses = dir.path() / "poses.csv";
  {
    std::ofstream p(poses);
    p << "t,modality,x,y,theta,in_external_range\n";
    for (int i = 0; i < kSamples; ++i)
      p << 1000.0 + 0.1 * i << ",A," << (i / 3) % 5 << "," << 2 * ((i / 3) % 5) << ",0,0\n";
  }
  const fs::path walls = dir.path() / "walls.csv";
  { std::ofstream(walls) << "x0,y0,x1,y1\n-1,-1,5,-1\n"; }
  const CommandResult laid =
      MapDot(snapshot, dir.path(),
             {"--poses", poses.string(), "--results", (dir.path() / "results.jsonl").string(),
              "--walls", walls.string()});
  ASSERT_EQ(laid.code, 0) << laid.out;
  EXPECT_NE(laid.out.find(std::to_string(receptors) + " receptors at their mean pose, 0 without"),
            std::string::npos)
      << laid.out;
  EXPECT_EQ(Count(laid.out, "[pos="), receptors);
  EXPECT_EQ(Count(laid.out, "[dir=none"), 1u);  // the wall

  // Usage and bad files: a clear message and the exit code of the rule.
  EXPECT_EQ(MapDot(snapshot, dir.path(), {"--poses", poses.string()}).code, 2);
  const fs::path bad = dir.path() / "bad.snp";
  { std::ofstream(bad) << "not a snapshot"; }
  const CommandResult corrupt = MapDot(bad, dir.path());
  EXPECT_EQ(corrupt.code, 1);
}

}  // namespace
}  // namespace ratem::testing
