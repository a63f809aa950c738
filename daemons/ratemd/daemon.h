#pragma once

#include <boost/asio.hpp>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "daemon_options.h"
#include "net/endpoint.h"
#include "net/secure_transport.h"
#include "net/udp_transport.h"
#include "node/modality_node.h"
#include "peer/peer_node.h"

namespace ratem::daemon {

using net::Counters;

// One ratemd: the adapter between a PeerNode of libratem (membership, the
// node, the sensor and status ports: pure logic over net::Transport) and the
// system: its UDP sockets, the heartbeat, snapshot and watchdog timers of a
// single Boost.Asio loop, systemd's notifications and the snapshot file.
// Signals only ask the loop to stop; the stop sends Bye, saves the snapshot
// and says STOPPING.
class Daemon {
 public:
  // Binds every socket and restores the snapshot; throws std::runtime_error
  // naming the address when a socket cannot be bound.
  Daemon(boost::asio::io_context& io, const DaemonOptions& options);

  // Greets the peers, starts the timers and notifies READY. Then the caller
  // runs the io_context until Stop() has finished.
  void Start();

  // Clean stop: Bye to every peer, snapshot, STOPPING; closes the sockets.
  void Stop();

  // True when the snapshot of the clean stop could not be written: the
  // daemon then exits non-zero, so that the loss of the map is not silent.
  bool final_save_failed() const { return final_save_failed_; }

 private:
  void OpenOutput(std::vector<net::Endpoint>* outputs);
  void OnHeartbeatTimer();
  // Loads the public identity files that were missing at start, as they appear.
  void TakePendingKeys();
  void OnSnapshotTimer();
  void OnWatchdogTimer();
  // False when the snapshot could not be written (logged).
  bool SaveSnapshot();
  std::unique_ptr<node::ModalityNode> RestoreSnapshot();

  DaemonOptions options_;
  net::SteadyClock clock_;
  net::SendBatching sends_;  // before the transports that use it
  net::UdpTransport peer_;
  net::UdpTransport multicast_;
  net::UdpTransport input_;
  net::UdpTransport status_;
  net::UdpTransport output_;  // the results (output.to, output.multicast)
  // The session layers of the ports with identities or a shared key (null:
  // none); declared after the transports they wrap, so destroyed before.
  std::unique_ptr<net::SecureTransport> secure_peer_;
  std::unique_ptr<net::SecureTransport> secure_input_;
  std::unique_ptr<net::SecureTransport> secure_output_;
  struct PendingKey {
    net::SecureTransport* transport;
    std::string path;
    const char* port;
    bool failed;  // its error was logged
  };
  std::vector<PendingKey> pending_keys_;
  boost::asio::steady_timer heartbeat_timer_;
  boost::asio::steady_timer snapshot_timer_;
  boost::asio::steady_timer watchdog_timer_;
  std::chrono::microseconds watchdog_interval_{0};
  std::unique_ptr<net::PeerNode> node_;
  bool stopped_ = false;
  bool final_save_failed_ = false;
};

}  // namespace ratem::daemon
