#pragma once

#include <cstdint>
#include <unordered_map>
#include <vector>

namespace ratem::metrics {

// A first-order Markov predictor of events, learned online: it predicts the
// most frequent successor of the current event seen so far (ties: the
// smallest id). The baseline that a temporal map must beat on real streams.
class MarkovBaseline {
 public:
  // Scores the standing prediction against `event`, then learns the
  // transition and predicts the next one. Returns whether a prediction stood
  // and named `event`.
  bool Observe(std::int64_t event);
  std::uint64_t predictions() const { return predictions_; }
  std::uint64_t hits() const { return hits_; }
  double hit_rate() const;

 private:
  std::unordered_map<std::int64_t, std::unordered_map<std::int64_t, std::uint64_t>> successors_;
  std::int64_t current_ = -1;
  bool has_current_ = false;
  std::uint64_t predictions_ = 0;
  std::uint64_t hits_ = 0;
};

// Localisation quality: for each recognised event, the distance between the
// robot's true position now and at the recognised receptor's earlier
// activations (up to the last `keep` of them).
class LocalisationScore {
 public:
  explicit LocalisationScore(std::size_t keep = 20) : keep_(keep) {}

  // Records that `receptor` won at position (x, y); when `recognised`, the
  // distances to its earlier activations are scored first.
  void Record(std::uint64_t receptor, bool recognised, double x, double y);

  std::size_t distances() const { return distances_.size(); }
  // The median distance in metres, 0 with none.
  double median() const;
  // The share of distances within `metres`, 0 with none.
  double share_within(double metres) const;

 private:
  std::size_t keep_;
  std::unordered_map<std::uint64_t, std::vector<std::pair<double, double>>> seen_;
  std::vector<double> distances_;
};

}  // namespace ratem::metrics
