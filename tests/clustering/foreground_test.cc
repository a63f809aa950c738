#include "clustering/foreground.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "../scan/synthetic.h"
#include "clustering/front_end.h"

namespace ratem::clustering {
namespace {

using scan::testing::Box;
using scan::testing::Cast;
using scan::testing::Join;
using scan::testing::Wall;

constexpr std::size_t kBeams = 181;

// The sensor at the origin looks along +x into a 6 x 8 m room.
const scan::Geometry kGeometry = scan::testing::HalfCircle(8.0);
const std::vector<Wall> kRoom = Box(-0.5, -4.0, 5.5, 4.0);

Eigen::VectorXd Scan(const std::vector<Wall>& walls, unsigned seed) {
  const std::vector<float> r = Cast(walls, scan::Pose2{}, kGeometry, kBeams, 0.01, seed);
  Eigen::VectorXd v(static_cast<Eigen::Index>(r.size()));
  for (std::size_t i = 0; i < r.size(); ++i)
    v[static_cast<Eigen::Index>(i)] = r[i];
  return v;
}

// A 0.4 m robot centred at (x, y).
std::vector<Wall> WithRobot(double x, double y) {
  return Join(kRoom, Box(x - 0.2, y - 0.2, x + 0.2, y + 0.2));
}

Eigen::VectorXd Feature(Foreground& f, const Eigen::VectorXd& scan) {
  Eigen::VectorXd out;
  f.Apply(scan, kGeometry, &out);
  return out;
}

TEST(ForegroundTest, TheFeatureIsWhereWhatMovedIs) {
  Foreground f{ClusteringOptions{}};
  for (unsigned i = 0; i < 5; ++i) {
    const Eigen::VectorXd empty = Feature(f, Scan(kRoom, i));
    EXPECT_EQ(empty, Eigen::Vector2d::Zero()) << i;
    EXPECT_EQ(f.foreground_beams(), 0u);
  }
  for (const auto& [x, y] : {std::pair{2.0, 1.0}, std::pair{3.5, -2.0}, std::pair{1.2, 0.0}}) {
    const Eigen::VectorXd at = Feature(f, Scan(WithRobot(x, y), 7));
    ASSERT_EQ(at.size(), 2);
    // The returns lie on the side that faces the sensor: within the robot's radius.
    EXPECT_LT(std::hypot(at[0] - x, at[1] - y), 0.25) << at.transpose();
    EXPECT_GT(f.foreground_beams(), 3u);
  }
  EXPECT_EQ(Feature(f, Scan(kRoom, 9)), Eigen::Vector2d::Zero());
}

TEST(ForegroundTest, WhatComesToStayBecomesBackground) {
  ClusteringOptions o;
  o.foreground_adopt_samples = 20;
  Foreground f(o);
  Feature(f, Scan(kRoom, 1));
  const std::vector<Wall> crate = Join(kRoom, Box(3.0, 2.0, 3.6, 2.6));
  for (unsigned i = 0; i < 19; ++i)
    EXPECT_NE(Feature(f, Scan(crate, 2 + i)), Eigen::Vector2d::Zero()) << i;
  EXPECT_EQ(Feature(f, Scan(crate, 30)), Eigen::Vector2d::Zero());
  // The robot still shows in front of the crate's new background.
  const Eigen::VectorXd robot = Feature(f, Scan(Join(crate, Box(1.8, -1.2, 2.2, -0.8)), 31));
  EXPECT_LT(std::hypot(robot[0] - 2.0, robot[1] + 1.0), 0.25);
}

TEST(ForegroundTest, ARobotInViewAtStartIsForgottenOnceItLeaves) {
  Foreground f{ClusteringOptions{}};
  // The first scan is the background, robot and all.
  EXPECT_EQ(Feature(f, Scan(WithRobot(2.0, 0.0), 1)), Eigen::Vector2d::Zero());
  // It leaves: the room behind it is farther, and becomes the background.
  EXPECT_EQ(Feature(f, Scan(kRoom, 2)), Eigen::Vector2d::Zero());
  const Eigen::VectorXd back = Feature(f, Scan(WithRobot(2.0, 0.0), 3));
  EXPECT_LT(std::hypot(back[0] - 2.0, back[1]), 0.25);
}

TEST(ForegroundTest, TheFrontEndNeedsTheGeometry) {
  ClusteringOptions o;
  o.features = Features::kForeground;
  FrontEnd front(o);
  Eigen::VectorXd out;
  EXPECT_THROW(front.Apply(Scan(kRoom, 1), nullptr, &out), std::invalid_argument);
  EXPECT_EQ(front.raw_dimension(), 0u);
  front.Apply(Scan(kRoom, 1), &kGeometry, &out);
  EXPECT_EQ(out.size(), 2);
}

}  // namespace
}  // namespace ratem::clustering
