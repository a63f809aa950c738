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
#include "net/codec.h"
#include "net/datagram_log.h"
#include "tool_main.h"
#include "udp_route.h"

namespace {

namespace asio = boost::asio;
using udp = asio::ip::udp;
using Clock = std::chrono::steady_clock;

constexpr const char* kTool = "ratem-record";

using ratem::tools::UsageError;

double WallSeconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// One socket that records what arrives, and for a tap forwards it.
struct Port {
  std::string modality;
  ratem::wire::LogDirection direction = ratem::wire::LOG_INPUT;
  std::string listen_text;
  std::string forward_text;
  std::optional<udp::endpoint> forward;
  std::unique_ptr<udp::socket> socket;
  std::unique_ptr<udp::socket> sender;  // to `forward`
  udp::endpoint from;
  // One more byte than a datagram may have, so that an oversized one is seen.
  std::array<std::uint8_t, ratem::net::kMaxDatagram + 1> buffer{};
  std::uint64_t received = 0;
  std::uint64_t forwarded = 0;
  std::uint64_t forward_errors = 0;
};

std::unique_ptr<udp::socket> Bound(asio::io_context& io, const udp::endpoint& at,
                                   const std::string& what) {
  auto s = std::make_unique<udp::socket>(io);
  boost::system::error_code ec;
  s->open(at.protocol(), ec);
  if (!ec)
    s->bind(at, ec);
  if (ec)
    throw std::runtime_error("cannot listen at " + what + ": " + ec.message());
  // Room for a burst, so that none is lost in the kernel before it is read.
  s->set_option(asio::socket_base::receive_buffer_size(1 << 20), ec);
  return s;
}

// "MODALITY=LISTEN,FORWARD" of --tap.
Port ParseTap(asio::io_context& io, const std::string& text) {
  const std::size_t comma = text.rfind(',');
  if (comma == std::string::npos)
    throw UsageError("bad --tap '" + text + "': expected MODALITY=LISTEN,FORWARD");
  try {
    const ratem::tools::UdpRoute listen =
        ratem::tools::ParseUdpRoute(io, text.substr(0, comma), "--tap");
    const std::string modality = listen.modality;
    const ratem::tools::UdpRoute forward =
        ratem::tools::ParseUdpRoute(io, modality + "=" + text.substr(comma + 1), "--tap");
    Port p;
    p.modality = modality;
    p.direction = ratem::wire::LOG_INPUT;
    p.listen_text = listen.address;
    p.forward_text = forward.address;
    p.forward = forward.endpoint;
    p.socket = Bound(io, listen.endpoint, "--tap " + listen.address);
    p.sender = std::make_unique<udp::socket>(io);
    p.sender->open(forward.endpoint.protocol());
    return p;
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

// "MODALITY=LISTEN" of --output.
Port ParseOutput(asio::io_context& io, const std::string& text) {
  try {
    const ratem::tools::UdpRoute listen = ratem::tools::ParseUdpRoute(io, text, "--output");
    Port p;
    p.modality = listen.modality;
    p.direction = ratem::wire::LOG_OUTPUT;
    p.listen_text = listen.address;
    p.socket = Bound(io, listen.endpoint, "--output " + listen.address);
    return p;
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

class Recorder {
 public:
  Recorder(asio::io_context& io, std::vector<Port> ports, ratem::net::LogWriter& log,
           std::uint64_t max_bytes, double duration_s)
      : io_(io),
        ports_(std::move(ports)),
        log_(log),
        max_bytes_(max_bytes),
        duration_s_(duration_s),
        signals_(io, [&io](int) { io.stop(); }),
        flush_timer_(io),
        end_timer_(io) {}

  void Start() {
    for (Port& p : ports_)
      Receive(p);
    if (duration_s_ > 0) {
      end_timer_.expires_after(
          std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(duration_s_)));
      end_timer_.async_wait([this](const boost::system::error_code& ec) {
        if (!ec)
          io_.stop();
      });
    }
    OnFlushTimer();
  }

  std::string Summary() const {
    std::ostringstream o;
    std::uint64_t inputs = 0;
    std::uint64_t outputs = 0;
    std::uint64_t errors = 0;
    for (const Port& p : ports_) {
      (p.direction == ratem::wire::LOG_INPUT ? inputs : outputs) += p.received;
      errors += p.forward_errors;
    }
    o << inputs << " inputs and " << outputs << " outputs, " << log_.records() << " records, "
      << log_.bytes() << " bytes before compression";
    if (errors > 0)
      o << "; " << errors << " forwards failed";
    if (not_recorded_ > 0)
      o << "; " << not_recorded_ << " datagrams NOT recorded (--max-mb reached)";
    return o.str();
  }

  std::uint64_t not_recorded() const { return not_recorded_; }
  const std::string& failure() const { return failure_; }

 private:
  static constexpr std::chrono::seconds kFlushEvery{1};
  static constexpr int kProgressEvery = 10;  // flushes

  void Receive(Port& p) {
    p.socket->async_receive_from(asio::buffer(p.buffer), p.from,
                                 [this, &p](const boost::system::error_code& ec, std::size_t n) {
                                   if (ec == asio::error::operation_aborted)
                                     return;
                                   if (!ec)
                                     OnDatagram(p, n);
                                   Receive(p);
                                 });
  }

  void OnDatagram(Port& p, std::size_t n) {
    ++p.received;
    Record(p, n);
    if (p.forward) {
      boost::system::error_code ec;
      p.sender->send_to(asio::buffer(p.buffer.data(), n), *p.forward, 0, ec);
      if (ec) {
        if (p.forward_errors++ == 0) {
          std::cerr << "ratem-record: warning: forwarding to " << p.forward_text << ": "
                    << ec.message() << " (counted)\n";
        }
      } else {
        ++p.forwarded;
      }
    }
  }

  void Record(const Port& p, std::size_t n) {
    if (!failure_.empty() || log_.bytes() + n > max_bytes_) {
      if (not_recorded_++ == 0 && failure_.empty()) {
        std::cerr << "ratem-record: warning: " << log_.path() << " reached --max-mb; "
                  << "still forwarding, no longer recording (counted)\n";
      }
      return;
    }
    ratem::wire::LogRecord r;
    r.set_arrival_s(WallSeconds());
    r.set_direction(p.direction);
    r.set_modality(p.modality);
    r.set_datagram(p.buffer.data(), n);
    try {
      log_.Append(r);
    } catch (const std::exception& e) {
      failure_ = e.what();
      std::cerr << "ratem-record: " << failure_ << "; still forwarding, no longer recording\n";
    }
  }

  void OnFlushTimer() {
    if (failure_.empty()) {
      try {
        log_.Flush();
      } catch (const std::exception& e) {
        failure_ = e.what();
        std::cerr << "ratem-record: " << failure_ << "; still forwarding, no longer recording\n";
      }
    }
    if (++flushes_ % kProgressEvery == 0)
      std::cerr << "ratem-record: " << flushes_ << " s: " << Summary() << "\n";
    flush_timer_.expires_after(kFlushEvery);
    flush_timer_.async_wait([this](const boost::system::error_code& ec) {
      if (!ec)
        OnFlushTimer();
    });
  }

  asio::io_context& io_;
  std::vector<Port> ports_;
  ratem::net::LogWriter& log_;
  std::uint64_t max_bytes_;
  double duration_s_;
  ratem::tools::StopSignals signals_;
  asio::steady_timer flush_timer_;
  asio::steady_timer end_timer_;
  std::uint64_t not_recorded_ = 0;
  std::uint64_t flushes_ = 0;
  std::string failure_;
};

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
  app.add_option("--max-mb", max_mb,
                 "stop recording (but keep forwarding) at this many MB of records")
      ->capture_default_str()
      ->check(ratem::tools::PositiveNumber());
  if (const std::optional<int> code = ratem::tools::ParseCommandLine(app, argc, argv, kTool))
    return *code;

  asio::io_context io;
  std::vector<Port> ports;
  std::optional<ratem::net::LogWriter> log;
  const int set_up = ratem::tools::RunTool(kTool, [&] {
    if (taps.empty() && outputs.empty())
      throw UsageError("nothing to record: give --tap or --output");
    ratem::wire::LogHeader header;
    header.set_started_s(WallSeconds());
    std::string tool = "ratem-record";
    for (int i = 1; i < argc; ++i)
      tool += std::string(" ") + argv[i];
    header.set_tool(tool);
    for (const std::string& t : taps) {
      ports.push_back(ParseTap(io, t));
      ratem::wire::LogTap* tap = header.add_taps();
      tap->set_modality(ports.back().modality);
      tap->set_listen(ports.back().listen_text);
      tap->set_forward(ports.back().forward_text);
    }
    for (const std::string& o : outputs)
      ports.push_back(ParseOutput(io, o));
    log.emplace(out, header);
    return ratem::tools::kExitOk;
  });
  if (set_up != ratem::tools::kExitOk)
    return set_up;

  Recorder recorder(io, std::move(ports), *log, static_cast<std::uint64_t>(max_mb * 1e6),
                    duration_s);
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
