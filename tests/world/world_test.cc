#include "world/world.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace ratem::world {
namespace {

// Every sample of a run.
std::vector<TimedSample> RunAll(const WorldOptions& o) {
  World w(o);
  std::vector<TimedSample> out;
  while (std::optional<TimedSample> s = w.Next())
    out.push_back(std::move(*s));
  return out;
}

// Options that sample the pose at 100 Hz (one-beam laser) and nothing else
// of note, for checks of the motion alone; the motion does not depend on the
// sensors' rates.
WorldOptions PoseProbe(std::uint64_t seed, double duration_s) {
  WorldOptions o;
  o.seed = seed;
  o.duration_s = duration_s;
  o.laser_hz = 100;
  o.laser_beams = 1;
  o.sonar_hz = 0.01;
  o.sonar_count = 1;
  o.external = false;
  return o;
}

// The robot's true poses at the laser samples of PoseProbe.
std::vector<TimedSample> Poses(std::uint64_t seed, double duration_s) {
  std::vector<TimedSample> all = RunAll(PoseProbe(seed, duration_s));
  std::erase_if(all, [](const TimedSample& s) { return s.modality != kLaser; });
  return all;
}

// Distance from (x, y) to the segment w.
double SegmentDistance(double x, double y, const std::array<double, 4>& w) {
  const double ex = w[2] - w[0], ey = w[3] - w[1];
  const double len2 = ex * ex + ey * ey;
  const double u =
      len2 > 0 ? std::clamp(((x - w[0]) * ex + (y - w[1]) * ey) / len2, 0.0, 1.0) : 0.0;
  return std::hypot(x - (w[0] + u * ex), y - (w[1] + u * ey));
}

bool SameSample(const TimedSample& a, const TimedSample& b) {
  return a.t == b.t && a.modality == b.modality && a.values == b.values && a.pose->x == b.pose->x &&
         a.pose->y == b.pose->y && a.pose->theta == b.pose->theta &&
         a.in_external_range == b.in_external_range;
}

TEST(WorldTest, ModalityNames) {
  EXPECT_STREQ(ModalityName(kLaser), "laser");
  EXPECT_STREQ(ModalityName(kSonar), "sonar");
  EXPECT_STREQ(ModalityName(kExternal), "external");
  EXPECT_STREQ(ModalityName(7), "unknown");
}

TEST(WorldTest, DeterministicForASeed) {
  WorldOptions o;
  o.duration_s = 120;
  const std::vector<TimedSample> a = RunAll(o);
  const std::vector<TimedSample> b = RunAll(o);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GT(a.size(), 1000u);
  for (std::size_t i = 0; i < a.size(); ++i)
    ASSERT_TRUE(SameSample(a[i], b[i])) << "sample " << i;

  o.seed = 2;
  const std::vector<TimedSample> c = RunAll(o);
  std::size_t same = 0;
  for (std::size_t i = 0; i < std::min(a.size(), c.size()); ++i)
    same += SameSample(a[i], c[i]) ? 1 : 0;
  EXPECT_EQ(same, 0u);
  EXPECT_NE(a.back().pose->x, c.back().pose->x);
}

TEST(WorldTest, TimeOrderAndRates) {
  const WorldOptions o;
  const std::vector<TimedSample> all = RunAll(o);
  std::array<std::size_t, kModalityCount> count{};
  double last = 0;
  for (const TimedSample& s : all) {
    ASSERT_GE(s.t, last);
    ASSERT_LE(s.t, o.duration_s);
    ASSERT_LT(s.modality, kModalityCount);
    last = s.t;
    ++count[s.modality];
  }
  const std::array<double, kModalityCount> hz = {o.laser_hz, o.sonar_hz, o.external_hz};
  for (std::uint32_t m = 0; m < kModalityCount; ++m) {
    const double rate = static_cast<double>(count[m]) / o.duration_s;
    EXPECT_NEAR(rate, hz[m], 0.15 * hz[m]) << ModalityName(m);
  }
  // The periods jitter: consecutive laser intervals are not all equal.
  std::vector<double> laser_t;
  for (const TimedSample& s : all) {
    if (s.modality == kLaser)
      laser_t.push_back(s.t);
  }
  std::set<long> intervals_ms;
  for (std::size_t i = 1; i < laser_t.size(); ++i) {
    const double dt = laser_t[i] - laser_t[i - 1];
    EXPECT_GE(dt, 0.9 / o.laser_hz - 1e-9);
    EXPECT_LE(dt, 1.1 / o.laser_hz + 1e-9);
    intervals_ms.insert(std::lround(dt * 1000));
  }
  EXPECT_GT(intervals_ms.size(), 20u);
}

TEST(WorldTest, EndsAfterDuration) {
  WorldOptions o;
  o.duration_s = 5;
  World w(o);
  TimedSample last;
  std::size_t n = 0;
  while (std::optional<TimedSample> s = w.Next()) {
    last = *s;
    ++n;
  }
  EXPECT_LE(last.t, 5.0);
  EXPECT_GT(last.t, 4.5);
  EXPECT_GT(n, 80u);
  EXPECT_FALSE(w.Next().has_value());
  EXPECT_EQ(w.robot_pose().x, last.pose->x);
  EXPECT_EQ(w.robot_pose().y, last.pose->y);
}

TEST(WorldTest, ValuesWithinRangeAndOfTheirDimension) {
  WorldOptions o;
  o.laser_beams = 45;
  o.sonar_count = 12;
  o.external_beams = 60;
  o.duration_s = 300;
  World w(o);
  const std::array<double, kModalityCount> range = {o.laser_range_m, o.sonar_range_m,
                                                    o.external_range_m};
  std::array<double, kModalityCount> smallest = {1e9, 1e9, 1e9};
  std::array<bool, kModalityCount> saw_max{};
  while (std::optional<TimedSample> s = w.Next()) {
    ASSERT_EQ(s->values.size(), w.Dimension(s->modality));
    for (float v : s->values) {
      ASSERT_TRUE(std::isfinite(v));
      ASSERT_GE(v, 0.0f);
      ASSERT_LE(v, static_cast<float>(range[s->modality]));
      smallest[s->modality] = std::min(smallest[s->modality], static_cast<double>(v));
      saw_max[s->modality] = saw_max[s->modality] || v == static_cast<float>(range[s->modality]);
    }
  }
  EXPECT_EQ(w.Dimension(kLaser), 45u);
  EXPECT_EQ(w.Dimension(kSonar), 12u);
  EXPECT_EQ(w.Dimension(kExternal), 60u);
  // Walls are seen near and far, and some beams reach nothing.
  EXPECT_LT(smallest[kLaser], 1.0);
  EXPECT_LT(smallest[kSonar], 1.0);
  EXPECT_TRUE(saw_max[kLaser]);
  EXPECT_TRUE(saw_max[kExternal]);
}

TEST(WorldTest, LaserSeesTheWallsAroundTheRobot) {
  // Noise-free: the centre beam's range equals the distance along the heading.
  WorldOptions o;
  o.laser_noise_m = 0;
  o.laser_beams = 3;
  o.duration_s = 60;
  World w(o);
  std::size_t checked = 0;
  while (std::optional<TimedSample> s = w.Next()) {
    if (s->modality != kLaser)
      continue;
    const double c = std::cos(s->pose->theta), sn = std::sin(s->pose->theta);
    double best = o.laser_range_m;
    for (const auto& seg : w.walls()) {
      const double ex = seg[2] - seg[0], ey = seg[3] - seg[1];
      const double den = c * ey - sn * ex;
      if (std::abs(den) < 1e-12)
        continue;
      const double qx = seg[0] - s->pose->x, qy = seg[1] - s->pose->y;
      const double t = (qx * ey - qy * ex) / den, u = (qx * sn - qy * c) / den;
      if (t >= 0 && u >= 0 && u <= 1)
        best = std::min(best, t);
    }
    EXPECT_NEAR(s->values[1], best, 1e-4);
    ++checked;
  }
  EXPECT_GT(checked, 250u);
}

TEST(WorldTest, RobotStaysInsideAndClearOfWalls) {
  World probe(PoseProbe(1, 1));
  const auto& walls = probe.walls();
  for (std::uint64_t seed : {1, 2, 3}) {
    const std::vector<TimedSample> poses = Poses(seed, 600);
    ASSERT_GT(poses.size(), 50000u);
    double closest = 1e9;
    for (const TimedSample& s : poses) {
      ASSERT_GT(s.pose->x, kRobotRadius) << "seed " << seed << " t " << s.t;
      ASSERT_LT(s.pose->x, 20.0 - kRobotRadius) << "seed " << seed << " t " << s.t;
      ASSERT_GT(s.pose->y, kRobotRadius) << "seed " << seed << " t " << s.t;
      ASSERT_LT(s.pose->y, 12.0 - kRobotRadius) << "seed " << seed << " t " << s.t;
      for (const auto& seg : walls)
        closest = std::min(closest, SegmentDistance(s.pose->x, s.pose->y, seg));
      ASSERT_GE(closest, kRobotRadius) << "seed " << seed << " t " << s.t;
      ASSERT_GE(probe.RoomAt(s.pose->x, s.pose->y), 0);
    }
    // It does follow walls closely.
    EXPECT_LT(closest, 0.6) << "seed " << seed;
  }
}

TEST(WorldTest, ExploresRoomsAndReturnsOnSimilarPaths) {
  World probe(PoseProbe(1, 1));
  const int corridor = probe.RoomAt(10, 6);
  for (std::uint64_t seed : {1, 2, 3, 4, 5}) {
    const std::vector<TimedSample> all = Poses(seed, 600);
    // Keep 2 Hz.
    std::vector<Pose> p;
    std::vector<double> t;
    for (std::size_t i = 0; i < all.size(); i += 50) {
      p.push_back(*all[i].pose);
      t.push_back(all[i].t);
    }
    std::set<int> rooms;
    for (const Pose& q : p) {
      const int r = probe.RoomAt(q.x, q.y);
      if (r != corridor)
        rooms.insert(r);
    }
    EXPECT_GE(rooms.size(), 3u) << "seed " << seed;

    // Keeps moving through the environment: the positions of every minute
    // span more than 2 m.
    for (std::size_t i = 0; i + 120 <= p.size(); i += 60) {
      double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
      for (std::size_t j = i; j < i + 120; ++j) {
        x0 = std::min(x0, p[j].x);
        x1 = std::max(x1, p[j].x);
        y0 = std::min(y0, p[j].y);
        y1 = std::max(y1, p[j].y);
      }
      EXPECT_GT(std::hypot(x1 - x0, y1 - y0), 2.0) << "seed " << seed << " around t " << t[i];
    }

    // Returns: places are the positions every 10 s; a visit to a place is a
    // stretch, starting at least 30 s later, within 1 m of it, ended by
    // going more than 1.5 m away. Each visit's closest pose is recorded.
    std::size_t revisited = 0, visits = 0, differing = 0, repeated = 0;
    std::vector<double> nearest;
    for (std::size_t k = 0; k < p.size(); k += 20) {
      std::vector<Pose> closest;  // per visit
      double best = 1e9;
      bool inside = false;
      Pose at;
      for (std::size_t i = 0; i < p.size(); ++i) {
        if (t[i] < t[k] + 30)
          continue;
        const double d = std::hypot(p[i].x - p[k].x, p[i].y - p[k].y);
        if (d < 1.0) {
          inside = true;
          if (d < best) {
            best = d;
            at = p[i];
          }
        }
        if ((d > 1.5 || i + 1 == p.size()) && inside) {
          closest.push_back(at);
          nearest.push_back(best);
          inside = false;
          best = 1e9;
        }
      }
      revisited += closest.empty() ? 0 : 1;
      visits += closest.size();
      // The k-th return is not where the (k-1)-th was.
      for (std::size_t v = 1; v < closest.size(); ++v) {
        ++repeated;
        const bool differs = closest[v].x != closest[v - 1].x || closest[v].y != closest[v - 1].y ||
                             closest[v].theta != closest[v - 1].theta;
        differing += differs ? 1 : 0;
      }
    }
    EXPECT_GE(revisited, 15u) << "seed " << seed;
    EXPECT_GE(visits, 25u) << "seed " << seed;
    EXPECT_EQ(differing, repeated) << "seed " << seed;
    ASSERT_FALSE(nearest.empty());
    // Similar paths, never identical: no return retraces the place exactly,
    // and the typical return comes within a few decimetres.
    std::sort(nearest.begin(), nearest.end());
    EXPECT_GT(nearest.front(), 1e-6) << "seed " << seed;
    EXPECT_GT(nearest[nearest.size() / 2], 0.03) << "seed " << seed;
    EXPECT_LT(nearest[nearest.size() / 2], 0.6) << "seed " << seed;
  }
}

TEST(WorldTest, ExternalScanIsBackgroundExactlyWhenRobotOutOfRange) {
  const WorldOptions o;
  World w(o);
  const std::vector<float>& background = w.external_background();
  ASSERT_EQ(background.size(), static_cast<std::size_t>(o.external_beams));
  std::size_t in = 0, out = 0, flagged_laser = 0;
  double sum2 = 0;
  std::size_t noisy = 0;
  while (std::optional<TimedSample> s = w.Next()) {
    if (s->modality != kExternal) {
      flagged_laser += s->in_external_range ? 1 : 0;
      continue;
    }
    double max_diff = 0;
    for (std::size_t i = 0; i < background.size(); ++i) {
      const double d = static_cast<double>(s->values[i]) - background[i];
      max_diff = std::max(max_diff, std::abs(d));
      if (!s->in_external_range && background[i] < o.external_range_m) {
        sum2 += d * d;
        ++noisy;
      }
    }
    if (s->in_external_range) {
      ++in;
      EXPECT_GT(max_diff, 0.08) << "t " << s->t;
      // The robot is within range of the sensor.
      EXPECT_LT(std::hypot(s->pose->x - w.external_pose().x, s->pose->y - w.external_pose().y),
                o.external_range_m + kRobotRadius);
    } else {
      ++out;
      EXPECT_LE(max_diff, 6 * kExternalNoise) << "t " << s->t;
    }
  }
  EXPECT_GT(in, 50u);
  EXPECT_GT(out, in);
  EXPECT_GT(flagged_laser, 0u);
  ASSERT_GT(noisy, 1000u);
  EXPECT_NEAR(std::sqrt(sum2 / static_cast<double>(noisy)), kExternalNoise, 0.002);
}

TEST(WorldTest, WithoutExternalTheOtherSensorsAreUnchanged) {
  WorldOptions o;
  o.duration_s = 120;
  const std::vector<TimedSample> with = RunAll(o);
  o.external = false;
  const std::vector<TimedSample> without = RunAll(o);
  std::vector<const TimedSample*> rest;
  for (const TimedSample& s : with) {
    if (s.modality != kExternal)
      rest.push_back(&s);
  }
  ASSERT_EQ(rest.size(), without.size());
  for (std::size_t i = 0; i < without.size(); ++i) {
    ASSERT_NE(without[i].modality, kExternal);
    ASSERT_TRUE(SameSample(*rest[i], without[i])) << "sample " << i;
  }
}

TEST(WorldTest, InvalidOptionsAreRejectedNamingTheField) {
  const auto expect = [](const std::string& field, const std::function<void(WorldOptions&)>& f) {
    WorldOptions o;
    f(o);
    try {
      World w(o);
      ADD_FAILURE() << field << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()).rfind(field + ":", 0), 0u) << e.what();
    }
  };
  expect("duration_s", [](WorldOptions& o) { o.duration_s = -1; });
  expect("duration_s", [](WorldOptions& o) { o.duration_s = std::nan(""); });
  expect("laser_hz", [](WorldOptions& o) { o.laser_hz = 0; });
  expect("sonar_hz", [](WorldOptions& o) { o.sonar_hz = -3; });
  expect("external_hz", [](WorldOptions& o) { o.external_hz = INFINITY; });
  expect("laser_beams", [](WorldOptions& o) { o.laser_beams = 0; });
  expect("sonar_count", [](WorldOptions& o) { o.sonar_count = 4097; });
  expect("external_beams", [](WorldOptions& o) { o.external_beams = -1; });
  expect("laser_range_m", [](WorldOptions& o) { o.laser_range_m = 0; });
  expect("sonar_range_m", [](WorldOptions& o) { o.sonar_range_m = 1000; });
  expect("external_range_m", [](WorldOptions& o) { o.external_range_m = -4; });
  expect("laser_noise_m", [](WorldOptions& o) { o.laser_noise_m = -0.1; });
  expect("sonar_noise_m", [](WorldOptions& o) { o.sonar_noise_m = 2; });
  expect("speed_mps", [](WorldOptions& o) { o.speed_mps = 0; });
  EXPECT_NO_THROW(World(WorldOptions{}));
}

}  // namespace
}  // namespace ratem::world
