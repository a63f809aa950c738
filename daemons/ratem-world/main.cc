// ratem-world: runs the simulated environment (libratem/world) and sends each
// sensor sample as a SensorSample datagram to the daemon of its modality, in
// real time (optionally sped up), and/or writes the samples and the robot's
// true poses as CSV files, as fast as possible.
//
// samples.csv: header t,modality,v0,...,vN-1 with N the largest dimension of
// the modalities produced; each row holds exactly its own modality's values,
// so rows of smaller modalities (the sonar's 16) have fewer columns.
// poses.csv (and --poses FILE): t,modality,x,y,theta,in_external_range, one
// row per sample, for evaluation only.
// geometry.csv: the lasers' beam geometry (io::ReadGeometryCsv), for
// ratem-sim --geometry.

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <boost/asio.hpp>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <numbers>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "cli_checks.h"
#include "config/command_line.h"
#include "config/schema.h"
#include "datagram_sender.h"
#include "io/csv_writer.h"
#include "io/samples_csv.h"
#include "net/codec.h"
#include "net/fragments.h"
#include "ratem.pb.h"
#include "session_keys.h"
#include "tool_main.h"
#include "udp_route.h"
#include "world/world.h"
#include "world/world_config.h"

namespace {

namespace asio = boost::asio;
namespace world = ratem::world;
using udp = asio::ip::udp;
using Clock = std::chrono::steady_clock;

constexpr std::chrono::seconds kProgressEvery{10};
constexpr std::chrono::milliseconds kSleepSlice{200};

constexpr const char* kTool = "ratem-world";

using ratem::tools::UsageError;

// The modality named `name`, or nullopt.
std::optional<std::uint32_t> ModalityOf(const std::string& name) {
  for (std::uint32_t m = 0; m < world::kModalityCount; ++m) {
    if (name == world::ModalityName(m))
      return m;
  }
  return std::nullopt;
}

// Where the samples of one modality go.
struct Route {
  std::string address;  // HOST:PORT as given
  udp::endpoint endpoint;
  std::size_t destination = 0;  // in Sender's DatagramSender
};

// Parses "MODALITY=HOST:PORT" (ratem::tools::ParseUdpRoute) for one of the
// world's modalities. Throws UsageError naming the argument.
std::pair<std::uint32_t, Route> ParseRoute(asio::io_context& io, const std::string& text) {
  ratem::tools::UdpRoute u;
  try {
    u = ratem::tools::ParseUdpRoute(io, text);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  const std::optional<std::uint32_t> m = ModalityOf(u.modality);
  if (!m) {
    throw UsageError("bad --to '" + text + "': modality '" + u.modality +
                     "' is not one of laser, sonar, external");
  }
  Route r;
  r.address = u.address;
  r.endpoint = u.endpoint;
  return {*m, r};
}

// Sends samples to the routes of their modalities (DatagramSender: a
// connected socket and sequence numbers per destination).
class Sender {
 public:
  // Takes the routes per modality (empty: not sent); throws UsageError for a
  // modality routed twice.
  Sender(asio::io_context& io, const std::vector<std::pair<std::uint32_t, Route>>& routes)
      : sender_(io, "ratem-world") {
    for (const auto& [m, route] : routes) {
      if (routes_[m])
        throw UsageError(std::string("modality '") + world::ModalityName(m) +
                         "' has more than one --to");
      routes_[m] = route;
      routes_[m]->destination = sender_.Add(route.endpoint, route.address);
      any_ = true;
    }
  }

  // True if some modality has a --to.
  bool any() const { return any_; }
  // True if samples of modality m are sent.
  bool routed(std::uint32_t m) const { return routes_[m].has_value(); }

  // Sends the sample to its modality's route (if any), with t_s if `with_time`
  // and the beam geometry if given. Returns true if it was sent.
  bool Send(const ratem::TimedSample& s, bool with_time,
            const std::optional<ratem::scan::Geometry>& geometry) {
    if (!routes_[s.modality])
      return false;
    const Route& route = *routes_[s.modality];
    std::optional<ratem::wire::ScanGeometry> g;
    if (geometry) {
      g.emplace();
      g->set_first_angle_rad(geometry->first_angle_rad);
      g->set_increment_rad(geometry->increment_rad);
      g->set_max_range_m(geometry->max_range_m);
    }
    values_.assign(s.values.begin(), s.values.end());
    // Up to 315 values one SensorSample, above that fragments.
    bool sent = true;
    for (ratem::wire::Envelope& e :
         ratem::net::SplitSample(values_, with_time ? std::optional<double>(s.t) : std::nullopt,
                                 g ? &*g : nullptr, ++samples_split_)) {
      e.set_sender(sender_name_);
      e.set_instance(instance_);
      e.set_sequence(sender_.NextSequence(route.destination));
      sent = sender_.Send(route.destination, ratem::net::Encode(e, nullptr)) && sent;
    }
    return sent;
  }

  std::uint64_t send_errors() const { return sender_.send_errors(); }
  // With sessions: the datagrams sealed and not (DatagramSender), else "".
  std::string SessionSummary() const { return sender_.SessionSummary(); }
  // Before the first sample: the handshakes (DatagramSender::Handshake).
  void Handshake() { sender_.Handshake(ratem::tools::kHandshakeWait); }
  // While waiting: the handshakes' answers and retries.
  void Service() { sender_.Service(); }
  // After the last sample: sends what waits for a handshake, and waits for
  // the kernel's refusals (DatagramSender::Finish).
  void Finish() { sender_.Finish(); }
  // After the last sample (DatagramSender::CheckReached): false when nothing
  // listened on a --to at the end, or no handshake was answered.
  bool CheckReached() { return sender_.CheckReached(std::cerr); }
  // Every datagram goes sealed in a session under `keys`, sent as its name.
  void UseSessions(ratem::tools::SessionKeys keys) {
    sender_name_ = keys.self.name;
    sender_.UseSessions(std::move(keys));
  }

 private:
  ratem::tools::DatagramSender sender_;
  std::array<std::optional<Route>, world::kModalityCount> routes_;
  bool any_ = false;
  const std::uint64_t instance_ = ratem::tools::RandomInstance();
  std::string sender_name_ = "ratem-world";  // Envelope.sender
  std::uint64_t samples_split_ = 0;          // SampleFragment.sample of the last sample split
  std::vector<float> values_;                // the sample being sent, as floats
};

const std::vector<std::string> kPosesHeader = {"t", "modality", "x",
                                               "y", "theta",    "in_external_range"};

// The line of the robot's pose.
std::string PoseText(const ratem::Pose& p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.2f, %.2f, %.0f deg)", p.x, p.y,
                p.theta * 180.0 / std::numbers::pi);
  return buf;
}

// Counts per modality, and what the summary reports.
struct Counts {
  std::array<std::uint64_t, world::kModalityCount> produced{};
  std::array<std::uint64_t, world::kModalityCount> sent{};
  std::uint64_t in_range = 0;
  std::uint64_t samples = 0;
};

// "laser 617 sent, sonar 987 not sent, ..." for the enabled modalities.
std::string CountsText(const Counts& c, const Sender& sender, bool external) {
  std::ostringstream o;
  for (std::uint32_t m = 0; m < world::kModalityCount; ++m) {
    if (m == world::kExternal && !external)
      continue;
    o << (m > 0 ? ", " : "") << world::ModalityName(m) << " " << c.produced[m];
    if (sender.routed(m))
      o << " (" << c.sent[m] << " sent)";
    else
      o << " (not sent)";
  }
  return o.str();
}

// What the command line asks for.
struct Args {
  world::WorldOptions options;
  double speed = 1.0;
  std::vector<std::string> to;
  std::string csv_dir;
  std::string poses_file;
  std::string walls_file;
  bool no_external = false;
  bool with_time = false;
  ratem::tools::SessionFlags session;
  std::string config_file;
};

// Parses the command line and the config file into `args`. Returns the exit
// code if ratem-world is to exit now: 0 after --help or --print-keys, 2 for a
// bad argument or configuration (reported).
std::optional<int> ParseArgs(int argc, char** argv, Args& args) {
  CLI::App app{
      "ratem-world: a simulated 2-D environment (four rooms and a corridor) with a robot\n"
      "strolling under a wall-following exploration behaviour, sampled by an on-board laser,\n"
      "a sonar ring and an external laser fixed on a wall. Sends each sample to the sensor\n"
      "port of its modality's daemon at virtual time / --speed, and/or writes CSV files.\n"
      "Every [world] key is also a flag --world.key=value that overrides --config; --seed,\n"
      "--duration and --no-external override both."};
  world::WorldOptions& options = args.options;
  ratem::config::Schema schema;
  ratem::config::BindWorldOptions(schema, &options);
  // The short flags set these, applied after the config file and the keys.
  world::WorldOptions flags = options;
  CLI::Option* seed =
      app.add_option("--seed", flags.seed, "random seed; the run is deterministic for a seed")
          ->capture_default_str();
  CLI::Option* duration =
      app.add_option("--duration", flags.duration_s, "virtual seconds to simulate")
          ->capture_default_str();
  ratem::tools::AddPositiveOption(app, "--speed", args.speed,
                                  "real-time factor: virtual time runs this many times faster");
  app.add_option("--to", args.to,
                 "MODALITY=HOST:PORT: send that modality's samples (laser, sonar, external) to "
                 "this sensor port (may repeat)");
  app.add_option("--csv", args.csv_dir,
                 "write DIR/samples.csv and DIR/poses.csv, as fast as possible");
  app.add_option("--poses", args.poses_file,
                 "write the poses CSV (t,modality,x,y,theta,...) to FILE");
  app.add_option("--walls", args.walls_file,
                 "write the world's walls (x0,y0,x1,y1 in metres) to FILE, for ratemctl map");
  app.add_flag("--no-external", args.no_external, "do not produce the external sensor");
  ratem::tools::AddSessionFlags(
      app, args.session,
      "the daemons' input.key_file (the shared-key mode): every datagram goes sealed "
      "in a session under it, sent as ratem-world",
      "this simulator's secret identity file (ratemctl keygen --identity NAME FILE): "
      "every datagram goes sealed in a session, sent as NAME; the daemons list "
      "FILE.pub in input.sensor_keys");
  app.add_flag("--with-time", args.with_time,
               "set each datagram's t_s to the sample's virtual time");
  ratem::config::CommandLine command_line(app, schema, &args.config_file,
                                          "TOML file of [world] keys");
  if (const std::optional<int> code = ratem::tools::ParseCommandLineOrPrintKeys(
          app, argc, argv, kTool, schema, [&] { command_line.Apply(); }))
    return *code;
  if (seed->count() > 0)
    options.seed = flags.seed;
  if (duration->count() > 0)
    options.duration_s = flags.duration_s;
  if (args.no_external)
    options.external = false;
  return std::nullopt;
}

// The world, where its samples go, and the output files.
struct Setup {
  std::optional<world::World> sim;
  std::optional<Sender> sender;
  std::optional<ratem::io::CsvWriter> samples_csv, poses_csv, poses_only;
};

// Builds the world and the sender with its routes and key; throws
// UsageError or std::runtime_error.
void SetUpWorldAndSender(const Args& args, asio::io_context& io, Setup& setup) {
  try {
    setup.sim.emplace(args.options);
  } catch (const std::invalid_argument& e) {
    // Only --duration can be out of range: name the flag, not the field.
    const std::string what = e.what();
    if (what.rfind("duration_s", 0) == 0)
      throw UsageError("--duration" + what.substr(10));
    throw UsageError(what);
  }
  std::vector<std::pair<std::uint32_t, Route>> routes;
  for (const std::string& t : args.to) {
    routes.push_back(ParseRoute(io, t));
    if (routes.back().first == world::kExternal && !args.options.external) {
      throw UsageError("--to " + t + " contradicts " +
                       (args.no_external ? "--no-external" : "world.external = false"));
    }
  }
  setup.sender.emplace(io, routes);
  if (std::optional<ratem::tools::SessionKeys> keys =
          ratem::tools::LoadSessionKeys(args.session, "ratem-world"))
    setup.sender->UseSessions(std::move(*keys));
}

// Writes the walls file.
void WriteWalls(const std::string& path, const world::World& sim) {
  ratem::io::CsvWriter walls(path);
  walls.Header({"x0", "y0", "x1", "y1"});
  for (const auto& w : sim.walls()) {
    for (std::size_t i = 0; i < 4; ++i)
      walls.Fixed(w[i], 4);
    walls.EndRow();
  }
  walls.Close();
}

// Opens the CSV files with their headers and writes the walls file; throws
// std::exception.
void OpenOutputs(const Args& args, Setup& setup) {
  if (!args.csv_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(args.csv_dir, ec);
    if (ec)
      throw std::runtime_error("cannot create directory '" + args.csv_dir + "': " + ec.message());
    setup.samples_csv.emplace((std::filesystem::path(args.csv_dir) / "samples.csv").string());
    setup.poses_csv.emplace((std::filesystem::path(args.csv_dir) / "poses.csv").string());
    std::size_t n = 0;
    for (std::uint32_t m = 0; m < world::kModalityCount; ++m) {
      if (m != world::kExternal || args.options.external)
        n = std::max(n, setup.sim->Dimension(m));
    }
    std::vector<std::string> header = {"t", "modality"};
    for (std::size_t i = 0; i < n; ++i)
      header.push_back("v" + std::to_string(i));
    setup.samples_csv->Header(header);
    setup.poses_csv->Header(kPosesHeader);
    // The lasers' beam geometry, for ratem-sim --geometry.
    std::map<std::string, ratem::scan::Geometry> geometry;
    for (std::uint32_t m = 0; m < world::kModalityCount; ++m) {
      if (m == world::kExternal && !args.options.external)
        continue;
      if (const auto g = setup.sim->ScanGeometry(m))
        geometry[world::ModalityName(m)] = *g;
    }
    const std::string path = (std::filesystem::path(args.csv_dir) / "geometry.csv").string();
    std::ofstream out(path);
    ratem::io::WriteGeometryCsv(geometry, out);
    if (!out.flush())
      throw std::runtime_error("writing '" + path + "' failed");
  }
  if (!args.poses_file.empty()) {
    setup.poses_only.emplace(args.poses_file);
    setup.poses_only->Header(kPosesHeader);
  }
  if (!args.walls_file.empty())
    WriteWalls(args.walls_file, *setup.sim);
}

// Sets up everything. Returns the exit code of a failure (reported): 2 for a
// bad argument, 1 for a key or identity file that cannot be used, or an
// output file.
std::optional<int> SetUp(const Args& args, asio::io_context& io, Setup& setup) {
  const int code = ratem::tools::RunTool(kTool, [&] {
    SetUpWorldAndSender(args, io, setup);
    OpenOutputs(args, setup);
    return ratem::tools::kExitOk;
  });
  return code == ratem::tools::kExitOk ? std::nullopt : std::optional<int>(code);
}

// Writes the sample's row of the poses CSV.
void WritePoseRow(const ratem::TimedSample& s, ratem::io::CsvWriter& csv) {
  csv.Fixed(s.t, 4).Text(world::ModalityName(s.modality));
  csv.Fixed(s.pose->x, 4).Fixed(s.pose->y, 4).Fixed(s.pose->theta, 4);
  csv.Integer(s.in_external_range ? 1 : 0);
  csv.EndRow();
}

// Writes the sample's rows to the CSV files open.
void WriteRows(const ratem::TimedSample& s, Setup& setup) {
  if (setup.samples_csv) {
    setup.samples_csv->Fixed(s.t, 4).Text(world::ModalityName(s.modality));
    for (float v : s.values)
      setup.samples_csv->Fixed(v, 3);
    setup.samples_csv->EndRow();
  }
  if (setup.poses_csv)
    WritePoseRow(s, *setup.poses_csv);
  if (setup.poses_only)
    WritePoseRow(s, *setup.poses_only);
}

// How far a run got.
struct Outcome {
  Counts counts;
  double reached = 0;  // the virtual time of the last sample
  bool interrupted = false;
};

// Runs the world to its end, or until `interrupted` (asked before each
// sample, and while waiting for it) says so, from `start`, sending each
// sample (paced to virtual time / --speed if any is sent) and writing it, with
// progress lines every kProgressEvery; closes the files. Throws std::exception
// if writing fails.
void RunLoop(const Args& args, Clock::time_point start, Setup& setup, Outcome& out,
             const std::function<bool()>& interrupted) {
  world::World& sim = *setup.sim;
  Sender& sender = *setup.sender;
  const bool paced = sender.any();
  Clock::time_point next_progress = start + kProgressEvery;
  const auto progress = [&](Clock::time_point now) {
    char at[32];
    std::snprintf(at, sizeof at, "%.1f", out.reached);
    std::cerr << "ratem-world: t = " << at << " s virtual, "
              << CountsText(out.counts, sender, args.options.external) << ", robot "
              << PoseText(sim.robot_pose()) << "\n";
    next_progress = now + kProgressEvery;
  };
  while (const std::optional<ratem::TimedSample> s = sim.Next()) {
    if (paced) {
      const Clock::time_point due = start + std::chrono::duration_cast<Clock::duration>(
                                                std::chrono::duration<double>(s->t / args.speed));
      for (;;) {
        if (interrupted())
          break;
        const Clock::time_point now = Clock::now();
        if (now >= next_progress)
          progress(now);
        if (now >= due)
          break;
        sender.Service();
        std::this_thread::sleep_until(std::min({due, next_progress, now + kSleepSlice}));
      }
    }
    if (interrupted()) {
      out.interrupted = true;
      break;
    }
    out.reached = s->t;
    ++out.counts.samples;
    ++out.counts.produced[s->modality];
    out.counts.in_range += s->in_external_range ? 1 : 0;
    if (sender.Send(*s, args.with_time, sim.ScanGeometry(s->modality)))
      ++out.counts.sent[s->modality];
    WriteRows(*s, setup);
    if (!paced) {
      const Clock::time_point now = Clock::now();
      if (now >= next_progress)
        progress(now);
    }
  }
  if (setup.samples_csv)
    setup.samples_csv->Close();
  if (setup.poses_csv)
    setup.poses_csv->Close();
  if (setup.poses_only)
    setup.poses_only->Close();
}

// Prints the summary line of the run, elapsed_s real seconds long.
void PrintSummary(const Args& args, const Setup& setup, const Outcome& out, double elapsed_s) {
  const Counts& counts = out.counts;
  const double share = counts.samples > 0 ? 100.0 * static_cast<double>(counts.in_range) /
                                                static_cast<double>(counts.samples)
                                          : 0.0;
  char numbers[160];
  std::snprintf(numbers, sizeof numbers, "%.1f s virtual in %.2f s", out.reached, elapsed_s);
  std::ostringstream o;
  o << "ratem-world: " << (out.interrupted ? "interrupted at " : "done: ") << numbers << "; "
    << CountsText(counts, *setup.sender, args.options.external);
  if (setup.sender->send_errors() > 0)
    o << "; " << setup.sender->send_errors() << " send errors";
  if (const std::string sealed = setup.sender->SessionSummary(); !sealed.empty())
    o << ";" << sealed.substr(1);
  std::snprintf(numbers, sizeof numbers, "%.1f", share);
  o << "; robot in the external sensor's range for " << numbers << " % of samples; robot at "
    << PoseText(setup.sim->robot_pose());
  std::cerr << o.str() << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  if (const std::optional<int> code = ParseArgs(argc, argv, args))
    return *code;

  asio::io_context io;
  Setup setup;
  if (const std::optional<int> code = SetUp(args, io, setup))
    return *code;

  const ratem::tools::StopSignals signals(io);
  if (setup.sender->any())
    setup.sender->Handshake();
  const Clock::time_point start = Clock::now();
  Outcome out;
  const int code = ratem::tools::RunTool(kTool, [&] {
    RunLoop(args, start, setup, out, [&] {
      io.poll();
      return signals.caught() != 0;
    });
    return ratem::tools::kExitOk;
  });
  if (code != ratem::tools::kExitOk)
    return code;

  const double elapsed_s = std::chrono::duration<double>(Clock::now() - start).count();
  if (setup.sender->any())
    setup.sender->Finish();
  PrintSummary(args, setup, out, elapsed_s);
  if (setup.sender->any() && !setup.sender->CheckReached())
    return ratem::tools::kExitFailure;
  return out.interrupted ? ratem::tools::kExitInterrupted : ratem::tools::kExitOk;
}
