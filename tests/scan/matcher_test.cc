#include "scan/matcher.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "scan/descriptor_index.h"
#include "synthetic.h"

namespace ratem::scan {
namespace {

using testing::Box;
using testing::Cast;
using testing::HalfCircle;
using testing::Join;
using testing::Relative;
using testing::Wall;

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr std::size_t kBeams = 181;

// A 10 x 7 m room with a pillar, a cabinet and a niche: no symmetry.
std::vector<Wall> Room() {
  std::vector<Wall> walls = Box(0, 0, 10, 7);
  walls = Join(walls, Box(6.0, 4.5, 6.6, 5.1));
  walls = Join(walls, Box(2.0, 0.0, 3.5, 0.8));
  walls.push_back({8.5, 7.0, 8.5, 5.8});
  walls.push_back({8.5, 5.8, 10.0, 5.8});
  return walls;
}

// Another room: 6 x 9 m, its pillar elsewhere.
std::vector<Wall> OtherRoom() {
  return Join(Box(0, 0, 6, 9), Box(1.0, 6.0, 1.8, 6.8));
}

struct Prepared {
  PreparedScan scan;
  DistanceGrid grid;
};

Prepared Prepare(const std::vector<float>& ranges, const Geometry& g) {
  Prepared p;
  p.scan.Prepare(ranges.data(), ranges.size(), g);
  p.grid.Build(p.scan);
  return p;
}

MatchOptions Gates() {
  MatchOptions o;
  o.min_inliers = 0.6;
  return o;
}

TEST(MatcherTest, AShiftedAndTurnedScanAlignsWithin5cmAnd1Degree) {
  const Geometry g = HalfCircle();
  const Pose2 key_pose{3.0, 3.0, 10 * kDeg};
  const Prepared key = Prepare(Cast(Room(), key_pose, g, kBeams, 0.01, 1), g);
  Matcher matcher(Gates());
  int checked = 0;
  for (const Pose2 offset : {Pose2{0.3, -0.2, 8 * kDeg}, Pose2{-0.6, 0.4, -20 * kDeg},
                             Pose2{0.9, 0.5, 30 * kDeg}, Pose2{0.05, 0.02, 0.5 * kDeg}}) {
    const double c = std::cos(key_pose.theta), s = std::sin(key_pose.theta);
    const Pose2 scan_pose{key_pose.x + c * offset.x - s * offset.y,
                          key_pose.y + s * offset.x + c * offset.y, key_pose.theta + offset.theta};
    const Prepared scan = Prepare(Cast(Room(), scan_pose, g, kBeams, 0.01, 2 + checked), g);
    const MatchResult r = matcher.Match(scan.scan, key.scan, key.grid, std::nullopt);
    const Pose2 truth = Relative(key_pose, scan_pose);
    EXPECT_TRUE(r.accepted()) << RefusalName(r.refusal) << " at " << offset.x << ", " << offset.y;
    EXPECT_LT(std::hypot(r.offset.x - truth.x, r.offset.y - truth.y), 0.05)
        << r.offset.x << " " << r.offset.y << " truth " << truth.x << " " << truth.y;
    EXPECT_LT(std::abs(r.offset.theta - truth.theta), 1.0 * kDeg)
        << r.offset.theta / kDeg << " truth " << truth.theta / kDeg;
    EXPECT_NEAR(r.distance(), std::hypot(truth.x, truth.y), 0.05);
    EXPECT_GE(r.inliers, 0.7);
    ++checked;
  }
}

TEST(MatcherTest, AnotherRoomIsRefused) {
  const Geometry g = HalfCircle();
  const Prepared key = Prepare(Cast(Room(), Pose2{3.0, 3.0, 0.0}, g, kBeams, 0.01, 1), g);
  Matcher matcher(Gates());
  for (const Pose2 pose : {Pose2{3.0, 3.0, 0.0}, Pose2{2.5, 4.0, 0.3}, Pose2{3.0, 2.0, -0.2}}) {
    const Prepared other = Prepare(Cast(OtherRoom(), pose, g, kBeams, 0.01, 3), g);
    const MatchResult r = matcher.Match(other.scan, key.scan, key.grid, std::nullopt);
    EXPECT_FALSE(r.accepted()) << "accepted at " << r.offset.x << ", " << r.offset.y << " inliers "
                               << r.inliers << " free space " << r.free_space;
  }
}

TEST(MatcherTest, ACorridorThatSlidesIsRefusedAsAmbiguous) {
  // Two parallel walls 2 m apart, their ends far beyond the 10 m range.
  const std::vector<Wall> corridor = {{-40, 0, 40, 0}, {-40, 2, 40, 2}};
  const Geometry g = HalfCircle();
  const Prepared key = Prepare(Cast(corridor, Pose2{0.0, 1.0, 0.0}, g, kBeams, 0.01, 1), g);
  const Prepared scan = Prepare(Cast(corridor, Pose2{0.5, 1.1, 0.05}, g, kBeams, 0.01, 2), g);
  Matcher matcher(Gates());
  const MatchResult r = matcher.Match(scan.scan, key.scan, key.grid, std::nullopt);
  EXPECT_EQ(r.refusal, Refusal::kAmbiguous) << RefusalName(r.refusal);
  EXPECT_GT(r.ambiguity, 0.85);
  // The lateral offset and the turn are pinned all the same.
  EXPECT_NEAR(r.offset.y, 0.1, 0.05);
  EXPECT_NEAR(r.offset.theta, 0.05, 1.0 * kDeg);

  // Tracked from a prior, the ambiguity gate is skipped and the estimate
  // along the corridor follows the prior.
  const MatchResult tracked = matcher.Match(scan.scan, key.scan, key.grid, Pose2{0.45, 0.0, 0.0});
  EXPECT_TRUE(tracked.accepted()) << RefusalName(tracked.refusal);
  EXPECT_NEAR(tracked.offset.x, 0.45, 0.1);
  EXPECT_NEAR(tracked.offset.y, 0.1, 0.05);
}

TEST(MatcherTest, AWallSeenThroughFreeSpaceRefutesTheMatch) {
  const Geometry g = HalfCircle();
  const Pose2 pose{2.0, 3.5, 0.0};
  const Prepared key = Prepare(Cast(Room(), pose, g, kBeams, 0.01, 1), g);
  // The same room with a partition 2.5 m ahead where the keyframe saw the
  // far wall: the scan's returns on it lie in the keyframe's free space.
  const std::vector<Wall> partitioned = Join(Room(), {{4.5, 2.6, 4.5, 4.4}});
  const Prepared scan = Prepare(Cast(partitioned, Pose2{2.1, 3.5, 0.02}, g, kBeams, 0.01, 2), g);
  MatchOptions o = Gates();
  o.min_inliers = 0.5;  // the partition's returns are no inliers either: let the gate behind judge
  Matcher matcher(o);
  const MatchResult r = matcher.Match(scan.scan, key.scan, key.grid, std::nullopt);
  EXPECT_EQ(r.refusal, Refusal::kFreeSpace) << RefusalName(r.refusal) << " " << r.free_space;
  EXPECT_LT(r.free_space, 0.9);
  // Without the partition the same pose matches.
  const Prepared same = Prepare(Cast(Room(), Pose2{2.1, 3.5, 0.02}, g, kBeams, 0.01, 2), g);
  const MatchResult ok = matcher.Match(same.scan, key.scan, key.grid, std::nullopt);
  EXPECT_TRUE(ok.accepted()) << RefusalName(ok.refusal);
  EXPECT_GT(ok.free_space, 0.95);
}

TEST(MatcherTest, TooFewReturnsAreRefused) {
  const Geometry g = HalfCircle(5.0);
  // An empty field: every beam at its maximum range.
  const std::vector<float> empty(kBeams, 5.0F);
  const Prepared key = Prepare(Cast(Room(), Pose2{3.0, 3.0, 0.0}, g, kBeams), g);
  const Prepared nothing = Prepare(empty, g);
  Matcher matcher(Gates());
  EXPECT_EQ(matcher.Match(nothing.scan, key.scan, key.grid, std::nullopt).refusal,
            Refusal::kTooFew);
  EXPECT_EQ(matcher.Match(key.scan, nothing.scan, nothing.grid, std::nullopt).refusal,
            Refusal::kTooFew);
}

TEST(MatcherTest, InverseUndoesAPose) {
  const Pose2 p{0.7, -0.3, 0.4};
  const Pose2 q = Inverse(p);
  // p then its inverse: a point goes back where it was.
  const double x = 1.5, y = -2.0;
  const double px = std::cos(p.theta) * x - std::sin(p.theta) * y + p.x;
  const double py = std::sin(p.theta) * x + std::cos(p.theta) * y + p.y;
  EXPECT_NEAR(std::cos(q.theta) * px - std::sin(q.theta) * py + q.x, x, 1e-12);
  EXPECT_NEAR(std::sin(q.theta) * px + std::cos(q.theta) * py + q.y, y, 1e-12);
}

TEST(GeometryTest, ProblemsAreNamed) {
  EXPECT_FALSE(GeometryProblem(HalfCircle(), kBeams));
  EXPECT_TRUE(GeometryProblem(HalfCircle(), 0));
  EXPECT_TRUE(GeometryProblem(Geometry{0.0, 0.0, 10.0}, 10));
  EXPECT_TRUE(GeometryProblem(Geometry{0.0, 0.1, 0.0}, 10));
  EXPECT_TRUE(GeometryProblem(Geometry{std::nan(""), 0.1, 10.0}, 10));
  // 400 beams of 1 degree span more than a circle.
  EXPECT_TRUE(GeometryProblem(Geometry{0.0, kDeg, 10.0}, 400));
  EXPECT_FALSE(GeometryProblem(Geometry{0.0, kDeg, 10.0}, 360));
  const Geometry flaser = CarmenFlaserGeometry(180, 81.83);
  EXPECT_DOUBLE_EQ(flaser.first_angle_rad, -std::numbers::pi / 2.0);
  EXPECT_DOUBLE_EQ(flaser.increment_rad, kDeg);
  EXPECT_TRUE(SameGeometry(flaser, Geometry{-90 * kDeg, 1 * kDeg, 81.83}));
  EXPECT_FALSE(SameGeometry(flaser, Geometry{-90 * kDeg, 1.01 * kDeg, 81.83}));
}

TEST(DescriptorIndexTest, NearestFirstAcrossBuildsAndRemovals) {
  DescriptorIndex index;
  const auto at = [](float v) {
    Descriptor d{};
    d.fill(0.0F);
    d[0] = v;
    return d;
  };
  for (std::uint64_t id = 0; id < 200; ++id)
    index.Add(id, at(static_cast<float>(id)));
  EXPECT_GT(index.builds(), 0u);
  std::vector<std::uint64_t> out;
  index.Nearest(at(50.2F), 3, &out);
  EXPECT_EQ(out, (std::vector<std::uint64_t>{50, 51, 49}));
  index.Remove(50);
  index.Remove(51);
  index.Nearest(at(50.2F), 3, &out);
  EXPECT_EQ(out, (std::vector<std::uint64_t>{49, 52, 48}));
  EXPECT_EQ(index.size(), 198u);
  for (std::uint64_t id = 0; id < 200; ++id)
    index.Remove(id);
  EXPECT_EQ(index.size(), 0u);
  index.Nearest(at(1.0F), 3, &out);
  EXPECT_TRUE(out.empty());
}

}  // namespace
}  // namespace ratem::scan
