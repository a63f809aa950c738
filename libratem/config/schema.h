#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace ratem::config {

// An error in a configuration file or a command-line override. The message is
// "file:line: problem", or "file: problem" when no line applies.
class ConfigError : public std::runtime_error {
 public:
  // `line` <= 0 means that no line is shown.
  ConfigError(std::string file, int line, std::string problem);

  // The file name as given ("command line" for overrides).
  const std::string& file() const { return file_; }

  // The 1-based line of the problem, or 0 when there is none.
  int line() const { return line_; }

  // The message without the "file:line: " prefix.
  const std::string& problem() const { return problem_; }

 private:
  std::string file_;
  int line_;
  std::string problem_;
};

// One config value as a key's parser sees it: a TOML string, integer, float,
// bool or array of these. Only the member selected by `kind` is meaningful.
// (TOML dates, times and tables are no value of any key; floats are finite.)
struct Value {
  enum class Kind { kString, kInteger, kFloat, kBool, kArray };

  Kind kind = Kind::kString;
  std::string string;
  std::int64_t integer = 0;
  double number = 0.0;
  bool boolean = false;
  std::vector<Value> array;
};

// The name of a kind as used in messages: "string", "integer", "float",
// "bool" or "array".
std::string KindName(Value::Kind kind);

// A short printable description for messages, e.g. `string "laser"`,
// `integer 12`, `array ["a", "b"]`; long values are shortened with "...".
std::string Describe(const Value& value);

// `s` as a TOML basic string, quotes included, with control characters escaped.
std::string QuoteString(std::string_view s);

// Binds config keys ("section.key") to the fields of options structs, and
// assigns those fields from a TOML file (parsed by toml++) and from
// command-line overrides. Intended order: ApplyFile, then ApplyOverride for
// each flag (CommandLine does both), so that the command line wins; the schema
// itself assigns in call order.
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

  // An unsigned integer key (seeds, counts); the value must be an integer >= 0.
  void Bind(std::string key, std::uint64_t* target, std::string help);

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

  // Makes `check` run after each assignment of the registered `key`; it
  // throws std::invalid_argument (e.g. OptionsError) for a value its key may
  // not take, reported as "file:line: key 'x.y': <what>" like a wrong type.
  // Throws std::logic_error if `key` is not registered.
  void SetCheck(std::string_view key, std::function<void()> check);

  // Parses `text` as a TOML document and assigns every key in it to its bound
  // field, in file order; a table such as [section.sub] or x = {a = 1} names
  // the keys "section.sub.key" and "x.a". Every message names `file_name` and
  // the line, and the key where there is one. Throws ConfigError
  // "file:line: key 'x.y': <problem>" for a syntax error (with toml++'s
  // description), a duplicate key, a wrong type, an out-of-range integer, inf
  // or nan, or a value a custom parser rejects; "file:line: unknown key 'x.y'"
  // for an unbound key and "file:line: unknown section [x]" for an empty
  // table no key lies in. Fields of earlier keys stay assigned.
  void ApplyToml(std::string_view text, const std::string& file_name);

  // ApplyToml on the contents of the file at `path`, named `path` in
  // messages. Throws ConfigError "path: cannot open: <reason>" (or "cannot
  // read") if it cannot be read.
  void ApplyFile(const std::string& path);

  // Applies one command-line override `--key=value_text`. The text is parsed
  // as a TOML value; string, string-list and custom keys take it verbatim as
  // a string when it does not parse as one (or, for string keys, parses as a
  // non-string), so --node.name=laser and --net.peers=127.0.0.1:7000 work.
  // An array-of-strings key replaces its list at the first override and
  // appends at later ones. Errors are as for ApplyToml, with the file shown as
  // "command line" and no line.
  void ApplyOverride(std::string_view key, std::string_view value_text);

  // The registered keys in registration order.
  std::vector<KeyInfo> Keys() const;

  // Whether `key` is registered.
  bool Has(std::string_view key) const;

  // Throws ConfigError "file:line: unknown key 'x.y'", with the closest key
  // if one is close, unless `key` is registered.
  void RequireKnown(std::string_view key, const std::string& file, int line) const;

 private:
  using Custom = std::function<void(const Value&)>;
  using Target = std::variant<double*, int*, std::uint64_t*, bool*, std::string*,
                              std::vector<std::string>*, Custom>;

  struct Binding {
    KeyInfo info;
    Target target;
    std::function<void()> check;  // may be empty
  };

  void Register(std::string key, Target target, std::string help, std::string type,
                std::string default_text);
  const Binding* FindBinding(std::string_view key) const;
  bool HasSection(std::string_view section) const;
  [[noreturn]] void FailUnknown(std::string_view key, const std::string& file, int line) const;
  [[noreturn]] void FailUnknownSection(std::string_view section, const std::string& file,
                                       int line) const;
  void Assign(const Binding& binding, const Value& value, bool from_command_line);

  std::vector<Binding> bindings_;
  std::map<std::string, std::size_t, std::less<>> index_;
  std::set<std::string, std::less<>> overridden_lists_;
};

}  // namespace ratem::config
