#include "io/events_csv.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>

#include "io/csv_writer.h"
#include "temp_dir.h"

namespace ratem::io {
namespace {

using ratem::testing::TempDir;

ratem::EventStream Read(const std::string& text) {
  std::istringstream in(text);
  return ReadEventsCsv(in, "ev.csv");
}

// Expects the text to be rejected with a message naming ev.csv:`line`.
void ExpectError(const std::string& text, int line, const std::string& part) {
  try {
    Read(text);
    ADD_FAILURE() << "accepted: " << text;
  } catch (const LogError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("ev.csv:" + std::to_string(line) + ":"), std::string::npos) << what;
    EXPECT_NE(what.find(part), std::string::npos) << what;
  }
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

TEST(EventsCsvTest, ReadsAnyNumberOfModalities) {
  const ratem::EventStream s =
      Read("t,modality,event\n0.0,laser,3\n0.5,sonar,1\n0.5,laser,4\r\n2,ext,0\n");
  ASSERT_EQ(s.modalities, (std::vector<std::string>{"laser", "sonar", "ext"}));
  ASSERT_EQ(s.events.size(), 4u);
  EXPECT_EQ(s.events[1].modality, 1u);
  EXPECT_EQ(s.events[2].event, 4);
  EXPECT_DOUBLE_EQ(s.events[3].t, 2.0);
}

TEST(EventsCsvTest, RoundTrips) {
  ratem::EventStream s;
  s.modalities = {"A", "B"};
  std::mt19937_64 random(7);
  std::uniform_real_distribution<double> step(0.0, 2.0);
  double t = 0.0;
  for (std::int64_t i = 0; i < 100; ++i) {
    t += step(random);
    s.events.push_back({t, static_cast<std::uint32_t>(i % 2), i * 9973 % 1'000'003});
  }
  std::ostringstream out;
  WriteEventsCsv(s, out);
  const ratem::EventStream back = Read(out.str());
  ASSERT_EQ(back.events.size(), s.events.size());
  EXPECT_EQ(back.modalities, s.modalities);
  for (std::size_t i = 0; i < s.events.size(); ++i) {
    EXPECT_NEAR(back.events[i].t, s.events[i].t, 1e-6);
    EXPECT_EQ(back.events[i].modality, s.events[i].modality);
    EXPECT_EQ(back.events[i].event, s.events[i].event);
  }
}

TEST(EventsCsvTest, WritesTimesWithTenSignificantDigits) {
  ratem::EventStream s;
  s.modalities = {"a", "b"};
  s.events = {{0.0, 0, 3}, {1.0 / 3.0, 1, 1'000'000}, {12345.678901234, 0, 0}, {1e12, 1, 7}};
  std::ostringstream out;
  WriteEventsCsv(s, out);
  EXPECT_EQ(out.str(),
            "t,modality,event\n0,a,3\n0.3333333333,b,1000000\n12345.6789,a,0\n1e+12,b,7\n");
}

TEST(EventsCsvTest, BadInputNamesFileAndLine) {
  ExpectError("", 1, "header");
  ExpectError("time,mod,ev\n", 1, "header");
  ExpectError("t,modality,event\n0,a,1\n1,a\n", 3, "3 columns");
  ExpectError("t,modality,event\n0,a,1\nx,a,1\n", 3, "time");
  ExpectError("t,modality,event\n0,a,1\ninf,a,1\n", 3, "time");
  ExpectError("t,modality,event\n1,a,1\n0.5,a,2\n", 3, "time order");
  ExpectError("t,modality,event\n0,a,one\n", 2, "non-negative integer");
  ExpectError("t,modality,event\n0,a,-1\n", 2, "non-negative integer");
  ExpectError("t,modality,event\n0,a,1.5\n", 2, "non-negative integer");
  ExpectError("t,modality,event\n0,,1\n", 2, "modality");
  ExpectError("t,modality,event\n0,bad name,1\n", 2, "modality");
  ExpectError("t,modality,event\n", 1, "no events");
  ExpectError("t,modality,event\n0,a,1\n\n2,a\n", 4, "3 columns");
}

TEST(EventsCsvTest, ReadsPlainAndGzipFiles) {
  const TempDir dir;
  const std::string text = "t, modality ,event\n0,a,1\n\n1.5,b,2\n";
  const std::string plain = dir.Write("ev.csv", text);
  const std::string gz = (dir.path() / "ev.csv.gz").string();
  gzFile file = gzopen(gz.c_str(), "wb");
  ASSERT_NE(file, nullptr);
  ASSERT_EQ(gzwrite(file, text.data(), static_cast<unsigned>(text.size())),
            static_cast<int>(text.size()));
  ASSERT_EQ(gzclose(file), Z_OK);
  for (const std::string& path : {plain, gz}) {
    const ratem::EventStream s = ReadEventsCsvFile(path);
    EXPECT_EQ(s.modalities, (std::vector<std::string>{"a", "b"}));
    ASSERT_EQ(s.events.size(), 2u);
    EXPECT_EQ(s.events[1].t, 1.5);
    EXPECT_EQ(s.events[1].event, 2);
  }
  const std::string bad = dir.Write("bad.csv", "t,modality,event\n0,a,x\n");
  try {
    ReadEventsCsvFile(bad);
    FAIL();
  } catch (const LogError& e) {
    EXPECT_NE(std::string(e.what()).find(bad + ":2: event 'x'"), std::string::npos) << e.what();
  }
}

TEST(EventsCsvTest, MissingFileIsNamed) {
  try {
    ReadEventsCsvFile("/nonexistent/ev.csv");
    FAIL();
  } catch (const LogError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/ev.csv"), std::string::npos);
  }
}

TEST(CsvWriterTest, FormatsFieldsAndRows) {
  std::ostringstream out;
  CsvWriter csv(out);
  csv.Header({"t", "name", "x"});
  csv.Fixed(1.5, 4).Text("laser").Fixed(static_cast<float>(0.1), 3).Number(0.1).Integer(-42);
  csv.EndRow();
  csv.Number(1e300).Significant(2.0 / 3.0, 3).Fixed(-0.00004, 4).Fixed(2.5, 0);
  csv.EndRow();
  csv.Close();
  EXPECT_EQ(out.str(), "t,name,x\n1.5000,laser,0.100,0.1,-42\n1e+300,0.667,-0.0000,2\n");
}

TEST(CsvWriterTest, WritesAFileAndNamesItInErrors) {
  const TempDir dir;
  const std::string path = (dir.path() / "out.csv").string();
  {
    CsvWriter csv(path);
    csv.Header({"a", "b"});
    csv.Fixed(std::numeric_limits<double>::max(), 2).Integer(1);
    csv.EndRow();
    csv.Close();
  }
  const std::string text = ReadFile(path);
  EXPECT_EQ(text.substr(0, 6), "a,b\n17");
  EXPECT_EQ(text.substr(text.size() - 6), ".00,1\n");
  try {
    CsvWriter csv((dir.path() / "missing" / "out.csv").string());
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot write '" + dir.path().string() + "/missing/"),
              std::string::npos)
        << e.what();
  }
  try {
    CsvWriter csv("/dev/full");
    csv.Header({"a"});
    for (int i = 0; i < 100'000; ++i) {
      csv.Integer(i);
      csv.EndRow();
    }
    csv.Close();
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "writing '/dev/full' failed");
  }
}

}  // namespace
}  // namespace ratem::io
