#pragma once

#include <cstddef>
#include <optional>
#include <string>

namespace ratem::scan {

// Where the beams of a planar range scan point: beam i is at
// first_angle_rad + i * increment_rad in the sensor's frame (x ahead, y to
// the left, counter-clockwise positive), and a range at or beyond
// max_range_m is no return (the beam saw free space that far). CARMEN's
// FLASER convention for n beams over 180 degrees is first -90 degrees,
// increment 180 / n degrees (the last beam one step short of +90);
// ratem-world spreads its beams over 180 degrees with both ends included,
// 180 / (n - 1) degrees apart.
struct Geometry {
  double first_angle_rad = 0.0;
  double increment_rad = 0.0;
  double max_range_m = 0.0;
  bool operator==(const Geometry&) const = default;
};

// Ranges at or below this are no measurement (a sensor's error value), not a
// return and not free space.
inline constexpr double kMinRange = 0.01;

// Why `geometry` cannot describe a scan of `beams` beams, or nullopt when it
// can: every value finite; increment nonzero, |increment| * (beams - 1)
// within 360 degrees; max_range_m in (kMinRange, 1000]; beams >= 1.
std::optional<std::string> GeometryProblem(const Geometry& geometry, std::size_t beams);

// Whether a and b describe the same beams: within 1e-9 radians and 1e-9 m
// (a geometry written in degrees and read back, or computed another way,
// differs in its last bits).
bool SameGeometry(const Geometry& a, const Geometry& b);

// The angle of beam i.
inline double BeamAngle(const Geometry& geometry, std::size_t i) {
  return geometry.first_angle_rad + static_cast<double>(i) * geometry.increment_rad;
}

// CARMEN's FLASER geometry for `beams` beams over 180 degrees (see above).
Geometry CarmenFlaserGeometry(std::size_t beams, double max_range_m);

// "first -90.000 deg, increment 1.0000 deg, max range 81.83 m", for logs.
std::string Describe(const Geometry& geometry);

}  // namespace ratem::scan
