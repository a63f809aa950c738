#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "common/samples.h"
#include "metrics/place_score.h"
#include "sim/simulator.h"

namespace ratem::sim {

// The figures of one modality of a raw-sample run, with its baselines: a
// first-order Markov predictor on the same events, the map fed by
// exact-nearest-neighbour clustering, and localisation quality from poses.
//
// Every accuracy is over the scored events (the local events after the
// warm-up), the denominator of NodeStatus::coverage(): an event without a
// standing prediction counts as a miss, so that a predictor that abstains
// cannot look good and ratem and the Markov baseline are compared on the same
// footing. The share of scored events with a prediction is the coverage.
struct SampleModalityReport {
  ModalityReport ratem;                     // the run itself (partial ordering, E7)
  std::size_t samples = 0;                  // samples of the modality in the stream
  std::uint64_t scored_events = 0;          // local events after the warm-up
  std::uint64_t event_predictions = 0;      // scored events with a standing prediction
  std::uint64_t event_hits = 0;             // scored events whose forecast named the right event
  std::uint64_t prediction_event_hits = 0;  // ... whose prediction's receptor was of it (E15)
  std::uint64_t markov_predictions = 0;     // scored events the Markov baseline predicted
  std::uint64_t markov_hits = 0;            // ... rightly
  // The same for a Markov predictor of order 4 with back-off: how much a
  // predictor gains from the last four events instead of one, on these events.
  std::uint64_t markov4_hits = 0;
  // Scored events whose event had come before in this modality: no predictor
  // can name an event it has never seen, so their share bounds every
  // event-level accuracy.
  std::uint64_t recurring_events = 0;
  std::optional<ModalityReport> exact;  // the same run with exact search, when asked
  std::size_t localisation_distances = 0;
  double localisation_median_m = 0.0;  // over recognised events with a known pose
  double localisation_within_1m = 0.0;
  // metrics::LocalisationScore: recognised events within 1 m (median) of
  // their receptor's earlier activations / recognised events, and recognised
  // revisits / revisits.
  double localisation_precision = 0.0;
  double localisation_recall = 0.0;
  std::uint64_t revisits = 0;
  double localisation_known = 0.0;  // LocalisationScore::known_share: revisits of a known place
  // With poses: whether the cells are places (metrics::ScorePlaces over the
  // second half of the modality's samples), and the distinct places the
  // poses visited (metrics::LeaderPlaces, a ground-truth oracle).
  metrics::PlaceQuality places;
  metrics::OraclePlaces oracle;
  double duration_s = 0.0;  // from the modality's first sample to its last
  // Receptor-exact predictions split by the ground truth of ratem-world.
  std::uint64_t in_range_predictions = 0;
  std::uint64_t in_range_hits = 0;
  std::uint64_t out_range_predictions = 0;
  std::uint64_t out_range_hits = 0;
  // event_hits / scored_events: the share of scored events whose standing
  // forecast (mapping::TemporalMap::forecast) named the right next event; 0
  // with no scored events. (Not
  // event_hits / event_predictions: that is NodeStatus-style hits/pred at the
  // event level, which rewards abstaining.)
  double event_accuracy() const { return PerScoredEvent(event_hits); }
  // prediction_event_hits / scored_events: the same for the event of E15's
  // predicted receptor.
  double prediction_event_accuracy() const { return PerScoredEvent(prediction_event_hits); }
  // markov_hits / scored_events, the same measure for the Markov baseline.
  double markov_accuracy() const { return PerScoredEvent(markov_hits); }
  // markov4_hits / scored_events.
  double markov4_accuracy() const { return PerScoredEvent(markov4_hits); }
  // recurring_events / scored_events.
  double recurring_share() const { return PerScoredEvent(recurring_events); }
  // markov_predictions / scored_events: how often the baseline predicted at
  // all (ratem's is ratem.status.coverage()).
  double markov_coverage() const { return PerScoredEvent(markov_predictions); }

 private:
  // `n` / scored_events, 0 with no scored events.
  double PerScoredEvent(std::uint64_t n) const {
    return scored_events == 0 ? 0.0 : static_cast<double>(n) / static_cast<double>(scored_events);
  }
};

// Runs the samples through one node per modality (RunSampleSimulation) and
// computes the baselines; with `exact_baseline` also reruns with
// clustering.search = exact. `trace` sees every local event of the main run.
std::vector<SampleModalityReport> RunSampleEvaluation(
    const SimOptions& options, const SampleStream& stream, bool exact_baseline,
    const std::function<void(const SampleTraceRow&)>& trace = {});

}  // namespace ratem::sim
