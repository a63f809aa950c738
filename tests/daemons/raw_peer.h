#pragma once

// A peer, an attacker or a sensor that the test plays itself, on a raw UDP
// socket: it can forge, replay and flood exactly.

#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "net/codec.h"

namespace ratem::testing {

// A UDP socket on 127.0.0.1 (or ::1) that speaks the protocol: a peer the
// test plays, or an attacker.
class RawPeer {
 public:
  explicit RawPeer(std::string name, std::uint64_t instance, bool v6 = false)
      : name_(std::move(name)), instance_(instance), v6_(v6) {
    fd_ = ::socket(v6 ? AF_INET6 : AF_INET, SOCK_DGRAM, 0);
    if (v6) {
      sockaddr_in6 a{};
      a.sin6_family = AF_INET6;
      a.sin6_addr = in6addr_loopback;
      ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
      socklen_t len = sizeof a;
      ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
      port_ = ntohs(a.sin6_port);
    } else {
      sockaddr_in a{};
      a.sin_family = AF_INET;
      a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
      socklen_t len = sizeof a;
      ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
      port_ = ntohs(a.sin_port);
    }
  }
  ~RawPeer() { ::close(fd_); }
  RawPeer(const RawPeer&) = delete;
  RawPeer& operator=(const RawPeer&) = delete;

  std::string listen() const { return (v6_ ? "[::1]:" : "127.0.0.1:") + std::to_string(port_); }
  void set_key(const net::Key& key) { key_ = key; }
  std::uint64_t next_sequence() { return ++sequence_; }

  wire::Envelope Envelope(const std::string& receiver = {}) {
    wire::Envelope e = net::MakeEnvelope(name_, instance_, next_sequence());
    e.set_receiver(receiver);
    return e;
  }
  std::vector<std::uint8_t> Bytes(const wire::Envelope& e) const {
    return net::Encode(e, key_ ? &*key_ : nullptr);
  }
  void SendBytes(int port, const std::vector<std::uint8_t>& bytes) const {
    if (v6_) {
      sockaddr_in6 a{};
      a.sin6_family = AF_INET6;
      a.sin6_addr = in6addr_loopback;
      a.sin6_port = htons(static_cast<std::uint16_t>(port));
      ::sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
      return;
    }
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    ::sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
  }
  std::vector<std::uint8_t> Send(int port, const wire::Envelope& e) const {
    const std::vector<std::uint8_t> b = Bytes(e);
    SendBytes(port, b);
    return b;
  }
  void Hello(int port, const std::string& receiver = {}) {
    wire::Envelope e = Envelope(receiver);
    e.mutable_hello()->set_listen(listen());
    Send(port, e);
  }
  void Heartbeat(int port, const std::string& receiver) {
    wire::Envelope e = Envelope(receiver);
    e.mutable_heartbeat()->set_listen(listen());
    Send(port, e);
  }
  // The bytes of the first datagram that arrives within `wait`; empty when none.
  std::vector<std::uint8_t> ReceiveBytes(std::chrono::milliseconds wait) const {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(wait.count())) <= 0)
      return {};
    std::vector<std::uint8_t> buffer(65536);
    const ssize_t n = ::recv(fd_, buffer.data(), buffer.size(), 0);
    buffer.resize(n > 0 ? static_cast<std::size_t>(n) : 0);
    return buffer;
  }

  // The first datagram that arrives within `wait`, decoded; nullopt when none
  // (or it does not decode).
  std::optional<wire::Envelope> ReceiveOne(std::chrono::milliseconds wait) const {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(wait.count())) <= 0)
      return std::nullopt;
    std::vector<std::uint8_t> buffer(65536);
    const ssize_t n = ::recv(fd_, buffer.data(), buffer.size(), 0);
    if (n <= 0)
      return std::nullopt;
    net::Decoded d =
        net::Decode(buffer.data(), static_cast<std::size_t>(n), key_ ? &*key_ : nullptr);
    if (!d.ok())
      return std::nullopt;
    return std::move(d.envelope);
  }

  // Datagrams received within `wait`, decoded with this peer's key.
  std::vector<wire::Envelope> Drain(std::chrono::milliseconds wait,
                                    std::size_t* bytes_in = nullptr) const {
    std::vector<wire::Envelope> out;
    const auto until = std::chrono::steady_clock::now() + wait;
    std::vector<std::uint8_t> buffer(65536);
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          until - std::chrono::steady_clock::now());
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(std::max<long>(0, left.count()))) <= 0)
        return out;
      const ssize_t n = ::recv(fd_, buffer.data(), buffer.size(), 0);
      if (n <= 0)
        continue;
      if (bytes_in != nullptr)
        *bytes_in += static_cast<std::size_t>(n);
      const net::Decoded d =
          net::Decode(buffer.data(), static_cast<std::size_t>(n), key_ ? &*key_ : nullptr);
      if (d.ok())
        out.push_back(d.envelope);
    }
  }

 private:
  std::string name_;
  std::uint64_t instance_;
  bool v6_;
  int fd_ = -1;
  int port_ = 0;
  std::uint64_t sequence_ = 0;
  std::optional<net::Key> key_;
};

}  // namespace ratem::testing
