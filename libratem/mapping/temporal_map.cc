// The learning rules of a TemporalMap: evaluation (16)-(19), acquisition
// (E11), adaptation (E12), decay (24), cross edges (E14) and remote
// activations (E16).

#include "mapping/temporal_map.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "mapping/map_internal.h"

namespace ratem::mapping {

double Window(Duration t, Duration delay, Duration sigma) {
  const double x = (t - delay) / sigma;
  const double x2 = x * x;
  return std::exp(-(x2 * x2));
}

TemporalMap::TemporalMap(const MappingOptions& mapping, const FusionOptions& fusion)
    : mapping_(mapping), fusion_(fusion) {
  Validate(mapping_, fusion_);
  log_c_lambda_ = std::log(mapping_.c_lambda);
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
  const std::uint32_t index = edges_.Take();
  EdgeSlot& e = edges_[index];
  e.source = source;
  e.target = target;
  e.e.source = receptors_[source].r.id;
  e.e.target = receptors_[target].r.id;
  e.e.line = line;
  receptors_[source].r.out.push_back(index);
  receptors_[target].r.in.push_back(index);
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
    const std::uint32_t index = cross_.Take();
    CrossSlot& c = cross_[index];
    c.target = winner;
    c.e.modality = m;
    c.e.source = lma->receptor;
    c.e.target = receptors_[winner].r.id;
    c.e.line = NewLine(std::max(0.0, t - lma->time));
    source.out.push_back(index);
    AddCrossIn(index);
    c.e.used = ++clock_;
    ++created;
  }
  return created;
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
