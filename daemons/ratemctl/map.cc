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
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

#include "io/carmen.h"
#include "io/csv.h"
#include "mapping/map_dot.h"
#include "metrics/evaluation.h"
#include "persist/snapshot.h"

extern char** environ;

namespace ratem::tools {
namespace {

// A pose further than this from a result's time does not place it.
constexpr double kMaxPoseGapS = 1.0;

// The resolution of every picture (graphviz's default for PNG): a point is
// 96 / 72 pixels.
constexpr int kDpi = 96;
constexpr double kPixelsPerPoint = kDpi / 72.0;

// MapDot's margin around a laid-out map, points (mapping/map_dot.cc).
constexpr double kLaidMargin = 20.0;

// Colours of the laid-out map: receptors (MapDot's), right and wrong.
constexpr const char* kBlue = "#1f77b4";
constexpr const char* kGreen = "#2ca02c";
constexpr const char* kRed = "#d62728";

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

// A recognition judged against the poses: where the robot was, which
// receptor won, and whether it stands for that place.
struct Recognition {
  double x = 0;
  double y = 0;
  mapping::ReceptorId receptor = 0;
  bool right = false;
};

struct Placement {
  std::map<mapping::ReceptorId, std::array<double, 2>> positions;
  std::vector<Recognition> recognitions;  // judged ones, in time order
  std::size_t results = 0;                // of the modality
  std::size_t unplaced = 0;               // no pose near its time
};

// The mean pose of each receptor over the results in which it won, and each
// recognition judged as the project's localisation precision judges it
// (metrics::LocalisationScore, docs/results.md): right when the median
// distance from the robot's pose to the receptor's last 20 wins is within
// 1 m; a receptor's first win is not judged.
Placement Place(const std::string& results_path, const std::string& modality,
                const std::vector<TimedPoint>& poses) {
  std::ifstream in(results_path);
  if (!in)
    throw io::LogError(results_path + ": cannot read: " + std::strerror(errno));
  struct Won {
    double t = 0;
    mapping::ReceptorId receptor = 0;
    bool recognised = false;
    TimedPoint pose;
  };
  std::vector<Won> won;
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
      const bool recognised = j.at("recognised").get<bool>();
      ++out.results;
      const TimedPoint* p = Nearest(poses, t);
      if (p == nullptr) {
        ++out.unplaced;
        continue;
      }
      won.push_back({t, receptor, recognised, *p});
    } catch (const nlohmann::json::exception& e) {
      throw io::LogError(results_path + ":" + std::to_string(n) +
                         ": not a result of ratemctl listen --json (" + e.what() + ")");
    }
  }
  std::stable_sort(won.begin(), won.end(), [](const Won& a, const Won& b) { return a.t < b.t; });
  std::map<mapping::ReceptorId, std::array<double, 3>> sums;  // x, y, n
  metrics::LocalisationScore score;
  for (const Won& w : won) {
    auto& s = sums[w.receptor];
    s[0] += w.pose.x;
    s[1] += w.pose.y;
    s[2] += 1;
    const std::uint64_t judged = score.recognised();
    const std::uint64_t right = score.recognised_right();
    score.Record(w.receptor, w.recognised, w.pose.x, w.pose.y, w.t, /*scored=*/true);
    if (score.recognised() > judged) {
      out.recognitions.push_back(
          {w.pose.x, w.pose.y, w.receptor, score.recognised_right() > right});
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

std::string Number(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// `dot` with `extra` statements added at the end of its graph.
std::string AppendToGraph(const std::string& dot, const std::string& extra) {
  const std::size_t close = dot.rfind('}');
  if (close == std::string::npos)
    return dot;
  return dot.substr(0, close) + extra + dot.substr(close);
}

// A graph attribute statement that caps the drawing at `max_px` pixels on a
// side (graphviz scales a larger one down, keeping its aspect).
std::string SizeCap(int max_px) {
  const std::string inches = Number((max_px - 2.0) / kDpi, 3);
  return "  // At most " + std::to_string(max_px) + " px on a side.\n  graph [size=\"" + inches +
         "," + inches + "\", dpi=" + std::to_string(kDpi) + "];\n";
}

// One row of an HTML legend: a symbol and what it means.
std::string LegendRow(const std::string& symbol, const std::string& text) {
  return "    <TR><TD>" + symbol + "</TD><TD ALIGN=\"LEFT\">" + text + "</TD></TR>\n";
}

std::string Glyph(const std::string& colour, const std::string& glyph, int size = 14) {
  return "<FONT COLOR=\"" + colour + "\" POINT-SIZE=\"" + std::to_string(size) + "\">" + glyph +
         "</FONT>";
}

// The legend of the graph laid out by graphviz (no poses); the winner's and
// the remote receptors' rows only when the graph has them.
std::string GraphLegend(bool sfdp, bool winner, bool remote) {
  const auto node = [](const char* fill, const char* text) {
    return std::string("<TABLE BORDER=\"1\" CELLBORDER=\"0\" BGCOLOR=\"") + fill +
           "\" STYLE=\"ROUNDED\"><TR><TD>" + text + "</TD></TR></TABLE>";
  };
  std::string rows;
  rows += LegendRow(node("#dbe9f6", "r7<BR/>e3"),
                    "a receptor (r7) and the event, a cell of the clustering, it stands for (e3)");
  if (winner)
    rows += LegendRow(node("#ffbb78", "r7<BR/>e3"), "the winner when the snapshot was taken");
  if (remote) {
    rows += LegendRow(node("#e5e5e5", "sonar r5"),
                      "a receptor of a remote modality, source of cross edges");
  }
  rows += LegendRow(Glyph("black", "&#8212;&#8212;&#9658;") + " 0.52 s",
                    "internal edge: the delay from one receptor's event to the next's; "
                    "0.5 to 4 pt wide by weight 0 to 1");
  if (remote) {
    rows += LegendRow(Glyph("gray40", "- - &#9658;") + " 0.52 s",
                      "cross edge from a remote receptor to a local one (dashed)");
  }
  const std::string note =
      sfdp ? "laid out by force (sfdp): receptors that follow each other lie near"
           : "laid out left to right along the edges (dot)";
  return "  legend [shape=plaintext, fontname=Sans, fontsize=14, margin=0, label=<\n"
         "  <TABLE BORDER=\"1\" CELLBORDER=\"0\" CELLSPACING=\"4\" BGCOLOR=\"white\">\n"
         "    <TR><TD COLSPAN=\"2\" ALIGN=\"LEFT\"><B>legend</B> (" +
         note + ")</TD></TR>\n" + rows + "  </TABLE>>];\n";
}

// A length for the scale bar: 1, 2 or 5 times a power of ten metres, at most
// `at_most` (a quarter of the map's width).
double ScaleBarMetres(double at_most) {
  if (!(at_most > 0))
    return 1.0;
  const double decade = std::pow(10.0, std::floor(std::log10(at_most)));
  for (const double f : {5.0, 2.0, 1.0}) {
    if (f * decade <= at_most)
      return f * decade;
  }
  return decade;
}

// The extent of what a laid-out map draws, in world metres.
struct Extent {
  double min_x = std::numeric_limits<double>::infinity();
  double min_y = std::numeric_limits<double>::infinity();
  double max_x = -std::numeric_limits<double>::infinity();
  double max_y = -std::numeric_limits<double>::infinity();
  void Add(double x, double y) {
    min_x = std::min(min_x, x);
    min_y = std::min(min_y, y);
    max_x = std::max(max_x, x);
    max_y = std::max(max_y, y);
  }
  bool empty() const { return !(min_x <= max_x); }
  double width() const { return empty() ? 0.0 : max_x - min_x; }
  double height() const { return empty() ? 0.0 : max_y - min_y; }
};

// The legend of a laid-out map: a fixed-size table, so that it can be placed
// under the map (neato -n2 places nodes by their centre).
constexpr double kLegendSymbolPt = 60;
constexpr double kLegendTextPt = 470;
constexpr double kLegendRowPt = 18;

struct LaidLegend {
  std::string label;
  double width = 0;
  double height = 0;
};

LaidLegend MakeLaidLegend(double bar_m, double bar_pt, const Placement& placed,
                          std::size_t right_receptors, std::size_t wrong_receptors, bool walls) {
  std::size_t right = 0;
  for (const Recognition& r : placed.recognitions)
    right += r.right ? 1 : 0;
  const std::size_t wrong = placed.recognitions.size() - right;
  const std::string sym = " FIXEDSIZE=\"TRUE\" WIDTH=\"" + Number(kLegendSymbolPt, 0) +
                          "\" HEIGHT=\"" + Number(kLegendRowPt, 0) + "\"";
  const std::string text = " FIXEDSIZE=\"TRUE\" WIDTH=\"" + Number(kLegendTextPt, 0) +
                           "\" HEIGHT=\"" + Number(kLegendRowPt, 0) + "\"";
  const auto row = [&](const std::string& symbol, const std::string& what) {
    return "    <TR><TD" + sym + ">" + symbol + "</TD><TD ALIGN=\"LEFT\"" + text + ">" + what +
           "</TD></TR>\n";
  };
  std::string rows;
  int n = 0;
  const auto add = [&](const std::string& symbol, const std::string& what) {
    rows += row(symbol, what);
    ++n;
  };
  add(Glyph(kBlue, "&#9679;"), "a receptor at the robot's mean pose when it won (none judged)");
  add(Glyph(kGreen, "&#9679;"),
      "a receptor whose recognitions were mostly right (" + std::to_string(right_receptors) + ")");
  add(Glyph(kRed, "&#9679;"),
      "a receptor whose recognitions were mostly wrong (" + std::to_string(wrong_receptors) + ")");
  add(Glyph(kGreen, "&#8226;", 10) + " " + Glyph(kRed, "&#8226;", 10),
      "the robot at a right / wrong recognition (" + std::to_string(right) + " / " +
          std::to_string(wrong) + ")");
  add("", "right: within 1 m (median) of the receptor's last 20 wins");
  add(Glyph("#ff7f0e", "&#8212;&#8212;&#9658;"), "internal edge, as wide as its weight");
  if (walls)
    add(Glyph("gray40", "&#9473;&#9473;&#9473;"), "a wall");
  // The bar and its length in a table exactly as wide as the legend's
  // columns, so that graphviz has no room to spread and the bar starts at the
  // left.
  const double bar_cell = std::max(bar_pt, 1.0);
  const double row_width = std::max(kLegendSymbolPt + kLegendTextPt + 4, bar_cell + 60);
  const std::string bar =
      "<TABLE FIXEDSIZE=\"TRUE\" WIDTH=\"" + Number(row_width, 1) + "\" HEIGHT=\"" +
      Number(kLegendRowPt, 0) +
      "\" BORDER=\"0\" CELLBORDER=\"0\" CELLSPACING=\"0\" CELLPADDING=\"0\"><TR>"
      "<TD FIXEDSIZE=\"TRUE\" WIDTH=\"" +
      Number(bar_cell, 1) +
      "\" HEIGHT=\"6\" BGCOLOR=\"black\"></TD><TD FIXEDSIZE=\"TRUE\" WIDTH=\"" +
      Number(row_width - bar_cell, 1) + "\" HEIGHT=\"" + Number(kLegendRowPt, 0) +
      "\" ALIGN=\"LEFT\">  " +
      Number(bar_m, std::max(0, static_cast<int>(-std::floor(std::log10(bar_m))))) +
      " m</TD></TR></TABLE>";
  LaidLegend legend;
  legend.width = row_width + 16;
  legend.height = (n + 2) * (kLegendRowPt + 4) + 16;
  legend.label =
      "<\n  <TABLE BORDER=\"1\" CELLBORDER=\"0\" CELLSPACING=\"4\" CELLPADDING=\"0\" "
      "BGCOLOR=\"white\">\n    <TR><TD COLSPAN=\"2\" ALIGN=\"LEFT\" HEIGHT=\"" +
      Number(kLegendRowPt, 0) + "\"><B>legend</B></TD></TR>\n" + rows +
      "    <TR><TD COLSPAN=\"2\" ALIGN=\"LEFT\" HEIGHT=\"" + Number(kLegendRowPt, 0) + "\">" + bar +
      "</TD></TR>\n  </TABLE>>";
  return legend;
}

// Runs graphviz on `dot_path`; throws std::runtime_error when it fails.
void Render(const std::string& dot_path, const std::string& png, std::vector<std::string> argv) {
  argv.insert(argv.end(), {"-Tpng", "-o", png, dot_path});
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

// The nodes graphviz lays out without poses: the receptors and the remote
// receptors that cross edges of at least `min_weight` name.
std::size_t GraphNodes(const mapping::MapState& map, double min_weight) {
  std::set<std::pair<mapping::ModalityIndex, mapping::ReceptorId>> remote;
  for (const mapping::CrossEdge& e : map.cross_edges) {
    if (e.line.weight >= min_weight)
      remote.insert({e.modality, e.source});
  }
  return map.receptors.size() + remote.size();
}

// The statements a laid-out map adds to MapDot's: right and wrong colours,
// the robot at each judged recognition, the legend and the scale bar, in
// MapDot's frame (points: (x - min) * scale + margin, the minimum over the
// receptors' positions and the walls).
std::string LaidExtras(const mapping::MapState& map, const mapping::MapDotOptions& options,
                       const Placement& placed, const Extent& frame) {
  const auto px = [&](double x) { return (x - frame.min_x) * options.scale + kLaidMargin; };
  const auto py = [&](double y) { return (y - frame.min_y) * options.scale + kLaidMargin; };
  const auto pos = [&](double x, double y) {
    return "\"" + Number(x, 1) + "," + Number(y, 1) + "!\"";
  };
  std::set<mapping::ReceptorId> present;
  for (const auto& r : map.receptors) {
    if (options.positions.count(r.id) != 0)
      present.insert(r.id);
  }
  std::map<mapping::ReceptorId, std::array<std::size_t, 2>> verdicts;  // right, wrong
  for (const Recognition& r : placed.recognitions)
    ++verdicts[r.receptor][r.right ? 0 : 1];
  std::ostringstream out;
  out << "  // Recognitions judged against the poses: right within 1 m (median) of the "
         "receptor's last 20 wins.\n";
  std::size_t right_receptors = 0;
  std::size_t wrong_receptors = 0;
  for (const auto& [id, v] : verdicts) {
    if (present.count(id) == 0)
      continue;  // no longer in the map
    const bool mostly_right = v[0] >= v[1];
    (mostly_right ? right_receptors : wrong_receptors) += 1;
    const char* colour = mostly_right ? kGreen : kRed;
    out << "  r" << id << " [fillcolor=\"" << colour << "\", color=\"" << colour
        << "\", tooltip=\"r" << id << ": " << v[0] << " right, " << v[1] << " wrong\"];\n";
  }
  double lowest = kLaidMargin;  // of the drawing, points
  double left = kLaidMargin;
  for (std::size_t i = 0; i < placed.recognitions.size(); ++i) {
    const Recognition& r = placed.recognitions[i];
    const double x = px(r.x);
    const double y = py(r.y);
    lowest = std::min(lowest, y);
    left = std::min(left, x);
    const std::string colour = std::string(r.right ? kGreen : kRed) + "b0";
    out << "  k" << i << " [shape=point, width=0.06, color=\"" << colour << "\", fillcolor=\""
        << colour << "\", pos=" << pos(x, y) << "];\n";
  }
  const double bar_m = ScaleBarMetres(frame.width() / 4);
  const LaidLegend legend = MakeLaidLegend(bar_m, bar_m * options.scale, placed, right_receptors,
                                           wrong_receptors, !options.walls.empty());
  constexpr double kGap = 24;
  out << "  legend [shape=plaintext, fixedsize=false, style=solid, fontname=Sans, fontsize=14, "
         "margin=0, pos="
      << pos(left + legend.width / 2, lowest - kGap - legend.height / 2)
      << ", label=" << legend.label << "];\n";
  return out.str();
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
  Placement placed;
  Extent frame;  // MapDot's: the receptors' positions and the walls
  if (!a.poses.empty()) {
    placed = Place(a.results, file.data.modality, ReadPoses(a.poses, file.data.modality));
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
    std::size_t right = 0;
    for (const Recognition& r : placed.recognitions)
      right += r.right ? 1 : 0;
    std::cerr << "ratemctl map: " << present << " of " << file.data.map.receptors.size()
              << " receptors placed from " << placed.results << " results (" << placed.unplaced
              << " without a pose within " << kMaxPoseGapS << " s); recognitions "
              << placed.recognitions.size() - right << " wrong, " << right << " right\n";
    for (const auto& [id, p] : options.positions)
      frame.Add(p[0], p[1]);
    for (const auto& w : options.walls) {
      frame.Add(w[0], w[1]);
      frame.Add(w[2], w[3]);
    }
    // Everything drawn (the robot at each recognition too) fits max_px with
    // the legend under it, at MapDot's scale when the world is small enough.
    Extent drawn = frame;
    for (const Recognition& r : placed.recognitions)
      drawn.Add(r.x, r.y);
    constexpr double kLegendRoom = 260;  // points under the map for the legend
    const double room = a.max_px / kPixelsPerPoint - 2 * kLaidMargin;  // points
    double scale = mapping::MapDotOptions{}.scale;  // MapDot's when the world fits at it
    if (drawn.width() > 0)
      scale = std::min(scale, room / drawn.width());
    if (drawn.height() > 0)
      scale = std::min(scale, (room - kLegendRoom) / drawn.height());
    options.scale = std::max(scale, 1e-3);
  }
  std::string dot = mapping::MapDot(file.data.map, options);
  std::vector<std::string> engine;
  if (!options.positions.empty()) {
    dot = AppendToGraph(dot, SizeCap(a.max_px) + LaidExtras(file.data.map, options, placed, frame));
    engine = {"neato", "-n2"};
  } else {
    const std::size_t nodes = GraphNodes(file.data.map, a.min_weight);
    const bool sfdp = nodes > kMaxDotNodes;
    std::string layout = SizeCap(a.max_px);
    if (sfdp) {
      layout += "  // More than " + std::to_string(kMaxDotNodes) +
                " nodes: laid out by force, overlaps removed.\n"
                "  graph [layout=sfdp, overlap=prism, outputorder=edgesfirst, pack=true];\n";
    }
    dot = AppendToGraph(dot, layout + GraphLegend(sfdp, file.data.map.winner.has_value(),
                                                  nodes > file.data.map.receptors.size()));
    engine = {sfdp ? "sfdp" : "dot"};
  }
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
    Render(dot_path, a.png, engine);
    if (a.dot.empty() || a.dot == "-")
      std::remove(dot_path.c_str());
  }
  return 0;
}

}  // namespace ratem::tools
