// ratem-ros: the bridge between ROS 1 and a ratemd daemon. Feeds the
// daemon's sensor port with the sensor_msgs/LaserScan messages of a topic,
// publishes each of the daemon's results as a ratem_msgs/Result, and the map
// as a visualization_msgs/MarkerArray for rviz, each receptor placed by the
// robot's pose from tf when a frame is given.
//
// C++17, as the code that includes ROS 1's headers must be
// (libratem/io/rosbag_reader.h); the ratem wire is in link.cc.

#include <ratem_msgs/Result.h>
#include <ros/ros.h>
#include <sensor_msgs/LaserScan.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>
#include <visualization_msgs/MarkerArray.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <boost/asio.hpp>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <deque>
#include <iostream>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "cli_checks.h"
#include "io/ros_laser_scan.h"
#include "link.h"
#include "markers.h"
#include "tool_main.h"

namespace ratem::rosbridge {
namespace {

using Clock = std::chrono::steady_clock;

// How a result's header.stamp is chosen.
enum class StampMode { kAuto, kSample, kWall };

struct Options {
  std::string topic = "/scan";
  std::string to;
  std::string key_file;
  std::string identity_file;
  std::string results_identity_file;
  std::vector<std::string> accept_files;
  std::string results_listen;
  std::string output_key_file;
  std::string results_topic = "/ratem/results";
  std::string markers_topic = "/ratem/markers";
  std::string fixed_frame;
  std::string base_frame = "base_link";
  std::string stamp = "auto";
  std::size_t max_receptors = 5000;
  std::size_t max_lines = 10000;
  double markers_hz = 2.0;
  double no_answer_s = 10.0;
  double tf_timeout_s = 0.2;
  double tf_cache_s = 300.0;
  double stats_s = 30.0;
  double sphere_m = 0.3;
};

// Seconds since `t`.
double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

std::string Seconds(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f s", s);
  return b;
}

void Say(const std::string& text) {
  std::cerr << "ratem-ros: " << text << std::endl;
}

// The stamps of the scans sent lately: a result whose t_s is one of them is
// dated by the sensor's clock (the daemon's input.use_sample_time).
class RecentStamps {
 public:
  void Add(double t) {
    std::lock_guard<std::mutex> lock(mutex_);
    stamps_.push_back(t);
    if (stamps_.size() > kKept)
      stamps_.pop_front();
  }
  bool Contains(double t) const {
    std::lock_guard<std::mutex> lock(mutex_);
    return std::find(stamps_.rbegin(), stamps_.rend(), t) != stamps_.rend();
  }

 private:
  static constexpr std::size_t kKept = 1024;
  mutable std::mutex mutex_;
  std::deque<double> stamps_;
};

ratem_msgs::Result ToMessage(const ResultFields& f) {
  ratem_msgs::Result m;
  m.modality = f.modality;
  m.instance = f.instance;
  m.sequence = f.sequence;
  m.map_id = f.map_id;
  m.event = f.event;
  m.receptor = f.receptor;
  m.activity = f.activity;
  m.recognised = f.recognised;
  m.t_s = f.t_s;
  m.wall_time_s = f.wall_time_s;
  m.h = f.h;
  m.predicted = f.predicted;
  m.predicted_receptor = f.predicted_receptor;
  m.predicted_event = f.predicted_event;
  m.predicted_t_s = f.predicted_t_s;
  m.predicted_tolerance_s = f.predicted_tolerance_s;
  m.confidence = f.confidence;
  m.prediction_source = f.prediction_source;
  m.has_forecast = f.has_forecast;
  m.forecast_event = f.forecast_event;
  m.has_alignment = f.has_alignment;
  m.dx_m = f.dx_m;
  m.dy_m = f.dy_m;
  m.dtheta_rad = f.dtheta_rad;
  m.match_quality = f.match_quality;
  return m;
}

// The bridge: its links, publishers and what it has seen.
class Bridge {
 public:
  Bridge(const Options& o, std::unique_ptr<SensorLink> sensor, std::unique_ptr<ResultLink> results)
      : o_(o), sensor_(std::move(sensor)), results_(std::move(results)) {
    MarkerMap::Options m;
    m.frame = o.fixed_frame.empty() ? "ratem" : o.fixed_frame;
    m.layout = o.fixed_frame.empty();
    m.max_receptors = o.max_receptors;
    m.max_lines = o.max_lines;
    m.sphere_m = o.sphere_m;
    markers_ = std::make_unique<MarkerMap>(m);
    stamp_ = o.stamp == "sample" ? StampMode::kSample
             : o.stamp == "wall" ? StampMode::kWall
                                 : StampMode::kAuto;
  }

  void Start(ros::NodeHandle& nh) {
    scans_ = nh.subscribe(o_.topic, 50, &Bridge::OnScan, this);
    if (results_) {
      results_pub_ = nh.advertise<ratem_msgs::Result>(o_.results_topic, 1000);
      // Latched: an rviz started later gets the map at once.
      markers_pub_ = nh.advertise<visualization_msgs::MarkerArray>(o_.markers_topic, 1, true);
      if (!o_.fixed_frame.empty()) {
        tf_ = std::make_unique<tf2_ros::Buffer>(ros::Duration(o_.tf_cache_s));
        tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_);
      }
      receiver_ = std::thread([this] { ReceiveResults(); });
      marker_timer_ = nh.createWallTimer(ros::WallDuration(1.0 / o_.markers_hz),
                                         [this](const ros::WallTimerEvent&) { PublishMarkers(); });
    }
    check_timer_ =
        nh.createWallTimer(ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) { Check(); });
    std::ostringstream s;
    s << "LaserScans of " << nh.resolveName(o_.topic) << " to " << sensor_->address();
    if (results_) {
      s << "; results from " << o_.results_listen << " on " << nh.resolveName(o_.results_topic)
        << ", markers on " << nh.resolveName(o_.markers_topic) << " in frame "
        << (o_.fixed_frame.empty() ? "ratem (laid out: no --fixed-frame)"
                                   : o_.fixed_frame + " at " + o_.base_frame + "'s pose from tf");
    }
    Say(s.str());
  }

  // After ros::spin: stops the receiver, says what happened; the exit code.
  int Finish() {
    stopping_ = true;
    if (receiver_.joinable())
      receiver_.join();
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    sensor_->PollRefused();
    Say(Summary());
    int code = 0;
    const SensorLink::Counters c = sensor_->counters();
    if (c.scans > 0 && sensor_->refusing()) {
      Say("error: nothing listens on " + sensor_->address() +
          " (connection refused), the last scan's datagrams among the " +
          std::to_string(c.refused) + " refused");
      code = 1;
    } else if (c.scans_sent > 0) {
      if (const std::optional<std::string> no_session = sensor_->NoSession()) {
        Say("error: " + *no_session);
        code = 1;
      }
    }
    if (results_ && c.scans_sent > 0 && results_->counters().results == 0 && first_sent_ &&
        Since(*first_sent_) >= o_.no_answer_s) {
      Say("error: the daemon never answered on " + o_.results_listen);
      code = 1;
    }
    return code;
  }

 private:
  void OnScan(const sensor_msgs::LaserScan::ConstPtr& scan) {
    if (!first_scan_)
      first_scan_ = Clock::now();
    const ratem::io::ros1::LaserScanFields f = ratem::io::ros1::ToFields(*scan);
    // Before the send: its result may come back before Send returns.
    stamps_.Add(f.stamp_s);
    const std::optional<std::string> problem = sensor_->Send(f);
    if (!problem) {
      if (!first_sent_)
        first_sent_ = Clock::now();
      if (said_refused_) {
        Say(sensor_->address() + " takes scans again");
        said_refused_ = false;
      }
      return;
    }
    if (sensor_->refusing()) {
      if (!said_refused_) {
        Say("error: nothing listens on " + sensor_->address() +
            " (connection refused): is the daemon running, and is --to its input.listen?");
        said_refused_ = true;
      }
      return;
    }
    // A scan that is no sample: said once a minute, counted.
    if (!said_invalid_ || Since(*said_invalid_) > 60.0) {
      Say("warning: a LaserScan of " + o_.topic + " was not sent: " + *problem + " (" +
          std::to_string(sensor_->counters().scans_invalid) + " so far)");
      said_invalid_ = Clock::now();
    }
  }

  // The result thread: each result published as it comes, then placed on
  // the map (with tf, once the robot's pose at its time is known).
  void ReceiveResults() {
    while (!stopping_ && ros::ok()) {
      const std::optional<ResultFields> r =
          results_->Receive(std::chrono::milliseconds(pending_.empty() ? 100 : 10));
      if (r) {
        got_result_ = true;
        ratem_msgs::Result m = ToMessage(*r);
        m.header.stamp = Stamp(*r);
        m.header.frame_id = o_.fixed_frame.empty() ? "ratem" : o_.fixed_frame;
        results_pub_.publish(m);
        if (tf_) {
          pending_.push_back(Pending{*r, m.header.stamp, Clock::now()});
        } else {
          std::lock_guard<std::mutex> lock(markers_mutex_);
          markers_->Add(r->modality, r->map_id, r->receptor, r->recognised, std::nullopt);
        }
      }
      Place();
    }
  }

  // Places the results waiting for the robot's pose, in the order they came:
  // each at --base-frame's position in --fixed-frame at its time, or, when
  // tf has none within --tf-timeout-s, unplaced (said once a minute,
  // counted). Never waits: the next results are received meanwhile.
  void Place() {
    while (!pending_.empty()) {
      const Pending& p = pending_.front();
      std::string error;
      std::optional<MarkerMap::Point> where;
      if (tf_->canTransform(o_.fixed_frame, o_.base_frame, p.stamp, &error)) {
        try {
          const geometry_msgs::TransformStamped t =
              tf_->lookupTransform(o_.fixed_frame, o_.base_frame, p.stamp);
          where = MarkerMap::Point{t.transform.translation.x, t.transform.translation.y};
        } catch (const tf2::TransformException& e) {
          error = e.what();
        }
      }
      if (!where && Since(p.came) < o_.tf_timeout_s && pending_.size() < kMaxPending)
        return;  // tf may still bring it
      if (!where) {
        ++tf_misses_;
        if (!said_tf_ || Since(*said_tf_) > 60.0) {
          Say("warning: no transform " + o_.fixed_frame + " <- " + o_.base_frame + " at " +
              std::to_string(p.stamp.toSec()) + " (" + std::to_string(tf_misses_) +
              " results unplaced so far): " + error);
          said_tf_ = Clock::now();
        }
      }
      {
        std::lock_guard<std::mutex> lock(markers_mutex_);
        markers_->Add(p.result.modality, p.result.map_id, p.result.receptor, p.result.recognised,
                      where);
      }
      pending_.pop_front();
    }
  }

  // The result's time as a ROS time (--stamp).
  ros::Time Stamp(const ResultFields& r) {
    const bool sample =
        stamp_ == StampMode::kSample || (stamp_ == StampMode::kAuto && stamps_.Contains(r.t_s));
    ros::Time t;
    if (sample && r.t_s > 0.0) {
      t.fromSec(r.t_s);
    } else if (r.wall_time_s > 0.0) {
      t.fromSec(r.wall_time_s);
    } else {
      t = ros::Time::now();
    }
    return t;
  }

  void PublishMarkers() {
    visualization_msgs::MarkerArray array;
    {
      std::lock_guard<std::mutex> lock(markers_mutex_);
      if (!markers_->changed())
        return;
      array = markers_->Markers(ros::Time(0));
    }
    markers_pub_.publish(array);
    ++marker_arrays_;
  }

  // Once a second: a port where nothing listens, a daemon that does not
  // answer, a topic without scans, and the figures now and then.
  void Check() {
    if (sensor_->PollRefused() && !said_refused_) {
      Say("error: nothing listens on " + sensor_->address() +
          " (connection refused): is the daemon running, and is --to its input.listen?");
      said_refused_ = true;
    }
    if (first_sent_ && !said_no_session_ && Since(*first_sent_) >= o_.no_answer_s) {
      if (const std::optional<std::string> no_session = sensor_->NoSession()) {
        Say("error: " + *no_session);
        said_no_session_ = true;
      }
    }
    if (!first_scan_ && !said_no_scans_ && Since(start_) >= o_.no_answer_s) {
      Say("warning: no LaserScan on " + ros::names::resolve(o_.topic) + " in " +
          Seconds(Since(start_)) + " (is anything publishing it? rostopic info " +
          ros::names::resolve(o_.topic) + ")");
      said_no_scans_ = true;
    }
    if (results_ && first_sent_ && !got_result_ && !said_no_answer_ &&
        Since(*first_sent_) >= o_.no_answer_s) {
      std::string s = "error: no result from the daemon " + Seconds(Since(*first_sent_)) +
                      " after the first scan went to " + sensor_->address() +
                      ": does its output.to name " + o_.results_listen + "?";
      const ResultLink::Counters rc = results_->counters();
      if (rc.refused > 0) {
        s += " " + std::to_string(rc.refused) + " datagrams on " + o_.results_listen +
             " were refused (first: " + results_->first_refusal() + ")";
      }
      const std::string problem = results_->SessionProblem();
      if (!problem.empty())
        s += " Sessions on " + o_.results_listen + ": " + problem + ".";
      Say(s);
      said_no_answer_ = true;
    }
    if (got_result_ && said_no_answer_) {
      Say("the daemon answers now");
      said_no_answer_ = false;
    }
    if (Since(last_stats_) >= o_.stats_s) {
      last_stats_ = Clock::now();
      const std::string s = Summary();
      if (s != last_summary_)
        Say(s);
      last_summary_ = s;
    }
  }

  std::string Summary() const {
    const SensorLink::Counters c = sensor_->counters();
    std::ostringstream s;
    s << "scans " << c.scans << " in, " << c.scans_sent << " sent (" << c.scans_fragmented
      << " as fragments, " << c.datagrams << " datagrams), " << c.scans_invalid << " not samples, "
      << c.refused << " refused, " << c.ranges_replaced << " ranges without a return";
    if (c.sessions)
      s << ", " << c.sealed << " datagrams sealed";
    if (results_) {
      const ResultLink::Counters r = results_->counters();
      MarkerMap::Counters m;
      {
        std::lock_guard<std::mutex> lock(markers_mutex_);
        m = markers_->counters();
      }
      s << "; results " << r.results << " (" << r.lost << " lost, " << r.refused
        << " refused datagrams";
      if (r.sessions)
        s << " of which " << r.unsealed << " unsealed";
      s << ", " << r.senders_forgotten << " senders forgotten); markers: " << m.receptors
        << " receptors, " << m.lines << " lines, " << m.receptors_dropped << " receptors and "
        << m.lines_dropped << " lines dropped by the caps, " << m.maps_reset << " maps reset, "
        << m.results_unplaced << " results unplaced, " << marker_arrays_.load()
        << " arrays published";
    }
    return s.str();
  }

  // A result waiting for the robot's pose at its time.
  struct Pending {
    ResultFields result;
    ros::Time stamp;
    Clock::time_point came;
  };
  // The most results waiting for tf; past it the oldest goes unplaced.
  static constexpr std::size_t kMaxPending = 10000;

  const Options o_;
  std::deque<Pending> pending_;  // the result thread's
  std::unique_ptr<SensorLink> sensor_;
  std::unique_ptr<ResultLink> results_;
  std::unique_ptr<MarkerMap> markers_;
  mutable std::mutex markers_mutex_;
  StampMode stamp_ = StampMode::kAuto;
  RecentStamps stamps_;
  ros::Subscriber scans_;
  ros::Publisher results_pub_;
  ros::Publisher markers_pub_;
  ros::WallTimer marker_timer_;
  ros::WallTimer check_timer_;
  std::unique_ptr<tf2_ros::Buffer> tf_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  std::thread receiver_;
  std::atomic<bool> stopping_{false};
  std::atomic<std::uint64_t> marker_arrays_{0};
  std::uint64_t tf_misses_ = 0;
  const Clock::time_point start_ = Clock::now();
  Clock::time_point last_stats_ = Clock::now();
  std::string last_summary_;
  std::optional<Clock::time_point> first_scan_;
  std::optional<Clock::time_point> first_sent_;
  std::atomic<bool> got_result_{false};
  std::optional<Clock::time_point> said_invalid_;
  std::optional<Clock::time_point> said_tf_;
  bool said_refused_ = false;
  bool said_no_session_ = false;
  bool said_no_scans_ = false;
  bool said_no_answer_ = false;
};

// The bridge's main: returns its exit code.
int Run(int argc, char** argv) {
  // ROS takes its own arguments (name:=value remappings, __name:=...) first.
  ros::init(argc, argv, "ratem_ros", ros::init_options::NoSigintHandler);
  Options o;
  CLI::App app{
      "ratem-ros: feeds a ratemd daemon's sensor port with the sensor_msgs/LaserScan messages of\n"
      "a topic, and publishes the daemon's results (ratem_msgs/Result) and its map\n"
      "(visualization_msgs/MarkerArray) for rviz. ROS remappings (name:=value) are taken too."};
  app.add_option("--topic", o.topic, "the LaserScan topic")->capture_default_str();
  app.add_option("--to", o.to, "HOST:PORT of the daemon's sensor port (its input.listen)")
      ->required();
  app.add_option("--key-file", o.key_file,
                 "the daemon's input.key_file (the shared-key mode): the scans go sealed in a "
                 "session under it, sent as ratem-ros");
  app.add_option("--identity", o.identity_file,
                 "this bridge's secret identity file (ratemctl keygen --identity NAME FILE): the "
                 "scans go sealed in a session, sent as NAME, and results are taken in sessions "
                 "only; the daemon lists FILE.pub in input.sensor_keys and output.listener_keys");
  app.add_option("--results-identity", o.results_identity_file,
                 "with --identity: another identity file for the results (the daemon lists its "
                 ".pub in output.listener_keys)");
  app.add_option("--accept", o.accept_files,
                 "with --identity: the daemon's public identity file (the .pub of its "
                 "identity.key_file) (may repeat)");
  app.add_option("--results-listen", o.results_listen,
                 "HOST:PORT (numeric) where the results come: the daemon's output.to names it; "
                 "without it, no results or markers are published");
  app.add_option("--output-key-file", o.output_key_file,
                 "the daemon's output.key_file (the shared-key mode): results are taken in "
                 "sessions under it only");
  app.add_option("--results-topic", o.results_topic, "where each result goes (ratem_msgs/Result)")
      ->capture_default_str();
  app.add_option("--markers-topic", o.markers_topic,
                 "where the map goes (visualization_msgs/MarkerArray, latched)")
      ->capture_default_str();
  app.add_option("--fixed-frame", o.fixed_frame,
                 "place each receptor at --base-frame's position in this frame (tf) at its "
                 "results' times; without it receptors are laid out in frame 'ratem'");
  app.add_option("--base-frame", o.base_frame, "the robot's frame, with --fixed-frame")
      ->capture_default_str();
  app.add_option("--stamp", o.stamp,
                 "a result's header.stamp: auto (the scan's stamp when the daemon dates inputs by "
                 "it, input.use_sample_time, else the daemon's wall clock), sample (its t_s), or "
                 "wall (its wall_time_s)")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "sample", "wall"}));
  app.add_option("--max-receptors", o.max_receptors,
                 "receptors shown at most; past it the least recently won goes (counted)")
      ->capture_default_str()
      ->check(CLI::Range(std::size_t{1}, std::size_t{1000000}));
  app.add_option("--max-lines", o.max_lines,
                 "lines between consecutive winners shown at most; past it the least recently "
                 "used goes (counted)")
      ->capture_default_str()
      ->check(CLI::Range(std::size_t{1}, std::size_t{1000000}));
  ratem::tools::AddPositiveOption(app, "--sphere-m", o.sphere_m, "a receptor's sphere, metres");
  ratem::tools::AddPositiveOption(app, "--markers-hz", o.markers_hz,
                                  "map publications a second at most");
  ratem::tools::AddPositiveOption(
      app, "--no-answer-s", o.no_answer_s,
      "say so when no result (or no scan) has come this many seconds after the first "
      "scan (the start)");
  ratem::tools::AddPositiveOption(
      app, "--tf-timeout-s", o.tf_timeout_s,
      "wait this long for the transform at a result's time before leaving it unplaced");
  ratem::tools::AddPositiveOption(
      app, "--tf-cache-s", o.tf_cache_s,
      "seconds of transforms kept, in the stamps' time (a bag played N times faster "
      "than real time needs N times more)");
  ratem::tools::AddPositiveOption(app, "--stats-s", o.stats_s,
                                  "print the figures this often (when they changed)");
  if (const std::optional<int> code = ratem::tools::ParseCommandLine(app, argc, argv, "ratem-ros"))
    return *code;
  if (!o.identity_file.empty() && (!o.key_file.empty() || !o.output_key_file.empty())) {
    Say(std::string("--identity and ") + (o.key_file.empty() ? "--output-key-file" : "--key-file") +
        " are two ways to key the sessions: give one (--identity with --accept, or the shared "
        "keys alone)");
    return ratem::tools::kExitUsage;
  }
  if (!o.results_identity_file.empty() && (o.identity_file.empty() || o.results_listen.empty())) {
    Say("--results-identity goes with --identity and --results-listen");
    return ratem::tools::kExitUsage;
  }
  if (!o.fixed_frame.empty() && o.results_listen.empty()) {
    Say("--fixed-frame places the results' receptors: give --results-listen too");
    return ratem::tools::kExitUsage;
  }

  std::unique_ptr<SensorLink> sensor;
  std::unique_ptr<ResultLink> results;
  try {
    LinkKeys input;
    input.identity_file = o.identity_file;
    input.accept_files = o.accept_files;
    input.key_file = o.key_file;
    input.key_flag = "--key-file";
    LinkKeys output = input;
    if (!o.results_identity_file.empty())
      output.identity_file = o.results_identity_file;
    output.key_file = o.output_key_file;
    output.key_flag = "--output-key-file";
    sensor = std::make_unique<SensorLink>(o.to, input);
    if (!o.results_listen.empty())
      results = std::make_unique<ResultLink>(o.results_listen, output);
  } catch (const std::invalid_argument& e) {
    Say(e.what());
    return ratem::tools::kExitUsage;
  } catch (const std::exception& e) {
    Say(e.what());
    return ratem::tools::kExitFailure;
  }

  if (!ros::master::check()) {
    Say("waiting for the ROS master at " + ros::master::getURI() + " (ROS_MASTER_URI)");
  }
  // SIGINT and SIGTERM shut ROS down, so that ros::spin returns: caught
  // through asio on a thread of their own, as the spinner holds this one.
  boost::asio::io_context signal_io;
  const ratem::tools::StopSignals signals(signal_io, [](int) { ros::requestShutdown(); });
  std::thread signal_thread([&signal_io] { signal_io.run(); });
  std::optional<int> code;
  try {
    ros::NodeHandle nh;
    Bridge bridge(o, std::move(sensor), std::move(results));
    bridge.Start(nh);
    ros::spin();
    code = bridge.Finish();
  } catch (const std::exception& e) {
    Say(e.what());
  }
  signal_io.stop();
  signal_thread.join();
  if (!code)
    return ratem::tools::kExitFailure;
  ros::shutdown();
  return *code;
}

}  // namespace
}  // namespace ratem::rosbridge

int main(int argc, char** argv) {
  return ratem::rosbridge::Run(argc, argv);
}
