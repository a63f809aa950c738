#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <list>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <unordered_map>
#include <vector>

#include "clustering/clustering_options.h"
#include "clustering/network_base.h"
#include "clustering/observation.h"
#include "scan/descriptor_index.h"
#include "scan/geometry.h"
#include "scan/matcher.h"

namespace ratem::clustering {

// One cell of an exported place network: its keyframe, the scan that founded it.
struct PlaceCellState {
  CellId id = 0;
  std::vector<float> ranges;
  scan::Geometry geometry;
  std::uint64_t used = 0;  // the sample count when it last stopped winning (LRU order)
};

// One directed edge of an exported place network, with where the target's
// keyframe lies in the source's frame as the robot measured it when it
// last went from one to the other.
struct PlaceEdgeState {
  CellId from = 0;
  CellId to = 0;
  double weight = 0.0;
  scan::Pose2 relative;
};

// Everything a PlaceClustering needs to continue exactly where it was.
struct PlaceState {
  std::vector<PlaceCellState> cells;  // by id
  std::vector<PlaceEdgeState> edges;
  std::optional<CellId> winner;       // set exactly when there are cells
  std::optional<scan::Pose2> offset;  // the last sample's offset to the winner's keyframe
  std::vector<CellId> recent;         // the last winners before the current one, newest first
  scan::Pose2 step;                   // the sensor's motion between the last two aligned scans
  CellId next_id = 0;
  std::uint64_t removed = 0;
  std::uint64_t evicted = 0;
  std::uint64_t samples = 0;
  // The inlier floor clustering.match_inliers = "auto" chose; nullopt when
  // the options fix it, or before it was chosen (then there are no cells).
  std::optional<double> min_inliers;
};

// What the matches of a place network did, for the status.
struct PlaceCounters {
  std::uint64_t matches = 0;   // scan-to-keyframe alignments computed
  std::uint64_t tracked = 0;   // of them, around a prior (the current cell or a neighbour)
  std::uint64_t accepted = 0;  // passed every gate
  std::uint64_t refused_inliers = 0;
  std::uint64_t refused_free_space = 0;
  std::uint64_t refused_weak_axis = 0;
  std::uint64_t refused_ambiguous = 0;
  std::uint64_t refused_too_few = 0;
  std::uint64_t beyond_radius = 0;  // accepted, but farther than the place radius
  // Searches without continuity refused because the scan aligned to two
  // cells that the graph does not know to be neighbours.
  std::uint64_t refused_aliased = 0;

  std::uint64_t keyframes_prepared = 0;  // keyframe search structures built (cache misses)
  std::uint64_t joined_neighbour = 0;    // scans that changed cell to a neighbour in the graph
  std::uint64_t joined_search = 0;       // scans that joined a cell found without continuity
};

// Online clustering of range scans into places (docs/design.md, "Places"):
// a cell keeps the scan that founded it as its keyframe, and a scan's
// distance to a cell is the translation of the best rigid alignment of the
// scan to that keyframe (scan::Matcher), a refused match being no match. The
// scan stays in the current cell while it aligns to it within the place
// radius (tracked from the last offset); else it joins the nearest of the
// cells it aligns to within the radius: the current cell's neighbours in
// the graph (each placed by the relative pose its edge measured), then the
// recent winners and the cells whose descriptors are nearest
// (scan::DescriptorIndex); else it founds a cell. The paper's graph rules
// hold as in SensorClustering: on a change of cell the edge from the last
// to the new one is set to 1 and the others decay (12), cells that lose
// every input or their path to the current cell go (13) (14), and the cell
// budget evicts the cell that won least recently, with its keyframe, its
// cached search structures and its index entry. Keyframes do not move
// (averaging scans gains nothing for a registration distance), so the
// paper's adaptation (10) (11) has nothing to act on. Pure and deterministic.
// A scan kept while match_inliers = "auto" chooses the floor.
struct KeptScan {
  std::vector<float> ranges;
  scan::Geometry geometry;
};

class PlaceClustering : public NetworkBase<PlaceClustering, KeptScan> {
 public:
  // An empty network. Throws ratem::OptionsError if `options` is invalid.
  explicit PlaceClustering(const ClusteringOptions& options);

  // The network described by `state`. Throws OptionsError for invalid
  // options and std::invalid_argument if the state is inconsistent: a
  // keyframe whose geometry does not fit its ranges or has a non-finite
  // range, duplicate ids or ids >= next_id, edges naming unknown cells,
  // self or duplicate edges, weights outside (0, 1], a non-finite relative
  // pose, a winner that is missing or not a cell, a chosen inlier floor
  // outside [0, 1] or set while the options fix it, cells without one under
  // match_inliers = "auto".
  PlaceClustering(const ClusteringOptions& options, const PlaceState& state);

  // Clusters one scan of `ranges` with `geometry`. With match_inliers =
  // "auto", the first match_auto_scans scans only choose the inlier floor
  // (match_auto_factor times the median inlier share of consecutive scans'
  // matches) and are then clustered in order, as SensorClustering does with
  // precision "auto". Throws std::invalid_argument, leaving the network
  // unchanged, for a geometry problem (scan::GeometryProblem), a non-finite
  // range, or a geometry or beam count other than the network's.
  Observation Observe(const Eigen::VectorXd& ranges, const scan::Geometry& geometry);

  // FinishCalibration (NetworkBase): for a stream that ends while "auto"
  // still chooses the floor (it needs at least 3 scans).

  PlaceState ExportState() const;

  std::size_t cell_count() const { return cells_.size(); }
  // The inlier floor in use; nullopt while "auto" is still choosing it.
  std::optional<double> min_inliers() const;
  std::optional<CellId> winner() const { return winner_; }
  bool HasCell(CellId id) const { return cells_.contains(id); }
  const PlaceCounters& counters() const { return counters_; }
  // Keyframes whose search structures are cached now (at most match_cache).
  std::size_t cached_keyframes() const { return cache_.size(); }
  // Cells in the descriptor index (every cell, exactly).
  std::size_t indexed_keyframes() const { return index_.size(); }

 private:
  struct OutEdge {
    CellId to;
    double weight;
    scan::Pose2 relative;
  };
  struct Cell {
    std::vector<float> ranges;
    scan::Geometry geometry;
    scan::Descriptor descriptor{};
    std::vector<OutEdge> out;
    std::vector<CellId> in;  // sources of the edges into it
    std::uint64_t used = 0;
  };
  struct Prepared {
    scan::PreparedScan scan;
    scan::DistanceGrid grid;
    std::list<CellId>::iterator position;
  };
  struct Candidate {
    CellId id;
    scan::MatchResult match;
  };

  friend class NetworkBase<PlaceClustering, KeptScan>;
  static constexpr std::size_t kFewestToChoose = 3;
  bool Chosen() const { return min_inliers_.has_value(); }

  void Check(const Eigen::VectorXd& ranges, const scan::Geometry& geometry) const;
  Observation Calibrate(const Eigen::VectorXd& ranges, const scan::Geometry& geometry);
  Observation ChooseFromKept();
  Observation Cluster(const std::vector<float>& ranges, const scan::Geometry& geometry);
  const Prepared& PreparedOf(CellId id);
  scan::MatchResult MatchCell(CellId id, const std::optional<scan::Pose2>& prior);
  bool Accept(const scan::MatchResult& match);
  void Consider(CellId id, const scan::MatchResult& match, std::optional<Candidate>* best);

  CellId Insert(const std::vector<float>& ranges, const scan::Geometry& geometry);
  bool Depart(CellId from, CellId to, const scan::Pose2& relative);
  void RemoveEdge(CellId from, std::size_t index);
  std::size_t DeleteStranded(CellId winner, std::optional<CellId> inserted,
                             std::vector<CellId>* ids);
  std::size_t Evict(CellId winner, std::optional<CellId> inserted, std::vector<CellId>* ids);
  void Remove(const std::vector<CellId>& doomed, std::vector<CellId>* ids);
  void Use(CellId id);
  void Remember(CellId id);

  scan::Matcher matcher_;
  std::optional<double> min_inliers_;       // nullopt while "auto" is choosing it
  std::optional<scan::Geometry> geometry_;  // of the network's scans
  std::size_t beams_ = 0;
  std::map<CellId, Cell> cells_;
  std::optional<CellId> winner_;
  std::optional<scan::Pose2> offset_;
  scan::Pose2 step_;           // the sensor's motion between the last two aligned scans
  std::deque<CellId> recent_;  // the last winners before the current one, newest first
  scan::DescriptorIndex index_;
  std::unordered_map<CellId, Prepared> cache_;
  std::list<CellId> cache_order_;  // most recently used first
  scan::PreparedScan scan_;        // the current sample, prepared
  PlaceCounters counters_;
  // Scratch of one scan, kept: no allocation per scan once they have grown.
  std::vector<CellId> candidates_;
  std::vector<CellId> nearest_;
  std::vector<std::pair<CellId, scan::Pose2>> near_cells_;
  std::vector<CellId> seen_;
  std::vector<CellId> accepted_;
};

}  // namespace ratem::clustering
