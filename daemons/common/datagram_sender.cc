#include "datagram_sender.h"

#include <chrono>
#include <iostream>
#include <thread>
#include <utility>

namespace ratem::tools {

namespace asio = boost::asio;
using udp = asio::ip::udp;

DatagramSender::DatagramSender(asio::io_context& io, std::string tool)
    : io_(io), tool_(std::move(tool)) {}

std::size_t DatagramSender::Add(const udp::endpoint& to, const std::string& address) {
  for (std::size_t d = 0; d < destinations_.size(); ++d) {
    if (destinations_[d].endpoint == to)
      return d;
  }
  Destination& d = destinations_.emplace_back();
  d.endpoint = to;
  d.address = address;
  d.socket = std::make_unique<udp::socket>(io_);
  d.socket->open(to.protocol());
  d.socket->connect(to);
  return destinations_.size() - 1;
}

bool DatagramSender::Send(std::size_t index, std::span<const std::uint8_t> bytes) {
  Destination& d = destinations_.at(index);
  ++d.datagrams;
  boost::system::error_code ec;
  d.socket->send(asio::buffer(bytes.data(), bytes.size()), 0, ec);
  if (ec == asio::error::connection_refused) {
    // The refusal of an earlier datagram, reported instead of sending this
    // one: it goes again (its own refusal, if any, comes back later).
    boost::system::error_code again;
    d.socket->send(asio::buffer(bytes.data(), bytes.size()), 0, again);
    if (d.refused++ == 0) {
      std::cerr << tool_ << ": warning: nothing listens on " << d.address
                << " (connection refused): is the daemon running, and is that its "
                   "input.listen?\n";
    }
    return false;
  }
  if (ec) {
    ++send_errors_;
    if (d.errors++ == 0)
      std::cerr << tool_ << ": warning: sending to " << d.address << ": " << ec.message() << "\n";
    return false;
  }
  return true;
}

bool DatagramSender::CheckReached(std::ostream& err) {
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  bool reached = true;
  for (Destination& d : destinations_) {
    if (d.datagrams == 0)
      continue;
    // A pending refusal is reported by the next call on the socket.
    boost::system::error_code ec;
    d.socket->non_blocking(true);
    std::uint8_t byte = 0;
    d.socket->receive(asio::buffer(&byte, 1), 0, ec);
    const bool refused_at_end = ec == asio::error::connection_refused;
    if (refused_at_end)
      ++d.refused;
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

}  // namespace ratem::tools
