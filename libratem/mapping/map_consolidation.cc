// The rules that reshape the map around one event: consolidation (an
// existing receptor takes an event in the same context), the merging of
// duplicates, and the context split (docs/design.md 3b).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "mapping/map_internal.h"
#include "mapping/temporal_map.h"

namespace ratem::mapping {

using detail::EraseKeepingOrder;
using detail::EraseValue;

std::optional<std::uint32_t> TemporalMap::Consolidation(const std::vector<Evaluated>& evaluated,
                                                        const std::vector<std::uint32_t>& sources,
                                                        Time t) const {
  if (sources.empty())
    return std::nullopt;
  std::optional<std::uint32_t> best;
  double best_activity = -1.0;
  for (const Evaluated& candidate : evaluated) {
    // Every source must have an edge to the candidate whose window covers
    // the delay observed now: the receptor that would be created would fire
    // in the same context.
    const bool same_context = std::all_of(sources.begin(), sources.end(), [&](std::uint32_t s) {
      const Receptor& source = receptors_[s].r;
      const Duration observed = source.warp * (t - *source.last);
      return std::any_of(source.out.begin(), source.out.end(), [&](EdgeIndex i) {
        const EdgeSlot& e = edges_[i];
        return e.target == candidate.slot && std::abs(observed - e.e.line.delay) <= e.e.line.sigma;
      });
    });
    if (!same_context)
      continue;
    const double a = candidate.ev.activity;
    if (!best || a > best_activity ||
        (a == best_activity && receptors_[candidate.slot].r.id < receptors_[*best].r.id)) {
      best = candidate.slot;
      best_activity = a;
    }
  }
  return best;
}

std::optional<std::uint32_t> TemporalMap::Unknown(const std::vector<Evaluated>& evaluated,
                                                  const std::vector<std::uint32_t>& sources) const {
  // A context that knows no successor (a receptor just created, or none at
  // all) cannot tell the receptors of this event apart: a new one would only
  // copy them. The most active takes the event (ties: the oldest), and the
  // context split (docs/design.md 3b) separates them once what follows
  // differs.
  if (evaluated.empty())
    return std::nullopt;
  if (!std::all_of(sources.begin(), sources.end(),
                   [&](std::uint32_t s) { return receptors_[s].r.out.empty(); })) {
    return std::nullopt;
  }
  const Evaluated* best = nullptr;
  for (const Evaluated& e : evaluated) {
    if (!best || e.ev.activity > best->ev.activity ||
        (e.ev.activity == best->ev.activity &&
         receptors_[e.slot].r.id < receptors_[best->slot].r.id)) {
      best = &e;
    }
  }
  return best->slot;
}

std::size_t TemporalMap::MergeDuplicates(std::vector<Evaluated>& evaluated, Time t) {
  // Receptors of this event at alpha_high through the same source receptor
  // fire in the same context: they are one receptor.
  std::size_t merged = 0;
  for (std::size_t i = 0; i < evaluated.size(); ++i) {
    const Evaluated& a = evaluated[i];
    if (a.ev.activity < mapping_.alpha_high || a.ev.best_edge == kNone)
      continue;
    const std::uint32_t source = edges_[a.ev.best_edge].source;
    for (std::size_t j = i + 1; j < evaluated.size(); ++j) {
      Evaluated& b = evaluated[j];
      if (b.ev.activity < mapping_.alpha_high || b.ev.best_edge == kNone ||
          edges_[b.ev.best_edge].source != source) {
        continue;
      }
      // Receptors linked to each other are consecutive positions of a
      // repeated event, not duplicates: merging them would fold the run of
      // repeats into a loop that no longer counts them.
      if (FindEdgeSlot(a.slot, b.slot) != kNone || FindEdgeSlot(b.slot, a.slot) != kNone)
        continue;
      // The older receptor stays: its id is the one peers know best.
      std::uint32_t kept = evaluated[i].slot;
      std::uint32_t gone = b.slot;
      if (receptors_[gone].r.id < receptors_[kept].r.id)
        std::swap(kept, gone);
      Merge(kept, gone);
      ++merged;
      evaluated[i].slot = kept;
      evaluated.erase(evaluated.begin() + static_cast<std::ptrdiff_t>(j));
      evaluated[i].ev = EvaluateSlot(kept, t);
      --j;
    }
  }
  if (merged > 0) {
    // Merging combined edges; every evaluation must name live ones.
    for (Evaluated& e : evaluated)
      e.ev = EvaluateSlot(e.slot, t);
  }
  return merged;
}

void TemporalMap::Merge(std::uint32_t kept, std::uint32_t gone) {
  const auto find_out = [&](std::uint32_t source, std::uint32_t target) {
    return FindEdgeSlot(source, target);
  };
  const ReceptorId kept_id = receptors_[kept].r.id;
  const auto move_source = [&](EdgeIndex e) {
    EraseValue(receptors_[gone].r.out, e);
    edges_[e].source = kept;
    edges_[e].e.source = kept_id;
    receptors_[kept].r.out.push_back(e);
  };
  // Folds edge `e` into `existing` when there is one.
  const auto combined = [&](std::uint32_t existing, EdgeIndex e) {
    if (existing == kNone)
      return false;
    CombineLine(edges_[existing].e.line, edges_[e].e.line, mapping_.lambda_min);
    TouchEdge(existing);
    RemoveEdge(e);
    return true;
  };
  // Input edges of the duplicate, a self-loop among them.
  const std::vector<EdgeIndex> in = receptors_[gone].r.in;
  for (const EdgeIndex e : in) {
    const std::uint32_t source = edges_[e].source == gone ? kept : edges_[e].source;
    if (combined(find_out(source, kept), e))
      continue;
    EraseValue(receptors_[gone].r.in, e);
    edges_[e].target = kept;
    edges_[e].e.target = kept_id;
    receptors_[kept].r.in.push_back(e);
    if (edges_[e].source == gone)
      move_source(e);
  }
  const std::vector<EdgeIndex> out = receptors_[gone].r.out;
  for (const EdgeIndex e : out) {
    const std::uint32_t target = edges_[e].target;
    if (combined(find_out(kept, target), e))
      continue;
    move_source(e);
  }
  const std::vector<EdgeIndex> cross_in = receptors_[gone].r.cross_in;
  for (const EdgeIndex c : cross_in) {
    const CrossSlot& from = cross_[c];
    std::uint32_t existing = kNone;
    for (const EdgeIndex k : receptors_[kept].r.cross_in) {
      if (cross_[k].e.modality == from.e.modality && cross_[k].e.source == from.e.source)
        existing = k;
    }
    if (existing != kNone) {
      CombineLine(cross_[existing].e.line, from.e.line, mapping_.lambda_min);
      TouchCross(existing);
      RemoveCross(c);
      continue;
    }
    EraseKeepingOrder(receptors_[gone].r.cross_in, c);
    cross_[c].target = kept;
    cross_[c].e.target = kept_id;
    AddCrossIn(c);
  }
  // The wave front names the receptor that stays.
  const auto replace = [&](std::optional<std::uint32_t>& slot) {
    if (slot == gone)
      slot = kept;
  };
  replace(winner_);
  replace(last_created_);
  for (std::uint32_t& s : previous_high_) {
    if (s == gone)
      s = kept;
  }
  std::sort(previous_high_.begin(), previous_high_.end());
  previous_high_.erase(std::unique(previous_high_.begin(), previous_high_.end()),
                       previous_high_.end());
  if (receptors_[kept].orphan && !receptors_[kept].r.in.empty()) {
    receptors_[kept].orphan = false;
    std::erase(orphans_, kept);
  }
  ++counters_.merges;
  merged_into_.emplace_back(receptors_[gone].r.id, kept_id);
  RemoveReceptor(gone);
}

bool TemporalMap::SplitContext(EventId event, const std::optional<Prediction>& standing) {
  const auto depth = static_cast<std::size_t>(mapping_.context_depth);
  if (depth == 0 || !winner_ || history_.size() < 2)
    return false;
  const std::uint32_t w = *winner_;
  const Receptor& wr = receptors_[w].r;
  if (wr.out.empty() || !wr.last || history_.back() != wr.id)
    return false;
  // The prediction named another event, and the winner has seen this one
  // follow it often enough, beside others, that what follows it may depend
  // on what led to it (a suffix-tree split: the continuation must carry a
  // share of the winner's evidence; a rare one is noise, a gap or a slip,
  // and the first-order weights (E12) handle it). An edge's evidence is the
  // number of times it was adapted, read from its learning rate (23).
  if (!standing || standing->event == event)
    return false;
  double evidence = 0.0;
  double total = 0.0;
  bool other = false;
  for (const EdgeIndex i : wr.out) {
    const double n = Evidence(edges_[i].e.line);
    total += n;
    if (receptors_[edges_[i].target].r.event == event)
      evidence += n;
    else
      other = true;
  }
  if (!other || evidence < kSplitEvidence || evidence < kSplitShare * total)
    return false;
  // Walk back along the chain of winners that led here, to the nearest
  // receptor that another chain also enters: the join.
  const std::size_t n = history_.size();
  std::vector<std::uint32_t>& path = split_path_;  // path[i - 1]: the winner i events back
  path.clear();
  std::size_t join = 0;
  for (std::size_t j = 1; j <= depth && j < n; ++j) {
    const auto r = slot_of_.find(history_[n - j]);
    const auto p = slot_of_.find(history_[n - j - 1]);
    if (r == slot_of_.end() || p == slot_of_.end() || FindEdgeSlot(p->second, r->second) == kNone)
      return false;
    // A chain through one receptor twice (a loop) is not split.
    if (std::find(path.begin(), path.end(), r->second) != path.end())
      return false;
    path.push_back(r->second);
    const bool joined = std::any_of(receptors_[r->second].r.in.begin(),
                                    receptors_[r->second].r.in.end(), [&](EdgeIndex i) {
                                      const std::uint32_t s = edges_[i].source;
                                      return s != p->second && s != r->second;
                                    });
    if (joined) {
      join = j;
      break;
    }
  }
  if (join == 0)
    return false;
  // Copies of the receptors from the join to the winner take this context:
  // the edge from the predecessor of the join moves to the first copy, and
  // each copy links to the next with the original's delay line.
  const std::uint32_t before = slot_of_.at(history_[n - join - 1]);
  std::uint32_t previous = before;
  for (std::size_t i = join; i >= 1; --i) {
    const std::uint32_t original = path[i - 1];
    const std::uint32_t copy = NewReceptor(receptors_[original].r.event);
    Receptor& c = receptors_[copy].r;
    const Receptor& o = receptors_[original].r;
    c.activity = o.activity;
    c.last = o.last;
    c.warp = o.warp;
    if (i == join) {
      MoveTarget(FindEdgeSlot(before, original), copy);
    } else {
      const std::uint32_t along = FindEdgeSlot(path[i], original);
      LinkEdge(previous, copy, edges_[along].e.line);
    }
    history_[n - i] = receptors_[copy].r.id;
    // The wave front names the copies.
    for (std::uint32_t& s : previous_high_) {
      if (s == original)
        s = copy;
    }
    if (last_created_ == original)
      last_created_ = copy;
    if (winner_ == original)
      winner_ = copy;
    previous = copy;
  }
  // The winner's edges to this event belong to this context now.
  {
    const std::uint32_t copy = previous;
    split_moved_.clear();
    for (const EdgeIndex i : receptors_[w].r.out) {
      if (receptors_[edges_[i].target].r.event == event)
        split_moved_.push_back(i);
    }
    for (const std::uint32_t i : split_moved_)
      MoveSource(i, copy);
  }
  ++counters_.splits;
  return true;
}

template <std::uint32_t TemporalMap::EdgeSlot::*kSlot, ReceptorId InternalEdge::*kId,
          std::vector<EdgeIndex> Receptor::*kList>
void TemporalMap::MoveEnd(std::uint32_t edge, std::uint32_t to) {
  EraseValue(receptors_[edges_[edge].*kSlot].r.*kList, edge);
  edges_[edge].*kSlot = to;
  edges_[edge].e.*kId = receptors_[to].r.id;
  (receptors_[to].r.*kList).push_back(edge);
  TouchEdge(edge);
}

void TemporalMap::MoveTarget(std::uint32_t edge, std::uint32_t target) {
  MoveEnd<&EdgeSlot::target, &InternalEdge::target, &Receptor::in>(edge, target);
}

void TemporalMap::MoveSource(std::uint32_t edge, std::uint32_t source) {
  MoveEnd<&EdgeSlot::source, &InternalEdge::source, &Receptor::out>(edge, source);
}

}  // namespace ratem::mapping
