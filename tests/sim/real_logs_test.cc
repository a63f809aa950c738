// Recorded robot logs (tests/data) through clustering and the map, in
// virtual time: a bounded number of cells, and predictions well above the
// random-pick level.

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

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

}  // namespace
}  // namespace ratem::sim
