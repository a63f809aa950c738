#pragma once

// The ROS side of the bag input and of ratem-ros's scans. ROS 1's message
// headers do not compile as C++20 (they need std::allocator<void>::rebind,
// gone in C++20), so the code that includes them is C++17 and this
// interface holds plain types only: C++20 code includes it, and
// io/ros_laser_scan.h converts to and from the ROS message.

#include <cstddef>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace ratem::io::ros1 {

// The ROS type name of the scans read.
inline constexpr const char* kLaserScanType = "sensor_msgs/LaserScan";

// The fields of a sensor_msgs/LaserScan (header.stamp in seconds).
struct LaserScanFields {
  double stamp_s = 0.0;
  std::string frame_id;
  float angle_min = 0.0F;
  float angle_max = 0.0F;
  float angle_increment = 0.0F;
  float time_increment = 0.0F;
  float scan_time = 0.0F;
  float range_min = 0.0F;
  float range_max = 0.0F;
  std::vector<float> ranges;
  std::vector<float> intensities;
};

// A bag that cannot be read as asked; the message names the file.
class BagError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Calls `each` for every sensor_msgs/LaserScan message of `topic` (as given,
// or with the leading slash of a ROS name) in a ROS 1 bag, in the bag's
// order, with its index from 0. Returns the topic's name in the bag. Throws
// BagError for a file that is missing or not a readable bag, a topic the bag
// does not have or that holds another type (both messages list the bag's
// LaserScan topics), and a message that does not deserialise as a LaserScan.
std::string ForEachLaserScan(const std::string& path, const std::string& topic,
                             const std::function<void(const LaserScanFields&, std::size_t)>& each);

// Writes `scans` to a new ROS 1 bag (replacing `path`) as sensor_msgs/LaserScan
// messages on `topic`, scan i recorded at record_s[i] (seconds), or at its
// stamp where record_s is shorter. Throws BagError.
void WriteLaserScans(const std::string& path, const std::string& topic,
                     const std::vector<LaserScanFields>& scans,
                     const std::vector<double>& record_s = {});

}  // namespace ratem::io::ros1
