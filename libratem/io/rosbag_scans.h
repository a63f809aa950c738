#pragma once

// ROS 1 LaserScans as ratem samples: the rules ratem-ros applies to a live
// scan and ReadRosbagScans to the scans of a bag. Built only where the ROS
// packages are (RATEM_HAVE_ROS; scripts/deps.sh installs them); C++20, on
// the plain fields of io/rosbag_reader.h.

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "common/samples.h"
#include "io/rosbag_reader.h"
#include "scan/geometry.h"

namespace ratem::io {

// The beam geometry of a LaserScan: beam i at angle_min + i *
// angle_increment, no return at range_max.
scan::Geometry LaserScanGeometry(const ros1::LaserScanFields& scan);

// Why a LaserScan cannot be a ratem sample, or nullopt: no ranges, more than
// net::kMaxScanValues (4096), a range_min or range_max that is not finite,
// or a geometry scan::GeometryProblem refuses (range_max in (0.01, 1000], the
// beams within 360 degrees, increment nonzero).
std::optional<std::string> LaserScanProblem(const ros1::LaserScanFields& scan);

// The ranges of a LaserScan as a sample's values, into `values` (resized):
// each range as it is, except one that is NaN, infinite, below range_min or
// above range_max, which becomes range_max (no return: the driver saw
// nothing there). Returns how many were replaced.
std::size_t LaserScanValues(const ros1::LaserScanFields& scan, std::vector<float>& values);

// The scan's angle from first beam to last in degrees, at most 360 (a full
// circle): clustering.scan_fov_deg of the pairs front ends.
double LaserScanFovDeg(const ros1::LaserScanFields& scan);

struct RosbagOptions {
  std::string topic = "/scan";     // a topic of sensor_msgs/LaserScan messages
  std::string modality = "laser";  // the modality of the stream
  // > 0: the stamps are ignored and the scans spaced evenly in bag order,
  // scan j at j / rate_hz seconds. 0: header.stamp, which must advance.
  double rate_hz = 0.0;
};

// What ReadRosbagScans saw besides the samples.
struct RosbagSummary {
  std::size_t messages = 0;         // LaserScan messages read
  std::size_t ranges_replaced = 0;  // ranges made range_max (LaserScanValues)
};

// Reads the sensor_msgs/LaserScan messages of `options.topic` from a ROS 1
// bag (rosbag_storage, ros1::ForEachLaserScan) as the samples of one modality, `options.modality`:
// values by LaserScanValues, t the header's stamp in seconds (or by
// rate_hz), no pose, the stream's geometry LaserScanGeometry and its
// scan_fov_deg LaserScanFovDeg of the first scan. Samples are sorted by time
// (equal times keep the bag's order). Throws LogError (io/lines.h) naming
// the file for: a file that is missing or not a readable bag; a topic the
// bag does not have, or that holds another type (both messages list the
// bag's LaserScan topics); no message on the topic; a scan LaserScanProblem
// refuses, or one whose beam count or geometry differs from the first scan's
// (naming the message by its index from 1); and stamps that do not advance
// (more than io::kMaxStalledScans of consecutive scans, or all zero), whose
// message names --rate HZ. Throws std::invalid_argument for an invalid
// modality name or rate_hz.
SampleStream ReadRosbagScans(const std::string& path, const RosbagOptions& options = {},
                             RosbagSummary* summary = nullptr);

}  // namespace ratem::io
