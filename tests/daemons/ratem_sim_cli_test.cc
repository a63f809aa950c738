// Runs the ratem-sim program as a user would and checks its interface.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;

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

  // The number after "key": in a flat JSON text, from position `from`.
  static double Field(const std::string& json, const std::string& key, std::size_t from = 0) {
    const std::size_t at = json.find("\"" + key + "\":", from);
    EXPECT_NE(at, std::string::npos) << key << " in " << json;
    if (at == std::string::npos)
      return -1;
    return std::strtod(json.c_str() + at + key.size() + 3, nullptr);
  }

  fs::path program_;
  fs::path dir_;
};

TEST_F(RatemSimCli, JsonReportHasEveryField) {
  const Result r = Run("--scenario bifurcation --seed 3 --events 1000 --warmup 500 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* key : {"name", "events", "predictions", "hits", "H", "recognised", "receptors",
                          "internal_edges", "cross_edges"}) {
    EXPECT_NE(r.out.find(std::string("\"") + key + "\":"), std::string::npos) << key;
  }
  const std::size_t b = r.out.find("\"name\":\"B\"");
  ASSERT_NE(r.out.find("\"name\":\"A\""), std::string::npos);
  ASSERT_NE(b, std::string::npos);
  EXPECT_EQ(Field(r.out, "events"), 1000);
  EXPECT_EQ(Field(r.out, "scored_events"), 500);
  const double hits = Field(r.out, "hits", b), predictions = Field(r.out, "predictions", b);
  EXPECT_GE(hits / predictions, 0.98);
  EXPECT_GT(Field(r.out, "cross_edges", b), 0);
}

TEST_F(RatemSimCli, TableShowsThePapersFigure) {
  const Result r = Run("--scenario predictable --events 300 --warmup 30");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("approaching 100 % quickly"), std::string::npos) << r.out;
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
            "predicted_event");
  int rows = 0, hits = 0;
  while (std::getline(in, line)) {
    ++rows;
    std::vector<std::string> fields;
    std::stringstream ss(line);
    for (std::string f; std::getline(ss, f, ',');)
      fields.push_back(f);
    ASSERT_EQ(fields.size(), 11u) << line;
    hits += fields[9] == "1";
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
  EXPECT_NE(r.out.find("\"name\":\"laser\""), std::string::npos);
  EXPECT_NE(r.out.find("\"name\":\"ext\""), std::string::npos);
  EXPECT_GE(Field(r.out, "hits"), 270);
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
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("typo.toml:3"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("mapping.t_pmax"), std::string::npos) << r.err;
  const fs::path invalid = Write("invalid.toml", "[mapping]\nc_a = 0.5\n");
  r = Run("--events 100 --config " + invalid.string());
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("invalid.toml"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("mapping.c_a"), std::string::npos) << r.err;
  r = Run("--events 100 --fusion.c_l=0.9");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("fusion.c_l"), std::string::npos) << r.err;
  r = Run("--events 100 --config " + (dir_ / "absent.toml").string());
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("absent.toml"), std::string::npos) << r.err;
  r = Run("--scenario bogus");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("--scenario"), std::string::npos) << r.err;
}

}  // namespace
