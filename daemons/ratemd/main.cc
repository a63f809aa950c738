// ratemd: one realtime daemon per sensor modality (see README).

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <boost/asio.hpp>
#include <functional>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "config/command_line.h"
#include "config/schema.h"
#include "daemon.h"
#include "daemon_options.h"
#include "realtime.h"
#include "tool_main.h"

int main(int argc, char** argv) {
  ratem::daemon::DaemonOptions options;
  ratem::config::Schema schema;
  ratem::daemon::BindDaemonOptions(schema, &options);
  std::string config_file;
  std::string log_level = "info";
  bool print_keys = false;
  std::string state_dir;
  std::vector<std::string> state_lines;

  CLI::App app{
      "ratemd: clustering and temporal event mapping for one sensor modality.\n"
      "Every config key is also a flag --section.key=value that overrides the file."};
  ratem::config::CommandLine command_line(app, schema, &config_file, "TOML configuration file");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")
      ->capture_default_str();
  ratem::tools::AddPrintKeysFlag(app, print_keys);
  app.add_option("--state-dir", state_dir,
                 "directory of the config's relative key_file and snapshot.path (default: "
                 "$STATE_DIRECTORY, else $XDG_STATE_HOME/ratem, else ~/.local/state/ratem); "
                 "a relative key file that does not exist is written there");

  // Usage and configuration: exit code 2 (README, "Exit codes").
  if (const std::optional<int> code =
          ratem::tools::ParseCommandLine(app, argc, argv, "ratemd", [&] {
            command_line.Apply();
            if (print_keys)
              return;
            try {
              ratem::daemon::Validate(options);
            } catch (const std::exception& e) {
              throw std::runtime_error((config_file.empty() ? "" : config_file + ": ") + e.what());
            }
            state_lines = ratem::daemon::ResolveStatePaths(options, state_dir);
          }))
    return *code;
  if (print_keys)
    return ratem::tools::PrintKeys(schema);

  spdlog::set_level(spdlog::level::from_str(log_level));
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ %v");
  for (const std::string& line : state_lines)
    spdlog::info("{}: {}", options.node.name, line);
  try {
    boost::asio::io_context io(1);
    ratem::daemon::ApplyRealtime(options.realtime);
    ratem::daemon::Daemon daemon(io, options);
    boost::asio::signal_set signals(io, SIGINT, SIGTERM, SIGHUP);
    std::function<void(const boost::system::error_code&, int)> on_signal =
        [&](const boost::system::error_code& ec, int signal) {
          if (ec)
            return;
          if (signal == SIGHUP) {
            // The log goes to standard error (the journal under systemd):
            // there is nothing to reopen. SIGHUP never stops the daemon.
            spdlog::info("{}: SIGHUP: ignored (logs go to standard error, nothing to reopen)",
                         options.node.name);
            signals.async_wait(on_signal);
            return;
          }
          spdlog::info("{}: signal {}: stopping", options.node.name, signal);
          daemon.Stop();
        };
    signals.async_wait(on_signal);
    daemon.Start();
    // A handler that throws is a bug; the daemon logs it and goes on rather
    // than exit without its snapshot.
    for (;;) {
      try {
        io.run();
        break;
      } catch (const std::exception& e) {
        spdlog::error("{}: a handler raised: {}; going on", options.node.name, e.what());
      }
    }
    if (daemon.final_save_failed()) {
      spdlog::critical("{}: the map learned in this run is lost: its snapshot could not be saved",
                       options.node.name);
      return ratem::tools::kExitFailure;
    }
  } catch (const std::exception& e) {
    spdlog::critical("ratemd: {}", e.what());
    return ratem::tools::kExitFailure;
  }
  return ratem::tools::kExitOk;
}
