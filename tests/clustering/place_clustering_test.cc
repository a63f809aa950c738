#include "clustering/place_clustering.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <set>
#include <stdexcept>
#include <vector>

#include "metrics/place_score.h"
#include "world/world.h"

namespace ratem::clustering {
namespace {

// ratem-world's laser scans with the robot's true poses.
struct Scans {
  std::vector<Eigen::VectorXd> ranges;
  std::vector<Pose> poses;
  std::vector<double> t;
  scan::Geometry geometry;
};

Scans WorldScans(double seconds, std::uint64_t seed = 1) {
  world::WorldOptions o;
  o.seed = seed;
  o.duration_s = seconds;
  o.external = false;
  world::World w(o);
  Scans s;
  s.geometry = *w.ScanGeometry(world::kLaser);
  while (const auto sample = w.Next()) {
    if (sample->modality != world::kLaser)
      continue;
    s.ranges.push_back(sample->values);
    s.poses.push_back(*sample->pose);
    s.t.push_back(sample->t);
  }
  return s;
}

const Scans& TenMinutes() {
  static const Scans scans = WorldScans(600.0);
  return scans;
}

ClusteringOptions Places() {
  ClusteringOptions o;
  o.features = Features::kScanMatch;
  o.hysteresis = 0.8;
  o.match_auto_scans = 50;
  return o;
}

// The scan's sensor pose in the frame of the pose `key`.
scan::Pose2 Relative(const Pose& key, const Pose& p) {
  const double c = std::cos(key.theta), s = std::sin(key.theta);
  return {c * (p.x - key.x) + s * (p.y - key.y), -s * (p.x - key.x) + c * (p.y - key.y),
          std::remainder(p.theta - key.theta, 2.0 * std::numbers::pi)};
}

void ExpectSameObservation(const Observation& a, const Observation& b, std::size_t i) {
  EXPECT_EQ(a.winner, b.winner) << i;
  EXPECT_EQ(a.event, b.event) << i;
  EXPECT_EQ(a.inserted, b.inserted) << i;
  EXPECT_EQ(a.deleted_ids, b.deleted_ids) << i;
  ASSERT_EQ(a.alignment.has_value(), b.alignment.has_value()) << i;
  if (a.alignment) {
    EXPECT_DOUBLE_EQ(a.alignment->dx_m, b.alignment->dx_m) << i;
    EXPECT_DOUBLE_EQ(a.alignment->dy_m, b.alignment->dy_m) << i;
    EXPECT_DOUBLE_EQ(a.alignment->dtheta_rad, b.alignment->dtheta_rad) << i;
    EXPECT_DOUBLE_EQ(a.alignment->quality, b.alignment->quality) << i;
  }
}

// Every cell but the winner has an incoming edge and a path to the winner
// (13) (14), every edge names cells, weights lie in (0, 1].
void ExpectGraphInvariant(const PlaceState& s) {
  std::map<CellId, std::vector<CellId>> in;
  std::set<CellId> ids;
  for (const PlaceCellState& c : s.cells)
    ids.insert(c.id);
  for (const PlaceEdgeState& e : s.edges) {
    ASSERT_TRUE(ids.contains(e.from) && ids.contains(e.to));
    EXPECT_GT(e.weight, 0.0);
    EXPECT_LE(e.weight, 1.0);
    in[e.to].push_back(e.from);
  }
  ASSERT_TRUE(s.winner);
  std::set<CellId> reach{*s.winner};
  std::vector<CellId> stack{*s.winner};
  while (!stack.empty()) {
    const CellId c = stack.back();
    stack.pop_back();
    for (const CellId f : in[c]) {
      if (reach.insert(f).second)
        stack.push_back(f);
    }
  }
  for (const CellId id : ids) {
    if (id == *s.winner)
      continue;
    EXPECT_FALSE(in[id].empty()) << "cell " << id << " has no input";
    EXPECT_TRUE(reach.contains(id)) << "cell " << id << " cannot reach the winner";
  }
}

TEST(PlaceClusteringTest, CalibratesTheInlierFloorThenReplaysTheScans) {
  const Scans& s = TenMinutes();
  PlaceClustering places(Places());
  for (int i = 0; i < 49; ++i) {
    const Observation o = places.Observe(s.ranges[static_cast<std::size_t>(i)], s.geometry);
    EXPECT_TRUE(o.calibrating);
    EXPECT_FALSE(o.event);
  }
  EXPECT_EQ(places.calibrating_samples(), 49u);
  EXPECT_FALSE(places.min_inliers());
  const Observation last = places.Observe(s.ranges[49], s.geometry);
  EXPECT_TRUE(last.precision_chosen);
  ASSERT_EQ(last.replayed.size(), 49u);
  ASSERT_TRUE(places.min_inliers());
  EXPECT_GT(*places.min_inliers(), 0.5);
  EXPECT_LT(*places.min_inliers(), 0.8);     // 0.8 times a median share
  EXPECT_TRUE(last.replayed.front().event);  // the first scan founded the first cell
  EXPECT_EQ(places.calibrating_samples(), 0u);

  ClusteringOptions fixed = Places();
  fixed.match_inliers_auto = false;
  fixed.match_inliers = 0.7;
  PlaceClustering now(fixed);
  const Observation first = now.Observe(s.ranges[0], s.geometry);
  EXPECT_FALSE(first.calibrating);
  EXPECT_TRUE(first.inserted);
  EXPECT_EQ(now.min_inliers(), 0.7);
}

TEST(PlaceClusteringTest, CellsArePlacesAndTheAlignmentIsTheOffsetToTheKeyframe) {
  const Scans& s = TenMinutes();
  PlaceClustering places(Places());
  std::map<CellId, Pose> founded_at;
  std::vector<metrics::PlacedSample> placed;
  std::vector<double> errors;
  std::size_t events = 0, stays = 0;
  for (std::size_t i = 0; i < s.ranges.size(); ++i) {
    const Observation o = places.Observe(s.ranges[i], s.geometry);
    if (o.calibrating)
      continue;
    events += o.event ? 1 : 0;
    if (o.inserted)
      founded_at[o.winner] = s.poses[i];
    placed.push_back({s.t[i], s.poses[i], static_cast<std::int64_t>(o.winner)});
    ASSERT_TRUE(o.alignment);
    if (o.inserted) {
      EXPECT_EQ(o.alignment->dx_m, 0.0);
      EXPECT_EQ(o.alignment->quality, 1.0);
    } else if (founded_at.contains(o.winner) && !o.event) {
      ++stays;
      const scan::Pose2 truth = Relative(founded_at[o.winner], s.poses[i]);
      errors.push_back(std::hypot(o.alignment->dx_m - truth.x, o.alignment->dy_m - truth.y));
    }
    EXPECT_LE(std::hypot(o.alignment->dx_m, o.alignment->dy_m), Places().place_radius_m + 1e-9);
  }
  std::sort(errors.begin(), errors.end());
  ASSERT_GT(errors.size(), 1000u);
  EXPECT_LT(errors[errors.size() / 2], 0.05);
  EXPECT_LT(places.cell_count(), s.ranges.size() / 8);
  EXPECT_LT(events, s.ranges.size() / 3);
  EXPECT_GT(stays, s.ranges.size() / 2);
  const metrics::PlaceQuality q = metrics::ScorePlaces(placed, 300.0);
  EXPECT_GT(q.revisits, 200u);
  EXPECT_GT(q.precision(), 0.55);
  EXPECT_GT(q.recall(), 0.55);
  const metrics::OraclePlaces oracle = metrics::LeaderPlaces(s.poses);
  EXPECT_LT(places.cell_count(), 1.5 * static_cast<double>(oracle.places));
  EXPECT_LT(events, 2 * oracle.changes);
}

TEST(PlaceClusteringTest, TheBudgetEvictsKeyframesAndTheirSearchStructures) {
  const Scans& s = TenMinutes();
  ClusteringOptions o = Places();
  o.max_cells = 16;
  o.match_cache = 4;
  PlaceClustering places(o);
  std::set<CellId> removed;
  for (std::size_t i = 0; i < s.ranges.size(); ++i) {
    const Observation ob = places.Observe(s.ranges[i], s.geometry);
    removed.insert(ob.deleted_ids.begin(), ob.deleted_ids.end());
    for (const auto& r : ob.replayed)
      removed.insert(r.deleted_ids.begin(), r.deleted_ids.end());
    ASSERT_LE(places.cell_count(), 16u);
    ASSERT_LE(places.cached_keyframes(), 4u);
    ASSERT_EQ(places.indexed_keyframes(), places.cell_count());
    if (!ob.calibrating) {
      ASSERT_TRUE(places.HasCell(ob.winner));
    }
  }
  // Most cells go by (13) (14) after the evicted ones.
  EXPECT_GT(places.evicted_count(), 10u);
  EXPECT_GT(places.removed_count(), 100u);
  EXPECT_EQ(places.removed_count(), removed.size());
  for (const CellId id : removed)
    EXPECT_FALSE(places.HasCell(id)) << id;
  const PlaceState state = places.ExportState();
  EXPECT_EQ(state.cells.size(), places.cell_count());
  EXPECT_GT(places.counters().keyframes_prepared, places.cell_count());
}

TEST(PlaceClusteringTest, EdgesDecayAndStrandedCellsGo) {
  const Scans& s = TenMinutes();
  ClusteringOptions o = Places();
  o.h_edge = 0.5;  // an edge not taken falls below t_edge within a few departures
  o.t_edge = 0.3;
  PlaceClustering places(o);
  std::size_t checks = 0;
  for (std::size_t i = 0; i < s.ranges.size(); ++i) {
    const Observation ob = places.Observe(s.ranges[i], s.geometry);
    if (ob.deleted > 0 && !ob.inserted) {
      ExpectGraphInvariant(places.ExportState());
      ++checks;
    }
  }
  EXPECT_GE(checks, 3u);
  EXPECT_GT(places.removed_count(), 20u);
  EXPECT_EQ(places.evicted_count(), 0u);
}

TEST(PlaceClusteringTest, AnExportedStateContinuesExactly) {
  const Scans& s = TenMinutes();
  PlaceClustering original(Places());
  const std::size_t half = s.ranges.size() / 2;
  for (std::size_t i = 0; i < half; ++i)
    original.Observe(s.ranges[i], s.geometry);
  const PlaceState state = original.ExportState();
  ASSERT_GT(state.cells.size(), 20u);
  ASSERT_GT(state.edges.size(), 20u);
  ASSERT_TRUE(state.offset);
  PlaceClustering restored(Places(), state);
  EXPECT_EQ(restored.cell_count(), original.cell_count());
  EXPECT_EQ(restored.edge_count(), original.edge_count());
  for (std::size_t i = half; i < s.ranges.size(); ++i) {
    const Observation a = original.Observe(s.ranges[i], s.geometry);
    const Observation b = restored.Observe(s.ranges[i], s.geometry);
    ExpectSameObservation(a, b, i);
    if (::testing::Test::HasFailure())
      return;
  }
  EXPECT_EQ(restored.ExportState().cells.size(), original.ExportState().cells.size());
}

TEST(PlaceClusteringTest, AnInconsistentStateIsRefused) {
  const Scans& s = TenMinutes();
  PlaceClustering original(Places());
  for (std::size_t i = 0; i < 400; ++i)
    original.Observe(s.ranges[i], s.geometry);
  const PlaceState good = original.ExportState();
  ASSERT_GE(good.cells.size(), 3u);
  ASSERT_GE(good.edges.size(), 1u);
  EXPECT_NO_THROW(PlaceClustering(Places(), good));
  const auto refused = [&](auto edit) {
    PlaceState bad = good;
    edit(bad);
    EXPECT_THROW(PlaceClustering(Places(), bad), std::invalid_argument);
  };
  refused([](PlaceState& b) { b.cells.push_back(b.cells.front()); });
  refused([](PlaceState& b) { b.cells.front().id = b.next_id; });
  refused([](PlaceState& b) { b.cells.front().ranges[3] = std::nanf(""); });
  refused([](PlaceState& b) { b.cells.front().ranges.resize(400); });
  refused([](PlaceState& b) { b.cells.front().geometry.increment_rad = 0.0; });
  refused([](PlaceState& b) { b.cells.back().geometry.max_range_m += 1.0; });
  refused([](PlaceState& b) { b.edges.front().to = b.next_id + 5; });
  refused([](PlaceState& b) { b.edges.front().to = b.edges.front().from; });
  refused([](PlaceState& b) { b.edges.push_back(b.edges.front()); });
  refused([](PlaceState& b) { b.edges.front().weight = 1.5; });
  refused([](PlaceState& b) { b.edges.front().relative.x = INFINITY; });
  refused([](PlaceState& b) { b.winner.reset(); });
  refused([](PlaceState& b) { b.winner = b.next_id + 1; });
  refused([](PlaceState& b) { b.min_inliers = 1.5; });
  refused([](PlaceState& b) { b.min_inliers.reset(); });
  refused([](PlaceState& b) { b.recent = {*b.winner}; });
  refused([](PlaceState& b) { b.step.theta = NAN; });
  ClusteringOptions fixed = Places();
  fixed.match_inliers_auto = false;
  EXPECT_THROW(PlaceClustering(fixed, good), std::invalid_argument);
}

TEST(PlaceClusteringTest, AScanOfAnotherGeometryIsRefusedAndChangesNothing) {
  const Scans& s = TenMinutes();
  PlaceClustering places(Places());
  for (std::size_t i = 0; i < 200; ++i)
    places.Observe(s.ranges[i], s.geometry);
  const PlaceState before = places.ExportState();
  scan::Geometry wider = s.geometry;
  wider.increment_rad *= 1.01;
  EXPECT_THROW(places.Observe(s.ranges[200], wider), std::invalid_argument);
  EXPECT_THROW(places.Observe(s.ranges[200].head(45), s.geometry), std::invalid_argument);
  Eigen::VectorXd bad = s.ranges[200];
  bad[7] = std::nan("");
  EXPECT_THROW(places.Observe(bad, s.geometry), std::invalid_argument);
  EXPECT_THROW(places.Observe(s.ranges[200], scan::Geometry{0.0, 0.0, 8.0}), std::invalid_argument);
  const PlaceState after = places.ExportState();
  EXPECT_EQ(after.samples, before.samples);
  EXPECT_EQ(after.cells.size(), before.cells.size());
  EXPECT_EQ(after.winner, before.winner);
  // A geometry equal but for rounding (degrees and back) is the same.
  scan::Geometry rounded = s.geometry;
  rounded.increment_rad =
      rounded.increment_rad * (180.0 / std::numbers::pi) * (std::numbers::pi / 180.0);
  EXPECT_NO_THROW(places.Observe(s.ranges[200], rounded));
}

}  // namespace
}  // namespace ratem::clustering
