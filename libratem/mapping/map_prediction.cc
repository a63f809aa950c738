// Prediction (E15), the forecast (docs/design.md 3e) and the calibration of
// the published confidence (docs/design.md 3i).

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "common/enum_names.h"
#include "mapping/map_internal.h"
#include "mapping/temporal_map.h"

namespace ratem::mapping {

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
  using enum PredictionSource;
  static constexpr EnumName<PredictionSource> kNames[] = {
      {kWinner, "winner"}, {kFront, "front"}, {kSibling, "sibling"}, {kCarried, "carried"}};
  return NameIn(kNames, source);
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

}  // namespace ratem::mapping
