#include "clustering/foreground.h"

#include <algorithm>
#include <cmath>

namespace ratem::clustering {
namespace {

// The share of the difference a reading within the margin moves its background.
constexpr double kRefine = 0.1;

}  // namespace

Foreground::Foreground(const ClusteringOptions& options)
    : margin_(options.foreground_margin_m), adopt_(options.foreground_adopt_samples) {}

void Foreground::Apply(const Eigen::VectorXd& ranges, const scan::Geometry& geometry,
                       Eigen::VectorXd* out) {
  const auto n = static_cast<std::size_t>(ranges.size());
  const bool first = background_.size() != n;
  if (first) {
    background_.assign(n, 0.0);
    held_range_.assign(n, 0.0);
    held_.assign(n, 0);
  }
  foreground_ = 0;
  double sx = 0.0, sy = 0.0, best_x = 0.0, best_y = 0.0;
  std::size_t count = 0, best = 0;
  double last_x = 0.0, last_y = 0.0;
  const auto close_group = [&]() {
    if (count > best) {
      best = count;
      best_x = sx / static_cast<double>(count);
      best_y = sy / static_cast<double>(count);
    }
    sx = sy = 0.0;
    count = 0;
  };
  for (std::size_t i = 0; i < n; ++i) {
    double r = ranges[static_cast<Eigen::Index>(i)];
    if (!(r > scan::kMinRange))
      continue;  // no measurement: neither background nor foreground
    r = std::min(r, geometry.max_range_m);
    double& b = background_[i];
    if (first || r > b + margin_) {
      b = r;
      held_[i] = 0;
      continue;
    }
    if (r >= b - margin_) {
      b += kRefine * (r - b);
      held_[i] = 0;
      continue;
    }
    // Foreground: something nearer than the scene.
    if (held_[i] > 0 && std::abs(r - held_range_[i]) <= margin_) {
      ++held_[i];
    } else {
      held_range_[i] = r;
      held_[i] = 1;
    }
    if (held_[i] >= adopt_) {
      b = r;
      held_[i] = 0;
      continue;
    }
    ++foreground_;
    const double a = scan::BeamAngle(geometry, i);
    const double x = r * std::cos(a), y = r * std::sin(a);
    if (count > 0 && std::hypot(x - last_x, y - last_y) > kGroupGap)
      close_group();
    sx += x;
    sy += y;
    ++count;
    last_x = x;
    last_y = y;
  }
  close_group();
  out->resize(2);
  (*out)(0) = best > 0 ? best_x : 0.0;
  (*out)(1) = best > 0 ? best_y : 0.0;
}

}  // namespace ratem::clustering
