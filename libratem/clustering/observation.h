#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

namespace ratem::clustering {

// Identifies a cell for the lifetime of a network; ids are never reused.
using CellId = std::uint64_t;

// Where a sample lies relative to the cell it was assigned to, for a front
// end that aligns samples to keyframes (features = scan_match): the
// sample's sensor pose in the winning cell's keyframe frame (metres,
// radians, counter-clockwise) and the match's quality (the share of the
// sample's points within scan::kInlierDistance of the keyframe; 1 for the
// sample that founded the cell).
struct Alignment {
  double dx_m = 0.0;
  double dy_m = 0.0;
  double dtheta_rad = 0.0;
  double quality = 0.0;
};

// What one sample did to the network.
struct Observation {
  CellId winner = 0;                // the closest cell c_1 after this sample
  std::optional<CellId> event;      // the new c_1 when the closest cell changed (E8)
  bool inserted = false;            // a new cell was made for this sample
  std::size_t scanned = 0;          // cells whose distance to this sample was computed to rank them
  std::size_t deleted = 0;          // cells deleted at this sample
  std::vector<CellId> deleted_ids;  // their ids
  // clustering.precision = "auto" (or match_inliers = "auto"): the sample
  // was kept to calibrate, and nothing else happened (no cells yet, `winner`
  // is 0).
  bool calibrating = false;
  // The calibration ended at this sample: the kept samples were clustered
  // in order, and this observation is that of the last of them.
  bool precision_chosen = false;
  // With precision_chosen: what each calibration sample before this one did,
  // in order (its event, the cells deleted at it, its alignment).
  struct Replayed {
    std::optional<CellId> event;
    std::vector<CellId> deleted_ids;
    std::optional<Alignment> alignment;
  };
  std::vector<Replayed> replayed;
  // scan_match: the sample's alignment to the winner's keyframe.
  std::optional<Alignment> alignment;
};

// The observation of a sample that was only kept to calibrate.
inline Observation Calibrating() {
  Observation calibrating;
  calibrating.calibrating = true;
  return calibrating;
}

}  // namespace ratem::clustering
