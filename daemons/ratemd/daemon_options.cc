#include "daemon_options.h"

#include "common/options_error.h"
#include "config/algorithm_config.h"
#include "net/codec.h"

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
  s.Bind("status.listen", &o->status.listen, "host:port of the status port");
  s.Bind("input.listen", &o->input.listen, "host:port of the sensor port");
  s.Bind("input.use_sample_time", &o->input.use_sample_time,
         "date inputs by their own timestamp t_s instead of on arrival");
  s.Bind("input.deadline_us", &o->input.deadline_us,
         "microseconds; an input processed slower is a deadline miss");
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
  RequireHostPort("status.listen", o.status.listen, false);
  RequireHostPort("input.listen", o.input.listen, false);
  Require(o.input.deadline_us > 0, "input.deadline_us", "must be > 0", o.input.deadline_us);
  Require(o.snapshot.interval_s >= 0, "snapshot.interval_s", "must be >= 0", o.snapshot.interval_s);
  Require(o.realtime.priority >= 0 && o.realtime.priority <= 99, "realtime.priority",
          "must lie in 0..99", o.realtime.priority);
  Require(o.realtime.cpu >= -1, "realtime.cpu", "must be -1 or a CPU number", o.realtime.cpu);
}

}  // namespace ratem::daemon
