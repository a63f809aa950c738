// libFuzzer target: a snapshot file of any bytes is refused with a
// SnapshotError (corrupt, version, fingerprint, ...) or loads into a node
// that then runs.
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
  try {
    const ratem::persist::SnapshotData loaded = ratem::persist::LoadSnapshot(path, options);
    ratem::node::ModalityNode node(options, loaded.clustering, loaded.map, loaded.map_id);
    node.OnEvent(0, loaded.map.last_event_time.value_or(0.0) + 1.0);
  } catch (const ratem::persist::SnapshotError&) {
  }
  return 0;
}
