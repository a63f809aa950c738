#include "metrics/prediction_score.h"

#include <stdexcept>

namespace ratem::metrics {

PredictionScore::PredictionScore(std::size_t window, std::size_t warmup)
    : window_(window), warmup_(warmup), recent_(window) {
  if (window_ == 0)
    throw std::invalid_argument("the H window must hold at least one event");
}

void PredictionScore::Record(bool predicted, bool hit, bool recognised, bool event_hit) {
  hit = hit && predicted;
  event_hit = event_hit && predicted;
  ++events_;
  if (events_ > warmup_) {
    ++scored_events_;
    predictions_ += predicted ? 1 : 0;
    hits_ += hit ? 1 : 0;
    event_hits_ += event_hit ? 1 : 0;
    recognised_ += recognised ? 1 : 0;
  }
  const auto entry = static_cast<std::uint8_t>((predicted ? 1 : 0) | (hit ? 2 : 0));
  window_predictions_ += predicted ? 1 : 0;
  window_hits_ += hit ? 1 : 0;
  if (recent_.full()) {
    const std::uint8_t old = recent_.front();
    window_predictions_ -= old & 1;
    window_hits_ -= (old >> 1) & 1;
  }
  recent_.push_back(entry);  // full: in the oldest's place
}

double PredictionScore::windowed_h() const {
  return window_predictions_ == 0
             ? 0.0
             : static_cast<double>(window_hits_) / static_cast<double>(window_predictions_);
}

double PredictionScore::hit_rate() const {
  return predictions_ == 0 ? 0.0 : static_cast<double>(hits_) / static_cast<double>(predictions_);
}

}  // namespace ratem::metrics
