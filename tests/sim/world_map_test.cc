// ratem-world's on-board laser through clustering and the map, in virtual
// time, at ratem-sim's settings (the pairs front end, precision "auto",
// hysteresis 0.8, warm-up 300): what the tolerance of an unpractised edge
// does to the map (docs/design.md 3g).

#include <gtest/gtest.h>

#include <cstdio>
#include <optional>

#include "clustering/clustering_options.h"
#include "sim/sample_run.h"
#include "world/world.h"

namespace ratem::sim {
namespace {

// The laser's samples of `seconds` of ratem-world.
SampleStream WorldLaser(std::uint64_t seed, double seconds) {
  world::WorldOptions w;
  w.seed = seed;
  w.duration_s = seconds;
  w.external = false;
  world::World world(w);
  SampleStream stream;
  stream.modalities = {"laser"};
  while (const std::optional<TimedSample> s = world.Next()) {
    if (s->modality != world::kLaser)
      continue;
    stream.samples.push_back(*s);
    stream.samples.back().modality = 0;
  }
  return stream;
}

SampleModalityReport RunLaser(const SampleStream& stream, double sigma0_factor) {
  SimOptions o;
  o.node.warmup = 300;
  o.node.clustering.precision_auto = true;  // ratem-sim's default
  o.node.clustering.features = clustering::Features::kPairs;
  o.node.clustering.hysteresis = 0.8;
  o.node.mapping.sigma0_factor = sigma0_factor;
  return RunSampleEvaluation(o, stream, false).at(0);
}

// A real stream's intervals vary more than the reading's narrow new edges
// (0.5 of the delay) take: the map then makes a new receptor for events it
// had just predicted. The default's broad new edges (2.0) keep those
// receptors. Measured over 1 200 s: hits/pred 0.483 -> 0.611 (seed 1) and
// 0.484 -> 0.578 (seed 2), receptors 1 565 -> 1 450 and 1 594 -> 1 492, the
// same cells and events, event-level accuracy 0.326 / 0.326 and 0.311 / 0.309.
TEST(WorldMapTest, TolerantNewEdgesKeepTheReceptorsOfPredictedEvents) {
  EXPECT_EQ(mapping::MappingOptions{}.sigma0_factor, 2.0);
  for (const std::uint64_t seed : {1u, 2u}) {
    const SampleStream stream = WorldLaser(seed, 1200.0);
    const SampleModalityReport broad = RunLaser(stream, 2.0);
    const SampleModalityReport narrow = RunLaser(stream, 0.5);
    std::printf(
        "ratem-world seed %llu, laser, 1200 s: sigma0_factor 2.0 hits/pred %.3f, %zu receptors, "
        "event-acc %.3f; 0.5: %.3f, %zu receptors, event-acc %.3f (%zu cells, %llu events)\n",
        static_cast<unsigned long long>(seed), broad.ratem.hit_rate, broad.ratem.status.receptors,
        broad.event_accuracy(), narrow.ratem.hit_rate, narrow.ratem.status.receptors,
        narrow.event_accuracy(), broad.ratem.status.cells,
        static_cast<unsigned long long>(broad.ratem.status.events));
    // The clustering is not the map's: the same cells and events.
    EXPECT_EQ(broad.ratem.status.cells, narrow.ratem.status.cells);
    EXPECT_EQ(broad.ratem.status.events, narrow.ratem.status.events);
    EXPECT_GE(broad.ratem.hit_rate, narrow.ratem.hit_rate + 0.06) << seed;
    EXPECT_LT(broad.ratem.status.receptors, narrow.ratem.status.receptors) << seed;
    EXPECT_NEAR(broad.event_accuracy(), narrow.event_accuracy(), 0.02) << seed;
    EXPECT_GE(broad.ratem.status.coverage(), 0.5) << seed;
  }
}

}  // namespace
}  // namespace ratem::sim
