// ratem-sim: runs the paper's experiments, or an events file, through one
// ModalityNode per modality in virtual time, with an in-memory bus.

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "cli_checks.h"
#include "common/options_error.h"
#include "config/algorithm_config.h"
#include "config/command_line.h"
#include "config/schema.h"
#include "io/carmen.h"
#include "io/csv.h"
#include "io/events_csv.h"
#include "io/samples_csv.h"
#include "sim/scenario_config.h"
#ifdef RATEM_HAVE_ROS
#include "io/rosbag_scans.h"
#endif
#include "json_line.h"
#include "sim/sample_run.h"
#include "sim/scenario.h"
#include "sim/simulator.h"
#include "tool_main.h"

namespace {

using ratem::sim::ModalityReport;
using ratem::tools::JsonObject;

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

// The fields every JSON report shares: coverage and event accuracy over the
// scored events beside hits/predictions, and what the map and the clustering
// removed. `event_hits` and `event_accuracy` are given: the sample path takes
// them from its own evaluation (SampleModalityReport).
void AddCommonJson(const ratem::node::NodeStatus& s, double hit_rate, std::uint64_t event_hits,
                   double event_accuracy, JsonObject& m) {
  m["scored_events"] = s.scored_events;
  m["predictions"] = s.predictions;
  m["hits"] = s.hits;
  m["hit_rate"] = hit_rate;
  m["event_hits"] = event_hits;
  m["coverage"] = s.coverage();
  m["event_accuracy"] = event_accuracy;
  m["H"] = s.h;
  m["recognised"] = s.recognised;
  m["cells"] = s.cells;
  m["precision"] = s.precision;
  m["cells_removed"] = s.cells_removed;
  m["cells_evicted"] = s.cells_evicted;
  m["receptors"] = s.receptors;
  m["internal_edges"] = s.internal_edges;
  m["cross_edges"] = s.cross_edges;
  m["receptors_removed"] = s.map.receptors_removed;
  m["edges_removed"] = s.map.edges_removed;
  m["evictions"] = s.map.evictions;
  m["merges"] = s.map.merges;
  JsonObject& by_source = m["by_source"] = JsonObject::object();
  for (std::size_t i = 0; i < s.by_source.size(); ++i) {
    const auto name =
        ratem::mapping::PredictionSourceName(static_cast<ratem::mapping::PredictionSource>(i));
    by_source[std::string(name)] = {{"predictions", s.by_source[i].predictions},
                                    {"hits", s.by_source[i].hits}};
  }
}

void PrintJson(const std::vector<ModalityReport>& reports, const std::string& source,
               std::ostream& out) {
  JsonObject j;
  j["source"] = source;
  JsonObject& modalities = j["modalities"] = JsonObject::array();
  for (const ModalityReport& r : reports) {
    const ratem::node::NodeStatus& s = r.status;
    JsonObject m;
    m["name"] = r.name;
    m["events"] = s.events;
    AddCommonJson(s, r.hit_rate, s.event_hits, s.event_accuracy(), m);
    modalities.push_back(std::move(m));
  }
  out << ratem::tools::JsonLine(j) << "\n";
}

void PrintTable(const std::vector<ModalityReport>& reports, const std::string& source,
                const std::string& scenario, std::ostream& out) {
  out << "ratem-sim: " << source << "\n";
  char line[320];
  std::snprintf(line, sizeof line, "%-10s %7s %7s %7s %7s %9s %8s %9s %7s %10s %9s %6s  %s\n",
                "modality", "events", "scored", "predict", "hits", "hits/pred", "coverage",
                "event-acc", "H", "recognised", "receptors", "cross", "paper");
  out << line;
  for (const ModalityReport& r : reports) {
    const ratem::node::NodeStatus& s = r.status;
    std::snprintf(line, sizeof line,
                  "%-10s %7llu %7llu %7llu %7llu %9.4f %8.4f %9.4f %7.3f %10llu %9zu %6zu  %s\n",
                  r.name.c_str(), static_cast<unsigned long long>(s.events),
                  static_cast<unsigned long long>(s.scored_events),
                  static_cast<unsigned long long>(s.predictions),
                  static_cast<unsigned long long>(s.hits), r.hit_rate, s.coverage(),
                  s.event_accuracy(), s.h, static_cast<unsigned long long>(s.recognised),
                  s.receptors, s.cross_edges, PaperFigure(scenario, r.name).c_str());
    out << line;
  }
  out << "coverage: predictions / scored events; event-acc: scored events whose forecast "
         "named the right next event / scored events\n";
}

// Attaches the poses of a ratem-world poses file (t,modality,x,y,theta[,in_external_range],
// one row per sample, in the same order) to `samples`. Throws naming file:line.
void AttachPoses(const std::string& path, ratem::SampleStream& samples) {
  const ratem::io::CsvTable table = ratem::io::ReadCsv(path);
  const std::size_t modality = table.Column("modality");
  const std::size_t x = table.Column("x");
  const std::size_t y = table.Column("y");
  const std::size_t theta = table.Column("theta");
  const auto in_range = std::find(table.header.begin(), table.header.end(), "in_external_range");
  if (table.rows.size() != samples.samples.size()) {
    throw std::runtime_error(path + ": " + std::to_string(table.rows.size()) + " poses for " +
                             std::to_string(samples.samples.size()) + " samples");
  }
  for (std::size_t i = 0; i < table.rows.size(); ++i) {
    const ratem::io::CsvTable::Row& row = table.rows[i];
    ratem::TimedSample& s = samples.samples[i];
    if (modality >= row.fields.size() || row.fields[modality] != samples.modalities[s.modality]) {
      throw std::runtime_error(path + ":" + std::to_string(row.line) + ": the pose of sample " +
                               std::to_string(i + 1) + " is not of its modality '" +
                               samples.modalities[s.modality] + "'");
    }
    s.pose = ratem::Pose{table.Number(row, x), table.Number(row, y), table.Number(row, theta)};
    const auto c = static_cast<std::size_t>(in_range - table.header.begin());
    s.in_external_range =
        in_range != table.header.end() && c < row.fields.size() && row.fields[c] == "1";
  }
}

// The share of hits among `predictions`, or "-" with none.
std::string Rate(std::uint64_t hits, std::uint64_t predictions) {
  if (predictions == 0)
    return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.4f", static_cast<double>(hits) / static_cast<double>(predictions));
  return b;
}

// The columns of a trace row (scripts/plot-trace.sh reads them by name).
constexpr const char* kTraceHeader =
    "t,modality,event,winner,activity,created,recognised,consolidated,predicted,hit,predicted_"
    "event,forecast_event,prediction_source,confidence";

void WriteTraceRow(std::ostream& out, const ratem::sim::TraceRow& r,
                   const std::vector<std::string>& modalities) {
  out << r.t << ',' << modalities[r.modality] << ',' << r.event << ',' << r.winner << ','
      << r.activity << ',' << r.created << ',' << r.recognised << ',' << r.consolidated << ','
      << r.predicted << ',' << r.hit << ',' << r.predicted_event << ',' << r.forecast_event << ','
      << (r.predicted ? ratem::mapping::PredictionSourceName(r.predicted_source) : "none") << ','
      << r.confidence;
}

// Opens a trace file and writes its CSV header; throws naming the file.
std::ofstream OpenTrace(const std::string& path, const std::string& header) {
  std::ofstream out(path);
  if (!out)
    throw std::runtime_error(path + ": cannot open for writing");
  out << header << '\n';
  out.precision(10);
  return out;
}

// Flushes a trace file, if one is open; throws if writing it failed.
void CloseTrace(std::ofstream& out, const std::string& path) {
  if (!out.is_open())
    return;
  out.flush();
  if (!out)
    throw std::runtime_error(path + ": write failed");
}

constexpr const char* kTool = "ratem-sim";

// A usage or configuration error found after the command line was parsed:
// exit code 2, as for a bad flag (README, "Exit codes").
using ratem::tools::UsageError;

// Runs `run`, naming the config file in an invalid option's message.
template <typename Run>
auto NamingConfig(const std::string& config_file, Run run) {
  try {
    return run();
  } catch (const ratem::OptionsError& e) {
    throw UsageError((config_file.empty() ? "" : config_file + ": ") + e.what());
  }
}

void PrintSampleJson(const std::vector<ratem::sim::SampleModalityReport>& reports,
                     const std::string& source, std::size_t skipped, std::ostream& out) {
  JsonObject j;
  j["source"] = source;
  j["skipped_lines"] = skipped;
  JsonObject& modalities = j["modalities"] = JsonObject::array();
  for (const ratem::sim::SampleModalityReport& r : reports) {
    const ratem::node::NodeStatus& s = r.ratem.status;
    JsonObject m;
    m["name"] = r.ratem.name;
    m["samples"] = r.samples;
    m["events"] = s.events;
    AddCommonJson(s, r.ratem.hit_rate, r.event_hits, r.event_accuracy(), m);
    // event_accuracy reads the forecast; this, E15's predicted receptor's event.
    m["prediction_event_hits"] = r.prediction_event_hits;
    m["prediction_event_accuracy"] = r.prediction_event_accuracy();
    // The Markov baseline over the same scored events as event_accuracy.
    m["markov_predictions"] = r.markov_predictions;
    m["markov_hits"] = r.markov_hits;
    m["markov_coverage"] = r.markov_coverage();
    m["markov_accuracy"] = r.markov_accuracy();
    m["markov4_hits"] = r.markov4_hits;
    m["markov4_accuracy"] = r.markov4_accuracy();
    m["recurring_events"] = r.recurring_events;
    m["recurring_share"] = r.recurring_share();
    if (r.exact) {
      m["exact_hit_rate"] = r.exact->hit_rate;
      m["exact_cells"] = r.exact->status.cells;
    }
    if (r.in_range_predictions > 0) {
      m["in_range_predictions"] = r.in_range_predictions;
      m["in_range_hits"] = r.in_range_hits;
      m["out_range_predictions"] = r.out_range_predictions;
      m["out_range_hits"] = r.out_range_hits;
    }
    if (r.oracle.places > 0) {
      m["duration_s"] = r.duration_s;
      m["place_precision"] = r.places.precision();
      m["place_recall"] = r.places.recall();
      m["place_judged"] = r.places.judged;
      m["place_revisits"] = r.places.revisits;
      m["oracle_places"] = r.oracle.places;
      m["oracle_changes"] = r.oracle.changes;
    }
    if (r.localisation_distances > 0) {
      m["localisation_median_m"] = r.localisation_median_m;
      m["localisation_within_1m"] = r.localisation_within_1m;
      m["localisation_precision"] = r.localisation_precision;
      m["localisation_recall"] = r.localisation_recall;
      m["revisits"] = r.revisits;
      m["localisation_known"] = r.localisation_known;
    }
    modalities.push_back(std::move(m));
  }
  out << ratem::tools::JsonLine(j) << "\n";
}

void PrintSampleTable(const std::vector<ratem::sim::SampleModalityReport>& reports,
                      const std::string& source, std::size_t skipped, std::ostream& out) {
  out << "ratem-sim: " << source << " (" << skipped << " input lines skipped)\n";
  char line[320];
  std::snprintf(line, sizeof line, "%-9s %7s %9s %6s %6s %9s %9s %8s %9s %9s %10s %9s %9s %10s\n",
                "modality", "samples", "precision", "cells", "events", "receptors", "hits/pred",
                "coverage", "event-acc", "markov", "markov-cov", "exact-NN", "loc-med-m",
                "loc<=1m");
  out << line;
  for (const ratem::sim::SampleModalityReport& r : reports) {
    const ratem::node::NodeStatus& s = r.ratem.status;
    std::snprintf(
        line, sizeof line,
        "%-9s %7zu %9.4g %6zu %6llu %9zu %9.4f %8.4f %9.4f %9.4f %10.4f %9s %9s %10s\n",
        r.ratem.name.c_str(), r.samples, s.precision, s.cells,
        static_cast<unsigned long long>(s.events), s.receptors, r.ratem.hit_rate, s.coverage(),
        r.event_accuracy(), r.markov_accuracy(), r.markov_coverage(),
        r.exact ? std::to_string(r.exact->hit_rate).substr(0, 6).c_str() : "-",
        r.localisation_distances ? std::to_string(r.localisation_median_m).substr(0, 6).c_str()
                                 : "-",
        r.localisation_distances ? std::to_string(r.localisation_within_1m).substr(0, 6).c_str()
                                 : "-");
    out << line;
  }
  out << "coverage: predictions / scored events; event-acc and markov: scored events whose "
         "forecast (ratem) or prediction (markov) named the right next event / scored events (an "
         "abstention is a miss)\n";
  bool split = false;
  for (const ratem::sim::SampleModalityReport& r : reports)
    split |= r.in_range_predictions > 0;
  if (split) {
    out << "hits/predictions while the robot is in the external sensor's range / out of it:\n";
    for (const ratem::sim::SampleModalityReport& r : reports) {
      out << "  " << r.ratem.name << ": " << Rate(r.in_range_hits, r.in_range_predictions) << " / "
          << Rate(r.out_range_hits, r.out_range_predictions) << "\n";
    }
  }
  out << "paper (physical experiment, figure 3): 50-60 % correct predictions among hundreds "
         "of receptors\n";
}

// The modalities ratem-sim gives a built-in front end unless --features or
// --raw-front-ends says otherwise (docs/design.md, "Places"): the on-board
// range scanners (CARMEN's laser, ratem-world's) scan_match, and
// ratem-world's external laser, fixed in the environment, foreground.
constexpr const char* kRangeScanners[] = {"laser"};
constexpr const char* kFixedScanners[] = {"external"};
// The precision of their cells: where the robot is in their view, metres.
constexpr double kFixedPrecision = 0.5;

// What the command line asks for. The schema binds its fields: it must not move.
struct Args {
  ratem::sim::ScenarioOptions scenario;
  ratem::sim::SimOptions sim;
  std::string events_file;
  std::string samples_file;
  std::string carmen_file;
  std::string rosbag_file;
  std::string rosbag_topic = "/scan";
  bool topic_given = false;
  std::string uci_file;
  double uci_rate_hz = 9.0;
  double carmen_rate_hz = 0.0;  // --rate: 0, the log's (or bag's) own timestamps
  bool carmen_odom = false;
  bool baselines = false;
  std::vector<std::string> precisions;
  std::vector<std::string> features;
  std::vector<std::string> warmups;
  bool raw_everywhere = false;
  std::string poses_file;
  std::string geometry_file;
  std::vector<std::string> drop;
  std::string config_file;
  std::string trace_file;
  bool json = false;
};

// Parses the command line and the config file into `args`. Returns the exit
// code if ratem-sim is to exit now: 0 after --help, 2 for a bad argument or
// configuration (reported).
std::optional<int> ParseArgs(int argc, char** argv, Args& args) {
  ratem::sim::ScenarioOptions& scenario = args.scenario;
  ratem::sim::SimOptions& sim = args.sim;
  // Raw samples choose their own precision unless told (docs/design.md 3c).
  sim.node.clustering.precision_auto = true;

  ratem::config::Schema schema;
  ratem::config::BindClusteringOptions(schema, &sim.node.clustering);
  ratem::config::BindMappingOptions(schema, &sim.node.mapping, &sim.node.fusion);
  ratem::config::BindScenarioOptions(schema, &scenario);

  CLI::App app{
      "ratem-sim: the paper's simulated experiments, or an events file, in virtual time.\n"
      "Any config key may also be given as --section.key=value (it overrides --config);\n"
      "the scenario's short flags (--seed, --lag, ...) override both."};
  // The scenario's short flags set these, applied after the config file and the keys.
  ratem::sim::ScenarioOptions flags = scenario;
  std::vector<std::pair<CLI::Option*, std::function<void()>>> short_flags;
  const auto flag = [&](std::string name, auto field, std::string help) {
    CLI::Option* option = app.add_option(std::move(name), flags.*field, std::move(help));
    option->capture_default_str();
    short_flags.emplace_back(option,
                             [&scenario, &flags, field] { scenario.*field = flags.*field; });
  };
  using Scenario = ratem::sim::ScenarioOptions;
  flag("--scenario", &Scenario::scenario, "random | predictable | bifurcation");
  flag("--seed", &Scenario::seed, "seed of the scenario's random numbers");
  flag("--events", &Scenario::events, "events per modality");
  flag("--interval", &Scenario::interval, "seconds between events");
  flag("--jitter", &Scenario::jitter, "each interval varies by +- F * interval");
  flag("--lag", &Scenario::lag, "bifurcation: B sees the events F intervals later");
  flag("--perturb-from", &Scenario::perturb_from,
       "event index from which --tempo, --superimposed, --missing apply (--stall: at)");
  flag("--tempo", &Scenario::tempo, "factor on the intervals (0.8: 20 % faster)");
  flag("--tempo-ramp", &Scenario::tempo_ramp, "events over which --tempo is reached");
  flag("--superimposed", &Scenario::superimposed,
       "fraction of extra unknown events between the events");
  flag("--missing", &Scenario::missing, "fraction of events left out");
  flag("--stall", &Scenario::stall,
       "event --perturb-from alone comes F intervals late, in every modality");
  app.add_option("--events-file", args.events_file, "CSV t,modality,event instead of a scenario");
  app.add_option("--samples", args.samples_file, "CSV t,modality,v0,v1,... of raw samples");
  app.add_option("--carmen", args.carmen_file,
                 "a CARMEN log (FLASER, ROBOTLASER1, ODOM; .gz or plain)");
  app.add_flag("--carmen-odom", args.carmen_odom,
               "with --carmen: odometry is a second modality 'odom'");
  app.add_option("--rosbag", args.rosbag_file,
                 "a ROS 1 bag: the sensor_msgs/LaserScan messages of --topic as modality 'laser' "
                 "(builds with ROS only)");
  CLI::Option* topic =
      app.add_option("--topic", args.rosbag_topic, "with --rosbag: the LaserScan topic")
          ->capture_default_str();
  ratem::tools::AddLogRateOption(app, args.carmen_rate_hz);
  app.add_option("--uci-sonar", args.uci_file,
                 "the UCI wall-following sonar CSV (24 ranges, no times)");
  app.add_option("--uci-rate", args.uci_rate_hz, "with --uci-sonar: samples per second")
      ->capture_default_str();
  app.add_option(
      "--features", args.features,
      "MODALITY=KIND: the front end of one modality, raw, sorted, histogram, fft, pairs, "
      "signed_pairs, scan_match or foreground (may repeat); laser defaults to scan_match, "
      "external to foreground");
  app.add_flag("--raw-front-ends", args.raw_everywhere,
               "no built-in front ends: every modality takes clustering.features");
  app.add_option("--precision", args.precisions,
                 "MODALITY=P: clustering precision of one modality, a distance or auto (may "
                 "repeat)");
  app.add_option("--geometry", args.geometry_file,
                 "with --samples: the beam geometry of its range scanners (ratem-world's "
                 "geometry.csv: modality,first_angle_deg,increment_deg,max_range_m)");
  app.add_option("--poses", args.poses_file,
                 "with --samples: ratem-world's poses CSV, one row per sample (for evaluation)");
  app.add_option("--drop", args.drop, "with raw samples: leave out this modality (may repeat)");
  app.add_flag("--baselines", args.baselines,
               "raw samples: also run exact-nearest-neighbour clustering as a baseline");
  ratem::config::CommandLine command_line(
      app, schema, &args.config_file, "TOML file of [clustering], [mapping], [fusion], [scenario]");
  app.add_option("--warmup", sim.node.warmup, "first N events of each modality not scored")
      ->capture_default_str();
  app.add_option("--warmup-of", args.warmups,
                 "MODALITY=N: the warm-up of one modality instead (may repeat)");
  app.add_option("--window", sim.node.h_window, "events in the window of H")->capture_default_str();
  app.add_option("--latency", sim.latency, "seconds the bus takes to deliver an activation")
      ->capture_default_str();
  app.add_flag("--json", args.json, "print one JSON object instead of the table");
  app.add_option("--trace", args.trace_file, "write one CSV row per local event to this file");

  if (const std::optional<int> code = ratem::tools::ParseCommandLineOrPrintKeys(
          app, argc, argv, kTool, schema, [&] { command_line.Apply(); }))
    return *code;
  for (const auto& [option, apply] : short_flags) {
    if (option->count() > 0)
      apply();
  }
  args.topic_given = topic->count() > 0;
  return std::nullopt;
}

// Per modality: the built-in front ends of the range scanners, then
// --features, then --precision, each over the [clustering] options. Throws
// UsageError.
void SetFrontEnds(Args& args) {
  ratem::sim::SimOptions& sim = args.sim;
  const auto of = [&sim](const std::string& modality) -> ratem::clustering::ClusteringOptions& {
    return sim.clustering_of.try_emplace(modality, sim.node.clustering).first->second;
  };
  const auto split = [](const std::string& flag, const std::string& text) {
    const std::size_t eq = text.find('=');
    if (eq == std::string::npos || eq == 0)
      throw UsageError(flag + " " + text + ": expected MODALITY=VALUE");
    return std::pair{text.substr(0, eq), text.substr(eq + 1)};
  };
  if (!args.raw_everywhere) {
    for (const char* scanner : kRangeScanners)
      of(scanner).features = ratem::clustering::Features::kScanMatch;
    // Its feature is a position in metres: cells of kFixedPrecision.
    for (const char* scanner : kFixedScanners) {
      ratem::clustering::ClusteringOptions& c = of(scanner);
      c.features = ratem::clustering::Features::kForeground;
      c.precision = kFixedPrecision;
      c.precision_auto = false;
    }
  }
  for (const std::string& f : args.features) {
    const auto [modality, name] = split("--features", f);
    const auto kind = ratem::clustering::ParseFeatures(name);
    if (!kind)
      throw UsageError("--features " + f + ": expected " + ratem::clustering::FeaturesChoices());
    of(modality).features = *kind;
  }
  for (const std::string& w : args.warmups) {
    const auto [modality, value] = split("--warmup-of", w);
    std::size_t used = 0;
    unsigned long n = 0;
    try {
      n = std::stoul(value, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != value.size() || value.front() == '-')
      throw UsageError("--warmup-of " + w + ": N is not a count of events");
    sim.warmup_of[modality] = n;
  }
  for (const std::string& p : args.precisions) {
    const auto [modality, value] = split("--precision", p);
    ratem::clustering::ClusteringOptions& c = of(modality);
    if (c.features == ratem::clustering::Features::kScanMatch) {
      throw UsageError("--precision " + p + ": " + modality +
                       " takes scan_match, whose radius is clustering.place_radius_m (metres), "
                       "not a precision");
    }
    if (value == "auto") {
      c.precision_auto = true;
      continue;
    }
    try {
      std::size_t used = 0;
      c.precision = std::stod(value, &used);
      if (used != value.size())
        throw std::invalid_argument("trailing characters");
    } catch (const std::exception&) {
      throw UsageError("--precision " + p + ": P is neither a number nor auto");
    }
    c.precision_auto = false;
  }
}

// Leaves the modalities named by --drop out of `samples`.
void DropModalities(const std::vector<std::string>& drop, ratem::SampleStream& samples) {
  ratem::SampleStream kept;
  std::vector<std::int64_t> index(samples.modalities.size(), -1);
  for (std::size_t m = 0; m < samples.modalities.size(); ++m) {
    if (std::find(drop.begin(), drop.end(), samples.modalities[m]) != drop.end())
      continue;
    index[m] = static_cast<std::int64_t>(kept.modalities.size());
    kept.modalities.push_back(samples.modalities[m]);
  }
  for (ratem::TimedSample& x : samples.samples) {
    if (index[x.modality] < 0)
      continue;
    x.modality = static_cast<std::uint32_t>(index[x.modality]);
    kept.samples.push_back(std::move(x));
  }
  kept.skipped = samples.skipped;
  for (const std::string& name : kept.modalities) {
    if (const auto g = samples.geometry.find(name); g != samples.geometry.end())
      kept.geometry.emplace(name, g->second);
    if (const auto f = samples.scan_fov_deg.find(name); f != samples.scan_fov_deg.end())
      kept.scan_fov_deg.emplace(name, f->second);
  }
  samples = std::move(kept);
}

// Reads the raw samples of --samples, --carmen, --rosbag or --uci-sonar, with the
// poses of --poses and without the modalities of --drop; sets `source` to
// the file read. Throws naming the file.
ratem::SampleStream LoadSamples(const Args& args, std::string& source) {
  ratem::SampleStream samples;
  if (!args.samples_file.empty()) {
    samples = ratem::io::ReadSamplesCsv(args.samples_file);
    source = args.samples_file;
  } else if (!args.carmen_file.empty()) {
    ratem::io::CarmenOptions c;
    if (!args.carmen_odom)
      c.odom_modality.clear();
    c.rate_hz = args.carmen_rate_hz;
    samples = ratem::io::ReadCarmen(args.carmen_file, c);
    source = args.carmen_file;
  } else if (!args.rosbag_file.empty()) {
#ifdef RATEM_HAVE_ROS
    ratem::io::RosbagOptions o;
    o.topic = args.rosbag_topic;
    o.rate_hz = args.carmen_rate_hz;
    ratem::io::RosbagSummary seen;
    samples = ratem::io::ReadRosbagScans(args.rosbag_file, o, &seen);
    source = args.rosbag_file + " " + args.rosbag_topic;
    if (seen.ranges_replaced > 0) {
      std::cerr << "ratem-sim: note: " << source << ": " << seen.ranges_replaced
                << " ranges NaN, infinite or outside [range_min, range_max] read as range_max "
                   "(no return)\n";
    }
#else
    throw UsageError(
        "--rosbag: this build has no ROS support (scripts/deps.sh installs the ROS "
        "packages; then configure and build again)");
#endif
  } else {
    samples = ratem::io::ReadUciSonar(args.uci_file, "sonar", args.uci_rate_hz);
    source = args.uci_file;
  }
  if (!args.geometry_file.empty()) {
    if (args.samples_file.empty())
      throw UsageError("--geometry goes with --samples (a CARMEN log carries its own)");
    for (const auto& [modality, g] : ratem::io::ReadGeometryCsv(args.geometry_file))
      samples.geometry[modality] = g;
  }
  if (!args.poses_file.empty())
    AttachPoses(args.poses_file, samples);
  if (!args.drop.empty())
    DropModalities(args.drop, samples);
  return samples;
}

// Reads the events of --events-file or generates --scenario's; sets `source`
// to what they are. Clears the scenario's name for an events file.
ratem::sim::EventStream LoadEvents(Args& args, std::string& source) {
  if (!args.events_file.empty()) {
    source = args.events_file;
    args.scenario.scenario.clear();
    return ratem::io::ReadEventsCsvFile(args.events_file);
  }
  source = "scenario " + args.scenario.scenario + ", seed " + std::to_string(args.scenario.seed);
  return ratem::sim::MakeScenario(args.scenario);
}

// The angle a modality's scans span, where the input says it (CARMEN
// ROBOTLASER1): the log's value replaces the default 180 degrees of
// clustering.scan_fov_deg, with a note; a value given otherwise is kept, with
// a warning.
void TakeScanGeometry(const ratem::SampleStream& samples, ratem::sim::SimOptions& sim) {
  constexpr double kDefault = ratem::clustering::ClusteringOptions{}.scan_fov_deg;
  for (const auto& [modality, fov] : samples.scan_fov_deg) {
    ratem::clustering::ClusteringOptions& c =
        sim.clustering_of.try_emplace(modality, sim.node.clustering).first->second;
    if (std::abs(c.scan_fov_deg - fov) <= ratem::io::kFovSlackDeg)
      continue;
    if (c.scan_fov_deg == kDefault) {
      std::cerr << "ratem-sim: note: " << modality << ": clustering.scan_fov_deg = " << fov
                << " from the log (ROBOTLASER1's field of view)\n";
      c.scan_fov_deg = fov;
    } else {
      std::cerr << "ratem-sim: warning: " << modality
                << ": clustering.scan_fov_deg = " << c.scan_fov_deg
                << " as given, but the log's scans span " << fov << " degrees\n";
    }
  }
}

// Every modality whose front end needs the beam geometry has one, from the
// input or clustering.scan_*: a note of each, a UsageError naming the first
// without.
void CheckBeamGeometry(const ratem::SampleStream& samples, const ratem::sim::SimOptions& sim) {
  for (const std::string& modality : samples.modalities) {
    const ratem::clustering::ClusteringOptions& c = sim.ClusteringOf(modality);
    if (c.features != ratem::clustering::Features::kScanMatch &&
        c.features != ratem::clustering::Features::kForeground)
      continue;
    const auto given = samples.geometry.find(modality);
    if (given != samples.geometry.end()) {
      std::cerr << "ratem-sim: note: " << modality
                << ": beam geometry from the input: " << ratem::scan::Describe(given->second)
                << "\n";
    } else if (!ratem::clustering::HasGeometry(c)) {
      throw UsageError(modality +
                       ": clustering.features = " + ratem::clustering::FeaturesName(c.features) +
                       " needs the beam geometry: --geometry FILE, a CARMEN log, or "
                       "clustering.scan_first_angle_deg, scan_increment_deg and "
                       "scan_max_range_m");
    }
  }
}

// What clustering.match_inliers = "auto" chose for a scan_match modality, or
// why it chose nothing.
void NoteInlierFloor(const ratem::sim::SampleModalityReport& r,
                     const ratem::clustering::ClusteringOptions& c) {
  const ratem::node::NodeStatus& s = r.ratem.status;
  if (!c.match_inliers_auto || s.samples == 0)
    return;
  if (s.match_inliers == 0.0) {
    std::cerr << "ratem-sim: warning: " << r.ratem.name
              << ": clustering.match_inliers = \"auto\" never chose the floor: its " << s.samples
              << " scans were fewer than 3 or gave nothing to align, so it made no events\n";
    return;
  }
  std::cerr << "ratem-sim: note: " << r.ratem.name << ": match_inliers = " << s.match_inliers
            << " chosen from the first "
            << std::min<std::uint64_t>(s.samples, static_cast<std::uint64_t>(c.match_auto_scans))
            << " scans\n";
}

// Runs the raw samples through the nodes and prints the report.
void RunSamples(const Args& args) {
  std::string source;
  const ratem::SampleStream samples = LoadSamples(args, source);
  ratem::sim::SimOptions sim = args.sim;
  TakeScanGeometry(samples, sim);
  CheckBeamGeometry(samples, sim);
  std::ofstream trace_out;
  std::function<void(const ratem::sim::SampleTraceRow&)> trace;
  if (!args.trace_file.empty()) {
    trace_out =
        OpenTrace(args.trace_file,
                  std::string(kTraceHeader) + ",sample,x,y,in_external_range,dx,dy,dtheta,quality");
    trace = [&](const ratem::sim::SampleTraceRow& row) {
      WriteTraceRow(trace_out, row.event, samples.modalities);
      trace_out << ',' << row.sample << ',';
      if (row.pose)
        trace_out << row.pose->x << ',' << row.pose->y;
      else
        trace_out << ',';
      trace_out << ',' << row.in_external_range << ',';
      if (row.alignment) {
        trace_out << row.alignment->dx_m << ',' << row.alignment->dy_m << ','
                  << row.alignment->dtheta_rad << ',' << row.alignment->quality << '\n';
      } else {
        trace_out << ",,,\n";
      }
    };
  }
  const auto reports = NamingConfig(args.config_file, [&] {
    return ratem::sim::RunSampleEvaluation(sim, samples, args.baselines, trace);
  });
  CloseTrace(trace_out, args.trace_file);
  for (const ratem::sim::SampleModalityReport& r : reports) {
    const ratem::clustering::ClusteringOptions& c = sim.ClusteringOf(r.ratem.name);
    if (c.features == ratem::clustering::Features::kScanMatch) {
      NoteInlierFloor(r, c);
      continue;
    }
    if (r.ratem.status.precision == 0.0 && r.ratem.status.samples > 0) {
      std::cerr << "ratem-sim: warning: " << r.ratem.name
                << ": clustering.precision = \"auto\" never chose p: its " << r.ratem.status.samples
                << " samples were fewer than 2 or all equal, so it made no events\n";
    } else if (c.precision_auto && r.ratem.status.samples > 0 &&
               r.ratem.status.samples < static_cast<std::uint64_t>(c.auto_samples)) {
      std::cerr << "ratem-sim: note: " << r.ratem.name << ": the log ended after "
                << r.ratem.status.samples << " samples, fewer than clustering.auto_samples ("
                << c.auto_samples << "): p = " << r.ratem.status.precision
                << " was chosen from them\n";
    }
  }
  if (args.json) {
    PrintSampleJson(reports, source, samples.skipped, std::cout);
  } else {
    PrintSampleTable(reports, source, samples.skipped, std::cout);
  }
}

// Runs the events through the nodes and prints the report.
void RunEvents(Args& args) {
  std::string source;
  const ratem::sim::EventStream stream = LoadEvents(args, source);
  std::ofstream trace_out;
  std::function<void(const ratem::sim::TraceRow&)> trace;
  if (!args.trace_file.empty()) {
    trace_out = OpenTrace(args.trace_file, kTraceHeader);
    trace = [&](const ratem::sim::TraceRow& r) {
      WriteTraceRow(trace_out, r, stream.modalities);
      trace_out << '\n';
    };
  }
  const auto reports = NamingConfig(
      args.config_file, [&] { return ratem::sim::RunSimulation(args.sim, stream, trace); });
  CloseTrace(trace_out, args.trace_file);
  if (args.json) {
    PrintJson(reports, source, std::cout);
  } else {
    PrintTable(reports, source, args.scenario.scenario, std::cout);
  }
}

// Sets the front ends and runs the samples or the events. Throws UsageError
// or OptionsError (exit code 2) or another std::exception (1).
void Run(Args& args) {
  SetFrontEnds(args);
  const int sources = !args.events_file.empty() + !args.samples_file.empty() +
                      !args.carmen_file.empty() + !args.rosbag_file.empty() +
                      !args.uci_file.empty();
  if (sources > 1)
    throw UsageError("give only one of --events-file, --samples, --carmen, --rosbag, --uci-sonar");
  if (args.rosbag_file.empty() && args.topic_given)
    throw UsageError("--topic goes with --rosbag");
  if (!args.samples_file.empty() || !args.carmen_file.empty() || !args.rosbag_file.empty() ||
      !args.uci_file.empty()) {
    RunSamples(args);
  } else {
    RunEvents(args);
  }
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  if (const std::optional<int> code = ParseArgs(argc, argv, args))
    return *code;
  return ratem::tools::RunTool(kTool, [&] {
    try {
      Run(args);
    } catch (const ratem::OptionsError& e) {  // a bad scenario flag
      throw UsageError(e.what());
    }
    return ratem::tools::kExitOk;
  });
}
