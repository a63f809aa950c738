#include "net/datagram_log.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

namespace ratem::net {
namespace {

namespace fs = std::filesystem;

struct TempDir {
  fs::path path = fs::temp_directory_path() / ("ratem-log-" + std::to_string(::getpid()));
  TempDir() { fs::create_directories(path); }
  ~TempDir() { fs::remove_all(path); }
};

wire::LogRecord Record(int i) {
  wire::LogRecord r;
  r.set_arrival_s(1.7e9 + 0.01 * i);
  r.set_direction(i % 3 == 0 ? wire::LOG_OUTPUT : wire::LOG_INPUT);
  r.set_modality(i % 2 == 0 ? "laser" : "sonar");
  std::string bytes;
  for (int k = 0; k < 1 + i % 1400; ++k)
    bytes.push_back(static_cast<char>((i * 31 + k * 7) & 0xFF));
  r.set_datagram(bytes);
  return r;
}

void Write(const fs::path& path, int n) {
  wire::LogHeader h;
  h.set_started_s(1.7e9);
  h.set_tool("test");
  wire::LogTap* tap = h.add_taps();
  tap->set_modality("laser");
  tap->set_listen("127.0.0.1:7601");
  tap->set_forward("127.0.0.1:7501");
  LogWriter w(path.string(), h);
  for (int i = 0; i < n; ++i) {
    w.Append(Record(i));
    if (i % 100 == 99)
      w.Flush();
  }
  w.Close();
  EXPECT_EQ(w.records(), static_cast<std::uint64_t>(n));
}

std::vector<std::uint8_t> Bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

void Put(const fs::path& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}

// A log header written by hand, with any magic and version.
void WriteHeader(const fs::path& path, std::uint32_t magic, std::uint32_t version) {
  wire::LogHeader h;
  h.set_magic(magic);
  h.set_format_version(version);
  const std::string body = h.SerializeAsString();
  std::string bytes(1, static_cast<char>(body.size()));  // a one-byte varint
  bytes += body;
  gzFile f = gzopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  gzwrite(f, bytes.data(), static_cast<unsigned>(bytes.size()));
  gzclose(f);
}

std::string Message(const fs::path& path) {
  try {
    LogReader r(path.string());
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "no error";
}

TEST(DatagramLogTest, RoundTripsEveryRecordExactly) {
  TempDir dir;
  const fs::path path = dir.path / "run.ratemlog";
  Write(path, 1000);
  LogReader r(path.string());
  EXPECT_EQ(r.header().magic(), kLogMagic);
  EXPECT_EQ(r.header().format_version(), kLogFormatVersion);
  ASSERT_EQ(r.header().taps_size(), 1);
  EXPECT_EQ(r.header().taps(0).forward(), "127.0.0.1:7501");
  int n = 0;
  while (std::optional<wire::LogRecord> rec = r.Next()) {
    const wire::LogRecord want = Record(n);
    EXPECT_EQ(rec->SerializeAsString(), want.SerializeAsString()) << n;
    ++n;
  }
  EXPECT_EQ(n, 1000);
  EXPECT_EQ(r.problem(), "");
  // gzip: the log is smaller than the bytes it holds.
  EXPECT_LT(fs::file_size(path), 1000u * 700u);
}

TEST(DatagramLogTest, NeverOverwritesALog) {
  TempDir dir;
  const fs::path path = dir.path / "run.ratemlog";
  Write(path, 3);
  try {
    LogWriter w(path.string(), {});
    FAIL() << "an existing log was opened for writing";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("exists"), std::string::npos) << e.what();
  }
  LogReader r(path.string());
  EXPECT_TRUE(r.Next().has_value());
}

TEST(DatagramLogTest, ACutOffLogKeepsTheRecordsBeforeAndSaysSo) {
  TempDir dir;
  const fs::path path = dir.path / "run.ratemlog";
  Write(path, 1000);
  std::vector<std::uint8_t> bytes = Bytes(path);
  bytes.resize(bytes.size() / 2);  // as if the recorder were killed
  Put(path, bytes);
  LogReader r(path.string());
  int n = 0;
  while (r.Next())
    ++n;
  // Flushed every 100 records: at least the whole flushed blocks before the
  // cut come back, and none after it.
  EXPECT_GE(n, 300);
  EXPECT_LT(n, 1000);
  EXPECT_NE(r.problem().find("after " + std::to_string(n) + " records"), std::string::npos)
      << r.problem();
  EXPECT_NE(r.problem().find(path.string()), std::string::npos) << r.problem();
}

TEST(DatagramLogTest, ACorruptByteIsFoundByTheGzipCheck) {
  TempDir dir;
  const fs::path path = dir.path / "run.ratemlog";
  Write(path, 200);
  std::vector<std::uint8_t> bytes = Bytes(path);
  // A byte in the middle of the compressed data: either inflate or the CRC at
  // the end refuses the stream.
  bytes[bytes.size() / 2] ^= 0xFF;
  Put(path, bytes);
  int n = 0;
  std::string problem;
  try {
    LogReader r(path.string());
    while (r.Next())
      ++n;
    problem = r.problem();
  } catch (const std::runtime_error& e) {
    problem = e.what();
  }
  EXPECT_FALSE(problem.empty()) << "read " << n << " records from a corrupt log";
  EXPECT_LT(n, 200);
}

TEST(DatagramLogTest, NotALogIsRefusedNamingTheFile) {
  TempDir dir;
  const fs::path missing = dir.path / "missing.ratemlog";
  EXPECT_NE(Message(missing).find(missing.string()), std::string::npos) << Message(missing);
  const fs::path plain = dir.path / "plain.txt";
  { std::ofstream(plain) << "t,modality,event\n0,a,1\n"; }
  EXPECT_NE(Message(plain).find(plain.string()), std::string::npos) << Message(plain);
  // A gzip file of delimited messages with another magic or version.
  const fs::path other = dir.path / "other.ratemlog";
  WriteHeader(other, 0x12345678, kLogFormatVersion);
  EXPECT_NE(Message(other).find("wrong magic"), std::string::npos) << Message(other);
  const fs::path newer = dir.path / "newer.ratemlog";
  WriteHeader(newer, kLogMagic, kLogFormatVersion + 1);
  EXPECT_NE(Message(newer).find("format version 2"), std::string::npos) << Message(newer);
  const fs::path good = dir.path / "good.ratemlog";
  WriteHeader(good, kLogMagic, kLogFormatVersion);
  EXPECT_EQ(Message(good), "no error");
  const fs::path empty = dir.path / "empty.ratemlog";
  Put(empty, {});
  EXPECT_NE(Message(empty).find("not a ratem log"), std::string::npos) << Message(empty);
}

}  // namespace
}  // namespace ratem::net
