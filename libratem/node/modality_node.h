#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "clustering/clusterer.h"
#include "clustering/front_end.h"
#include "common/names.h"
#include "common/time.h"
#include "mapping/temporal_map.h"
#include "metrics/prediction_score.h"
#include "scan/geometry.h"

namespace ratem::node {

// Everything one modality needs: its name and the options of its components.
struct NodeOptions {
  std::string name;                          // node.name: [A-Za-z0-9_.-], 1..32 characters
  clustering::ClusteringOptions clustering;  // [clustering]
  mapping::MappingOptions mapping;           // [mapping]
  mapping::FusionOptions fusion;             // [fusion]
  std::size_t h_window = 100;                // node.h_window: local events in the window of H
  std::size_t warmup = 0;                    // node.warmup: first local events not scored
};

// Validates the name and window, then every component's options; throws
// OptionsError naming the parameter.
void Validate(const NodeOptions& options);

using ratem::IsValidModalityName;

// An activation to broadcast to the other modalities.
struct Activation {
  mapping::ReceptorId receptor = 0;
  double activity = 0.0;
  Time time = 0.0;
  std::uint64_t map_id = 0;  // the node's map: receptor ids mean something only within it
};

// What a local event produced.
struct StepOutput {
  mapping::EventResult result;
  Activation activation;
  std::optional<mapping::Prediction> prediction;  // the new standing prediction
  std::optional<mapping::EventId> forecast;       // the new standing forecast of the next event
  // scan_match: the sample's offset to the winning cell's keyframe and the
  // match's quality (clustering::Alignment).
  std::optional<clustering::Alignment> alignment;
};

// What one raw sample did.
struct SampleOutput {
  std::optional<StepOutput> step;  // when the closest cell changed: the event's step
  bool calibrating = false;        // clustering.precision = "auto" is still choosing p
  bool precision_chosen = false;   // p was chosen at this sample (clustering.precision())
  // With precision_chosen: the steps of the calibration samples before this
  // one, in order, each with the index of its sample among them (0 = the
  // first sample the node saw) and dated by that sample's time (or by the
  // last discrete event's, if OnEvent came in between and is later).
  std::vector<std::pair<std::size_t, StepOutput>> replayed;
};

// Scored predictions of one source (mapping::PredictionSource), and of those
// the hits.
struct SourceCount {
  std::uint64_t predictions = 0;
  std::uint64_t hits = 0;
};

// The figures a status reply or a report shows.
struct NodeStatus {
  std::uint64_t samples = 0;
  std::uint64_t events = 0;
  std::uint64_t remote_activations = 0;
  std::size_t cells = 0;
  std::size_t cell_edges = 0;
  double precision = 0.0;  // the clustering's p; 0 while clustering.precision = "auto" chooses it
  std::size_t receptors = 0;
  std::size_t internal_edges = 0;
  std::size_t cross_edges = 0;
  double h = 0.0;  // windowed H
  std::uint64_t predictions = 0;
  std::uint64_t hits = 0;
  std::uint64_t event_hits = 0;  // scored events whose standing forecast named the event
  // predictions and hits split by where each prediction came from, indexed
  // by mapping::PredictionSource; they sum to predictions and hits.
  std::array<SourceCount, mapping::kPredictionSources> by_source{};
  std::uint64_t recognised = 0;
  std::uint64_t scored_events = 0;
  bool recognised_now = false;
  std::size_t remote_modalities = 0;
  mapping::MapCounters map;         // what the map removed
  std::uint64_t cells_removed = 0;  // by (13), (14) or the budget
  std::uint64_t cells_evicted = 0;  // by the budget
  // scan_match: the inlier floor in use (0 while "auto" chooses it), the
  // keyframes whose search structures are cached, and what the matches did.
  double match_inliers = 0.0;
  std::size_t cached_keyframes = 0;
  std::optional<clustering::PlaceCounters> places;
  double coverage() const;        // predictions / scored events
  double event_accuracy() const;  // event hits / scored events
  double hit_rate() const;        // hits / predictions
};

// One modality: sensor clustering (2-1) feeding the temporal map (2-2, 3, 4),
// with its prediction score. Pure: time is a parameter.
class ModalityNode {
 public:
  // Validates the options; throws OptionsError. `map_id` names the map this
  // node starts; peers key their cross edges from it by it.
  explicit ModalityNode(const NodeOptions& options, std::uint64_t map_id = 0);

  // Continues from a saved state, the map named `map_id`. Throws
  // OptionsError for invalid options and std::invalid_argument for an
  // inconsistent state.
  ModalityNode(const NodeOptions& options, const clustering::ClusteringState& clustering,
               const mapping::MapState& map, std::uint64_t map_id);

  // A raw sample at time t, through the front end (clustering.features) into
  // the clustering. When the closest cell changes, its id is the event
  // passed to the map and the step is returned. `geometry` is the beam
  // geometry the sample carries, if any; scan_match and foreground need one,
  // from the sample or from the clustering.scan_* keys (Geometry()). Throws
  // std::invalid_argument for a sample of the wrong dimension or with a
  // non-finite value, a missing geometry or one that differs from the
  // configured one or does not fit the sample, or a time before the last
  // event (or, while "auto" calibrates, before the last sample); nothing
  // changes then. The samples that calibrate make their events when it is
  // done (SampleOutput::replayed).
  SampleOutput OnSample(const Eigen::VectorXd& sample, Time t,
                        const std::optional<scan::Geometry>& geometry = std::nullopt);

  // The beam geometry of the clustering.scan_* keys, if they are set.
  std::optional<scan::Geometry> ConfiguredGeometry() const;

  // The end of a finite stream (a log) while clustering.precision = "auto"
  // still chooses p: chooses it from the samples kept so far and makes their
  // events, dated as they came, as OnSample does at the auto_samples-th
  // (SensorClustering::FinishCalibration); the step, if any, is that of the
  // last kept sample. Returns calibrating, and changes nothing, while p cannot
  // be chosen yet (fewer than 2 samples, or all equal); returns nothing to do
  // once p is chosen.
  SampleOutput FinishCalibration();

  // A discrete event at time t, straight into the map. Throws
  // std::invalid_argument for a negative event or a time before the last event.
  StepOutput OnEvent(mapping::EventId event, Time t);

  // An activation of receptor `receptor` of modality `modality`, whose map
  // is `map_id`, dated `t`. Throws std::invalid_argument for this node's own
  // name or bad values.
  void OnRemoteActivation(std::string_view modality, std::uint64_t map_id,
                          mapping::ReceptorId receptor, double activity, Time t);

  // The remote modality left (Bye or timeout); see TemporalMap::OnModalityLeft.
  void OnPeerLeft(std::string_view modality);

  NodeStatus status() const;
  // H over the last h_window local events (status().h, without the counts).
  double h() const;
  // Samples held while clustering.precision = "auto" chooses p (0 after).
  std::size_t calibrating_samples() const { return calibration_t_.size(); }
  const NodeOptions& options() const { return options_; }
  const std::string& name() const { return options_.name; }
  std::uint64_t map_id() const { return map_id_; }
  const mapping::TemporalMap& map() const { return map_; }
  const clustering::Clusterer& clustering() const { return clustering_; }
  const metrics::PredictionScore& score() const { return score_; }

 private:
  // What a clustering observation at time t does to the map: the replayed
  // calibration samples' events, the deleted cells, the event.
  SampleOutput Conclude(clustering::Observation& observation, Time t);
  // Keeps the times of the samples the clustering still keeps: the last ones.
  void KeepCalibrationTimes();

  NodeOptions options_;
  clustering::FrontEnd front_end_;
  Eigen::VectorXd features_;         // the front end's output for the current sample
  std::vector<Time> calibration_t_;  // times of the samples that choose p
  clustering::Clusterer clustering_;
  mapping::TemporalMap map_;
  metrics::PredictionScore score_;
  std::uint64_t samples_ = 0;
  std::uint64_t remote_activations_ = 0;
  std::uint64_t map_id_ = 0;
  bool recognised_now_ = false;
  std::array<SourceCount, mapping::kPredictionSources> by_source_{};
};

}  // namespace ratem::node
