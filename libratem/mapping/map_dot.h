#pragma once

// The learned temporal graph as Graphviz DOT (ratemctl map): receptors, the
// internal delay-line edges between them, and the cross edges from the
// receptors of remote modalities. Pure: text out, nothing run.

#include <array>
#include <map>
#include <string>
#include <vector>

#include "mapping/temporal_map.h"

namespace ratem::mapping {

struct MapDotOptions {
  std::string modality;  // the graph's title
  // Edges lighter than this are left out (0: all).
  double min_weight = 0.0;
  // Where to lay receptors, in world metres (their mean pose); with any,
  // the graph is laid out by these positions (render with `neato -n2`), and
  // receptors without one are left out and counted in the title.
  std::map<ReceptorId, std::array<double, 2>> positions;
  // Wall segments {x0, y0, x1, y1} in world metres, drawn under the graph.
  std::vector<std::array<double, 4>> walls;
  // Points per metre when positions are given.
  double scale = 60.0;
};

// The DOT text of `state`. Without positions: a left-to-right graph of every
// receptor (labelled "r<id> e<event>"), internal edges labelled with their
// delay in seconds and drawn as wide as their weight, and, in a box per
// remote modality, its receptors with dashed cross edges to local ones. With
// positions: receptors where they are, internal edges only, over the walls.
std::string MapDot(const MapState& state, const MapDotOptions& options);

}  // namespace ratem::mapping
