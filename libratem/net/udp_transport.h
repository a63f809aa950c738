#pragma once

#include <sys/socket.h>

#include <array>
#include <boost/asio.hpp>
#include <cstdint>
#include <string>
#include <vector>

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
//
// Receiving: when the socket is readable, up to `batch` datagrams are taken
// with one recvmmsg(2) and handed over in order; then the loop's other work
// runs before the next batch, so that a flood on one socket costs the others
// at most one batch per turn of the loop. Each datagram is dated by the
// kernel's receive time (SO_TIMESTAMPNS, moved onto `clock`), not by when its
// handler runs, so a stall of the loop does not move arrival times; where the
// kernel gives no time stamp the arrival is `clock` when the batch was read.
class UdpTransport final : public Transport {
 public:
  struct Options {
    std::size_t batch = 32;          // datagrams per recvmmsg, and per turn of the loop
    std::size_t slot_bytes = 65536;  // a longer datagram is cut (Datagram::truncated)
  };
  // Arrivals dated by the kernel, and by `clock` for want of a kernel stamp.
  struct Stamps {
    std::uint64_t kernel = 0;
    std::uint64_t fallback = 0;
  };

  UdpTransport(boost::asio::io_context& io, const Clock& clock)
      : UdpTransport(io, clock, Options{}) {}
  UdpTransport(boost::asio::io_context& io, const Clock& clock, const Options& options);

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

  const Stamps& stamps() const { return stamps_; }
  // Batches read, and how many of them were full (the socket had more).
  std::uint64_t batches() const { return batches_; }
  std::uint64_t full_batches() const { return full_batches_; }

 private:
  void AfterOpen();
  void Wait();
  // Reads and hands over one batch; true when it was full.
  bool ReadBatch();

  boost::asio::ip::udp::socket socket_;
  const Clock& clock_;
  Options options_;
  std::vector<std::uint8_t> buffers_;
  std::vector<mmsghdr> headers_;
  std::vector<iovec> vectors_;
  std::vector<sockaddr_storage> addresses_;
  std::vector<std::array<char, 64>> controls_;  // room for CMSG_SPACE(sizeof(timespec))
  Handler handler_;
  Stamps stamps_;
  std::uint64_t batches_ = 0;
  std::uint64_t full_batches_ = 0;
  bool v6_ = false;
  bool closed_ = false;
};

}  // namespace ratem::net
