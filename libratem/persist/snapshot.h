#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "clustering/sensor_clustering.h"
#include "mapping/temporal_map.h"
#include "node/modality_node.h"

namespace ratem::persist {

// A snapshot that could not be read, did not match, or could not be written.
class SnapshotError : public std::runtime_error {
 public:
  enum class Kind {
    kNotFound,     // no file at the path
    kUnreadable,   // the file exists but could not be read
    kCorrupt,      // bad magic, length, checksum, encoding or state
    kVersion,      // a file format other than kSnapshotFormat
    kFingerprint,  // learned with other parameters, or by another modality
    kWrite,        // saving or setting aside failed
  };

  SnapshotError(Kind kind, const std::string& message) : std::runtime_error(message), kind_(kind) {}

  Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

// "not_found", "unreadable", "corrupt", "version", "fingerprint" or "write".
const char* SnapshotErrorKindName(SnapshotError::Kind kind);

// The learned state of one modality, as saved and loaded.
struct SnapshotData {
  std::string modality;
  clustering::ClusteringState clustering;
  mapping::MapState map;
  double saved_at_s = 0;     // the saver's clock
  std::uint64_t map_id = 0;  // names the learned map to the peers; 0 in a format-1 file
};

// The file format written by SaveSnapshot. Formats 1 (receptors named by
// index, no removals), 2 (no context split), 3 (raw samples at a fixed
// precision only) and 4 (no place networks) are still read.
inline constexpr std::uint32_t kSnapshotFormat = 5;

// A fingerprint of every algorithm parameter: the clustering, mapping and
// fusion options, not the name, h_window or warmup. FNV-1a 64 over a canonical
// text of the values (doubles in shortest round-trip form); a change of any
// parameter changes it. For `format` 1, only the parameters that format 1
// knew, as it computed them.
std::uint64_t ParametersFingerprint(const node::NodeOptions& options,
                                    std::uint32_t format = kSnapshotFormat);

// Writes `data` to `path`: the 8-byte magic "RATEMSNP", the uint32 format, the
// uint64 payload length, the payload (a persist::Snapshot protobuf carrying
// `fingerprint`) and the uint32 CRC-32 (IEEE) of the payload, integers
// little-endian. Atomic: writes "<path>.tmp-<pid>", fsyncs it, renames it over
// `path` and fsyncs the directory. Throws SnapshotError(kWrite), naming the
// path and the errno text, on failure; the temporary file is removed then and
// a previous file at `path` is left as it was.
void SaveSnapshot(const std::string& path, const SnapshotData& data, std::uint64_t fingerprint);

// A snapshot file as read, before it is matched to any options.
struct SnapshotFile {
  std::uint32_t format = 0;
  std::uint64_t fingerprint = 0;  // of the parameters it was learned with
  SnapshotData data;
};

// Reads the snapshot at `path` (format 1 to kSnapshotFormat) and checks what
// needs no options: magic, format, length, CRC, the protobuf, and that the
// map's times and ids are consistent. For tools that show a map (ratemctl
// map); a daemon loads with LoadSnapshot. Throws SnapshotError as
// LoadSnapshot does.
SnapshotFile ReadSnapshot(const std::string& path);

// Reads the snapshot at `path` (ReadSnapshot) and checks the fingerprint
// against ParametersFingerprint(options, format), that the modality is
// options.name, and that the states restore: a ModalityNode is constructed
// from them with `options`. Throws OptionsError if `options` are
// invalid; otherwise throws SnapshotError of the matching kind with a message
// naming the file and the reason.
SnapshotData LoadSnapshot(const std::string& path, const node::NodeOptions& options);

// Renames the (bad) snapshot at `path` to "<path>.bad-<UTC yyyymmddThhmmss>",
// adding "-1", "-2", ... if that name is taken, and returns the new path.
// Never replaces an existing file. Throws SnapshotError(kWrite) on failure.
std::string SetAside(const std::string& path);

// Removes the temporary files "<path>.tmp-<pid>" that SaveSnapshot leaves
// when the process is killed while writing, and returns their names. A daemon
// calls it at start, before it writes any snapshot of its own. Throws nothing:
// a file that cannot be removed is left and not returned.
std::vector<std::string> RemoveTemporaries(const std::string& path);

}  // namespace ratem::persist
