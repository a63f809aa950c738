#include "net/peers.h"

#include <algorithm>
#include <cmath>

namespace ratem::net {

void ReplayWindow::StartAt(std::uint64_t s) {
  bits_.fill(0);
  greatest_ = s;
  first_ = s;
  Set(s);
}

ReplayWindow::Verdict ReplayWindow::Accept(std::uint64_t s) {
  if (s == 0)
    return Verdict::kTooOld;
  if (greatest_ == 0) {
    StartAt(s);
    return Verdict::kFresh;
  }
  if (s > greatest_) {
    const std::uint64_t jump = s - greatest_;
    if (jump > kRestartJump) {
      StartAt(s);
      return Verdict::kRestart;
    }
    lost_ += jump - 1;
    if (jump >= kSize) {
      bits_.fill(0);
    } else {
      for (std::uint64_t k = greatest_ + 1; k < s; ++k)
        Clear(k);
    }
    Clear(s);
    Set(s);
    greatest_ = s;
    return Verdict::kFresh;
  }
  if (greatest_ - s >= kSize)
    return Verdict::kTooOld;
  if (Test(s))
    return Verdict::kReplayed;
  Set(s);
  // Skipped when a later one came, counted lost then; it is not.
  if (s > first_ && lost_ > 0)
    --lost_;
  return Verdict::kFresh;
}

Peer* PeerTable::FindMutable(std::string_view name) {
  for (Peer& p : peers_) {
    if (p.name == name)
      return &p;
  }
  return nullptr;
}

const Peer* PeerTable::Find(std::string_view name) const {
  for (const Peer& p : peers_) {
    if (p.name == name)
      return &p;
  }
  return nullptr;
}

void PeerTable::RemoveCandidate(const Endpoint& address) {
  candidates_.erase(std::remove_if(candidates_.begin(), candidates_.end(),
                                   [&](const Candidate& c) { return c.address == address; }),
                    candidates_.end());
}

bool PeerTable::MakeRoom() {
  auto oldest = peers_.end();
  for (auto it = peers_.begin(); it != peers_.end(); ++it) {
    if (!it->alive && (oldest == peers_.end() || it->last_heard < oldest->last_heard))
      oldest = it;
  }
  if (oldest == peers_.end())
    return false;
  peers_.erase(oldest);
  RestoreConfigured();
  return true;
}

void PeerTable::RestoreConfigured() {
  for (const Endpoint& address : configured_)
    AddCandidate(address, true);
}

namespace {

// The entry of `entries` heard least recently (by `last`), or end() for none.
template <class Entries>
auto LeastRecent(Entries& entries) {
  return std::min_element(entries.begin(), entries.end(),
                          [](const auto& x, const auto& y) { return x.last < y.last; });
}

// The window of `p` that `a` is checked against (Peer).
ReplayWindow& WindowOf(Peer& p, const Arrival& a) {
  return a.multicast ? p.multicast : a.named ? p.unicast : p.greetings;
}

}  // namespace

Admission PeerTable::Admit(const Arrival& a) {
  Admission out;
  const auto refuse = [&out](Admission::Verdict v, std::string why) {
    out.verdict = v;
    out.why = std::move(why);
    return out;
  };
  const Endpoint from = Normalise(a.from);
  Peer* p = FindMutable(a.name);
  if (p == nullptr) {
    if (a.bye)
      return refuse(Admission::Verdict::kRefused, "bye from a peer not known");
    if (peers_.size() >= limits_.max_peers && !MakeRoom()) {
      return refuse(Admission::Verdict::kFull,
                    "net.max_peers (" + std::to_string(limits_.max_peers) + ") peers alive");
    }
    Peer fresh;
    fresh.name = std::string(a.name);
    fresh.address = from;
    fresh.confirmed = a.named;
    fresh.instance = a.instance;
    WindowOf(fresh, a).Accept(a.sequence);
    fresh.alive = true;
    fresh.last_heard = a.now;
    peers_.push_back(std::move(fresh));
    RemoveCandidate(from);
    out.greet = true;
    return out;
  }
  if (a.instance != p->instance) {
    if (!a.hello) {
      return refuse(Admission::Verdict::kRefused,
                    "instance not the known one, and not a Hello: a restart begins with a Hello");
    }
    if (a.instance < p->instance && p->alive) {
      return refuse(Admission::Verdict::kRefused,
                    "a Hello of an older instance while the known one is alive");
    }
    p->instance = a.instance;
    p->unicast = ReplayWindow();
    p->greetings = ReplayWindow();
    p->multicast = ReplayWindow();
    WindowOf(*p, a).Accept(a.sequence);
    out.moved = p->address != from;
    p->address = from;
    p->confirmed = a.named;
    p->alive = true;
    p->last_heard = a.now;
    RemoveCandidate(from);
    out.greet = true;
    out.restarted = true;
    return out;
  }
  if (from != p->address && !a.named && p->confirmed) {
    return refuse(Admission::Verdict::kRefused, "from " + Text(from) + ", not its address " +
                                                    Text(p->address) +
                                                    ", and not naming us as its receiver");
  }
  switch (WindowOf(*p, a).Accept(a.sequence)) {
    case ReplayWindow::Verdict::kReplayed:
    case ReplayWindow::Verdict::kTooOld:
      out.verdict = Admission::Verdict::kReplayed;
      return out;
    case ReplayWindow::Verdict::kRestart:
      out.count_restart = true;
      break;
    case ReplayWindow::Verdict::kFresh:
      break;
  }
  if (from != p->address) {
    out.moved = true;
    p->address = from;
    p->confirmed = false;
  }
  if (a.named)
    p->confirmed = true;
  if (a.bye) {
    p->alive = false;
    return out;
  }
  out.greet = !p->alive;
  p->alive = true;
  p->last_heard = a.now;
  RemoveCandidate(from);
  return out;
}

bool PeerTable::AddCandidate(const Endpoint& raw, bool configured) {
  const Endpoint address = Normalise(raw);
  if (configured && std::find(configured_.begin(), configured_.end(), address) == configured_.end())
    configured_.push_back(address);
  for (const Peer& p : peers_) {
    if (p.address == address)
      return true;
  }
  for (Candidate& c : candidates_) {
    if (c.address == address) {
      c.configured = c.configured || configured;
      return true;
    }
  }
  if (!configured) {
    const auto learned = std::count_if(candidates_.begin(), candidates_.end(),
                                       [](const Candidate& c) { return !c.configured; });
    if (static_cast<std::size_t>(learned) >= limits_.max_candidates)
      return false;
  }
  Candidate c;
  c.address = address;
  c.configured = configured;
  candidates_.push_back(c);
  return true;
}

std::vector<Endpoint> PeerTable::DueForGreeting(Time now, std::vector<Endpoint>* given_up) {
  std::vector<Endpoint> due;
  for (Candidate& c : candidates_) {
    if (!c.configured && c.tries >= limits_.candidate_tries) {
      if (given_up != nullptr)
        given_up->push_back(c.address);
      continue;
    }
    // Within a microsecond of the period: a timer every greet_interval
    // greets every time, whatever the rounding of its clock.
    if (now - c.last_greeted < limits_.greet_interval - 1e-6)
      continue;
    ++c.tries;
    c.last_greeted = now;
    due.push_back(c.address);
  }
  candidates_.erase(std::remove_if(candidates_.begin(), candidates_.end(),
                                   [&](const Candidate& c) {
                                     return !c.configured && c.tries >= limits_.candidate_tries &&
                                            c.last_greeted != now;
                                   }),
                    candidates_.end());
  return due;
}

void PeerTable::CountActivation(std::string_view name, bool late) {
  if (Peer* p = FindMutable(name)) {
    ++p->activations;
    if (late)
      ++p->activations_late;
  }
}

std::vector<std::string> PeerTable::Expire(Time now) {
  std::vector<std::string> gone;
  for (Peer& p : peers_) {
    if (p.alive && now - p.last_heard > limits_.timeout) {
      p.alive = false;
      gone.push_back(p.name);
    }
  }
  return gone;
}

std::vector<Peer> PeerTable::Forget(Time now) {
  std::vector<Peer> forgotten;
  for (auto it = peers_.begin(); it != peers_.end();) {
    if (!it->alive && now - it->last_heard > limits_.forget_after) {
      forgotten.push_back(std::move(*it));
      it = peers_.erase(it);
    } else {
      ++it;
    }
  }
  if (!forgotten.empty())
    RestoreConfigured();
  return forgotten;
}

InputSenders::Verdict InputSenders::Admit(std::string_view name, std::uint64_t instance,
                                          std::uint64_t sequence, Time now) {
  auto it = std::find_if(senders_.begin(), senders_.end(),
                         [&](const Sender& s) { return s.name == name; });
  if (it == senders_.end()) {
    if (senders_.size() >= max_) {
      it = LeastRecent(senders_);
      if (it == senders_.end() || now - it->last <= stale_)
        return Verdict::kFull;
      senders_.erase(it);
    }
    Sender s;
    s.name = std::string(name);
    s.instance = instance;
    s.last = now;
    s.window.Accept(sequence);
    senders_.push_back(std::move(s));
    return sequence == 0 ? Verdict::kReplayed : Verdict::kAccepted;
  }
  if (instance != it->instance) {
    if (instance < it->instance && now - it->last <= stale_)
      return Verdict::kRefused;
    it->instance = instance;
    it->window = ReplayWindow();
  }
  switch (it->window.Accept(sequence)) {
    case ReplayWindow::Verdict::kReplayed:
    case ReplayWindow::Verdict::kTooOld:
      return Verdict::kReplayed;
    case ReplayWindow::Verdict::kFresh:
    case ReplayWindow::Verdict::kRestart:
      break;
  }
  it->last = now;
  return Verdict::kAccepted;
}

namespace {

// The lower median of the first n values (n >= 1); reorders them.
double Median(double* v, std::size_t n) {
  const std::size_t k = (n - 1) / 2;
  std::nth_element(v, v + k, v + n);
  return v[k];
}

}  // namespace

void SampleClock::Observe(Time arrival, Time t) {
  window_.push_back(Input{arrival, t});
  ++observed_;
}

std::optional<double> SampleClock::Rate() const {
  std::array<double, kWindow> medians{};
  std::array<double, kWindow> slopes{};
  std::size_t m = 0;
  for (std::size_t i = 0; i < window_.size(); ++i) {
    std::size_t n = 0;
    for (std::size_t j = 0; j < window_.size(); ++j) {
      const Duration da = window_[i].arrival - window_[j].arrival;
      if (j != i && std::abs(da) >= kMinSlopeSpan)
        slopes[n++] = (window_[i].t - window_[j].t) / da;
    }
    if (n > 0)
      medians[m++] = Median(slopes.data(), n);
  }
  if (m < 3)
    return std::nullopt;
  return Median(medians.data(), m);
}

std::optional<Duration> SampleClock::Skew(Time now, Time t) {
  const std::size_t size = window_.size();
  if (size == 0)
    return std::nullopt;
  std::array<double, kWindow> v{};
  for (std::size_t j = 0; j < size; ++j)
    v[j] = window_[j].t - window_[j].arrival;
  const Duration real_time = t - (now + Median(v.data(), size));
  // The newest and the oldest arrival of the window.
  const Time newest = window_.back().arrival;
  const Time oldest =
      std::min_element(window_.begin(), window_.end(), [](const Input& a, const Input& b) {
        return a.arrival < b.arrival;
      })->arrival;
  if (now - newest > newest - oldest)
    return real_time;
  if (!rate_ || observed_ - rate_at_ >= kRateEvery) {
    rate_ = Rate();
    rate_at_ = observed_;
  }
  if (!rate_)
    return real_time;
  for (std::size_t j = 0; j < size; ++j)
    v[j] = window_[j].t + *rate_ * (now - window_[j].arrival);
  const Duration steady = t - Median(v.data(), size);
  return std::abs(steady) < std::abs(real_time) ? steady : real_time;
}

RateLimiter::Verdict RateLimiter::Check(const Address& source, Time now) {
  auto it = std::find_if(sources_.begin(), sources_.end(),
                         [&](const Source& s) { return s.address == source; });
  if (it == sources_.end()) {
    if (sources_.size() >= max_) {
      it = LeastRecent(sources_);
      *it = Source{source, rate_, now};
    } else {
      sources_.push_back(Source{source, rate_, now});
      it = sources_.end() - 1;
    }
  }
  it->tokens = std::min(rate_, it->tokens + (now - it->last) * rate_);
  it->last = now;
  if (total_last_ && std::isfinite(total_rate_))
    total_tokens_ = std::min(total_rate_, total_tokens_ + (now - *total_last_) * total_rate_);
  total_last_ = now;
  if (it->tokens < 1.0)
    return Verdict::kSourceLimit;
  if (total_tokens_ < 1.0)
    return Verdict::kTotalLimit;
  it->tokens -= 1.0;
  total_tokens_ -= 1.0;
  return Verdict::kAllowed;
}

bool LogLimit::Allow(Time now, std::uint64_t* suppressed) {
  if (now - last_ < period_) {
    ++held_;
    return false;
  }
  if (suppressed != nullptr)
    *suppressed = held_;
  held_ = 0;
  last_ = now;
  return true;
}

void LatencyStats::Add(double microseconds) {
  samples_.push_back(microseconds);
  ++count_;
  max_ = std::max(max_, microseconds);
}

double LatencyStats::Quantile(double q) const {
  const std::size_t n = samples_.size();
  if (n == 0)
    return 0.0;
  std::vector<double> kept(samples_.begin(), samples_.end());
  const auto k = static_cast<std::size_t>(q * static_cast<double>(n - 1) + 0.5);
  std::nth_element(kept.begin(), kept.begin() + static_cast<std::ptrdiff_t>(k), kept.end());
  return kept[k];
}

}  // namespace ratem::net
