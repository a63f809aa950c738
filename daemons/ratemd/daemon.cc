#include "daemon.h"

#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>

#include "mapping/mapping_options.h"
#include "net/codec.h"
#include "net/identity.h"
#include "persist/snapshot.h"

namespace ratem::daemon {
namespace {

namespace asio = boost::asio;

// Arms `timer` to call `on_expiry` after `after`; not when the wait is
// cancelled or fails.
template <typename Duration, typename OnExpiry>
void Rearm(asio::steady_timer& timer, Duration after, OnExpiry on_expiry) {
  timer.expires_after(after);
  timer.async_wait([on_expiry](const boost::system::error_code& ec) {
    if (!ec)
      on_expiry();
  });
}

// How long snapshot.interval_s is, in whole milliseconds.
std::chrono::milliseconds SnapshotInterval(double interval_s) {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
      std::chrono::duration<double>(interval_s));
}

// Sends `state` to systemd when NOTIFY_SOCKET is set (sd_notify(3) protocol).
void Notify(const std::string& state) {
  const char* path = std::getenv("NOTIFY_SOCKET");
  if (path == nullptr || path[0] == '\0')
    return;
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0)
    return;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  const std::size_t n = std::min(std::strlen(path), sizeof addr.sun_path - 1);
  std::memcpy(addr.sun_path, path, n);
  if (addr.sun_path[0] == '@')
    addr.sun_path[0] = '\0';
  const auto len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + n);
  if (::sendto(fd, state.data(), state.size(), MSG_NOSIGNAL, reinterpret_cast<sockaddr*>(&addr),
               len) < 0) {
    spdlog::warn("sd_notify {}: {}", state, std::strerror(errno));
  }
  ::close(fd);
}

net::Endpoint ParseEndpoint(const std::string& host_port, const std::string& key) {
  const auto hp = net::ParseHostPort(host_port);
  if (!hp)
    throw std::runtime_error(key + ": '" + host_port + "' is not host:port");
  const auto address = net::MakeAddress(hp->host == "localhost" ? "127.0.0.1" : hp->host);
  if (!address)
    throw std::runtime_error(key + ": '" + hp->host + "' is not a numeric IP address");
  return {*address, hp->port};
}

// The daemon's log: spdlog, at the level of each line.
void Log(net::LogLevel level, const std::string& line) {
  // spdlog's level of each net::LogLevel, in that enum's order.
  static constexpr spdlog::level::level_enum kLevels[] = {spdlog::level::debug, spdlog::level::info,
                                                          spdlog::level::warn, spdlog::level::err};
  spdlog::log(kLevels[static_cast<std::size_t>(level)], "{}", line);
}

// 64 random bits, never 0 (0 names no map).
std::uint64_t RandomId() {
  std::random_device random;
  std::uint64_t id = 0;
  while (id == 0)
    id = random() | (static_cast<std::uint64_t>(random()) << 32);
  return id;
}

std::uint64_t NewMapId() {
  return RandomId();
}

// Every receiving socket: 32 datagrams per turn of the loop (so a flood of
// one port costs the others at most 32 datagrams' work), each in a slot of
// 2 KiB (every valid datagram fits; a longer one is refused as oversized).
// What the handlers of a batch send goes out at its end, with one sendmmsg
// per socket (`sends`).
net::UdpTransport::Options Receiving(net::SendBatching* sends) {
  static_assert(2048 > net::kMaxDatagram);
  static_assert(net::UdpTransport::kMaxSendBytes >= net::kMaxDatagram);
  // A receive buffer of 4 MiB asked for, so that a stall of the loop of a
  // few ms at tens of thousands of datagrams a second loses none (the kernel
  // caps it at net.core.rmem_max; the log says what it set).
  return {32, 2048, sends, 32, 4 << 20};
}
// The results socket sends, and receives only its sessions' handshake
// answers (with output.key_file or output.listener_keys).
net::UdpTransport::Options SendOnly(net::SendBatching* sends) {
  return {4, 2048, sends, 32};
}

// The daemon's identity (identity.key_file), its name checked against node.name.
std::optional<net::Identity> LoadIdentity(const DaemonOptions& o) {
  if (o.identity.key_file.empty())
    return std::nullopt;
  net::Identity id = net::LoadIdentityFile(o.identity.key_file);
  if (id.name != o.node.name) {
    throw std::runtime_error("identity.key_file " + o.identity.key_file + ": the identity is \"" +
                             id.name + "\", but node.name is \"" + o.node.name +
                             "\" (each daemon has its own: ratemctl keygen --identity " +
                             o.node.name + " FILE)");
  }
  return id;
}

}  // namespace

Daemon::Daemon(asio::io_context& io, const DaemonOptions& options)
    : options_(options),
      peer_(io, clock_, Receiving(&sends_)),
      multicast_(io, clock_, Receiving(&sends_)),
      input_(io, clock_, Receiving(&sends_)),
      status_(io, clock_, Receiving(&sends_)),
      output_(io, clock_, SendOnly(&sends_)),
      heartbeat_timer_(io),
      snapshot_timer_(io),
      watchdog_timer_(io) {
  Validate(options_);
  net::PeerNodeOptions o;
  o.limits = net::PeerLimits{options.net.peer_timeout_ms / 1000.0,
                             options.net.forget_after_s,
                             static_cast<std::size_t>(options.net.max_peers),
                             static_cast<std::size_t>(options.net.max_candidates),
                             options.net.candidate_tries,
                             options.net.heartbeat_ms / 1000.0};
  o.use_sample_time = options_.input.use_sample_time;
  o.max_skew_s = options_.input.max_skew_s;
  o.deadline_us = options_.input.deadline_us;
  o.max_senders = static_cast<std::size_t>(options_.input.max_senders);
  o.status_rate_hz = options_.status.rate_hz;
  o.status_max_sources = static_cast<std::size_t>(options_.status.max_sources);
  o.status_max_replies_hz = options_.status.max_replies_hz;
  const std::uint64_t instance = net::NewInstance();
  const bool peer_sessions = !options_.net.peer_keys.empty() || !options_.net.key_file.empty();
  const bool input_sessions =
      !options_.input.sensor_keys.empty() || !options_.input.key_file.empty();
  if (!peer_sessions && options_.net.allow_unauthenticated) {
    spdlog::warn(
        "{}: no net.peer_keys or net.key_file, and net.allow_unauthenticated: peer datagrams "
        "are not authenticated, and anyone who reaches the peer port can control this daemon",
        options_.node.name);
  } else if (!peer_sessions) {
    spdlog::info(
        "{}: no net.peer_keys or net.key_file: peer datagrams are not authenticated; the peer "
        "port stays on loopback",
        options_.node.name);
  }
  if (!input_sessions && options_.input.allow_unauthenticated) {
    spdlog::warn(
        "{}: no input.sensor_keys or input.key_file, and input.allow_unauthenticated: anyone "
        "who reaches the sensor port can feed this daemon",
        options_.node.name);
  }
  // A padded status request must always fit the largest reply without peers.
  if (net::LargestStatusReplyWithoutPeers() > net::kStatusRequestSize) {
    throw std::logic_error("status: the largest reply without peers (" +
                           std::to_string(net::LargestStatusReplyWithoutPeers()) +
                           " bytes) exceeds the padded request (" +
                           std::to_string(net::kStatusRequestSize) + ")");
  }
  if (!options_.snapshot.path.empty()) {
    // The directory must exist and be writable: otherwise the map learned
    // now would be lost at the stop. Stop at once, naming it.
    const std::filesystem::path dir =
        std::filesystem::absolute(options_.snapshot.path).parent_path();
    std::error_code fs_error;
    if (!std::filesystem::is_directory(dir, fs_error)) {
      throw std::runtime_error("snapshot.path: the directory " + dir.string() +
                               " does not exist (create it, or set snapshot.path elsewhere; "
                               "under systemd it is the unit's StateDirectory)");
    }
    if (::access(dir.c_str(), W_OK) != 0) {
      throw std::runtime_error("snapshot.path: the directory " + dir.string() +
                               " is not writable: " + std::strerror(errno));
    }
    for (const std::string& f : persist::RemoveTemporaries(options_.snapshot.path))
      spdlog::info("{}: removed {}, left by a snapshot that was cut short", options_.node.name, f);
  }
  std::unique_ptr<node::ModalityNode> node = RestoreSnapshot();

  const net::Endpoint listen = ParseEndpoint(options_.net.listen, "net.listen");
  peer_.Bind(listen, "net.listen");
  const net::Endpoint bound = peer_.local();
  // Peers reach us at the listen address; 0.0.0.0 means "any": we name the
  // interface address then.
  o.listen = listen.address.is_unspecified()
                 ? options_.net.interface + ":" + std::to_string(bound.port)
                 : Text(bound);
  input_.Bind(ParseEndpoint(options_.input.listen, "input.listen"), "input.listen");
  status_.Bind(ParseEndpoint(options_.status.listen, "status.listen"), "status.listen");
  if (!status_.local().address.is_loopback()) {
    spdlog::warn(
        "{}: status.listen {} is not a loopback address: the status port carries no MAC, and "
        "anyone who reaches it reads the counters and the peers' names and addresses "
        "(replies are bounded by status.rate_hz per source and status.max_replies_hz in all)",
        options_.node.name, Text(status_.local()));
  }

  if (!options_.net.multicast.empty()) {
    const net::Endpoint group = ParseEndpoint(options_.net.multicast, "net.multicast");
    if (!listen.address.is_v4())
      throw std::runtime_error("net.multicast: needs an IPv4 net.listen");
    if (!group.address.is_v4() || !group.address.is_multicast()) {
      throw std::runtime_error("net.multicast: " + group.address.ToString() +
                               " is not a multicast group");
    }
    boost::system::error_code ec;
    const auto interface = asio::ip::make_address_v4(options_.net.interface, ec);
    if (ec)
      throw std::runtime_error("net.interface: '" + options_.net.interface + "' is not IPv4");
    // Bound to the group itself, so that unicast datagrams to this port from
    // anywhere do not arrive here.
    multicast_.Bind(group, "net.multicast", true);
    multicast_.socket().set_option(
        asio::ip::multicast::join_group(asio::ip::address_v4(group.address.v4_bytes()), interface),
        ec);
    if (ec)
      throw std::runtime_error("net.multicast: cannot join: " + ec.message());
    // Outgoing multicast leaves through the configured interface only, TTL 1.
    peer_.socket().set_option(asio::ip::multicast::outbound_interface(interface), ec);
    if (!ec)
      peer_.socket().set_option(asio::ip::multicast::hops(1), ec);
    if (!ec)
      peer_.socket().set_option(asio::ip::multicast::enable_loopback(true), ec);
    if (ec)
      throw std::runtime_error("net.interface: cannot send multicast: " + ec.message());
    o.group = group;
  }
  for (const std::string& p : options_.net.peers)
    o.peers.push_back(net::Normalise(ParseEndpoint(p, "net.peers")));
  OpenOutput(&o.outputs);
  // Sessions on every port with identities or a shared key.
  const std::optional<net::Identity> identity = LoadIdentity(options_);
  const std::string name = options_.node.name;
  std::vector<std::string> missing;
  const auto secure = [&](net::UdpTransport& inner, net::SessionRole role,
                          const std::vector<std::string>& keys, const std::string& key_file,
                          std::size_t max_remotes) -> std::unique_ptr<net::SecureTransport> {
    net::Identity self;
    std::vector<net::PublicIdentity> accepted;
    missing.clear();
    if (!keys.empty()) {
      self = *identity;
      for (const std::string& f : keys) {
        // A file not there yet (a daemon of this host that has not started
        // yet writes it) is taken when it appears; a bad one stops us.
        if (std::filesystem::exists(f))
          accepted.push_back(net::LoadPublicFile(f));
        else
          missing.push_back(f);
      }
    } else if (!key_file.empty()) {
      const net::Key key = net::LoadKeyFile(key_file);
      self = net::SharedIdentity(key, name);
      accepted = net::SharedAccepted(key);
    } else {
      return nullptr;
    }
    net::SessionOptions tuning;
    tuning.rekey_after_s = options_.session.rekey_after_s;
    tuning.reject_after_s = options_.session.reject_after_s;
    tuning.handshake_rate_hz = options_.session.handshake_rate_hz;
    tuning.max_clock_skew_s = options_.session.max_clock_skew_s;
    const net::SessionOptions so =
        net::PortSessionOptions(tuning, role, options_.net.heartbeat_ms / 1000.0, max_remotes);
    auto t = std::make_unique<net::SecureTransport>(
        inner, clock_, std::move(self), std::move(accepted), so,
        [name](net::LogLevel level, const std::string& line) { Log(level, name + ": " + line); });
    for (const std::string& f : missing) {
      spdlog::warn(
          "{}: the public identity file {} (the {} port's accepted keys) is not there "
          "yet: it is taken once it appears (copy it there, or start the daemon that "
          "writes it with this state directory)",
          name, f, net::SessionRoleName(role));
      pending_keys_.push_back({t.get(), f, net::SessionRoleName(role), false});
    }
    return t;
  };
  const std::size_t max_peers = static_cast<std::size_t>(options_.net.max_peers) +
                                static_cast<std::size_t>(options_.net.max_candidates) +
                                options_.net.peers.size();
  secure_peer_ = secure(peer_, net::SessionRole::kPeer, options_.net.peer_keys,
                        options_.net.key_file, max_peers);
  secure_input_ =
      secure(input_, net::SessionRole::kSensor, options_.input.sensor_keys, options_.input.key_file,
             2 * static_cast<std::size_t>(options_.input.max_senders));
  if (output_.is_open()) {
    secure_output_ = secure(output_, net::SessionRole::kResults, options_.output.listener_keys,
                            options_.output.key_file, o.outputs.size() + 8);
  }
  net::PeerNodeTransports t;
  t.peer = secure_peer_ ? static_cast<net::Transport*>(secure_peer_.get()) : &peer_;
  t.multicast = o.group ? &multicast_ : nullptr;
  t.input = secure_input_ ? static_cast<net::Transport*>(secure_input_.get()) : &input_;
  t.status = &status_;
  t.output = secure_output_      ? static_cast<net::Transport*>(secure_output_.get())
             : output_.is_open() ? &output_
                                 : nullptr;
  node_ = std::make_unique<net::PeerNode>(o, std::move(node), instance, t, clock_, Log);
  spdlog::info("{}: peers on {}, sensor port {}, status port {}{}; receive buffers {} bytes",
               options_.node.name, Text(bound), Text(input_.local()), Text(status_.local()),
               o.group ? ", multicast " + Text(*o.group) : std::string(), input_.receive_buffer());
  const auto mode = [](const std::vector<std::string>& keys, const std::string& key_file) {
    return !keys.empty() ? "sessions with identities (" + std::to_string(keys.size()) + " keys)"
           : !key_file.empty() ? std::string("sessions under a shared key")
                               : std::string("no authentication");
  };
  spdlog::info("{}: peer port: {}; sensor port: {}; results: {}", name,
               mode(options_.net.peer_keys, options_.net.key_file),
               mode(options_.input.sensor_keys, options_.input.key_file),
               mode(options_.output.listener_keys, options_.output.key_file));
}

void Daemon::OpenOutput(std::vector<net::Endpoint>* outputs) {
  for (const std::string& t : options_.output.to)
    outputs->push_back(ParseEndpoint(t, "output.to"));
  if (!options_.output.multicast.empty())
    outputs->push_back(ParseEndpoint(options_.output.multicast, "output.multicast"));
  if (outputs->empty())
    return;
  const bool v6 = std::any_of(outputs->begin(), outputs->end(),
                              [](const net::Endpoint& e) { return e.address.is_v6(); });
  const std::string what = "output: cannot open the results socket";
  output_.Open(v6, what);
  boost::system::error_code ec;
  if (!options_.output.multicast.empty()) {
    output_.socket().set_option(asio::ip::multicast::outbound_interface(
                                    asio::ip::make_address_v4(options_.output.interface)),
                                ec);
    if (!ec)
      output_.socket().set_option(asio::ip::multicast::hops(options_.output.ttl), ec);
    if (!ec)
      output_.socket().set_option(asio::ip::multicast::enable_loopback(true), ec);
  }
  if (ec)
    throw std::runtime_error(what + ": " + ec.message());
}

void Daemon::Start() {
  node_->Start();
  OnHeartbeatTimer();
  if (!options_.snapshot.path.empty() && options_.snapshot.interval_s > 0) {
    Rearm(snapshot_timer_, SnapshotInterval(options_.snapshot.interval_s),
          [this] { OnSnapshotTimer(); });
  }
  if (const char* usec = std::getenv("WATCHDOG_USEC"); usec != nullptr) {
    const long long v = std::atoll(usec);
    if (v > 0) {
      watchdog_interval_ = std::chrono::microseconds(v / 2);
      OnWatchdogTimer();
    }
  }
  Notify("READY=1\nSTATUS=learning");
  spdlog::info("{}: ready (instance {:016x})", options_.node.name, node_->instance());
}

void Daemon::Stop() {
  if (stopped_)
    return;
  stopped_ = true;
  Notify("STOPPING=1");
  node_->Stop();
  final_save_failed_ = !SaveSnapshot();
  heartbeat_timer_.cancel();
  snapshot_timer_.cancel();
  watchdog_timer_.cancel();
  peer_.Close();
  multicast_.Close();
  input_.Close();
  status_.Close();
  output_.Close();
  spdlog::info("{}: stopped", options_.node.name);
}

// Each timer's handler may already be queued, with success, when Stop()
// cancels it (its expiry and the signal were found in the same pass of the
// loop): it then does nothing and arms nothing, or the loop never runs out of
// work and the daemon never exits.
void Daemon::TakePendingKeys() {
  for (auto it = pending_keys_.begin(); it != pending_keys_.end();) {
    if (!std::filesystem::exists(it->path)) {
      ++it;
      continue;
    }
    try {
      const net::PublicIdentity id = net::LoadPublicFile(it->path);
      it->transport->Accept(id);
      spdlog::info("{}: the {} port accepts \"{}\" ({}) from now on", options_.node.name, it->port,
                   id.name, it->path);
      it = pending_keys_.erase(it);
    } catch (const std::exception& e) {
      // Half written, or bad: said once, tried again every heartbeat.
      if (!it->failed)
        spdlog::error("{}: {}", options_.node.name, e.what());
      it->failed = true;
      ++it;
    }
  }
}

void Daemon::OnHeartbeatTimer() {
  if (stopped_)
    return;
  if (!pending_keys_.empty())
    TakePendingKeys();
  node_->OnHeartbeat(clock_.Now());
  Rearm(heartbeat_timer_, std::chrono::milliseconds(options_.net.heartbeat_ms),
        [this] { OnHeartbeatTimer(); });
}

void Daemon::OnSnapshotTimer() {
  if (stopped_)
    return;
  SaveSnapshot();
  Rearm(snapshot_timer_, SnapshotInterval(options_.snapshot.interval_s),
        [this] { OnSnapshotTimer(); });
}

void Daemon::OnWatchdogTimer() {
  if (stopped_)
    return;
  Notify("WATCHDOG=1");
  Rearm(watchdog_timer_, watchdog_interval_, [this] { OnWatchdogTimer(); });
}

bool Daemon::SaveSnapshot() {
  if (options_.snapshot.path.empty())
    return true;
  const node::ModalityNode& node = node_->node();
  persist::SnapshotData data;
  data.modality = options_.node.name;
  data.clustering = node.clustering().ExportState();
  data.map = node.map().ExportState();
  data.map_id = node.map_id();
  data.saved_at_s = clock_.Now();
  try {
    persist::SaveSnapshot(options_.snapshot.path, data,
                          persist::ParametersFingerprint(options_.node));
    spdlog::info("{}: saved {} receptors to {}", options_.node.name, data.map.receptors.size(),
                 options_.snapshot.path);
    return true;
  } catch (const std::exception& ex) {
    spdlog::error("{}: snapshot not saved: {}", options_.node.name, ex.what());
    return false;
  }
}

std::unique_ptr<node::ModalityNode> Daemon::RestoreSnapshot() {
  if (!options_.snapshot.path.empty()) {
    try {
      persist::SnapshotData data = persist::LoadSnapshot(options_.snapshot.path, options_.node);
      // Activity waves and times do not survive a restart: the clock may
      // have started again (reboot). The learned structure does.
      data.map.ClearWaves();
      // A format-1 snapshot named no map: it starts one now.
      const std::uint64_t map_id = data.map_id != 0 ? data.map_id : NewMapId();
      auto node =
          std::make_unique<node::ModalityNode>(options_.node, data.clustering, data.map, map_id);
      spdlog::info("{}: restored {} cells and {} receptors from {}", options_.node.name,
                   data.clustering.cells.size(), data.map.receptors.size(), options_.snapshot.path);
      return node;
    } catch (const persist::SnapshotError& ex) {
      if (ex.kind() == persist::SnapshotError::Kind::kNotFound) {
        spdlog::info("{}: no snapshot at {} yet: starting empty", options_.node.name,
                     options_.snapshot.path);
      } else {
        std::string aside = "(could not move it aside)";
        try {
          aside = persist::SetAside(options_.snapshot.path);
        } catch (const std::exception& move) {
          aside = move.what();
        }
        spdlog::error("{}: snapshot unusable: {}; kept as {}; starting empty", options_.node.name,
                      ex.what(), aside);
      }
    }
  }
  return std::make_unique<node::ModalityNode>(options_.node, NewMapId());
}

}  // namespace ratem::daemon
