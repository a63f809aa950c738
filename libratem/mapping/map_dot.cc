#include "mapping/map_dot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <sstream>

namespace ratem::mapping {
namespace {

// A DOT string literal: quotes, backslashes and control bytes escaped.
std::string Quoted(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\')
      out += '\\';
    out += static_cast<unsigned char>(c) < 0x20 ? ' ' : c;
  }
  return out + "\"";
}

std::string Number(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// Edge width: 0.5 to 4 points for weights 0 to 1 (and beyond).
std::string Width(double weight) {
  return Number(0.5 + 3.5 * std::clamp(weight, 0.0, 1.0), 2);
}

void Laid(const MapState& state, const MapDotOptions& o, std::ostringstream& out) {
  double min_x = std::numeric_limits<double>::infinity();
  double min_y = min_x;
  const auto extend = [&](double x, double y) {
    min_x = std::min(min_x, x);
    min_y = std::min(min_y, y);
  };
  for (const auto& [id, p] : o.positions)
    extend(p[0], p[1]);
  for (const auto& w : o.walls) {
    extend(w[0], w[1]);
    extend(w[2], w[3]);
  }
  const auto pos = [&](double x, double y) {
    return "\"" + Number((x - min_x) * o.scale + 20, 1) + "," +
           Number((y - min_y) * o.scale + 20, 1) + "!\"";
  };
  std::size_t unplaced = 0;
  std::set<ReceptorId> placed;
  for (const MapState::ReceptorState& r : state.receptors) {
    if (o.positions.count(r.id) == 0) {
      ++unplaced;
      continue;
    }
    placed.insert(r.id);
  }
  out << "digraph ratem {\n  graph [label="
      << Quoted(o.modality + ": " + std::to_string(placed.size()) +
                " receptors at their mean pose, " + std::to_string(unplaced) + " without one")
      << ", labelloc=t, fontname=Sans, splines=false, outputorder=edgesfirst];\n"
      << "  node [shape=circle, width=0.12, height=0.12, fixedsize=true, label=\"\", style=filled, "
         "fillcolor=\"#1f77b4\", color=\"#1f77b4\"];\n"
      << "  edge [arrowsize=0.4, color=\"#ff7f0e80\"];\n";
  for (std::size_t i = 0; i < o.walls.size(); ++i) {
    const auto& w = o.walls[i];
    out << "  w" << i << "a [shape=point, width=0.01, color=gray40, pos=" << pos(w[0], w[1])
        << "];\n  w" << i << "b [shape=point, width=0.01, color=gray40, pos=" << pos(w[2], w[3])
        << "];\n  w" << i << "a -> w" << i << "b [dir=none, color=gray40, penwidth=3];\n";
  }
  for (const MapState::ReceptorState& r : state.receptors) {
    if (placed.count(r.id) == 0)
      continue;
    const auto& p = o.positions.at(r.id);
    out << "  r" << r.id << " [pos=" << pos(p[0], p[1]) << ", tooltip=\"r" << r.id << " e"
        << r.event << "\"];\n";
  }
  for (const InternalEdge& e : state.edges) {
    if (e.line.weight < o.min_weight || placed.count(e.source) == 0 || placed.count(e.target) == 0)
      continue;
    out << "  r" << e.source << " -> r" << e.target << " [penwidth=" << Width(e.line.weight)
        << "];\n";
  }
  out << "}\n";
}

void Graph(const MapState& state, const MapDotOptions& o, std::ostringstream& out) {
  std::size_t internal = 0;
  for (const InternalEdge& e : state.edges)
    internal += e.line.weight >= o.min_weight;
  std::size_t cross = 0;
  for (const CrossEdge& e : state.cross_edges)
    cross += e.line.weight >= o.min_weight;
  out << "digraph ratem {\n  graph [label="
      << Quoted(o.modality + ": " + std::to_string(state.receptors.size()) + " receptors, " +
                std::to_string(internal) + " internal and " + std::to_string(cross) +
                " cross edges" +
                (o.min_weight > 0 ? " of weight >= " + Number(o.min_weight, 3) : std::string()))
      << ", labelloc=t, fontname=Sans, rankdir=LR];\n"
      << "  node [shape=ellipse, fontname=Sans, fontsize=10, style=filled, "
         "fillcolor=\"#dbe9f6\"];\n"
      << "  edge [fontname=Sans, fontsize=8];\n";
  for (const MapState::ReceptorState& r : state.receptors) {
    out << "  r" << r.id << " [label=\"r" << r.id << "\\ne" << r.event << "\""
        << (state.winner && *state.winner == r.id ? ", fillcolor=\"#ffbb78\"" : "") << "];\n";
  }
  for (const InternalEdge& e : state.edges) {
    if (e.line.weight < o.min_weight)
      continue;
    out << "  r" << e.source << " -> r" << e.target << " [label=\"" << Number(e.line.delay, 3)
        << " s\", penwidth=" << Width(e.line.weight) << "];\n";
  }
  // Remote receptors, by modality, as far as cross edges name them.
  std::map<ModalityIndex, std::set<ReceptorId>> remote;
  for (const CrossEdge& e : state.cross_edges) {
    if (e.line.weight >= o.min_weight)
      remote[e.modality].insert(e.source);
  }
  for (const auto& [m, ids] : remote) {
    const std::string name =
        m < state.modalities.size() ? state.modalities[m].name : "modality " + std::to_string(m);
    out << "  subgraph cluster_m" << m << " {\n    label=" << Quoted(name)
        << "; style=dashed; color=gray50;\n";
    for (const ReceptorId id : ids) {
      out << "    m" << m << "_" << id << " [label=" << Quoted(name + " r" + std::to_string(id))
          << ", fillcolor=\"#e5e5e5\"];\n";
    }
    out << "  }\n";
  }
  for (const CrossEdge& e : state.cross_edges) {
    if (e.line.weight < o.min_weight)
      continue;
    out << "  m" << e.modality << "_" << e.source << " -> r" << e.target << " [label=\""
        << Number(e.line.delay, 3)
        << " s\", style=dashed, color=gray40, penwidth=" << Width(e.line.weight) << "];\n";
  }
  out << "}\n";
}

}  // namespace

std::string MapDot(const MapState& state, const MapDotOptions& options) {
  std::ostringstream out;
  if (options.positions.empty())
    Graph(state, options, out);
  else
    Laid(state, options, out);
  return out.str();
}

}  // namespace ratem::mapping
