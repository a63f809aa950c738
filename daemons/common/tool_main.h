#pragma once

// The skeleton every tool's main shares: its exit codes, the command line's
// parse with --help and usage errors, --print-keys, and SIGINT/SIGTERM.

#include <CLI/CLI.hpp>
#include <boost/asio.hpp>
#include <functional>
#include <iostream>
#include <optional>
#include <stdexcept>
#include <string>

namespace ratem::tools {

// A tool's exit codes (README, "Exit codes"). A tool stopped by SIGINT or
// SIGTERM before it finished exits kExitInterrupted where it says so.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // a file, a socket or a daemon failed
inline constexpr int kExitUsage = 2;    // the command line or the configuration is wrong
inline constexpr int kExitInterrupted = 130;

// A problem of usage found after the command line was parsed: the tool says
// it and exits kExitUsage.
class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// Parses the command line into `app`, then runs `then` (applying a config
// file, checking the flags together). Returns the exit code when the tool is
// to exit now: kExitOk after --help (printed), kExitUsage for a bad flag
// (CLI11's message) or when `then` throws (the message, after "TOOL: ", on
// standard error); nullopt when the tool goes on.
std::optional<int> ParseCommandLine(CLI::App& app, int argc, char** argv, const std::string& tool,
                                    const std::function<void()>& then = {});

// Runs `body` and returns its exit code. An exception ends it with a line
// "TOOL: <what>" on standard error and kExitUsage for a UsageError,
// kExitFailure for any other.
int RunTool(const std::string& tool, const std::function<int()>& body);

// Adds the flag --print-keys to `app`, setting `given`.
void AddPrintKeysFlag(CLI::App& app, bool& given);

// Adds the flag --print-keys to `app`, bound to no variable: its count() says
// whether it was given.
CLI::Option* AddPrintKeysFlag(CLI::App& app);

// What --print-keys prints: one line per key of `schema` (a config::Schema),
// "KEY = DEFAULT  # TYPE: HELP", on `out`. Returns kExitOk.
template <typename Schema>
int PrintKeys(const Schema& schema, std::ostream& out = std::cout) {
  for (const auto& k : schema.Keys())
    out << k.key << " = " << k.default_text << "  # " << k.type << ": " << k.help << "\n";
  return kExitOk;
}

// Adds --print-keys to `app` as its last flag, then parses as ParseCommandLine
// with `then`. Returns the exit code when the tool is to exit now: that of
// ParseCommandLine, or PrintKeys(schema)'s after --print-keys (once `then`
// ran); nullopt when the tool goes on.
template <typename Schema>
std::optional<int> ParseCommandLineOrPrintKeys(CLI::App& app, int argc, char** argv,
                                               const std::string& tool, const Schema& schema,
                                               const std::function<void()>& then = {}) {
  const CLI::Option* print_keys = AddPrintKeysFlag(app);
  if (std::optional<int> code = ParseCommandLine(app, argc, argv, tool, then))
    return code;
  if (print_keys->count() > 0)
    return PrintKeys(schema);
  return std::nullopt;
}

// SIGINT and SIGTERM caught on `io` (boost::asio::signal_set) from
// construction to destruction: each one caught, when `io` runs its handlers
// (run, poll), sets caught() and calls `on_signal` with it.
class StopSignals {
 public:
  explicit StopSignals(boost::asio::io_context& io, std::function<void(int)> on_signal = {});
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

  // The last signal caught; 0 for none.
  int caught() const { return caught_; }

 private:
  void Wait();

  boost::asio::signal_set signals_;
  std::function<void(int)> on_signal_;
  int caught_ = 0;
};

}  // namespace ratem::tools
