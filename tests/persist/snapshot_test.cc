#include "persist/snapshot.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <optional>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/options_error.h"
#include "snapshot.pb.h"
#include "world/world.h"

namespace ratem::persist {
namespace {

namespace fs = std::filesystem;
using Kind = SnapshotError::Kind;

node::NodeOptions Options(const std::string& name = "laser") {
  node::NodeOptions o;
  o.name = name;
  o.clustering.precision = 0.5;
  o.clustering.lambda = 0.2;
  return o;
}

// The builds that wrote the fixtures and printed the fingerprints below
// had mapping.sigma0_factor 0.5 by default (2.0 since 2026-12-22, docs/design.md
// 3g): their options are this build's with that value.
constexpr double kOldSigma0Factor = 0.5;
node::NodeOptions OldDefaults() {
  node::NodeOptions o;
  o.mapping.sigma0_factor = kOldSigma0Factor;
  return o;
}
node::NodeOptions OldBuildOptions(const std::string& name = "laser") {
  node::NodeOptions o = Options(name);
  o.mapping.sigma0_factor = kOldSigma0Factor;
  return o;
}

// A fresh directory under the system's temporary directory, removed at the end.
class TempDir {
 public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "ratem-snapshot-XXXXXX").string();
    const char* made = ::mkdtemp(pattern.data());
    if (made == nullptr)
      throw std::runtime_error("mkdtemp failed");
    path_ = made;
  }
  ~TempDir() {
    std::error_code ignored;
    fs::permissions(path_, fs::perms::owner_all, fs::perm_options::add, ignored);
    fs::remove_all(path_, ignored);
  }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }
  const fs::path& path() const { return path_; }

  // The names of the entries in the directory.
  std::set<std::string> Entries() const {
    std::set<std::string> names;
    for (const auto& entry : fs::directory_iterator(path_))
      names.insert(entry.path().filename().string());
    return names;
  }

 private:
  fs::path path_;
};

std::vector<char> ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void WriteBytes(const std::string& path, const std::vector<char>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// Feeds one pass of the inputs every test node sees: samples dwelling at four
// places (with a little seeded noise in place and timing), a discrete event,
// and an activation of the remote modality "sonar" after every local event.
class Script {
 public:
  explicit Script(unsigned seed) : rng_(seed) {}

  // Runs one pass on every node in `nodes` with identical inputs and returns
  // their outputs, one list per node.
  std::vector<std::vector<std::optional<node::StepOutput>>> Pass(
      const std::vector<node::ModalityNode*>& nodes) {
    std::vector<std::vector<std::optional<node::StepOutput>>> outputs(nodes.size());
    const Eigen::Vector2d places[] = {{0, 0}, {5, 0}, {5, 5}, {0, 5}};
    std::normal_distribution<double> noise(0.0, 0.02);
    std::uniform_real_distribution<double> step(0.2, 0.3);
    for (int p = 0; p < 4; ++p) {
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector2d sample = places[p] + Eigen::Vector2d(noise(rng_), noise(rng_));
        for (std::size_t i = 0; i < nodes.size(); ++i) {
          outputs[i].push_back(nodes[i]->OnSample(sample, t_).step);
          if (outputs[i].back())
            nodes[i]->OnRemoteActivation("sonar", 0, static_cast<std::uint64_t>(p), 0.9, t_ + 0.1);
        }
        t_ += step(rng_);
      }
    }
    for (std::size_t i = 0; i < nodes.size(); ++i)
      outputs[i].push_back(nodes[i]->OnEvent(1000, t_));
    t_ += 0.5;
    return outputs;
  }

 private:
  std::mt19937 rng_;
  Time t_ = 0.0;
};

node::ModalityNode TrainedNode(const node::NodeOptions& options, Script& script, int passes) {
  node::ModalityNode n(options);
  for (int i = 0; i < passes; ++i)
    script.Pass({&n});
  return n;
}

SnapshotData DataOf(const node::ModalityNode& n, double saved_at = 12.5) {
  return SnapshotData{n.name(), n.clustering().ExportState(), n.map().ExportState(), saved_at};
}

void ExpectLineEq(const mapping::DelayLine& a, const mapping::DelayLine& b) {
  EXPECT_EQ(a.delay, b.delay);
  EXPECT_EQ(a.sigma, b.sigma);
  EXPECT_EQ(a.rate, b.rate);
  EXPECT_EQ(a.weight, b.weight);
}

void ExpectStateEq(const clustering::ClusteringState& a, const clustering::ClusteringState& b) {
  ASSERT_EQ(a.cells.size(), b.cells.size());
  for (std::size_t i = 0; i < a.cells.size(); ++i) {
    EXPECT_EQ(a.cells[i].id, b.cells[i].id);
    EXPECT_EQ(a.cells[i].representative, b.cells[i].representative);
    EXPECT_EQ(a.cells[i].alpha, b.cells[i].alpha);
  }
  ASSERT_EQ(a.edges.size(), b.edges.size());
  for (std::size_t i = 0; i < a.edges.size(); ++i) {
    EXPECT_EQ(a.edges[i].from, b.edges[i].from);
    EXPECT_EQ(a.edges[i].to, b.edges[i].to);
    EXPECT_EQ(a.edges[i].weight, b.edges[i].weight);
  }
  EXPECT_EQ(a.precision, b.precision);
  EXPECT_EQ(a.winner, b.winner);
  EXPECT_EQ(a.next_id, b.next_id);
  EXPECT_EQ(a.removed, b.removed);
}

void ExpectRemoteEq(const mapping::MapState::RemoteReceptorState& a,
                    const mapping::MapState::RemoteReceptorState& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.activity, b.activity);
  EXPECT_EQ(a.last, b.last);
}

void ExpectCountersEq(const mapping::MapCounters& a, const mapping::MapCounters& b) {
  EXPECT_EQ(a.receptors_removed, b.receptors_removed);
  EXPECT_EQ(a.edges_removed, b.edges_removed);
  EXPECT_EQ(a.evictions, b.evictions);
  EXPECT_EQ(a.merges, b.merges);
  EXPECT_EQ(a.consolidations, b.consolidations);
  EXPECT_EQ(a.modalities_removed, b.modalities_removed);
  EXPECT_EQ(a.splits, b.splits);
}

// Every field of the two states, ids, use stamps and counters included.
void ExpectStateEq(const mapping::MapState& a, const mapping::MapState& b) {
  ASSERT_EQ(a.receptors.size(), b.receptors.size());
  for (std::size_t i = 0; i < a.receptors.size(); ++i) {
    EXPECT_EQ(a.receptors[i].id, b.receptors[i].id);
    EXPECT_EQ(a.receptors[i].event, b.receptors[i].event);
    EXPECT_EQ(a.receptors[i].activity, b.receptors[i].activity);
    EXPECT_EQ(a.receptors[i].last, b.receptors[i].last);
    EXPECT_EQ(a.receptors[i].warp, b.receptors[i].warp);
    EXPECT_EQ(a.receptors[i].used, b.receptors[i].used);
  }
  ASSERT_EQ(a.edges.size(), b.edges.size());
  for (std::size_t i = 0; i < a.edges.size(); ++i) {
    EXPECT_EQ(a.edges[i].source, b.edges[i].source);
    EXPECT_EQ(a.edges[i].target, b.edges[i].target);
    ExpectLineEq(a.edges[i].line, b.edges[i].line);
    EXPECT_EQ(a.edges[i].used, b.edges[i].used);
  }
  ASSERT_EQ(a.cross_edges.size(), b.cross_edges.size());
  for (std::size_t i = 0; i < a.cross_edges.size(); ++i) {
    EXPECT_EQ(a.cross_edges[i].modality, b.cross_edges[i].modality);
    EXPECT_EQ(a.cross_edges[i].source, b.cross_edges[i].source);
    EXPECT_EQ(a.cross_edges[i].target, b.cross_edges[i].target);
    ExpectLineEq(a.cross_edges[i].line, b.cross_edges[i].line);
    EXPECT_EQ(a.cross_edges[i].used, b.cross_edges[i].used);
  }
  ASSERT_EQ(a.modalities.size(), b.modalities.size());
  for (std::size_t i = 0; i < a.modalities.size(); ++i) {
    EXPECT_EQ(a.modalities[i].name, b.modalities[i].name);
    EXPECT_EQ(a.modalities[i].map_id, b.modalities[i].map_id);
    EXPECT_EQ(a.modalities[i].present, b.modalities[i].present);
    EXPECT_EQ(a.modalities[i].heard, b.modalities[i].heard);
    ASSERT_EQ(a.modalities[i].receptors.size(), b.modalities[i].receptors.size());
    for (std::size_t j = 0; j < a.modalities[i].receptors.size(); ++j)
      ExpectRemoteEq(a.modalities[i].receptors[j], b.modalities[i].receptors[j]);
    ASSERT_EQ(a.modalities[i].most_active.has_value(), b.modalities[i].most_active.has_value());
    if (a.modalities[i].most_active)
      ExpectRemoteEq(*a.modalities[i].most_active, *b.modalities[i].most_active);
  }
  EXPECT_EQ(a.winner, b.winner);
  EXPECT_EQ(a.last_created, b.last_created);
  EXPECT_EQ(a.previous_high, b.previous_high);
  EXPECT_EQ(a.last_event_time, b.last_event_time);
  ASSERT_EQ(a.carried.has_value(), b.carried.has_value());
  if (a.carried) {
    EXPECT_EQ(a.carried->receptor, b.carried->receptor);
    EXPECT_EQ(a.carried->event, b.carried->event);
    EXPECT_EQ(a.carried->expected, b.carried->expected);
    EXPECT_EQ(a.carried->score, b.carried->score);
    EXPECT_EQ(a.carried->tolerance, b.carried->tolerance);
    EXPECT_EQ(a.carried->support, b.carried->support);
    EXPECT_EQ(a.carried->total, b.carried->total);
  }
  EXPECT_EQ(a.orphans, b.orphans);
  EXPECT_EQ(a.history, b.history);
  ASSERT_EQ(a.calibration.size(), b.calibration.size());
  for (std::size_t i = 0; i < a.calibration.size(); ++i) {
    EXPECT_EQ(a.calibration[i].predictions, b.calibration[i].predictions) << i;
    EXPECT_EQ(a.calibration[i].hits, b.calibration[i].hits) << i;
  }
  EXPECT_EQ(a.next_id, b.next_id);
  EXPECT_EQ(a.clock, b.clock);
  ExpectCountersEq(a.counters, b.counters);
}

void ExpectStepEq(const std::optional<node::StepOutput>& a,
                  const std::optional<node::StepOutput>& b) {
  ASSERT_EQ(a.has_value(), b.has_value());
  if (!a)
    return;
  EXPECT_EQ(a->result.event, b->result.event);
  EXPECT_EQ(a->result.winner, b->result.winner);
  EXPECT_EQ(a->result.activity, b->result.activity);
  EXPECT_EQ(a->result.created, b->result.created);
  EXPECT_EQ(a->result.recognised, b->result.recognised);
  EXPECT_EQ(a->result.consolidated, b->result.consolidated);
  EXPECT_EQ(a->result.predicted, b->result.predicted);
  EXPECT_EQ(a->result.predicted_event, b->result.predicted_event);
  if (a->result.predicted) {
    EXPECT_EQ(a->result.predicted_source, b->result.predicted_source);
  }
  EXPECT_EQ(a->result.predicted_confidence, b->result.predicted_confidence);
  EXPECT_EQ(a->result.forecast_event, b->result.forecast_event);
  EXPECT_EQ(a->forecast, b->forecast);
  EXPECT_EQ(a->result.hit, b->result.hit);
  EXPECT_EQ(a->result.edges_created, b->result.edges_created);
  EXPECT_EQ(a->result.cross_edges_created, b->result.cross_edges_created);
  EXPECT_EQ(a->result.receptors_merged, b->result.receptors_merged);
  EXPECT_EQ(a->activation.receptor, b->activation.receptor);
  EXPECT_EQ(a->activation.activity, b->activation.activity);
  EXPECT_EQ(a->activation.time, b->activation.time);
  EXPECT_EQ(a->activation.map_id, b->activation.map_id);
  ASSERT_EQ(a->prediction.has_value(), b->prediction.has_value());
  if (a->prediction) {
    EXPECT_EQ(a->prediction->receptor, b->prediction->receptor);
    EXPECT_EQ(a->prediction->event, b->prediction->event);
    EXPECT_EQ(a->prediction->expected, b->prediction->expected);
    EXPECT_EQ(a->prediction->score, b->prediction->score);
    EXPECT_EQ(a->prediction->support, b->prediction->support);
    EXPECT_EQ(a->prediction->total, b->prediction->total);
    EXPECT_EQ(a->prediction->confidence, b->prediction->confidence);
  }
}

Kind LoadKind(const std::string& path, const node::NodeOptions& options) {
  try {
    LoadSnapshot(path, options);
  } catch (const SnapshotError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    return e.kind();
  }
  ADD_FAILURE() << "loaded " << path;
  return Kind::kWrite;
}

// The message of the refusal to load `path` under `options`, which must be
// one of kFingerprint.
std::string FingerprintRefusal(const std::string& path, const node::NodeOptions& options) {
  try {
    LoadSnapshot(path, options);
  } catch (const SnapshotError& e) {
    EXPECT_EQ(e.kind(), Kind::kFingerprint) << e.what();
    return e.what();
  }
  ADD_FAILURE() << "loaded " << path;
  return "";
}

Kind SaveKind(const std::string& path, const SnapshotData& data) {
  try {
    SaveSnapshot(path, data, ParametersFingerprint(Options()));
  } catch (const SnapshotError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    return e.kind();
  }
  ADD_FAILURE() << "saved " << path;
  return Kind::kNotFound;
}

TEST(SnapshotTest, SaveLoadRoundTripContinuesIdentically) {
  const TempDir dir;
  const node::NodeOptions options = Options();
  Script script(7);
  node::ModalityNode original = TrainedNode(options, script, 30);
  ASSERT_GE(original.clustering().cell_count(), 4u);
  ASSERT_GT(original.map().receptor_count(), 4u);
  ASSERT_GT(original.map().cross_edge_count(), 0u);
  ASSERT_TRUE(original.map().prediction().has_value());
  bool warped = false;
  for (std::size_t r = 0; r < original.map().receptor_count(); ++r)
    warped = warped || original.map().receptor(r).warp != 1.0;
  ASSERT_TRUE(warped);

  const std::string path = dir / "laser.snap";
  const SnapshotData saved = DataOf(original, 99.25);
  SaveSnapshot(path, saved, ParametersFingerprint(options));
  EXPECT_EQ(dir.Entries(), std::set<std::string>{"laser.snap"});

  const SnapshotData loaded = LoadSnapshot(path, options);
  EXPECT_EQ(loaded.modality, "laser");
  EXPECT_EQ(loaded.saved_at_s, 99.25);
  ExpectStateEq(loaded.clustering, saved.clustering);
  ExpectStateEq(loaded.map, saved.map);

  node::ModalityNode restored(options, loaded.clustering, loaded.map, loaded.map_id);
  ASSERT_TRUE(restored.map().prediction().has_value());
  EXPECT_EQ(restored.map().prediction()->receptor, original.map().prediction()->receptor);
  EXPECT_EQ(restored.map().prediction()->score, original.map().prediction()->score);
  std::size_t events = 0;
  for (int pass = 0; pass < 20; ++pass) {
    const auto outputs = script.Pass({&original, &restored});
    ASSERT_EQ(outputs[0].size(), outputs[1].size());
    for (std::size_t i = 0; i < outputs[0].size(); ++i) {
      ExpectStepEq(outputs[0][i], outputs[1][i]);
      events += outputs[0][i].has_value() ? 1 : 0;
    }
  }
  EXPECT_GE(events, 100u);
  ExpectStateEq(restored.clustering().ExportState(), original.clustering().ExportState());
  ExpectStateEq(restored.map().ExportState(), original.map().ExportState());
}

// A carried prediction keeps its evidence through the file (docs/design.md
// 3i), from which the restored map calibrates the confidence it publishes.
TEST(SnapshotTest, CarriedPredictionKeepsItsEvidence) {
  const TempDir dir;
  const node::NodeOptions options = Options();
  Script script(7);
  const node::ModalityNode original = TrainedNode(options, script, 30);
  SnapshotData saved = DataOf(original, 99.25);
  ASSERT_FALSE(saved.map.receptors.empty());
  const auto& r = saved.map.receptors.front();
  saved.map.carried = mapping::Prediction{
      r.id, r.event, 120.0, 2.5, 0.4, mapping::PredictionSource::kCarried, 3.0, 8.0};
  const std::string path = dir / "laser.snap";
  SaveSnapshot(path, saved, ParametersFingerprint(options));
  const SnapshotData loaded = LoadSnapshot(path, options);
  ASSERT_TRUE(loaded.map.carried.has_value());
  EXPECT_EQ(loaded.map.carried->support, 3.0);
  EXPECT_EQ(loaded.map.carried->total, 8.0);
  EXPECT_DOUBLE_EQ(mapping::EvidenceShare(*loaded.map.carried), 3.0 / 8.0);
  ExpectStateEq(loaded.map, saved.map);
}

// A map restored after its first event continues as the original: the
// restored map must not take its first receptor, which never had an input,
// for one that lost its input (the orphans are part of the state).
TEST(SnapshotTest, YoungMapRestoredContinuesIdentically) {
  const TempDir dir;
  const node::NodeOptions options = Options();
  node::ModalityNode original(options);
  original.OnEvent(0, 0.0);
  SaveSnapshot(dir / "s", DataOf(original), ParametersFingerprint(options));
  const SnapshotData loaded = LoadSnapshot(dir / "s", options);
  node::ModalityNode restored(options, loaded.clustering, loaded.map, loaded.map_id);
  Time t = 0.5;
  for (int i = 1; i < 40; ++i) {
    ExpectStepEq(original.OnEvent(i % 5, t), restored.OnEvent(i % 5, t));
    t += 0.5;
    if (HasFailure())
      FAIL() << "diverged at event " << i;
  }
  EXPECT_EQ(restored.map().receptor_count(), original.map().receptor_count());
}

TEST(SnapshotTest, EmptyNodeRoundTrips) {
  const TempDir dir;
  const node::NodeOptions options = Options("fresh");
  const node::ModalityNode n(options);
  SaveSnapshot(dir / "s", DataOf(n), ParametersFingerprint(options));
  const SnapshotData loaded = LoadSnapshot(dir / "s", options);
  EXPECT_TRUE(loaded.clustering.cells.empty());
  EXPECT_TRUE(loaded.map.receptors.empty());
  EXPECT_FALSE(loaded.map.last_event_time.has_value());
}

TEST(SnapshotTest, SaveReplacesAnExistingSnapshot) {
  const TempDir dir;
  const node::NodeOptions options = Options();
  Script script(3);
  node::ModalityNode n = TrainedNode(options, script, 2);
  const std::string path = dir / "s";
  SaveSnapshot(path, DataOf(n), ParametersFingerprint(options));
  script.Pass({&n});
  SaveSnapshot(path, DataOf(n), ParametersFingerprint(options));
  ExpectStateEq(LoadSnapshot(path, options).map, n.map().ExportState());
  EXPECT_EQ(dir.Entries(), std::set<std::string>{"s"});
}

TEST(SnapshotTest, FingerprintCoversEveryAlgorithmParameter) {
  const node::NodeOptions base = Options();
  const std::uint64_t reference = ParametersFingerprint(base).hash;
  EXPECT_EQ(ParametersFingerprint(Options()).hash, reference);

  std::vector<std::pair<std::string, std::function<void(node::NodeOptions&)>>> changes = {
      {"clustering.alpha0", [](auto& o) { o.clustering.alpha0 = 0.2; }},
      {"clustering.lambda", [](auto& o) { o.clustering.lambda = 0.3; }},
      {"clustering.precision", [](auto& o) { o.clustering.precision = 0.5000000001; }},
      {"clustering.epsilon", [](auto& o) { o.clustering.epsilon = 2.0; }},
      {"clustering.neighbours", [](auto& o) { o.clustering.neighbours = 4; }},
      {"clustering.h_alpha", [](auto& o) { o.clustering.h_alpha = 50.0; }},
      {"clustering.h_edge", [](auto& o) { o.clustering.h_edge = 10.0; }},
      {"clustering.t_edge", [](auto& o) { o.clustering.t_edge = 0.1; }},
      {"clustering.search", [](auto& o) { o.clustering.search = clustering::Search::kExact; }},
      {"clustering.precision auto", [](auto& o) { o.clustering.precision_auto = true; }},
      {"clustering.precision auto, auto_samples",
       [](auto& o) {
         o.clustering.precision_auto = true;
         o.clustering.auto_samples = 50;
       }},
      {"clustering.precision auto, auto_factor",
       [](auto& o) {
         o.clustering.precision_auto = true;
         o.clustering.auto_factor = 2.0;
       }},
      {"clustering.features sorted",
       [](auto& o) { o.clustering.features = clustering::Features::kSorted; }},
      {"clustering.features fft",
       [](auto& o) { o.clustering.features = clustering::Features::kFft; }},
      {"clustering.features fft, feature_bins",
       [](auto& o) {
         o.clustering.features = clustering::Features::kFft;
         o.clustering.feature_bins = 8;
       }},
      {"clustering.features histogram",
       [](auto& o) { o.clustering.features = clustering::Features::kHistogram; }},
      {"clustering.features histogram, feature_range",
       [](auto& o) {
         o.clustering.features = clustering::Features::kHistogram;
         o.clustering.feature_range = 3.0;
       }},
      {"clustering.features pairs",
       [](auto& o) { o.clustering.features = clustering::Features::kPairs; }},
      {"clustering.features pairs, scan_fov_deg",
       [](auto& o) {
         o.clustering.features = clustering::Features::kPairs;
         o.clustering.scan_fov_deg = 270.0;
       }},
      {"clustering.features pairs, feature_range",
       [](auto& o) {
         o.clustering.features = clustering::Features::kPairs;
         o.clustering.feature_range = 3.0;
       }},
      {"mapping.c_a", [](auto& o) { o.mapping.c_a = 3.5; }},
      {"mapping.epsilon", [](auto& o) { o.mapping.epsilon = 0.02; }},
      {"mapping.alpha_high", [](auto& o) { o.mapping.alpha_high = 0.85; }},
      {"mapping.alpha_low", [](auto& o) { o.mapping.alpha_low = 0.06; }},
      {"mapping.lambda0", [](auto& o) { o.mapping.lambda0 = 0.4; }},
      {"mapping.c_lambda", [](auto& o) { o.mapping.c_lambda = 0.9; }},
      {"mapping.lambda_min", [](auto& o) { o.mapping.lambda_min = 0.03; }},
      {"mapping.c_d", [](auto& o) { o.mapping.c_d = 0.2; }},
      {"mapping.t_pmax_s", [](auto& o) { o.mapping.t_pmax_s = 0.2; }},
      {"mapping.sigma0_factor", [](auto& o) { o.mapping.sigma0_factor = 0.3; }},
      {"mapping.c_t", [](auto& o) { o.mapping.c_t = 0.25; }},
      {"mapping.predict_strongest_wave",
       [](auto& o) { o.mapping.predict_strongest_wave = !o.mapping.predict_strongest_wave; }},
      {"mapping.repair_chains",
       [](auto& o) { o.mapping.repair_chains = !o.mapping.repair_chains; }},
      {"mapping.context_depth", [](auto& o) { o.mapping.context_depth = 4; }},
      {"mapping.context_depth 0", [](auto& o) { o.mapping.context_depth = 0; }},
      {"fusion.c_l", [](auto& o) { o.fusion.c_l = 0.2; }},
      {"fusion.c_m", [](auto& o) { o.fusion.c_m = 2.0; }},
  };
  std::set<std::uint64_t> seen = {reference};
  for (const auto& [name, change] : changes) {
    node::NodeOptions o = base;
    change(o);
    const Fingerprint fingerprint = ParametersFingerprint(o);
    EXPECT_EQ(HashParameters(fingerprint.parameters), fingerprint.hash) << name;
    const std::uint64_t f = fingerprint.hash;
    EXPECT_NE(f, reference) << name;
    EXPECT_TRUE(seen.insert(f).second) << name << " collides";
  }

  node::NodeOptions other = base;
  other.name = "sonar";
  other.h_window = 7;
  other.warmup = 30;
  EXPECT_EQ(ParametersFingerprint(other).hash, reference);
}

// ---------------------------------------------------------------------------
// Files edited at the protobuf level: the payload decoded, changed, encoded
// again under a correct header and CRC-32, as SaveSnapshot would write it.

std::uint32_t TestCrc32(const std::string& bytes) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (const char c : bytes) {
    crc ^= static_cast<unsigned char>(c);
    for (int k = 0; k < 8; ++k)
      crc = (crc & 1u) != 0 ? 0xEDB88320u ^ (crc >> 1) : crc >> 1;
  }
  return crc ^ 0xFFFFFFFFu;
}

// The header's format and the decoded payload of the snapshot file at `path`.
struct DecodedFile {
  std::uint32_t format = 0;
  Snapshot payload;
};

DecodedFile Decode(const std::string& path) {
  const std::vector<char> bytes = ReadBytes(path);
  if (bytes.size() < 24)
    throw std::runtime_error("short snapshot " + path);
  DecodedFile file;
  for (int i = 0; i < 4; ++i)
    file.format |= static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[8 + i])) << (8 * i);
  if (!file.payload.ParseFromArray(bytes.data() + 20, static_cast<int>(bytes.size() - 24)))
    throw std::runtime_error("undecodable snapshot " + path);
  return file;
}

void Encode(const std::string& path, const DecodedFile& file) {
  std::string payload;
  if (!file.payload.SerializeToString(&payload))
    throw std::runtime_error("cannot encode");
  std::string bytes = "RATEMSNP";
  const auto put = [&bytes](std::uint64_t value, int size) {
    for (int i = 0; i < size; ++i)
      bytes.push_back(static_cast<char>((value >> (8 * i)) & 0xFFu));
  };
  put(file.format, 4);
  put(payload.size(), 8);
  bytes += payload;
  put(TestCrc32(payload), 4);
  WriteBytes(path, std::vector<char>(bytes.begin(), bytes.end()));
}

class SnapshotFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    Script script(11);
    const node::ModalityNode n = TrainedNode(options_, script, 5);
    data_ = DataOf(n);
    SaveSnapshot(path_, data_, ParametersFingerprint(options_));
    bytes_ = ReadBytes(path_);
    ASSERT_GT(bytes_.size(), 100u);
  }

  const TempDir dir_;
  const node::NodeOptions options_ = Options();
  const std::string path_ = dir_ / "laser.snap";
  SnapshotData data_;
  std::vector<char> bytes_;
};

TEST_F(SnapshotFileTest, HeaderLayout) {
  EXPECT_EQ(std::string(bytes_.begin(), bytes_.begin() + 8), "RATEMSNP");
  static_assert(kSnapshotFormat == 5);
  EXPECT_EQ(bytes_[8], 5);
  EXPECT_EQ(bytes_[9], 0);
  EXPECT_EQ(bytes_[10], 0);
  EXPECT_EQ(bytes_[11], 0);
  std::uint64_t length = 0;
  for (int i = 0; i < 8; ++i)
    length |= static_cast<std::uint64_t>(static_cast<unsigned char>(bytes_[12 + i])) << (8 * i);
  EXPECT_EQ(length + 8 + 4 + 8 + 4, bytes_.size());
  EXPECT_EQ(Decode(path_).payload.format_version(), 5u);
}

TEST_F(SnapshotFileTest, FlippedPayloadByteIsCorrupt) {
  for (const std::size_t offset : {std::size_t{20}, bytes_.size() / 2, bytes_.size() - 5}) {
    std::vector<char> bad = bytes_;
    bad[offset] = static_cast<char>(bad[offset] ^ 0x10);
    WriteBytes(path_, bad);
    EXPECT_EQ(LoadKind(path_, options_), Kind::kCorrupt) << offset;
  }
  std::vector<char> bad = bytes_;
  bad.back() = static_cast<char>(bad.back() ^ 0x01);  // the checksum itself
  WriteBytes(path_, bad);
  EXPECT_EQ(LoadKind(path_, options_), Kind::kCorrupt);
}

TEST_F(SnapshotFileTest, TruncatedOrExtendedIsCorrupt) {
  for (const std::size_t size : {std::size_t{0}, std::size_t{7}, std::size_t{20}, std::size_t{23},
                                 bytes_.size() / 2, bytes_.size() - 1}) {
    WriteBytes(path_, std::vector<char>(bytes_.begin(), bytes_.begin() + size));
    EXPECT_EQ(LoadKind(path_, options_), Kind::kCorrupt) << size;
  }
  std::vector<char> longer = bytes_;
  longer.push_back(0);
  WriteBytes(path_, longer);
  EXPECT_EQ(LoadKind(path_, options_), Kind::kCorrupt);
}

TEST_F(SnapshotFileTest, WrongMagicIsCorrupt) {
  std::vector<char> bad = bytes_;
  bad[0] = 'X';
  WriteBytes(path_, bad);
  EXPECT_EQ(LoadKind(path_, options_), Kind::kCorrupt);
}

TEST_F(SnapshotFileTest, OtherFormatIsVersion) {
  // 0 was never a format; 6 and above are formats of a later build.
  for (const char format : {0, 6, 7}) {
    std::vector<char> bad = bytes_;
    bad[8] = format;
    WriteBytes(path_, bad);
    EXPECT_EQ(LoadKind(path_, options_), Kind::kVersion) << int{format};
  }
  // A format in a higher byte of the little-endian field.
  std::vector<char> bad = bytes_;
  bad[11] = 1;
  WriteBytes(path_, bad);
  EXPECT_EQ(LoadKind(path_, options_), Kind::kVersion);
  // A header that says 1 or 2 (formats this build reads) over a format-4
  // payload contradicts itself.
  for (const char format : {1, 2}) {
    bad = bytes_;
    bad[8] = format;
    WriteBytes(path_, bad);
    EXPECT_EQ(LoadKind(path_, options_), Kind::kCorrupt) << int{format};
  }
}

TEST_F(SnapshotFileTest, OtherParametersOrModalityIsFingerprint) {
  node::NodeOptions other = options_;
  other.mapping.c_t = 0.25;
  EXPECT_EQ(LoadKind(path_, other), Kind::kFingerprint);
  Fingerprint tampered = ParametersFingerprint(options_);
  tampered.hash ^= 1u;
  SaveSnapshot(path_, data_, tampered);
  EXPECT_EQ(LoadKind(path_, options_), Kind::kFingerprint);
  SaveSnapshot(path_, data_, ParametersFingerprint(options_));
  EXPECT_EQ(LoadKind(path_, Options("sonar")), Kind::kFingerprint);
  // Window and warm-up are not algorithm parameters.
  other = options_;
  other.h_window = 5;
  other.warmup = 3;
  EXPECT_NO_THROW(LoadSnapshot(path_, other));
}

TEST_F(SnapshotFileTest, StoresTheParametersItsFingerprintIsMadeOf) {
  const Fingerprint expected = ParametersFingerprint(options_);
  EXPECT_EQ(HashParameters(expected.parameters), expected.hash);
  const DecodedFile file = Decode(path_);
  EXPECT_EQ(file.payload.parameters_fingerprint(), expected.hash);
  std::vector<Parameter> stored;
  for (const ParameterEntry& p : file.payload.parameters())
    stored.push_back(Parameter{p.key(), p.value(), p.implied()});
  EXPECT_EQ(stored, expected.parameters);
  // As the config file names and spells them.
  const auto value = [&stored](const std::string& key) -> std::string {
    for (const Parameter& p : stored) {
      if (p.key == key)
        return p.value;
    }
    return "(absent)";
  };
  EXPECT_EQ(value("clustering.precision"), "0.5");
  EXPECT_EQ(value("clustering.lambda"), "0.2");
  EXPECT_EQ(value("clustering.search"), "partial");
  EXPECT_EQ(value("clustering.features"), "raw");
  EXPECT_EQ(value("mapping.alpha_high"), "0.8");
  EXPECT_EQ(value("mapping.repair_chains"), options_.mapping.repair_chains ? "true" : "false");
  EXPECT_EQ(value("fusion.c_l"), "0.3");
  EXPECT_EQ(value("clustering.max_cells"), "(absent)");  // a budget
  // The same parameters load, and saved again the file lists them again.
  EXPECT_NO_THROW(LoadSnapshot(path_, options_));
  const SnapshotFile read = ReadSnapshot(path_);
  EXPECT_EQ(read.fingerprint.hash, expected.hash);
  EXPECT_EQ(read.fingerprint.parameters, expected.parameters);
}

TEST_F(SnapshotFileTest, RefusalNamesEachOtherParameterWithBothValues) {
  node::NodeOptions other = options_;
  other.clustering.lambda = 0.3;
  other.mapping.alpha_high = 0.85;
  EXPECT_EQ(FingerprintRefusal(path_, other),
            "snapshot " + path_ +
                ": learned with other algorithm parameters: clustering.lambda 0.2 (snapshot) vs "
                "0.3 (now); mapping.alpha_high 0.8 (snapshot) vs 0.85 (now)");
  // Values the config spells as words.
  other = options_;
  other.clustering.search = clustering::Search::kExact;
  other.mapping.repair_chains = !options_.mapping.repair_chains;
  const auto word = [](bool b) { return std::string(b ? "true" : "false"); };
  EXPECT_EQ(FingerprintRefusal(path_, other),
            "snapshot " + path_ +
                ": learned with other algorithm parameters: clustering.search partial (snapshot) "
                "vs exact (now); mapping.repair_chains " +
                word(options_.mapping.repair_chains) + " (snapshot) vs " +
                word(other.mapping.repair_chains) + " (now)");
  // A parameter that only one side uses: "not used" on the other.
  other = options_;
  other.clustering.precision_auto = true;
  EXPECT_EQ(FingerprintRefusal(path_, other),
            "snapshot " + path_ +
                ": learned with other algorithm parameters: clustering.precision 0.5 (snapshot) "
                "vs auto (now); clustering.auto_samples not used (snapshot) vs 300 (now); "
                "clustering.auto_factor not used (snapshot) vs 1 (now)");
  // Another front end: the snapshot's raw, which its fingerprint implies.
  other = options_;
  other.clustering.features = clustering::Features::kPairs;
  other.clustering.scan_fov_deg = 270.0;
  EXPECT_EQ(FingerprintRefusal(path_, other),
            "snapshot " + path_ +
                ": learned with other algorithm parameters: clustering.features raw (snapshot) vs "
                "pairs (now); clustering.feature_bins not used (snapshot) vs 32 (now); "
                "clustering.feature_range not used (snapshot) vs 10 (now); "
                "clustering.scan_fov_deg not used (snapshot) vs 270 (now)");
  // The budgets, the window and the warm-up are not algorithm parameters.
  other = options_;
  other.clustering.max_cells = 100;
  other.mapping.max_receptors = 100;
  other.h_window = 5;
  EXPECT_NO_THROW(LoadSnapshot(path_, other));
}

TEST_F(SnapshotFileTest, ParametersOnlyTheSnapshotUsedAreNamed) {
  node::NodeOptions pairs = options_;
  pairs.clustering.features = clustering::Features::kPairs;
  SaveSnapshot(path_, data_, ParametersFingerprint(pairs));
  // 180 degrees, which the fingerprint leaves out, is named as well.
  node::NodeOptions wide = pairs;
  wide.clustering.scan_fov_deg = 360.0;
  EXPECT_EQ(FingerprintRefusal(path_, wide),
            "snapshot " + path_ +
                ": learned with other algorithm parameters: clustering.scan_fov_deg 180 "
                "(snapshot) vs 360 (now)");
  EXPECT_EQ(FingerprintRefusal(path_, options_),
            "snapshot " + path_ +
                ": learned with other algorithm parameters: clustering.features pairs (snapshot) "
                "vs raw (now); clustering.feature_bins 32 (snapshot) vs not used (now); "
                "clustering.feature_range 10 (snapshot) vs not used (now); "
                "clustering.scan_fov_deg 180 (snapshot) vs not used (now)");
}

// Snapshots written before the list (formats 1 to 4, and format 5 of the
// builds before it) are judged by the hash alone, as before; a refusal says
// that the parameters cannot be named.
TEST_F(SnapshotFileTest, ASnapshotWithoutTheListIsJudgedByItsFingerprint) {
  DecodedFile file = Decode(path_);
  ASSERT_GT(file.payload.parameters_size(), 20);
  file.payload.clear_parameters();
  Encode(path_, file);
  EXPECT_NO_THROW(LoadSnapshot(path_, options_));
  EXPECT_TRUE(ReadSnapshot(path_).fingerprint.parameters.empty());
  node::NodeOptions other = options_;
  other.mapping.c_t = 0.25;
  EXPECT_EQ(FingerprintRefusal(path_, other),
            "snapshot " + path_ +
                ": learned with other algorithm parameters (the snapshot predates the list of "
                "parameters in snapshots, so which differ is not known)");
}

TEST_F(SnapshotFileTest, AListThatIsNotItsFingerprintsNamesNothing) {
  Fingerprint tampered = ParametersFingerprint(options_);
  tampered.hash ^= 1u;
  SaveSnapshot(path_, data_, tampered);
  EXPECT_EQ(FingerprintRefusal(path_, options_),
            "snapshot " + path_ +
                ": learned with other algorithm parameters (the snapshot's list of parameters "
                "does not match its fingerprint)");
  // A list edited to another value under the right hash: the hash decides,
  // it loads; refused, it names nothing.
  DecodedFile file = Decode(path_);
  file.payload.set_parameters_fingerprint(ParametersFingerprint(options_).hash);
  file.payload.mutable_parameters(0)->set_value("7");
  Encode(path_, file);
  EXPECT_NO_THROW(LoadSnapshot(path_, options_));
  node::NodeOptions other = options_;
  other.mapping.c_t = 0.25;
  EXPECT_EQ(FingerprintRefusal(path_, other),
            "snapshot " + path_ +
                ": learned with other algorithm parameters (the snapshot's list of parameters "
                "does not match its fingerprint)");
}

TEST_F(SnapshotFileTest, MissingIsNotFound) {
  EXPECT_EQ(LoadKind(dir_ / "nothing.snap", options_), Kind::kNotFound);
  EXPECT_EQ(LoadKind(dir_ / "no-dir/nothing.snap", options_), Kind::kNotFound);
}

TEST_F(SnapshotFileTest, DirectoryIsUnreadable) {
  fs::create_directory(dir_ / "d");
  EXPECT_EQ(LoadKind(dir_ / "d", options_), Kind::kUnreadable);
}

TEST_F(SnapshotFileTest, InconsistentStateIsCorrupt) {
  SnapshotData bad = data_;
  bad.map.edges.push_back({0, 100000, {1.0, 0.1, 0.5, 1.0}});
  SaveSnapshot(path_, bad, ParametersFingerprint(options_));
  EXPECT_EQ(LoadKind(path_, options_), Kind::kCorrupt);

  bad = data_;
  bad.clustering.winner = 999999;
  SaveSnapshot(path_, bad, ParametersFingerprint(options_));
  EXPECT_EQ(LoadKind(path_, options_), Kind::kCorrupt);

  bad = data_;
  ASSERT_FALSE(bad.map.modalities.empty());
  ASSERT_FALSE(bad.map.modalities[0].receptors.empty());
  bad.map.modalities[0].receptors[0].last = std::numeric_limits<double>::infinity();
  SaveSnapshot(path_, bad, ParametersFingerprint(options_));
  EXPECT_EQ(LoadKind(path_, options_), Kind::kCorrupt);
}

// The calibration record of the confidence (docs/design.md 3i) is part of
// the file; counts that do not pair up or break its bounds are corrupt, and
// a file without a record (written before it) loads and starts one afresh.
TEST_F(SnapshotFileTest, CalibrationRecordIsCheckedAndMayBeAbsent) {
  ASSERT_EQ(data_.map.calibration.size(), mapping::kCalibrationBins);
  double predictions = 0.0;
  for (const mapping::CalibrationBin& b : data_.map.calibration)
    predictions += b.predictions;
  ASSERT_GT(predictions, 0.0);
  DecodedFile file = Decode(path_);
  EXPECT_EQ(file.payload.map().calibration_predictions_size(),
            static_cast<int>(mapping::kCalibrationBins));
  file.payload.mutable_map()->add_calibration_predictions(1.0);
  Encode(path_, file);
  EXPECT_EQ(LoadKind(path_, options_), Kind::kCorrupt);

  SnapshotData bad = data_;
  bad.map.calibration[3].hits = bad.map.calibration[3].predictions + 1.0;
  SaveSnapshot(path_, bad, ParametersFingerprint(options_));
  EXPECT_EQ(LoadKind(path_, options_), Kind::kCorrupt);
  bad = data_;
  bad.map.calibration[5].predictions = std::numeric_limits<double>::quiet_NaN();
  SaveSnapshot(path_, bad, ParametersFingerprint(options_));
  EXPECT_EQ(LoadKind(path_, options_), Kind::kCorrupt);
  bad = data_;
  bad.map.calibration.resize(4);
  SaveSnapshot(path_, bad, ParametersFingerprint(options_));
  EXPECT_EQ(LoadKind(path_, options_), Kind::kCorrupt);

  SaveSnapshot(path_, data_, ParametersFingerprint(options_));
  file = Decode(path_);
  file.payload.mutable_map()->clear_calibration_predictions();
  file.payload.mutable_map()->clear_calibration_hits();
  Encode(path_, file);
  const SnapshotData loaded = LoadSnapshot(path_, options_);
  EXPECT_TRUE(loaded.map.calibration.empty());
  const node::ModalityNode restored(options_, loaded.clustering, loaded.map, loaded.map_id);
  const std::vector<mapping::CalibrationBin> fresh = restored.map().ExportState().calibration;
  ASSERT_EQ(fresh.size(), mapping::kCalibrationBins);
  for (const mapping::CalibrationBin& b : fresh) {
    EXPECT_EQ(b.predictions, 0.0);
    EXPECT_EQ(b.hits, 0.0);
  }
}

TEST_F(SnapshotFileTest, InvalidOptionsThrowOptionsError) {
  node::NodeOptions bad = options_;
  bad.mapping.c_a = 0.5;
  EXPECT_THROW(LoadSnapshot(path_, bad), OptionsError);
}

TEST_F(SnapshotFileTest, SetAsideMovesTheFileToDistinctNames) {
  const std::string first = SetAside(path_);
  EXPECT_EQ(first.rfind(path_ + ".bad-", 0), 0u) << first;
  const std::string stamp = first.substr(path_.size() + 5);
  ASSERT_EQ(stamp.size(), 15u) << stamp;
  EXPECT_EQ(stamp[8], 'T');
  EXPECT_FALSE(fs::exists(path_));
  EXPECT_EQ(ReadBytes(first), bytes_);

  WriteBytes(path_, {'b', 'a', 'd'});
  const std::string second = SetAside(path_);
  EXPECT_NE(second, first);
  EXPECT_EQ(second.rfind(path_ + ".bad-", 0), 0u) << second;
  EXPECT_FALSE(fs::exists(path_));
  EXPECT_EQ(ReadBytes(first), bytes_);
  EXPECT_EQ(ReadBytes(second), (std::vector<char>{'b', 'a', 'd'}));

  WriteBytes(path_, {'x'});
  const std::string third = SetAside(path_);
  EXPECT_EQ(std::set<std::string>({first, second, third}).size(), 3u);
  EXPECT_EQ(dir_.Entries().size(), 3u);
}

TEST_F(SnapshotFileTest, SetAsideOfAMissingFileFails) {
  try {
    SetAside(dir_ / "nothing");
    FAIL();
  } catch (const SnapshotError& e) {
    EXPECT_EQ(e.kind(), Kind::kWrite);
  }
}

TEST_F(SnapshotFileTest, FailedSaveKeepsTheOldSnapshotAndLeavesNoTemporary) {
  Script script(12);
  const SnapshotData newer = DataOf(TrainedNode(options_, script, 8));
  const std::set<std::string> before = dir_.Entries();

  // A path in a missing directory.
  EXPECT_EQ(SaveKind(dir_ / "missing/laser.snap", newer), Kind::kWrite);
  // A path below a regular file.
  EXPECT_EQ(SaveKind(path_ + "/x", newer), Kind::kWrite);
  // A path that is a non-empty directory: the rename fails after the write.
  fs::create_directories(dir_ / "taken/inner");
  EXPECT_EQ(SaveKind(dir_ / "taken", newer), Kind::kWrite);
  EXPECT_TRUE(fs::is_directory(dir_ / "taken/inner"));
  fs::remove_all(dir_ / "taken");

  // A directory that is not writable (not enforced for root).
  fs::permissions(dir_.path(), fs::perms::owner_read | fs::perms::owner_exec);
  if (::access(dir_.path().c_str(), W_OK) != 0) {
    EXPECT_EQ(SaveKind(path_, newer), Kind::kWrite);
  }
  fs::permissions(dir_.path(), fs::perms::owner_all);

  EXPECT_EQ(dir_.Entries(), before);
  EXPECT_EQ(ReadBytes(path_), bytes_);
  ExpectStateEq(LoadSnapshot(path_, options_).map, data_.map);
}

// ---------------------------------------------------------------------------
// A real format-1 snapshot, written by the code of commit 381332b (the last
// before format 2) with a throwaway program linked against that build's
// libratem_persist, libratem_node, libratem_clustering, libratem_mapping,
// libratem_metrics and libratem_proto; see tests/data/README.md. Options:
// Options() above, i.e. the defaults of that build with name "laser",
// clustering.precision 0.5 and clustering.lambda 0.2. Fed, from t = 0: 16
// passes; pass q visits the places (0,0) (5,0) (5,5) (0,5) (10,0) (10,5)
// (indices 0..5) in the order 0 1 2 3 4 5 (q even) or 0 3 2 1 5 4 (q odd),
// 3 samples per place, sample k at place p offset by (j, -j) with
// j = 0.01 * ((7q + 3p + 5k) mod 5 - 2), and t advanced by
// 0.25 * (1 + 0.1 * (q mod 3 - 1)) + 0.01 k after each sample; after every
// sample that made an event, OnRemoteActivation("sonar", p, 0.9, t + 0.1);
// at the end of a pass OnEvent(1000, t), then t += 0.5. Saved with
// saved_at_s 42.5 and the old ParametersFingerprint(Options()). The old
// build reported 6 cells, 12 cell edges, 15 receptors, 16 internal edges,
// 12 cross edges and 1 modality.
const std::string kV1Fixture = std::string(RATEM_SOURCE_DIR) + "/tests/data/snapshot-v1-laser.snp";

// ParametersFingerprint(Options()) as printed by the build of commit 381332b
// (format 1) for the fixture above. A compatibility contract: every format-1
// file written with these options carries it, so ParametersFingerprint(o, 1)
// must keep computing it.
constexpr std::uint64_t kV1FingerprintOfOptions = 0xa090cd2b8799120dull;
// The same, printed by that build for default-constructed NodeOptions.
constexpr std::uint64_t kV1FingerprintOfDefaults = 0x91eee3399188a79eull;

TEST(SnapshotV1Test, FingerprintOfFormat1IsTheOldBuilds) {
  EXPECT_EQ(ParametersFingerprint(OldBuildOptions(), 1).hash, kV1FingerprintOfOptions);
  EXPECT_EQ(ParametersFingerprint(OldDefaults(), 1).hash, kV1FingerprintOfDefaults);
  EXPECT_EQ(Decode(kV1Fixture).payload.parameters_fingerprint(), kV1FingerprintOfOptions);
  // Formats 2 and 3 cover more parameters, so they differ.
  EXPECT_NE(ParametersFingerprint(OldBuildOptions()).hash, kV1FingerprintOfOptions);
  EXPECT_NE(ParametersFingerprint(OldBuildOptions(), 2).hash, kV1FingerprintOfOptions);
  EXPECT_NE(ParametersFingerprint(OldBuildOptions(), 3).hash, kV1FingerprintOfOptions);
}

TEST(SnapshotV1Test, FixtureIsARealFormat1File) {
  EXPECT_EQ(ReadBytes(kV1Fixture).size(), 2260u);  // as written; never regenerated
  const DecodedFile file = Decode(kV1Fixture);
  EXPECT_EQ(file.format, 1u);
  EXPECT_EQ(file.payload.format_version(), 1u);
  EXPECT_EQ(file.payload.modality(), "laser");
  EXPECT_EQ(file.payload.map_id(), 0u);
  EXPECT_EQ(file.payload.map().next_id(), 0u);  // unknown to format 1
  for (const Receptor& r : file.payload.map().receptors()) {
    EXPECT_EQ(r.id(), 0u);
    EXPECT_EQ(r.used(), 0u);
  }
}

TEST(SnapshotV1Test, FixtureLoadsWithIndexIds) {
  const node::NodeOptions options = OldBuildOptions();
  const SnapshotData data = LoadSnapshot(kV1Fixture, options);
  EXPECT_EQ(data.modality, "laser");
  EXPECT_EQ(data.saved_at_s, 42.5);
  EXPECT_EQ(data.map_id, 0u);

  EXPECT_EQ(data.clustering.cells.size(), 6u);
  EXPECT_EQ(data.clustering.edges.size(), 12u);
  EXPECT_EQ(data.clustering.next_id, 6u);
  EXPECT_EQ(data.clustering.removed, 0u);

  const mapping::MapState& map = data.map;
  ASSERT_EQ(map.receptors.size(), 15u);
  // The events of the receptors in file order, as the old build exported them.
  const std::vector<mapping::EventId> events = {0, 1, 2, 3, 4, 5, 1000, 0, 3, 2, 1, 5, 4, 1000, 1};
  for (std::size_t i = 0; i < map.receptors.size(); ++i) {
    EXPECT_EQ(map.receptors[i].id, i);
    EXPECT_EQ(map.receptors[i].event, events[i]) << i;
    EXPECT_EQ(map.receptors[i].used, 0u);
  }
  EXPECT_EQ(map.next_id, 15u);
  EXPECT_EQ(map.clock, 0u);
  ExpectCountersEq(map.counters, mapping::MapCounters{});
  EXPECT_TRUE(map.history.empty());  // unknown to format 1
  EXPECT_EQ(map.edges.size(), 16u);
  EXPECT_EQ(map.cross_edges.size(), 12u);
  for (const mapping::InternalEdge& e : map.edges) {
    EXPECT_LT(e.source, 15u);
    EXPECT_LT(e.target, 15u);
    EXPECT_EQ(e.used, 0u);
  }
  ASSERT_EQ(map.modalities.size(), 1u);
  EXPECT_EQ(map.modalities[0].name, "sonar");
  EXPECT_EQ(map.modalities[0].map_id, 0u);
  EXPECT_TRUE(map.modalities[0].present);
  EXPECT_EQ(map.modalities[0].heard, 0u);
  ASSERT_TRUE(map.winner.has_value());
  EXPECT_EQ(*map.winner, 13u);
  ASSERT_TRUE(map.last_event_time.has_value());
}

TEST(SnapshotV1Test, RestoredNodeKeepsRunning) {
  const node::NodeOptions options = OldBuildOptions();
  const SnapshotData data = LoadSnapshot(kV1Fixture, options);
  node::ModalityNode n(options, data.clustering, data.map, 0x77);
  EXPECT_EQ(n.map().receptor_count(), 15u);
  EXPECT_EQ(n.map().next_id(), 15u);
  EXPECT_EQ(n.map().cross_edge_count(), 12u);
  for (mapping::ReceptorId id = 0; id < 15; ++id)
    EXPECT_TRUE(n.map().HasReceptor(id)) << id;
  EXPECT_TRUE(n.map().prediction().has_value());

  Time t = *data.map.last_event_time + 1.0;
  // A place never seen: a new cell, a new event, a new receptor, named n.
  const auto fresh = n.OnSample(Eigen::Vector2d(20.0, 20.0), t).step;
  ASSERT_TRUE(fresh.has_value());
  EXPECT_EQ(fresh->result.event, 6);
  EXPECT_TRUE(fresh->result.created);
  EXPECT_EQ(fresh->result.winner, 15u);
  EXPECT_EQ(fresh->activation.map_id, 0x77u);
  EXPECT_EQ(n.map().next_id(), 16u);

  // The old route again, with "sonar" now naming its map (the restored
  // modality has none yet and takes the first one heard).
  const Eigen::Vector2d places[] = {{0, 0}, {5, 0}, {5, 5}, {0, 5}, {10, 0}, {10, 5}};
  std::size_t events = 0;
  std::size_t recognised = 0;
  for (int pass = 0; pass < 10; ++pass) {
    for (int p = 0; p < 6; ++p) {
      for (int k = 0; k < 3; ++k) {
        const auto out = n.OnSample(places[p], t).step;
        if (out) {
          ++events;
          recognised += out->result.recognised ? 1 : 0;
          if (out->result.created) {
            EXPECT_GE(out->result.winner, 16u);
          }
          n.OnRemoteActivation("sonar", 0x5eed, static_cast<std::uint64_t>(p), 0.9, t + 0.1);
        }
        t += 0.25;
      }
    }
    n.OnEvent(1000, t);
    t += 0.5;
  }
  EXPECT_GE(events, 60u);
  EXPECT_GT(recognised, 0u);
  for (const mapping::ReceptorId id : n.map().ReceptorIds())
    EXPECT_LT(id, n.map().next_id());
  const mapping::MapState after = n.map().ExportState();
  ASSERT_EQ(after.modalities.size(), 1u);
  EXPECT_EQ(after.modalities[0].map_id, 0x5eedu);
  EXPECT_EQ(n.map().counters().modalities_removed, 0u);
  EXPECT_GT(n.map().cross_edge_count(), 0u);

  // Saved again, it is a format-3 file that loads to the same state.
  const TempDir dir;
  SaveSnapshot(dir / "s", SnapshotData{n.name(), n.clustering().ExportState(), after, 1.0, 0x77},
               ParametersFingerprint(options));
  EXPECT_EQ(Decode(dir / "s").format, kSnapshotFormat);
  EXPECT_EQ(Decode(dir / "s").payload.format_version(), kSnapshotFormat);
  const SnapshotData again = LoadSnapshot(dir / "s", options);
  EXPECT_EQ(again.map_id, 0x77u);
  ExpectStateEq(again.clustering, n.clustering().ExportState());
  ExpectStateEq(again.map, after);
}

TEST(SnapshotV1Test, OtherParametersOrModalityIsFingerprint) {
  const std::vector<std::pair<std::string, std::function<void(node::NodeOptions&)>>> changes = {
      {"clustering.precision", [](auto& o) { o.clustering.precision = 0.6; }},
      {"clustering.lambda", [](auto& o) { o.clustering.lambda = 0.3; }},
      {"clustering.search", [](auto& o) { o.clustering.search = clustering::Search::kExact; }},
      {"mapping.c_t", [](auto& o) { o.mapping.c_t = 0.25; }},
      {"mapping.alpha_high", [](auto& o) { o.mapping.alpha_high = 0.85; }},
      {"mapping.repair_chains",
       [](auto& o) { o.mapping.repair_chains = !o.mapping.repair_chains; }},
      {"fusion.c_l", [](auto& o) { o.fusion.c_l = 0.2; }},
  };
  for (const auto& [name, change] : changes) {
    node::NodeOptions o = OldBuildOptions();
    change(o);
    EXPECT_EQ(LoadKind(kV1Fixture, o), Kind::kFingerprint) << name;
    // Format 1 listed no parameters: which differ cannot be named.
    EXPECT_EQ(FingerprintRefusal(kV1Fixture, o),
              "snapshot " + kV1Fixture +
                  ": learned with other algorithm parameters (the snapshot predates the list of "
                  "parameters in snapshots, so which differ is not known)")
        << name;
  }
  EXPECT_EQ(LoadKind(kV1Fixture, OldBuildOptions("sonar")), Kind::kFingerprint);

  // A fingerprint in the file that is not the one of these options.
  const TempDir dir;
  DecodedFile file = Decode(kV1Fixture);
  file.payload.set_parameters_fingerprint(kV1FingerprintOfOptions ^ 1u);
  Encode(dir / "s", file);
  EXPECT_EQ(LoadKind(dir / "s", OldBuildOptions()), Kind::kFingerprint);
  // Re-encoded unchanged, it loads: the editing keeps the file valid.
  file.payload.set_parameters_fingerprint(kV1FingerprintOfOptions);
  Encode(dir / "s", file);
  EXPECT_NO_THROW(LoadSnapshot(dir / "s", OldBuildOptions()));
}

TEST(SnapshotV1Test, ParametersFormat1DidNotKnowDoNotCount) {
  // A format-1 map was learned before these existed; they bound or steer
  // what the map does from now on.
  node::NodeOptions o = OldBuildOptions();
  o.mapping.tau_min = 0.8;
  o.mapping.tau_max = 1.5;
  o.mapping.edge_min_weight = 0.1;
  o.mapping.consolidate = false;
  o.mapping.max_receptors = 16;
  o.mapping.max_edges = 64;
  o.fusion.max_modalities = 4;
  EXPECT_EQ(ParametersFingerprint(o, 1).hash, kV1FingerprintOfOptions);
  const SnapshotData data = LoadSnapshot(kV1Fixture, o);
  // Warps restore inside the new bounds.
  const node::ModalityNode n(o, data.clustering, data.map, 0);
  for (const mapping::ReceptorId id : n.map().ReceptorIds()) {
    EXPECT_GE(n.map().receptor(id).warp, 0.8);
    EXPECT_LE(n.map().receptor(id).warp, 1.5);
  }
}

// ---------------------------------------------------------------------------
// Format 2: a bounded map that removed receptors, edges and cells, with
// remote maps named by id and a remote modality that left.

// Samples along three routes through eight places, a route chosen at random
// at the end of the last one, with seeded noise in place and timing; now and
// then a place never seen before and never seen again (its cell is stranded
// and deleted later) or a discrete event; after every local event, an
// activation of each remote modality in `remotes` that is on.
class RandomStream {
 public:
  struct Remote {
    std::string name;
    std::uint64_t map_id = 0;
    bool on = true;
  };

  explicit RandomStream(unsigned seed) : rng_(seed) {}

  // One sample (or discrete event) on every node in `nodes` with identical
  // inputs; the outputs, one per node.
  std::vector<std::optional<node::StepOutput>> Step(const std::vector<node::ModalityNode*>& nodes) {
    static constexpr int kRoutes[3][6] = {
        {0, 1, 2, 3, 4, 5}, {0, 4, 6, 2, 7, 5}, {1, 6, 3, 7, 0, 2}};
    std::uniform_int_distribution<int> percent(0, 99);
    std::normal_distribution<double> noise(0.0, 0.02);
    std::uniform_real_distribution<double> step(0.2, 0.3);
    std::uniform_real_distribution<double> activity(0.5, 1.0);
    if (dwell_ == 0) {
      dwell_ = 2 + percent(rng_) % 2;
      if (percent(rng_) < 4) {
        ++transients_;
        centre_ = Eigen::Vector2d(100.0 + 5.0 * transients_, 100.0);
        place_ = 100 + transients_;
      } else {
        if (position_ == 6) {
          route_ = percent(rng_) % 3;
          position_ = 0;
        }
        place_ = kRoutes[route_][position_++];
        centre_ = Eigen::Vector2d(5.0 * (place_ % 4), 5.0 * (place_ / 4));
      }
    }
    --dwell_;
    const Eigen::Vector2d sample = centre_ + Eigen::Vector2d(noise(rng_), noise(rng_));
    const bool discrete = percent(rng_) < 2;
    std::vector<double> activities;
    for (std::size_t i = 0; i < remotes.size(); ++i)
      activities.push_back(activity(rng_));

    std::vector<std::optional<node::StepOutput>> outputs;
    for (node::ModalityNode* n : nodes) {
      std::optional<node::StepOutput> out =
          discrete ? std::optional<node::StepOutput>(n->OnEvent(2000, t_))
                   : n->OnSample(sample, t_).step;
      if (out) {
        for (std::size_t i = 0; i < remotes.size(); ++i) {
          if (remotes[i].on) {
            n->OnRemoteActivation(remotes[i].name, remotes[i].map_id,
                                  static_cast<mapping::ReceptorId>(place_ + 10 * i), activities[i],
                                  t_ + 0.05);
          }
        }
      }
      outputs.push_back(std::move(out));
    }
    t_ += step(rng_);
    return outputs;
  }

  std::vector<Remote> remotes = {{"sonar", 0x5eed0001, true}, {"radar", 0xabcdef0000000002, true}};

 private:
  std::mt19937 rng_;
  Time t_ = 0.0;
  int dwell_ = 0;
  int route_ = 0;
  int position_ = 0;
  int place_ = 0;
  int transients_ = 0;
  Eigen::Vector2d centre_ = Eigen::Vector2d::Zero();
};

// Budgets small enough for the stream to hit both. (With max_receptors 16 or
// max_edges 48 this stream makes the map of this build lose every chain:
// once the receptor in the wave front is left without input, each receptor
// created after it is too, and goes.) h_edge 2 strands the cells of the
// one-off places soon enough for them to be deleted.
node::NodeOptions BoundedOptions() {
  node::NodeOptions o = Options();
  o.clustering.h_edge = 2.0;
  o.mapping.max_receptors = 32;
  o.mapping.max_edges = 100;
  return o;
}

constexpr std::uint64_t kLaserMap = 0x1a5e000000000042ull;

// A node trained on `stream` until its map evicted, with "radar" gone at the
// end.
node::ModalityNode BoundedNode(const node::NodeOptions& options, RandomStream& stream) {
  node::ModalityNode n(options, kLaserMap);
  for (int i = 0; i < 1500; ++i)
    stream.Step({&n});
  n.OnPeerLeft("radar");
  stream.remotes[1].on = false;
  for (int i = 0; i < 20; ++i)
    stream.Step({&n});
  return n;
}

SnapshotData BoundedData(const node::ModalityNode& n) {
  return SnapshotData{n.name(), n.clustering().ExportState(), n.map().ExportState(), 7.0,
                      n.map_id()};
}

TEST(SnapshotV2Test, RoundTripOfRemovalsIdsAndRemoteMaps) {
  const TempDir dir;
  const node::NodeOptions options = BoundedOptions();
  RandomStream stream(5);
  node::ModalityNode original = BoundedNode(options, stream);

  // The state is one that format 1 could not hold.
  const mapping::MapState state = original.map().ExportState();
  const mapping::MapCounters& counters = state.counters;
  ASSERT_GT(counters.evictions, 0u);
  ASSERT_GT(counters.receptors_removed, 0u);
  ASSERT_GT(counters.edges_removed, 0u);
  ASSERT_LE(state.receptors.size(), 32u);
  ASSERT_GT(state.next_id, state.receptors.size() + 32);
  // and still a map, not the remains of one.
  ASSERT_GE(state.receptors.size(), 16u);
  ASSERT_GE(state.edges.size(), 16u);
  ASSERT_GT(state.clock, 0u);
  ASSERT_GT(original.clustering().removed_count(), 0u);
  ASSERT_EQ(state.modalities.size(), 2u);
  for (const auto& m : state.modalities) {
    if (m.name == "sonar") {
      EXPECT_EQ(m.map_id, 0x5eed0001u);
      EXPECT_TRUE(m.present);
    } else {
      EXPECT_EQ(m.name, "radar");
      EXPECT_EQ(m.map_id, 0xabcdef0000000002u);
      EXPECT_FALSE(m.present);
    }
    EXPECT_GT(m.heard, 0u);
  }
  ASSERT_GT(state.cross_edges.size(), 0u);
  bool ids_have_gaps = false;
  for (std::size_t i = 0; i < state.receptors.size(); ++i)
    ids_have_gaps = ids_have_gaps || state.receptors[i].id >= state.receptors.size();
  ASSERT_TRUE(ids_have_gaps);
  std::set<std::uint64_t> stamps;
  for (const auto& r : state.receptors)
    stamps.insert(r.used);
  for (const auto& e : state.edges)
    stamps.insert(e.used);
  for (const auto& e : state.cross_edges)
    stamps.insert(e.used);
  ASSERT_GT(stamps.size(), state.receptors.size());  // distinct stamps of the use clock
  ASSERT_GE(*stamps.begin(), 1u);
  ASSERT_LE(*stamps.rbegin(), state.clock);

  const std::string path = dir / "laser.snap";
  const SnapshotData saved = BoundedData(original);
  SaveSnapshot(path, saved, ParametersFingerprint(options));
  const SnapshotData loaded = LoadSnapshot(path, options);
  EXPECT_EQ(loaded.map_id, kLaserMap);
  EXPECT_EQ(loaded.saved_at_s, 7.0);
  ExpectStateEq(loaded.clustering, saved.clustering);
  EXPECT_EQ(loaded.clustering.removed, original.clustering().removed_count());
  ExpectStateEq(loaded.map, saved.map);

  node::ModalityNode restored(options, loaded.clustering, loaded.map, loaded.map_id);
  EXPECT_EQ(restored.map_id(), kLaserMap);
  EXPECT_EQ(restored.map().next_id(), original.map().next_id());
  ExpectCountersEq(restored.map().counters(), original.map().counters());
  EXPECT_EQ(restored.status().cells_removed, original.status().cells_removed);
  // Re-exported at once, the restored map is the saved one.
  ExpectStateEq(restored.map().ExportState(), saved.map);
  ASSERT_EQ(restored.map().prediction().has_value(), original.map().prediction().has_value());
  if (original.map().prediction()) {
    EXPECT_EQ(restored.map().prediction()->receptor, original.map().prediction()->receptor);
    EXPECT_EQ(restored.map().prediction()->score, original.map().prediction()->score);
  }
  // The forecast is derived from the map: the restored one makes the same.
  EXPECT_EQ(restored.map().forecast(), original.map().forecast());

  std::size_t events = 0;
  for (int i = 0; i < 900; ++i) {
    if (i == 300)  // "radar" comes back with its map
      stream.remotes[1].on = true;
    if (i == 600)  // "sonar" started a new map
      stream.remotes[0].map_id = 0x5eed0002;
    const auto outputs = stream.Step({&original, &restored});
    ExpectStepEq(outputs[0], outputs[1]);
    events += outputs[0].has_value() ? 1 : 0;
    if (HasFailure())
      FAIL() << "diverged at step " << i;
  }
  EXPECT_GE(events, 300u);
  EXPECT_GT(original.map().counters().modalities_removed, 0u);
  ExpectStateEq(restored.clustering().ExportState(), original.clustering().ExportState());
  ExpectStateEq(restored.map().ExportState(), original.map().ExportState());
}

// ParametersFingerprint(Options()) and ParametersFingerprint(NodeOptions{})
// as printed by the build of commit 510d2d9 (format 2, the last before
// format 3). A compatibility contract, as kV1FingerprintOfOptions is for
// format 1: every format-2 file written with these options carries it, so
// ParametersFingerprint(o, 2) must keep computing it.
constexpr std::uint64_t kV2FingerprintOfOptions = 0x01ad2eb33dd10ee1ull;
constexpr std::uint64_t kV2FingerprintOfDefaults = 0x415c6e9bd7f3c064ull;
// The same build's ParametersFingerprint(BoundedOptions()): the fingerprint
// of its file of BoundedNode(BoundedOptions()).
constexpr std::uint64_t kV2FingerprintOfBoundedOptions = 0x698b9e3e5fb015cdull;

// The options of a map that learns as the format-2 build's did: with
// mapping.context_depth 0 a new receptor is linked to every active one and
// no context is ever split, as in that build. (Checked once against that
// build: its file of BoundedNode(BoundedOptions()) is, byte for byte, the
// one WriteFormat2 writes of BoundedNode(Format2Options()).)
node::NodeOptions Format2Options() {
  node::NodeOptions o = BoundedOptions();
  o.mapping.context_depth = 0;
  o.mapping.sigma0_factor = kOldSigma0Factor;
  return o;
}

// The format-2 build's options at this build's context_depth, which format 2
// did not fingerprint: a format-2 file of Format2Options() loads with them.
node::NodeOptions Format2DeepOptions() {
  node::NodeOptions o = Format2Options();
  o.mapping.context_depth = BoundedOptions().mapping.context_depth;
  return o;
}

// Writes `data` as a format-2 file, by hand, as the format-2 build wrote it:
// header format 2, payload format_version 2, the format-2 fingerprint of
// Format2Options() (which leaves context_depth out), and neither the split
// counter nor the history, which format 2 did not have.
void WriteFormat2(const std::string& path, const SnapshotData& data) {
  SaveSnapshot(path, data, ParametersFingerprint(Format2Options()));
  DecodedFile file = Decode(path);
  file.format = 2;
  file.payload.set_format_version(2);
  file.payload.set_parameters_fingerprint(ParametersFingerprint(Format2Options(), 2).hash);
  file.payload.clear_parameters();  // listed since a build of format 5
  file.payload.mutable_map()->mutable_counters()->clear_splits();
  file.payload.mutable_map()->clear_history();
  Encode(path, file);
}

TEST(SnapshotV2Test, FingerprintOfFormat2IsTheOldBuilds) {
  EXPECT_EQ(ParametersFingerprint(OldBuildOptions(), 2).hash, kV2FingerprintOfOptions);
  EXPECT_EQ(ParametersFingerprint(OldDefaults(), 2).hash, kV2FingerprintOfDefaults);
  // Format 2 did not know context_depth: it does not count there.
  for (const int depth : {0, 1, 8, 64}) {
    node::NodeOptions o = OldBuildOptions();
    o.mapping.context_depth = depth;
    EXPECT_EQ(ParametersFingerprint(o, 2).hash, kV2FingerprintOfOptions) << depth;
  }
  // Format 3 covers context_depth, so it differs, and it is the default.
  EXPECT_NE(ParametersFingerprint(OldBuildOptions(), 3).hash, kV2FingerprintOfOptions);
  EXPECT_EQ(ParametersFingerprint(OldBuildOptions()).hash,
            ParametersFingerprint(OldBuildOptions(), 3).hash);
  EXPECT_NE(ParametersFingerprint(Format2Options(), 3).hash,
            ParametersFingerprint(BoundedOptions(), 3).hash);
}

// A format-2 file, written as the format-2 build wrote it, loads in this
// build: under the options it was learned with, or with this build's
// default context_depth, which format 2 did not fingerprint.
TEST(SnapshotV2Test, Format2FileStillLoads) {
  const TempDir dir;
  const node::NodeOptions learned = Format2Options();
  RandomStream stream(5);
  node::ModalityNode original = BoundedNode(learned, stream);
  const mapping::MapState state = original.map().ExportState();
  ASSERT_GT(state.counters.evictions, 0u);
  ASSERT_GT(state.counters.receptors_removed, 0u);
  ASSERT_EQ(state.counters.splits, 0u);
  ASSERT_GE(state.receptors.size(), 16u);
  ASSERT_EQ(state.modalities.size(), 2u);

  const std::string path = dir / "laser.snap";
  WriteFormat2(path, BoundedData(original));
  const DecodedFile file = Decode(path);
  ASSERT_EQ(file.format, 2u);
  ASSERT_EQ(file.payload.format_version(), 2u);
  ASSERT_EQ(file.payload.parameters_fingerprint(), kV2FingerprintOfBoundedOptions);
  ASSERT_EQ(file.payload.map().history_size(), 0);
  ASSERT_EQ(file.payload.map().counters().splits(), 0u);

  // What the file holds: the state without the history format 2 lacked.
  mapping::MapState expected = state;
  expected.history.clear();
  for (const node::NodeOptions& options : {learned, Format2DeepOptions()}) {
    SCOPED_TRACE("context_depth " + std::to_string(options.mapping.context_depth));
    const SnapshotData loaded = LoadSnapshot(path, options);
    EXPECT_EQ(loaded.modality, "laser");
    EXPECT_EQ(loaded.map_id, kLaserMap);
    EXPECT_EQ(loaded.saved_at_s, 7.0);
    ExpectStateEq(loaded.clustering, original.clustering().ExportState());
    ExpectStateEq(loaded.map, expected);
    const node::ModalityNode restored(options, loaded.clustering, loaded.map, loaded.map_id);
    EXPECT_EQ(restored.map_id(), kLaserMap);
    EXPECT_EQ(restored.map().next_id(), original.map().next_id());
    ExpectStateEq(restored.map().ExportState(), expected);
  }

  // Checked against the format-2 fingerprint: one of format 3 in a
  // format-2 file is of other parameters.
  DecodedFile other = file;
  other.payload.set_parameters_fingerprint(ParametersFingerprint(learned, 3).hash);
  Encode(dir / "other", other);
  EXPECT_EQ(LoadKind(dir / "other", learned), Kind::kFingerprint);
  // So is one of other format-2 parameters.
  node::NodeOptions changed = learned;
  changed.mapping.c_t = 0.25;
  EXPECT_EQ(LoadKind(path, changed), Kind::kFingerprint);

  // Restored as learned, the map continues as the original: the history it
  // lacks is never read without context splits.
  {
    const SnapshotData loaded = LoadSnapshot(path, learned);
    node::ModalityNode restored(learned, loaded.clustering, loaded.map, loaded.map_id);
    RandomStream copy = stream;
    std::size_t events = 0;
    for (int i = 0; i < 600; ++i) {
      const auto outputs = copy.Step({&original, &restored});
      ExpectStepEq(outputs[0], outputs[1]);
      events += outputs[0].has_value() ? 1 : 0;
      if (HasFailure())
        FAIL() << "diverged at step " << i;
    }
    EXPECT_GE(events, 200u);
    ExpectStateEq(restored.clustering().ExportState(), original.clustering().ExportState());
    ExpectStateEq(restored.map().ExportState(), original.map().ExportState());
  }

  // Restored with the default context_depth, it keeps learning, splits
  // contexts from now on, and saves as a format-3 file that loads.
  const node::NodeOptions options = Format2DeepOptions();
  const SnapshotData loaded = LoadSnapshot(path, options);
  node::ModalityNode n(options, loaded.clustering, loaded.map, loaded.map_id);
  const mapping::ReceptorId first_new = n.map().next_id();
  std::size_t events = 0;
  std::size_t created = 0;
  for (int i = 0; i < 600; ++i) {
    const auto out = stream.Step({&n})[0];
    if (!out)
      continue;
    ++events;
    if (out->result.created) {
      ++created;
      EXPECT_GE(out->result.winner, first_new);
    }
  }
  EXPECT_GE(events, 200u);
  EXPECT_GT(created, 0u);
  EXPECT_GT(n.map().counters().splits, 0u);
  for (const mapping::ReceptorId id : n.map().ReceptorIds())
    EXPECT_LT(id, n.map().next_id());
  const mapping::MapState after = n.map().ExportState();
  EXPECT_EQ(after.history.size(), static_cast<std::size_t>(options.mapping.context_depth) + 1);
  SaveSnapshot(dir / "again", BoundedData(n), ParametersFingerprint(options));
  EXPECT_EQ(Decode(dir / "again").format, kSnapshotFormat);
  const SnapshotData again = LoadSnapshot(dir / "again", options);
  ExpectStateEq(again.clustering, n.clustering().ExportState());
  ExpectStateEq(again.map, after);
}

// ---------------------------------------------------------------------------
// Format 3: the split counter and the history of winners, which the context
// split reads.

TEST(SnapshotV3Test, RoundTripOfSplitCounterAndHistory) {
  const TempDir dir;
  const node::NodeOptions options = BoundedOptions();
  ASSERT_EQ(options.mapping.context_depth, 8);
  RandomStream stream(5);
  node::ModalityNode original = BoundedNode(options, stream);
  // Trained on to the step before one that splits a context, found by a
  // scout: the same node on the same stream.
  {
    RandomStream scout_stream(5);
    node::ModalityNode scout = BoundedNode(options, scout_stream);
    ASSERT_EQ(scout.map().counters().splits, original.map().counters().splits);
    const std::uint64_t splits = scout.map().counters().splits;
    int ahead = 0;
    while (scout.map().counters().splits == splits) {
      ASSERT_LT(ahead, 5000) << "no context split";
      scout_stream.Step({&scout});
      ++ahead;
    }
    for (int i = 0; i + 1 < ahead; ++i)
      stream.Step({&original});
  }
  const mapping::MapState state = original.map().ExportState();
  ASSERT_GT(state.counters.splits, 0u);
  // The history is full: the winners of the last context_depth + 1 events,
  // the last of them the winner.
  ASSERT_EQ(state.history.size(), 9u);
  ASSERT_TRUE(state.winner.has_value());
  EXPECT_EQ(state.history.back(), *state.winner);
  for (const mapping::ReceptorId id : state.history)
    EXPECT_LT(id, state.next_id);
  ASSERT_GT(std::set<mapping::ReceptorId>(state.history.begin(), state.history.end()).size(), 1u);

  const std::string path = dir / "laser.snap";
  const SnapshotData saved = BoundedData(original);
  SaveSnapshot(path, saved, ParametersFingerprint(options));
  // In the file: MapCounters.splits and TemporalMap.history, oldest first.
  const DecodedFile file = Decode(path);
  EXPECT_EQ(file.format, kSnapshotFormat);
  EXPECT_EQ(file.payload.format_version(), kSnapshotFormat);
  EXPECT_EQ(file.payload.map().counters().splits(), state.counters.splits);
  EXPECT_EQ(std::vector<std::uint64_t>(file.payload.map().history().begin(),
                                       file.payload.map().history().end()),
            state.history);

  const SnapshotData loaded = LoadSnapshot(path, options);
  EXPECT_EQ(loaded.map.counters.splits, state.counters.splits);
  EXPECT_EQ(loaded.map.history, state.history);
  ExpectStateEq(loaded.clustering, saved.clustering);
  ExpectStateEq(loaded.map, saved.map);

  node::ModalityNode restored(options, loaded.clustering, loaded.map, loaded.map_id);
  EXPECT_EQ(restored.map().counters().splits, state.counters.splits);
  ExpectStateEq(restored.map().ExportState(), saved.map);

  // The next step splits a context. The split walks the history back to the
  // join: restored with it, the map splits as the original; restored
  // without it, it cannot.
  mapping::MapState forgetful = loaded.map;
  forgetful.history.clear();
  node::ModalityNode without(options, loaded.clustering, forgetful, loaded.map_id);
  {
    const auto outputs = stream.Step({&original, &restored, &without});
    ASSERT_TRUE(outputs[0].has_value());
    ExpectStepEq(outputs[0], outputs[1]);
    EXPECT_EQ(original.map().counters().splits, state.counters.splits + 1);
    EXPECT_EQ(restored.map().counters().splits, state.counters.splits + 1);
    EXPECT_EQ(without.map().counters().splits, state.counters.splits);
    ExpectStateEq(restored.map().ExportState(), original.map().ExportState());
  }
  // and continues as the original, splits included.
  std::size_t events = 0;
  for (int i = 0; i < 3000; ++i) {
    if (i == 300)  // "radar" comes back with its map
      stream.remotes[1].on = true;
    const auto outputs = stream.Step({&original, &restored});
    ExpectStepEq(outputs[0], outputs[1]);
    events += outputs[0].has_value() ? 1 : 0;
    if (HasFailure())
      FAIL() << "diverged at step " << i;
  }
  EXPECT_GE(events, 500u);
  EXPECT_GT(original.map().counters().splits, state.counters.splits + 1);
  ExpectStateEq(restored.clustering().ExportState(), original.clustering().ExportState());
  ExpectStateEq(restored.map().ExportState(), original.map().ExportState());

  // Format 3 fingerprints context_depth: a map split at depth 8 is not one
  // of depth 4 or 0.
  for (const int depth : {0, 4}) {
    node::NodeOptions other = options;
    other.mapping.context_depth = depth;
    EXPECT_EQ(LoadKind(path, other), Kind::kFingerprint) << depth;
  }
}

// A snapshot file of a bounded map (removals, remote maps named by id, a
// remote modality gone) in the format `format`: as SaveSnapshot writes it
// (3), or a format-2 file written by hand (see WriteFormat2) from a map that
// learned as the format-2 build did, without context splits.
class CorruptFileFixture : public ::testing::Test {
 protected:
  explicit CorruptFileFixture(std::uint32_t format) : format_(format) {}

  void SetUp() override {
    RandomStream stream(5);
    if (format_ == 2) {
      const node::ModalityNode n = BoundedNode(Format2Options(), stream);
      WriteFormat2(path_, BoundedData(n));
    } else {
      const node::ModalityNode n = BoundedNode(options_, stream);
      SaveSnapshot(path_, BoundedData(n), ParametersFingerprint(options_));
    }
    file_ = Decode(path_);
    ASSERT_EQ(file_.format, format_);
    ASSERT_EQ(file_.payload.format_version(), format_);
    const TemporalMap& map = file_.payload.map();
    ASSERT_GE(map.receptors_size(), 2);
    ASSERT_GT(map.edges_size(), 0);
    ASSERT_GT(map.cross_edges_size(), 0);
    if (format_ >= 3) {
      ASSERT_GE(map.history_size(), 2);
      ASSERT_GT(map.counters().splits(), 0u);
    } else {
      ASSERT_EQ(map.history_size(), 0);
      ASSERT_EQ(map.counters().splits(), 0u);
    }
    std::set<std::uint64_t> live;
    for (const Receptor& r : map.receptors())
      live.insert(r.id());
    for (std::uint64_t id = 0; id < map.next_id(); ++id) {
      if (!live.contains(id)) {
        removed_ = id;
        break;
      }
    }
    ASSERT_FALSE(live.contains(removed_));
    ASSERT_LT(removed_, map.next_id());
    // The editing itself keeps a file valid.
    Encode(path_, file_);
    ASSERT_NO_THROW(LoadSnapshot(path_, options_));
  }

  // `edit` applied to the decoded map, encoded again: the load's kind.
  Kind LoadEdited(const std::function<void(TemporalMap&)>& edit) {
    DecodedFile bad = file_;
    edit(*bad.payload.mutable_map());
    Encode(path_, bad);
    return LoadKind(path_, options_);
  }

  // The checks of every format from 2 on.
  void CheckDuplicateReceptorId() {
    EXPECT_EQ(
        LoadEdited([](TemporalMap& m) { m.mutable_receptors(1)->set_id(m.receptors(0).id()); }),
        Kind::kCorrupt);
  }

  void CheckReceptorIdAtOrAboveNextId() {
    EXPECT_EQ(LoadEdited([](TemporalMap& m) { m.mutable_receptors(0)->set_id(m.next_id()); }),
              Kind::kCorrupt);
    EXPECT_EQ(
        LoadEdited([](TemporalMap& m) { m.mutable_receptors(0)->set_id(m.next_id() + 1000); }),
        Kind::kCorrupt);
    // next_id lowered to the largest id.
    EXPECT_EQ(LoadEdited([](TemporalMap& m) {
                std::uint64_t largest = 0;
                for (const Receptor& r : m.receptors())
                  largest = std::max(largest, r.id());
                m.set_next_id(largest);
              }),
              Kind::kCorrupt);
  }

  void CheckMissingNextId() {
    // Formats 2 and 3 always write next_id; without it, the ids of removed
    // receptors above the largest live one could be given out again.
    EXPECT_EQ(LoadEdited([](TemporalMap& m) { m.clear_next_id(); }), Kind::kCorrupt);
    // One that new receptors would overflow: such a map loaded, and failed
    // with std::out_of_range once ids wrapped around to live ones.
    EXPECT_EQ(LoadEdited([](TemporalMap& m) { m.set_next_id(~std::uint64_t{0}); }), Kind::kCorrupt);
  }

  void CheckReferenceToARemovedReceptor() {
    const std::uint64_t gone = removed_;
    EXPECT_EQ(LoadEdited([gone](TemporalMap& m) { m.mutable_edges(0)->set_source(gone); }),
              Kind::kCorrupt);
    EXPECT_EQ(LoadEdited([gone](TemporalMap& m) { m.mutable_edges(0)->set_target(gone); }),
              Kind::kCorrupt);
    EXPECT_EQ(LoadEdited([gone](TemporalMap& m) { m.mutable_cross_edges(0)->set_target(gone); }),
              Kind::kCorrupt);
    EXPECT_EQ(LoadEdited([gone](TemporalMap& m) { m.set_winner(gone); }), Kind::kCorrupt);
    EXPECT_EQ(LoadEdited([gone](TemporalMap& m) { m.set_last_created(gone); }), Kind::kCorrupt);
    EXPECT_EQ(LoadEdited([gone](TemporalMap& m) { m.add_previous_high(gone); }), Kind::kCorrupt);
  }

  void CheckCrossEdgeOfAMissingModality() {
    EXPECT_EQ(
        LoadEdited([](TemporalMap& m) {
          m.mutable_cross_edges(0)->set_modality(static_cast<std::uint32_t>(m.modalities_size()));
        }),
        Kind::kCorrupt);
  }

  void CheckDuplicateModality() {
    EXPECT_EQ(LoadEdited([](TemporalMap& m) { *m.add_modalities() = m.modalities(0); }),
              Kind::kCorrupt);
  }

  const std::uint32_t format_;
  const TempDir dir_;
  const node::NodeOptions options_ = format_ == 2 ? Format2DeepOptions() : BoundedOptions();
  const std::string path_ = dir_ / "laser.snap";
  DecodedFile file_;
  std::uint64_t removed_ = 0;  // an id given out and removed
};

// A format-2 file, loaded by this build with its default context_depth.
class SnapshotV2CorruptTest : public CorruptFileFixture {
 protected:
  SnapshotV2CorruptTest() : CorruptFileFixture(2) {}
};

// A file of this build's format.
class SnapshotV5CorruptTest : public CorruptFileFixture {
 protected:
  SnapshotV5CorruptTest() : CorruptFileFixture(kSnapshotFormat) {}
};

TEST_F(SnapshotV2CorruptTest, DuplicateReceptorIdIsCorrupt) {
  CheckDuplicateReceptorId();
}
TEST_F(SnapshotV5CorruptTest, DuplicateReceptorIdIsCorrupt) {
  CheckDuplicateReceptorId();
}

TEST_F(SnapshotV2CorruptTest, ReceptorIdAtOrAboveNextIdIsCorrupt) {
  CheckReceptorIdAtOrAboveNextId();
}
TEST_F(SnapshotV5CorruptTest, ReceptorIdAtOrAboveNextIdIsCorrupt) {
  CheckReceptorIdAtOrAboveNextId();
}

TEST_F(SnapshotV2CorruptTest, MissingNextIdIsCorrupt) {
  CheckMissingNextId();
}
TEST_F(SnapshotV5CorruptTest, MissingNextIdIsCorrupt) {
  CheckMissingNextId();
}

TEST_F(SnapshotV2CorruptTest, ReferenceToARemovedReceptorIsCorrupt) {
  CheckReferenceToARemovedReceptor();
}
TEST_F(SnapshotV5CorruptTest, ReferenceToARemovedReceptorIsCorrupt) {
  CheckReferenceToARemovedReceptor();
}

TEST_F(SnapshotV2CorruptTest, CrossEdgeOfAMissingModalityIsCorrupt) {
  CheckCrossEdgeOfAMissingModality();
}
TEST_F(SnapshotV5CorruptTest, CrossEdgeOfAMissingModalityIsCorrupt) {
  CheckCrossEdgeOfAMissingModality();
}

TEST_F(SnapshotV2CorruptTest, DuplicateModalityIsCorrupt) {
  CheckDuplicateModality();
}
TEST_F(SnapshotV5CorruptTest, DuplicateModalityIsCorrupt) {
  CheckDuplicateModality();
}

TEST_F(SnapshotV5CorruptTest, HistoryIdAtOrAboveNextIdIsCorrupt) {
  EXPECT_EQ(LoadEdited([](TemporalMap& m) { m.set_history(0, m.next_id()); }), Kind::kCorrupt);
  EXPECT_EQ(LoadEdited([](TemporalMap& m) { m.add_history(m.next_id() + 1000); }), Kind::kCorrupt);
}

// The history outlives the receptors it names: a winner removed later (by
// eviction or a merge) only ends the walk of a context split.
TEST_F(SnapshotV5CorruptTest, HistoryOfARemovedReceptorLoads) {
  DecodedFile edited = file_;
  TemporalMap& m = *edited.payload.mutable_map();
  m.set_history(0, removed_);
  Encode(path_, edited);
  const SnapshotData loaded = LoadSnapshot(path_, options_);
  ASSERT_EQ(loaded.map.history.size(), static_cast<std::size_t>(m.history_size()));
  EXPECT_EQ(loaded.map.history[0], removed_);
  node::ModalityNode n(options_, loaded.clustering, loaded.map, loaded.map_id);
  EXPECT_EQ(n.map().ExportState().history, loaded.map.history);
}

TEST(SnapshotErrorTest, KindNames) {
  EXPECT_STREQ(SnapshotErrorKindName(Kind::kNotFound), "not_found");
  EXPECT_STREQ(SnapshotErrorKindName(Kind::kUnreadable), "unreadable");
  EXPECT_STREQ(SnapshotErrorKindName(Kind::kCorrupt), "corrupt");
  EXPECT_STREQ(SnapshotErrorKindName(Kind::kVersion), "version");
  EXPECT_STREQ(SnapshotErrorKindName(Kind::kFingerprint), "fingerprint");
  EXPECT_STREQ(SnapshotErrorKindName(Kind::kWrite), "write");
}

// A node whose precision "auto" chose keeps it across a restart: the chosen
// value is in the file (format 4), and the restored node goes on as the
// original. Saved while still choosing, it chooses again after the restart.
TEST(SnapshotTest, ChosenPrecisionRoundTrips) {
  const TempDir dir;
  node::NodeOptions options = Options();
  options.clustering.precision_auto = true;
  options.clustering.auto_samples = 20;
  Script script(11);
  node::ModalityNode calibrating(options);
  script.Pass({&calibrating});
  ASSERT_GT(calibrating.calibrating_samples(), 0u);
  SaveSnapshot(dir / "early", DataOf(calibrating), ParametersFingerprint(options));
  const SnapshotData early = LoadSnapshot(dir / "early", options);
  EXPECT_EQ(early.clustering.precision, std::nullopt);
  EXPECT_TRUE(early.clustering.cells.empty());

  node::ModalityNode original = TrainedNode(options, script, 30);
  ASSERT_TRUE(original.clustering().precision().has_value());
  const SnapshotData saved = DataOf(original);
  ASSERT_EQ(saved.clustering.precision, original.clustering().precision());
  SaveSnapshot(dir / "s", saved, ParametersFingerprint(options));
  EXPECT_TRUE(Decode(dir / "s").payload.clustering().has_precision());
  const SnapshotData loaded = LoadSnapshot(dir / "s", options);
  ExpectStateEq(loaded.clustering, saved.clustering);
  node::ModalityNode restored(options, loaded.clustering, loaded.map, loaded.map_id);
  EXPECT_EQ(restored.clustering().precision(), original.clustering().precision());
  for (int pass = 0; pass < 10; ++pass) {
    const auto outputs = script.Pass({&original, &restored});
    for (std::size_t i = 0; i < outputs[0].size(); ++i)
      ExpectStepEq(outputs[0][i], outputs[1][i]);
  }
  // The same file under a fixed precision is another parameter set.
  node::NodeOptions fixed = options;
  fixed.clustering.precision_auto = false;
  EXPECT_EQ(LoadKind(dir / "s", fixed), Kind::kFingerprint);
}

// A laser node on scan_match: its places (keyframes, edges with their
// relative poses, the tracking state) go through the file and the restored
// node continues exactly; a damaged place network is corrupt, and one
// loaded under other features is learned with other parameters.
class PlacesSnapshotTest : public ::testing::Test {
 protected:
  static node::NodeOptions PlaceOptions() {
    node::NodeOptions o;
    o.name = "laser";
    o.clustering.features = clustering::Features::kScanMatch;
    o.clustering.match_auto_scans = 30;
    o.clustering.hysteresis = 0.8;
    return o;
  }

  void SetUp() override {
    world::WorldOptions w;
    w.duration_s = 240;
    w.external = false;
    world::World sim(w);
    geometry_ = *sim.ScanGeometry(world::kLaser);
    while (const auto sample = sim.Next()) {
      if (sample->modality == world::kLaser)
        scans_.push_back({sample->t, sample->values});
    }
  }

  std::optional<node::StepOutput> Feed(node::ModalityNode& n, std::size_t i) {
    return n.OnSample(scans_[i].second, scans_[i].first, geometry_).step;
  }

  const TempDir dir_;
  const std::string path_ = dir_ / "laser.snp";
  scan::Geometry geometry_;
  std::vector<std::pair<double, Eigen::VectorXd>> scans_;
};

TEST_F(PlacesSnapshotTest, KeyframesRoundTripAndTheNodeContinuesExactly) {
  const node::NodeOptions options = PlaceOptions();
  node::ModalityNode original(options);
  const std::size_t half = scans_.size() / 2;
  for (std::size_t i = 0; i < half; ++i)
    Feed(original, i);
  const clustering::ClusteringState state = original.clustering().ExportState();
  ASSERT_TRUE(state.places);
  ASSERT_GT(state.places->cells.size(), 10u);
  ASSERT_GT(state.places->edges.size(), 10u);
  SaveSnapshot(path_, DataOf(original, 5.0), ParametersFingerprint(options));
  const SnapshotData loaded = LoadSnapshot(path_, options);
  ASSERT_TRUE(loaded.clustering.places);
  const clustering::PlaceState& a = *state.places;
  const clustering::PlaceState& b = *loaded.clustering.places;
  ASSERT_EQ(a.cells.size(), b.cells.size());
  for (std::size_t i = 0; i < a.cells.size(); ++i) {
    EXPECT_EQ(a.cells[i].id, b.cells[i].id);
    EXPECT_EQ(a.cells[i].ranges, b.cells[i].ranges);
    EXPECT_EQ(a.cells[i].geometry, b.cells[i].geometry);
    EXPECT_EQ(a.cells[i].used, b.cells[i].used);
  }
  ASSERT_EQ(a.edges.size(), b.edges.size());
  for (std::size_t i = 0; i < a.edges.size(); ++i) {
    EXPECT_EQ(a.edges[i].from, b.edges[i].from);
    EXPECT_EQ(a.edges[i].weight, b.edges[i].weight);
    EXPECT_EQ(a.edges[i].relative.theta, b.edges[i].relative.theta);
  }
  EXPECT_EQ(a.offset->x, b.offset->x);
  EXPECT_EQ(a.recent, b.recent);
  EXPECT_EQ(a.min_inliers, b.min_inliers);
  EXPECT_EQ(a.step.y, b.step.y);
  node::ModalityNode restored(options, loaded.clustering, loaded.map, loaded.map_id);
  std::size_t events = 0;
  for (std::size_t i = half; i < scans_.size(); ++i) {
    const auto x = Feed(original, i);
    const auto y = Feed(restored, i);
    ExpectStepEq(x, y);
    ASSERT_EQ(x.has_value(), y.has_value());
    if (x) {
      ++events;
      ASSERT_TRUE(x->alignment && y->alignment);
      EXPECT_EQ(x->alignment->dx_m, y->alignment->dx_m);
      EXPECT_EQ(x->alignment->quality, y->alignment->quality);
    }
  }
  EXPECT_GT(events, 30u);
}

TEST_F(PlacesSnapshotTest, ADamagedPlaceNetworkIsCorrupt) {
  const node::NodeOptions options = PlaceOptions();
  node::ModalityNode n(options);
  for (std::size_t i = 0; i < scans_.size() / 2; ++i)
    Feed(n, i);
  SaveSnapshot(path_, DataOf(n, 5.0), ParametersFingerprint(options));
  const DecodedFile file = Decode(path_);
  ASSERT_TRUE(file.payload.clustering().has_places());
  const auto edited = [&](const std::function<void(Places&)>& edit) {
    DecodedFile bad = file;
    edit(*bad.payload.mutable_clustering()->mutable_places());
    Encode(path_, bad);
    return LoadKind(path_, options);
  };
  Encode(path_, file);
  EXPECT_NO_THROW(LoadSnapshot(path_, options));
  EXPECT_EQ(edited([](Places& p) { p.mutable_cells(0)->set_ranges(2, std::nanf("")); }),
            Kind::kCorrupt);
  EXPECT_EQ(edited([](Places& p) { p.mutable_cells(0)->mutable_geometry()->set_increment_rad(0); }),
            Kind::kCorrupt);
  EXPECT_EQ(edited([](Places& p) { p.mutable_edges(0)->set_to(p.next_id() + 3); }), Kind::kCorrupt);
  EXPECT_EQ(edited([](Places& p) { p.mutable_edges(0)->set_weight(2.0); }), Kind::kCorrupt);
  EXPECT_EQ(edited([](Places& p) { p.clear_winner(); }), Kind::kCorrupt);
  EXPECT_EQ(edited([](Places& p) { p.set_min_inliers(-0.5); }), Kind::kCorrupt);
  EXPECT_EQ(edited([](Places& p) { p.mutable_step()->set_x(INFINITY); }), Kind::kCorrupt);
  // Places under a front end of vector cells: other parameters.
  node::NodeOptions pairs = options;
  pairs.clustering.features = clustering::Features::kSignedPairs;
  Encode(path_, file);
  EXPECT_EQ(LoadKind(path_, pairs), Kind::kFingerprint);
  // Another place radius, a configured beam geometry and another mapping
  // parameter: each named, with both values.
  node::NodeOptions other = options;
  other.clustering.place_radius_m = 1.5;
  other.clustering.scan_first_angle_deg = -90.0;
  other.clustering.scan_increment_deg = 0.5;
  other.clustering.scan_max_range_m = 8.0;
  other.mapping.alpha_high = 0.85;
  EXPECT_EQ(FingerprintRefusal(path_, other),
            "snapshot " + path_ +
                ": learned with other algorithm parameters: clustering.place_radius_m 1 "
                "(snapshot) vs 1.5 (now); clustering.scan_first_angle_deg unset (snapshot) vs -90 "
                "(now); clustering.scan_increment_deg unset (snapshot) vs 0.5 (now); "
                "clustering.scan_max_range_m unset (snapshot) vs 8 (now); mapping.alpha_high 0.8 "
                "(snapshot) vs 0.85 (now)");
}

}  // namespace
}  // namespace ratem::persist
