// Pictures and watching: `ratemctl map` fits a large
// snapshot in at most 4000 px on a side, with a legend, a metre scale over
// the world and its recognitions coloured right or wrong; `ratemctl watch
// --json` prints one JSON object per refresh with a timestamp, and its table
// fits 100 columns. Real ratemd processes on loopback, real graphviz.

#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <sstream>
#include <thread>

#include "harness.h"
#include "net/codec.h"
#include "raw_peer.h"

namespace ratem::testing {
namespace {

using std::chrono::milliseconds;

// A robot going round a loop of kPlaces places kLaps times, three samples
// at each, 10 samples a second in its own time (t_s): every place is an
// event of its own (2-D values on a grid 1 apart, precision 0.5), so the map
// grows a receptor per place and learns the loop's timing.
constexpr int kPlaces = 150;
constexpr int kLaps = 3;
constexpr int kPerPlace = 3;
constexpr int kSamples = kPlaces * kLaps * kPerPlace;
constexpr double kT0 = 1000.0;

int PlaceOf(int i) {
  return (i / kPerPlace) % kPlaces;
}
int LapOf(int i) {
  return i / (kPerPlace * kPlaces);
}
double TimeOf(int i) {
  return kT0 + 0.1 * i;
}

wire::Envelope Sample(RawPeer& sensor, int i) {
  wire::Envelope e = sensor.Envelope();
  wire::SensorSample* s = e.mutable_sensor_sample();
  const int place = PlaceOf(i);
  s->add_values(static_cast<float>(place % 12) + 0.01F * static_cast<float>(i % 3));
  s->add_values(static_cast<float>(place / 12));
  s->set_t_s(TimeOf(i));
  return e;
}

// The robot's pose at sample i, metres times `scale`: place k sits on a grid
// 2 m apart, except that on the last lap the first kMoved places are 40 m
// away, so that their recognitions there are wrong.
constexpr int kMoved = 30;
std::array<double, 2> PoseOf(int i, double scale) {
  const int place = PlaceOf(i);
  double x = 2.0 * (place % 12);
  const double y = 2.0 * (place / 12);
  if (LapOf(i) == kLaps - 1 && place < kMoved)
    x += 40.0;
  return {x * scale, y * scale};
}

// Width and height from a PNG's IHDR chunk; {0, 0} when it is not a PNG.
std::array<std::uint32_t, 2> PngSize(const fs::path& png) {
  std::ifstream in(png, std::ios::binary);
  std::array<unsigned char, 24> h{};
  in.read(reinterpret_cast<char*>(h.data()), h.size());
  if (!in || std::string(h.begin(), h.begin() + 8) != "\x89PNG\r\n\x1a\n" ||
      std::string(h.begin() + 12, h.begin() + 16) != "IHDR") {
    return {0, 0};
  }
  const auto be32 = [&](std::size_t at) {
    return (std::uint32_t{h[at]} << 24) | (std::uint32_t{h[at + 1]} << 16) |
           (std::uint32_t{h[at + 2]} << 8) | std::uint32_t{h[at + 3]};
  };
  return {be32(16), be32(20)};
}

std::string Read(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::size_t Count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1))
    ++n;
  return n;
}

// Display columns of a UTF-8 line: its code points.
std::size_t Columns(const std::string& line) {
  std::size_t n = 0;
  for (const char c : line)
    n += (static_cast<unsigned char>(c) & 0xC0) != 0x80 ? 1 : 0;
  return n;
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    lines.push_back(line);
  return lines;
}

CommandResult Map(const fs::path& dir, const std::vector<std::string>& args) {
  std::vector<std::string> argv = {Binary("ratemctl").string(), "map"};
  argv.insert(argv.end(), args.begin(), args.end());
  return RunCommand(argv, dir);
}

void WritePoses(const fs::path& path, double scale) {
  std::ofstream p(path);
  p << "t,modality,x,y,theta\n";
  for (int i = 0; i < kSamples; ++i) {
    const auto xy = PoseOf(i, scale);
    p << TimeOf(i) << ",A," << xy[0] << "," << xy[1] << ",0\n";
  }
}

TEST(MapTest, LargeSnapshotFitsWithLegendScaleAndRightWrongColours) {
  TempDir dir;
  const fs::path key = dir.path() / "ratem.key";
  ASSERT_EQ(RunCommand({Binary("ratemctl").string(), "keygen", key.string()}, dir.path()).code, 0);
  const fs::path snapshot = dir.path() / "a.snp";
  const DaemonPorts a = FreePorts();
  const int out = FreeUdpPort();
  auto pa = StartDaemon(
      "A", a, {}, dir.path(),
      {"--input.use_sample_time=true", "--input.key_file=" + key.string(),
       "--clustering.precision=0.5", "--mapping.t_pmax_s=0.01",
       "--snapshot.path=" + snapshot.string(), "--output.to=127.0.0.1:" + std::to_string(out)});
  ASSERT_FALSE(
      WaitFor(a, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << pa->Log();
  const fs::path results = dir.path() / "results.jsonl";
  Process listen(
      {Binary("ratemctl").string(), "listen", "--json", "127.0.0.1:" + std::to_string(out)},
      results);
  std::this_thread::sleep_for(milliseconds(300));
  RawPeer sensor("sensor", net::NewInstance());
  sensor.set_key(net::LoadKeyFile(key.string()));
  for (int i = 0; i < kSamples; ++i) {
    sensor.Send(a.input, Sample(sensor, i));
    std::this_thread::sleep_for(milliseconds(1));
  }
  const Json status = WaitFor(a, dir.path(), milliseconds(15000),
                              [](const Json& s) { return Num(s, "samples_in") == kSamples; });
  ASSERT_EQ(Num(status, "samples_in"), kSamples) << pa->Log();
  std::this_thread::sleep_for(milliseconds(300));  // the last results reach the listener
  listen.Signal(SIGTERM);
  listen.Wait(milliseconds(2000));
  pa->Signal(SIGTERM);
  ASSERT_EQ(pa->Wait(milliseconds(5000)), 0) << pa->Log();
  const auto receptors = static_cast<std::size_t>(Num(status, "receptors"));
  ASSERT_GE(receptors, static_cast<std::size_t>(kPlaces)) << status.dump();

  // Without poses: laid out by sfdp (more than 60 nodes), with a legend, and
  // at most 4000 px on a side (graphviz's dot made such a chain tens of
  // thousands of pixels wide).
  const fs::path png = dir.path() / "map.png";
  const fs::path dot = dir.path() / "map.dot";
  const auto started = std::chrono::steady_clock::now();
  const CommandResult plain =
      Map(dir.path(), {snapshot.string(), "--png", png.string(), "--dot", dot.string()});
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  ASSERT_EQ(plain.code, 0) << plain.out;
  const auto size = PngSize(png);
  std::printf("map of %zu receptors: %u x %u px in %.2f s\n", receptors, size[0], size[1], seconds);
  EXPECT_GT(size[0], 0u);
  EXPECT_LE(size[0], 4000u);
  EXPECT_LE(size[1], 4000u);
  const std::string text = Read(dot);
  EXPECT_NE(text.find("layout=sfdp"), std::string::npos);
  EXPECT_NE(text.find("legend [shape=plaintext"), std::string::npos);
  EXPECT_NE(text.find("<B>legend</B>"), std::string::npos);
  EXPECT_NE(text.find("internal edge"), std::string::npos);
  EXPECT_EQ(Count(text, "[label=\"r"), receptors);  // every receptor, the legend beside them
  EXPECT_EQ(Count(text, " -> r"), static_cast<std::size_t>(Num(status, "internal_edges")));
  // The legend is drawn: graphviz's own SVG of the DOT names it.
  const CommandResult svg = RunCommand({"sfdp", "-Tsvg", dot.string()}, dir.path());
  ASSERT_EQ(svg.code, 0) << svg.out.substr(0, 2000);
  EXPECT_NE(svg.out.find("<title>legend</title>"), std::string::npos);
  EXPECT_NE(svg.out.find("internal edge"), std::string::npos);

  // --max-px: a smaller cap holds too.
  const fs::path small = dir.path() / "small.png";
  ASSERT_EQ(Map(dir.path(), {snapshot.string(), "--png", small.string(), "--max-px", "800"}).code,
            0);
  const auto small_size = PngSize(small);
  EXPECT_GT(small_size[0], 0u);
  EXPECT_LE(small_size[0], 800u);
  EXPECT_LE(small_size[1], 800u);

  // Over the world: a metre scale bar, and each recognition judged against
  // the poses. The last lap's first kMoved places are 40 m from where their
  // receptors were learned: wrong; the rest of the later laps: right.
  const fs::path poses = dir.path() / "poses.csv";
  WritePoses(poses, 1.0);
  const fs::path walls = dir.path() / "walls.csv";
  { std::ofstream(walls) << "x0,y0,x1,y1\n-1,-1,63,-1\n-1,-1,-1,27\n"; }
  const fs::path laid_png = dir.path() / "laid.png";
  const fs::path laid_dot = dir.path() / "laid.dot";
  const CommandResult laid =
      Map(dir.path(),
          {snapshot.string(), "--poses", poses.string(), "--results", results.string(), "--walls",
           walls.string(), "--png", laid_png.string(), "--dot", laid_dot.string()});
  ASSERT_EQ(laid.code, 0) << laid.out;
  const std::string laid_text = Read(laid_dot);
  EXPECT_EQ(Count(laid_text, "[pos="), receptors) << laid.out;  // every receptor placed
  EXPECT_NE(laid_text.find("<B>legend</B>"), std::string::npos);
  // The scale bar: 1, 2 or 5 times a power of ten metres, at most a quarter
  // of the 64 m width: 10 m.
  EXPECT_NE(laid_text.find("BGCOLOR=\"black\""), std::string::npos);
  EXPECT_NE(laid_text.find(">  10 m</TD>"), std::string::npos) << laid_text.substr(0, 3000);
  // (No std::regex: GCC 12 warns inside <regex> under the sanitizer build.)
  const std::size_t at = laid.out.find("recognitions ");
  ASSERT_NE(at, std::string::npos) << laid.out;
  int wrong = -1;
  int right = -1;
  ASSERT_EQ(std::sscanf(laid.out.c_str() + at, "recognitions %d wrong, %d right", &wrong, &right),
            2)
      << laid.out;
  std::printf("recognitions over the world: %d right, %d wrong\n", right, wrong);
  EXPECT_GT(right, 0);
  EXPECT_GT(wrong, 0);
  EXPECT_LE(wrong, kMoved);
  EXPECT_NE(laid_text.find("fillcolor=\"#2ca02c\""), std::string::npos);  // a receptor mostly right
  EXPECT_NE(laid_text.find("fillcolor=\"#d62728\""), std::string::npos);  // one mostly wrong
  EXPECT_EQ(Count(laid_text, "[shape=point, width=0.06"), static_cast<std::size_t>(right + wrong));
  const auto laid_size = PngSize(laid_png);
  EXPECT_GT(laid_size[0], 0u);
  EXPECT_LE(laid_size[0], 4000u);
  EXPECT_LE(laid_size[1], 4000u);

  // A world 100 times larger (6.4 km): drawn at a scale that fits, its bar
  // 1 km.
  const fs::path far_poses = dir.path() / "far.csv";
  WritePoses(far_poses, 100.0);
  const fs::path far_walls = dir.path() / "far-walls.csv";
  { std::ofstream(far_walls) << "x0,y0,x1,y1\n-100,-100,6300,-100\n-100,-100,-100,2700\n"; }
  const fs::path far_png = dir.path() / "far.png";
  const fs::path far_dot = dir.path() / "far.dot";
  const CommandResult far =
      Map(dir.path(),
          {snapshot.string(), "--poses", far_poses.string(), "--results", results.string(),
           "--walls", far_walls.string(), "--png", far_png.string(), "--dot", far_dot.string()});
  ASSERT_EQ(far.code, 0) << far.out;
  const auto far_size = PngSize(far_png);
  std::printf("a 100 times larger world: %u x %u px\n", far_size[0], far_size[1]);
  EXPECT_GT(far_size[0], 1000u);  // scaled to fit, not to a speck
  EXPECT_LE(far_size[0], 4000u);
  EXPECT_LE(far_size[1], 4000u);
  EXPECT_NE(Read(far_dot).find(">  1000 m</TD>"), std::string::npos);
}

// ratemctl status --json of `ports`, keys in their order.
nlohmann::ordered_json OrderedStatus(const DaemonPorts& ports, const fs::path& dir) {
  const CommandResult r = RunCommand(
      {Binary("ratemctl").string(), "status", "--target", ports.status_address(), "--json"}, dir);
  return r.code == 0 ? nlohmann::ordered_json::parse(r.out) : nlohmann::ordered_json();
}

TEST(WatchTest, JsonPerRefreshWithTimestampsAndATableOfAtMost100Columns) {
  TempDir dir;
  const DaemonPorts a = FreePorts();
  const DaemonPorts b = FreePorts();
  const std::string long_name = "external-laser-at-the-far-door";
  auto pa = StartDaemon("laser", a, {b.peer_address()}, dir.path());
  auto pb = StartDaemon(long_name, b, {a.peer_address()}, dir.path());
  const Json sa = WaitFor(a, dir.path(), milliseconds(5000),
                          [&](const Json& s) { return PeerAlive(s, long_name); });
  ASSERT_FALSE(sa.is_null()) << pa->Log();
  ASSERT_FALSE(
      WaitFor(b, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << pb->Log();
  const std::string dead = "127.0.0.1:" + std::to_string(FreeUdpPort());  // nothing listens

  // --json: one object per refresh, each with the time it was asked and per
  // target the object of status --json (null for the one that did not answer).
  const double before =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  const CommandResult watch =
      RunCommand({Binary("ratemctl").string(), "watch", "--json", "--count", "3", "--interval-ms",
                  "300", "--timeout-ms", "200", "--target", a.status_address(), "--target",
                  b.status_address(), "--target", dead},
                 dir.path());
  const double after =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  EXPECT_EQ(watch.code, 1) << watch.out;  // a target did not answer
  const std::vector<std::string> lines = Lines(watch.out);
  ASSERT_EQ(lines.size(), 3u) << watch.out;
  const std::vector<std::string> status_keys = Keys(OrderedStatus(a, dir.path()));
  ASSERT_FALSE(status_keys.empty());
  double last = 0;
  for (const std::string& line : lines) {
    nlohmann::ordered_json j;
    ASSERT_NO_THROW(j = nlohmann::ordered_json::parse(line)) << line;
    ASSERT_TRUE(j.is_object()) << line;
    EXPECT_EQ(Keys(j), (std::vector<std::string>{"time_unix_s", "time_utc", "targets"}));
    const double t = j.at("time_unix_s").get<double>();
    EXPECT_GE(t, before - 0.01);
    EXPECT_LE(t, after + 0.01);
    EXPECT_GT(t, last);
    last = t;
    // The ISO time is the same instant: seconds and milliseconds agree.
    const std::string utc = j.at("time_utc").get<std::string>();
    int f[7] = {};
    char z = 0;
    int consumed = 0;
    ASSERT_EQ(std::sscanf(utc.c_str(), "%4d-%2d-%2dT%2d:%2d:%2d.%3d%c%n", &f[0], &f[1], &f[2],
                          &f[3], &f[4], &f[5], &f[6], &z, &consumed),
              8)
        << utc;
    EXPECT_EQ(z, 'Z') << utc;
    EXPECT_EQ(static_cast<std::size_t>(consumed), utc.size()) << utc;
    EXPECT_EQ(utc.size(), 24u) << utc;  // YYYY-MM-DDTHH:MM:SS.mmmZ
    std::tm tm{};
    tm.tm_year = f[0] - 1900;
    tm.tm_mon = f[1] - 1;
    tm.tm_mday = f[2];
    tm.tm_hour = f[3];
    tm.tm_min = f[4];
    tm.tm_sec = f[5];
    const double iso_t = static_cast<double>(::timegm(&tm)) + f[6] / 1000.0;
    EXPECT_NEAR(iso_t, t, 0.0015) << utc;

    const auto& targets = j.at("targets");
    ASSERT_EQ(targets.size(), 3u);
    EXPECT_EQ(targets[0].at("target"), a.status_address());
    EXPECT_TRUE(targets[0].at("answered").get<bool>());
    EXPECT_EQ(targets[0].at("status").at("name"), "laser");
    EXPECT_EQ(Keys(targets[0].at("status")), status_keys);  // status --json's object
    EXPECT_EQ(targets[1].at("status").at("name"), long_name);
    EXPECT_EQ(targets[2].at("target"), dead);
    EXPECT_FALSE(targets[2].at("answered").get<bool>());
    EXPECT_TRUE(targets[2].at("status").is_null());
  }

  // The table: every line at most 100 columns, the long name cut, the map
  // ids in full, the silent target marked.
  const CommandResult table = RunCommand(
      {Binary("ratemctl").string(), "watch", "--count", "2", "--interval-ms", "100", "--timeout-ms",
       "200", "--target", a.status_address(), "--target", b.status_address(), "--target", dead},
      dir.path());
  EXPECT_EQ(table.code, 1) << table.out;
  std::printf("%s", table.out.c_str());
  const std::vector<std::string> rows = Lines(table.out);
  ASSERT_GE(rows.size(), 8u) << table.out;  // two refreshes of a header and three rows
  for (const std::string& row : rows)
    EXPECT_LE(Columns(row), 100u) << "'" << row << "'";
  EXPECT_EQ(rows[0].rfind("name", 0), 0u) << rows[0];
  for (const char* column : {"H", "cover", "ev-acc", "events", "recep", "peers", "rec", "p99us",
                             "drops", "map id", "target"}) {
    EXPECT_NE(rows[0].find(column), std::string::npos) << column;
  }
  EXPECT_NE(table.out.find(Str(sa, "map_id")), std::string::npos);
  EXPECT_NE(table.out.find(a.status_address()), std::string::npos);
  EXPECT_NE(table.out.find(long_name.substr(0, 10) + "~"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("no answer"), std::string::npos);
  EXPECT_EQ(table.out.find(long_name), std::string::npos);

  // --help documents the columns.
  const CommandResult help =
      RunCommand({Binary("ratemctl").string(), "watch", "--help"}, dir.path());
  EXPECT_EQ(help.code, 0);
  for (const char* column : {"  ev-acc  ", "  drops   ", "  map id  ", "time_unix_s", "time_utc"})
    EXPECT_NE(help.out.find(column), std::string::npos) << column;
}

}  // namespace
}  // namespace ratem::testing
