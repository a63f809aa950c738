#include "tool_main.h"

#include <csignal>
#include <exception>
#include <utility>

namespace ratem::tools {

std::optional<int> ParseCommandLine(CLI::App& app, int argc, char** argv, const std::string& tool,
                                    const std::function<void()>& then) {
  try {
    app.parse(argc, argv);
    if (then)
      then();
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << tool << ": " << e.what() << "\n";
    return kExitUsage;
  }
  return std::nullopt;
}

int RunTool(const std::string& tool, const std::function<int()>& body) {
  try {
    return body();
  } catch (const UsageError& e) {
    std::cerr << tool << ": " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << tool << ": " << e.what() << "\n";
    return kExitFailure;
  }
}

namespace {

constexpr const char* kPrintKeysHelp = "print every config key with its default and exit";

}  // namespace

void AddPrintKeysFlag(CLI::App& app, bool& given) {
  app.add_flag("--print-keys", given, kPrintKeysHelp);
}

CLI::Option* AddPrintKeysFlag(CLI::App& app) {
  return app.add_flag("--print-keys", kPrintKeysHelp);
}

StopSignals::StopSignals(boost::asio::io_context& io, std::function<void(int)> on_signal)
    : signals_(io, SIGINT, SIGTERM), on_signal_(std::move(on_signal)) {
  Wait();
}

void StopSignals::Wait() {
  signals_.async_wait([this](const boost::system::error_code& ec, int signal) {
    if (ec)
      return;
    caught_ = signal;
    if (on_signal_)
      on_signal_(signal);
    Wait();
  });
}

}  // namespace ratem::tools
