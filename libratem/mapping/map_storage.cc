// The slots of a TemporalMap: creation, use, lookup, removal and the
// budgets (docs/design.md 3a), and its remote modalities.

#include <algorithm>
#include <stdexcept>
#include <string>

#include "mapping/map_internal.h"
#include "mapping/temporal_map.h"

namespace ratem::mapping {

using detail::EraseKeepingOrder;
using detail::EraseValue;

TemporalMap::TemporalMap(const TemporalMap& other) = default;
TemporalMap::TemporalMap(TemporalMap&& other) noexcept = default;
TemporalMap& TemporalMap::operator=(const TemporalMap& other) = default;
TemporalMap& TemporalMap::operator=(TemporalMap&& other) noexcept = default;
TemporalMap::~TemporalMap() = default;

// ---------------------------------------------------------------------------
// Slots and lists.

std::uint32_t TemporalMap::SlotOf(ReceptorId id) const {
  const auto it = slot_of_.find(id);
  if (it == slot_of_.end())
    throw std::out_of_range("no receptor with id " + std::to_string(id));
  return it->second;
}

void TemporalMap::TouchReceptor(std::uint32_t slot) {
  receptors_[slot].r.used = ++clock_;
  receptors_.Touch(slot);
}

void TemporalMap::TouchEdge(std::uint32_t edge) {
  edges_[edge].e.used = ++clock_;
  edges_.Touch(edge);
}

void TemporalMap::TouchCross(std::uint32_t cross) {
  cross_[cross].e.used = ++clock_;
  cross_.Touch(cross);
}

std::uint32_t TemporalMap::NewReceptor(EventId event) {
  const std::uint32_t slot = receptors_.Take();
  ReceptorSlot& s = receptors_[slot];
  s.orphan = false;
  s.r.id = next_id_++;
  s.r.event = event;
  s.r.activity = 0.0;
  s.r.last.reset();
  s.r.warp = 1.0;
  s.r.in.clear();
  s.r.out.clear();
  s.r.cross_in.clear();
  slot_of_.emplace(s.r.id, slot);
  by_event_[event].push_back(slot);
  s.r.used = ++clock_;
  return slot;
}

// ---------------------------------------------------------------------------
// Inspection.

std::optional<ReceptorId> TemporalMap::winner() const {
  if (!winner_)
    return std::nullopt;
  return receptors_[*winner_].r.id;
}

std::size_t TemporalMap::modality_count() const {
  return static_cast<std::size_t>(
      std::count_if(modalities_.begin(), modalities_.end(), [](const auto& m) { return m.alive; }));
}

const Receptor& TemporalMap::receptor(ReceptorId id) const {
  return receptors_[SlotOf(id)].r;
}

const InternalEdge& TemporalMap::edge(EdgeIndex index) const {
  if (!edges_.alive(index))
    throw std::out_of_range("no internal edge at index " + std::to_string(index));
  return edges_[index].e;
}

const CrossEdge& TemporalMap::cross_edge(EdgeIndex index) const {
  if (!cross_.alive(index))
    throw std::out_of_range("no cross edge at index " + std::to_string(index));
  return cross_[index].e;
}

const InternalEdge* TemporalMap::FindEdge(ReceptorId source, ReceptorId target) const {
  const auto s = slot_of_.find(source);
  const auto t = slot_of_.find(target);
  if (s == slot_of_.end() || t == slot_of_.end())
    return nullptr;
  for (const EdgeIndex index : receptors_[s->second].r.out) {
    if (edges_[index].target == t->second)
      return &edges_[index].e;
  }
  return nullptr;
}

std::vector<ReceptorId> TemporalMap::ReceptorsOf(EventId event) const {
  std::vector<ReceptorId> ids;
  const auto it = by_event_.find(event);
  if (it != by_event_.end()) {
    for (const std::uint32_t slot : it->second)
      ids.push_back(receptors_[slot].r.id);
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

std::vector<ReceptorId> TemporalMap::ReceptorIds() const {
  std::vector<ReceptorId> ids;
  ids.reserve(slot_of_.size());
  for (const auto& [id, slot] : slot_of_)
    ids.push_back(id);
  return ids;
}

std::vector<CrossEdge> TemporalMap::CrossEdges() const {
  std::vector<CrossEdge> all;
  for (std::uint32_t i = 0; i < cross_.end(); ++i) {
    if (cross_.alive(i))
      all.push_back(cross_[i].e);
  }
  return all;
}

std::vector<std::string> TemporalMap::modality_names() const {
  std::vector<std::string> names;
  for (const Modality& m : modalities_) {
    if (m.alive)
      names.push_back(m.name);
  }
  return names;
}

// Lists the cross edge in its target's cross_in, which is kept ordered by
// (modality, source): gamma's sum and the choice of the best cross edge then
// go through the edges in an order that does not depend on when each was
// made or removed, so a map restored from a snapshot (whose edges come back
// in their order of use) sums to the same bits as the original.
void TemporalMap::AddCrossIn(std::uint32_t cross) {
  const CrossEdge& e = cross_[cross].e;
  std::vector<EdgeIndex>& in = receptors_[cross_[cross].target].r.cross_in;
  const auto at = std::lower_bound(in.begin(), in.end(), cross, [&](EdgeIndex a, EdgeIndex) {
    const CrossEdge& x = cross_[a].e;
    return x.modality < e.modality || (x.modality == e.modality && x.source < e.source);
  });
  in.insert(at, cross);
}

std::uint32_t TemporalMap::FindEdgeSlot(std::uint32_t source, std::uint32_t target) const {
  for (const EdgeIndex i : receptors_[source].r.out) {
    if (edges_[i].target == target)
      return i;
  }
  return kNone;
}

// ---------------------------------------------------------------------------
// Removal.

bool TemporalMap::InFront(std::uint32_t slot) const {
  return winner_ == slot || last_created_ == slot ||
         std::find(previous_high_.begin(), previous_high_.end(), slot) != previous_high_.end();
}

void TemporalMap::RemoveEdge(std::uint32_t edge, bool strand) {
  if (!edges_.alive(edge))
    return;
  EdgeSlot& e = edges_[edge];
  EraseValue(receptors_[e.source].r.out, edge);
  ReceptorSlot& target = receptors_[e.target];
  EraseValue(target.r.in, edge);
  edges_.Free(edge);
  ++counters_.edges_removed;
  if (strand && receptors_.alive(e.target) && target.r.in.empty() && !target.orphan) {
    target.orphan = true;
    orphans_.push_back(e.target);
  }
}

void TemporalMap::RemoveCross(std::uint32_t cross) {
  if (!cross_.alive(cross))
    return;
  CrossSlot& c = cross_[cross];
  EraseKeepingOrder(receptors_[c.target].r.cross_in, cross);
  auto& remote = modalities_[c.e.modality].receptors;
  const auto it = remote.find(c.e.source);
  if (it != remote.end()) {
    EraseValue(it->second.out, cross);
    if (it->second.out.empty())
      remote.erase(it);
  }
  cross_.Free(cross);
  ++counters_.edges_removed;
}

void TemporalMap::RemoveReceptor(std::uint32_t slot, bool strand) {
  if (!receptors_.alive(slot))
    return;
  ReceptorSlot& s = receptors_[slot];
  while (!s.r.in.empty())
    RemoveEdge(s.r.in.back());
  while (!s.r.out.empty())
    RemoveEdge(s.r.out.back(), strand);
  while (!s.r.cross_in.empty())
    RemoveCross(s.r.cross_in.back());
  auto& same_event = by_event_[s.r.event];
  std::erase(same_event, slot);
  if (same_event.empty())
    by_event_.erase(s.r.event);
  if (carried_ && carried_->receptor == s.r.id)
    carried_.reset();
  slot_of_.erase(s.r.id);
  ForgetFront(slot);
  if (s.orphan) {
    s.orphan = false;
    std::erase(orphans_, slot);
  }
  receptors_.Free(slot);
  ++counters_.receptors_removed;
}

void TemporalMap::ForgetFront(std::uint32_t slot) {
  if (winner_ == slot)
    winner_.reset();
  if (last_created_ == slot)
    last_created_.reset();
  std::erase(previous_high_, slot);
}

void TemporalMap::Maintain() {
  for (const std::uint32_t e : weak_edges_) {
    if (edges_.alive(e) && edges_[e].e.line.weight < mapping_.edge_min_weight)
      RemoveEdge(e);
  }
  weak_edges_.clear();
  for (const std::uint32_t c : weak_cross_) {
    if (cross_.alive(c) && cross_[c].e.line.weight < mapping_.edge_min_weight)
      RemoveCross(c);
  }
  weak_cross_.clear();
  // Budgets: the least recently used go first; the wave front stays.
  const auto max_receptors = static_cast<std::size_t>(mapping_.max_receptors);
  std::uint32_t candidate = receptors_.oldest();
  while (slot_of_.size() > max_receptors && candidate != kNone) {
    const std::uint32_t next = receptors_.newer(candidate);
    if (!InFront(candidate)) {
      RemoveReceptor(candidate, false);
      ++counters_.evictions;
    }
    candidate = next;
  }
  const auto max_edges = static_cast<std::size_t>(mapping_.max_edges);
  while (edges_.size() + cross_.size() > max_edges) {
    const std::uint32_t e = edges_.oldest();
    const std::uint32_t c = cross_.oldest();
    if (c == kNone || (e != kNone && edges_[e].e.used <= cross_[c].e.used))
      RemoveEdge(e, false);
    else
      RemoveCross(c);
    ++counters_.evictions;
  }
  // Receptors left without internal input can never be reached by a wave:
  // they go once they are out of the wave front; removing one may leave its
  // successors without input in turn.
  std::vector<std::uint32_t>& waiting = waiting_;
  waiting.clear();
  while (!orphans_.empty()) {
    const std::uint32_t slot = orphans_.back();
    orphans_.pop_back();
    ReceptorSlot& s = receptors_[slot];
    s.orphan = false;
    if (!receptors_.alive(slot) || !s.r.in.empty())
      continue;
    if (InFront(slot)) {
      waiting.push_back(slot);
      continue;
    }
    RemoveReceptor(slot);
  }
  for (const std::uint32_t slot : waiting) {
    receptors_[slot].orphan = true;
    orphans_.push_back(slot);
  }
}

// ---------------------------------------------------------------------------
// Remote modalities.

std::optional<std::uint32_t> TemporalMap::FindModality(std::string_view name) const {
  for (std::uint32_t i = 0; i < modalities_.size(); ++i) {
    if (modalities_[i].alive && modalities_[i].name == name)
      return i;
  }
  return std::nullopt;
}

void TemporalMap::RemoveModality(std::uint32_t m) {
  // Its remote entries are the sources of its cross edges, and only those.
  std::vector<EdgeIndex> gone;
  for (const auto& [id, r] : modalities_[m].receptors)
    gone.insert(gone.end(), r.out.begin(), r.out.end());
  for (const EdgeIndex c : gone)
    RemoveCross(c);
  modalities_[m] = Modality{};
  ++counters_.modalities_removed;
}

void TemporalMap::EvictOldestModality() {
  std::uint32_t oldest = kNone;
  for (std::uint32_t i = 0; i < modalities_.size(); ++i) {
    if (modalities_[i].alive &&
        (oldest == kNone || modalities_[i].heard < modalities_[oldest].heard)) {
      oldest = i;
    }
  }
  RemoveModality(oldest);
  ++counters_.evictions;
}

std::uint32_t TemporalMap::ModalityFor(std::string_view name, std::uint64_t map_id) {
  if (const auto found = FindModality(name)) {
    // 0: not known yet (a state from before map ids): the first one heard is it.
    if (modalities_[*found].map_id == 0)
      modalities_[*found].map_id = map_id;
    if (modalities_[*found].map_id == map_id)
      return *found;
    // A new map under the same name: the old receptor ids mean nothing now.
    RemoveModality(*found);
  } else if (modality_count() >= static_cast<std::size_t>(fusion_.max_modalities)) {
    EvictOldestModality();
  }
  std::uint32_t slot = kNone;
  for (std::uint32_t i = 0; i < modalities_.size(); ++i) {
    if (!modalities_[i].alive) {
      slot = i;
      break;
    }
  }
  if (slot == kNone) {
    slot = static_cast<std::uint32_t>(modalities_.size());
    modalities_.emplace_back();
  }
  Modality& m = modalities_[slot];
  m.alive = true;
  m.name = std::string(name);
  m.map_id = map_id;
  return slot;
}

}  // namespace ratem::mapping
