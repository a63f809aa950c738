#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "common/samples.h"
#include "node/modality_node.h"
#include "sim/scenario.h"

namespace ratem::sim {

// How ratem-sim runs the nodes: the options shared by every modality (the
// name of each comes from the stream) and the bus.
struct SimOptions {
  node::NodeOptions node;  // name is ignored; one node per modality of the stream
  Duration latency = 0.0;  // the bus delivers an activation this long after it happened
  // Clustering options of particular modalities (raw samples of different
  // sensors need different precisions); the others use node.clustering.
  std::map<std::string, clustering::ClusteringOptions> clustering_of;

  // The clustering options of modality `name`: its own, else node.clustering.
  const clustering::ClusteringOptions& ClusteringOf(const std::string& name) const {
    const auto it = clustering_of.find(name);
    return it != clustering_of.end() ? it->second : node.clustering;
  }
  // The warm-up of particular modalities (a sensor that sees the robot
  // rarely makes few events); the others use node.warmup.
  std::map<std::string, std::size_t> warmup_of;
  std::size_t WarmupOf(const std::string& name) const {
    const auto it = warmup_of.find(name);
    return it != warmup_of.end() ? it->second : node.warmup;
  }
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
  mapping::EventId predicted_event = -1;  // the event the standing prediction named
  bool consolidated = false;              // an existing receptor took the event below alpha_high
  mapping::EventId forecast_event = -1;   // the event the standing forecast named
  mapping::PredictionSource predicted_source = mapping::PredictionSource::kWinner;  // if predicted
  double confidence = 0.0;  // the standing prediction's, as results publish it (3i)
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

// One row of the trace of a sample run: a local event, with the pose of the
// sample that caused it (when known) and the index of that sample.
struct SampleTraceRow {
  TraceRow event;
  std::size_t sample = 0;
  std::optional<Pose> pose;
  bool in_external_range = false;
  std::optional<clustering::Alignment> alignment;  // scan_match: the sample's, to the winner
};

// The same for raw samples: each node clusters its modality's samples (2-1),
// and every cluster transition is an event of its map. Each sample goes with
// its modality's beam geometry from stream.geometry, if any. A sample the
// node refuses (wrong dimension, non-finite value, missing geometry) is
// skipped; NodeStatus::samples counts only accepted ones.
std::vector<ModalityReport> RunSampleSimulation(
    const SimOptions& options, const SampleStream& stream,
    const std::function<void(const SampleTraceRow&)>& trace = {});

}  // namespace ratem::sim
