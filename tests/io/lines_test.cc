#include "io/lines.h"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "temp_dir.h"

namespace ratem::io {
namespace {

using ratem::testing::TempDir;

std::string DataFile(const std::string& name) {
  return std::string(RATEM_SOURCE_DIR) + "/tests/data/" + name;
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Expects `f` to throw LogError whose message contains `part`.
template <typename F>
void ExpectLogError(F f, const std::string& part) {
  try {
    f();
    ADD_FAILURE() << "no LogError";
  } catch (const LogError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(part), std::string::npos) << "'" << part << "' not in: " << what;
  }
}

TEST(LinesTest, StripsLineEndsAndKeepsALastLineWithoutOne) {
  const TempDir dir;
  EXPECT_EQ(ReadLines(dir.Write("a.txt", "a\r\nb\n\nc")),
            (std::vector<std::string>{"a", "b", "", "c"}));
  EXPECT_EQ(ReadLines(dir.Write("b.txt", "a\n")), (std::vector<std::string>{"a"}));
  EXPECT_TRUE(ReadLines(dir.Write("c.txt", "")).empty());
}

TEST(LinesTest, AGzipFileGivesTheLinesOfThePlainOne) {
  const std::vector<std::string> plain = ReadLines(DataFile("carmen-extract.log"));
  EXPECT_FALSE(plain.empty());
  EXPECT_EQ(ReadLines(DataFile("carmen-extract.log.gz")), plain);
}

TEST(LinesTest, AMissingOrUnreadableFileIsALogErrorNamingIt) {
  const std::string path = DataFile("no-such-file.log");
  ExpectLogError([&] { ReadLines(path); }, path + ": cannot open: ");
  ExpectLogError([&] { ReadLines(DataFile("")); },
                 DataFile("") + ": cannot read: ");  // a directory
}

TEST(LinesTest, ACorruptOrTruncatedGzipStreamIsALogErrorNamingTheFile) {
  const TempDir dir;
  const std::string gz = ReadBytes(DataFile("carmen-extract.log.gz"));
  ASSERT_GT(gz.size(), 100u);
  const std::string truncated = dir.Write("truncated.log.gz", gz.substr(0, gz.size() / 2));
  ExpectLogError([&] { ReadLines(truncated); }, truncated + ": corrupt or truncated gzip data: ");
  const std::string garbage =
      dir.Write("garbage.log.gz", std::string("\x1f\x8b\x08\x00", 4) + std::string(64, '\x55'));
  ExpectLogError([&] { ReadLines(garbage); }, garbage + ": corrupt or truncated gzip data: ");
}

}  // namespace
}  // namespace ratem::io
