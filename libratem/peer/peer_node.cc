#include "peer/peer_node.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "mapping/mapping_options.h"
#include "net/secure_transport.h"

namespace ratem::net {
namespace {

MembershipOptions MembershipOf(const PeerNodeOptions& o, const std::string& name,
                               std::uint64_t instance) {
  MembershipOptions m;
  m.name = name;
  m.instance = instance;
  m.listen = o.listen;
  m.limits = o.limits;
  m.key = o.peer_key;
  m.group = o.group;
  return m;
}

// The decoding arena's first block: holds any valid datagram's envelope
// (kMaxDatagram bytes on the wire, a few times that as messages).
constexpr std::size_t kArenaBlock = 64 * 1024;

google::protobuf::ArenaOptions ArenaOptionsOn(char* block) {
  google::protobuf::ArenaOptions o;
  o.initial_block = block;
  o.initial_block_size = kArenaBlock;
  return o;
}

std::string Number(double v, const char* format) {
  char text[64];
  std::snprintf(text, sizeof text, format, v);
  return text;
}

}  // namespace

PeerNode::PeerNode(const PeerNodeOptions& options, std::unique_ptr<node::ModalityNode> node,
                   std::uint64_t instance, const PeerNodeTransports& transports, const Clock& clock,
                   LogSink log)
    : options_(options),
      node_(std::move(node)),
      instance_(instance),
      transports_(transports),
      clock_(clock),
      reporter_(node_->name(), std::move(log)),
      membership_(MembershipOf(options, node_->name(), instance), reporter_),
      inputs_(options.max_senders, options.limits.timeout),
      status_limit_(options.status_rate_hz, options.status_max_sources,
                    options.status_max_replies_hz),
      arena_block_(std::make_unique<char[]>(kArenaBlock)),
      arena_(ArenaOptionsOn(arena_block_.get())),
      started_(clock.Now()) {
  if (transports_.peer == nullptr || transports_.input == nullptr || transports_.status == nullptr)
    throw std::invalid_argument("PeerNode: the peer, input and status transports are required");
  for (const Endpoint& p : options_.peers)
    membership_.AddConfigured(p);
}

void PeerNode::Start() {
  // The session layers' drops are logged as this node logs its own.
  const std::pair<Transport*, const char*> secured[] = {
      {transports_.peer, "peer port; is the sender's key in net.peer_keys (or net.key_file)?"},
      {transports_.input,
       "sensor port; is the sender's key in input.sensor_keys (or input.key_file)?"},
      {transports_.output, "results socket"}};
  for (const auto& [t, where] : secured) {
    auto* secure = dynamic_cast<SecureTransport*>(t);
    if (secure == nullptr)
      continue;
    secure->SetDropped([this, where = where](const char* reason, const Endpoint& from, Time now,
                                             const char* detail) {
      reporter_.Dropped(reason, Text(from), now,
                        std::string(detail) + " on the " + where + " (sealed_dropped)");
    });
  }
  transports_.peer->Receive([this](const Datagram& d) { OnDatagram(Port::kPeer, d); });
  transports_.input->Receive([this](const Datagram& d) { OnDatagram(Port::kInput, d); });
  transports_.status->Receive([this](const Datagram& d) { OnDatagram(Port::kStatus, d); });
  if (transports_.multicast != nullptr)
    transports_.multicast->Receive([this](const Datagram& d) { OnDatagram(Port::kMulticast, d); });
}

void PeerNode::OnHeartbeat(Time now) {
  // The session layers' retries, rotation and expiry (SecureTransport).
  for (Transport* t : {transports_.peer, transports_.input, transports_.output}) {
    if (t != nullptr)
      t->Tick(now);
  }
  Outbox out;
  for (const std::string& gone : membership_.OnHeartbeat(now, out))
    node_->OnPeerLeft(gone);
  Flush(out);
  // By the loop's clock only after the longer wait: fragments in the
  // socket are dated by their arrival, which a stalled loop has not seen yet.
  fragments_.Expire(now, kFragmentIdleTimeout);
  const std::uint64_t incomplete = fragments_.counters().samples_incomplete;
  if (incomplete > incomplete_logged_) {
    std::uint64_t held = 0;
    if (reporter_.drop.Allow(now, &held)) {
      reporter_.Log(LogLevel::kWarn,
                    std::to_string(incomplete - incomplete_logged_) +
                        " fragmented samples dropped incomplete since the last such line (a "
                        "fragment lost, late by more than " +
                        DurationText(kFragmentTimeout) +
                        " s, or pushed out by newer samples; samples_incomplete)");
      incomplete_logged_ = incomplete;
    }
  }
}

void PeerNode::Stop() {
  Outbox out;
  membership_.Bye(out);
  Flush(out);
}

void PeerNode::Flush(Outbox& out) {
  for (const Outgoing& o : out)
    SendTo(*transports_.peer, o.to, o.bytes);
  out.clear();
}

void PeerNode::SendTo(Transport& t, const Endpoint& to, std::span<const std::uint8_t> bytes) {
  std::string error;
  if (!t.Send(to, bytes, &error)) {
    ++reporter_.counters.send_errors;
    std::uint64_t held = 0;
    if (reporter_.drop.Allow(clock_.Now(), &held))
      reporter_.Log(LogLevel::kDebug, "send to " + Text(to) + " failed: " + error + " (" +
                                          std::to_string(held) + " more)");
    return;
  }
  ++reporter_.counters.tx;
}

void PeerNode::OnDatagram(Port port, const Datagram& d) {
  ++reporter_.counters.rx;
  // Nothing from the wire ends the node: whatever a handler throws is
  // counted, logged (at most once a minute) and the loop goes on.
  try {
    HandleDatagram(port, d);
  } catch (const std::exception& ex) {
    ++reporter_.counters.handler_errors;
    std::uint64_t held = 0;
    if (reporter_.error.Allow(d.arrival, &held))
      reporter_.Log(LogLevel::kError, "a datagram from " + Text(d.from) + " raised: " + ex.what() +
                                          " (" + std::to_string(held) +
                                          " more since the last such line)");
  }
}

void PeerNode::HandleDatagram(Port port, const Datagram& d) {
  Counters& counters = reporter_.counters;
  const Key* peer_key = options_.peer_key ? &*options_.peer_key : nullptr;
  const Key* input_key = options_.input_key ? &*options_.input_key : nullptr;
  const Key* key = port == Port::kInput ? input_key : port == Port::kStatus ? nullptr : peer_key;
  // Decoded onto the arena, which keeps its first block from one datagram to
  // the next: no heap allocation for a datagram that fits it.
  arena_.Reset();
  wire::Envelope& e = *google::protobuf::Arena::CreateMessage<wire::Envelope>(&arena_);
  // A datagram cut to the transport's receive slot is larger than any valid
  // one (the slot holds kMaxDatagram): refused as oversized, by its real size.
  std::string detail;
  const DecodeError error = d.truncated()
                                ? DecodeError::kOversized
                                : DecodeInto(d.bytes.data(), d.bytes.size(), key, e, &detail);
  if (d.truncated()) {
    detail = "datagram of " + std::to_string(d.size) + " bytes, more than " +
             std::to_string(kMaxDatagram);
  }
  if (error != DecodeError::kNone) {
    switch (error) {
      case DecodeError::kOversized:
        ++counters.oversized;
        break;
      case DecodeError::kBadMac:
        ++counters.bad_mac;
        break;
      default:
        ++counters.malformed;
        break;
    }
    const char* port_name = port == Port::kInput    ? "sensor port"
                            : port == Port::kStatus ? "status port"
                                                    : "peer port";
    std::string hint;
    if (error == DecodeError::kBadMac) {
      hint = port == Port::kInput ? "; is the sender's key input.key_file?"
                                  : "; is the sender's key net.key_file?";
    }
    reporter_.Dropped(DecodeErrorName(error), Text(d.from), d.arrival,
                      std::string("on the ") + port_name + ": " + detail + hint + " (dropped_" +
                          (error == DecodeError::kBadMac      ? "bad_mac"
                           : error == DecodeError::kOversized ? "oversized"
                                                              : "malformed") +
                          ")");
    return;
  }
  // A session speaks for the one name it is bound to (its identity's, or
  // the one its shared-key handshake claimed), never for another.
  if (d.session_name != nullptr && e.sender() != *d.session_name) {
    ++counters.refused;
    reporter_.Dropped("identity", Text(d.from), d.arrival,
                      "a datagram under the sender name \"" + e.sender() +
                          "\" in the session of \"" + *d.session_name +
                          "\" (its key is bound to that name; dropped_refused)");
    return;
  }
  switch (port) {
    case Port::kPeer:
    case Port::kMulticast:
      if (!e.has_hello() && !e.has_heartbeat() && !e.has_bye() && !e.has_activation()) {
        ++counters.wrong_port;
        reporter_.Dropped("wrong_port", Text(d.from), d.arrival,
                          "a datagram that is not of the peer protocol on the peer port "
                          "(dropped_wrong_port; samples go to input.listen)");
        return;
      }
      OnPeerDatagram(e, d.from, port == Port::kMulticast, d.arrival);
      return;
    case Port::kInput:
      if (!e.has_sensor_sample() && !e.has_event_sample() && !e.has_sample_fragment()) {
        ++counters.wrong_port;
        reporter_.Dropped(
            "wrong_port", Text(d.from), d.arrival,
            "a datagram that is not a sample on the sensor port (dropped_wrong_port)");
        return;
      }
      switch (inputs_.Admit(e.sender(), e.instance(), e.sequence(), d.arrival)) {
        case InputSenders::Verdict::kAccepted:
          break;
        case InputSenders::Verdict::kReplayed:
          ++counters.replayed;
          reporter_.Dropped("replayed", Text(d.from), d.arrival,
                            "input sequence " + std::to_string(e.sequence()) + " of " + e.sender() +
                                " already seen or older than the replay window (dropped_replayed)");
          return;
        case InputSenders::Verdict::kRefused:
          reporter_.Refuse(reporter_.refused, clock_.Now(),
                           "input from an older instance of " + e.sender());
          return;
        case InputSenders::Verdict::kFull:
          ++counters.cap_hits;
          reporter_.Refuse(reporter_.cap, clock_.Now(),
                           "input.max_senders (" + std::to_string(options_.max_senders) +
                               ") senders heard: input from " + e.sender() + " refused");
          return;
      }
      if (e.has_sample_fragment()) {
        std::string why;
        switch (
            fragments_.Add(e.sender(), e.instance(), e.sample_fragment(), d.arrival, whole_, why)) {
          case FragmentAssembler::Verdict::kPending:
            return;
          case FragmentAssembler::Verdict::kRefused:
            reporter_.Dropped("fragment", Text(d.from), d.arrival,
                              why + " (fragments_refused, samples_incomplete)");
            return;
          case FragmentAssembler::Verdict::kComplete:
            break;
        }
        OnInput(InputView{true, whole_.values, whole_.t_s,
                          whole_.geometry ? &*whole_.geometry : nullptr, 0, e.sender()},
                d.from, d.arrival);
        return;
      }
      if (e.has_sensor_sample()) {
        const wire::SensorSample& s = e.sensor_sample();
        OnInput(InputView{true, std::span<const float>(s.values().data(), s.values_size()),
                          s.has_t_s() ? std::optional<double>(s.t_s()) : std::nullopt,
                          s.has_geometry() ? &s.geometry() : nullptr, 0, e.sender()},
                d.from, d.arrival);
      } else {
        const wire::EventSample& s = e.event_sample();
        OnInput(InputView{false,
                          {},
                          s.has_t_s() ? std::optional<double>(s.t_s()) : std::nullopt,
                          nullptr,
                          s.event(),
                          e.sender()},
                d.from, d.arrival);
      }
      return;
    case Port::kStatus:
      if (!e.has_status_request()) {
        ++counters.wrong_port;
        reporter_.Dropped("wrong_port", Text(d.from), d.arrival,
                          "a datagram that is not a status request on the status port "
                          "(dropped_wrong_port)");
        return;
      }
      OnStatusRequest(e, d.bytes.size(), d.from, d.arrival);
      return;
  }
}

LogLimit& PeerNode::RejectionLimit(const std::string& kind) {
  auto it = log_rejected_.find(kind);
  if (it == log_rejected_.end()) {
    if (log_rejected_.size() >= 32)  // the node's reasons are a handful of fixed texts
      return log_rejected_.begin()->second;
    it = log_rejected_.emplace(kind, LogLimit()).first;
  }
  return it->second;
}

void PeerNode::OnPeerDatagram(const wire::Envelope& e, const Endpoint& from, bool multicast,
                              Time arrival) {
  Outbox out;
  const Membership::Verdict verdict = membership_.OnDatagram(e, from, multicast, arrival, out);
  Flush(out);
  if (verdict == Membership::Verdict::kLeft)
    node_->OnPeerLeft(e.sender());
  if (verdict != Membership::Verdict::kAccepted || !e.has_activation())
    return;
  const wire::Activation& act = e.activation();
  // E16: arrival minus age on our clock; with sample time, the sender's
  // sample clock, which the inputs of both nodes share.
  const bool sample_time = options_.use_sample_time && act.has_t_s();
  const Time t = sample_time ? act.t_s() : arrival - act.age_s();
  // With sample time, the bound is where this node's own inputs put the
  // sample clock (SampleClock): no activation moves it.
  const double skew = !sample_time     ? act.age_s()
                      : IsValidTime(t) ? std::abs(sample_clock_.Skew(arrival, t).value_or(0.0))
                                       : std::numeric_limits<double>::infinity();
  if (!(skew <= options_.max_skew_s)) {
    reporter_.Refuse(reporter_.refused, clock_.Now(),
                     "an activation from " + e.sender() + " " + std::to_string(skew) +
                         " s away (input.max_skew_s)");
    return;
  }
  try {
    // Late: dated before the last local event, which was evaluated and
    // scored without it (most samples make no event, so not their time).
    const std::optional<Time> last_event = node_->map().last_event_time();
    node_->OnRemoteActivation(e.sender(), act.map_id(), act.receptor(), act.activity(), t);
    membership_.CountActivation(e.sender(), last_event && t < *last_event);
  } catch (const std::invalid_argument& ex) {
    ++reporter_.counters.rejected;
    std::uint64_t held = 0;
    if (reporter_.drop.Allow(arrival, &held))
      reporter_.Log(LogLevel::kDebug, "activation from " + e.sender() + " refused: " + ex.what() +
                                          " (" + std::to_string(held) + " more)");
  }
}

void PeerNode::OnInput(const InputView& in, const Endpoint& from, Time arrival) {
  const Time begin = clock_.Now();
  wall_time_ = clock_.WallNow();
  std::optional<node::StepOutput> out;
  bool sample_time = false;
  Time dated = arrival;  // the input's own t_s with use_sample_time, else its arrival
  try {
    sample_time = options_.use_sample_time && in.t_s.has_value();
    if (sample_time) {
      const Time t = *in.t_s;
      dated = t;
      // Bounded by where the last inputs put the sample clock, robustly
      // (SampleClock), never by the last one alone: an input accepted far
      // ahead would hold the map there (its time never goes back) and lock
      // the real sensor out. Each valid time joins the window, refused or not.
      const std::optional<Duration> skew =
          IsValidTime(t) ? sample_clock_.Skew(arrival, t)
                         : std::optional<Duration>(std::numeric_limits<double>::infinity());
      const std::size_t window = sample_clock_.size();
      if (IsValidTime(t))
        sample_clock_.Observe(arrival, t);
      if (skew && !(std::abs(*skew) <= options_.max_skew_s)) {
        ++reporter_.counters.refused;
        reporter_.Dropped(
            "skew", Text(from), arrival,
            "an input of " + in.sender + " at t = " + std::to_string(t) + " s, " +
                (IsValidTime(t)
                     ? std::to_string(std::abs(*skew)) + (*skew > 0 ? " s ahead of" : " s behind") +
                           " where the last " + std::to_string(window) +
                           " inputs put the sample clock"
                     : std::string("not a time (beyond 1e12 s)")) +
                " (input.max_skew_s " + std::to_string(options_.max_skew_s) + "; dropped_refused)");
        return;
      }
    }
    if (in.sensor) {
      Eigen::VectorXd& v = sample_;  // kept: no allocation while the size stays
      v.resize(static_cast<Eigen::Index>(in.values.size()));
      for (std::size_t i = 0; i < in.values.size(); ++i)
        v[static_cast<Eigen::Index>(i)] = in.values[i];
      std::optional<scan::Geometry> geometry;
      if (in.geometry != nullptr) {
        geometry = scan::Geometry{in.geometry->first_angle_rad(), in.geometry->increment_rad(),
                                  in.geometry->max_range_m()};
      }
      const node::SampleOutput sampled = node_->OnSample(v, dated, geometry);
      const clustering::PlaceClustering* places = node_->clustering().places();
      if (sampled.precision_chosen && places) {
        const clustering::ClusteringOptions& c = node_->options().clustering;
        reporter_.Log(LogLevel::kInfo,
                      "clustering.match_inliers = \"auto\" chose " +
                          Number(places->min_inliers().value_or(0.0), "%.4g") + " from the first " +
                          std::to_string(c.match_auto_scans) + " scans (" +
                          Number(c.match_auto_factor, "%.3g") +
                          " times the median inlier share of each scan's match to the one "
                          "before; place radius " +
                          Number(c.place_radius_m, "%.3g") + " m)");
      } else if (sampled.precision_chosen) {
        const clustering::ClusteringOptions& c = node_->options().clustering;
        reporter_.Log(LogLevel::kInfo,
                      "clustering.precision = \"auto\" chose p = " +
                          Number(node_->clustering().precision().value_or(0.0), "%.6g") +
                          " from the first " + std::to_string(c.auto_samples) + " samples (" +
                          DurationText(c.auto_factor) +
                          " times the mean of the larger half of their steps, features \"" +
                          clustering::FeaturesName(c.features) + "\")");
      }
      // The samples that chose p make their events now, dated as they came.
      for (const auto& [index, step] : sampled.replayed) {
        Broadcast(step.activation, arrival);
        Publish(step);
      }
      out = sampled.step;
    } else {
      out = node_->OnEvent(in.event, dated);
    }
  } catch (const std::invalid_argument& ex) {
    ++reporter_.counters.rejected;
    // The first refusal of each kind at warning level, then at most once a
    // minute per kind: a sensor that sends the wrong thing is seen at once.
    std::uint64_t held = 0;
    if (RejectionLimit(ex.what()).Allow(arrival, &held))
      reporter_.Log(LogLevel::kWarn, std::string("input refused: ") + ex.what() + " (" +
                                         std::to_string(held) +
                                         " more of this kind since the last such line; "
                                         "counted in inputs_rejected)");
    return;
  }
  if (out) {
    Broadcast(out->activation, arrival);
    Publish(*out);
  }
  const double us = (clock_.Now() - begin) * 1e6;
  latency_.Add(us);
  if (us > options_.deadline_us)
    ++reporter_.counters.deadline_misses;
}

void PeerNode::Broadcast(const node::Activation& activation, Time activated) {
  wire::Activation a;
  a.set_receptor(activation.receptor);
  a.set_activity(activation.activity);
  a.set_age_s(std::clamp(clock_.Now() - activated, 0.0, 3600.0));
  a.set_map_id(activation.map_id);
  if (options_.use_sample_time)
    a.set_t_s(activation.time);
  membership_.Broadcast(a, [this](const Endpoint& to, std::span<const std::uint8_t> bytes) {
    SendTo(*transports_.peer, to, bytes);
  });
}

void PeerNode::Publish(const node::StepOutput& step) {
  if (options_.outputs.empty() || transports_.output == nullptr)
    return;
  // One envelope and one buffer, reused: no allocation per result.
  wire::Envelope& e = result_envelope_;
  if (e.sender().empty()) {
    e.set_sender(node_->name());
    e.set_instance(instance_);
  }
  e.set_sequence(++output_sequence_);
  wire::Result* r = e.mutable_result();
  r->Clear();
  r->set_event(step.result.event);
  r->set_receptor(step.result.winner);
  r->set_activity(step.result.activity);
  r->set_recognised(step.result.recognised);
  r->set_t_s(step.activation.time);
  r->set_wall_time_s(wall_time_);
  r->set_map_id(step.activation.map_id);
  if (step.prediction) {
    r->set_predicted(true);
    r->set_predicted_receptor(step.prediction->receptor);
    r->set_predicted_event(step.prediction->event);
    r->set_predicted_t_s(step.prediction->expected);
    r->set_predicted_tolerance_s(step.prediction->tolerance);
    r->set_confidence(step.prediction->confidence);
    r->set_prediction_source(
        static_cast<wire::PredictionSource>(static_cast<int>(step.prediction->source) + 1));
  }
  if (step.forecast)
    r->set_forecast_event(*step.forecast);
  if (step.alignment) {
    wire::Alignment* a = r->mutable_alignment();
    a->set_dx_m(step.alignment->dx_m);
    a->set_dy_m(step.alignment->dy_m);
    a->set_dtheta_rad(step.alignment->dtheta_rad);
    a->set_quality(std::clamp(step.alignment->quality, 0.0, 1.0));
  }
  r->set_h(std::clamp(node_->h(), 0.0, 1.0));
  EncodeInto(e, options_.output_key ? &*options_.output_key : nullptr, result_bytes_);
  for (const Endpoint& to : options_.outputs)
    SendTo(*transports_.output, to, result_bytes_);
}

wire::StatusReply PeerNode::Status(Time now) const {
  const node::NodeStatus s = node_->status();
  const Counters& c = reporter_.counters;
  wire::StatusReply r;
  r.set_name(node_->name());
  r.set_instance(instance_);
  r.set_uptime_s(now - started_);
  r.set_samples_in(s.samples);
  r.set_events_in(s.events);
  r.set_cells(s.cells);
  r.set_receptors(s.receptors);
  r.set_internal_edges(s.internal_edges);
  r.set_cross_edges(s.cross_edges);
  r.set_h(s.h);
  r.set_hits(s.hits);
  r.set_predictions(s.predictions);
  r.set_recognised(s.recognised_now);
  r.set_scored_events(s.scored_events);
  r.set_event_hits(s.event_hits);
  static_assert(mapping::kPredictionSources == static_cast<std::size_t>(kStatusSources));
  for (const node::SourceCount& count : s.by_source) {
    r.add_predictions_by_source(count.predictions);
    r.add_hits_by_source(count.hits);
  }
  r.set_receptors_removed(s.map.receptors_removed);
  r.set_edges_removed(s.map.edges_removed);
  r.set_evictions(s.map.evictions);
  r.set_merges(s.map.merges);
  r.set_cells_removed(s.cells_removed);
  r.set_cells_evicted(s.cells_evicted);
  r.set_precision(s.precision);
  r.set_splits(s.map.splits);
  if (s.places) {
    r.set_match_inliers(s.match_inliers);
    r.set_keyframes_cached(s.cached_keyframes);
    r.set_matches(s.places->matches);
    r.set_matches_accepted(s.places->accepted);
    r.set_joins_refused_aliased(s.places->refused_aliased);
  }
  r.set_cell_edges(s.cell_edges);
  r.set_remote_modalities(s.remote_modalities);
  r.set_map_id(node_->map_id());
  for (const Peer& p : membership_.table().peers()) {
    wire::PeerStatus* ps = r.add_peers();
    ps->set_name(p.name);
    ps->set_address(Text(p.address));
    ps->set_alive(p.alive);
    ps->set_last_heard_s(now - p.last_heard);
    ps->set_activations_received(p.activations);
    ps->set_activations_late(p.activations_late);
    ps->set_datagrams_lost(p.lost());
  }
  // A gathered send the kernel refused at the batch's end was counted in tx
  // when Send took it: it moves to send_errors.
  std::uint64_t deferred = 0;
  for (const Transport* t : {transports_.peer, transports_.status, transports_.output}) {
    if (t != nullptr)
      deferred += t->deferred_send_failures();
  }
  r.set_datagrams_rx(c.rx);
  r.set_datagrams_tx(c.tx - std::min(deferred, c.tx));
  r.set_send_errors(c.send_errors + deferred);
  r.set_datagrams_malformed(c.malformed);
  r.set_latency_p50_us(latency_.Quantile(0.5));
  r.set_latency_p99_us(latency_.Quantile(0.99));
  r.set_latency_max_us(latency_.max());
  r.set_deadline_misses(c.deadline_misses);
  r.set_inputs_rejected(c.rejected);
  r.set_dropped_bad_mac(c.bad_mac);
  r.set_dropped_replayed(c.replayed);
  r.set_dropped_oversized(c.oversized);
  r.set_dropped_wrong_port(c.wrong_port);
  r.set_dropped_refused(c.refused);
  r.set_handler_errors(c.handler_errors);
  r.set_cap_hits(c.cap_hits);
  r.set_peers_forgotten(c.peers_forgotten);
  const FragmentAssembler::Counters& f = fragments_.counters();
  r.set_fragments_in(f.fragments_in);
  r.set_samples_reassembled(f.samples_reassembled);
  r.set_samples_incomplete(f.samples_incomplete);
  r.set_fragments_refused(f.fragments_refused);
  // The session layers of the ports that have one.
  for (const Transport* t : {transports_.peer, transports_.input, transports_.output}) {
    const auto* secure = dynamic_cast<const SecureTransport*>(t);
    if (secure == nullptr)
      continue;
    const SessionCounters& sc = secure->counters();
    r.set_sessions_active(r.sessions_active() + secure->sessions().sessions_active(now));
    r.set_handshakes_completed(r.handshakes_completed() + sc.handshakes_completed);
    r.set_handshakes_refused(r.handshakes_refused() + sc.handshakes_refused);
    r.set_handshakes_limited(r.handshakes_limited() + sc.handshakes_limited);
    r.set_cookies_sent(r.cookies_sent() + sc.cookies_sent);
    r.set_sealed_dropped(r.sealed_dropped() + secure->plain_dropped() + sc.sealed_unknown +
                         sc.sealed_bad + sc.sealed_replayed + sc.sealed_expired + sc.malformed);
    r.set_session_queue_dropped(r.session_queue_dropped() + sc.queue_dropped);
    // The session tables' caps hit: addresses and Init times made room for.
    r.set_cap_hits(r.cap_hits() + sc.remotes_evicted + sc.init_times_evicted);
  }
  return r;
}

void PeerNode::OnStatusRequest(const wire::Envelope& request, std::size_t size,
                               const Endpoint& from, Time /*arrival*/) {
  const Time now = clock_.Now();
  switch (status_limit_.Check(from.address, now)) {
    case RateLimiter::Verdict::kAllowed:
      break;
    case RateLimiter::Verdict::kSourceLimit:
      reporter_.Refuse(
          reporter_.refused, now,
          "status requests from " + from.address.ToString() + " beyond status.rate_hz");
      return;
    case RateLimiter::Verdict::kTotalLimit:
      reporter_.Refuse(reporter_.refused, now,
                       "status requests from all sources together beyond status.max_replies_hz (" +
                           from.address.ToString() + " refused)");
      return;
  }
  wire::Envelope e = MakeEnvelope(node_->name(), instance_, 0);
  wire::StatusReply* r = e.mutable_status_reply();
  *r = Status(now);
  r->set_nonce(request.status_request().nonce());
  r->set_datagrams_tx(r->datagrams_tx() + 1);  // this reply too
  // Never larger than the request: no amplification (chrony's rule).
  const auto bytes = EncodeStatusReply(e, size);
  if (!bytes) {
    reporter_.Refuse(reporter_.refused, now,
                     "a status request of " + std::to_string(size) + " bytes from " + Text(from) +
                         ": too short for a reply (ratemctl pads its requests to " +
                         std::to_string(kStatusRequestSize) + ")");
    return;
  }
  SendTo(*transports_.status, from, *bytes);
}

}  // namespace ratem::net
