#include "config/schema.h"

#include <toml++/toml.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <utility>

namespace ratem::config {
namespace {

constexpr const char* kCommandLine = "command line";
constexpr std::size_t kMaxDescribedLength = 60;

template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
template <class... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

std::string Locate(const std::string& file, int line, const std::string& problem) {
  if (line > 0) {
    return file + ":" + std::to_string(line) + ": " + problem;
  }
  return file + ": " + problem;
}

bool IsBareKeyChar(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '-';
}

bool IsBareKey(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), IsBareKeyChar);
}

bool IsValidKey(std::string_view key) {
  if (key.empty() || key.front() == '.' || key.back() == '.' ||
      key.find("..") != std::string_view::npos) {
    return false;
  }
  return std::all_of(key.begin(), key.end(), [](char c) { return IsBareKeyChar(c) || c == '.'; });
}

std::string HexByte(unsigned char c) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  return std::string{kHex[c >> 4], kHex[c & 0xF]};
}

// The first `max_length` bytes of `s`, or fewer so as not to split a UTF-8
// sequence.
std::string_view Cut(std::string_view s, std::size_t max_length) {
  if (s.size() <= max_length) {
    return s;
  }
  while (max_length > 0 && (static_cast<unsigned char>(s[max_length]) & 0xC0) == 0x80) {
    --max_length;
  }
  return s.substr(0, max_length);
}

// `s` cut to about kMaxDescribedLength bytes, with "..." if it was cut.
std::string Shorten(std::string_view s) {
  if (s.size() <= kMaxDescribedLength) {
    return std::string(s);
  }
  return std::string(Cut(s, kMaxDescribedLength)) + "...";
}

std::string FormatDouble(double value) {
  char buffer[64];
  auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, value);
  if (ec != std::errc()) {
    return "?";
  }
  std::string text(buffer, end);
  if (text.find_first_of(".eEn") == std::string::npos) {
    text += ".0";
  }
  return text;
}

std::string FormatList(const std::vector<std::string>& list) {
  std::string text = "[";
  for (std::size_t k = 0; k < list.size(); ++k) {
    text += (k == 0 ? "" : ", ") + QuoteString(list[k]);
  }
  return text + "]";
}

std::string Render(const Value& value) {
  switch (value.kind) {
    case Value::Kind::kString:
      return QuoteString(value.string);
    case Value::Kind::kInteger:
      return std::to_string(value.integer);
    case Value::Kind::kFloat:
      return FormatDouble(value.number);
    case Value::Kind::kBool:
      return value.boolean ? "true" : "false";
    case Value::Kind::kArray: {
      std::string out = "[";
      for (std::size_t k = 0; k < value.array.size(); ++k) {
        out += (k == 0 ? "" : ", ") + Render(value.array[k]);
        if (out.size() > kMaxDescribedLength) {
          break;
        }
      }
      return out + "]";
    }
  }
  return "?";
}

std::size_t EditDistance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) {
    row[j] = j;
  }
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

// The candidate closest to `name` if it is close enough to be a typo, or "".
std::string Closest(std::string_view name, const std::vector<std::string>& candidates) {
  const std::string* best = nullptr;
  std::size_t best_distance = std::max<std::size_t>(2, name.size() / 5) + 1;
  for (const std::string& candidate : candidates) {
    std::size_t distance = EditDistance(name, candidate);
    if (distance < best_distance) {
      best = &candidate;
      best_distance = distance;
    }
  }
  return best == nullptr ? "" : *best;
}

[[noreturn]] void WrongType(const std::string& expected, const Value& value) {
  throw std::invalid_argument("expected " + expected + ", got " + Describe(value));
}

std::vector<std::string> StringList(const Value& value, bool allow_single_string) {
  if (allow_single_string && value.kind == Value::Kind::kString) {
    return {value.string};
  }
  if (value.kind != Value::Kind::kArray) {
    WrongType("an array of strings", value);
  }
  std::vector<std::string> list;
  for (const Value& element : value.array) {
    if (element.kind != Value::Kind::kString) {
      throw std::invalid_argument("expected an array of strings, got " + Describe(value) +
                                  " with element " + Describe(element));
    }
    list.push_back(element.string);
  }
  return list;
}

// `node` as a Value, or nothing if it is or holds a date, a time, a table,
// inf or nan: no key takes these.
std::optional<Value> ToValue(const toml::node& node) {
  Value value;
  if (const auto* s = node.as_string()) {
    value.kind = Value::Kind::kString;
    value.string = s->get();
  } else if (const auto* i = node.as_integer()) {
    value.kind = Value::Kind::kInteger;
    value.integer = i->get();
  } else if (const auto* f = node.as_floating_point()) {
    if (!std::isfinite(f->get())) {
      return std::nullopt;
    }
    value.kind = Value::Kind::kFloat;
    value.number = f->get();
  } else if (const auto* b = node.as_boolean()) {
    value.kind = Value::Kind::kBool;
    value.boolean = b->get();
  } else if (const auto* a = node.as_array()) {
    value.kind = Value::Kind::kArray;
    for (const toml::node& element : *a) {
      std::optional<Value> converted = ToValue(element);
      if (!converted) {
        return std::nullopt;
      }
      value.array.push_back(std::move(*converted));
    }
  } else {
    return std::nullopt;
  }
  return value;
}

bool HoldsNonFinite(const toml::node& node) {
  if (const auto* f = node.as_floating_point()) {
    return !std::isfinite(f->get());
  }
  if (const auto* a = node.as_array()) {
    return std::any_of(a->begin(), a->end(),
                       [](const toml::node& element) { return HoldsNonFinite(element); });
  }
  return false;
}

std::string TypeName(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::string:
      return "string";
    case toml::node_type::integer:
      return "integer";
    case toml::node_type::floating_point:
      return "float";
    case toml::node_type::boolean:
      return "bool";
    case toml::node_type::array:
      return "array";
    case toml::node_type::table:
      return "table";
    case toml::node_type::date:
      return "date";
    case toml::node_type::time:
      return "time";
    case toml::node_type::date_time:
      return "date-time";
    case toml::node_type::none:
      break;
  }
  return "value";
}

// Why no key takes `node` (see ToValue): "expected a value of type T, got
// date 1979-05-27".
std::string Unacceptable(const toml::node& node, const std::string& type) {
  std::ostringstream text;
  node.visit([&text](const auto& n) { text << n; });
  // toml++ puts a long array on several indented lines: one line here.
  std::string rendered;
  const std::string multi_line = text.str();
  for (std::size_t k = 0; k < multi_line.size(); ++k) {
    if (multi_line[k] != '\n') {
      rendered += multi_line[k];
      continue;
    }
    rendered += ' ';
    while (k + 1 < multi_line.size() && (multi_line[k + 1] == ' ' || multi_line[k + 1] == '\t')) {
      ++k;
    }
  }
  while (!rendered.empty() && rendered.back() == ' ') {
    rendered.pop_back();
  }
  if (rendered.empty() && node.is_table()) {
    rendered = "{}";  // the only tables that are values: others name keys
  }
  std::string problem =
      "expected a value of type " + type + ", got " + TypeName(node) + " " + Shorten(rendered);
  if (HoldsNonFinite(node)) {
    problem += " (inf and nan are not accepted)";
  }
  return problem;
}

// One key of a document, or an empty table, with where it starts.
struct Entry {
  std::string key;
  const toml::node* node;
  int line;
  int column;
};

// Appends the keys of `table` under `prefix` to `out`, descending into
// non-empty tables. A key part that is not bare keeps its quotes, so that it
// matches no registered key.
void Flatten(const toml::table& table, const std::string& prefix, std::vector<Entry>& out) {
  for (const auto& [key, node] : table) {
    std::string part = IsBareKey(key.str()) ? std::string(key.str()) : QuoteString(key.str());
    std::string name = prefix.empty() ? part : prefix + "." + part;
    const toml::table* sub = node.as_table();
    if (sub != nullptr && !sub->empty()) {
      Flatten(*sub, name, out);
      continue;
    }
    const toml::source_position begin = node.source().begin;
    out.push_back(Entry{std::move(name), &node, static_cast<int>(begin.line),
                        static_cast<int>(begin.column)});
  }
}

std::vector<std::string_view> SplitLines(std::string_view text) {
  std::vector<std::string_view> lines;
  while (true) {
    std::size_t end = text.find('\n');
    std::string_view line = text.substr(0, end);
    if (!line.empty() && line.back() == '\r') {
      line.remove_suffix(1);
    }
    lines.push_back(line);
    if (end == std::string_view::npos) {
      return lines;
    }
    text.remove_prefix(end + 1);
  }
}

std::string_view TrimLeft(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) {
    s.remove_prefix(1);
  }
  return s;
}

// The dotted name at the start of `s`: bare parts, or quoted ones kept with
// their quotes, joined by '.' without the blanks around dots. Consumes it.
std::string LeadingName(std::string_view& s) {
  std::string name;
  while (true) {
    s = TrimLeft(s);
    std::size_t length = 0;
    if (!s.empty() && (s.front() == '"' || s.front() == '\'')) {
      std::size_t close = s.find(s.front(), 1);
      length = close == std::string_view::npos ? 0 : close + 1;
    } else {
      while (length < s.size() && IsBareKeyChar(s[length])) {
        ++length;
      }
    }
    if (length == 0) {
      return name;
    }
    name += std::string(s.substr(0, length));
    s = TrimLeft(s.substr(length));
    if (s.empty() || s.front() != '.') {
      return name;
    }
    name += '.';
    s.remove_prefix(1);
  }
}

// The table a [header] or [[header]] line names, or nothing for another line.
std::optional<std::string> HeaderName(std::string_view line) {
  line = TrimLeft(line);
  if (line.empty() || line.front() != '[') {
    return std::nullopt;
  }
  line.remove_prefix(line.size() > 1 && line[1] == '[' ? 2 : 1);
  return LeadingName(line);
}

// The key a `key = value` line starts with; nothing for another line. With
// `need_equals` false, a line that starts with a bare key counts, too.
std::optional<std::string> KeyOfLine(std::string_view line, bool need_equals) {
  if (HeaderName(line)) {
    return std::nullopt;
  }
  std::string key = LeadingName(line);
  if (key.empty() || (need_equals && (line.empty() || line.front() != '=')) ||
      (!need_equals && !IsBareKeyChar(key.front()))) {
    return std::nullopt;
  }
  return key;
}

// The key `name` of a line below `header`, in full.
std::string Qualified(const std::string& header, const std::string& name) {
  return header.empty() ? name : header + "." + name;
}

// The ConfigError for a toml++ parse error at a line of `text`: toml++'s
// description, with the key whose line it is or whose value the line
// continues, where a definition is repeated the line of the first one, and
// hints for a string without quotes or without its closing quote.
ConfigError SyntaxError(std::string_view text, const std::string& file,
                        const toml::parse_error& error) {
  const int line = static_cast<int>(error.source().begin.line);
  const std::size_t column = error.source().begin.column;
  std::string description(error.description());
  if (!description.empty() && description[0] >= 'A' && description[0] <= 'Z') {
    description[0] = static_cast<char>(description[0] - 'A' + 'a');
  }
  std::vector<std::string_view> lines = SplitLines(text);
  if (lines[0].substr(0, 3) == "\xEF\xBB\xBF") {
    lines[0].remove_prefix(3);  // a byte order mark
  }
  if (line < 1 || static_cast<std::size_t>(line) > lines.size()) {
    return ConfigError(file, line, description);
  }
  const std::string_view here = lines[line - 1];

  // The table of the line, and whether the document up to it is whole: if it
  // is not, the line continues the value of the last key above it.
  std::string header;
  int last_key_line = 0;
  for (int k = 1; k < line; ++k) {
    if (std::optional<std::string> name = HeaderName(lines[k - 1])) {
      header = *name;
      last_key_line = 0;
    } else if (KeyOfLine(lines[k - 1], true)) {
      last_key_line = k;
    }
  }
  const std::size_t prefix_length = static_cast<std::size_t>(here.data() - text.data());
  std::optional<toml::table> before;
  try {
    before = toml::parse(text.substr(0, prefix_length));
  } catch (const toml::parse_error&) {
  }

  std::string problem;
  std::string defined;  // the key or table a repeated definition names
  const bool continued = !before && last_key_line > 0;
  if (continued) {
    const std::string key = Qualified(header, *KeyOfLine(lines[last_key_line - 1], true));
    problem = "key '" + key + "' (its value starts at line " + std::to_string(last_key_line) +
              "): " + description;
  } else if (std::optional<std::string> name = HeaderName(here)) {
    problem = description;
    defined = *name;
  } else if (std::optional<std::string> key = KeyOfLine(here, false)) {
    defined = Qualified(header, *key);
    problem = "key '" + defined + "': " + description;
  } else {
    problem = description;
  }

  if (before && !defined.empty() && description.find("redefine") != std::string::npos) {
    if (const toml::node* first = before->at_path(defined).node()) {
      problem += " (first defined at line " + std::to_string(first->source().begin.line) + ")";
    }
  }
  if (description.find("could not determine value type") != std::string::npos && column >= 1 &&
      column <= here.size()) {
    std::string_view token = here.substr(column - 1);
    token = token.substr(0, token.find_first_of(" \t,]}#"));
    if (!token.empty()) {
      problem += " '" + Shorten(token) + "'";
      if (continued && KeyOfLine(here, true)) {
        problem += " (a missing ']' above?)";
      } else if ((token[0] >= 'a' && token[0] <= 'z') || (token[0] >= 'A' && token[0] <= 'Z')) {
        problem += " (strings must be quoted)";
      }
    }
  }
  if (description.find("control characters") != std::string::npos && column > here.size()) {
    problem += " (a string without its closing quote?)";
  }
  return ConfigError(file, line, problem);
}

// The value `text` of a command-line override as TOML, or nothing if it is
// not exactly one value a key could take.
std::optional<Value> ParseValueText(std::string_view text) {
  std::string document = "v = ";
  document += text;
  try {
    const toml::table table = toml::parse(document);
    const toml::node* node = table.get("v");
    if (table.size() != 1 || node == nullptr) {
      return std::nullopt;
    }
    return ToValue(*node);
  } catch (const toml::parse_error&) {
    return std::nullopt;
  }
}

std::string ReadFile(const std::string& path) {
  errno = 0;
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "rb"),
                                                       &std::fclose);
  if (!file) {
    throw ConfigError(path, 0, std::string("cannot open: ") + std::strerror(errno));
  }
  std::string text;
  char buffer[8192];
  while (true) {
    errno = 0;
    std::size_t n = std::fread(buffer, 1, sizeof buffer, file.get());
    text.append(buffer, n);
    if (n < sizeof buffer) {
      break;
    }
  }
  if (std::ferror(file.get())) {
    int error = errno;
    throw ConfigError(path, 0, std::string("cannot read: ") + std::strerror(error));
  }
  return text;
}

template <class T>
const T& Checked(const std::string& key, const T* target) {
  if (target == nullptr) {
    throw std::logic_error("Schema: null target for key '" + key + "'");
  }
  return *target;
}

}  // namespace

void Schema::Bind(std::string key, double* target, std::string help) {
  std::string default_text = FormatDouble(Checked(key, target));
  Register(std::move(key), target, std::move(help), "float", std::move(default_text));
}

void Schema::Bind(std::string key, int* target, std::string help) {
  std::string default_text = std::to_string(Checked(key, target));
  Register(std::move(key), target, std::move(help), "integer", std::move(default_text));
}

void Schema::Bind(std::string key, std::uint64_t* target, std::string help) {
  std::string default_text = std::to_string(Checked(key, target));
  Register(std::move(key), target, std::move(help), "integer", std::move(default_text));
}

void Schema::Bind(std::string key, bool* target, std::string help) {
  std::string default_text = Checked(key, target) ? "true" : "false";
  Register(std::move(key), target, std::move(help), "bool", std::move(default_text));
}

void Schema::Bind(std::string key, std::string* target, std::string help) {
  std::string default_text = QuoteString(Checked(key, target));
  Register(std::move(key), target, std::move(help), "string", std::move(default_text));
}

void Schema::Bind(std::string key, std::vector<std::string>* target, std::string help) {
  std::string default_text = FormatList(Checked(key, target));
  Register(std::move(key), target, std::move(help), "array of strings", std::move(default_text));
}

void Schema::BindCustom(std::string key, std::function<void(const Value&)> parse, std::string help,
                        std::string type_name, std::string default_text) {
  if (!parse) {
    throw std::logic_error("Schema::BindCustom: empty parser for key '" + key + "'");
  }
  Register(std::move(key), std::move(parse), std::move(help), std::move(type_name),
           std::move(default_text));
}

void Schema::Register(std::string key, Target target, std::string help, std::string type,
                      std::string default_text) {
  if (!IsValidKey(key)) {
    throw std::logic_error("Schema: invalid key '" + key + "'");
  }
  if (Has(key)) {
    throw std::logic_error("Schema: key '" + key + "' bound twice");
  }
  bool null_target = std::visit(Overloaded{[](const Custom&) { return false; },
                                           [](const auto* pointer) { return pointer == nullptr; }},
                                target);
  if (null_target) {
    throw std::logic_error("Schema: null target for key '" + key + "'");
  }
  index_.emplace(key, bindings_.size());
  bindings_.push_back(
      Binding{KeyInfo{std::move(key), std::move(type), std::move(help), std::move(default_text)},
              std::move(target),
              {}});
}

void Schema::SetCheck(std::string_view key, std::function<void()> check) {
  auto it = index_.find(key);
  if (it == index_.end()) {
    throw std::logic_error("Schema::SetCheck: key '" + std::string(key) + "' is not bound");
  }
  bindings_[it->second].check = std::move(check);
}

const Schema::Binding* Schema::FindBinding(std::string_view key) const {
  auto it = index_.find(key);
  return it == index_.end() ? nullptr : &bindings_[it->second];
}

bool Schema::Has(std::string_view key) const {
  return FindBinding(key) != nullptr;
}

std::vector<Schema::KeyInfo> Schema::Keys() const {
  std::vector<KeyInfo> keys;
  keys.reserve(bindings_.size());
  for (const Binding& binding : bindings_) {
    keys.push_back(binding.info);
  }
  return keys;
}

bool Schema::HasSection(std::string_view section) const {
  std::string prefix = std::string(section) + ".";
  auto it = index_.lower_bound(prefix);
  return it != index_.end() && it->first.compare(0, prefix.size(), prefix) == 0;
}

void Schema::FailUnknown(std::string_view key, const std::string& file, int line) const {
  std::string problem = "unknown key '" + std::string(key) + "'";
  std::vector<std::string> keys;
  keys.reserve(bindings_.size());
  for (const Binding& binding : bindings_) {
    keys.push_back(binding.info.key);
  }
  if (std::string best = Closest(key, keys); !best.empty()) {
    problem += " (did you mean '" + best + "'?)";
  }
  throw ConfigError(file, line, problem);
}

void Schema::RequireKnown(std::string_view key, const std::string& file, int line) const {
  if (!Has(key)) {
    FailUnknown(key, file, line);
  }
}

void Schema::FailUnknownSection(std::string_view section, const std::string& file, int line) const {
  std::string problem = "unknown section [" + std::string(section) + "]";
  std::vector<std::string> sections;
  for (const Binding& binding : bindings_) {
    for (std::size_t dot = binding.info.key.find('.'); dot != std::string::npos;
         dot = binding.info.key.find('.', dot + 1)) {
      sections.push_back(binding.info.key.substr(0, dot));
    }
  }
  if (std::string best = Closest(section, sections); !best.empty()) {
    problem += " (did you mean [" + best + "]?)";
  }
  throw ConfigError(file, line, problem);
}

void Schema::Assign(const Binding& binding, const Value& value, bool from_command_line) {
  std::visit(Overloaded{
                 [&](double* target) {
                   if (value.kind == Value::Kind::kInteger) {
                     *target = static_cast<double>(value.integer);
                   } else if (value.kind == Value::Kind::kFloat) {
                     *target = value.number;
                   } else {
                     WrongType("a float", value);
                   }
                 },
                 [&](int* target) {
                   if (value.kind != Value::Kind::kInteger) {
                     WrongType("an integer", value);
                   }
                   if (value.integer < INT_MIN || value.integer > INT_MAX) {
                     throw std::invalid_argument("integer " + std::to_string(value.integer) +
                                                 " out of range (" + std::to_string(INT_MIN) +
                                                 " to " + std::to_string(INT_MAX) + ")");
                   }
                   *target = static_cast<int>(value.integer);
                 },
                 [&](std::uint64_t* target) {
                   if (value.kind != Value::Kind::kInteger) {
                     WrongType("an integer", value);
                   }
                   if (value.integer < 0) {
                     throw std::invalid_argument("integer " + std::to_string(value.integer) +
                                                 " out of range (must be >= 0)");
                   }
                   *target = static_cast<std::uint64_t>(value.integer);
                 },
                 [&](bool* target) {
                   if (value.kind != Value::Kind::kBool) {
                     WrongType("a bool (true or false)", value);
                   }
                   *target = value.boolean;
                 },
                 [&](std::string* target) {
                   if (value.kind != Value::Kind::kString) {
                     WrongType("a string", value);
                   }
                   *target = value.string;
                 },
                 [&](std::vector<std::string>* target) {
                   std::vector<std::string> list = StringList(value, from_command_line);
                   if (!from_command_line) {
                     *target = std::move(list);
                   } else if (overridden_lists_.insert(binding.info.key).second) {
                     *target = std::move(list);
                   } else {
                     target->insert(target->end(), list.begin(), list.end());
                   }
                 },
                 [&](const Custom& parse) { parse(value); },
             },
             binding.target);
  if (binding.check) {
    binding.check();
  }
}

void Schema::ApplyToml(std::string_view text, const std::string& file_name) {
  toml::table document;
  try {
    document = toml::parse(text, std::string_view(file_name));
  } catch (const toml::parse_error& e) {
    throw SyntaxError(text, file_name, e);
  }
  std::vector<Entry> entries;
  Flatten(document, "", entries);
  std::stable_sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
    return std::pair(a.line, a.column) < std::pair(b.line, b.column);
  });
  for (const Entry& entry : entries) {
    const Binding* binding = FindBinding(entry.key);
    if (binding == nullptr && entry.node->is_table()) {
      if (!HasSection(entry.key)) {
        FailUnknownSection(entry.key, file_name, entry.line);
      }
      continue;
    }
    if (binding == nullptr) {
      FailUnknown(entry.key, file_name, entry.line);
    }
    const std::string where = "key '" + entry.key + "': ";
    std::optional<Value> value = ToValue(*entry.node);
    if (!value) {
      throw ConfigError(file_name, entry.line,
                        where + Unacceptable(*entry.node, binding->info.type));
    }
    try {
      Assign(*binding, *value, false);
    } catch (const ConfigError& e) {
      throw ConfigError(file_name, entry.line, where + e.problem());
    } catch (const std::logic_error& e) {
      throw ConfigError(file_name, entry.line, where + e.what());
    }
  }
}

void Schema::ApplyFile(const std::string& path) {
  ApplyToml(ReadFile(path), path);
}

void Schema::ApplyOverride(std::string_view key, std::string_view value_text) {
  const Binding* binding = FindBinding(key);
  if (binding == nullptr) {
    FailUnknown(key, kCommandLine, 0);
  }
  std::optional<Value> parsed = ParseValueText(value_text);
  Value verbatim;
  verbatim.kind = Value::Kind::kString;
  verbatim.string = std::string(value_text);
  const Target& target = binding->target;
  bool string_like = std::holds_alternative<std::string*>(target) ||
                     std::holds_alternative<std::vector<std::string>*>(target) ||
                     std::holds_alternative<Custom>(target);
  const Value* value = parsed ? &*parsed : nullptr;
  if (std::holds_alternative<std::string*>(target) && parsed &&
      parsed->kind != Value::Kind::kString) {
    value = &verbatim;
  } else if (std::holds_alternative<std::vector<std::string>*>(target) && parsed &&
             parsed->kind != Value::Kind::kString && parsed->kind != Value::Kind::kArray) {
    value = &verbatim;
  } else if (!parsed && string_like) {
    value = &verbatim;
  }
  std::string name(key);
  if (value == nullptr) {
    throw ConfigError(kCommandLine, 0,
                      "key '" + name + "': expected a value of type " + binding->info.type +
                          ", got '" + std::string(value_text) + "'");
  }
  try {
    Assign(*binding, *value, true);
  } catch (const ConfigError& e) {
    throw ConfigError(kCommandLine, 0, "key '" + name + "': " + e.problem());
  } catch (const std::logic_error& e) {
    throw ConfigError(kCommandLine, 0, "key '" + name + "': " + e.what());
  }
}

ConfigError::ConfigError(std::string file, int line, std::string problem)
    : std::runtime_error(Locate(file, line, problem)),
      file_(std::move(file)),
      line_(line > 0 ? line : 0),
      problem_(std::move(problem)) {}

std::string KindName(Value::Kind kind) {
  switch (kind) {
    case Value::Kind::kString:
      return "string";
    case Value::Kind::kInteger:
      return "integer";
    case Value::Kind::kFloat:
      return "float";
    case Value::Kind::kBool:
      return "bool";
    case Value::Kind::kArray:
      return "array";
  }
  return "value";
}

std::string Describe(const Value& value) {
  return KindName(value.kind) + " " + Shorten(Render(value));
}

std::string QuoteString(std::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    auto u = static_cast<unsigned char>(c);
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        if (u < 0x20 || u == 0x7F) {
          out += "\\u00" + HexByte(u);
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

}  // namespace ratem::config
