#pragma once

#include <boost/asio.hpp>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <ostream>
#include <span>
#include <string>
#include <vector>

namespace ratem::tools {

// How a feeder (ratem-feed, ratem-world) sends its datagrams: one connected
// UDP socket per destination, so that the kernel reports a port where nothing
// listens (an ICMP port unreachable for an earlier datagram) as ECONNREFUSED
// on a later send, and a sequence number per destination. Says at once, once
// per destination, where nothing listens and where sending fails.
class DatagramSender {
 public:
  DatagramSender(boost::asio::io_context& io, std::string tool);

  // The index of the destination `to` (`address` as the user gave it), added
  // when new.
  std::size_t Add(const boost::asio::ip::udp::endpoint& to, const std::string& address);
  // The next sequence number of destination `d`, from 1.
  std::uint64_t NextSequence(std::size_t d) { return ++destinations_.at(d).sequence; }
  // Sends one datagram; false when the kernel refused it or reported an
  // earlier one refused (the datagram then goes again, once).
  bool Send(std::size_t d, std::span<const std::uint8_t> bytes);
  // After the last send: waits 100 ms for the kernel to report a refusal of
  // the last datagrams, then writes to `err` each destination that refused
  // any. False when one refused its last datagram: nothing listens there.
  bool CheckReached(std::ostream& err);

  std::uint64_t send_errors() const { return send_errors_; }

 private:
  struct Destination {
    boost::asio::ip::udp::endpoint endpoint;
    std::string address;
    std::unique_ptr<boost::asio::ip::udp::socket> socket;
    std::uint64_t sequence = 0;
    std::uint64_t datagrams = 0;
    std::uint64_t refused = 0;
    std::uint64_t errors = 0;
  };
  boost::asio::io_context& io_;
  std::string tool_;
  std::vector<Destination> destinations_;
  std::uint64_t send_errors_ = 0;
};

}  // namespace ratem::tools
