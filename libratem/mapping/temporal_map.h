#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "common/time.h"
#include "mapping/mapping_options.h"

namespace ratem::mapping {

using ReceptorId = std::uint64_t;
using EventId = std::int64_t;
// Index of a remote modality inside one map, in order of first contact.
using ModalityIndex = std::uint32_t;

// The flat-topped temporal window d_E of (15), read as E1:
// exp(-((t - delay) / sigma)^4).
double Window(Duration t, Duration delay, Duration sigma);

// A delay line (paper 2-2): delay, tolerance, learning rate and weight.
// The time-warp factor of an internal edge is its source receptor's warp.
struct DelayLine {
  Duration delay = 0.0;
  Duration sigma = 0.0;
  double rate = 0.0;
  double weight = 0.0;
};

// A directed edge between two receptors of this modality.
struct InternalEdge {
  ReceptorId source = 0;
  ReceptorId target = 0;
  DelayLine line;
};

// A directed edge from a receptor of a remote modality to a local receptor.
struct CrossEdge {
  ModalityIndex modality = 0;
  ReceptorId source = 0;
  ReceptorId target = 0;
  DelayLine line;
};

// A receptor: sensitive to one event, it stores the activity and time of
// its last evaluation (E10).
struct Receptor {
  EventId event = 0;
  double activity = 0.0;
  std::optional<Time> last;       // t_R; empty until first evaluated
  double warp = 1.0;              // tau passed to every output edge
  std::vector<std::uint32_t> in;  // indices into internal edges
  std::vector<std::uint32_t> out;
  std::vector<std::uint32_t> cross_in;  // indices into cross edges
};

// The predicted next local receptor (E15).
struct Prediction {
  ReceptorId receptor = 0;
  EventId event = 0;
  Time expected = 0.0;  // t_winner + delay / warp
  double score = 0.0;   // c_a (epsilon + w alpha_winner + gamma(expected))
};

// What one local event did to the map.
struct EventResult {
  EventId event = 0;
  ReceptorId winner = 0;
  double activity = 0.0;         // the winner's activity
  bool created = false;          // the winner is a receptor created for this event
  bool recognised = false;       // an existing receptor reached alpha_high
  bool predicted = false;        // a prediction stood when the event came
  EventId predicted_event = -1;  // the event the standing prediction named
  bool hit = false;              // it named the winner, and the winner was not created
  std::size_t edges_created = 0;
  std::size_t cross_edges_created = 0;
};

// The complete learned state, for persistence.
struct MapState {
  struct RemoteReceptorState {
    ReceptorId id = 0;
    double activity = 0.0;
    Time last = 0.0;
  };
  struct ModalityState {
    std::string name;
    std::vector<RemoteReceptorState> receptors;
    std::optional<RemoteReceptorState> most_active;  // R_lma since the last cross-edge creation
  };
  std::vector<Receptor> receptors;  // index = ReceptorId
  std::vector<InternalEdge> edges;
  std::vector<CrossEdge> cross_edges;
  std::vector<ModalityState> modalities;
  std::optional<ReceptorId> winner;
  std::optional<ReceptorId> last_created;
  std::vector<ReceptorId> previous_high;
  std::optional<Time> last_event_time;
};

// The temporal map of one modality (paper 2-2, 3, 4): receptors and delay-line
// edges that learn the timing of events, recognise known sequences by waves
// of activity, fuse remote modalities through cross edges, and predict the
// next local receptor. Pure: time is a parameter; no clocks, sockets or threads.
class TemporalMap {
 public:
  // Validates the options; throws OptionsError naming the parameter.
  TemporalMap(const MappingOptions& mapping, const FusionOptions& fusion);

  // Restores a state produced by ExportState. Throws std::invalid_argument if
  // the state is inconsistent (an edge naming a missing receptor, ...).
  TemporalMap(const MappingOptions& mapping, const FusionOptions& fusion, const MapState& state);

  // Processes the local event `event` at time `t`: evaluation, acquisition
  // (E11), adaptation (E12), cross-edge creation (E14) and a new prediction
  // (E15). `t` must not precede the previous local event; otherwise, or for a
  // non-finite `t`, throws std::invalid_argument and changes nothing.
  EventResult OnEvent(EventId event, Time t);

  // Records that receptor `receptor` of the remote modality `modality` reached
  // `activity` at time `t` (already dated as E16), then predicts again.
  // Throws std::invalid_argument for an empty name, an activity outside
  // [0, 1] or a non-finite time, and changes nothing then.
  void OnRemoteActivation(std::string_view modality, ReceptorId receptor, double activity, Time t);

  // The standing prediction of the next local receptor, if any.
  const std::optional<Prediction>& prediction() const { return prediction_; }

  // The receptor that won the last local event.
  std::optional<ReceptorId> winner() const { return winner_; }

  // The time of the last local event.
  std::optional<Time> last_event_time() const { return last_event_time_; }

  std::size_t receptor_count() const { return receptors_.size(); }
  std::size_t internal_edge_count() const { return edges_.size(); }
  std::size_t cross_edge_count() const { return cross_edges_.size(); }

  // Inspection, mainly for tests. Ids and indices must be valid.
  const Receptor& receptor(ReceptorId id) const { return receptors_.at(id); }
  const InternalEdge& edge(std::uint32_t index) const { return edges_.at(index); }
  const CrossEdge& cross_edge(std::uint32_t index) const { return cross_edges_.at(index); }
  // The internal edge from `source` to `target`, if present.
  const InternalEdge* FindEdge(ReceptorId source, ReceptorId target) const;
  // The receptors sensitive to `event` (empty when none).
  const std::vector<ReceptorId>& ReceptorsOf(EventId event) const;
  // Names of the remote modalities heard so far.
  std::vector<std::string> modality_names() const;
  // The cross-edge support gamma (19) that `target` gets at time `t`.
  double Gamma(ReceptorId target, Time t) const;
  // The activity receptor `id` would get if stimulated at time `t` (16)(18).
  double Evaluate(ReceptorId id, Time t) const;

  const MappingOptions& mapping_options() const { return mapping_; }
  const FusionOptions& fusion_options() const { return fusion_; }

  MapState ExportState() const;

 private:
  struct RemoteReceptor {
    double activity = 0.0;
    Time last = 0.0;
    std::vector<std::uint32_t> out;  // cross edges leaving it
  };
  struct MostActive {
    ReceptorId receptor = 0;
    double activity = 0.0;
    Time time = 0.0;
  };
  struct Modality {
    std::string name;
    std::unordered_map<ReceptorId, RemoteReceptor> receptors;
    std::optional<MostActive>
        most_active;  // R_lma since the last cross-edge creation; ties: latest
  };
  struct Evaluation {
    double activity = 0.0;
    std::optional<std::uint32_t> best_edge;  // the most active internal input edge
  };

  Evaluation EvaluateDetailed(ReceptorId id, Time t) const;
  double EdgeActivity(const InternalEdge& e, Time t) const;
  double CrossActivity(const CrossEdge& e, Time t) const;
  ReceptorId CreateReceptor(EventId event);
  void AddEdge(ReceptorId source, ReceptorId target, Time t);
  DelayLine NewLine(Duration delay) const;
  void AdaptLine(DelayLine& line, Duration warped_elapsed) const;
  void DecayOutputs(const std::vector<std::uint32_t>& outputs, bool cross);
  void Adapt(ReceptorId winner, Time t, const Evaluation& evaluation);
  std::size_t CreateCrossEdges(ReceptorId winner, Time t);
  void Predict();
  ModalityIndex ModalityFor(std::string_view name);

  MappingOptions mapping_;
  FusionOptions fusion_;
  std::vector<Receptor> receptors_;
  std::vector<InternalEdge> edges_;
  std::vector<CrossEdge> cross_edges_;
  std::vector<Modality> modalities_;
  std::unordered_map<EventId, std::vector<ReceptorId>> by_event_;
  std::optional<ReceptorId> winner_;
  std::optional<ReceptorId> last_created_;  // R_new of E11(b)
  std::vector<ReceptorId> previous_high_;   // receptors at >= alpha_high at the last event
  std::optional<Time> last_event_time_;
  std::optional<Prediction> prediction_;
};

}  // namespace ratem::mapping
