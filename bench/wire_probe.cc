// The daemon's hot path on the wire: a probe that joins a ratemd as
// a peer, sends one input to its sensor port and waits for the Activation that
// comes back, alternating each round with a raw UDP echo (a thread that
// receives one datagram and sends it back: the limit for any process that does
// the same) and, when built with LCM, with an LCM echo (PING -> PONG over udpm,
// in a network namespace of its own that holds only a loopback).
//
//   wire_probe latency    --ratemd PATH [--input event|sample] [--rounds N] [--rate HZ]
//   wire_probe throughput --ratemd PATH [--rates R,R,...] [--seconds S]
//   wire_probe flood      --ratemd PATH [--flood-rate HZ] [--rounds N]
//   wire_probe jitter     [--interval-ms MS] [--count N] [--stall-ms MS]
//   wire_probe sessions   [--repetitions N] [--iterations N]
//
// Prints markdown rows; every figure that counts is a ratio against the raw
// echo measured in the same run (absolute times are for orientation only: the
// machine is shared and noisy). `sessions` needs no daemon: it measures the
// session layer against the shared-key MAC, both in this process.

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sodium.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <boost/asio.hpp>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <random>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "net/codec.h"
#include "net/session.h"
#include "net/udp_transport.h"

#ifdef RATEM_HAVE_LCM
#include <lcm/lcm.h>
#endif

extern char** environ;

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// The time of an Init: 8 bytes, little-endian, at bytes 72..79.
std::uint64_t InitTime(const std::vector<std::uint8_t>& init) {
  std::uint64_t t = 0;
  for (int b = 7; b >= 0; --b)
    t = (t << 8) | init[72 + static_cast<std::size_t>(b)];
  return t;
}

void SetInitTime(std::vector<std::uint8_t>& init, std::uint64_t t) {
  for (int b = 0; b < 8; ++b)
    init[72 + static_cast<std::size_t>(b)] = static_cast<std::uint8_t>(t >> (8 * b));
}
using ratem::net::Decode;
using ratem::net::Encode;
using ratem::net::MakeEnvelope;

double Us(Clock::duration d) {
  return std::chrono::duration<double, std::micro>(d).count();
}

// A UDP socket bound to 127.0.0.1 on a free port.
class Socket {
 public:
  Socket() {
    fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0)
      throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0)
      throw std::runtime_error(std::string("bind: ") + std::strerror(errno));
    socklen_t len = sizeof a;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    const int buffer = 4 << 20;
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &buffer, sizeof buffer);
  }
  ~Socket() { ::close(fd_); }
  Socket(const Socket&) = delete;
  Socket& operator=(const Socket&) = delete;

  int fd() const { return fd_; }
  int port() const { return port_; }
  void SendTo(int port, const std::uint8_t* data, std::size_t n) const {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    ::sendto(fd_, data, n, 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
  }
  void SendTo(int port, const std::vector<std::uint8_t>& b) const {
    SendTo(port, b.data(), b.size());
  }
  // One datagram within `wait_ms` into `buffer`; its size, or -1.
  ssize_t Receive(std::vector<std::uint8_t>& buffer, int wait_ms) const {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, wait_ms) <= 0)
      return -1;
    return ::recv(fd_, buffer.data(), buffer.size(), 0);
  }

 private:
  int fd_ = -1;
  int port_ = 0;
};

int FreePort() {
  Socket s;
  return s.port();
}

// The raw echo: a thread that sends each datagram back where it came from;
// or the same loop in a process of its own (forked), which pays for the
// switch between address spaces as a daemon does.
class RawEcho {
 public:
  explicit RawEcho(bool process = false) {
    if (!process) {
      thread_ = std::thread([this] { Run(); });
      return;
    }
    pid_ = ::fork();
    if (pid_ == 0) {
      Run();
      std::_Exit(0);
    }
  }
  ~RawEcho() {
    stop_ = true;
    const std::uint8_t b = 0;
    Socket s;
    s.SendTo(socket_.port(), &b, 1);
    if (thread_.joinable())
      thread_.join();
    if (pid_ > 0) {
      int status = 0;
      ::waitpid(pid_, &status, 0);
    }
  }
  RawEcho(const RawEcho&) = delete;
  RawEcho& operator=(const RawEcho&) = delete;
  int port() const { return socket_.port(); }

 private:
  void Run() {
    std::vector<std::uint8_t> buffer(65536);
    for (;;) {
      sockaddr_in from{};
      socklen_t len = sizeof from;
      const ssize_t n = ::recvfrom(socket_.fd(), buffer.data(), buffer.size(), 0,
                                   reinterpret_cast<sockaddr*>(&from), &len);
      // The stop datagram: one byte (the thread also sees stop_).
      if (stop_ || n == 1)
        return;
      if (n > 0)
        ::sendto(socket_.fd(), buffer.data(), static_cast<std::size_t>(n), 0,
                 reinterpret_cast<sockaddr*>(&from), len);
    }
  }
  Socket socket_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  pid_t pid_ = -1;
};

// ratemd, started with its ports on loopback; killed at the end.
class Daemon {
 public:
  Daemon(const std::string& binary, const std::vector<std::string>& extra, const fs::path& log)
      : peer_(FreePort()), input_(FreePort()), status_(FreePort()) {
    std::vector<std::string> argv = {binary,
                                     "--node.name=bench",
                                     "--net.listen=127.0.0.1:" + std::to_string(peer_),
                                     "--input.listen=127.0.0.1:" + std::to_string(input_),
                                     "--status.listen=127.0.0.1:" + std::to_string(status_),
                                     "--log-level=warn"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    std::vector<char*> args;
    for (std::string& a : argv)
      args.push_back(a.data());
    args.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    if (posix_spawn(&pid_, binary.c_str(), &actions, nullptr, args.data(), environ) != 0)
      throw std::runtime_error("cannot start " + binary);
    posix_spawn_file_actions_destroy(&actions);
  }
  ~Daemon() {
    ::kill(pid_, SIGTERM);
    int status = 0;
    ::waitpid(pid_, &status, 0);
  }
  int peer() const { return peer_; }
  int input() const { return input_; }
  int status() const { return status_; }

 private:
  int peer_;
  int input_;
  int status_;
  pid_t pid_ = -1;
};

// The probe's side of the daemon: a peer that joined it, and a sensor.
class Probe {
 public:
  explicit Probe(const Daemon& daemon)
      : daemon_(daemon),
        peer_instance_(ratem::net::NewInstance()),
        sensor_instance_(ratem::net::NewInstance()),
        buffer_(65536) {}

  const Socket& peer() const { return peer_; }

  // Greets the daemon until it answers (its Hello or heartbeat).
  bool Join() {
    for (int attempt = 0; attempt < 100; ++attempt) {
      Hello();
      const auto until = Clock::now() + std::chrono::milliseconds(50);
      while (Clock::now() < until) {
        const ssize_t n = peer_.Receive(buffer_, 10);
        if (n <= 0)
          continue;
        const ratem::net::Decoded d = Decode(buffer_.data(), static_cast<std::size_t>(n));
        if (d.ok() && (d.envelope.has_hello() || d.envelope.has_heartbeat()))
          return true;
      }
    }
    return false;
  }
  // A heartbeat now and then keeps the probe alive in the daemon's table.
  void KeepAlive() {
    if (Clock::now() - last_heartbeat_ < std::chrono::milliseconds(100))
      return;
    ratem::wire::Envelope e = MakeEnvelope("probe", peer_instance_, ++peer_sequence_);
    e.set_receiver("bench");
    e.mutable_heartbeat()->set_listen("127.0.0.1:" + std::to_string(peer_.port()));
    peer_.SendTo(daemon_.peer(), Encode(e));
    last_heartbeat_ = Clock::now();
  }
  std::vector<std::uint8_t> Event(std::int64_t event) {
    ratem::wire::Envelope e = MakeEnvelope("sensor", sensor_instance_, ++sensor_sequence_);
    e.mutable_event_sample()->set_event(event);
    return Encode(e);
  }
  std::vector<std::uint8_t> Sample(const std::vector<float>& values) {
    ratem::wire::Envelope e = MakeEnvelope("sensor", sensor_instance_, ++sensor_sequence_);
    for (const float v : values)
      e.mutable_sensor_sample()->add_values(v);
    return Encode(e);
  }
  // Waits up to `wait_ms` for an Activation; false when none came.
  bool AwaitActivation(int wait_ms) {
    const auto until = Clock::now() + std::chrono::milliseconds(wait_ms);
    while (Clock::now() < until) {
      const ssize_t n = peer_.Receive(buffer_, wait_ms);
      if (n <= 0)
        return false;
      if (IsActivation(buffer_.data(), static_cast<std::size_t>(n)))
        return true;
    }
    return false;
  }
  static bool IsActivation(const std::uint8_t* data, std::size_t n) {
    const ratem::net::Decoded d = Decode(data, n);
    return d.ok() && d.envelope.has_activation();
  }
  // The daemon's status reply, or nullopt.
  std::optional<ratem::wire::StatusReply> Status() {
    Socket s;
    s.SendTo(daemon_.status(), ratem::net::EncodeStatusRequest("probe", 1, 7));
    const ssize_t n = s.Receive(buffer_, 1000);
    if (n <= 0)
      return std::nullopt;
    const ratem::net::Decoded d = Decode(buffer_.data(), static_cast<std::size_t>(n));
    if (!d.ok() || !d.envelope.has_status_reply())
      return std::nullopt;
    return d.envelope.status_reply();
  }

 private:
  void Hello() {
    ratem::wire::Envelope e = MakeEnvelope("probe", peer_instance_, ++peer_sequence_);
    e.mutable_hello()->set_listen("127.0.0.1:" + std::to_string(peer_.port()));
    peer_.SendTo(daemon_.peer(), ratem::net::EncodeHello(e));
  }

  const Daemon& daemon_;
  Socket peer_;
  Socket sensor_;
  std::uint64_t peer_instance_;
  std::uint64_t sensor_instance_;
  std::uint64_t peer_sequence_ = 0;
  std::uint64_t sensor_sequence_ = 0;
  Clock::time_point last_heartbeat_{};
  std::vector<std::uint8_t> buffer_;

 public:
  const Socket& sensor() const { return sensor_; }
};

struct Quantiles {
  double p50 = 0.0;
  double p99 = 0.0;
  double max = 0.0;
  std::size_t lost = 0;
};

Quantiles Summarise(std::vector<double> us, std::size_t lost) {
  Quantiles q;
  q.lost = lost;
  if (us.empty())
    return q;
  std::sort(us.begin(), us.end());
  const auto at = [&](double f) {
    return us[std::min(us.size() - 1,
                       static_cast<std::size_t>(f * static_cast<double>(us.size())))];
  };
  q.p50 = at(0.5);
  q.p99 = at(0.99);
  q.max = us.back();
  return q;
}

// The inputs of a run: events cycling over 10 ids, or 180-value samples at
// the centres of `cells` places on a closed curve, 2 p apart (p = 1), visited
// in turn, so that every input is an event.
class Inputs {
 public:
  Inputs(const std::string& kind, int cells, int dim) : kind_(kind) {
    if (kind_ == "sample") {
      std::mt19937 random(1);
      std::normal_distribution<double> gauss(0.0, 1.0);
      // A closed curve: a circle in a random 2-plane plus small harmonics in
      // others, scaled so that neighbours are about 2 p apart.
      std::vector<std::vector<double>> basis(6, std::vector<double>(static_cast<std::size_t>(dim)));
      for (auto& b : basis)
        for (double& v : b)
          v = gauss(random) / std::sqrt(static_cast<double>(dim));
      const double radius = 2.0 * cells / (2.0 * M_PI);
      for (int k = 0; k < cells; ++k) {
        const double a = 2.0 * M_PI * k / cells;
        std::vector<float> x(static_cast<std::size_t>(dim));
        for (int d = 0; d < dim; ++d) {
          const auto i = static_cast<std::size_t>(d);
          x[i] = static_cast<float>(
              radius * (basis[0][i] * std::cos(a) + basis[1][i] * std::sin(a)) +
              3.0 * (basis[2][i] * std::cos(7 * a) + basis[3][i] * std::sin(7 * a)) +
              3.0 * (basis[4][i] * std::cos(13 * a) + basis[5][i] * std::sin(13 * a)));
        }
        places_.push_back(std::move(x));
      }
    }
  }
  std::size_t warmup() const { return kind_ == "sample" ? 3 * places_.size() : 2000; }
  std::vector<std::uint8_t> Next(Probe& probe) {
    const std::size_t k = next_++;
    if (kind_ == "sample")
      return probe.Sample(places_[k % places_.size()]);
    return probe.Event(static_cast<std::int64_t>(k % 10));
  }
  std::vector<std::string> DaemonFlags() const {
    if (kind_ == "sample")
      return {"--clustering.precision=1", "--clustering.features=raw"};
    return {};
  }

 private:
  std::string kind_;
  std::vector<std::vector<float>> places_;
  std::size_t next_ = 0;
};

void Pace(Clock::time_point& next, double rate) {
  next += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate));
  std::this_thread::sleep_until(next);
}

// Warm-up: inputs until the map is learned (each answered, or 20 ms passed).
void WarmUp(Probe& probe, Inputs& inputs, const Daemon& daemon) {
  for (std::size_t k = 0; k < inputs.warmup(); ++k) {
    probe.KeepAlive();
    probe.sensor().SendTo(daemon.input(), inputs.Next(probe));
    probe.AwaitActivation(20);
  }
}

void PrintStatus(Probe& probe, const char* when) {
  if (const auto s = probe.Status()) {
    std::fprintf(stderr,
                 "wire_probe: %s: %llu cells, %llu receptors, loop p50 %.1f us p99 %.1f us, "
                 "%llu deadline misses, rx %llu tx %llu, malformed %llu\n",
                 when, static_cast<unsigned long long>(s->cells()),
                 static_cast<unsigned long long>(s->receptors()), s->latency_p50_us(),
                 s->latency_p99_us(), static_cast<unsigned long long>(s->deadline_misses()),
                 static_cast<unsigned long long>(s->datagrams_rx()),
                 static_cast<unsigned long long>(s->datagrams_tx()),
                 static_cast<unsigned long long>(s->datagrams_malformed()));
  }
}

#ifdef RATEM_HAVE_LCM
// The LCM echo, in a child process in a network namespace of its own (only a
// loopback, with the multicast route on it, TTL 0): PING -> PONG. The child
// alternates each round with a raw echo in the same namespace and writes
// "raw_p50 raw_p99 raw_max lcm_p50 lcm_p99 lcm_max" to `out`.
struct LcmFigures {
  Quantiles raw;
  Quantiles lcm;
  std::string note;
};

void OnPong(const lcm_recv_buf_t*, const char*, void* user) {
  *static_cast<bool*>(user) = true;
}
void OnPing(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  lcm_publish(static_cast<lcm_t*>(user), "PONG", rbuf->data, rbuf->data_size);
}

LcmFigures MeasureLcm(int rounds, double rate) {
  LcmFigures f;
  int pipe_fd[2];
  if (::pipe(pipe_fd) != 0) {
    f.note = "no pipe";
    return f;
  }
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(pipe_fd[0]);
    std::string line = "error";
    if (::unshare(CLONE_NEWNET) == 0 &&
        std::system("ip link set lo up && ip route add 224.0.0.0/4 dev lo") == 0) {
      const char* url = "udpm://239.255.76.67:7667?ttl=0";
      lcm_t* ping = lcm_create(url);
      lcm_t* pong = lcm_create(url);
      if (ping != nullptr && pong != nullptr) {
        bool got = false;
        lcm_subscribe(ping, "PONG", OnPong, &got);
        lcm_subscribe(pong, "PING", OnPing, pong);
        std::atomic<bool> stop{false};
        std::thread echo([&] {
          const int fd = lcm_get_fileno(pong);
          while (!stop) {
            pollfd p{fd, POLLIN, 0};
            if (::poll(&p, 1, 50) > 0)
              lcm_handle(pong);
          }
        });
        RawEcho raw;
        Socket client;
        std::vector<std::uint8_t> buffer(65536);
        std::vector<std::uint8_t> payload(24, 1);
        std::vector<double> raw_us;
        std::vector<double> lcm_us;
        std::size_t raw_lost = 0;
        std::size_t lcm_lost = 0;
        const int fd = lcm_get_fileno(ping);
        Clock::time_point next = Clock::now();
        for (int r = 0; r < 2 * rounds + 200; ++r) {
          Pace(next, rate);
          const bool measure = r >= 200;
          if (r % 2 == 0) {
            const auto t0 = Clock::now();
            client.SendTo(raw.port(), payload);
            const bool ok = client.Receive(buffer, 100) > 0;
            if (measure)
              ok ? raw_us.push_back(Us(Clock::now() - t0)) : static_cast<void>(++raw_lost);
          } else {
            got = false;
            const auto t0 = Clock::now();
            lcm_publish(ping, "PING", payload.data(), static_cast<unsigned>(payload.size()));
            const auto until = t0 + std::chrono::milliseconds(100);
            while (!got && Clock::now() < until) {
              pollfd p{fd, POLLIN, 0};
              if (::poll(&p, 1, 100) > 0)
                lcm_handle(ping);
            }
            if (measure)
              got ? lcm_us.push_back(Us(Clock::now() - t0)) : static_cast<void>(++lcm_lost);
          }
        }
        stop = true;
        echo.join();
        const Quantiles a = Summarise(raw_us, raw_lost);
        const Quantiles b = Summarise(lcm_us, lcm_lost);
        std::ostringstream o;
        o << a.p50 << ' ' << a.p99 << ' ' << a.max << ' ' << a.lost << ' ' << b.p50 << ' ' << b.p99
          << ' ' << b.max << ' ' << b.lost;
        line = o.str();
      }
      if (ping != nullptr)
        lcm_destroy(ping);
      if (pong != nullptr)
        lcm_destroy(pong);
    }
    (void)!::write(pipe_fd[1], line.data(), line.size());
    ::close(pipe_fd[1]);
    std::_Exit(0);
  }
  ::close(pipe_fd[1]);
  std::string text;
  char chunk[256];
  ssize_t n = 0;
  while ((n = ::read(pipe_fd[0], chunk, sizeof chunk)) > 0)
    text.append(chunk, static_cast<std::size_t>(n));
  ::close(pipe_fd[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  std::istringstream in(text);
  if (!(in >> f.raw.p50 >> f.raw.p99 >> f.raw.max >> f.raw.lost >> f.lcm.p50 >> f.lcm.p99 >>
        f.lcm.max >> f.lcm.lost)) {
    f.note = "LCM echo not measured: its network namespace could not be made (needs root)";
  }
  return f;
}
#endif

int Latency(const std::string& ratemd, const std::string& kind, int rounds, double rate, int cells,
            int dim, bool lcm, const fs::path& log) {
  Inputs inputs(kind, cells, dim);
  Daemon daemon(ratemd, inputs.DaemonFlags(), log);
  Probe probe(daemon);
  if (!probe.Join()) {
    std::fprintf(stderr, "wire_probe: the daemon did not answer (log: %s)\n", log.c_str());
    return 1;
  }
  WarmUp(probe, inputs, daemon);
  PrintStatus(probe, "after warm-up");
  RawEcho echo;
  RawEcho echo_process(true);
  std::vector<std::uint8_t> buffer(65536);
  // Each round one path, in turn: the echo thread, the echo process, ratemd.
  std::vector<double> us[3];
  std::size_t lost[3] = {0, 0, 0};
  Clock::time_point next = Clock::now();
  for (int r = 0; r < 3 * rounds; ++r) {
    Pace(next, rate);
    probe.KeepAlive();
    const std::vector<std::uint8_t> bytes = inputs.Next(probe);
    const int path = r % 3;
    const auto t0 = Clock::now();
    bool ok = false;
    if (path < 2) {
      probe.sensor().SendTo(path == 0 ? echo.port() : echo_process.port(), bytes);
      ok = probe.sensor().Receive(buffer, 100) > 0;
    } else {
      probe.sensor().SendTo(daemon.input(), bytes);
      ok = probe.AwaitActivation(100);
    }
    if (ok)
      us[path].push_back(Us(Clock::now() - t0));
    else
      ++lost[path];
  }
  PrintStatus(probe, "at the end");
  const Quantiles a = Summarise(us[0], lost[0]);
  const Quantiles p = Summarise(us[1], lost[1]);
  const Quantiles b = Summarise(us[2], lost[2]);
  const std::string what = kind == "sample" ? "sample of " + std::to_string(dim) + " values, " +
                                                  std::to_string(cells) + " cells"
                                            : std::string("event");
  std::printf("| raw UDP echo (thread) | %.0f | %.0f | %.0f | %zu | 1 | 1 |\n", a.p50, a.p99, a.max,
              a.lost);
  std::printf("| raw UDP echo (process) | %.0f | %.0f | %.0f | %zu | %.2f | %.2f |\n", p.p50, p.p99,
              p.max, p.lost, p.p50 / a.p50, p.p99 / a.p99);
  std::printf("| ratemd: %s in -> activation out | %.0f | %.0f | %.0f | %zu | %.2f | %.2f |\n",
              what.c_str(), b.p50, b.p99, b.max, b.lost, b.p50 / a.p50, b.p99 / a.p99);
  std::printf("| ratemd against the echo process | | | | | %.2f | %.2f |\n", b.p50 / p.p50,
              b.p99 / p.p99);
#ifdef RATEM_HAVE_LCM
  if (lcm) {
    const LcmFigures f = MeasureLcm(rounds, rate);
    if (f.note.empty()) {
      std::printf(
          "| LCM echo (own namespace; raw echo there %.0f / %.0f us) | %.0f | %.0f | %.0f | "
          "%zu | %.2f | %.2f |\n",
          f.raw.p50, f.raw.p99, f.lcm.p50, f.lcm.p99, f.lcm.max, f.lcm.lost, f.lcm.p50 / f.raw.p50,
          f.lcm.p99 / f.raw.p99);
    } else {
      std::printf("| LCM echo | %s | | | | | |\n", f.note.c_str());
    }
  }
#else
  if (lcm)
    std::printf("| LCM echo | not built: liblcm-dev was not found | | | | | |\n");
#endif
  return 0;
}

// Sends `count` datagrams at `rate` to `port` and counts what comes back to
// the sender socket (`is_answer`), until 0.5 s after the last.
template <typename IsAnswer>
double Returned(const Socket& from, int port, const std::vector<std::vector<std::uint8_t>>& bytes,
                double rate, const Socket& answers, IsAnswer is_answer) {
  std::atomic<bool> done{false};
  std::size_t back = 0;
  std::thread receiver([&] {
    std::vector<std::uint8_t> buffer(65536);
    Clock::time_point quiet{};
    for (;;) {
      const ssize_t n = answers.Receive(buffer, 20);
      if (n > 0) {
        if (is_answer(buffer.data(), static_cast<std::size_t>(n)))
          ++back;
        continue;
      }
      if (done && quiet == Clock::time_point{})
        quiet = Clock::now();
      if (done && Clock::now() - quiet > std::chrono::milliseconds(500))
        return;
    }
  });
  // Sent in bursts of 1 ms worth.
  const auto start = Clock::now();
  const std::size_t per_ms = std::max<std::size_t>(1, static_cast<std::size_t>(rate / 1000.0));
  for (std::size_t k = 0; k < bytes.size(); ++k) {
    if (k % per_ms == 0) {
      std::this_thread::sleep_until(
          start + std::chrono::duration_cast<Clock::duration>(
                      std::chrono::duration<double>(static_cast<double>(k) / rate)));
    }
    from.SendTo(port, bytes[k]);
  }
  done = true;
  receiver.join();
  return static_cast<double>(back) / static_cast<double>(bytes.size());
}

int Throughput(const std::string& ratemd, const std::vector<double>& rates, double seconds,
               const fs::path& log) {
  Inputs inputs("event", 0, 0);
  Daemon daemon(ratemd, {}, log);
  Probe probe(daemon);
  if (!probe.Join()) {
    std::fprintf(stderr, "wire_probe: the daemon did not answer (log: %s)\n", log.c_str());
    return 1;
  }
  WarmUp(probe, inputs, daemon);
  RawEcho echo;
  std::atomic<bool> stop{false};
  std::thread keep([&] {
    while (!stop) {
      probe.KeepAlive();
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  double echo_lossless = 0.0;
  double ratemd_lossless = 0.0;
  for (const double rate : rates) {
    const auto n = static_cast<std::size_t>(rate * seconds);
    std::vector<std::vector<std::uint8_t>> bytes;
    bytes.reserve(n);
    for (std::size_t k = 0; k < n; ++k)
      bytes.push_back(inputs.Next(probe));
    const double raw = Returned(probe.sensor(), echo.port(), bytes, rate, probe.sensor(),
                                [](const std::uint8_t*, std::size_t) { return true; });
    const double got =
        Returned(probe.sensor(), daemon.input(), bytes, rate, probe.peer(),
                 [](const std::uint8_t* d, std::size_t m) { return Probe::IsActivation(d, m); });
    if (raw >= 0.999)
      echo_lossless = rate;
    if (got >= 0.999)
      ratemd_lossless = rate;
    std::printf("| %.0f | %.1f %% | %.1f %% |\n", rate, 100.0 * raw, 100.0 * got);
    std::fflush(stdout);
  }
  stop = true;
  keep.join();
  PrintStatus(probe, "at the end");
  std::printf(
      "\nlossless (>= 99.9 %% back): raw echo up to %.0f/s, ratemd up to %.0f/s: "
      "ratemd / raw echo = %.2f\n",
      echo_lossless, ratemd_lossless, echo_lossless > 0 ? ratemd_lossless / echo_lossless : 0.0);
  return 0;
}

// A garbage flood of the sensor port (random bytes at `flood_rate`) against
// the other ports: a peer's Hello (answered with a Hello) and a status request
// (answered with a reply), each `rounds` times at 200/s, quiet and then under
// the flood. The figures: their p99 under the flood over the quiet p99.
int Flood(const std::string& ratemd, double flood_rate, int rounds, const fs::path& log) {
  Daemon daemon(ratemd, {"--status.rate_hz=1000"}, log);
  Probe probe(daemon);
  if (!probe.Join()) {
    std::fprintf(stderr, "wire_probe: the daemon did not answer (log: %s)\n", log.c_str());
    return 1;
  }
  Socket status;
  std::vector<std::uint8_t> buffer(65536);
  const std::vector<std::uint8_t> request = ratem::net::EncodeStatusRequest("probe", 1, 7);
  std::uint64_t peer_instance = ratem::net::NewInstance();
  std::uint64_t peer_sequence = 0;
  Socket hello_socket;
  const auto measure = [&](std::vector<double>& hello_us, std::vector<double>& status_us,
                           std::size_t& lost) {
    Clock::time_point next = Clock::now();
    for (int r = 0; r < 2 * rounds; ++r) {
      Pace(next, 200.0);
      probe.KeepAlive();
      if (r % 2 == 0) {
        ratem::wire::Envelope e = MakeEnvelope("prober", peer_instance, ++peer_sequence);
        e.mutable_hello()->set_listen("127.0.0.1:" + std::to_string(hello_socket.port()));
        const std::vector<std::uint8_t> bytes = ratem::net::EncodeHello(e);
        const auto t0 = Clock::now();
        hello_socket.SendTo(daemon.peer(), bytes);
        bool ok = false;
        while (!ok) {
          const ssize_t n = hello_socket.Receive(buffer, 200);
          if (n <= 0)
            break;
          const ratem::net::Decoded d = Decode(buffer.data(), static_cast<std::size_t>(n));
          ok = d.ok() && d.envelope.has_hello();
        }
        ok ? hello_us.push_back(Us(Clock::now() - t0)) : static_cast<void>(++lost);
      } else {
        const auto t0 = Clock::now();
        status.SendTo(daemon.status(), request);
        const bool ok = status.Receive(buffer, 200) > 0;
        ok ? status_us.push_back(Us(Clock::now() - t0)) : static_cast<void>(++lost);
      }
    }
  };
  std::vector<double> quiet_hello;
  std::vector<double> quiet_status;
  std::size_t quiet_lost = 0;
  measure(quiet_hello, quiet_status, quiet_lost);
  PrintStatus(probe, "quiet");

  std::atomic<bool> stop{false};
  std::atomic<std::uint64_t> flooded{0};
  std::thread flooder([&] {
    Socket s;
    std::mt19937 random(5);
    std::vector<std::vector<std::uint8_t>> garbage(256, std::vector<std::uint8_t>(64));
    for (auto& g : garbage)
      for (auto& b : g)
        b = static_cast<std::uint8_t>(random());
    const auto start = Clock::now();
    std::uint64_t k = 0;
    while (!stop) {
      // In bursts of 1 ms worth, on schedule.
      std::this_thread::sleep_until(
          start + std::chrono::duration_cast<Clock::duration>(
                      std::chrono::duration<double>(static_cast<double>(k) / flood_rate)));
      const auto burst = static_cast<std::uint64_t>(std::max(1.0, flood_rate / 1000.0));
      for (std::uint64_t b = 0; b < burst; ++b, ++k)
        s.SendTo(daemon.input(), garbage[k % garbage.size()]);
    }
    flooded = k;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto flood_start = Clock::now();
  std::vector<double> flood_hello;
  std::vector<double> flood_status;
  std::size_t flood_lost = 0;
  measure(flood_hello, flood_status, flood_lost);
  const double flood_seconds =
      std::chrono::duration<double>(Clock::now() - flood_start).count() + 0.3;
  stop = true;
  flooder.join();
  PrintStatus(probe, "after the flood");
  const Quantiles qh = Summarise(quiet_hello, 0);
  const Quantiles qs = Summarise(quiet_status, 0);
  const Quantiles fh = Summarise(flood_hello, 0);
  const Quantiles fs_ = Summarise(flood_status, 0);
  std::printf("| peer port: Hello -> Hello | %.0f | %.0f | %.0f | %.0f | %.2f |\n", qh.p50, qh.p99,
              fh.p50, fh.p99, fh.p99 / qh.p99);
  std::printf("| status port: request -> reply | %.0f | %.0f | %.0f | %.0f | %.2f |\n", qs.p50,
              qs.p99, fs_.p50, fs_.p99, fs_.p99 / qs.p99);
  std::printf(
      "\nflood: %.0f garbage datagrams/s sent for %.1f s; lost answers quiet %zu, under "
      "the flood %zu\n",
      static_cast<double>(flooded.load()) / flood_seconds, flood_seconds, quiet_lost, flood_lost);
  return 0;
}

// The timing jitter a daemon sees (docs/design.md E13): a sender thread sends
// one datagram every `interval_ms` (as ratem-feed paces its events) to a
// UdpTransport whose loop stalls for `stall_ms` every 300 ms (as a loaded
// daemon's loop does). The deviation of each interval from the nominal one,
// as a share of it: dated by the kernel (what ratemd uses now) and dated when
// the handler ran (what it used before).
int Jitter(double interval_ms, int count, double stall_ms) {
  boost::asio::io_context io;
  ratem::net::SteadyClock clock;
  ratem::net::UdpTransport t(io, clock, {32, 2048});
  t.Bind(ratem::net::Endpoint{*ratem::net::MakeAddress("127.0.0.1"), 0}, "jitter");
  std::vector<double> kernel;
  std::vector<double> handled;
  t.Receive([&](const ratem::net::Datagram& d) {
    kernel.push_back(d.arrival);
    handled.push_back(clock.Now());
  });
  boost::asio::steady_timer stall(io);
  std::function<void()> arm = [&] {
    stall.expires_after(std::chrono::milliseconds(300));
    stall.async_wait([&](const boost::system::error_code& ec) {
      if (ec)
        return;
      std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(stall_ms));
      arm();
    });
  };
  if (stall_ms > 0)
    arm();
  const int port = t.local().port;
  std::thread sender([&] {
    Socket s;
    const std::uint8_t b[8] = {};
    const auto start = Clock::now();
    for (int k = 0; k < count; ++k) {
      std::this_thread::sleep_until(
          start + std::chrono::duration_cast<Clock::duration>(
                      std::chrono::duration<double, std::milli>(interval_ms * k)));
      s.SendTo(port, b, sizeof b);
    }
  });
  while (kernel.size() < static_cast<std::size_t>(count)) {
    io.run_for(std::chrono::milliseconds(50));
    io.restart();
  }
  sender.join();
  const auto deviations = [&](const std::vector<double>& times) {
    std::vector<double> d;
    for (std::size_t k = 1; k < times.size(); ++k)
      d.push_back(std::abs((times[k] - times[k - 1]) * 1e3 - interval_ms) / interval_ms);
    std::sort(d.begin(), d.end());
    return d;
  };
  const auto row = [&](const char* what, const std::vector<double>& d) {
    const auto at = [&](double f) {
      return d[std::min(d.size() - 1, static_cast<std::size_t>(f * static_cast<double>(d.size())))];
    };
    std::printf("| %s | %.4f | %.4f | %.4f | %.4f |\n", what, at(0.5), at(0.99), at(0.999),
                d.back());
  };
  row("dated by the kernel (SO_TIMESTAMPNS)", deviations(kernel));
  row("dated when the handler ran", deviations(handled));
  std::printf(
      "\nkernel stamps: %llu, fallback: %llu; %d intervals of %.0f ms, loop stalled %.0f ms "
      "every 300 ms\n",
      static_cast<unsigned long long>(t.stamps().kernel),
      static_cast<unsigned long long>(t.stamps().fallback), count - 1, interval_ms, stall_ms);
  return 0;
}

// The session layer's costs, each against the shared-key MAC of
// the same run: per datagram, Encode with the key then Decode with it (HMAC-
// SHA-512-256, crypto_auth) against Encode without a key, net::Sessions'
// seal (Send on a confirmed session) and open (Receive) and Decode of what it
// delivers; a whole handshake; and what refusing Inits costs a responder
// against what making one costs an attacker. Encode and Decode are the
// allocation-free forms the daemon's hot path calls (EncodeInto,
// DecodeInto). Pure: no sockets, virtual time; every figure is the thread's
// CPU time, the median over `repetitions` of the mean over many iterations,
// and each ratio is taken within a repetition.
using ratem::net::Endpoint;
using ratem::net::Sessions;

ratem::net::Identity NewIdentity(const std::string& name) {
  ratem::net::Identity id;
  id.name = name;
  crypto_sign_keypair(id.public_key.data(), id.secret.data());
  return id;
}

// What a side emitted last, and how many it emitted.
struct Emitted {
  Endpoint to;
  std::vector<std::uint8_t> bytes;
  std::uint64_t count = 0;
};

Sessions::Emit Capture(Emitted& out) {
  return [&out](const Endpoint& to, std::span<const std::uint8_t> b) {
    out.to = to;
    out.bytes.assign(b.begin(), b.end());
    ++out.count;
  };
}

// The identities of every SessionPair: an attacker holds the initiator's.
const ratem::net::Identity& InitiatorIdentity() {
  static const ratem::net::Identity id = NewIdentity("laser");
  return id;
}
const ratem::net::Identity& ResponderIdentity() {
  static const ratem::net::Identity id = NewIdentity("bench");
  return id;
}

// An initiator ("laser") and a responder ("bench") that accept each other,
// on addresses of their own; each with its virtual time and wall clock.
class SessionPair {
 public:
  explicit SessionPair(const ratem::net::SessionOptions& options = {})
      : initiator_id_(InitiatorIdentity()), responder_id_(ResponderIdentity()) {
    for (Emitted* e : {&from_initiator, &from_responder})
      e->bytes.reserve(1500);
    initiator = std::make_unique<Sessions>(
        initiator_id_, std::vector<ratem::net::PublicIdentity>{{"bench", responder_id_.public_key}},
        options, Capture(from_initiator));
    responder = std::make_unique<Sessions>(
        responder_id_, std::vector<ratem::net::PublicIdentity>{{"laser", initiator_id_.public_key}},
        options, Capture(from_responder));
  }
  // A handshake, and a first datagram each way: the session confirmed.
  void Connect() {
    const std::uint8_t hello[1] = {1};
    initiator->Send(responder_at, hello, initiator_now, initiator_wall);
    responder->Receive(initiator_at, from_initiator.bytes, responder_now, responder_wall, {});
    initiator->Receive(responder_at, from_responder.bytes, initiator_now, initiator_wall, {});
    responder->Receive(initiator_at, from_initiator.bytes, responder_now, responder_wall, {});
    if (!initiator->HasSession(responder_at, initiator_now) ||
        !responder->HasSession(initiator_at, responder_now))
      throw std::runtime_error("sessions: the handshake did not complete");
  }
  // A fresh Init of the initiator's (its clock moved on, so that the
  // responder takes it as new).
  const std::vector<std::uint8_t>& NextInit() {
    initiator_now += 1.0;
    initiator_wall += 1e-3;
    const std::uint64_t before = from_initiator.count;
    const std::uint8_t hello[1] = {1};
    initiator->Send(responder_at, hello, initiator_now, initiator_wall);
    if (from_initiator.count != before + 1 || from_initiator.bytes.size() != ratem::net::kInitBytes)
      throw std::runtime_error("sessions: no Init");
    return from_initiator.bytes;
  }

  const Endpoint initiator_at{ratem::net::Address::V4({127, 0, 0, 1}), 7500};
  const Endpoint responder_at{ratem::net::Address::V4({127, 0, 0, 2}), 7500};
  Emitted from_initiator, from_responder;
  std::unique_ptr<Sessions> initiator, responder;
  ratem::Time initiator_now = 1.0, responder_now = 1.0;
  double initiator_wall = 1.8e9, responder_wall = 1.8e9;

 private:
  ratem::net::Identity initiator_id_, responder_id_;
};

// A forged source address per k (65 536 of them).
Endpoint Forged(std::uint32_t k) {
  return {ratem::net::Address::V4(
              {10, 3, static_cast<std::uint8_t>(k >> 8), static_cast<std::uint8_t>(k)}),
          static_cast<std::uint16_t>(20000 + k % 1000)};
}

// This thread's CPU time in ns: what a figure costs, without the time other
// processes of the shared machine took the core.
double CpuNs() {
  timespec t{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e9 * static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_nsec);
}

template <typename F>
double NsPer(int n, F&& f) {
  const double t0 = CpuNs();
  for (int i = 0; i < n; ++i)
    f(i);
  return (CpuNs() - t0) / n;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// "median (min-max)" of a ratio over the repetitions.
std::string Spread(const std::vector<double>& v, const char* format = "%.2f") {
  const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  char a[32], b[32], c[32];
  std::snprintf(a, sizeof a, format, Median(v));
  std::snprintf(b, sizeof b, format, *lo);
  std::snprintf(c, sizeof c, format, *hi);
  return std::string(a) + " (" + b + "-" + c + ")";
}

int SessionCosts(int repetitions, int iterations) {
  if (sodium_init() < 0)
    throw std::runtime_error("libsodium cannot be initialised");
  ratem::net::Key key;
  for (std::size_t i = 0; i < key.bytes.size(); ++i)
    key.bytes[i] = static_cast<std::uint8_t>(i * 7 + 1);
  // The envelopes of the real sizes, as the daemon and its sensors send them.
  struct Kind {
    const char* name;
    ratem::wire::Envelope envelope;
  };
  std::vector<Kind> kinds;
  const std::uint64_t instance = ratem::net::NewInstance();
  {
    ratem::wire::Envelope e = MakeEnvelope("laser", instance, 123456);
    e.set_receiver("sonar");
    e.mutable_heartbeat()->set_listen("192.168.10.21:7500");
    kinds.push_back({"heartbeat", e});
  }
  {
    ratem::wire::Envelope e = MakeEnvelope("laser", instance, 123457);
    e.set_receiver("sonar");
    auto* a = e.mutable_activation();
    a->set_receptor(1234);
    a->set_activity(0.87);
    a->set_map_id(0x5eed1234abcdULL);
    kinds.push_back({"activation", e});
  }
  for (const int n : {180, 315}) {
    ratem::wire::Envelope e = MakeEnvelope("lidar", instance, 123458);
    auto* s = e.mutable_sensor_sample();
    for (int i = 0; i < n; ++i)
      s->add_values(0.5f + 0.013f * static_cast<float>(i % 300));
    s->set_t_s(1234.5);
    kinds.push_back(
        {n == 180 ? "sample, 180 values" : "sample, 315 values (the most a datagram holds)", e});
  }
  const std::size_t heartbeat = 0;

  // (1), (2): one session kept for every repetition, its counters from 1.
  SessionPair hot;
  hot.Connect();
  std::vector<std::uint8_t> bytes;
  bytes.reserve(1500);
  ratem::wire::Envelope decoded;
  std::uint64_t delivered = 0;
  const Sessions::Deliver open_and_decode = [&](const Sessions::Opened& o) {
    if (ratem::net::DecodeInto(o.plaintext.data(), o.plaintext.size(), nullptr, decoded) !=
        ratem::net::DecodeError::kNone)
      throw std::runtime_error("sessions: an opened datagram does not decode");
    ++delivered;
  };
  // (3): handshakes, each from nothing (both sides drop the last).
  SessionPair shaking;
  // (4): an attacker that holds an accepted key, and responders in the states
  // each figure needs.
  SessionPair attacker;
  // An Init of a key the responder does not take (the name is one it does).
  Emitted intruder_out;
  Sessions intruder(NewIdentity("laser"),
                    {{ResponderIdentity().name, ResponderIdentity().public_key}}, {},
                    Capture(intruder_out));
  {
    const std::uint8_t hello[1] = {1};
    intruder.Send(attacker.responder_at, hello, 1.0, 1.8e9);
  }
  const std::vector<std::uint8_t> intruder_init = intruder_out.bytes;

  std::vector<std::vector<double>> mac(kinds.size()), sealed(kinds.size()), ratio(kinds.size());
  std::vector<double> handshake, handshake_i, handshake_r, handshake_ratio, handshake_i_ratio,
      handshake_r_ratio;
  std::vector<double> sign, cookie, source_limited, budget_limited, replayed, unknown_key;
  std::vector<double> sign_ratio, cookie_ratio, source_ratio, budget_ratio, replayed_ratio,
      unknown_key_ratio;
  std::vector<double> sign_over_cookie, sign_over_budget, sign_over_source;
  std::size_t sizes[4][3] = {};

  // Repetition 0 warms up and is not counted.
  for (int rep = 0; rep <= repetitions; ++rep) {
    if (rep == 1) {
      for (auto* v : {&handshake,
                      &handshake_i,
                      &handshake_r,
                      &handshake_ratio,
                      &handshake_i_ratio,
                      &handshake_r_ratio,
                      &sign,
                      &cookie,
                      &source_limited,
                      &budget_limited,
                      &replayed,
                      &unknown_key,
                      &sign_ratio,
                      &cookie_ratio,
                      &source_ratio,
                      &budget_ratio,
                      &replayed_ratio,
                      &unknown_key_ratio,
                      &sign_over_cookie,
                      &sign_over_budget,
                      &sign_over_source})
        v->clear();
      for (auto* v : {&mac, &sealed, &ratio})
        for (std::vector<double>& w : *v)
          w.clear();
    }
    // (1) and (2) per kind, in 10 alternating slices each.
    for (std::size_t k = 0; k < kinds.size(); ++k) {
      ratem::wire::Envelope& e = kinds[k].envelope;
      const int slice = iterations / 10;
      double m = 0.0, s = 0.0;
      const std::uint64_t before = delivered;
      for (int part = 0; part < 10; ++part) {
        m += NsPer(slice,
                   [&](int) {
                     ratem::net::EncodeInto(e, &key, bytes);
                     if (ratem::net::DecodeInto(bytes.data(), bytes.size(), &key, decoded) !=
                         ratem::net::DecodeError::kNone)
                       throw std::runtime_error("sessions: a MAC'd datagram does not decode");
                   }) /
             10;
        sizes[k][0] = bytes.size();
        s += NsPer(slice,
                   [&](int) {
                     ratem::net::EncodeInto(e, nullptr, bytes);
                     hot.initiator->Send(hot.responder_at, bytes, hot.initiator_now,
                                         hot.initiator_wall);
                     hot.responder->Receive(hot.initiator_at, hot.from_initiator.bytes,
                                            hot.responder_now, hot.responder_wall, open_and_decode);
                   }) /
             10;
      }
      if (delivered != before + 10 * static_cast<std::uint64_t>(slice))
        throw std::runtime_error("sessions: a sealed datagram was not delivered");
      sizes[k][1] = bytes.size();
      sizes[k][2] = hot.from_initiator.bytes.size();
      mac[k].push_back(m);
      sealed[k].push_back(s);
      ratio[k].push_back(s / m);
    }
    const double base = mac[heartbeat].back();

    // (3) A whole handshake: the Init made, answered, the Response taken and
    // the first datagram (the heartbeat) sealed, opened and decoded.
    {
      ratem::wire::Envelope& e = kinds[heartbeat].envelope;
      ratem::net::EncodeInto(e, nullptr, bytes);
      const int n = std::max(20, iterations / 100);
      double ns_i = 0.0, ns_r = 0.0;
      const std::uint64_t before = delivered;
      const double total = NsPer(n, [&](int) {
        SessionPair& p = shaking;
        p.initiator->Drop(p.responder_at);
        p.responder->Drop(p.initiator_at);
        p.initiator_now += 1.0;
        p.responder_now += 1.0;
        p.initiator_wall += 1.0;
        p.responder_wall += 1.0;
        const double t0 = CpuNs();
        p.initiator->Send(p.responder_at, bytes, p.initiator_now, p.initiator_wall);
        const double t1 = CpuNs();
        p.responder->Receive(p.initiator_at, p.from_initiator.bytes, p.responder_now,
                             p.responder_wall, open_and_decode);
        const double t2 = CpuNs();
        p.initiator->Receive(p.responder_at, p.from_responder.bytes, p.initiator_now,
                             p.initiator_wall, {});
        const double t3 = CpuNs();
        p.responder->Receive(p.initiator_at, p.from_initiator.bytes, p.responder_now,
                             p.responder_wall, open_and_decode);
        const double t4 = CpuNs();
        ns_i += (t1 - t0) + (t3 - t2);
        ns_r += (t2 - t1) + (t4 - t3);
      });
      if (delivered != before + static_cast<std::uint64_t>(n))
        throw std::runtime_error("sessions: a handshake did not deliver its datagram");
      handshake.push_back(total);
      handshake_i.push_back(ns_i / n);
      handshake_r.push_back(ns_r / n);
      handshake_ratio.push_back(total / base);
      handshake_i_ratio.push_back(ns_i / n / base);
      handshake_r_ratio.push_back(ns_r / n / base);
    }

    // (4) The attacker's cost of one Init: a fresh one each time (an index,
    // an X25519 key, an Ed25519 signature).
    const int n_sign = std::max(20, iterations / 20);
    const double s = NsPer(n_sign, [&](int) { attacker.NextInit(); });
    sign.push_back(s);
    sign_ratio.push_back(s / base);
    const std::vector<std::uint8_t> init = attacker.from_initiator.bytes;
    // A forger's flood: copies of one Init under another time each (bytes
    // 72..79), which costs it nothing, since the time is checked before the
    // signature. A copy under a time already taken would be refused first.
    std::vector<std::uint8_t> flood = init;
    std::uint64_t flood_time = InitTime(init);
    // From the newest Init the attacker made (a responder took its time).
    const auto restart_flood = [&] {
      flood = attacker.from_initiator.bytes;
      flood_time = InitTime(flood);
    };
    const auto next_flood = [&]() -> const std::vector<std::uint8_t>& {
      SetInitTime(flood, ++flood_time);
      return flood;
    };

    // A responder under load: 26 Inits checked at one instant (5 per
    // source), so that fewer than half of its 50 tokens are left; every
    // further Init without a cookie gets a Cookie, at the cost of the
    // cookie's MACs.
    const auto under_load = [&](SessionPair& r) {
      for (int j = 0; j < 26; ++j)
        r.responder->Receive(Forged(60000 + j / 5), attacker.NextInit(), r.responder_now,
                             r.responder_wall, {});
      if (r.responder->counters().handshakes_answered != 26)
        throw std::runtime_error("sessions: the responder did not answer 26 Inits");
    };
    {
      SessionPair r;
      under_load(r);
      restart_flood();
      const std::uint64_t before = r.responder->counters().cookies_sent;
      const double c = NsPer(iterations, [&](int i) {
        r.responder->Receive(Forged(static_cast<std::uint32_t>(i)), next_flood(), r.responder_now,
                             r.responder_wall, {});
      });
      if (r.responder->counters().cookies_sent != before + static_cast<std::uint64_t>(iterations))
        throw std::runtime_error("sessions: a flood Init under load got no cookie");
      cookie.push_back(c);
      cookie_ratio.push_back(c / base);
      sign_over_cookie.push_back(s / c);
    }
    // Not under load, one source over its 5/s: dropped before any check.
    {
      SessionPair r;
      const Endpoint from = Forged(1);
      for (int j = 0; j < 5; ++j)
        r.responder->Receive(from, attacker.NextInit(), r.responder_now, r.responder_wall, {});
      restart_flood();
      const std::uint64_t before = r.responder->counters().handshakes_limited;
      const double l = NsPer(iterations, [&](int) {
        r.responder->Receive(from, next_flood(), r.responder_now, r.responder_wall, {});
      });
      if (r.responder->counters().handshakes_limited !=
              before + static_cast<std::uint64_t>(iterations) ||
          r.responder->counters().cookies_sent != 0)
        throw std::runtime_error("sessions: Inits over the source rate were not dropped");
      source_limited.push_back(l);
      source_ratio.push_back(l / base);
      sign_over_source.push_back(s / l);
    }
    // Under load with the cookie of its source, but with the budget spent
    // (the other 24 tokens spent by Inits with their cookies): dropped after
    // the cookie's MACs.
    {
      SessionPair r;
      under_load(r);
      // The attacker takes each cookie as the protocol says: its next Init
      // carries the cookie's MAC (for 120 s).
      const auto with_cookie = [&](const Endpoint& from) -> const std::vector<std::uint8_t>& {
        const std::uint64_t cookies = r.responder->counters().cookies_sent;
        r.responder->Receive(from, attacker.NextInit(), r.responder_now, r.responder_wall, {});
        if (r.responder->counters().cookies_sent != cookies + 1)
          throw std::runtime_error("sessions: no cookie under load");
        attacker.initiator->Receive(attacker.responder_at, r.from_responder.bytes,
                                    attacker.initiator_now, attacker.initiator_wall, {});
        return attacker.NextInit();
      };
      for (std::uint32_t j = 0; r.responder->counters().handshakes_answered < 50; ++j) {
        if (j > 200)
          throw std::runtime_error("sessions: the budget was not spent");
        const Endpoint from = Forged(61000 + j);
        r.responder->Receive(from, with_cookie(from), r.responder_now, r.responder_wall, {});
      }
      const Endpoint from = Forged(62000);
      std::vector<std::uint8_t> last = with_cookie(from);
      // Each copy under a fresh time, with the cookie's MAC made again (a
      // BLAKE2b: what an attacker holding the cookie pays).
      const std::vector<std::uint8_t> cookie_reply = r.from_responder.bytes;
      std::uint64_t t = InitTime(last);
      const auto next_with_cookie = [&]() -> const std::vector<std::uint8_t>& {
        SetInitTime(last, ++t);
        crypto_generichash(last.data() + 178, 16, last.data(), 178, cookie_reply.data() + 8, 16);
        return last;
      };
      const auto& c = r.responder->counters();
      const std::uint64_t limited = c.handshakes_limited, answered = c.handshakes_answered,
                          cookies = c.cookies_sent;
      const double b = NsPer(iterations, [&](int) {
        r.responder->Receive(from, next_with_cookie(), r.responder_now, r.responder_wall, {});
      });
      if (c.handshakes_limited != limited + static_cast<std::uint64_t>(iterations) ||
          c.handshakes_answered != answered || c.cookies_sent != cookies)
        throw std::runtime_error("sessions: Inits with a cookie over the budget were not dropped");
      budget_limited.push_back(b);
      budget_ratio.push_back(b / base);
      sign_over_budget.push_back(s / b);
    }
    // Not under load, an Init of a key it does not take, from anywhere:
    // refused before any signature check.
    {
      SessionPair r;
      const std::uint64_t refused = r.responder->counters().handshakes_refused;
      const double u = NsPer(iterations, [&](int i) {
        r.responder->Receive(Forged(static_cast<std::uint32_t>(i)), intruder_init, r.responder_now,
                             r.responder_wall, {});
      });
      if (r.responder->counters().handshakes_refused !=
          refused + static_cast<std::uint64_t>(iterations))
        throw std::runtime_error("sessions: Inits of a key not taken were not refused");
      unknown_key.push_back(u);
      unknown_key_ratio.push_back(u / base);
    }
    // A replay of an Init already taken (one source at 5/s): refused for its
    // time, before the limits and the signature.
    {
      SessionPair r;
      const Endpoint from = Forged(2);
      const std::vector<std::uint8_t> taken = attacker.NextInit();
      r.responder->Receive(from, taken, r.responder_now, r.responder_wall, {});
      const std::uint64_t refused = r.responder->counters().handshakes_refused;
      const int n = std::max(20, iterations / 20);
      const double p = NsPer(n, [&](int) {
        r.responder_now += 0.2;
        r.responder->Receive(from, taken, r.responder_now, r.responder_wall, {});
      });
      if (r.responder->counters().handshakes_refused != refused + static_cast<std::uint64_t>(n))
        throw std::runtime_error("sessions: replayed Inits were not refused");
      replayed.push_back(p);
      replayed_ratio.push_back(p / base);
    }
  }

  std::printf(
      "| datagram | bytes: MAC'd / plain / sealed | MAC ns | session ns | session / MAC |\n");
  std::printf("|---|---|---|---|---|\n");
  for (std::size_t k = 0; k < kinds.size(); ++k)
    std::printf("| %s | %zu / %zu / %zu | %.0f | %.0f | %s |\n", kinds[k].name, sizes[k][0],
                sizes[k][1], sizes[k][2], Median(mac[k]), Median(sealed[k]),
                Spread(ratio[k]).c_str());
  std::printf("\n");
  std::printf("| what | us | / one MAC'd heartbeat |\n");
  std::printf("|---|---|---|\n");
  std::printf(
      "| a whole handshake: Init made, answered, Response taken, first datagram sealed and "
      "opened | %.1f | %s |\n",
      Median(handshake) / 1e3, Spread(handshake_ratio, "%.0f").c_str());
  std::printf("| of which the initiator's part | %.1f | %s |\n", Median(handshake_i) / 1e3,
              Spread(handshake_i_ratio, "%.0f").c_str());
  std::printf("| of which the responder's part | %.1f | %s |\n", Median(handshake_r) / 1e3,
              Spread(handshake_r_ratio, "%.0f").c_str());
  std::printf("| attacker: making one Init (X25519 key, Ed25519 signature) | %.1f | %s |\n",
              Median(sign) / 1e3, Spread(sign_ratio, "%.1f").c_str());
  std::printf("| responder: a flood Init under load, answered with a cookie | %.2f | %s |\n",
              Median(cookie) / 1e3, Spread(cookie_ratio).c_str());
  std::printf("| responder: an Init of a key it does not take, refused | %.2f | %s |\n",
              Median(unknown_key) / 1e3, Spread(unknown_key_ratio).c_str());
  std::printf("| responder: an Init over its source's rate, dropped | %.2f | %s |\n",
              Median(source_limited) / 1e3, Spread(source_ratio).c_str());
  std::printf(
      "| responder: an Init with its source's cookie, over the budget, dropped | %.2f | %s |\n",
      Median(budget_limited) / 1e3, Spread(budget_ratio).c_str());
  std::printf(
      "| responder: a replayed Init (its time already taken), refused before any check | %.2f | "
      "%s |\n",
      Median(replayed) / 1e3, Spread(replayed_ratio).c_str());
  const ratem::net::SessionOptions defaults;
  std::printf(
      "\nA signed Init costs its maker %s times what refusing it costs the responder on the "
      "cookie path, %s times over its source's rate, %s times with a cookie over the budget. "
      "Signature checks are at most handshake_rate_hz = %.0f per second: at most %.1f ms of "
      "responder CPU time per second (its part of a handshake each), whatever the flood; beyond "
      "them a flood of 75 000 Inits/s costs %.0f ms per second on the cookie path, %.0f ms "
      "with keys the port does not take.\n",
      Spread(sign_over_cookie, "%.0f").c_str(), Spread(sign_over_source, "%.0f").c_str(),
      Spread(sign_over_budget, "%.0f").c_str(), defaults.handshake_rate_hz,
      defaults.handshake_rate_hz * Median(handshake_r) / 1e6, 75000.0 * Median(cookie) / 1e6,
      75000.0 * Median(unknown_key) / 1e6);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"wire_probe: ratemd's hot path against a raw UDP echo"};
  app.require_subcommand(1);
  std::string ratemd;
  std::string input = "event";
  int rounds = 3000;
  double rate = 500.0;
  int cells = 1000;
  int dim = 180;
  bool lcm = false;
  std::string rates_text = "10000,30000,60000,100000,150000,200000,300000";
  double seconds = 2.0;
  std::string log = "wire_probe-ratemd.log";
  auto* latency = app.add_subcommand("latency", "round trips, alternating with the raw echo");
  auto* throughput = app.add_subcommand("throughput", "share returned at fixed rates");
  auto* flood = app.add_subcommand("flood", "other ports under a garbage flood of the sensor port");
  double flood_rate = 75000.0;
  auto* jitter = app.add_subcommand("jitter", "interval jitter as the kernel and the loop date it");
  double interval_ms = 100.0;
  double stall_ms = 28.0;
  int count = 600;
  jitter->add_option("--interval-ms", interval_ms, "the sender's interval")
      ->check(CLI::PositiveNumber);
  jitter->add_option("--count", count, "datagrams")->check(CLI::Range(3, 1000000));
  jitter->add_option("--stall-ms", stall_ms, "the loop's stall every 300 ms")
      ->check(CLI::NonNegativeNumber);
  auto* sessions = app.add_subcommand(
      "sessions", "the session layer's costs against the shared-key MAC (no daemon)");
  int repetitions = 7;
  int iterations = 20000;
  sessions->add_option("--repetitions", repetitions, "repetitions (the figures are medians)")
      ->check(CLI::Range(1, 1000));
  sessions->add_option("--iterations", iterations, "datagrams per figure and repetition")
      ->check(CLI::Range(100, 50000));
  for (auto* sub : {latency, throughput, flood}) {
    sub->add_option("--ratemd", ratemd, "the ratemd binary")->required();
    sub->add_option("--log", log, "ratemd's log file");
  }
  latency->add_option("--input", input, "event | sample")
      ->check(CLI::IsMember({"event", "sample"}));
  latency->add_option("--rounds", rounds, "rounds per path")->check(CLI::PositiveNumber);
  latency->add_option("--rate", rate, "rounds per second")->check(CLI::PositiveNumber);
  latency->add_option("--cells", cells, "sample: places (cells)")->check(CLI::PositiveNumber);
  latency->add_option("--dim", dim, "sample: values per sample")->check(CLI::Range(1, 322));
  latency->add_flag("--lcm", lcm, "also the LCM echo (needs root: own network namespace)");
  throughput->add_option("--rates", rates_text, "datagrams per second, comma-separated");
  throughput->add_option("--seconds", seconds, "seconds per rate")->check(CLI::PositiveNumber);
  flood->add_option("--flood-rate", flood_rate, "garbage datagrams per second")
      ->check(CLI::PositiveNumber);
  flood->add_option("--rounds", rounds, "round trips per port and phase")
      ->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  std::signal(SIGPIPE, SIG_IGN);
  try {
    if (latency->parsed())
      return Latency(ratemd, input, rounds, rate, cells, dim, lcm, log);
    if (jitter->parsed())
      return Jitter(interval_ms, count, stall_ms);
    if (flood->parsed())
      return Flood(ratemd, flood_rate, rounds, log);
    if (sessions->parsed())
      return SessionCosts(repetitions, iterations);
    std::vector<double> rates;
    std::stringstream in(rates_text);
    for (std::string r; std::getline(in, r, ',');)
      rates.push_back(std::stod(r));
    return Throughput(ratemd, rates, seconds, log);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "wire_probe: %s\n", e.what());
    return 1;
  }
}
