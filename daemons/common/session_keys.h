#pragma once

#include <CLI/CLI.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "net/identity.h"
#include "session_flags.h"
#include "tool_main.h"

namespace ratem::net {
struct SessionCounters;
}  // namespace ratem::net

namespace ratem::tools {

// Who a tool is in its sessions (libratem/net/session.h) and whom it accepts
// there: its own identity (--identity FILE, from `ratemctl keygen --identity`)
// with the daemons' public identity files (--accept PUBFILE...), or, in the
// shared-key mode, net::SharedIdentity of the key file under the tool's own
// name, accepting every holder of the key (net::SharedAccepted).
struct SessionKeys {
  net::Identity self;
  std::vector<net::PublicIdentity> accepted;
  // For messages: "identity NAME (FILE)" or "the shared key FILE".
  std::string how;
};

// A combination of the session flags that cannot be meant: a usage error
// (exit 2).
class SessionUsageError : public UsageError {
 public:
  using UsageError::UsageError;
};

// The keys the flags give; nullopt when none is given (the port is plain).
// `shared_name` is the tool's name in the shared-key mode ("ratem-feed").
// Throws SessionUsageError for --identity without --accept, --accept without
// --identity, or --identity together with the shared key; std::runtime_error
// naming the file for a file that cannot be used.
std::optional<SessionKeys> LoadSessionKeys(const SessionFlags& flags, std::string_view shared_name);

// The hint for a handshake nobody answered: which key the other side must
// accept, and where it lists it (`their_keys`, e.g. "input.sensor_keys /
// input.key_file").
std::string NoAnswerHint(const std::string& address, std::string_view their_keys);

// The words of a responder's hint while none of its sessions is confirmed.
struct UnconfirmedWords {
  std::string answered;        // some handshakes answered, none confirmed
  std::string refused_before;  // before the count of the handshakes refused
  std::string refused_after;   // after it
  std::string none;            // no handshake came
};

// What the handshakes of a responder's sessions (`c`) say, in `words`: ""
// once one is confirmed, else `answered` when one was answered, else the
// count of those refused between `refused_before` and `refused_after` when
// one was refused, else `none`.
std::string UnconfirmedHint(const net::SessionCounters& c, const UnconfirmedWords& words);

}  // namespace ratem::tools
