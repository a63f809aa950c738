#include "io/rosbag_scans.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "common/names.h"
#include "io/carmen.h"
#include "net/fragments.h"

namespace ratem::io {

scan::Geometry LaserScanGeometry(const ros1::LaserScanFields& scan) {
  return {static_cast<double>(scan.angle_min), static_cast<double>(scan.angle_increment),
          static_cast<double>(scan.range_max)};
}

std::optional<std::string> LaserScanProblem(const ros1::LaserScanFields& scan) {
  if (scan.ranges.empty())
    return std::string("a scan without ranges");
  if (scan.ranges.size() > net::kMaxScanValues) {
    return "a scan of " + std::to_string(scan.ranges.size()) + " ranges: at most " +
           std::to_string(net::kMaxScanValues) + " go to a sensor port";
  }
  if (!std::isfinite(scan.range_min) || !std::isfinite(scan.range_max))
    return std::string("range_min or range_max is not finite");
  if (auto p = scan::GeometryProblem(LaserScanGeometry(scan), scan.ranges.size()))
    return "angle_min, angle_increment, range_max: " + *p;
  return std::nullopt;
}

std::size_t LaserScanValues(const ros1::LaserScanFields& scan, std::vector<float>& values) {
  values.resize(scan.ranges.size());
  std::size_t replaced = 0;
  for (std::size_t i = 0; i < scan.ranges.size(); ++i) {
    const float r = scan.ranges[i];
    // NaN fails both comparisons, an infinity one of them.
    if (r >= scan.range_min && r <= scan.range_max) {
      values[i] = r;
    } else {
      values[i] = scan.range_max;
      ++replaced;
    }
  }
  return replaced;
}

double LaserScanFovDeg(const ros1::LaserScanFields& scan) {
  const double beams = static_cast<double>(scan.ranges.empty() ? 0 : scan.ranges.size() - 1);
  const double span = std::abs(static_cast<double>(scan.angle_increment)) * beams;
  return std::min(360.0, span * 180.0 / std::numbers::pi);
}

SampleStream ReadRosbagScans(const std::string& path, const RosbagOptions& options,
                             RosbagSummary* summary) {
  if (!IsValidModalityName(options.modality))
    throw std::invalid_argument("RosbagOptions.modality '" + options.modality + "' is not valid");
  if (!(options.rate_hz >= 0.0 && std::isfinite(options.rate_hz)))
    throw std::invalid_argument("RosbagOptions.rate_hz must be finite and >= 0");
  SampleStream stream;
  stream.modalities = {options.modality};
  RosbagSummary seen;
  std::size_t stalled = 0;
  bool all_zero = true;
  double last_t = 0.0;
  std::optional<scan::Geometry> geometry;
  std::size_t beams = 0;
  std::vector<float> values;
  std::string topic = options.topic;
  const auto each = [&](const ros1::LaserScanFields& scan, std::size_t index) {
    const std::string where = path + ": " + topic + ": message " + std::to_string(index + 1);
    if (auto problem = LaserScanProblem(scan))
      throw LogError(where + ": " + *problem);
    const scan::Geometry g = LaserScanGeometry(scan);
    if (!geometry) {
      geometry = g;
      beams = scan.ranges.size();
      stream.scan_fov_deg[options.modality] = LaserScanFovDeg(scan);
    } else if (scan.ranges.size() != beams || !(g == *geometry)) {
      // One clustering cannot take scans of two geometries.
      throw LogError(where + ": a scan of " + std::to_string(scan.ranges.size()) + " beams (" +
                     scan::Describe(g) + ") in another geometry than the first scan's (" +
                     std::to_string(beams) + " beams, " + scan::Describe(*geometry) + ")");
    }
    seen.ranges_replaced += LaserScanValues(scan, values);
    TimedSample sample;
    sample.t = scan.stamp_s;
    if (index > 0 && !(sample.t > last_t))
      ++stalled;
    all_zero = all_zero && sample.t == 0.0;
    last_t = sample.t;
    if (options.rate_hz > 0.0)
      sample.t = static_cast<double>(index) / options.rate_hz;
    sample.values.resize(static_cast<Eigen::Index>(values.size()));
    for (std::size_t i = 0; i < values.size(); ++i)
      sample.values[static_cast<Eigen::Index>(i)] = values[i];
    stream.samples.push_back(std::move(sample));
    ++seen.messages;
  };
  try {
    topic = ros1::ForEachLaserScan(path, options.topic, each);
  } catch (const ros1::BagError& e) {
    throw LogError(e.what());
  }
  if (seen.messages == 0)
    throw LogError(path + ": topic " + topic + " holds no message");
  if (options.rate_hz == 0.0 &&
      (all_zero ||
       static_cast<double>(stalled) > kMaxStalledScans * static_cast<double>(seen.messages - 1))) {
    throw LogError(path + ": " + topic + ": the stamps do not advance: " + std::to_string(stalled) +
                   " of " + std::to_string(seen.messages - 1) +
                   " consecutive scans carry the same or an earlier header.stamp than the scan "
                   "before (the driver does not stamp them); give --rate HZ, the scanner's rate, "
                   "to space the scans evenly in bag order");
  }
  std::stable_sort(stream.samples.begin(), stream.samples.end(),
                   [](const TimedSample& a, const TimedSample& b) { return a.t < b.t; });
  stream.geometry[options.modality] = *geometry;
  if (summary != nullptr)
    *summary = seen;
  return stream;
}

}  // namespace ratem::io
