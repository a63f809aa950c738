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

udp::endpoint ParseEndpoint(const std::string& host_port, const std::string& key) {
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

void Bind(udp::socket& s, const udp::endpoint& at, const std::string& key, bool reuse) {
  boost::system::error_code ec;
  s.open(at.protocol(), ec);
  if (!ec && at.address().is_v6()) {
    // "[::]" takes IPv4 peers too (as ::ffff:a.b.c.d; Normalise).
    s.set_option(asio::ip::v6_only(false), ec);
  }
  if (!ec && reuse)
    s.set_option(udp::socket::reuse_address(true), ec);
  if (!ec)
    s.bind(at, ec);
  if (ec)
    throw std::runtime_error(key + ": cannot bind " + Text(at) + ": " + ec.message());
}

}  // namespace

Daemon::Daemon(asio::io_context& io, const DaemonOptions& options)
    : options_(options),
      peer_(io),
      multicast_(io),
      input_(io),
      status_(io),
      output_(io),
      heartbeat_timer_(io),
      snapshot_timer_(io),
      watchdog_timer_(io),
      peers_(PeerLimits{options.net.peer_timeout_ms / 1000.0, options.net.forget_after_s,
                        static_cast<std::size_t>(options.net.max_peers),
                        static_cast<std::size_t>(options.net.max_candidates),
                        options.net.candidate_tries, options.net.heartbeat_ms / 1000.0}),
      inputs_(static_cast<std::size_t>(options.input.max_senders),
              options.net.peer_timeout_ms / 1000.0),
      status_limit_(options.status.rate_hz, static_cast<std::size_t>(options.status.max_sources)),
      started_(Clock::now()) {
  Validate(options_);
  instance_ = net::NewInstance();
  if (!options_.net.key_file.empty())
    peer_key_ = net::LoadKeyFile(options_.net.key_file);
  if (!options_.input.key_file.empty())
    input_key_ = net::LoadKeyFile(options_.input.key_file);
  if (!options_.output.key_file.empty())
    output_key_ = net::LoadKeyFile(options_.output.key_file);
  if (!peer_key_ && options_.net.allow_unauthenticated) {
    spdlog::warn(
        "{}: no net.key_file and net.allow_unauthenticated: peer datagrams carry no MAC, "
        "and anyone who reaches the peer port can control this daemon",
        options_.node.name);
  } else if (!peer_key_) {
    spdlog::info(
        "{}: no net.key_file: peer datagrams carry no MAC; the peer port stays on "
        "loopback",
        options_.node.name);
  }
  if (!input_key_ && options_.input.allow_unauthenticated) {
    spdlog::warn(
        "{}: no input.key_file and input.allow_unauthenticated: anyone who reaches the "
        "sensor port can feed this daemon",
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
  RestoreSnapshot();

  const udp::endpoint listen = ParseEndpoint(options_.net.listen, "net.listen");
  Bind(peer_.socket, listen, "net.listen", false);
  const udp::endpoint bound = peer_.socket.local_endpoint();
  peer_.v6 = bound.address().is_v6();
  // Peers reach us at the listen address; 0.0.0.0 means "any": we name the
  // interface address then.
  listen_text_ = listen.address().is_unspecified()
                     ? options_.net.interface + ":" + std::to_string(bound.port())
                     : Text(bound);
  Bind(input_.socket, ParseEndpoint(options_.input.listen, "input.listen"), "input.listen", false);
  Bind(status_.socket, ParseEndpoint(options_.status.listen, "status.listen"), "status.listen",
       false);

  if (!options_.net.multicast.empty()) {
    const udp::endpoint group = ParseEndpoint(options_.net.multicast, "net.multicast");
    if (!listen.address().is_v4())
      throw std::runtime_error("net.multicast: needs an IPv4 net.listen");
    if (!group.address().is_v4() || !group.address().is_multicast()) {
      throw std::runtime_error("net.multicast: " + group.address().to_string() +
                               " is not a multicast group");
    }
    boost::system::error_code ec;
    const auto interface = asio::ip::make_address_v4(options_.net.interface, ec);
    if (ec)
      throw std::runtime_error("net.interface: '" + options_.net.interface + "' is not IPv4");
    // Bound to the group itself, so that unicast datagrams to this port from
    // anywhere do not arrive here.
    Bind(multicast_.socket, group, "net.multicast", true);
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
  for (const std::string& p : options_.net.peers)
    peers_.AddCandidate(Normalise(ParseEndpoint(p, "net.peers")), true);
  OpenOutput();
  spdlog::info("{}: peers on {}, sensor port {}, status port {}{}", options_.node.name, Text(bound),
               Text(input_.socket.local_endpoint()), Text(status_.socket.local_endpoint()),
               group_ ? ", multicast " + Text(*group_) : std::string());
}

void Daemon::OpenOutput() {
  for (const std::string& t : options_.output.to)
    outputs_.push_back(ParseEndpoint(t, "output.to"));
  if (!options_.output.multicast.empty())
    outputs_.push_back(ParseEndpoint(options_.output.multicast, "output.multicast"));
  if (outputs_.empty())
    return;
  const bool v6 = std::any_of(outputs_.begin(), outputs_.end(),
                              [](const udp::endpoint& e) { return e.address().is_v6(); });
  boost::system::error_code ec;
  output_.socket.open(v6 ? udp::v6() : udp::v4(), ec);
  output_.v6 = v6;
  if (!ec && v6)
    output_.socket.set_option(asio::ip::v6_only(false), ec);
  if (!ec && !options_.output.multicast.empty()) {
    output_.socket.set_option(asio::ip::multicast::outbound_interface(
                                  asio::ip::make_address_v4(options_.output.interface)),
                              ec);
    if (!ec)
      output_.socket.set_option(asio::ip::multicast::hops(options_.output.ttl), ec);
    if (!ec)
      output_.socket.set_option(asio::ip::multicast::enable_loopback(true), ec);
  }
  if (ec)
    throw std::runtime_error("output: cannot open the results socket: " + ec.message());
}

void Daemon::Publish(const node::StepOutput& step) {
  if (outputs_.empty())
    return;
  wire::Envelope e = net::MakeEnvelope(options_.node.name, instance_, ++output_sequence_);
  wire::Result* r = e.mutable_result();
  r->set_event(step.result.event);
  r->set_receptor(step.result.winner);
  r->set_activity(step.result.activity);
  r->set_recognised(step.result.recognised);
  r->set_t_s(step.activation.time);
  r->set_map_id(step.activation.map_id);
  if (step.prediction) {
    r->set_predicted(true);
    r->set_predicted_receptor(step.prediction->receptor);
    r->set_predicted_event(step.prediction->event);
    r->set_predicted_t_s(step.prediction->expected);
    r->set_predicted_tolerance_s(step.prediction->tolerance);
    r->set_confidence(std::clamp(mapping::Phi(step.prediction->score), 0.0, 1.0));
  }
  r->set_h(std::clamp(node_->h(), 0.0, 1.0));
  const std::vector<std::uint8_t> bytes = net::Encode(e, output_key_ ? &*output_key_ : nullptr);
  for (const udp::endpoint& to : outputs_)
    SendTo(output_, to, bytes);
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
    wire::Envelope e = Envelope(p.address, p.name);
    e.mutable_bye();
    SendTo(peer_, p.address, net::Encode(e, peer_key()));
  }
  if (group_) {
    wire::Envelope e = Envelope(*group_, {});
    e.mutable_bye();
    SendTo(peer_, *group_, net::Encode(e, peer_key()));
  }
  final_save_failed_ = !SaveSnapshot();
  heartbeat_timer_.cancel();
  snapshot_timer_.cancel();
  watchdog_timer_.cancel();
  boost::system::error_code ec;
  peer_.socket.close(ec);
  multicast_.socket.close(ec);
  input_.socket.close(ec);
  status_.socket.close(ec);
  output_.socket.close(ec);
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
  // Nothing from the wire ends the daemon: whatever a handler throws is
  // counted, logged (at most once a minute) and the loop goes on.
  try {
    HandleDatagram(port, size, from, arrival);
  } catch (const std::exception& ex) {
    ++counters_.handler_errors;
    std::uint64_t held = 0;
    if (log_error_.Allow(arrival, &held))
      spdlog::error("{}: a datagram from {} raised: {} ({} more since the last such line)",
                    options_.node.name, Text(from), ex.what(), held);
  }
}

void Daemon::HandleDatagram(Port port, std::size_t size, const udp::endpoint& from, Time arrival) {
  Socket& s = port == Port::kPeer        ? peer_
              : port == Port::kMulticast ? multicast_
              : port == Port::kInput     ? input_
                                         : status_;
  const net::Key* key = port == Port::kInput    ? (input_key_ ? &*input_key_ : nullptr)
                        : port == Port::kStatus ? nullptr
                                                : peer_key();
  const net::Decoded d = net::Decode(s.buffer.data(), size, key);
  if (!d.ok()) {
    switch (d.error) {
      case net::DecodeError::kOversized:
        ++counters_.oversized;
        break;
      case net::DecodeError::kBadMac:
        ++counters_.bad_mac;
        break;
      default:
        ++counters_.malformed;
        break;
    }
    std::uint64_t held = 0;
    if (log_drop_.Allow(arrival, &held))
      spdlog::debug("{}: dropped a datagram from {}: {} {} ({} more since the last such line)",
                    options_.node.name, Text(from), net::DecodeErrorName(d.error), d.detail, held);
    return;
  }
  const wire::Envelope& e = d.envelope;
  switch (port) {
    case Port::kPeer:
    case Port::kMulticast:
      if (!e.has_hello() && !e.has_heartbeat() && !e.has_bye() && !e.has_activation()) {
        ++counters_.wrong_port;
        return;
      }
      OnPeerDatagram(e, from, port == Port::kMulticast, arrival);
      return;
    case Port::kInput:
      if (!e.has_sensor_sample() && !e.has_event_sample()) {
        ++counters_.wrong_port;
        return;
      }
      switch (inputs_.Admit(e.sender(), e.instance(), e.sequence(), arrival)) {
        case InputSenders::Verdict::kAccepted:
          break;
        case InputSenders::Verdict::kReplayed:
          ++counters_.replayed;
          return;
        case InputSenders::Verdict::kRefused:
          Refuse(log_refused_, "input from an older instance of " + e.sender());
          return;
        case InputSenders::Verdict::kFull:
          ++counters_.cap_hits;
          Refuse(log_cap_, "input.max_senders (" + std::to_string(options_.input.max_senders) +
                               ") senders heard: input from " + e.sender() + " refused");
          return;
      }
      OnInput(e, arrival);
      return;
    case Port::kStatus:
      if (!e.has_status_request()) {
        ++counters_.wrong_port;
        return;
      }
      OnStatusRequest(e, size, from);
      return;
  }
}

LogLimit& Daemon::RejectionLimit(const std::string& kind) {
  auto it = log_rejected_.find(kind);
  if (it == log_rejected_.end()) {
    if (log_rejected_.size() >= 32)  // the node's reasons are a handful of fixed texts
      return log_rejected_.begin()->second;
    it = log_rejected_.emplace(kind, LogLimit()).first;
  }
  return it->second;
}

void Daemon::Refuse(LogLimit& limit, const std::string& what) {
  ++counters_.refused;
  std::uint64_t held = 0;
  if (limit.Allow(Now(), &held))
    spdlog::warn("{}: refused: {} ({} more since the last such line)", options_.node.name, what,
                 held);
}

void Daemon::OnPeerDatagram(const wire::Envelope& e, const udp::endpoint& raw_from, bool multicast,
                            Time arrival) {
  const udp::endpoint from = Normalise(raw_from);
  if (e.sender() == options_.node.name) {
    if (e.instance() != instance_) {
      std::uint64_t held = 0;
      if (log_refused_.Allow(arrival, &held))
        spdlog::warn("{}: another daemon at {} uses the same name", options_.node.name, Text(from));
    }
    return;  // our own multicast, looped back
  }
  if (!e.receiver().empty() && e.receiver() != options_.node.name) {
    Refuse(log_refused_, "a datagram from " + e.sender() + " for " + e.receiver());
    return;
  }
  Arrival a;
  a.name = e.sender();
  a.instance = e.instance();
  a.sequence = e.sequence();
  a.named = e.receiver() == options_.node.name;
  a.multicast = multicast;
  a.hello = e.has_hello();
  a.bye = e.has_bye();
  a.from = from;
  a.now = arrival;
  const Admission admitted = peers_.Admit(a);
  switch (admitted.verdict) {
    case Admission::Verdict::kAccepted:
      break;
    case Admission::Verdict::kReplayed:
      ++counters_.replayed;
      return;
    case Admission::Verdict::kRefused:
      Refuse(log_refused_, e.sender() + ": " + admitted.why);
      return;
    case Admission::Verdict::kFull:
      ++counters_.cap_hits;
      Refuse(log_cap_, "peer " + e.sender() + ": " + admitted.why);
      return;
  }
  if (admitted.count_restart) {
    spdlog::info("{}: peer {} restarted its sequence numbers", options_.node.name, e.sender());
  }
  if (e.has_bye()) {
    node_->OnPeerLeft(e.sender());
    spdlog::info("{}: peer {} said bye", options_.node.name, e.sender());
    return;
  }
  const Peer& peer = *peers_.Find(e.sender());
  if (admitted.greet)
    spdlog::info("{}: peer {} alive at {}{}", options_.node.name, e.sender(), Text(from),
                 admitted.restarted ? " (a new instance)" : "");
  if (e.has_hello()) {
    if (!e.hello().reply())
      SendHello(peer.address, peer.name, true);
    // Addresses others know are greeted only when their list authenticated,
    // or, without a key, when they are on loopback: a forged list must not
    // make this daemon send to third parties.
    bool learned = false;
    for (const wire::PeerAddress& p : e.hello().known()) {
      if (p.name() == options_.node.name || peers_.Find(p.name()) != nullptr)
        continue;
      const auto hp = net::ParseHostPort(p.address());
      if (!hp)
        continue;
      boost::system::error_code ec;
      const auto address = asio::ip::make_address(hp->host, ec);
      if (ec || (!peer_key_ && !address.is_loopback()))
        continue;
      if (!peers_.AddCandidate(udp::endpoint(address, hp->port), false)) {
        ++counters_.cap_hits;
        std::uint64_t held = 0;
        if (log_cap_.Allow(arrival, &held))
          spdlog::warn("{}: net.max_candidates ({}) addresses to greet: {} not added ({} more)",
                       options_.node.name, options_.net.max_candidates, p.address(), held);
        break;
      }
      learned = true;
    }
    if (learned)
      GreetCandidates(arrival);
  } else if (admitted.greet && e.has_heartbeat()) {
    SendHello(peer.address, peer.name, false);  // it may not know us yet
  }
  if (e.has_activation()) {
    const wire::Activation& act = e.activation();
    // E16: arrival minus age on our clock; with sample time, the sender's
    // sample clock, which the inputs of both daemons share.
    const bool sample_time = options_.input.use_sample_time && act.has_t_s();
    const Time t = sample_time ? act.t_s() : arrival - act.age_s();
    const double skew =
        sample_time ? (last_input_time_ ? std::abs(t - *last_input_time_) : 0.0) : act.age_s();
    if (!(skew <= options_.input.max_skew_s)) {
      Refuse(log_refused_, "an activation from " + e.sender() + " " + std::to_string(skew) +
                               " s away (input.max_skew_s)");
      return;
    }
    try {
      node_->OnRemoteActivation(e.sender(), act.map_id(), act.receptor(), act.activity(), t);
      peers_.CountActivation(e.sender());
    } catch (const std::invalid_argument& ex) {
      ++counters_.rejected;
      std::uint64_t held = 0;
      if (log_drop_.Allow(arrival, &held))
        spdlog::debug("{}: activation from {} refused: {} ({} more)", options_.node.name,
                      e.sender(), ex.what(), held);
    }
  }
}

void Daemon::OnInput(const wire::Envelope& e, Time arrival) {
  const auto begin = Clock::now();
  std::optional<node::StepOutput> out;
  bool sample_time = false;
  try {
    sample_time =
        options_.input.use_sample_time &&
        (e.has_sensor_sample() ? e.sensor_sample().has_t_s() : e.event_sample().has_t_s());
    if (sample_time) {
      const Time t = e.has_sensor_sample() ? e.sensor_sample().t_s() : e.event_sample().t_s();
      if (last_input_time_ && !(std::abs(t - *last_input_time_) <= options_.input.max_skew_s)) {
        Refuse(log_refused_, "an input at t = " + std::to_string(t) + " s, more than " +
                                 std::to_string(options_.input.max_skew_s) +
                                 " s from the last accepted one (input.max_skew_s)");
        return;
      }
    }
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
      for (const auto& [index, step] : sampled.replayed) {
        Broadcast(step.activation, arrival);
        Publish(step);
      }
      out = sampled.step;
    } else {
      const wire::EventSample& s = e.event_sample();
      const Time t = options_.input.use_sample_time && s.has_t_s() ? s.t_s() : arrival;
      out = node_->OnEvent(s.event(), t);
    }
  } catch (const std::invalid_argument& ex) {
    ++counters_.rejected;
    // The first refusal of each kind at warning level, then at most once a
    // minute per kind: a sensor that sends the wrong thing is seen at once.
    std::uint64_t held = 0;
    if (RejectionLimit(ex.what()).Allow(arrival, &held))
      spdlog::warn(
          "{}: input refused: {} ({} more of this kind since the last such line; "
          "counted in inputs_rejected)",
          options_.node.name, ex.what(), held);
    return;
  }
  if (sample_time)
    last_input_time_ = e.has_sensor_sample() ? e.sensor_sample().t_s() : e.event_sample().t_s();
  if (out) {
    Broadcast(out->activation, arrival);
    Publish(*out);
  }
  const double us = std::chrono::duration<double, std::micro>(Clock::now() - begin).count();
  latency_.Add(us);
  if (us > options_.input.deadline_us)
    ++counters_.deadline_misses;
}

void Daemon::Broadcast(const node::Activation& activation, Time activated) {
  for (const Peer& p : peers_.peers()) {
    if (!p.alive)
      continue;
    wire::Envelope e = Envelope(p.address, p.name);
    wire::Activation* a = e.mutable_activation();
    a->set_receptor(activation.receptor);
    a->set_activity(activation.activity);
    a->set_age_s(std::clamp(Now() - activated, 0.0, 3600.0));
    a->set_map_id(activation.map_id);
    if (options_.input.use_sample_time)
      a->set_t_s(activation.time);
    SendTo(peer_, p.address, net::Encode(e, peer_key()));
  }
}

wire::Envelope Daemon::Envelope(const udp::endpoint& to, std::string_view receiver) {
  wire::Envelope e = net::MakeEnvelope(options_.node.name, instance_, ++sequences_[to]);
  e.set_receiver(std::string(receiver));
  return e;
}

void Daemon::SendHello(const udp::endpoint& to, std::string_view receiver, bool reply) {
  wire::Envelope e = Envelope(to, receiver);
  wire::Hello* h = e.mutable_hello();
  h->set_listen(listen_text_);
  h->set_reply(reply);
  // Without a key an answer off loopback carries no list, so that it is no
  // larger than a forged Hello that asks for it (on loopback, where an
  // unauthenticated daemon stays unless allowed, a newcomer learns the rest
  // from it).
  if (peer_key_ || !reply || to.address().is_loopback()) {
    for (const Peer& p : peers_.peers()) {
      if (!p.alive)
        continue;
      wire::PeerAddress* k = h->add_known();
      k->set_name(p.name);
      k->set_address(Text(p.address));
    }
  }
  SendTo(peer_, to, net::EncodeHello(e, peer_key()));
}

void Daemon::GreetCandidates(Time now) {
  std::vector<udp::endpoint> given_up;
  for (const udp::endpoint& c : peers_.DueForGreeting(now, &given_up))
    SendHello(c, {}, false);
  for (const udp::endpoint& c : given_up) {
    sequences_.erase(c);
    spdlog::info("{}: no answer from {} after {} greetings: given up", options_.node.name, Text(c),
                 options_.net.candidate_tries);
  }
}

void Daemon::SendTo(Socket& s, const udp::endpoint& raw, const std::vector<std::uint8_t>& bytes) {
  // A dual-stack socket reaches IPv4 peers at their IPv4-mapped address.
  udp::endpoint to = raw;
  if (s.v6 && raw.address().is_v4()) {
    to = udp::endpoint(asio::ip::make_address_v6(asio::ip::v4_mapped, raw.address().to_v4()),
                       raw.port());
  }
  boost::system::error_code ec;
  s.socket.send_to(asio::buffer(bytes), to, 0, ec);
  if (ec) {
    std::uint64_t held = 0;
    if (log_drop_.Allow(Now(), &held))
      spdlog::debug("{}: send to {} failed: {} ({} more)", options_.node.name, Text(to),
                    ec.message(), held);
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
  for (const Peer& p : peers_.Forget(now)) {
    ++counters_.peers_forgotten;
    sequences_.erase(p.address);
    spdlog::info("{}: peer {} not alive for {} s: forgotten", options_.node.name, p.name,
                 options_.net.forget_after_s);
  }
  for (const Peer& p : peers_.peers()) {
    wire::Envelope e = Envelope(p.address, p.name);
    e.mutable_heartbeat()->set_listen(listen_text_);
    SendTo(peer_, p.address, net::Encode(e, peer_key()));
  }
  // Addresses not heard from yet are greeted until they answer.
  GreetCandidates(now);
  if (group_)
    SendHello(*group_, {}, false);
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

void Daemon::OnStatusRequest(const wire::Envelope& request, std::size_t size,
                             const udp::endpoint& from) {
  const Time now = Now();
  if (!status_limit_.Allow(from.address(), now)) {
    Refuse(log_refused_,
           "status requests from " + from.address().to_string() + " beyond status.rate_hz");
    return;
  }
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
    ps->set_address(Text(p.address));
    ps->set_alive(p.alive);
    ps->set_last_heard_s(now - p.last_heard);
    ps->set_activations_received(p.activations);
    ps->set_datagrams_lost(p.lost());
  }
  r->set_datagrams_rx(counters_.rx);
  r->set_datagrams_tx(counters_.tx + 1);
  r->set_datagrams_malformed(counters_.malformed);
  r->set_latency_p50_us(latency_.Quantile(0.5));
  r->set_latency_p99_us(latency_.Quantile(0.99));
  r->set_latency_max_us(latency_.max());
  r->set_deadline_misses(counters_.deadline_misses);
  r->set_inputs_rejected(counters_.rejected);
  r->set_dropped_bad_mac(counters_.bad_mac);
  r->set_dropped_replayed(counters_.replayed);
  r->set_dropped_oversized(counters_.oversized);
  r->set_dropped_wrong_port(counters_.wrong_port);
  r->set_dropped_refused(counters_.refused);
  r->set_handler_errors(counters_.handler_errors);
  r->set_cap_hits(counters_.cap_hits);
  r->set_peers_forgotten(counters_.peers_forgotten);
  // Never larger than the request: no amplification (chrony's rule).
  const auto bytes = net::EncodeStatusReply(e, size);
  if (!bytes) {
    Refuse(log_refused_, "a status request of " + std::to_string(size) + " bytes from " +
                             Text(from) +
                             ": too short for a reply (ratemctl pads "
                             "its requests to " +
                             std::to_string(net::kStatusRequestSize) + ")");
    return;
  }
  SendTo(status_, from, *bytes);
}

bool Daemon::SaveSnapshot() {
  if (options_.snapshot.path.empty())
    return true;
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
    return true;
  } catch (const std::exception& ex) {
    spdlog::error("{}: snapshot not saved: {}", options_.node.name, ex.what());
    return false;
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
