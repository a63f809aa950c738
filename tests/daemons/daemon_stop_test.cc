#include <gtest/gtest.h>
#include <unistd.h>

#include <boost/asio.hpp>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>

#include "daemon.h"
#include "daemon_options.h"

namespace ratem::daemon {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;

// A UDP port on loopback that was free a moment ago.
std::string FreeLoopbackPort() {
  boost::asio::io_context io;
  boost::asio::ip::udp::socket s(
      io, boost::asio::ip::udp::endpoint(boost::asio::ip::make_address("127.0.0.1"), 0));
  return "127.0.0.1:" + std::to_string(s.local_endpoint().port());
}

// A stop whose signal is handled in the same pass of the loop as the expiry
// of the daemon's timers: their handlers are already queued, with success,
// when Stop() cancels them. The daemon must still run out of work and return
// from the loop, with its snapshot saved once at the stop.
TEST(DaemonStopTest, AStopBehindExpiredTimersStillEndsTheLoop) {
  const fs::path dir = fs::temp_directory_path() / ("ratem-stop-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  ::setenv("WATCHDOG_USEC", "20000", 1);  // a watchdog tick every 10 ms
  for (int run = 0; run < 5; ++run) {
    SCOPED_TRACE(run);
    DaemonOptions o;
    o.node.name = "stop";
    o.net.listen = FreeLoopbackPort();
    o.status.listen = FreeLoopbackPort();
    o.input.listen = FreeLoopbackPort();
    o.net.heartbeat_ms = 10;
    o.snapshot.path = (dir / "stop.snp").string();
    o.snapshot.interval_s = 0.005;
    boost::asio::io_context io(1);
    Daemon daemon(io, o);
    daemon.Start();
    // The stop comes due before every timer of the daemon...
    boost::asio::steady_timer stop(io);
    stop.expires_after(milliseconds(1));
    stop.async_wait([&](const boost::system::error_code& ec) {
      if (!ec)
        daemon.Stop();
    });
    // ...and the loop is busy past all of them, so that the next pass finds
    // them all expired at once: the stop first, the daemon's timers behind it.
    boost::asio::post(io, [] { std::this_thread::sleep_for(milliseconds(40)); });
    io.run_for(std::chrono::seconds(2));
    EXPECT_TRUE(io.stopped()) << "the loop still had work 2 s after the stop";
    EXPECT_FALSE(daemon.final_save_failed());
    EXPECT_TRUE(fs::exists(dir / "stop.snp"));
  }
  ::unsetenv("WATCHDOG_USEC");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace ratem::daemon
