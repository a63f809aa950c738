// ROS 1 bags: the LaserScan rules, ReadRosbagScans and its
// errors, and a round trip: the intel CARMEN log written as a bag gives
// ratem-sim --rosbag the events ratem-sim --carmen gives, and ratem-feed
// --rosbag sends its scans (and scans of more than 315 beams, as fragments)
// to a real ratemd.

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "harness.h"
#include "intel_scans.h"
#include "io/carmen.h"
#include "io/rosbag_reader.h"
#include "io/rosbag_scans.h"
#include "ros_fixtures.h"

namespace ratem::testing {
namespace {

using io::ros1::LaserScanFields;
using std::chrono::milliseconds;

const std::string& kIntel = kIntelLog;

LaserScanFields Scan(double stamp, std::vector<float> ranges) {
  LaserScanFields f;
  f.stamp_s = stamp;
  f.frame_id = "laser";
  f.angle_min = -1.5F;
  f.angle_increment = 0.01F;
  f.angle_max = f.angle_min + f.angle_increment * static_cast<float>(ranges.size() - 1);
  f.range_min = 0.1F;
  f.range_max = 30.0F;
  f.ranges = std::move(ranges);
  return f;
}

std::vector<std::vector<std::string>> CsvRows(const fs::path& p) {
  std::vector<std::vector<std::string>> rows;
  std::ifstream in(p);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> fields;
    std::stringstream s(line);
    std::string f;
    while (std::getline(s, f, ','))
      fields.push_back(f);
    if (!line.empty() && line.back() == ',')
      fields.emplace_back();
    rows.push_back(std::move(fields));
  }
  return rows;
}

TEST(LaserScanRules, RangesWithoutAReturnBecomeRangeMax) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const LaserScanFields s = Scan(1.0, {1.0F, nan, inf, -inf, 0.05F, 30.0F, 30.5F, 0.1F});
  std::vector<float> v;
  EXPECT_EQ(io::LaserScanValues(s, v), 5u);
  EXPECT_EQ(v, (std::vector<float>{1.0F, 30.0F, 30.0F, 30.0F, 30.0F, 30.0F, 30.0F, 0.1F}));
  const scan::Geometry g = io::LaserScanGeometry(s);
  EXPECT_EQ(g.first_angle_rad, static_cast<double>(-1.5F));
  EXPECT_EQ(g.increment_rad, static_cast<double>(0.01F));
  EXPECT_EQ(g.max_range_m, 30.0);
  EXPECT_NEAR(io::LaserScanFovDeg(s), 7 * 0.01 * 180 / std::numbers::pi, 1e-4);
  EXPECT_FALSE(io::LaserScanProblem(s));

  LaserScanFields empty = s;
  empty.ranges.clear();
  EXPECT_TRUE(io::LaserScanProblem(empty));
  LaserScanFields huge = Scan(1.0, std::vector<float>(4097, 1.0F));
  huge.angle_increment = 0.001F;
  ASSERT_TRUE(io::LaserScanProblem(huge));
  EXPECT_NE(io::LaserScanProblem(huge)->find("at most 4096"), std::string::npos);
  LaserScanFields no_max = s;
  no_max.range_max = inf;
  EXPECT_TRUE(io::LaserScanProblem(no_max));
  LaserScanFields flat = s;
  flat.angle_increment = 0.0F;
  EXPECT_TRUE(io::LaserScanProblem(flat));
}

TEST(ReadRosbagScans, TheScansOfATopicWithTheirGeometry) {
  TempDir dir;
  const std::string bag = (dir.path() / "scans.bag").string();
  // 40 scans 0.1 s apart, the second and third stamped out of the bag's
  // order, as a driver may stamp them: sorted by time. Scan i's first range
  // is (i + 1) / 2; the last scan holds a NaN.
  std::vector<LaserScanFields> scans;
  std::vector<double> recorded;
  for (int i = 0; i < 40; ++i) {
    scans.push_back(Scan(10.0 + 0.1 * i, {0.5F * static_cast<float>(i + 1), 2, 3}));
    recorded.push_back(20.0 + 0.1 * i);
  }
  std::swap(scans[1], scans[2]);
  scans.back().ranges[1] = std::numeric_limits<float>::quiet_NaN();
  io::ros1::WriteLaserScans(bag, "/scan", scans, recorded);
  io::RosbagSummary seen;
  const SampleStream s = io::ReadRosbagScans(bag, {}, &seen);
  EXPECT_EQ(seen.messages, 40u);
  EXPECT_EQ(seen.ranges_replaced, 1u);
  ASSERT_EQ(s.modalities, std::vector<std::string>{"laser"});
  ASSERT_EQ(s.samples.size(), 40u);
  for (int i = 0; i < 40; ++i) {
    EXPECT_NEAR(s.samples[i].t, 10.0 + 0.1 * i, 1e-9);
    EXPECT_EQ(s.samples[i].values[0], 0.5 * (i + 1));
  }
  EXPECT_EQ(s.samples[39].values[1], 30.0);
  EXPECT_FALSE(s.samples[0].pose);
  EXPECT_EQ(s.geometry.at("laser"), io::LaserScanGeometry(scans[0]));
  EXPECT_TRUE(s.scan_fov_deg.contains("laser"));

  // The topic without its leading slash, another modality, and --rate: the
  // bag's order.
  io::RosbagOptions o;
  o.topic = "scan";
  o.modality = "front";
  o.rate_hz = 2.0;
  const SampleStream r = io::ReadRosbagScans(bag, o);
  ASSERT_EQ(r.samples.size(), 40u);
  EXPECT_EQ(r.modalities, std::vector<std::string>{"front"});
  EXPECT_EQ(r.samples[1].t, 0.5);
  EXPECT_EQ(r.samples[1].values[0], 1.5);
}

// The message of a LogError ReadRosbagScans throws, or "" when it reads.
std::string ErrorOf(const std::string& bag, const io::RosbagOptions& o = {}) {
  try {
    io::ReadRosbagScans(bag, o);
  } catch (const io::LogError& e) {
    return e.what();
  }
  return "";
}

TEST(ReadRosbagScans, ErrorsNameTheFileTheTopicAndTheRemedy) {
  TempDir dir;
  const std::string bag = (dir.path() / "scans.bag").string();
  io::ros1::WriteLaserScans(bag, "/base_scan", {Scan(1.0, {1, 2}), Scan(2.0, {1, 2})});
  std::string e = ErrorOf(bag);
  EXPECT_NE(e.find(bag + ": no topic /scan in the bag"), std::string::npos) << e;
  EXPECT_NE(e.find("sensor_msgs/LaserScan topics: /base_scan"), std::string::npos) << e;

  const std::string strings = (dir.path() / "strings.bag").string();
  ros1::WriteStringBag(strings, "/scan", 3);
  e = ErrorOf(strings);
  EXPECT_NE(e.find("topic /scan holds std_msgs/String, not sensor_msgs/LaserScan"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("LaserScan topics: none"), std::string::npos) << e;

  e = ErrorOf((dir.path() / "missing.bag").string());
  EXPECT_NE(e.find("missing.bag: no such file"), std::string::npos) << e;
  e = ErrorOf(dir.Write("text.bag", "not a bag\n"));
  EXPECT_NE(e.find("text.bag: not a readable ROS 1 bag"), std::string::npos) << e;

  const std::string changes = (dir.path() / "changes.bag").string();
  io::ros1::WriteLaserScans(changes, "/scan", {Scan(1.0, {1, 2}), Scan(2.0, {1, 2, 3})});
  e = ErrorOf(changes);
  EXPECT_NE(e.find("/scan: message 2: a scan of 3 beams"), std::string::npos) << e;

  const std::string zero = (dir.path() / "zero.bag").string();
  io::ros1::WriteLaserScans(zero, "/scan", {Scan(0.0, {1, 2}), Scan(0.0, {1, 2})});
  e = ErrorOf(zero);
  EXPECT_NE(e.find("the stamps do not advance"), std::string::npos) << e;
  EXPECT_NE(e.find("--rate HZ"), std::string::npos) << e;
  io::RosbagOptions rate;
  rate.rate_hz = 10.0;
  EXPECT_EQ(ErrorOf(zero, rate), "");

  const std::string bad = (dir.path() / "bad.bag").string();
  LaserScanFields flat = Scan(1.0, {1, 2});
  flat.angle_increment = 0.0F;
  io::ros1::WriteLaserScans(bad, "/scan", {flat});
  e = ErrorOf(bad);
  EXPECT_NE(e.find("message 1: angle_min, angle_increment, range_max: the beam increment is 0"),
            std::string::npos)
      << e;
}

TEST(RosbagCli, RatemSimAndRatemFeedSayWhatIsWrong) {
  TempDir dir;
  const std::string bag = (dir.path() / "scans.bag").string();
  io::ros1::WriteLaserScans(bag, "/front", {Scan(1.0, {1, 2}), Scan(2.0, {1, 2})});
  CommandResult r = RunCommand({Binary("ratem-sim").string(), "--rosbag", bag}, dir.path());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("no topic /scan in the bag; its sensor_msgs/LaserScan topics: /front"),
            std::string::npos)
      << r.out;
  r = RunCommand({Binary("ratem-feed").string(), "--rosbag", bag, "--to", "laser=127.0.0.1:9"},
                 dir.path());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("LaserScan topics: /front"), std::string::npos) << r.out;
  r = RunCommand({Binary("ratem-sim").string(), "--carmen", kIntel, "--topic", "/scan"},
                 dir.path());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--topic goes with --rosbag"), std::string::npos) << r.out;
  r = RunCommand({Binary("ratem-feed").string(), "--rosbag", bag, "--carmen", kIntel, "--to",
                  "laser=127.0.0.1:9"},
                 dir.path());
  EXPECT_EQ(r.code, 2) << r.out;
}

// Every column of a trace row but the pose (x, y), which the bag does not carry.
std::vector<std::string> WithoutPose(std::vector<std::string> row,
                                     const std::vector<std::string>& header) {
  std::vector<std::string> kept;
  for (std::size_t i = 0; i < row.size() && i < header.size(); ++i) {
    if (header[i] != "x" && header[i] != "y")
      kept.push_back(row[i]);
  }
  return kept;
}

// `scans` as a CARMEN log of ROBOTLASER1 lines with `poses`, every number
// written exactly (17 digits): the same scans as the bag holds, float32
// values and angles and nanosecond stamps included.
void WriteRobotLaserLog(const fs::path& path, const std::vector<LaserScanFields>& scans,
                        const std::vector<Pose>& poses) {
  std::ofstream out(path);
  out.precision(17);
  for (std::size_t i = 0; i < scans.size(); ++i) {
    const LaserScanFields& f = scans[i];
    const auto d = [](float v) { return static_cast<double>(v); };
    out << "ROBOTLASER1 0 " << d(f.angle_min) << ' '
        << d(f.angle_increment) * static_cast<double>(f.ranges.size() - 1) << ' '
        << d(f.angle_increment) << ' ' << d(f.range_max) << " 0.01 0 " << f.ranges.size();
    for (const float r : f.ranges)
      out << ' ' << d(r);
    const Pose& p = poses[i];
    out << " 0 " << p.x << ' ' << p.y << ' ' << p.theta << ' ' << p.x << ' ' << p.y << ' '
        << p.theta << " 0 0 0 0 0 " << f.stamp_s << " test " << f.stamp_s << '\n';
  }
}

// The events of two ratem-sim runs, row by row without the poses: how many
// rows are the same, and the first few that differ.
struct TraceComparison {
  std::size_t rows = 0;
  std::size_t same = 0;
  std::string differences;
};
TraceComparison CompareTraces(const fs::path& a_path, const fs::path& b_path) {
  const auto a = CsvRows(a_path);
  const auto b = CsvRows(b_path);
  TraceComparison c;
  EXPECT_GT(a.size(), 1u);
  EXPECT_EQ(a.size(), b.size());
  if (a.empty() || b.empty() || a[0] != b[0]) {
    ADD_FAILURE() << "the traces' headers differ";
    return c;
  }
  const auto join = [](const std::vector<std::string>& row) {
    std::string text;
    for (const std::string& f : row)
      text += (text.empty() ? "" : ",") + f;
    return text;
  };
  c.rows = std::min(a.size(), b.size()) - 1;
  for (std::size_t i = 1; i <= c.rows; ++i) {
    if (WithoutPose(a[i], a[0]) == WithoutPose(b[i], b[0])) {
      ++c.same;
    } else if (c.differences.size() < 2000) {
      c.differences +=
          "event " + std::to_string(i) + "\n  " + join(a[i]) + "\n  " + join(b[i]) + "\n";
    }
  }
  return c;
}

// The one JSON line of a ratem-sim --json run.
Json JsonOf(const std::string& out) {
  std::istringstream lines(out);
  std::string line;
  while (std::getline(lines, line)) {
    if (!line.empty() && line.front() == '{')
      return Json::parse(line);
  }
  ADD_FAILURE() << "no JSON in: " << out;
  return Json();
}

TEST(RosbagRoundTrip, TheIntelLogAsABagGivesTheSameEvents) {
  TempDir dir;
  const std::string bag = (dir.path() / "intel.bag").string();
  const std::vector<LaserScanFields> scans = IntelScans();
  ASSERT_EQ(scans.size(), 910u);
  io::ros1::WriteLaserScans(bag, "/scan", scans);
  // The same scans as a CARMEN log: the bag's float32 ranges and angles and
  // its stamps, exactly, with the log's poses.
  const std::vector<Pose> poses = IntelPoses();
  std::vector<LaserScanFields> stamped = scans;
  {
    const SampleStream read = io::ReadRosbagScans(bag);
    ASSERT_EQ(read.samples.size(), scans.size());
    for (std::size_t i = 0; i < stamped.size(); ++i)
      stamped[i].stamp_s = read.samples[i].t;
  }
  const fs::path same_log = dir.path() / "intel-float.log";
  WriteRobotLaserLog(same_log, stamped, poses);

  const auto run = [&](const std::vector<std::string>& input, const fs::path& trace) {
    std::vector<std::string> argv = {Binary("ratem-sim").string()};
    argv.insert(argv.end(), input.begin(), input.end());
    argv.insert(argv.end(), {"--json", "--trace", trace.string()});
    const CommandResult r = RunCommand(argv, dir.path());
    EXPECT_EQ(r.code, 0) << r.out;
    return JsonOf(r.out);
  };
  const Json from_bag = run({"--rosbag", bag, "--topic", "/scan"}, dir.path() / "bag.csv");
  const Json from_log = run({"--carmen", same_log.string()}, dir.path() / "log.csv");
  const Json from_intel = run({"--carmen", kIntel}, dir.path() / "intel.csv");
  ASSERT_FALSE(from_bag.is_null());
  ASSERT_FALSE(from_log.is_null());
  ASSERT_FALSE(from_intel.is_null());

  // The same scans: every event the same, and the summaries agree on all
  // they both have (the bag has no poses).
  const TraceComparison same = CompareTraces(dir.path() / "log.csv", dir.path() / "bag.csv");
  std::printf("round trip: bag and CARMEN log of the same scans: %zu of %zu events the same\n",
              same.same, same.rows);
  EXPECT_EQ(same.same, same.rows) << same.differences;
  const Json& mb = from_bag.at("modalities").at(0);
  const Json& ml = from_log.at("modalities").at(0);
  for (const auto& [key, value] : mb.items())
    EXPECT_EQ(value, ml.at(key)) << key;
  EXPECT_EQ(Num(mb, "samples"), 910);
  EXPECT_GT(Num(mb, "events"), 500);

  // Against the original log, whose ranges and angles are doubles: a
  // LaserScan holds float32, which may tip a match on its threshold now and
  // then (one event of 585 here, founded one scan later).
  const TraceComparison original = CompareTraces(dir.path() / "intel.csv", dir.path() / "bag.csv");
  std::printf("round trip: bag and the original log: %zu of %zu events the same\n%s", original.same,
              original.rows, original.differences.c_str());
  EXPECT_GE(original.same, original.rows * 99 / 100);
  const Json& mi = from_intel.at("modalities").at(0);
  EXPECT_EQ(Num(mb, "events"), Num(mi, "events"));
  EXPECT_NEAR(Num(mb, "hit_rate"), Num(mi, "hit_rate"), 0.02);
}

// ratem-feed --rosbag: every scan of the bag reaches a real ratemd, with its
// geometry, also scans of 720 beams (as fragments).
TEST(RosbagFeed, TheBagsScansReachADaemon) {
  for (const std::size_t factor : {1, 4}) {
    TempDir dir;
    const std::string bag = (dir.path() / "intel.bag").string();
    std::vector<LaserScanFields> scans = IntelScans(factor);
    scans.resize(150);
    io::ros1::WriteLaserScans(bag, "/scan", scans);
    const DaemonPorts ports = FreePorts();
    auto daemon = StartDaemon("laser", ports, {}, dir.path(),
                              // The floor from 20 scans: their events come at once after
                              // it is chosen, and a slower (sanitised) daemon busy with 100
                              // would let the fragments behind them expire.
                              {"--input.use_sample_time=true", "--clustering.features=scan_match",
                               "--clustering.match_auto_scans=20",
                               "--snapshot.path=" + (dir.path() / "laser.snp").string()});
    ASSERT_FALSE(
        WaitFor(ports, dir.path(), milliseconds(5000), [](const Json&) { return true; }).is_null())
        << daemon->Log();
    const CommandResult feed =
        RunCommand({Binary("ratem-feed").string(), "--rosbag", bag, "--to",
                    "laser=" + ports.input_address(), "--with-time", "--speed", "100"},
                   dir.path());
    EXPECT_EQ(feed.code, 0) << feed.out;
    EXPECT_NE(feed.out.find("sent laser 150 events"), std::string::npos) << feed.out;
    const Json s = WaitFor(ports, dir.path(), milliseconds(5000),
                           [](const Json& j) { return Num(j, "samples_in") >= 150; });
    ASSERT_FALSE(s.is_null()) << daemon->Log();
    EXPECT_EQ(Num(s, "samples_in"), 150) << daemon->Log();
    EXPECT_EQ(Num(s, "inputs_rejected"), 0) << daemon->Log();
    EXPECT_GT(Num(s, "cells"), 0) << daemon->Log();
    EXPECT_GT(Num(s, "receptors"), 0) << daemon->Log();
  }
}

}  // namespace
}  // namespace ratem::testing
