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

TemporalMap::TemporalMap(const MappingOptions& mapping, const FusionOptions& fusion)
    : mapping_(mapping), fusion_(fusion) {
  Validate(mapping_, fusion_);
}

TemporalMap::TemporalMap(const MappingOptions& mapping, const FusionOptions& fusion,
                         const MapState& state)
    : TemporalMap(mapping, fusion) {
  const auto fail = [](const std::string& what) {
    throw std::invalid_argument("inconsistent map state: " + what);
  };
  const std::size_t n = state.receptors.size();
  receptors_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Receptor& r = state.receptors[i];
    if (!(r.activity >= 0.0 && r.activity <= 1.0))
      fail("receptor activity outside [0, 1]");
    if (!(std::isfinite(r.warp) && r.warp > 0.0))
      fail("receptor warp not positive");
    receptors_[i].event = r.event;
    receptors_[i].activity = r.activity;
    receptors_[i].last = r.last;
    receptors_[i].warp = r.warp;
    by_event_[r.event].push_back(static_cast<ReceptorId>(i));
  }
  const auto check_line = [&](const DelayLine& l) {
    if (!(std::isfinite(l.delay) && l.delay >= 0.0 && std::isfinite(l.sigma) && l.sigma > 0.0 &&
          l.rate >= 0.0 && l.rate <= 1.0 && l.weight >= 0.0 && l.weight <= 1.0)) {
      fail("edge parameters out of range");
    }
  };
  for (const InternalEdge& e : state.edges) {
    if (e.source >= n || e.target >= n)
      fail("internal edge names a missing receptor");
    check_line(e.line);
    const auto index = static_cast<std::uint32_t>(edges_.size());
    edges_.push_back(e);
    receptors_[e.source].out.push_back(index);
    receptors_[e.target].in.push_back(index);
  }
  for (const MapState::ModalityState& m : state.modalities) {
    if (m.name.empty())
      fail("modality without a name");
    for (const Modality& existing : modalities_) {
      if (existing.name == m.name)
        fail("modality '" + m.name + "' listed twice");
    }
    Modality& modality = modalities_.emplace_back();
    modality.name = m.name;
    for (const auto& r : m.receptors) {
      modality.receptors[r.id] = RemoteReceptor{r.activity, r.last, {}};
    }
    if (m.most_active) {
      if (!(m.most_active->activity >= 0.0 && m.most_active->activity <= 1.0)) {
        fail("most active remote receptor: activity outside [0, 1]");
      }
      if (modality.receptors.find(m.most_active->id) == modality.receptors.end()) {
        fail("most active remote receptor is not among the modality's receptors");
      }
      modality.most_active =
          MostActive{m.most_active->id, m.most_active->activity, m.most_active->last};
    }
  }
  for (const CrossEdge& e : state.cross_edges) {
    if (e.target >= n)
      fail("cross edge names a missing receptor");
    if (e.modality >= modalities_.size())
      fail("cross edge names a missing modality");
    check_line(e.line);
    const auto index = static_cast<std::uint32_t>(cross_edges_.size());
    cross_edges_.push_back(e);
    receptors_[e.target].cross_in.push_back(index);
    modalities_[e.modality].receptors[e.source].out.push_back(index);
  }
  if (state.winner && *state.winner >= n)
    fail("winner names a missing receptor");
  winner_ = state.winner;
  if (state.last_created && *state.last_created >= n)
    fail("last created names a missing receptor");
  last_created_ = state.last_created;
  for (const ReceptorId r : state.previous_high) {
    if (r >= n)
      fail("previous high receptors name a missing receptor");
  }
  previous_high_ = state.previous_high;
  last_event_time_ = state.last_event_time;
  Predict();
}

MapState TemporalMap::ExportState() const {
  MapState state;
  state.receptors.reserve(receptors_.size());
  for (const Receptor& r : receptors_) {
    Receptor copy;
    copy.event = r.event;
    copy.activity = r.activity;
    copy.last = r.last;
    copy.warp = r.warp;
    state.receptors.push_back(std::move(copy));
  }
  state.edges = edges_;
  state.cross_edges = cross_edges_;
  for (const Modality& m : modalities_) {
    MapState::ModalityState& ms = state.modalities.emplace_back();
    ms.name = m.name;
    for (const auto& [id, r] : m.receptors) {
      ms.receptors.push_back({id, r.activity, r.last});
    }
    std::sort(ms.receptors.begin(), ms.receptors.end(),
              [](const auto& a, const auto& b) { return a.id < b.id; });
    if (m.most_active) {
      ms.most_active = MapState::RemoteReceptorState{m.most_active->receptor,
                                                     m.most_active->activity, m.most_active->time};
    }
  }
  state.winner = winner_;
  state.last_created = last_created_;
  state.previous_high = previous_high_;
  state.last_event_time = last_event_time_;
  return state;
}

double TemporalMap::EdgeActivity(const InternalEdge& e, Time t) const {
  const Receptor& source = receptors_[e.source];
  if (!source.last)
    return 0.0;
  const Duration elapsed = t - *source.last;
  if (elapsed < 0.0)
    return 0.0;
  return e.line.weight * Window(source.warp * elapsed, e.line.delay, e.line.sigma) *
         source.activity;
}

double TemporalMap::CrossActivity(const CrossEdge& e, Time t) const {
  const auto& receptors = modalities_[e.modality].receptors;
  const auto it = receptors.find(e.source);
  if (it == receptors.end())
    return 0.0;
  const Duration elapsed = t - it->second.last;
  if (elapsed < 0.0)
    return 0.0;
  return e.line.weight * Window(elapsed, e.line.delay, e.line.sigma) * it->second.activity;
}

double TemporalMap::Gamma(ReceptorId target, Time t) const {
  const Receptor& r = receptors_.at(target);
  if (r.cross_in.empty())
    return 0.0;
  double sum = 0.0;
  for (const std::uint32_t index : r.cross_in)
    sum += CrossActivity(cross_edges_[index], t);
  return fusion_.c_l * std::tanh(sum / fusion_.c_m);
}

TemporalMap::Evaluation TemporalMap::EvaluateDetailed(ReceptorId id, Time t) const {
  const Receptor& r = receptors_[id];
  Evaluation result;
  double best = 0.0;
  for (const std::uint32_t index : r.in) {
    const double a = EdgeActivity(edges_[index], t);
    if (a > best) {
      best = a;
      result.best_edge = index;
    }
  }
  result.activity = Phi(mapping_.c_a * (mapping_.epsilon + best + Gamma(id, t)));
  return result;
}

double TemporalMap::Evaluate(ReceptorId id, Time t) const {
  if (id >= receptors_.size())
    throw std::out_of_range("no such receptor");
  return EvaluateDetailed(id, t).activity;
}

const InternalEdge* TemporalMap::FindEdge(ReceptorId source, ReceptorId target) const {
  if (source >= receptors_.size())
    return nullptr;
  for (const std::uint32_t index : receptors_[source].out) {
    if (edges_[index].target == target)
      return &edges_[index];
  }
  return nullptr;
}

const std::vector<ReceptorId>& TemporalMap::ReceptorsOf(EventId event) const {
  static const std::vector<ReceptorId> kNone;
  const auto it = by_event_.find(event);
  return it == by_event_.end() ? kNone : it->second;
}

std::vector<std::string> TemporalMap::modality_names() const {
  std::vector<std::string> names;
  names.reserve(modalities_.size());
  for (const Modality& m : modalities_)
    names.push_back(m.name);
  return names;
}

ReceptorId TemporalMap::CreateReceptor(EventId event) {
  const auto id = static_cast<ReceptorId>(receptors_.size());
  receptors_.emplace_back().event = event;
  by_event_[event].push_back(id);
  return id;
}

DelayLine TemporalMap::NewLine(Duration delay) const {
  DelayLine line;
  line.delay = delay;
  line.sigma = std::max(mapping_.t_pmax_s, mapping_.sigma0_factor * delay);
  line.rate = mapping_.lambda0;
  line.weight = 1.0;
  return line;
}

void TemporalMap::AddEdge(ReceptorId source, ReceptorId target, Time t) {
  const Receptor& s = receptors_[source];
  const auto index = static_cast<std::uint32_t>(edges_.size());
  edges_.push_back({source, target, NewLine(s.warp * (t - *s.last))});
  receptors_[source].out.push_back(index);
  receptors_[target].in.push_back(index);
}

void TemporalMap::AdaptLine(DelayLine& line, Duration warped_elapsed) const {
  const double error = warped_elapsed - line.delay;
  line.delay += line.rate * error;                                               // (20)
  line.sigma += line.rate * (std::abs(error) + mapping_.t_pmax_s - line.sigma);  // (21)
  line.weight += line.rate * (1.0 - line.weight);                                // (22)
  line.rate = std::max(mapping_.lambda_min, mapping_.c_lambda * line.rate);      // (23)
}

void TemporalMap::DecayOutputs(const std::vector<std::uint32_t>& outputs, bool cross) {
  for (const std::uint32_t index : outputs) {
    DelayLine& line = cross ? cross_edges_[index].line : edges_[index].line;
    line.weight -= line.rate * mapping_.c_d * line.weight;  // (24)
  }
}

void TemporalMap::Adapt(ReceptorId winner, Time t, const Evaluation& evaluation) {
  // The best internal input edge (E12), with the decay of its siblings first.
  if (evaluation.best_edge) {
    InternalEdge& e = edges_[*evaluation.best_edge];
    Receptor& source = receptors_[e.source];
    const Duration elapsed = t - *source.last;
    const Duration old_delay = e.line.delay;
    if (mapping_.repair_chains) {
      // Every receptor of the previous wave front predicted; each one's
      // output edges decay once, the source's among them.
      for (const ReceptorId front : previous_high_) {
        if (front != e.source)
          DecayOutputs(receptors_[front].out, false);
      }
    }
    DecayOutputs(source.out, false);
    AdaptLine(e.line, source.warp * elapsed);
    if (elapsed > 0.0) {
      const double best_warp = old_delay / elapsed;  // maximises d(tau * elapsed)
      receptors_[winner].warp = source.warp + mapping_.c_t * (best_warp - source.warp);
    }
  }
  // The best cross edge per remote modality.
  const Receptor& r = receptors_[winner];
  std::vector<double> best_activity(modalities_.size(), 0.0);
  std::vector<std::optional<std::uint32_t>> best(modalities_.size());
  for (const std::uint32_t index : r.cross_in) {
    const CrossEdge& e = cross_edges_[index];
    const double a = CrossActivity(e, t);
    if (a > best_activity[e.modality]) {
      best_activity[e.modality] = a;
      best[e.modality] = index;
    }
  }
  for (const auto& index : best) {
    if (!index)
      continue;
    CrossEdge& e = cross_edges_[*index];
    RemoteReceptor& source = modalities_[e.modality].receptors.at(e.source);
    DecayOutputs(source.out, true);
    AdaptLine(e.line, t - source.last);
  }
}

std::size_t TemporalMap::CreateCrossEdges(ReceptorId winner, Time t) {
  std::size_t created = 0;
  for (ModalityIndex m = 0; m < modalities_.size(); ++m) {
    Modality& modality = modalities_[m];
    const std::optional<MostActive> lma = modality.most_active;
    modality.most_active.reset();
    if (!lma || lma->activity <= mapping_.alpha_high)
      continue;
    RemoteReceptor& source = modality.receptors.at(lma->receptor);
    const bool exists = std::any_of(source.out.begin(), source.out.end(), [&](std::uint32_t i) {
      return cross_edges_[i].target == winner;
    });
    if (exists)
      continue;
    const auto index = static_cast<std::uint32_t>(cross_edges_.size());
    cross_edges_.push_back({m, lma->receptor, winner, NewLine(std::max(0.0, t - lma->time))});
    source.out.push_back(index);
    receptors_[winner].cross_in.push_back(index);
    ++created;
  }
  return created;
}

void TemporalMap::Predict() {
  prediction_.reset();
  if (!winner_)
    return;
  // The winner's output edges (E15), or those of the whole wave front.
  const auto consider = [&](ReceptorId source) {
    const Receptor& s = receptors_[source];
    if (!s.last)
      return;
    for (const std::uint32_t index : s.out) {
      const InternalEdge& e = edges_[index];
      Prediction p;
      p.receptor = e.target;
      p.event = receptors_[e.target].event;
      p.expected = *s.last + e.line.delay / s.warp;
      p.score = mapping_.c_a *
                (mapping_.epsilon + e.line.weight * s.activity + Gamma(e.target, p.expected));
      if (!prediction_ || p.score > prediction_->score ||
          (p.score == prediction_->score && p.receptor < prediction_->receptor)) {
        prediction_ = p;
      }
    }
  };
  consider(*winner_);
  if (mapping_.repair_chains) {
    for (const ReceptorId r : previous_high_) {
      if (r != *winner_)
        consider(r);
    }
  }
  if (!prediction_ || !mapping_.predict_strongest_wave)
    return;
  // Of the receptors of the predicted event, the one whose wave will be the
  // strongest at the expected time will win; name it.
  double best = Evaluate(prediction_->receptor, prediction_->expected);
  for (const ReceptorId r : ReceptorsOf(prediction_->event)) {
    if (r == prediction_->receptor)
      continue;
    const double a = EvaluateDetailed(r, prediction_->expected).activity;
    if (a > best) {
      best = a;
      prediction_->receptor = r;
    }
  }
}

EventResult TemporalMap::OnEvent(EventId event, Time t) {
  if (!std::isfinite(t))
    throw std::invalid_argument("event time is not finite");
  if (last_event_time_ && t < *last_event_time_) {
    throw std::invalid_argument("event time precedes the previous local event");
  }
  EventResult result;
  result.event = event;
  const std::optional<Prediction> standing = prediction_;
  result.predicted = standing.has_value();
  if (standing)
    result.predicted_event = standing->event;

  // (a) Evaluate the receptors of the event.
  std::vector<std::pair<ReceptorId, Evaluation>> evaluated;
  for (const ReceptorId id : ReceptorsOf(event))
    evaluated.emplace_back(id, EvaluateDetailed(id, t));
  for (auto& [id, ev] : evaluated) {
    receptors_[id].activity = ev.activity;
    receptors_[id].last = t;
  }
  // (b) Link the receptor created at the previous event to every active one.
  if (last_created_) {
    for (auto& [id, ev] : evaluated) {
      if (id == *last_created_ || ev.activity <= mapping_.alpha_low)
        continue;
      if (FindEdge(*last_created_, id) != nullptr)
        continue;
      AddEdge(*last_created_, id, t);
      ++result.edges_created;
      ev = EvaluateDetailed(id, t);
      receptors_[id].activity = ev.activity;
    }
  }
  last_created_.reset();

  // (c) Recognition, or (d) a new receptor.
  const auto best = std::max_element(
      evaluated.begin(), evaluated.end(),
      [](const auto& a, const auto& b) { return a.second.activity < b.second.activity; });
  if (best != evaluated.end() && best->second.activity >= mapping_.alpha_high) {
    result.winner = best->first;
    result.recognised = true;
    Adapt(best->first, t, best->second);
    // Link the previous winner into the chain that recognised this event.
    if (mapping_.repair_chains && winner_ && *winner_ != result.winner &&
        receptors_[*winner_].last && FindEdge(*winner_, result.winner) == nullptr) {
      AddEdge(*winner_, result.winner, t);
      ++result.edges_created;
    }
  } else {
    const ReceptorId created = CreateReceptor(event);
    std::vector<ReceptorId> sources = previous_high_;
    if (sources.empty() && winner_)
      sources.push_back(*winner_);
    for (const ReceptorId s : sources) {
      if (s == created || !receptors_[s].last)
        continue;
      AddEdge(s, created, t);
      ++result.edges_created;
    }
    const Evaluation ev = EvaluateDetailed(created, t);
    receptors_[created].activity = ev.activity;
    receptors_[created].last = t;
    evaluated.emplace_back(created, ev);
    result.winner = created;
    result.created = true;
    last_created_ = created;
  }
  result.activity = receptors_[result.winner].activity;

  previous_high_.clear();
  for (const auto& [id, ev] : evaluated) {
    if (receptors_[id].activity >= mapping_.alpha_high)
      previous_high_.push_back(id);
  }
  if (result.activity >= mapping_.alpha_high) {
    result.cross_edges_created = CreateCrossEdges(result.winner, t);
  }
  winner_ = result.winner;
  last_event_time_ = t;
  result.hit = standing && !result.created && standing->receptor == result.winner;
  Predict();
  return result;
}

void TemporalMap::OnRemoteActivation(std::string_view modality, ReceptorId receptor,
                                     double activity, Time t) {
  if (modality.empty())
    throw std::invalid_argument("remote activation without a modality name");
  if (!(activity >= 0.0 && activity <= 1.0)) {
    throw std::invalid_argument("remote activity outside [0, 1]");
  }
  if (!std::isfinite(t))
    throw std::invalid_argument("remote activation time is not finite");
  Modality& m = modalities_[ModalityFor(modality)];
  RemoteReceptor& r = m.receptors[receptor];
  r.activity = activity;
  r.last = t;
  if (!m.most_active || activity >= m.most_active->activity) {
    m.most_active = MostActive{receptor, activity, t};
  }
  Predict();
}

ModalityIndex TemporalMap::ModalityFor(std::string_view name) {
  for (ModalityIndex i = 0; i < modalities_.size(); ++i) {
    if (modalities_[i].name == name)
      return i;
  }
  modalities_.emplace_back().name = std::string(name);
  return static_cast<ModalityIndex>(modalities_.size() - 1);
}

}  // namespace ratem::mapping
