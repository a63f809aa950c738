#pragma once

#include <cstddef>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "config/toml.h"

namespace ratem::config {

// Binds config keys ("section.key") to the fields of options structs, and
// assigns those fields from a TOML document and from command-line overrides.
// Intended order: Apply(file document), then ApplyOverrides(argv), so that
// the command line wins; the schema itself assigns in call order.
class Schema {
 public:
  // One registered key, for help output and documentation.
  struct KeyInfo {
    std::string key;
    std::string type;          // "float", "integer", "bool", "string", "array of strings", custom
    std::string help;          // one line, with units
    std::string default_text;  // the field's value at Bind time, as TOML text
  };

  // Each Bind registers `key` bound to `*target`, which must outlive the
  // schema. `help` is a one-line description with units. Throws
  // std::logic_error if `key` is not a bare dotted name or already bound.

  // A float key; integer values are accepted and converted.
  void Bind(std::string key, double* target, std::string help);

  // An integer key; the value must be an integer that fits in an int.
  void Bind(std::string key, int* target, std::string help);

  // A boolean key.
  void Bind(std::string key, bool* target, std::string help);

  // A string key.
  void Bind(std::string key, std::string* target, std::string help);

  // An array-of-strings key. A file value replaces the list; on the command
  // line the first occurrence replaces it and later occurrences append.
  void Bind(std::string key, std::vector<std::string>* target, std::string help);

  // A key whose value `parse` interprets (enums etc.); `parse` throws
  // ConfigError or std::invalid_argument (e.g. OptionsError) on bad input.
  // `type_name` and `default_text` are shown by Keys().
  void BindCustom(std::string key, std::function<void(const Value&)> parse, std::string help,
                  std::string type_name, std::string default_text = "");

  // Assigns every entry of `doc` to its bound field, in document order.
  // Throws ConfigError "file:line: unknown key 'x.y'" for an unbound key and
  // "file:line: key 'x.y': <problem>" for a wrong type, an out-of-range
  // integer or a value a custom parser rejects; fields of earlier entries
  // stay assigned.
  void Apply(const Document& doc);

  // Applies one command-line override `--key=value_text` (dashes stripped,
  // split at the first '='). The text is parsed as a TOML value; string,
  // string-list and custom keys take it verbatim as a string when it does
  // not parse as one (or, for string keys, parses as a non-string), so
  // --node.name=laser and --net.peers=127.0.0.1:7000 work. Errors are as for
  // Apply, with the file shown as "command line" and no line.
  void ApplyOverride(std::string_view key, std::string_view value_text);

  // Applies every `--key=value` and `--key value` in `args` whose key
  // contains a '.', and returns the other arguments unchanged and in order.
  // Arguments from a lone "--" on are returned untouched. Throws ConfigError
  // for an unknown dotted key or a dotted key without a value.
  std::vector<std::string> ApplyOverrides(const std::vector<std::string>& args);

  // The registered keys in registration order.
  std::vector<KeyInfo> Keys() const;

  // Whether `key` is registered.
  bool Has(std::string_view key) const;

 private:
  using Custom = std::function<void(const Value&)>;
  using Target =
      std::variant<double*, int*, bool*, std::string*, std::vector<std::string>*, Custom>;

  struct Binding {
    KeyInfo info;
    Target target;
  };

  void Register(std::string key, Target target, std::string help, std::string type,
                std::string default_text);
  const Binding* FindBinding(std::string_view key) const;
  [[noreturn]] void FailUnknown(std::string_view key, const std::string& file, int line) const;
  void Assign(const Binding& binding, const Value& value, bool from_command_line);

  std::vector<Binding> bindings_;
  std::map<std::string, std::size_t, std::less<>> index_;
  std::set<std::string, std::less<>> overridden_lists_;
};

// For a program's main: applies the TOML file named by `--config F` or
// `--config=F` in argv (recording its name in `*config_file`), then every
// `--section.key=value` override, so that the command line wins. Returns the
// other arguments, the program name first, for the program's own parser.
// Throws ConfigError as Apply and ApplyOverrides do.
std::vector<std::string> ApplyConfigAndOverrides(Schema& schema, int argc, char** argv,
                                                 std::string* config_file);

}  // namespace ratem::config
