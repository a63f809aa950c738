#pragma once

#include <functional>
#include <string>
#include <vector>

#include "node/modality_node.h"
#include "sim/scenario.h"

namespace ratem::sim {

// How ratem-sim runs the nodes: the options shared by every modality (the
// name of each comes from the stream) and the bus.
struct SimOptions {
  node::NodeOptions node;  // name is ignored; one node per modality of the stream
  Duration latency = 0.0;  // the bus delivers an activation this long after it happened
};

// One row of the trace: a local event of one modality.
struct TraceRow {
  Time t = 0.0;
  std::uint32_t modality = 0;
  mapping::EventId event = 0;
  mapping::ReceptorId winner = 0;
  double activity = 0.0;
  bool created = false;
  bool recognised = false;
  bool predicted = false;
  bool hit = false;
};

// The end-of-run figures of one modality.
struct ModalityReport {
  std::string name;
  node::NodeStatus status;
  double hit_rate = 0.0;  // hits / predictions over the scored events
};

// Runs one ModalityNode per modality of `stream` in virtual time. An
// in-memory bus delivers each local activation to every other modality at
// its time plus the latency, before any later event. Deterministic. `trace`,
// if set, is called for every local event in time order.
std::vector<ModalityReport> RunSimulation(const SimOptions& options, const EventStream& stream,
                                          const std::function<void(const TraceRow&)>& trace = {});

}  // namespace ratem::sim
