#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "common/time.h"
#include "mapping/map_storage.h"
#include "mapping/mapping_options.h"

namespace ratem::mapping {

// Identifies a receptor for the lifetime of a map; ids are never reused.
using ReceptorId = std::uint64_t;
using EventId = std::int64_t;
// Index of a remote modality inside an exported map state.
using ModalityIndex = std::uint32_t;
// Index of an internal or cross edge inside a live map; stable while the edge
// lives, reused after it was removed.
using EdgeIndex = std::uint32_t;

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

// A directed edge between two receptors of this modality. `used` is the
// map's use clock when it was last created, adapted or merged (LRU order).
struct InternalEdge {
  ReceptorId source = 0;
  ReceptorId target = 0;
  DelayLine line;
  std::uint64_t used = 0;
};

// A directed edge from a receptor of a remote modality to a local receptor.
struct CrossEdge {
  ModalityIndex modality = 0;
  ReceptorId source = 0;
  ReceptorId target = 0;
  DelayLine line;
  std::uint64_t used = 0;
};

// A receptor: sensitive to one event, it stores the activity and time of
// its last evaluation (E10).
struct Receptor {
  ReceptorId id = 0;
  EventId event = 0;
  double activity = 0.0;
  std::optional<Time> last;   // t_R; empty until first evaluated
  double warp = 1.0;          // tau passed to every output edge
  std::uint64_t used = 0;     // the map's use clock at its last activation (LRU order)
  std::vector<EdgeIndex> in;  // internal edges
  std::vector<EdgeIndex> out;
  std::vector<EdgeIndex> cross_in;  // cross edges, ordered by (modality, source)
};

// Where a prediction comes from (PredictReceptor, docs/design.md 3f), in
// the order they are tried. The sources differ in how often they are right,
// so results and the status carry it for a consumer to weigh.
enum class PredictionSource : std::uint8_t {
  kWinner,   // an output edge of the winner (E15)
  kFront,    // an output edge of another receptor of the wave front
  kSibling,  // the winner names nothing: another receptor of its event
  kCarried,  // nothing names a successor: the earlier prediction still in time
};
inline constexpr std::size_t kPredictionSources = 4;
// "winner", "front", "sibling", "carried".
std::string_view PredictionSourceName(PredictionSource source);

// The predicted next local receptor (E15).
struct Prediction {
  ReceptorId receptor = 0;
  EventId event = 0;
  Time expected = 0.0;       // t_winner + delay / warp
  double score = 0.0;        // c_a (epsilon + w alpha_winner + gamma(expected))
  Duration tolerance = 0.0;  // the predicting edge's sigma / warp
  PredictionSource source = PredictionSource::kWinner;
  // The evidence for it (docs/design.md 3i): support, the transitions along
  // the predicting edge (its E12 count + 1); total, those along all output
  // edges of its source, + 1 for a successor not seen yet, + 1 for each
  // unexpected event it was carried over. EvidenceShare() is their ratio.
  double support = 0.0;
  double total = 0.0;
  // What results publish: the share, calibrated by how often the map's
  // predictions of that share came true (TemporalMap::Calibrated), in [0, 1].
  double confidence = 0.0;
};

// support / total: the share of the prediction's source's transitions that
// went where it says, in [0, 1]; 0 without evidence.
double EvidenceShare(const Prediction& p);

// The map's record of how often its predictions came true, by their
// evidence share (docs/design.md 3i): kCalibrationBins bins of width
// 1 / kCalibrationBins. A bin's published confidence is (hits + prior x
// share) / (predictions + prior); a bin that reaches kCalibrationCap
// predictions halves both counts, so the record follows a map that changes.
inline constexpr std::size_t kCalibrationBins = 10;
inline constexpr double kCalibrationPrior = 10.0;
inline constexpr double kCalibrationCap = 1000.0;
struct CalibrationBin {
  double predictions = 0.0;
  double hits = 0.0;
};

// What one local event did to the map.
struct EventResult {
  EventId event = 0;
  ReceptorId winner = 0;
  double activity = 0.0;         // the winner's activity
  bool created = false;          // the winner is a receptor created for this event
  bool recognised = false;       // an existing receptor reached alpha_high
  bool consolidated = false;     // an existing receptor took the event below alpha_high
  bool predicted = false;        // a prediction stood when the event came
  EventId predicted_event = -1;  // the event the standing prediction named
  PredictionSource predicted_source = PredictionSource::kWinner;  // meaningful when predicted
  double predicted_confidence = 0.0;  // the standing prediction's published confidence; 0: none
  EventId forecast_event = -1;        // the event the standing forecast named (Forecast); -1: none
  bool hit = false;                   // it named the winner, and the winner was not created
  std::size_t edges_created = 0;
  std::size_t cross_edges_created = 0;
  std::size_t receptors_merged = 0;  // duplicates merged into another receptor at this event
};

// Cumulative counts of what the map removed, for the status.
struct MapCounters {
  std::uint64_t receptors_removed = 0;   // for any reason, merges and evictions included
  std::uint64_t edges_removed = 0;       // internal and cross, for any reason
  std::uint64_t evictions = 0;           // receptors and edges removed by a budget
  std::uint64_t merges = 0;              // receptors merged into another
  std::uint64_t consolidations = 0;      // events taken by an existing receptor below alpha_high
  std::uint64_t modalities_removed = 0;  // remote modalities replaced or evicted
  std::uint64_t splits = 0;              // chains split by their context (docs/design.md 3b)
};

// The complete learned state, for persistence.
struct MapState {
  struct ReceptorState {
    ReceptorId id = 0;
    EventId event = 0;
    double activity = 0.0;
    std::optional<Time> last;
    double warp = 1.0;
    std::uint64_t used = 0;
  };
  struct RemoteReceptorState {
    ReceptorId id = 0;
    double activity = 0.0;
    Time last = 0.0;
  };
  struct ModalityState {
    std::string name;
    std::uint64_t map_id = 0;                        // the remote map the receptor ids belong to
    bool present = true;                             // heard since it last left
    std::uint64_t heard = 0;                         // the map's use clock when last heard
    std::vector<RemoteReceptorState> receptors;      // sources of cross edges
    std::optional<RemoteReceptorState> most_active;  // R_lma since the last cross-edge creation
  };
  std::vector<ReceptorState> receptors;
  std::vector<InternalEdge> edges;
  std::vector<CrossEdge> cross_edges;  // modality: index into `modalities`
  std::vector<ModalityState> modalities;
  std::optional<ReceptorId> winner;
  std::optional<ReceptorId> last_created;
  std::vector<ReceptorId> previous_high;
  std::optional<Time> last_event_time;
  // A standing prediction carried past an event that did not fulfil it.
  std::optional<Prediction> carried;
  // Receptors that lost their last input while in the wave front; they go
  // once they leave it.
  std::vector<ReceptorId> orphans;
  // The winners of the last events, oldest first, at most context_depth + 1.
  std::vector<ReceptorId> history;
  // Every id below next_id was given out; none is given out again. 0 in a
  // state that predates it: then one above the largest id.
  ReceptorId next_id = 0;
  std::uint64_t clock = 0;  // the use clock; 0: the largest `used` seen
  MapCounters counters;
  // The calibration record, kCalibrationBins bins; empty in a state that
  // predates it (the record then starts afresh).
  std::vector<CalibrationBin> calibration;

  // Drops the waves, which hold only under the clock they were dated by:
  // every receptor's activity and time, the remote receptors and R_lma of
  // every modality, the wave front (winner, last_created, previous_high),
  // last_event_time and the carried prediction. The learned structure
  // (receptors, edges, modalities, history, calibration, counters) stays.
  void ClearWaves();
};

// The temporal map of one modality (paper 2-2, 3, 4): receptors and delay-line
// edges that learn the timing of events, recognise known sequences by waves
// of activity, fuse remote modalities through cross edges, and predict the
// next local receptor. Bounded: weak edges, receptors left without input,
// duplicates and, at a budget, the least recently used go (docs/design.md
// 3a). Pure: time is a parameter; no clocks, sockets or threads.
class TemporalMap {
 public:
  // Validates the options; throws OptionsError naming the parameter.
  TemporalMap(const MappingOptions& mapping, const FusionOptions& fusion);

  // Restores a state produced by ExportState. Throws std::invalid_argument if
  // the state is inconsistent (an edge naming a missing receptor, a duplicate
  // id, an id at or above next_id, a warp outside [tau_min, tau_max], ...).
  TemporalMap(const MappingOptions& mapping, const FusionOptions& fusion, const MapState& state);

  // Copies and moves everything; defined where the private slots are complete.
  TemporalMap(const TemporalMap& other);
  TemporalMap(TemporalMap&& other) noexcept;
  TemporalMap& operator=(const TemporalMap& other);
  TemporalMap& operator=(TemporalMap&& other) noexcept;
  ~TemporalMap();

  // Processes the local event `event` at time `t`: evaluation, acquisition
  // (E11), consolidation, adaptation (E12), cross-edge creation (E14),
  // removals and a new prediction (E15). Every receptor of the event is
  // evaluated against the state before the event, so an event may repeat.
  // `t` must not precede the previous local event; otherwise, or for a
  // non-finite `t`, throws std::invalid_argument and changes nothing.
  EventResult OnEvent(EventId event, Time t);

  // Records that receptor `receptor` of the remote modality `modality`,
  // whose map is `map_id`, reached `activity` at time `t` (already dated as
  // E16), then predicts again. A map_id other than the one known for the
  // modality means the peer started a new map: the old one's cross edges go
  // (a modality restored without a map id, 0, takes the first one heard).
  // Each counts at its date: one older than what is known of that receptor
  // leaves the receptor's activity and time as they are, and any one, late
  // (dated before the last local event) or not, competes for the most active
  // remote receptor, the source of the next cross edge.
  // Throws std::invalid_argument for an empty name, an activity outside
  // [0, 1] or a non-finite time, and changes nothing then.
  void OnRemoteActivation(std::string_view modality, std::uint64_t map_id, ReceptorId receptor,
                          double activity, Time t);

  // The remote modality left (Bye or timeout): its waves are dropped; its
  // cross edges stay, without input, until it is heard again.
  void OnModalityLeft(std::string_view modality);

  // The event will never come again (its cell was deleted): its receptors
  // go, and with them the receptors left without input.
  void RemoveEvent(EventId event);

  // The standing prediction of the next local receptor, if any.
  const std::optional<Prediction>& prediction() const { return prediction_; }
  // The standing forecast of the next local event (docs/design.md 3e): the
  // predicted receptor's event once the winner is practised, else the event
  // that the receptors of the winner's event, stimulated with it, support
  // most. It changes nothing in the map.
  const std::optional<EventId>& forecast() const { return forecast_; }

  // The receptor that won the last local event.
  std::optional<ReceptorId> winner() const;

  // The time of the last local event.
  std::optional<Time> last_event_time() const { return last_event_time_; }

  std::size_t receptor_count() const { return slot_of_.size(); }
  std::size_t internal_edge_count() const { return edges_.size(); }
  std::size_t cross_edge_count() const { return cross_.size(); }
  std::size_t modality_count() const;
  const MapCounters& counters() const { return counters_; }
  // The id the next new receptor gets.
  ReceptorId next_id() const { return next_id_; }

  // Inspection, mainly for tests.
  bool HasReceptor(ReceptorId id) const { return slot_of_.contains(id); }
  // Throws std::out_of_range for an unknown id or a free edge index.
  const Receptor& receptor(ReceptorId id) const;
  const InternalEdge& edge(EdgeIndex index) const;
  const CrossEdge& cross_edge(EdgeIndex index) const;
  // The internal edge from `source` to `target`, if present.
  const InternalEdge* FindEdge(ReceptorId source, ReceptorId target) const;
  // The ids of the receptors sensitive to `event` (empty when none).
  std::vector<ReceptorId> ReceptorsOf(EventId event) const;
  // The ids of every receptor, in no particular order.
  std::vector<ReceptorId> ReceptorIds() const;
  // Every live cross edge.
  std::vector<CrossEdge> CrossEdges() const;
  // Names of the remote modalities known now.
  std::vector<std::string> modality_names() const;
  // The cross-edge support gamma (19) that `target` gets at time `t`.
  double Gamma(ReceptorId target, Time t) const;
  // The activity receptor `id` would get if stimulated at time `t` (16)(18).
  double Evaluate(ReceptorId id, Time t) const;

  const MappingOptions& mapping_options() const { return mapping_; }
  const FusionOptions& fusion_options() const { return fusion_; }

  MapState ExportState() const;

 private:
  static constexpr std::uint32_t kNone = detail::kNoSlot;

  // The slots and work items, in mapping/map_internal.h.
  struct ReceptorSlot;
  struct EdgeSlot;
  struct CrossSlot;
  struct RemoteReceptor;
  struct MostActive;
  struct Modality;
  struct Evaluation;
  struct Evaluated;

  // Slots and lists.
  std::uint32_t SlotOf(ReceptorId id) const;
  std::uint32_t NewReceptor(EventId event);
  void TouchReceptor(std::uint32_t slot);
  void TouchEdge(std::uint32_t edge);
  void TouchCross(std::uint32_t cross);

  // Evaluation (16)-(19).
  Evaluation EvaluateSlot(std::uint32_t slot, Time t) const;
  double EdgeActivity(const EdgeSlot& e, Time t) const;
  double CrossActivity(const CrossSlot& e, Time t) const;
  double GammaSlot(std::uint32_t slot, Time t) const;

  // Learning.
  DelayLine NewLine(Duration delay) const;
  void AdaptLine(DelayLine& line, Duration warped_elapsed) const;
  static void CombineLine(DelayLine& kept, const DelayLine& other, double lambda_min);
  std::uint32_t AddEdge(std::uint32_t source, std::uint32_t target, Time t);
  std::uint32_t LinkEdge(std::uint32_t source, std::uint32_t target, DelayLine line);
  // The context split of docs/design.md 3b, before the event `event` is
  // evaluated; true when it split.
  bool SplitContext(EventId event, const std::optional<Prediction>& standing);
  // How many times the line was adapted, read from its learning rate (23).
  double Evidence(const DelayLine& line) const;
  // The published confidence of a prediction with this evidence share, and
  // the record of whether one came true (docs/design.md 3i).
  double Calibrated(double share) const;
  void RecordOutcome(double share, bool hit);
  // A context split needs the continuation adapted at least this often and
  // this share of the winner's output evidence (docs/design.md 3b).
  static constexpr double kSplitEvidence = 4.0;
  static constexpr double kSplitShare = 0.3;
  void MoveTarget(std::uint32_t edge, std::uint32_t target);
  void MoveSource(std::uint32_t edge, std::uint32_t source);
  // Either of the two: one end of internal edge `edge` (its slot `kSlot`, its
  // id `kId`, its list `kList` in the receptors) moved to receptor slot `to`.
  template <std::uint32_t EdgeSlot::*kSlot, ReceptorId InternalEdge::*kId,
            std::vector<EdgeIndex> Receptor::*kList>
  void MoveEnd(std::uint32_t edge, std::uint32_t to);
  // (24) on one line; true when it fell below edge_min_weight.
  bool Decay(DelayLine& line) const;
  void DecayInternal(std::uint32_t source);
  void Adapt(std::uint32_t winner, Time t, const Evaluation& evaluation);
  void UpdateWarp(std::uint32_t winner, const EdgeSlot& best, Duration elapsed, Duration delay);
  std::size_t CreateCrossEdges(std::uint32_t winner, Time t);
  std::optional<std::uint32_t> Consolidation(const std::vector<Evaluated>& evaluated,
                                             const std::vector<std::uint32_t>& sources,
                                             Time t) const;
  std::optional<std::uint32_t> Unknown(const std::vector<Evaluated>& evaluated,
                                       const std::vector<std::uint32_t>& sources) const;
  std::size_t MergeDuplicates(std::vector<Evaluated>& evaluated, Time t);
  void Merge(std::uint32_t kept, std::uint32_t gone);
  std::uint32_t FindEdgeSlot(std::uint32_t source, std::uint32_t target) const;
  // E15's prediction, then the forecast.
  void Predict();
  void PredictReceptor();
  // E15's candidate through one output edge of `source` (which has `last`).
  Prediction Candidate(const Receptor& source, EdgeIndex index) const;
  void Forecast();

  // Removal.
  bool InFront(std::uint32_t slot) const;
  // `strand` false: the edge goes by a budget, and a receptor it leaves
  // without input is not removed for that (it starts a chain, as a map's
  // first receptor does), so that evicting the least recently used receptor
  // does not take the more recent chain after it.
  void RemoveEdge(std::uint32_t edge, bool strand = true);
  void RemoveCross(std::uint32_t cross);
  void AddCrossIn(std::uint32_t cross);
  void RemoveReceptor(std::uint32_t slot, bool strand = true);
  void ForgetFront(std::uint32_t slot);
  void Maintain();
  void RemoveModality(std::uint32_t m);
  void EvictOldestModality();
  std::uint32_t ModalityFor(std::string_view name, std::uint64_t map_id);
  std::optional<std::uint32_t> FindModality(std::string_view name) const;

  MappingOptions mapping_;
  double log_c_lambda_ = 0.0;  // log(mapping_.c_lambda), for Evidence
  FusionOptions fusion_;
  detail::SlotPool<ReceptorSlot> receptors_;
  std::unordered_map<ReceptorId, std::uint32_t> slot_of_;
  std::unordered_map<EventId, std::vector<std::uint32_t>> by_event_;
  detail::SlotPool<EdgeSlot> edges_;
  detail::SlotPool<CrossSlot> cross_;
  std::vector<Modality> modalities_;
  ReceptorId next_id_ = 0;
  std::uint64_t clock_ = 0;
  MapCounters counters_;

  std::optional<std::uint32_t> winner_;        // slots
  std::optional<std::uint32_t> last_created_;  // R_new of E11(b)
  std::vector<std::uint32_t> previous_high_;   // at >= alpha_high at the last event
  std::optional<Time> last_event_time_;
  std::optional<Prediction> prediction_;
  std::optional<EventId> forecast_;
  // Forecast's scratch: the summed score per event.
  std::vector<std::pair<EventId, double>> support_;
  std::optional<Prediction> carried_;  // a prediction whose wave can still arrive
  std::vector<ReceptorId> history_;    // the last winners, oldest first
  std::array<CalibrationBin, kCalibrationBins> calibration_{};

  // Work lists of one call.
  std::vector<std::uint32_t> weak_edges_;  // decayed below edge_min_weight
  std::vector<std::uint32_t> weak_cross_;
  std::vector<std::uint32_t> orphans_;  // receptors that lost their last internal input
  std::vector<Evaluated> evaluated_;
  std::vector<std::pair<std::uint32_t, double>> cross_best_;    // per modality, in Adapt
  std::vector<std::uint32_t> waiting_;                          // orphans still in the front
  std::vector<std::pair<ReceptorId, ReceptorId>> merged_into_;  // gone, kept
  std::vector<std::uint32_t> split_path_;                       // in SplitContext
  std::vector<std::uint32_t> split_moved_;
};

}  // namespace ratem::mapping
