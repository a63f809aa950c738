#pragma once

// The client of a daemon's status port: StatusRequest out, StatusReply back
// (libratem/net/codec.h), and the reply as the JSON object of
// `ratemctl status --json`.

#include <boost/asio.hpp>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "json_line.h"
#include "ratem.pb.h"

namespace ratem::tools {

// One daemon's status port and the socket that queries it.
struct StatusTarget {
  std::string text;  // HOST:PORT as given
  boost::asio::ip::udp::endpoint endpoint;
  std::unique_ptr<boost::asio::ip::udp::socket> socket;
};

// Resolves `text` (HOST:PORT, ResolveHostPort) and opens a socket bound to
// the loopback (for a loopback target) or to any address of the target's
// family, port 0. Throws UsageError for a malformed or unresolvable target.
StatusTarget OpenStatusTarget(boost::asio::io_context& io, const std::string& text);

// Queries every target at once: sends a StatusRequest (as `sender`, with a
// fresh nonce per target), waits up to `timeout` for the replies carrying
// its nonce, then asks those that did not answer once more and waits up to
// `timeout` again. Returns one reply per target, nullopt where none came.
// Datagrams that are not such a reply are dropped.
std::vector<std::optional<wire::StatusReply>> QueryStatus(std::vector<StatusTarget>& targets,
                                                          std::chrono::milliseconds timeout,
                                                          const std::string& sender = "ratemctl");

// An id (instance, map) as 16 lower-case hex digits.
std::string HexId(std::uint64_t v);

// predictions / scored events: how often a prediction stood; 0 with no
// scored events.
double Coverage(const wire::StatusReply& r);

// Scored events whose standing forecast named the right next event / scored
// events (an event without one is a miss); 0 with no scored events.
double EventAccuracy(const wire::StatusReply& r);

// A wire prediction source (PredictionSource - 1 is the map's) by the map's
// name, or "unknown" for a prediction from a sender older than the field.
std::string SourceName(int source);

// The reply as the JSON object of `ratemctl status --json` (README): every
// field of StatusReply by its proto name, in field order, printed by
// protobuf's json_util (google::protobuf::util::MessageToJsonString, every
// field even at its default), then adjusted so that values read as numbers
// and text: 64-bit counters are numbers (json_util writes them as strings),
// the fixed64 ids (instance, map_id) 16 hex digits, bytes (names,
// addresses) their text, a double that is not finite null. `nonce` is left
// out; predictions_by_source and hits_by_source become "by_source":
// {SOURCE: {"predictions", "hits"}}, which with "coverage" and
// "event_accuracy" (derived) follows "event_hits".
JsonObject StatusJson(const wire::StatusReply& r);

}  // namespace ratem::tools
