// ratem-record: records what ratemd daemons see and say into one datagram log
// (libratem/net/datagram_log.h), for `ratem-feed --replay` and for reading
// back later, as lcm-logger does for LCM.
//
// Each --tap MODALITY=LISTEN,FORWARD stands in front of a daemon's sensor
// port: a datagram arriving at LISTEN is recorded, then forwarded unchanged
// (its MAC still valid) to FORWARD. Each --output MODALITY=LISTEN receives what
// a daemon publishes (its output.to names LISTEN) and records it. The record
// holds the bytes as received and the arrival time on the wall clock; nothing
// is parsed, so that junk is recorded as it came.
//
// The log is flushed once a second, so a crash loses at most the last second.
// At --max-mb of records it stops recording, counts what it could not record,
// and goes on forwarding: a full disk never cuts a robot's sensor off.
// SIGINT or SIGTERM (or --duration) closes the log and prints a summary.
// Exit codes: 0; 1 if the log could not be written or some datagram was not
// recorded; 2 for usage.

#include <CLI/CLI.hpp>
#include <array>
#include <boost/asio.hpp>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli_checks.h"
#include "clock.h"
#include "net/codec.h"
#include "net/datagram_log.h"
#include "recorder.h"
#include "tool_main.h"

namespace {

constexpr const char* kTool = "ratem-record";

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "ratem-record: records every datagram on its way to the sensor ports of ratemd daemons\n"
      "(--tap, forwarding it unchanged) and every result they publish (--output) into one\n"
      "gzip log, with arrival times. Replay it with ratem-feed --replay."};
  std::string out;
  std::vector<std::string> taps;
  std::vector<std::string> outputs;
  double duration_s = 0;
  double max_mb = 1024;
  app.add_option("--out", out, "the log file to create (never overwritten)")->required();
  app.add_option("--tap", taps,
                 "MODALITY=LISTEN,FORWARD: record what arrives at LISTEN and forward it to the "
                 "daemon's sensor port FORWARD (may repeat)");
  app.add_option("--output", outputs,
                 "MODALITY=LISTEN: record the results a daemon publishes to LISTEN (its output.to; "
                 "may repeat)");
  app.add_option("--duration", duration_s, "stop after this many seconds; 0: at SIGINT/SIGTERM")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  ratem::tools::AddPositiveOption(
      app, "--max-mb", max_mb, "stop recording (but keep forwarding) at this many MB of records");
  if (const std::optional<int> code = ratem::tools::ParseCommandLine(app, argc, argv, kTool))
    return *code;

  boost::asio::io_context io;
  std::vector<ratem::tools::RecordPort> ports;
  std::optional<ratem::net::LogWriter> log;
  const int set_up = ratem::tools::RunTool(kTool, [&] {
    if (taps.empty() && outputs.empty())
      throw ratem::tools::UsageError("nothing to record: give --tap or --output");
    ratem::wire::LogHeader header;
    header.set_started_s(ratem::tools::WallSeconds());
    std::string tool = "ratem-record";
    for (int i = 1; i < argc; ++i)
      tool += std::string(" ") + argv[i];
    header.set_tool(tool);
    for (const std::string& t : taps) {
      ports.push_back(ratem::tools::ParseTap(io, t));
      ratem::wire::LogTap* tap = header.add_taps();
      tap->set_modality(ports.back().modality);
      tap->set_listen(ports.back().listen_text);
      tap->set_forward(ports.back().forward_text);
    }
    for (const std::string& o : outputs)
      ports.push_back(ratem::tools::ParseOutput(io, o));
    log.emplace(out, header);
    return ratem::tools::kExitOk;
  });
  if (set_up != ratem::tools::kExitOk)
    return set_up;

  ratem::tools::Recorder recorder(io, std::move(ports), *log,
                                  static_cast<std::uint64_t>(max_mb * 1e6), duration_s);
  const ratem::tools::StopSignals signals(io, [&io](int) { io.stop(); });
  recorder.Start();
  std::cerr << "ratem-record: recording into " << out << "\n";
  io.run();
  return ratem::tools::RunTool(kTool, [&] {
    log->Close();
    std::cerr << "ratem-record: " << out << ": " << recorder.Summary() << "\n";
    return recorder.not_recorded() > 0 || !recorder.failure().empty() ? ratem::tools::kExitFailure
                                                                      : ratem::tools::kExitOk;
  });
}
