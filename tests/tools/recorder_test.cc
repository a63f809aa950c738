// tools::Recorder (ratem-record's core) between sockets of the test's own
// on 127.0.0.1, into a datagram log read back with net::LogReader.

#include "recorder.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <boost/asio.hpp>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "tool_main.h"

namespace {

namespace asio = boost::asio;
namespace fs = std::filesystem;
using udp = asio::ip::udp;
using ratem::tools::Recorder;
using ratem::tools::RecordPort;

// A free UDP port on 127.0.0.1 (bound once and released).
int FreePort() {
  asio::io_context io;
  udp::socket s(io, udp::endpoint(asio::ip::address_v4::loopback(), 0));
  return s.local_endpoint().port();
}

std::string Loopback(int port) {
  return "127.0.0.1:" + std::to_string(port);
}

// A path in a fresh temporary directory, removed with it.
class TempLog {
 public:
  TempLog() {
    dir_ = fs::temp_directory_path() /
           ("recorder_test." + std::to_string(::getpid()) + "." + std::to_string(counter_++));
    fs::create_directories(dir_);
  }
  ~TempLog() { fs::remove_all(dir_); }
  std::string path() const { return (dir_ / "log.gz").string(); }

 private:
  static inline int counter_ = 0;
  fs::path dir_;
};

// Sends `bytes` to 127.0.0.1:`port`.
void SendTo(int port, const std::string& bytes) {
  asio::io_context io;
  udp::socket s(io, udp::v4());
  s.send_to(asio::buffer(bytes),
            udp::endpoint(asio::ip::address_v4::loopback(), static_cast<unsigned short>(port)));
}

struct Record {
  ratem::wire::LogDirection direction;
  std::string modality;
  std::string datagram;
};

std::vector<Record> ReadBack(const std::string& path, std::string* problem = nullptr) {
  ratem::net::LogReader log(path);
  std::vector<Record> out;
  while (const auto r = log.Next())
    out.push_back({r->direction(), r->modality(), r->datagram()});
  if (problem)
    *problem = log.problem();
  return out;
}

// Runs `io` until `done` or 2 s.
template <typename Done>
void RunUntil(asio::io_context& io, Done done) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (!done() && std::chrono::steady_clock::now() < end)
    io.run_for(std::chrono::milliseconds(10));
}

TEST(RecorderTest, RecordsWhatArrivesAndForwardsTapsUnchanged) {
  TempLog file;
  asio::io_context io;
  // The daemon's sensor port behind the tap.
  udp::socket daemon(io, udp::endpoint(asio::ip::address_v4::loopback(), 0));
  daemon.non_blocking(true);
  const int tap_at = FreePort();
  const int output_at = FreePort();
  std::vector<RecordPort> ports;
  ports.push_back(ratem::tools::ParseTap(
      io, "laser=" + Loopback(tap_at) + "," + Loopback(daemon.local_endpoint().port())));
  ports.push_back(ratem::tools::ParseOutput(io, "laser=" + Loopback(output_at)));
  EXPECT_EQ(ports[0].forward_text, Loopback(daemon.local_endpoint().port()));
  ratem::wire::LogHeader header;
  header.set_tool("recorder_test");
  ratem::net::LogWriter log(file.path(), header);
  Recorder recorder(io, std::move(ports), log, 1 << 20, 0);
  recorder.Start();

  SendTo(tap_at, "not even a datagram of ours");
  SendTo(output_at, "a result");
  std::array<char, 256> got{};
  std::size_t forwarded = 0;
  RunUntil(io, [&] {
    boost::system::error_code ec;
    udp::endpoint from;
    const std::size_t n = daemon.receive_from(asio::buffer(got), from, 0, ec);
    if (!ec)
      forwarded = n;
    return forwarded > 0 && recorder.ports()[1].received > 0;
  });
  EXPECT_EQ(std::string(got.data(), forwarded), "not even a datagram of ours");
  EXPECT_EQ(recorder.ports()[0].received, 1u);
  EXPECT_EQ(recorder.ports()[0].forwarded, 1u);
  EXPECT_EQ(recorder.ports()[1].received, 1u);
  EXPECT_EQ(recorder.not_recorded(), 0u);
  EXPECT_TRUE(recorder.failure().empty());
  const std::string summary = recorder.Summary();
  EXPECT_NE(summary.find("1 inputs and 1 outputs, 2 records"), std::string::npos) << summary;
  log.Close();

  std::string problem;
  const std::vector<Record> records = ReadBack(file.path(), &problem);
  EXPECT_TRUE(problem.empty()) << problem;
  ASSERT_EQ(records.size(), 2u);
  for (const Record& r : records) {
    EXPECT_EQ(r.modality, "laser");
    EXPECT_EQ(r.datagram,
              r.direction == ratem::wire::LOG_INPUT ? "not even a datagram of ours" : "a result");
  }
  EXPECT_NE(records[0].direction, records[1].direction);
}

TEST(RecorderTest, AtItsLimitItCountsWhatItCannotRecordAndGoesOnForwarding) {
  TempLog file;
  asio::io_context io;
  udp::socket daemon(io, udp::endpoint(asio::ip::address_v4::loopback(), 0));
  daemon.non_blocking(true);
  const int tap_at = FreePort();
  std::vector<RecordPort> ports;
  ports.push_back(ratem::tools::ParseTap(
      io, "laser=" + Loopback(tap_at) + "," + Loopback(daemon.local_endpoint().port())));
  ratem::net::LogWriter log(file.path(), ratem::wire::LogHeader());
  Recorder recorder(io, std::move(ports), log, /*max_bytes=*/150, 0);
  recorder.Start();
  const std::string datagram(100, 'x');
  for (int i = 0; i < 3; ++i)
    SendTo(tap_at, datagram);
  int forwarded = 0;
  RunUntil(io, [&] {
    std::array<char, 256> got{};
    boost::system::error_code ec;
    udp::endpoint from;
    daemon.receive_from(asio::buffer(got), from, 0, ec);
    forwarded += ec ? 0 : 1;
    return forwarded == 3;
  });
  EXPECT_EQ(forwarded, 3);
  EXPECT_EQ(recorder.not_recorded(), 2u);
  EXPECT_NE(recorder.Summary().find("2 datagrams NOT recorded"), std::string::npos);
  log.Close();
  EXPECT_EQ(ReadBack(file.path()).size(), 1u);
}

TEST(RecorderTest, ItsDurationStopsTheLoop) {
  TempLog file;
  asio::io_context io;
  std::vector<RecordPort> ports;
  ports.push_back(ratem::tools::ParseOutput(io, "laser=" + Loopback(FreePort())));
  ratem::net::LogWriter log(file.path(), ratem::wire::LogHeader());
  Recorder recorder(io, std::move(ports), log, 1 << 20, /*duration_s=*/0.2);
  recorder.Start();
  const auto start = std::chrono::steady_clock::now();
  io.run();  // returns once stopped
  const auto took = std::chrono::steady_clock::now() - start;
  EXPECT_GE(took, std::chrono::milliseconds(190));
  EXPECT_LT(took, std::chrono::milliseconds(1500));
}

TEST(RecorderTest, BadTapsAndOutputsAreUsageErrors) {
  asio::io_context io;
  EXPECT_THROW(ratem::tools::ParseTap(io, "laser=127.0.0.1:9"), ratem::tools::UsageError);
  EXPECT_THROW(ratem::tools::ParseTap(io, "bad name=127.0.0.1:9,127.0.0.1:10"),
               ratem::tools::UsageError);
  EXPECT_THROW(ratem::tools::ParseOutput(io, "laser=127.0.0.1:0"), ratem::tools::UsageError);
}

}  // namespace
