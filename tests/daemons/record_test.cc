// Record and replay (issue "What a robot uses"): ratem-record stands in front
// of a daemon's sensor port and records every input and result; ratem-feed
// --replay sends the inputs again, and a fresh daemon learns the same map.
// Real processes, real UDP sockets on loopback.

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <thread>

#include "harness.h"
#include "net/codec.h"
#include "net/datagram_log.h"
#include "raw_peer.h"

namespace ratem::testing {
namespace {

using std::chrono::milliseconds;

constexpr int kSamples = 400;

// A robot passing five places in turn, 10 samples a second in its own time
// (t_s), with a little deterministic noise: the daemon clusters the samples
// into events and maps their timing.
wire::Envelope Sample(RawPeer& sensor, int i) {
  static const float kPlaces[5][3] = {{1.0F, 2.0F, 3.0F},
                                      {3.0F, 1.0F, 0.5F},
                                      {0.2F, 0.4F, 2.5F},
                                      {2.5F, 2.5F, 2.5F},
                                      {0.5F, 3.0F, 1.0F}};
  wire::Envelope e = sensor.Envelope();
  wire::SensorSample* s = e.mutable_sensor_sample();
  const int place = (i / 3) % 5;  // three samples at each place
  for (int k = 0; k < 3; ++k)
    s->add_values(kPlaces[place][k] + 0.01F * static_cast<float>((i * 7 + k * 3) % 5));
  s->set_t_s(1000.0 + 0.1 * i);
  return e;
}

std::vector<std::string> Options(const fs::path& key) {
  return {"--input.use_sample_time=true", "--input.key_file=" + key.string(),
          "--clustering.precision=0.5", "--mapping.t_pmax_s=0.01"};
}

Json Settled(const DaemonPorts& ports, const fs::path& dir) {
  return WaitFor(ports, dir, milliseconds(10000),
                 [](const Json& s) { return s["samples_in"].num() == kSamples; });
}

TEST(RecordTest, ReplayIntoAFreshDaemonGivesTheSameMap) {
  TempDir dir;
  const fs::path key = dir.path() / "ratem.key";
  ASSERT_EQ(RunCommand({Binary("ratemctl").string(), "keygen", key.string()}, dir.path()).code, 0);
  const fs::path log = dir.path() / "run.ratemlog";

  // A: the daemon whose run is recorded; its sensor sends to the tap, its
  // results go to the recorder.
  const DaemonPorts a = FreePorts();
  const int tap = FreeUdpPort();
  const int out = FreeUdpPort();
  std::vector<std::string> options = Options(key);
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
  sensor.set_key(net::LoadKeyFile(key.string()));
  for (int i = 0; i < kSamples; ++i) {
    sensor.Send(tap, Sample(sensor, i));
    std::this_thread::sleep_for(milliseconds(2));
  }
  const Json first = Settled(a, dir.path());
  ASSERT_EQ(first["samples_in"].num(), kSamples) << pa->Log() << recorder.Log();
  std::this_thread::sleep_for(milliseconds(200));  // the last results reach the recorder
  recorder.Signal(SIGINT);
  ASSERT_EQ(recorder.Wait(milliseconds(5000)), 0) << recorder.Log();
  EXPECT_NE(recorder.Log().find(std::to_string(kSamples) + " inputs"), std::string::npos)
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
    EXPECT_EQ(inputs, kSamples);
    EXPECT_EQ(outputs, first["events_in"].num());
  }
  const double receptors = first["receptors"].num();
  EXPECT_GE(receptors, 5);  // the five places were learned

  // Without the key the replay is refused, naming the option.
  const DaemonPorts b = FreePorts();
  const CommandResult keyless = RunCommand(
      {Binary("ratem-feed").string(), "--replay", log.string(), "--to", "A=" + b.input_address()},
      dir.path());
  EXPECT_EQ(keyless.code, 2);

  // B: a fresh daemon, fed the replay four times as fast.
  TempDir dir_b;
  auto pb = StartDaemon("A", b, {}, dir_b.path(), Options(key));
  ASSERT_FALSE(
      WaitFor(b, dir_b.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << pb->Log();
  const CommandResult replay =
      RunCommand({Binary("ratem-feed").string(), "--replay", log.string(), "--to",
                  "A=" + b.input_address(), "--key-file", key.string(), "--speed", "4"},
                 dir_b.path());
  ASSERT_EQ(replay.code, 0) << replay.out;
  const Json second = Settled(b, dir_b.path());
  std::printf("recorded: %d samples, %g events, %g cells, %g receptors, %g edges, H %.6f\n",
              kSamples, first["events_in"].num(), first["cells"].num(), receptors,
              first["internal_edges"].num(), first["h"].num());
  std::printf("replayed: %g samples, %g events, %g cells, %g receptors, %g edges, H %.6f\n",
              second["samples_in"].num(), second["events_in"].num(), second["cells"].num(),
              second["receptors"].num(), second["internal_edges"].num(), second["h"].num());
  for (const char* field : {"samples_in", "events_in", "cells", "receptors", "internal_edges",
                            "hits", "predictions", "h"}) {
    EXPECT_EQ(second[field].num(), first[field].num()) << field;
  }
}

}  // namespace
}  // namespace ratem::testing
