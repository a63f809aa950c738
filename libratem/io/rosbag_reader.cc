// C++17: includes ROS 1's headers (io/rosbag_reader.h says why).

#include "io/rosbag_reader.h"

#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <filesystem>
#include <set>
#include <system_error>

#include "io/ros_laser_scan.h"

namespace ratem::io::ros1 {
namespace {

// "/a, /b" or "none".
std::string List(const std::set<std::string>& names) {
  if (names.empty())
    return "none";
  std::string text;
  for (const std::string& n : names)
    text += (text.empty() ? "" : ", ") + n;
  return text;
}

// The members that sensor_msgs::LaserScan and LaserScanFields name alike
// (all but the header), from `from` to `to`.
template <class From, class To>
void CopyBeams(const From& from, To& to) {
  to.angle_min = from.angle_min;
  to.angle_max = from.angle_max;
  to.angle_increment = from.angle_increment;
  to.time_increment = from.time_increment;
  to.scan_time = from.scan_time;
  to.range_min = from.range_min;
  to.range_max = from.range_max;
  to.ranges = from.ranges;
  to.intensities = from.intensities;
}

}  // namespace

LaserScanFields ToFields(const sensor_msgs::LaserScan& scan) {
  LaserScanFields f;
  f.stamp_s = scan.header.stamp.toSec();
  f.frame_id = scan.header.frame_id;
  CopyBeams(scan, f);
  return f;
}

sensor_msgs::LaserScan ToMessage(const LaserScanFields& f) {
  sensor_msgs::LaserScan scan;
  scan.header.stamp.fromSec(f.stamp_s);
  scan.header.frame_id = f.frame_id;
  CopyBeams(f, scan);
  return scan;
}

std::string ForEachLaserScan(const std::string& path, const std::string& topic,
                             const std::function<void(const LaserScanFields&, std::size_t)>& each) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw BagError(path + ": no such file");
  rosbag::Bag bag;
  try {
    bag.open(path, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    throw BagError(path + ": not a readable ROS 1 bag: " + e.what());
  }
  std::set<std::string> scan_topics;
  std::string found;
  std::string found_type;
  {
    rosbag::View all(bag);
    for (const rosbag::ConnectionInfo* c : all.getConnections()) {
      if (c->datatype == kLaserScanType)
        scan_topics.insert(c->topic);
      if (c->topic == topic || c->topic == "/" + topic) {
        found = c->topic;
        found_type = c->datatype;
      }
    }
  }
  if (found.empty()) {
    throw BagError(path + ": no topic " + topic + " in the bag; its " + kLaserScanType +
                   " topics: " + List(scan_topics));
  }
  if (found_type != kLaserScanType) {
    throw BagError(path + ": topic " + found + " holds " + found_type + ", not " + kLaserScanType +
                   "; the bag's " + kLaserScanType + " topics: " + List(scan_topics));
  }
  std::size_t index = 0;
  try {
    rosbag::View view(bag, rosbag::TopicQuery(found));
    for (const rosbag::MessageInstance& m : view) {
      const sensor_msgs::LaserScan::ConstPtr scan = m.instantiate<sensor_msgs::LaserScan>();
      if (!scan) {
        throw BagError(path + ": " + found + ": message " + std::to_string(index + 1) + ": not a " +
                       kLaserScanType + " (its MD5 sum differs)");
      }
      each(ToFields(*scan), index);
      ++index;
    }
  } catch (const rosbag::BagException& e) {
    throw BagError(path + ": " + found + ": message " + std::to_string(index + 1) +
                   ": cannot read the bag: " + e.what());
  } catch (const ros::Exception& e) {
    throw BagError(path + ": " + found + ": message " + std::to_string(index + 1) +
                   ": cannot deserialise: " + e.what());
  }
  return found;
}

void WriteLaserScans(const std::string& path, const std::string& topic,
                     const std::vector<LaserScanFields>& scans,
                     const std::vector<double>& record_s) {
  try {
    rosbag::Bag bag;
    bag.open(path, rosbag::bagmode::Write);
    for (std::size_t i = 0; i < scans.size(); ++i) {
      const sensor_msgs::LaserScan scan = ToMessage(scans[i]);
      ros::Time at = scan.header.stamp;
      if (i < record_s.size())
        at.fromSec(record_s[i]);
      // A bag refuses 0 as a record time: its earliest is 1 ns.
      if (at.isZero())
        at = ros::Time(0, 1);
      bag.write(topic, at, scan);
    }
    bag.close();
  } catch (const rosbag::BagException& e) {
    throw BagError(path + ": cannot write the bag: " + e.what());
  } catch (const ros::Exception& e) {
    throw BagError(path + ": cannot write the bag: " + e.what());
  }
}

}  // namespace ratem::io::ros1
