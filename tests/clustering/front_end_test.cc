#include "clustering/front_end.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <vector>

#include "clustering/clustering_options.h"
#include "clustering/sensor_clustering.h"
#include "common/options_error.h"

namespace ratem::clustering {
namespace {

// A rectangular room of width x depth metres with a pillar, seen by a 180-beam,
// 180-degree range scanner at (x, y) with heading `heading` (radians), ranges
// capped at 30 m.
struct Room {
  double width;
  double depth;
  double pillar_x;
  double pillar_y;
};

double Cast(const Room& room, double x, double y, double angle) {
  const double dx = std::cos(angle);
  const double dy = std::sin(angle);
  double range = 30.0;
  // The four walls.
  if (dx > 1e-12)
    range = std::min(range, (room.width - x) / dx);
  if (dx < -1e-12)
    range = std::min(range, -x / dx);
  if (dy > 1e-12)
    range = std::min(range, (room.depth - y) / dy);
  if (dy < -1e-12)
    range = std::min(range, -y / dy);
  // A round pillar of radius 0.3 m.
  const double px = room.pillar_x - x;
  const double py = room.pillar_y - y;
  const double along = px * dx + py * dy;
  const double across2 = px * px + py * py - along * along;
  if (along > 0.0 && across2 < 0.09)
    range = std::min(range, along - std::sqrt(0.09 - across2));
  return range;
}

Eigen::VectorXd Scan(const Room& room, double x, double y, double heading, double noise,
                     std::mt19937& rng) {
  std::normal_distribution<double> error(0.0, noise);
  Eigen::VectorXd ranges(180);
  for (int i = 0; i < 180; ++i) {
    const double angle = heading - std::numbers::pi / 2 + std::numbers::pi * (i + 0.5) / 180.0;
    ranges(i) = Cast(room, x, y, angle) + (noise > 0.0 ? error(rng) : 0.0);
  }
  return ranges;
}

ClusteringOptions WithFeatures(Features features) {
  ClusteringOptions options;
  options.features = features;
  options.feature_range = 12.0;
  return options;
}

Eigen::VectorXd Features_(FrontEnd& front_end, const Eigen::VectorXd& raw) {
  Eigen::VectorXd out;
  front_end.Apply(raw, nullptr, &out);
  return out;
}

// The robot stands at (2.5, 1.5) heading into a 5 x 4 m room. It comes back
// turned by up to 10 degrees and displaced by up to 10 cm, with 2 cm range
// noise; a second room (9 x 2.5 m, a corridor) is seen from its own middle.
// At a precision of a third of the distance between the two rooms' features,
// every return maps to the first cell for the invariant front ends, and the
// corridor to a cell of its own. Raw scans do not manage it: the test of the
// raw front end shows the check has teeth.
struct Returns {
  int same_cell = 0;
  bool corridor_apart = false;
  double worst_return = 0.0;  // largest feature distance of a return to the first scan
  double rooms_apart = 0.0;   // feature distance between the rooms
};

Returns Revisit(Features features) {
  std::mt19937 rng(7);
  const Room office{5.0, 4.0, 3.6, 2.9};
  const Room corridor{9.0, 2.5, 6.0, 1.9};
  FrontEnd front_end(WithFeatures(features));
  const Eigen::VectorXd first = Features_(front_end, Scan(office, 2.5, 1.5, 1.4, 0.0, rng));
  const Eigen::VectorXd other = Features_(front_end, Scan(corridor, 4.5, 1.25, 1.4, 0.0, rng));
  Returns r;
  r.rooms_apart = (first - other).norm();
  ClusteringOptions options = WithFeatures(features);
  options.precision = r.rooms_apart / 3.0;
  SensorClustering clustering(options);
  const CellId office_cell = clustering.Observe(first).winner;
  std::uniform_real_distribution<double> turn(-10.0, 10.0);
  std::uniform_real_distribution<double> shift(-0.1, 0.1);
  for (int k = 0; k < 50; ++k) {
    const double heading = 1.4 + turn(rng) * std::numbers::pi / 180.0;
    const Eigen::VectorXd back =
        Features_(front_end, Scan(office, 2.5 + shift(rng), 1.5 + shift(rng), heading, 0.02, rng));
    r.worst_return = std::max(r.worst_return, (back - first).norm());
    const Observation o = clustering.Observe(back);
    r.same_cell += o.winner == office_cell ? 1 : 0;
    // Back to the first cell's place, so that a cell made by one return does
    // not catch the next ones.
    clustering.Observe(first);
  }
  r.corridor_apart = clustering.Observe(other).winner != office_cell;
  std::printf("%-9s returns in the first cell: %d of 50; worst return %.3f, rooms apart %.3f\n",
              FeaturesName(features), r.same_cell, r.worst_return, r.rooms_apart);
  return r;
}

TEST(FrontEndTest, ATurnedAndNoisedScanMapsToTheSameCellAndAnotherRoomDoesNot) {
  for (const Features f :
       {Features::kSorted, Features::kHistogram, Features::kPairs, Features::kSignedPairs}) {
    const Returns r = Revisit(f);
    EXPECT_EQ(r.same_cell, 50) << FeaturesName(f);
    EXPECT_TRUE(r.corridor_apart) << FeaturesName(f);
    EXPECT_LT(r.worst_return, r.rooms_apart / 3.0) << FeaturesName(f);
  }
  // Raw beams move with every turn: most returns are farther from the first
  // scan than the corridor's third.
  const Returns raw = Revisit(Features::kRaw);
  EXPECT_LT(raw.same_cell, 25);
  EXPECT_GT(raw.worst_return, raw.rooms_apart / 3.0);
}

TEST(FrontEndTest, FftOfAFullCircleScanIgnoresATurn) {
  // A full-circle scan turned by k beams is a cyclic shift: the Fourier
  // magnitudes do not change. (A 180-degree scan is not a circle; see
  // docs/design.md 3c for how far that holds there.)
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> range(0.5, 8.0);
  Eigen::VectorXd scan(360);
  for (Eigen::Index i = 0; i < scan.size(); ++i)
    scan(i) = range(rng);
  ClusteringOptions options = WithFeatures(Features::kFft);
  options.feature_bins = 16;
  FrontEnd front_end(options);
  const Eigen::VectorXd a = Features_(front_end, scan);
  ASSERT_EQ(a.size(), 16);
  for (const int k : {1, 17, 90, 359}) {
    Eigen::VectorXd turned(360);
    for (Eigen::Index i = 0; i < 360; ++i)
      turned((i + k) % 360) = scan(i);
    EXPECT_LT((Features_(front_end, turned) - a).norm(), 1e-9 * a.norm()) << k;
  }
  // The zeroth coefficient is the mean range.
  EXPECT_NEAR(a(0), scan.mean(), 1e-9);
}

// The office scan of Revisit's first visit where only beams [from, to) see
// it; the others see nothing (beyond feature_range).
Eigen::VectorXd OfficeThrough(Eigen::Index from, Eigen::Index to) {
  std::mt19937 rng(5);
  const Room office{5.0, 4.0, 3.6, 2.9};
  Eigen::VectorXd scan = Scan(office, 2.5, 1.5, 1.4, 0.0, rng);
  for (Eigen::Index i = 0; i < 180; ++i) {
    if (i < from || i >= to)
      scan(i) = 30.0;
  }
  return scan;
}

// The scan turned by k beams: what beams [from, to) saw, k beams on.
Eigen::VectorXd Turned(const Eigen::VectorXd& scan, Eigen::Index from, Eigen::Index to, int k) {
  Eigen::VectorXd turned = Eigen::VectorXd::Constant(180, 30.0);
  for (Eigen::Index i = from; i < to; ++i)
    turned(i + k) = scan(i);
  return turned;
}

TEST(FrontEndTest, PairsIgnoreATurnOfTheScanner) {
  // Beams 30-149 of 180 see the office; the rest see nothing (beyond
  // feature_range). Turned by k beams, the same points are rotated by k
  // degrees: every segment keeps its length and turns alike, so the pair
  // features stay as they were (up to rounding), while raw beams move.
  const Eigen::VectorXd scan = OfficeThrough(30, 150);
  FrontEnd front_end(WithFeatures(Features::kPairs));
  const Eigen::VectorXd a = Features_(front_end, scan);
  ASSERT_EQ(a.size(), 3 * 32);
  EXPECT_GT(a.norm(), 0.1);
  for (const int k : {-30, -7, 1, 12, 29}) {
    const Eigen::VectorXd turned = Turned(scan, 30, 150, k);
    EXPECT_LT((Features_(front_end, turned) - a).norm(), 1e-9 * a.norm()) << k;
    EXPECT_GT((turned - scan).norm(), 1.0) << k;
  }
}

// A place and its mirror image (the scan's beams in reverse order: a robot in
// the mirror-symmetric room next door) give the same pairs, since a mirror
// conjugates every harmonic and keeps its magnitude. signed_pairs keeps the
// pairs' values and adds how each length's segments lean, which a turn leaves
// as it is and the mirror flips: the rooms of a symmetric building get cells
// of their own (docs/design.md 3h).
TEST(FrontEndTest, SignedPairsIgnoreATurnButNotAMirrorImage) {
  // Beams 60-119 see the office: at most 64 points, so every beam is used
  // and the mirror image has exactly the same points, mirrored.
  const Eigen::VectorXd scan = OfficeThrough(60, 120);
  const Eigen::VectorXd mirrored = scan.reverse();
  FrontEnd pairs(WithFeatures(Features::kPairs));
  FrontEnd signed_pairs(WithFeatures(Features::kSignedPairs));
  const Eigen::VectorXd p = Features_(pairs, scan);
  const Eigen::VectorXd a = Features_(signed_pairs, scan);
  ASSERT_EQ(a.size(), 5 * 32);
  EXPECT_LT((a.head(3 * 32) - p).norm(), 1e-12 * p.norm());
  const Eigen::VectorXd lean = a.tail(2 * 32);
  EXPECT_GT(lean.norm(), 0.05 * a.norm());
  for (const int k : {-60, -7, 1, 12, 59}) {
    EXPECT_LT((Features_(signed_pairs, Turned(scan, 60, 120, k)) - a).norm(), 1e-9 * a.norm()) << k;
  }
  EXPECT_LT((Features_(pairs, mirrored) - p).norm(), 1e-9 * p.norm());
  const Eigen::VectorXd m = Features_(signed_pairs, mirrored);
  EXPECT_LT((m.head(3 * 32) - p).norm(), 1e-9 * p.norm());
  EXPECT_LT((m.tail(2 * 32) + lean).norm(), 1e-9 * lean.norm());
  // Apart by more than the office and its turned, displaced, noisy returns
  // (Revisit): the mirror image makes a cell of its own.
  const Returns r = Revisit(Features::kSignedPairs);
  EXPECT_GT((m - a).norm(), 3.0 * r.worst_return);
  // No return at all, or a single point: zeros of the full dimension.
  EXPECT_EQ(Features_(signed_pairs, Eigen::VectorXd::Constant(180, 30.0)).size(), 5 * 32);
  EXPECT_EQ(Features_(signed_pairs, Eigen::VectorXd::Constant(180, 30.0)).norm(), 0.0);
}

TEST(FrontEndTest, PairsValues) {
  // Three beams at -90, 0 and 90 degrees; the middle one sees nothing. The two
  // points (0, -1) and (0, 1) make one segment of 2 m, straight across
  // (theta = 90 degrees): each harmonic has magnitude 1, split between the
  // length bins at 0 and 5 m as 0.6 and 0.4.
  ClusteringOptions options = WithFeatures(Features::kPairs);
  options.feature_bins = 3;
  options.feature_range = 10.0;  // bins at 0, 5 and 10 m
  FrontEnd pairs(options);
  const Eigen::VectorXd v = Features_(pairs, (Eigen::VectorXd(3) << 1.0, 10.0, 1.0).finished());
  const Eigen::VectorXd expected =
      (Eigen::VectorXd(9) << 0.6, 0.4, 0, 0.6, 0.4, 0, 0.6, 0.4, 0).finished();
  EXPECT_LT((v - expected).norm(), 1e-12) << v.transpose();
  // Fewer than two points: no segment, all zero.
  EXPECT_EQ(Features_(pairs, (Eigen::VectorXd(3) << 10.0, 1.0, 40.0).finished()),
            Eigen::VectorXd::Zero(9));
  // Negative ranges, however large, are no return: the features stay finite
  // and are those of the beams that did return.
  EXPECT_EQ(Features_(pairs, (Eigen::VectorXd(3) << 1.0, -1e300, 1.0).finished()), v);
  EXPECT_EQ(Features_(pairs, (Eigen::VectorXd(3) << -1e300, -2.0, -1e300).finished()),
            Eigen::VectorXd::Zero(9));
  // Three points: the harmonic 0 sums to 1 over the length bins (a third for
  // each of the 3 pairs); the others are shorter sums of unit phasors.
  const Eigen::VectorXd three = Features_(pairs, (Eigen::VectorXd(3) << 2.0, 3.0, 4.0).finished());
  EXPECT_NEAR(three.head(3).sum(), 1.0, 1e-12);
  EXPECT_LE(three.tail(6).sum(), 2.0 + 1e-12);
}

TEST(FrontEndTest, PairsTakeTheScannersFieldOfView) {
  // Three beams over 270 degrees: -135, 0 and 135. The two points at 1 m at
  // -135 and 135 degrees are 2 sin(135) = 1.414 m apart; taken over the
  // default 180 degrees they would be 2 m apart.
  ClusteringOptions options = WithFeatures(Features::kPairs);
  options.feature_bins = 3;
  options.feature_range = 10.0;  // bins at 0, 5 and 10 m
  options.scan_fov_deg = 270.0;
  FrontEnd wide(options);
  const Eigen::VectorXd v = Features_(wide, (Eigen::VectorXd(3) << 1.0, 10.0, 1.0).finished());
  const double x = std::sqrt(2.0) / 5.0;  // the length in bins
  EXPECT_NEAR(v(0), 1.0 - x, 1e-12);
  EXPECT_NEAR(v(1), x, 1e-12);

  // A full circle of 360 beams: a turn by any number of beams is a cyclic
  // shift of the ranges, and the features do not change, with every beam
  // returning (no gap at the ends to hide the shift).
  std::mt19937 rng(11);
  const Room office{5.0, 4.0, 3.6, 2.9};
  Eigen::VectorXd scan(360);
  for (Eigen::Index i = 0; i < 360; ++i)
    scan(i) = Cast(office, 2.2, 1.7, -std::numbers::pi + 2.0 * std::numbers::pi * i / 360.0);
  options = WithFeatures(Features::kPairs);
  options.scan_fov_deg = 360.0;
  FrontEnd circle(options);
  // Every 6th beam is a point (360 of them within range, at most 64 kept):
  // a shift by a multiple of 6 keeps the same points.
  const Eigen::VectorXd a = Features_(circle, scan);
  for (const int k : {6, 90, 174, 354}) {
    Eigen::VectorXd turned(360);
    for (Eigen::Index i = 0; i < 360; ++i)
      turned((i + k) % 360) = scan(i);
    EXPECT_LT((Features_(circle, turned) - a).norm(), 1e-9 * a.norm()) << k;
  }
  // Taken as 180 degrees, the same full-circle scan gives other features.
  FrontEnd half(WithFeatures(Features::kPairs));
  EXPECT_GT((Features_(half, scan) - a).norm(), 0.1 * a.norm());
}

TEST(FrontEndTest, SortedAndHistogramValues) {
  ClusteringOptions options = WithFeatures(Features::kSorted);
  options.feature_bins = 5;
  FrontEnd sorted(options);
  // Quantiles 0, 1/4, ..., 1 of {1, 2, ..., 9}, shuffled.
  const Eigen::VectorXd s =
      Features_(sorted, (Eigen::VectorXd(9) << 5, 9, 1, 7, 3, 2, 8, 4, 6).finished());
  EXPECT_EQ(s, (Eigen::VectorXd(5) << 1, 3, 5, 7, 9).finished());

  options.features = Features::kHistogram;
  options.feature_bins = 3;
  options.feature_range = 2.0;  // bins at 0, 1 and 2 m
  FrontEnd histogram(options);
  // 0.5 m splits between the bins 0 and 1; 2 m and beyond fall in the last.
  const Eigen::VectorXd h =
      Features_(histogram, (Eigen::VectorXd(4) << 0.5, 1.0, 2.0, 30).finished());
  EXPECT_NEAR(h(0), 0.125, 1e-12);
  EXPECT_NEAR(h(1), 0.375, 1e-12);
  EXPECT_NEAR(h(2), 0.5, 1e-12);
  EXPECT_NEAR(h.sum(), 1.0, 1e-12);
}

TEST(FrontEndTest, BadSamplesAreRefusedAndChangeNothing) {
  for (const Features f : {Features::kRaw, Features::kSorted, Features::kHistogram, Features::kFft,
                           Features::kPairs}) {
    FrontEnd front_end(WithFeatures(f));
    Eigen::VectorXd out;
    EXPECT_THROW(front_end.Apply(Eigen::VectorXd(), nullptr, &out), std::invalid_argument);
    EXPECT_THROW(front_end.Apply((Eigen::VectorXd(3) << 1, NAN, 2).finished(), nullptr, &out),
                 std::invalid_argument);
    EXPECT_EQ(front_end.raw_dimension(), 0u) << FeaturesName(f);
    front_end.Apply((Eigen::VectorXd(3) << 1, 2, 3).finished(), nullptr, &out);
    const Eigen::VectorXd before = out;
    EXPECT_THROW(front_end.Apply((Eigen::VectorXd(4) << 1, 2, 3, 4).finished(), nullptr, &out),
                 std::invalid_argument);
    EXPECT_EQ(out, before) << FeaturesName(f);
    EXPECT_EQ(front_end.raw_dimension(), 3u);
  }
}

TEST(FrontEndTest, OptionsAreValidated) {
  ClusteringOptions o;
  o.feature_bins = 1;
  EXPECT_THROW(FrontEnd{o}, OptionsError);
  o = {};
  o.feature_range = 0.0;
  EXPECT_THROW(FrontEnd{o}, OptionsError);
  o = {};
  o.features = static_cast<Features>(9);
  EXPECT_THROW(FrontEnd{o}, OptionsError);
  o = {};
  for (const double fov : {0.0, -90.0, 360.5, static_cast<double>(NAN)}) {
    o.scan_fov_deg = fov;
    EXPECT_THROW(FrontEnd{o}, OptionsError) << fov;
  }
  o = {};
  o.auto_samples = 9;
  EXPECT_THROW(FrontEnd{o}, OptionsError);
  o = {};
  o.auto_factor = 0.0;
  EXPECT_THROW(FrontEnd{o}, OptionsError);
  EXPECT_EQ(ParseFeatures("histogram"), Features::kHistogram);
  EXPECT_EQ(ParseFeatures("Sorted"), std::nullopt);
}

Eigen::VectorXd Point(double x) {
  return (Eigen::VectorXd(2) << x, 0.0).finished();
}

TEST(AutoPrecisionTest, TheMeanOfTheLargerHalfOfTheSteps) {
  // Steps 1, 1, 1, 1: p = factor.
  EXPECT_DOUBLE_EQ(*ChoosePrecision({Point(0), Point(1), Point(2), Point(3), Point(4)}, 1.5), 1.5);
  // The robot stands (steps of 0.01) and then moves (steps of 2 and 4): the
  // standing half is left out.
  std::vector<Eigen::VectorXd> samples{Point(0)};
  for (int i = 0; i < 4; ++i)
    samples.push_back(Point(samples.back()(0) + 0.01));
  for (const double step : {2.0, 4.0, 2.0, 4.0})
    samples.push_back(Point(samples.back()(0) + step));
  EXPECT_DOUBLE_EQ(*ChoosePrecision(samples, 1.0), 3.0);
  // Nothing moved: no scale yet.
  EXPECT_EQ(ChoosePrecision({Point(1), Point(1), Point(1)}, 1.0), std::nullopt);
  EXPECT_EQ(ChoosePrecision({Point(1)}, 1.0), std::nullopt);
  EXPECT_THROW(ChoosePrecision({Point(1), Eigen::VectorXd::Zero(3)}, 1.0), std::invalid_argument);
}

ClusteringOptions AutoOptions() {
  ClusteringOptions o;
  o.precision_auto = true;
  o.auto_samples = 40;
  o.lambda = 0.05;
  return o;
}

// A robot walking to and fro over 0..10 in steps of 0.5 with a little noise.
std::vector<Eigen::VectorXd> Walk(int n, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<Eigen::VectorXd> samples;
  double x = 0.0;
  double step = 0.5;
  for (int i = 0; i < n; ++i) {
    samples.push_back(Point(x + noise(rng)));
    if (x + step > 10.0 || x + step < 0.0)
      step = -step;
    x += step;
  }
  return samples;
}

TEST(AutoPrecisionTest, TheFirstSamplesChoosePWithinItsBoundsThenClusterInOrder) {
  std::mt19937 rng(1);
  const std::vector<Eigen::VectorXd> walk = Walk(200, rng);
  SensorClustering clustering(AutoOptions());
  EXPECT_EQ(clustering.precision(), std::nullopt);
  for (int i = 0; i < 39; ++i) {
    const Observation o = clustering.Observe(walk[i]);
    EXPECT_TRUE(o.calibrating);
    EXPECT_FALSE(o.event.has_value());
    EXPECT_EQ(clustering.cell_count(), 0u);
  }
  const Observation chosen = clustering.Observe(walk[39]);
  EXPECT_TRUE(chosen.precision_chosen);
  EXPECT_FALSE(chosen.calibrating);
  ASSERT_TRUE(clustering.precision().has_value());
  const double p = *clustering.precision();
  // The bounds of ChoosePrecision: between the median and the largest step.
  std::vector<double> steps;
  for (int i = 1; i < 40; ++i)
    steps.push_back((walk[i] - walk[i - 1]).norm());
  std::sort(steps.begin(), steps.end());
  EXPECT_GE(p, steps[steps.size() / 2]);
  EXPECT_LE(p, steps.back());
  EXPECT_NEAR(p, 0.5, 0.02);
  // The calibration samples were clustered as a fixed-p network would have.
  ClusteringOptions fixed = AutoOptions();
  fixed.precision_auto = false;
  fixed.precision = p;
  SensorClustering reference(fixed);
  for (int i = 0; i < 40; ++i)
    reference.Observe(walk[i]);
  EXPECT_EQ(clustering.cell_count(), reference.cell_count());
  EXPECT_EQ(chosen.winner, *reference.winner());
  for (int i = 40; i < 200; ++i) {
    const Observation a = clustering.Observe(walk[i]);
    const Observation b = reference.Observe(walk[i]);
    EXPECT_EQ(a.winner, b.winner) << i;
    EXPECT_EQ(a.event, b.event) << i;
  }
}

TEST(AutoPrecisionTest, AStandingStreamKeepsCalibratingInBoundedMemory) {
  SensorClustering clustering(AutoOptions());
  for (int i = 0; i < 1000; ++i)
    EXPECT_TRUE(clustering.Observe(Point(3.0)).calibrating);
  EXPECT_EQ(clustering.precision(), std::nullopt);
  EXPECT_EQ(clustering.ExportState().precision, std::nullopt);
  // It moves: at most auto_samples samples later p is chosen.
  std::mt19937 rng(2);
  const std::vector<Eigen::VectorXd> walk = Walk(40, rng);
  int moving = 0;
  while (moving < 40 && clustering.Observe(walk[moving]).calibrating)
    ++moving;
  EXPECT_LT(moving, 40);
  EXPECT_TRUE(clustering.precision().has_value());
}

TEST(AutoPrecisionTest, TheChosenPrecisionIsPartOfTheState) {
  std::mt19937 rng(4);
  const std::vector<Eigen::VectorXd> walk = Walk(120, rng);
  SensorClustering clustering(AutoOptions());
  for (int i = 0; i < 60; ++i)
    clustering.Observe(walk[i]);
  const ClusteringState state = clustering.ExportState();
  ASSERT_TRUE(state.precision.has_value());
  EXPECT_EQ(*state.precision, *clustering.precision());
  SensorClustering restored(AutoOptions(), state);
  EXPECT_EQ(restored.precision(), clustering.precision());
  for (int i = 60; i < 120; ++i)
    EXPECT_EQ(restored.Observe(walk[i]).winner, clustering.Observe(walk[i]).winner) << i;

  // A chosen precision under fixed options, a bad one, or cells without one
  // are inconsistent states.
  ClusteringOptions fixed = AutoOptions();
  fixed.precision_auto = false;
  EXPECT_THROW(SensorClustering(fixed, state), std::invalid_argument);
  for (const double bad : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    ClusteringState broken = state;
    broken.precision = bad;
    EXPECT_THROW(SensorClustering(AutoOptions(), broken), std::invalid_argument) << bad;
  }
  ClusteringState unchosen = state;
  unchosen.precision.reset();
  EXPECT_THROW(SensorClustering(AutoOptions(), unchosen), std::invalid_argument);
  // A fixed-p state has no precision in it.
  SensorClustering plain(fixed);
  plain.Observe(walk[0]);
  EXPECT_EQ(plain.ExportState().precision, std::nullopt);
}

TEST(AutoPrecisionTest, BadSamplesDuringCalibrationAreRefused) {
  SensorClustering clustering(AutoOptions());
  clustering.Observe(Point(1.0));
  EXPECT_THROW(clustering.Observe(Eigen::VectorXd::Zero(3)), std::invalid_argument);
  EXPECT_THROW(clustering.Observe((Eigen::VectorXd(2) << 1, NAN).finished()),
               std::invalid_argument);
  EXPECT_THROW(clustering.Observe(Eigen::VectorXd()), std::invalid_argument);
}

}  // namespace
}  // namespace ratem::clustering
