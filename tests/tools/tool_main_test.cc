// tools::AddPositiveOption, AddLogRateOption, ParseCommandLine, RunTool, PrintKeys,
// ParseCommandLineOrPrintKeys, AddSessionFlags, UnconfirmedHint and StopSignals: the skeleton of
// the tools' mains.

#include "tool_main.h"

#include <gtest/gtest.h>

#include <boost/asio.hpp>
#include <csignal>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli_checks.h"
#include "net/session.h"
#include "session_keys.h"

namespace {

using ratem::tools::kExitFailure;
using ratem::tools::kExitOk;
using ratem::tools::kExitUsage;

// ParseCommandLine of `args` (after the program's name) into an app with one
// option --n (an int) and the flag --print-keys.
std::optional<int> Parse(std::vector<std::string> args, int* n = nullptr,
                         const std::function<void()>& then = {}) {
  CLI::App app{"test"};
  int value = 0;
  bool keys = false;
  app.add_option("--n", value);
  ratem::tools::AddPrintKeysFlag(app, keys);
  args.insert(args.begin(), "tool");
  std::vector<char*> argv;
  for (std::string& a : args)
    argv.push_back(a.data());
  const auto code =
      ratem::tools::ParseCommandLine(app, static_cast<int>(argv.size()), argv.data(), "tool", then);
  if (n)
    *n = value;
  return code;
}

TEST(ToolMainTest, ParseCommandLineGoesOnOrSaysTheExitCode) {
  int n = 0;
  EXPECT_EQ(Parse({"--n", "3"}, &n), std::nullopt);
  EXPECT_EQ(n, 3);
  EXPECT_EQ(Parse({"--print-keys"}), std::nullopt);
  testing::internal::CaptureStdout();
  EXPECT_EQ(Parse({"--help"}), kExitOk);
  EXPECT_NE(testing::internal::GetCapturedStdout().find("--print-keys"), std::string::npos);
  testing::internal::CaptureStderr();
  EXPECT_EQ(Parse({"--n", "x"}), kExitUsage);
  EXPECT_EQ(Parse({"--nope"}), kExitUsage);
  testing::internal::GetCapturedStderr();
  // What runs after the parse (a config file's keys) fails as usage too.
  testing::internal::CaptureStderr();
  EXPECT_EQ(Parse({}, nullptr, [] { throw std::runtime_error("bad key"); }), kExitUsage);
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "tool: bad key\n");
}

TEST(ToolMainTest, RunToolMapsExceptionsToExitCodes) {
  EXPECT_EQ(ratem::tools::RunTool("tool", [] { return 7; }), 7);
  testing::internal::CaptureStderr();
  EXPECT_EQ(ratem::tools::RunTool("tool", []() -> int { throw ratem::tools::UsageError("u"); }),
            kExitUsage);
  EXPECT_EQ(ratem::tools::RunTool(
                "tool", []() -> int { throw ratem::tools::SessionUsageError("--accept"); }),
            kExitUsage);
  EXPECT_EQ(ratem::tools::RunTool("tool", []() -> int { throw std::runtime_error("r"); }),
            kExitFailure);
  // An invalid_argument that is not a UsageError is a failure, not usage.
  EXPECT_EQ(ratem::tools::RunTool("tool", []() -> int { throw std::invalid_argument("i"); }),
            kExitFailure);
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "tool: u\ntool: --accept\ntool: r\ntool: i\n");
}

struct Key {
  std::string key, default_text, type, help;
};
struct FakeSchema {
  std::vector<Key> Keys() const { return {{"a.b", "1", "int", "the b of a"}}; }
};

TEST(ToolMainTest, PrintKeysPrintsOneLinePerKey) {
  std::ostringstream out;
  EXPECT_EQ(ratem::tools::PrintKeys(FakeSchema{}, out), kExitOk);
  EXPECT_EQ(out.str(), "a.b = 1  # int: the b of a\n");
}

// ParseCommandLineOrPrintKeys of `args` (after the program's name) into an
// app with one option --n, with FakeSchema's keys; `ran` counts the `then`s.
std::optional<int> ParseOrPrintKeys(std::vector<std::string> args, int* ran) {
  CLI::App app{"test"};
  int value = 0;
  app.add_option("--n", value);
  args.insert(args.begin(), "tool");
  std::vector<char*> argv;
  for (std::string& a : args)
    argv.push_back(a.data());
  return ratem::tools::ParseCommandLineOrPrintKeys(app, static_cast<int>(argv.size()), argv.data(),
                                                   "tool", FakeSchema{}, [ran] { ++*ran; });
}

TEST(ToolMainTest, ParseCommandLineOrPrintKeysPrintsTheKeysAfterThen) {
  int ran = 0;
  EXPECT_EQ(ParseOrPrintKeys({"--n", "3"}, &ran), std::nullopt);
  EXPECT_EQ(ran, 1);
  testing::internal::CaptureStdout();
  EXPECT_EQ(ParseOrPrintKeys({"--print-keys"}, &ran), kExitOk);
  EXPECT_EQ(testing::internal::GetCapturedStdout(), "a.b = 1  # int: the b of a\n");
  EXPECT_EQ(ran, 2);
  testing::internal::CaptureStdout();
  EXPECT_EQ(ParseOrPrintKeys({"--help"}, &ran), kExitOk);
  EXPECT_NE(testing::internal::GetCapturedStdout().find("--print-keys"), std::string::npos);
  EXPECT_EQ(ran, 2);
  testing::internal::CaptureStderr();
  EXPECT_EQ(ParseOrPrintKeys({"--nope"}, &ran), kExitUsage);
  testing::internal::GetCapturedStderr();
}

TEST(ToolMainTest, AddSessionFlagsBindsTheThreeFlags) {
  CLI::App app{"test"};
  ratem::tools::SessionFlags flags;
  ratem::tools::AddSessionFlags(app, flags, "the key", "the identity");
  std::vector<std::string> args = {"tool",     "--key-file", "k",        "--identity", "i",
                                   "--accept", "a.pub",      "--accept", "b.pub"};
  std::vector<char*> argv;
  for (std::string& a : args)
    argv.push_back(a.data());
  EXPECT_EQ(ratem::tools::ParseCommandLine(app, static_cast<int>(argv.size()), argv.data(), "tool"),
            std::nullopt);
  EXPECT_EQ(flags.key_file, "k");
  EXPECT_EQ(flags.identity_file, "i");
  EXPECT_EQ(flags.accept_files, (std::vector<std::string>{"a.pub", "b.pub"}));
  EXPECT_EQ(flags.key_flag, "--key-file");
  EXPECT_EQ(app.get_option("--key-file")->get_description(), "the key");
  EXPECT_EQ(app.get_option("--identity")->get_description(), "the identity");
}

// Parses `args` (after the program's name) into `app`, quietly: true when
// the tool goes on.
bool Parses(CLI::App& app, std::vector<std::string> args) {
  args.insert(args.begin(), "tool");
  std::vector<char*> argv;
  for (std::string& a : args)
    argv.push_back(a.data());
  testing::internal::CaptureStderr();
  testing::internal::CaptureStdout();
  const std::optional<int> code =
      ratem::tools::ParseCommandLine(app, static_cast<int>(argv.size()), argv.data(), "tool");
  testing::internal::GetCapturedStdout();
  testing::internal::GetCapturedStderr();
  return !code;
}

TEST(ToolMainTest, AddPositiveOptionTakesNumbersAboveZeroAndShowsItsDefault) {
  for (const char* bad : {"0", "-1", "inf", "x"}) {
    CLI::App app{"test"};
    double v = 2.5;
    ratem::tools::AddPositiveOption(app, "--v", v, "a value");
    EXPECT_FALSE(Parses(app, {"--v", bad})) << bad;
  }
  CLI::App app{"test"};
  double v = 2.5;
  const CLI::Option* o = ratem::tools::AddPositiveOption(app, "--v", v, "a value");
  EXPECT_EQ(o->get_default_str(), "2.5");
  EXPECT_EQ(o->get_description(), "a value");
  EXPECT_TRUE(Parses(app, {"--v", "0.5"}));
  EXPECT_EQ(v, 0.5);
}

TEST(ToolMainTest, AddLogRateOptionIsRateAboveZero) {
  CLI::App app{"test"};
  double hz = 0.0;
  ratem::tools::AddLogRateOption(app, hz);
  EXPECT_TRUE(Parses(app, {"--rate", "12.5"}));
  EXPECT_EQ(hz, 12.5);
  CLI::App refusing{"test"};
  ratem::tools::AddLogRateOption(refusing, hz);
  EXPECT_FALSE(Parses(refusing, {"--rate", "0"}));
}

TEST(ToolMainTest, UnconfirmedHintSaysWhatTheHandshakesSay) {
  const ratem::tools::UnconfirmedWords words{
      .answered = "answered", .refused_before = "(", .refused_after = " refused)", .none = "none"};
  ratem::net::SessionCounters c;
  EXPECT_EQ(ratem::tools::UnconfirmedHint(c, words), "none");
  c.handshakes_refused = 3;
  EXPECT_EQ(ratem::tools::UnconfirmedHint(c, words), "(3 refused)");
  c.handshakes_answered = 1;
  EXPECT_EQ(ratem::tools::UnconfirmedHint(c, words), "answered");
  c.handshakes_completed = 1;
  EXPECT_EQ(ratem::tools::UnconfirmedHint(c, words), "");
}

TEST(ToolMainTest, StopSignalsCatchesSigintAndSigtermOnTheIoContext) {
  boost::asio::io_context io;
  std::vector<int> seen;
  {
    const ratem::tools::StopSignals signals(io, [&](int s) { seen.push_back(s); });
    EXPECT_EQ(signals.caught(), 0);
    std::raise(SIGINT);
    EXPECT_EQ(signals.caught(), 0);  // not before io runs its handlers
    io.poll();
    EXPECT_EQ(signals.caught(), SIGINT);
    std::raise(SIGTERM);
    io.poll();
    EXPECT_EQ(signals.caught(), SIGTERM);
  }
  EXPECT_EQ(seen, (std::vector<int>{SIGINT, SIGTERM}));
}

}  // namespace
