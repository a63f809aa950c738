#pragma once

// sensor_msgs/LaserScan to and from io::ros1::LaserScanFields. Includes ROS
// message headers: C++17 code only (io/rosbag_reader.h says why).

#include <sensor_msgs/LaserScan.h>

#include "io/rosbag_reader.h"

namespace ratem::io::ros1 {

LaserScanFields ToFields(const sensor_msgs::LaserScan& scan);
sensor_msgs::LaserScan ToMessage(const LaserScanFields& fields);

}  // namespace ratem::io::ros1
