// Writes the format-5 snapshot seed of fuzz_snapshot: a scan_match laser
// node fed 60 s of ratem-world's laser (about 300 scans, 20 to 40 places).
// Usage: make_places_seed FILE (built with the fuzz targets; its output is
// tests/fuzz/corpus/snapshot/snapshot-v5-places.snp).
#include <cstdio>

#include "node/modality_node.h"
#include "persist/snapshot.h"
#include "world/world.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_places_seed FILE\n");
    return 2;
  }
  ratem::node::NodeOptions o;
  o.name = "laser";
  o.clustering.features = ratem::clustering::Features::kScanMatch;
  o.clustering.match_auto_scans = 20;
  ratem::node::ModalityNode node(o);
  ratem::world::WorldOptions w;
  w.duration_s = 60;
  w.external = false;
  ratem::world::World sim(w);
  const auto g = sim.ScanGeometry(ratem::world::kLaser);
  while (const auto s = sim.Next()) {
    if (s->modality == ratem::world::kLaser)
      node.OnSample(s->values, s->t, g);
  }
  ratem::persist::SaveSnapshot(
      argv[1],
      ratem::persist::SnapshotData{node.name(), node.clustering().ExportState(),
                                   node.map().ExportState(), 60.0, 0x5eed},
      ratem::persist::ParametersFingerprint(o));
  return 0;
}
