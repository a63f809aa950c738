#include "daemon.h"

#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <random>

#include "net/codec.h"
#include "persist/snapshot.h"

namespace ratem::daemon {
namespace {

namespace asio = boost::asio;
using udp = asio::ip::udp;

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

udp::endpoint Endpoint(const std::string& host_port, const std::string& key) {
  const auto hp = net::ParseHostPort(host_port);
  if (!hp)
    throw std::runtime_error(key + ": '" + host_port + "' is not host:port");
  boost::system::error_code ec;
  auto address = asio::ip::make_address(hp->host == "localhost" ? "127.0.0.1" : hp->host, ec);
  if (ec)
    throw std::runtime_error(key + ": '" + hp->host + "' is not a numeric IP address");
  return {address, hp->port};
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

std::string Text(const udp::endpoint& e) {
  return e.address().to_string() + ":" + std::to_string(e.port());
}

void Bind(udp::socket& s, const udp::endpoint& at, const std::string& key, bool reuse) {
  boost::system::error_code ec;
  s.open(at.protocol(), ec);
  if (!ec && reuse)
    s.set_option(udp::socket::reuse_address(true), ec);
  if (!ec)
    s.bind(at, ec);
  if (ec)
    throw std::runtime_error(key + ": cannot bind " + Text(at) + ": " + ec.message());
}

}  // namespace

Daemon::Daemon(asio::io_context& io, const DaemonOptions& options)
    : io_(io),
      options_(options),
      peer_(io),
      multicast_(io),
      input_(io),
      status_(io),
      heartbeat_timer_(io),
      snapshot_timer_(io),
      watchdog_timer_(io),
      peers_(options.net.peer_timeout_ms / 1000.0),
      started_(Clock::now()) {
  Validate(options_);
  instance_ = RandomId();
  RestoreSnapshot();

  const udp::endpoint listen = Endpoint(options_.net.listen, "net.listen");
  Bind(peer_.socket, listen, "net.listen", false);
  const udp::endpoint bound = peer_.socket.local_endpoint();
  // Peers reach us at the listen address; 0.0.0.0 means "any": we name the
  // interface address then.
  listen_text_ = listen.address().is_unspecified()
                     ? options_.net.interface + ":" + std::to_string(bound.port())
                     : Text(bound);
  Bind(input_.socket, Endpoint(options_.input.listen, "input.listen"), "input.listen", false);
  Bind(status_.socket, Endpoint(options_.status.listen, "status.listen"), "status.listen", false);

  if (!options_.net.multicast.empty()) {
    const udp::endpoint group = Endpoint(options_.net.multicast, "net.multicast");
    if (!group.address().is_multicast()) {
      throw std::runtime_error("net.multicast: " + group.address().to_string() +
                               " is not a multicast group");
    }
    boost::system::error_code ec;
    const auto interface = asio::ip::make_address_v4(options_.net.interface, ec);
    if (ec)
      throw std::runtime_error("net.interface: '" + options_.net.interface + "' is not IPv4");
    Bind(multicast_.socket, udp::endpoint(asio::ip::address_v4::any(), group.port()),
         "net.multicast", true);
    multicast_.socket.set_option(
        asio::ip::multicast::join_group(group.address().to_v4(), interface), ec);
    if (ec)
      throw std::runtime_error("net.multicast: cannot join: " + ec.message());
    // Outgoing multicast leaves through the configured interface only, TTL 1.
    peer_.socket.set_option(asio::ip::multicast::outbound_interface(interface), ec);
    if (!ec)
      peer_.socket.set_option(asio::ip::multicast::hops(1), ec);
    if (!ec)
      peer_.socket.set_option(asio::ip::multicast::enable_loopback(true), ec);
    if (ec)
      throw std::runtime_error("net.interface: cannot send multicast: " + ec.message());
    group_ = group;
  }
  for (const std::string& p : options_.net.peers) {
    peers_.AddCandidate(Text(Endpoint(p, "net.peers")));
  }
  spdlog::info("{}: peers on {}, sensor port {}, status port {}{}", options_.node.name, Text(bound),
               Text(input_.socket.local_endpoint()), Text(status_.socket.local_endpoint()),
               group_ ? ", multicast " + Text(*group_) : std::string());
}

Time Daemon::Now() const {
  return std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
}

void Daemon::Start() {
  Receive(peer_, Port::kPeer);
  Receive(input_, Port::kInput);
  Receive(status_, Port::kStatus);
  if (group_)
    Receive(multicast_, Port::kMulticast);
  for (const std::string& c : peers_.candidates())
    SendHello(Endpoint(c, "net.peers"), false);
  if (group_)
    SendHello(*group_, false);
  OnHeartbeatTimer();
  if (!options_.snapshot.path.empty() && options_.snapshot.interval_s > 0) {
    snapshot_timer_.expires_after(std::chrono::duration_cast<std::chrono::milliseconds>(
        std::chrono::duration<double>(options_.snapshot.interval_s)));
    snapshot_timer_.async_wait([this](const boost::system::error_code& ec) {
      if (!ec)
        OnSnapshotTimer();
    });
  }
  if (const char* usec = std::getenv("WATCHDOG_USEC"); usec != nullptr) {
    const long long v = std::atoll(usec);
    if (v > 0) {
      watchdog_interval_ = std::chrono::microseconds(v / 2);
      OnWatchdogTimer();
    }
  }
  Notify("READY=1\nSTATUS=learning");
  spdlog::info("{}: ready (instance {:016x})", options_.node.name, instance_);
}

void Daemon::Stop() {
  if (stopped_)
    return;
  stopped_ = true;
  Notify("STOPPING=1");
  for (const Peer& p : peers_.peers()) {
    if (!p.alive)
      continue;
    wire::Envelope e = Envelope(PeerEndpoint(p.address));
    e.mutable_bye();
    SendTo(peer_, PeerEndpoint(p.address), net::Encode(e));
  }
  if (group_) {
    wire::Envelope e = net::MakeEnvelope(options_.node.name, instance_, 0);
    e.mutable_bye();
    SendTo(peer_, *group_, net::Encode(e));
  }
  SaveSnapshot();
  heartbeat_timer_.cancel();
  snapshot_timer_.cancel();
  watchdog_timer_.cancel();
  boost::system::error_code ec;
  peer_.socket.close(ec);
  multicast_.socket.close(ec);
  input_.socket.close(ec);
  status_.socket.close(ec);
  spdlog::info("{}: stopped", options_.node.name);
}

void Daemon::Receive(Socket& s, Port port) {
  s.socket.async_receive_from(asio::buffer(s.buffer), s.from,
                              [this, &s, port](const boost::system::error_code& ec, std::size_t n) {
                                if (ec == asio::error::operation_aborted || stopped_)
                                  return;
                                if (!ec)
                                  OnDatagram(port, n, s.from, Now());
                                Receive(s, port);
                              });
}

void Daemon::OnDatagram(Port port, std::size_t size, const udp::endpoint& from, Time arrival) {
  ++counters_.rx;
  Socket& s = port == Port::kPeer        ? peer_
              : port == Port::kMulticast ? multicast_
              : port == Port::kInput     ? input_
                                         : status_;
  const net::Decoded d = net::Decode(s.buffer.data(), size);
  if (!d.ok()) {
    ++counters_.malformed;
    spdlog::debug("{}: dropped a datagram from {}: {} {}", options_.node.name, Text(from),
                  net::DecodeErrorName(d.error), d.detail);
    return;
  }
  const wire::Envelope& e = d.envelope;
  switch (port) {
    case Port::kPeer:
    case Port::kMulticast:
      if (e.has_sensor_sample() || e.has_event_sample() || e.has_status_request() ||
          e.has_status_reply()) {
        ++counters_.malformed;  // not a peer payload
        return;
      }
      OnPeerDatagram(e, from, arrival);
      return;
    case Port::kInput:
      if (!e.has_sensor_sample() && !e.has_event_sample()) {
        ++counters_.malformed;
        return;
      }
      OnInput(e, arrival);
      return;
    case Port::kStatus:
      if (!e.has_status_request()) {
        ++counters_.malformed;
        return;
      }
      OnStatusRequest(e, from);
      return;
  }
}

void Daemon::OnPeerDatagram(const wire::Envelope& e, const udp::endpoint& from, Time arrival) {
  if (e.sender() == options_.node.name) {
    if (e.instance() != instance_) {
      spdlog::warn("{}: another daemon at {} uses the same name", options_.node.name, Text(from));
    }
    return;  // our own multicast, looped back
  }
  if (e.has_bye()) {
    peers_.Bye(e.sender());
    node_->OnPeerLeft(e.sender());
    spdlog::info("{}: peer {} said bye", options_.node.name, e.sender());
    return;
  }
  // Peers send from their listen socket, so `from` is where they are reached.
  const bool greet = peers_.Heard(e.sender(), e.instance(), e.sequence(), Text(from), arrival);
  if (greet)
    spdlog::info("{}: peer {} alive at {}", options_.node.name, e.sender(), Text(from));
  if (e.has_hello()) {
    if (!e.hello().reply())
      SendHello(from, true);
    for (const wire::PeerAddress& p : e.hello().known()) {
      if (p.name() == options_.node.name || peers_.Find(p.name()) != nullptr)
        continue;
      const auto hp = net::ParseHostPort(p.address());
      if (!hp)
        continue;
      boost::system::error_code ec;
      const auto address = asio::ip::make_address(hp->host, ec);
      if (ec)
        continue;
      peers_.AddCandidate(p.address());
      SendHello(udp::endpoint(address, hp->port), false);
    }
  } else if (greet && e.has_heartbeat()) {
    SendHello(from, false);  // it may not know us yet
  }
  if (e.has_activation()) {
    const wire::Activation& a = e.activation();
    try {
      // E16: arrival minus age on our clock; with sample time, the sender's
      // sample clock, which the inputs of both daemons share.
      const Time t = options_.input.use_sample_time && a.has_t_s() ? a.t_s() : arrival - a.age_s();
      node_->OnRemoteActivation(e.sender(), a.map_id(), a.receptor(), a.activity(), t);
      peers_.CountActivation(e.sender());
    } catch (const std::invalid_argument& ex) {
      ++counters_.rejected;
      spdlog::debug("{}: activation from {} refused: {}", options_.node.name, e.sender(),
                    ex.what());
    }
  }
}

void Daemon::OnInput(const wire::Envelope& e, Time arrival) {
  const auto begin = Clock::now();
  std::optional<node::StepOutput> out;
  try {
    if (e.has_sensor_sample()) {
      const wire::SensorSample& s = e.sensor_sample();
      const Time t = options_.input.use_sample_time && s.has_t_s() ? s.t_s() : arrival;
      Eigen::VectorXd v(s.values_size());
      for (int i = 0; i < s.values_size(); ++i)
        v[i] = s.values(i);
      const node::SampleOutput sampled = node_->OnSample(v, t);
      if (sampled.precision_chosen) {
        spdlog::info(
            "{}: clustering.precision = \"auto\" chose p = {:.6g} from the first {} "
            "samples ({} times the mean of the larger half of their steps, features \"{}\")",
            options_.node.name, node_->clustering().precision().value_or(0.0),
            options_.node.clustering.auto_samples, options_.node.clustering.auto_factor,
            clustering::FeaturesName(options_.node.clustering.features));
      }
      // The samples that chose p make their events now, dated as they came.
      for (const auto& [index, step] : sampled.replayed)
        Broadcast(step.activation, arrival);
      out = sampled.step;
    } else {
      const wire::EventSample& s = e.event_sample();
      const Time t = options_.input.use_sample_time && s.has_t_s() ? s.t_s() : arrival;
      out = node_->OnEvent(s.event(), t);
    }
  } catch (const std::invalid_argument& ex) {
    ++counters_.rejected;
    spdlog::debug("{}: input refused: {}", options_.node.name, ex.what());
    return;
  }
  if (out)
    Broadcast(out->activation, arrival);
  const double us = std::chrono::duration<double, std::micro>(Clock::now() - begin).count();
  latency_.Add(us);
  if (us > options_.input.deadline_us)
    ++counters_.deadline_misses;
}

void Daemon::Broadcast(const node::Activation& activation, Time activated) {
  for (const Peer& p : peers_.peers()) {
    if (!p.alive)
      continue;
    const udp::endpoint to = PeerEndpoint(p.address);
    wire::Envelope e = Envelope(to);
    wire::Activation* a = e.mutable_activation();
    a->set_receptor(activation.receptor);
    a->set_activity(activation.activity);
    a->set_age_s(std::clamp(Now() - activated, 0.0, 3600.0));
    a->set_map_id(activation.map_id);
    if (options_.input.use_sample_time)
      a->set_t_s(activation.time);
    SendTo(peer_, to, net::Encode(e));
  }
}

const Daemon::udp::endpoint& Daemon::PeerEndpoint(const std::string& address) {
  auto it = endpoints_.find(address);
  if (it == endpoints_.end())
    it = endpoints_.emplace(address, Endpoint(address, "peer")).first;
  return it->second;
}

wire::Envelope Daemon::Envelope(const udp::endpoint& to) {
  return net::MakeEnvelope(options_.node.name, instance_, ++sequences_[to]);
}

void Daemon::SendHello(const udp::endpoint& to, bool reply) {
  wire::Envelope e =
      group_ && to == *group_ ? net::MakeEnvelope(options_.node.name, instance_, 0) : Envelope(to);
  wire::Hello* h = e.mutable_hello();
  h->set_listen(listen_text_);
  h->set_reply(reply);
  for (const Peer& p : peers_.peers()) {
    if (!p.alive)
      continue;
    wire::PeerAddress* k = h->add_known();
    k->set_name(p.name);
    k->set_address(p.address);
  }
  SendTo(peer_, to, net::EncodeHello(e));
}

void Daemon::SendTo(Socket& s, const udp::endpoint& to, const std::vector<std::uint8_t>& bytes) {
  boost::system::error_code ec;
  s.socket.send_to(asio::buffer(bytes), to, 0, ec);
  if (ec) {
    spdlog::debug("{}: send to {} failed: {}", options_.node.name, Text(to), ec.message());
    return;
  }
  ++counters_.tx;
}

void Daemon::OnHeartbeatTimer() {
  const Time now = Now();
  for (const std::string& gone : peers_.Expire(now)) {
    node_->OnPeerLeft(gone);
    spdlog::info("{}: peer {} not heard for {} ms: not alive", options_.node.name, gone,
                 options_.net.peer_timeout_ms);
  }
  for (const Peer& p : peers_.peers()) {
    const udp::endpoint to = PeerEndpoint(p.address);
    wire::Envelope e = Envelope(to);
    e.mutable_heartbeat()->set_listen(listen_text_);
    SendTo(peer_, to, net::Encode(e));
  }
  // Addresses not heard from yet are greeted until they answer.
  for (const std::string& c : peers_.candidates())
    SendHello(PeerEndpoint(c), false);
  if (group_)
    SendHello(*group_, false);
  heartbeat_timer_.expires_after(std::chrono::milliseconds(options_.net.heartbeat_ms));
  heartbeat_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (!ec)
      OnHeartbeatTimer();
  });
}

void Daemon::OnSnapshotTimer() {
  SaveSnapshot();
  snapshot_timer_.expires_after(std::chrono::duration_cast<std::chrono::milliseconds>(
      std::chrono::duration<double>(options_.snapshot.interval_s)));
  snapshot_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (!ec)
      OnSnapshotTimer();
  });
}

void Daemon::OnWatchdogTimer() {
  Notify("WATCHDOG=1");
  watchdog_timer_.expires_after(watchdog_interval_);
  watchdog_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (!ec)
      OnWatchdogTimer();
  });
}

void Daemon::OnStatusRequest(const wire::Envelope& request, const udp::endpoint& from) {
  const Time now = Now();
  const node::NodeStatus s = node_->status();
  wire::Envelope e = net::MakeEnvelope(options_.node.name, instance_, 0);
  wire::StatusReply* r = e.mutable_status_reply();
  r->set_nonce(request.status_request().nonce());
  r->set_name(options_.node.name);
  r->set_instance(instance_);
  r->set_uptime_s(std::chrono::duration<double>(Clock::now() - started_).count());
  r->set_samples_in(s.samples);
  r->set_events_in(s.events);
  r->set_cells(s.cells);
  r->set_receptors(s.receptors);
  r->set_internal_edges(s.internal_edges);
  r->set_cross_edges(s.cross_edges);
  r->set_h(s.h);
  r->set_hits(s.hits);
  r->set_predictions(s.predictions);
  r->set_recognised(s.recognised_now);
  r->set_scored_events(s.scored_events);
  r->set_event_hits(s.event_hits);
  r->set_receptors_removed(s.map.receptors_removed);
  r->set_edges_removed(s.map.edges_removed);
  r->set_evictions(s.map.evictions);
  r->set_merges(s.map.merges);
  r->set_cells_removed(s.cells_removed);
  r->set_cells_evicted(s.cells_evicted);
  r->set_precision(s.precision);
  r->set_splits(s.map.splits);
  r->set_cell_edges(s.cell_edges);
  r->set_remote_modalities(s.remote_modalities);
  r->set_map_id(node_->map_id());
  for (const Peer& p : peers_.peers()) {
    wire::PeerStatus* ps = r->add_peers();
    ps->set_name(p.name);
    ps->set_address(p.address);
    ps->set_alive(p.alive);
    ps->set_last_heard_s(now - p.last_heard);
    ps->set_activations_received(p.activations);
    ps->set_datagrams_lost(p.lost);
  }
  r->set_datagrams_rx(counters_.rx);
  r->set_datagrams_tx(counters_.tx + 1);
  r->set_datagrams_malformed(counters_.malformed);
  r->set_latency_p50_us(latency_.Quantile(0.5));
  r->set_latency_p99_us(latency_.Quantile(0.99));
  r->set_latency_max_us(latency_.max());
  r->set_deadline_misses(counters_.deadline_misses);
  r->set_inputs_rejected(counters_.rejected);
  SendTo(status_, from, net::EncodeStatusReply(e));
}

void Daemon::SaveSnapshot() {
  if (options_.snapshot.path.empty())
    return;
  persist::SnapshotData data;
  data.modality = options_.node.name;
  data.clustering = node_->clustering().ExportState();
  data.map = node_->map().ExportState();
  data.map_id = node_->map_id();
  data.saved_at_s = Now();
  try {
    persist::SaveSnapshot(options_.snapshot.path, data,
                          persist::ParametersFingerprint(options_.node));
    spdlog::info("{}: saved {} receptors to {}", options_.node.name, data.map.receptors.size(),
                 options_.snapshot.path);
  } catch (const std::exception& ex) {
    spdlog::error("{}: snapshot not saved: {}", options_.node.name, ex.what());
  }
}

void Daemon::RestoreSnapshot() {
  if (!options_.snapshot.path.empty()) {
    try {
      persist::SnapshotData data = persist::LoadSnapshot(options_.snapshot.path, options_.node);
      // Activity waves and times do not survive a restart: the clock may
      // have started again (reboot). The learned structure does.
      for (mapping::MapState::ReceptorState& r : data.map.receptors) {
        r.last.reset();
        r.activity = 0.0;
      }
      for (auto& m : data.map.modalities) {
        m.receptors.clear();
        m.most_active.reset();
      }
      data.map.winner.reset();
      data.map.last_created.reset();
      data.map.previous_high.clear();
      data.map.last_event_time.reset();
      data.map.carried.reset();
      // A format-1 snapshot named no map: it starts one now.
      const std::uint64_t map_id = data.map_id != 0 ? data.map_id : NewMapId();
      node_ =
          std::make_unique<node::ModalityNode>(options_.node, data.clustering, data.map, map_id);
      spdlog::info("{}: restored {} cells and {} receptors from {}", options_.node.name,
                   data.clustering.cells.size(), data.map.receptors.size(), options_.snapshot.path);
      return;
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
  node_ = std::make_unique<node::ModalityNode>(options_.node, NewMapId());
}

}  // namespace ratem::daemon
