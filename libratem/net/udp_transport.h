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
  double WallNow() const override;
};

boost::asio::ip::udp::endpoint ToAsio(const Endpoint& e);
Endpoint FromAsio(const boost::asio::ip::udp::endpoint& e);

class UdpTransport;

// The sends of one loop's transports, gathered while a received batch is
// handled and sent at its end with one sendmmsg(2) per transport: under load
// one system call for up to a batch of datagrams; when quiet (a batch of one)
// the same single call as before. Shared by the UdpTransports of one
// io_context (pass it in their Options); single-threaded like them.
class SendBatching {
 public:
  // While a batch is being handled (nested calls count).
  bool active() const { return depth_ > 0; }
  void Begin() { ++depth_; }
  // Ends the batch; the outermost End sends what every transport gathered.
  void End();
  void Add(UdpTransport* t);
  void Remove(UdpTransport* t);

 private:
  int depth_ = 0;
  std::vector<UdpTransport*> transports_;
};

// A Transport over one Boost.Asio UDP socket. An IPv6 socket is dual-stack:
// it takes IPv4 peers (as ::ffff:a.b.c.d) and reaches IPv4 destinations at
// their IPv4-mapped address.
//
// Sending: at once, or, with a SendBatching that is active, gathered (up to
// `send_batch` datagrams, then sent) until the batch ends.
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
    SendBatching* sends = nullptr;   // with the loop's other transports; none: send at once
    std::size_t send_batch = 32;     // gathered sends held at most (each up to kMaxSendBytes)
    // SO_RCVBUF asked for (the kernel caps it at net.core.rmem_max); 0: its default.
    int receive_buffer = 0;
  };
  // The longest datagram a gathered send holds; a longer one is sent at once.
  static constexpr std::size_t kMaxSendBytes = 2048;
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
  // The socket's receive buffer as the kernel set it (SO_RCVBUF), in bytes.
  int receive_buffer() const;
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
  // Gathered sends: sendmmsg calls, datagrams sent by them, and datagrams
  // the kernel refused (their error is not known to the caller of Send).
  std::uint64_t send_calls() const { return send_calls_; }
  std::uint64_t gathered_sent() const { return gathered_sent_; }
  std::uint64_t gathered_failed() const { return gathered_failed_; }
  std::uint64_t deferred_send_failures() const override { return gathered_failed_; }

  // Sends what was gathered (SendBatching::End calls it).
  void FlushSends();

  ~UdpTransport() override;
  UdpTransport(const UdpTransport&) = delete;
  UdpTransport& operator=(const UdpTransport&) = delete;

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
  // Gathered sends.
  std::vector<std::uint8_t> send_buffers_;
  std::vector<mmsghdr> send_headers_;
  std::vector<iovec> send_vectors_;
  std::vector<sockaddr_storage> send_addresses_;
  std::size_t gathered_ = 0;
  std::uint64_t send_calls_ = 0;
  std::uint64_t gathered_sent_ = 0;
  std::uint64_t gathered_failed_ = 0;
  Stamps stamps_;
  std::uint64_t batches_ = 0;
  std::uint64_t full_batches_ = 0;
  bool v6_ = false;
  bool closed_ = false;
};

}  // namespace ratem::net
