#pragma once

#include <boost/asio.hpp>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <ostream>
#include <span>
#include <string>
#include <vector>

#include "net/endpoint.h"
#include "net/session.h"
#include "session_keys.h"

namespace ratem::tools {

// How long a feeder waits for its handshakes before it starts sending
// (DatagramSender::Handshake): two tries of the Init.
inline constexpr std::chrono::milliseconds kHandshakeWait{2000};

// How a feeder (ratem-feed, ratem-world) sends its datagrams: one connected
// UDP socket per destination, so that the kernel reports a port where nothing
// listens (an ICMP port unreachable for an earlier datagram) as ECONNREFUSED
// on a later send, and a sequence number per destination. Says at once, once
// per destination, where nothing listens and where sending fails.
//
// With sessions (UseSessions) every datagram travels sealed in a session
// with its destination (net::Sessions, role kSensor, this side the
// initiator): held while the handshake runs (at most 32 per destination, for
// at most 2 s), then sealed. The sockets are read without blocking for the
// handshake's answers on every Send and Service.
class DatagramSender {
 public:
  DatagramSender(boost::asio::io_context& io, std::string tool);

  // The index of the destination `to` (`address` as the user gave it), added
  // when new.
  std::size_t Add(const boost::asio::ip::udp::endpoint& to, const std::string& address);
  // From now on every datagram goes sealed, in a session under `keys`.
  void UseSessions(SessionKeys keys);
  bool sessions() const { return sessions_ != nullptr; }
  // With sessions: starts the handshake with every destination and waits
  // until each has answered, or refused (nothing listens), or `max_wait`
  // passed (said at once, per destination). Without: nothing.
  void Handshake(std::chrono::milliseconds max_wait);
  // The next sequence number of destination `d`, from 1.
  std::uint64_t NextSequence(std::size_t d) { return ++destinations_.at(d).sequence; }
  // Sends one datagram (sealed, or held for its session's handshake); false
  // when the kernel refused it or reported an earlier one refused (the
  // datagram then goes again, once).
  bool Send(std::size_t d, std::span<const std::uint8_t> bytes);
  // With sessions: reads the answers waiting on the sockets and runs the
  // handshakes' retries; for a feeder to call while it waits.
  void Service();
  // After the last send: with sessions, waits up to 2.5 s for the
  // handshakes that hold datagrams (not for a destination that never
  // answered, not even within the wait of Handshake); then waits 100 ms for
  // the kernel to report a refusal of the last datagrams. Once; CheckReached
  // calls it.
  void Finish();
  // After the last send (and Finish): writes to `err` each destination that
  // refused any datagram, or never answered a handshake. False when one
  // refused its last datagram (nothing listens there) or never answered.
  bool CheckReached(std::ostream& err);

  std::uint64_t send_errors() const { return send_errors_; }
  // With sessions: datagrams handed to Send that went sealed, and those that
  // did not (dropped while their handshake ran, or held when the tool ended).
  std::uint64_t sealed() const;
  std::uint64_t unsealed() const { return handed_ - sealed(); }
  // ", 100 datagrams sealed, 0 unsealed dropped" with sessions, else "".
  std::string SessionSummary() const;

 private:
  struct Destination {
    boost::asio::ip::udp::endpoint endpoint;
    net::Endpoint at;  // the same, as the sessions know it
    std::string address;
    std::unique_ptr<boost::asio::ip::udp::socket> socket;
    std::uint64_t sequence = 0;
    std::uint64_t datagrams = 0;
    std::uint64_t refused = 0;
    std::uint64_t errors = 0;
    bool refused_since_sent = false;  // a refusal came after the last datagram sent
    bool answered = false;            // a session was ever confirmed
    bool said_no_answer = false;
  };
  // Sends `bytes` on d's socket; false when refused or failed.
  bool SendOn(Destination& d, std::span<const std::uint8_t> bytes);
  // Reads what waits on d's socket into the sessions; notes a refusal.
  void Poll(Destination& d);
  void Refused(Destination& d);
  static double Now();
  static double Wall();

  boost::asio::io_context& io_;
  std::string tool_;
  std::vector<Destination> destinations_;
  std::map<net::Endpoint, std::size_t> index_;  // by the sessions' endpoint
  std::unique_ptr<net::Sessions> sessions_;
  std::string how_;  // SessionKeys::how
  std::uint64_t send_errors_ = 0;
  std::uint64_t handed_ = 0;   // datagrams handed to the sessions
  std::uint64_t emitted_ = 0;  // datagrams the sessions emitted longer than an empty one
  bool emit_ok_ = true;        // the last emission's send
  bool finished_ = false;
  std::vector<std::uint8_t> buffer_;
};

}  // namespace ratem::tools
