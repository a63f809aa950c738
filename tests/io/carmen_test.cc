#include "io/carmen.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include "temp_dir.h"

namespace ratem::io {
namespace {

namespace fs = std::filesystem;

std::string DataFile(const std::string& name) {
  return std::string(RATEM_SOURCE_DIR) + "/tests/data/" + name;
}

using ratem::testing::TempDir;

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

std::size_t CountOf(const ratem::SampleStream& s, std::uint32_t modality) {
  std::size_t n = 0;
  for (const ratem::TimedSample& sample : s.samples)
    n += sample.modality == modality ? 1 : 0;
  return n;
}

const ratem::TimedSample& NthOf(const ratem::SampleStream& s, std::uint32_t modality,
                                std::size_t n) {
  for (const ratem::TimedSample& sample : s.samples) {
    if (sample.modality == modality && n-- == 0)
      return sample;
  }
  throw std::out_of_range("no such sample");
}

void ExpectSorted(const ratem::SampleStream& s) {
  for (std::size_t k = 1; k < s.samples.size(); ++k)
    ASSERT_LE(s.samples[k - 1].t, s.samples[k].t) << "sample " << k;
}

void ExpectPose(const ratem::TimedSample& s, double x, double y, double theta) {
  ASSERT_TRUE(s.pose.has_value());
  EXPECT_DOUBLE_EQ(s.pose->x, x);
  EXPECT_DOUBLE_EQ(s.pose->y, y);
  EXPECT_DOUBLE_EQ(s.pose->theta, theta);
}

// Expects `f` to throw LogError whose message contains each of `parts`.
template <typename F>
void ExpectLogError(F f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "no LogError";
  } catch (const LogError& e) {
    const std::string what = e.what();
    for (const std::string& part : parts)
      EXPECT_NE(what.find(part), std::string::npos) << "'" << part << "' not in: " << what;
  }
}

TEST(CarmenTest, ReadsTheExtract) {
  const ratem::SampleStream s = ReadCarmen(DataFile("carmen-extract.log"));
  ASSERT_EQ(s.modalities, (std::vector<std::string>{"laser", "odom"}));
  EXPECT_EQ(s.skipped, 0u);
  ASSERT_EQ(CountOf(s, 0), 3u);
  ASSERT_EQ(CountOf(s, 1), 30u);  // 33 ODOM lines, 3 of them pose echoes
  ExpectSorted(s);

  const ratem::TimedSample& scan = NthOf(s, 0, 0);
  ASSERT_EQ(scan.values.size(), 180);
  EXPECT_DOUBLE_EQ(scan.values[0], 1.09);
  EXPECT_DOUBLE_EQ(scan.values[179], 1.23);
  EXPECT_DOUBLE_EQ(scan.t, 32.9068);
  ExpectPose(scan, 0.600266, -0.0320327, -0.354665);
  const ratem::TimedSample& last_scan = NthOf(s, 0, 2);
  EXPECT_DOUBLE_EQ(last_scan.values[0], 4.07);
  EXPECT_DOUBLE_EQ(last_scan.values[179], 81.83);
  EXPECT_DOUBLE_EQ(last_scan.t, 36.46);
  ExpectPose(last_scan, 0.697411, -0.0946492, -1.44586);

  const ratem::TimedSample& first = s.samples.front();
  EXPECT_EQ(first.modality, 1u);
  EXPECT_DOUBLE_EQ(first.t, 0.000246);
  ASSERT_EQ(first.values.size(), 4);
  EXPECT_EQ(first.values, Eigen::Vector4d(0, 0, 1, 0));
  const ratem::TimedSample& last = s.samples.back();
  EXPECT_EQ(last.modality, 1u);
  EXPECT_DOUBLE_EQ(last.t, 36.628);
  EXPECT_DOUBLE_EQ(last.values[0], 0.697411);
  EXPECT_DOUBLE_EQ(last.values[1], -0.0946492);
  EXPECT_DOUBLE_EQ(last.values[2], std::cos(-1.48273));
  EXPECT_DOUBLE_EQ(last.values[3], std::sin(-1.48273));
  ExpectPose(last, 0.697411, -0.0946492, -1.48273);
}

TEST(CarmenTest, SortsByTimeKeepingTheFileOrderOfTies) {
  const ratem::SampleStream s = ReadCarmen(DataFile("carmen-extract.log"));
  // The log has ODOM 33.1085 before FLASER 32.9068, and ODOM 35.1051 just before FLASER 35.1051.
  std::size_t scan = 0;
  std::size_t tie = 0;
  for (std::size_t k = 0; k < s.samples.size(); ++k) {
    if (s.samples[k].t == 32.9068)
      scan = k;
    if (s.samples[k].t == 35.1051 && tie == 0)
      tie = k;
  }
  ASSERT_GT(scan, 0u);
  ASSERT_GT(tie, 0u);
  ASSERT_LT(tie + 1, s.samples.size());
  EXPECT_EQ(s.samples[scan].modality, 0u);
  EXPECT_DOUBLE_EQ(s.samples[scan + 1].t, 33.1085);
  EXPECT_EQ(s.samples[tie].modality, 1u);
  EXPECT_EQ(s.samples[tie + 1].modality, 0u);
  EXPECT_DOUBLE_EQ(s.samples[tie + 1].t, 35.1051);
}

TEST(CarmenTest, KeepsPoseEchoesWhenAsked) {
  CarmenOptions o;
  o.keep_pose_echoes = true;
  const ratem::SampleStream s = ReadCarmen(DataFile("carmen-extract.log"), o);
  ASSERT_EQ(CountOf(s, 1), 33u);
  // The three echoes have time 0 and so come first, with the scans' poses.
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(s.samples[k].modality, 1u);
    EXPECT_EQ(s.samples[k].t, 0.0);
  }
  ExpectPose(s.samples[0], 0.600266, -0.0320327, -0.354665);
  ExpectPose(s.samples[2], 0.697411, -0.0946492, -1.44586);
}

TEST(CarmenTest, NamesTheModalitiesAndCanLeaveOutOdometry) {
  CarmenOptions o;
  o.laser_modality = "front_laser";
  o.odom_modality = "";
  const ratem::SampleStream s = ReadCarmen(DataFile("carmen-extract.log"), o);
  ASSERT_EQ(s.modalities, (std::vector<std::string>{"front_laser"}));
  ASSERT_EQ(s.samples.size(), 3u);
  EXPECT_EQ(s.skipped, 0u);
  o.odom_modality = "wheels";
  EXPECT_EQ(ReadCarmen(DataFile("carmen-extract.log"), o).modalities,
            (std::vector<std::string>{"front_laser", "wheels"}));
}

TEST(CarmenTest, RejectsInvalidModalityNames) {
  CarmenOptions o;
  o.laser_modality = "front laser";
  EXPECT_THROW(ReadCarmen(DataFile("carmen-extract.log"), o), std::invalid_argument);
  o.laser_modality = "";
  EXPECT_THROW(ReadCarmen(DataFile("carmen-extract.log"), o), std::invalid_argument);
  o.laser_modality = "laser";
  o.odom_modality = "laser";
  EXPECT_THROW(ReadCarmen(DataFile("carmen-extract.log"), o), std::invalid_argument);
  o.odom_modality = std::string(33, 'o');
  EXPECT_THROW(ReadCarmen(DataFile("carmen-extract.log"), o), std::invalid_argument);
}

TEST(CarmenTest, ReadsRobotLaser1) {
  CarmenOptions o;
  o.strict = true;
  const ratem::SampleStream s = ReadCarmen(DataFile("carmen-robotlaser.log"), o);
  ASSERT_EQ(s.samples.size(), 2u);
  EXPECT_EQ(s.skipped, 0u);
  const ratem::TimedSample& a = s.samples[0];
  EXPECT_EQ(a.modality, 0u);
  ASSERT_EQ(a.values.size(), 5);
  EXPECT_DOUBLE_EQ(a.values[0], 1.1);
  EXPECT_DOUBLE_EQ(a.values[4], 1.5);
  EXPECT_DOUBLE_EQ(a.t, 100.5);
  ExpectPose(a, 2.0, 3.0, 0.5);  // the laser's pose, not the robot's
  const ratem::TimedSample& b = s.samples[1];
  ASSERT_EQ(b.values.size(), 5);  // remissions are not values
  EXPECT_DOUBLE_EQ(b.values[0], 2.1);
  EXPECT_DOUBLE_EQ(b.values[4], 2.5);
  EXPECT_DOUBLE_EQ(b.t, 101.5);
  ExpectPose(b, 2.5, 3.5, -0.5);
  // Both lines say 3.14159 rad: the front end's 180 degrees, to 0.0002.
  ASSERT_TRUE(s.scan_fov_deg.contains("laser"));
  EXPECT_NEAR(s.scan_fov_deg.at("laser"), 180.0, 1e-3);
  // FLASER says no field of view.
  EXPECT_TRUE(ReadCarmen(DataFile("carmen-extract.log")).scan_fov_deg.empty());
}

// A ROBOTLASER1 line of 5 ranges over `fov` radians at time t.
std::string RobotLaserLine(const std::string& fov, double t) {
  return "ROBOTLASER1 0 -2.35619 " + fov +
         " 0.785398 81.9 0.01 0 5 1.1 1.2 1.3 1.4 1.5 0 2.0 3.0 0.5 1.9 3.0 0.5 0.1 0.02 100 100 " +
         "0.55 " + std::to_string(t) + " host " + std::to_string(t) + "\n";
}

TEST(CarmenTest, TakesTheFieldOfViewOfRobotLaser1AndRefusesTwo) {
  TempDir dir;
  const fs::path wide = dir.path() / "wide.log";
  std::ofstream(wide) << RobotLaserLine("4.712389", 1.0) << RobotLaserLine("4.71239", 2.0);
  const ratem::SampleStream s = ReadCarmen(wide.string());
  EXPECT_EQ(s.samples.size(), 2u);
  EXPECT_NEAR(s.scan_fov_deg.at("laser"), 270.0, 1e-3);

  // Two geometries in one log: refused, naming the line.
  const fs::path mixed = dir.path() / "mixed.log";
  std::ofstream(mixed) << RobotLaserLine("4.712389", 1.0) << RobotLaserLine("3.14159", 2.0);
  try {
    ReadCarmen(mixed.string());
    ADD_FAILURE() << "a log of two fields of view was read";
  } catch (const LogError& e) {
    EXPECT_NE(std::string(e.what()).find("mixed.log:2: ROBOTLASER1: field of view"),
              std::string::npos)
        << e.what();
  }

  // A field of view outside (0, 2 pi] is a malformed line: skipped and
  // counted, or with strict an error.
  const fs::path bad = dir.path() / "bad.log";
  std::ofstream(bad) << RobotLaserLine("0", 1.0) << RobotLaserLine("7", 2.0)
                     << RobotLaserLine("6.283185", 3.0);
  const ratem::SampleStream b = ReadCarmen(bad.string());
  EXPECT_EQ(b.skipped, 2u);
  EXPECT_EQ(b.samples.size(), 1u);
  EXPECT_NEAR(b.scan_fov_deg.at("laser"), 360.0, 1e-3);
  CarmenOptions strict;
  strict.strict = true;
  try {
    ReadCarmen(bad.string(), strict);
    ADD_FAILURE() << "a field of view of 0 was read";
  } catch (const LogError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.log:1: ROBOTLASER1: field of view is 0 rad"),
              std::string::npos)
        << e.what();
  }
}

TEST(CarmenTest, SkipsAndCountsMalformedLines) {
  const ratem::SampleStream s = ReadCarmen(DataFile("carmen-malformed.log"));
  EXPECT_EQ(s.skipped, 9u);
  ASSERT_EQ(s.samples.size(), 4u);
  EXPECT_EQ(CountOf(s, 0), 2u);
  EXPECT_EQ(CountOf(s, 1), 2u);
  const std::vector<double> times = {10.0, 10.5, 11.5, 12.0};
  const std::vector<std::uint32_t> modalities = {0, 1, 1, 0};
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_DOUBLE_EQ(s.samples[k].t, times[k]);
    EXPECT_EQ(s.samples[k].modality, modalities[k]);
  }
  EXPECT_EQ(s.samples[3].values, Eigen::Vector3d(4.5, 5.5, 6.5));
  ExpectPose(s.samples[3], 0.75, 0.5, 0.2);
}

TEST(CarmenTest, StrictModeNamesTheFirstMalformedLine) {
  CarmenOptions o;
  o.strict = true;
  ExpectLogError([&] { ReadCarmen(DataFile("carmen-malformed.log"), o); },
                 {"carmen-malformed.log:4: FLASER: 3 ranges need 14 fields, found 4"});
}

TEST(CarmenTest, EachKindOfMalformedLineIsSkippedOrNamed) {
  const std::string good = "FLASER 2 1 2 0 0 0 0 0 0 5.0 host 5.0\n";
  const std::string later = "FLASER 2 1 2 0 0 0 0 0 0 7.0 host 7.0\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"FLASER 2 1", "FLASER: 2 ranges need 13 fields, found 3"},
      {"FLASER 2 1 x 0 0 0 0 0 0 6.0 host 6.0", "FLASER: range 2 is 'x', not a finite number"},
      {"FLASER 2 1 nan 0 0 0 0 0 0 6.0 host 6.0", "range 2 is 'nan'"},
      {"FLASER 2 1 inf 0 0 0 0 0 0 6.0 host 6.0", "range 2 is 'inf'"},
      {"FLASER 2 1 -2 0 0 0 0 0 0 6.0 host 6.0", "range 2 is negative (-2)"},
      {"FLASER 2 1 2 0 0 0 0 0 0 host 6.0", "need 13 fields, found 12"},
      {"FLASER 2 1 2 0 0 0 0 0 0 6.0x host 6.0", "timestamp is '6.0x'"},
      {"FLASER 2 1 2 0 0 0 0 0 0 6.0 host six", "logger timestamp is 'six'"},
      {"FLASER 0 0 0 0 0 0 0 6.0 host 6.0", "the range count is 0, must be at least 1"},
      {"FLASER -2 1 2 0 0 0 0 0 0 6.0 host 6.0", "the range count is '-2', not a count"},
      {"FLASER 99999999999999999999 1", "not a count"},
      {"FLASER 2 1 2 0 nan 0 0 0 0 6.0 host 6.0", "pose y is 'nan'"},
      {"FLASER", "FLASER: the type and range count need at least 2 fields, found 1"},
      {"ODOM 0 0 0 0 0 0 host 6.0",
       "ODOM: ODOM x y theta tv rv accel ts host logger_ts need 10 fields, found 9"},
      {"ODOM 0 0 0 0 0 0 1e999 host 6.0", "ODOM: timestamp is '1e999'"},
      {"ODOM 0 0 0 0 zero 0 6.0 host 6.0", "ODOM: velocity field 2 is 'zero'"},
      {"ROBOTLASER1 0 -1.57 3.14 1.57 81.9 0.01 0 2 1",
       "ROBOTLASER1: 2 ranges need at least 12 fields, found 10"},
      {"ROBOTLASER1 0 -1.57 3.14",
       "ROBOTLASER1: the type, 7 laser parameters and range count need"},
      {"ROBOTLASER1 0 -1.57 3.14 1.57 81.9 0.01 0 2 1 2 x 0 0 0 0 0 0 0 0 0 0 0 6 h 6",
       "ROBOTLASER1: the remission count is 'x'"},
      {"ROBOTLASER1 0 -1.57 3.14 1.57 81.9 0.01 0 2 1 2 9 0 0 0 0 0 0 0 0 0 0 0 6 h 6",
       "ROBOTLASER1: 2 ranges and 9 remissions need 35 fields, found 26"},
      {"ROBOTLASER1 0 -1.57 3.14 1.57 81.9 0.01 0 2 1 2 0 0 0 0 0 0 0 0 0 0 0 6 h 6",
       "ROBOTLASER1: 2 ranges and 0 remissions need 26 fields, found 25"},
      {"ROBOTLASER1 0 -1.57 3.14 1.57 81.9 0.01 0 2 1 -2 0 0 0 0 0 0 0 0 0 0 0 0 6 h 6",
       "ROBOTLASER1: range 2 is negative"},
  };
  const TempDir dir;
  CarmenOptions strict;
  strict.strict = true;
  for (std::size_t k = 0; k < cases.size(); ++k) {
    SCOPED_TRACE(cases[k].first);
    const std::string name = "bad" + std::to_string(k) + ".log";
    const std::string path = dir.Write(name, good + cases[k].first + "\n" + later);
    const ratem::SampleStream s = ReadCarmen(path);
    EXPECT_EQ(s.skipped, 1u);
    EXPECT_EQ(s.samples.size(), 2u);
    ExpectLogError([&] { ReadCarmen(path, strict); }, {name + ":2: ", cases[k].second});
  }
}

TEST(CarmenTest, TimestampsThatDoNotAdvanceAreRefusedNamingTheRate) {
  const TempDir dir;
  std::string zeros;    // as Radish's orebro log: 0 on every line
  std::string rounded;  // 10 scans a second, rounded to the second
  for (int i = 0; i < 40; ++i) {
    zeros += "FLASER 2 1 2 0 0 0 0 0 0 0 host 0\n";
    const std::string t = std::to_string(i / 10);
    rounded += "FLASER 2 1 2 0 0 0 0 0 0 " + t + " host " + t + "\n";
    if (i % 4 == 0)
      rounded += "ODOM 0 0 0 0 0 0 " + t + " host " + t + "\n";
  }
  for (const auto& [name, text] : {std::pair{"zeros.log", zeros}, {"rounded.log", rounded}}) {
    SCOPED_TRACE(name);
    const std::string path = dir.Write(name, text);
    ExpectLogError([&] { ReadCarmen(path); }, {path, "do not advance", "--rate HZ"});
    CarmenOptions o;
    o.rate_hz = 10.0;
    const ratem::SampleStream s = ReadCarmen(path, o);
    std::vector<double> scans;
    for (const ratem::TimedSample& x : s.samples) {
      if (x.modality == 0)
        scans.push_back(x.t);
    }
    ASSERT_EQ(scans.size(), 40u);
    for (std::size_t i = 0; i < scans.size(); ++i)
      EXPECT_DOUBLE_EQ(scans[i], static_cast<double>(i) / 10.0);
  }
  // Odometry between scans j and j + 1 falls half a period after scan j.
  CarmenOptions o;
  o.rate_hz = 10.0;
  const ratem::SampleStream s = ReadCarmen(dir.Write("rounded.log", rounded), o);
  ASSERT_EQ(s.samples[1].modality, 1u);
  EXPECT_DOUBLE_EQ(s.samples[1].t, 0.05);
  o.rate_hz = -1.0;
  EXPECT_THROW(ReadCarmen(dir.Write("zeros.log", zeros), o), std::invalid_argument);
  // A few repeated times (the intel log has 4 in 909) are no reason to refuse.
  EXPECT_EQ(CountOf(ReadCarmen(DataFile("radish-intel-corrected.log.gz")), 0), 910u);
}

TEST(CarmenTest, ValidEdgeCasesAreAccepted) {
  const TempDir dir;
  CarmenOptions strict;
  strict.strict = true;
  // Tabs, CRLF, exponents, a leading '+', a zero range, an unknown message type.
  const std::string path =
      dir.Write("edge.log",
                "\tFLASER 2 0 1e1 +0.5 -0.5 3 0 0 0 1.5e0 host 2\r\n"
                "RLASER 2 1 2 3\r\nTRUEPOS 1 2 3 4 5 6 7 h 8\r\n\r\n# ODOM nothing\n");
  const ratem::SampleStream s = ReadCarmen(path, strict);
  ASSERT_EQ(s.samples.size(), 1u);
  EXPECT_EQ(s.samples[0].values, Eigen::Vector2d(0, 10));
  EXPECT_DOUBLE_EQ(s.samples[0].t, 1.5);
  ExpectPose(s.samples[0], 0.5, -0.5, 3);
}

TEST(CarmenTest, GzipExtractEqualsThePlainOne) {
  const ratem::SampleStream plain = ReadCarmen(DataFile("carmen-extract.log"));
  const ratem::SampleStream gz = ReadCarmen(DataFile("carmen-extract.log.gz"));
  ASSERT_EQ(gz.modalities, plain.modalities);
  ASSERT_EQ(gz.samples.size(), plain.samples.size());
  for (std::size_t k = 0; k < plain.samples.size(); ++k) {
    EXPECT_EQ(gz.samples[k].t, plain.samples[k].t);
    EXPECT_EQ(gz.samples[k].modality, plain.samples[k].modality);
    EXPECT_EQ(gz.samples[k].values, plain.samples[k].values);
    ASSERT_TRUE(gz.samples[k].pose.has_value());
    EXPECT_EQ(gz.samples[k].pose->x, plain.samples[k].pose->x);
    EXPECT_EQ(gz.samples[k].pose->y, plain.samples[k].pose->y);
    EXPECT_EQ(gz.samples[k].pose->theta, plain.samples[k].pose->theta);
  }
}

TEST(CarmenTest, MissingFileIsALogErrorNamingIt) {
  const std::string path = DataFile("no-such-file.log");
  ExpectLogError([&] { ReadCarmen(path); }, {path, "No such file"});
}

TEST(CarmenTest, CorruptGzipIsALogErrorNamingTheFile) {
  const TempDir dir;
  const std::string gz = ReadBytes(DataFile("carmen-extract.log.gz"));
  ASSERT_GT(gz.size(), 100u);
  const std::string garbage =
      dir.Write("garbage.log.gz", std::string("\x1f\x8b\x08\x00", 4) + std::string(64, '\x55'));
  ExpectLogError([&] { ReadCarmen(garbage); }, {garbage + ": corrupt or truncated gzip data: "});
  const std::string truncated = dir.Write("truncated.log.gz", gz.substr(0, gz.size() / 2));
  ExpectLogError([&] { ReadCarmen(truncated); },
                 {truncated + ": corrupt or truncated gzip data: "});
  std::string flipped = gz;
  flipped[gz.size() / 2] = static_cast<char>(flipped[gz.size() / 2] ^ 0x5a);
  const std::string damaged = dir.Write("damaged.log.gz", flipped);
  ExpectLogError([&] { ReadCarmen(damaged); }, {damaged + ": corrupt or truncated gzip data: "});
  std::string bad_crc = gz;
  bad_crc[gz.size() - 6] = static_cast<char>(bad_crc[gz.size() - 6] ^ 0x01);
  const std::string crc = dir.Write("crc.log.gz", bad_crc);
  ExpectLogError([&] { ReadCarmen(crc); }, {crc + ": corrupt or truncated gzip data: "});
}

TEST(CarmenTest, ReadsTheWholeIntelLog) {
  CarmenOptions o;
  o.strict = true;
  const ratem::SampleStream s = ReadCarmen(DataFile("radish-intel-corrected.log.gz"), o);
  EXPECT_EQ(s.skipped, 0u);
  ASSERT_EQ(CountOf(s, 0), 910u);
  EXPECT_EQ(CountOf(s, 1), 13631u);  // 14541 ODOM lines less the 910 pose echoes
  ExpectSorted(s);
  double first = INFINITY;
  double last = -INFINITY;
  for (const ratem::TimedSample& sample : s.samples) {
    if (sample.modality != 0)
      continue;
    ASSERT_EQ(sample.values.size(), 180);
    ASSERT_TRUE(sample.pose.has_value());
    first = std::min(first, sample.t);
    last = std::max(last, sample.t);
  }
  EXPECT_DOUBLE_EQ(first, 32.9068);
  EXPECT_DOUBLE_EQ(last, 2683.77);
  EXPECT_NEAR(last - first, 2650.0, 5.0);
  EXPECT_DOUBLE_EQ(s.samples.back().t, 2691.3);

  o.keep_pose_echoes = true;
  EXPECT_EQ(CountOf(ReadCarmen(DataFile("radish-intel-corrected.log.gz"), o), 1), 14541u);
}

TEST(CarmenTest, ReadsTheWholeAcesLog) {
  CarmenOptions o;
  o.strict = true;
  const ratem::SampleStream s = ReadCarmen(DataFile("radish-aces-corrected.log.gz"), o);
  EXPECT_EQ(s.skipped, 0u);
  ASSERT_EQ(CountOf(s, 0), 440u);
  EXPECT_EQ(CountOf(s, 1), 7374u);  // 7814 ODOM lines less the 440 pose echoes
  ExpectSorted(s);
  for (const ratem::TimedSample& sample : s.samples) {
    if (sample.modality == 0) {
      ASSERT_EQ(sample.values.size(), 180);
    }
  }
  EXPECT_DOUBLE_EQ(NthOf(s, 0, 0).t, 21.0199);
  EXPECT_DOUBLE_EQ(NthOf(s, 0, 439).t, 1339.08);
}

}  // namespace
}  // namespace ratem::io
