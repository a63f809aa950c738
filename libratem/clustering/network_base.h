#pragma once

#include <cstddef>
#include <cstdint>
#include <set>
#include <utility>

#include "clustering/clustering_options.h"
#include "clustering/observation.h"

namespace ratem::clustering {

// What SensorClustering and PlaceClustering keep alike: their options, the
// next cell id, the counts they report and the cells by when they last won.
class NetworkBase {
 public:
  const ClusteringOptions& options() const { return options_; }
  std::size_t edge_count() const { return edge_count_; }
  // Cells deleted so far (by (13), (14) or the budget), and by the budget alone.
  std::uint64_t removed_count() const { return removed_; }
  std::uint64_t evicted_count() const { return evicted_; }

 protected:
  explicit NetworkBase(const ClusteringOptions& options) : options_(options) {}

  ClusteringOptions options_;
  CellId next_id_ = 0;
  std::size_t edge_count_ = 0;
  std::uint64_t removed_ = 0;
  std::uint64_t evicted_ = 0;
  std::uint64_t samples_ = 0;
  std::set<std::pair<std::uint64_t, CellId>> lru_;  // (used, id) of every cell
};

}  // namespace ratem::clustering
