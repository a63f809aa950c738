#pragma once

// Test harness for the daemons: real processes, real UDP sockets on loopback.

#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "temp_dir.h"

extern char** environ;

namespace ratem::testing {

namespace fs = std::filesystem;

inline fs::path Binary(const std::string& name) {
  return fs::path(RATEM_BINARY_DIR) / "daemons" / name;
}

// A free UDP port on 127.0.0.1 (bound once and released).
inline int FreeUdpPort() {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

// A child process; killed (SIGKILL) if still running when destroyed.
class Process {
 public:
  Process(const std::vector<std::string>& argv, const fs::path& log) : log_(log) {
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    posix_spawn_file_actions_addclose(&actions, 0);
    std::vector<char*> args;
    for (const std::string& a : argv)
      args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    if (posix_spawnp(&pid_, args[0], &actions, nullptr, args.data(), environ) != 0) {
      throw std::runtime_error("cannot start " + argv[0]);
    }
    posix_spawn_file_actions_destroy(&actions);
  }
  ~Process() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;

  pid_t pid() const { return pid_; }
  void Signal(int signal) { ::kill(pid_, signal); }

  // Waits up to `timeout` for the exit; returns the exit code, or -1 on time-out,
  // or 128 + signal.
  int Wait(std::chrono::milliseconds timeout) {
    if (exited_)
      return code_;
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        exited_ = true;
        code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        return code_;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return -1;
  }
  bool Running() { return Wait(std::chrono::milliseconds(0)) == -1; }
  std::string Log() const {
    std::ifstream in(log_);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }

 private:
  pid_t pid_ = -1;
  bool exited_ = false;
  int code_ = -1;
  fs::path log_;
};

// Runs a command to completion; returns exit code and standard output.
struct CommandResult {
  int code = -1;
  std::string out;
};
inline CommandResult RunCommand(const std::vector<std::string>& argv, const fs::path& dir) {
  static int counter = 0;
  const fs::path out = dir / ("cmd-" + std::to_string(counter++) + ".out");
  std::string line;
  for (const std::string& a : argv)
    line += "'" + a + "' ";
  line += ">'" + out.string() + "' 2>&1";
  const int status = std::system(line.c_str());
  CommandResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(out);
  std::stringstream s;
  s << in.rdbuf();
  r.out = s.str();
  return r;
}

// ratemctl's JSON, parsed by nlohmann-json. Read a field with Num, Str or
// at(): they throw nlohmann::json::exception, which fails the test, when the
// key is absent or holds another type, so a missing field never reads as a
// value.
using Json = nlohmann::json;

// The field `key` of `j`. A null `j` is the Status() of a daemon that did not
// answer: that throws too, saying so, rather than as a type error of JSON.
inline const Json& Field(const Json& j, const std::string& key) {
  if (j.is_null())
    throw std::runtime_error("no status to read \"" + key +
                             "\" from: the daemon did not answer ratemctl status");
  return j.at(key);
}
// The number at `key` (an integer too, as a double).
inline double Num(const Json& j, const std::string& key) {
  return Field(j, key).get<double>();
}
// The string at `key`.
inline std::string Str(const Json& j, const std::string& key) {
  return Field(j, key).get<std::string>();
}
// The keys of a JSON object in the order the text gave them.
inline std::vector<std::string> Keys(const nlohmann::ordered_json& object) {
  std::vector<std::string> keys;
  for (const auto& [key, value] : object.items())
    keys.push_back(key);
  return keys;
}

// One ratemd under test, with its ports.
struct DaemonPorts {
  int peer = 0;
  int status = 0;
  int input = 0;
  std::string host = "127.0.0.1";   // of the peer and sensor ports
  std::vector<std::string> prefix;  // e.g. {"ip", "netns", "exec", "ns1"}
  std::string peer_address() const { return host + ":" + std::to_string(peer); }
  std::string status_address() const { return "127.0.0.1:" + std::to_string(status); }
  std::string input_address() const { return host + ":" + std::to_string(input); }
};

inline DaemonPorts FreePorts() {
  DaemonPorts p;
  p.peer = FreeUdpPort();
  p.status = FreeUdpPort();
  p.input = FreeUdpPort();
  return p;
}

// The precision floor t_pmax of the edges, as a share of the stream's interval.
// It must exceed the timing jitter of the stream (E13). Over UDP that jitter
// includes the scheduling noise of the host: on this project's 2-core VM a
// SCHED_FIFO thread oversleeps a 5 ms sleep by up to 7 ms (p99.9 2.8 ms),
// 0.14 of a 50 ms interval, and during a CI run the daemons' own loops stalled
// for up to 28 ms. In virtual time 0.2 gives the paper's figures as 0.1 does
// (bifurcation A 0.946-0.950, B 1.000, seeds 1-3), and keeps B at 0.998-1.000
// when 3 % of the events come 5-15 % of an interval late. Since ratemd dates
// arrivals by the kernel, its own stalls no longer count; the feeders' do
// (up to 0.18 of a 100 ms interval here, docs/design.md E13), so 0.2 stays.
constexpr double kPrecisionFloor = 0.2;
// The event interval of the paper's bifurcation over UDP. At 50 ms (a 10 ms
// floor) this VM's stalls cost the leading modality up to 0.03 (A 0.922 in
// one CI run); at 100 ms the floor is 20 ms.
constexpr double kBifurcationInterval = 0.1;

// Timing-critical tests run the daemons and their feeders as a robot would:
// under SCHED_FIFO, so that other load on a shared machine (a parallel build,
// the other tests) cannot delay an event past the mapping's precision floor.
// Only where this machine allows it (root, or an RLIMIT_RTPRIO); elsewhere
// they run without, and say so once.
inline bool RealtimeAllowed() {
  static const bool allowed = [] {
    const bool ok = std::system("chrt -f 1 true >/dev/null 2>&1") == 0;
    if (!ok)
      std::fprintf(stderr,
                   "note: SCHED_FIFO is not allowed here; timing-critical tests run without it "
                   "and may miss their figures on a loaded machine\n");
    return ok;
  }();
  return allowed;
}
// ratemd flags for its realtime loop (realtime.cc applies them).
inline std::vector<std::string> RealtimeFlags() {
  if (!RealtimeAllowed())
    return {};
  return {"--realtime.priority=20"};
}
// A prefix that runs a feeder (ratem-feed, ratem-world) under SCHED_FIFO,
// below the daemons.
inline std::vector<std::string> RealtimeFeeder(const std::vector<std::string>& argv) {
  std::vector<std::string> prefixed;
  if (RealtimeAllowed())
    prefixed = {"chrt", "-f", "10"};
  prefixed.insert(prefixed.end(), argv.begin(), argv.end());
  return prefixed;
}

// Starts ratemd `name` on `ports`, greeting `peers`, with `extra` flags.
inline std::unique_ptr<Process> StartDaemon(const std::string& name, const DaemonPorts& ports,
                                            const std::vector<std::string>& peers,
                                            const fs::path& dir,
                                            const std::vector<std::string>& extra = {}) {
  std::vector<std::string> argv = ports.prefix;
  argv.insert(argv.end(),
              {Binary("ratemd").string(), "--node.name=" + name,
               "--net.listen=" + ports.peer_address(), "--status.listen=" + ports.status_address(),
               "--input.listen=" + ports.input_address(), "--log-level=debug"});
  for (const std::string& p : peers)
    argv.push_back("--net.peers=" + p);
  argv.insert(argv.end(), extra.begin(), extra.end());
  return std::make_unique<Process>(argv, dir / (name + ".log"));
}

// ratemctl status --json; a null Json when the daemon does not answer.
inline Json Status(const DaemonPorts& ports, const fs::path& dir, int timeout_ms = 500) {
  std::vector<std::string> argv = ports.prefix;
  argv.insert(argv.end(),
              {Binary("ratemctl").string(), "status", "--target", ports.status_address(), "--json",
               "--timeout-ms", std::to_string(timeout_ms)});
  const CommandResult r = RunCommand(argv, dir);
  if (r.code != 0)
    return {};
  try {
    return Json::parse(r.out);
  } catch (const Json::parse_error& e) {
    ADD_FAILURE() << "ratemctl printed no JSON (" << e.what() << "): " << r.out;
    return {};
  }
}

// Waits until `ready(status)` or the time-out; returns the last status.
template <typename Ready>
Json WaitFor(const DaemonPorts& ports, const fs::path& dir, std::chrono::milliseconds timeout,
             Ready ready) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  Json s;
  do {
    s = Status(ports, dir, 300);
    if (!s.is_null() && ready(s))
      return s;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  } while (std::chrono::steady_clock::now() < until);
  return s;
}

// The peer entry named `name` in a status, or null.
inline const Json* PeerIn(const Json& status, const std::string& name) {
  for (const Json& p : Field(status, "peers")) {
    if (Str(p, "name") == name)
      return &p;
  }
  return nullptr;
}

inline bool PeerAlive(const Json& status, const std::string& name) {
  const Json* p = PeerIn(status, name);
  return p != nullptr && p->at("alive").get<bool>();
}

// Sends raw bytes to 127.0.0.1:port from a fresh socket and reports whether
// anything came back within `wait`.
inline bool SendRawGetsReply(int port, const std::vector<std::uint8_t>& bytes,
                             std::chrono::milliseconds wait) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  ::sendto(fd, bytes.data(), bytes.size(), 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
  pollfd p{fd, POLLIN, 0};
  const int ready = ::poll(&p, 1, static_cast<int>(wait.count()));
  ::close(fd);
  return ready > 0;
}

}  // namespace ratem::testing
