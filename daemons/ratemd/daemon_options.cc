#include "daemon_options.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <boost/asio/ip/address.hpp>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <optional>
#include <stdexcept>

#include "common/option_table.h"
#include "common/options_error.h"
#include "config/algorithm_config.h"
#include "config/option_binding.h"
#include "net/codec.h"
#include "net/endpoint.h"
#include "net/identity.h"

namespace ratem::daemon {
namespace {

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

// The daemon's own keys, one table per section; the algorithm's keys are
// bound beside them (BindDaemonOptions). Ranges that depend on other keys,
// addresses and the session modes stay in Validate; the node's are checked
// by node::Validate. None enters the snapshot fingerprint.
using Node = node::NodeOptions;
const OptionSpec<Node> kNode[] = {
    {"node.name", StringField<Node>{&Node::name}, Range::Any(),
     "modality name, unique among the peers ([A-Za-z0-9_.-])"},
    {"node.h_window", Uint64Field<Node>{&Node::h_window}, Range::Any(),
     "local events in the window of H"},
    {"node.warmup", Uint64Field<Node>{&Node::warmup}, Range::Any(),
     "first local events not scored"},
};

using Net = NetOptions;
const OptionSpec<Net> kNet[] = {
    {"net.listen", StringField<Net>{&Net::listen}, Range::Any(),
     "host:port where peer datagrams arrive"},
    {"net.peers", StringListField<Net>{&Net::peers}, Range::Any(),
     "host:port of peers to greet on start (flag may repeat)"},
    {"net.multicast", StringField<Net>{&Net::multicast}, Range::Any(),
     "group:port for discovery; empty: none"},
    {"net.interface", StringField<Net>{&Net::interface}, Range::Any(),
     "IPv4 address of the interface for multicast"},
    {"net.heartbeat_ms", IntField<Net>{&Net::heartbeat_ms}, Range::Closed(10, 60000),
     "milliseconds between heartbeats"},
    {"net.peer_timeout_ms", IntField<Net>{&Net::peer_timeout_ms}, Range::Any(),
     "a peer not heard for this many milliseconds is not alive; above net.heartbeat_ms"},
    {"net.key_file", StringField<Net>{&Net::key_file}, Range::Any(),
     "file of the peers' shared 32-byte key (ratemctl keygen): sessions under it; instead of "
     "net.peer_keys; neither: no authentication, loopback only"},
    {"net.peer_keys", StringListField<Net>{&Net::peer_keys}, Range::Any(),
     "public identity files of the peers (ratemctl keygen --identity); sessions under "
     "identity.key_file; instead of net.key_file"},
    {"net.allow_unauthenticated", BoolField<Net>{&Net::allow_unauthenticated}, Range::Any(),
     "without net.peer_keys or net.key_file, allow a listen or multicast address off loopback"},
    {"net.max_peers", IntField<Net>{&Net::max_peers}, Range::Closed(1, 4096),
     "peers kept, alive or not"},
    {"net.max_candidates", IntField<Net>{&Net::max_candidates}, Range::Closed(0, 4096),
     "addresses learned from Hellos still to greet"},
    {"net.candidate_tries", IntField<Net>{&Net::candidate_tries}, Range::Closed(1, 100),
     "greetings of a learned address before giving up"},
    {"net.forget_after_s", FloatField<Net>{&Net::forget_after_s}, Range::Any(),
     "a peer not alive for this many seconds is forgotten; at least net.peer_timeout_ms"},
};

using Status = StatusOptions;
const OptionSpec<Status> kStatus[] = {
    {"status.listen", StringField<Status>{&Status::listen}, Range::Any(),
     "host:port of the status port"},
    {"status.rate_hz", FloatField<Status>{&Status::rate_hz}, Range::Closed(1, 100000),
     "status replies per second per source address (bursts of as many)"},
    {"status.max_sources", IntField<Status>{&Status::max_sources}, Range::Closed(1, 65536),
     "source addresses the status rate limit tracks"},
    {"status.max_replies_hz", FloatField<Status>{&Status::max_replies_hz}, Range::Closed(1, 100000),
     "status replies per second over all sources together (bursts of as many)"},
};

using Input = InputOptions;
const OptionSpec<Input> kInput[] = {
    {"input.listen", StringField<Input>{&Input::listen}, Range::Any(),
     "host:port of the sensor port"},
    {"input.use_sample_time", BoolField<Input>{&Input::use_sample_time}, Range::Any(),
     "date inputs by their own timestamp t_s instead of on arrival"},
    {"input.deadline_us", IntField<Input>{&Input::deadline_us}, Range::Above(0),
     "microseconds; an input processed slower is a deadline miss"},
    {"input.key_file", StringField<Input>{&Input::key_file}, Range::Any(),
     "file of the sensor port's shared 32-byte key: sessions under it; instead of "
     "input.sensor_keys; neither: no authentication, loopback only"},
    {"input.sensor_keys", StringListField<Input>{&Input::sensor_keys}, Range::Any(),
     "public identity files of the feeders; instead of input.key_file"},
    {"input.allow_unauthenticated", BoolField<Input>{&Input::allow_unauthenticated}, Range::Any(),
     "without input.sensor_keys or input.key_file, allow a listen address off loopback"},
    {"input.max_skew_s", FloatField<Input>{&Input::max_skew_s}, Range::Above(0),
     "an input or activation time further than this from the clock (with sample time: from "
     "where the last 32 inputs put the sample clock) is refused"},
    {"input.max_senders", IntField<Input>{&Input::max_senders}, Range::Closed(1, 1024),
     "senders on the sensor port with a replay window each"},
};

using Output = OutputOptions;
const OptionSpec<Output> kOutput[] = {
    {"output.to", StringListField<Output>{&Output::to}, Range::Any(),
     "host:port of a consumer of the results, one datagram per event (flag may repeat)"},
    {"output.multicast", StringField<Output>{&Output::multicast}, Range::Any(),
     "group:port for the results; empty: none"},
    {"output.interface", StringField<Output>{&Output::interface}, Range::Any(),
     "IPv4 address of the interface for output.multicast"},
    {"output.ttl", IntField<Output>{&Output::ttl}, Range::Closed(0, 32),
     "multicast TTL of the results"},
    {"output.key_file", StringField<Output>{&Output::key_file}, Range::Any(),
     "file of a 32-byte key: results travel in sessions under it (ratemctl listen --key-file); "
     "empty: none"},
    {"output.listener_keys", StringListField<Output>{&Output::listener_keys}, Range::Any(),
     "public identity files of the listeners of output.to; instead of output.key_file"},
};

using Identity = IdentityOptions;
const OptionSpec<Identity> kIdentity[] = {
    {"identity.key_file", StringField<Identity>{&Identity::key_file}, Range::Any(),
     "this daemon's secret identity file, named node.name (ratemctl keygen --identity); written "
     "at first start when relative and missing"},
};

using Session = SessionTuning;
const OptionSpec<Session> kSession[] = {
    {"session.rekey_after_s", FloatField<Session>{&Session::rekey_after_s},
     Range::Closed(1, 86400, "seconds"),
     "seconds after which the initiator of a session starts a new one"},
    {"session.reject_after_s", FloatField<Session>{&Session::reject_after_s},
     Range::Closed(1, 172800, "seconds"),
     "seconds after which a session is used no longer, above session.rekey_after_s"},
    {"session.handshake_rate_hz", FloatField<Session>{&Session::handshake_rate_hz},
     Range::Closed(1, 100000),
     "handshakes checked per second over all sources; beyond half of it a cookie is asked"},
    {"session.max_clock_skew_s", FloatField<Session>{&Session::max_clock_skew_s},
     Range::Closed(1, 31622400, "seconds"),
     "a handshake whose wall clock is further than this from ours is refused"},
};

using Snapshot = SnapshotOptions;
const OptionSpec<Snapshot> kSnapshot[] = {
    {"snapshot.path", StringField<Snapshot>{&Snapshot::path}, Range::Any(),
     "file of the learned map; empty: no persistence"},
    {"snapshot.interval_s", FloatField<Snapshot>{&Snapshot::interval_s},
     Range::AtLeast(0, "seconds"), "seconds between snapshots; 0: only on clean stop"},
};

using Realtime = RealtimeOptions;
const OptionSpec<Realtime> kRealtime[] = {
    {"realtime.priority", IntField<Realtime>{&Realtime::priority}, Range::Closed(0, 99),
     "SCHED_FIFO priority; 0: off"},
    {"realtime.cpu", IntField<Realtime>{&Realtime::cpu}, Range::AtLeast(-1),
     "CPU to pin the loop to; -1: none"},
    {"realtime.mlockall", BoolField<Realtime>{&Realtime::mlockall}, Range::Any(),
     "lock all memory (mlockall)"},
};

// Names every member, so that a new one fails to compile here until its
// table (and this list) has it.
[[maybe_unused]] void EveryMemberIsInATable(const DaemonOptions& o) {
  [[maybe_unused]] const auto& [node, net, status, input, output, identity, session, snapshot,
                                realtime] = o;
  // name, the algorithm's three (their own tables), h_window, warmup.
  [[maybe_unused]] const auto& [k1, k2, k3, k4, k5, k6] = o.node;
  static_assert(std::size(kNode) == 3);
  [[maybe_unused]] const auto& [n1, n2, n3, n4, n5, n6, n7, n8, n9, n10, n11, n12, n13] = o.net;
  static_assert(std::size(kNet) == 13);
  [[maybe_unused]] const auto& [s1, s2, s3, s4] = o.status;
  static_assert(std::size(kStatus) == 4);
  [[maybe_unused]] const auto& [i1, i2, i3, i4, i5, i6, i7, i8] = o.input;
  static_assert(std::size(kInput) == 8);
  [[maybe_unused]] const auto& [o1, o2, o3, o4, o5, o6] = o.output;
  static_assert(std::size(kOutput) == 6);
  [[maybe_unused]] const auto& [d1] = o.identity;
  static_assert(std::size(kIdentity) == 1);
  [[maybe_unused]] const auto& [t1, t2, t3, t4] = o.session;
  static_assert(std::size(kSession) == 4);
  [[maybe_unused]] const auto& [p1, p2] = o.snapshot;
  static_assert(std::size(kSnapshot) == 2);
  [[maybe_unused]] const auto& [r1, r2, r3] = o.realtime;
  static_assert(std::size(kRealtime) == 3);
}

}  // namespace

void BindDaemonOptions(config::Schema& s, DaemonOptions* o) {
  config::BindOptions(s, OptionTable<Node>(kNode), &o->node);
  config::BindOptions(s, OptionTable<Net>(kNet), &o->net);
  config::BindOptions(s, OptionTable<Status>(kStatus), &o->status);
  config::BindOptions(s, OptionTable<Input>(kInput), &o->input);
  config::BindOptions(s, OptionTable<Output>(kOutput), &o->output);
  config::BindOptions(s, OptionTable<Identity>(kIdentity), &o->identity);
  config::BindOptions(s, OptionTable<Session>(kSession), &o->session);
  config::BindClusteringOptions(s, &o->node.clustering);
  config::BindMappingOptions(s, &o->node.mapping, &o->node.fusion);
  config::BindOptions(s, OptionTable<Snapshot>(kSnapshot), &o->snapshot);
  config::BindOptions(s, OptionTable<Realtime>(kRealtime), &o->realtime);
}

void Validate(const DaemonOptions& o) {
  node::Validate(o.node);
  ValidateRanges(OptionTable<Net>(kNet), o.net);
  ValidateRanges(OptionTable<Status>(kStatus), o.status);
  ValidateRanges(OptionTable<Input>(kInput), o.input);
  ValidateRanges(OptionTable<Output>(kOutput), o.output);
  ValidateRanges(OptionTable<Session>(kSession), o.session);
  ValidateRanges(OptionTable<Snapshot>(kSnapshot), o.snapshot);
  ValidateRanges(OptionTable<Realtime>(kRealtime), o.realtime);
  RequireHostPort("net.listen", o.net.listen, false);
  for (const std::string& p : o.net.peers)
    RequireHostPort("net.peers", p, false);
  RequireHostPort("net.multicast", o.net.multicast, true);
  Require(!o.net.interface.empty(), "net.interface", "must be an IPv4 address", "''");
  Require(o.net.peer_timeout_ms > o.net.heartbeat_ms, "net.peer_timeout_ms",
          "must exceed net.heartbeat_ms", o.net.peer_timeout_ms);
  Require(o.net.forget_after_s * 1000 >= o.net.peer_timeout_ms, "net.forget_after_s",
          "must be at least net.peer_timeout_ms", o.net.forget_after_s);
  RequireHostPort("status.listen", o.status.listen, false);
  RequireHostPort("input.listen", o.input.listen, false);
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
  Require(st.reject_after_s > st.rekey_after_s, "session.reject_after_s",
          "must exceed session.rekey_after_s", st.reject_after_s);
  const std::string peer_auth = peer_sessions ? "sessions" : "";
  RequireKeyOffLoopback("net.listen", o.net.listen, peer_auth, "net", o.net.allow_unauthenticated);
  if (!o.net.multicast.empty())
    RequireKeyOffLoopback("net.interface", o.net.interface + ":1", peer_auth, "net",
                          o.net.allow_unauthenticated);
  RequireKeyOffLoopback("input.listen", o.input.listen,
                        o.input.sensor_keys.empty() && o.input.key_file.empty() ? "" : "sessions",
                        "input", o.input.allow_unauthenticated);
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
