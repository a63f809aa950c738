#include "scan/geometry.h"

#include <cmath>
#include <cstdio>
#include <numbers>

namespace ratem::scan {

std::optional<std::string> GeometryProblem(const Geometry& g, std::size_t beams) {
  if (beams == 0)
    return "a scan needs at least one beam";
  if (!std::isfinite(g.first_angle_rad) || !std::isfinite(g.increment_rad) ||
      !std::isfinite(g.max_range_m))
    return "the beam geometry has a value that is not finite";
  if (g.increment_rad == 0.0)
    return "the beam increment is 0";
  const double span = std::abs(g.increment_rad) * static_cast<double>(beams - 1);
  if (span > 2.0 * std::numbers::pi * (1.0 + 1e-9)) {
    return std::to_string(beams) + " beams at " +
           std::to_string(g.increment_rad * 180.0 / std::numbers::pi) +
           " degrees span more than 360 degrees";
  }
  if (!(g.max_range_m > kMinRange && g.max_range_m <= 1000.0))
    return "the maximum range " + std::to_string(g.max_range_m) + " m is not in (0.01, 1000]";
  return std::nullopt;
}

bool SameGeometry(const Geometry& a, const Geometry& b) {
  constexpr double kSlack = 1e-9;
  return std::abs(a.first_angle_rad - b.first_angle_rad) <= kSlack &&
         std::abs(a.increment_rad - b.increment_rad) <= kSlack &&
         std::abs(a.max_range_m - b.max_range_m) <= kSlack;
}

Geometry CarmenFlaserGeometry(std::size_t beams, double max_range_m) {
  const double increment = std::numbers::pi / static_cast<double>(beams == 0 ? 1 : beams);
  return Geometry{-std::numbers::pi / 2.0, increment, max_range_m};
}

std::string Describe(const Geometry& g) {
  char text[128];
  std::snprintf(text, sizeof text, "first %.3f deg, increment %.4f deg, max range %.2f m",
                g.first_angle_rad * 180.0 / std::numbers::pi,
                g.increment_rad * 180.0 / std::numbers::pi, g.max_range_m);
  return text;
}

}  // namespace ratem::scan
