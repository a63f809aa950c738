// ratem-session-peer: net::Sessions (libratem/net/session.h) over one UDP
// socket on loopback, so that another implementation of the session layer
// (scripts/python/ratem_session.py) is tested against the C++ one without a
// daemon. A test tool.
//
//   ratem-session-peer keygen NAME FILE
//       net::WriteNewIdentity: FILE (0600) and FILE.pub.
//   ratem-session-peer public (--identity FILE | --key FILE --name NAME)
//       Prints the public file's line of that identity (net::FormatPublic).
//   ratem-session-peer respond --listen 127.0.0.1:PORT ID ACCEPT [OPTIONS]
//       Answers handshakes; prints "listening HOST:PORT", then one line per
//       datagram opened, "opened NAME HEX" (flushed), and exits after
//       --count of them or --timeout seconds. --ack: answers each in its
//       session with "ack:" and the plaintext.
//   ratem-session-peer send --to HOST:PORT ID ACCEPT (--count N | --hex H...)
//       Sends the plaintexts (--count: "NAME-i", i from 1) to --to, at most one
//       every --interval-ms, from --bind (default 127.0.0.1:0): the first one
//       starts the handshake, and the rest wait for it (polling the socket for
//       the answer, --timeout in all); then waits for --acks datagrams back
//       (printed as "got NAME HEX") or --linger seconds.
// ID: --identity FILE (its name) or --key FILE --name NAME (the shared-key
// mode); ACCEPT: --accept PUBLIC-FILE, repeated (none with --key). Both
// modes end with "counters {JSON}" (the Sessions' counters) and exit 0; 1
// when --count opened datagrams did not come (respond) or the handshake never
// completed (send); 2 for bad arguments.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "net/codec.h"
#include "net/endpoint.h"
#include "net/identity.h"
#include "net/session.h"

namespace {

using namespace ratem;

double MonotonicNow() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
double WallNow() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string Hex(std::span<const std::uint8_t> bytes) {
  static const char* digits = "0123456789abcdef";
  std::string out;
  for (const std::uint8_t b : bytes) {
    out.push_back(digits[b >> 4]);
    out.push_back(digits[b & 15]);
  }
  return out;
}

std::vector<std::uint8_t> FromHex(const std::string& hex) {
  if (hex.size() % 2 != 0)
    throw std::invalid_argument("odd hex string " + hex);
  std::vector<std::uint8_t> out;
  for (std::size_t i = 0; i < hex.size(); i += 2)
    out.push_back(static_cast<std::uint8_t>(std::stoi(hex.substr(i, 2), nullptr, 16)));
  return out;
}

sockaddr_in ToSockaddr(const net::Endpoint& e) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(e.port);
  std::memcpy(&a.sin_addr, e.address.bytes.data(), 4);
  return a;
}

net::Endpoint FromSockaddr(const sockaddr_in& a) {
  std::array<std::uint8_t, 4> b{};
  std::memcpy(b.data(), &a.sin_addr, 4);
  return {net::Address::V4(b), ntohs(a.sin_port)};
}

// "a.b.c.d:port", port 0 too (a port of the kernel's choice, to bind).
net::Endpoint ParseV4(const std::string& text) {
  const std::size_t colon = text.rfind(':');
  const std::optional<net::Address> a =
      colon == std::string::npos ? std::nullopt : net::MakeAddress(text.substr(0, colon));
  const std::string digits = colon == std::string::npos ? "" : text.substr(colon + 1);
  if (!a || !a->is_v4() || digits.empty() || digits.size() > 5 ||
      digits.find_first_not_of("0123456789") != std::string::npos || std::stoi(digits) > 65535)
    throw std::invalid_argument("'" + text + "' is not an IPv4 HOST:PORT");
  return {*a, static_cast<std::uint16_t>(std::stoi(digits))};
}

nlohmann::json CountersJson(const net::SessionCounters& c) {
  return {{"handshakes_initiated", c.handshakes_initiated},
          {"handshakes_answered", c.handshakes_answered},
          {"handshakes_completed", c.handshakes_completed},
          {"handshakes_refused", c.handshakes_refused},
          {"handshakes_limited", c.handshakes_limited},
          {"cookies_sent", c.cookies_sent},
          {"sealed_unknown", c.sealed_unknown},
          {"sealed_bad", c.sealed_bad},
          {"sealed_replayed", c.sealed_replayed},
          {"sealed_expired", c.sealed_expired},
          {"queue_dropped", c.queue_dropped},
          {"remotes_evicted", c.remotes_evicted},
          {"malformed", c.malformed}};
}

struct Who {
  std::string identity_file;
  std::string key_file;
  std::string name;
  std::vector<std::string> accept;

  net::Identity Self() const {
    if (!identity_file.empty() == !key_file.empty())
      throw std::invalid_argument("give --identity FILE or --key FILE (not both)");
    if (!identity_file.empty())
      return net::LoadIdentityFile(identity_file);
    if (name.empty())
      throw std::invalid_argument("--key needs --name");
    return net::SharedIdentity(net::LoadKeyFile(key_file), name);
  }
  std::vector<net::PublicIdentity> Accepted() const {
    if (!key_file.empty()) {
      if (!accept.empty())
        throw std::invalid_argument("--key accepts its own key only: no --accept");
      return net::SharedAccepted(net::LoadKeyFile(key_file));
    }
    std::vector<net::PublicIdentity> out;
    for (const std::string& f : accept)
      out.push_back(net::LoadPublicFile(f));
    return out;
  }
};

// One socket and its Sessions.
class Peer {
 public:
  Peer(const net::Endpoint& bind_to, net::Identity self, std::vector<net::PublicIdentity> accepted,
       const net::SessionOptions& options)
      : fd_(::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0)),
        sessions_(
            std::move(self), std::move(accepted), options,
            [this](const net::Endpoint& to, std::span<const std::uint8_t> bytes) {
              const sockaddr_in a = ToSockaddr(to);
              if (::sendto(fd_, bytes.data(), bytes.size(), 0,
                           reinterpret_cast<const sockaddr*>(&a), sizeof a) < 0)
                ++send_errors_;
            },
            [](const std::string& line) { std::fprintf(stderr, "session: %s\n", line.c_str()); }) {
    if (fd_ < 0)
      throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
    const sockaddr_in a = ToSockaddr(bind_to);
    if (::bind(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0)
      throw std::runtime_error("bind " + net::Text(bind_to) + ": " + std::strerror(errno));
    sockaddr_in bound{};
    socklen_t len = sizeof bound;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&bound), &len);
    local_ = FromSockaddr(bound);
  }
  ~Peer() { ::close(fd_); }
  Peer(const Peer&) = delete;
  Peer& operator=(const Peer&) = delete;

  const net::Endpoint& local() const { return local_; }
  net::Sessions& sessions() { return sessions_; }

  // Receives for up to `timeout` seconds (at most until the first datagram
  // that opened something), ticking; `deliver` gets what opened.
  void Poll(double timeout, const net::Sessions::Deliver& deliver) {
    const double until = MonotonicNow() + timeout;
    for (;;) {
      const double now = MonotonicNow();
      if (now - last_tick_ >= 0.05) {
        sessions_.Tick(now, WallNow());
        last_tick_ = now;
      }
      const double left = until - now;
      pollfd p{fd_, POLLIN, 0};
      const int ms = left <= 0 ? 0 : static_cast<int>(std::min(left, 0.05) * 1000) + 1;
      if (::poll(&p, 1, ms) <= 0) {
        if (left <= 0)
          return;
        continue;
      }
      std::uint8_t buffer[65536];
      sockaddr_in from{};
      socklen_t len = sizeof from;
      const ssize_t n =
          ::recvfrom(fd_, buffer, sizeof buffer, 0, reinterpret_cast<sockaddr*>(&from), &len);
      if (n < 0)
        continue;
      bool opened = false;
      const bool session = sessions_.Receive(
          FromSockaddr(from), std::span<const std::uint8_t>(buffer, static_cast<std::size_t>(n)),
          MonotonicNow(), WallNow(), [&](const net::Sessions::Opened& o) {
            opened = true;
            deliver(o);
          });
      if (!session)
        ++plain_;
      if (opened)
        return;
    }
  }

  nlohmann::json Counters() {
    nlohmann::json j = CountersJson(sessions_.counters());
    j["plain"] = plain_;
    j["send_errors"] = send_errors_;
    j["sessions_active"] = sessions_.sessions_active(MonotonicNow());
    return j;
  }

 private:
  int fd_;
  net::Endpoint local_;
  net::Sessions sessions_;
  double last_tick_ = 0.0;
  std::uint64_t plain_ = 0;
  std::uint64_t send_errors_ = 0;
};

net::SessionRole ParseRole(const std::string& text) {
  if (text == "peer")
    return net::SessionRole::kPeer;
  if (text == "sensor")
    return net::SessionRole::kSensor;
  if (text == "results")
    return net::SessionRole::kResults;
  throw std::invalid_argument("--role is peer, sensor or results, not " + text);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"net::Sessions over a UDP socket on loopback (a test tool)"};
  app.require_subcommand(1);
  std::string keygen_name, keygen_file;
  CLI::App* keygen = app.add_subcommand("keygen", "write a new identity");
  keygen->add_option("name", keygen_name)->required();
  keygen->add_option("file", keygen_file)->required();

  Who who;
  std::string role = "sensor";
  std::string listen = "127.0.0.1:0", to, bind_to = "127.0.0.1:0";
  int count = 0, acks = 0;
  double timeout = 10.0, linger = 0.0, interval_ms = 0.0;
  bool ack = false;
  std::vector<std::string> hex;
  net::SessionOptions options;
  const auto common = [&](CLI::App* c) {
    c->add_option("--identity", who.identity_file, "a secret identity file");
    c->add_option("--key", who.key_file, "a shared key file (the shared-key mode)");
    c->add_option("--name", who.name, "the name under --key");
    c->add_option("--accept", who.accept, "public identity files accepted");
    c->add_option("--role", role, "peer, sensor or results");
    c->add_option("--timeout", timeout, "seconds in all");
    c->add_option("--rekey-after", options.rekey_after_s);
    c->add_option("--reject-after", options.reject_after_s);
    c->add_option("--retry", options.handshake_retry_s);
    c->add_option("--handshake-rate", options.handshake_rate_hz);
    c->add_option("--source-rate", options.source_rate_hz);
    c->add_option("--max-skew", options.max_clock_skew_s);
  };
  CLI::App* pub = app.add_subcommand("public", "print the public line of an identity");
  pub->add_option("--identity", who.identity_file);
  pub->add_option("--key", who.key_file);
  pub->add_option("--name", who.name);
  CLI::App* respond = app.add_subcommand("respond", "answer handshakes, print what opens");
  common(respond);
  respond->add_option("--listen", listen, "HOST:PORT to bind");
  respond->add_option("--count", count, "exit after this many opened");
  respond->add_flag("--ack", ack, "answer each opened datagram with ack:PLAINTEXT");
  CLI::App* send = app.add_subcommand("send", "send plaintexts in a session");
  common(send);
  send->add_option("--to", to, "HOST:PORT")->required();
  send->add_option("--bind", bind_to, "HOST:PORT to send from");
  send->add_option("--count", count, "plaintexts NAME-1 ... NAME-N");
  send->add_option("--hex", hex, "plaintexts in hex");
  send->add_option("--interval-ms", interval_ms, "at most one plaintext per this many ms");
  send->add_option("--acks", acks, "datagrams to wait for after the last send");
  send->add_option("--linger", linger, "seconds to go on polling after the last send");
  CLI11_PARSE(app, argc, argv);

  try {
    if (keygen->parsed()) {
      net::WriteNewIdentity(keygen_file, keygen_name);
      return 0;
    }
    if (pub->parsed()) {
      const net::Identity self = who.Self();
      std::cout << net::FormatPublic({self.name, self.public_key}) << std::flush;
      return 0;
    }
    options.role = ParseRole(role);
    const double start = MonotonicNow();
    if (respond->parsed()) {
      Peer peer(ParseV4(listen), who.Self(), who.Accepted(), options);
      std::printf("listening %s\n", net::Text(peer.local()).c_str());
      std::fflush(stdout);
      int opened = 0;
      while ((count == 0 || opened < count) && MonotonicNow() - start < timeout) {
        peer.Poll(std::max(0.0, timeout - (MonotonicNow() - start)),
                  [&](const net::Sessions::Opened& o) {
                    ++opened;
                    std::printf("opened %s %s\n", o.name.c_str(), Hex(o.plaintext).c_str());
                    std::fflush(stdout);
                    if (ack) {
                      std::vector<std::uint8_t> reply = {'a', 'c', 'k', ':'};
                      reply.insert(reply.end(), o.plaintext.begin(), o.plaintext.end());
                      const net::Endpoint from = o.from;
                      peer.sessions().Send(from, reply, MonotonicNow(), WallNow());
                    }
                  });
      }
      std::printf("counters %s\n", peer.Counters().dump().c_str());
      return count > 0 && opened < count ? 1 : 0;
    }
    // send
    const net::Identity self = who.Self();
    std::vector<std::vector<std::uint8_t>> plaintexts;
    for (const std::string& h : hex)
      plaintexts.push_back(FromHex(h));
    for (int i = 1; i <= count; ++i) {
      const std::string text = self.name + "-" + std::to_string(i);
      plaintexts.emplace_back(text.begin(), text.end());
    }
    Peer peer(ParseV4(bind_to), self, who.Accepted(), options);
    const net::Endpoint target = ParseV4(to);
    std::printf("bound %s\n", net::Text(peer.local()).c_str());
    std::fflush(stdout);
    int got = 0;
    const auto deliver = [&](const net::Sessions::Opened& o) {
      ++got;
      std::printf("got %s %s\n", o.name.c_str(), Hex(o.plaintext).c_str());
      std::fflush(stdout);
    };
    bool session = false;
    for (std::size_t i = 0; i < plaintexts.size(); ++i) {
      peer.sessions().Send(target, plaintexts[i], MonotonicNow(), WallNow());
      // The first waits for its handshake; the rest poll what came meanwhile.
      while (!peer.sessions().HasSession(target, MonotonicNow()) &&
             MonotonicNow() - start < timeout)
        peer.Poll(0.01, deliver);
      session = session || peer.sessions().HasSession(target, MonotonicNow());
      peer.Poll(interval_ms / 1000.0, deliver);
    }
    const double last = MonotonicNow();
    while ((got < acks || MonotonicNow() - last < linger) && MonotonicNow() - start < timeout)
      peer.Poll(0.01, deliver);
    std::printf("counters %s\n", peer.Counters().dump().c_str());
    return session && got >= acks ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ratem-session-peer: %s\n", e.what());
    return 2;
  }
}
