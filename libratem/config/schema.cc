#include "config/schema.h"

#include <algorithm>
#include <charconv>
#include <climits>
#include <optional>
#include <stdexcept>
#include <system_error>
#include <utility>

namespace ratem::config {
namespace {

constexpr const char* kCommandLine = "command line";

template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
template <class... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

bool IsValidKey(std::string_view key) {
  if (key.empty() || key.front() == '.' || key.back() == '.' ||
      key.find("..") != std::string_view::npos) {
    return false;
  }
  return std::all_of(key.begin(), key.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-' || c == '.';
  });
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
              std::move(target)});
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

void Schema::FailUnknown(std::string_view key, const std::string& file, int line) const {
  std::string problem = "unknown key '" + std::string(key) + "'";
  const Binding* best = nullptr;
  std::size_t best_distance = std::max<std::size_t>(2, key.size() / 5) + 1;
  for (const Binding& binding : bindings_) {
    std::size_t distance = EditDistance(key, binding.info.key);
    if (distance < best_distance) {
      best = &binding;
      best_distance = distance;
    }
  }
  if (best != nullptr) {
    problem += " (did you mean '" + best->info.key + "'?)";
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
}

void Schema::Apply(const Document& doc) {
  for (const auto& [key, value] : doc.entries) {
    const Binding* binding = FindBinding(key);
    if (binding == nullptr) {
      FailUnknown(key, doc.file, value.line);
    }
    try {
      Assign(*binding, value, false);
    } catch (const ConfigError& e) {
      throw ConfigError(doc.file, value.line, "key '" + key + "': " + e.problem());
    } catch (const std::logic_error& e) {
      throw ConfigError(doc.file, value.line, "key '" + key + "': " + e.what());
    }
  }
}

void Schema::ApplyOverride(std::string_view key, std::string_view value_text) {
  const Binding* binding = FindBinding(key);
  if (binding == nullptr) {
    FailUnknown(key, kCommandLine, 0);
  }
  std::optional<Value> parsed;
  try {
    parsed = ParseTomlValue(value_text, kCommandLine);
  } catch (const ConfigError&) {
  }
  Value verbatim;
  verbatim.kind = Value::Kind::kString;
  verbatim.string = std::string(value_text);
  verbatim.text = verbatim.string;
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

std::vector<std::string> Schema::ApplyOverrides(const std::vector<std::string>& args) {
  std::vector<std::string> rest;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "--") {
      rest.insert(rest.end(), args.begin() + static_cast<std::ptrdiff_t>(i), args.end());
      break;
    }
    if (arg.size() > 2 && arg.compare(0, 2, "--") == 0) {
      std::string_view body(arg);
      body.remove_prefix(2);
      std::size_t equals = body.find('=');
      std::string_view key = body.substr(0, equals);
      if (key.find('.') != std::string_view::npos) {
        if (!Has(key)) {
          FailUnknown(key, kCommandLine, 0);
        }
        if (equals != std::string_view::npos) {
          ApplyOverride(key, body.substr(equals + 1));
        } else if (i + 1 < args.size() && args[i + 1].compare(0, 2, "--") != 0) {
          ApplyOverride(key, args[++i]);
        } else {
          throw ConfigError(kCommandLine, 0,
                            "key '" + std::string(key) + "': missing value (use --" +
                                std::string(key) + "=VALUE or --" + std::string(key) + " VALUE)");
        }
        continue;
      }
    }
    rest.push_back(arg);
  }
  return rest;
}

std::vector<std::string> ApplyConfigAndOverrides(Schema& schema, int argc, char** argv,
                                                 std::string* config_file) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--config" && i + 1 < args.size())
      *config_file = args[i + 1];
    if (args[i].rfind("--config=", 0) == 0)
      *config_file = args[i].substr(9);
  }
  if (!config_file->empty())
    schema.Apply(LoadTomlFile(*config_file));
  std::vector<std::string> rest = schema.ApplyOverrides(args);
  rest.insert(rest.begin(), argv[0]);
  return rest;
}

}  // namespace ratem::config
