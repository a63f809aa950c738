#pragma once

// The private slots of a TemporalMap and the helpers its sources share
// (temporal_map.cc, map_prediction.cc, map_storage.cc, map_persistence.cc).
// Not for use outside mapping/.

#include <algorithm>
#include <cstdint>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "mapping/temporal_map.h"

namespace ratem::mapping {

struct TemporalMap::ReceptorSlot {
  Receptor r;
  bool orphan = false;  // lost its last internal input while in the wave front
};

struct TemporalMap::EdgeSlot {
  InternalEdge e;
  std::uint32_t source = kNone;  // receptor slots
  std::uint32_t target = kNone;
};

struct TemporalMap::RemoteReceptor {
  double activity = 0.0;
  std::optional<Time> last;
  std::vector<EdgeIndex> out;  // cross edges leaving it
};

struct TemporalMap::MostActive {
  ReceptorId receptor = 0;
  double activity = 0.0;
  Time time = 0.0;
};

struct TemporalMap::Modality {
  std::string name;
  std::uint64_t map_id = 0;
  bool alive = false;    // the slot holds a modality
  bool present = false;  // heard since it last left
  std::uint64_t heard = 0;
  std::unordered_map<ReceptorId, RemoteReceptor> receptors;  // sources of cross edges only
  std::optional<MostActive> most_active;  // R_lma since the last cross-edge creation
};

struct TemporalMap::CrossSlot {
  CrossEdge e;  // e.modality: a slot of modalities_
  std::uint32_t target = kNone;
};

struct TemporalMap::Evaluation {
  double activity = 0.0;
  std::uint32_t best_edge = kNone;  // the most active internal input edge
};

struct TemporalMap::Evaluated {
  std::uint32_t slot = kNone;
  Evaluation ev;
};

namespace detail {

// Removes one `value` from `v`, moving the last element into its place.
inline void EraseValue(std::vector<EdgeIndex>& v, EdgeIndex value) {
  const auto it = std::find(v.begin(), v.end(), value);
  if (it != v.end()) {
    *it = v.back();
    v.pop_back();
  }
}

// As EraseValue, keeping the order of the rest.
inline void EraseKeepingOrder(std::vector<EdgeIndex>& v, EdgeIndex value) {
  const auto it = std::find(v.begin(), v.end(), value);
  if (it != v.end())
    v.erase(it);
}

}  // namespace detail
}  // namespace ratem::mapping
