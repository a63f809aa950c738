#include "net/membership.h"

#include <algorithm>
#include <sstream>

namespace ratem::net {

std::string DurationText(double seconds) {
  std::ostringstream s;
  s.precision(15);
  s << seconds;
  return s.str();
}

void Reporter::Log(LogLevel level, const std::string& text) const {
  if (sink_)
    sink_(level, name_ + ": " + text);
}

void Reporter::Refuse(LogLimit& limit, Time now, const std::string& what) {
  ++counters.refused;
  std::uint64_t held = 0;
  if (limit.Allow(now, &held))
    Log(LogLevel::kWarn,
        "refused: " + what + " (" + std::to_string(held) + " more since the last such line)");
}

void Reporter::Dropped(std::string_view reason, const std::string& source, Time now,
                       const std::string& detail) {
  constexpr Duration kPeriod = 60.0;
  DropPair* pair = nullptr;
  for (DropPair& p : drop_pairs_) {
    if (p.reason == reason && p.source == source) {
      pair = &p;
      break;
    }
  }
  if (pair != nullptr && now - pair->last < kPeriod) {
    ++pair->held;
    return;
  }
  // All pairs together log at most kDropPairs lines a minute: a sender
  // that changes its source port for every datagram cannot flood the log.
  if (now - drop_window_start_ >= kPeriod) {
    if (drop_window_held_ > 0) {
      Log(LogLevel::kWarn, std::to_string(drop_window_held_) +
                               " more dropped datagrams were not logged in the last minute (more "
                               "than " +
                               std::to_string(kDropPairs) + " lines; the status counts them all)");
    }
    drop_window_start_ = now;
    drop_window_lines_ = 0;
    drop_window_held_ = 0;
  }
  if (drop_window_lines_ >= kDropPairs) {
    ++drop_window_held_;
    if (pair != nullptr)
      ++pair->held;
    return;
  }
  ++drop_window_lines_;
  std::uint64_t held = 0;
  if (pair == nullptr) {
    if (drop_pairs_.size() < kDropPairs) {
      pair = &drop_pairs_.emplace_back();
    } else {
      ++counters.cap_hits;
      pair =
          &*std::min_element(drop_pairs_.begin(), drop_pairs_.end(),
                             [](const DropPair& a, const DropPair& b) { return a.last < b.last; });
    }
    pair->reason.assign(reason);
    pair->source = source;
  } else {
    held = pair->held;
  }
  pair->last = now;
  pair->held = 0;
  Log(LogLevel::kWarn, "dropped a datagram from " + source + ": " + std::string(reason) + ", " +
                           detail +
                           (held > 0 ? " (" + std::to_string(held) +
                                           " more of this kind from there since the last such line)"
                                     : std::string()));
}

Membership::Membership(const MembershipOptions& options, Reporter& reporter)
    : options_(options), reporter_(reporter), table_(options.limits) {}

void Membership::AddConfigured(const Endpoint& address) {
  table_.AddCandidate(Normalise(address), true);
}

Membership::Verdict Membership::OnDatagram(const wire::Envelope& e, const Endpoint& raw_from,
                                           bool multicast, Time now, Outbox& out) {
  const Endpoint from = Normalise(raw_from);
  const std::string& self = options_.name;
  if (e.sender() == self) {
    if (e.instance() != options_.instance) {
      std::uint64_t held = 0;
      if (reporter_.refused.Allow(now, &held))
        reporter_.Log(LogLevel::kWarn, "another daemon at " + Text(from) + " uses the same name");
    }
    return Verdict::kDropped;  // our own multicast, looped back
  }
  if (!e.receiver().empty() && e.receiver() != self) {
    reporter_.Refuse(reporter_.refused, now,
                     "a datagram from " + e.sender() + " for " + e.receiver());
    return Verdict::kDropped;
  }
  Arrival a;
  a.name = e.sender();
  a.instance = e.instance();
  a.sequence = e.sequence();
  a.named = e.receiver() == self;
  a.multicast = multicast;
  a.hello = e.has_hello();
  a.bye = e.has_bye();
  a.from = from;
  a.now = now;
  const Admission admitted = table_.Admit(a);
  switch (admitted.verdict) {
    case Admission::Verdict::kAccepted:
      break;
    case Admission::Verdict::kReplayed:
      ++reporter_.counters.replayed;
      reporter_.Dropped("replayed", Text(from), now,
                        "sequence " + std::to_string(e.sequence()) + " of " + e.sender() +
                            " already seen or older than the replay window (dropped_replayed)");
      return Verdict::kDropped;
    case Admission::Verdict::kRefused:
      reporter_.Refuse(reporter_.refused, now, e.sender() + ": " + admitted.why);
      return Verdict::kDropped;
    case Admission::Verdict::kFull:
      ++reporter_.counters.cap_hits;
      reporter_.Refuse(reporter_.cap, now, "peer " + e.sender() + ": " + admitted.why);
      return Verdict::kDropped;
  }
  if (admitted.count_restart)
    reporter_.Log(LogLevel::kInfo, "peer " + e.sender() + " restarted its sequence numbers");
  if (e.has_bye()) {
    reporter_.Log(LogLevel::kInfo, "peer " + e.sender() + " said bye");
    return Verdict::kLeft;
  }
  const Peer& peer = *table_.Find(e.sender());
  if (admitted.greet)
    reporter_.Log(LogLevel::kInfo, "peer " + e.sender() + " alive at " + Text(from) +
                                       (admitted.restarted ? " (a new instance)" : ""));
  if (e.has_hello()) {
    if (!e.hello().reply())
      SendHello(peer.address, peer.name, true, out);
    // Addresses others know are greeted only when their list authenticated,
    // or, without a key, when they are on loopback: a forged list must not
    // make this node send to third parties.
    bool learned = false;
    for (const wire::PeerAddress& p : e.hello().known()) {
      if (p.name() == self || table_.Find(p.name()) != nullptr)
        continue;
      const auto hp = ParseHostPort(p.address());
      if (!hp)
        continue;
      const auto address = MakeAddress(hp->host);
      if (!address || (!options_.key && !address->is_loopback()))
        continue;
      if (!table_.AddCandidate(Endpoint(*address, hp->port), false)) {
        ++reporter_.counters.cap_hits;
        std::uint64_t held = 0;
        if (reporter_.cap.Allow(now, &held))
          reporter_.Log(LogLevel::kWarn, "net.max_candidates (" +
                                             std::to_string(options_.limits.max_candidates) +
                                             ") addresses to greet: " + p.address() +
                                             " not added (" + std::to_string(held) + " more)");
        break;
      }
      learned = true;
    }
    if (learned)
      GreetCandidates(now, out);
  } else if (admitted.greet && e.has_heartbeat()) {
    SendHello(peer.address, peer.name, false, out);  // it may not know us yet
  }
  return Verdict::kAccepted;
}

std::vector<std::string> Membership::OnHeartbeat(Time now, Outbox& out) {
  std::vector<std::string> gone = table_.Expire(now);
  for (const std::string& name : gone) {
    reporter_.Log(LogLevel::kInfo,
                  "peer " + name + " not heard for " +
                      std::to_string(static_cast<long long>(options_.limits.timeout * 1000 + 0.5)) +
                      " ms: not alive");
  }
  for (const Peer& p : table_.Forget(now)) {
    ++reporter_.counters.peers_forgotten;
    sequences_.erase(p.address);
    reporter_.Log(LogLevel::kInfo, "peer " + p.name + " not alive for " +
                                       DurationText(options_.limits.forget_after) +
                                       " s: forgotten");
  }
  for (const Peer& p : table_.peers()) {
    wire::Envelope e = Envelope(p.address, p.name);
    e.mutable_heartbeat()->set_listen(options_.listen);
    out.push_back({p.address, Encode(e, key())});
  }
  // Addresses not heard from yet are greeted until they answer.
  GreetCandidates(now, out);
  if (options_.group)
    SendHello(*options_.group, {}, false, out);
  return gone;
}

void Membership::Broadcast(const wire::Activation& activation, const Sink& send) {
  wire::Envelope& e = activation_envelope_;
  if (e.sender().empty()) {
    e.set_sender(options_.name);
    e.set_instance(options_.instance);
  }
  for (const Peer& p : table_.peers()) {
    if (!p.alive)
      continue;
    e.set_receiver(p.name);
    e.set_sequence(NextSequence(p.address));
    *e.mutable_activation() = activation;
    EncodeInto(e, key(), activation_bytes_);
    send(p.address, activation_bytes_);
  }
}

void Membership::Bye(Outbox& out) {
  for (const Peer& p : table_.peers()) {
    if (!p.alive)
      continue;
    wire::Envelope e = Envelope(p.address, p.name);
    e.mutable_bye();
    out.push_back({p.address, Encode(e, key())});
  }
  if (options_.group) {
    wire::Envelope e = Envelope(*options_.group, {});
    e.mutable_bye();
    out.push_back({*options_.group, Encode(e, key())});
  }
}

wire::Envelope Membership::Envelope(const Endpoint& to, std::string_view receiver) {
  wire::Envelope e = MakeEnvelope(options_.name, options_.instance, NextSequence(to));
  e.set_receiver(std::string(receiver));
  return e;
}

std::uint64_t Membership::NextSequence(const Endpoint& to) {
  const auto [it, fresh] = sequences_.try_emplace(to, 0);
  if (fresh && sequence_high_ > 0)
    it->second = sequence_high_ + ReplayWindow::kRestartJump;
  const std::uint64_t s = ++it->second;
  sequence_high_ = std::max(sequence_high_, s);
  return s;
}

void Membership::SendHello(const Endpoint& to, std::string_view receiver, bool reply, Outbox& out) {
  wire::Envelope e = Envelope(to, receiver);
  wire::Hello* h = e.mutable_hello();
  h->set_listen(options_.listen);
  h->set_reply(reply);
  // Without a key an answer off loopback carries no list, so that it is no
  // larger than a forged Hello that asks for it (on loopback, where an
  // unauthenticated daemon stays unless allowed, a newcomer learns the rest
  // from it).
  if (options_.key || !reply || to.address.is_loopback()) {
    for (const Peer& p : table_.peers()) {
      if (!p.alive)
        continue;
      wire::PeerAddress* k = h->add_known();
      k->set_name(p.name);
      k->set_address(Text(p.address));
    }
  }
  out.push_back({to, EncodeHello(e, key())});
}

void Membership::GreetCandidates(Time now, Outbox& out) {
  std::vector<Endpoint> given_up;
  for (const Endpoint& c : table_.DueForGreeting(now, &given_up))
    SendHello(c, {}, false, out);
  for (const Endpoint& c : given_up) {
    sequences_.erase(c);
    reporter_.Log(LogLevel::kInfo, "no answer from " + Text(c) + " after " +
                                       std::to_string(options_.limits.candidate_tries) +
                                       " greetings: given up");
  }
}

}  // namespace ratem::net
