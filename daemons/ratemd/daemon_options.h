#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "config/schema.h"
#include "node/modality_node.h"

namespace ratem::daemon {

// [net]: peer datagrams and membership.
struct NetOptions {
  std::string listen = "127.0.0.1:7500";  // host:port for peer datagrams
  std::vector<std::string> peers;         // host:port of peers to greet on start
  std::string multicast;                  // group:port for discovery; empty: none
  std::string interface = "127.0.0.1";    // address of the interface for multicast
  // Twelve heartbeats per timeout: a live peer is reported gone only when
  // twelve in a row are lost, about 5e-7 at 30 % loss (a 300 s soak at 30 %
  // with four beats per timeout saw false "not alive": docs/reliability.md).
  int heartbeat_ms = 200;
  int peer_timeout_ms = 2400;
  // The shared key of the peers (32 bytes, ratemctl keygen); empty: none, and
  // then only loopback addresses unless allow_unauthenticated.
  std::string key_file;
  // The public identity files of the peers (ratemctl keygen --identity):
  // sessions under identity.key_file, each peer bound to the name in its
  // file. Instead of key_file, not with it.
  std::vector<std::string> peer_keys;
  bool allow_unauthenticated = false;
  int max_peers = 64;           // peers kept, alive or not
  int max_candidates = 64;      // addresses learned from Hellos still to greet
  int candidate_tries = 5;      // greetings of a learned address before giving up
  double forget_after_s = 600;  // a peer not alive this long is forgotten
};

// [status]: the monitoring port.
struct StatusOptions {
  std::string listen = "127.0.0.1:7501";
  double rate_hz = 50;    // replies per second per source address (bursts of as many)
  int max_sources = 256;  // source addresses the rate limit tracks
  // Replies per second over all sources together (bursts of as many): what
  // requests spread over more addresses than max_sources still get.
  double max_replies_hz = 200;
};

// [input]: the sensor port.
struct InputOptions {
  std::string listen = "127.0.0.1:7502";
  bool use_sample_time = false;          // date inputs by their own t_s instead of on arrival
  int deadline_us = 5000;                // an input whose processing took longer is a deadline miss
  std::string key_file;                  // as net.key_file, for the sensor port
  std::vector<std::string> sensor_keys;  // as net.peer_keys: the feeders' public identity files
  bool allow_unauthenticated = false;
  // An input or activation time further than this from the daemon's clock
  // (with use_sample_time: from where the last inputs put the sample clock,
  // net::SampleClock) is refused. An input accepted ahead of the sensor's
  // real time holds the map there, so this bounds how long one can keep the
  // real sensor's inputs out.
  double max_skew_s = 60;
  int max_senders = 16;  // senders on the sensor port with a replay window each
};

// [output]: the results a robot consumes (one Result datagram per local event).
struct OutputOptions {
  std::vector<std::string> to;             // host:port of each consumer
  std::string multicast;                   // group:port; empty: none
  std::string interface = "127.0.0.1";     // IPv4 address of the interface for multicast
  int ttl = 1;                             // multicast TTL, 0..32
  std::string key_file;                    // results travel in sessions under this shared key
  std::vector<std::string> listener_keys;  // or: the listeners' public identity files
};

// [identity]: who this daemon is to its peers, feeders and listeners.
struct IdentityOptions {
  // The daemon's secret identity file (ratemctl keygen --identity NAME FILE),
  // named node.name; needed by net.peer_keys, input.sensor_keys and
  // output.listener_keys. A relative path missing at start is written then,
  // with FILE.pub beside it to give to the others.
  std::string key_file;
};

// [session]: the sessions of every port that has identities or a shared key
// (net::SessionOptions; docs/design.md section 4).
struct SessionTuning {
  double rekey_after_s = 120;     // the initiator of a session starts a new one
  double reject_after_s = 180;    // a session is used no longer
  double handshake_rate_hz = 50;  // handshakes checked per second, all sources together
  double max_clock_skew_s = 300;  // a handshake's wall clock this far from ours is refused
};

// [snapshot]: persistence of the learned map.
struct SnapshotOptions {
  std::string path;        // empty: no persistence
  double interval_s = 60;  // 0: only on clean stop
};

// [realtime]: optional scheduling settings, applied in one place (realtime.h).
struct RealtimeOptions {
  int priority = 0;  // SCHED_FIFO priority 1..99; 0: leave the scheduler alone
  int cpu = -1;      // pin to this CPU; -1: no affinity
  bool mlockall = false;
};

// Everything ratemd is configured with.
struct DaemonOptions {
  node::NodeOptions node;
  NetOptions net;
  StatusOptions status;
  InputOptions input;
  OutputOptions output;
  IdentityOptions identity;
  SessionTuning session;
  SnapshotOptions snapshot;
  RealtimeOptions realtime;
};

// Binds every key of every section to `options`.
void BindDaemonOptions(config::Schema& schema, DaemonOptions* options);

// Checks every value (addresses, ranges) and the node's options; throws
// OptionsError naming the key.
void Validate(const DaemonOptions& options);

// The directory that a config's relative paths (net.key_file,
// input.key_file, output.key_file, identity.key_file, the public identity
// files of net.peer_keys, input.sensor_keys and output.listener_keys,
// snapshot.path) are relative to, and why
// it is that one: --state-dir when given, else $STATE_DIRECTORY (set by
// systemd's StateDirectory=, /var/lib/ratem for ratemd@.service), else
// $XDG_STATE_HOME/ratem, else $HOME/.local/state/ratem. Throws
// std::runtime_error when none applies (no HOME).
struct StateDir {
  std::string path;
  std::string why;
};
StateDir FindStateDir(const std::string& state_dir_flag);

// Makes the relative paths of `options` absolute under the state directory
// (FindStateDir(state_dir_flag), looked up only when a path is relative):
// creates the directory (mode 0700) if missing, and writes a new
// random key (mode 0600) for a relative key file that does not exist yet
// (and a new identity named node.name for a relative identity.key_file):
// the daemons and feeders of one user then share it, whichever starts first
// (written aside, then linked into place, so that no daemon reads half a
// key). Returns what to log (the directory and why; each key written).
// Throws std::runtime_error naming the path that cannot be made.
std::vector<std::string> ResolveStatePaths(DaemonOptions& options,
                                           const std::string& state_dir_flag);

}  // namespace ratem::daemon
