#pragma once

// The intel CARMEN log's scans as LaserScans, for the ROS tests.

#include <string>
#include <vector>

#include "common/samples.h"
#include "io/carmen.h"
#include "io/rosbag_reader.h"

namespace ratem::testing {

inline const std::string kIntelLog =
    std::string(RATEM_SOURCE_DIR) + "/tests/data/radish-intel-corrected.log.gz";

// The intel log's 910 scans as LaserScans: header.stamp the log's time, the
// geometry the log's, range_min 0 so that every reading stays as it is.
// beams_factor > 1: each beam repeated that many times over the same span
// (720 beams for 4), for scans larger than one datagram.
inline std::vector<io::ros1::LaserScanFields> IntelScans(std::size_t beams_factor = 1) {
  io::CarmenOptions c;
  c.odom_modality.clear();
  const SampleStream log = io::ReadCarmen(kIntelLog, c);
  const scan::Geometry g = log.geometry.at("laser");
  std::vector<io::ros1::LaserScanFields> scans;
  for (const TimedSample& s : log.samples) {
    io::ros1::LaserScanFields f;
    f.stamp_s = s.t;
    f.frame_id = "laser";
    const auto n = static_cast<std::size_t>(s.values.size()) * beams_factor;
    f.angle_min = static_cast<float>(g.first_angle_rad);
    f.angle_increment = static_cast<float>(g.increment_rad / static_cast<double>(beams_factor));
    f.angle_max = f.angle_min + f.angle_increment * static_cast<float>(n - 1);
    f.range_min = 0.0F;
    f.range_max = static_cast<float>(g.max_range_m);
    for (std::size_t i = 0; i < n; ++i)
      f.ranges.push_back(static_cast<float>(s.values[static_cast<Eigen::Index>(i / beams_factor)]));
    scans.push_back(std::move(f));
  }
  return scans;
}

// The corrected pose of each of those scans.
inline std::vector<Pose> IntelPoses() {
  io::CarmenOptions c;
  c.odom_modality.clear();
  std::vector<Pose> poses;
  for (const TimedSample& s : io::ReadCarmen(kIntelLog, c).samples)
    poses.push_back(*s.pose);
  return poses;
}

}  // namespace ratem::testing
