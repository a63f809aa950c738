#pragma once

#include <array>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace ratem::metrics {

// A Markov predictor of events of order `order`, learned online: it predicts
// the most frequent successor seen so far of the last `order` events (ties:
// the smallest id), backing off to the last order - 1, ..., 1 events when that
// context has not been seen yet. Order 1 is the first-order baseline that a
// temporal map must beat on real streams; a higher order measures how much
// context the events hold at all (docs/results.md).
class MarkovBaseline {
 public:
  // Throws std::invalid_argument unless order is in [1, 8].
  explicit MarkovBaseline(int order = 1);

  // Scores the standing prediction against `event`, then learns the
  // transition and predicts the next one. Returns whether a prediction stood
  // and named `event`.
  bool Observe(std::int64_t event);
  std::uint64_t predictions() const { return predictions_; }
  std::uint64_t hits() const { return hits_; }
  double hit_rate() const;

 private:
  struct ContextHash {
    std::size_t operator()(const std::vector<std::int64_t>& c) const;
  };
  using Successors = std::unordered_map<std::int64_t, std::uint64_t>;

  std::size_t order_;
  // successors_[k - 1]: the successors of each context of the last k events.
  std::vector<std::unordered_map<std::vector<std::int64_t>, Successors, ContextHash>> successors_;
  std::vector<std::int64_t> history_;  // the last `order_` events, oldest first
  std::vector<std::int64_t> context_;  // scratch
  std::uint64_t predictions_ = 0;
  std::uint64_t hits_ = 0;
};

// Localisation quality: for each recognised event, the distance between the
// robot's true position now and at the recognised receptor's earlier
// activations (up to the last `keep` of them).
class LocalisationScore {
 public:
  explicit LocalisationScore(std::size_t keep = 20) : keep_(keep) {}

  // Records that `receptor` won at position (x, y) at time t; when
  // `recognised`, the distances to its earlier activations are scored first.
  // When `scored`, the event also counts for precision and recall: a
  // recognised event is right when the median of those distances is within
  // 1 m; a revisit is an event within 1 m of an earlier one of at least
  // kRevisitGap seconds before. Times must not decrease.
  // With `event` >= 0 (the winner's event), a scored revisit also counts as
  // known when that event had come within 1 m of here at least kRevisitGap
  // seconds before.
  void Record(std::uint64_t receptor, bool recognised, double x, double y, double t = 0.0,
              bool scored = false, std::int64_t event = -1);

  static constexpr double kRevisitGap = 30.0;  // s: closer in time is the same pass

  // Recognised scored events whose receptor had earlier activations, and of
  // those the ones within 1 m (median): precision = right / recognised.
  std::uint64_t recognised() const { return recognised_; }
  std::uint64_t recognised_right() const { return right_; }
  // Scored revisits, and of those the ones recognised: recall.
  std::uint64_t revisits() const { return revisits_; }
  std::uint64_t revisits_recognised() const { return revisits_recognised_; }
  // Scored revisits whose event had come within 1 m of them before (at least
  // kRevisitGap earlier): no receptor of a place whose event is new there can
  // name it right, so known / revisits bounds what the events let a map
  // recognise right. Of each event the first kKeepPerEvent positions at least
  // 0.25 m apart are kept.
  std::uint64_t revisits_known() const { return revisits_known_; }
  double known_share() const;  // revisits_known / revisits, 0 with none
  static constexpr std::size_t kKeepPerEvent = 64;
  double precision() const;
  double recall() const;

  std::size_t distances() const { return distances_.size(); }
  // The median distance in metres, 0 with none.
  double median() const;
  // The share of distances within `metres`, 0 with none.
  double share_within(double metres) const;

 private:
  std::size_t keep_;
  std::unordered_map<std::uint64_t, std::vector<std::pair<double, double>>> seen_;
  std::vector<double> distances_;
  std::vector<double> scratch_;
  // Earlier event positions by 1 m grid cell, with their times.
  std::unordered_map<std::uint64_t, std::vector<std::array<double, 3>>> grid_;
  std::uint64_t recognised_ = 0;
  std::uint64_t right_ = 0;
  std::uint64_t revisits_ = 0;
  std::uint64_t revisits_recognised_ = 0;
  std::uint64_t revisits_known_ = 0;
  std::unordered_map<std::int64_t, std::vector<std::array<double, 3>>> places_of_event_;
};

}  // namespace ratem::metrics
