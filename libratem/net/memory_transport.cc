#include "net/memory_transport.h"

#include <algorithm>
#include <stdexcept>

namespace ratem::net {

MemoryTransport::~MemoryTransport() {
  Close();
}

bool MemoryTransport::Send(const Endpoint& to, std::span<const std::uint8_t> bytes,
                           std::string* error) {
  if (closed_) {
    if (error != nullptr)
      *error = "closed";
    return false;
  }
  network_->Send(local_, to, bytes);
  return true;
}

void MemoryTransport::Close() {
  if (closed_)
    return;
  closed_ = true;
  handler_ = nullptr;
  network_->Unbind(this);
}

MemoryNetwork::~MemoryNetwork() {
  // Transports that outlive the network only fail their sends.
  for (auto& [at, t] : bound_) {
    t->closed_ = true;
    t->handler_ = nullptr;
  }
}

std::unique_ptr<MemoryTransport> MemoryNetwork::Bind(const Endpoint& requested) {
  Endpoint at = requested;
  if (at.port == 0) {
    do {
      at.port = next_port_++;
    } while (bound_.count(at) != 0);
  }
  if (!at.address.is_multicast() && bound_.count(at) != 0)
    throw std::invalid_argument("memory network: " + Text(at) + " is bound already");
  std::unique_ptr<MemoryTransport> t(new MemoryTransport(*this, at));
  bound_.emplace(at, t.get());
  return t;
}

void MemoryNetwork::Unbind(MemoryTransport* t) {
  for (auto it = bound_.begin(); it != bound_.end(); ++it) {
    if (it->second == t) {
      bound_.erase(it);
      return;
    }
  }
}

void MemoryNetwork::SetFaults(const Endpoint& from, const Endpoint& to, const LinkFaults& faults) {
  faults_[{from, to}] = faults;
}

void MemoryNetwork::Cut(const Endpoint& e, bool cut) {
  cut_.erase(std::remove(cut_.begin(), cut_.end(), e), cut_.end());
  if (cut)
    cut_.push_back(e);
}

const LinkFaults& MemoryNetwork::FaultsOf(const Endpoint& from, const Endpoint& to) const {
  const auto it = faults_.find({from, to});
  return it == faults_.end() ? default_ : it->second;
}

void MemoryNetwork::At(Time at, std::function<void()> f) {
  events_.push(Event{std::max(at, now_), order_++, std::move(f)});
}

MemoryNetwork::Stats MemoryNetwork::stats(const Endpoint& from, const Endpoint& to) const {
  const auto it = link_stats_.find({from, Normalise(to)});
  return it == link_stats_.end() ? Stats() : it->second;
}

void MemoryNetwork::Send(const Endpoint& from, const Endpoint& to,
                         std::span<const std::uint8_t> bytes) {
  Stats& link = link_stats_[{from, Normalise(to)}];
  ++stats_.sent;
  ++link.sent;
  const bool cut = std::find(cut_.begin(), cut_.end(), from) != cut_.end() ||
                   std::find(cut_.begin(), cut_.end(), Normalise(to)) != cut_.end();
  const LinkFaults& f = FaultsOf(from, Normalise(to));
  // Every draw is made whatever the outcome, so that one link's faults do
  // not shift the draws of the others.
  const double lose = Uniform();
  const double twice = Uniform();
  const double delay = f.delay + f.jitter * Uniform();
  const double copy_delay = f.delay + f.jitter * Uniform();
  if (cut || lose < f.loss) {
    ++stats_.lost;
    ++link.lost;
    return;
  }
  auto shared = std::make_shared<std::vector<std::uint8_t>>(bytes.begin(), bytes.end());
  At(now_ + delay, [this, from, to, shared] { Deliver(from, to, *shared); });
  if (twice < f.duplicate) {
    ++stats_.duplicated;
    ++link.duplicated;
    At(now_ + copy_delay, [this, from, to, shared] { Deliver(from, to, *shared); });
  }
}

void MemoryNetwork::Deliver(const Endpoint& from, const Endpoint& to,
                            const std::vector<std::uint8_t>& bytes) {
  // A handler may bind or close transports: collect the receivers first.
  std::vector<MemoryTransport*> receivers;
  const auto [first, last] = bound_.equal_range(Normalise(to));
  for (auto it = first; it != last; ++it)
    receivers.push_back(it->second);
  Stats& link = link_stats_[{from, Normalise(to)}];
  if (receivers.empty()) {
    ++stats_.unreachable;
    ++link.unreachable;
    return;
  }
  for (MemoryTransport* t : receivers) {
    // Still bound (an earlier receiver's handler may have closed it)?
    bool bound = false;
    for (auto it = bound_.lower_bound(Normalise(to));
         it != bound_.end() && it->first == Normalise(to); ++it)
      bound = bound || it->second == t;
    if (!bound || !t->handler_)
      continue;
    ++stats_.delivered;
    ++link.delivered;
    const Transport::Handler h = t->handler_;
    h(Datagram{from, {bytes.data(), bytes.size()}, now_, bytes.size()});
  }
}

void MemoryNetwork::RunUntil(Time until) {
  while (!events_.empty() && events_.top().at <= until) {
    Event e = events_.top();
    events_.pop();
    now_ = std::max(now_, e.at);
    e.run();
  }
  now_ = std::max(now_, until);
}

}  // namespace ratem::net
