#include "clustering/place_clustering.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <stdexcept>
#include <string>
#include <utility>

namespace ratem::clustering {
namespace {

// Recent winners tried as candidates, besides the graph and the index.
constexpr std::size_t kRecent = 3;
// Cells tried around the current one: this many edges away, at most this many.
constexpr int kNeighbourDepth = 2;
constexpr std::size_t kMaxNeighbours = 16;

// The share of the smoothed step that each new step leaves.
constexpr double kStepKeep = 0.7;

// The counter of each scan::Refusal, in the enum's order (kNone: accepted).
constexpr std::uint64_t PlaceCounters::*kRefusalCounter[] = {
    &PlaceCounters::accepted,          &PlaceCounters::refused_too_few,
    &PlaceCounters::refused_inliers,   &PlaceCounters::refused_free_space,
    &PlaceCounters::refused_weak_axis, &PlaceCounters::refused_ambiguous,
};
static_assert(std::size(kRefusalCounter) ==
              static_cast<std::size_t>(scan::Refusal::kAmbiguous) + 1);

std::invalid_argument StateError(const std::string& problem) {
  return std::invalid_argument("PlaceState: " + problem);
}

std::string Id(CellId id) {
  return std::to_string(id);
}

scan::MatchOptions MatchOptionsOf(const ClusteringOptions& o) {
  scan::MatchOptions m;
  m.window_m = o.match_window_m;
  m.window_deg = o.match_window_deg;
  m.min_inliers = o.match_inliers;
  m.min_free_space = o.match_free_space;
  m.max_ambiguity = o.match_ambiguity;
  return m;
}

// a after b: a point in b's frame taken into a's frame's parent.
scan::Pose2 Compose(const scan::Pose2& a, const scan::Pose2& b) {
  const double c = std::cos(a.theta), s = std::sin(a.theta);
  return scan::Pose2{a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y,
                     std::remainder(a.theta + b.theta, 2.0 * M_PI)};
}

bool Finite(const scan::Pose2& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta);
}

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

}  // namespace

PlaceClustering::PlaceClustering(const ClusteringOptions& options)
    : NetworkBase(options), matcher_(MatchOptionsOf(options)) {
  Validate(options_);
  if (!options_.match_inliers_auto)
    min_inliers_ = options_.match_inliers;
}

PlaceClustering::PlaceClustering(const ClusteringOptions& options, const PlaceState& state)
    : PlaceClustering(options) {
  if (state.min_inliers) {
    if (!options_.match_inliers_auto)
      throw StateError(
          "a chosen inlier floor, but clustering.match_inliers is fixed by the options");
    if (!(*state.min_inliers >= 0.0 && *state.min_inliers <= 1.0))
      throw StateError("chosen inlier floor " + std::to_string(*state.min_inliers) +
                       " is not in [0, 1]");
    min_inliers_ = state.min_inliers;
    matcher_.set_min_inliers(*min_inliers_);
  } else if (options_.match_inliers_auto && !state.cells.empty()) {
    throw StateError("cells, but clustering.match_inliers = \"auto\" has not chosen the floor");
  }
  for (const PlaceCellState& cell : state.cells) {
    const std::string name = "cell " + Id(cell.id);
    if (const auto problem = scan::GeometryProblem(cell.geometry, cell.ranges.size()))
      throw StateError(name + ": " + *problem);
    if (!std::all_of(cell.ranges.begin(), cell.ranges.end(),
                     [](float r) { return std::isfinite(r); }))
      throw StateError(name + " has a non-finite range");
    if (geometry_ &&
        (!scan::SameGeometry(cell.geometry, *geometry_) || cell.ranges.size() != beams_))
      throw StateError(name + " has another beam geometry than cell " + Id(state.cells.front().id));
    if (cell.id >= state.next_id)
      throw StateError("cell id " + Id(cell.id) + " is not below next_id " + Id(state.next_id));
    Cell c;
    c.ranges = cell.ranges;
    c.geometry = cell.geometry;
    c.used = cell.used;
    scan_.Prepare(c.ranges.data(), c.ranges.size(), c.geometry);
    c.descriptor = scan_.descriptor();
    if (!cells_.emplace(cell.id, std::move(c)).second)
      throw StateError("cell id " + Id(cell.id) + " appears twice");
    geometry_ = cell.geometry;
    beams_ = cell.ranges.size();
  }
  for (const PlaceEdgeState& edge : state.edges) {
    const std::string name = "edge " + Id(edge.from) + " -> " + Id(edge.to);
    const auto from = cells_.find(edge.from);
    const auto to = cells_.find(edge.to);
    if (from == cells_.end() || to == cells_.end())
      throw StateError(name + " names a cell that does not exist");
    if (edge.from == edge.to)
      throw StateError(name + " is a self edge");
    if (!(edge.weight > 0.0 && edge.weight <= 1.0))
      throw StateError(name + " has weight " + std::to_string(edge.weight) + " outside (0, 1]");
    if (!Finite(edge.relative))
      throw StateError(name + " has a non-finite relative pose");
    std::vector<OutEdge>& out = from->second.out;
    if (std::any_of(out.begin(), out.end(), [&](const OutEdge& e) { return e.to == edge.to; }))
      throw StateError(name + " appears twice");
    out.push_back(OutEdge{edge.to, edge.weight, edge.relative});
    to->second.in.push_back(edge.from);
    ++edge_count_;
  }
  if (cells_.empty() && state.winner)
    throw StateError("winner " + Id(*state.winner) + " is set but there are no cells");
  if (!cells_.empty()) {
    if (!state.winner)
      throw StateError("there are cells but no winner");
    if (!cells_.contains(*state.winner))
      throw StateError("winner " + Id(*state.winner) + " is not a cell");
    winner_ = state.winner;
  }
  if (state.offset) {
    if (!winner_)
      throw StateError("an offset but no winner");
    if (!Finite(*state.offset))
      throw StateError("the offset is not finite");
    offset_ = state.offset;
  }
  if (!Finite(state.step))
    throw StateError("the step is not finite");
  step_ = state.step;
  for (const CellId id : state.recent) {
    if (!cells_.contains(id) || id == winner_ ||
        std::find(recent_.begin(), recent_.end(), id) != recent_.end() || recent_.size() >= kRecent)
      throw StateError("recent winner " + Id(id) + " is not a cell, is the winner or repeats");
    recent_.push_back(id);
  }
  ImportCounts(state);
  for (const auto& [id, cell] : cells_) {
    lru_.emplace(cell.used, id);
    index_.Add(id, cell.descriptor);
  }
}

std::optional<double> PlaceClustering::min_inliers() const {
  return min_inliers_;
}

void PlaceClustering::Check(const Eigen::VectorXd& ranges, const scan::Geometry& geometry) const {
  const auto n = static_cast<std::size_t>(ranges.size());
  if (const auto problem = scan::GeometryProblem(geometry, n))
    throw std::invalid_argument("PlaceClustering: " + *problem);
  if (!ranges.allFinite())
    throw std::invalid_argument("PlaceClustering: the scan has a non-finite range");
  const bool kept = !calibration_.empty();
  const std::size_t beams = kept ? calibration_.front().ranges.size() : beams_;
  const std::optional<scan::Geometry> known =
      kept ? std::optional<scan::Geometry>(calibration_.front().geometry) : geometry_;
  if (known && (beams != n || !scan::SameGeometry(geometry, *known))) {
    throw std::invalid_argument("PlaceClustering: a scan of " + std::to_string(n) + " beams (" +
                                scan::Describe(geometry) + "), the network's have " +
                                std::to_string(beams) + " (" + scan::Describe(*known) + ")");
  }
}

Observation PlaceClustering::Observe(const Eigen::VectorXd& ranges,
                                     const scan::Geometry& geometry) {
  Check(ranges, geometry);
  if (!min_inliers_)
    return Calibrate(ranges, geometry);
  std::vector<float> values(static_cast<std::size_t>(ranges.size()));
  for (Eigen::Index i = 0; i < ranges.size(); ++i)
    values[static_cast<std::size_t>(i)] = static_cast<float>(ranges[i]);
  return Cluster(values, geometry);
}

Observation PlaceClustering::Calibrate(const Eigen::VectorXd& ranges,
                                       const scan::Geometry& geometry) {
  KeptScan kept;
  kept.geometry = geometry;
  kept.ranges.resize(static_cast<std::size_t>(ranges.size()));
  for (Eigen::Index i = 0; i < ranges.size(); ++i)
    kept.ranges[static_cast<std::size_t>(i)] = static_cast<float>(ranges[i]);
  return KeepToCalibrate(std::move(kept), options_.match_auto_scans);
}

Observation PlaceClustering::ChooseFromKept() {
  // The inlier share of each kept scan's match to the one before it.
  std::vector<double> shares;
  scan::PreparedScan previous;
  scan::DistanceGrid grid;
  scan::Matcher matcher(MatchOptionsOf(options_));
  for (std::size_t i = 0; i < calibration_.size(); ++i) {
    const KeptScan& k = calibration_[i];
    scan_.Prepare(k.ranges.data(), k.ranges.size(), k.geometry);
    if (i > 0) {
      const scan::MatchResult r = matcher.Match(scan_, previous, grid, std::nullopt);
      if (r.refusal != scan::Refusal::kTooFew)
        shares.push_back(r.inliers);
    }
    std::swap(previous, scan_);
    grid.Build(previous);
  }
  if (shares.size() < 2) {
    // Nothing to align yet (a blind or empty scene): keep the newer half.
    calibration_.erase(calibration_.begin(),
                       calibration_.begin() + static_cast<std::ptrdiff_t>(calibration_.size() / 2));
    return Calibrating();
  }
  min_inliers_ = options_.match_auto_factor * Median(shares);
  matcher_.set_min_inliers(*min_inliers_);
  return ReplayCalibration([this](const KeptScan& k) { return Cluster(k.ranges, k.geometry); });
}

const PlaceClustering::Prepared& PlaceClustering::PreparedOf(CellId id) {
  const auto hit = cache_.find(id);
  if (hit != cache_.end()) {
    cache_order_.splice(cache_order_.begin(), cache_order_, hit->second.position);
    return hit->second;
  }
  if (cache_.size() >= static_cast<std::size_t>(options_.match_cache)) {
    cache_.erase(cache_order_.back());
    cache_order_.pop_back();
  }
  cache_order_.push_front(id);
  Prepared& p = cache_[id];
  const Cell& cell = cells_.at(id);
  p.scan.Prepare(cell.ranges.data(), cell.ranges.size(), cell.geometry);
  p.grid.Build(p.scan);
  p.position = cache_order_.begin();
  ++counters_.keyframes_prepared;
  return p;
}

scan::MatchResult PlaceClustering::MatchCell(CellId id, const std::optional<scan::Pose2>& prior) {
  const Prepared& key = PreparedOf(id);
  const scan::MatchResult r = matcher_.Match(scan_, key.scan, key.grid, prior);
  ++counters_.matches;
  counters_.tracked += prior ? 1 : 0;
  ++(counters_.*kRefusalCounter[static_cast<std::size_t>(r.refusal)]);
  return r;
}

bool PlaceClustering::Accept(const scan::MatchResult& match) {
  if (!match.accepted())
    return false;
  if (match.distance() > options_.place_radius_m) {
    ++counters_.beyond_radius;
    return false;
  }
  return true;
}

void PlaceClustering::Consider(CellId id, const scan::MatchResult& match,
                               std::optional<Candidate>* best) {
  if (!Accept(match))
    return;

  const double d = match.distance();
  if (!*best || d < (*best)->match.distance() ||
      (d == (*best)->match.distance() && id < (*best)->id))
    *best = Candidate{id, match};
}

Observation PlaceClustering::Cluster(const std::vector<float>& ranges,
                                     const scan::Geometry& geometry) {
  ++samples_;
  scan_.Prepare(ranges.data(), ranges.size(), geometry);
  Observation observation;
  const std::uint64_t matches_before = counters_.matches;
  std::optional<Candidate> chosen;
  // Where this scan lies in the current cell's frame, for the edges' poses:
  // this scan's match when it aligned, else the last scan's.
  // The prediction: the last offset moved by the last step. It is trusted
  // (a tracked match around it, without the ambiguity and weak-axis gates)
  // only while the stream is dense: the last step within half the tracked
  // window. A sparse stream is matched with the whole window and every gate.
  std::optional<scan::Pose2> exit;
  if (offset_)
    exit = Compose(*offset_, step_);
  const bool dense = std::hypot(step_.x, step_.y) <= 0.5 * scan::kTrackWindowM &&
                     std::abs(step_.theta) <= scan::kTrackWindowDeg * M_PI / 180.0;
  const std::optional<scan::Pose2> prior = dense ? exit : std::nullopt;
  if (winner_ && exit) {
    const scan::MatchResult tracked = MatchCell(*winner_, prior);
    if (tracked.accepted()) {
      // The step, smoothed: one jumpy match neither flips the stream to
      // sparse nor throws the next prediction off.
      const scan::Pose2 step = Compose(scan::Inverse(*offset_), tracked.offset);
      step_ = scan::Pose2{kStepKeep * step_.x + (1.0 - kStepKeep) * step.x,
                          kStepKeep * step_.y + (1.0 - kStepKeep) * step.y,
                          kStepKeep * step_.theta + (1.0 - kStepKeep) * step.theta};
      exit = tracked.offset;
    }
    if (Accept(tracked))
      chosen = Candidate{*winner_, tracked};
  }
  // Leaving the current cell, or more than halfway to its radius: the cells
  // near it in the graph (kNeighbourDepth edges away, either way), each where
  // the edges' relative poses place it, while that is within the window.
  const bool far = !chosen || chosen->match.distance() > 0.5 * options_.place_radius_m;
  if (winner_ && exit && far) {
    std::optional<Candidate> neighbour;
    // (cell, its keyframe in the current cell's frame), breadth first.
    std::vector<std::pair<CellId, scan::Pose2>>& near = near_cells_;
    near.assign(1, {*winner_, scan::Pose2{}});
    std::size_t begin = 0;
    for (int depth = 0; depth < kNeighbourDepth; ++depth) {
      const std::size_t end = near.size();
      for (std::size_t k = begin; k < end && near.size() < kMaxNeighbours + 1; ++k) {
        const CellId id = near[k].first;
        const scan::Pose2 placed = near[k].second;
        const auto add = [&](CellId other, const scan::Pose2& pose) {
          if (near.size() < kMaxNeighbours + 1 &&
              std::none_of(near.begin(), near.end(),
                           [&](const auto& n) { return n.first == other; }))
            near.emplace_back(other, pose);
        };
        const Cell& cell = cells_.at(id);
        for (const OutEdge& edge : cell.out)
          add(edge.to, Compose(placed, edge.relative));
        for (const CellId source : cell.in) {
          const auto& out = cells_.at(source).out;
          const auto edge =
              std::find_if(out.begin(), out.end(), [&](const OutEdge& e) { return e.to == id; });
          if (edge != out.end())
            add(source, Compose(placed, scan::Inverse(edge->relative)));
        }
      }
      begin = end;
    }
    for (std::size_t k = 1; k < near.size(); ++k) {
      const auto& [id, placed] = near[k];
      const scan::Pose2 there = Compose(scan::Inverse(placed), *exit);
      if (std::hypot(there.x, there.y) > options_.match_window_m)
        continue;
      Consider(id, MatchCell(id, dense ? std::optional(there) : std::nullopt), &neighbour);
    }
    // The paper's hysteresis: another cell takes over only when closer than
    // clustering.hysteresis times the current one.
    if (neighbour &&
        (!chosen || neighbour->match.distance() < options_.hysteresis * chosen->match.distance())) {
      chosen = neighbour;
      ++counters_.joined_neighbour;
    }
  }
  if (!chosen && !cells_.empty()) {
    // No continuity: the recent winners and the index's nearest, every gate.
    candidates_.clear();
    if (winner_)
      candidates_.push_back(*winner_);
    candidates_.insert(candidates_.end(), recent_.begin(), recent_.end());
    index_.Nearest(scan_.descriptor(), static_cast<std::size_t>(options_.match_candidates),
                   &nearest_);
    candidates_.insert(candidates_.end(), nearest_.begin(), nearest_.end());
    std::vector<CellId>& seen = seen_;
    std::vector<CellId>& accepted = accepted_;
    seen.clear();
    accepted.clear();
    for (const CellId id : candidates_) {
      if (std::find(seen.begin(), seen.end(), id) != seen.end())
        continue;
      seen.push_back(id);
      const scan::MatchResult r = MatchCell(id, std::nullopt);
      if (Accept(r))
        accepted.push_back(id);
      Consider(id, r, &chosen);
    }
    // Refuse rather than guess: a scan that aligns to two cells the graph
    // does not know to be neighbours could be in either place.
    if (chosen) {
      const Cell& best = cells_.at(chosen->id);
      for (const CellId id : accepted) {
        const bool adjacent = id == chosen->id ||
                              std::find(best.in.begin(), best.in.end(), id) != best.in.end() ||
                              std::any_of(best.out.begin(), best.out.end(),
                                          [&](const OutEdge& e) { return e.to == id; });
        if (!adjacent) {
          chosen.reset();
          ++counters_.refused_aliased;
          break;
        }
      }
    }
    counters_.joined_search += chosen ? 1 : 0;
  }
  std::optional<CellId> inserted;
  CellId winner = 0;
  scan::Pose2 offset;
  double quality = 1.0;
  if (chosen) {
    winner = chosen->id;
    offset = chosen->match.offset;
    quality = chosen->match.inliers;
  } else {
    inserted = Insert(ranges, geometry);
    winner = *inserted;
  }
  bool removed = false;
  if (winner_ != winner) {
    observation.event = winner;
    if (winner_) {
      // The new keyframe in the old one's frame: exit = relative * offset.
      const scan::Pose2 relative = exit ? Compose(*exit, scan::Inverse(offset)) : scan::Pose2{};
      removed = Depart(*winner_, winner, relative);
      Remember(*winner_);
    }
    winner_ = winner;
  }
  offset_ = offset;
  if (inserted && cells_.size() > static_cast<std::size_t>(options_.max_cells)) {
    observation.deleted += Evict(winner, inserted, &observation.deleted_ids);
    removed = true;
  }
  while (removed) {
    const std::size_t n = DeleteStranded(winner, inserted, &observation.deleted_ids);
    observation.deleted += n;
    removed = n > 0;
  }
  observation.winner = winner;
  observation.inserted = inserted.has_value();
  observation.scanned = static_cast<std::size_t>(counters_.matches - matches_before);
  observation.alignment = Alignment{offset.x, offset.y, offset.theta, quality};
  return observation;
}

void PlaceClustering::Remember(CellId id) {
  std::erase(recent_, id);
  recent_.push_front(id);
  if (recent_.size() > kRecent)
    recent_.pop_back();
}

CellId PlaceClustering::Insert(const std::vector<float>& ranges, const scan::Geometry& geometry) {
  const CellId id = next_id_++;
  Cell cell;
  cell.ranges = ranges;
  cell.geometry = geometry;
  cell.descriptor = scan_.descriptor();
  cell.used = samples_;
  cells_.emplace(id, std::move(cell));
  lru_.emplace(samples_, id);
  index_.Add(id, scan_.descriptor());
  geometry_ = geometry;
  beams_ = ranges.size();
  return id;
}

void PlaceClustering::Use(CellId id) {
  Cell& cell = cells_.at(id);
  lru_.erase({cell.used, id});
  cell.used = samples_;
  lru_.emplace(cell.used, id);
}

void PlaceClustering::RemoveEdge(CellId from, std::size_t index) {
  std::vector<OutEdge>& out = cells_.at(from).out;
  std::erase(cells_.at(out[index].to).in, from);
  out.erase(out.begin() + static_cast<std::ptrdiff_t>(index));
  --edge_count_;
}

bool PlaceClustering::Depart(CellId from, CellId to, const scan::Pose2& relative) {
  Use(from);
  std::vector<OutEdge>& out = cells_.at(from).out;
  const auto taken =
      std::find_if(out.begin(), out.end(), [&](const OutEdge& e) { return e.to == to; });
  if (taken == out.end()) {
    out.push_back(OutEdge{to, 1.0, relative});
    cells_.at(to).in.push_back(from);
    ++edge_count_;
  } else {
    taken->weight = 1.0;
    taken->relative = relative;
  }
  const double factor = std::exp2(-1.0 / (options_.h_edge * static_cast<double>(out.size())));
  bool removed = false;
  for (std::size_t i = out.size(); i-- > 0;) {
    if (out[i].to == to)
      continue;
    out[i].weight *= factor;
    if (out[i].weight < options_.t_edge) {
      RemoveEdge(from, i);
      removed = true;
    }
  }
  return removed;
}

std::size_t PlaceClustering::DeleteStranded(CellId winner, std::optional<CellId> inserted,
                                            std::vector<CellId>* ids) {
  // Cells that reach the winner: a reverse search over the edges into it.
  std::unordered_map<CellId, bool> reaches;
  std::vector<CellId> stack{winner};
  reaches[winner] = true;
  while (!stack.empty()) {
    const CellId cell = stack.back();
    stack.pop_back();
    for (const CellId source : cells_.at(cell).in) {
      if (!reaches[source]) {
        reaches[source] = true;
        stack.push_back(source);
      }
    }
  }
  std::vector<CellId> doomed;
  for (const auto& [id, cell] : cells_) {
    if (id == winner || inserted == id)
      continue;
    if (cell.in.empty() || !reaches[id])
      doomed.push_back(id);
  }
  Remove(doomed, ids);
  return doomed.size();
}

std::size_t PlaceClustering::Evict(CellId winner, std::optional<CellId> inserted,
                                   std::vector<CellId>* ids) {
  const std::size_t excess = cells_.size() - static_cast<std::size_t>(options_.max_cells);
  std::vector<CellId> doomed;
  for (auto it = lru_.begin(); it != lru_.end() && doomed.size() < excess; ++it) {
    if (it->second == winner || inserted == it->second)
      continue;
    doomed.push_back(it->second);
  }
  std::sort(doomed.begin(), doomed.end());
  Remove(doomed, ids);
  evicted_ += doomed.size();
  return doomed.size();
}

void PlaceClustering::Remove(const std::vector<CellId>& doomed, std::vector<CellId>* ids) {
  for (const CellId id : doomed) {
    Cell& cell = cells_.at(id);
    while (!cell.out.empty())
      RemoveEdge(id, cell.out.size() - 1);
    for (const CellId source : std::vector<CellId>(cell.in)) {
      std::vector<OutEdge>& out = cells_.at(source).out;
      for (std::size_t i = 0; i < out.size(); ++i) {
        if (out[i].to == id) {
          RemoveEdge(source, i);
          break;
        }
      }
    }
    lru_.erase({cell.used, id});
    index_.Remove(id);
    const auto cached = cache_.find(id);
    if (cached != cache_.end()) {
      cache_order_.erase(cached->second.position);
      cache_.erase(cached);
    }
    std::erase(recent_, id);
    cells_.erase(id);
    ids->push_back(id);
    ++removed_;
  }
}

PlaceState PlaceClustering::ExportState() const {
  PlaceState state;
  for (const auto& [id, cell] : cells_) {
    state.cells.push_back(PlaceCellState{id, cell.ranges, cell.geometry, cell.used});
    for (const OutEdge& e : cell.out)
      state.edges.push_back(PlaceEdgeState{id, e.to, e.weight, e.relative});
  }
  state.winner = winner_;
  state.offset = offset_;
  state.recent.assign(recent_.begin(), recent_.end());
  state.step = step_;
  ExportCounts(state);
  if (options_.match_inliers_auto)
    state.min_inliers = min_inliers_;
  return state;
}

}  // namespace ratem::clustering
