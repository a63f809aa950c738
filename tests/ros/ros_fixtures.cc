// C++17: includes ROS 1's headers.

#include "ros_fixtures.h"

#include <rosbag/bag.h>
#include <std_msgs/String.h>

namespace ratem::testing::ros1 {

void WriteStringBag(const std::string& path, const std::string& topic, std::size_t n) {
  rosbag::Bag bag;
  bag.open(path, rosbag::bagmode::Write);
  for (std::size_t i = 0; i < n; ++i) {
    std_msgs::String m;
    m.data = "message " + std::to_string(i);
    bag.write(topic, ros::Time(1.0 + static_cast<double>(i)), m);
  }
  bag.close();
}

}  // namespace ratem::testing::ros1
