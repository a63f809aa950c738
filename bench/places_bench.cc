// The cost of the scan_match front end per scan (docs/design.md, "Places"):
// PlaceClustering::Observe against maps of 100, 1 000, 2 000 and 5 000
// places, for scans of 180 beams (1 degree over 180, a SICK LMS) and of
// 1 081 beams (0.25 degree over 270, a Hokuyo UTM-30LX), printed as the
// share of a 40 Hz lidar's scan period (25 ms) and as a ratio to the cost
// at 100 places measured in the same run.
//
// map:     one keyframe per place, each a scan of its own random room (6 to
//          14 m, with two to five boxes in it), taken at a random pose in it;
//          the places chained by edges, min_inliers fixed at 0.7.
// tracked: the common case: scans 2 cm apart within 0.3 m of the current
//          place's keyframe, so each aligns to it from the last offset.
// lost:    the worst case: scans of rooms the map has never seen, so each
//          is matched without continuity to the recent winners and the
//          index's nearest cells, refused by all, and founds a place that
//          evicts the least recently used one (the budget is the map's size).
//
// Usage: places_bench [--scans N] [--runs R]; prints markdown rows. Times
// are the median over R runs of N scans each: this machine is shared.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "clustering/place_clustering.h"

namespace ratem::clustering {
namespace {

using scan::Geometry;
using scan::Pose2;

using Wall = std::array<double, 4>;
constexpr double kPeriodMs = 25.0;  // a 40 Hz lidar
constexpr double kDeg = std::numbers::pi / 180.0;

void AddBox(std::vector<Wall>& w, double x0, double y0, double x1, double y1) {
  w.push_back({x0, y0, x1, y0});
  w.push_back({x1, y0, x1, y1});
  w.push_back({x1, y1, x0, y1});
  w.push_back({x0, y1, x0, y0});
}

struct Room {
  std::vector<Wall> walls;
  double width = 0.0;
  double depth = 0.0;
};

Room RandomRoom(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> size(6.0, 14.0), unit(0.0, 1.0);
  Room r;
  r.width = size(rng);
  r.depth = size(rng);
  AddBox(r.walls, 0, 0, r.width, r.depth);
  const int boxes = 2 + static_cast<int>(unit(rng) * 4.0);
  for (int b = 0; b < boxes; ++b) {
    const double x = 1.0 + unit(rng) * (r.width - 3.0), y = 1.0 + unit(rng) * (r.depth - 3.0);
    AddBox(r.walls, x, y, x + 0.3 + unit(rng), y + 0.3 + unit(rng));
  }
  return r;
}

Eigen::VectorXd Cast(const Room& room, const Pose2& pose, const Geometry& g, std::size_t beams,
                     std::mt19937_64& rng) {
  std::normal_distribution<double> noise(0.0, 0.01);
  Eigen::VectorXd ranges(static_cast<Eigen::Index>(beams));
  for (std::size_t i = 0; i < beams; ++i) {
    const double a = pose.theta + g.first_angle_rad + static_cast<double>(i) * g.increment_rad;
    const double dx = std::cos(a), dy = std::sin(a);
    double best = g.max_range_m;
    for (const Wall& w : room.walls) {
      const double ex = w[2] - w[0], ey = w[3] - w[1];
      const double den = dx * ey - dy * ex;
      if (std::abs(den) < 1e-12)
        continue;
      const double qx = w[0] - pose.x, qy = w[1] - pose.y;
      const double t = (qx * ey - qy * ex) / den, u = (qx * dy - qy * dx) / den;
      if (t > 0.0 && u >= 0.0 && u <= 1.0)
        best = std::min(best, t);
    }
    ranges[static_cast<Eigen::Index>(i)] = best < g.max_range_m ? best + noise(rng) : best;
  }
  return ranges;
}

// A pose in the room away from its walls (boxes may be near).
Pose2 RandomPose(const Room& room, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  return Pose2{1.0 + unit(rng) * (room.width - 2.0), 1.0 + unit(rng) * (room.depth - 2.0),
               (unit(rng) * 2.0 - 1.0) * std::numbers::pi};
}

struct Figures {
  double tracked_ms = 0.0;
  double lost_ms = 0.0;
  std::size_t founded = 0;  // lost scans that founded a place (the others joined a look-alike)
  std::size_t lost = 0;
};

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

Figures Measure(std::size_t places, const Geometry& g, std::size_t beams, int scans, int runs) {
  std::mt19937_64 rng(places * 7919 + beams);
  ClusteringOptions o;
  o.features = Features::kScanMatch;
  o.match_inliers_auto = false;
  o.match_inliers = 0.7;
  o.max_cells = static_cast<int>(places);
  o.hysteresis = 0.8;
  PlaceState state;
  std::vector<Room> rooms;
  std::vector<Pose2> keys;
  for (std::size_t p = 0; p < places; ++p) {
    rooms.push_back(RandomRoom(rng));
    keys.push_back(RandomPose(rooms.back(), rng));
    const Eigen::VectorXd r = Cast(rooms.back(), keys.back(), g, beams, rng);
    PlaceCellState c;
    c.id = p;
    c.ranges.assign(r.data(), r.data() + r.size());
    c.geometry = g;
    c.used = p;
    state.cells.push_back(std::move(c));
    if (p > 0)
      state.edges.push_back(PlaceEdgeState{p - 1, p, 1.0, Pose2{5.0, 0.0, 0.0}});
  }
  state.next_id = places;
  state.samples = places;
  Figures f;
  std::vector<double> tracked, lost;
  for (int run = 0; run < runs; ++run) {
    // Tracked: in place 0, from its keyframe's pose.
    state.winner = 0;
    state.offset = Pose2{};
    state.edges.push_back(PlaceEdgeState{places - 1, 0, 1.0, Pose2{5.0, 0.0, 0.0}});
    PlaceClustering at_home(o, state);
    state.edges.pop_back();
    std::vector<Eigen::VectorXd> queries;
    for (int i = 0; i < scans; ++i) {
      const double u = 0.3 * std::sin(0.067 * i);  // 2 cm steps, within 0.3 m
      queries.push_back(Cast(rooms[0],
                             Pose2{keys[0].x + u, keys[0].y + 0.5 * u, keys[0].theta + 0.2 * u}, g,
                             beams, rng));
    }
    auto t0 = std::chrono::steady_clock::now();
    std::size_t events = 0;
    for (const Eigen::VectorXd& q : queries)
      events += at_home.Observe(q, g).event ? 1 : 0;
    auto t1 = std::chrono::steady_clock::now();
    if (events > 0)
      std::fprintf(stderr, "places_bench: %zu events while tracked (expected none)\n", events);
    tracked.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count() / scans);

    // Lost: rooms never seen.
    PlaceClustering lost_in(o, state);
    queries.clear();
    for (int i = 0; i < scans; ++i) {
      const Room room = RandomRoom(rng);
      queries.push_back(Cast(room, RandomPose(room, rng), g, beams, rng));
    }
    t0 = std::chrono::steady_clock::now();
    std::size_t founded = 0;
    for (const Eigen::VectorXd& q : queries)
      founded += lost_in.Observe(q, g).inserted ? 1 : 0;
    t1 = std::chrono::steady_clock::now();
    f.founded += founded;
    f.lost += queries.size();
    lost.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count() / scans);
  }
  f.tracked_ms = Median(tracked);
  f.lost_ms = Median(lost);
  return f;
}

// The bench's main: returns its exit code.
int Run(int argc, char** argv) {
  int scans = 200, runs = 3;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--scans")
      scans = std::atoi(argv[i + 1]);
    else if (flag == "--runs")
      runs = std::atoi(argv[i + 1]);
  }
  if (scans < 10 || runs < 1) {
    std::fprintf(stderr, "usage: places_bench [--scans N >= 10] [--runs R >= 1]\n");
    return 2;
  }
  struct Scanner {
    const char* name;
    Geometry geometry;
    std::size_t beams;
  };
  const Scanner scanners[] = {
      {"180 beams (1 deg over 180)", Geometry{-90 * kDeg, 1.0 * kDeg, 30.0}, 180},
      {"1081 beams (0.25 deg over 270)", Geometry{-135 * kDeg, 0.25 * kDeg, 30.0}, 1081},
  };
  std::printf(
      "| scanner | places | tracked ms | tracked / period | lost ms | lost / period | tracked / "
      "at 100 | lost / at 100 | lost that founded |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  for (const Scanner& s : scanners) {
    Figures base;
    for (const std::size_t places : {100, 1000, 2000, 5000}) {
      const Figures f = Measure(places, s.geometry, s.beams, scans, runs);
      if (places == 100)
        base = f;
      std::printf("| %s | %zu | %.3f | %.3f | %.3f | %.3f | %.2f | %.2f | %zu / %zu |\n", s.name,
                  places, f.tracked_ms, f.tracked_ms / kPeriodMs, f.lost_ms, f.lost_ms / kPeriodMs,
                  f.tracked_ms / base.tracked_ms, f.lost_ms / base.lost_ms, f.founded, f.lost);
      std::fflush(stdout);
    }
  }
  return 0;
}

}  // namespace
}  // namespace ratem::clustering

int main(int argc, char** argv) {
  return ratem::clustering::Run(argc, argv);
}
