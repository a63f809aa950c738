#include "link.h"

#include <sys/select.h>

#include <algorithm>
#include <boost/asio.hpp>
#include <map>
#include <mutex>
#include <stdexcept>
#include <utility>
#include <vector>

#include "io/rosbag_scans.h"
#include "net/codec.h"
#include "net/fragments.h"
#include "ratem.pb.h"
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

}  // namespace

struct SensorLink::State {
  asio::io_context io;
  std::string address;
  udp::socket socket{io};
  std::optional<net::Key> key;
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
  bool SendDatagram() {
    boost::system::error_code ec;
    socket.send(asio::buffer(bytes), 0, ec);
    if (ec == asio::error::connection_refused) {
      ++counters.refused;
      refusing = true;
      socket.send(asio::buffer(bytes), 0, ec);
    }
    if (ec == asio::error::connection_refused) {
      ++counters.refused;
      return false;
    }
    if (ec) {
      ++counters.send_errors;
      return false;
    }
    ++counters.datagrams;
    return true;
  }
};

SensorLink::SensorLink(const std::string& to, const std::string& key_file)
    : state_(std::make_unique<State>()) {
  const udp::endpoint endpoint = Resolve(state_->io, to, "--to", false);
  state_->address = to;
  state_->key = tools::LoadKeyOption(key_file);
  state_->socket.open(endpoint.protocol());
  state_->socket.connect(endpoint);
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
  bool sent = true;
  for (wire::Envelope& e : envelopes) {
    e.set_sender("ratem-ros");
    e.set_instance(s.instance);
    e.set_sequence(++s.sequence);
    net::EncodeInto(e, s.key ? &*s.key : nullptr, s.bytes);
    sent = s.SendDatagram() && sent;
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
  return state_->counters;
}

const std::string& SensorLink::address() const {
  return state_->address;
}

struct ResultLink::State {
  asio::io_context io;
  udp::socket socket{io};
  std::optional<net::Key> key;
  std::vector<std::uint8_t> buffer = std::vector<std::uint8_t>(net::kMaxDatagram + 1);
  // The last sequence number per daemon (modality) and instance.
  std::map<std::pair<std::string, std::uint64_t>, std::uint64_t> last_sequence;
  Counters counters;
  std::string first_refusal;
  mutable std::mutex mutex;
};

ResultLink::ResultLink(const std::string& listen, const std::string& key_file)
    : state_(std::make_unique<State>()) {
  const udp::endpoint endpoint = Resolve(state_->io, listen, "--results-listen", true);
  state_->key = tools::LoadKeyOption(key_file);
  boost::system::error_code ec;
  state_->socket.open(endpoint.protocol(), ec);
  if (!ec)
    state_->socket.bind(endpoint, ec);
  if (ec)
    throw std::runtime_error("--results-listen: cannot bind " + listen + ": " + ec.message());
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
  if (::select(fd + 1, &read, nullptr, nullptr, &tv) <= 0)
    return std::nullopt;
  boost::system::error_code ec;
  s.socket.non_blocking(true);
  const std::size_t size = s.socket.receive(asio::buffer(s.buffer), 0, ec);
  if (ec)
    return std::nullopt;
  std::string error;
  const auto m = net::DecodeResult(s.buffer.data(), size, s.key ? &*s.key : nullptr, &error);
  std::lock_guard lock(s.mutex);
  ++s.counters.datagrams;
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
  return state_->counters;
}

std::string ResultLink::first_refusal() const {
  std::lock_guard lock(state_->mutex);
  return state_->first_refusal;
}

}  // namespace ratem::rosbridge
