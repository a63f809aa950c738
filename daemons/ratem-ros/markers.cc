// C++17: includes ROS 1's headers (libratem/io/rosbag_reader.h says why).

#include "markers.h"

#include <cmath>

namespace ratem::rosbridge {
namespace {

// The golden angle: consecutive receptors of the layout spiral fill a disc evenly.
constexpr double kGoldenAngle = 2.399963229728653;
// Metres between receptors of the layout, and between the discs of two
// modalities.
constexpr double kLayoutSpacing = 0.8;
constexpr double kLayoutDisc = 40.0;

std_msgs::ColorRGBA Colour(float r, float g, float b, float a = 1.0F) {
  std_msgs::ColorRGBA c;
  c.r = r;
  c.g = g;
  c.b = b;
  c.a = a;
  return c;
}

geometry_msgs::Point At(double x, double y, double z = 0.0) {
  geometry_msgs::Point p;
  p.x = x;
  p.y = y;
  p.z = z;
  return p;
}

}  // namespace

MarkerMap::MarkerMap(Options options) : options_(std::move(options)) {}

std::size_t MarkerMap::ModalityIndex(const std::string& name) {
  for (std::size_t i = 0; i < modalities_.size(); ++i) {
    if (modalities_[i].name == name)
      return i;
  }
  modalities_.push_back(Modality{name, 0, 0, std::nullopt, std::nullopt});
  return modalities_.size() - 1;
}

void MarkerMap::Reset(std::size_t m) {
  std::vector<ReceptorKey> drop;
  for (const auto& [key, r] : receptors_) {
    if (key.first == m)
      drop.push_back(key);
  }
  for (const ReceptorKey& key : drop) {
    receptor_lru_.erase(receptors_.at(key).lru);
    receptors_.erase(key);
  }
  std::vector<LineKey> lines;
  for (const auto& [key, it] : lines_) {
    if (std::get<0>(key) == m)
      lines.push_back(key);
  }
  for (const LineKey& key : lines) {
    line_lru_.erase(lines_.at(key));
    lines_.erase(key);
  }
  modalities_[m].next_slot = 0;
  modalities_[m].previous.reset();
  modalities_[m].winner.reset();
  ++counters_.maps_reset;
  changed_ = true;
}

void MarkerMap::DropLine(LineKey key) {
  const auto it = lines_.find(key);
  if (it == lines_.end())
    return;
  line_lru_.erase(it->second);
  lines_.erase(it);
  ++counters_.lines_dropped;
}

void MarkerMap::DropReceptor(ReceptorKey key) {
  const auto it = receptors_.find(key);
  if (it == receptors_.end())
    return;
  receptor_lru_.erase(it->second.lru);
  receptors_.erase(it);
  ++counters_.receptors_dropped;
  std::vector<LineKey> touching;
  for (const auto& [line, lru] : lines_) {
    if (std::get<0>(line) == key.first &&
        (std::get<1>(line) == key.second || std::get<2>(line) == key.second))
      touching.push_back(line);
  }
  for (const LineKey& line : touching)
    DropLine(line);
  Modality& m = modalities_[key.first];
  if (m.winner == key.second)
    m.winner.reset();
}

MarkerMap::Point MarkerMap::Where(const Receptor& r) const {
  return {r.sum_x / static_cast<double>(r.wins), r.sum_y / static_cast<double>(r.wins)};
}

void MarkerMap::Add(const std::string& modality, std::uint64_t map_id, std::uint64_t receptor,
                    bool recognised, std::optional<Point> where) {
  const std::size_t m = ModalityIndex(modality);
  if (modalities_[m].map_id != map_id) {
    if (modalities_[m].map_id != 0)
      Reset(m);
    modalities_[m].map_id = map_id;
  }
  Modality& mod = modalities_[m];
  const ReceptorKey key{m, receptor};
  auto it = receptors_.find(key);
  // Where this win puts the receptor; none: it stays where it is.
  bool placed = false;
  Point at;
  if (options_.layout && it == receptors_.end()) {
    const double k = static_cast<double>(mod.next_slot++);
    const double radius = kLayoutSpacing * std::sqrt(k);
    at = Point{kLayoutDisc * static_cast<double>(m) + radius * std::cos(k * kGoldenAngle),
               radius * std::sin(k * kGoldenAngle)};
    placed = true;
  } else if (!options_.layout && where) {
    at = *where;
    placed = true;
  } else if (!options_.layout) {
    ++counters_.results_unplaced;
    mod.previous = receptor;
    return;
  }
  if (it == receptors_.end()) {
    while (!receptor_lru_.empty() && receptors_.size() >= options_.max_receptors)
      DropReceptor(receptor_lru_.back());
    receptor_lru_.push_front(key);
    it = receptors_.emplace(key, Receptor{}).first;
    it->second.lru = receptor_lru_.begin();
  } else {
    receptor_lru_.splice(receptor_lru_.begin(), receptor_lru_, it->second.lru);
  }
  Receptor& r = it->second;
  if (placed) {
    r.sum_x += at.x;
    r.sum_y += at.y;
    ++r.wins;
  }
  r.recognised = recognised;
  if (mod.previous && *mod.previous != receptor &&
      receptors_.count(ReceptorKey{m, *mod.previous}) > 0) {
    const LineKey line{m, *mod.previous, receptor};
    const auto l = lines_.find(line);
    if (l == lines_.end()) {
      while (!line_lru_.empty() && lines_.size() >= options_.max_lines)
        DropLine(line_lru_.back());
      line_lru_.push_front(line);
      lines_.emplace(line, line_lru_.begin());
    } else {
      line_lru_.splice(line_lru_.begin(), line_lru_, l->second);
    }
  }
  mod.previous = receptor;
  mod.winner = receptor;
  changed_ = true;
}

visualization_msgs::MarkerArray MarkerMap::Markers(const ros::Time& stamp) {
  visualization_msgs::MarkerArray array;
  const auto marker = [&](const std::string& ns, std::uint8_t type) {
    visualization_msgs::Marker k;
    k.header.frame_id = options_.frame;
    k.header.stamp = stamp;
    k.ns = ns;
    k.id = 0;
    k.type = type;
    k.action = visualization_msgs::Marker::ADD;
    k.pose.orientation.w = 1.0;
    return k;
  };
  for (std::size_t m = 0; m < modalities_.size(); ++m) {
    const Modality& mod = modalities_[m];
    visualization_msgs::Marker spheres =
        marker(mod.name + "/receptors", visualization_msgs::Marker::SPHERE_LIST);
    spheres.scale.x = spheres.scale.y = spheres.scale.z = options_.sphere_m;
    spheres.color = Colour(1.0F, 1.0F, 1.0F);
    // The receptors in id order, so that one map gives one array.
    for (auto it = receptors_.lower_bound({m, 0}); it != receptors_.end() && it->first.first == m;
         ++it) {
      const Point p = Where(it->second);
      spheres.points.push_back(At(p.x, p.y));
      // Recognised at its last win: green; new then: orange.
      spheres.colors.push_back(it->second.recognised ? Colour(0.2F, 0.8F, 0.2F)
                                                     : Colour(1.0F, 0.6F, 0.1F));
    }
    visualization_msgs::Marker chain =
        marker(mod.name + "/transitions", visualization_msgs::Marker::LINE_LIST);
    chain.scale.x = options_.line_m;
    chain.color = Colour(0.6F, 0.6F, 0.7F, 0.8F);
    for (auto it = lines_.lower_bound({m, 0, 0}); it != lines_.end() && std::get<0>(it->first) == m;
         ++it) {
      const Point a = Where(receptors_.at({m, std::get<1>(it->first)}));
      const Point b = Where(receptors_.at({m, std::get<2>(it->first)}));
      chain.points.push_back(At(a.x, a.y));
      chain.points.push_back(At(b.x, b.y));
    }
    visualization_msgs::Marker winner =
        marker(mod.name + "/winner", visualization_msgs::Marker::SPHERE);
    winner.scale.x = winner.scale.y = winner.scale.z = 2.0 * options_.sphere_m;
    winner.color = Colour(0.9F, 0.1F, 0.1F);
    if (mod.winner) {
      const Point p = Where(receptors_.at({m, *mod.winner}));
      winner.pose.position = At(p.x, p.y);
    }
    // An empty list is deleted rather than drawn (rviz warns of an empty list).
    for (visualization_msgs::Marker* k : {&spheres, &chain}) {
      if (k->points.empty())
        k->action = visualization_msgs::Marker::DELETE;
    }
    if (!mod.winner)
      winner.action = visualization_msgs::Marker::DELETE;
    array.markers.push_back(std::move(spheres));
    array.markers.push_back(std::move(chain));
    array.markers.push_back(std::move(winner));
  }
  changed_ = false;
  return array;
}

}  // namespace ratem::rosbridge
