#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <variant>

#include "clustering/clustering_options.h"
#include "clustering/observation.h"
#include "clustering/place_clustering.h"
#include "clustering/sensor_clustering.h"
#include "scan/geometry.h"

namespace ratem::clustering {

// The clustering of one modality, as clustering.features chooses it: cells
// of feature vectors (SensorClustering, paper 2-1) for every front end but
// scan_match, places of aligned range scans (PlaceClustering) for it.
class Clusterer {
 public:
  // Throws ratem::OptionsError if `options` is invalid.
  explicit Clusterer(const ClusteringOptions& options);

  // Continues from `state`: its `places` must be set exactly when the
  // options say scan_match. Throws OptionsError and std::invalid_argument as
  // the constructors of SensorClustering and PlaceClustering do, and
  // std::invalid_argument for a state of the other kind.
  Clusterer(const ClusteringOptions& options, const ClusteringState& state);

  // One sample: the front end's features, or for scan_match the ranges with
  // their `geometry` (std::invalid_argument without one). Throws
  // std::invalid_argument, changing nothing, as the clustering does.
  Observation Observe(const Eigen::VectorXd& sample, const scan::Geometry* geometry);
  Observation FinishCalibration();
  ClusteringState ExportState() const;

  const ClusteringOptions& options() const { return options_; }
  std::size_t cell_count() const;
  std::size_t edge_count() const;
  std::uint64_t removed_count() const;
  std::uint64_t evicted_count() const;
  // The precision p in use (scan_match: place_radius_m, metres); nullopt
  // while "auto" still calibrates.
  std::optional<double> precision() const;
  std::size_t calibrating_samples() const;
  std::optional<CellId> winner() const;
  bool HasCell(CellId id) const;
  // The place network under scan_match, else nullptr.
  const PlaceClustering* places() const { return std::get_if<PlaceClustering>(&network_); }
  // The cell network under every other front end, else nullptr.
  const SensorClustering* cells() const { return std::get_if<SensorClustering>(&network_); }

 private:
  ClusteringOptions options_;
  std::variant<SensorClustering, PlaceClustering> network_;
};

}  // namespace ratem::clustering
