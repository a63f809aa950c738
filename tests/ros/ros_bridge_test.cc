// The ROS 1 bridge: a rosmaster of the test's own on a
// free loopback port, a real ratemd, ratem-ros, and a roscpp node
// (ratem-ros-test-node) that publishes the intel log's LaserScans with the
// robot's pose as tf and subscribes the results and the map. Real processes,
// real topics, loopback only; each process is killed when its test ends.

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "harness.h"
#include "intel_scans.h"
#include "io/rosbag_reader.h"

namespace ratem::testing {
namespace {

using std::chrono::milliseconds;

// A free TCP port on 127.0.0.1 (bound once and released).
int FreeTcpPort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

bool Accepts(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  ::close(fd);
  return ok;
}

std::vector<Json> JsonLines(const fs::path& p) {
  std::vector<Json> lines;
  std::ifstream in(p);
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty())
      lines.push_back(Json::parse(line));
  }
  return lines;
}

// A ROS graph of the test's own: its rosmaster on a free port, its ROS home
// and logs in the test's directory (the environment the children inherit).
class RosBridgeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    master_port_ = FreeTcpPort();
    const std::string uri = "http://127.0.0.1:" + std::to_string(master_port_);
    ::setenv("ROS_MASTER_URI", uri.c_str(), 1);
    ::setenv("ROS_IP", "127.0.0.1", 1);
    ::unsetenv("ROS_HOSTNAME");
    ::setenv("ROS_HOME", (dir_.path() / "ros").c_str(), 1);
    ::setenv("ROS_LOG_DIR", (dir_.path() / "ros" / "log").c_str(), 1);
    master_ =
        std::make_unique<Process>(std::vector<std::string>{"/usr/bin/rosmaster", "--core", "-p",
                                                           std::to_string(master_port_)},
                                  dir_.path() / "rosmaster.log");
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(15);
    while (!Accepts(master_port_) && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(milliseconds(50));
    ASSERT_TRUE(Accepts(master_port_)) << master_->Log();
  }

  // The intel log's `n` scans from scan `first` on (beams x `factor`) as a
  // bag, and their poses as x,y,theta rows; returns the bag's path.
  std::string WriteScans(std::size_t n, std::size_t factor, const fs::path& poses,
                         std::size_t first = 0) {
    std::vector<io::ros1::LaserScanFields> scans = IntelScans(factor);
    scans.erase(scans.begin(), scans.begin() + static_cast<std::ptrdiff_t>(first));
    scans.resize(n);
    const std::string bag = (dir_.path() / ("scans-" + std::to_string(first) + ".bag")).string();
    io::ros1::WriteLaserScans(bag, "/scan", scans);
    std::ofstream out(poses);
    out.precision(17);
    out << "x,y,theta\n";
    const std::vector<Pose> p = IntelPoses();
    for (std::size_t i = first; i < first + n; ++i)
      out << p[i].x << ',' << p[i].y << ',' << p[i].theta << '\n';
    stamps_.clear();
    for (const auto& s : scans)
      stamps_.push_back(s.stamp_s);
    return bag;
  }

  std::unique_ptr<Process> StartLaserDaemon(const DaemonPorts& ports, int results_port) {
    // The inlier floor from 20 scans: their events come at once after it is
    // chosen, and a slower (sanitised) daemon busy with 100 would let the
    // fragments behind them expire.
    auto d = StartDaemon("laser", ports, {}, dir_.path(),
                         {"--input.use_sample_time=true", "--clustering.features=scan_match",
                          "--clustering.match_auto_scans=20",
                          "--output.to=127.0.0.1:" + std::to_string(results_port),
                          "--snapshot.path=" + (dir_.path() / "laser.snp").string()});
    EXPECT_FALSE(
        WaitFor(ports, dir_.path(), milliseconds(5000), [](const Json&) { return true; }).is_null())
        << d->Log();
    return d;
  }

  TempDir dir_;
  int master_port_ = 0;
  std::unique_ptr<Process> master_;
  std::vector<double> stamps_;
};

TEST_F(RosBridgeTest, ScansInResultsAndTheMapOut) {
  const DaemonPorts ports = FreePorts();
  const int results_port = FreeUdpPort();
  auto daemon = StartLaserDaemon(ports, results_port);
  const fs::path poses = dir_.path() / "poses.csv";
  constexpr std::size_t kScans = 400;
  const std::string bag = WriteScans(kScans, 1, poses);
  Process bridge({Binary("ratem-ros").string(), "--to", ports.input_address(), "--results-listen",
                  "127.0.0.1:" + std::to_string(results_port), "--fixed-frame", "map",
                  "--base-frame", "base_link", "--markers-hz", "5", "--stats-s", "5",
                  // The scans go 150 times faster than the log's time: tf for all of it.
                  "--tf-cache-s", "100000"},
                 dir_.path() / "ratem-ros.log");
  // rostopic reads the results through the generated Python module.
  const fs::path python = fs::path(RATEM_BINARY_DIR) / "daemons" / "ratem_msgs" / "python";
  std::unique_ptr<Process> echo;
  if (fs::exists(python / "ratem_msgs" / "msg" / "_Result.py")) {
    echo = std::make_unique<Process>(
        std::vector<std::string>{"env", "PYTHONPATH=" + python.string(), "/usr/bin/rostopic",
                                 "echo", "-n", "1", "/ratem/results"},
        dir_.path() / "rostopic.log");
  }
  const fs::path results = dir_.path() / "results.jsonl";
  const fs::path markers = dir_.path() / "markers.jsonl";
  const CommandResult node =
      RunCommand({Binary("ratem-ros-test-node").string(), "--bag", bag, "--poses", poses.string(),
                  "--rate", "50", "--expect-results", "--results-out", results.string(),
                  "--markers-out", markers.string(), "--quiet-s", "2", "--timeout-s", "40"},
                 dir_.path());
  ASSERT_EQ(node.code, 0) << node.out << bridge.Log();

  // Every scan reached the daemon, with its geometry.
  const Json s = Status(ports, dir_.path());
  ASSERT_FALSE(s.is_null()) << daemon->Log();
  EXPECT_EQ(Num(s, "samples_in"), kScans) << daemon->Log() << bridge.Log();
  EXPECT_EQ(Num(s, "inputs_rejected"), 0) << daemon->Log();

  // Every result on the topic, in order, with sane fields.
  const std::vector<Json> r = JsonLines(results);
  std::printf("bridge: %zu scans, %zu results, %s\n", kScans, r.size(), node.out.c_str());
  ASSERT_GT(r.size(), kScans / 3) << node.out << bridge.Log();
  const std::set<double> stamps(stamps_.begin(), stamps_.end());
  const double now =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  std::size_t recognised = 0;
  std::size_t predicted = 0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    const Json& m = r[i];
    EXPECT_EQ(Str(m, "modality"), "laser");
    EXPECT_EQ(Num(m, "sequence"), static_cast<double>(i + 1)) << "a result lost or reordered";
    EXPECT_EQ(Str(m, "frame"), "map");
    // Dated by the scan's stamp: the daemon takes the samples' own time.
    EXPECT_EQ(Num(m, "stamp"), Num(m, "t_s"));
    EXPECT_TRUE(stamps.count(Num(m, "t_s")) == 1) << m.dump();
    EXPECT_NEAR(Num(m, "wall_time_s"), now, 120.0);
    EXPECT_GE(Num(m, "activity"), 0.0);
    EXPECT_LE(Num(m, "activity"), 1.0);
    EXPECT_GE(Num(m, "confidence"), 0.0);
    EXPECT_LE(Num(m, "confidence"), 1.0);
    EXPECT_NE(m.at("map_id").get<std::uint64_t>(), 0u);
    EXPECT_LE(Num(m, "prediction_source"), 4);
    EXPECT_EQ(m.at("predicted").get<bool>(), Num(m, "prediction_source") != 0) << m.dump();
    ASSERT_TRUE(m.at("has_alignment").get<bool>()) << m.dump();  // scan_match
    EXPECT_GT(Num(m, "match_quality"), 0.0);
    EXPECT_LE(Num(m, "match_quality"), 1.0);
    EXPECT_LE(std::hypot(Num(m, "dx_m"), Num(m, "dy_m")), 1.0 + 1e-9);
    recognised += m.at("recognised").get<bool>() ? 1 : 0;
    predicted += m.at("predicted").get<bool>() ? 1 : 0;
  }
  std::printf("bridge: %zu recognised, %zu with a prediction\n", recognised, predicted);
  // From a scan's publication to its result on the topic, once the daemon
  // chose its inlier floor (the first 20 scans make their events at once
  // after it): LaserScan, ratem-ros, the sensor port, the daemon, its
  // output, ratem-ros, the results topic.
  std::vector<double> latency;
  for (const Json& m : r) {
    if (m.contains("latency_ms") && Num(m, "t_s") > stamps_.at(40))
      latency.push_back(Num(m, "latency_ms"));
  }
  ASSERT_GT(latency.size(), 50u);
  std::sort(latency.begin(), latency.end());
  std::printf(
      "bridge: scan to result latency over %zu results: median %.2f ms, p90 %.2f ms, "
      "max %.2f ms\n",
      latency.size(), latency[latency.size() / 2], latency[latency.size() * 9 / 10],
      latency.back());
  EXPECT_LT(latency[latency.size() / 2], 200.0);

  // The map: a sphere per receptor placed by tf at the robot's poses, the
  // lines between consecutive winners, the winner; in frame "map".
  const std::vector<Json> arrays = JsonLines(markers);
  ASSERT_FALSE(arrays.empty()) << bridge.Log();
  const Json& last = arrays.back();
  double min_x = 1e9, max_x = -1e9, min_y = 1e9, max_y = -1e9;
  {
    std::ifstream in(poses);
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) {
      const double x = std::stod(line.substr(0, line.find(',')));
      const double y = std::stod(line.substr(line.find(',') + 1));
      min_x = std::min(min_x, x);
      max_x = std::max(max_x, x);
      min_y = std::min(min_y, y);
      max_y = std::max(max_y, y);
    }
  }
  bool spheres = false, lines = false, winner = false;
  std::set<std::uint64_t> receptors;
  for (const Json& m : r)
    receptors.insert(m.at("receptor").get<std::uint64_t>());
  for (const Json& k : last.at("markers")) {
    EXPECT_EQ(Str(k, "frame"), "map");
    if (Str(k, "ns") == "laser/receptors") {
      spheres = true;
      EXPECT_EQ(Num(k, "type"), 7);  // SPHERE_LIST
      EXPECT_EQ(Num(k, "points"), static_cast<double>(receptors.size()));
      EXPECT_EQ(Num(k, "colors"), Num(k, "points"));
      // Each at a mean of the robot's positions: within the poses' box.
      EXPECT_GE(Num(k, "min_x"), min_x - 1e-6);
      EXPECT_LE(Num(k, "max_x"), max_x + 1e-6);
      EXPECT_GE(Num(k, "min_y"), min_y - 1e-6);
      EXPECT_LE(Num(k, "max_y"), max_y + 1e-6);
      EXPECT_GT(Num(k, "max_x") - Num(k, "min_x"), 1.0);  // spread over the map, not at 0
    } else if (Str(k, "ns") == "laser/transitions") {
      lines = true;
      EXPECT_EQ(Num(k, "type"), 5);  // LINE_LIST
      EXPECT_GT(Num(k, "points"), 0);
      EXPECT_EQ(static_cast<int>(Num(k, "points")) % 2, 0);
    } else if (Str(k, "ns") == "laser/winner") {
      winner = true;
      EXPECT_EQ(Num(k, "type"), 2);  // SPHERE
      EXPECT_EQ(Num(k, "action"), 0);
    }
  }
  EXPECT_TRUE(spheres && lines && winner) << last.dump();

  if (echo) {
    EXPECT_EQ(echo->Wait(milliseconds(10000)), 0) << echo->Log();
    EXPECT_NE(echo->Log().find("modality: \"laser\""), std::string::npos) << echo->Log();
    EXPECT_NE(echo->Log().find("sequence: "), std::string::npos) << echo->Log();
  }

  // A clean stop: the figures, exit 0.
  bridge.Signal(SIGINT);
  EXPECT_EQ(bridge.Wait(milliseconds(10000)), 0) << bridge.Log();
  const std::string log = bridge.Log();
  EXPECT_NE(
      log.find("scans " + std::to_string(kScans) + " in, " + std::to_string(kScans) + " sent"),
      std::string::npos)
      << log;
  EXPECT_NE(log.find("results " + std::to_string(r.size()) + " (0 lost"), std::string::npos) << log;
  EXPECT_NE(log.find("0 results unplaced"), std::string::npos) << log;
}

// Scans of 720 beams travel as fragments; without a frame the receptors are
// laid out in frame "ratem"; a cap on the receptors shown holds, counted.
TEST_F(RosBridgeTest, LargeScansAndALaidOutMapWithinItsCap) {
  const DaemonPorts ports = FreePorts();
  const int results_port = FreeUdpPort();
  auto daemon = StartLaserDaemon(ports, results_port);
  const fs::path poses = dir_.path() / "poses.csv";
  constexpr std::size_t kScans = 250;
  const std::string bag = WriteScans(kScans, 4, poses);
  Process bridge({Binary("ratem-ros").string(), "--to", ports.input_address(), "--results-listen",
                  "127.0.0.1:" + std::to_string(results_port), "--max-receptors", "20",
                  "--max-lines", "15", "--markers-hz", "5"},
                 dir_.path() / "ratem-ros.log");
  const fs::path results = dir_.path() / "results.jsonl";
  const fs::path markers = dir_.path() / "markers.jsonl";
  const CommandResult node =
      RunCommand({Binary("ratem-ros-test-node").string(), "--bag", bag, "--rate", "50",
                  "--expect-results", "--results-out", results.string(), "--markers-out",
                  markers.string(), "--quiet-s", "2", "--timeout-s", "40"},
                 dir_.path());
  ASSERT_EQ(node.code, 0) << node.out << bridge.Log();
  const Json s = Status(ports, dir_.path());
  ASSERT_FALSE(s.is_null()) << daemon->Log();
  EXPECT_EQ(Num(s, "samples_in"), kScans) << daemon->Log() << bridge.Log();
  EXPECT_EQ(Num(s, "inputs_rejected"), 0) << daemon->Log();
  const std::vector<Json> r = JsonLines(results);
  ASSERT_GT(r.size(), 50u) << bridge.Log();
  std::set<std::uint64_t> receptors;
  for (const Json& m : r) {
    receptors.insert(m.at("receptor").get<std::uint64_t>());
    EXPECT_EQ(Str(m, "frame"), "ratem");
  }
  ASSERT_GT(receptors.size(), 20u);
  const std::vector<Json> arrays = JsonLines(markers);
  ASSERT_FALSE(arrays.empty());
  for (const Json& k : arrays.back().at("markers")) {
    EXPECT_EQ(Str(k, "frame"), "ratem");
    if (Str(k, "ns") == "laser/receptors") {
      EXPECT_EQ(Num(k, "points"), 20);
    } else if (Str(k, "ns") == "laser/transitions") {
      EXPECT_LE(Num(k, "points"), 30);
    }
  }
  bridge.Signal(SIGTERM);
  EXPECT_EQ(bridge.Wait(milliseconds(10000)), 0) << bridge.Log();
  const std::string log = bridge.Log();
  EXPECT_NE(log.find(std::to_string(kScans) + " sent (" + std::to_string(kScans) + " as fragments"),
            std::string::npos)
      << log;
  // Each receptor past the cap dropped (one that comes back and goes again
  // twice), and the lines past theirs.
  const std::size_t at = log.rfind("markers: 20 receptors, 15 lines, ");
  ASSERT_NE(at, std::string::npos) << log;
  std::istringstream figures(log.substr(at + 33));
  std::size_t receptors_dropped = 0;
  std::string word;
  std::size_t lines_dropped = 0;
  figures >> receptors_dropped >> word >> word >> lines_dropped;
  EXPECT_GE(receptors_dropped, receptors.size() - 20) << log;
  EXPECT_GT(lines_dropped, 0u) << log;
}

// Nothing listens on --to and nothing answers: both said, exit 1.
TEST_F(RosBridgeTest, SaysWhenNothingListensAndNothingAnswers) {
  const fs::path poses = dir_.path() / "poses.csv";
  const std::string bag = WriteScans(60, 1, poses);
  const int nothing = FreeUdpPort();
  Process bridge(
      {Binary("ratem-ros").string(), "--to", "127.0.0.1:" + std::to_string(nothing),
       "--results-listen", "127.0.0.1:" + std::to_string(FreeUdpPort()), "--no-answer-s", "1"},
      dir_.path() / "ratem-ros.log");
  const CommandResult node = RunCommand({Binary("ratem-ros-test-node").string(), "--bag", bag,
                                         "--rate", "20", "--quiet-s", "2", "--timeout-s", "20"},
                                        dir_.path());
  ASSERT_EQ(node.code, 0) << node.out << bridge.Log();
  bridge.Signal(SIGINT);
  EXPECT_EQ(bridge.Wait(milliseconds(10000)), 1) << bridge.Log();
  const std::string log = bridge.Log();
  EXPECT_NE(log.find("error: nothing listens on 127.0.0.1:" + std::to_string(nothing) +
                     " (connection refused)"),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("error: the daemon never answered"), std::string::npos) << log;
}

TEST_F(RosBridgeTest, NoScansAndNoAnswerAreSaid) {
  // A daemon that listens but sends its results elsewhere: the scans go,
  // no result comes, and ratem-ros says so.
  const DaemonPorts ports = FreePorts();
  auto daemon = StartLaserDaemon(ports, FreeUdpPort());
  const fs::path poses = dir_.path() / "poses.csv";
  const std::string bag = WriteScans(60, 1, poses);
  const int results_port = FreeUdpPort();
  Process bridge({Binary("ratem-ros").string(), "--to", ports.input_address(), "--results-listen",
                  "127.0.0.1:" + std::to_string(results_port), "--no-answer-s", "1"},
                 dir_.path() / "ratem-ros.log");
  // No scans for a while first.
  std::this_thread::sleep_for(milliseconds(2500));
  const CommandResult node = RunCommand({Binary("ratem-ros-test-node").string(), "--bag", bag,
                                         "--rate", "20", "--quiet-s", "2", "--timeout-s", "20"},
                                        dir_.path());
  ASSERT_EQ(node.code, 0) << node.out << bridge.Log();
  bridge.Signal(SIGINT);
  EXPECT_EQ(bridge.Wait(milliseconds(10000)), 1) << bridge.Log();
  const std::string log = bridge.Log();
  EXPECT_NE(log.find("warning: no LaserScan on /scan"), std::string::npos) << log;
  EXPECT_NE(log.find("error: no result from the daemon"), std::string::npos) << log;
  EXPECT_NE(log.find("does its output.to name 127.0.0.1:" + std::to_string(results_port)),
            std::string::npos)
      << log;
  EXPECT_EQ(log.find("nothing listens"), std::string::npos) << log;
}

// Under keys: the scans go sealed in sessions under --key-file, the results
// come in sessions under --output-key-file; without that key ratem-ros says
// why nothing comes. With identities (--identity, --accept) as well.
TEST_F(RosBridgeTest, KeyedBothWaysAndAMissingKeySaidByName) {
  const fs::path key = dir_.path() / "ratem.key";
  ASSERT_EQ(RunCommand({Binary("ratemctl").string(), "keygen", key.string()}, dir_.path()).code, 0);
  const fs::path laser_id = dir_.path() / "laser.id", bridge_id = dir_.path() / "bridge.id",
                 listener_id = dir_.path() / "listener.id";
  for (const auto& [name, file] : {std::pair{"laser", laser_id}, std::pair{"bridge", bridge_id},
                                   std::pair{"listener", listener_id}}) {
    ASSERT_EQ(RunCommand({Binary("ratemctl").string(), "keygen", "--identity", name, file.string()},
                         dir_.path())
                  .code,
              0);
  }
  const std::string laser_pub = laser_id.string() + ".pub",
                    bridge_pub = bridge_id.string() + ".pub";
  const DaemonPorts ports = FreePorts();
  const int results_port = FreeUdpPort();
  auto daemon = StartDaemon(
      "laser", ports, {}, dir_.path(),
      {"--input.use_sample_time=true", "--clustering.features=scan_match",
       "--clustering.match_auto_scans=20", "--input.key_file=" + key.string(),
       "--output.key_file=" + key.string(), "--output.to=127.0.0.1:" + std::to_string(results_port),
       "--snapshot.path=" + (dir_.path() / "laser.snp").string()});
  ASSERT_FALSE(
      WaitFor(ports, dir_.path(), milliseconds(5000), [](const Json&) { return true; }).is_null())
      << daemon->Log();
  const fs::path poses = dir_.path() / "poses.csv";
  const std::string listen = "127.0.0.1:" + std::to_string(results_port);
  // Each run with scans after the last run's: the daemon takes no sample
  // time twice.
  std::size_t first = 0;
  const auto run = [&](const std::vector<std::string>& keys, const fs::path& results) {
    const std::string bag = WriteScans(80, 1, poses, first);
    first += 80;
    std::vector<std::string> argv = {Binary("ratem-ros").string(),
                                     "--to",
                                     ports.input_address(),
                                     "--results-listen",
                                     listen,
                                     "--no-answer-s",
                                     "2"};
    argv.insert(argv.end(), keys.begin(), keys.end());
    auto bridge = std::make_unique<Process>(argv, dir_.path() / (results.stem().string() + ".log"));
    const CommandResult node =
        RunCommand({Binary("ratem-ros-test-node").string(), "--bag", bag, "--rate", "40",
                    "--results-out", results.string(), "--quiet-s", "3", "--timeout-s", "20"},
                   dir_.path());
    EXPECT_EQ(node.code, 0) << node.out << bridge->Log();
    bridge->Signal(SIGINT);
    EXPECT_GE(bridge->Wait(milliseconds(10000)), 0);
    return bridge;
  };
  // The right keys: scans taken, results read.
  auto keyed = run({"--key-file", key.string(), "--output-key-file", key.string()},
                   dir_.path() / "keyed.jsonl");
  EXPECT_GT(JsonLines(dir_.path() / "keyed.jsonl").size(), 20u) << keyed->Log();
  EXPECT_EQ(keyed->Wait(milliseconds(0)), 0) << keyed->Log();
  const Json s = Status(ports, dir_.path());
  ASSERT_FALSE(s.is_null());
  EXPECT_EQ(Num(s, "samples_in"), 80) << daemon->Log();
  EXPECT_EQ(Num(s, "sealed_dropped"), 0) << daemon->Log();
  EXPECT_NE(keyed->Log().find(" datagrams sealed"), std::string::npos) << keyed->Log();
  EXPECT_EQ(keyed->Log().find(", 0 datagrams sealed"), std::string::npos) << keyed->Log();
  // The results' key missing: nothing taken, and said why.
  auto unkeyed = run({"--key-file", key.string()}, dir_.path() / "unkeyed.jsonl");
  EXPECT_TRUE(JsonLines(dir_.path() / "unkeyed.jsonl").empty());
  EXPECT_EQ(unkeyed->Wait(milliseconds(0)), 1) << unkeyed->Log();
  const std::string log = unkeyed->Log();
  EXPECT_NE(log.find("error: no result from the daemon"), std::string::npos) << log;
  EXPECT_NE(log.find("the daemon's results come in sessions"), std::string::npos) << log;

  // Identities: the daemon's own, the bridge's listed for its scans, another
  // of the bridge's for its results (--results-identity).
  daemon->Signal(SIGTERM);
  ASSERT_EQ(daemon->Wait(milliseconds(10000)), 0) << daemon->Log();
  daemon =
      StartDaemon("laser", ports, {}, dir_.path(),
                  {"--input.use_sample_time=true", "--clustering.features=scan_match",
                   "--clustering.match_auto_scans=20", "--identity.key_file=" + laser_id.string(),
                   "--input.sensor_keys=" + bridge_pub,
                   "--output.listener_keys=" + listener_id.string() + ".pub",
                   "--output.to=127.0.0.1:" + std::to_string(results_port),
                   "--snapshot.path=" + (dir_.path() / "laser-id.snp").string()});
  ASSERT_FALSE(
      WaitFor(ports, dir_.path(), milliseconds(5000), [](const Json&) { return true; }).is_null())
      << daemon->Log();
  auto identified = run({"--identity", bridge_id.string(), "--results-identity",
                         listener_id.string(), "--accept", laser_pub},
                        dir_.path() / "identified.jsonl");
  std::printf("ratem-ros --identity: %zu results\n",
              JsonLines(dir_.path() / "identified.jsonl").size());
  EXPECT_GT(JsonLines(dir_.path() / "identified.jsonl").size(), 20u) << identified->Log();
  EXPECT_EQ(identified->Wait(milliseconds(0)), 0) << identified->Log();
  EXPECT_EQ(Num(Status(ports, dir_.path()), "samples_in"), 80) << daemon->Log();
  // The bridge does not accept the daemon's key: its answer refused, said.
  auto stranger = run({"--identity", bridge_id.string(), "--accept", bridge_pub},
                      dir_.path() / "stranger.jsonl");
  EXPECT_TRUE(JsonLines(dir_.path() / "stranger.jsonl").empty());
  EXPECT_EQ(stranger->Wait(milliseconds(0)), 1) << stranger->Log();
  EXPECT_NE(stranger->Log().find("error: no handshake answer from " + ports.input_address()),
            std::string::npos)
      << stranger->Log();
  EXPECT_NE(stranger->Log().find("is its .pub among --accept?"), std::string::npos)
      << stranger->Log();
}

// A daemon that dates inputs on arrival: its results' t_s is its own clock,
// so ratem-ros stamps them by the daemon's wall clock.
TEST_F(RosBridgeTest, ResultsOfADaemonOnItsOwnClockAreStampedByItsWallClock) {
  const DaemonPorts ports = FreePorts();
  const int results_port = FreeUdpPort();
  auto daemon = StartDaemon("laser", ports, {}, dir_.path(),
                            {"--clustering.features=scan_match", "--clustering.match_auto_scans=20",
                             "--output.to=127.0.0.1:" + std::to_string(results_port),
                             "--snapshot.path=" + (dir_.path() / "laser.snp").string()});
  ASSERT_FALSE(
      WaitFor(ports, dir_.path(), milliseconds(5000), [](const Json&) { return true; }).is_null())
      << daemon->Log();
  const fs::path poses = dir_.path() / "poses.csv";
  const std::string bag = WriteScans(80, 1, poses);
  Process bridge({Binary("ratem-ros").string(), "--to", ports.input_address(), "--results-listen",
                  "127.0.0.1:" + std::to_string(results_port)},
                 dir_.path() / "ratem-ros.log");
  const fs::path results = dir_.path() / "results.jsonl";
  const CommandResult node = RunCommand(
      {Binary("ratem-ros-test-node").string(), "--bag", bag, "--rate", "40", "--expect-results",
       "--results-out", results.string(), "--quiet-s", "2", "--timeout-s", "20"},
      dir_.path());
  ASSERT_EQ(node.code, 0) << node.out << bridge.Log();
  const std::vector<Json> r = JsonLines(results);
  ASSERT_GT(r.size(), 20u) << bridge.Log();
  const std::set<double> stamps(stamps_.begin(), stamps_.end());
  for (const Json& m : r) {
    EXPECT_EQ(Num(m, "stamp"), Num(m, "wall_time_s")) << m.dump();
    EXPECT_EQ(stamps.count(Num(m, "t_s")), 0u) << m.dump();
  }
}

TEST(RosBridgeUsage, BadArgumentsExitTwo) {
  TempDir dir;
  const std::string ros = Binary("ratem-ros").string();
  EXPECT_EQ(RunCommand({ros}, dir.path()).code, 2);  // --to is required
  CommandResult r = RunCommand({ros, "--to", "nowhere"}, dir.path());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--to 'nowhere' is not HOST:PORT"), std::string::npos) << r.out;
  r = RunCommand({ros, "--to", "127.0.0.1:9", "--results-listen", "localhost:9"}, dir.path());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("is not an IP address"), std::string::npos) << r.out;
  r = RunCommand({ros, "--to", "127.0.0.1:9", "--fixed-frame", "map"}, dir.path());
  EXPECT_EQ(r.code, 2) << r.out;
  r = RunCommand({ros, "--to", "127.0.0.1:9", "--stamp", "later"}, dir.path());
  EXPECT_EQ(r.code, 2) << r.out;
  r = RunCommand({ros, "--to", "127.0.0.1:9", "--key-file", (dir.path() / "none.key").string()},
                 dir.path());
  EXPECT_EQ(r.code, 1) << r.out;  // a key file that cannot be read: a run-time failure
  // --identity goes with --accept, and not with a shared key.
  r = RunCommand({ros, "--to", "127.0.0.1:9", "--identity", (dir.path() / "none.id").string()},
                 dir.path());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--identity needs --accept PUBFILE"), std::string::npos) << r.out;
  r = RunCommand({ros, "--to", "127.0.0.1:9", "--identity", "a.id", "--accept", "b.pub",
                  "--results-listen", "127.0.0.1:9", "--output-key-file", "c.key"},
                 dir.path());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--identity and --output-key-file are two ways"), std::string::npos)
      << r.out;
  r = RunCommand({ros, "--to", "127.0.0.1:9", "--results-identity", "a.id"}, dir.path());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--results-identity goes with --identity and --results-listen"),
            std::string::npos)
      << r.out;
}

}  // namespace
}  // namespace ratem::testing
