#include "clustering/clusterer.h"

#include <stdexcept>

namespace ratem::clustering {
namespace {

std::variant<SensorClustering, PlaceClustering> Make(const ClusteringOptions& options) {
  if (options.features == Features::kScanMatch)
    return std::variant<SensorClustering, PlaceClustering>(std::in_place_type<PlaceClustering>,
                                                           options);
  return std::variant<SensorClustering, PlaceClustering>(std::in_place_type<SensorClustering>,
                                                         options);
}

std::variant<SensorClustering, PlaceClustering> Make(const ClusteringOptions& options,
                                                     const ClusteringState& state) {
  Validate(options);
  if (options.features == Features::kScanMatch) {
    if (!state.places)
      throw std::invalid_argument(
          "ClusteringState: a network of feature cells, but clustering.features is scan_match");
    if (!state.cells.empty())
      throw std::invalid_argument("ClusteringState: both feature cells and places");
    return std::variant<SensorClustering, PlaceClustering>(std::in_place_type<PlaceClustering>,
                                                           options, *state.places);
  }
  if (state.places)
    throw std::invalid_argument(std::string("ClusteringState: a network of places, but "
                                            "clustering.features is ") +
                                FeaturesName(options.features));
  return std::variant<SensorClustering, PlaceClustering>(std::in_place_type<SensorClustering>,
                                                         options, state);
}

}  // namespace

Clusterer::Clusterer(const ClusteringOptions& options)
    : options_(options), network_(Make(options)) {}

Clusterer::Clusterer(const ClusteringOptions& options, const ClusteringState& state)
    : options_(options), network_(Make(options, state)) {}

Observation Clusterer::Observe(const Eigen::VectorXd& sample, const scan::Geometry* geometry) {
  if (PlaceClustering* p = std::get_if<PlaceClustering>(&network_)) {
    if (!geometry)
      throw std::invalid_argument("scan_match needs the beam geometry of each scan");
    return p->Observe(sample, *geometry);
  }
  return std::get<SensorClustering>(network_).Observe(sample);
}

Observation Clusterer::FinishCalibration() {
  return std::visit([](auto& n) { return n.FinishCalibration(); }, network_);
}

ClusteringState Clusterer::ExportState() const {
  if (const PlaceClustering* p = places()) {
    ClusteringState state;
    state.places = p->ExportState();
    return state;
  }
  return std::get<SensorClustering>(network_).ExportState();
}

std::size_t Clusterer::cell_count() const {
  return std::visit([](const auto& n) { return n.cell_count(); }, network_);
}

std::size_t Clusterer::edge_count() const {
  return std::visit([](const auto& n) { return n.edge_count(); }, network_);
}

std::uint64_t Clusterer::removed_count() const {
  return std::visit([](const auto& n) { return n.removed_count(); }, network_);
}

std::uint64_t Clusterer::evicted_count() const {
  return std::visit([](const auto& n) { return n.evicted_count(); }, network_);
}

std::optional<double> Clusterer::precision() const {
  if (const PlaceClustering* p = places()) {
    if (!p->min_inliers())
      return std::nullopt;
    return options_.place_radius_m;
  }
  return std::get<SensorClustering>(network_).precision();
}

std::size_t Clusterer::calibrating_samples() const {
  return std::visit([](const auto& n) { return n.calibrating_samples(); }, network_);
}

std::optional<CellId> Clusterer::winner() const {
  return std::visit([](const auto& n) { return n.winner(); }, network_);
}

bool Clusterer::HasCell(CellId id) const {
  return std::visit([id](const auto& n) { return n.HasCell(id); }, network_);
}

}  // namespace ratem::clustering
