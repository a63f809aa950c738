#include "mapping/temporal_map.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace ratem::mapping {

double Window(Duration t, Duration delay, Duration sigma) {
  const double x = (t - delay) / sigma;
  const double x2 = x * x;
  return std::exp(-(x2 * x2));
}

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

void EraseValue(std::vector<EdgeIndex>& v, EdgeIndex value) {
  const auto it = std::find(v.begin(), v.end(), value);
  if (it != v.end()) {
    *it = v.back();
    v.pop_back();
  }
}

// As EraseValue, keeping the order of the rest.
void EraseKeepingOrder(std::vector<EdgeIndex>& v, EdgeIndex value) {
  const auto it = std::find(v.begin(), v.end(), value);
  if (it != v.end())
    v.erase(it);
}

bool ValidLine(const DelayLine& l) {
  return std::isfinite(l.delay) && l.delay >= 0.0 && std::isfinite(l.sigma) && l.sigma > 0.0 &&
         l.rate >= 0.0 && l.rate <= 1.0 && l.weight >= 0.0 && l.weight <= 1.0;
}

}  // namespace

double EvidenceShare(const Prediction& p) {
  return p.total > 0.0 && p.support > 0.0 ? std::min(p.support / p.total, 1.0) : 0.0;
}

namespace {

std::size_t CalibrationBinOf(double share) {
  return std::min(static_cast<std::size_t>(std::max(share, 0.0) * kCalibrationBins),
                  kCalibrationBins - 1);
}

}  // namespace

std::string_view PredictionSourceName(PredictionSource source) {
  switch (source) {
    case PredictionSource::kWinner:
      return "winner";
    case PredictionSource::kFront:
      return "front";
    case PredictionSource::kSibling:
      return "sibling";
    case PredictionSource::kCarried:
      return "carried";
  }
  return "unknown";
}

TemporalMap::TemporalMap(const MappingOptions& mapping, const FusionOptions& fusion)
    : mapping_(mapping), fusion_(fusion) {
  Validate(mapping_, fusion_);
  log_c_lambda_ = std::log(mapping_.c_lambda);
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
    const auto slot = static_cast<std::uint32_t>(receptors_.size());
    ReceptorSlot& s = receptors_.emplace_back();
    s.alive = true;
    s.r.id = r.id;
    s.r.event = r.event;
    s.r.activity = r.activity;
    s.r.last = r.last;
    // A map saved under other bounds continues inside these.
    s.r.warp = std::clamp(r.warp, mapping_.tau_min, mapping_.tau_max);
    s.r.used = r.used;
    slot_of_.emplace(r.id, slot);
    by_event_[r.event].push_back(slot);
    Append(receptors_, receptor_lru_, slot);
    largest = std::max(largest, r.id);
    clock = std::max(clock, r.used);
  }
  next_id_ = state.next_id != 0 ? state.next_id : (receptors_.empty() ? 0 : largest + 1);

  for (const std::size_t i : ByUse(state.edges)) {
    const InternalEdge& e = state.edges[i];
    const auto source = slot_of_.find(e.source);
    const auto target = slot_of_.find(e.target);
    if (source == slot_of_.end() || target == slot_of_.end())
      Inconsistent("internal edge names a missing receptor");
    if (!ValidLine(e.line))
      Inconsistent("edge parameters out of range");
    for (const EdgeIndex out : receptors_[source->second].r.out) {
      if (edges_[out].target == target->second)
        Inconsistent("internal edge listed twice");
    }
    const std::uint32_t index = NewEdgeSlot();
    EdgeSlot& slot = edges_[index];
    slot.e = e;
    slot.source = source->second;
    slot.target = target->second;
    receptors_[slot.source].r.out.push_back(index);
    receptors_[slot.target].r.in.push_back(index);
    Append(edges_, edge_lru_, index);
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
    for (const EdgeIndex out : source.out) {
      if (cross_[out].target == target->second)
        Inconsistent("cross edge listed twice");
    }
    const std::uint32_t index = NewCrossSlot();
    CrossSlot& slot = cross_[index];
    slot.e = e;
    slot.target = target->second;
    AddCrossIn(index);
    source.out.push_back(index);
    Append(cross_, cross_lru_, index);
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
  for (std::uint32_t i = receptor_lru_.head; i != kNone; i = receptors_[i].lru.next) {
    const Receptor& r = receptors_[i].r;
    state.receptors.push_back({r.id, r.event, r.activity, r.last, r.warp, r.used});
  }
  state.edges.reserve(edge_count_);
  for (std::uint32_t i = edge_lru_.head; i != kNone; i = edges_[i].lru.next)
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
  state.cross_edges.reserve(cross_count_);
  for (std::uint32_t i = cross_lru_.head; i != kNone; i = cross_[i].lru.next) {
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

// ---------------------------------------------------------------------------
// Slots and lists.

std::uint32_t TemporalMap::SlotOf(ReceptorId id) const {
  const auto it = slot_of_.find(id);
  if (it == slot_of_.end())
    throw std::out_of_range("no receptor with id " + std::to_string(id));
  return it->second;
}

template <typename Slots>
void TemporalMap::Unlink(Slots& slots, LruList& list, std::uint32_t i) {
  Links& l = slots[i].lru;
  if (l.prev != kNone)
    slots[l.prev].lru.next = l.next;
  else
    list.head = l.next;
  if (l.next != kNone)
    slots[l.next].lru.prev = l.prev;
  else
    list.tail = l.prev;
  l = Links{};
}

template <typename Slots>
void TemporalMap::Append(Slots& slots, LruList& list, std::uint32_t i) {
  Links& l = slots[i].lru;
  l.prev = list.tail;
  l.next = kNone;
  if (list.tail != kNone)
    slots[list.tail].lru.next = i;
  else
    list.head = i;
  list.tail = i;
}

template <typename Slots>
void TemporalMap::MoveToTail(Slots& slots, LruList& list, std::uint32_t i) {
  if (list.tail == i)
    return;
  Unlink(slots, list, i);
  Append(slots, list, i);
}

void TemporalMap::TouchReceptor(std::uint32_t slot) {
  receptors_[slot].r.used = ++clock_;
  MoveToTail(receptors_, receptor_lru_, slot);
}

void TemporalMap::TouchEdge(std::uint32_t edge) {
  edges_[edge].e.used = ++clock_;
  MoveToTail(edges_, edge_lru_, edge);
}

void TemporalMap::TouchCross(std::uint32_t cross) {
  cross_[cross].e.used = ++clock_;
  MoveToTail(cross_, cross_lru_, cross);
}

template <typename Slots>
std::uint32_t TemporalMap::TakeSlot(Slots& slots, std::vector<std::uint32_t>& free) {
  std::uint32_t index;
  if (!free.empty()) {
    index = free.back();
    free.pop_back();
  } else {
    index = static_cast<std::uint32_t>(slots.size());
    slots.emplace_back();
  }
  slots[index].alive = true;
  return index;
}

std::uint32_t TemporalMap::NewReceptor(EventId event) {
  const std::uint32_t slot = TakeSlot(receptors_, free_receptors_);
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
  Append(receptors_, receptor_lru_, slot);
  s.r.used = ++clock_;
  return slot;
}

std::uint32_t TemporalMap::NewEdgeSlot() {
  ++edge_count_;
  return TakeSlot(edges_, free_edges_);
}

std::uint32_t TemporalMap::NewCrossSlot() {
  ++cross_count_;
  return TakeSlot(cross_, free_cross_);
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
  if (index >= edges_.size() || !edges_[index].alive)
    throw std::out_of_range("no internal edge at index " + std::to_string(index));
  return edges_[index].e;
}

const CrossEdge& TemporalMap::cross_edge(EdgeIndex index) const {
  if (index >= cross_.size() || !cross_[index].alive)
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
  for (const CrossSlot& c : cross_) {
    if (c.alive)
      all.push_back(c.e);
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

double TemporalMap::Gamma(ReceptorId target, Time t) const {
  return GammaSlot(SlotOf(target), t);
}

double TemporalMap::Evaluate(ReceptorId id, Time t) const {
  return EvaluateSlot(SlotOf(id), t).activity;
}

// ---------------------------------------------------------------------------
// Evaluation.

double TemporalMap::EdgeActivity(const EdgeSlot& e, Time t) const {
  const Receptor& source = receptors_[e.source].r;
  if (!source.last)
    return 0.0;
  const Duration elapsed = t - *source.last;
  if (elapsed < 0.0)
    return 0.0;
  return e.e.line.weight * Window(source.warp * elapsed, e.e.line.delay, e.e.line.sigma) *
         source.activity;
}

double TemporalMap::CrossActivity(const CrossSlot& e, Time t) const {
  const auto& receptors = modalities_[e.e.modality].receptors;
  const auto it = receptors.find(e.e.source);
  if (it == receptors.end() || !it->second.last)
    return 0.0;
  const Duration elapsed = t - *it->second.last;
  if (elapsed < 0.0)
    return 0.0;
  return e.e.line.weight * Window(elapsed, e.e.line.delay, e.e.line.sigma) * it->second.activity;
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

double TemporalMap::GammaSlot(std::uint32_t slot, Time t) const {
  const Receptor& r = receptors_[slot].r;
  if (r.cross_in.empty())
    return 0.0;
  double sum = 0.0;
  for (const EdgeIndex index : r.cross_in)
    sum += CrossActivity(cross_[index], t);
  return fusion_.c_l * std::tanh(sum / fusion_.c_m);
}

TemporalMap::Evaluation TemporalMap::EvaluateSlot(std::uint32_t slot, Time t) const {
  const Receptor& r = receptors_[slot].r;
  Evaluation result;
  double best = 0.0;
  for (const EdgeIndex index : r.in) {
    const double a = EdgeActivity(edges_[index], t);
    if (a > best) {
      best = a;
      result.best_edge = index;
    }
  }
  result.activity = Phi(mapping_.c_a * (mapping_.epsilon + best + GammaSlot(slot, t)));
  return result;
}

// ---------------------------------------------------------------------------
// Learning.

DelayLine TemporalMap::NewLine(Duration delay) const {
  DelayLine line;
  line.delay = delay;
  line.sigma = std::max(mapping_.t_pmax_s, mapping_.sigma0_factor * delay);
  line.rate = mapping_.lambda0;
  line.weight = 1.0;
  return line;
}

void TemporalMap::AdaptLine(DelayLine& line, Duration warped_elapsed) const {
  const double error = warped_elapsed - line.delay;
  line.delay += line.rate * error;                                               // (20)
  line.sigma += line.rate * (std::abs(error) + mapping_.t_pmax_s - line.sigma);  // (21)
  line.weight += line.rate * (1.0 - line.weight);                                // (22)
  line.rate = std::max(mapping_.lambda_min, mapping_.c_lambda * line.rate);      // (23)
}

void TemporalMap::CombineLine(DelayLine& kept, const DelayLine& other, double lambda_min) {
  // Each line's evidence is its weight over its learning rate: a line adapted
  // often has a small rate. The merged line is their evidence-weighted mean,
  // with the evidence of both.
  const double a = kept.weight / std::max(kept.rate, 1e-9);
  const double b = other.weight / std::max(other.rate, 1e-9);
  const double sum = a + b;
  if (sum > 0.0) {
    kept.delay = (a * kept.delay + b * other.delay) / sum;
    kept.sigma = (a * kept.sigma + b * other.sigma) / sum;
  }
  kept.weight = std::max(kept.weight, other.weight);
  const double inverse =
      (kept.rate > 0.0 ? 1.0 / kept.rate : 0.0) + (other.rate > 0.0 ? 1.0 / other.rate : 0.0);
  kept.rate = inverse > 0.0 ? std::max(lambda_min, 1.0 / inverse) : kept.rate;
}

std::uint32_t TemporalMap::AddEdge(std::uint32_t source, std::uint32_t target, Time t) {
  const Receptor& s = receptors_[source].r;
  return LinkEdge(source, target, NewLine(s.warp * std::max(0.0, t - *s.last)));
}

std::uint32_t TemporalMap::LinkEdge(std::uint32_t source, std::uint32_t target, DelayLine line) {
  const std::uint32_t index = NewEdgeSlot();
  EdgeSlot& e = edges_[index];
  e.source = source;
  e.target = target;
  e.e.source = receptors_[source].r.id;
  e.e.target = receptors_[target].r.id;
  e.e.line = line;
  receptors_[source].r.out.push_back(index);
  receptors_[target].r.in.push_back(index);
  Append(edges_, edge_lru_, index);
  e.e.used = ++clock_;
  // A receptor with an input is no orphan; one that starts a new edge is the
  // start of a chain that is being learned now, as a map's first receptor is,
  // and removing it would take the chain with it.
  for (const std::uint32_t end : {target, source}) {
    if (receptors_[end].orphan) {
      receptors_[end].orphan = false;
      std::erase(orphans_, end);
    }
  }
  return index;
}

bool TemporalMap::Decay(DelayLine& line) const {
  line.weight -= line.rate * mapping_.c_d * line.weight;  // (24)
  return line.weight < mapping_.edge_min_weight;
}

void TemporalMap::DecayInternal(std::uint32_t source) {
  for (const EdgeIndex index : receptors_[source].r.out) {
    if (Decay(edges_[index].e.line))
      weak_edges_.push_back(index);
  }
}

void TemporalMap::UpdateWarp(std::uint32_t winner, const EdgeSlot& best, Duration elapsed,
                             Duration delay) {
  if (!(elapsed > 0.0))
    return;
  const double source_warp = receptors_[best.source].r.warp;
  // The warp that maximises d(tau * elapsed): the learned delay over the
  // observed one, within the bounds.
  const double measured = std::clamp(delay / elapsed, mapping_.tau_min, mapping_.tau_max);
  const double warp = source_warp + mapping_.c_t * (measured - source_warp);
  receptors_[winner].r.warp = std::clamp(warp, mapping_.tau_min, mapping_.tau_max);
}

void TemporalMap::Adapt(std::uint32_t winner, Time t, const Evaluation& evaluation) {
  // The best internal input edge (E12), with the decay of its siblings first.
  if (evaluation.best_edge != kNone) {
    const std::uint32_t source = edges_[evaluation.best_edge].source;
    const Receptor& s = receptors_[source].r;
    const Duration elapsed = t - *s.last;
    const Duration old_delay = edges_[evaluation.best_edge].e.line.delay;
    if (mapping_.repair_chains) {
      // Every receptor of the previous wave front predicted; each one's
      // output edges decay once, the source's among them.
      for (const std::uint32_t front : previous_high_) {
        if (front != source)
          DecayInternal(front);
      }
    }
    DecayInternal(source);
    AdaptLine(edges_[evaluation.best_edge].e.line, s.warp * elapsed);
    TouchEdge(evaluation.best_edge);
    UpdateWarp(winner, edges_[evaluation.best_edge], elapsed, old_delay);
  }
  // The best cross edge per present remote modality; the cross inputs of a
  // present modality that gave nothing decay (24), so that cross edges from
  // a remote receptor that is gone fade by the same rule.
  Receptor& r = receptors_[winner].r;
  std::vector<std::pair<std::uint32_t, double>>& best = cross_best_;
  best.assign(modalities_.size(), {kNone, 0.0});
  for (const EdgeIndex index : r.cross_in) {
    const CrossSlot& c = cross_[index];
    if (!modalities_[c.e.modality].present)
      continue;
    const double a = CrossActivity(c, t);
    auto& b = best[c.e.modality];
    if (a >= mapping_.alpha_low && a > b.second)
      b = {index, a};
  }
  for (const EdgeIndex index : r.cross_in) {
    CrossSlot& c = cross_[index];
    if (!modalities_[c.e.modality].present || best[c.e.modality].first == index)
      continue;
    if (CrossActivity(c, t) < mapping_.alpha_low && Decay(c.e.line))
      weak_cross_.push_back(index);
  }
  for (const auto& [index, activity] : best) {
    if (index == kNone)
      continue;
    CrossSlot& c = cross_[index];
    RemoteReceptor& source = modalities_[c.e.modality].receptors.at(c.e.source);
    for (const EdgeIndex sibling : source.out) {
      if (Decay(cross_[sibling].e.line))
        weak_cross_.push_back(sibling);
    }
    AdaptLine(c.e.line, t - *source.last);
    TouchCross(index);
  }
}

std::size_t TemporalMap::CreateCrossEdges(std::uint32_t winner, Time t) {
  std::size_t created = 0;
  for (std::uint32_t m = 0; m < modalities_.size(); ++m) {
    Modality& modality = modalities_[m];
    if (!modality.alive)
      continue;
    const std::optional<MostActive> lma = modality.most_active;
    modality.most_active.reset();
    if (!lma || lma->activity <= mapping_.alpha_high)
      continue;
    RemoteReceptor& source = modality.receptors[lma->receptor];
    if (!source.last || *source.last < lma->time) {
      source.activity = lma->activity;
      source.last = lma->time;
    }
    const bool exists = std::any_of(source.out.begin(), source.out.end(),
                                    [&](EdgeIndex i) { return cross_[i].target == winner; });
    if (exists)
      continue;
    const std::uint32_t index = NewCrossSlot();
    CrossSlot& c = cross_[index];
    c.target = winner;
    c.e.modality = m;
    c.e.source = lma->receptor;
    c.e.target = receptors_[winner].r.id;
    c.e.line = NewLine(std::max(0.0, t - lma->time));
    source.out.push_back(index);
    AddCrossIn(index);
    Append(cross_, cross_lru_, index);
    c.e.used = ++clock_;
    ++created;
  }
  return created;
}

std::optional<std::uint32_t> TemporalMap::Consolidation(const std::vector<Evaluated>& evaluated,
                                                        const std::vector<std::uint32_t>& sources,
                                                        Time t) const {
  if (sources.empty())
    return std::nullopt;
  std::optional<std::uint32_t> best;
  double best_activity = -1.0;
  for (const Evaluated& candidate : evaluated) {
    // Every source must have an edge to the candidate whose window covers
    // the delay observed now: the receptor that would be created would fire
    // in the same context.
    const bool same_context = std::all_of(sources.begin(), sources.end(), [&](std::uint32_t s) {
      const Receptor& source = receptors_[s].r;
      const Duration observed = source.warp * (t - *source.last);
      return std::any_of(source.out.begin(), source.out.end(), [&](EdgeIndex i) {
        const EdgeSlot& e = edges_[i];
        return e.target == candidate.slot && std::abs(observed - e.e.line.delay) <= e.e.line.sigma;
      });
    });
    if (!same_context)
      continue;
    const double a = candidate.ev.activity;
    if (!best || a > best_activity ||
        (a == best_activity && receptors_[candidate.slot].r.id < receptors_[*best].r.id)) {
      best = candidate.slot;
      best_activity = a;
    }
  }
  return best;
}

std::optional<std::uint32_t> TemporalMap::Unknown(const std::vector<Evaluated>& evaluated,
                                                  const std::vector<std::uint32_t>& sources) const {
  // A context that knows no successor (a receptor just created, or none at
  // all) cannot tell the receptors of this event apart: a new one would only
  // copy them. The most active takes the event (ties: the oldest), and the
  // context split (docs/design.md 3b) separates them once what follows
  // differs.
  if (evaluated.empty())
    return std::nullopt;
  if (!std::all_of(sources.begin(), sources.end(),
                   [&](std::uint32_t s) { return receptors_[s].r.out.empty(); })) {
    return std::nullopt;
  }
  const Evaluated* best = nullptr;
  for (const Evaluated& e : evaluated) {
    if (!best || e.ev.activity > best->ev.activity ||
        (e.ev.activity == best->ev.activity &&
         receptors_[e.slot].r.id < receptors_[best->slot].r.id)) {
      best = &e;
    }
  }
  return best->slot;
}

std::size_t TemporalMap::MergeDuplicates(std::vector<Evaluated>& evaluated, Time t) {
  // Receptors of this event at alpha_high through the same source receptor
  // fire in the same context: they are one receptor.
  std::size_t merged = 0;
  for (std::size_t i = 0; i < evaluated.size(); ++i) {
    const Evaluated& a = evaluated[i];
    if (a.ev.activity < mapping_.alpha_high || a.ev.best_edge == kNone)
      continue;
    const std::uint32_t source = edges_[a.ev.best_edge].source;
    for (std::size_t j = i + 1; j < evaluated.size(); ++j) {
      Evaluated& b = evaluated[j];
      if (b.ev.activity < mapping_.alpha_high || b.ev.best_edge == kNone ||
          edges_[b.ev.best_edge].source != source) {
        continue;
      }
      // Receptors linked to each other are consecutive positions of a
      // repeated event, not duplicates: merging them would fold the run of
      // repeats into a loop that no longer counts them.
      if (FindEdgeSlot(a.slot, b.slot) != kNone || FindEdgeSlot(b.slot, a.slot) != kNone)
        continue;
      // The older receptor stays: its id is the one peers know best.
      std::uint32_t kept = evaluated[i].slot;
      std::uint32_t gone = b.slot;
      if (receptors_[gone].r.id < receptors_[kept].r.id)
        std::swap(kept, gone);
      Merge(kept, gone);
      ++merged;
      evaluated[i].slot = kept;
      evaluated.erase(evaluated.begin() + static_cast<std::ptrdiff_t>(j));
      evaluated[i].ev = EvaluateSlot(kept, t);
      --j;
    }
  }
  if (merged > 0) {
    // Merging combined edges; every evaluation must name live ones.
    for (Evaluated& e : evaluated)
      e.ev = EvaluateSlot(e.slot, t);
  }
  return merged;
}

std::uint32_t TemporalMap::FindEdgeSlot(std::uint32_t source, std::uint32_t target) const {
  for (const EdgeIndex i : receptors_[source].r.out) {
    if (edges_[i].target == target)
      return i;
  }
  return kNone;
}

void TemporalMap::Merge(std::uint32_t kept, std::uint32_t gone) {
  const auto find_out = [&](std::uint32_t source, std::uint32_t target) {
    return FindEdgeSlot(source, target);
  };
  const ReceptorId kept_id = receptors_[kept].r.id;
  const auto move_source = [&](EdgeIndex e) {
    EraseValue(receptors_[gone].r.out, e);
    edges_[e].source = kept;
    edges_[e].e.source = kept_id;
    receptors_[kept].r.out.push_back(e);
  };
  // Folds edge `e` into `existing` when there is one.
  const auto combined = [&](std::uint32_t existing, EdgeIndex e) {
    if (existing == kNone)
      return false;
    CombineLine(edges_[existing].e.line, edges_[e].e.line, mapping_.lambda_min);
    TouchEdge(existing);
    RemoveEdge(e);
    return true;
  };
  // Input edges of the duplicate, a self-loop among them.
  const std::vector<EdgeIndex> in = receptors_[gone].r.in;
  for (const EdgeIndex e : in) {
    const std::uint32_t source = edges_[e].source == gone ? kept : edges_[e].source;
    if (combined(find_out(source, kept), e))
      continue;
    EraseValue(receptors_[gone].r.in, e);
    edges_[e].target = kept;
    edges_[e].e.target = kept_id;
    receptors_[kept].r.in.push_back(e);
    if (edges_[e].source == gone)
      move_source(e);
  }
  const std::vector<EdgeIndex> out = receptors_[gone].r.out;
  for (const EdgeIndex e : out) {
    const std::uint32_t target = edges_[e].target;
    if (combined(find_out(kept, target), e))
      continue;
    move_source(e);
  }
  const std::vector<EdgeIndex> cross_in = receptors_[gone].r.cross_in;
  for (const EdgeIndex c : cross_in) {
    const CrossSlot& from = cross_[c];
    std::uint32_t existing = kNone;
    for (const EdgeIndex k : receptors_[kept].r.cross_in) {
      if (cross_[k].e.modality == from.e.modality && cross_[k].e.source == from.e.source)
        existing = k;
    }
    if (existing != kNone) {
      CombineLine(cross_[existing].e.line, from.e.line, mapping_.lambda_min);
      TouchCross(existing);
      RemoveCross(c);
      continue;
    }
    EraseKeepingOrder(receptors_[gone].r.cross_in, c);
    cross_[c].target = kept;
    cross_[c].e.target = kept_id;
    AddCrossIn(c);
  }
  // The wave front names the receptor that stays.
  const auto replace = [&](std::optional<std::uint32_t>& slot) {
    if (slot == gone)
      slot = kept;
  };
  replace(winner_);
  replace(last_created_);
  for (std::uint32_t& s : previous_high_) {
    if (s == gone)
      s = kept;
  }
  std::sort(previous_high_.begin(), previous_high_.end());
  previous_high_.erase(std::unique(previous_high_.begin(), previous_high_.end()),
                       previous_high_.end());
  if (receptors_[kept].orphan && !receptors_[kept].r.in.empty()) {
    receptors_[kept].orphan = false;
    std::erase(orphans_, kept);
  }
  ++counters_.merges;
  merged_into_.emplace_back(receptors_[gone].r.id, kept_id);
  RemoveReceptor(gone);
}

double TemporalMap::Calibrated(double share) const {
  const CalibrationBin& b = calibration_[CalibrationBinOf(share)];
  return std::clamp((b.hits + kCalibrationPrior * share) / (b.predictions + kCalibrationPrior), 0.0,
                    1.0);
}

void TemporalMap::RecordOutcome(double share, bool hit) {
  CalibrationBin& b = calibration_[CalibrationBinOf(share)];
  b.predictions += 1.0;
  b.hits += hit ? 1.0 : 0.0;
  if (b.predictions >= kCalibrationCap) {
    b.predictions /= 2.0;
    b.hits /= 2.0;
  }
}

double TemporalMap::Evidence(const DelayLine& line) const {
  // rate = max(lambda_min, lambda0 * c_lambda^n) after n adaptations (23).
  if (mapping_.c_lambda >= 1.0 || line.rate >= mapping_.lambda0)
    return 0.0;
  const double floor = std::max(line.rate, std::max(mapping_.lambda_min, 1e-12));
  const double n = std::log(floor / mapping_.lambda0) / log_c_lambda_;
  // The logarithms give n a hair off (3.9999999999999996 after exactly 4
  // adaptations at the defaults): a count that close to a whole number is it.
  const double whole = std::round(n);
  return std::abs(n - whole) < 1e-9 ? whole : n;
}

bool TemporalMap::SplitContext(EventId event, const std::optional<Prediction>& standing) {
  const auto depth = static_cast<std::size_t>(mapping_.context_depth);
  if (depth == 0 || !winner_ || history_.size() < 2)
    return false;
  const std::uint32_t w = *winner_;
  const Receptor& wr = receptors_[w].r;
  if (wr.out.empty() || !wr.last || history_.back() != wr.id)
    return false;
  // The prediction named another event, and the winner has seen this one
  // follow it often enough, beside others, that what follows it may depend
  // on what led to it (a suffix-tree split: the continuation must carry a
  // share of the winner's evidence; a rare one is noise, a gap or a slip,
  // and the first-order weights (E12) handle it). An edge's evidence is the
  // number of times it was adapted, read from its learning rate (23).
  if (!standing || standing->event == event)
    return false;
  double evidence = 0.0;
  double total = 0.0;
  bool other = false;
  for (const EdgeIndex i : wr.out) {
    const double n = Evidence(edges_[i].e.line);
    total += n;
    if (receptors_[edges_[i].target].r.event == event)
      evidence += n;
    else
      other = true;
  }
  if (!other || evidence < kSplitEvidence || evidence < kSplitShare * total)
    return false;
  // Walk back along the chain of winners that led here, to the nearest
  // receptor that another chain also enters: the join.
  const std::size_t n = history_.size();
  std::vector<std::uint32_t>& path = split_path_;  // path[i - 1]: the winner i events back
  path.clear();
  std::size_t join = 0;
  for (std::size_t j = 1; j <= depth && j < n; ++j) {
    const auto r = slot_of_.find(history_[n - j]);
    const auto p = slot_of_.find(history_[n - j - 1]);
    if (r == slot_of_.end() || p == slot_of_.end() || FindEdgeSlot(p->second, r->second) == kNone)
      return false;
    // A chain through one receptor twice (a loop) is not split.
    if (std::find(path.begin(), path.end(), r->second) != path.end())
      return false;
    path.push_back(r->second);
    const bool joined = std::any_of(receptors_[r->second].r.in.begin(),
                                    receptors_[r->second].r.in.end(), [&](EdgeIndex i) {
                                      const std::uint32_t s = edges_[i].source;
                                      return s != p->second && s != r->second;
                                    });
    if (joined) {
      join = j;
      break;
    }
  }
  if (join == 0)
    return false;
  // Copies of the receptors from the join to the winner take this context:
  // the edge from the predecessor of the join moves to the first copy, and
  // each copy links to the next with the original's delay line.
  const std::uint32_t before = slot_of_.at(history_[n - join - 1]);
  std::uint32_t previous = before;
  for (std::size_t i = join; i >= 1; --i) {
    const std::uint32_t original = path[i - 1];
    const std::uint32_t copy = NewReceptor(receptors_[original].r.event);
    Receptor& c = receptors_[copy].r;
    const Receptor& o = receptors_[original].r;
    c.activity = o.activity;
    c.last = o.last;
    c.warp = o.warp;
    if (i == join) {
      MoveTarget(FindEdgeSlot(before, original), copy);
    } else {
      const std::uint32_t along = FindEdgeSlot(path[i], original);
      LinkEdge(previous, copy, edges_[along].e.line);
    }
    history_[n - i] = receptors_[copy].r.id;
    // The wave front names the copies.
    for (std::uint32_t& s : previous_high_) {
      if (s == original)
        s = copy;
    }
    if (last_created_ == original)
      last_created_ = copy;
    if (winner_ == original)
      winner_ = copy;
    previous = copy;
  }
  // The winner's edges to this event belong to this context now.
  {
    const std::uint32_t copy = previous;
    split_moved_.clear();
    for (const EdgeIndex i : receptors_[w].r.out) {
      if (receptors_[edges_[i].target].r.event == event)
        split_moved_.push_back(i);
    }
    for (const std::uint32_t i : split_moved_)
      MoveSource(i, copy);
  }
  ++counters_.splits;
  return true;
}

void TemporalMap::MoveTarget(std::uint32_t edge, std::uint32_t target) {
  EraseValue(receptors_[edges_[edge].target].r.in, edge);
  edges_[edge].target = target;
  edges_[edge].e.target = receptors_[target].r.id;
  receptors_[target].r.in.push_back(edge);
  TouchEdge(edge);
}

void TemporalMap::MoveSource(std::uint32_t edge, std::uint32_t source) {
  EraseValue(receptors_[edges_[edge].source].r.out, edge);
  edges_[edge].source = source;
  edges_[edge].e.source = receptors_[source].r.id;
  receptors_[source].r.out.push_back(edge);
  TouchEdge(edge);
}

void TemporalMap::Predict() {
  PredictReceptor();
  Forecast();
}

Prediction TemporalMap::Candidate(const Receptor& source, EdgeIndex index) const {
  const EdgeSlot& e = edges_[index];
  const Receptor& target = receptors_[e.target].r;
  Prediction p;
  p.receptor = target.id;
  p.event = target.event;
  p.expected = *source.last + e.e.line.delay / source.warp;
  p.tolerance = e.e.line.sigma / source.warp;
  p.score = mapping_.c_a * (mapping_.epsilon + e.e.line.weight * source.activity +
                            GammaSlot(e.target, p.expected));
  return p;
}

void TemporalMap::PredictReceptor() {
  prediction_.reset();
  if (!winner_)
    return;
  // The winner's output edges (E15), or those of the whole wave front.
  std::optional<std::pair<std::uint32_t, EdgeIndex>> chosen;  // the prediction's source and edge
  const auto consider = [&](std::uint32_t source, PredictionSource kind) {
    const Receptor& s = receptors_[source].r;
    if (!s.last)
      return;
    for (const EdgeIndex index : s.out) {
      Prediction p = Candidate(s, index);
      p.source = kind;
      if (!prediction_ || p.score > prediction_->score ||
          (p.score == prediction_->score && p.receptor < prediction_->receptor)) {
        prediction_ = p;
        chosen = {source, index};
      }
    }
  };
  consider(*winner_, PredictionSource::kWinner);
  if (mapping_.repair_chains) {
    // Another receptor of the front predicts only where it is at least as
    // active as the winner (or the winner names nothing): a chain of another
    // context climbs by (16) towards the winner's activity along a shared
    // middle, and its more practised edge would otherwise outvote the
    // winner's continuation (docs/design.md 3b).
    const double winner_activity = receptors_[*winner_].r.activity;
    const bool winner_named = prediction_.has_value();
    for (const std::uint32_t r : previous_high_) {
      if (r != *winner_ && (!winner_named || receptors_[r].r.activity >= winner_activity))
        consider(r, PredictionSource::kFront);
    }
  }
  if (!prediction_ && mapping_.predict_fallback) {
    // The winner knows no successor yet: what followed its event in other
    // contexts (the other receptors of the event, stimulated with it).
    const Receptor& w = receptors_[*winner_].r;
    for (const std::uint32_t r : by_event_.at(w.event)) {
      if (r != *winner_ && receptors_[r].r.last == w.last)
        consider(r, PredictionSource::kSibling);
    }
  }
  if (prediction_) {
    // The evidence (docs/design.md 3i): a transition creates its edge, and
    // E12 counts each one after. Whole counts (Evidence is fractional only
    // once the learning rate sits at its floor), so that the sum does not
    // depend on the order of the edges, which a restored map need not keep.
    const auto transitions = [&](EdgeIndex index) {
      // Evidence is in [0, 63]: truncation after + 0.5 rounds it (no libm call).
      return static_cast<double>(static_cast<std::int64_t>(Evidence(edges_[index].e.line) + 0.5)) +
             1.0;
    };
    double total = 1.0;  // a successor not seen yet
    for (const EdgeIndex index : receptors_[chosen->first].r.out)
      total += transitions(index);
    prediction_->support = transitions(chosen->second);
    prediction_->total = total;
  } else if (carried_ && slot_of_.contains(carried_->receptor)) {
    prediction_ = carried_;
    prediction_->source = PredictionSource::kCarried;
  }
  if (prediction_)
    prediction_->confidence = Calibrated(EvidenceShare(*prediction_));
  if (!prediction_ || !mapping_.predict_strongest_wave)
    return;
  // Of the receptors of the predicted event, the one whose wave will be the
  // strongest at the expected time will win; name it.
  const std::uint32_t named = slot_of_.at(prediction_->receptor);
  double best = EvaluateSlot(named, prediction_->expected).activity;
  for (const std::uint32_t r : by_event_.at(prediction_->event)) {
    if (r == named)
      continue;
    const double a = EvaluateSlot(r, prediction_->expected).activity;
    if (a > best || (a == best && receptors_[r].r.id < prediction_->receptor)) {
      best = a;
      prediction_->receptor = receptors_[r].r.id;
    }
  }
}

void TemporalMap::Forecast() {
  forecast_.reset();
  // It stands where a prediction stands (with predict_fallback the pooled
  // receptors below are those the fallback tried), so that the event hits
  // of the status and of an offline run count the same events.
  if (!prediction_)
    return;
  forecast_ = prediction_->event;  // a prediction stands only with a winner
  if (mapping_.forecast_practice == 0)
    return;
  const Receptor& w = receptors_[*winner_].r;
  if (!w.last)
    return;
  // A practised winner names its own successor: its context (docs/design.md
  // 3b) is what the event's other receptors lack.
  double practice = 0.0;
  for (const EdgeIndex index : w.out)
    practice = std::max(practice, Evidence(edges_[index].e.line));
  if (practice >= mapping_.forecast_practice)
    return;
  // Otherwise the event's other receptors, stimulated with the winner (E10),
  // vote with what followed the event in their contexts: E15's score, summed
  // over the edges into each event. This holds the wave front too: its
  // receptors are receptors of this event, at alpha_high now.
  support_.clear();
  for (const std::uint32_t source : by_event_.at(w.event)) {
    const Receptor& s = receptors_[source].r;
    if (s.last != w.last)
      continue;
    for (const EdgeIndex index : s.out) {
      const Prediction p = Candidate(s, index);
      const auto it = std::find_if(support_.begin(), support_.end(),
                                   [&p](const auto& v) { return v.first == p.event; });
      if (it == support_.end())
        support_.emplace_back(p.event, p.score);
      else
        it->second += p.score;
    }
  }
  // Sums within a relative 1e-12 are a tie, which the smaller event id wins:
  // a restored map, whose slots lie otherwise, adds in another order.
  const std::pair<EventId, double>* best = nullptr;
  for (const auto& candidate : support_) {
    if (!best) {
      best = &candidate;
      continue;
    }
    const double tie = 1e-12 * std::max(std::abs(candidate.second), std::abs(best->second));
    if (candidate.second > best->second + tie ||
        (candidate.second >= best->second - tie && candidate.first < best->first))
      best = &candidate;
  }
  if (best)
    forecast_ = best->first;
}

// ---------------------------------------------------------------------------
// Removal.

bool TemporalMap::InFront(std::uint32_t slot) const {
  return winner_ == slot || last_created_ == slot ||
         std::find(previous_high_.begin(), previous_high_.end(), slot) != previous_high_.end();
}

void TemporalMap::RemoveEdge(std::uint32_t edge, bool strand) {
  EdgeSlot& e = edges_[edge];
  if (!e.alive)
    return;
  EraseValue(receptors_[e.source].r.out, edge);
  ReceptorSlot& target = receptors_[e.target];
  EraseValue(target.r.in, edge);
  Unlink(edges_, edge_lru_, edge);
  e.alive = false;
  free_edges_.push_back(edge);
  --edge_count_;
  ++counters_.edges_removed;
  if (strand && target.alive && target.r.in.empty() && !target.orphan) {
    target.orphan = true;
    orphans_.push_back(e.target);
  }
}

void TemporalMap::RemoveCross(std::uint32_t cross) {
  CrossSlot& c = cross_[cross];
  if (!c.alive)
    return;
  EraseKeepingOrder(receptors_[c.target].r.cross_in, cross);
  auto& remote = modalities_[c.e.modality].receptors;
  const auto it = remote.find(c.e.source);
  if (it != remote.end()) {
    EraseValue(it->second.out, cross);
    if (it->second.out.empty())
      remote.erase(it);
  }
  Unlink(cross_, cross_lru_, cross);
  c.alive = false;
  free_cross_.push_back(cross);
  --cross_count_;
  ++counters_.edges_removed;
}

void TemporalMap::RemoveReceptor(std::uint32_t slot, bool strand) {
  ReceptorSlot& s = receptors_[slot];
  if (!s.alive)
    return;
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
  Unlink(receptors_, receptor_lru_, slot);
  ForgetFront(slot);
  s.alive = false;
  if (s.orphan) {
    s.orphan = false;
    std::erase(orphans_, slot);
  }
  free_receptors_.push_back(slot);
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
    if (edges_[e].alive && edges_[e].e.line.weight < mapping_.edge_min_weight)
      RemoveEdge(e);
  }
  weak_edges_.clear();
  for (const std::uint32_t c : weak_cross_) {
    if (cross_[c].alive && cross_[c].e.line.weight < mapping_.edge_min_weight)
      RemoveCross(c);
  }
  weak_cross_.clear();
  // Budgets: the least recently used go first; the wave front stays.
  const auto max_receptors = static_cast<std::size_t>(mapping_.max_receptors);
  std::uint32_t candidate = receptor_lru_.head;
  while (slot_of_.size() > max_receptors && candidate != kNone) {
    const std::uint32_t next = receptors_[candidate].lru.next;
    if (!InFront(candidate)) {
      RemoveReceptor(candidate, false);
      ++counters_.evictions;
    }
    candidate = next;
  }
  const auto max_edges = static_cast<std::size_t>(mapping_.max_edges);
  while (edge_count_ + cross_count_ > max_edges) {
    const std::uint32_t e = edge_lru_.head;
    const std::uint32_t c = cross_lru_.head;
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
    if (!s.alive || !s.r.in.empty())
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
// Events.

EventResult TemporalMap::OnEvent(EventId event, Time t) {
  if (!IsValidTime(t))
    throw std::invalid_argument("event time is not finite or beyond 1e12 s");
  if (last_event_time_ && t < *last_event_time_) {
    throw std::invalid_argument("event time precedes the previous local event");
  }
  EventResult result;
  result.event = event;
  const std::optional<Prediction> standing = prediction_;
  result.predicted = standing.has_value();
  if (standing) {
    result.predicted_event = standing->event;
    result.predicted_source = standing->source;
    result.predicted_confidence = standing->confidence;
  }
  result.forecast_event = forecast_.value_or(-1);
  std::optional<ReceptorId> standing_receptor;
  if (standing)
    standing_receptor = standing->receptor;
  SplitContext(event, standing);

  // (a) Evaluate the receptors of the event against the state before it;
  // the activities are stored at the end, so that a repeated event sees the
  // wave that led to it, not its own evaluation.
  evaluated_.clear();
  if (const auto it = by_event_.find(event); it != by_event_.end()) {
    for (const std::uint32_t slot : it->second)
      evaluated_.push_back({slot, EvaluateSlot(slot, t)});
  }
  for (const Evaluated& e : evaluated_)
    TouchReceptor(e.slot);
  if (mapping_.consolidate) {
    merged_into_.clear();
    result.receptors_merged = MergeDuplicates(evaluated_, t);
    // A prediction that named a merged duplicate named the receptor that stays.
    for (const auto& [gone, kept] : merged_into_) {
      if (standing_receptor == gone)
        standing_receptor = kept;
    }
  }

  // (b) Link the receptor created at the previous event to every active one.
  if (last_created_ && receptors_[*last_created_].r.last) {
    const std::uint32_t fresh = *last_created_;
    for (Evaluated& e : evaluated_) {
      if (e.slot == fresh || e.ev.activity <= mapping_.alpha_low)
        continue;
      if (FindEdgeSlot(fresh, e.slot) != kNone)
        continue;
      AddEdge(fresh, e.slot, t);
      ++result.edges_created;
      e.ev = EvaluateSlot(e.slot, t);
    }
  }

  // (c) Recognition, or (d) a new receptor, or an existing one in the same
  // context (consolidation).
  const auto best =
      std::max_element(evaluated_.begin(), evaluated_.end(),
                       [](const auto& a, const auto& b) { return a.ev.activity < b.ev.activity; });
  std::uint32_t winner = kNone;
  if (best != evaluated_.end() && best->ev.activity >= mapping_.alpha_high) {
    winner = best->slot;
    result.recognised = true;
    Adapt(winner, t, best->ev);
    // Link the previous winner into the chain that recognised this event.
    if (mapping_.repair_chains && winner_ && *winner_ != winner && receptors_[*winner_].r.last &&
        FindEdgeSlot(*winner_, winner) == kNone) {
      AddEdge(*winner_, winner, t);
      ++result.edges_created;
    }
  } else {
    std::vector<std::uint32_t> sources = previous_high_;
    if (sources.empty() && winner_)
      sources.push_back(*winner_);
    std::erase_if(sources, [&](std::uint32_t s) { return !receptors_[s].r.last; });
    std::optional<std::uint32_t> same =
        mapping_.consolidate ? Consolidation(evaluated_, sources, t) : std::nullopt;
    if (!same && mapping_.context_depth > 0)
      same = Unknown(evaluated_, sources);

    if (same) {
      winner = *same;
      result.consolidated = true;
      ++counters_.consolidations;
      // Adapt the edge from each source (E12); an unknown context gets one.
      for (const std::uint32_t s : sources) {
        const Receptor& source = receptors_[s].r;
        const std::uint32_t index = FindEdgeSlot(s, winner);
        if (index == kNone) {
          AddEdge(s, winner, t);
          ++result.edges_created;
          continue;
        }
        DecayInternal(s);
        AdaptLine(edges_[index].e.line, source.warp * (t - *source.last));
        TouchEdge(index);
      }
      for (Evaluated& e : evaluated_) {
        if (e.slot == winner)
          e.ev = EvaluateSlot(winner, t);
      }
    } else {
      winner = NewReceptor(event);
      for (const std::uint32_t s : sources) {
        AddEdge(s, winner, t);
        ++result.edges_created;
      }
      evaluated_.push_back({winner, EvaluateSlot(winner, t)});
      result.created = true;
    }
  }
  last_created_.reset();
  // A receptor acquired for this event, new or consolidated, is linked to
  // the active receptors of the next one (E11 b).
  if (result.created || result.consolidated)
    last_created_ = winner;

  // The activities of the evaluated receptors, all at once.
  for (const Evaluated& e : evaluated_) {
    receptors_[e.slot].r.activity = e.ev.activity;
    receptors_[e.slot].r.last = t;
  }
  result.winner = receptors_[winner].r.id;
  result.activity = receptors_[winner].r.activity;
  previous_high_.clear();
  for (const Evaluated& e : evaluated_) {
    if (receptors_[e.slot].r.activity >= mapping_.alpha_high)
      previous_high_.push_back(e.slot);
  }
  if (result.activity >= mapping_.alpha_high)
    result.cross_edges_created = CreateCrossEdges(winner, t);
  winner_ = winner;
  last_event_time_ = t;
  history_.push_back(receptors_[winner].r.id);
  if (history_.size() > static_cast<std::size_t>(mapping_.context_depth) + 1)
    history_.erase(history_.begin());
  result.hit = standing_receptor && !result.created && *standing_receptor == result.winner;
  if (standing)
    RecordOutcome(EvidenceShare(*standing), result.hit);
  Maintain();
  // A standing prediction that this event did not fulfil is carried while
  // its wave can still arrive on time (E15 with section 7: an unexpected
  // event does not stop a wave): not past its expected time, since an
  // unpractised edge's tolerance spans seconds (docs/design.md 3g).
  carried_.reset();
  if (mapping_.predict_fallback && standing && !result.hit && standing->event != event &&
      slot_of_.contains(standing->receptor) && t <= standing->expected) {
    carried_ = standing;
    carried_->total += 1.0;  // the unexpected event counts against it (3i)
  }
  Predict();
  return result;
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

void TemporalMap::OnRemoteActivation(std::string_view modality, std::uint64_t map_id,
                                     ReceptorId receptor, double activity, Time t) {
  if (modality.empty())
    throw std::invalid_argument("remote activation without a modality name");
  if (!(activity >= 0.0 && activity <= 1.0)) {
    throw std::invalid_argument("remote activity outside [0, 1]");
  }
  if (!IsValidTime(t))
    throw std::invalid_argument("remote activation time is not finite or beyond 1e12 s");
  Modality& m = modalities_[ModalityFor(modality, map_id)];
  m.present = true;
  m.heard = ++clock_;
  // Datagrams come late and out of order (docs/design.md 3d); each counts at
  // its date, so the state does not depend on the order they came in. One
  // older than what is known of its receptor leaves that receptor's activity
  // and time (gamma's input) as they are. Any one, late ones too, competes
  // for R_lma, the most active since the last cross-edge creation; of equally
  // active ones the latest dated wins.
  if (const auto it = m.receptors.find(receptor); it != m.receptors.end()) {
    if (!it->second.last || t >= *it->second.last) {
      it->second.activity = activity;
      it->second.last = t;
    }
  }
  if (!m.most_active || activity > m.most_active->activity ||
      (activity == m.most_active->activity && t >= m.most_active->time)) {
    m.most_active = MostActive{receptor, activity, t};
  }
  Predict();
}

void TemporalMap::OnModalityLeft(std::string_view modality) {
  const auto found = FindModality(modality);
  if (!found)
    return;
  Modality& m = modalities_[*found];
  m.present = false;
  m.most_active.reset();
  for (auto& [id, r] : m.receptors) {
    r.activity = 0.0;
    r.last.reset();
  }
  Predict();
}

void TemporalMap::RemoveEvent(EventId event) {
  const auto it = by_event_.find(event);
  if (it == by_event_.end())
    return;
  const std::vector<std::uint32_t> slots = it->second;
  for (const std::uint32_t slot : slots)
    RemoveReceptor(slot);
  Maintain();
  Predict();
}

}  // namespace ratem::mapping
