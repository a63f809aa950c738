#pragma once

// The map of ratem-ros as rviz markers: per modality, a sphere per receptor
// seen in its results (one SPHERE_LIST), a line between each two receptors
// that won one after the other (one LINE_LIST), and the current winner
// (a larger SPHERE). C++17 (ROS 1's headers; libratem/io/rosbag_reader.h).
//
// A receptor is placed at the mean of the robot's positions over its wins
// when the caller knows them (tf: --fixed-frame), else laid out on a spiral in
// the order it was first seen. Bounded: at most max_receptors receptors and
// max_lines lines in all; past a cap the least recently used one goes (a
// receptor with its lines), counted. A modality whose map id changes (its
// daemon started a new map) starts over, counted.

#include <visualization_msgs/MarkerArray.h>

#include <cstddef>
#include <cstdint>
#include <list>
#include <map>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

namespace ratem::rosbridge {

class MarkerMap {
 public:
  struct Options {
    std::string frame = "ratem";  // the markers' frame_id
    bool layout = true;           // true: spiral layout; false: positions given
    std::size_t max_receptors = 5000;
    std::size_t max_lines = 10000;
    double sphere_m = 0.3;
    double line_m = 0.05;
  };
  struct Counters {
    std::size_t receptors = 0;            // shown now
    std::size_t lines = 0;                // shown now
    std::uint64_t receptors_dropped = 0;  // past max_receptors
    std::uint64_t lines_dropped = 0;      // past max_lines, or with their receptor
    std::uint64_t maps_reset = 0;         // a modality's map id changed
    std::uint64_t results_unplaced = 0;   // no position (no transform at the result's time)
  };
  struct Point {
    double x = 0.0;
    double y = 0.0;
  };

  explicit MarkerMap(Options options);

  // A result: `receptor` of `modality`'s map `map_id` won, at `where` (the
  // robot's position; ignored under layout, and nullopt when not known: the
  // result is counted as unplaced and changes nothing but the chain of
  // winners).
  void Add(const std::string& modality, std::uint64_t map_id, std::uint64_t receptor,
           bool recognised, std::optional<Point> where);

  // Whether anything changed since the last Markers().
  bool changed() const { return changed_; }
  // The whole map, every marker stamped `stamp` (0: rviz draws it with the
  // latest transform); clears changed().
  visualization_msgs::MarkerArray Markers(const ros::Time& stamp);
  Counters counters() const {
    Counters c = counters_;
    c.receptors = receptors_.size();
    c.lines = lines_.size();
    return c;
  }

 private:
  using ReceptorKey = std::pair<std::size_t, std::uint64_t>;  // modality index, receptor
  using LineKey = std::tuple<std::size_t, std::uint64_t, std::uint64_t>;
  struct Receptor {
    double sum_x = 0.0;
    double sum_y = 0.0;
    std::uint64_t wins = 0;  // placed wins
    bool recognised = false;
    std::list<ReceptorKey>::iterator lru;
  };
  struct Modality {
    std::string name;
    std::uint64_t map_id = 0;
    std::uint64_t next_slot = 0;            // layout: the next receptor's place on the spiral
    std::optional<std::uint64_t> previous;  // the last winner
    std::optional<std::uint64_t> winner;    // the last winner that is shown
  };

  std::size_t ModalityIndex(const std::string& name);
  void Reset(std::size_t m);
  void DropReceptor(ReceptorKey key);  // by value: it may be an element of the LRU list
  void DropLine(LineKey key);          // by value, as DropReceptor's
  Point Where(const Receptor& r) const;

  Options options_;
  std::vector<Modality> modalities_;
  std::map<ReceptorKey, Receptor> receptors_;
  std::list<ReceptorKey> receptor_lru_;  // front: the most recent
  std::map<LineKey, std::list<LineKey>::iterator> lines_;
  std::list<LineKey> line_lru_;
  Counters counters_;
  bool changed_ = false;
};

}  // namespace ratem::rosbridge
