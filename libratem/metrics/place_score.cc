#include "metrics/place_score.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <unordered_map>

namespace ratem::metrics {
namespace {

using Grid = std::unordered_map<std::uint64_t, std::vector<std::size_t>>;

std::uint64_t Key(double x, double y) {
  const auto gx = static_cast<std::int64_t>(std::floor(x / PlaceQuality::kRadius));
  const auto gy = static_cast<std::int64_t>(std::floor(y / PlaceQuality::kRadius));
  return (static_cast<std::uint64_t>(gx) << 32) ^ static_cast<std::uint64_t>(gy & 0xffffffff);
}

double Turn(double a, double b) {
  return std::abs(std::remainder(a - b, 2.0 * std::numbers::pi));
}

// Calls f(index) for every entry of the 3 x 3 grid cells around (x, y).
template <typename F>
void Around(const Grid& grid, double x, double y, F f) {
  for (int dx = -1; dx <= 1; ++dx) {
    for (int dy = -1; dy <= 1; ++dy) {
      const auto it =
          grid.find(Key(x + dx * PlaceQuality::kRadius, y + dy * PlaceQuality::kRadius));
      if (it == grid.end())
        continue;
      for (const std::size_t i : it->second)
        f(i);
    }
  }
}

double Share(std::uint64_t a, std::uint64_t b) {
  return b == 0 ? 0.0 : static_cast<double>(a) / static_cast<double>(b);
}

}  // namespace

double PlaceQuality::precision() const {
  return Share(right, judged);
}

double PlaceQuality::recall() const {
  return Share(recalled, revisits);
}

PlaceQuality ScorePlaces(const std::vector<PlacedSample>& samples, double from_t) {
  PlaceQuality q;
  std::unordered_map<std::int64_t, std::vector<std::size_t>> members;
  Grid grid;
  std::vector<double> distances;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const PlacedSample& s = samples[i];
    if (s.t >= from_t && s.cell >= 0) {
      distances.clear();
      bool near = false;
      for (const std::size_t j : members[s.cell]) {
        if (samples[j].t > s.t - PlaceQuality::kGap)
          break;  // members are in time order
        const double d = std::hypot(samples[j].pose.x - s.pose.x, samples[j].pose.y - s.pose.y);
        distances.push_back(d);
        near = near || d <= PlaceQuality::kRadius;
      }
      if (!distances.empty()) {
        ++q.judged;
        const auto middle = distances.begin() + static_cast<std::ptrdiff_t>(distances.size() / 2);
        std::nth_element(distances.begin(), middle, distances.end());
        q.right += *middle <= PlaceQuality::kRadius ? 1 : 0;
      }
      bool revisit = false;
      Around(grid, s.pose.x, s.pose.y, [&](std::size_t j) {
        const PlacedSample& e = samples[j];
        revisit = revisit ||
                  (e.t <= s.t - PlaceQuality::kGap &&
                   std::hypot(e.pose.x - s.pose.x, e.pose.y - s.pose.y) <= PlaceQuality::kRadius &&
                   Turn(e.pose.theta, s.pose.theta) <= PlaceQuality::kHeading);
      });
      if (revisit) {
        ++q.revisits;
        q.recalled += near ? 1 : 0;
      }
    }
    if (s.cell >= 0)
      members[s.cell].push_back(i);
    grid[Key(s.pose.x, s.pose.y)].push_back(i);
  }
  return q;
}

OraclePlaces LeaderPlaces(const std::vector<Pose>& poses) {
  OraclePlaces o;
  std::vector<Pose> leaders;
  Grid grid;
  std::size_t last = 0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const Pose& p = poses[i];
    std::size_t best = leaders.size();
    double best_d = 0.0;
    Around(grid, p.x, p.y, [&](std::size_t l) {
      const double d = std::hypot(leaders[l].x - p.x, leaders[l].y - p.y);
      if (d <= PlaceQuality::kRadius && Turn(leaders[l].theta, p.theta) <= PlaceQuality::kHeading &&
          (best == leaders.size() || d < best_d || (d == best_d && l < best))) {
        best = l;
        best_d = d;
      }
    });
    if (best == leaders.size()) {
      leaders.push_back(p);
      grid[Key(p.x, p.y)].push_back(best);
    }
    if (i > 0 && best != last)
      ++o.changes;
    last = best;
  }
  o.places = leaders.size();
  return o;
}

}  // namespace ratem::metrics
