#include "net/secure_transport.h"

#include <utility>

namespace ratem::net {

SecureTransport::SecureTransport(Transport& inner, const Clock& clock, Identity self,
                                 std::vector<PublicIdentity> accepted,
                                 const SessionOptions& options, LogSink log)
    : inner_(inner),
      clock_(clock),
      log_(std::move(log)),
      sessions_(
          std::move(self), std::move(accepted), options,
          [this](const Endpoint& to, std::span<const std::uint8_t> bytes) {
            std::string error;
            if (!inner_.Send(to, bytes, &error)) {
              ++send_failures_;
              if (send_error_ != nullptr)
                *send_error_ = error;
            }
          },
          [this](const std::string& line) {
            if (log_)
              log_(LogLevel::kWarn, line);
          }) {
  inner_.Receive([this](const Datagram& d) {
    const bool session = sessions_.Receive(d.from, d.bytes, d.arrival, clock_.WallNow(),
                                           [&](const Sessions::Opened& o) {
                                             if (!handler_)
                                               return;
                                             Datagram opened;
                                             opened.from = d.from;
                                             opened.bytes = o.plaintext;
                                             opened.arrival = d.arrival;
                                             opened.size = o.plaintext.size();
                                             opened.session_name = &o.name;
                                             handler_(opened);
                                           });
    if (!session) {
      ++plain_dropped_;
      if (dropped_)
        dropped_("no_session", d.from, d.arrival, "not sealed in a session");
    }
  });
}

bool SecureTransport::Send(const Endpoint& to, std::span<const std::uint8_t> bytes,
                           std::string* error) {
  const std::uint64_t failures = send_failures_;
  send_error_ = error;
  sessions_.Send(to, bytes, clock_.Now(), clock_.WallNow());
  send_error_ = nullptr;
  return send_failures_ == failures;
}

void SecureTransport::SetDropped(Sessions::Dropped dropped) {
  dropped_ = dropped;
  sessions_.SetDropped(std::move(dropped));
}

void SecureTransport::Tick(Time now) {
  sessions_.Tick(now, clock_.WallNow());
}

}  // namespace ratem::net
