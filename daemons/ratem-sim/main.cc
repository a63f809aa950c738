// ratem-sim: runs the paper's experiments, or an events file, through one
// ModalityNode per modality in virtual time, with an in-memory bus.

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "common/options_error.h"
#include "config/algorithm_config.h"
#include "config/schema.h"
#include "config/toml.h"
#include "sim/events_csv.h"
#include "sim/scenario.h"
#include "sim/simulator.h"

namespace {

using ratem::sim::ModalityReport;

// What the paper reports for its simulated experiments (section 5-1).
std::string PaperFigure(const std::string& scenario, const std::string& modality) {
  if (scenario == "random")
    return "about 10 %";
  if (scenario == "predictable")
    return "approaching 100 % quickly";
  if (scenario == "bifurcation")
    return modality == "A" ? "95 % (leading)" : "100 % (lagging)";
  return "";
}

std::string JsonEscape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buffer[8];
      std::snprintf(buffer, sizeof buffer, "\\u%04x", c);
      out += buffer;
    } else {
      out += c;
    }
  }
  return out;
}

void PrintJson(const std::vector<ModalityReport>& reports, const std::string& source,
               std::ostream& out) {
  out << "{\"source\":\"" << JsonEscape(source) << "\",\"modalities\":[";
  char buffer[64];
  for (std::size_t i = 0; i < reports.size(); ++i) {
    const ModalityReport& r = reports[i];
    const ratem::node::NodeStatus& s = r.status;
    std::snprintf(buffer, sizeof buffer, "%.6f", s.h);
    const std::string h = buffer;
    std::snprintf(buffer, sizeof buffer, "%.6f", r.hit_rate);
    out << (i ? "," : "") << "{\"name\":\"" << r.name << "\",\"events\":" << s.events
        << ",\"scored_events\":" << s.scored_events << ",\"predictions\":" << s.predictions
        << ",\"hits\":" << s.hits << ",\"hit_rate\":" << buffer << ",\"H\":" << h
        << ",\"recognised\":" << s.recognised << ",\"receptors\":" << s.receptors
        << ",\"internal_edges\":" << s.internal_edges << ",\"cross_edges\":" << s.cross_edges
        << "}";
  }
  out << "]}\n";
}

void PrintTable(const std::vector<ModalityReport>& reports, const std::string& source,
                const std::string& scenario, std::ostream& out) {
  out << "ratem-sim: " << source << "\n";
  char line[256];
  std::snprintf(line, sizeof line, "%-10s %7s %7s %7s %7s %9s %7s %10s %9s %6s  %s\n", "modality",
                "events", "scored", "predict", "hits", "hits/pred", "H", "recognised", "receptors",
                "cross", "paper");
  out << line;
  for (const ModalityReport& r : reports) {
    const ratem::node::NodeStatus& s = r.status;
    std::snprintf(
        line, sizeof line, "%-10s %7llu %7llu %7llu %7llu %9.4f %7.3f %10llu %9zu %6zu  %s\n",
        r.name.c_str(), static_cast<unsigned long long>(s.events),
        static_cast<unsigned long long>(s.scored_events),
        static_cast<unsigned long long>(s.predictions), static_cast<unsigned long long>(s.hits),
        r.hit_rate, s.h, static_cast<unsigned long long>(s.recognised), s.receptors, s.cross_edges,
        PaperFigure(scenario, r.name).c_str());
    out << line;
  }
}

}  // namespace

int main(int argc, char** argv) {
  ratem::sim::ScenarioOptions scenario;
  ratem::sim::SimOptions sim;
  std::string events_file;
  std::string config_file;
  std::string trace_file;
  bool json = false;

  ratem::config::Schema schema;
  ratem::config::BindClusteringOptions(schema, &sim.node.clustering);
  ratem::config::BindMappingOptions(schema, &sim.node.mapping, &sim.node.fusion);

  CLI::App app{
      "ratem-sim: the paper's simulated experiments, or an events file, in virtual time.\n"
      "Any config key may also be given as --section.key=value (it overrides --config)."};
  app.add_option("--scenario", scenario.scenario, "random | predictable | bifurcation")
      ->capture_default_str();
  app.add_option("--seed", scenario.seed, "seed of the scenario's random numbers")
      ->capture_default_str();
  app.add_option("--events", scenario.events, "events per modality")->capture_default_str();
  app.add_option("--interval", scenario.interval, "seconds between events")->capture_default_str();
  app.add_option("--jitter", scenario.jitter, "each interval varies by +- F * interval")
      ->capture_default_str();
  app.add_option("--lag", scenario.lag, "bifurcation: B sees the events F intervals later")
      ->capture_default_str();
  app.add_option("--perturb-from", scenario.perturb_from,
                 "event index from which --tempo, --superimposed, --missing apply")
      ->capture_default_str();
  app.add_option("--tempo", scenario.tempo, "factor on the intervals (0.8: 20 % faster)")
      ->capture_default_str();
  app.add_option("--tempo-ramp", scenario.tempo_ramp, "events over which --tempo is reached")
      ->capture_default_str();
  app.add_option("--superimposed", scenario.superimposed,
                 "fraction of extra unknown events between the events")
      ->capture_default_str();
  app.add_option("--missing", scenario.missing, "fraction of events left out")
      ->capture_default_str();
  app.add_option("--events-file", events_file, "CSV t,modality,event instead of a scenario");
  app.add_option("--config", config_file, "TOML file of [clustering], [mapping], [fusion]");
  app.add_option("--warmup", sim.node.warmup, "first N events of each modality not scored")
      ->capture_default_str();
  app.add_option("--window", sim.node.h_window, "events in the window of H")->capture_default_str();
  app.add_option("--latency", sim.latency, "seconds the bus takes to deliver an activation")
      ->capture_default_str();
  app.add_flag("--json", json, "print one JSON object instead of the table");
  app.add_option("--trace", trace_file, "write one CSV row per local event to this file");
  app.footer([&schema] {
    std::string text = "Config keys:\n";
    for (const auto& k : schema.Keys()) {
      text +=
          "  --" + k.key + " (" + k.type + ", default " + k.default_text + "): " + k.help + "\n";
    }
    return text;
  }());

  try {
    std::vector<std::string> args(argv + 1, argv + argc);
    // The file is read before the command-line overrides are applied.
    for (std::size_t i = 0; i < args.size(); ++i) {
      if (args[i] == "--config" && i + 1 < args.size())
        config_file = args[i + 1];
      if (args[i].rfind("--config=", 0) == 0)
        config_file = args[i].substr(9);
    }
    if (!config_file.empty())
      schema.Apply(ratem::config::LoadTomlFile(config_file));
    std::vector<std::string> rest = schema.ApplyOverrides(args);
    std::reverse(rest.begin(), rest.end());
    rest.push_back(argv[0]);
    std::reverse(rest.begin(), rest.end());
    std::vector<char*> cargs;
    for (std::string& a : rest)
      cargs.push_back(a.data());
    app.parse(static_cast<int>(cargs.size()), cargs.data());
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::cerr << "ratem-sim: " << e.what() << "\n";
    return 2;
  }

  try {
    ratem::sim::EventStream stream;
    std::string source;
    if (!events_file.empty()) {
      stream = ratem::sim::ReadEventsCsvFile(events_file);
      source = events_file;
      scenario.scenario.clear();
    } else {
      stream = ratem::sim::MakeScenario(scenario);
      source = "scenario " + scenario.scenario + ", seed " + std::to_string(scenario.seed);
    }
    std::ofstream trace_out;
    std::function<void(const ratem::sim::TraceRow&)> trace;
    if (!trace_file.empty()) {
      trace_out.open(trace_file);
      if (!trace_out)
        throw std::runtime_error(trace_file + ": cannot open for writing");
      trace_out << "t,modality,event,winner,activity,created,recognised,predicted,hit\n";
      trace_out.precision(10);
      trace = [&](const ratem::sim::TraceRow& r) {
        trace_out << r.t << ',' << stream.modalities[r.modality] << ',' << r.event << ','
                  << r.winner << ',' << r.activity << ',' << r.created << ',' << r.recognised << ','
                  << r.predicted << ',' << r.hit << '\n';
      };
    }
    std::vector<ModalityReport> reports;
    try {
      reports = ratem::sim::RunSimulation(sim, stream, trace);
    } catch (const ratem::OptionsError& e) {
      throw std::runtime_error((config_file.empty() ? "" : config_file + ": ") + e.what());
    }
    if (trace_out.is_open()) {
      trace_out.flush();
      if (!trace_out)
        throw std::runtime_error(trace_file + ": write failed");
    }
    if (json) {
      PrintJson(reports, source, std::cout);
    } else {
      PrintTable(reports, source, scenario.scenario, std::cout);
    }
  } catch (const std::exception& e) {
    std::cerr << "ratem-sim: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
