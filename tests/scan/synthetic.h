#pragma once

// Range scans of hand-made scenes for the scan tests: walls as segments, a
// sensor pose, a beam geometry, Gaussian range noise.

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "scan/geometry.h"
#include "scan/matcher.h"

namespace ratem::scan::testing {

using Wall = std::array<double, 4>;  // x0, y0, x1, y1

// The four walls of the axis-aligned box [x0, x1] x [y0, y1].
inline std::vector<Wall> Box(double x0, double y0, double x1, double y1) {
  return {{x0, y0, x1, y0}, {x1, y0, x1, y1}, {x1, y1, x0, y1}, {x0, y1, x0, y0}};
}

inline std::vector<Wall> Join(std::vector<Wall> a, const std::vector<Wall>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// 181 beams over 180 degrees, 1 degree apart, 10 m.
inline Geometry HalfCircle(double max_range = 10.0) {
  return Geometry{-std::numbers::pi / 2.0, std::numbers::pi / 180.0, max_range};
}

// The ranges the sensor at `pose` measures: the nearest wall along each
// beam, max_range where none is nearer, plus noise of `sigma` metres.
inline std::vector<float> Cast(const std::vector<Wall>& walls, const Pose2& pose, const Geometry& g,
                               std::size_t beams, double sigma = 0.0, unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma > 0.0 ? sigma : 1.0);
  std::vector<float> ranges(beams);
  for (std::size_t i = 0; i < beams; ++i) {
    const double a = pose.theta + BeamAngle(g, i);
    const double dx = std::cos(a), dy = std::sin(a);
    double best = g.max_range_m;
    for (const Wall& w : walls) {
      const double ex = w[2] - w[0], ey = w[3] - w[1];
      const double den = dx * ey - dy * ex;
      if (std::abs(den) < 1e-12)
        continue;
      const double qx = w[0] - pose.x, qy = w[1] - pose.y;
      const double t = (qx * ey - qy * ex) / den;
      const double u = (qx * dy - qy * dx) / den;
      if (t > 0.0 && u >= 0.0 && u <= 1.0)
        best = std::min(best, t);
    }
    if (best < g.max_range_m && sigma > 0.0)
      best = std::max(0.02, best + sigma * noise(rng));
    ranges[i] = static_cast<float>(best);
  }
  return ranges;
}

// `b`'s pose in `a`'s frame: what a match of a scan taken at b to a
// keyframe taken at a should find.
inline Pose2 Relative(const Pose2& a, const Pose2& b) {
  const double c = std::cos(a.theta), s = std::sin(a.theta);
  const double dx = b.x - a.x, dy = b.y - a.y;
  return Pose2{c * dx + s * dy, -s * dx + c * dy,
               std::remainder(b.theta - a.theta, 2.0 * std::numbers::pi)};
}

}  // namespace ratem::scan::testing
