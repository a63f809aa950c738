#include "daemon_options.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <boost/asio/ip/address.hpp>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <optional>
#include <stdexcept>

#include "common/options_error.h"
#include "config/algorithm_config.h"
#include "net/codec.h"
#include "net/endpoint.h"
#include "net/identity.h"

namespace ratem::daemon {
namespace {

void BindSize(config::Schema& s, const std::string& key, std::size_t* target,
              const std::string& help) {
  s.BindCustom(
      key,
      [target](const config::Value& v) {
        if (v.kind != config::Value::Kind::kInteger || v.integer < 0) {
          throw std::invalid_argument("expected a non-negative integer");
        }
        *target = static_cast<std::size_t>(v.integer);
      },
      help, "integer", std::to_string(*target));
}

void RequireHostPort(const std::string& key, const std::string& value, bool allow_empty) {
  if (allow_empty && value.empty())
    return;
  Require(net::ParseHostPort(value).has_value(), key, "must be host:port with port 1..65535",
          "'" + value + "'");
}

bool IsLoopback(const std::string& host) {
  if (host == "localhost")
    return true;
  boost::system::error_code ec;
  const auto a = boost::asio::ip::make_address(host, ec);
  return !ec && a.is_loopback();
}

// Without a key, an address off loopback needs allow_unauthenticated.
void RequireKeyOffLoopback(const std::string& key, const std::string& value,
                           const std::string& key_file, const std::string& section, bool allowed) {
  if (!key_file.empty() || allowed || value.empty())
    return;
  const auto hp = net::ParseHostPort(value);
  if (hp && !IsLoopback(hp->host)) {
    throw OptionsError(key, "'" + value + "' is not a loopback address, and " + section +
                                ".key_file is not set: anyone who reaches it could control the "
                                "daemon. Set " +
                                section + ".key_file (ratemctl keygen FILE writes one) or " +
                                section + ".allow_unauthenticated = true");
  }
}

}  // namespace

void BindDaemonOptions(config::Schema& s, DaemonOptions* o) {
  s.Bind("node.name", &o->node.name, "modality name, unique among the peers ([A-Za-z0-9_.-])");
  BindSize(s, "node.h_window", &o->node.h_window, "local events in the window of H");
  BindSize(s, "node.warmup", &o->node.warmup, "first local events not scored");
  s.Bind("net.listen", &o->net.listen, "host:port where peer datagrams arrive");
  s.Bind("net.peers", &o->net.peers, "host:port of peers to greet on start (flag may repeat)");
  s.Bind("net.multicast", &o->net.multicast, "group:port for discovery; empty: none");
  s.Bind("net.interface", &o->net.interface, "IPv4 address of the interface for multicast");
  s.Bind("net.heartbeat_ms", &o->net.heartbeat_ms, "milliseconds between heartbeats");
  s.Bind("net.peer_timeout_ms", &o->net.peer_timeout_ms,
         "a peer not heard for this many milliseconds is not alive");
  s.Bind("net.key_file", &o->net.key_file,
         "file of the peers' shared 32-byte key (ratemctl keygen): sessions under it; instead of "
         "net.peer_keys; neither: no authentication, loopback only");
  s.Bind("net.peer_keys", &o->net.peer_keys,
         "public identity files of the peers (ratemctl keygen --identity); sessions under "
         "identity.key_file; instead of net.key_file");
  s.Bind("net.allow_unauthenticated", &o->net.allow_unauthenticated,
         "without net.peer_keys or net.key_file, allow a listen or multicast address off loopback");
  s.Bind("net.max_peers", &o->net.max_peers, "peers kept, alive or not, 1..4096");
  s.Bind("net.max_candidates", &o->net.max_candidates,
         "addresses learned from Hellos still to greet, 0..4096");
  s.Bind("net.candidate_tries", &o->net.candidate_tries,
         "greetings of a learned address before giving up, 1..100");
  s.Bind("net.forget_after_s", &o->net.forget_after_s,
         "a peer not alive for this many seconds is forgotten");
  s.Bind("status.listen", &o->status.listen, "host:port of the status port");
  s.Bind("status.rate_hz", &o->status.rate_hz,
         "status replies per second per source address (bursts of as many)");
  s.Bind("status.max_sources", &o->status.max_sources,
         "source addresses the status rate limit tracks, 1..65536");
  s.Bind("status.max_replies_hz", &o->status.max_replies_hz,
         "status replies per second over all sources together (bursts of as many), 1..100000");
  s.Bind("input.listen", &o->input.listen, "host:port of the sensor port");
  s.Bind("input.use_sample_time", &o->input.use_sample_time,
         "date inputs by their own timestamp t_s instead of on arrival");
  s.Bind("input.deadline_us", &o->input.deadline_us,
         "microseconds; an input processed slower is a deadline miss");
  s.Bind("input.key_file", &o->input.key_file,
         "file of the sensor port's shared 32-byte key: sessions under it; instead of "
         "input.sensor_keys; neither: no authentication, loopback only");
  s.Bind("input.sensor_keys", &o->input.sensor_keys,
         "public identity files of the feeders; instead of input.key_file");
  s.Bind("input.allow_unauthenticated", &o->input.allow_unauthenticated,
         "without input.sensor_keys or input.key_file, allow a listen address off loopback");
  s.Bind("input.max_skew_s", &o->input.max_skew_s,
         "an input or activation time further than this from the clock (with sample time: from "
         "where the last 32 inputs put the sample clock) is refused");
  s.Bind("input.max_senders", &o->input.max_senders,
         "senders on the sensor port with a replay window each, 1..1024");
  s.Bind("output.to", &o->output.to,
         "host:port of a consumer of the results, one datagram per event (flag may repeat)");
  s.Bind("output.multicast", &o->output.multicast, "group:port for the results; empty: none");
  s.Bind("output.interface", &o->output.interface,
         "IPv4 address of the interface for output.multicast");
  s.Bind("output.ttl", &o->output.ttl, "multicast TTL of the results, 0..32");
  s.Bind("output.key_file", &o->output.key_file,
         "file of a 32-byte key: results travel in sessions under it (ratemctl listen "
         "--key-file); empty: none");
  s.Bind("output.listener_keys", &o->output.listener_keys,
         "public identity files of the listeners of output.to; instead of output.key_file");
  s.Bind("identity.key_file", &o->identity.key_file,
         "this daemon's secret identity file, named node.name (ratemctl keygen --identity); "
         "written at first start when relative and missing");
  s.Bind("session.rekey_after_s", &o->session.rekey_after_s,
         "seconds after which the initiator of a session starts a new one, 1..86400");
  s.Bind("session.reject_after_s", &o->session.reject_after_s,
         "seconds after which a session is used no longer, above session.rekey_after_s");
  s.Bind("session.handshake_rate_hz", &o->session.handshake_rate_hz,
         "handshakes checked per second over all sources; beyond half of it a cookie is asked");
  s.Bind("session.max_clock_skew_s", &o->session.max_clock_skew_s,
         "a handshake whose wall clock is further than this from ours is refused");
  config::BindClusteringOptions(s, &o->node.clustering);
  config::BindMappingOptions(s, &o->node.mapping, &o->node.fusion);
  s.Bind("snapshot.path", &o->snapshot.path, "file of the learned map; empty: no persistence");
  s.Bind("snapshot.interval_s", &o->snapshot.interval_s,
         "seconds between snapshots; 0: only on clean stop");
  s.Bind("realtime.priority", &o->realtime.priority, "SCHED_FIFO priority 1..99; 0: off");
  s.Bind("realtime.cpu", &o->realtime.cpu, "CPU to pin the loop to; -1: none");
  s.Bind("realtime.mlockall", &o->realtime.mlockall, "lock all memory (mlockall)");
}

void Validate(const DaemonOptions& o) {
  node::Validate(o.node);
  RequireHostPort("net.listen", o.net.listen, false);
  for (const std::string& p : o.net.peers)
    RequireHostPort("net.peers", p, false);
  RequireHostPort("net.multicast", o.net.multicast, true);
  Require(!o.net.interface.empty(), "net.interface", "must be an IPv4 address", "''");
  Require(o.net.heartbeat_ms >= 10 && o.net.heartbeat_ms <= 60000, "net.heartbeat_ms",
          "must lie in 10..60000", o.net.heartbeat_ms);
  Require(o.net.peer_timeout_ms > o.net.heartbeat_ms, "net.peer_timeout_ms",
          "must exceed net.heartbeat_ms", o.net.peer_timeout_ms);
  Require(o.net.max_peers >= 1 && o.net.max_peers <= 4096, "net.max_peers", "must lie in 1..4096",
          o.net.max_peers);
  Require(o.net.max_candidates >= 0 && o.net.max_candidates <= 4096, "net.max_candidates",
          "must lie in 0..4096", o.net.max_candidates);
  Require(o.net.candidate_tries >= 1 && o.net.candidate_tries <= 100, "net.candidate_tries",
          "must lie in 1..100", o.net.candidate_tries);
  Require(o.net.forget_after_s * 1000 >= o.net.peer_timeout_ms, "net.forget_after_s",
          "must be at least net.peer_timeout_ms", o.net.forget_after_s);
  RequireHostPort("status.listen", o.status.listen, false);
  Require(o.status.rate_hz >= 1 && o.status.rate_hz <= 100000, "status.rate_hz",
          "must lie in 1..100000", o.status.rate_hz);
  Require(o.status.max_sources >= 1 && o.status.max_sources <= 65536, "status.max_sources",
          "must lie in 1..65536", o.status.max_sources);
  Require(o.status.max_replies_hz >= 1 && o.status.max_replies_hz <= 100000,
          "status.max_replies_hz", "must lie in 1..100000", o.status.max_replies_hz);
  RequireHostPort("input.listen", o.input.listen, false);
  Require(o.input.deadline_us > 0, "input.deadline_us", "must be > 0", o.input.deadline_us);
  Require(o.input.max_skew_s > 0, "input.max_skew_s", "must be > 0", o.input.max_skew_s);
  Require(o.input.max_senders >= 1 && o.input.max_senders <= 1024, "input.max_senders",
          "must lie in 1..1024", o.input.max_senders);
  for (const std::string& t : o.output.to)
    RequireHostPort("output.to", t, false);
  RequireHostPort("output.multicast", o.output.multicast, true);
  if (!o.output.multicast.empty()) {
    const auto hp = net::ParseHostPort(o.output.multicast);
    boost::system::error_code ec;
    const auto group = boost::asio::ip::make_address(hp->host, ec);
    Require(!ec && group.is_v4() && group.is_multicast(), "output.multicast",
            "must be an IPv4 multicast group:port", "'" + o.output.multicast + "'");
    const auto interface = boost::asio::ip::make_address(o.output.interface, ec);
    Require(!ec && interface.is_v4(), "output.interface", "must be an IPv4 address",
            "'" + o.output.interface + "'");
  }
  Require(o.output.ttl >= 0 && o.output.ttl <= 32, "output.ttl", "must lie in 0..32", o.output.ttl);
  // Sessions: a shared key or identities per port, not both.
  const auto one_mode = [](const std::string& keys, const std::vector<std::string>& list,
                           const std::string& file, const std::string& file_key) {
    Require(list.empty() || file.empty(), keys,
            "and " + file_key + " are both set: a port has identities or a shared key, not both",
            "'" + file + "'");
    for (const std::string& f : list)
      Require(!f.empty(), keys, "holds an empty file name", "''");
  };
  one_mode("net.peer_keys", o.net.peer_keys, o.net.key_file, "net.key_file");
  one_mode("input.sensor_keys", o.input.sensor_keys, o.input.key_file, "input.key_file");
  one_mode("output.listener_keys", o.output.listener_keys, o.output.key_file, "output.key_file");
  const bool identities =
      !o.net.peer_keys.empty() || !o.input.sensor_keys.empty() || !o.output.listener_keys.empty();
  Require(!identities || !o.identity.key_file.empty(), "identity.key_file",
          "must be set: net.peer_keys, input.sensor_keys or output.listener_keys needs this "
          "daemon's own identity (ratemctl keygen --identity NAME FILE)",
          "''");
  const bool peer_sessions = !o.net.peer_keys.empty() || !o.net.key_file.empty();
  Require(!peer_sessions || o.net.multicast.empty(), "net.multicast",
          "carries no sessions: with net.key_file or net.peer_keys, list the peers in net.peers",
          "'" + o.net.multicast + "'");
  const bool output_sessions = !o.output.listener_keys.empty() || !o.output.key_file.empty();
  Require(!output_sessions || o.output.multicast.empty(), "output.multicast",
          "carries no sessions: with output.key_file or output.listener_keys, list the listeners "
          "in output.to",
          "'" + o.output.multicast + "'");
  const SessionTuning& st = o.session;
  Require(st.rekey_after_s >= 1 && st.rekey_after_s <= 86400, "session.rekey_after_s",
          "must lie in 1..86400", st.rekey_after_s);
  Require(st.reject_after_s > st.rekey_after_s && st.reject_after_s <= 2 * 86400,
          "session.reject_after_s", "must exceed session.rekey_after_s (and be at most 172800)",
          st.reject_after_s);
  Require(st.handshake_rate_hz >= 1 && st.handshake_rate_hz <= 100000, "session.handshake_rate_hz",
          "must lie in 1..100000", st.handshake_rate_hz);
  Require(st.max_clock_skew_s >= 1 && st.max_clock_skew_s <= 86400 * 366,
          "session.max_clock_skew_s", "must lie in 1..31622400", st.max_clock_skew_s);
  const std::string peer_auth = peer_sessions ? "sessions" : "";
  RequireKeyOffLoopback("net.listen", o.net.listen, peer_auth, "net", o.net.allow_unauthenticated);
  if (!o.net.multicast.empty())
    RequireKeyOffLoopback("net.interface", o.net.interface + ":1", peer_auth, "net",
                          o.net.allow_unauthenticated);
  RequireKeyOffLoopback("input.listen", o.input.listen,
                        o.input.sensor_keys.empty() && o.input.key_file.empty() ? "" : "sessions",
                        "input", o.input.allow_unauthenticated);
  Require(o.snapshot.interval_s >= 0, "snapshot.interval_s", "must be >= 0", o.snapshot.interval_s);
  Require(o.realtime.priority >= 0 && o.realtime.priority <= 99, "realtime.priority",
          "must lie in 0..99", o.realtime.priority);
  Require(o.realtime.cpu >= -1, "realtime.cpu", "must be -1 or a CPU number", o.realtime.cpu);
}

StateDir FindStateDir(const std::string& state_dir_flag) {
  if (!state_dir_flag.empty())
    return {state_dir_flag, "--state-dir"};
  const auto env = [](const char* name) -> std::string {
    const char* v = std::getenv(name);
    return v != nullptr ? v : "";
  };
  if (const std::string d = env("STATE_DIRECTORY"); !d.empty()) {
    // systemd sets a colon-separated list when a unit names several.
    return {d.substr(0, d.find(':')), "$STATE_DIRECTORY, systemd's StateDirectory="};
  }
  if (const std::string d = env("XDG_STATE_HOME"); !d.empty() && d.front() == '/')
    return {d + "/ratem", "$XDG_STATE_HOME/ratem"};
  if (const std::string h = env("HOME"); !h.empty())
    return {h + "/.local/state/ratem", "$HOME/.local/state/ratem (XDG's default state directory)"};
  throw std::runtime_error(
      "no state directory for the config's relative paths: give --state-dir DIR "
      "(or set XDG_STATE_HOME or HOME)");
}

namespace {

// Writes a new key at `path` unless a file is there already; true when it
// wrote one. The key goes to a file of its own first, then is linked into
// place: link(2) fails if `path` exists, so two daemons starting at once
// end up with the same key, never half of one.
bool WriteKeyIfMissing(const std::string& path) {
  if (::access(path.c_str(), F_OK) == 0)
    return false;
  const std::string aside = path + ".new-" + std::to_string(::getpid());
  ::unlink(aside.c_str());
  net::WriteNewKeyFile(aside);
  const int linked = ::link(aside.c_str(), path.c_str());
  const int error = errno;
  ::unlink(aside.c_str());
  if (linked == 0)
    return true;
  if (error == EEXIST)
    return false;
  throw std::runtime_error("key file " + path + ": " + std::strerror(error));
}

}  // namespace

std::vector<std::string> ResolveStatePaths(DaemonOptions& o, const std::string& state_dir_flag) {
  namespace fs = std::filesystem;
  enum class Kind { kKey, kIdentity, kOther };
  std::vector<std::pair<std::string*, Kind>> paths = {{&o.net.key_file, Kind::kKey},
                                                      {&o.input.key_file, Kind::kKey},
                                                      {&o.output.key_file, Kind::kKey},
                                                      {&o.identity.key_file, Kind::kIdentity},
                                                      {&o.snapshot.path, Kind::kOther}};
  for (auto* list : {&o.net.peer_keys, &o.input.sensor_keys, &o.output.listener_keys}) {
    for (std::string& f : *list)
      paths.emplace_back(&f, Kind::kOther);
  }
  std::vector<std::string> lines;
  std::optional<StateDir> found;
  for (const auto& [value, kind] : paths) {
    if (value->empty() || fs::path(*value).is_absolute())
      continue;
    if (!found) {
      found = FindStateDir(state_dir_flag);
      const StateDir& dir = *found;
      std::error_code ec;
      if (!fs::is_directory(dir.path)) {
        fs::create_directories(dir.path, ec);
        if (ec)
          throw std::runtime_error("state directory " + dir.path + " (" + dir.why +
                                   "): cannot create it: " + ec.message());
        ::chmod(dir.path.c_str(), 0700);
      }
      lines.push_back("relative paths are under the state directory " + dir.path + " (" + dir.why +
                      ")");
    }
    *value = (fs::path(found->path) / *value).string();
    if (kind == Kind::kKey && WriteKeyIfMissing(*value)) {
      lines.push_back("wrote a new key to " + *value +
                      " (mode 0600): give the same file to this daemon's peers and feeders "
                      "(ratem-feed --key-file)");
    }
    if (kind == Kind::kIdentity && ::access(value->c_str(), F_OK) != 0) {
      net::WriteNewIdentity(*value, o.node.name);
      lines.push_back("wrote a new identity \"" + o.node.name + "\" to " + *value +
                      " (mode 0600) and its public half to " + *value +
                      ".pub: list that file in the peers' net.peer_keys (or the feeders' "
                      "--accept, the listeners' --accept)");
    }
  }
  return lines;
}

}  // namespace ratem::daemon
