#include "metrics/evaluation.h"

#include <algorithm>
#include <cmath>

namespace ratem::metrics {

bool MarkovBaseline::Observe(std::int64_t event) {
  bool hit = false;
  if (has_current_) {
    const auto it = successors_.find(current_);
    if (it != successors_.end() && !it->second.empty()) {
      std::int64_t best = 0;
      std::uint64_t best_count = 0;
      for (const auto& [next, count] : it->second) {
        if (count > best_count || (count == best_count && next < best)) {
          best = next;
          best_count = count;
        }
      }
      ++predictions_;
      hit = best == event;
      hits_ += hit ? 1 : 0;
    }
    ++successors_[current_][event];
  }
  current_ = event;
  has_current_ = true;
  return hit;
}

double MarkovBaseline::hit_rate() const {
  return predictions_ == 0 ? 0.0 : static_cast<double>(hits_) / static_cast<double>(predictions_);
}

void LocalisationScore::Record(std::uint64_t receptor, bool recognised, double x, double y) {
  std::vector<std::pair<double, double>>& seen = seen_[receptor];
  if (recognised) {
    for (const auto& [px, py] : seen)
      distances_.push_back(std::hypot(x - px, y - py));
  }
  seen.emplace_back(x, y);
  if (seen.size() > keep_)
    seen.erase(seen.begin());
}

double LocalisationScore::median() const {
  if (distances_.empty())
    return 0.0;
  std::vector<double> d = distances_;
  const auto mid = d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2);
  std::nth_element(d.begin(), mid, d.end());
  return *mid;
}

double LocalisationScore::share_within(double metres) const {
  if (distances_.empty())
    return 0.0;
  const auto n = std::count_if(distances_.begin(), distances_.end(),
                               [metres](double d) { return d <= metres; });
  return static_cast<double>(n) / static_cast<double>(distances_.size());
}

}  // namespace ratem::metrics
