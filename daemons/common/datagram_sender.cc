#include "datagram_sender.h"

#include <sys/socket.h>

#include <cerrno>
#include <chrono>
#include <iostream>
#include <thread>
#include <utility>

#include "net/codec.h"

namespace ratem::tools {

namespace asio = boost::asio;
using udp = asio::ip::udp;

namespace {

// How long Finish waits for handshakes that hold datagrams: a little longer
// than the sessions hold them (2 s), with two retries of the Init.
constexpr std::chrono::milliseconds kFlushWait{2500};
// Datagrams read off one socket per poll at most.
constexpr int kPollBatch = 256;

}  // namespace

DatagramSender::DatagramSender(asio::io_context& io, std::string tool)
    : io_(io), tool_(std::move(tool)) {}

double DatagramSender::Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double DatagramSender::Wall() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::size_t DatagramSender::Add(const udp::endpoint& to, const std::string& address) {
  for (std::size_t d = 0; d < destinations_.size(); ++d) {
    if (destinations_[d].endpoint == to)
      return d;
  }
  Destination& d = destinations_.emplace_back();
  d.endpoint = to;
  d.at = net::Normalise(net::Endpoint(to.address(), to.port()));
  d.address = address;
  d.socket = std::make_unique<udp::socket>(io_);
  d.socket->open(to.protocol());
  d.socket->connect(to);
  index_[d.at] = destinations_.size() - 1;
  return destinations_.size() - 1;
}

void DatagramSender::UseSessions(SessionKeys keys) {
  net::SessionOptions options;
  options.role = net::SessionRole::kSensor;
  how_ = keys.how;
  sessions_ = std::make_unique<net::Sessions>(
      std::move(keys.self), std::move(keys.accepted), options,
      [this](const net::Endpoint& to, std::span<const std::uint8_t> bytes) {
        if (bytes.size() > net::kSealOverhead)
          ++emitted_;
        const auto it = index_.find(net::Normalise(to));
        if (it == index_.end())
          return;  // only destinations are ever written to
        emit_ok_ = SendOn(destinations_[it->second], bytes) && emit_ok_;
      },
      [this](const std::string& line) { std::cerr << tool_ << ": warning: " << line << "\n"; });
  buffer_.resize(net::kMaxDatagram + 1);
}

bool DatagramSender::SendOn(Destination& d, std::span<const std::uint8_t> bytes) {
  boost::system::error_code ec;
  d.socket->send(asio::buffer(bytes.data(), bytes.size()), 0, ec);
  if (ec == asio::error::connection_refused) {
    // The refusal of an earlier datagram, reported instead of sending this
    // one: it goes again (its own refusal, if any, comes back later).
    boost::system::error_code again;
    d.socket->send(asio::buffer(bytes.data(), bytes.size()), 0, again);
    d.refused_since_sent = false;
    if (d.refused++ == 0) {
      std::cerr << tool_ << ": warning: nothing listens on " << d.address
                << " (connection refused): is the daemon running, and is that its "
                   "input.listen?\n";
    }
    return false;
  }
  d.refused_since_sent = false;
  if (ec) {
    ++send_errors_;
    if (d.errors++ == 0)
      std::cerr << tool_ << ": warning: sending to " << d.address << ": " << ec.message() << "\n";
    return false;
  }
  return true;
}

void DatagramSender::Refused(Destination& d) {
  d.refused_since_sent = true;
  if (d.refused++ == 0) {
    std::cerr << tool_ << ": warning: nothing listens on " << d.address
              << " (connection refused): is the daemon running, and is that its "
                 "input.listen?\n";
  }
}

void DatagramSender::Poll(Destination& d) {
  // A pending ICMP error is reported by the next call on the socket; a
  // connected socket takes datagrams from its destination only.
  const int fd = d.socket->native_handle();
  std::uint8_t byte = 0;
  for (int n = 0; n < kPollBatch; ++n) {
    const ssize_t size = sessions_ ? ::recv(fd, buffer_.data(), buffer_.size(), MSG_DONTWAIT)
                                   : ::recv(fd, &byte, 1, MSG_DONTWAIT);
    if (size < 0) {
      if (errno == EINTR)
        continue;
      if (errno == ECONNREFUSED) {
        Refused(d);
        continue;
      }
      return;  // nothing more (EAGAIN), or an error the next send reports
    }
    if (!sessions_)
      continue;
    sessions_->Receive(d.at, std::span<const std::uint8_t>(buffer_.data(), size), Now(), Wall(),
                       {});
    if (!d.answered && sessions_->HasSession(d.at, Now()))
      d.answered = true;
  }
}

void DatagramSender::Service() {
  if (!sessions_)
    return;
  for (Destination& d : destinations_)
    Poll(d);
  sessions_->Tick(Now(), Wall());
}

void DatagramSender::Handshake(std::chrono::milliseconds max_wait) {
  if (!sessions_)
    return;
  // An empty datagram starts each handshake; sealed, it confirms the session
  // at the daemon, which delivers nothing for it.
  for (Destination& d : destinations_)
    sessions_->Send(d.at, {}, Now(), Wall());
  const auto until = std::chrono::steady_clock::now() + max_wait;
  for (;;) {
    Service();
    bool done = true;
    for (const Destination& d : destinations_)
      done = done && (d.answered || d.refused_since_sent);
    if (done || std::chrono::steady_clock::now() >= until)
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  for (Destination& d : destinations_) {
    if (d.answered || d.refused_since_sent)
      continue;
    d.said_no_answer = true;
    std::cerr << tool_
              << ": warning: " << NoAnswerHint(d.address, "input.sensor_keys / input.key_file")
              << " (within " << max_wait.count()
              << " ms; sending anyway: datagrams wait 2 s for a session)\n";
  }
}

bool DatagramSender::Send(std::size_t index, std::span<const std::uint8_t> bytes) {
  Destination& d = destinations_.at(index);
  ++d.datagrams;
  if (!sessions_)
    return SendOn(d, bytes);
  Service();
  ++handed_;
  emit_ok_ = true;
  sessions_->Send(d.at, bytes, Now(), Wall());
  return emit_ok_;
}

void DatagramSender::Finish() {
  if (finished_)
    return;
  finished_ = true;
  if (sessions_) {
    // Until every destination that was sent to has a session (and with it
    // sent what it held), or refuses, or never answered, not even within
    // the wait of Handshake.
    const auto until = std::chrono::steady_clock::now() + kFlushWait;
    for (;;) {
      Service();
      bool done = true;
      for (const Destination& d : destinations_) {
        done = done && (d.datagrams == 0 || sessions_->HasSession(d.at, Now()) ||
                        d.refused_since_sent || (d.said_no_answer && !d.answered));
      }
      if (done || std::chrono::steady_clock::now() >= until)
        break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  for (Destination& d : destinations_) {
    if (d.datagrams > 0)
      Poll(d);
  }
  if (sessions_)
    sessions_->Tick(Now(), Wall());
}

bool DatagramSender::CheckReached(std::ostream& err) {
  Finish();
  bool reached = true;
  for (Destination& d : destinations_) {
    if (d.datagrams == 0)
      continue;
    const bool refused_at_end = d.refused_since_sent;
    if (sessions_ && !d.answered && !refused_at_end) {
      reached = false;
      err << tool_ << ": error: " << NoAnswerHint(d.address, "input.sensor_keys / input.key_file");
      if (sessions_->counters().handshakes_refused > 0)
        err << " Or its answer was refused here (said above): is its .pub among --accept?";
      err << " (" << how_ << "; " << d.datagrams << " datagrams not sent)\n";
      continue;
    }
    if (d.refused == 0)
      continue;
    if (refused_at_end) {
      reached = false;
      err << tool_ << ": error: nothing listens on " << d.address << ": " << d.refused << " of "
          << d.datagrams << " datagrams refused (connection refused), the last one among them\n";
    } else {
      err << tool_ << ": warning: " << d.address << " refused " << d.refused << " of "
          << d.datagrams << " datagrams (nothing listened there for a while)\n";
    }
  }
  return reached;
}

std::uint64_t DatagramSender::sealed() const {
  if (!sessions_)
    return 0;
  // What the sessions emitted beyond an empty datagram: the handshakes'
  // messages and the datagrams sealed.
  const net::SessionCounters& c = sessions_->counters();
  return emitted_ - c.handshakes_initiated - c.handshakes_answered;
}

std::string DatagramSender::SessionSummary() const {
  if (!sessions_)
    return "";
  return ", " + std::to_string(sealed()) + " datagrams sealed, " + std::to_string(unsealed()) +
         " not sent (no session in time)";
}

}  // namespace ratem::tools
