// Runs the ratem-sim program as a user would and checks its interface.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "by_source_check.h"

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

struct Result {
  int code = -1;
  std::string out;
  std::string err;
};

class RatemSimCli : public ::testing::Test {
 protected:
  void SetUp() override {
    program_ = fs::path(RATEM_BINARY_DIR) / "daemons" / "ratem-sim";
    ASSERT_TRUE(fs::exists(program_)) << program_;
    char pattern[] = "/tmp/ratem-sim-cli-XXXXXX";
    ASSERT_NE(mkdtemp(pattern), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { fs::remove_all(dir_); }

  Result Run(const std::string& args) {
    const fs::path out = dir_ / "stdout", err = dir_ / "stderr";
    const std::string command =
        program_.string() + " " + args + " >" + out.string() + " 2>" + err.string();
    const int status = std::system(command.c_str());
    Result r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = Slurp(out);
    r.err = Slurp(err);
    return r;
  }

  fs::path Write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p;
  }

  static std::string Slurp(const fs::path& p) {
    std::ifstream in(p);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }

  // ratem-sim's --json report, one line, parsed by nlohmann-json (a parse
  // error throws, failing the test).
  static Json Report(const Result& r) {
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
    return Json::parse(r.out);
  }

  // The report of the modality `name`, or of the first one; throws when there
  // is none.
  static Json Modality(const Result& r, const std::string& name = "") {
    const Json report = Report(r);
    for (const Json& m : report.at("modalities")) {
      if (name.empty() || m.at("name") == name)
        return m;
    }
    throw std::runtime_error("no modality '" + name + "' in " + r.out);
  }

  // The number at `key`; throws when it is absent or not a number.
  static double Num(const Json& j, const std::string& key) { return j.at(key).get<double>(); }

  // coverage = predictions / scored events, event_accuracy = event hits /
  // scored events and hit_rate = hits / predictions in a modality's report.
  static void ExpectCoverageArithmetic(const Json& m) {
    const double scored = Num(m, "scored_events");
    const double predictions = Num(m, "predictions");
    const double hits = Num(m, "hits");
    const double event_hits = Num(m, "event_hits");
    ASSERT_GT(scored, 0);
    EXPECT_DOUBLE_EQ(Num(m, "coverage"), predictions / scored);
    EXPECT_DOUBLE_EQ(Num(m, "event_accuracy"), event_hits / scored);
    EXPECT_DOUBLE_EQ(Num(m, "hit_rate"), predictions > 0 ? hits / predictions : 0);
    EXPECT_LE(predictions, scored);
    EXPECT_LE(event_hits, predictions);  // a forecast stands only where a prediction does
    EXPECT_LE(hits, predictions);
    // Not hits <= event_hits: a hit is E15's, an event hit the forecast's,
    // which can name another event where the winner has little practice.
    // The counts by source (docs/design.md 3f) sum to the totals.
    ratem::testing::ExpectBySourceSums(m);
  }

  fs::path program_;
  fs::path dir_;
};

// The keys of the README, in its order.
TEST_F(RatemSimCli, JsonReportHasEveryField) {
  const Result r = Run("--scenario bifurcation --seed 3 --events 1000 --warmup 500 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto report = nlohmann::ordered_json::parse(r.out);
  std::vector<std::string> keys;
  for (const auto& [key, value] : report.items())
    keys.push_back(key);
  EXPECT_EQ(keys, (std::vector<std::string>{"source", "modalities"}));
  ASSERT_EQ(report.at("modalities").size(), 2u);
  for (const auto& m : report.at("modalities")) {
    keys.clear();
    for (const auto& [key, value] : m.items())
      keys.push_back(key);
    EXPECT_EQ(
        keys,
        (std::vector<std::string>{
            "name",       "events",         "scored_events", "predictions",       "hits",
            "hit_rate",   "event_hits",     "coverage",      "event_accuracy",    "H",
            "recognised", "cells",          "precision",     "cells_removed",     "cells_evicted",
            "receptors",  "internal_edges", "cross_edges",   "receptors_removed", "edges_removed",
            "evictions",  "merges",         "by_source"}));
  }
  const Json a = Modality(r, "A"), b = Modality(r, "B");
  EXPECT_EQ(Num(a, "events"), 1000);
  EXPECT_EQ(Num(a, "scored_events"), 500);
  EXPECT_GE(Num(b, "hits") / Num(b, "predictions"), 0.98);
  EXPECT_GT(Num(b, "cross_edges"), 0);
}

TEST_F(RatemSimCli, PredictableCycleIsFullyCoveredAfterWarmUp) {
  const Result r = Run("--scenario predictable --events 300 --warmup 30 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const Json m = Modality(r);
  ExpectCoverageArithmetic(m);
  EXPECT_EQ(Num(m, "scored_events"), 270);
  EXPECT_GE(Num(m, "coverage"), 0.99);
  EXPECT_GE(Num(m, "event_accuracy"), 0.99);
}

TEST_F(RatemSimCli, CoverageCountsTheEventsANodeCannotPredict) {
  // 40 events never seen before (nothing to predict them from), then the
  // cycle 0..4 for 200 events; nothing is warm-up, so every event is scored.
  std::string csv = "t,modality,event\n";
  int t = 0;
  for (int k = 0; k < 40; ++k, ++t)
    csv += std::to_string(t) + ",solo," + std::to_string(100 + k) + "\n";
  for (int k = 0; k < 200; ++k, ++t)
    csv += std::to_string(t) + ",solo," + std::to_string(k % 5) + "\n";
  const fs::path f = Write("unpredictable-start.csv", csv);
  const fs::path trace = dir_ / "trace.csv";
  const Result r = Run("--events-file " + f.string() + " --json --trace " + trace.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const Json m = Modality(r);
  ExpectCoverageArithmetic(m);
  EXPECT_EQ(Num(m, "scored_events"), 240);
  // The trace says the same: rows with a prediction, and rows whose
  // forecast named the event that came.
  std::ifstream in(trace);
  std::string line;
  std::getline(in, line);
  int rows = 0, predicted = 0, event_hits = 0, first_predicted = -1;
  std::map<std::string, int> sources;
  while (std::getline(in, line)) {
    std::vector<std::string> fields;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');)
      fields.push_back(x);
    ASSERT_EQ(fields.size(), 14u) << line;
    event_hits += fields[11] == fields[2];
    EXPECT_EQ(fields[12] == "none", fields[8] == "0") << line;  // a source with a prediction
    if (fields[8] == "1") {
      ++sources[fields[12]];
      ++predicted;
      if (first_predicted < 0)
        first_predicted = rows;
    }
    ++rows;
  }
  EXPECT_EQ(rows, 240);
  EXPECT_EQ(Num(m, "predictions"), predicted);
  for (const auto& [source, n] : sources)
    EXPECT_EQ(Num(m.at("by_source").at(source), "predictions"), n) << source;
  EXPECT_EQ(Num(m, "event_hits"), event_hits);
  // Nothing predicts the new events, nor the first pass through the cycle:
  // coverage stays below 195/240. Event accuracy counts those abstentions as
  // misses; hits/pred alone would hide them.
  EXPECT_GE(first_predicted, 44);
  const double coverage = Num(m, "coverage");
  EXPECT_LE(coverage, 195.0 / 240.0 + 1e-6);
  EXPECT_GE(coverage, 150.0 / 240.0);
  EXPECT_LE(Num(m, "event_accuracy"), coverage + 1e-6);
  EXPECT_GE(Num(m, "hit_rate"), 0.95);
  EXPECT_LT(Num(m, "event_accuracy"), Num(m, "hit_rate") - 0.1);
}

TEST_F(RatemSimCli, SampleRunComparesRatemAndMarkovOverTheScoredEvents) {
  const std::string log =
      std::string(RATEM_SOURCE_DIR) + "/tests/data/uci-wall-following-sonar24.csv.gz";
  const Result r = Run("--uci-sonar " + log + " --precision sonar=7 --warmup 200 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const Json m = Modality(r);
  ExpectCoverageArithmetic(m);
  const double scored = Num(m, "scored_events");
  const double markov_predictions = Num(m, "markov_predictions");
  EXPECT_DOUBLE_EQ(Num(m, "markov_coverage"), markov_predictions / scored);
  EXPECT_DOUBLE_EQ(Num(m, "markov_accuracy"), Num(m, "markov_hits") / scored);
  EXPECT_LE(markov_predictions, scored);
  EXPECT_LE(Num(m, "event_accuracy"), Num(m, "coverage") + 1e-6);
  EXPECT_LE(Num(m, "markov_accuracy"), Num(m, "markov_coverage") + 1e-6);
  for (const char* key : {"samples", "cells", "cells_removed", "receptors_removed", "edges_removed",
                          "evictions", "merges"}) {
    EXPECT_GE(Num(m, key), 0) << key;
  }
}

// The default settings on the Radish lasers in tests/data (docs/results.md
// section 4): the pairs front end with a chosen precision makes events that
// recur, where raw scans at the hand-set precision hardly do
// (docs/notes/test-bounds.md).
// The default laser front end, scan_match, on the tuning logs: cells that
// are places, far above signed_pairs (docs/results.md section 6).
TEST_F(RatemSimCli, ScanMatchCellsArePlacesOnTheRadishLasers) {
  for (const char* name : {"intel", "aces"}) {
    const std::string log =
        std::string(RATEM_SOURCE_DIR) + "/tests/data/radish-" + name + "-corrected.log.gz";
    const Result r = Run("--carmen " + log + " --warmup 100 --json");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.err.find("laser: beam geometry from the input: first -90.000 deg, increment "
                         "1.0000 deg"),
              std::string::npos)
        << r.err;
    const Json m = Modality(r, "laser");
    EXPECT_EQ(Num(m, "precision"), 1.0) << name;  // the place radius, metres
    EXPECT_GT(Num(m, "place_revisits"), 40) << name;
    const Result pairs =
        Run("--carmen " + log + " --warmup 100 --json --features laser=signed_pairs");
    ASSERT_EQ(pairs.code, 0) << pairs.err;
    const Json p = Modality(pairs, "laser");
    if (std::string(name) == "intel") {
      EXPECT_GT(Num(m, "place_precision"), 0.75) << r.out;
      EXPECT_GT(Num(m, "place_recall"), 0.35) << r.out;
    } else {
      EXPECT_GT(Num(m, "place_precision"), 0.3) << r.out;
      EXPECT_GT(Num(m, "place_recall"), 0.15) << r.out;
    }
    EXPECT_GT(Num(m, "place_precision"), Num(p, "place_precision") + 0.25) << name;
  }
}

TEST_F(RatemSimCli, SignedPairsMakesEventsRecurOnTheRadishLasers) {
  for (const char* name : {"intel", "aces"}) {
    const std::string log =
        std::string(RATEM_SOURCE_DIR) + "/tests/data/radish-" + name + "-corrected.log.gz";
    const Result r = Run("--carmen " + log + " --warmup 100 --json --features laser=signed_pairs");
    ASSERT_EQ(r.code, 0) << r.err;
    const Json m = Modality(r, "laser");
    const double p = Num(m, "precision");
    EXPECT_GT(p, 0.05) << name;  // chosen, in units of the (signed) pairs' shares
    EXPECT_LT(p, 1.0) << name;
    const double events = Num(m, "events");
    const double cells = Num(m, "cells");
    EXPECT_GE(events, 4 * cells) << name << ": " << r.out;
    EXPECT_GE(Num(m, "markov_accuracy"), 0.2) << name;
    EXPECT_GE(Num(m, "recurring_share"), 0.8) << name;
    EXPECT_DOUBLE_EQ(Num(m, "recurring_share"),
                     Num(m, "recurring_events") / Num(m, "scored_events"));
    // Each of the four sources predicts here.
    ExpectCoverageArithmetic(m);
    for (const char* source : {"winner", "front", "sibling", "carried"})
      EXPECT_GT(Num(m.at("by_source").at(source), "predictions"), 0) << name << " " << source;
    // The forecast pools the event's receptors (docs/design.md 3e).
    EXPECT_GE(Num(m, "event_accuracy"), Num(m, "prediction_event_accuracy")) << name;
    if (std::string(name) == "aces") {
      EXPECT_GE(Num(m, "event_accuracy"), Num(m, "prediction_event_accuracy") + 0.02);
    }
    const Result e15 = Run("--carmen " + log +
                           " --warmup 100 --json --mapping.forecast_practice=0 "
                           "--features laser=signed_pairs");
    ASSERT_EQ(e15.code, 0) << e15.err;
    EXPECT_DOUBLE_EQ(Num(Modality(e15, "laser"), "event_accuracy"),
                     Num(m, "prediction_event_accuracy"))
        << name;
    const Result raw = Run("--carmen " + log + " --raw-front-ends --precision laser=25 --json");
    ASSERT_EQ(raw.code, 0) << raw.err;
    const Json raw_m = Modality(raw, "laser");
    EXPECT_LT(Num(raw_m, "events"), 2 * Num(raw_m, "cells")) << name;
    EXPECT_LT(Num(raw_m, "recurring_share"), 0.5) << name;
  }
}

// A ROBOTLASER1 log of a robot driving up and down a 10 x 4 m room, 45
// beams over `fov_rad`, 500 scans.
std::string RoomLog(double fov_rad) {
  std::ostringstream log;
  log.precision(9);
  const int beams = 45;
  for (int k = 0; k < 500; ++k) {
    const double phase = std::fmod(0.02 * k, 2.0);
    const double x = 1.0 + 8.0 * (phase < 1.0 ? phase : 2.0 - phase);
    const double y = 2.0 + 0.3 * std::sin(0.05 * k);
    const double heading = phase < 1.0 ? 0.0 : 3.14159265358979;
    log << "ROBOTLASER1 0 " << -fov_rad / 2 << " " << fov_rad << " " << fov_rad / (beams - 1)
        << " 81.9 0.01 0 " << beams;
    for (int b = 0; b < beams; ++b) {
      const double a = heading - fov_rad / 2 + fov_rad * b / (beams - 1);
      const double dx = std::cos(a), dy = std::sin(a);
      double r = 50.0;
      if (dx > 1e-9)
        r = std::min(r, (10.0 - x) / dx);
      if (dx < -1e-9)
        r = std::min(r, -x / dx);
      if (dy > 1e-9)
        r = std::min(r, (4.0 - y) / dy);
      if (dy < -1e-9)
        r = std::min(r, -y / dy);
      log << " " << r;
    }
    const double t = 100.0 + 0.2 * k;
    log << " 0 " << x << " " << y << " " << heading << " " << x << " " << y << " " << heading
        << " 0.5 0 100 100 0.55 " << t << " host " << t << "\n";
  }
  return log.str();
}

// The pairs front end needs the angle the beams span: ratem-sim takes it
// from ROBOTLASER1's field of view (a note says so), as if it had been given;
// one given otherwise is kept, with a warning, and makes other events.
TEST_F(RatemSimCli, TakesTheScanFieldOfViewFromTheLog) {
  const fs::path log = Write("wide.log", RoomLog(4.71238898));
  const std::string pairs = " --features laser=signed_pairs";
  const Result taken = Run("--carmen " + log.string() + " --json" + pairs);
  ASSERT_EQ(taken.code, 0) << taken.err;
  EXPECT_NE(taken.err.find("laser: clustering.scan_fov_deg = 270 from the log"), std::string::npos)
      << taken.err;
  const Result given =
      Run("--carmen " + log.string() + " --json --clustering.scan_fov_deg=270" + pairs);
  ASSERT_EQ(given.code, 0) << given.err;
  EXPECT_EQ(given.err.find("scan_fov_deg"), std::string::npos) << given.err;
  EXPECT_EQ(Report(taken), Report(given));
  EXPECT_GT(Num(Modality(taken, "laser"), "events"), 50) << taken.out;

  const Result other =
      Run("--carmen " + log.string() + " --json --clustering.scan_fov_deg=200" + pairs);
  ASSERT_EQ(other.code, 0) << other.err;
  EXPECT_NE(other.err.find("clustering.scan_fov_deg = 200 as given, but the log's scans span 270"),
            std::string::npos)
      << other.err;
  EXPECT_NE(Report(other), Report(taken));

  // A log at the default 180 degrees says nothing.
  const fs::path narrow = Write("narrow.log", RoomLog(3.14159265));
  const Result plain = Run("--carmen " + narrow.string() + " --json" + pairs);
  ASSERT_EQ(plain.code, 0) << plain.err;
  EXPECT_EQ(plain.err.find("scan_fov_deg"), std::string::npos) << plain.err;
}

// A log shorter than clustering.auto_samples chooses its precision from what
// came when it ends (3 scans here), makes their events and says so; one whose
// samples are all alike cannot choose: it makes no events, and ratem-sim says
// so instead of printing zeros silently.
TEST_F(RatemSimCli, AStreamTooShortToChooseItsPrecisionIsReported) {
  const std::string log = std::string(RATEM_SOURCE_DIR) + "/tests/data/carmen-extract.log.gz";
  const Result places = Run("--carmen " + log + " --json");
  ASSERT_EQ(places.code, 0) << places.err;
  EXPECT_NE(places.err.find("laser: match_inliers = "), std::string::npos) << places.err;
  EXPECT_NE(places.err.find(" chosen from the first 3 scans"), std::string::npos) << places.err;
  EXPECT_GT(Num(Modality(places, "laser"), "events"), 0);
  const Result no_precision = Run("--carmen " + log + " --precision laser=0.05 --json");
  EXPECT_EQ(no_precision.code, 2);
  EXPECT_NE(no_precision.err.find("clustering.place_radius_m"), std::string::npos)
      << no_precision.err;

  const Result r = Run("--carmen " + log + " --json --features laser=signed_pairs");
  ASSERT_EQ(r.code, 0) << r.err;
  const Json m = Modality(r, "laser");
  EXPECT_GT(Num(m, "events"), 0);
  EXPECT_GT(Num(m, "precision"), 0);
  EXPECT_NE(r.err.find("laser: the log ended after 3 samples, fewer than "
                       "clustering.auto_samples (300): p = "),
            std::string::npos)
      << r.err;
  EXPECT_EQ(r.err.find("never chose p"), std::string::npos) << r.err;
  const Result fixed =
      Run("--carmen " + log + " --features laser=signed_pairs --precision laser=0.05 --json");
  ASSERT_EQ(fixed.code, 0) << fixed.err;
  const Json fixed_m = Modality(fixed, "laser");
  EXPECT_GT(Num(fixed_m, "events"), 0);
  EXPECT_EQ(fixed.err.find("the log ended"), std::string::npos) << fixed.err;
  const fs::path alike =
      Write("alike.csv", "t,modality,v0,v1\n0,sonar,1,2\n0.1,sonar,1,2\n0.2,sonar,1,2\n");
  const Result standing = Run("--samples " + alike.string() + " --json");
  ASSERT_EQ(standing.code, 0) << standing.err;
  EXPECT_EQ(Num(Modality(standing, "sonar"), "events"), 0);
  EXPECT_NE(standing.err.find("sonar: clustering.precision = \"auto\" never chose p"),
            std::string::npos)
      << standing.err;
}

// ratem-world's samples with its geometry.csv: the laser's places, the
// external's foreground, the oracle and the place figures; a modality dropped
// leaves the others' geometry; without the geometry the run stops, naming it.
TEST_F(RatemSimCli, WorldSamplesTakeTheirGeometry) {
  const fs::path world = fs::path(RATEM_BINARY_DIR) / "daemons" / "ratem-world";
  ASSERT_TRUE(fs::exists(world)) << world;
  const fs::path csv = dir_ / "world";
  ASSERT_EQ(std::system(
                (world.string() + " --seed 2 --duration 240 --csv " + csv.string() + " 2>/dev/null")
                    .c_str()),
            0);
  const std::string in = "--samples " + (csv / "samples.csv").string() + " --poses " +
                         (csv / "poses.csv").string() + " --geometry " +
                         (csv / "geometry.csv").string() + " --warmup 50 --json";
  const Result all = Run(in);
  ASSERT_EQ(all.code, 0) << all.err;
  EXPECT_NE(all.err.find("laser: beam geometry from the input: first -90.000 deg, increment "
                         "2.0225 deg, max range 8.00 m"),
            std::string::npos)
      << all.err;
  const Json laser = Modality(all, "laser");
  EXPECT_EQ(Num(laser, "precision"), 1.0);  // the place radius
  EXPECT_GT(Num(laser, "oracle_places"), 20);
  EXPECT_GT(Num(laser, "place_judged"), 0);
  EXPECT_LT(Num(laser, "cells"), 2 * Num(laser, "oracle_places"));
  EXPECT_EQ(Num(Modality(all, "external"), "precision"), 0.5);
  // A sensor that makes few events takes a warm-up of its own.
  const Result few = Run(in + " --warmup-of external=5");
  ASSERT_EQ(few.code, 0) << few.err;
  EXPECT_EQ(Num(Modality(few, "external"), "scored_events"),
            Num(Modality(few, "external"), "events") - 5);
  EXPECT_EQ(Num(Modality(few, "laser"), "scored_events"),
            Num(Modality(all, "laser"), "scored_events"));
  EXPECT_EQ(Run(in + " --warmup-of external=-3").code, 2);
  EXPECT_EQ(Run(in + " --warmup-of external").code, 2);
  const Result alone = Run(in + " --drop sonar --drop external");
  ASSERT_EQ(alone.code, 0) << alone.err;
  EXPECT_EQ(Num(Modality(alone, "laser"), "cells"), Num(laser, "cells"));
  const Result bare = Run("--samples " + (csv / "samples.csv").string() + " --json");
  EXPECT_EQ(bare.code, 2);
  EXPECT_NE(bare.err.find("needs the beam geometry"), std::string::npos) << bare.err;
  const Result stray =
      Run("--carmen " + std::string(RATEM_SOURCE_DIR) +
          "/tests/data/carmen-extract.log.gz --geometry " + (csv / "geometry.csv").string());
  EXPECT_EQ(stray.code, 2);
  EXPECT_NE(stray.err.find("--geometry goes with --samples"), std::string::npos) << stray.err;
}

TEST_F(RatemSimCli, TableShowsThePapersFigure) {
  const Result r = Run("--scenario predictable --events 300 --warmup 30");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("approaching 100 % quickly"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("coverage"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("event-acc"), std::string::npos) << r.out;
}

TEST_F(RatemSimCli, TraceHasOneRowPerLocalEvent) {
  const fs::path trace = dir_ / "trace.csv";
  const Result r = Run("--scenario bifurcation --events 200 --json --trace " + trace.string());
  ASSERT_EQ(r.code, 0) << r.err;
  std::ifstream in(trace);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line,
            "t,modality,event,winner,activity,created,recognised,consolidated,predicted,hit,"
            "predicted_event,forecast_event,prediction_source,confidence");
  int rows = 0, hits = 0;
  while (std::getline(in, line)) {
    ++rows;
    std::vector<std::string> fields;
    std::stringstream ss(line);
    for (std::string f; std::getline(ss, f, ',');)
      fields.push_back(f);
    ASSERT_EQ(fields.size(), 14u) << line;
    hits += fields[9] == "1";
    // The confidence a result would publish for the standing prediction; 0 without one.
    const double confidence = std::stod(fields[13]);
    if (fields[8] == "1") {
      EXPECT_GT(confidence, 0.0) << line;
      EXPECT_LE(confidence, 1.0) << line;
    } else {
      EXPECT_EQ(confidence, 0.0) << line;
    }
  }
  EXPECT_EQ(rows, 400);
  EXPECT_GT(hits, 200);
}

TEST_F(RatemSimCli, EventsFileRunsAnyModalities) {
  std::string csv = "t,modality,event\n";
  for (int k = 0; k < 300; ++k) {
    csv += std::to_string(k) + ",laser," + std::to_string(k % 4) + "\n";
    csv += std::to_string(k) + ".5,ext," + std::to_string(k % 4) + "\n";
  }
  const fs::path f = Write("ev.csv", csv);
  const Result r = Run("--events-file " + f.string() + " --warmup 20 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const Json m = Modality(r, "laser");
  Modality(r, "ext");
  EXPECT_GE(Num(m, "hits"), 270);
}

// A file name is any bytes: the report escapes its control bytes, quote and
// backslash, and gives U+FFFD for a byte that is not UTF-8, instead of failing.
TEST_F(RatemSimCli, JsonReportOfAFileNameOfAnyBytesIsJson) {
  std::string csv = "t,modality,event\n";
  for (int k = 0; k < 50; ++k)
    csv += std::to_string(k) + ",A," + std::to_string(k % 5) + "\n";
  const fs::path f = Write("ev\x01\xff\"\\\t.csv", csv);
  const Result r = Run("--events-file '" + f.string() + "' --json");
  ASSERT_EQ(r.code, 0) << r.err;
  std::string expected = f.string();
  expected.replace(expected.find('\xff'), 1, "\xef\xbf\xbd");
  EXPECT_EQ(Report(r).at("source"), expected) << r.out;
  const std::string escaped = std::string(R"(ev\u0001)") + "\xef\xbf\xbd" + R"(\"\\\t.csv)";
  EXPECT_NE(r.out.find(escaped), std::string::npos) << r.out;
  EXPECT_EQ(Num(Modality(r, "A"), "events"), 50);
}

TEST_F(RatemSimCli, SameSeedSameOutput) {
  const Result a = Run("--scenario random --seed 11 --events 500 --json");
  const Result b = Run("--scenario random --seed 11 --events 500 --json");
  const Result c = Run("--scenario random --seed 12 --events 500 --json");
  EXPECT_EQ(a.out, b.out);
  EXPECT_NE(a.out, c.out);
}

TEST_F(RatemSimCli, BadEventsFilesNameFileAndLine) {
  const struct {
    const char* text;
    const char* where;
  } cases[] = {
      {"t,sensor,event\n0,a,1\n", ":1:"},           // unknown column
      {"t,modality,event\n1,a,1\n0,a,2\n", ":3:"},  // unsorted times
      {"t,modality,event\n0,a,1\n1,a,x\n", ":3:"},  // non-numeric event
  };
  int i = 0;
  for (const auto& c : cases) {
    const fs::path f = Write("bad" + std::to_string(i++) + ".csv", c.text);
    const Result r = Run("--events-file " + f.string());
    EXPECT_NE(r.code, 0) << c.text;
    EXPECT_NE(r.err.find(f.string() + c.where), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty());
  }
  const Result missing = Run("--events-file " + (dir_ / "none.csv").string());
  EXPECT_NE(missing.code, 0);
  EXPECT_NE(missing.err.find("none.csv"), std::string::npos) << missing.err;
}

TEST_F(RatemSimCli, ConfigFileAndOverrides) {
  const fs::path good = Write("good.toml", "[mapping]\nt_pmax_s = 0.12\n[fusion]\nc_l = 0.2\n");
  EXPECT_EQ(Run("--events 100 --config " + good.string()).code, 0);
  const fs::path typo = Write("typo.toml", "[mapping]\n\nt_pmax = 0.12\n");
  Result r = Run("--events 100 --config " + typo.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("typo.toml:3"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("mapping.t_pmax"), std::string::npos) << r.err;
  const fs::path invalid = Write("invalid.toml", "[mapping]\nc_a = 0.5\n");
  r = Run("--events 100 --config " + invalid.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("invalid.toml"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("mapping.c_a"), std::string::npos) << r.err;
  r = Run("--events 100 --fusion.c_l=0.9");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("fusion.c_l"), std::string::npos) << r.err;
  r = Run("--events 100 --config " + (dir_ / "absent.toml").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("absent.toml"), std::string::npos) << r.err;
  r = Run("--scenario bogus");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--scenario"), std::string::npos) << r.err;
}

// The [scenario] keys: from a file and as flags, below the short flags; a bad
// value names the key, with file and line.
TEST_F(RatemSimCli, ScenarioKeysFromFileAndFlags) {
  const std::string flags = Run("--scenario bifurcation --events 400 --lag 0.5 --json").out;
  const fs::path file = Write("s.toml", "[scenario]\nscenario = \"bifurcation\"\n\nevents = 400\n");
  Result r = Run("--config " + file.string() + " --scenario.lag=0.5 --json");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, flags);
  EXPECT_EQ(Num(Modality(r, "A"), "events"), 400);
  r = Run("--config " + file.string() + " --events 300 --json");
  EXPECT_EQ(Num(Modality(r, "A"), "events"), 300);  // the short flag wins
  const fs::path bad = Write("bad.toml", "[scenario]\nevents = 10\nlag = -1\n");
  r = Run("--config " + bad.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("bad.toml:3: key 'scenario.lag': must be >= 0"), std::string::npos) << r.err;
  r = Run("--scenario.scenario=zigzag");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("command line: key 'scenario.scenario'"), std::string::npos) << r.err;
  r = Run("--print-keys");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("scenario.events = 3000  # integer"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("mapping.c_a = "), std::string::npos) << r.out;
}

TEST_F(RatemSimCli, UsageErrorsExitWith2) {
  // README, "Exit codes": 2 for usage and configuration, 1 at run time.
  for (const char* args : {"--no-such-flag", "--events", "--events x", "--mapping.c_a",
                           "--mapping.c_a=x", "--maping.c_a=4", "--features laser",
                           "--precision laser=p", "--events-file a.csv --samples b.csv"}) {
    const Result r = Run(args);
    EXPECT_EQ(r.code, 2) << args << ": " << r.err;
    EXPECT_FALSE(r.err.empty()) << args;
  }
  EXPECT_EQ(Run("--events-file " + (dir_ / "none.csv").string()).code, 1);
  EXPECT_EQ(Run("--help").code, 0);
}

}  // namespace
