#include "persist/snapshot.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "common/options_error.h"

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
          outputs[i].push_back(nodes[i]->OnSample(sample, t_));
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
  EXPECT_EQ(a.winner, b.winner);
  EXPECT_EQ(a.next_id, b.next_id);
}

void ExpectStateEq(const mapping::MapState& a, const mapping::MapState& b) {
  ASSERT_EQ(a.receptors.size(), b.receptors.size());
  for (std::size_t i = 0; i < a.receptors.size(); ++i) {
    EXPECT_EQ(a.receptors[i].event, b.receptors[i].event);
    EXPECT_EQ(a.receptors[i].activity, b.receptors[i].activity);
    EXPECT_EQ(a.receptors[i].last, b.receptors[i].last);
    EXPECT_EQ(a.receptors[i].warp, b.receptors[i].warp);
  }
  ASSERT_EQ(a.edges.size(), b.edges.size());
  for (std::size_t i = 0; i < a.edges.size(); ++i) {
    EXPECT_EQ(a.edges[i].source, b.edges[i].source);
    EXPECT_EQ(a.edges[i].target, b.edges[i].target);
    ExpectLineEq(a.edges[i].line, b.edges[i].line);
  }
  ASSERT_EQ(a.cross_edges.size(), b.cross_edges.size());
  for (std::size_t i = 0; i < a.cross_edges.size(); ++i) {
    EXPECT_EQ(a.cross_edges[i].modality, b.cross_edges[i].modality);
    EXPECT_EQ(a.cross_edges[i].source, b.cross_edges[i].source);
    EXPECT_EQ(a.cross_edges[i].target, b.cross_edges[i].target);
    ExpectLineEq(a.cross_edges[i].line, b.cross_edges[i].line);
  }
  ASSERT_EQ(a.modalities.size(), b.modalities.size());
  for (std::size_t i = 0; i < a.modalities.size(); ++i) {
    EXPECT_EQ(a.modalities[i].name, b.modalities[i].name);
    ASSERT_EQ(a.modalities[i].receptors.size(), b.modalities[i].receptors.size());
    for (std::size_t j = 0; j < a.modalities[i].receptors.size(); ++j) {
      EXPECT_EQ(a.modalities[i].receptors[j].id, b.modalities[i].receptors[j].id);
      EXPECT_EQ(a.modalities[i].receptors[j].activity, b.modalities[i].receptors[j].activity);
      EXPECT_EQ(a.modalities[i].receptors[j].last, b.modalities[i].receptors[j].last);
    }
  }
  EXPECT_EQ(a.winner, b.winner);
  EXPECT_EQ(a.last_created, b.last_created);
  EXPECT_EQ(a.previous_high, b.previous_high);
  EXPECT_EQ(a.last_event_time, b.last_event_time);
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
  EXPECT_EQ(a->result.predicted, b->result.predicted);
  EXPECT_EQ(a->result.hit, b->result.hit);
  EXPECT_EQ(a->result.edges_created, b->result.edges_created);
  EXPECT_EQ(a->result.cross_edges_created, b->result.cross_edges_created);
  EXPECT_EQ(a->activation.receptor, b->activation.receptor);
  EXPECT_EQ(a->activation.activity, b->activation.activity);
  EXPECT_EQ(a->activation.time, b->activation.time);
  ASSERT_EQ(a->prediction.has_value(), b->prediction.has_value());
  if (a->prediction) {
    EXPECT_EQ(a->prediction->receptor, b->prediction->receptor);
    EXPECT_EQ(a->prediction->event, b->prediction->event);
    EXPECT_EQ(a->prediction->expected, b->prediction->expected);
    EXPECT_EQ(a->prediction->score, b->prediction->score);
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
  const std::uint64_t reference = ParametersFingerprint(base);
  EXPECT_EQ(ParametersFingerprint(Options()), reference);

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
      {"fusion.c_l", [](auto& o) { o.fusion.c_l = 0.2; }},
      {"fusion.c_m", [](auto& o) { o.fusion.c_m = 2.0; }},
  };
  std::set<std::uint64_t> seen = {reference};
  for (const auto& [name, change] : changes) {
    node::NodeOptions o = base;
    change(o);
    const std::uint64_t f = ParametersFingerprint(o);
    EXPECT_NE(f, reference) << name;
    EXPECT_TRUE(seen.insert(f).second) << name << " collides";
  }

  node::NodeOptions other = base;
  other.name = "sonar";
  other.h_window = 7;
  other.warmup = 30;
  EXPECT_EQ(ParametersFingerprint(other), reference);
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
  EXPECT_EQ(bytes_[8], 2);
  EXPECT_EQ(bytes_[9], 0);
  EXPECT_EQ(bytes_[10], 0);
  EXPECT_EQ(bytes_[11], 0);
  std::uint64_t length = 0;
  for (int i = 0; i < 8; ++i)
    length |= static_cast<std::uint64_t>(static_cast<unsigned char>(bytes_[12 + i])) << (8 * i);
  EXPECT_EQ(length + 8 + 4 + 8 + 4, bytes_.size());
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
  for (const char format : {0, 3, 7}) {
    std::vector<char> bad = bytes_;
    bad[8] = format;
    WriteBytes(path_, bad);
    EXPECT_EQ(LoadKind(path_, options_), Kind::kVersion) << int{format};
  }
  // A header that says 1 over a format-2 payload contradicts itself.
  std::vector<char> bad = bytes_;
  bad[8] = 1;
  WriteBytes(path_, bad);
  EXPECT_EQ(LoadKind(path_, options_), Kind::kCorrupt);
}

TEST_F(SnapshotFileTest, OtherParametersOrModalityIsFingerprint) {
  node::NodeOptions other = options_;
  other.mapping.c_t = 0.25;
  EXPECT_EQ(LoadKind(path_, other), Kind::kFingerprint);
  SaveSnapshot(path_, data_, ParametersFingerprint(options_) ^ 1u);
  EXPECT_EQ(LoadKind(path_, options_), Kind::kFingerprint);
  SaveSnapshot(path_, data_, ParametersFingerprint(options_));
  EXPECT_EQ(LoadKind(path_, Options("sonar")), Kind::kFingerprint);
  // Window and warm-up are not algorithm parameters.
  other = options_;
  other.h_window = 5;
  other.warmup = 3;
  EXPECT_NO_THROW(LoadSnapshot(path_, other));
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

TEST(SnapshotErrorTest, KindNames) {
  EXPECT_STREQ(SnapshotErrorKindName(Kind::kNotFound), "not_found");
  EXPECT_STREQ(SnapshotErrorKindName(Kind::kUnreadable), "unreadable");
  EXPECT_STREQ(SnapshotErrorKindName(Kind::kCorrupt), "corrupt");
  EXPECT_STREQ(SnapshotErrorKindName(Kind::kVersion), "version");
  EXPECT_STREQ(SnapshotErrorKindName(Kind::kFingerprint), "fingerprint");
  EXPECT_STREQ(SnapshotErrorKindName(Kind::kWrite), "write");
}

}  // namespace
}  // namespace ratem::persist
