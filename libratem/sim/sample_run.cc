#include "sim/sample_run.h"

#include <cstdint>
#include <unordered_set>

#include "metrics/evaluation.h"

namespace ratem::sim {

namespace {
// Fills each modality's place quality, oracle and duration from the poses.
void ScorePlacesOf(const SampleStream& stream,
                   const std::vector<std::vector<std::pair<std::size_t, std::int64_t>>>& events,
                   std::vector<SampleModalityReport>& reports) {
  const std::size_t n = stream.modalities.size();
  std::vector<std::vector<metrics::PlacedSample>> placed(n);
  std::vector<std::vector<Pose>> poses(n);
  std::vector<std::size_t> next(n, 0);
  std::vector<std::int64_t> cell(n, -1);
  std::vector<double> first(n, 0.0), last(n, 0.0);
  std::vector<bool> seen(n, false);
  for (std::size_t i = 0; i < stream.samples.size(); ++i) {
    const TimedSample& s = stream.samples[i];
    const std::uint32_t m = s.modality;
    while (next[m] < events[m].size() && events[m][next[m]].first <= i)
      cell[m] = events[m][next[m]++].second;
    if (!seen[m])
      first[m] = s.t;
    seen[m] = true;
    last[m] = s.t;
    if (!s.pose)
      continue;
    placed[m].push_back({s.t, *s.pose, cell[m]});
    poses[m].push_back(*s.pose);
  }
  for (std::size_t m = 0; m < n; ++m) {
    reports[m].duration_s = last[m] - first[m];
    if (placed[m].empty())
      continue;
    reports[m].places = metrics::ScorePlaces(placed[m], first[m] + 0.5 * (last[m] - first[m]));
    reports[m].oracle = metrics::LeaderPlaces(poses[m]);
  }
}

}  // namespace

std::vector<SampleModalityReport> RunSampleEvaluation(
    const SimOptions& options, const SampleStream& stream, bool exact_baseline,
    const std::function<void(const SampleTraceRow&)>& trace) {
  const std::size_t n = stream.modalities.size();
  std::vector<SampleModalityReport> reports(n);
  std::vector<metrics::MarkovBaseline> markov(n);
  std::vector<metrics::MarkovBaseline> markov4(n, metrics::MarkovBaseline(4));
  std::vector<std::unordered_set<std::int64_t>> seen(n);
  std::vector<metrics::LocalisationScore> localisation(n);
  std::vector<std::size_t> events(n, 0);
  // Per modality, (sample index, event) of every local event: the cell each
  // sample was assigned to is that of the last event at or before it.
  std::vector<std::vector<std::pair<std::size_t, std::int64_t>>> cell_events(n);
  for (const TimedSample& s : stream.samples)
    ++reports[s.modality].samples;
  std::vector<std::size_t> warmup(n);
  for (std::size_t m = 0; m < n; ++m)
    warmup[m] = options.WarmupOf(stream.modalities[m]);

  const std::vector<ModalityReport> run =
      RunSampleSimulation(options, stream, [&](const SampleTraceRow& row) {
        const TraceRow& r = row.event;
        SampleModalityReport& report = reports[r.modality];
        const bool scored = ++events[r.modality] > warmup[r.modality];
        const std::uint64_t markov_hits = markov[r.modality].hits();
        const std::uint64_t markov_predictions = markov[r.modality].predictions();
        markov[r.modality].Observe(r.event);
        const bool markov4_hit = markov4[r.modality].Observe(r.event);
        const bool recurring = !seen[r.modality].insert(r.event).second;
        if (scored) {
          report.markov4_hits += markov4_hit ? 1 : 0;
          report.recurring_events += recurring ? 1 : 0;
          ++report.scored_events;
          report.markov_predictions += markov[r.modality].predictions() - markov_predictions;
          report.markov_hits += markov[r.modality].hits() - markov_hits;
          report.event_hits += r.forecast_event == r.event ? 1 : 0;
          if (r.predicted) {
            ++report.event_predictions;
            report.prediction_event_hits += r.predicted_event == r.event ? 1 : 0;
            if (row.in_external_range) {
              ++report.in_range_predictions;
              report.in_range_hits += r.hit ? 1 : 0;
            } else {
              ++report.out_range_predictions;
              report.out_range_hits += r.hit ? 1 : 0;
            }
          }
        }
        if (row.pose) {
          localisation[r.modality].Record(r.winner, r.recognised && scored, row.pose->x,
                                          row.pose->y, row.event.t, scored, r.event);
        }
        cell_events[r.modality].emplace_back(row.sample, r.event);
        if (trace)
          trace(row);
      });
  ScorePlacesOf(stream, cell_events, reports);
  for (std::size_t m = 0; m < n; ++m) {
    reports[m].ratem = run[m];
    reports[m].localisation_distances = localisation[m].distances();
    reports[m].localisation_median_m = localisation[m].median();
    reports[m].localisation_within_1m = localisation[m].share_within(1.0);
    reports[m].localisation_precision = localisation[m].precision();
    reports[m].localisation_recall = localisation[m].recall();
    reports[m].revisits = localisation[m].revisits();
    reports[m].localisation_known = localisation[m].known_share();
  }
  if (exact_baseline) {
    SimOptions exact = options;
    exact.node.clustering.search = clustering::Search::kExact;
    for (auto& [name, c] : exact.clustering_of)
      c.search = clustering::Search::kExact;
    const std::vector<ModalityReport> e = RunSampleSimulation(exact, stream);
    for (std::size_t m = 0; m < n; ++m)
      reports[m].exact = e[m];
  }
  return reports;
}

}  // namespace ratem::sim
