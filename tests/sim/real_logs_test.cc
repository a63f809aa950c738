// Recorded robot logs (tests/data) through clustering and the map, in
// virtual time: a bounded number of cells, and predictions well above the
// random-pick level.

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "clustering/clustering_options.h"
#include "io/carmen.h"
#include "io/samples_csv.h"
#include "sim/sample_run.h"

namespace ratem::sim {
namespace {

const std::string kData = std::string(RATEM_SOURCE_DIR) + "/tests/data/";

TEST(RealLogsTest, UciSonarGivesBoundedCellsAndBeatsChanceAndMarkov) {
  const SampleStream stream =
      io::ReadUciSonar(kData + "uci-wall-following-sonar24.csv.gz", "sonar", 9.0);
  SimOptions o;
  o.node.clustering.precision = 7.0;
  o.node.warmup = 200;
  const auto reports = RunSampleEvaluation(o, stream, false);
  ASSERT_EQ(reports.size(), 1u);
  const SampleModalityReport& r = reports[0];
  const double chance = 1.0 / static_cast<double>(r.ratem.status.receptors);
  std::printf(
      "UCI sonar, precision 7: %zu cells for %zu samples, %zu receptors; hits/pred %.3f "
      "(random pick %.4f), event accuracy %.3f vs Markov %.3f   paper: 50-60 %%\n",
      r.ratem.status.cells, r.samples, r.ratem.status.receptors, r.ratem.hit_rate, chance,
      r.event_accuracy(), r.markov_accuracy());
  EXPECT_EQ(r.samples, 5456u);
  EXPECT_LE(r.ratem.status.cells, 200u);
  EXPECT_GT(r.ratem.status.events, 300u);
  EXPECT_GT(r.ratem.hit_rate, 10 * chance);
  EXPECT_GT(r.event_accuracy(), r.markov_accuracy());
  // Both accuracies are over the scored events, the denominator of coverage.
  EXPECT_EQ(r.scored_events, r.ratem.status.scored_events);
  EXPECT_EQ(r.event_predictions, r.ratem.status.predictions);
  EXPECT_EQ(r.event_hits, r.ratem.status.event_hits);
  EXPECT_DOUBLE_EQ(r.event_accuracy(), r.ratem.status.event_accuracy());
  EXPECT_DOUBLE_EQ(r.event_accuracy(),
                   static_cast<double>(r.event_hits) / static_cast<double>(r.scored_events));
  EXPECT_DOUBLE_EQ(r.markov_accuracy(),
                   static_cast<double>(r.markov_hits) / static_cast<double>(r.scored_events));
  EXPECT_DOUBLE_EQ(r.markov_coverage(), static_cast<double>(r.markov_predictions) /
                                            static_cast<double>(r.scored_events));
  EXPECT_LE(r.markov_predictions, r.scored_events);
  EXPECT_LE(r.event_accuracy(), r.ratem.status.coverage());
  // At this precision the events hold context beyond the current one: the
  // fourth-order Markov baseline names far more of them than the first.
  // And no predictor names an event that has not come before.
  std::printf("  Markov of order 4 %.3f; events that came before %.3f\n", r.markov4_accuracy(),
              r.recurring_share());
  EXPECT_GE(r.markov4_accuracy(), 1.5 * r.markov_accuracy());
  EXPECT_GE(r.recurring_share(), 0.95);
  for (const double accuracy : {r.event_accuracy(), r.markov_accuracy(), r.markov4_accuracy()})
    EXPECT_LE(accuracy, r.recurring_share());
  EXPECT_DOUBLE_EQ(r.recurring_share(),
                   static_cast<double>(r.recurring_events) / static_cast<double>(r.scored_events));
}

TEST(RealLogsTest, IntelLaserLogGivesBoundedCells) {
  io::CarmenOptions c;
  c.odom_modality.clear();  // the laser alone
  const SampleStream stream = io::ReadCarmen(kData + "radish-intel-corrected.log.gz", c);
  ASSERT_EQ(stream.modalities, std::vector<std::string>{"laser"});
  SimOptions o;
  o.node.clustering.precision = 25.0;
  o.node.warmup = 200;
  const auto reports = RunSampleEvaluation(o, stream, false);
  const SampleModalityReport& r = reports[0];
  std::printf(
      "intel laser, precision 25: %zu cells for %zu scans, %zu receptors, hits/pred %.3f, "
      "localisation median %.2f m over %zu pairs\n",
      r.ratem.status.cells, r.samples, r.ratem.status.receptors, r.ratem.hit_rate,
      r.localisation_median_m, r.localisation_distances);
  EXPECT_LT(r.ratem.status.cells, r.samples * 7 / 10);  // scans that recur share cells
  EXPECT_GT(r.ratem.status.predictions, 0u);
  EXPECT_GT(r.localisation_distances, 0u);
}

// A log shorter than clustering.auto_samples (the first 200 scans of ACES
// against 300): at its end p is chosen from what came and those scans make
// their events, as if auto_samples had been 200. Before, such a log made no
// event at all.
TEST(RealLogsTest, ALogShorterThanTheCalibrationStillMakesItsEvents) {
  io::CarmenOptions c;
  c.odom_modality.clear();
  SampleStream stream = io::ReadCarmen(kData + "radish-aces-corrected.log.gz", c);
  ASSERT_GT(stream.samples.size(), 200u);
  stream.samples.resize(200);
  SimOptions o;
  o.node.clustering.features = clustering::Features::kPairs;
  o.node.clustering.precision_auto = true;
  o.node.warmup = 20;
  SimOptions exactly = o;
  exactly.node.clustering.auto_samples = 200;
  const SampleModalityReport r = RunSampleEvaluation(o, stream, false).at(0);
  const SampleModalityReport e = RunSampleEvaluation(exactly, stream, false).at(0);
  std::printf("ACES, first 200 scans: p %.4f, %zu cells, %llu events, event-acc %.3f\n",
              r.ratem.status.precision, r.ratem.status.cells,
              static_cast<unsigned long long>(r.ratem.status.events), r.event_accuracy());
  EXPECT_GT(r.ratem.status.precision, 0.0);
  EXPECT_EQ(r.ratem.status.precision, e.ratem.status.precision);
  EXPECT_GT(r.ratem.status.events, 40u);
  EXPECT_EQ(r.ratem.status.events, e.ratem.status.events);
  EXPECT_EQ(r.ratem.status.cells, e.ratem.status.cells);
  EXPECT_EQ(r.event_hits, e.event_hits);
}

}  // namespace
}  // namespace ratem::sim
