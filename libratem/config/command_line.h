#pragma once

#include <string>
#include <utility>
#include <vector>

#include "config/schema.h"

namespace CLI {
class App;
class Option;
}  // namespace CLI

namespace ratem::config {

// A program's command line, parsed by CLI11 in one pass beside the program's
// own options: `--config FILE` and, for every key of a schema, an option
// `--KEY=VALUE` or `--KEY VALUE` that may repeat (for an empty value,
// `--KEY ''`). The file is applied first and the options after it, so that
// the command line wins.
//
//   CommandLine command_line(app, schema, &config_file, "TOML configuration file");
//   app.parse(argc, argv);   // throws CLI::ParseError (--help, a bad flag)
//   command_line.Apply();    // throws ConfigError or CLI::ExtrasError
class CommandLine {
 public:
  // Adds --config (bound to `*config_file`, described by `config_help`) and
  // one option per key of `schema` to `app`, under the help heading "Config
  // keys". Lets `app` keep arguments it does not know (allow_extras), so that
  // Apply can name a misspelt key. The keys must be bound before; `app`,
  // `schema` and `config_file` must outlive this object.
  CommandLine(CLI::App& app, Schema& schema, std::string* config_file,
              const std::string& config_help);

  CommandLine(const CommandLine&) = delete;
  CommandLine& operator=(const CommandLine&) = delete;

  // After app.parse: throws for an argument `app` did not know, a
  // ConfigError "command line: unknown key 'x.y'" (with a suggestion) for a
  // dotted one and CLI::ExtrasError for the others. Then applies the file
  // named by --config, if any (Schema::ApplyFile), then each key's options in
  // the order given (Schema::ApplyOverride). A key option without a value
  // throws ConfigError "command line: key 'x.y': missing value ...".
  void Apply();

 private:
  CLI::App& app_;
  Schema& schema_;
  std::string* config_file_;
  std::vector<std::pair<std::string, CLI::Option*>> options_;
};

}  // namespace ratem::config
