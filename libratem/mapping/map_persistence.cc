// Export and restore of a TemporalMap (MapState).

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "mapping/map_internal.h"
#include "mapping/temporal_map.h"

namespace ratem::mapping {

namespace {

[[noreturn]] void Inconsistent(const std::string& what) {
  throw std::invalid_argument("inconsistent map state: " + what);
}

// The indices of `items` in the order of their `used` stamps (ties: as listed).
template <typename T>
std::vector<std::size_t> ByUse(const std::vector<T>& items) {
  std::vector<std::size_t> order(items.size());
  for (std::size_t i = 0; i < order.size(); ++i)
    order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return items[a].used < items[b].used; });
  return order;
}

// Refuses a second edge from one source to receptor slot `target`: `outs` are
// the source's edges so far, slots of `edges`.
template <typename Slots>
void RefuseRepeat(const std::vector<EdgeIndex>& outs, const Slots& edges, std::uint32_t target,
                  const char* problem) {
  for (const EdgeIndex out : outs) {
    if (edges[out].target == target)
      Inconsistent(problem);
  }
}

bool ValidLine(const DelayLine& l) {
  return std::isfinite(l.delay) && l.delay >= 0.0 && std::isfinite(l.sigma) && l.sigma > 0.0 &&
         l.rate >= 0.0 && l.rate <= 1.0 && l.weight >= 0.0 && l.weight <= 1.0;
}

}  // namespace

void MapState::ClearWaves() {
  for (ReceptorState& r : receptors) {
    r.last.reset();
    r.activity = 0.0;
  }
  for (ModalityState& m : modalities) {
    m.receptors.clear();
    m.most_active.reset();
  }
  winner.reset();
  last_created.reset();
  previous_high.clear();
  last_event_time.reset();
  carried.reset();
}

TemporalMap::TemporalMap(const MappingOptions& mapping, const FusionOptions& fusion,
                         const MapState& state)
    : TemporalMap(mapping, fusion) {
  counters_ = state.counters;
  // Receptors, in the order of their last activation.
  const std::vector<std::size_t> order = ByUse(state.receptors);
  ReceptorId largest = 0;
  std::uint64_t clock = state.clock;
  receptors_.reserve(order.size());
  for (const std::size_t i : order) {
    const MapState::ReceptorState& r = state.receptors[i];
    if (!(r.activity >= 0.0 && r.activity <= 1.0))
      Inconsistent("receptor activity outside [0, 1]");
    if (!(std::isfinite(r.warp) && r.warp > 0.0))
      Inconsistent("receptor warp not positive");
    if (r.last && !std::isfinite(*r.last))
      Inconsistent("receptor activation time not finite");
    if (state.next_id != 0 && r.id >= state.next_id)
      Inconsistent("receptor id " + std::to_string(r.id) + " not below next_id");
    if (slot_of_.contains(r.id))
      Inconsistent("receptor id " + std::to_string(r.id) + " listed twice");
    const std::uint32_t slot = receptors_.Take();
    ReceptorSlot& s = receptors_[slot];
    s.r.id = r.id;
    s.r.event = r.event;
    s.r.activity = r.activity;
    s.r.last = r.last;
    // A map saved under other bounds continues inside these.
    s.r.warp = std::clamp(r.warp, mapping_.tau_min, mapping_.tau_max);
    s.r.used = r.used;
    slot_of_.emplace(r.id, slot);
    by_event_[r.event].push_back(slot);
    largest = std::max(largest, r.id);
    clock = std::max(clock, r.used);
  }
  next_id_ = state.next_id != 0 ? state.next_id : (receptors_.size() == 0 ? 0 : largest + 1);

  for (const std::size_t i : ByUse(state.edges)) {
    const InternalEdge& e = state.edges[i];
    const auto source = slot_of_.find(e.source);
    const auto target = slot_of_.find(e.target);
    if (source == slot_of_.end() || target == slot_of_.end())
      Inconsistent("internal edge names a missing receptor");
    if (!ValidLine(e.line))
      Inconsistent("edge parameters out of range");
    RefuseRepeat(receptors_[source->second].r.out, edges_, target->second,
                 "internal edge listed twice");
    const std::uint32_t index = edges_.Take();
    EdgeSlot& slot = edges_[index];
    slot.e = e;
    slot.source = source->second;
    slot.target = target->second;
    receptors_[slot.source].r.out.push_back(index);
    receptors_[slot.target].r.in.push_back(index);
    clock = std::max(clock, e.used);
  }

  for (const MapState::ModalityState& m : state.modalities) {
    if (m.name.empty())
      Inconsistent("modality without a name");
    if (FindModality(m.name))
      Inconsistent("modality '" + m.name + "' listed twice");
    Modality& modality = modalities_.emplace_back();
    modality.alive = true;
    modality.name = m.name;
    modality.map_id = m.map_id;
    modality.present = m.present;
    modality.heard = m.heard;
    clock = std::max(clock, m.heard);
    for (const auto& r : m.receptors) {
      if (!(r.activity >= 0.0 && r.activity <= 1.0) || !std::isfinite(r.last))
        Inconsistent("remote receptor of modality '" + m.name + "' out of range");
      if (!modality.receptors.emplace(r.id, RemoteReceptor{r.activity, r.last, {}}).second)
        Inconsistent("remote receptor listed twice in modality '" + m.name + "'");
    }
    if (m.most_active) {
      if (!(m.most_active->activity >= 0.0 && m.most_active->activity <= 1.0) ||
          !std::isfinite(m.most_active->last)) {
        Inconsistent("most active remote receptor out of range");
      }
      modality.most_active =
          MostActive{m.most_active->id, m.most_active->activity, m.most_active->last};
    }
  }
  for (const std::size_t i : ByUse(state.cross_edges)) {
    const CrossEdge& e = state.cross_edges[i];
    const auto target = slot_of_.find(e.target);
    if (target == slot_of_.end())
      Inconsistent("cross edge names a missing receptor");
    if (e.modality >= modalities_.size())
      Inconsistent("cross edge names a missing modality");
    if (!ValidLine(e.line))
      Inconsistent("edge parameters out of range");
    RemoteReceptor& source = modalities_[e.modality].receptors[e.source];
    RefuseRepeat(source.out, cross_, target->second, "cross edge listed twice");
    const std::uint32_t index = cross_.Take();
    CrossSlot& slot = cross_[index];
    slot.e = e;
    slot.target = target->second;
    AddCrossIn(index);
    source.out.push_back(index);
    clock = std::max(clock, e.used);
  }
  // Remote entries exist for the sources of cross edges only.
  for (Modality& m : modalities_)
    std::erase_if(m.receptors, [](const auto& entry) { return entry.second.out.empty(); });
  // A state saved under a larger fusion.max_modalities keeps the modalities
  // heard most recently.
  while (modality_count() > static_cast<std::size_t>(fusion_.max_modalities)) {
    EvictOldestModality();
  }

  const auto slot_for = [&](ReceptorId id, const char* what) {
    const auto it = slot_of_.find(id);
    if (it == slot_of_.end())
      Inconsistent(std::string(what) + " names a missing receptor");
    return it->second;
  };
  if (state.winner)
    winner_ = slot_for(*state.winner, "winner");
  if (state.last_created)
    last_created_ = slot_for(*state.last_created, "last created");
  for (const ReceptorId r : state.previous_high)
    previous_high_.push_back(slot_for(r, "previous high receptors"));
  if (state.last_event_time && !std::isfinite(*state.last_event_time))
    Inconsistent("last event time not finite");
  last_event_time_ = state.last_event_time;
  if (state.carried) {
    const Prediction& c = *state.carried;
    if (!slot_of_.contains(c.receptor) || receptors_[slot_of_.at(c.receptor)].r.event != c.event)
      Inconsistent("carried prediction names a missing receptor");
    if (!std::isfinite(c.expected) || !std::isfinite(c.score) ||
        !(std::isfinite(c.tolerance) && c.tolerance >= 0.0))
      Inconsistent("carried prediction not finite");
    if (!(c.support >= 0.0 && c.total >= c.support && std::isfinite(c.total)))
      Inconsistent("carried prediction's evidence not 0 <= support <= total");
    carried_ = c;
  }
  clock_ = clock;
  // The chain of winners; ids that no longer name a receptor only end the
  // walk of a context split.
  if (state.history.size() > static_cast<std::size_t>(mapping_.context_depth) + 1) {
    history_.assign(state.history.end() - mapping_.context_depth - 1, state.history.end());
  } else {
    history_ = state.history;
  }
  for (const ReceptorId id : history_) {
    if (state.next_id != 0 && id >= state.next_id)
      Inconsistent("history names receptor id " + std::to_string(id) + " not below next_id");
  }
  // The calibration record (3i); a state without one starts it afresh.
  if (!state.calibration.empty()) {
    if (state.calibration.size() != kCalibrationBins)
      Inconsistent("calibration has " + std::to_string(state.calibration.size()) + " bins, not " +
                   std::to_string(kCalibrationBins));
    for (std::size_t b = 0; b < kCalibrationBins; ++b) {
      const CalibrationBin& c = state.calibration[b];
      if (!(c.hits >= 0.0 && c.hits <= c.predictions && c.predictions < kCalibrationCap))
        Inconsistent("calibration bin " + std::to_string(b) + " not 0 <= hits <= predictions < " +
                     std::to_string(kCalibrationCap));
      calibration_[b] = c;
    }
  }
  // Receptors that lost their input and wait for the front to move on.
  for (const ReceptorId id : state.orphans) {
    const std::uint32_t slot = slot_for(id, "orphans");
    if (!receptors_[slot].orphan) {
      receptors_[slot].orphan = true;
      orphans_.push_back(slot);
    }
  }
  Predict();
}

MapState TemporalMap::ExportState() const {
  MapState state;
  state.receptors.reserve(slot_of_.size());
  for (std::uint32_t i = receptors_.oldest(); i != kNone; i = receptors_.newer(i)) {
    const Receptor& r = receptors_[i].r;
    state.receptors.push_back({r.id, r.event, r.activity, r.last, r.warp, r.used});
  }
  state.edges.reserve(edges_.size());
  for (std::uint32_t i = edges_.oldest(); i != kNone; i = edges_.newer(i))
    state.edges.push_back(edges_[i].e);
  std::vector<ModalityIndex> index_of(modalities_.size(), 0);
  for (std::uint32_t m = 0; m < modalities_.size(); ++m) {
    const Modality& modality = modalities_[m];
    if (!modality.alive)
      continue;
    index_of[m] = static_cast<ModalityIndex>(state.modalities.size());
    MapState::ModalityState& ms = state.modalities.emplace_back();
    ms.name = modality.name;
    ms.map_id = modality.map_id;
    ms.present = modality.present;
    ms.heard = modality.heard;
    for (const auto& [id, r] : modality.receptors) {
      if (r.last)
        ms.receptors.push_back({id, r.activity, *r.last});
    }
    std::sort(ms.receptors.begin(), ms.receptors.end(),
              [](const auto& a, const auto& b) { return a.id < b.id; });
    if (modality.most_active) {
      ms.most_active =
          MapState::RemoteReceptorState{modality.most_active->receptor,
                                        modality.most_active->activity, modality.most_active->time};
    }
  }
  state.cross_edges.reserve(cross_.size());
  for (std::uint32_t i = cross_.oldest(); i != kNone; i = cross_.newer(i)) {
    CrossEdge e = cross_[i].e;
    e.modality = index_of[e.modality];
    state.cross_edges.push_back(e);
  }
  const auto id = [&](std::uint32_t slot) { return receptors_[slot].r.id; };
  if (winner_)
    state.winner = id(*winner_);
  if (last_created_)
    state.last_created = id(*last_created_);
  for (const std::uint32_t slot : previous_high_)
    state.previous_high.push_back(id(slot));
  state.last_event_time = last_event_time_;
  state.carried = carried_;
  for (const std::uint32_t slot : orphans_)
    state.orphans.push_back(receptors_[slot].r.id);
  state.history = history_;
  state.calibration.assign(calibration_.begin(), calibration_.end());
  state.next_id = next_id_;
  state.clock = clock_;
  state.counters = counters_;
  return state;
}
}  // namespace ratem::mapping
