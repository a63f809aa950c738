// ratem-relay: a userspace UDP proxy that injects faults (drop, duplication,
// delay with jitter, reordering) between daemons on loopback, where this
// kernel has no tc netem. A test tool: it never parses what it forwards.
//
// A datagram from client C arriving on --listen goes to --to from a socket of
// C's own; what --to sends back to that socket goes back to C from --listen.
// So the target sees each client at a distinct address, and each client sees
// the target at --listen. Each direction of each client is one flow; every
// datagram of a flow is independently
//   dropped with probability --drop, else
//   delayed by --delay-ms +- --jitter-ms (uniform, at least 0), then
//   held back, with probability --reorder, until the next datagram of its
//   flow has been sent (or --reorder-hold-ms passed), then
//   sent twice with probability --duplicate (the copy right after it).
// At most 64 clients (the one idle longest makes room for a new one) and
// --queue datagrams waiting for their delay (a datagram that finds the queue
// full is dropped and counted, as are those of a client forgotten).
// Jitter larger than the gaps between datagrams reorders them too, as netem's
// does; "reordered" counts only those --reorder held back. SIGUSR2 begins a
// partition: every datagram that comes in, either way, is dropped (counted in
// "partitioned") until the next SIGUSR2 ends it; the clients and their
// sockets stay. SIGTERM or SIGINT prints the counts to stderr and to --stats
// FILE (one JSON object) and exits 0; SIGUSR1 writes them without exiting.
// Bad arguments: a message, exit 2.

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/signalfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <queue>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

constexpr std::size_t kMaxClients = 64;
constexpr std::size_t kMaxDatagram = 65536;
// Datagrams read from one socket before the others get their turn.
constexpr int kBurst = 64;

using Clock = std::chrono::steady_clock;
using Micros = std::int64_t;

Micros NowUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(Clock::now().time_since_epoch())
      .count();
}

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// "A.B.C.D:PORT" (or "localhost:PORT"); throws UsageError naming `flag`.
sockaddr_in ParseAddress(const std::string& text, const std::string& flag) {
  const std::size_t colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == text.size())
    throw UsageError(flag + ": '" + text + "' is not HOST:PORT");
  std::string host = text.substr(0, colon);
  const std::string port_text = text.substr(colon + 1);
  if (host == "localhost")
    host = "127.0.0.1";
  sockaddr_in a{};
  a.sin_family = AF_INET;
  if (::inet_pton(AF_INET, host.c_str(), &a.sin_addr) != 1)
    throw UsageError(flag + ": '" + host + "' is not a numeric IPv4 address");
  if (port_text.find_first_not_of("0123456789") != std::string::npos || port_text.size() > 5)
    throw UsageError(flag + ": '" + port_text + "' is not a port number");
  const long port = std::stol(port_text);
  if (port < 1 || port > 65535)
    throw UsageError(flag + ": port " + port_text + " is outside 1..65535");
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  return a;
}

std::string Text(const sockaddr_in& a) {
  char host[INET_ADDRSTRLEN] = {};
  ::inet_ntop(AF_INET, &a.sin_addr, host, sizeof host);
  return std::string(host) + ":" + std::to_string(ntohs(a.sin_port));
}

bool SameAddress(const sockaddr_in& a, const sockaddr_in& b) {
  return a.sin_addr.s_addr == b.sin_addr.s_addr && a.sin_port == b.sin_port;
}

void NonBlocking(int fd) {
  const int flags = ::fcntl(fd, F_GETFL, 0);
  ::fcntl(fd, F_SETFL, flags | O_NONBLOCK);
}

// A UDP socket bound to `at` (port 0: any), non-blocking, with big buffers
// so that a burst is not lost in the kernel before the relay reads it.
int OpenSocket(const sockaddr_in& at) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0)
    throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
  const int size = 1 << 20;
  ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &size, sizeof size);
  ::setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &size, sizeof size);
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&at), sizeof at) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    throw std::runtime_error("cannot bind " + Text(at) + ": " + why);
  }
  NonBlocking(fd);
  return fd;
}

struct Options {
  std::string listen;
  std::string to;
  double duplicate = 0.0;
  double reorder = 0.0;
  double drop = 0.0;
  double delay_ms = 0.0;
  double jitter_ms = 0.0;
  double reorder_hold_ms = 100.0;
  std::size_t queue = 4096;
  std::optional<std::uint64_t> seed;
  std::string stats;
};

// Counts of one direction.
struct Counts {
  std::uint64_t received = 0;     // datagrams that came in
  std::uint64_t forwarded = 0;    // datagrams sent on, copies included
  std::uint64_t duplicated = 0;   // extra copies sent
  std::uint64_t dropped = 0;      // by --drop
  std::uint64_t reordered = 0;    // held back and sent after a later datagram
  std::uint64_t queue_full = 0;   // dropped: the delay queue was full
  std::uint64_t orphaned = 0;     // dropped: their client was forgotten to make room
  std::uint64_t partitioned = 0;  // dropped: they came during a partition (SIGUSR2)
  std::uint64_t send_errors = 0;

  void Add(const Counts& o) {
    received += o.received;
    forwarded += o.forwarded;
    duplicated += o.duplicated;
    dropped += o.dropped;
    reordered += o.reordered;
    queue_full += o.queue_full;
    orphaned += o.orphaned;
    partitioned += o.partitioned;
    send_errors += o.send_errors;
  }
  nlohmann::ordered_json Json() const {
    nlohmann::ordered_json j;
    j["received"] = received;
    j["forwarded"] = forwarded;
    j["duplicated"] = duplicated;
    j["dropped"] = dropped;
    j["reordered"] = reordered;
    j["queue_full"] = queue_full;
    j["orphaned"] = orphaned;
    j["partitioned"] = partitioned;
    j["send_errors"] = send_errors;
    return j;
  }
};

// A datagram on its way.
struct Pending {
  Micros due = 0;
  std::uint64_t order = 0;  // arrival order: equal due times keep it
  std::uint64_t client = 0;
  bool upstream = true;  // client -> target
  bool reorder = false;
  bool duplicate = false;
  std::vector<char> bytes;
};

struct Later {
  bool operator()(const Pending& a, const Pending& b) const {
    return a.due != b.due ? a.due > b.due : a.order > b.order;
  }
};

// One direction of one client: at most one datagram held back for reordering.
struct Flow {
  std::optional<Pending> held;
  Micros held_until = 0;
};

struct Client {
  std::uint64_t id = 0;
  sockaddr_in address{};
  int fd = -1;
  Micros last_active = 0;
  Flow up, down;
};

class Relay {
 public:
  Relay(const Options& o, std::uint64_t seed)
      : o_(o),
        listen_address_(ParseAddress(o.listen, "--listen")),
        target_(ParseAddress(o.to, "--to")),
        rng_(seed) {
    listen_fd_ = OpenSocket(listen_address_);
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGTERM);
    sigaddset(&signals, SIGINT);
    sigaddset(&signals, SIGUSR1);
    sigaddset(&signals, SIGUSR2);
    ::sigprocmask(SIG_BLOCK, &signals, nullptr);
    signal_fd_ = ::signalfd(-1, &signals, SFD_CLOEXEC | SFD_NONBLOCK);
    if (signal_fd_ < 0)
      throw std::runtime_error(std::string("signalfd: ") + std::strerror(errno));
    buffer_.resize(kMaxDatagram);
  }
  ~Relay() {
    for (Client& c : clients_)
      ::close(c.fd);
    ::close(listen_fd_);
    ::close(signal_fd_);
  }
  Relay(const Relay&) = delete;
  Relay& operator=(const Relay&) = delete;

  // Runs until SIGTERM or SIGINT.
  void Run() {
    std::vector<pollfd> fds;
    while (true) {
      fds.clear();
      fds.push_back({signal_fd_, POLLIN, 0});
      fds.push_back({listen_fd_, POLLIN, 0});
      for (const Client& c : clients_)
        fds.push_back({c.fd, POLLIN, 0});
      const int n = ::poll(fds.data(), fds.size(), Timeout());
      if (n < 0 && errno != EINTR)
        throw std::runtime_error(std::string("poll: ") + std::strerror(errno));
      if (n > 0 && (fds[0].revents & POLLIN) != 0) {
        signalfd_siginfo info{};
        while (::read(signal_fd_, &info, sizeof info) == static_cast<ssize_t>(sizeof info)) {
          if (info.ssi_signo == SIGUSR1) {
            Report();
          } else if (info.ssi_signo == SIGUSR2) {
            partitioned_ = !partitioned_;
            std::fprintf(stderr, "ratem-relay: partition %s\n", partitioned_ ? "begins" : "ends");
          } else {
            return;
          }
        }
      }
      if (n > 0 && (fds[1].revents & (POLLIN | POLLERR)) != 0)
        ReadListen();
      // Clients may have been added or evicted by ReadListen: match by fd.
      for (std::size_t i = 2; n > 0 && i < fds.size(); ++i) {
        if ((fds[i].revents & (POLLIN | POLLERR)) == 0)
          continue;
        for (Client& c : clients_) {
          if (c.fd == fds[i].fd) {
            ReadClient(c);
            break;
          }
        }
      }
      Release(NowUs());
    }
  }

  // The counts to stderr, and to --stats when given.
  void Report() {
    Counts total = up_;
    total.Add(down_);
    std::fprintf(stderr,
                 "ratem-relay: forwarded %llu, duplicated %llu, dropped %llu, reordered %llu "
                 "(queue full %llu, send errors %llu; %zu clients, %llu evicted)\n",
                 static_cast<unsigned long long>(total.forwarded),
                 static_cast<unsigned long long>(total.duplicated),
                 static_cast<unsigned long long>(total.dropped),
                 static_cast<unsigned long long>(total.reordered),
                 static_cast<unsigned long long>(total.queue_full),
                 static_cast<unsigned long long>(total.send_errors), clients_.size(),
                 static_cast<unsigned long long>(evicted_));
    if (o_.stats.empty())
      return;
    const std::string tmp = o_.stats + ".tmp";
    {
      std::ofstream out(tmp);
      nlohmann::ordered_json j = total.Json();
      j["clients"] = clients_.size();
      j["clients_evicted"] = evicted_;
      j["partition"] = partitioned_;
      j["pending"] = Unsent();
      j["upstream"] = up_.Json();
      j["downstream"] = down_.Json();
      out << j.dump() << "\n";
      if (!out) {
        std::fprintf(stderr, "ratem-relay: cannot write %s\n", tmp.c_str());
        return;
      }
    }
    if (std::rename(tmp.c_str(), o_.stats.c_str()) != 0)
      std::fprintf(stderr, "ratem-relay: cannot write %s: %s\n", o_.stats.c_str(),
                   std::strerror(errno));
  }

 private:
  // Datagrams not sent yet: delayed or held back.
  std::size_t Unsent() const {
    std::size_t n = queue_.size();
    for (const Client& c : clients_)
      n += (c.up.held ? 1 : 0) + (c.down.held ? 1 : 0);
    return n;
  }

  // Milliseconds until the next datagram is due (rounded up), -1 for none.
  int Timeout() const {
    std::optional<Micros> next;
    if (!queue_.empty())
      next = queue_.top().due;
    for (const Client& c : clients_) {
      for (const Flow* f : {&c.up, &c.down}) {
        if (f->held && (!next || f->held_until < *next))
          next = f->held_until;
      }
    }
    if (!next)
      return -1;
    const Micros wait = *next - NowUs();
    return wait <= 0 ? 0 : static_cast<int>(std::min<Micros>((wait + 999) / 1000, 1000));
  }

  Client* Find(std::uint64_t id) {
    for (Client& c : clients_) {
      if (c.id == id)
        return &c;
    }
    return nullptr;
  }

  Client& ClientFor(const sockaddr_in& from, Micros now) {
    for (Client& c : clients_) {
      if (SameAddress(c.address, from))
        return c;
    }
    if (clients_.size() >= kMaxClients) {
      // The one idle longest makes room; its datagrams still queued are dropped
      // when due (Find fails).
      auto idle = std::min_element(
          clients_.begin(), clients_.end(),
          [](const Client& a, const Client& b) { return a.last_active < b.last_active; });
      std::fprintf(stderr, "ratem-relay: %zu clients: forgetting %s, idle longest\n", kMaxClients,
                   Text(idle->address).c_str());
      up_.orphaned += idle->up.held ? 1 : 0;
      down_.orphaned += idle->down.held ? 1 : 0;
      ::close(idle->fd);
      clients_.erase(idle);
      ++evicted_;
    }
    Client c;
    c.id = ++next_client_;
    c.address = from;
    c.last_active = now;
    sockaddr_in any{};
    any.sin_family = AF_INET;
    // Loopback targets are reached from loopback; others from any address.
    any.sin_addr.s_addr =
        (ntohl(target_.sin_addr.s_addr) >> 24) == 127 ? target_.sin_addr.s_addr : htonl(INADDR_ANY);
    c.fd = OpenSocket(any);
    // Connected: only the target's datagrams come in on it.
    if (::connect(c.fd, reinterpret_cast<const sockaddr*>(&target_), sizeof target_) != 0) {
      const std::string why = std::strerror(errno);
      ::close(c.fd);
      throw std::runtime_error("cannot connect to " + Text(target_) + ": " + why);
    }
    clients_.push_back(c);
    return clients_.back();
  }

  void ReadListen() {
    for (int i = 0; i < kBurst; ++i) {
      sockaddr_in from{};
      socklen_t len = sizeof from;
      const ssize_t n = ::recvfrom(listen_fd_, buffer_.data(), buffer_.size(), 0,
                                   reinterpret_cast<sockaddr*>(&from), &len);
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK)
          return;
        continue;  // the error of an earlier send (ICMP), now cleared
      }
      const Micros now = NowUs();
      Client& c = ClientFor(from, now);
      c.last_active = now;
      Accept(c, true, static_cast<std::size_t>(n), now);
    }
  }

  void ReadClient(Client& c) {
    for (int i = 0; i < kBurst; ++i) {
      const ssize_t n = ::recv(c.fd, buffer_.data(), buffer_.size(), 0);
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK)
          return;
        continue;  // ECONNREFUSED while the target is down, now cleared
      }
      const Micros now = NowUs();
      c.last_active = now;
      Accept(c, false, static_cast<std::size_t>(n), now);
    }
  }

  // The fate of one datagram that just came in.
  void Accept(const Client& c, bool upstream, std::size_t size, Micros now) {
    Counts& counts = upstream ? up_ : down_;
    ++counts.received;
    if (partitioned_) {
      ++counts.partitioned;
      return;
    }
    if (Chance(o_.drop)) {
      ++counts.dropped;
      return;
    }
    Pending p;
    p.order = ++order_;
    p.client = c.id;
    p.upstream = upstream;
    p.reorder = Chance(o_.reorder);
    p.duplicate = Chance(o_.duplicate);
    double delay_ms = o_.delay_ms;
    if (o_.jitter_ms > 0)
      delay_ms += std::uniform_real_distribution<double>(-o_.jitter_ms, o_.jitter_ms)(rng_);
    p.due = now + static_cast<Micros>(std::max(0.0, delay_ms) * 1000.0);
    if (queue_.size() >= o_.queue) {
      ++counts.queue_full;
      return;
    }
    p.bytes.assign(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(size));
    queue_.push(std::move(p));
  }

  bool Chance(double p) {
    return p > 0 && (p >= 1 || std::uniform_real_distribution<double>(0.0, 1.0)(rng_) < p);
  }

  // Sends what is due at `now`: delayed datagrams, and held ones whose hold ran out.
  void Release(Micros now) {
    while (!queue_.empty() && queue_.top().due <= now) {
      Pending p = std::move(const_cast<Pending&>(queue_.top()));
      queue_.pop();
      Client* c = Find(p.client);
      if (c == nullptr) {
        ++(p.upstream ? up_ : down_).orphaned;  // evicted meanwhile
        continue;
      }
      Flow& flow = p.upstream ? c->up : c->down;
      if (p.reorder && !flow.held) {
        flow.held_until = now + static_cast<Micros>(o_.reorder_hold_ms * 1000.0);
        flow.held = std::move(p);
        continue;
      }
      Send(*c, p);
      if (flow.held) {
        // It overtook the held one, which follows it at once.
        Pending held = std::move(*flow.held);
        flow.held.reset();
        ++(held.upstream ? up_ : down_).reordered;
        Send(*c, held);
      }
    }
    for (Client& c : clients_) {
      for (Flow* f : {&c.up, &c.down}) {
        if (f->held && f->held_until <= now) {
          Pending held = std::move(*f->held);
          f->held.reset();
          Send(c, held);  // nothing came after it in time: not reordered
        }
      }
    }
  }

  void Send(const Client& c, const Pending& p) {
    Counts& counts = p.upstream ? up_ : down_;
    for (int copy = 0; copy < (p.duplicate ? 2 : 1); ++copy) {
      const ssize_t n =
          p.upstream ? ::send(c.fd, p.bytes.data(), p.bytes.size(), 0)
                     : ::sendto(listen_fd_, p.bytes.data(), p.bytes.size(), 0,
                                reinterpret_cast<const sockaddr*>(&c.address), sizeof c.address);
      if (n < 0) {
        ++counts.send_errors;  // e.g. ECONNREFUSED: the target is not up (yet)
        continue;
      }
      ++counts.forwarded;
      if (copy == 1)
        ++counts.duplicated;
    }
  }

  Options o_;
  sockaddr_in listen_address_;
  sockaddr_in target_;
  std::mt19937_64 rng_;
  int listen_fd_ = -1;
  int signal_fd_ = -1;
  std::vector<char> buffer_;
  std::vector<Client> clients_;
  std::uint64_t next_client_ = 0;
  std::uint64_t evicted_ = 0;
  std::uint64_t order_ = 0;
  bool partitioned_ = false;  // SIGUSR2
  std::priority_queue<Pending, std::vector<Pending>, Later> queue_;
  Counts up_, down_;
};

void CheckProbability(double p, const std::string& flag) {
  if (!(p >= 0.0 && p <= 1.0))
    throw UsageError(flag + ": " + std::to_string(p) + " is not a probability in [0, 1]");
}

void CheckMilliseconds(double ms, const std::string& flag) {
  if (!(ms >= 0.0 && ms <= 60000.0))
    throw UsageError(flag + ": " + std::to_string(ms) + " is outside 0..60000 ms");
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  std::uint64_t seed = 0;
  CLI::App app{
      "ratem-relay: a UDP proxy that drops, duplicates, delays and reorders datagrams "
      "between a client and --to (byte-transparent; a test tool)."};
  app.add_option("--listen", o.listen, "HOST:PORT where clients send")->required();
  app.add_option("--to", o.to, "HOST:PORT the datagrams go to")->required();
  app.add_option("--drop", o.drop, "probability that a datagram is dropped")->capture_default_str();
  app.add_option("--duplicate", o.duplicate, "probability that a datagram is sent twice")
      ->capture_default_str();
  app.add_option("--reorder", o.reorder,
                 "probability that a datagram is held back behind the next one of its flow")
      ->capture_default_str();
  app.add_option("--reorder-hold-ms", o.reorder_hold_ms,
                 "longest a datagram is held back for reordering")
      ->capture_default_str();
  app.add_option("--delay-ms", o.delay_ms, "delay of every datagram")->capture_default_str();
  app.add_option("--jitter-ms", o.jitter_ms, "the delay varies uniformly by +- this (at least 0)")
      ->capture_default_str();
  app.add_option("--queue", o.queue, "datagrams that may wait for their delay")
      ->capture_default_str();
  app.add_option("--seed", seed, "random seed (default: random, printed)");
  app.add_option("--stats", o.stats, "write the counts here as JSON on exit and on SIGUSR1");
  try {
    app.parse(argc, argv);
    if (app.count("--seed") > 0)
      o.seed = seed;
    CheckProbability(o.drop, "--drop");
    CheckProbability(o.duplicate, "--duplicate");
    CheckProbability(o.reorder, "--reorder");
    CheckMilliseconds(o.delay_ms, "--delay-ms");
    CheckMilliseconds(o.jitter_ms, "--jitter-ms");
    CheckMilliseconds(o.reorder_hold_ms, "--reorder-hold-ms");
    if (o.queue < 1 || o.queue > 1000000)
      throw UsageError("--queue: " + std::to_string(o.queue) + " is outside 1..1000000");
    ParseAddress(o.listen, "--listen");
    ParseAddress(o.to, "--to");
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  } catch (const UsageError& e) {
    std::cerr << "ratem-relay: " << e.what() << "\n";
    return 2;
  }
  const std::uint64_t used = o.seed ? *o.seed : std::random_device{}();
  try {
    Relay relay(o, used);
    std::fprintf(stderr,
                 "ratem-relay: %s -> %s, drop %g, duplicate %g, reorder %g (hold %g ms), delay "
                 "%g +- %g ms, seed %llu\n",
                 o.listen.c_str(), o.to.c_str(), o.drop, o.duplicate, o.reorder, o.reorder_hold_ms,
                 o.delay_ms, o.jitter_ms, static_cast<unsigned long long>(used));
    relay.Run();
    relay.Report();
  } catch (const std::exception& e) {
    std::cerr << "ratem-relay: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
