// ratemctl: queries the status port of ratemd daemons (status, watch), prints
// their results (listen) and writes keys (keygen).

#include <poll.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <boost/asio.hpp>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <memory>
#include <numbers>
#include <optional>
#include <sstream>
#include <string>
#include <system_error>
#include <thread>
#include <utility>
#include <vector>

#include "clock.h"
#include "common/names.h"
#include "json_line.h"
#include "map.h"
#include "net/codec.h"
#include "net/identity.h"
#include "net/session.h"
#include "net/udp_transport.h"
#include "ratem.pb.h"
#include "session_keys.h"
#include "status_client.h"
#include "tool_main.h"

namespace {

namespace asio = boost::asio;
using udp = asio::ip::udp;
using Clock = std::chrono::steady_clock;

constexpr const char* kTool = "ratemctl";

// A command-line problem: ratemctl exits with code 2.
using ratem::tools::UsageError;

using ratem::tools::Coverage;
using ratem::tools::EventAccuracy;
using ratem::tools::HexId;
using ratem::tools::JsonObject;
using ratem::tools::SourceName;
using ratem::tools::StatusJson;
using Target = ratem::tools::StatusTarget;

// `v` with `digits` digits after the point.
std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// `s` left-aligned in `width` columns (counting bytes; the fields are ASCII).
std::string Pad(const std::string& s, std::size_t width) {
  return s.size() >= width ? s + " " : s + std::string(width - s.size(), ' ');
}

// The reply as a human-readable block of lines.
std::string ToText(const ratem::wire::StatusReply& r) {
  std::ostringstream o;
  o << r.name() << "  instance " << HexId(r.instance()) << "  up " << Fixed(r.uptime_s(), 1)
    << " s\n";
  o << "  inputs      samples " << r.samples_in() << "  events " << r.events_in() << "\n";
  if (r.fragments_in() > 0) {
    o << "  fragments   " << r.fragments_in() << ": samples whole " << r.samples_reassembled()
      << ", incomplete " << r.samples_incomplete() << ", refused " << r.fragments_refused() << "\n";
  }
  if (r.handshakes_completed() > 0 || r.handshakes_refused() > 0 || r.sealed_dropped() > 0) {
    o << "  sessions    active " << r.sessions_active() << "  handshakes "
      << r.handshakes_completed() << " (refused " << r.handshakes_refused() << ", limited "
      << r.handshakes_limited() << ", cookies " << r.cookies_sent() << ")\n"
      << "              sealed dropped " << r.sealed_dropped() << "  held and dropped "
      << r.session_queue_dropped() << "\n";
  }
  o << "  clustering  precision "
    << (r.precision() > 0 ? std::to_string(r.precision()) : std::string("(choosing)"));
  o << "\n";
  if (r.matches() > 0 || r.keyframes_cached() > 0) {
    o << "  places      inlier floor "
      << (r.match_inliers() > 0 ? Fixed(r.match_inliers(), 3) : std::string("(choosing)"))
      << "  matches " << r.matches_accepted() << "/" << r.matches() << " accepted"
      << "  aliased joins refused " << r.joins_refused_aliased() << "\n"
      << "              keyframes cached " << r.keyframes_cached() << "\n";
  }
  o << "  map         id " << HexId(r.map_id()) << "  cells " << r.cells() << "  receptors "
    << r.receptors() << "\n"
    << "              internal edges " << r.internal_edges() << "  cross edges " << r.cross_edges()
    << "  remote modalities " << r.remote_modalities() << "\n";
  o << "  removed     receptors " << r.receptors_removed() << "  edges " << r.edges_removed()
    << "  evictions " << r.evictions() << "  merges " << r.merges() << "  splits " << r.splits()
    << "  cells " << r.cells_removed() << " (evicted " << r.cells_evicted() << ")\n";
  o << "  prediction  H " << Fixed(r.h(), 3) << "  hits/predictions " << r.hits() << "/"
    << r.predictions() << "  coverage " << Fixed(Coverage(r), 3) << " (" << r.predictions() << "/"
    << r.scored_events() << " scored)\n"
    << "              event accuracy " << Fixed(EventAccuracy(r), 3) << " (" << r.event_hits()
    << "/" << r.scored_events() << ")  recognised now " << (r.recognised() ? "yes" : "no") << "\n";
  if (r.predictions_by_source_size() > 0) {
    o << "  by source  ";
    for (int i = 0; i < r.predictions_by_source_size(); ++i) {
      o << " " << SourceName(i + 1) << " " << r.hits_by_source(i) << "/"
        << r.predictions_by_source(i);
    }
    o << "  (hits/predictions)\n";
  }
  o << "  peers       " << r.peers_size() << " known";
  if (r.peers_omitted() > 0)
    o << " (" << r.peers_omitted() << " more omitted)";
  o << "\n";
  if (r.peers_size() > 0) {
    std::size_t name_w = 6;
    std::size_t addr_w = 9;
    for (const auto& p : r.peers()) {
      name_w = std::max(name_w, p.name().size() + 2);
      addr_w = std::max(addr_w, p.address().size() + 2);
    }
    o << "    " << Pad("name", name_w) << Pad("address", addr_w) << Pad("alive", 7)
      << Pad("last heard s", 14) << Pad("activations", 13) << Pad("late", 8) << "lost\n";
    for (const auto& p : r.peers()) {
      o << "    " << Pad(p.name(), name_w) << Pad(p.address(), addr_w)
        << Pad(p.alive() ? "yes" : "no", 7) << Pad(Fixed(p.last_heard_s(), 1), 14)
        << Pad(std::to_string(p.activations_received()), 13)
        << Pad(std::to_string(p.activations_late()), 8) << p.datagrams_lost() << "\n";
    }
  }
  o << "  datagrams   rx " << r.datagrams_rx() << "  tx " << r.datagrams_tx() << "  malformed "
    << r.datagrams_malformed() << "  send errors " << r.send_errors() << "\n";
  o << "  dropped     bad MAC " << r.dropped_bad_mac() << "  replayed " << r.dropped_replayed()
    << "  oversized " << r.dropped_oversized() << "  wrong port " << r.dropped_wrong_port()
    << "  refused " << r.dropped_refused() << "\n"
    << "              handler errors " << r.handler_errors() << "  caps hit " << r.cap_hits()
    << "  peers forgotten " << r.peers_forgotten() << "\n";
  o << "  latency     p50 " << Fixed(r.latency_p50_us(), 1) << " µs  p99 "
    << Fixed(r.latency_p99_us(), 1) << " µs  max " << Fixed(r.latency_max_us(), 1) << " µs\n";
  o << "  deadline misses " << r.deadline_misses() << "  inputs rejected " << r.inputs_rejected()
    << "\n";
  return o.str();
}

// The columns of watch's table, at most kTableColumns wide (documented in
// watch --help): what tells at a glance whether a daemon localises, keeps up
// and loses nothing. The rest is in `ratemctl status`.
constexpr std::size_t kTableColumns = 100;
constexpr const char* kTableHelp =
    "One target: its full status, as ratemctl status prints it. Several: one row each,\n"
    "at most 100 columns (a long name or target is cut, ending in ~):\n"
    "  name    node.name\n"
    "  H       H over the last node.h_window events\n"
    "  cover   coverage: predictions / scored events\n"
    "  ev-acc  event accuracy: scored events whose forecast named the next event / scored\n"
    "  events  events in\n"
    "  recep   receptors\n"
    "  peers   peers alive / known\n"
    "  rec     recognised now\n"
    "  p99us   loop latency p99, microseconds\n"
    "  drops   datagrams dropped: malformed, bad MAC, replayed, oversized, wrong port, refused\n"
    "  map id  the map's id (a new one after a start without the snapshot)\n"
    "  target  HOST:PORT as given; 'no answer' when it did not answer\n"
    "The rest (edges, removals, peers' detail, every counter) is in ratemctl status.\n"
    "--json: one JSON object per refresh on one line instead: time_unix_s (Unix epoch\n"
    "seconds), time_utc (ISO-8601, ms), targets: [{target, answered, status}], status the\n"
    "object of ratemctl status --json, null when the target did not answer.";

// Every datagram a daemon dropped, whatever the reason.
std::uint64_t Drops(const ratem::wire::StatusReply& r) {
  return r.datagrams_malformed() + r.dropped_bad_mac() + r.dropped_replayed() +
         r.dropped_oversized() + r.dropped_wrong_port() + r.dropped_refused();
}

// `s` cut to `width` bytes, its last one '~' when cut (the fields are ASCII).
std::string Cut(const std::string& s, std::size_t width) {
  if (s.size() <= width)
    return s;
  return width == 0 ? std::string() : s.substr(0, width - 1) + "~";
}

// One row per target in fixed-width columns, at most kTableColumns wide (a
// long name or target is cut); a target that did not answer shows "no
// answer".
std::string ToTable(const std::vector<Target>& targets,
                    const std::vector<std::optional<ratem::wire::StatusReply>>& replies) {
  // name H cover ev-acc events recep peers rec p99us drops map-id, then target
  constexpr std::array<std::size_t, 10> kWidths = {6, 6, 7, 8, 6, 6, 4, 7, 6, 17};
  std::size_t fixed = 0;
  for (const std::size_t w : kWidths)
    fixed += w;
  // The rest goes to the target first (it says which daemon a row is), then
  // to the name, at least 6 columns.
  const std::size_t rest = kTableColumns - fixed;
  std::size_t target_w = 6;
  for (const Target& t : targets)
    target_w = std::max(target_w, t.text.size());
  target_w = std::min(target_w, rest - 6);
  std::size_t name_w = 6;
  for (const auto& r : replies) {
    if (r)
      name_w = std::max(name_w, r->name().size() + 1);
  }
  name_w = std::min(name_w, rest - target_w);
  std::ostringstream o;
  o << Pad("name", name_w) << Pad("H", kWidths[0]) << Pad("cover", kWidths[1])
    << Pad("ev-acc", kWidths[2]) << Pad("events", kWidths[3]) << Pad("recep", kWidths[4])
    << Pad("peers", kWidths[5]) << Pad("rec", kWidths[6]) << Pad("p99us", kWidths[7])
    << Pad("drops", kWidths[8]) << Pad("map id", kWidths[9]) << "target\n";
  // A value that does not fit its column is cut, so that the row keeps the width.
  const auto cell = [](const std::string& v, std::size_t w) { return Pad(Cut(v, w - 1), w); };
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const auto& r = replies[i];
    if (!r) {
      o << Pad("-", name_w) << Pad("no answer", fixed) << Cut(targets[i].text, target_w) << "\n";
      continue;
    }
    int alive = 0;
    for (const auto& p : r->peers())
      alive += p.alive() ? 1 : 0;
    const std::uint64_t known = static_cast<std::uint64_t>(r->peers_size()) + r->peers_omitted();
    o << cell(r->name(), name_w) << cell(Fixed(r->h(), 3), kWidths[0])
      << cell(Fixed(Coverage(*r), 3), kWidths[1]) << cell(Fixed(EventAccuracy(*r), 3), kWidths[2])
      << cell(std::to_string(r->events_in()), kWidths[3])
      << cell(std::to_string(r->receptors()), kWidths[4])
      << cell(std::to_string(alive) + "/" + std::to_string(known), kWidths[5])
      << cell(r->recognised() ? "yes" : "no", kWidths[6])
      << cell(Fixed(r->latency_p99_us(), 1), kWidths[7])
      << cell(std::to_string(Drops(*r)), kWidths[8]) << cell(HexId(r->map_id()), kWidths[9])
      << Cut(targets[i].text, target_w) << "\n";
  }
  return o.str();
}

// `ratemctl status`: returns the exit code.
int RunStatus(const std::string& target_text, bool json, int timeout_ms) {
  asio::io_context io;
  std::vector<Target> targets;
  targets.push_back(ratem::tools::OpenStatusTarget(io, target_text));
  const auto replies = ratem::tools::QueryStatus(targets, std::chrono::milliseconds(timeout_ms));
  if (!replies[0]) {
    std::cerr << "ratemctl: no answer from " << target_text << " within " << timeout_ms << " ms\n";
    return 1;
  }
  std::cout << (json ? ratem::tools::JsonLine(StatusJson(*replies[0])) + "\n" : ToText(*replies[0]))
            << std::flush;
  return 0;
}

// One result as a line of text.
// Wall-clock time as ISO-8601 UTC to the millisecond: 2026-12-23T20:17:50.123Z.
std::string IsoUtc(std::chrono::system_clock::time_point t) {
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(t.time_since_epoch());
  const std::time_t seconds = static_cast<std::time_t>(ms.count() / 1000);
  std::tm utc{};
  ::gmtime_r(&seconds, &utc);
  char buf[40];
  const std::size_t n = std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &utc);
  std::snprintf(buf + n, sizeof buf - n, ".%03dZ", static_cast<int>(ms.count() % 1000));
  return buf;
}

std::string ResultLine(const ratem::net::ResultMessage& m) {
  const ratem::wire::Result& r = m.result;
  std::ostringstream o;
  o << m.modality << "  #" << m.sequence << "  t " << Fixed(r.t_s(), 3) << "  event " << r.event()
    << "  receptor " << r.receptor() << "  activity " << Fixed(r.activity(), 3) << "  "
    << (r.recognised() ? "recognised" : "not recognised");
  if (r.predicted()) {
    o << "  -> event " << r.predicted_event() << " (receptor " << r.predicted_receptor() << ") in "
      << Fixed(r.predicted_t_s() - r.t_s(), 3) << " s +- " << Fixed(r.predicted_tolerance_s(), 3)
      << ", confidence " << Fixed(r.confidence(), 3) << ", from "
      << SourceName(r.prediction_source());
  } else {
    o << "  -> no prediction";
  }
  if (r.has_forecast_event())
    o << "  next event " << r.forecast_event();
  if (r.has_alignment()) {
    const ratem::wire::Alignment& a = r.alignment();
    o << "  at dx " << Fixed(a.dx_m(), 3) << " dy " << Fixed(a.dy_m(), 3) << " m dtheta "
      << Fixed(a.dtheta_rad() * 180.0 / std::numbers::pi, 1) << " deg (quality "
      << Fixed(a.quality(), 2) << ")";
  }
  o << "  H " << Fixed(r.h(), 3);
  if (r.wall_time_s() > 0) {
    o << "  at "
      << IsoUtc(std::chrono::system_clock::time_point(
             std::chrono::duration_cast<std::chrono::system_clock::duration>(
                 std::chrono::duration<double>(r.wall_time_s()))));
  }
  return o.str();
}

// One result as a JSON object on one line; the prediction's fields only with
// one.
std::string ResultJson(const ratem::net::ResultMessage& m) {
  const ratem::wire::Result& r = m.result;
  JsonObject j;
  j["modality"] = m.modality;
  j["instance"] = HexId(m.instance);
  j["sequence"] = m.sequence;
  j["event"] = r.event();
  j["receptor"] = r.receptor();
  j["activity"] = r.activity();
  j["recognised"] = r.recognised();
  j["t_s"] = r.t_s();
  j["wall_time_s"] = r.wall_time_s();
  j["map_id"] = HexId(r.map_id());
  j["predicted"] = r.predicted();
  if (r.predicted()) {
    j["predicted_receptor"] = r.predicted_receptor();
    j["predicted_event"] = r.predicted_event();
    j["predicted_t_s"] = r.predicted_t_s();
    j["predicted_tolerance_s"] = r.predicted_tolerance_s();
    j["confidence"] = r.confidence();
    j["prediction_source"] = SourceName(r.prediction_source());
  }
  if (r.has_forecast_event())
    j["forecast_event"] = r.forecast_event();
  if (r.has_alignment()) {
    j["dx_m"] = r.alignment().dx_m();
    j["dy_m"] = r.alignment().dy_m();
    j["dtheta_rad"] = r.alignment().dtheta_rad();
    j["match_quality"] = r.alignment().quality();
  }
  j["h"] = r.h();
  return ratem::tools::JsonLine(j);
}

using ratem::tools::SteadySeconds;
using ratem::tools::WallSeconds;

// What `ratemctl listen` was asked.
struct ListenArgs {
  std::string address;
  std::string interface = "127.0.0.1";
  bool json = false;
  int count = 0;
  int timeout_ms = 0;
  ratem::tools::SessionFlags session;
};

// `ratemctl listen ADDR`: prints each result a daemon publishes to ADDR (its
// output.to, or output.multicast joined on `interface`); `count` results, 0:
// until SIGINT or SIGTERM, which stop it (exit 0) once the results waiting
// in its socket are printed. Each line is flushed as it is written. Exits 1
// when nothing came within `timeout_ms` (0: wait for ever). With --identity
// and --accept, or the shared --key-file, it is the responder of the
// daemons' sessions (role results): it takes only results sealed in a
// session with a daemon it accepts, sent under the name the session is bound
// to, each once.
int RunListen(const ListenArgs& args) {
  const std::string& address = args.address;
  const bool json = args.json;
  const int count = args.count;
  const int timeout_ms = args.timeout_ms;
  const auto hp = ratem::net::ParseHostPort(address);
  if (!hp)
    throw UsageError("listen: '" + address + "' is not HOST:PORT");
  boost::system::error_code ec;
  const asio::ip::address a = asio::ip::make_address(hp->host, ec);
  if (ec)
    throw UsageError("listen: '" + hp->host + "' is not a numeric IP address");
  std::optional<ratem::tools::SessionKeys> keys;
  try {
    keys = ratem::tools::LoadSessionKeys(args.session, "ratemctl");
  } catch (const UsageError& e) {
    throw UsageError(std::string("listen: ") + e.what());
  }
  if (keys && a.is_multicast()) {
    throw UsageError(
        "listen: sessions are with one address: give the unicast address the "
        "daemon's output.to names, not a multicast group");
  }
  asio::io_context io;
  udp::socket socket(io);
  const udp::endpoint at(a, hp->port);
  socket.open(at.protocol());
  if (a.is_multicast()) {
    socket.set_option(udp::socket::reuse_address(true));
    socket.bind(at);
    socket.set_option(
        asio::ip::multicast::join_group(a.to_v4(), asio::ip::make_address_v4(args.interface)));
  } else {
    socket.bind(at, ec);
    if (ec)
      throw std::runtime_error("listen: cannot bind " + address + ": " + ec.message());
  }
  std::array<std::uint8_t, ratem::net::kMaxDatagram + 1> buffer{};
  std::uint64_t bad = 0;
  std::uint64_t unsealed = 0;
  int n = 0;
  // The sessions with the daemons, answered on this socket.
  std::unique_ptr<ratem::net::Sessions> sessions;
  if (keys) {
    ratem::net::SessionOptions options;
    options.role = ratem::net::SessionRole::kResults;
    sessions = std::make_unique<ratem::net::Sessions>(
        std::move(keys->self), std::move(keys->accepted), options,
        [&socket](const ratem::net::Endpoint& to, std::span<const std::uint8_t> bytes) {
          boost::system::error_code sec;
          socket.send_to(asio::buffer(bytes.data(), bytes.size()), ratem::net::ToAsio(to), 0, sec);
        },
        [](const std::string& line) { std::cerr << "ratemctl: warning: " << line << "\n"; });
  }
  const auto print = [&](std::span<const std::uint8_t> bytes, const std::string* bound) {
    std::string error;
    auto m = ratem::net::DecodeResult(bytes.data(), bytes.size(), nullptr, &error);
    if (!m && bound == nullptr && ratem::net::IsSessionDatagram(bytes)) {
      error =
          "a session's handshake or sealed datagram: the daemon's results come in sessions "
          "(give --identity with --accept, or its output.key_file)";
    }
    if (m && bound != nullptr && m->modality != *bound) {
      error = "sent as \"" + m->modality + "\" in a session of \"" + *bound + "\"";
      m.reset();
    }
    if (!m) {
      if (bad++ == 0)
        std::cerr << "ratemctl: dropped a datagram that is not a result: " << error << "\n";
      return;
    }
    std::cout << (json ? ResultJson(*m) : ResultLine(*m)) << "\n" << std::flush;
    ++n;
  };
  // One datagram off the socket (non-blocking: poll says when), printed if
  // it is a result; false when there was none.
  socket.non_blocking(true);
  const auto take = [&]() {
    udp::endpoint from;
    boost::system::error_code rec;
    const std::size_t size = socket.receive_from(asio::buffer(buffer), from, 0, rec);
    if (rec)
      return false;
    const std::span<const std::uint8_t> bytes(buffer.data(), size);
    if (!sessions) {
      print(bytes, nullptr);
      return true;
    }
    const bool sealed = sessions->Receive(
        ratem::net::FromAsio(from), bytes, SteadySeconds(), WallSeconds(),
        [&](const ratem::net::Sessions::Opened& o) { print(o.plaintext, &o.name); });
    if (!sealed && unsealed++ == 0) {
      std::cerr << "ratemctl: dropped a datagram from " << from
                << " that is not sealed in a session: are the daemon's results under keys "
                   "(output.listener_keys, output.key_file)?\n";
    }
    return true;
  };
  // Why nothing came, with sessions: what the handshakes say.
  const auto why_nothing = [&]() -> std::string {
    if (!sessions)
      return "";
    return ratem::tools::UnconfirmedHint(
        sessions->counters(),
        {.answered = " (handshakes answered, none confirmed: does the daemon accept this "
                     "listener's key, the .pub of --identity in its output.listener_keys, or its "
                     "output.key_file?)",
         .refused_before = " (",
         .refused_after = " handshakes refused, said above: is the daemon's .pub among --accept?)",
         .none = " (no handshake came: does the daemon's output.to name " + address + "?)"});
  };
  // SIGINT and SIGTERM stop the loop, after every result already in the
  // socket is printed: a pipe downstream gets everything that arrived.
  const ratem::tools::StopSignals stop(io);
  using Steady = std::chrono::steady_clock;
  Steady::time_point quiet_since = Steady::now();
  while (count == 0 || n < count) {
    io.poll();
    if (const int signal = stop.caught()) {
      const int before = n;
      while ((count == 0 || n < count) && take()) {
      }
      // Said on a terminal only: a script that keeps both streams in one
      // file reads results alone.
      if (::isatty(STDERR_FILENO) == 1) {
        std::cerr << "ratemctl: signal " << signal << ": stopped after " << n << " results ("
                  << n - before << " of them waiting in the socket)\n";
      }
      return 0;
    }
    // Slices of at most 100 ms, so that a signal between the check and
    // the poll is seen within one.
    int wait_ms = 100;
    if (timeout_ms > 0) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          quiet_since + std::chrono::milliseconds(timeout_ms) - Steady::now());
      if (left.count() <= 0) {
        std::cerr << "ratemctl: no result at " << address << " within " << timeout_ms << " ms"
                  << why_nothing() << "\n";
        return 1;
      }
      wait_ms = static_cast<int>(std::min<long long>(wait_ms, left.count()));
    }
    pollfd p{socket.native_handle(), POLLIN, 0};
    if (::poll(&p, 1, wait_ms) > 0 && take())
      quiet_since = Steady::now();
    if (sessions)
      sessions->Tick(SteadySeconds(), WallSeconds());
  }
  return 0;
}

// One refresh of watch --json: when it was asked, and per target its status
// as status --json has it (null when it did not answer).
std::string WatchJson(std::chrono::system_clock::time_point asked,
                      const std::vector<Target>& targets,
                      const std::vector<std::optional<ratem::wire::StatusReply>>& replies) {
  JsonObject j;
  j["time_unix_s"] = std::chrono::duration<double>(asked.time_since_epoch()).count();
  j["time_utc"] = IsoUtc(asked);
  JsonObject& list = j["targets"] = JsonObject::array();
  for (std::size_t i = 0; i < targets.size(); ++i) {
    JsonObject t;
    t["target"] = targets[i].text;
    t["answered"] = replies[i].has_value();
    t["status"] = replies[i] ? StatusJson(*replies[i]) : JsonObject();
    list.push_back(std::move(t));
  }
  return ratem::tools::JsonLine(j);
}

// `ratemctl watch`: refreshes `count` times (0: until killed), `interval_ms`
// apart; returns 1 if some target did not answer the last refresh, else 0.
int RunWatch(const std::vector<std::string>& target_texts, int interval_ms, int count,
             int timeout_ms, bool json) {
  asio::io_context io;
  std::vector<Target> targets;
  for (const std::string& t : target_texts)
    targets.push_back(ratem::tools::OpenStatusTarget(io, t));
  const bool tty = ::isatty(STDOUT_FILENO) == 1;
  const auto interval = std::chrono::milliseconds(interval_ms);
  Clock::time_point next = Clock::now();
  bool all_answered = true;
  for (int n = 0; count == 0 || n < count; ++n) {
    if (n > 0) {
      next += interval;
      const Clock::time_point now = Clock::now();
      if (next < now)
        next = now;  // a slow refresh does not cause a burst
      std::this_thread::sleep_until(next);
    }
    const auto asked = std::chrono::system_clock::now();
    const auto replies = ratem::tools::QueryStatus(targets, std::chrono::milliseconds(timeout_ms));
    all_answered = std::all_of(replies.begin(), replies.end(), [](const auto& r) { return r; });
    if (json) {
      std::cout << WatchJson(asked, targets, replies) << "\n" << std::flush;
      continue;
    }
    std::string view;
    if (targets.size() == 1) {
      view = replies[0] ? ToText(*replies[0])
                        : "no answer from " + targets[0].text + " within " +
                              std::to_string(timeout_ms) + " ms\n";
    } else {
      view = ToTable(targets, replies);
    }
    if (tty) {
      std::cout << "\033[H\033[2J" << view << std::flush;
    } else {
      std::cout << (n > 0 ? "\n" : "") << view << std::flush;
    }
  }
  return all_answered ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ratemctl: status of ratemd daemons, read from their status UDP port."};
  app.require_subcommand(1);

  std::string status_target;
  bool json = false;
  int timeout_ms = 1000;
  CLI::App* status = app.add_subcommand("status", "print the status of one daemon");
  status->add_option("--target", status_target, "HOST:PORT of the daemon's status port")
      ->required();
  status->add_flag("--json", json, "one JSON object on one line");
  status->add_option("--timeout-ms", timeout_ms, "milliseconds to wait per try (two tries)")
      ->capture_default_str()
      ->check(CLI::Range(1, 600000));

  std::vector<std::string> watch_targets;
  int interval_ms = 1000;
  int count = 0;
  int watch_timeout_ms = 1000;
  bool watch_json = false;
  CLI::App* watch =
      app.add_subcommand("watch", "refresh the status of one or more daemons periodically");
  watch->footer(kTableHelp);
  watch->add_option("--target", watch_targets, "HOST:PORT of a status port (may repeat)")
      ->required();
  watch->add_option("--interval-ms", interval_ms, "milliseconds between refreshes")
      ->capture_default_str()
      ->check(CLI::Range(1, 3600000));
  watch->add_option("--count", count, "refreshes before exiting; 0: until interrupted")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  watch->add_option("--timeout-ms", watch_timeout_ms, "milliseconds to wait per try (two tries)")
      ->capture_default_str()
      ->check(CLI::Range(1, 600000));
  watch->add_flag("--json", watch_json, "one JSON object per refresh, on one line (below)");

  ListenArgs listen_args;
  CLI::App* listen = app.add_subcommand(
      "listen", "print the results a daemon publishes (output.to), one line each, as they come");
  listen
      ->add_option("ADDR", listen_args.address,
                   "HOST:PORT to receive at (a daemon's output.to, or "
                   "its output.multicast group)")
      ->required();
  listen->add_flag("--json", listen_args.json, "one JSON object per line");
  listen->add_option("--count", listen_args.count, "results before exiting; 0: until interrupted")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  listen
      ->add_option("--timeout-ms", listen_args.timeout_ms,
                   "exit 1 when no result comes for this long; 0: wait for ever")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  listen
      ->add_option("--interface", listen_args.interface,
                   "IPv4 address of the interface to join a multicast group on")
      ->capture_default_str();
  ratem::tools::AddSessionFlags(*listen, listen_args.session,
                                "the daemons' output.key_file (the shared-key mode): take "
                                "results in sessions under it only",
                                "this listener's secret identity file (ratemctl keygen "
                                "--identity): take results in sessions only; the daemons list "
                                "FILE.pub in output.listener_keys");

  std::string key_out;
  std::string identity_name;
  CLI::App* keygen = app.add_subcommand(
      "keygen",
      "write a new random 32-byte key (net.key_file, input.key_file) with mode 0600, or with "
      "--identity NAME a new identity (identity.key_file, a tool's --identity) and its .pub");
  keygen->add_option("FILE", key_out, "the file to create; an existing file is not replaced")
      ->required();
  keygen->add_option("--identity", identity_name,
                     "write the identity NAME (a daemon's node.name, or a tool's sender name) "
                     "to FILE (secret, mode 0600) and its public half to FILE.pub");

  ratem::tools::MapArgs map_args;
  CLI::App* map = app.add_subcommand(
      "map", "draw the learned graph of a snapshot (Graphviz DOT, PNG), or lay it over the world");
  map->add_option("SNAPSHOT", map_args.snapshot, "a snapshot file (snapshot.path)")
      ->required()
      ->check(CLI::ExistingFile);
  map->add_option("--dot", map_args.dot, "write the DOT text to FILE ('-': standard output)");
  map->add_option("--png", map_args.png, "render it to FILE with graphviz");
  map->add_option("--poses", map_args.poses,
                  "ratem-world's poses CSV: lay each receptor at its mean pose (with --results)");
  map->add_option("--results", map_args.results,
                  "ratemctl listen --json output of the same run: which receptor won when");
  map->add_option("--walls", map_args.walls, "ratem-world's walls CSV, drawn under the receptors");
  map->add_option("--min-weight", map_args.min_weight, "leave out edges lighter than this")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  map->add_option("--max-px", map_args.max_px,
                  "the PNG's largest side, pixels: a larger drawing is scaled down (a graph of "
                  "more than " +
                      std::to_string(ratem::tools::kMaxDotNodes) +
                      " nodes is laid out by sfdp, one laid over the world at a scale that fits)")
      ->capture_default_str()
      ->check(CLI::Range(200, 32767));

  if (const std::optional<int> code = ratem::tools::ParseCommandLine(app, argc, argv, kTool))
    return *code;

  return ratem::tools::RunTool(kTool, [&] {
    if (keygen->parsed() && keygen->count("--identity") > 0) {
      if (!ratem::IsValidModalityName(identity_name)) {
        throw UsageError("keygen: identity name '" + identity_name +
                         "' is not 1 to 32 of [A-Za-z0-9_.-]");
      }
      ratem::net::WriteNewIdentity(key_out, identity_name);
      std::cerr << "ratemctl: wrote the identity " << identity_name << " to " << key_out
                << " (secret, mode 0600: keep it on this host, as identity.key_file or a tool's "
                   "--identity) and "
                << key_out << ".pub (public: copy it to each host that is to accept "
                << identity_name
                << ", into its net.peer_keys, input.sensor_keys or output.listener_keys, or a "
                   "tool's --accept)\n";
      return 0;
    }
    if (keygen->parsed()) {
      ratem::net::WriteNewKeyFile(key_out);
      std::cerr << "ratemctl: wrote a new key to " << key_out
                << " (mode 0600); give the same file to every daemon and feeder\n";
      return 0;
    }
    if (map->parsed())
      return ratem::tools::RunMap(map_args);
    if (listen->parsed())
      return RunListen(listen_args);
    if (status->parsed())
      return RunStatus(status_target, json, timeout_ms);
    return RunWatch(watch_targets, interval_ms, count, watch_timeout_ms, watch_json);
  });
}
