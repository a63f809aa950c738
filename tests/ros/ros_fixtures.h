#pragma once

// What the ROS tests need of ROS beyond the project's own code, behind plain
// types: ROS 1's headers compile as C++17 only (io/rosbag_reader.h), the
// tests as C++20.

#include <cstddef>
#include <string>

namespace ratem::testing::ros1 {

// Writes a bag holding `n` std_msgs/String messages on `topic`.
void WriteStringBag(const std::string& path, const std::string& topic, std::size_t n);

}  // namespace ratem::testing::ros1
