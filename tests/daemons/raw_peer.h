#pragma once

// A peer, an attacker or a sensor that the test plays itself, on a raw UDP
// socket: it can forge, replay and flood exactly.

#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "net/codec.h"
#include "net/identity.h"
#include "net/session.h"

namespace ratem::testing {

// A UDP socket on 127.0.0.1 (or ::1) that speaks the protocol: a peer the
// test plays, or an attacker. With a key (set_key) or an identity
// (set_identity) it speaks in sessions (net::Sessions) as the daemons do:
// Send seals, after a handshake it waits for; the receiving calls open what
// comes in. SendBytes sends bytes as they are (a replay, a forgery).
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
  int port() const { return port_; }
  // Sessions under the shared key.
  void set_key(const net::Key& key) {
    set_identity(net::SharedIdentity(key, name_), net::SharedAccepted(key));
  }
  // Sessions under an identity; `accepted`: the daemons it talks to. A
  // sample or event goes in a sensor-port session, anything else in a
  // peer-port one, a Result in a results one (as a daemon's output).
  void set_identity(net::Identity self, std::vector<net::PublicIdentity> accepted) {
    for (const net::SessionRole role :
         {net::SessionRole::kPeer, net::SessionRole::kSensor, net::SessionRole::kResults}) {
      net::SessionOptions o;
      o.role = role;
      o.handshake_retry_s = 0.2;
      auto& slot = role == net::SessionRole::kPeer     ? peer_sessions_
                   : role == net::SessionRole::kSensor ? sensor_sessions_
                                                       : results_sessions_;
      slot = std::make_unique<net::Sessions>(
          self, accepted, o, [this](const net::Endpoint& to, std::span<const std::uint8_t> b) {
            last_sent_.assign(b.begin(), b.end());
            SendTo(to.port, last_sent_);
          });
    }
  }
  bool has_sessions() const { return peer_sessions_ != nullptr; }
  // Old-style keyed datagrams (the codec's MAC), as builds before sessions
  // sent: what a daemon with sessions must refuse.
  void set_mac_key(const net::Key& key) { key_ = key; }
  std::uint64_t next_sequence() { return ++sequence_; }

  wire::Envelope Envelope(const std::string& receiver = {}) {
    wire::Envelope e = net::MakeEnvelope(name_, instance_, next_sequence());
    e.set_receiver(receiver);
    return e;
  }
  std::vector<std::uint8_t> Bytes(const wire::Envelope& e) const {
    return net::Encode(e, key_ ? &*key_ : nullptr);
  }
  void SendBytes(int port, const std::vector<std::uint8_t>& bytes) const { SendTo(port, bytes); }
  // Every datagram this peer put on the wire (handshakes included), in order,
  // with the port it went to: what an attacker on the path captures.
  struct Captured {
    int port = 0;
    std::vector<std::uint8_t> bytes;
  };
  const std::vector<Captured>& captured() const { return captured_; }
  void SendTo(int port, const std::vector<std::uint8_t>& bytes) const {
    captured_.push_back({port, bytes});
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
  // Sends `e` (sealed in a session when there are sessions, after waiting
  // up to a second for the handshake) and returns the bytes that went out
  // last (the sealed datagram).
  std::vector<std::uint8_t> Send(int port, const wire::Envelope& e) {
    const std::vector<std::uint8_t> b = Bytes(e);
    if (!has_sessions()) {
      SendBytes(port, b);
      return b;
    }
    const bool input = e.has_sensor_sample() || e.has_event_sample() || e.has_sample_fragment();
    net::Sessions& sessions = input            ? *sensor_sessions_
                              : e.has_result() ? *results_sessions_
                                               : *peer_sessions_;
    roles_[port] = &sessions;
    const net::Endpoint to = To(port);
    last_sent_.clear();
    sessions.Send(to, b, Now(), Wall());
    // The first time: wait for the handshake (a wrong key never gets one).
    if (waited_.insert(port).second) {
      const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(1);
      while (!sessions.HasSession(to, Now()) && std::chrono::steady_clock::now() < until)
        Pump(std::chrono::milliseconds(20));
    }
    return last_sent_;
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
  // The bytes of the first datagram that arrives within `wait` (opened, with
  // sessions); empty when none.
  std::vector<std::uint8_t> ReceiveBytes(std::chrono::milliseconds wait) {
    const auto until = std::chrono::steady_clock::now() + wait;
    while (inbox_.empty()) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          until - std::chrono::steady_clock::now());
      if (left.count() <= 0 || !ReadOne(left))
        return {};
    }
    std::vector<std::uint8_t> b = std::move(inbox_.front());
    inbox_.pop_front();
    return b;
  }

  // The first datagram that arrives within `wait`, decoded; nullopt when none
  // (or it does not decode).
  std::optional<wire::Envelope> ReceiveOne(std::chrono::milliseconds wait) {
    const std::vector<std::uint8_t> b = ReceiveBytes(wait);
    if (b.empty())
      return std::nullopt;
    net::Decoded d = net::Decode(b.data(), b.size(), key_ ? &*key_ : nullptr);
    if (!d.ok())
      return std::nullopt;
    return std::move(d.envelope);
  }

  // Datagrams received within `wait`, decoded (opened with sessions);
  // `bytes_in`: what arrived on the wire, handshakes included.
  std::vector<wire::Envelope> Drain(std::chrono::milliseconds wait,
                                    std::size_t* bytes_in = nullptr) {
    std::vector<wire::Envelope> out;
    const auto until = std::chrono::steady_clock::now() + wait;
    for (;;) {
      while (!inbox_.empty()) {
        const net::Decoded d =
            net::Decode(inbox_.front().data(), inbox_.front().size(), key_ ? &*key_ : nullptr);
        inbox_.pop_front();
        if (d.ok())
          out.push_back(d.envelope);
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          until - std::chrono::steady_clock::now());
      if (left.count() <= 0 || !ReadOne(left, bytes_in))
        return out;
    }
  }

  // Reads what arrives within `wait` into the inbox (the sessions' own
  // datagrams answered).
  void Pump(std::chrono::milliseconds wait) {
    const auto until = std::chrono::steady_clock::now() + wait;
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          until - std::chrono::steady_clock::now());
      if (left.count() <= 0 || !ReadOne(left))
        return;
    }
  }

 private:
  static double Now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  static double Wall() {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
        .count();
  }
  net::Endpoint To(int port) const {
    return v6_ ? net::Endpoint(net::Address::V6({0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1}),
                               static_cast<std::uint16_t>(port))
               : net::Endpoint(net::Address::V4({127, 0, 0, 1}), static_cast<std::uint16_t>(port));
  }
  // One datagram within `wait` into the inbox (plain, or opened); false when
  // none came.
  bool ReadOne(std::chrono::milliseconds wait, std::size_t* bytes_in = nullptr) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(wait.count())) <= 0)
      return false;
    std::vector<std::uint8_t> buffer(65536);
    sockaddr_storage from{};
    socklen_t len = sizeof from;
    const ssize_t n =
        ::recvfrom(fd_, buffer.data(), buffer.size(), 0, reinterpret_cast<sockaddr*>(&from), &len);
    if (n <= 0)
      return true;
    buffer.resize(static_cast<std::size_t>(n));
    if (bytes_in != nullptr)
      *bytes_in += buffer.size();
    if (!has_sessions()) {
      inbox_.push_back(std::move(buffer));
      return true;
    }
    const int port = from.ss_family == AF_INET6
                         ? ntohs(reinterpret_cast<sockaddr_in6*>(&from)->sin6_port)
                         : ntohs(reinterpret_cast<sockaddr_in*>(&from)->sin_port);
    const auto role = roles_.find(port);
    net::Sessions& sessions = role == roles_.end() ? *peer_sessions_ : *role->second;
    sessions.Receive(To(port), buffer, Now(), Wall(), [this](const net::Sessions::Opened& o) {
      inbox_.emplace_back(o.plaintext.begin(), o.plaintext.end());
    });
    return true;
  }

  std::string name_;
  std::uint64_t instance_;
  bool v6_;
  int fd_ = -1;
  int port_ = 0;
  std::uint64_t sequence_ = 0;
  std::optional<net::Key> key_;
  std::unique_ptr<net::Sessions> peer_sessions_;
  std::unique_ptr<net::Sessions> sensor_sessions_;
  std::unique_ptr<net::Sessions> results_sessions_;  // as a daemon sending its results
  std::map<int, net::Sessions*> roles_;  // the sessions each destination port was sent in
  std::set<int> waited_;                 // ports whose first handshake was waited for
  std::vector<std::uint8_t> last_sent_;
  std::deque<std::vector<std::uint8_t>> inbox_;
  mutable std::vector<Captured> captured_;
};

}  // namespace ratem::testing
