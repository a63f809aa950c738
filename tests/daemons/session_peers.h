#pragma once

// The two ends of a session port (libratem/net/session.h) on a real UDP socket
// on loopback, for the tools' tests: a responder as a daemon's sensor port
// is (what ratem-feed, ratem-world and ratem-ros talk to), and an initiator
// as a daemon's output is (what ratemctl listen and ratem-ros answer).

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <memory>
#include <mutex>
#include <span>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "net/codec.h"
#include "net/identity.h"
#include "net/session.h"

namespace ratem::testing {

inline double SteadyNow() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
inline double WallNow() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// A UDP socket on 127.0.0.1 (port 0: any), with net::Sessions over it,
// serviced by a thread of its own: every datagram that arrives goes to the
// sessions, and they retry every 10 ms.
class SessionPort {
 public:
  // An envelope opened, with the name its session is bound to.
  struct Opened {
    std::string name;
    wire::Envelope envelope;
  };

  SessionPort(net::Identity self, std::vector<net::PublicIdentity> accepted, net::SessionRole role,
              int port = 0)
      : fd_(::socket(AF_INET, SOCK_DGRAM, 0)) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0)
      throw std::runtime_error("SessionPort: cannot bind");
    socklen_t len = sizeof a;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    net::SessionOptions options;
    options.role = role;
    sessions_ = std::make_unique<net::Sessions>(
        std::move(self), std::move(accepted), options,
        [this](const net::Endpoint& to, std::span<const std::uint8_t> bytes) {
          for (int i = 0; i < copies_; ++i)
            SendTo(to, bytes);
        },
        [this](const std::string& line) { log_.push_back(line); });
    thread_ = std::thread([this] { Loop(); });
  }
  ~SessionPort() {
    stop_ = true;
    thread_.join();
    ::close(fd_);
  }
  SessionPort(const SessionPort&) = delete;
  SessionPort& operator=(const SessionPort&) = delete;

  int port() const { return port_; }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }

  // Seals `e` for 127.0.0.1:port (or holds it for the handshake).
  void Send(int port, const wire::Envelope& e) {
    const std::vector<std::uint8_t> bytes = net::Encode(e, nullptr);
    std::lock_guard lock(mutex_);
    sessions_->Send(At(port), bytes, SteadyNow(), WallNow());
  }
  // Sends bytes as they are, outside any session.
  void SendPlain(int port, std::span<const std::uint8_t> bytes) { SendTo(At(port), bytes); }
  // Every datagram the sessions emit goes this many times (2: each one
  // duplicated on the wire).
  void set_copies(int copies) { copies_ = copies; }

  std::vector<Opened> opened() const {
    std::lock_guard lock(mutex_);
    return opened_;
  }
  net::SessionCounters counters() const {
    std::lock_guard lock(mutex_);
    return sessions_->counters();
  }
  bool HasSession(int port) const {
    std::lock_guard lock(mutex_);
    return sessions_->HasSession(At(port), SteadyNow());
  }
  std::uint64_t plain() const { return plain_; }
  std::vector<std::string> log() const {
    std::lock_guard lock(mutex_);
    return log_;
  }
  // Waits up to `timeout` for `n` envelopes opened.
  bool WaitOpened(std::size_t n, std::chrono::milliseconds timeout) const {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      if (opened().size() >= n)
        return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return opened().size() >= n;
  }

 private:
  static net::Endpoint At(int port) {
    return {net::Address::V4({127, 0, 0, 1}), static_cast<std::uint16_t>(port)};
  }
  void SendTo(const net::Endpoint& to, std::span<const std::uint8_t> bytes) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    std::memcpy(&a.sin_addr, to.address.bytes.data(), 4);
    a.sin_port = htons(to.port);
    ::sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
  }
  void Loop() {
    std::vector<std::uint8_t> buffer(net::kMaxDatagram + 1);
    while (!stop_) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 10) > 0) {
        sockaddr_in from{};
        socklen_t len = sizeof from;
        const ssize_t n = ::recvfrom(fd_, buffer.data(), buffer.size(), 0,
                                     reinterpret_cast<sockaddr*>(&from), &len);
        if (n >= 0) {
          std::array<std::uint8_t, 4> host{};
          std::memcpy(host.data(), &from.sin_addr, 4);
          const net::Endpoint at(net::Address::V4(host), ntohs(from.sin_port));
          std::lock_guard lock(mutex_);
          const bool sealed = sessions_->Receive(
              at, std::span<const std::uint8_t>(buffer.data(), static_cast<std::size_t>(n)),
              SteadyNow(), WallNow(), [&](const net::Sessions::Opened& o) {
                net::Decoded d = net::Decode(o.plaintext.data(), o.plaintext.size(), nullptr);
                if (d.ok())
                  opened_.push_back({o.name, std::move(d.envelope)});
              });
          if (!sealed)
            ++plain_;
        }
      }
      std::lock_guard lock(mutex_);
      sessions_->Tick(SteadyNow(), WallNow());
    }
  }

  int fd_ = -1;
  int port_ = 0;
  std::atomic<int> copies_{1};
  std::unique_ptr<net::Sessions> sessions_;
  mutable std::mutex mutex_;
  std::vector<Opened> opened_;
  std::vector<std::string> log_;
  std::atomic<std::uint64_t> plain_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace ratem::testing
