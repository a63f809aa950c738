#include "io/samples_csv.h"

#include <gtest/gtest.h>
#include <stdlib.h>
#include <zlib.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "io/carmen.h"
#include "temp_dir.h"

namespace ratem::io {
namespace {

namespace fs = std::filesystem;

std::string DataFile(const std::string& name) {
  return std::string(RATEM_SOURCE_DIR) + "/tests/data/" + name;
}

using ratem::testing::TempDir;

// Writes `bytes` gzipped to the file `name` in `dir`; returns its path.
std::string WriteGzip(const TempDir& dir, const std::string& name, const std::string& bytes) {
  const std::string path = (dir.path() / name).string();
  gzFile file = gzopen(path.c_str(), "wb");
  if (file == nullptr)
    throw std::runtime_error("cannot open " + path);
  const int written = gzwrite(file, bytes.data(), static_cast<unsigned>(bytes.size()));
  if (gzclose(file) != Z_OK || written != static_cast<int>(bytes.size()))
    throw std::runtime_error("cannot write " + path);
  return path;
}

ratem::TimedSample Sample(double t, std::uint32_t modality, std::vector<double> values) {
  ratem::TimedSample s;
  s.t = t;
  s.modality = modality;
  s.values =
      Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
  return s;
}

void ExpectSameSamples(const ratem::SampleStream& a, const ratem::SampleStream& b) {
  ASSERT_EQ(a.modalities, b.modalities);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t k = 0; k < a.samples.size(); ++k) {
    SCOPED_TRACE("sample " + std::to_string(k));
    EXPECT_EQ(a.samples[k].t, b.samples[k].t);
    EXPECT_EQ(a.samples[k].modality, b.samples[k].modality);
    EXPECT_EQ(a.samples[k].values, b.samples[k].values);
  }
}

std::string ToCsv(const ratem::SampleStream& s) {
  std::ostringstream out;
  WriteSamplesCsv(s, out);
  return out.str();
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

TEST(SamplesCsvTest, ReadsTheExtract) {
  const ratem::SampleStream s = ReadSamplesCsv(DataFile("samples-extract.csv"));
  ASSERT_EQ(s.modalities, (std::vector<std::string>{"laser", "odom", "sonar.front"}));
  ASSERT_EQ(s.samples.size(), 5u);
  EXPECT_EQ(s.skipped, 0u);
  EXPECT_EQ(s.samples[0].values, Eigen::Vector3d(1.5, 2.5, 3.5));
  EXPECT_EQ(s.samples[1].modality, 1u);
  EXPECT_DOUBLE_EQ(s.samples[1].t, 0.1);
  EXPECT_EQ(s.samples[1].values, Eigen::Vector2d(0.5, -0.25));
  EXPECT_EQ(s.samples[2].values, Eigen::Vector3d(1.25, 2.25, 3.25));
  EXPECT_EQ(s.samples[3].values, Eigen::Vector2d(0.75, -0.5));  // padded row
  EXPECT_DOUBLE_EQ(s.samples[3].t, 0.25);
  EXPECT_EQ(s.samples[4].modality, 2u);
  ASSERT_EQ(s.samples[4].values.size(), 1);
  EXPECT_EQ(s.samples[4].values[0], 4.0);
  for (const ratem::TimedSample& sample : s.samples)
    EXPECT_FALSE(sample.pose.has_value());
}

TEST(SamplesCsvTest, RoundTripsExactlyWithVaryingDimensions) {
  ratem::SampleStream s;
  s.modalities = {"laser", "odom", "x.1-y_2"};
  s.samples = {Sample(-1.5, 0, {0.1, 1e-300, -0.0}),
               Sample(0.0, 1, {std::numbers::pi, 2.0 / 3.0, -1e300, 123456789.125}),
               Sample(0.0, 0, {1, 2, 3}), Sample(1.0 / 3.0, 2, {std::nextafter(1.0, 2.0)}),
               Sample(7, 1, {5e-324, 0, 0, 1})};
  const std::string text = ToCsv(s);
  EXPECT_EQ(text.substr(0, text.find('\n')), "t,modality,v0,v1,v2,v3");
  const TempDir dir;
  const ratem::SampleStream back = ReadSamplesCsv(dir.Write("s.csv", text));
  ExpectSameSamples(s, back);
  EXPECT_TRUE(std::signbit(back.samples[0].values[2]));
  EXPECT_EQ(ToCsv(back), text);
}

TEST(SamplesCsvTest, RoundTripsTheCarmenExtract) {
  const ratem::SampleStream log = ReadCarmen(DataFile("carmen-extract.log"));
  const TempDir dir;
  const std::string path = dir.Write("log.csv", ToCsv(log));
  const ratem::SampleStream back = ReadSamplesCsv(path);
  // Modalities come back in order of first appearance: the log starts with odometry.
  ASSERT_EQ(back.modalities, (std::vector<std::string>{"odom", "laser"}));
  ASSERT_EQ(back.samples.size(), log.samples.size());
  for (std::size_t k = 0; k < log.samples.size(); ++k) {
    EXPECT_EQ(back.samples[k].t, log.samples[k].t);
    EXPECT_EQ(back.modalities[back.samples[k].modality], log.modalities[log.samples[k].modality]);
    EXPECT_EQ(back.samples[k].values, log.samples[k].values);
  }
}

TEST(SamplesCsvTest, WritesAnEmptyStreamItCanReadBack) {
  const ratem::SampleStream empty;
  EXPECT_EQ(ToCsv(empty), "t,modality\n");
  const TempDir dir;
  const ratem::SampleStream back = ReadSamplesCsv(dir.Write("e.csv", ToCsv(empty)));
  EXPECT_TRUE(back.samples.empty());
  EXPECT_TRUE(back.modalities.empty());
}

TEST(SamplesCsvTest, ReadsGzipAndCrlf) {
  const TempDir dir;
  const std::string path =
      WriteGzip(dir, "s.csv.gz", "t, modality ,v0,v1\r\n0.5,a,1,2\r\n0.5, b ,3\r\n");
  const ratem::SampleStream s = ReadSamplesCsv(path);
  ASSERT_EQ(s.modalities, (std::vector<std::string>{"a", "b"}));
  ASSERT_EQ(s.samples.size(), 2u);
  EXPECT_EQ(s.samples[0].values, Eigen::Vector2d(1, 2));
  ASSERT_EQ(s.samples[1].values.size(), 1);
  EXPECT_EQ(s.samples[1].values[0], 3.0);
}

TEST(SamplesCsvTest, EachErrorNamesTheFileAndLine) {
  const std::string header = "t,modality,v0,v1\n";
  const std::string good = "0,a,1,2\n";
  const std::vector<std::tuple<std::string, int, std::string>> cases = {
      {"", 1, "empty file"},
      {"time,modality,v0\n0,a,1\n", 1, "expected the header t,modality,v0,v1,..."},
      {"t,modality,v1\n0,a,1\n", 1, "column 3 is 'v1', expected 'v0'"},
      {"t,modality,v0,v0\n0,a,1\n", 1, "column 4 is 'v0', expected 'v1'"},
      {"t\n", 1, "expected the header"},
      {header + good + "1,a,1,x\n", 3, "value v1 'x' is not a finite number"},
      {header + good + "1,a,1,nan\n", 3, "value v1 'nan'"},
      {header + good + "1,a,,2\n", 3, "value v0 '' is not a finite number"},
      {header + good + "one,a,1,2\n", 3, "time 'one' is not a finite number"},
      {header + good + "inf,a,1,2\n", 3, "time 'inf'"},
      {header + "1,a,1,2\n" + good, 3, "time 0 precedes the previous row's"},
      {header + good + "\n1,b,1\n2,a,1\n", 5, "modality 'a' has 1 values here but 2 on line 2"},
      {header + good + "1,a b,1\n", 3, "modality 'a b' is not 1 to 32 characters"},
      {header + good + "1,,1\n", 3, "modality '' is not"},
      {header + good + "1," + std::string(33, 'm') + ",1\n", 3, "is not 1 to 32 characters"},
      {header + good + "1,a\n", 3, "expected t,modality and at least one value"},
      {header + good + "1,a,,\n", 3, "expected t,modality and at least one value"},
      {header + good + "1\n", 3, "expected t,modality"},
      {header + good + "1,a,1,2,3\n", 3, "found 3 values, more than the header's 2 value columns"},
  };
  const TempDir dir;
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const auto& [text, line, part] = cases[k];
    SCOPED_TRACE(text);
    const std::string name = "bad" + std::to_string(k) + ".csv";
    const std::string path = dir.Write(name, text);
    ExpectLogError([&] { ReadSamplesCsv(path); }, {name + ":" + std::to_string(line) + ": ", part});
  }
}

TEST(SamplesCsvTest, MissingFileIsALogError) {
  const std::string path = DataFile("no-such-file.csv");
  ExpectLogError([&] { ReadSamplesCsv(path); }, {path});
}

TEST(SamplesCsvTest, WriterRejectsStreamsItCouldNotReadBack) {
  std::ostringstream out;
  ratem::SampleStream s;
  s.modalities = {"a"};
  s.samples = {Sample(0, 1, {1})};
  EXPECT_THROW(WriteSamplesCsv(s, out), std::invalid_argument);  // index out of range
  s.samples = {Sample(0, 0, {})};
  EXPECT_THROW(WriteSamplesCsv(s, out), std::invalid_argument);  // no values
  s.samples = {Sample(0, 0, {std::nan("")})};
  EXPECT_THROW(WriteSamplesCsv(s, out), std::invalid_argument);
  s.samples = {Sample(INFINITY, 0, {1})};
  EXPECT_THROW(WriteSamplesCsv(s, out), std::invalid_argument);
  s.samples = {Sample(1, 0, {1}), Sample(0, 0, {1})};
  EXPECT_THROW(WriteSamplesCsv(s, out), std::invalid_argument);  // time order
  s.samples = {Sample(0, 0, {1}), Sample(1, 0, {1, 2})};
  EXPECT_THROW(WriteSamplesCsv(s, out), std::invalid_argument);  // dimension
  s.modalities = {"a,b"};
  s.samples = {Sample(0, 0, {1})};
  EXPECT_THROW(WriteSamplesCsv(s, out), std::invalid_argument);
  EXPECT_EQ(out.str(), "");
}

TEST(UciSonarTest, ReadsTheWholeFile) {
  const ratem::SampleStream s =
      ReadUciSonar(DataFile("uci-wall-following-sonar24.csv.gz"), "sonar", 9.0);
  ASSERT_EQ(s.modalities, (std::vector<std::string>{"sonar"}));
  ASSERT_EQ(s.samples.size(), 5456u);
  EXPECT_EQ(s.skipped, 0u);
  for (std::size_t k = 0; k < s.samples.size(); ++k) {
    const ratem::TimedSample& sample = s.samples[k];
    ASSERT_EQ(sample.values.size(), 24);
    ASSERT_EQ(sample.modality, 0u);
    ASSERT_DOUBLE_EQ(sample.t, static_cast<double>(k) / 9.0);
    ASSERT_GE(sample.values.minCoeff(), 0.0);
    ASSERT_LE(sample.values.maxCoeff(), 5.1);  // capped near 5 m; the largest is 5.087
    ASSERT_FALSE(sample.pose.has_value());
  }
  EXPECT_DOUBLE_EQ(s.samples[0].values[0], 0.438);
  EXPECT_DOUBLE_EQ(s.samples[0].values[23], 0.429);
  EXPECT_NEAR(s.samples.back().t, 606.1, 0.1);
  const ratem::SampleStream fast =
      ReadUciSonar(DataFile("uci-wall-following-sonar24.csv.gz"), "us", 10.0);
  EXPECT_DOUBLE_EQ(fast.samples.back().t, 545.5);
}

TEST(UciSonarTest, MalformedRowsNameTheLine) {
  std::string header = "S1";
  std::string row = "0.5";
  for (int k = 2; k <= 24; ++k) {
    header += ",S" + std::to_string(k);
    row += ",0.5";
  }
  header += ",OUTPUT\n";
  const std::string good = row + ",Move-Forward\n";
  const std::string short_row = row.substr(4);
  const std::vector<std::tuple<std::string, int, std::string>> cases = {
      {"", 1, "empty file"},
      {"S1,S2\n" + good, 1, "expected the header S1,...,S24,OUTPUT"},
      {"t,modality,v0\n" + good, 1, "expected the header"},
      {header + good + short_row + ",Move-Forward\n", 3,
       "expected 24 ranges and the label, found 24"},
      {header + good + row + "\n", 3, "found 24 fields"},
      {header + good + "x" + row.substr(3) + ",Move-Forward\n", 3, "S1 'x' is not a finite"},
      {header + good + "-1" + row.substr(3) + ",Move-Forward\n", 3,
       "S1 '-1' is not a finite non-negative"},
      {header + good + row + ",\n", 3, "empty OUTPUT label"},
      {header + good + "\n" + row.substr(0, row.size() - 3) + "nan,Move-Forward\n", 4, "S24 'nan'"},
  };
  const TempDir dir;
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const auto& [text, line, part] = cases[k];
    SCOPED_TRACE(text);
    const std::string name = "uci" + std::to_string(k) + ".csv";
    const std::string path = dir.Write(name, text);
    ExpectLogError([&] { ReadUciSonar(path, "sonar", 9.0); },
                   {name + ":" + std::to_string(line) + ": ", part});
  }
  const ratem::SampleStream s =
      ReadUciSonar(dir.Write("ok.csv", header + good + "\n" + good), "s", 2.0);
  ASSERT_EQ(s.samples.size(), 2u);
  EXPECT_DOUBLE_EQ(s.samples[1].t, 0.5);
}

TEST(UciSonarTest, RejectsInvalidArguments) {
  const std::string path = DataFile("uci-wall-following-sonar24.csv.gz");
  EXPECT_THROW(ReadUciSonar(path, "bad name", 9.0), std::invalid_argument);
  EXPECT_THROW(ReadUciSonar(path, "sonar", 0.0), std::invalid_argument);
  EXPECT_THROW(ReadUciSonar(path, "sonar", -9.0), std::invalid_argument);
  EXPECT_THROW(ReadUciSonar(path, "sonar", std::numeric_limits<double>::quiet_NaN()),
               std::invalid_argument);
  ExpectLogError([&] { ReadUciSonar(DataFile("no-such-file.csv"), "sonar", 9.0); },
                 {"no-such-file.csv"});
}

}  // namespace
}  // namespace ratem::io
