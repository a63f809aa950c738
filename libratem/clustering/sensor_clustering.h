#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <set>
#include <unordered_map>
#include <vector>

#include "clustering/clustering_options.h"
#include "clustering/network_base.h"
#include "clustering/observation.h"
#include "clustering/place_clustering.h"

namespace ratem::clustering {

// One cell of an exported network.
struct CellState {
  CellId id = 0;
  Eigen::VectorXd representative;
  double alpha = 0.0;
  std::uint64_t used = 0;  // the sample count when it last stopped winning (LRU order)
};

// One directed edge of an exported network.
struct EdgeState {
  CellId from = 0;
  CellId to = 0;
  double weight = 0.0;
};

// Everything a SensorClustering needs to continue exactly where it was.
struct ClusteringState {
  // Closest to the last sample first. kPartial: by the distance to the last
  // sample after it adapted the cells, ties by id; kExact: in the order that
  // sample ranked them. An imported state keeps its order until the next sample.
  std::vector<CellState> cells;
  std::vector<EdgeState> edges;
  std::optional<CellId> winner;  // set exactly when there are cells
  CellId next_id = 0;            // the id the next new cell gets
  std::uint64_t removed = 0;     // cells deleted so far, evictions included
  std::uint64_t evicted = 0;     // cells evicted by the budget
  std::uint64_t samples = 0;     // samples observed (the clock of `used`)
  // The precision clustering.precision = "auto" chose; nullopt when the
  // options fix it, or before it was chosen (then there are no cells).
  std::optional<double> precision;
  // features = scan_match: the place network (clusterer.h); every field
  // above is then empty or zero.
  std::optional<PlaceState> places;
};

// Online clustering of one sensor stream into cells (paper 2-1, docs/design.md E2-E8).
class SensorClustering : public NetworkBase<SensorClustering, Eigen::VectorXd> {
 public:
  // An empty network. Throws ratem::OptionsError if `options` is invalid.
  explicit SensorClustering(const ClusteringOptions& options);

  // The network described by `state`, as exported by ExportState. Throws
  // ratem::OptionsError for invalid options and std::invalid_argument if the
  // state is inconsistent: cells of different or zero dimension, non-finite
  // values, alpha outside [0, 1], duplicate ids or ids >= next_id, edges naming
  // unknown cells, self or duplicate edges, weights outside (0, 1], a winner
  // that is missing or not a cell, a chosen precision that is not a finite
  // number > 0 or is set while the options fix p, or cells without a chosen
  // precision under clustering.precision = "auto".
  SensorClustering(const ClusteringOptions& options, const ClusteringState& state);

  // With clustering.precision = "auto", the first auto_samples samples only
  // choose p (ChoosePrecision; the calibration starts again from the last
  // sample while they are all equal) and are then clustered in order; the
  // returned observation is that of the last one, with precision_chosen set
  // and what the others did in `replayed`.
  // Otherwise, or after that, clusters one sample: ranks the cells, inserts a cell or adapts the
  // ranked ones, updates the edges when the closest cell changed and, after an edge was removed,
  // deletes the cells that lost every incoming edge or their path to the closest cell. kPartial
  // ranks the `neighbours` cells closest to the sample when the farthest of them lies within
  // precision * epsilon and the closest within precision, and every cell otherwise: what the
  // paper's scan would rank in the exact order. It finds them exactly, scanning in the order of a
  // lower bound of each cell's distance that the triangle inequality keeps from the previous
  // samples (docs/design.md E7) and stopping when the bound proves that no closer cell is left;
  // the first sample after an import scans every cell. kExact ranks all cells. Throws
  // std::invalid_argument, leaving the network unchanged, if the sample is
  // empty, has a non-finite value, or its dimension differs from the network's.
  Observation Observe(const Eigen::VectorXd& sample);

  // The cell closest to `sample` over all cells (ties: earliest in the current
  // order), without changing anything; nullopt when there are no cells. Throws
  // std::invalid_argument on the same samples as Observe.
  std::optional<CellId> NearestExact(const Eigen::VectorXd& sample) const;

  // FinishCalibration (NetworkBase): with clustering.precision = "auto", for
  // a stream that ends before auto_samples samples came, chooses p from the
  // samples kept so far (at least 2) and clusters them; nothing changes while
  // they are all equal.

  // A copy of the whole network, from which the two-argument constructor
  // continues with exactly the same observations.
  ClusteringState ExportState() const;

  std::size_t cell_count() const { return cells_.size(); }

  // The precision p in use; nullopt while clustering.precision = "auto" is
  // still choosing it.
  std::optional<double> precision() const;

  // The dimension of the samples; 0 until the network has a cell.
  std::size_t dimension() const { return dimension_; }

  // The closest cell to the last sample; nullopt when there are no cells.
  std::optional<CellId> winner() const;

  // Whether a cell with this id exists now.
  bool HasCell(CellId id) const { return slot_of_.contains(id); }

  // The representative R of a cell. Throws std::out_of_range for an unknown id.
  const Eigen::VectorXd& representative(CellId id) const;

  // The adaptation rate alpha of a cell. Throws std::out_of_range for an unknown id.
  double alpha(CellId id) const;

  // The weight of the edge from -> to; nullopt if there is no such edge or cell.
  std::optional<double> edge_weight(CellId from, CellId to) const;

 private:
  struct OutEdge {
    CellId to;
    double weight;
  };

  struct Cell {
    CellId id = 0;
    Eigen::VectorXd representative;
    double alpha = 0.0;
    std::uint32_t in_degree = 0;
    std::vector<OutEdge> out;
    std::uint64_t used = 0;
  };

  struct Ranked {
    double distance2;
    std::uint32_t slot;
    std::uint32_t position;
  };

  // A cell in the scan order. kPartial: `bound` - moved_ is a lower bound of
  // the cell's distance to the current sample, and order_ is sorted by it.
  struct Ordered {
    double bound;
    std::uint32_t slot;
  };

  void CheckSample(const Eigen::VectorXd& sample) const;
  void SetPrecision(double precision);
  friend class NetworkBase<SensorClustering, Eigen::VectorXd>;
  static constexpr std::size_t kFewestToChoose = 2;
  bool Chosen() const { return precision_.has_value(); }

  Observation Calibrate(const Eigen::VectorXd& sample);
  // Chooses p from the kept samples and clusters them (the end of Calibrate).
  Observation ChooseFromKept();
  Observation Cluster(const Eigen::VectorXd& sample);
  const Cell& CellOf(CellId id) const;
  std::size_t Rank(const Eigen::VectorXd& sample);
  std::size_t RankBounded(const Eigen::VectorXd& sample);
  void Reorder(const Eigen::VectorXd& sample, std::optional<std::uint32_t> inserted);
  std::uint32_t Insert(const Eigen::VectorXd& sample);
  void Boost(std::size_t ranked);
  void Adapt(const Eigen::VectorXd& sample, std::size_t ranked);
  void GrowTables(std::size_t ranks);
  void AddInDegree(Cell& cell);
  void RemoveInDegree(Cell& cell);
  bool Depart(std::uint32_t from, std::uint32_t to);
  void MarkCellsReaching(std::uint32_t target);
  std::size_t DeleteStranded(std::uint32_t winner, std::optional<std::uint32_t> inserted,
                             std::vector<CellId>* ids);
  void RemoveMarked(std::size_t marked, std::vector<CellId>* ids);
  std::size_t Evict(std::uint32_t winner, std::optional<std::uint32_t> inserted,
                    std::vector<CellId>* ids);
  void Use(std::uint32_t slot);

  std::optional<double> precision_;  // nullopt while "auto" is choosing it
  double precision2_ = 0.0;
  double scan_radius2_ = 0.0;
  std::size_t dimension_ = 0;
  std::vector<Cell> cells_;                            // by slot; compacted on deletion
  std::vector<Ordered> order_;                         // slots in the scan order
  std::unordered_map<CellId, std::uint32_t> slot_of_;  // id -> slot
  std::optional<std::uint32_t> winner_slot_;
  std::size_t zero_in_degree_ = 0;  // cells without an incoming edge
  // Whether every cell has a path to the winner. Observe keeps this true once
  // it holds, so the reverse search is needed only for an imported state.
  bool all_reach_winner_ = true;

  std::vector<double> rank_weight_;  // exp(-i / lambda) until it underflows
  std::vector<double> alpha_keep_;   // 1 - exp(-i / lambda) (1 - 2^(-1 / h_alpha))
  std::vector<double> boost_;        // exp(-i / (4 lambda)) until it underflows
  std::vector<Ranked> ranked_;
  // kPartial: the distance the samples have moved, sum |x_t - x_(t-1)|, rounded up; the last
  // sample, once one was clustered since the network was made or imported.
  double moved_ = 0.0;
  std::optional<Eigen::VectorXd> last_sample_;
  std::vector<Ranked> head_;            // kPartial: the scanned cells, in the scan order
  std::vector<double> nearest_;         // kPartial: a max-heap of the smallest distances scanned
  std::vector<Ordered> resorted_;       // kPartial: the scanned head with its new bounds
  std::vector<Ordered> merge_scratch_;  // SortByBound's buffer, kept: no allocation per sample
  // Stable sort of [first, last) by bound through merge_scratch_ (std::stable_sort
  // and std::inplace_merge would allocate a buffer on every call).
  void SortByBound(std::vector<Ordered>::iterator first, std::vector<Ordered>::iterator last);
  // Stable merge of the sorted runs [first, middle) and [middle, last).
  void MergeByBound(std::vector<Ordered>::iterator first, std::vector<Ordered>::iterator middle,
                    std::vector<Ordered>::iterator last);
  std::vector<std::uint8_t> marks_;
  std::vector<std::uint32_t> scratch_;
  std::vector<std::uint32_t> in_offsets_;
  std::vector<std::uint32_t> in_sources_;
};

}  // namespace ratem::clustering
