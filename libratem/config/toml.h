#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace ratem::config {

// An error in a configuration file or a command-line override. The message is
// "file:line: problem", or "file: problem" when no line applies.
class ConfigError : public std::runtime_error {
 public:
  // `line` <= 0 means that no line is shown.
  ConfigError(std::string file, int line, std::string problem);

  // The file name as given to the parser ("command line" for overrides).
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

// One value of the supported TOML subset. Only the member selected by `kind`
// is meaningful; `line` and `text` locate and quote the value in messages.
struct Value {
  enum class Kind { kString, kInteger, kFloat, kBool, kArray };

  Kind kind = Kind::kString;
  std::string string;
  std::int64_t integer = 0;
  double number = 0.0;
  bool boolean = false;
  std::vector<Value> array;
  int line = 0;      // 1-based line where the value starts; 0 if it has no source
  std::string text;  // the source text of the value, verbatim
};

// The key/value pairs of one TOML file in file order. Keys are full dotted
// names: "section.key", or "key" alone before the first table header.
struct Document {
  std::string file;
  std::vector<std::pair<std::string, Value>> entries;
};

// Parses a document of the strict TOML subset: comments, blank lines, [a] and
// [a.b] headers, `key = value` with bare keys, basic and literal one-line
// strings, decimal integers, finite floats, booleans and (nested, multi-line)
// arrays. Valid TOML outside the subset throws "unsupported TOML: ...";
// invalid input, duplicate keys and duplicate tables throw ConfigError.
// Never throws anything else except std::bad_alloc.
Document ParseToml(std::string_view text, const std::string& file_name);

// Parses `text` as exactly one value (surrounding whitespace allowed) with the
// rules of ParseToml; lines count from 1. Throws ConfigError.
Value ParseTomlValue(std::string_view text, const std::string& file_name);

// Reads and parses the file at `path`; messages name the file as `path`.
// Throws ConfigError "path: cannot open: <reason>" if it cannot be read.
Document LoadTomlFile(const std::string& path);

// The value of `key` in `doc`, or nullptr if it has none.
const Value* Find(const Document& doc, std::string_view key);

// The name of a kind as used in messages: "string", "integer", "float",
// "bool" or "array".
std::string KindName(Value::Kind kind);

// A short printable description for messages, e.g. `string "laser"`,
// `integer 12`, `array ["a", "b"]`; long values are shortened with "...".
std::string Describe(const Value& value);

// `s` as a TOML basic string, quotes included, with control characters escaped.
std::string QuoteString(std::string_view s);

}  // namespace ratem::config
