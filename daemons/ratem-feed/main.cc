// ratem-feed: replays an events file, raw samples or a ratem-record log as
// datagrams to the sensor ports of ratemd daemons, in real time (optionally
// sped up).

#include <CLI/CLI.hpp>
#include <boost/asio.hpp>
#include <cmath>
#include <cstdint>
#include <functional>
#include <iostream>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli_checks.h"
#include "feeder.h"
#include "io/carmen.h"
#include "io/events_csv.h"
#include "io/samples_csv.h"
#ifdef RATEM_HAVE_ROS
#include "io/rosbag_scans.h"
#endif
#include "net/codec.h"
#include "node/modality_node.h"
#include "session_keys.h"
#include "tool_main.h"
#include "udp_route.h"

namespace {

namespace asio = boost::asio;

constexpr const char* kTool = "ratem-feed";

// A bad --to, an unrouted modality or another problem of usage found before
// sending: ratem-feed exits with code 2.
using ratem::tools::UsageError;

using ratem::tools::Feeder;
using ratem::tools::FeedItems;
using ratem::tools::FeedRoute;

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "ratem-feed: replays an events file (t,modality,event) as EventSample datagrams, or raw\n"
      "samples (a samples CSV, a CARMEN log, the UCI sonar file) as SensorSample datagrams, to\n"
      "the sensor ports of ratemd daemons, at the file's times divided by --speed."};
  std::string events_file;
  std::string samples_file;
  std::string geometry_file;
  std::string carmen_file;
  std::string rosbag_file;
  std::string rosbag_topic = "/scan";
  std::string uci_file;
  std::string replay_file;
  bool allow_truncated = false;
  double uci_rate = 9.0;
  double carmen_rate = 0.0;
  std::string laser_to;
  std::string odom_to;
  std::vector<std::string> to;
  double speed = 1.0;
  bool with_time = false;
  bool skip_unrouted = false;
  ratem::tools::SessionFlags session;
  int passes = 1;
  app.add_option("--events", events_file, "events file, header t,modality,event");
  app.add_option("--samples", samples_file, "samples file, header t,modality,v0,v1,...");
  app.add_option("--geometry", geometry_file,
                 "with --samples: the beam geometry of its range scans, sent with each of them "
                 "(header modality,first_angle_deg,increment_deg,max_range_m; ratem-world "
                 "--csv writes one)");
  app.add_option("--carmen", carmen_file, "CARMEN log (.gz or plain): laser and odometry");
  app.add_option("--rosbag", rosbag_file,
                 "a ROS 1 bag: the sensor_msgs/LaserScan messages of --topic, as modality "
                 "'laser', each with its beam geometry and header.stamp (builds with ROS only)");
  CLI::Option* topic_option =
      app.add_option("--topic", rosbag_topic, "with --rosbag: the LaserScan topic")
          ->capture_default_str();
  app.add_option("--laser-to", laser_to,
                 "with --carmen or --rosbag: HOST:PORT of the laser daemon");
  app.add_option("--odom-to", odom_to, "with --carmen: HOST:PORT of the odometry daemon");
  ratem::tools::AddLogRateOption(app, carmen_rate);
  app.add_option("--uci-sonar", uci_file, "the UCI wall-following sonar CSV (modality 'sonar')");
  app.add_option("--uci-rate", uci_rate, "with --uci-sonar: samples per second")
      ->capture_default_str();
  app.add_option("--replay", replay_file,
                 "a ratem-record log: its inputs, at their arrival times, each with its own t_s, "
                 "to the daemons it tapped (or --to)");
  app.add_flag("--allow-truncated", allow_truncated,
               "with --replay: replay the complete records of a log that ends early");
  app.add_option("--to", to, "MODALITY=HOST:PORT of a daemon's sensor port (may repeat)");
  ratem::tools::AddPositiveOption(app, "--speed", speed,
                                  "replay speed: file times are divided by this");
  app.add_flag("--with-time", with_time, "set each sample's t_s to the file's time");
  app.add_option("--loop", passes, "play the file this many times; 0: until interrupted")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  ratem::tools::AddSessionFlags(
      app, session,
      "the daemons' input.key_file (the shared-key mode): every datagram goes sealed "
      "in a session under it, sent as ratem-feed; with --replay also "
      "the key the log's inputs were recorded under",
      "this feeder's secret identity file (ratemctl keygen --identity NAME FILE): "
      "every datagram goes sealed in a session, sent as NAME; the daemons list "
      "FILE.pub in input.sensor_keys");
  app.add_flag("--skip-unrouted", skip_unrouted,
               "skip (and count) rows of modalities without a --to instead of failing");
  if (const std::optional<int> code = ratem::tools::ParseCommandLine(app, argc, argv, kTool))
    return *code;

  // The io_context outlives the feeder's sockets: declared first, destroyed last.
  asio::io_context io;
  std::optional<Feeder> feeder;
  // usage: 2; a file that cannot be read or sent: 1 (README, "Exit codes")
  const int set_up = ratem::tools::RunTool(kTool, [&] {
    const int inputs = !events_file.empty() + !samples_file.empty() + !carmen_file.empty() +
                       !rosbag_file.empty() + !uci_file.empty() + !replay_file.empty();
    if (inputs != 1) {
      throw UsageError(
          "give exactly one of --events, --samples, --carmen, --rosbag, --uci-sonar, --replay");
    }
    if (rosbag_file.empty() && topic_option->count() > 0)
      throw UsageError("--topic goes with --rosbag");
#ifndef RATEM_HAVE_ROS
    if (!rosbag_file.empty()) {
      throw UsageError(
          "--rosbag: this build has no ROS support (scripts/deps.sh installs the ROS "
          "packages; then configure and build again)");
    }
#endif
    if (!replay_file.empty() && (with_time || passes != 1))
      throw UsageError("--replay sends each input with its recorded t_s: no --with-time, --loop");
    if (allow_truncated && replay_file.empty())
      throw UsageError("--allow-truncated goes with --replay");
    if (!geometry_file.empty() && samples_file.empty())
      throw UsageError("--geometry goes with --samples (a CARMEN log and a replay carry theirs)");
    if (!laser_to.empty())
      to.push_back("laser=" + laser_to);
    if (!odom_to.empty())
      to.push_back("odom=" + odom_to);
    if (to.empty() && replay_file.empty())
      throw UsageError("no --to (or --laser-to): nowhere to send");
    std::vector<FeedRoute> routes;
    for (const std::string& t : to)
      routes.push_back(ratem::tools::ParseFeedRoute(io, t));
    // With --replay, --key-file may open the log while --identity seals the
    // wire; else the two are two ways to key the wire.
    ratem::tools::SessionFlags session_flags = session;
    if (!replay_file.empty() && !session.identity_file.empty())
      session_flags.key_file.clear();
    std::optional<ratem::tools::SessionKeys> sessions =
        ratem::tools::LoadSessionKeys(session_flags, "ratem-feed");
    const std::optional<ratem::net::Key> key = ratem::tools::LoadKeyOption(session.key_file);
    FeedItems items;
    if (!replay_file.empty()) {
      items =
          ratem::tools::FromLog(io, replay_file, key ? &*key : nullptr, allow_truncated, routes);
    } else if (!events_file.empty()) {
      items = ratem::tools::FromEvents(ratem::io::ReadEventsCsvFile(events_file));
    } else if (!samples_file.empty()) {
      ratem::SampleStream samples = ratem::io::ReadSamplesCsv(samples_file);
      if (!geometry_file.empty())
        samples.geometry = ratem::io::ReadGeometryCsv(geometry_file);
      items = ratem::tools::FromSamples(samples);
    } else if (!carmen_file.empty()) {
      ratem::io::CarmenOptions c;
      if (odom_to.empty())
        c.odom_modality.clear();
      c.rate_hz = carmen_rate;
      const ratem::SampleStream log = ratem::io::ReadCarmen(carmen_file, c);
      if (log.skipped > 0) {
        std::cerr << "ratem-feed: " << carmen_file << ": skipped " << log.skipped
                  << " malformed lines\n";
      }
      // The beam geometry goes with each scan (scan_match); the pairs front
      // ends take their field of view from the daemon's config: say what it
      // needs where the log's scans are not the default 180 degrees.
      for (const auto& [modality, fov] : log.scan_fov_deg) {
        if (std::abs(fov - ratem::clustering::ClusteringOptions{}.scan_fov_deg) >
            ratem::io::kFovSlackDeg) {
          std::cerr << "ratem-feed: note: " << carmen_file << ": the " << modality << " scans span "
                    << fov << " degrees: give that daemon clustering.scan_fov_deg = " << fov
                    << "\n";
        }
      }
      items = ratem::tools::FromSamples(log);
    } else if (!rosbag_file.empty()) {
#ifdef RATEM_HAVE_ROS
      ratem::io::RosbagOptions o;
      o.topic = rosbag_topic;
      o.rate_hz = carmen_rate;
      ratem::io::RosbagSummary seen;
      const ratem::SampleStream bag = ratem::io::ReadRosbagScans(rosbag_file, o, &seen);
      if (seen.ranges_replaced > 0) {
        std::cerr << "ratem-feed: note: " << rosbag_file << " " << rosbag_topic << ": "
                  << seen.ranges_replaced
                  << " ranges NaN, infinite or outside [range_min, range_max] sent as range_max "
                     "(no return)\n";
      }
      items = ratem::tools::FromSamples(bag);
#endif
    } else {
      items = ratem::tools::FromSamples(ratem::io::ReadUciSonar(uci_file, "sonar", uci_rate));
    }
    feeder.emplace(io, std::move(items), std::move(routes), skip_unrouted);
    if (sessions)
      feeder->UseSessions(std::move(*sessions));
    return ratem::tools::kExitOk;
  });
  if (set_up != ratem::tools::kExitOk)
    return set_up;

  const ratem::tools::StopSignals signals(io);
  return ratem::tools::RunTool(kTool, [&] {
    const bool finished = feeder->Run(speed, with_time, passes, [&] {
      io.poll();
      return signals.caught() != 0;
    });
    feeder->Finish();
    std::cerr << feeder->Summary(finished ? "sent" : "interrupted after") << "\n";
    if (!feeder->CheckReached())
      return ratem::tools::kExitFailure;
    return finished ? ratem::tools::kExitOk : ratem::tools::kExitInterrupted;
  });
}
