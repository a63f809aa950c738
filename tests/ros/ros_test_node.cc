// ratem-ros-test-node: the robot of the ratem-ros tests, a roscpp node of its
// own. Publishes the LaserScans of a bag on a topic (and, from a poses file,
// the robot's pose as tf at each scan's stamp), records every ratem_msgs/Result
// and visualization_msgs/MarkerArray it receives as JSON lines, and exits once
// the results have gone quiet. C++17 (ROS 1's headers do not compile as C++20).
//
// Exit codes: 0 done; 2 usage; 3 nobody subscribed to the scans (or, with
// --expect-results, nobody published results) within --connect-s.

#include <ratem_msgs/Result.h>
#include <ros/ros.h>
#include <sensor_msgs/LaserScan.h>
#include <tf2_msgs/TFMessage.h>
#include <visualization_msgs/MarkerArray.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "io/ros_laser_scan.h"
#include "io/rosbag_reader.h"

namespace {

using Json = nlohmann::json;
using Clock = std::chrono::steady_clock;

struct PoseRow {
  double x = 0.0;
  double y = 0.0;
  double theta = 0.0;
};

// x,y,theta per line (a header line first).
std::vector<PoseRow> ReadPoses(const std::string& path) {
  std::vector<PoseRow> poses;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream s(line);
    PoseRow p;
    s >> p.x >> p.y >> p.theta;
    poses.push_back(p);
  }
  return poses;
}

Json ResultJson(const ratem_msgs::Result& m) {
  Json j;
  j["stamp"] = m.header.stamp.toSec();
  j["frame"] = m.header.frame_id;
  j["modality"] = m.modality;
  j["instance"] = m.instance;
  j["sequence"] = m.sequence;
  j["map_id"] = m.map_id;
  j["event"] = m.event;
  j["receptor"] = m.receptor;
  j["activity"] = m.activity;
  j["recognised"] = static_cast<bool>(m.recognised);
  j["t_s"] = m.t_s;
  j["wall_time_s"] = m.wall_time_s;
  j["h"] = m.h;
  j["predicted"] = static_cast<bool>(m.predicted);
  j["predicted_receptor"] = m.predicted_receptor;
  j["predicted_event"] = m.predicted_event;
  j["predicted_t_s"] = m.predicted_t_s;
  j["predicted_tolerance_s"] = m.predicted_tolerance_s;
  j["confidence"] = m.confidence;
  j["prediction_source"] = m.prediction_source;
  j["has_forecast"] = static_cast<bool>(m.has_forecast);
  j["forecast_event"] = m.forecast_event;
  j["has_alignment"] = static_cast<bool>(m.has_alignment);
  j["dx_m"] = m.dx_m;
  j["dy_m"] = m.dy_m;
  j["dtheta_rad"] = m.dtheta_rad;
  j["match_quality"] = m.match_quality;
  return j;
}

Json MarkersJson(const visualization_msgs::MarkerArray& a) {
  Json markers = Json::array();
  for (const visualization_msgs::Marker& k : a.markers) {
    Json j;
    j["ns"] = k.ns;
    j["id"] = k.id;
    j["type"] = k.type;
    j["action"] = k.action;
    j["frame"] = k.header.frame_id;
    j["points"] = k.points.size();
    j["colors"] = k.colors.size();
    j["x"] = k.pose.position.x;
    j["y"] = k.pose.position.y;
    if (!k.points.empty()) {
      double min_x = k.points[0].x, max_x = min_x, min_y = k.points[0].y, max_y = min_y;
      for (const geometry_msgs::Point& p : k.points) {
        min_x = std::min(min_x, p.x);
        max_x = std::max(max_x, p.x);
        min_y = std::min(min_y, p.y);
        max_y = std::max(max_y, p.y);
      }
      j["min_x"] = min_x;
      j["max_x"] = max_x;
      j["min_y"] = min_y;
      j["max_y"] = max_y;
    }
    markers.push_back(j);
  }
  return Json{{"markers", markers}};
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "ratem_ros_test_node",
            ros::init_options::NoSigintHandler | ros::init_options::AnonymousName);
  std::string bag;
  std::string topic = "/scan";
  std::string poses_file;
  std::string fixed_frame = "map";
  std::string base_frame = "base_link";
  std::string results_topic = "/ratem/results";
  std::string markers_topic = "/ratem/markers";
  std::string results_out;
  std::string markers_out;
  std::size_t count = 0;
  double rate_hz = 50.0;
  double quiet_s = 3.0;
  double timeout_s = 40.0;
  double connect_s = 20.0;
  bool expect_results = false;
  CLI::App app{"ratem-ros-test-node: a robot for the ratem-ros tests"};
  app.add_option("--bag", bag, "LaserScans to publish")->required();
  app.add_option("--topic", topic, "their topic");
  app.add_option("--count", count, "publish the first N scans (0: all)");
  app.add_option("--rate", rate_hz, "scans a second");
  app.add_option("--poses", poses_file, "x,y,theta per scan: published as tf");
  app.add_option("--fixed-frame", fixed_frame, "tf parent");
  app.add_option("--base-frame", base_frame, "tf child");
  app.add_option("--results-topic", results_topic, "ratem_msgs/Result topic");
  app.add_option("--markers-topic", markers_topic, "MarkerArray topic");
  app.add_option("--results-out", results_out, "JSON lines of the results received");
  app.add_option("--markers-out", markers_out, "JSON lines of the marker arrays received");
  app.add_flag("--expect-results", expect_results,
               "wait for a publisher of the results before publishing");
  app.add_option("--quiet-s", quiet_s, "after the last scan, stop once no result came this long");
  app.add_option("--timeout-s", timeout_s, "stop after this long in all");
  app.add_option("--connect-s", connect_s, "wait this long for the subscribers");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }

  std::vector<ratem::io::ros1::LaserScanFields> scans;
  ratem::io::ros1::ForEachLaserScan(bag, topic,
                                    [&](const ratem::io::ros1::LaserScanFields& f, std::size_t) {
                                      if (count == 0 || scans.size() < count)
                                        scans.push_back(f);
                                    });
  const std::vector<PoseRow> poses =
      poses_file.empty() ? std::vector<PoseRow>{} : ReadPoses(poses_file);

  ros::NodeHandle nh;
  std::mutex mutex;
  std::vector<Json> results;
  std::vector<Json> arrays;
  // When each scan went, by its stamp: a result dated by one has a latency.
  std::map<double, Clock::time_point> sent_at;
  Clock::time_point last_result = Clock::now();
  const ros::Subscriber rs = nh.subscribe<ratem_msgs::Result>(
      results_topic, 10000, [&](const ratem_msgs::Result::ConstPtr& m) {
        std::lock_guard<std::mutex> lock(mutex);
        Json j = ResultJson(*m);
        const auto sent = sent_at.find(m->t_s);
        if (sent != sent_at.end()) {
          j["latency_ms"] =
              std::chrono::duration<double, std::milli>(Clock::now() - sent->second).count();
        }
        results.push_back(std::move(j));
        last_result = Clock::now();
      });
  const ros::Subscriber ms = nh.subscribe<visualization_msgs::MarkerArray>(
      markers_topic, 100, [&](const visualization_msgs::MarkerArray::ConstPtr& a) {
        std::lock_guard<std::mutex> lock(mutex);
        arrays.push_back(MarkersJson(*a));
      });
  ros::Publisher scan_pub = nh.advertise<sensor_msgs::LaserScan>(topic, 100);
  ros::Publisher tf_pub = nh.advertise<tf2_msgs::TFMessage>("/tf", 100);
  ros::AsyncSpinner spinner(1);
  spinner.start();

  // The subscribers first: a message published before they connect is lost.
  const Clock::time_point start = Clock::now();
  const auto connected = [&] {
    return scan_pub.getNumSubscribers() > 0 && (poses.empty() || tf_pub.getNumSubscribers() > 0) &&
           (!expect_results || rs.getNumPublishers() > 0);
  };
  while (!connected()) {
    if (std::chrono::duration<double>(Clock::now() - start).count() > connect_s) {
      std::cerr << "ratem-ros-test-node: nobody connected in " << connect_s << " s (scan "
                << "subscribers " << scan_pub.getNumSubscribers() << ", tf subscribers "
                << tf_pub.getNumSubscribers() << ", result publishers " << rs.getNumPublishers()
                << ")\n";
      return 3;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));

  ros::WallRate rate(rate_hz);
  for (std::size_t i = 0; i < scans.size() && ros::ok(); ++i) {
    const sensor_msgs::LaserScan scan = ratem::io::ros1::ToMessage(scans[i]);
    if (i < poses.size()) {
      tf2_msgs::TFMessage tf;
      geometry_msgs::TransformStamped t;
      t.header.stamp = scan.header.stamp;
      t.header.frame_id = fixed_frame;
      t.child_frame_id = base_frame;
      t.transform.translation.x = poses[i].x;
      t.transform.translation.y = poses[i].y;
      t.transform.rotation.z = std::sin(poses[i].theta / 2.0);
      t.transform.rotation.w = std::cos(poses[i].theta / 2.0);
      tf.transforms.push_back(t);
      tf_pub.publish(tf);
    }
    {
      std::lock_guard<std::mutex> lock(mutex);
      sent_at[scans[i].stamp_s] = Clock::now();
    }
    scan_pub.publish(scan);
    rate.sleep();
  }
  {
    std::lock_guard<std::mutex> lock(mutex);
    last_result = std::max(last_result, Clock::now());
  }
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::lock_guard<std::mutex> lock(mutex);
    const Clock::time_point now = Clock::now();
    if (std::chrono::duration<double>(now - last_result).count() > quiet_s ||
        std::chrono::duration<double>(now - start).count() > timeout_s)
      break;
  }
  spinner.stop();
  std::lock_guard<std::mutex> lock(mutex);
  if (!results_out.empty()) {
    std::ofstream out(results_out);
    for (const Json& j : results)
      out << j.dump() << "\n";
  }
  if (!markers_out.empty()) {
    std::ofstream out(markers_out);
    for (const Json& j : arrays)
      out << j.dump() << "\n";
  }
  std::cerr << "ratem-ros-test-node: published " << scans.size() << " scans, received "
            << results.size() << " results and " << arrays.size() << " marker arrays\n";
  ros::shutdown();
  return 0;
}
