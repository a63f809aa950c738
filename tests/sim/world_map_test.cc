// ratem-world's on-board laser through clustering and the map, in virtual
// time, at ratem-sim's settings (the signed_pairs front end, precision
// "auto", hysteresis 0.8, warm-up 300): what the tolerance of an unpractised
// edge does to the map (docs/design.md 3g), and what the front end's sign
// does to localisation (3h).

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

SampleModalityReport RunLaser(const SampleStream& stream, double sigma0_factor,
                              clustering::Features features = clustering::Features::kSignedPairs) {
  SimOptions o;
  o.node.warmup = 300;
  o.node.clustering.precision_auto = true;  // ratem-sim's default
  o.node.clustering.features = features;
  o.node.clustering.hysteresis = 0.8;
  o.node.mapping.sigma0_factor = sigma0_factor;
  return RunSampleEvaluation(o, stream, false).at(0);
}

// A real stream's intervals vary more than the reading's narrow new edges
// (0.5 of the delay) take: the map then makes a new receptor for events it
// had just predicted. The default's broad new edges (2.0) keep those
// receptors, on the same cells and events.
TEST(WorldMapTest, TolerantNewEdgesKeepTheReceptorsOfPredictedEvents) {
  EXPECT_EQ(mapping::MappingOptions{}.sigma0_factor, 2.0);
  for (const std::uint64_t seed : {1u, 2u}) {
    const SampleStream stream = WorldLaser(seed, 1200.0);
    const SampleModalityReport broad = RunLaser(stream, 2.0, clustering::Features::kPairs);
    const SampleModalityReport narrow = RunLaser(stream, 0.5, clustering::Features::kPairs);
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

// ratem-world's rooms A and B are close to mirror images of each other, and
// pairs cannot tell a scan from its mirror image: on pairs, 502 of the 1 121
// wrong recognitions of seed 1's hour lie within 1.5 m of the mirror image
// (x -> 20 - x) of where the robot is. signed_pairs tells them apart.
TEST(WorldMapTest, SignedPairsLocaliseWhereMirrorImagesAlias) {
  for (const std::uint64_t seed : {1u, 2u}) {
    const SampleStream stream = WorldLaser(seed, 1200.0);
    const SampleModalityReport signed_pairs = RunLaser(stream, 2.0);
    const SampleModalityReport pairs = RunLaser(stream, 2.0, clustering::Features::kPairs);
    std::printf(
        "ratem-world seed %llu, laser, 1200 s: signed_pairs localisation precision %.3f at recall "
        "%.3f, hits/pred %.3f, %zu cells; pairs %.3f at %.3f, %.3f, %zu cells\n",
        static_cast<unsigned long long>(seed), signed_pairs.localisation_precision,
        signed_pairs.localisation_recall, signed_pairs.ratem.hit_rate,
        signed_pairs.ratem.status.cells, pairs.localisation_precision, pairs.localisation_recall,
        pairs.ratem.hit_rate, pairs.ratem.status.cells);
    EXPECT_GT(pairs.localisation_recall, 0.3) << seed;  // both recognise places
    EXPECT_GT(signed_pairs.localisation_recall, 0.3) << seed;
    EXPECT_GE(signed_pairs.localisation_precision, pairs.localisation_precision + 0.08) << seed;
    EXPECT_GE(signed_pairs.ratem.hit_rate, pairs.ratem.hit_rate) << seed;
  }
}

}  // namespace
}  // namespace ratem::sim
