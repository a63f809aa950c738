#include "metrics/evaluation.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>

namespace ratem::metrics {

MarkovBaseline::MarkovBaseline(int order)
    : order_(order >= 1 && order <= 8
                 ? static_cast<std::size_t>(order)
                 : throw std::invalid_argument("MarkovBaseline: order must be in [1, 8]")),
      successors_(order_) {
  history_.reserve(order_);
  context_.reserve(order_);
}

std::size_t MarkovBaseline::ContextHash::operator()(const std::vector<std::int64_t>& c) const {
  std::size_t h = c.size();
  for (const std::int64_t e : c)
    h ^= std::hash<std::int64_t>{}(e) + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
  return h;
}

bool MarkovBaseline::Observe(std::int64_t event) {
  bool hit = false;
  // The standing prediction: the longest context seen before.
  for (std::size_t k = history_.size(); k >= 1; --k) {
    context_.assign(history_.end() - static_cast<std::ptrdiff_t>(k), history_.end());
    const auto it = successors_[k - 1].find(context_);
    if (it == successors_[k - 1].end() || it->second.empty())
      continue;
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
    break;
  }
  for (std::size_t k = 1; k <= history_.size(); ++k) {
    context_.assign(history_.end() - static_cast<std::ptrdiff_t>(k), history_.end());
    ++successors_[k - 1][context_][event];
  }
  if (history_.size() == order_)
    history_.erase(history_.begin());
  history_.push_back(event);
  return hit;
}

double MarkovBaseline::hit_rate() const {
  return predictions_ == 0 ? 0.0 : static_cast<double>(hits_) / static_cast<double>(predictions_);
}

namespace {
std::uint64_t GridKey(std::int64_t gx, std::int64_t gy) {
  return (static_cast<std::uint64_t>(gx) << 32) ^ (static_cast<std::uint64_t>(gy) & 0xffffffffu);
}
}  // namespace

void LocalisationScore::Record(std::uint64_t receptor, bool recognised, double x, double y,
                               double t, bool scored, std::int64_t event) {
  std::vector<std::pair<double, double>>& seen = seen_[receptor];
  if (recognised) {
    scratch_.clear();
    for (const auto& [px, py] : seen) {
      distances_.push_back(std::hypot(x - px, y - py));
      scratch_.push_back(distances_.back());
    }
    if (scored && !scratch_.empty()) {
      ++recognised_;
      const auto mid = scratch_.begin() + static_cast<std::ptrdiff_t>(scratch_.size() / 2);
      std::nth_element(scratch_.begin(), mid, scratch_.end());
      right_ += *mid <= 1.0 ? 1 : 0;
    }
  }
  seen.emplace_back(x, y);
  if (seen.size() > keep_)
    seen.erase(seen.begin());

  const auto gx = static_cast<std::int64_t>(std::floor(x));
  const auto gy = static_cast<std::int64_t>(std::floor(y));
  if (scored) {
    bool revisit = false;
    for (std::int64_t dx = -1; dx <= 1 && !revisit; ++dx) {
      for (std::int64_t dy = -1; dy <= 1 && !revisit; ++dy) {
        const auto it = grid_.find(GridKey(gx + dx, gy + dy));
        if (it == grid_.end())
          continue;
        for (const auto& [px, py, pt] : it->second) {
          if (pt <= t - kRevisitGap && std::hypot(x - px, y - py) <= 1.0) {
            revisit = true;
            break;
          }
        }
      }
    }
    if (revisit) {
      ++revisits_;
      revisits_recognised_ += recognised ? 1 : 0;
      if (event >= 0) {
        const auto it = places_of_event_.find(event);
        if (it != places_of_event_.end() &&
            std::any_of(it->second.begin(), it->second.end(), [&](const std::array<double, 3>& p) {
              return p[2] <= t - kRevisitGap && std::hypot(x - p[0], y - p[1]) <= 1.0;
            })) {
          ++revisits_known_;
        }
      }
    }
  }
  if (event >= 0) {
    std::vector<std::array<double, 3>>& places = places_of_event_[event];
    if (places.size() < kKeepPerEvent &&
        std::none_of(places.begin(), places.end(), [&](const std::array<double, 3>& p) {
          return std::hypot(x - p[0], y - p[1]) <= 0.25;
        })) {
      places.push_back({x, y, t});
    }
  }
  // One earliest position per grid cell and 0.25 m is enough to tell a
  // revisit; keep the grid small on long runs.
  std::vector<std::array<double, 3>>& cell = grid_[GridKey(gx, gy)];
  if (std::none_of(cell.begin(), cell.end(), [&](const std::array<double, 3>& p) {
        return std::hypot(x - p[0], y - p[1]) <= 0.25;
      })) {
    cell.push_back({x, y, t});
  }
}

double LocalisationScore::precision() const {
  return recognised_ == 0 ? 0.0 : static_cast<double>(right_) / static_cast<double>(recognised_);
}

double LocalisationScore::recall() const {
  return revisits_ == 0
             ? 0.0
             : static_cast<double>(revisits_recognised_) / static_cast<double>(revisits_);
}

double LocalisationScore::known_share() const {
  return revisits_ == 0 ? 0.0
                        : static_cast<double>(revisits_known_) / static_cast<double>(revisits_);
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
