#include "config/command_line.h"

#include <CLI/CLI.hpp>
#include <string_view>

namespace ratem::config {
namespace {

// What CLI11 2.1 records for a key option given no value: it treats
// `--KEY=` like `--KEY` and records the option's default string then. No
// argument can contain a NUL byte, so this is never a value.
const std::string kNoValue("\0", 1);

}  // namespace

CommandLine::CommandLine(CLI::App& app, Schema& schema, std::string* config_file,
                         const std::string& config_help)
    : app_(app), schema_(schema), config_file_(config_file) {
  app.add_option("--config", *config_file, config_help);
  app.allow_extras();
  for (const Schema::KeyInfo& info : schema.Keys()) {
    // At most one value per occurrence, and only one that is not an option
    // itself ("-2" is a value), so that `--a.b --c.d=1` is a missing value
    // rather than the value "--c.d=1".
    CLI::Option* option = app.add_option("--" + info.key, CLI::callback_t{}, info.help);
    option->expected(0, 1)
        ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
        ->default_str(kNoValue)
        ->option_text(info.type + " (default " + info.default_text + ")")
        ->group("Config keys (override --config)");
    options_.emplace_back(info.key, option);
  }
}

void CommandLine::Apply() {
  const std::vector<std::string> extras = app_.remaining();
  for (const std::string& arg : extras) {
    if (arg.size() > 2 && arg.compare(0, 2, "--") == 0) {
      std::string_view key = std::string_view(arg).substr(2);
      key = key.substr(0, key.find('='));
      if (key.find('.') != std::string_view::npos) {
        schema_.RequireKnown(key, "command line", 0);
      }
    }
  }
  if (!extras.empty()) {
    // ExtrasError lists its arguments last first.
    throw CLI::ExtrasError(std::vector<std::string>(extras.rbegin(), extras.rend()));
  }
  if (!config_file_->empty()) {
    schema_.ApplyFile(*config_file_);
  }
  for (const auto& [key, option] : options_) {
    for (const std::string& value : option->results()) {
      if (value == kNoValue) {
        throw ConfigError("command line", 0,
                          "key '" + key + "': missing value (use --" + key + "=VALUE or --" + key +
                              " VALUE; an empty one is --" + key + " '')");
      }
      schema_.ApplyOverride(key, value);
    }
  }
}

}  // namespace ratem::config
