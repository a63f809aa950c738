#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "net/identity.h"
#include "net/membership.h"
#include "net/session.h"
#include "net/transport.h"

namespace ratem::net {

// A Transport whose datagrams travel in sessions (session.h): what is sent
// is sealed for its destination, what arrives is opened and handed over with
// the name its sender's session is bound to (Datagram::session_name).
// Datagrams that are not sealed, or not for a session of ours, never reach the
// handler: they are counted (plain_dropped, the Sessions' counters). Wraps an
// inner transport it does not own; single-threaded like it. Time comes from
// `clock`: arrivals are dated by the inner transport, sends by clock.Now().
class SecureTransport final : public Transport {
 public:
  SecureTransport(Transport& inner, const Clock& clock, Identity self,
                  std::vector<PublicIdentity> accepted, const SessionOptions& options,
                  LogSink log = {});

  Endpoint local() const override { return inner_.local(); }
  // Seals, or holds the datagram while a handshake runs: true unless the
  // inner transport refused what was sent at once.
  bool Send(const Endpoint& to, std::span<const std::uint8_t> bytes,
            std::string* error = nullptr) override;
  void Receive(Handler handler) override { handler_ = std::move(handler); }
  void Close() override { inner_.Close(); }
  void Tick(Time now) override;
  std::uint64_t deferred_send_failures() const override {
    return inner_.deferred_send_failures() + send_failures_;
  }

  const SessionCounters& counters() const { return sessions_.counters(); }
  std::uint64_t plain_dropped() const { return plain_dropped_; }
  std::size_t sessions_active() const { return sessions_.sessions_active(clock_.Now()); }
  const Sessions& sessions() const { return sessions_; }
  // Forgets the sessions with `to`.
  void Drop(const Endpoint& to) { sessions_.Drop(to); }
  void Accept(const PublicIdentity& id) { sessions_.Accept(id); }
  // Told of every datagram dropped here: not sealed ("no_session"), and the
  // Sessions' drops of sealed ones.
  void SetDropped(Sessions::Dropped dropped);

 private:
  Transport& inner_;
  const Clock& clock_;
  LogSink log_;
  Handler handler_;
  Sessions sessions_;
  std::uint64_t plain_dropped_ = 0;
  std::uint64_t send_failures_ = 0;
  std::string* send_error_ = nullptr;  // where the send being made puts its error
  Sessions::Dropped dropped_;
};

}  // namespace ratem::net
