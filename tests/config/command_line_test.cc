// One CLI11 pass over a program's arguments: --config FILE, every key as
// --KEY=VALUE or --KEY VALUE, the program's own options beside them.
#include "config/command_line.h"

#include <gtest/gtest.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

namespace ratem::config {
namespace {

struct Options {
  int count = 7;
  double alpha = 0.5;
  bool verbose = false;
  std::string name = "default";
  std::vector<std::string> peers = {"a:1"};
};

// A program with a schema, one option and one flag of its own.
struct Program {
  Options options;
  Schema schema;
  std::string config_file;
  std::string log_level = "info";
  bool json = false;
  CLI::App app{"test program"};
  std::unique_ptr<CommandLine> command_line;

  Program() {
    schema.Bind("node.count", &options.count, "number of receptors");
    schema.Bind("mapping.alpha", &options.alpha, "activity threshold");
    schema.Bind("node.verbose", &options.verbose, "log every event");
    schema.Bind("node.name", &options.name, "node name");
    schema.Bind("net.peers", &options.peers, "peer addresses, host:port");
    command_line = std::make_unique<CommandLine>(app, schema, &config_file, "TOML file");
    app.add_option("--log-level", log_level, "log level");
    app.add_flag("--json", json, "JSON output");
  }

  // Parses `args` (without the program name) and applies them.
  void Run(std::vector<std::string> args) {
    args.insert(args.begin(), "program");
    std::vector<const char*> argv;
    for (const std::string& a : args) {
      argv.push_back(a.c_str());
    }
    app.parse(static_cast<int>(argv.size()), argv.data());
    command_line->Apply();
  }
};

// The message of what running `args` throws, or "" if nothing.
std::string RunError(const std::vector<std::string>& args) {
  Program p;
  try {
    p.Run(args);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

class CommandLineTest : public testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::path(testing::TempDir()) / "ratem_command_line_test";
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string Write(const std::string& name, const std::string& text) {
    std::filesystem::path path = dir_ / name;
    std::ofstream(path, std::ios::binary) << text;
    return path.string();
  }

  std::filesystem::path dir_;
};

TEST_F(CommandLineTest, FlagsOverrideTheFileInBothForms) {
  const std::string file =
      Write("f.toml", "[node]\ncount = 4\nname = \"file\"\n[mapping]\nalpha = 0.1\n");
  for (const std::vector<std::string>& args : {
           std::vector<std::string>{"--node.count=11", "--config", file, "--node.name", "cli"},
           std::vector<std::string>{"--config=" + file, "--node.name=cli", "--node.count", "11"},
       }) {
    Program p;
    p.Run(args);
    EXPECT_EQ(p.config_file, file);
    EXPECT_EQ(p.options.count, 11);
    EXPECT_EQ(p.options.name, "cli");
    EXPECT_DOUBLE_EQ(p.options.alpha, 0.1);  // from the file
  }
}

TEST_F(CommandLineTest, TheProgramsOwnOptionsParseBesideTheKeys) {
  Program p;
  p.Run({"--json", "--mapping.alpha", "0.75", "--log-level=debug", "--node.verbose=true",
         "--node.count", "-2", "--node.name", ""});
  EXPECT_TRUE(p.json);
  EXPECT_EQ(p.log_level, "debug");
  EXPECT_DOUBLE_EQ(p.options.alpha, 0.75);
  EXPECT_TRUE(p.options.verbose);
  EXPECT_EQ(p.options.count, -2);
  EXPECT_EQ(p.options.name, "");
}

TEST_F(CommandLineTest, ARepeatedKeyWinsLastAndListsAppend) {
  const std::string file = Write("f.toml", "[net]\npeers = [\"file:1\", \"file:2\"]\n");
  Program p;
  p.Run({"--node.count=1", "--net.peers=127.0.0.1:7000", "--config", file, "--net.peers",
         "127.0.0.1:7001", "--node.count=2", "--net.peers=[\"h:1\", 'h:2']"});
  EXPECT_EQ(p.options.count, 2);
  EXPECT_EQ(p.options.peers,
            (std::vector<std::string>{"127.0.0.1:7000", "127.0.0.1:7001", "h:1", "h:2"}));
}

TEST_F(CommandLineTest, WithoutFlagsTheFileAlone) {
  const std::string file = Write("f.toml", "[net]\npeers = [\"file:1\"]\n");
  Program p;
  p.Run({"--config", file});
  EXPECT_EQ(p.options.peers, std::vector<std::string>{"file:1"});
  Program q;
  q.Run({});
  EXPECT_EQ(q.options.peers, std::vector<std::string>{"a:1"});
  EXPECT_EQ(q.options.count, 7);
}

TEST_F(CommandLineTest, UnknownKeysAreNamed) {
  EXPECT_EQ(RunError({"--net.lisen=1"}), "command line: unknown key 'net.lisen'");
  EXPECT_EQ(RunError({"--node.nam", "x"}),
            "command line: unknown key 'node.nam' (did you mean 'node.name'?)");
  // Even when the file has a mistake too: the command line is checked first.
  const std::string bad = Write("bad.toml", "[node]\ncount = \"x\"\n");
  EXPECT_EQ(RunError({"--config", bad, "--node.cont=1"}),
            "command line: unknown key 'node.cont' (did you mean 'node.count'?)");
}

TEST_F(CommandLineTest, OtherUnknownArgumentsAreCli11Errors) {
  Program p;
  EXPECT_THROW(p.Run({"--no-such-flag"}), CLI::ExtrasError);
  EXPECT_EQ(RunError({"stray", "--node.count=1"}),
            "The following argument was not expected: stray");
  EXPECT_EQ(RunError({"--", "--node.count=1", "x"}),
            "The following arguments were not expected: -- --node.count=1 x");
  Program help;
  EXPECT_THROW(help.Run({"--help"}), CLI::CallForHelp);
}

TEST_F(CommandLineTest, AKeyWithoutAValueIsAnError) {
  const std::string missing =
      "command line: key 'node.count': missing value (use --node.count=VALUE or --node.count "
      "VALUE; an empty one is --node.count '')";
  EXPECT_EQ(RunError({"--node.count"}), missing);
  EXPECT_EQ(RunError({"--node.count="}), missing);
  // The next option is not taken as the value.
  EXPECT_EQ(RunError({"--node.count", "--node.verbose=true"}), missing);
  EXPECT_EQ(RunError({"--node.count", "--json"}), missing);
}

TEST_F(CommandLineTest, BadValuesAndBadFilesNameTheKeyOrTheFile) {
  EXPECT_EQ(RunError({"--node.count=many"}),
            "command line: key 'node.count': expected a value of type integer, got 'many'");
  EXPECT_EQ(RunError({"--node.count", "1", "2"}), "The following argument was not expected: 2");
  const std::string bad = Write("bad.toml", "[node]\n\ncount = \"x\"\n");
  EXPECT_EQ(RunError({"--config", bad}),
            bad + ":3: key 'node.count': expected an integer, got string \"x\"");
  const std::string absent = (dir_ / "absent.toml").string();
  EXPECT_EQ(RunError({"--config", absent}), absent + ": cannot open: No such file or directory");
}

TEST_F(CommandLineTest, HelpListsEveryKeyWithTypeAndDefault) {
  Program p;
  const std::string help = p.app.help();
  EXPECT_NE(help.find("--config"), std::string::npos) << help;
  EXPECT_NE(help.find("Config keys"), std::string::npos) << help;
  EXPECT_NE(help.find("--node.count integer (default 7)"), std::string::npos) << help;
  EXPECT_NE(help.find("--net.peers array of strings (default [\"a:1\"])"), std::string::npos)
      << help;
  EXPECT_NE(help.find("number of receptors"), std::string::npos) << help;
  EXPECT_EQ(help.find('\0'), std::string::npos);
}

}  // namespace
}  // namespace ratem::config
