#include "peers.h"

#include <algorithm>

namespace ratem::daemon {

void PeerTable::AddCandidate(const std::string& address) {
  for (const Peer& p : peers_) {
    if (p.address == address)
      return;
  }
  if (std::find(candidates_.begin(), candidates_.end(), address) == candidates_.end()) {
    candidates_.push_back(address);
  }
}

bool PeerTable::Heard(const std::string& name, std::uint64_t instance, std::uint64_t sequence,
                      const std::string& address, Time now) {
  candidates_.erase(std::remove(candidates_.begin(), candidates_.end(), address),
                    candidates_.end());
  auto it =
      std::find_if(peers_.begin(), peers_.end(), [&](const Peer& p) { return p.name == name; });
  bool greet = false;
  if (it == peers_.end()) {
    Peer p;
    p.name = name;
    p.instance = instance;
    peers_.push_back(p);
    it = peers_.end() - 1;
    greet = true;
  } else if (it->instance != instance) {
    it->instance = instance;
    it->last_sequence = 0;
    greet = true;
  }
  greet = greet || !it->alive;
  it->address = address;
  it->alive = true;
  it->last_heard = now;
  if (sequence != 0) {
    if (it->last_sequence != 0 && sequence > it->last_sequence + 1) {
      it->lost += sequence - it->last_sequence - 1;
    }
    it->last_sequence = std::max(it->last_sequence, sequence);
  }
  return greet;
}

void PeerTable::Bye(const std::string& name) {
  for (Peer& p : peers_) {
    if (p.name == name)
      p.alive = false;
  }
}

void PeerTable::CountActivation(const std::string& name) {
  for (Peer& p : peers_) {
    if (p.name == name)
      ++p.activations;
  }
}

std::vector<std::string> PeerTable::Expire(Time now) {
  std::vector<std::string> gone;
  for (Peer& p : peers_) {
    if (p.alive && now - p.last_heard > timeout_) {
      p.alive = false;
      gone.push_back(p.name);
    }
  }
  return gone;
}

const Peer* PeerTable::Find(const std::string& name) const {
  for (const Peer& p : peers_) {
    if (p.name == name)
      return &p;
  }
  return nullptr;
}

void LatencyStats::Add(double microseconds) {
  samples_[next_] = microseconds;
  next_ = (next_ + 1) % samples_.size();
  ++count_;
  max_ = std::max(max_, microseconds);
}

double LatencyStats::Quantile(double q) const {
  const std::size_t n = std::min<std::uint64_t>(count_, samples_.size());
  if (n == 0)
    return 0.0;
  std::vector<double> kept(samples_.begin(), samples_.begin() + static_cast<std::ptrdiff_t>(n));
  const auto k = static_cast<std::size_t>(q * static_cast<double>(n - 1) + 0.5);
  std::nth_element(kept.begin(), kept.begin() + static_cast<std::ptrdiff_t>(k), kept.end());
  return kept[k];
}

}  // namespace ratem::daemon
