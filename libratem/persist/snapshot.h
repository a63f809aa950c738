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
// precision only) and 4 (no place networks) are still read. Snapshots list
// their parameters (Fingerprint::parameters) since a build of format 5;
// older files, format-5 ones of earlier builds too, have only the hash.
inline constexpr std::uint32_t kSnapshotFormat = 5;

// One algorithm parameter, named and spelled as in the config file.
struct Parameter {
  std::string key;    // "clustering.place_radius_m"
  std::string value;  // shortest round-trip numbers ("1", "1.5"), "auto", "partial", "true"
  // Outside the fingerprint: a value that the fingerprint leaves out so that
  // snapshots written before it was covered keep theirs (clustering.features
  // "raw"; scan_fov_deg 180 under pairs; the scan geometry "unset" under
  // scan_match and foreground). Listed only so that a refusal can name it.
  bool implied = false;

  bool operator==(const Parameter&) const = default;
};

// The parameters a map is learned with and their hash.
struct Fingerprint {
  std::uint64_t hash = 0;  // HashParameters(parameters)
  // Empty in a snapshot written before snapshots listed them.
  std::vector<Parameter> parameters;
};

// FNV-1a 64 over the "key=value\n" lines of the parameters that are not
// implied, in their order.
std::uint64_t HashParameters(const std::vector<Parameter>& parameters);

// Every algorithm parameter, the clustering, mapping and fusion options, not
// the name, h_window, warmup, the budgets or mapping.forecast_practice (which
// change nothing learned), in the order of the option tables and as their
// fingerprint rules say (ClusteringOptionTable, MappingOptionTable,
// FusionOptionTable), and their hash
// (doubles in shortest round-trip form); a change of any parameter changes
// the hash. The one source of both: SaveSnapshot stores both and LoadSnapshot
// compares the hash and names what differs from the list. For an older
// `format`, only the parameters that format knew (formats 1 and 2 knew
// fewer), so that the hash is the one that format's build wrote.
Fingerprint ParametersFingerprint(const node::NodeOptions& options,
                                  std::uint32_t format = kSnapshotFormat);

// Writes `data` to `path`: the 8-byte magic "RATEMSNP", the uint32 format, the
// uint64 payload length, the payload (a persist::Snapshot protobuf carrying
// `fingerprint`, hash and list) and the uint32 CRC-32 (IEEE) of the payload,
// integers little-endian. Atomic: writes "<path>.tmp-<pid>", fsyncs it,
// renames it over `path` and fsyncs the directory. Throws
// SnapshotError(kWrite), naming the path and the errno text, on failure; the
// temporary file is removed then and a previous file at `path` is left as it
// was.
void SaveSnapshot(const std::string& path, const SnapshotData& data,
                  const Fingerprint& fingerprint);

// A snapshot file as read, before it is matched to any options.
struct SnapshotFile {
  std::uint32_t format = 0;
  Fingerprint fingerprint;  // of the parameters it was learned with
  SnapshotData data;
};

// Reads the snapshot at `path` (format 1 to kSnapshotFormat) and checks what
// needs no options: magic, format, length, CRC, the protobuf, and that the
// map's times and ids are consistent. For tools that show a map (ratemctl
// map); a daemon loads with LoadSnapshot. Throws SnapshotError as
// LoadSnapshot does.
SnapshotFile ReadSnapshot(const std::string& path);

// Reads the snapshot at `path` (ReadSnapshot) and checks the fingerprint's
// hash against ParametersFingerprint(options, format)'s, that the modality is
// options.name, and that the states restore: a ModalityNode is constructed
// from them with `options`. Throws OptionsError if `options` are
// invalid; otherwise throws SnapshotError of the matching kind with a message
// naming the file and the reason. Other parameters: "learned with other
// algorithm parameters: KEY A (snapshot) vs B (now); ..." for each parameter
// that differs ("not used" for one that only one side has), or, for a
// snapshot without the list, that it predates the list.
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
