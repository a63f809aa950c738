#include "link.h"

#include <sys/select.h>
#include <sys/socket.h>

#include <algorithm>
#include <boost/asio.hpp>
#include <cerrno>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <utility>
#include <vector>

#include "io/rosbag_scans.h"
#include "net/codec.h"
#include "net/fragments.h"
#include "net/session.h"
#include "net/udp_transport.h"
#include "ratem.pb.h"
#include "session_keys.h"
#include "udp_route.h"

namespace ratem::rosbridge {
namespace {

namespace asio = boost::asio;
using udp = asio::ip::udp;

// HOST:PORT resolved (a name to its first address, IPv4 preferred); throws
// std::invalid_argument naming `flag`.
udp::endpoint Resolve(asio::io_context& io, const std::string& text, const std::string& flag,
                      bool numeric_only) {
  const auto hp = net::ParseHostPort(text);
  if (!hp)
    throw std::invalid_argument(flag + " '" + text + "' is not HOST:PORT with port 1..65535");
  boost::system::error_code ec;
  const asio::ip::address a = asio::ip::make_address(hp->host, ec);
  if (!ec)
    return {a, hp->port};
  if (numeric_only)
    throw std::invalid_argument(flag + " '" + text + "': '" + hp->host + "' is not an IP address");
  udp::resolver resolver(io);
  const auto results = resolver.resolve(hp->host, std::to_string(hp->port), ec);
  if (ec || results.empty()) {
    throw std::invalid_argument(flag + " '" + text + "': cannot resolve '" + hp->host +
                                "': " + (ec ? ec.message() : "no address"));
  }
  for (const auto& e : results) {
    if (e.endpoint().address().is_v4())
      return e.endpoint();
  }
  return results.begin()->endpoint();
}

double SteadySeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
double WallSeconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

void SayWarning(const std::string& line) {
  std::cerr << "ratem-ros: warning: " << line << std::endl;
}

}  // namespace

struct SensorLink::State {
  asio::io_context io;
  std::string address;
  udp::socket socket{io};
  net::Endpoint at;  // the daemon, as the sessions know it
  std::unique_ptr<net::Sessions> sessions;
  std::string how;            // SessionKeys::how
  std::uint64_t emitted = 0;  // datagrams the sessions emitted, longer than an empty one
  bool emit_ok = true;        // the sends of the datagram being handed over
  bool answered = false;      // a session was ever confirmed
  std::vector<std::uint8_t> received;
  const std::uint64_t instance = tools::RandomInstance();
  std::uint64_t sequence = 0;
  std::uint64_t samples_split = 0;
  bool refusing = false;
  Counters counters;
  std::vector<float> values;
  std::vector<std::uint8_t> bytes;
  mutable std::mutex mutex;

  // One datagram; false when refused or failed. A refusal reports an ICMP
  // error for an earlier datagram instead of sending this one, so this one
  // goes again once.
  bool SendDatagram(std::span<const std::uint8_t> datagram) {
    boost::system::error_code ec;
    socket.send(asio::buffer(datagram.data(), datagram.size()), 0, ec);
    if (ec == asio::error::connection_refused) {
      ++counters.refused;
      refusing = true;
      socket.send(asio::buffer(datagram.data(), datagram.size()), 0, ec);
    }
    if (ec == asio::error::connection_refused) {
      ++counters.refused;
      return false;
    }
    if (ec) {
      ++counters.send_errors;
      return false;
    }
    return true;
  }

  // With sessions: what waits on the socket, into them; then their retries.
  // True when a refusal was pending (counted).
  bool Poll() {
    bool refused = false;
    for (int n = 0; n < 256; ++n) {
      const ssize_t size =
          ::recv(socket.native_handle(), received.data(), received.size(), MSG_DONTWAIT);
      if (size < 0) {
        if (errno == EINTR)
          continue;
        if (errno != ECONNREFUSED)
          break;  // nothing more
        ++counters.refused;
        refusing = true;
        refused = true;
        continue;
      }
      sessions->Receive(at, std::span<const std::uint8_t>(received.data(), size), SteadySeconds(),
                        WallSeconds(), {});
      answered = answered || sessions->HasSession(at, SteadySeconds());
    }
    sessions->Tick(SteadySeconds(), WallSeconds());
    return refused;
  }
};

SensorLink::SensorLink(const std::string& to, const LinkKeys& keys)
    : state_(std::make_unique<State>()) {
  State& s = *state_;
  const udp::endpoint endpoint = Resolve(s.io, to, "--to", false);
  s.address = to;
  s.at = net::Normalise(net::FromAsio(endpoint));
  std::optional<tools::SessionKeys> session_keys = tools::LoadSessionKeys(keys, "ratem-ros");
  s.socket.open(endpoint.protocol());
  s.socket.connect(endpoint);
  if (!session_keys)
    return;
  net::SessionOptions options;
  options.role = net::SessionRole::kSensor;
  s.how = session_keys->how;
  s.counters.sessions = true;
  s.received.resize(net::kMaxDatagram + 1);
  s.sessions = std::make_unique<net::Sessions>(
      std::move(session_keys->self), std::move(session_keys->accepted), options,
      [&s](const net::Endpoint&, std::span<const std::uint8_t> datagram) {
        // Only the daemon is ever written to.
        if (datagram.size() > net::kSealOverhead)
          ++s.emitted;
        s.emit_ok = s.SendDatagram(datagram) && s.emit_ok;
      },
      SayWarning);
  // The handshake at once: an empty datagram, which the daemon delivers as
  // nothing, starts it.
  s.sessions->Send(s.at, {}, SteadySeconds(), WallSeconds());
}

SensorLink::~SensorLink() = default;

std::optional<std::string> SensorLink::Send(const io::ros1::LaserScanFields& scan) {
  std::lock_guard lock(state_->mutex);
  State& s = *state_;
  ++s.counters.scans;
  if (auto problem = io::LaserScanProblem(scan)) {
    ++s.counters.scans_invalid;
    return problem;
  }
  s.counters.ranges_replaced += io::LaserScanValues(scan, s.values);
  const scan::Geometry g = io::LaserScanGeometry(scan);
  wire::ScanGeometry geometry;
  geometry.set_first_angle_rad(g.first_angle_rad);
  geometry.set_increment_rad(g.increment_rad);
  geometry.set_max_range_m(g.max_range_m);
  const bool fragmented = s.values.size() > net::kMaxSampleValues;
  std::vector<wire::Envelope> envelopes = net::SplitSample(
      s.values, scan.stamp_s, &geometry, fragmented ? ++s.samples_split : s.samples_split);
  // With sessions a refusal comes to the poll, not to a send.
  bool sent = !(s.sessions && s.Poll());
  for (wire::Envelope& e : envelopes) {
    e.set_sender(s.sessions ? s.sessions->self().name : std::string("ratem-ros"));
    e.set_instance(s.instance);
    e.set_sequence(++s.sequence);
    net::EncodeInto(e, nullptr, s.bytes);
    if (s.sessions) {
      ++s.counters.datagrams;
      s.emit_ok = true;
      s.sessions->Send(s.at, s.bytes, SteadySeconds(), WallSeconds());
      sent = s.emit_ok && sent;
    } else if (s.SendDatagram(s.bytes)) {
      ++s.counters.datagrams;
    } else {
      sent = false;
    }
  }
  if (!sent) {
    return "nothing listens on " + s.address + " (connection refused)";
  }
  s.refusing = false;
  ++s.counters.scans_sent;
  if (fragmented)
    ++s.counters.scans_fragmented;
  return std::nullopt;
}

bool SensorLink::PollRefused() {
  std::lock_guard lock(state_->mutex);
  State& s = *state_;
  if (s.sessions)
    return s.Poll() && s.counters.datagrams > 0;
  if (s.counters.datagrams == 0)
    return false;
  // A pending ICMP error is reported by the next call on the socket.
  boost::system::error_code ec;
  s.socket.non_blocking(true);
  std::uint8_t byte = 0;
  s.socket.receive(asio::buffer(&byte, 1), 0, ec);
  s.socket.non_blocking(false);
  if (ec != asio::error::connection_refused)
    return false;
  ++s.counters.refused;
  s.refusing = true;
  return true;
}

bool SensorLink::refusing() const {
  std::lock_guard lock(state_->mutex);
  return state_->refusing;
}

SensorLink::Counters SensorLink::counters() const {
  std::lock_guard lock(state_->mutex);
  const State& s = *state_;
  Counters c = s.counters;
  if (s.sessions) {
    // What the sessions emitted beyond an empty datagram: the handshakes'
    // messages and the datagrams sealed.
    const net::SessionCounters& sc = s.sessions->counters();
    c.sealed = s.emitted - sc.handshakes_initiated - sc.handshakes_answered;
    c.handshakes_refused = sc.handshakes_refused;
  }
  return c;
}

std::optional<std::string> SensorLink::NoSession() const {
  std::lock_guard lock(state_->mutex);
  const State& s = *state_;
  if (!s.sessions || s.answered)
    return std::nullopt;
  std::string hint = tools::NoAnswerHint(s.address, "input.sensor_keys / input.key_file");
  if (s.sessions->counters().handshakes_refused > 0)
    hint += " Or its answer was refused here (said above): is its .pub among --accept?";
  return hint + " (" + s.how + ")";
}

const std::string& SensorLink::address() const {
  return state_->address;
}

struct ResultLink::State {
  asio::io_context io;
  udp::socket socket{io};
  std::unique_ptr<net::Sessions> sessions;  // with the daemons, answered on `socket`
  std::vector<std::uint8_t> buffer = std::vector<std::uint8_t>(net::kMaxDatagram + 1);
  // The last sequence number per daemon (modality) and instance.
  std::map<std::pair<std::string, std::uint64_t>, std::uint64_t> last_sequence;
  Counters counters;
  std::string first_refusal;
  mutable std::mutex mutex;
};

ResultLink::ResultLink(const std::string& listen, const LinkKeys& keys)
    : state_(std::make_unique<State>()) {
  State& s = *state_;
  const udp::endpoint endpoint = Resolve(s.io, listen, "--results-listen", true);
  std::optional<tools::SessionKeys> session_keys = tools::LoadSessionKeys(keys, "ratem-ros");
  boost::system::error_code ec;
  s.socket.open(endpoint.protocol(), ec);
  if (!ec)
    s.socket.bind(endpoint, ec);
  if (ec)
    throw std::runtime_error("--results-listen: cannot bind " + listen + ": " + ec.message());
  if (!session_keys)
    return;
  net::SessionOptions options;
  options.role = net::SessionRole::kResults;
  s.counters.sessions = true;
  s.sessions = std::make_unique<net::Sessions>(
      std::move(session_keys->self), std::move(session_keys->accepted), options,
      [&s](const net::Endpoint& to, std::span<const std::uint8_t> datagram) {
        boost::system::error_code sec;
        s.socket.send_to(asio::buffer(datagram.data(), datagram.size()), net::ToAsio(to), 0, sec);
      },
      SayWarning);
}

ResultLink::~ResultLink() = default;

std::optional<ResultFields> ResultLink::Receive(std::chrono::milliseconds timeout) {
  State& s = *state_;
  // Wait for the socket to become readable, then read without blocking.
  const int fd = s.socket.native_handle();
  timeval tv{};
  tv.tv_sec = static_cast<time_t>(timeout.count() / 1000);
  tv.tv_usec = static_cast<suseconds_t>((timeout.count() % 1000) * 1000);
  fd_set read;
  FD_ZERO(&read);
  FD_SET(fd, &read);
  const bool readable = ::select(fd + 1, &read, nullptr, nullptr, &tv) > 0;
  std::lock_guard lock(s.mutex);
  if (s.sessions)
    s.sessions->Tick(SteadySeconds(), WallSeconds());
  if (!readable)
    return std::nullopt;
  boost::system::error_code ec;
  s.socket.non_blocking(true);
  udp::endpoint from;
  const std::size_t size = s.socket.receive_from(asio::buffer(s.buffer), from, 0, ec);
  if (ec)
    return std::nullopt;
  ++s.counters.datagrams;
  std::string error;
  std::optional<net::ResultMessage> m;
  if (!s.sessions) {
    m = net::DecodeResult(s.buffer.data(), size, nullptr, &error);
    if (!m && net::IsSessionDatagram(std::span<const std::uint8_t>(s.buffer.data(), size))) {
      error =
          "a session's handshake or sealed datagram: the daemon's results come in sessions "
          "(give --identity with --accept, or its output.key_file as --output-key-file)";
    }
  } else {
    bool opened = false;
    const bool sealed = s.sessions->Receive(
        net::FromAsio(from), std::span<const std::uint8_t>(s.buffer.data(), size), SteadySeconds(),
        WallSeconds(), [&](const net::Sessions::Opened& o) {
          opened = true;
          m = net::DecodeResult(o.plaintext.data(), o.plaintext.size(), nullptr, &error);
          if (m && m->modality != o.name) {
            error = "a result sent as \"" + m->modality + "\" in a session of \"" + o.name + "\"";
            m.reset();
          }
        });
    if (!sealed) {
      ++s.counters.unsealed;
      error =
          "not sealed in a session (are the daemon's results under keys: output.listener_keys, "
          "output.key_file?)";
    } else if (!opened) {
      return std::nullopt;  // a handshake, or a sealed datagram refused: counted by the sessions
    }
  }
  if (!m) {
    if (s.counters.refused++ == 0)
      s.first_refusal = error;
    return std::nullopt;
  }
  ++s.counters.results;
  const std::pair<std::string, std::uint64_t> sender{m->modality, m->instance};
  if (!s.last_sequence.contains(sender) && s.last_sequence.size() >= kMaxSenders) {
    s.last_sequence.erase(s.last_sequence.begin());
    ++s.counters.senders_forgotten;
  }
  std::uint64_t& last = s.last_sequence[sender];
  if (last != 0 && m->sequence > last + 1)
    s.counters.lost += m->sequence - last - 1;
  last = std::max(last, m->sequence);

  const wire::Result& r = m->result;
  ResultFields f;
  f.modality = m->modality;
  f.instance = m->instance;
  f.sequence = m->sequence;
  f.map_id = r.map_id();
  f.event = r.event();
  f.receptor = r.receptor();
  f.activity = r.activity();
  f.recognised = r.recognised();
  f.t_s = r.t_s();
  f.wall_time_s = r.wall_time_s();
  f.h = r.h();
  f.predicted = r.predicted();
  f.predicted_receptor = r.predicted_receptor();
  f.predicted_event = r.predicted_event();
  f.predicted_t_s = r.predicted_t_s();
  f.predicted_tolerance_s = r.predicted_tolerance_s();
  f.confidence = r.confidence();
  f.prediction_source = static_cast<std::uint8_t>(r.prediction_source());
  f.has_forecast = r.has_forecast_event();
  f.forecast_event = r.forecast_event();
  f.has_alignment = r.has_alignment();
  if (f.has_alignment) {
    f.dx_m = r.alignment().dx_m();
    f.dy_m = r.alignment().dy_m();
    f.dtheta_rad = r.alignment().dtheta_rad();
    f.match_quality = r.alignment().quality();
  }
  return f;
}

ResultLink::Counters ResultLink::counters() const {
  std::lock_guard lock(state_->mutex);
  Counters c = state_->counters;
  if (state_->sessions) {
    const net::SessionCounters& sc = state_->sessions->counters();
    c.handshakes_answered = sc.handshakes_answered;
    c.handshakes_completed = sc.handshakes_completed;
    c.handshakes_refused = sc.handshakes_refused;
  }
  return c;
}

std::string ResultLink::first_refusal() const {
  std::lock_guard lock(state_->mutex);
  return state_->first_refusal;
}

std::string ResultLink::SessionProblem() const {
  std::lock_guard lock(state_->mutex);
  const State& s = *state_;
  if (!s.sessions)
    return "";
  return tools::UnconfirmedHint(
      s.sessions->counters(),
      {.answered = "handshakes answered, none confirmed: does the daemon accept this bridge's key "
                   "(the .pub of --identity in its output.listener_keys, or its output.key_file)?",
       .refused_before = "",
       .refused_after = " handshakes refused (said above): is the daemon's .pub among --accept?",
       .none = "no handshake came"});
}

}  // namespace ratem::rosbridge
