#pragma once

#include <boost/circular_buffer.hpp>
#include <cstddef>
#include <cstdint>

namespace ratem::metrics {

// Counts predictions and hits of one modality: totals over the scored events
// (after a warm-up) and the windowed H(t) of E15 over the last `window` events.
class PredictionScore {
 public:
  // `window` >= 1 local events; the first `warmup` events are not scored.
  // Throws std::invalid_argument for a zero window.
  PredictionScore(std::size_t window, std::size_t warmup);

  // Records one local event: whether a prediction stood, whether it was a hit
  // (named the winning receptor), whether the winner was recognised, and
  // whether the forecast named the right event (mapping::TemporalMap::forecast).
  void Record(bool predicted, bool hit, bool recognised, bool event_hit);

  // H over the last `window` events: hits / predictions, 0 with no predictions.
  double windowed_h() const;
  std::uint64_t events() const { return events_; }
  std::uint64_t scored_events() const { return scored_events_; }
  std::uint64_t predictions() const { return predictions_; }
  std::uint64_t hits() const { return hits_; }
  std::uint64_t event_hits() const { return event_hits_; }
  std::uint64_t recognised() const { return recognised_; }
  // hits / predictions over the scored events, 0 with no predictions.
  double hit_rate() const;

 private:
  std::size_t window_;
  std::size_t warmup_;
  // The last `window` events, oldest first (bit 0: predicted, bit 1: hit): it
  // grows to the window once, then the newest event takes the oldest's place
  // and it allocates no more.
  boost::circular_buffer_space_optimized<std::uint8_t> recent_;
  std::size_t window_predictions_ = 0;
  std::size_t window_hits_ = 0;
  std::uint64_t events_ = 0;
  std::uint64_t scored_events_ = 0;
  std::uint64_t predictions_ = 0;
  std::uint64_t hits_ = 0;
  std::uint64_t event_hits_ = 0;
  std::uint64_t recognised_ = 0;
};

}  // namespace ratem::metrics
