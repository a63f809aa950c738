// libFuzzer target: a snapshot file of any bytes is refused with a
// SnapshotError (corrupt, version, fingerprint, ...) or loads into a node
// that then runs: under the default options (vector cells), and under
// scan_match (places), where the node then aligns a scan to the loaded
// keyframes.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>

#include "node/modality_node.h"
#include "persist/snapshot.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = "/tmp/ratem-fuzz-snapshot-" + std::to_string(::getpid());
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  ratem::node::NodeOptions options;
  options.name = "laser";
  ratem::node::NodeOptions places = options;
  places.clustering.features = ratem::clustering::Features::kScanMatch;
  places.clustering.match_auto_scans = 20;
  for (const ratem::node::NodeOptions& o : {options, places}) {
    try {
      const ratem::persist::SnapshotData loaded = ratem::persist::LoadSnapshot(path, o);
      ratem::node::ModalityNode node(o, loaded.clustering, loaded.map, loaded.map_id);
      const double t = loaded.map.last_event_time.value_or(0.0) + 1.0;
      const auto& p = loaded.clustering.places;
      if (p && !p->cells.empty() && p->cells.front().ranges.size() <= 4096) {
        const ratem::clustering::PlaceCellState& cell = p->cells.front();
        Eigen::VectorXd scan(static_cast<Eigen::Index>(cell.ranges.size()));
        for (std::size_t i = 0; i < cell.ranges.size(); ++i)
          scan[static_cast<Eigen::Index>(i)] = 0.9 * static_cast<double>(cell.ranges[i]) + 0.05;
        try {
          node.OnSample(scan, t, cell.geometry);
        } catch (const std::invalid_argument&) {
        }
      } else {
        node.OnEvent(0, t);
      }
    } catch (const ratem::persist::SnapshotError&) {
    }
  }
  return 0;
}
