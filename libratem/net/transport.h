#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <string>

#include "common/time.h"
#include "net/endpoint.h"

namespace ratem::net {

// One datagram as a transport hands it over.
struct Datagram {
  Endpoint from;                        // as the socket reports it (not normalised)
  std::span<const std::uint8_t> bytes;  // valid while the handler runs
  Time arrival = 0.0;                   // on the transport's clock: when the kernel received it
  // Its size on the wire: larger than bytes.size() when it did not fit the
  // transport's receive slot and was cut (UdpTransport::Options::slot_bytes).
  std::size_t size = 0;
  // The name the sender's session is bound to (SecureTransport: its
  // identity's name, or the name its shared-key handshake claimed); null
  // for a transport without sessions. Valid while the handler runs.
  const std::string* session_name = nullptr;
  bool truncated() const { return size > bytes.size(); }
};

// Where datagrams come from and go to: a bound UDP socket (UdpTransport, in
// ratem_net_udp) or an address on a simulated network (MemoryNetwork, with a
// virtual clock). Single-threaded: the handler runs in the loop that drives
// the transport (an io_context, MemoryNetwork::RunUntil).
class Transport {
 public:
  using Handler = std::function<void(const Datagram&)>;
  virtual ~Transport() = default;

  // The address it is bound to.
  virtual Endpoint local() const = 0;
  // Sends one datagram to `to`; false, with the reason in `error`, when it
  // could not be sent (a datagram lost on the way is not known here).
  virtual bool Send(const Endpoint& to, std::span<const std::uint8_t> bytes,
                    std::string* error = nullptr) = 0;
  // Hands every datagram that arrives from now on to `handler`, until Close.
  virtual void Receive(Handler handler) = 0;
  // Stops receiving; sends fail from now on.
  virtual void Close() = 0;
  // Periodic work of a transport with state of its own (SecureTransport's
  // retries and expiry); its owner calls it about every heartbeat.
  virtual void Tick(Time /*now*/) {}
  // Datagrams Send accepted and the kernel then refused, when it sends later
  // than the call (UdpTransport's gathered sends): lost, and counted here.
  virtual std::uint64_t deferred_send_failures() const { return 0; }
};

// The time transports stamp arrivals with: the monotonic clock (SteadyClock)
// or a simulated network's virtual time.
class Clock {
 public:
  virtual ~Clock() = default;
  virtual Time Now() const = 0;
  // The wall clock, Unix time in seconds, for the results' wall_time_s
  // (SteadyClock: the system clock; a simulated network: its virtual time).
  virtual double WallNow() const = 0;
};

}  // namespace ratem::net
