#pragma once

#include <cstddef>
#include <cstdint>
#include <set>
#include <utility>
#include <vector>

#include "clustering/clustering_options.h"
#include "clustering/observation.h"

namespace ratem::clustering {

// What SensorClustering and PlaceClustering keep alike: their options, the
// next cell id, the counts they report, the cells by when they last won, and
// the calibration of a parameter that "auto" chooses from the first samples
// (SensorClustering: the precision, PlaceClustering: the inlier floor),
// which keeps them, oldest first, as `Kept`. `Network` derives from this
// base, befriends it and has `bool Chosen() const` (the parameter is
// chosen), `static constexpr std::size_t kFewestToChoose` and `Observation
// ChooseFromKept()` (chooses from the kept samples and, once chosen,
// clusters them through ReplayCalibration).
template <class Network, class Kept>
class NetworkBase {
 public:
  const ClusteringOptions& options() const { return options_; }
  std::size_t edge_count() const { return edge_count_; }
  // Cells deleted so far (by (13), (14) or the budget), and by the budget alone.
  std::uint64_t removed_count() const { return removed_; }
  std::uint64_t evicted_count() const { return evicted_; }

  // The samples kept while "auto" chooses, oldest first; 0 after.
  std::size_t calibrating_samples() const { return calibration_.size(); }

  // For a stream that ends while "auto" still chooses: chooses from the
  // samples kept so far (at least Network::kFewestToChoose) and clusters
  // them, as Observe does at the last one it needs; the observation is that
  // of the last kept sample. Nothing changes, and the observation says
  // calibrating, while fewer are kept or they choose nothing yet; nor after
  // the parameter was chosen (then not calibrating).
  Observation FinishCalibration() {
    Network& network = static_cast<Network&>(*this);
    if (network.Chosen() || calibration_.size() < Network::kFewestToChoose) {
      Observation unchanged;
      unchanged.calibrating = !network.Chosen();
      return unchanged;
    }
    return network.ChooseFromKept();
  }

 protected:
  explicit NetworkBase(const ClusteringOptions& options) : options_(options) {}

  // The counts that a network's state carries, from and to `state`.
  template <class State>
  void ImportCounts(const State& state) {
    next_id_ = state.next_id;
    removed_ = state.removed;
    evicted_ = state.evicted;
    samples_ = state.samples;
  }
  template <class State>
  void ExportCounts(State& state) const {
    state.next_id = next_id_;
    state.removed = removed_;
    state.evicted = evicted_;
    state.samples = samples_;
  }

  // Keeps `sample`; calibrating while fewer than `needed` are kept, else
  // ChooseFromKept's observation.
  Observation KeepToCalibrate(Kept sample, int needed) {
    calibration_.push_back(std::move(sample));
    if (calibration_.size() < static_cast<std::size_t>(needed))
      return Calibrating();
    return static_cast<Network&>(*this).ChooseFromKept();
  }

  // Once the parameter is chosen: empties the calibration, then clusters the
  // kept samples in order with cluster(sample); the observation of the last,
  // with precision_chosen and what each one before it did.
  template <class Cluster>
  Observation ReplayCalibration(Cluster cluster) {
    std::vector<Kept> kept = std::move(calibration_);
    calibration_ = {};
    std::vector<Observation::Replayed> replayed;
    replayed.reserve(kept.size() - 1);
    for (std::size_t i = 0; i + 1 < kept.size(); ++i) {
      Observation o = cluster(kept[i]);
      replayed.push_back({o.event, std::move(o.deleted_ids), o.alignment});
    }
    Observation last = cluster(kept.back());
    last.precision_chosen = true;
    last.replayed = std::move(replayed);
    return last;
  }

  ClusteringOptions options_;
  std::vector<Kept> calibration_;
  CellId next_id_ = 0;
  std::size_t edge_count_ = 0;
  std::uint64_t removed_ = 0;
  std::uint64_t evicted_ = 0;
  std::uint64_t samples_ = 0;
  std::set<std::pair<std::uint64_t, CellId>> lru_;  // (used, id) of every cell
};

}  // namespace ratem::clustering
