// ratem-ros's map for rviz (daemons/ratem-ros/markers.h): placement, the
// chain of winners, the caps and their removal rule, a new map. C++17, as
// the code that includes ROS 1's headers.

#include "markers.h"

#include <gtest/gtest.h>

#include <string>

namespace ratem::rosbridge {
namespace {

const visualization_msgs::Marker& Find(const visualization_msgs::MarkerArray& a,
                                       const std::string& ns) {
  for (const visualization_msgs::Marker& k : a.markers) {
    if (k.ns == ns)
      return k;
  }
  throw std::runtime_error("no marker " + ns);
}

MarkerMap::Options Placed(std::size_t receptors = 100, std::size_t lines = 100) {
  MarkerMap::Options o;
  o.frame = "map";
  o.layout = false;
  o.max_receptors = receptors;
  o.max_lines = lines;
  return o;
}

TEST(MarkerMap, EachReceptorAtTheMeanOfItsWinsWithTheChainOfWinners) {
  MarkerMap map(Placed());
  EXPECT_FALSE(map.changed());
  map.Add("laser", 7, 1, false, MarkerMap::Point{0.0, 0.0});
  map.Add("laser", 7, 2, false, MarkerMap::Point{2.0, 0.0});
  map.Add("laser", 7, 1, true, MarkerMap::Point{1.0, 1.0});
  map.Add("laser", 7, 3, false, std::nullopt);  // no pose: unplaced, not shown
  ASSERT_TRUE(map.changed());
  const visualization_msgs::MarkerArray a = map.Markers(ros::Time(0));
  EXPECT_FALSE(map.changed());
  const visualization_msgs::Marker& spheres = Find(a, "laser/receptors");
  EXPECT_EQ(spheres.header.frame_id, "map");
  EXPECT_EQ(spheres.type, visualization_msgs::Marker::SPHERE_LIST);
  ASSERT_EQ(spheres.points.size(), 2u);
  EXPECT_DOUBLE_EQ(spheres.points[0].x, 0.5);  // receptor 1: mean of (0,0) and (1,1)
  EXPECT_DOUBLE_EQ(spheres.points[0].y, 0.5);
  EXPECT_DOUBLE_EQ(spheres.points[1].x, 2.0);
  EXPECT_GT(spheres.colors[0].g, spheres.colors[0].r);  // recognised: green
  const visualization_msgs::Marker& chain = Find(a, "laser/transitions");
  EXPECT_EQ(chain.type, visualization_msgs::Marker::LINE_LIST);
  EXPECT_EQ(chain.points.size(), 4u);  // 1 -> 2, 2 -> 1
  const visualization_msgs::Marker& winner = Find(a, "laser/winner");
  EXPECT_EQ(winner.action, visualization_msgs::Marker::ADD);
  EXPECT_DOUBLE_EQ(winner.pose.position.x, 0.5);  // receptor 1 won last among the placed
  EXPECT_EQ(map.counters().results_unplaced, 1u);
  EXPECT_EQ(map.counters().receptors, 2u);
  EXPECT_EQ(map.counters().lines, 2u);
}

TEST(MarkerMap, CapsDropTheLeastRecentlyUsedAndCountIt) {
  MarkerMap map(Placed(2, 1));
  map.Add("laser", 7, 1, false, MarkerMap::Point{0.0, 0.0});
  map.Add("laser", 7, 2, false, MarkerMap::Point{1.0, 0.0});
  map.Add("laser", 7, 1, false, MarkerMap::Point{0.0, 0.0});  // 2 -> 1: 1 -> 2 goes (line cap)
  EXPECT_EQ(map.counters().lines_dropped, 1u);
  map.Add("laser", 7, 3, false, MarkerMap::Point{2.0, 0.0});  // receptor 2 goes, and 2 -> 1
  const MarkerMap::Counters c = map.counters();
  EXPECT_EQ(c.receptors, 2u);
  EXPECT_EQ(c.receptors_dropped, 1u);
  EXPECT_EQ(c.lines, 1u);  // 1 -> 3
  EXPECT_EQ(c.lines_dropped, 2u);
  const visualization_msgs::MarkerArray a = map.Markers(ros::Time(0));
  const visualization_msgs::Marker& spheres = Find(a, "laser/receptors");
  ASSERT_EQ(spheres.points.size(), 2u);
  EXPECT_DOUBLE_EQ(spheres.points[0].x, 0.0);
  EXPECT_DOUBLE_EQ(spheres.points[1].x, 2.0);
}

TEST(MarkerMap, ANewMapStartsOverAndModalitiesKeepApart) {
  MarkerMap::Options o;
  o.max_receptors = 100;
  MarkerMap map(o);  // laid out: no positions needed
  for (std::uint64_t r = 1; r <= 5; ++r)
    map.Add("laser", 7, r, false, std::nullopt);
  map.Add("sonar", 9, 1, false, std::nullopt);
  visualization_msgs::MarkerArray a = map.Markers(ros::Time(0));
  EXPECT_EQ(Find(a, "laser/receptors").points.size(), 5u);
  EXPECT_EQ(Find(a, "laser/receptors").header.frame_id, "ratem");
  EXPECT_EQ(Find(a, "sonar/receptors").points.size(), 1u);
  // Laid out on discs apart: the sonar's is not on the laser's.
  EXPECT_GT(Find(a, "sonar/receptors").points[0].x, 20.0);
  map.Add("laser", 8, 1, false, std::nullopt);  // the laser's daemon started a new map
  a = map.Markers(ros::Time(0));
  EXPECT_EQ(Find(a, "laser/receptors").points.size(), 1u);
  EXPECT_EQ(Find(a, "laser/transitions").action, visualization_msgs::Marker::DELETE);
  EXPECT_EQ(Find(a, "sonar/receptors").points.size(), 1u);
  EXPECT_EQ(map.counters().maps_reset, 1u);
  EXPECT_EQ(map.counters().receptors_dropped, 0u);
}

}  // namespace
}  // namespace ratem::rosbridge
