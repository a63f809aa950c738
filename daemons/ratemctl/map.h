#pragma once

// `ratemctl map SNAPSHOT`: the learned temporal graph of a snapshot as
// Graphviz DOT, rendered to PNG by graphviz; with the poses of ratem-world
// and the results the daemon published, laid over the world by the mean
// pose at which each receptor won, its recognitions coloured right or wrong.
// Every picture carries a legend and fits max_px pixels on a side: a small
// graph is laid out left to right (graphviz dot), a large one by force
// (sfdp, overlaps removed), a laid-out one at a scale that fits, with a
// metre scale bar.

#include <cstddef>
#include <string>

namespace ratem::tools {

struct MapArgs {
  std::string snapshot;
  std::string dot;      // "-" or empty without png: standard output
  std::string png;      // rendered with graphviz (`neato -n2` when laid out by poses)
  std::string poses;    // ratem-world --poses: t,modality,x,y,...
  std::string results;  // ratemctl listen --json lines of the same daemon
  std::string walls;    // ratem-world --walls: x0,y0,x1,y1
  double min_weight = 0.0;
  int max_px = 4000;  // the picture's largest side, pixels
};

// Graphs of more nodes (receptors and the remote receptors of cross edges)
// than this are laid out by sfdp instead of dot: dot's ranks make a long
// chain tens of thousands of pixels wide and take minutes on hundreds of
// receptors.
inline constexpr std::size_t kMaxDotNodes = 60;

// Returns the exit code: 0; 1 when a file cannot be read or graphviz fails;
// 2 for a usage problem (printed to standard error).
int RunMap(const MapArgs& args);

}  // namespace ratem::tools
