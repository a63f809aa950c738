#include "map.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <vector>

#include "io/carmen.h"
#include "io/csv.h"
#include "mapping/map_dot.h"
#include "persist/snapshot.h"

extern char** environ;

namespace ratem::tools {
namespace {

// A pose further than this from a result's time does not place it.
constexpr double kMaxPoseGapS = 1.0;

struct TimedPoint {
  double t = 0;
  double x = 0;
  double y = 0;
};

// The poses of `modality` (all rows if it has none), by time.
std::vector<TimedPoint> ReadPoses(const std::string& path, const std::string& modality) {
  const io::CsvTable table = io::ReadCsv(path);
  const std::size_t t = table.Column("t");
  const std::size_t m = table.Column("modality");
  const std::size_t x = table.Column("x");
  const std::size_t y = table.Column("y");
  std::vector<TimedPoint> own;
  std::vector<TimedPoint> all;
  for (const io::CsvTable::Row& row : table.rows) {
    const TimedPoint p{table.Number(row, t), table.Number(row, x), table.Number(row, y)};
    all.push_back(p);
    if (m < row.fields.size() && row.fields[m] == modality)
      own.push_back(p);
  }
  std::vector<TimedPoint>& poses = own.empty() ? all : own;
  std::stable_sort(poses.begin(), poses.end(),
                   [](const TimedPoint& a, const TimedPoint& b) { return a.t < b.t; });
  return std::move(poses);
}

const TimedPoint* Nearest(const std::vector<TimedPoint>& poses, double t) {
  const auto it = std::lower_bound(poses.begin(), poses.end(), t,
                                   [](const TimedPoint& p, double v) { return p.t < v; });
  const TimedPoint* best = nullptr;
  if (it != poses.end())
    best = &*it;
  if (it != poses.begin() && (best == nullptr || t - std::prev(it)->t < best->t - t))
    best = &*std::prev(it);
  return best != nullptr && std::abs(best->t - t) <= kMaxPoseGapS ? best : nullptr;
}

struct Placement {
  std::map<mapping::ReceptorId, std::array<double, 2>> positions;
  std::size_t results = 0;   // of the modality
  std::size_t unplaced = 0;  // no pose near its time
};

// The mean pose of each receptor over the results in which it won.
Placement Place(const std::string& results_path, const std::string& modality,
                const std::vector<TimedPoint>& poses) {
  std::ifstream in(results_path);
  if (!in)
    throw io::LogError(results_path + ": cannot read: " + std::strerror(errno));
  std::map<mapping::ReceptorId, std::array<double, 3>> sums;  // x, y, n
  Placement out;
  std::string line;
  for (std::size_t n = 1; std::getline(in, line); ++n) {
    if (line.find_first_not_of(" \t\r") == std::string::npos)
      continue;
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
      if (j.at("modality").get<std::string>() != modality)
        continue;
      const double t = j.at("t_s").get<double>();
      const auto receptor = j.at("receptor").get<mapping::ReceptorId>();
      ++out.results;
      const TimedPoint* p = Nearest(poses, t);
      if (p == nullptr) {
        ++out.unplaced;
        continue;
      }
      auto& s = sums[receptor];
      s[0] += p->x;
      s[1] += p->y;
      s[2] += 1;
    } catch (const nlohmann::json::exception& e) {
      throw io::LogError(results_path + ":" + std::to_string(n) +
                         ": not a result of ratemctl listen --json (" + e.what() + ")");
    }
  }
  for (const auto& [id, s] : sums)
    out.positions[id] = {s[0] / s[2], s[1] / s[2]};
  return out;
}

std::vector<std::array<double, 4>> ReadWalls(const std::string& path) {
  const io::CsvTable table = io::ReadCsv(path);
  const std::array<std::size_t, 4> c = {table.Column("x0"), table.Column("y0"), table.Column("x1"),
                                        table.Column("y1")};
  std::vector<std::array<double, 4>> walls;
  for (const io::CsvTable::Row& row : table.rows) {
    walls.push_back({table.Number(row, c[0]), table.Number(row, c[1]), table.Number(row, c[2]),
                     table.Number(row, c[3])});
  }
  return walls;
}

// Runs graphviz on `dot_path`; throws std::runtime_error when it fails.
void Render(const std::string& dot_path, const std::string& png, bool laid_out) {
  std::vector<std::string> argv = laid_out ? std::vector<std::string>{"neato", "-n2", "-Tpng"}
                                           : std::vector<std::string>{"dot", "-Tpng"};
  argv.insert(argv.end(), {"-o", png, dot_path});
  std::vector<char*> args;
  for (std::string& a : argv)
    args.push_back(a.data());
  args.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawnp(&pid, args[0], nullptr, nullptr, args.data(), environ) != 0) {
    throw std::runtime_error(std::string("cannot run graphviz '") + args[0] +
                             "' (install graphviz: scripts/deps.sh)");
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw std::runtime_error(std::string("graphviz '") + args[0] + "' failed on " + dot_path);
}

}  // namespace

int RunMap(const MapArgs& a) {
  if (a.poses.empty() != a.results.empty()) {
    std::cerr << "ratemctl map: --poses and --results go together (the results say which "
                 "receptor won when, the poses where the robot was then)\n";
    return 2;
  }
  if (!a.walls.empty() && a.poses.empty()) {
    std::cerr << "ratemctl map: --walls goes with --poses and --results\n";
    return 2;
  }
  const persist::SnapshotFile file = persist::ReadSnapshot(a.snapshot);
  mapping::MapDotOptions options;
  options.modality = file.data.modality;
  options.min_weight = a.min_weight;
  if (!a.poses.empty()) {
    const Placement placed =
        Place(a.results, file.data.modality, ReadPoses(a.poses, file.data.modality));
    if (placed.results == 0) {
      std::cerr << "ratemctl map: " << a.results << " holds no result of modality '"
                << file.data.modality << "'\n";
      return 1;
    }
    options.positions = placed.positions;
    if (!a.walls.empty())
      options.walls = ReadWalls(a.walls);
    std::size_t present = 0;
    for (const auto& r : file.data.map.receptors)
      present += placed.positions.count(r.id);
    std::cerr << "ratemctl map: " << present << " of " << file.data.map.receptors.size()
              << " receptors placed from " << placed.results << " results (" << placed.unplaced
              << " without a pose within " << kMaxPoseGapS << " s)\n";
  }
  const std::string dot = mapping::MapDot(file.data.map, options);
  if (a.dot == "-" || (a.dot.empty() && a.png.empty()))
    std::cout << dot;
  std::string dot_path = a.dot;
  if (!a.png.empty() && (dot_path.empty() || dot_path == "-"))
    dot_path = a.png + ".dot";
  if (!dot_path.empty() && dot_path != "-") {
    std::ofstream out(dot_path);
    out << dot;
    out.close();
    if (!out)
      throw std::runtime_error("cannot write " + dot_path);
  }
  if (!a.png.empty()) {
    Render(dot_path, a.png, !options.positions.empty());
    if (a.dot.empty() || a.dot == "-")
      std::remove(dot_path.c_str());
  }
  return 0;
}

}  // namespace ratem::tools
