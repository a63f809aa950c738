#include "sim/simulator.h"

#include <memory>
#include <queue>

namespace ratem::sim {
namespace {

// An activation in flight on the in-memory bus.
struct Delivery {
  Time at = 0.0;
  std::uint64_t sequence = 0;
  std::uint32_t from = 0;
  node::Activation activation;
};

struct Later {
  bool operator()(const Delivery& a, const Delivery& b) const {
    return a.at != b.at ? a.at > b.at : a.sequence > b.sequence;
  }
};

// The nodes of a run and the in-memory bus between them.
class Bus {
 public:
  Bus(const SimOptions& options, const std::vector<std::string>& modalities)
      : latency_(options.latency), modalities_(modalities) {
    for (const std::string& name : modalities) {
      node::NodeOptions o = options.node;
      o.name = name;
      o.clustering = options.ClusteringOf(name);
      o.warmup = options.WarmupOf(name);
      nodes_.push_back(std::make_unique<node::ModalityNode>(o));
    }
  }

  // Delivers every activation due by `t` to the other modalities.
  void DeliverUntil(Time t) {
    while (!queue_.empty() && queue_.top().at <= t) {
      const Delivery d = queue_.top();
      queue_.pop();
      for (std::uint32_t m = 0; m < nodes_.size(); ++m) {
        if (m == d.from)
          continue;
        nodes_[m]->OnRemoteActivation(modalities_[d.from], d.activation.map_id,
                                      d.activation.receptor, d.activation.activity,
                                      d.activation.time);
      }
    }
  }

  // Puts a local activation of modality `from` on the bus.
  void Send(std::uint32_t from, const node::Activation& a) {
    if (nodes_.size() > 1)
      queue_.push({a.time + latency_, sequence_++, from, a});
  }

  node::ModalityNode& node(std::uint32_t m) { return *nodes_[m]; }

  std::vector<ModalityReport> Reports() const {
    std::vector<ModalityReport> reports;
    for (const auto& n : nodes_)
      reports.push_back({n->name(), n->status(), n->score().hit_rate()});
    return reports;
  }

 private:
  Duration latency_;
  const std::vector<std::string>& modalities_;
  std::vector<std::unique_ptr<node::ModalityNode>> nodes_;
  std::priority_queue<Delivery, std::vector<Delivery>, Later> queue_;
  std::uint64_t sequence_ = 0;
};

TraceRow Row(Time t, std::uint32_t modality, const mapping::EventResult& r) {
  return {t,
          modality,
          r.event,
          r.winner,
          r.activity,
          r.created,
          r.recognised,
          r.predicted,
          r.hit,
          r.predicted_event,
          r.consolidated,
          r.forecast_event,
          r.predicted_source,
          r.predicted_confidence};
}

}  // namespace

std::vector<ModalityReport> RunSimulation(const SimOptions& options, const EventStream& stream,
                                          const std::function<void(const TraceRow&)>& trace) {
  Bus bus(options, stream.modalities);
  for (const TimedEvent& e : stream.events) {
    bus.DeliverUntil(e.t);
    const node::StepOutput out = bus.node(e.modality).OnEvent(e.event, e.t);
    bus.Send(e.modality, out.activation);
    if (trace)
      trace(Row(e.t, e.modality, out.result));
  }
  return bus.Reports();
}

namespace {
// Sends what one sample of modality m (stream.samples[i]) made, and traces it:
// first the events of the calibration samples `pending` (cleared when p was
// chosen at it), then its own.
void Emit(Bus& bus, const SampleStream& stream, std::uint32_t m, const node::SampleOutput& out,
          std::vector<std::size_t>& pending, std::size_t i,
          const std::function<void(const SampleTraceRow&)>& trace) {
  for (const auto& [k, step] : out.replayed) {
    const TimedSample& c = stream.samples[pending.at(k)];
    bus.Send(m, step.activation);
    if (trace)
      trace({Row(c.t, m, step.result), pending[k], c.pose, c.in_external_range, step.alignment});
  }
  if (out.precision_chosen)
    pending = {};
  if (!out.step)
    return;
  const TimedSample& s = stream.samples[i];
  bus.Send(m, out.step->activation);
  if (trace)
    trace({Row(s.t, m, out.step->result), i, s.pose, s.in_external_range, out.step->alignment});
}
}  // namespace

std::vector<ModalityReport> RunSampleSimulation(
    const SimOptions& options, const SampleStream& stream,
    const std::function<void(const SampleTraceRow&)>& trace) {
  Bus bus(options, stream.modalities);
  // Per modality, the samples that choose its precision ("auto"): their
  // events come when it is chosen.
  std::vector<std::vector<std::size_t>> calibrating(stream.modalities.size());
  std::vector<std::optional<scan::Geometry>> geometry(stream.modalities.size());
  for (std::uint32_t m = 0; m < stream.modalities.size(); ++m) {
    const auto g = stream.geometry.find(stream.modalities[m]);
    if (g != stream.geometry.end())
      geometry[m] = g->second;
  }
  for (std::size_t i = 0; i < stream.samples.size(); ++i) {
    const TimedSample& s = stream.samples[i];
    bus.DeliverUntil(s.t);
    node::SampleOutput out;
    try {
      out = bus.node(s.modality).OnSample(s.values, s.t, geometry[s.modality]);
    } catch (const std::invalid_argument&) {
      continue;
    }
    std::vector<std::size_t>& pending = calibrating[s.modality];
    if (out.calibrating) {
      // The samples the node keeps: the last ones (a stream that stood still
      // starts its calibration again).
      pending.push_back(i);
      const std::size_t kept = bus.node(s.modality).calibrating_samples();
      pending.erase(pending.begin(), pending.end() - static_cast<std::ptrdiff_t>(kept));
      continue;
    }
    Emit(bus, stream, s.modality, out, pending, i, trace);
  }
  // A log shorter than a modality's auto_samples: p is chosen from what came.
  for (std::uint32_t m = 0; m < stream.modalities.size(); ++m) {
    std::vector<std::size_t>& pending = calibrating[m];
    if (pending.empty())
      continue;
    const std::size_t last = pending.back();
    const node::SampleOutput out = bus.node(m).FinishCalibration();
    if (!out.calibrating)
      Emit(bus, stream, m, out, pending, last, trace);
  }
  return bus.Reports();
}

}  // namespace ratem::sim
