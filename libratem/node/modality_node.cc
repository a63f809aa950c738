#include "node/modality_node.h"

#include <cmath>
#include <stdexcept>

#include "common/options_error.h"

namespace ratem::node {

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

ModalityNode::ModalityNode(const NodeOptions& options)
    : options_(Validated(options)),
      clustering_(options_.clustering),
      map_(options_.mapping, options_.fusion),
      score_(options_.h_window, options_.warmup) {}

ModalityNode::ModalityNode(const NodeOptions& options,
                           const clustering::ClusteringState& clustering,
                           const mapping::MapState& map)
    : options_(Validated(options)),
      clustering_(options_.clustering, clustering),
      map_(options_.mapping, options_.fusion, map),
      score_(options_.h_window, options_.warmup) {}

std::optional<StepOutput> ModalityNode::OnSample(const Eigen::VectorXd& sample, Time t) {
  if (!std::isfinite(t))
    throw std::invalid_argument("sample time is not finite");
  const auto last = map_.last_event_time();
  if (last && t < *last)
    throw std::invalid_argument("sample time precedes the last event");
  const clustering::Observation observation = clustering_.Observe(sample);
  ++samples_;
  if (!observation.event)
    return std::nullopt;
  return OnEvent(static_cast<mapping::EventId>(*observation.event), t);
}

StepOutput ModalityNode::OnEvent(mapping::EventId event, Time t) {
  if (event < 0)
    throw std::invalid_argument("event ids are non-negative");
  StepOutput out;
  out.result = map_.OnEvent(event, t);
  score_.Record(out.result.predicted, out.result.hit, out.result.recognised);
  recognised_now_ = out.result.recognised;
  out.activation = Activation{out.result.winner, out.result.activity, t};
  out.prediction = map_.prediction();
  return out;
}

void ModalityNode::OnRemoteActivation(std::string_view modality, mapping::ReceptorId receptor,
                                      double activity, Time t) {
  if (modality == options_.name) {
    throw std::invalid_argument("an activation from this node's own modality");
  }
  map_.OnRemoteActivation(modality, receptor, activity, t);
  ++remote_activations_;
}

NodeStatus ModalityNode::status() const {
  NodeStatus s;
  s.samples = samples_;
  s.events = score_.events();
  s.remote_activations = remote_activations_;
  s.cells = clustering_.cell_count();
  s.cell_edges = clustering_.edge_count();
  s.receptors = map_.receptor_count();
  s.internal_edges = map_.internal_edge_count();
  s.cross_edges = map_.cross_edge_count();
  s.h = score_.windowed_h();
  s.predictions = score_.predictions();
  s.hits = score_.hits();
  s.recognised = score_.recognised();
  s.scored_events = score_.scored_events();
  s.recognised_now = recognised_now_;
  return s;
}

}  // namespace ratem::node
