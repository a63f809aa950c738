#include "node/modality_node.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include "common/options_error.h"

namespace ratem::node {
namespace {
constexpr Time kInf = std::numeric_limits<Time>::infinity();
}  // namespace

void Validate(const NodeOptions& options) {
  Require(IsValidModalityName(options.name), "node.name",
          "must be 1 to 32 characters of [A-Za-z0-9_.-]", "'" + options.name + "'");
  Require(options.h_window >= 1, "node.h_window", "must be >= 1 event", options.h_window);
  clustering::Validate(options.clustering);
  mapping::Validate(options.mapping, options.fusion);
}

namespace {
const NodeOptions& Validated(const NodeOptions& options) {
  Validate(options);
  return options;
}
}  // namespace

double NodeStatus::coverage() const {
  return scored_events == 0 ? 0.0
                            : static_cast<double>(predictions) / static_cast<double>(scored_events);
}

double NodeStatus::event_accuracy() const {
  return scored_events == 0 ? 0.0
                            : static_cast<double>(event_hits) / static_cast<double>(scored_events);
}

double NodeStatus::hit_rate() const {
  return predictions == 0 ? 0.0 : static_cast<double>(hits) / static_cast<double>(predictions);
}

ModalityNode::ModalityNode(const NodeOptions& options, std::uint64_t map_id)
    : options_(Validated(options)),
      front_end_(options_.clustering),
      clustering_(options_.clustering),
      map_(options_.mapping, options_.fusion),
      score_(options_.h_window, options_.warmup),
      map_id_(map_id) {}

ModalityNode::ModalityNode(const NodeOptions& options,
                           const clustering::ClusteringState& clustering,
                           const mapping::MapState& map, std::uint64_t map_id)
    : options_(Validated(options)),
      front_end_(options_.clustering),
      clustering_(options_.clustering, clustering),
      map_(options_.mapping, options_.fusion, map),
      score_(options_.h_window, options_.warmup),
      map_id_(map_id) {}

std::optional<scan::Geometry> ModalityNode::ConfiguredGeometry() const {
  const clustering::ClusteringOptions& c = options_.clustering;
  if (!clustering::HasGeometry(c))
    return std::nullopt;
  constexpr double kDeg = std::numbers::pi / 180.0;
  return scan::Geometry{c.scan_first_angle_deg * kDeg, c.scan_increment_deg * kDeg,
                        c.scan_max_range_m};
}

SampleOutput ModalityNode::OnSample(const Eigen::VectorXd& sample, Time t,
                                    const std::optional<scan::Geometry>& geometry) {
  if (!IsValidTime(t))
    throw std::invalid_argument("sample time is not finite or beyond 1e12 s");
  const auto last = map_.last_event_time();
  if (last && t < *last)
    throw std::invalid_argument("sample time precedes the last event");
  if (!calibration_t_.empty() && t < calibration_t_.back())
    throw std::invalid_argument("sample time precedes the last sample");
  const clustering::Features features = options_.clustering.features;
  const bool scans =
      features == clustering::Features::kScanMatch || features == clustering::Features::kForeground;
  std::optional<scan::Geometry> beams = geometry;
  if (scans) {
    const std::optional<scan::Geometry> configured = ConfiguredGeometry();
    if (beams && configured && !scan::SameGeometry(*beams, *configured)) {
      throw std::invalid_argument("the sample's beam geometry (" + scan::Describe(*beams) +
                                  ") differs from clustering.scan_* (" +
                                  scan::Describe(*configured) + ")");
    }
    // The configured geometry, when both say the same: one value for the network.
    if (configured)
      beams = configured;
    if (!beams) {
      throw std::invalid_argument(
          std::string("clustering.features = ") + clustering::FeaturesName(features) +
          " needs the beam geometry: send it with each sample or set "
          "clustering.scan_first_angle_deg, scan_increment_deg and scan_max_range_m");
    }
    if (const auto problem = scan::GeometryProblem(*beams, static_cast<std::size_t>(sample.size())))
      throw std::invalid_argument("beam geometry: " + *problem);
  }
  front_end_.Apply(sample, beams ? &*beams : nullptr, &features_);
  clustering::Observation observation = clustering_.Observe(features_, beams ? &*beams : nullptr);
  ++samples_;
  return Conclude(observation, t);
}

SampleOutput ModalityNode::FinishCalibration() {
  if (calibration_t_.empty()) {
    SampleOutput out;
    out.calibrating = !clustering_.precision().has_value();
    return out;
  }
  const Time t = calibration_t_.back();
  clustering::Observation observation = clustering_.FinishCalibration();
  if (observation.calibrating) {
    // All alike: the clustering kept only the last; so do the times.
    KeepCalibrationTimes();
    SampleOutput out;
    out.calibrating = true;
    return out;
  }
  return Conclude(observation, t);
}

void ModalityNode::KeepCalibrationTimes() {
  const std::size_t kept = clustering_.calibrating_samples();
  calibration_t_.erase(calibration_t_.begin(),
                       calibration_t_.end() - static_cast<std::ptrdiff_t>(kept));
}

SampleOutput ModalityNode::Conclude(clustering::Observation& observation, Time t) {
  SampleOutput out;
  out.calibrating = observation.calibrating;
  out.precision_chosen = observation.precision_chosen;
  if (observation.calibrating) {
    // The times of the samples the clustering keeps: the last ones (a
    // standing stream starts again from its last sample).
    calibration_t_.push_back(t);
    KeepCalibrationTimes();
    return out;
  }
  if (observation.precision_chosen) {
    for (std::size_t i = 0; i < observation.replayed.size(); ++i) {
      const clustering::Observation::Replayed& r = observation.replayed[i];
      for (const clustering::CellId cell : r.deleted_ids)
        map_.RemoveEvent(static_cast<mapping::EventId>(cell));
      // A discrete event (OnEvent) that came while p was being chosen is
      // later than these samples: they are dated no earlier than it.
      const Time at = std::max(calibration_t_.at(i), map_.last_event_time().value_or(-kInf));
      if (r.event) {
        out.replayed.emplace_back(i, OnEvent(static_cast<mapping::EventId>(*r.event), at));
        out.replayed.back().second.alignment = r.alignment;
      }
    }
    calibration_t_ = {};
  }
  // Receptors of deleted cells go with them (their events never come again).
  for (const clustering::CellId cell : observation.deleted_ids)
    map_.RemoveEvent(static_cast<mapping::EventId>(cell));
  if (observation.event) {
    out.step = OnEvent(static_cast<mapping::EventId>(*observation.event), t);
    out.step->alignment = observation.alignment;
  }
  return out;
}

StepOutput ModalityNode::OnEvent(mapping::EventId event, Time t) {
  if (event < 0)
    throw std::invalid_argument("event ids are non-negative");
  StepOutput out;
  out.result = map_.OnEvent(event, t);
  const std::uint64_t scored = score_.scored_events();
  score_.Record(out.result.predicted, out.result.hit, out.result.recognised,
                out.result.forecast_event == event);
  if (out.result.predicted && score_.scored_events() > scored) {
    SourceCount& c = by_source_[static_cast<std::size_t>(out.result.predicted_source)];
    ++c.predictions;
    c.hits += out.result.hit ? 1 : 0;
  }
  recognised_now_ = out.result.recognised;
  out.activation = Activation{out.result.winner, out.result.activity, t, map_id_};
  out.prediction = map_.prediction();
  out.forecast = map_.forecast();
  return out;
}

void ModalityNode::OnRemoteActivation(std::string_view modality, std::uint64_t map_id,
                                      mapping::ReceptorId receptor, double activity, Time t) {
  if (modality == options_.name) {
    throw std::invalid_argument("an activation from this node's own modality");
  }
  map_.OnRemoteActivation(modality, map_id, receptor, activity, t);
  ++remote_activations_;
}

void ModalityNode::OnPeerLeft(std::string_view modality) {
  map_.OnModalityLeft(modality);
}

double ModalityNode::h() const {
  return score_.windowed_h();
}

NodeStatus ModalityNode::status() const {
  NodeStatus s;
  s.samples = samples_;
  s.events = score_.events();
  s.remote_activations = remote_activations_;
  s.cells = clustering_.cell_count();
  s.cell_edges = clustering_.edge_count();
  s.precision = clustering_.precision().value_or(0.0);
  s.receptors = map_.receptor_count();
  s.internal_edges = map_.internal_edge_count();
  s.cross_edges = map_.cross_edge_count();
  s.h = score_.windowed_h();
  s.predictions = score_.predictions();
  s.hits = score_.hits();
  s.event_hits = score_.event_hits();
  s.by_source = by_source_;
  s.remote_modalities = map_.modality_count();
  s.map = map_.counters();
  s.cells_removed = clustering_.removed_count();
  s.cells_evicted = clustering_.evicted_count();
  if (const clustering::PlaceClustering* p = clustering_.places()) {
    s.match_inliers = p->min_inliers().value_or(0.0);
    s.cached_keyframes = p->cached_keyframes();
    s.places = p->counters();
  }
  s.recognised = score_.recognised();
  s.scored_events = score_.scored_events();
  s.recognised_now = recognised_now_;
  return s;
}

}  // namespace ratem::node
