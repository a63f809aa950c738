#pragma once

#include <array>
#include <boost/asio.hpp>
#include <cstdint>
#include <string>

#include "net/transport.h"

namespace ratem::net {

// The monotonic clock, in seconds.
class SteadyClock final : public Clock {
 public:
  Time Now() const override;
};

boost::asio::ip::udp::endpoint ToAsio(const Endpoint& e);
Endpoint FromAsio(const boost::asio::ip::udp::endpoint& e);

// A Transport over one Boost.Asio UDP socket. An IPv6 socket is dual-stack:
// it takes IPv4 peers (as ::ffff:a.b.c.d) and reaches IPv4 destinations at
// their IPv4-mapped address.
class UdpTransport final : public Transport {
 public:
  UdpTransport(boost::asio::io_context& io, const Clock& clock) : socket_(io), clock_(clock) {}

  // Opens and binds to `at`; throws std::runtime_error "`what`: cannot bind
  // ADDRESS: reason".
  void Bind(const Endpoint& at, const std::string& what, bool reuse_address = false);
  // Opens without binding, to send only; throws std::runtime_error
  // "`what`: reason".
  void Open(bool v6, const std::string& what);
  bool is_open() const { return socket_.is_open(); }
  // For the socket options of multicast.
  boost::asio::ip::udp::socket& socket() { return socket_; }

  Endpoint local() const override;
  bool Send(const Endpoint& to, std::span<const std::uint8_t> bytes,
            std::string* error = nullptr) override;
  void Receive(Handler handler) override;
  void Close() override;

 private:
  void Next();

  boost::asio::ip::udp::socket socket_;
  const Clock& clock_;
  boost::asio::ip::udp::endpoint from_;
  std::array<std::uint8_t, 65536> buffer_{};
  Handler handler_;
  bool v6_ = false;
  bool closed_ = false;
};

}  // namespace ratem::net
