// ratem-feed: replays an events file, raw samples or a ratem-record log as
// datagrams to the sensor ports of ratemd daemons, in real time (optionally
// sped up).

#include <CLI/CLI.hpp>
#include <algorithm>
#include <boost/asio.hpp>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "cli_checks.h"
#include "datagram_sender.h"
#include "io/carmen.h"
#include "io/events_csv.h"
#include "io/samples_csv.h"
#ifdef RATEM_HAVE_ROS
#include "io/rosbag_scans.h"
#endif
#include "net/codec.h"
#include "net/datagram_log.h"
#include "net/fragments.h"
#include "node/modality_node.h"
#include "ratem.pb.h"
#include "session_keys.h"
#include "tool_main.h"
#include "udp_route.h"

namespace {

namespace asio = boost::asio;
using udp = asio::ip::udp;
using Clock = std::chrono::steady_clock;

constexpr const char* kTool = "ratem-feed";

// A bad --to, an unrouted modality or another problem of usage found before
// sending: ratem-feed exits with code 2.
using SetupError = ratem::tools::UsageError;

// Where the events of one modality go.
struct Route {
  std::string modality;
  std::string address;  // HOST:PORT as given
  udp::endpoint endpoint;
  std::size_t destination = 0;  // in Feeder::sender_
  std::uint64_t sent = 0;
};

// Parses "MODALITY=HOST:PORT" (ratem::tools::ParseUdpRoute); throws SetupError.
Route ParseRoute(asio::io_context& io, const std::string& text) {
  try {
    const ratem::tools::UdpRoute u = ratem::tools::ParseUdpRoute(io, text);
    Route r;
    r.modality = u.modality;
    r.address = u.address;
    r.endpoint = u.endpoint;
    return r;
  } catch (const std::invalid_argument& e) {
    throw SetupError(e.what());
  }
}

// `seconds` with one decimal.
std::string Seconds(double seconds) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.1f s", seconds);
  return buf;
}

// One input to send: an event, or a raw sample when `values` is not empty.
struct Item {
  double t = 0.0;
  std::uint32_t modality = 0;
  std::int64_t event = 0;
  std::vector<float> values;
  std::optional<double> t_s;                      // a replayed input's own t_s, sent as it was
  std::optional<ratem::scan::Geometry> geometry;  // a range scan's beam geometry, sent with it
};

// Inputs of any number of modalities, in time order.
struct Items {
  std::vector<std::string> modalities;
  std::vector<Item> events;
};

Items FromEvents(const ratem::EventStream& s) {
  Items items{s.modalities, {}};
  for (const ratem::TimedEvent& e : s.events)
    items.events.push_back({e.t, e.modality, e.event, {}, std::nullopt, std::nullopt});
  return items;
}

Items FromSamples(const ratem::SampleStream& s) {
  Items items{s.modalities, {}};
  for (const ratem::TimedSample& x : s.samples) {
    if (static_cast<std::size_t>(x.values.size()) > ratem::net::kMaxScanValues) {
      throw SetupError("a sample of " + std::to_string(x.values.size()) + " values: at most " +
                       std::to_string(ratem::net::kMaxScanValues) + " go to a sensor port");
    }
    Item item{x.t, x.modality, 0, {}, std::nullopt, std::nullopt};
    const auto g = s.geometry.find(s.modalities[x.modality]);
    if (g != s.geometry.end())
      item.geometry = g->second;
    for (Eigen::Index i = 0; i < x.values.size(); ++i) {
      item.values.push_back(static_cast<float>(x.values[i]));
    }
    items.events.push_back(std::move(item));
  }
  return items;
}

// The inputs of a datagram log (ratem-record), at their arrival times, each
// with its own t_s if it had one; `routes` gains the tapped daemon of each
// modality that has no --to yet. Throws std::runtime_error for a log that
// cannot be read, or ends early unless `allow_truncated`; SetupError for
// keyed inputs without a key.
Items FromLog(asio::io_context& io, const std::string& path, const ratem::net::Key* key,
              bool allow_truncated, std::vector<Route>& routes) {
  ratem::net::LogReader log(path);
  Items items;
  for (const ratem::wire::LogTap& tap : log.header().taps()) {
    const bool routed = std::any_of(routes.begin(), routes.end(),
                                    [&](const Route& r) { return r.modality == tap.modality(); });
    if (!routed)
      routes.push_back(ParseRoute(io, tap.modality() + "=" + tap.forward()));
  }
  std::map<std::string, std::uint32_t> index;
  std::uint64_t undecodable = 0;
  std::string first_problem;
  // Fragmented samples, reassembled as the daemon would (and sent again as
  // fragments of this feeder's own).
  ratem::net::FragmentAssembler fragments;
  ratem::net::WholeSample whole;
  while (std::optional<ratem::wire::LogRecord> r = log.Next()) {
    if (r->direction() != ratem::wire::LOG_INPUT)
      continue;
    const auto& bytes = r->datagram();
    ratem::net::Decoded d =
        ratem::net::Decode(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), key);
    // A log recorded in front of a sensor port without a key holds plain
    // datagrams: with --key-file (for the sessions of the replay) they are
    // read as they are.
    if (key != nullptr && d.error == ratem::net::DecodeError::kBadMac)
      d = ratem::net::Decode(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    if (d.ok() && d.envelope.has_sample_fragment()) {
      std::string why;
      const auto verdict = fragments.Add(d.envelope.sender(), d.envelope.instance(),
                                         d.envelope.sample_fragment(), r->arrival_s(), whole, why);
      if (verdict == ratem::net::FragmentAssembler::Verdict::kPending)
        continue;
      if (verdict == ratem::net::FragmentAssembler::Verdict::kRefused) {
        if (undecodable++ == 0)
          first_problem = why;
        continue;
      }
      ratem::wire::SensorSample* s = d.envelope.mutable_sensor_sample();
      s->mutable_values()->Add(whole.values.begin(), whole.values.end());
      if (whole.t_s)
        s->set_t_s(*whole.t_s);
      if (whole.geometry)
        *s->mutable_geometry() = *whole.geometry;
    }
    if (!d.ok() || !(d.envelope.has_sensor_sample() || d.envelope.has_event_sample())) {
      if (d.error == ratem::net::DecodeError::kBadMac && key == nullptr) {
        throw SetupError(path +
                         " holds keyed inputs: give the key they were sent with (--key-file)");
      }
      if (undecodable++ == 0) {
        first_problem = d.ok()
                            ? "not a sample"
                            : std::string(ratem::net::DecodeErrorName(d.error)) + ": " + d.detail;
      }
      continue;
    }
    const auto [it, added] =
        index.emplace(r->modality(), static_cast<std::uint32_t>(items.modalities.size()));
    if (added)
      items.modalities.push_back(r->modality());
    Item item;
    item.t = r->arrival_s();
    item.modality = it->second;
    if (d.envelope.has_event_sample()) {
      item.event = d.envelope.event_sample().event();
      if (d.envelope.event_sample().has_t_s())
        item.t_s = d.envelope.event_sample().t_s();
    } else {
      const ratem::wire::SensorSample& s = d.envelope.sensor_sample();
      item.values.assign(s.values().begin(), s.values().end());
      if (s.has_t_s())
        item.t_s = s.t_s();
      if (s.has_geometry()) {
        item.geometry =
            ratem::scan::Geometry{s.geometry().first_angle_rad(), s.geometry().increment_rad(),
                                  s.geometry().max_range_m()};
      }
    }
    items.events.push_back(std::move(item));
  }
  if (!log.problem().empty()) {
    if (!allow_truncated)
      throw std::runtime_error(log.problem() + " (--allow-truncated replays the records before)");
    std::cerr << "ratem-feed: warning: " << log.problem() << "; replaying the records before\n";
  }
  fragments.Expire(std::numeric_limits<double>::infinity());
  if (fragments.counters().samples_incomplete > 0) {
    std::cerr << "ratem-feed: " << path << ": skipped " << fragments.counters().samples_incomplete
              << " fragmented samples recorded incomplete\n";
  }
  if (undecodable > 0) {
    std::cerr << "ratem-feed: " << path << ": skipped " << undecodable
              << " recorded inputs that the daemon would have refused too (first: " << first_problem
              << ")\n";
  }
  return items;
}

// Sends the inputs of a stream to the routes of their modalities on schedule.
class Feeder {
 public:
  // Routes every modality of `stream` that has a --to; throws SetupError for
  // a duplicate --to, or for a modality of the stream without one unless
  // `skip_unrouted`.
  Feeder(asio::io_context& io, Items stream, std::vector<Route> routes, bool skip_unrouted)
      : io_(io), stream_(std::move(stream)), routes_(std::move(routes)) {
    for (std::size_t i = 0; i < routes_.size(); ++i) {
      for (std::size_t j = 0; j < i; ++j) {
        if (routes_[j].modality == routes_[i].modality) {
          throw SetupError("modality '" + routes_[i].modality + "' has more than one --to");
        }
      }
      routes_[i].destination = sender_.Add(routes_[i].endpoint, routes_[i].address);
    }
    route_of_.assign(stream_.modalities.size(), std::nullopt);
    for (std::size_t m = 0; m < stream_.modalities.size(); ++m) {
      for (std::size_t i = 0; i < routes_.size(); ++i) {
        if (routes_[i].modality == stream_.modalities[m])
          route_of_[m] = i;
      }
      if (!route_of_[m] && !skip_unrouted) {
        throw SetupError("modality '" + stream_.modalities[m] +
                         "' of the input file has no --to (add --to " + stream_.modalities[m] +
                         "=HOST:PORT, or --skip-unrouted)");
      }
    }
    for (const Route& r : routes_) {
      if (std::find(stream_.modalities.begin(), stream_.modalities.end(), r.modality) ==
          stream_.modalities.end()) {
        std::cerr << "ratem-feed: warning: modality '" << r.modality
                  << "' of --to does not occur in the input file\n";
      }
    }
    if (!stream_.events.empty()) {
      const double first = stream_.events.front().t;
      const double span = stream_.events.back().t - first;
      const std::size_t n = stream_.events.size();
      // The next pass starts one mean interval after the last event.
      period_ = n > 1 && span > 0 ? span + span / static_cast<double>(n - 1) : span + 1.0;
    }
  }

  // Plays the stream `passes` times (0: until interrupted), its times divided
  // by `speed`; with `with_time`, each sample carries the file's time (plus
  // the pass offset) as t_s. `interrupted`, asked while waiting for the next
  // input, stops it. Returns false if interrupted.
  bool Run(double speed, bool with_time, int passes, const std::function<bool()>& interrupted) {
    if (stream_.events.empty())
      return true;
    if (std::none_of(route_of_.begin(), route_of_.end(), [](const auto& r) { return r; })) {
      passes = 1;  // nothing to send: one pass counts the skipped rows
    }
    const double first = stream_.events.front().t;
    sender_.Handshake(ratem::tools::kHandshakeWait);
    start_ = Clock::now();
    Clock::time_point next_progress = start_ + kProgressEvery;
    for (int pass = 0; passes == 0 || pass < passes; ++pass) {
      const double offset = period_ * static_cast<double>(pass);
      for (const Item& ev : stream_.events) {
        const std::optional<std::size_t> route = route_of_[ev.modality];
        if (!route) {
          ++skipped_;
          continue;
        }
        const double due_s = (ev.t - first + offset) / speed;
        const Clock::time_point due = start_ + std::chrono::duration_cast<Clock::duration>(
                                                   std::chrono::duration<double>(due_s));
        for (;;) {
          if (interrupted()) {
            end_ = Clock::now();
            return false;
          }
          sender_.Service();
          const Clock::time_point now = Clock::now();
          if (now >= next_progress) {
            Progress(now);
            next_progress += kProgressEvery;
          }
          if (now >= due)
            break;
          std::this_thread::sleep_until(std::min({due, next_progress, now + kSleepSlice}));
        }
        Send(routes_[*route], ev,
             ev.t_s      ? ev.t_s
             : with_time ? std::optional<double>(ev.t + offset)
                         : std::nullopt);
      }
    }
    end_ = Clock::now();
    return true;
  }

  // Every datagram goes sealed in a session under `keys`, sent as its name.
  void UseSessions(ratem::tools::SessionKeys keys) {
    sender_name_ = keys.self.name;
    sender_.UseSessions(std::move(keys));
  }

  // One line: sent per modality, skipped, send errors, the datagrams sealed
  // and not, and the time the sending took.
  std::string Summary(const char* verb) const {
    std::ostringstream o;
    o << "ratem-feed: " << verb << " ";
    for (std::size_t i = 0; i < routes_.size(); ++i) {
      o << (i > 0 ? ", " : "") << routes_[i].modality << " " << routes_[i].sent;
    }
    o << " events";
    if (skipped_ > 0)
      o << ", skipped " << skipped_ << " unrouted";
    if (sender_.send_errors() > 0)
      o << ", " << sender_.send_errors() << " send errors";
    o << sender_.SessionSummary();
    o << " in " << Seconds(std::chrono::duration<double>(end_ - start_).count());
    return o.str();
  }

 private:
  static constexpr std::chrono::seconds kProgressEvery{10};
  static constexpr std::chrono::milliseconds kSleepSlice{200};

  void Progress(Clock::time_point now) const {
    std::uint64_t sent = 0;
    for (const Route& r : routes_)
      sent += r.sent;
    std::cerr << "ratem-feed: " << Seconds(std::chrono::duration<double>(now - start_).count())
              << ", sent " << sent << " events\n";
  }

  void Send(Route& route, const Item& ev, std::optional<double> t_s) {
    std::vector<ratem::wire::Envelope> envelopes;
    if (ev.values.empty()) {
      ratem::wire::EventSample* s = envelopes.emplace_back().mutable_event_sample();
      s->set_event(ev.event);
      if (t_s)
        s->set_t_s(*t_s);
    } else {
      std::optional<ratem::wire::ScanGeometry> g;
      if (ev.geometry) {
        g.emplace();
        g->set_first_angle_rad(ev.geometry->first_angle_rad);
        g->set_increment_rad(ev.geometry->increment_rad);
        g->set_max_range_m(ev.geometry->max_range_m);
      }
      envelopes = ratem::net::SplitSample(ev.values, t_s, g ? &*g : nullptr, ++samples_split_);
    }
    bool sent = true;
    for (ratem::wire::Envelope& e : envelopes) {
      e.set_sender(sender_name_);
      e.set_instance(instance_);
      e.set_sequence(sender_.NextSequence(route.destination));
      sent = sender_.Send(route.destination, ratem::net::Encode(e, nullptr)) && sent;
    }
    if (sent)
      ++route.sent;
  }

 public:
  // After the last send: sends what waits for a handshake, and waits for the
  // kernel's refusals (DatagramSender::Finish).
  void Finish() { sender_.Finish(); }
  // After the last send: names each destination where nothing listened at
  // some time, or no handshake was answered (DatagramSender::CheckReached);
  // false when nothing listened at the end, or nothing answered.
  bool CheckReached() { return sender_.CheckReached(std::cerr); }

 private:
  asio::io_context& io_;
  Items stream_;
  std::vector<Route> routes_;
  ratem::tools::DatagramSender sender_{io_, "ratem-feed"};
  std::vector<std::optional<std::size_t>> route_of_;  // per modality of the stream
  std::uint64_t samples_split_ = 0;  // SampleFragment.sample of the last sample split
  const std::uint64_t instance_ = ratem::tools::RandomInstance();
  std::string sender_name_ = "ratem-feed";  // Envelope.sender
  double period_ = 0.0;                     // seconds of file time between the starts of two passes
  Clock::time_point start_ = Clock::now();
  Clock::time_point end_ = Clock::now();
  std::uint64_t skipped_ = 0;
};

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
  std::string key_file;
  std::string identity_file;
  std::vector<std::string> accept_files;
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
  app.add_option("--rate", carmen_rate,
                 "with --carmen or --rosbag: ignore the log's timestamps (needed where they do not "
                 "advance) and space its scans evenly at HZ scans a second, in file order")
      ->check(ratem::tools::PositiveNumber());
  app.add_option("--uci-sonar", uci_file, "the UCI wall-following sonar CSV (modality 'sonar')");
  app.add_option("--uci-rate", uci_rate, "with --uci-sonar: samples per second")
      ->capture_default_str();
  app.add_option("--replay", replay_file,
                 "a ratem-record log: its inputs, at their arrival times, each with its own t_s, "
                 "to the daemons it tapped (or --to)");
  app.add_flag("--allow-truncated", allow_truncated,
               "with --replay: replay the complete records of a log that ends early");
  app.add_option("--to", to, "MODALITY=HOST:PORT of a daemon's sensor port (may repeat)");
  app.add_option("--speed", speed, "replay speed: file times are divided by this")
      ->capture_default_str()
      ->check(ratem::tools::PositiveNumber());
  app.add_flag("--with-time", with_time, "set each sample's t_s to the file's time");
  app.add_option("--loop", passes, "play the file this many times; 0: until interrupted")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--key-file", key_file,
                 "the daemons' input.key_file (the shared-key mode): every datagram goes sealed "
                 "in a session under it, sent as ratem-feed; with --replay also "
                 "the key the log's inputs were recorded under");
  app.add_option("--identity", identity_file,
                 "this feeder's secret identity file (ratemctl keygen --identity NAME FILE): "
                 "every datagram goes sealed in a session, sent as NAME; the daemons list "
                 "FILE.pub in input.sensor_keys");
  app.add_option("--accept", accept_files,
                 "with --identity: a daemon's public identity file (the .pub of its "
                 "identity.key_file) (may repeat)");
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
      throw SetupError(
          "give exactly one of --events, --samples, --carmen, --rosbag, --uci-sonar, --replay");
    }
    if (rosbag_file.empty() && topic_option->count() > 0)
      throw SetupError("--topic goes with --rosbag");
#ifndef RATEM_HAVE_ROS
    if (!rosbag_file.empty()) {
      throw SetupError(
          "--rosbag: this build has no ROS support (scripts/deps.sh installs the ROS "
          "packages; then configure and build again)");
    }
#endif
    if (!replay_file.empty() && (with_time || passes != 1))
      throw SetupError("--replay sends each input with its recorded t_s: no --with-time, --loop");
    if (allow_truncated && replay_file.empty())
      throw SetupError("--allow-truncated goes with --replay");
    if (!geometry_file.empty() && samples_file.empty())
      throw SetupError("--geometry goes with --samples (a CARMEN log and a replay carry theirs)");
    if (!laser_to.empty())
      to.push_back("laser=" + laser_to);
    if (!odom_to.empty())
      to.push_back("odom=" + odom_to);
    if (to.empty() && replay_file.empty())
      throw SetupError("no --to (or --laser-to): nowhere to send");
    std::vector<Route> routes;
    for (const std::string& t : to)
      routes.push_back(ParseRoute(io, t));
    // With --replay, --key-file may open the log while --identity seals the
    // wire; else the two are two ways to key the wire.
    ratem::tools::SessionFlags session_flags;
    session_flags.identity_file = identity_file;
    session_flags.accept_files = accept_files;
    if (replay_file.empty() || identity_file.empty())
      session_flags.key_file = key_file;
    std::optional<ratem::tools::SessionKeys> sessions =
        ratem::tools::LoadSessionKeys(session_flags, "ratem-feed");
    const std::optional<ratem::net::Key> key = ratem::tools::LoadKeyOption(key_file);
    Items items;
    if (!replay_file.empty()) {
      items = FromLog(io, replay_file, key ? &*key : nullptr, allow_truncated, routes);
    } else if (!events_file.empty()) {
      items = FromEvents(ratem::io::ReadEventsCsvFile(events_file));
    } else if (!samples_file.empty()) {
      ratem::SampleStream samples = ratem::io::ReadSamplesCsv(samples_file);
      if (!geometry_file.empty())
        samples.geometry = ratem::io::ReadGeometryCsv(geometry_file);
      items = FromSamples(samples);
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
      items = FromSamples(log);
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
      items = FromSamples(bag);
#endif
    } else {
      items = FromSamples(ratem::io::ReadUciSonar(uci_file, "sonar", uci_rate));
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
