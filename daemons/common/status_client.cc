#include "status_client.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/util/json_util.h>
#include <poll.h>

#include <array>
#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <utility>

#include "mapping/temporal_map.h"
#include "net/codec.h"
#include "tool_main.h"
#include "udp_route.h"

namespace ratem::tools {

namespace asio = boost::asio;
using udp = asio::ip::udp;
using Clock = std::chrono::steady_clock;

namespace {

// Random 64-bit values for the nonces.
std::uint64_t Random64() {
  static std::mt19937_64 engine = [] {
    std::random_device rd;
    std::seed_seq seq{rd(), rd(), rd(), rd()};
    return std::mt19937_64(seq);
  }();
  return engine();
}

// The instance id of this run's requests.
std::uint64_t Instance() {
  static const std::uint64_t instance = RandomInstance();
  return instance;
}

// Sends a StatusRequest with `nonce` to `t`; a send failure is ignored (the
// query then times out).
void SendRequest(StatusTarget& t, const std::string& sender, std::uint64_t nonce) {
  // Padded: a daemon never answers with more bytes than it was sent.
  const std::vector<std::uint8_t> bytes = net::EncodeStatusRequest(sender, Instance(), nonce);
  boost::system::error_code ec;
  t.socket->send_to(asio::buffer(bytes), t.endpoint, 0, ec);
}

// Reads every pending datagram of `t`; stores the first valid StatusReply
// carrying `nonce` in `reply` and drops everything else.
void Drain(StatusTarget& t, std::uint64_t nonce, std::optional<wire::StatusReply>& reply) {
  std::array<std::uint8_t, net::kMaxDatagram + 1> buffer{};
  for (;;) {
    udp::endpoint from;
    boost::system::error_code ec;
    const std::size_t n = t.socket->receive_from(asio::buffer(buffer), from, 0, ec);
    if (ec)
      return;  // would_block, or an ICMP error reported on the socket
    if (reply)
      continue;
    net::Decoded d = net::Decode(buffer.data(), n);
    if (!d.ok() || !d.envelope.has_status_reply())
      continue;
    if (d.envelope.status_reply().nonce() != nonce)
      continue;
    reply = std::move(*d.envelope.mutable_status_reply());
  }
}

namespace pb = google::protobuf;

// Element `index` of field `f` of `m` (`index` < 0: the singular field).
template <typename T, typename Get, typename GetRepeated>
T Element(const pb::Message& m, const pb::FieldDescriptor* f, int index, Get get,
          GetRepeated get_repeated) {
  const pb::Reflection* r = m.GetReflection();
  return index < 0 ? (r->*get)(m, f) : (r->*get_repeated)(m, f, index);
}

// The JSON of element `index` of field `f` (a 64-bit integer, a double,
// bytes, a message) read from `m` itself; `written` (json_util's) for the
// other types, which it writes as they are meant.
JsonObject Adjusted(const pb::Message& m, const pb::FieldDescriptor* f, int index,
                    const JsonObject& written);

// `j` (json_util's object of `m`) with each field's value Adjusted.
JsonObject AdjustedObject(const pb::Message& m, const JsonObject& j) {
  JsonObject out = j;
  const pb::Descriptor* d = m.GetDescriptor();
  for (int i = 0; i < d->field_count(); ++i) {
    const pb::FieldDescriptor* f = d->field(i);
    const auto it = out.find(f->name());
    if (it == out.end())
      continue;
    if (!f->is_repeated()) {
      *it = Adjusted(m, f, -1, *it);
      continue;
    }
    for (std::size_t k = 0; k < it->size(); ++k)
      (*it)[k] = Adjusted(m, f, static_cast<int>(k), (*it)[k]);
  }
  return out;
}

JsonObject Adjusted(const pb::Message& m, const pb::FieldDescriptor* f, int index,
                    const JsonObject& written) {
  using R = pb::Reflection;
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_UINT64: {
      const std::uint64_t v =
          Element<std::uint64_t>(m, f, index, &R::GetUInt64, &R::GetRepeatedUInt64);
      // A fixed64 is an id.
      if (f->type() == pb::FieldDescriptor::TYPE_FIXED64)
        return HexId(v);
      return v;
    }
    case pb::FieldDescriptor::CPPTYPE_INT64:
      return Element<std::int64_t>(m, f, index, &R::GetInt64, &R::GetRepeatedInt64);
    case pb::FieldDescriptor::CPPTYPE_DOUBLE:
      return Element<double>(m, f, index, &R::GetDouble, &R::GetRepeatedDouble);
    case pb::FieldDescriptor::CPPTYPE_STRING:
      if (f->type() == pb::FieldDescriptor::TYPE_BYTES)
        return Element<std::string>(m, f, index, &R::GetString, &R::GetRepeatedString);
      return written;
    case pb::FieldDescriptor::CPPTYPE_MESSAGE: {
      const R* r = m.GetReflection();
      return AdjustedObject(index < 0 ? r->GetMessage(m, f) : r->GetRepeatedMessage(m, f, index),
                            written);
    }
    default:
      return written;
  }
}

}  // namespace

StatusTarget OpenStatusTarget(asio::io_context& io, const std::string& text) {
  StatusTarget t;
  t.text = text;
  try {
    t.endpoint = ResolveHostPort(io, text, "--target");
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  const asio::ip::address a = t.endpoint.address();
  asio::ip::address local;
  if (a.is_v4()) {
    local = a.is_loopback() ? asio::ip::address(asio::ip::address_v4::loopback())
                            : asio::ip::address(asio::ip::address_v4::any());
  } else {
    local = a.is_loopback() ? asio::ip::address(asio::ip::address_v6::loopback())
                            : asio::ip::address(asio::ip::address_v6::any());
  }
  t.socket = std::make_unique<udp::socket>(io);
  t.socket->open(a.is_v4() ? udp::v4() : udp::v6());
  t.socket->bind(udp::endpoint(local, 0));
  t.socket->non_blocking(true);
  return t;
}

std::vector<std::optional<wire::StatusReply>> QueryStatus(std::vector<StatusTarget>& targets,
                                                          std::chrono::milliseconds timeout,
                                                          const std::string& sender) {
  std::vector<std::optional<wire::StatusReply>> replies(targets.size());
  std::vector<std::uint64_t> nonces(targets.size());
  for (std::size_t i = 0; i < targets.size(); ++i) {
    nonces[i] = Random64();
    Drain(targets[i], 0, replies[i]);  // discard stale datagrams of earlier queries
    replies[i].reset();
  }
  for (int attempt = 0; attempt < 2; ++attempt) {
    std::vector<std::size_t> waiting;
    for (std::size_t i = 0; i < targets.size(); ++i) {
      if (!replies[i])
        waiting.push_back(i);
    }
    if (waiting.empty())
      break;
    for (std::size_t i : waiting)
      SendRequest(targets[i], sender, nonces[i]);
    const Clock::time_point deadline = Clock::now() + timeout;
    while (!waiting.empty()) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      if (left.count() <= 0)
        break;
      std::vector<pollfd> fds;
      for (std::size_t i : waiting)
        fds.push_back({targets[i].socket->native_handle(), POLLIN, 0});
      const int r = ::poll(fds.data(), fds.size(), static_cast<int>(left.count()) + 1);
      if (r < 0 && errno != EINTR)
        break;
      std::vector<std::size_t> still;
      for (std::size_t k = 0; k < waiting.size(); ++k) {
        const std::size_t i = waiting[k];
        if (r > 0 && fds[k].revents != 0)
          Drain(targets[i], nonces[i], replies[i]);
        if (!replies[i])
          still.push_back(i);
      }
      waiting = std::move(still);
    }
  }
  return replies;
}

std::string HexId(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016" PRIx64, v);
  return buf;
}

double Coverage(const wire::StatusReply& r) {
  return r.scored_events() == 0
             ? 0.0
             : static_cast<double>(r.predictions()) / static_cast<double>(r.scored_events());
}

double EventAccuracy(const wire::StatusReply& r) {
  return r.scored_events() == 0
             ? 0.0
             : static_cast<double>(r.event_hits()) / static_cast<double>(r.scored_events());
}

std::string SourceName(int source) {
  if (source < 1 || source > net::kStatusSources)
    return "unknown";
  return std::string(
      mapping::PredictionSourceName(static_cast<mapping::PredictionSource>(source - 1)));
}

JsonObject StatusJson(const wire::StatusReply& r) {
  pb::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  options.always_print_primitive_fields = true;
  std::string text;
  const auto status = pb::util::MessageToJsonString(r, &text, options);
  if (!status.ok())
    throw std::runtime_error("a status reply that protobuf cannot print: " + status.ToString());
  const JsonObject adjusted = AdjustedObject(r, JsonObject::parse(text));
  JsonObject j;
  for (const auto& [key, value] : adjusted.items()) {
    if (key == "nonce" || key == "predictions_by_source" || key == "hits_by_source")
      continue;
    j[key] = value;
    if (key != "event_hits")
      continue;
    j["coverage"] = Coverage(r);
    j["event_accuracy"] = EventAccuracy(r);
    JsonObject& by_source = j["by_source"] = JsonObject::object();
    for (int i = 0; i < r.predictions_by_source_size(); ++i) {
      by_source[SourceName(i + 1)] = {
          {"predictions", r.predictions_by_source(i)},
          {"hits", i < r.hits_by_source_size() ? r.hits_by_source(i) : 0}};
    }
  }
  return j;
}

}  // namespace ratem::tools
