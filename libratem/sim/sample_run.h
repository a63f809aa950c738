#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "sim/samples.h"
#include "sim/simulator.h"

namespace ratem::sim {

// The figures of one modality of a raw-sample run, with the baselines of
// issue 4: a first-order Markov predictor on the same events, the map fed by
// exact-nearest-neighbour clustering, and localisation quality from poses.
struct SampleModalityReport {
  ModalityReport ratem;                  // the run itself (partial ordering, E7)
  std::size_t samples = 0;               // samples of the modality in the stream
  std::uint64_t event_predictions = 0;   // scored events with a standing prediction
  std::uint64_t event_hits = 0;          // ... that named the right event (not receptor)
  std::uint64_t markov_predictions = 0;  // the Markov baseline on the same scored events
  std::uint64_t markov_hits = 0;
  std::optional<ModalityReport> exact;  // the same run with exact search, when asked
  std::size_t localisation_distances = 0;
  double localisation_median_m = 0.0;  // over recognised events with a known pose
  double localisation_within_1m = 0.0;
  // Receptor-exact predictions split by the ground truth of ratem-world.
  std::uint64_t in_range_predictions = 0;
  std::uint64_t in_range_hits = 0;
  std::uint64_t out_range_predictions = 0;
  std::uint64_t out_range_hits = 0;
  double event_accuracy() const;
  double markov_accuracy() const;
};

// Runs the samples through one node per modality (RunSampleSimulation) and
// computes the baselines; with `exact_baseline` also reruns with
// clustering.search = exact. `trace` sees every local event of the main run.
std::vector<SampleModalityReport> RunSampleEvaluation(
    const SimOptions& options, const SampleStream& stream, bool exact_baseline,
    const std::function<void(const SampleTraceRow&)>& trace = {});

}  // namespace ratem::sim
