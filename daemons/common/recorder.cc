#include "recorder.h"

#include <iostream>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "clock.h"
#include "tool_main.h"
#include "udp_route.h"

namespace ratem::tools {

namespace asio = boost::asio;
using udp = asio::ip::udp;
using Clock = std::chrono::steady_clock;

namespace {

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

}  // namespace

// "MODALITY=LISTEN,FORWARD" of --tap.
RecordPort ParseTap(asio::io_context& io, const std::string& text) {
  const std::size_t comma = text.rfind(',');
  if (comma == std::string::npos)
    throw UsageError("bad --tap '" + text + "': expected MODALITY=LISTEN,FORWARD");
  try {
    const UdpRoute listen = ParseUdpRoute(io, text.substr(0, comma), "--tap");
    const std::string modality = listen.modality;
    const UdpRoute forward = ParseUdpRoute(io, modality + "=" + text.substr(comma + 1), "--tap");
    RecordPort p;
    p.modality = modality;
    p.direction = wire::LOG_INPUT;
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
RecordPort ParseOutput(asio::io_context& io, const std::string& text) {
  try {
    const UdpRoute listen = ParseUdpRoute(io, text, "--output");
    RecordPort p;
    p.modality = listen.modality;
    p.direction = wire::LOG_OUTPUT;
    p.listen_text = listen.address;
    p.socket = Bound(io, listen.endpoint, "--output " + listen.address);
    return p;
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

Recorder::Recorder(asio::io_context& io, std::vector<RecordPort> ports, net::LogWriter& log,
                   std::uint64_t max_bytes, double duration_s)
    : io_(io),
      ports_(std::move(ports)),
      log_(log),
      max_bytes_(max_bytes),
      duration_s_(duration_s),
      flush_timer_(io),
      end_timer_(io) {}

void Recorder::Start() {
  for (RecordPort& p : ports_)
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

std::string Recorder::Summary() const {
  std::ostringstream o;
  std::uint64_t inputs = 0;
  std::uint64_t outputs = 0;
  std::uint64_t errors = 0;
  for (const RecordPort& p : ports_) {
    (p.direction == wire::LOG_INPUT ? inputs : outputs) += p.received;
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

void Recorder::Receive(RecordPort& p) {
  p.socket->async_receive_from(asio::buffer(p.buffer), p.from,
                               [this, &p](const boost::system::error_code& ec, std::size_t n) {
                                 if (ec == asio::error::operation_aborted)
                                   return;
                                 if (!ec)
                                   OnDatagram(p, n);
                                 Receive(p);
                               });
}

void Recorder::OnDatagram(RecordPort& p, std::size_t n) {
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

void Recorder::Record(const RecordPort& p, std::size_t n) {
  if (!failure_.empty() || log_.bytes() + n > max_bytes_) {
    if (not_recorded_++ == 0 && failure_.empty()) {
      std::cerr << "ratem-record: warning: " << log_.path() << " reached --max-mb; "
                << "still forwarding, no longer recording (counted)\n";
    }
    return;
  }
  wire::LogRecord r;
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

void Recorder::OnFlushTimer() {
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

}  // namespace ratem::tools
