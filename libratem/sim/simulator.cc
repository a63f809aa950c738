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

}  // namespace

std::vector<ModalityReport> RunSimulation(const SimOptions& options, const EventStream& stream,
                                          const std::function<void(const TraceRow&)>& trace) {
  std::vector<std::unique_ptr<node::ModalityNode>> nodes;
  for (const std::string& name : stream.modalities) {
    node::NodeOptions o = options.node;
    o.name = name;
    nodes.push_back(std::make_unique<node::ModalityNode>(o));
  }
  std::priority_queue<Delivery, std::vector<Delivery>, Later> bus;
  std::uint64_t sequence = 0;
  const auto deliver_until = [&](Time t) {
    while (!bus.empty() && bus.top().at <= t) {
      const Delivery d = bus.top();
      bus.pop();
      for (std::uint32_t m = 0; m < nodes.size(); ++m) {
        if (m == d.from)
          continue;
        nodes[m]->OnRemoteActivation(stream.modalities[d.from], d.activation.receptor,
                                     d.activation.activity, d.activation.time);
      }
    }
  };
  for (const TimedEvent& e : stream.events) {
    deliver_until(e.t);
    const node::StepOutput out = nodes[e.modality]->OnEvent(e.event, e.t);
    if (nodes.size() > 1)
      bus.push({e.t + options.latency, sequence++, e.modality, out.activation});
    if (trace) {
      const mapping::EventResult& r = out.result;
      trace({e.t, e.modality, e.event, r.winner, r.activity, r.created, r.recognised, r.predicted,
             r.hit});
    }
  }
  std::vector<ModalityReport> reports;
  for (const auto& n : nodes) {
    reports.push_back({n->name(), n->status(), n->score().hit_rate()});
  }
  return reports;
}

}  // namespace ratem::sim
