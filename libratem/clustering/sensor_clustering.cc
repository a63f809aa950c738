#include "clustering/sensor_clustering.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include "clustering/front_end.h"

namespace ratem::clustering {
namespace {

std::invalid_argument StateError(const std::string& problem) {
  return std::invalid_argument("ClusteringState: " + problem);
}

std::string Id(CellId id) {
  return std::to_string(id);
}

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// kPartial: the relative error allowed for a computed distance or bound (a
// squared norm of n terms is within n * 2^-53 of its value; this covers n up
// to 10^6, and the rounding of the bounds).
constexpr double kSlack = 1e-9;

// kPartial: once the samples have moved this many precisions, the bounds are
// taken relative to the current position again, so that they stay small
// numbers whose rounding errors stay far below kSlack.
constexpr double kRebase = 1024.0;

// The order of ranks: closer first, then earlier in the scan order.
constexpr auto kCloser = [](const auto& a, const auto& b) {
  return a.distance2 < b.distance2 || (a.distance2 == b.distance2 && a.position < b.position);
};

}  // namespace

SensorClustering::SensorClustering(const ClusteringOptions& options) : NetworkBase(options) {
  Validate(options_);
  if (!options_.precision_auto)
    SetPrecision(options_.precision);
}

void SensorClustering::SetPrecision(double precision) {
  precision_ = precision;
  precision2_ = precision * precision;
  const double radius = precision * options_.epsilon;
  scan_radius2_ = radius * radius;
}

SensorClustering::SensorClustering(const ClusteringOptions& options, const ClusteringState& state)
    : SensorClustering(options) {
  const std::size_t n = state.cells.size();
  if (state.precision) {
    if (!options_.precision_auto) {
      throw StateError("a chosen precision, but clustering.precision is fixed by the options");
    }
    if (!(std::isfinite(*state.precision) && *state.precision > 0.0)) {
      throw StateError("chosen precision " + std::to_string(*state.precision) +
                       " is not a finite number > 0");
    }
    SetPrecision(*state.precision);
  } else if (options_.precision_auto && n > 0) {
    throw StateError("cells, but clustering.precision = \"auto\" has not chosen p");
  }
  if (n > 0 && state.cells.front().representative.size() == 0) {
    throw StateError("cell " + Id(state.cells.front().id) + " has dimension 0");
  }
  const std::size_t dimension = n > 0 ? state.cells.front().representative.size() : 0;
  cells_.reserve(n);
  order_.reserve(n);
  for (const CellState& cell : state.cells) {
    if (static_cast<std::size_t>(cell.representative.size()) != dimension) {
      throw StateError("cell " + Id(cell.id) + " has dimension " +
                       std::to_string(cell.representative.size()) + ", cell " +
                       Id(state.cells.front().id) + " has " + std::to_string(dimension));
    }
    if (!cell.representative.allFinite()) {
      throw StateError("cell " + Id(cell.id) + " has a non-finite representative");
    }
    if (!(cell.alpha >= 0.0 && cell.alpha <= 1.0)) {
      throw StateError("cell " + Id(cell.id) + " has alpha " + std::to_string(cell.alpha) +
                       " outside [0, 1]");
    }
    if (cell.id >= state.next_id) {
      throw StateError("cell id " + Id(cell.id) + " is not below next_id " + Id(state.next_id));
    }
    const auto slot = static_cast<std::uint32_t>(cells_.size());
    if (!slot_of_.emplace(cell.id, slot).second) {
      throw StateError("cell id " + Id(cell.id) + " appears twice");
    }
    cells_.push_back(Cell{cell.id, cell.representative, cell.alpha, 0, {}, cell.used});
    lru_.emplace(cell.used, cell.id);
    // No bound is known until the first sample has measured every cell.
    order_.push_back(Ordered{-kInfinity, slot});
  }
  for (const EdgeState& edge : state.edges) {
    const std::string name = "edge " + Id(edge.from) + " -> " + Id(edge.to);
    const auto from = slot_of_.find(edge.from);
    const auto to = slot_of_.find(edge.to);
    if (from == slot_of_.end() || to == slot_of_.end()) {
      throw StateError(name + " names a cell that does not exist");
    }
    if (edge.from == edge.to) {
      throw StateError(name + " is a self edge");
    }
    if (!(edge.weight > 0.0 && edge.weight <= 1.0)) {
      throw StateError(name + " has weight " + std::to_string(edge.weight) + " outside (0, 1]");
    }
    std::vector<OutEdge>& out = cells_[from->second].out;
    if (std::any_of(out.begin(), out.end(), [&](const OutEdge& e) { return e.to == edge.to; })) {
      throw StateError(name + " appears twice");
    }
    out.push_back(OutEdge{edge.to, edge.weight});
    ++cells_[to->second].in_degree;
  }
  if (n == 0 && state.winner) {
    throw StateError("winner " + Id(*state.winner) + " is set but there are no cells");
  }
  if (n > 0) {
    if (!state.winner) {
      throw StateError("there are cells but no winner");
    }
    const auto winner = slot_of_.find(*state.winner);
    if (winner == slot_of_.end()) {
      throw StateError("winner " + Id(*state.winner) + " is not a cell");
    }
    winner_slot_ = winner->second;
  }
  dimension_ = dimension;
  ImportCounts(state);
  edge_count_ = state.edges.size();
  zero_in_degree_ = static_cast<std::size_t>(
      std::count_if(cells_.begin(), cells_.end(), [](const Cell& c) { return c.in_degree == 0; }));
  if (winner_slot_) {
    MarkCellsReaching(*winner_slot_);
    all_reach_winner_ = std::all_of(marks_.begin(), marks_.end(), [](std::uint8_t m) { return m; });
  }
}

Observation SensorClustering::Observe(const Eigen::VectorXd& sample) {
  if (!precision_)
    return Calibrate(sample);
  return Cluster(sample);
}

Observation SensorClustering::Calibrate(const Eigen::VectorXd& sample) {
  CheckSample(sample);
  return KeepToCalibrate(sample, options_.auto_samples);
}

Observation SensorClustering::ChooseFromKept() {
  const std::optional<double> chosen = ChoosePrecision(calibration_, options_.auto_factor);
  if (!chosen) {
    // Every sample so far is the same: nothing tells a scale yet.
    calibration_.erase(calibration_.begin(), calibration_.end() - 1);
    return Calibrating();
  }
  SetPrecision(*chosen);
  return ReplayCalibration([this](const Eigen::VectorXd& sample) { return Cluster(sample); });
}

Observation SensorClustering::Cluster(const Eigen::VectorXd& sample) {
  CheckSample(sample);
  ++samples_;
  Observation observation;
  observation.scanned = Rank(sample);
  std::optional<std::uint32_t> inserted;
  if (ranked_.empty() || ranked_.front().distance2 > precision2_) {
    inserted = Insert(sample);
    Boost(ranked_.size());
  } else {
    Adapt(sample, ranked_.size());
  }
  Reorder(sample, inserted);
  std::uint32_t winner = inserted ? *inserted : ranked_.front().slot;
  if (!inserted && winner_slot_ && winner != *winner_slot_ && options_.hysteresis < 1.0) {
    const double closest2 = (cells_[winner].representative - sample).squaredNorm();
    const double previous2 = (cells_[*winner_slot_].representative - sample).squaredNorm();
    if (closest2 > options_.hysteresis * options_.hysteresis * previous2)
      winner = *winner_slot_;
  }
  bool removed = false;
  if (winner_slot_ != winner) {
    observation.event = cells_[winner].id;
    if (winner_slot_) {
      removed = Depart(*winner_slot_, winner);
    }
    winner_slot_ = winner;
  }
  const std::optional<CellId> inserted_id =
      inserted ? std::optional<CellId>(cells_[*inserted].id) : std::nullopt;
  const auto inserted_slot = [&]() -> std::optional<std::uint32_t> {
    if (!inserted_id)
      return std::nullopt;
    return slot_of_.at(*inserted_id);
  };
  if (inserted && cells_.size() > static_cast<std::size_t>(options_.max_cells)) {
    observation.deleted += Evict(*winner_slot_, inserted_slot(), &observation.deleted_ids);
    removed = true;
  }
  // Deleting cells can leave others without input or without a path to the
  // winner (13), (14): repeat until nothing more is stranded.
  while (removed) {
    const std::size_t n = DeleteStranded(*winner_slot_, inserted_slot(), &observation.deleted_ids);
    observation.deleted += n;
    removed = n > 0;
  }
  observation.winner = cells_[*winner_slot_].id;
  observation.inserted = inserted.has_value();
  return observation;
}

std::optional<CellId> SensorClustering::NearestExact(const Eigen::VectorXd& sample) const {
  CheckSample(sample);
  std::optional<std::uint32_t> best;
  double best_distance2 = 0.0;
  for (const Ordered& ordered : order_) {
    const double distance2 = (cells_[ordered.slot].representative - sample).squaredNorm();
    if (!best || distance2 < best_distance2) {
      best = ordered.slot;
      best_distance2 = distance2;
    }
  }
  if (!best) {
    return std::nullopt;
  }
  return cells_[*best].id;
}

ClusteringState SensorClustering::ExportState() const {
  ClusteringState state;
  state.cells.reserve(cells_.size());
  state.edges.reserve(edge_count_);
  std::vector<std::pair<double, std::uint32_t>> order;
  order.reserve(order_.size());
  if (options_.search == Search::kPartial && last_sample_) {
    // The scan order depends on the history of the bounds, which is not part
    // of the state: export an order that only depends on the network.
    for (const Ordered& ordered : order_) {
      order.emplace_back((cells_[ordered.slot].representative - *last_sample_).squaredNorm(),
                         ordered.slot);
    }
    std::sort(order.begin(), order.end(), [&](const auto& a, const auto& b) {
      return a.first < b.first || (a.first == b.first && cells_[a.second].id < cells_[b.second].id);
    });
  } else {
    for (const Ordered& ordered : order_)
      order.emplace_back(0.0, ordered.slot);
  }
  for (const auto& [distance2, slot] : order) {
    const Cell& cell = cells_[slot];
    state.cells.push_back(CellState{cell.id, cell.representative, cell.alpha, cell.used});
    for (const OutEdge& edge : cell.out) {
      state.edges.push_back(EdgeState{cell.id, edge.to, edge.weight});
    }
  }
  state.winner = winner();
  ExportCounts(state);
  if (options_.precision_auto)
    state.precision = precision_;
  return state;
}

std::optional<double> SensorClustering::precision() const {
  return precision_;
}

std::optional<CellId> SensorClustering::winner() const {
  if (!winner_slot_) {
    return std::nullopt;
  }
  return cells_[*winner_slot_].id;
}

const Eigen::VectorXd& SensorClustering::representative(CellId id) const {
  return CellOf(id).representative;
}

double SensorClustering::alpha(CellId id) const {
  return CellOf(id).alpha;
}

std::optional<double> SensorClustering::edge_weight(CellId from, CellId to) const {
  const auto slot = slot_of_.find(from);
  if (slot == slot_of_.end()) {
    return std::nullopt;
  }
  for (const OutEdge& edge : cells_[slot->second].out) {
    if (edge.to == to) {
      return edge.weight;
    }
  }
  return std::nullopt;
}

void SensorClustering::CheckSample(const Eigen::VectorXd& sample) const {
  if (sample.size() == 0) {
    throw std::invalid_argument("SensorClustering: the sample is empty");
  }
  // While "auto" chooses p there are no cells yet: the kept samples set it.
  const std::size_t dimension =
      dimension_ != 0 || calibration_.empty() ? dimension_ : calibration_.front().size();
  if (dimension != 0 && static_cast<std::size_t>(sample.size()) != dimension) {
    throw std::invalid_argument("SensorClustering: the sample has dimension " +
                                std::to_string(sample.size()) + ", the network has " +
                                std::to_string(dimension));
  }
  if (!sample.allFinite()) {
    throw std::invalid_argument("SensorClustering: the sample has a non-finite value");
  }
}

const SensorClustering::Cell& SensorClustering::CellOf(CellId id) const {
  const auto slot = slot_of_.find(id);
  if (slot == slot_of_.end()) {
    throw std::out_of_range("SensorClustering: no cell with id " + Id(id));
  }
  return cells_[slot->second];
}

std::size_t SensorClustering::Rank(const Eigen::VectorXd& sample) {
  if (options_.search == Search::kPartial)
    return RankBounded(sample);
  ranked_.clear();
  const auto n = static_cast<std::uint32_t>(order_.size());
  for (std::uint32_t position = 0; position < n; ++position) {
    const std::uint32_t slot = order_[position].slot;
    const double distance2 = (cells_[slot].representative - sample).squaredNorm();
    ranked_.push_back(Ranked{distance2, slot, position});
  }
  std::sort(ranked_.begin(), ranked_.end(), kCloser);
  for (std::size_t rank = 0; rank < ranked_.size(); ++rank) {
    order_[rank].slot = ranked_[rank].slot;
  }
  return ranked_.size();
}

// A cell's distance to the current sample x_t is at least its distance d to an
// earlier sample x_s minus |x_t - x_s|, which is at most moved_(t) - moved_(s)
// as long as the cell did not move: so d + moved_(s), its bound, minus
// moved_(t) is a lower bound of the distance. Only ranked cells move, and they
// were scanned. order_ is sorted by the bounds; the scan goes down it, keeping
// the `neighbours` smallest distances, until the next bound is beyond the
// largest of them: then no cell left can be closer.
std::size_t SensorClustering::RankBounded(const Eigen::VectorXd& sample) {
  if (last_sample_) {
    const double step2 = (sample - *last_sample_).squaredNorm();
    if (step2 > 0.0)
      moved_ = std::nextafter(moved_ + std::sqrt(step2) * (1.0 + kSlack), kInfinity);
    *last_sample_ = sample;
  } else {
    last_sample_ = sample;
  }
  if (moved_ > kRebase * *precision_) {
    for (Ordered& ordered : order_)
      ordered.bound = std::nextafter(ordered.bound - moved_, -kInfinity);
    moved_ = 0.0;
  }
  ranked_.clear();
  head_.clear();
  nearest_.clear();
  const auto wanted = static_cast<std::size_t>(options_.neighbours);
  const auto n = static_cast<std::uint32_t>(order_.size());
  double limit = kInfinity;  // bounds beyond it are of cells farther than the nearest_ found
  std::uint32_t position = 0;
  for (; position < n && order_[position].bound <= limit; ++position) {
    const std::uint32_t slot = order_[position].slot;
    const double distance2 = (cells_[slot].representative - sample).squaredNorm();
    head_.push_back(Ranked{distance2, slot, position});
    if (nearest_.size() < wanted) {
      nearest_.push_back(distance2);
      std::push_heap(nearest_.begin(), nearest_.end());
    } else if (distance2 < nearest_.front()) {
      std::pop_heap(nearest_.begin(), nearest_.end());
      nearest_.back() = distance2;
      std::push_heap(nearest_.begin(), nearest_.end());
    } else {
      continue;
    }
    if (nearest_.size() == wanted)
      limit = (moved_ + std::sqrt(nearest_.front())) * (1.0 + kSlack);
  }
  // The `neighbours` closest cells are known: the paper's scan in the exact
  // order would stop at the last of them if it lies within p * epsilon and the
  // closest within p. Otherwise it would go through every cell.
  const bool stops = nearest_.size() == wanted && nearest_.front() <= scan_radius2_ &&
                     *std::min_element(nearest_.begin(), nearest_.end()) <= precision2_;
  ranked_.assign(head_.begin(), head_.end());
  if (stops) {
    const auto last = ranked_.begin() + static_cast<std::ptrdiff_t>(wanted);
    std::partial_sort(ranked_.begin(), last, ranked_.end(), kCloser);
    ranked_.erase(last, ranked_.end());
    return head_.size();
  }
  for (; position < n; ++position) {
    const std::uint32_t slot = order_[position].slot;
    const double distance2 = (cells_[slot].representative - sample).squaredNorm();
    head_.push_back(Ranked{distance2, slot, position});
    ranked_.push_back(head_.back());
  }
  std::sort(ranked_.begin(), ranked_.end(), kCloser);
  return head_.size();
}

void SensorClustering::Reorder(const Eigen::VectorXd& sample,
                               std::optional<std::uint32_t> inserted) {
  if (options_.search != Search::kPartial) {
    if (inserted)
      order_.insert(order_.begin(), Ordered{0.0, *inserted});
    return;
  }
  // Adapt moved the ranked cells towards the sample: measure them again.
  const std::size_t adapted = inserted ? 0 : std::min(ranked_.size(), rank_weight_.size());
  for (std::size_t rank = 0; rank < adapted; ++rank) {
    Ranked& scanned = head_[ranked_[rank].position];
    scanned.distance2 = (cells_[scanned.slot].representative - sample).squaredNorm();
  }
  // The scanned head gets its new bounds, a new cell the smallest; sorted,
  // the head is merged into the rest of the order, which keeps its bounds.
  resorted_.clear();
  if (inserted)
    resorted_.push_back(Ordered{moved_, *inserted});
  if (ranked_.size() == head_.size()) {
    // Every cell was ranked: in the order of the distances, which changed
    // only for the adapted ranks.
    for (const Ranked& ranked : ranked_) {
      resorted_.push_back(
          Ordered{std::sqrt(head_[ranked.position].distance2) + moved_, ranked.slot});
    }
    const auto first = resorted_.begin() + (inserted ? 1 : 0);
    const auto middle = first + static_cast<std::ptrdiff_t>(adapted);
    SortByBound(first, middle);
    MergeByBound(first, middle, resorted_.end());
  } else {
    for (const Ranked& scanned : head_)
      resorted_.push_back(Ordered{std::sqrt(scanned.distance2) + moved_, scanned.slot});
    SortByBound(resorted_.begin(), resorted_.end());
  }
  if (resorted_.empty())
    return;
  const std::size_t head = resorted_.size();
  if (head > head_.size())
    order_.insert(order_.begin() + static_cast<std::ptrdiff_t>(head_.size()), Ordered{});
  // Merged from the front, a cell of the rest is written at or before where it
  // was, after it was read; cells after the last of the head stay in place.
  const std::size_t n = order_.size();
  std::size_t from = head;
  std::size_t to = 0;
  for (const Ordered& scanned : resorted_) {
    while (from < n && order_[from].bound < scanned.bound)
      order_[to++] = order_[from++];
    order_[to++] = scanned;
  }
}

void SensorClustering::MergeByBound(std::vector<Ordered>::iterator first,
                                    std::vector<Ordered>::iterator middle,
                                    std::vector<Ordered>::iterator last) {
  if (first == middle || middle == last)
    return;
  merge_scratch_.assign(first, middle);
  auto a = merge_scratch_.begin();
  auto b = middle;
  auto out = first;
  // Ties keep the first run's element first, as std::inplace_merge does.
  while (a != merge_scratch_.end() && b != last)
    *out++ = b->bound < a->bound ? *b++ : *a++;
  std::copy(a, merge_scratch_.end(), out);
}

void SensorClustering::SortByBound(std::vector<Ordered>::iterator first,
                                   std::vector<Ordered>::iterator last) {
  // Insertion sort for short runs, then merges of doubling width: stable.
  const auto n = last - first;
  constexpr std::ptrdiff_t kRun = 16;
  for (std::ptrdiff_t begin = 0; begin < n; begin += kRun) {
    const auto end = first + std::min(n, begin + kRun);
    for (auto i = first + begin + 1; i < end; ++i) {
      const Ordered item = *i;
      auto j = i;
      for (; j > first + begin && item.bound < (j - 1)->bound; --j)
        *j = *(j - 1);
      *j = item;
    }
  }
  for (std::ptrdiff_t width = kRun; width < n; width *= 2) {
    for (std::ptrdiff_t begin = 0; begin + width < n; begin += 2 * width)
      MergeByBound(first + begin, first + begin + width, first + std::min(n, begin + 2 * width));
  }
}

std::uint32_t SensorClustering::Insert(const Eigen::VectorXd& sample) {
  const auto slot = static_cast<std::uint32_t>(cells_.size());
  cells_.push_back(Cell{next_id_, sample, options_.alpha0, 0, {}, samples_});
  lru_.emplace(samples_, next_id_);
  slot_of_.emplace(next_id_, slot);
  ++next_id_;
  ++zero_in_degree_;
  dimension_ = static_cast<std::size_t>(sample.size());
  return slot;
}

void SensorClustering::Boost(std::size_t ranked) {
  GrowTables(ranked + 1);
  for (std::size_t k = 0; k < ranked && k + 1 < boost_.size(); ++k) {
    Cell& cell = cells_[ranked_[k].slot];
    cell.alpha += (options_.alpha0 - cell.alpha) * boost_[k + 1];
  }
}

void SensorClustering::Adapt(const Eigen::VectorXd& sample, std::size_t ranked) {
  GrowTables(ranked);
  const std::size_t n = std::min(ranked, rank_weight_.size());
  for (std::size_t rank = 0; rank < n; ++rank) {
    Cell& cell = cells_[ranked_[rank].slot];
    const double rate = rank_weight_[rank] * cell.alpha;
    if (rate != 0.0) {
      cell.representative += rate * (sample - cell.representative);
    }
    cell.alpha = std::max(options_.alpha_min, cell.alpha * alpha_keep_[rank]);
  }
}

void SensorClustering::GrowTables(std::size_t ranks) {
  const double halving = 1.0 - std::exp2(-1.0 / options_.h_alpha);
  while (rank_weight_.size() < ranks && (rank_weight_.empty() || rank_weight_.back() > 0.0)) {
    const double weight = std::exp(-static_cast<double>(rank_weight_.size()) / options_.lambda);
    rank_weight_.push_back(weight);
    alpha_keep_.push_back(1.0 - weight * halving);
  }
  while (boost_.size() < ranks && (boost_.empty() || boost_.back() > 0.0)) {
    boost_.push_back(std::exp(-static_cast<double>(boost_.size()) / (4.0 * options_.lambda)));
  }
}

void SensorClustering::AddInDegree(Cell& cell) {
  if (cell.in_degree == 0) {
    --zero_in_degree_;
  }
  ++cell.in_degree;
}

void SensorClustering::RemoveInDegree(Cell& cell) {
  --cell.in_degree;
  if (cell.in_degree == 0) {
    ++zero_in_degree_;
  }
}

void SensorClustering::Use(std::uint32_t slot) {
  Cell& cell = cells_[slot];
  // The set's node is moved, not freed and made again: no allocation.
  auto node = lru_.extract({cell.used, cell.id});
  cell.used = samples_;
  if (node.empty()) {
    lru_.emplace(cell.used, cell.id);
    return;
  }
  node.value() = {cell.used, cell.id};
  lru_.insert(std::move(node));
}

std::size_t SensorClustering::Evict(std::uint32_t winner, std::optional<std::uint32_t> inserted,
                                    std::vector<CellId>* ids) {
  const std::size_t n = cells_.size();
  const std::size_t excess = n - static_cast<std::size_t>(options_.max_cells);
  marks_.assign(n, 0);
  std::size_t marked = 0;
  for (auto it = lru_.begin(); it != lru_.end() && marked < excess; ++it) {
    const std::uint32_t slot = slot_of_.at(it->second);
    if (slot == winner || inserted == slot)
      continue;
    marks_[slot] = 1;
    ++marked;
  }
  if (marked > 0) {
    RemoveMarked(marked, ids);
    evicted_ += marked;
  }
  return marked;
}

bool SensorClustering::Depart(std::uint32_t from, std::uint32_t to) {
  Use(from);
  const CellId target = cells_[to].id;
  std::vector<OutEdge>& out = cells_[from].out;
  const auto taken =
      std::find_if(out.begin(), out.end(), [&](const OutEdge& e) { return e.to == target; });
  if (taken == out.end()) {
    out.push_back(OutEdge{target, 1.0});
    AddInDegree(cells_[to]);
    ++edge_count_;
  } else {
    taken->weight = 1.0;
  }
  const double factor = std::exp2(-1.0 / (options_.h_edge * static_cast<double>(out.size())));
  std::size_t kept = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    OutEdge edge = out[i];
    if (edge.to != target) {
      edge.weight *= factor;
      if (edge.weight < options_.t_edge) {
        RemoveInDegree(cells_[slot_of_.at(edge.to)]);
        --edge_count_;
        continue;
      }
    }
    out[kept++] = edge;
  }
  const bool removed = kept < out.size();
  out.resize(kept);
  return removed;
}

void SensorClustering::MarkCellsReaching(std::uint32_t target) {
  const std::size_t n = cells_.size();
  in_offsets_.assign(n + 1, 0);
  for (std::size_t slot = 0; slot < n; ++slot) {
    in_offsets_[slot + 1] = in_offsets_[slot] + cells_[slot].in_degree;
  }
  in_sources_.resize(in_offsets_[n]);
  scratch_.assign(in_offsets_.begin(), in_offsets_.end() - 1);
  for (std::size_t slot = 0; slot < n; ++slot) {
    for (const OutEdge& edge : cells_[slot].out) {
      in_sources_[scratch_[slot_of_.at(edge.to)]++] = static_cast<std::uint32_t>(slot);
    }
  }
  marks_.assign(n, 0);
  marks_[target] = 1;
  scratch_.assign(1, target);
  while (!scratch_.empty()) {
    const std::uint32_t cell = scratch_.back();
    scratch_.pop_back();
    for (std::uint32_t i = in_offsets_[cell]; i < in_offsets_[cell + 1]; ++i) {
      const std::uint32_t source = in_sources_[i];
      if (!marks_[source]) {
        marks_[source] = 1;
        scratch_.push_back(source);
      }
    }
  }
}

std::size_t SensorClustering::DeleteStranded(std::uint32_t winner,
                                             std::optional<std::uint32_t> inserted,
                                             std::vector<CellId>* ids) {
  const std::size_t n = cells_.size();
  const auto kept = [&](std::size_t slot) { return slot == winner || inserted == slot; };
  std::size_t marked = 0;
  if (!all_reach_winner_) {
    MarkCellsReaching(winner);
    for (std::size_t slot = 0; slot < n; ++slot) {
      const bool stranded = !kept(slot) && (cells_[slot].in_degree == 0 || !marks_[slot]);
      marks_[slot] = stranded ? 1 : 0;
      marked += stranded ? 1 : 0;
    }
    all_reach_winner_ = true;
  } else {
    std::size_t kept_without_input = cells_[winner].in_degree == 0 ? 1 : 0;
    if (inserted && *inserted != winner && cells_[*inserted].in_degree == 0) {
      ++kept_without_input;
    }
    if (zero_in_degree_ <= kept_without_input) {
      return 0;
    }
    marks_.assign(n, 0);
    for (std::size_t slot = 0; slot < n; ++slot) {
      if (!kept(slot) && cells_[slot].in_degree == 0) {
        marks_[slot] = 1;
        ++marked;
      }
    }
  }
  if (marked > 0) {
    RemoveMarked(marked, ids);
  }
  return marked;
}

void SensorClustering::RemoveMarked(std::size_t marked, std::vector<CellId>* ids) {
  const std::size_t n = cells_.size();
  bool has_input = false;
  for (std::size_t slot = 0; slot < n; ++slot) {
    if (!marks_[slot]) {
      continue;
    }
    const Cell& cell = cells_[slot];
    if (cell.in_degree == 0) {
      --zero_in_degree_;
    } else {
      has_input = true;
    }
    for (const OutEdge& edge : cell.out) {
      const std::uint32_t target = slot_of_.at(edge.to);
      if (!marks_[target]) {
        RemoveInDegree(cells_[target]);
      }
    }
    edge_count_ -= cell.out.size();
  }
  for (std::size_t slot = 0; slot < n; ++slot) {
    if (marks_[slot]) {
      slot_of_.erase(cells_[slot].id);
      lru_.erase({cells_[slot].used, cells_[slot].id});
      ids->push_back(cells_[slot].id);
      ++removed_;
    }
  }
  if (has_input) {
    for (std::size_t slot = 0; slot < n; ++slot) {
      if (!marks_[slot]) {
        const std::size_t lost = std::erase_if(
            cells_[slot].out, [&](const OutEdge& e) { return !slot_of_.contains(e.to); });
        edge_count_ -= lost;
        // A cell that lost an edge may have lost its path to the winner (13).
        if (lost > 0)
          all_reach_winner_ = false;
      }
    }
  }
  std::erase_if(order_, [&](const Ordered& ordered) { return marks_[ordered.slot] != 0; });

  const std::size_t size = n - marked;
  scratch_.resize(n);
  std::size_t hole = 0;
  for (std::size_t slot = size; slot < n; ++slot) {
    if (marks_[slot]) {
      continue;
    }
    while (!marks_[hole]) {
      ++hole;
    }
    cells_[hole] = std::move(cells_[slot]);
    slot_of_[cells_[hole].id] = static_cast<std::uint32_t>(hole);
    scratch_[slot] = static_cast<std::uint32_t>(hole);
    ++hole;
  }
  cells_.erase(cells_.begin() + static_cast<std::ptrdiff_t>(size), cells_.end());
  for (Ordered& ordered : order_) {
    if (ordered.slot >= size) {
      ordered.slot = scratch_[ordered.slot];
    }
  }
  if (winner_slot_ && *winner_slot_ >= size) {
    winner_slot_ = scratch_[*winner_slot_];
  }
}

}  // namespace ratem::clustering
